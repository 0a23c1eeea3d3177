//! Munson's feasible Newton method (Munson 2007; Mesquite's `FeasibleNewton`) on the objective
//! of [`mod@super::objective`]: the sparse block Hessian over the free vertices, an inexact Newton
//! direction by preconditioned conjugate gradients truncated at negative curvature, and an
//! Armijo backtracking line search that rejects every trial point with an inverted or
//! degenerate cell. Prescribed vertices never move and `f` never increases.

use super::objective::{
    cell_q2_hessian_into, chunked_sum, CellHessian, Objective, Reference, CHUNK,
};
use super::QualityError;
use crate::geometry::{Dim, Dimension, Jacobian, Mesh, Point};
use crate::Result;
use rayon::prelude::*;

/// When feasible Newton stops on the progress of the objective.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum StoppingRule {
    /// The relative change: stop at `|f_{k-1} - f_k| / f_k < tol` (the paper's rule).
    #[default]
    Relative,
    /// Mesquite's successive improvement: stop at `f_{k-1} - f_k <= tol (f_0 - f_k)`, the
    /// last step's gain small against the gain so far; a comparison with Mesquite then stops
    /// where Mesquite stops.
    SuccessiveImprovement,
}

impl StoppingRule {
    /// Whether the step from `prev` to `f` (from `f0` at the start) ends the iteration.
    pub fn stops(self, f0: f64, prev: f64, f: f64, tol: f64) -> bool {
        match self {
            StoppingRule::Relative => (prev - f).abs() / f < tol,
            StoppingRule::SuccessiveImprovement => prev - f <= tol * (f0 - f),
        }
    }
}

/// Parameters of [`feasible_newton`]; the defaults are Mesquite's `FeasibleNewton` constants.
/// The line-search factors 0.8 (insufficient decrease) and 0.25 (infeasible point) reproduce
/// Mesquite's iteration counts and final objective on the reference meshes; 0.5 / 0.1 took
/// more iterations and on the cube stopped early, 9e-5 above Mesquite's optimum.
#[derive(Debug, Clone, PartialEq)]
pub struct NewtonOptions {
    /// The tolerance of the stopping rule (the paper: 1e-6).
    pub tol: f64,
    /// Which test of the objective's progress `tol` applies to.
    pub stop: StoppingRule,
    /// Stop when the gradient norm falls below this.
    pub gradient_tol: f64,
    /// Iteration limit.
    pub max_iterations: usize,
    /// Conjugate gradient iteration limit per Newton step.
    pub cg_max_iterations: usize,
    /// Conjugate gradients stop when the residual is this fraction of the gradient.
    pub cg_tol: f64,
    /// Armijo sufficient-decrease constant.
    pub sigma: f64,
    /// Step shrink factor after insufficient decrease.
    pub beta: f64,
    /// Step shrink factor after an infeasible trial point (a cell inverted or degenerate).
    pub beta_infeasible: f64,
    /// Smallest step fraction tried before the line search gives up.
    pub min_step: f64,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        NewtonOptions {
            tol: 1e-6,
            stop: StoppingRule::Relative,
            gradient_tol: 1e-12,
            max_iterations: 200,
            cg_max_iterations: 50,
            cg_tol: 1e-2,
            sigma: 1e-4,
            beta: 0.8,
            beta_infeasible: 0.25,
            min_step: 1e-8,
        }
    }
}

/// Why the optimizer stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// The stopping rule on the progress of `f` was met.
    Converged,
    /// The gradient norm fell below `gradient_tol`.
    SmallGradient,
    /// `max_iterations` reached.
    IterationLimit,
    /// Neither the Newton direction nor the gradient gave an acceptable step.
    LineSearchFailed,
    /// No free vertex: nothing to do.
    NothingToDo,
}

/// What [`feasible_newton`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct NewtonReport {
    /// `f` before.
    pub f_before: f64,
    /// `f` after.
    pub f_after: f64,
    /// `f` after each iteration, starting with `f_before` (never increasing).
    pub history: Vec<f64>,
    /// Newton iterations taken.
    pub iterations: usize,
    /// Conjugate gradient iterations over all steps.
    pub cg_iterations: usize,
    /// Steps along the scaled gradient (the Newton direction failed).
    pub gradient_steps: usize,
    /// Free vertices.
    pub free_vertices: usize,
    /// Cells in the objective (with at least one free vertex).
    pub cells: usize,
    /// Why it stopped.
    pub termination: Termination,
}

/// Free vertices (Hessian rows) per range of the parallel assembly. A constant, not a function
/// of the thread count, so that every gradient entry and Hessian block is summed in the same
/// order on any machine.
const ASSEMBLY_ROWS: usize = 2048;

/// Cells assembled together into the rows of ranges `first..end` (block CSR rows
/// `row_bounds[first]..row_bounds[end]`), which no other group of the same phase touches.
struct Group {
    first: usize,
    end: usize,
    cells: Vec<u32>,
}

/// The Hessian over the free vertices: block CSR with `D x D` blocks, both triangles stored.
/// The blocks on and above the diagonal are assembled from the cells into `upper`; `rows` then
/// holds every block of each row by increasing column, scaled, the blocks below the diagonal
/// the transposes of their mirrors, so that the product walks one contiguous run per row. For
/// every objective cell, the upper block slot of each pair of its local vertices.
struct BlockHessian<const D: usize> {
    /// Row `r`'s blocks with column `c >= r` (the diagonal first) are
    /// `upper_start[r]..upper_start[r + 1]` of `upper` (unscaled sums over the cells).
    upper_start: Vec<u32>,
    upper: Vec<Jacobian<D>>,
    /// Row `r`'s blocks, the ones below the diagonal first, are `row_start[r]..row_start[r + 1]`
    /// of `col` and `rows`.
    row_start: Vec<u32>,
    col: Vec<u32>,
    rows: Vec<Jacobian<D>>,
    /// Per block `(r, c)` below the diagonal, in row order, the slot of the upper block `(c, r)`.
    mirror: Vec<u32>,
    /// Per objective cell, `(D+1)^2` upper slots (`i * (D+1) + j`), `u32::MAX` where a vertex
    /// is fixed.
    slots: Vec<u32>,
    /// Row ranges of the parallel assembly: range `p` is `row_bounds[p]..row_bounds[p + 1]`,
    /// [`ASSEMBLY_ROWS`] rows each (the last one shorter).
    row_bounds: Vec<usize>,
    /// The assembly phases, run one after the other; the groups of a phase touch disjoint row
    /// ranges and run in parallel. Phase 0: the cells whose free vertices lie in one range;
    /// 1 and 2: those spanning two neighbouring ranges `p, p + 1` with `p` even, then odd; 3:
    /// the rest, one group over every range.
    phases: Vec<Vec<Group>>,
}

/// Adds cell `k`'s `q^2` gradient and Hessian to `grad` and the upper `blocks`, which hold rows
/// from `row0` and blocks from `block0` on (`slots`: the cells' upper slots). Returns `q^2`,
/// `None` if the cell is inverted.
#[inline]
#[allow(clippy::too_many_arguments)]
fn add_cell<const D: usize>(
    k: usize,
    slots: &[u32],
    points: &[Point<D>],
    obj: &Objective,
    reference: &Reference<D>,
    h: &mut CellHessian<D>,
    grad: &mut [Point<D>],
    row0: usize,
    blocks: &mut [Jacobian<D>],
    block0: usize,
) -> Option<f64>
where
    Dim<D>: Dimension<D>,
{
    let nv = D + 1;
    let x = obj.corners(k, points);
    let cell = obj.cell(k);
    let mut free = [false; 4];
    for i in 0..nv {
        free[i] = obj.free_index[cell[i] as usize] != u32::MAX;
    }
    if !cell_q2_hessian_into(&x[..D + 1], free, reference, h) {
        return None;
    }
    let sl = &slots[k * nv * nv..(k + 1) * nv * nv];
    for i in 0..nv {
        if !free[i] {
            continue;
        }
        let fi = obj.free_index[cell[i] as usize];
        grad[fi as usize - row0] += h.gradient[i];
        for j in i..nv {
            if !free[j] {
                continue;
            }
            let s = sl[i * nv + j] as usize - block0;
            let fj = obj.free_index[cell[j] as usize];
            if fi <= fj {
                blocks[s] += h.hessian[i][j];
            } else {
                blocks[s] += h.hessian[i][j].transpose();
            }
        }
    }
    Some(h.q * h.q)
}

/// The block pattern of the Hessian over the free vertices, split at the diagonal (see
/// [`BlockHessian`]).
struct Pattern {
    upper_start: Vec<u32>,
    upper_col: Vec<u32>,
    lower_start: Vec<u32>,
    lower_col: Vec<u32>,
}

impl Pattern {
    /// The pattern of `obj`: a block for every pair of free vertices sharing a cell, and the
    /// diagonal.
    fn of(obj: &Objective) -> Self {
        let nf = obj.free.len();
        let mut adj: Vec<Vec<u32>> = vec![Vec::new(); nf];
        for k in 0..obj.cells.len() {
            let cell = obj.cell(k);
            for &a in cell {
                let fa = obj.free_index[a as usize];
                if fa == u32::MAX {
                    continue;
                }
                for &b in cell {
                    let fb = obj.free_index[b as usize];
                    if fb != u32::MAX {
                        adj[fa as usize].push(fb);
                    }
                }
            }
        }
        let (mut upper_start, mut lower_start) = (vec![0u32], vec![0u32]);
        let (mut upper_col, mut lower_col) = (Vec::new(), Vec::new());
        for (r, a) in adj.iter_mut().enumerate() {
            a.push(r as u32);
            a.sort_unstable();
            a.dedup();
            let split = a.partition_point(|&c| (c as usize) < r);
            lower_col.extend_from_slice(&a[..split]);
            upper_col.extend_from_slice(&a[split..]);
            lower_start.push(lower_col.len() as u32);
            upper_start.push(upper_col.len() as u32);
        }
        Pattern {
            upper_start,
            upper_col,
            lower_start,
            lower_col,
        }
    }
}

/// The row ranges and the assembly phases of [`BlockHessian`] (its `row_bounds` and `phases`):
/// each objective cell goes to the phase and group of the ranges its free vertices lie in.
fn assembly_phases(obj: &Objective) -> (Vec<usize>, Vec<Vec<Group>>) {
    let nf = obj.free.len();
    let n_ranges = nf.div_ceil(ASSEMBLY_ROWS).max(1);
    let row_bounds: Vec<usize> = (0..=n_ranges)
        .map(|p| (p * ASSEMBLY_ROWS).min(nf))
        .collect();
    let mut single: Vec<Vec<u32>> = vec![Vec::new(); n_ranges];
    let mut pairs: Vec<Vec<u32>> = vec![Vec::new(); n_ranges];
    let mut rest = Vec::new();
    for k in 0..obj.cells.len() {
        let (mut lo, mut hi) = (usize::MAX, 0);
        for &v in obj.cell(k) {
            let f = obj.free_index[v as usize];
            if f != u32::MAX {
                let p = f as usize / ASSEMBLY_ROWS;
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        // Every objective cell has a free vertex, so lo <= hi.
        match hi.saturating_sub(lo) {
            0 => single[lo].push(k as u32),
            1 => pairs[lo].push(k as u32),
            _ => rest.push(k as u32),
        }
    }
    let groups = |width: usize, cells: Vec<(usize, Vec<u32>)>| -> Vec<Group> {
        cells
            .into_iter()
            .filter(|(_, c)| !c.is_empty())
            .map(|(first, cells)| Group {
                first,
                end: first + width,
                cells,
            })
            .collect()
    };
    let mut even = Vec::new();
    let mut odd = Vec::new();
    for (p, c) in pairs.into_iter().enumerate() {
        if p % 2 == 0 {
            even.push((p, c));
        } else {
            odd.push((p, c));
        }
    }
    let phases = vec![
        groups(1, single.into_iter().enumerate().collect()),
        groups(2, even),
        groups(2, odd),
        groups(n_ranges, vec![(0, rest)]),
    ];
    (row_bounds, phases)
}

impl<const D: usize> BlockHessian<D>
where
    Dim<D>: Dimension<D>,
{
    fn new(obj: &Objective) -> Self {
        let nf = obj.free.len();
        let nv = D + 1;
        let Pattern {
            upper_start,
            upper_col,
            lower_start,
            lower_col,
        } = Pattern::of(obj);
        // The slot of upper block `(r, c)`, `r <= c`.
        let find = |r: u32, c: u32| -> u32 {
            let (s, e) = (
                upper_start[r as usize] as usize,
                upper_start[r as usize + 1] as usize,
            );
            // Invariant: (r, c) was inserted above for every pair of free vertices of a cell.
            s as u32 + upper_col[s..e].binary_search(&c).unwrap_or(0) as u32
        };
        let mut slots = vec![u32::MAX; obj.cells.len() * nv * nv];
        for k in 0..obj.cells.len() {
            let cell = obj.cell(k);
            for i in 0..nv {
                let fi = obj.free_index[cell[i] as usize];
                if fi == u32::MAX {
                    continue;
                }
                for j in i..nv {
                    let fj = obj.free_index[cell[j] as usize];
                    if fj != u32::MAX {
                        slots[k * nv * nv + i * nv + j] = find(fi.min(fj), fi.max(fj));
                    }
                }
            }
        }
        let mut mirror = Vec::with_capacity(lower_col.len());
        let mut row_start = Vec::with_capacity(nf + 1);
        let mut col = Vec::with_capacity(lower_col.len() + upper_col.len());
        row_start.push(0u32);
        for r in 0..nf {
            let (s, e) = (lower_start[r] as usize, lower_start[r + 1] as usize);
            mirror.extend(lower_col[s..e].iter().map(|&c| find(c, r as u32)));
            col.extend_from_slice(&lower_col[s..e]);
            let (s, e) = (upper_start[r] as usize, upper_start[r + 1] as usize);
            col.extend_from_slice(&upper_col[s..e]);
            row_start.push(col.len() as u32);
        }
        let (row_bounds, phases) = assembly_phases(obj);
        BlockHessian {
            upper: vec![Jacobian::<D>::zeros(); upper_col.len()],
            rows: vec![Jacobian::<D>::zeros(); col.len()],
            upper_start,
            row_start,
            col,
            mirror,
            slots,
            row_bounds,
            phases,
        }
    }

    /// Assembles `f`, its gradient over the free vertices and the Hessian at the current
    /// points. `None` when a cell of the objective is inverted (the blocks and `grad` are then
    /// partial; the next call starts afresh).
    ///
    /// The free vertices are cut into ranges of [`ASSEMBLY_ROWS`] rows, and the cells added
    /// phase by phase (see [`BlockHessian::phases`]): within a phase, groups of cells that
    /// touch disjoint rows of the gradient and of the upper-triangle blocks in parallel, each
    /// group in cell order; `f` sums the groups' parts in order. Every entry is thus summed in
    /// an order fixed by the mesh alone, whatever the number of threads.
    #[inline(never)]
    fn assemble(&mut self, mesh: &Mesh<D>, obj: &Objective, grad: &mut [Point<D>]) -> Option<f64> {
        let BlockHessian {
            upper_start,
            upper: blocks,
            slots,
            row_bounds,
            phases,
            ..
        } = self;
        blocks
            .par_iter_mut()
            .with_min_len(4096)
            .for_each(|b| *b = Jacobian::<D>::zeros());
        grad.fill(Point::<D>::zeros());
        let reference = Reference::<D>::new();
        let new_h = || CellHessian {
            q: 0.0,
            gradient: [Point::<D>::zeros(); 4],
            hessian: [[Jacobian::<D>::zeros(); 4]; 4],
        };
        let mut sum = 0.0;
        for phase in phases.iter() {
            // Split the gradient and the blocks at the groups' boundaries.
            let mut parts = Vec::with_capacity(phase.len());
            {
                let (mut g_rest, mut b_rest) = (&mut grad[..], &mut blocks[..]);
                let (mut g_at, mut b_at) = (0, 0);
                for group in phase {
                    let (r0, r1) = (row_bounds[group.first], row_bounds[group.end]);
                    let (b0, b1) = (upper_start[r0] as usize, upper_start[r1] as usize);
                    let (_, g) = std::mem::take(&mut g_rest).split_at_mut(r0 - g_at);
                    let (g, gr) = g.split_at_mut(r1 - r0);
                    let (_, b) = std::mem::take(&mut b_rest).split_at_mut(b0 - b_at);
                    let (b, br) = b.split_at_mut(b1 - b0);
                    parts.push((g, r0, b, b0, &group.cells));
                    (g_rest, b_rest, g_at, b_at) = (gr, br, r1, b1);
                }
            }
            let sums: Vec<Option<f64>> = parts
                .into_par_iter()
                .map(|(g, r0, b, b0, cells)| {
                    let mut h = new_h();
                    let mut s = 0.0;
                    for &k in cells {
                        s += add_cell(
                            k as usize,
                            slots,
                            &mesh.points,
                            obj,
                            &reference,
                            &mut h,
                            g,
                            r0,
                            b,
                            b0,
                        )?;
                    }
                    Some(s)
                })
                .collect();
            for s in sums {
                sum += s?;
            }
        }
        let inv_n = 1.0 / obj.n as f64;
        grad.par_iter_mut()
            .with_min_len(4096)
            .for_each(|g| *g *= inv_n);
        self.fill_rows(inv_n);
        Some(sum * inv_n)
    }

    /// `rows` from the assembled `upper` blocks, each scaled by `inv_n`: per row, the
    /// transposes of the mirrors below the diagonal, then the row's upper blocks. Rows in
    /// parallel chunks of [`CHUNK`].
    fn fill_rows(&mut self, inv_n: f64) {
        let BlockHessian {
            upper_start,
            upper,
            row_start,
            rows,
            mirror,
            ..
        } = self;
        let nf = row_start.len() - 1;
        let mut parts = Vec::with_capacity(nf.div_ceil(CHUNK));
        let mut rest = &mut rows[..];
        for r0 in (0..nf).step_by(CHUNK) {
            let r1 = (r0 + CHUNK).min(nf);
            let len = (row_start[r1] - row_start[r0]) as usize;
            let (part, tail) = std::mem::take(&mut rest).split_at_mut(len);
            parts.push((r0, r1, part));
            rest = tail;
        }
        let (upper, upper_start, row_start, mirror) =
            (&*upper, &*upper_start, &*row_start, &*mirror);
        parts.into_par_iter().for_each(|(r0, r1, part)| {
            let base = row_start[r0] as usize;
            for r in r0..r1 {
                let (s, e) = (row_start[r] as usize, row_start[r + 1] as usize);
                let (us, ue) = (upper_start[r] as usize, upper_start[r + 1] as usize);
                // The blocks below the diagonal come first; `s - us` of them precede row `r`.
                let nl = (e - s) - (ue - us);
                let (lo, up) = part[s - base..e - base].split_at_mut(nl);
                for (b, &m) in lo.iter_mut().zip(&mirror[s - us..s - us + nl]) {
                    *b = (upper[m as usize] * inv_n).transpose();
                }
                for (b, u) in up.iter_mut().zip(&upper[us..ue]) {
                    *b = u * inv_n;
                }
            }
        });
    }

    /// `y = H x` and `x . y` in one pass: rows in parallel chunks of [`CHUNK`], each row's
    /// blocks summed by increasing column, the dot product summed as [`dot`] sums it (the same
    /// bits).
    #[inline(never)]
    fn apply_dot(&self, x: &[Point<D>], y: &mut [Point<D>]) -> f64 {
        let parts: Vec<f64> = y
            .par_chunks_mut(CHUNK)
            .enumerate()
            .with_min_len(CG_MIN_CHUNKS)
            .map(|(k, yc)| {
                let r0 = k * CHUNK;
                let bounds = self.row_start[r0..=r0 + yc.len()].windows(2);
                for (yr, w) in yc.iter_mut().zip(bounds) {
                    let (s, e) = (w[0] as usize, w[1] as usize);
                    let mut acc = Point::<D>::zeros();
                    for (b, &c) in self.rows[s..e].iter().zip(&self.col[s..e]) {
                        acc += b * x[c as usize];
                    }
                    *yr = acc;
                }
                chunk_dot(&x[r0..r0 + yc.len()], yc)
            })
            .collect();
        parts.into_iter().sum()
    }

    /// The block-diagonal preconditioner: the inverse of each `D x D` diagonal block where it
    /// is positive definite, else the inverse of its absolute diagonal.
    fn preconditioner(&self) -> Vec<Jacobian<D>> {
        // The diagonal block is the first upper block of its row, after the row's lower ones.
        (0..self.row_start.len() - 1)
            .into_par_iter()
            .with_min_len(1024)
            .map(|r| {
                let lower = (self.row_start[r + 1] - self.row_start[r])
                    - (self.upper_start[r + 1] - self.upper_start[r]);
                let b = self.rows[(self.row_start[r] + lower) as usize];
                match b.cholesky() {
                    Some(ch) => ch.inverse(),
                    None => Jacobian::<D>::from_diagonal(&b.diagonal().map(|v| {
                        if v.abs() > 0.0 {
                            1.0 / v.abs()
                        } else {
                            1.0
                        }
                    })),
                }
            })
            .collect()
    }
}

/// Chunks of [`CHUNK`] rows that a conjugate gradient pass hands to one task at least: a chunk
/// is a few microseconds of work, less than waking another thread costs (far less on a loaded
/// machine), so meshes of a few thousand vertices run each pass in place. The sums do not depend
/// on it (they add the chunks in order).
const CG_MIN_CHUNKS: usize = 4;

/// `a . b` over one chunk, in order (from -0.0, as `Sum` for `f64` starts).
#[inline]
fn chunk_dot<const D: usize>(a: &[Point<D>], b: &[Point<D>]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x.dot(y)).sum()
}

/// `a . b`, summed in fixed chunks so it does not depend on the thread count.
fn dot<const D: usize>(a: &[Point<D>], b: &[Point<D>]) -> f64 {
    chunked_sum(a.len(), |r| Some(chunk_dot(&a[r.clone()], &b[r]))).unwrap_or(0.0)
}

/// One conjugate gradient update in one parallel pass over chunks of [`CHUNK`]: `d += alpha p`,
/// `r -= alpha w`, `z = P r`; returns `(r . r, r . z)`, summed as [`dot`] sums them (the same
/// bits as the separate loops).
#[allow(clippy::too_many_arguments)]
fn cg_update<const D: usize>(
    alpha: f64,
    p: &[Point<D>],
    w: &[Point<D>],
    pre: &[Jacobian<D>],
    d: &mut [Point<D>],
    r: &mut [Point<D>],
    z: &mut [Point<D>],
) -> (f64, f64) {
    let parts: Vec<(f64, f64)> = d
        .par_chunks_mut(CHUNK)
        .zip(r.par_chunks_mut(CHUNK))
        .zip(z.par_chunks_mut(CHUNK))
        .enumerate()
        .with_min_len(CG_MIN_CHUNKS)
        .map(|(k, ((dc, rc), zc))| {
            let rows = k * CHUNK..k * CHUNK + dc.len();
            let (p, w, pre) = (&p[rows.clone()], &w[rows.clone()], &pre[rows]);
            // Both sums in row order from -0.0, as `chunk_dot` sums them, in the same loop.
            let (mut rr, mut rz) = (-0.0, -0.0);
            let rows = dc.iter_mut().zip(rc.iter_mut()).zip(zc.iter_mut());
            for (((di, ri), zi), ((pi, wi), b)) in rows.zip(p.iter().zip(w).zip(pre)) {
                *di += pi * alpha;
                *ri -= wi * alpha;
                *zi = b * *ri;
                rr += ri.dot(ri);
                rz += ri.dot(zi);
            }
            (rr, rz)
        })
        .collect();
    (
        parts.iter().map(|p| p.0).sum(),
        parts.iter().map(|p| p.1).sum(),
    )
}

/// Preconditioned conjugate gradients for `H d = -g` from `d = 0`, stopped at `cg_tol |g|`, at
/// the iteration limit, or at a direction of negative curvature (taken if it is the first).
/// Returns the iterations done.
#[inline(never)]
fn cg_solve<const D: usize>(
    h: &BlockHessian<D>,
    g: &[Point<D>],
    d: &mut [Point<D>],
    opts: &NewtonOptions,
) -> usize
where
    Dim<D>: Dimension<D>,
{
    let n = g.len();
    let pre = h.preconditioner();
    let precondition = |r: &[Point<D>], z: &mut [Point<D>]| {
        z.par_iter_mut()
            .with_min_len(CG_MIN_CHUNKS * CHUNK)
            .enumerate()
            .for_each(|(i, zi)| *zi = pre[i] * r[i]);
    };
    d.fill(Point::<D>::zeros());
    let mut r: Vec<Point<D>> = g.iter().map(|v| -v).collect();
    let mut z = vec![Point::<D>::zeros(); n];
    let mut w = vec![Point::<D>::zeros(); n];
    precondition(&r, &mut z);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let mut norm_r = dot(g, g).sqrt();
    let stop = opts.cg_tol * norm_r;
    let mut it = 0;
    while norm_r > stop && it < opts.cg_max_iterations {
        it += 1;
        let curv = h.apply_dot(&p, &mut w);
        if curv <= 0.0 || !curv.is_finite() {
            if it == 1 {
                d.copy_from_slice(&p);
            }
            break;
        }
        let alpha = rz / curv;
        let (rr, rz_new) = cg_update(alpha, &p, &w, &pre, d, &mut r, &mut z);
        norm_r = rr.sqrt();
        let beta = rz_new / rz;
        rz = rz_new;
        p.par_chunks_mut(CHUNK)
            .zip(z.par_chunks(CHUNK))
            .with_min_len(CG_MIN_CHUNKS)
            .for_each(|(pc, zc)| {
                for (pi, zi) in pc.iter_mut().zip(zc) {
                    *pi = zi + *pi * beta;
                }
            });
    }
    it
}

/// Checks that the mesh can be optimized: finite coordinates, no inverted or degenerate cell.
pub(crate) fn check_valid<const D: usize>(mesh: &Mesh<D>, what: &str) -> Result<()>
where
    Dim<D>: Dimension<D>,
{
    if let Some(p) = mesh
        .points
        .iter()
        .position(|p| p.iter().any(|c| !c.is_finite()))
    {
        return Err(QualityError::NonFinitePoint {
            point: p,
            method: what.to_string(),
        }
        .into());
    }
    let bad: Vec<usize> = (0..mesh.n_cells())
        .filter(|&c| mesh.cell_det(c).partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater))
        .collect();
    if let Some(&first) = bad.first() {
        return Err(QualityError::InvertedCells {
            count: bad.len(),
            first,
            method: what.to_string(),
        }
        .into());
    }
    Ok(())
}

/// Moves the free vertices to `x0 + t d`.
fn set_trial<const D: usize>(
    mesh: &mut Mesh<D>,
    free: &[u32],
    x0: &[Point<D>],
    d: &[Point<D>],
    t: f64,
) {
    for (k, &p) in free.iter().enumerate() {
        mesh.points[p as usize] = x0[k] + d[k] * t;
    }
}

/// Armijo backtracking along `d` from `x0` (the current free coordinates, objective `f0`,
/// directional derivative `gd < 0`). Leaves the mesh at the accepted point and returns its `f`,
/// or restores `x0` and returns `None`.
#[inline(never)]
fn line_search<const D: usize>(
    mesh: &mut Mesh<D>,
    obj: &Objective,
    x0: &[Point<D>],
    d: &[Point<D>],
    f0: f64,
    gd: f64,
    opts: &NewtonOptions,
) -> Option<f64>
where
    Dim<D>: Dimension<D>,
{
    let mut t = 1.0;
    while t >= opts.min_step {
        set_trial(mesh, &obj.free, x0, d, t);
        match obj.value(mesh) {
            None => t *= opts.beta_infeasible,
            Some(f) if f <= f0 + opts.sigma * t * gd && f <= f0 => return Some(f),
            Some(_) => t *= opts.beta,
        }
    }
    set_trial(mesh, &obj.free, x0, d, 0.0);
    None
}

/// Minimizes `f = (1/n) sum q^2` over the free vertices by Munson's feasible Newton method.
///
/// The mesh must be valid (finite, no inverted cell); prescribed vertices stay bit-for-bit
/// unchanged; every accepted iterate has no inverted cell and a smaller or equal `f`. A mesh
/// without free vertices is returned unchanged with [`Termination::NothingToDo`].
pub fn feasible_newton<const D: usize>(
    mesh: &mut Mesh<D>,
    opts: &NewtonOptions,
) -> Result<NewtonReport>
where
    Dim<D>: Dimension<D>,
{
    super::on_pool(|| {
        check_valid(mesh, "feasible Newton")?;
        let obj = Objective::new(mesh);
        let nf = obj.free.len();
        // Invariant: check_valid proved every cell positive, so f is defined.
        let f0 = obj.value(mesh).ok_or(QualityError::ObjectiveUndefined)?;
        let mut report = NewtonReport {
            f_before: f0,
            f_after: f0,
            history: vec![f0],
            iterations: 0,
            cg_iterations: 0,
            gradient_steps: 0,
            free_vertices: nf,
            cells: obj.n,
            termination: Termination::NothingToDo,
        };
        if nf == 0 || obj.n == 0 {
            return Ok(report);
        }
        let mut h = BlockHessian::new(&obj);
        let mut g = vec![Point::<D>::zeros(); nf];
        let mut d = vec![Point::<D>::zeros(); nf];
        let mut x0 = vec![Point::<D>::zeros(); nf];
        let mut f = f0;
        report.termination = Termination::IterationLimit;
        while report.iterations < opts.max_iterations {
            let fk = h
                .assemble(mesh, &obj, &mut g)
                .ok_or(QualityError::NewtonInverted)?;
            f = fk;
            let gnorm = dot(&g, &g).sqrt();
            if gnorm < opts.gradient_tol {
                report.termination = Termination::SmallGradient;
                break;
            }
            report.cg_iterations += cg_solve(&h, &g, &mut d, opts);
            for (k, &p) in obj.free.iter().enumerate() {
                x0[k] = mesh.points[p as usize];
            }
            let mut gd = dot(&g, &d);
            let dn = dot(&d, &d).sqrt();
            let mut accepted = None;
            if gd < -1e-12 * gnorm * dn && gd.is_finite() {
                accepted = line_search(mesh, &obj, &x0, &d, f, gd, opts);
            }
            if accepted.is_none() {
                // The scaled gradient: -g / max(1, |g|^2), as Mesquite's fallback.
                let scale = 1.0 / (gnorm * gnorm).max(1.0);
                for (dk, gk) in d.iter_mut().zip(&g) {
                    *dk = -gk * scale;
                }
                gd = -gnorm * gnorm * scale;
                accepted = line_search(mesh, &obj, &x0, &d, f, gd, opts);
                if accepted.is_some() {
                    report.gradient_steps += 1;
                }
            }
            let Some(fnew) = accepted else {
                report.termination = Termination::LineSearchFailed;
                break;
            };
            report.iterations += 1;
            report.history.push(fnew);
            let done = opts.stop.stops(f0, f, fnew, opts.tol);
            f = fnew;
            if done {
                report.termination = Termination::Converged;
                break;
            }
        }
        report.f_after = f;
        Ok(report)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::warp::assembly::tests::jittered_square;

    /// Assembles `f`, the gradient and the blocks of `mesh` on a pool of `threads` threads.
    fn assembled(mesh: &Mesh<2>, threads: usize) -> (f64, Vec<Point<2>>, Vec<Jacobian<2>>) {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let obj = Objective::new(mesh);
            let mut h = BlockHessian::<2>::new(&obj);
            let mut g = vec![Point::<2>::zeros(); obj.free.len()];
            let f = h.assemble(mesh, &obj, &mut g).unwrap();
            (f, g, h.rows)
        })
    }

    #[test]
    fn assembly_does_not_depend_on_the_thread_count() {
        // 78^2 free vertices: several assembly ranges and cells across their boundaries.
        let mesh = jittered_square(80, 0.3, 7);
        let obj = Objective::new(&mesh);
        let h = BlockHessian::<2>::new(&obj);
        assert!(h.row_bounds.len() > 3);
        assert!(!h.phases[1].is_empty());
        let one = assembled(&mesh, 1);
        for threads in [2, 3, 8] {
            let other = assembled(&mesh, threads);
            assert_eq!(one.0.to_bits(), other.0.to_bits(), "{threads} threads");
            assert!(one.1 == other.1, "gradient, {threads} threads");
            assert!(one.2 == other.2, "Hessian, {threads} threads");
        }
        let newton = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut m = mesh.clone();
            let r = pool.install(|| feasible_newton(&mut m, &NewtonOptions::default()));
            (r.unwrap().history, m.points)
        };
        let (h1, p1) = newton(1);
        let (h3, p3) = newton(3);
        assert_eq!(
            h1.iter().map(|f| f.to_bits()).collect::<Vec<_>>(),
            h3.iter().map(|f| f.to_bits()).collect::<Vec<_>>()
        );
        assert!(p1 == p3);
    }

    #[test]
    fn each_stopping_rule_stops_at_its_first_satisfied_step() {
        let mesh = jittered_square(30, 0.3, 5);
        for (stop, tol) in [
            (StoppingRule::Relative, 1e-6),
            (StoppingRule::SuccessiveImprovement, 1e-4),
            (StoppingRule::SuccessiveImprovement, 1e-6),
        ] {
            let mut m = mesh.clone();
            let opts = NewtonOptions {
                tol,
                stop,
                ..NewtonOptions::default()
            };
            let r = feasible_newton(&mut m, &opts).unwrap();
            assert_eq!(r.termination, Termination::Converged, "{stop:?} {tol}");
            let h = &r.history;
            let k = h.len() - 1;
            assert_eq!(k, r.iterations);
            assert!(stop.stops(h[0], h[k - 1], h[k], tol));
            for i in 1..k {
                assert!(!stop.stops(h[0], h[i - 1], h[i], tol), "{stop:?} at {i}");
            }
        }
    }

    #[test]
    fn assembler_is_reusable_after_an_inverted_cell() {
        let mut mesh = jittered_square(12, 0.2, 3);
        let obj = Objective::new(&mesh);
        let mut h = BlockHessian::<2>::new(&obj);
        let mut g = vec![Point::<2>::zeros(); obj.free.len()];
        let f0 = h.assemble(&mesh, &obj, &mut g).unwrap();
        let (g0, u0, r0) = (g.clone(), h.upper.clone(), h.rows.clone());
        // Throw a free vertex far out: some of its cells invert.
        let p = obj.free[obj.free.len() / 2] as usize;
        let saved = mesh.points[p];
        mesh.points[p] += Point::<2>::new(5.0, 5.0);
        assert!(h.assemble(&mesh, &obj, &mut g).is_none());
        mesh.points[p] = saved;
        let f1 = h.assemble(&mesh, &obj, &mut g).unwrap();
        assert_eq!(f0.to_bits(), f1.to_bits());
        assert!(g == g0 && h.upper == u0 && h.rows == r0);
    }
}
