//! The interior solve of eq. (5), `A_I X_I = B`, behind one interface ([`LinearSolver`]) with
//! two back ends:
//!
//! - [`DirectSolver`]: faer's sparse Cholesky with an approximate-minimum-degree ordering; the
//!   symbolic factorization is computed once per pattern and every [`LinearSolver::update`] is
//!   a numeric refactorization only;
//! - [`PcgSolver`]: Jacobi-preconditioned conjugate gradients on all right-hand sides at once
//!   (one pass over the matrix per iteration for all of them), started from zero, rows in
//!   parallel.
//!
//! Right-hand sides are stored interleaved: entry `j * k + c` is row `j` of column `c`.

use super::assembly::CsrMatrix;
use super::WarpError;
use crate::Result;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};
use rayon::prelude::*;

/// Which back end solves `A_I X_I = B`: the scenario's `[warp.solver] backend` and
/// `warp --solver`.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Backend {
    /// Direct in 2D and for small 3D systems, iterative for large 3D ones (3D Cholesky fills
    /// in badly).
    #[default]
    Auto,
    /// Sparse Cholesky ([`DirectSolver`]).
    Direct,
    /// Preconditioned conjugate gradients ([`PcgSolver`]).
    Iterative,
}

/// Settings of the interior solve (the scenario's `[warp.solver]`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverOptions {
    /// The back end.
    pub backend: Backend,
    /// Conjugate gradients stop when `|r_c| <= rtol * scale_c` for every column `c`, where
    /// `scale_c` is given with each solve (see [`LinearSolver::solve`]).
    pub rtol: f64,
    /// Conjugate gradients give up after this many iterations.
    pub max_iterations: usize,
    /// With [`Backend::Auto`], 3D systems with more free vertices than this use conjugate
    /// gradients.
    pub direct_limit_3d: usize,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            backend: Backend::Auto,
            rtol: 1e-10,
            max_iterations: 20_000,
            direct_limit_3d: 30_000,
        }
    }
}

/// What one solve did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SolveInfo {
    /// Conjugate-gradient iterations (0 for the direct solver).
    pub iterations: usize,
    /// The largest `|r_c| / scale_c` reached (0 for the direct solver).
    pub residual: f64,
}

/// A solver for `A_I X = B` with a fixed sparsity pattern and changing values.
pub trait LinearSolver: Send {
    /// The back end's name, for reports.
    fn name(&self) -> &'static str;
    /// Takes new values of `A_I` (same pattern as at construction): numeric factorization or
    /// preconditioner set-up.
    fn update(&mut self, ai: &CsrMatrix) -> Result<()>;
    /// Solves `A_I X = B` for `k` interleaved columns, overwriting `b` with `X`; `scale[c]` is
    /// the reference for the residual tolerance of column `c` (the norm of the right-hand side
    /// when 0). `ai` must be the matrix last passed to [`LinearSolver::update`].
    fn solve(
        &mut self,
        ai: &CsrMatrix,
        b: &mut [f64],
        k: usize,
        scale: &[f64],
    ) -> Result<SolveInfo>;
}

/// Creates the back end chosen by `opts` for a `dim`-dimensional mesh and runs its first
/// [`LinearSolver::update`] on `ai`.
pub fn make_solver(
    ai: &CsrMatrix,
    dim: usize,
    opts: &SolverOptions,
) -> Result<Box<dyn LinearSolver>> {
    let backend = match opts.backend {
        Backend::Auto if dim == 3 && ai.n_rows > opts.direct_limit_3d => Backend::Iterative,
        Backend::Auto => Backend::Direct,
        b => b,
    };
    let mut s: Box<dyn LinearSolver> = match backend {
        Backend::Iterative => Box::new(PcgSolver::new(opts.rtol, opts.max_iterations)),
        _ => Box::new(DirectSolver::new(ai)?),
    };
    s.update(ai)?;
    Ok(s)
}

/// Sparse Cholesky `A_I = L L^T` (faer, AMD ordering, sequential: on few cores faer's parallel
/// factorization was measured slower).
pub struct DirectSolver {
    symbolic: SymbolicCholesky<u32>,
    l_values: Vec<f64>,
    factored: bool,
}

impl std::fmt::Debug for DirectSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DirectSolver")
            .field("n", &self.symbolic.nrows())
            .field("factor_entries", &self.l_values.len())
            .finish()
    }
}

fn symbolic_view(a: &CsrMatrix) -> SymbolicSparseColMatRef<'_, u32> {
    // A symmetric CSR matrix is its own CSC transpose; rows are sorted and in range by
    // construction (checked here once more by faer).
    SymbolicSparseColMatRef::new_checked(a.n_rows, a.n_cols, &a.row_ptr, None, &a.col_idx)
}

impl DirectSolver {
    /// The symbolic factorization (ordering and structure of `L`) of `ai`'s pattern.
    pub fn new(ai: &CsrMatrix) -> Result<Self> {
        let symbolic = factorize_symbolic_cholesky(
            symbolic_view(ai),
            Side::Lower,
            SymmetricOrdering::Amd,
            Default::default(),
        )
        .map_err(|e| WarpError::SymbolicCholesky {
            message: format!("{e:?}"),
        })?;
        Ok(DirectSolver {
            symbolic,
            l_values: Vec::new(),
            factored: false,
        })
    }

    /// Number of stored entries of the factor `L`.
    pub fn factor_entries(&self) -> usize {
        self.symbolic.len_val()
    }
}

impl LinearSolver for DirectSolver {
    fn name(&self) -> &'static str {
        "direct (sparse Cholesky)"
    }

    fn update(&mut self, ai: &CsrMatrix) -> Result<()> {
        let par = Par::Seq;
        self.l_values.resize(self.symbolic.len_val(), 0.0);
        let req = self
            .symbolic
            .factorize_numeric_llt_scratch::<f64>(par, Default::default());
        let mut buf = MemBuffer::try_new(req).map_err(|_| WarpError::FactorizationMemory)?;
        let a = SparseColMatRef::new(symbolic_view(ai), &ai.values);
        self.factored = false;
        self.symbolic
            .factorize_numeric_llt::<f64>(
                &mut self.l_values,
                a,
                Side::Lower,
                Default::default(),
                par,
                MemStack::new(&mut buf),
                Default::default(),
            )
            .map_err(|e| WarpError::NotPositiveDefinite {
                message: format!("{e:?}"),
            })?;
        self.factored = true;
        Ok(())
    }

    fn solve(
        &mut self,
        ai: &CsrMatrix,
        b: &mut [f64],
        k: usize,
        _scale: &[f64],
    ) -> Result<SolveInfo> {
        let n = ai.n_rows;
        if !self.factored {
            return Err(WarpError::NotFactored.into());
        }
        let mut cm = vec![0.0; n * k];
        for j in 0..n {
            for c in 0..k {
                cm[c * n + j] = b[j * k + c];
            }
        }
        let par = Par::Seq;
        let mut buf = MemBuffer::try_new(self.symbolic.solve_in_place_scratch::<f64>(k, par))
            .map_err(|_| WarpError::SolveMemory)?;
        let rhs = MatMut::from_column_major_slice_mut(&mut cm, n, k);
        LltRef::new(&self.symbolic, &self.l_values).solve_in_place_with_conj(
            Conj::No,
            rhs,
            par,
            MemStack::new(&mut buf),
        );
        for j in 0..n {
            for c in 0..k {
                b[j * k + c] = cm[c * n + j];
            }
        }
        Ok(SolveInfo::default())
    }
}

/// Jacobi-preconditioned conjugate gradients, all columns at once, from a zero start.
#[derive(Debug, Clone)]
pub struct PcgSolver {
    rtol: f64,
    max_iterations: usize,
    inv_diag: Vec<f64>,
}

impl PcgSolver {
    /// A solver stopping at `|r| <= rtol * scale` or failing after `max_iterations`.
    pub fn new(rtol: f64, max_iterations: usize) -> Self {
        PcgSolver {
            rtol,
            max_iterations,
            inv_diag: Vec::new(),
        }
    }

    fn run<const K: usize>(
        &self,
        ai: &CsrMatrix,
        b: &mut [f64],
        scale: &[f64],
    ) -> Result<SolveInfo> {
        let n = ai.n_rows;
        let dinv = &self.inv_diag;
        // r = b, x = 0, z = M^-1 r, p = z.
        let mut r = b.to_vec();
        let mut x = vec![0.0; n * K];
        let mut p = vec![0.0; n * K];
        let mut q = vec![0.0; n * K];
        let (rr0, mut rz) = precondition_start::<K>(&mut p, &r, dinv);
        let mut cols = Columns::<K>::new(&rr0, scale, self.rtol);
        let mut it = 0;
        while cols.active.iter().any(|&a| a) {
            if it >= self.max_iterations {
                return Err(WarpError::NotConverged {
                    iterations: self.max_iterations,
                    residual: cols.worst(),
                    tolerance: self.rtol,
                }
                .into());
            }
            it += 1;
            ai.mul_interleaved(&p, &mut q, K);
            let pq = column_dots::<K>(&p, &q);
            let mut alpha = [0.0; K];
            for c in 0..K {
                if cols.active[c] {
                    if pq[c].is_nan() || pq[c] <= 0.0 {
                        return Err(WarpError::Breakdown.into());
                    }
                    alpha[c] = rz[c] / pq[c];
                }
            }
            let (rr, rz_new) = advance::<K>(&mut x, &mut r, &p, &mut q, dinv, &alpha);
            let mut beta = [0.0; K];
            for c in 0..K {
                if cols.active[c] {
                    cols.last_rel[c] = rr[c].sqrt() / cols.ref_norm[c];
                    if rr[c].sqrt() <= cols.tol[c] {
                        cols.active[c] = false;
                    }
                    beta[c] = rz_new[c] / rz[c];
                    rz[c] = rz_new[c];
                }
            }
            new_directions::<K>(&mut p, &q, &cols.active, &beta);
        }
        b.copy_from_slice(&x);
        Ok(SolveInfo {
            iterations: it,
            residual: cols.worst(),
        })
    }
}

// Rows per chunk of the parallel loops of conjugate gradients. The dot products are summed
// chunk by chunk and the chunks' sums added in order (not by rayon's `reduce`, whose tree
// follows the work splitting), so the iterates do not depend on the thread count.
const CH: usize = 2048;

/// Componentwise sum of two column arrays.
fn add<const K: usize>(a: [f64; K], b: [f64; K]) -> [f64; K] {
    std::array::from_fn(|c| a[c] + b[c])
}

/// Sums the chunks' pairs of column arrays in chunk order.
fn add_pairs<const K: usize>(parts: Vec<([f64; K], [f64; K])>) -> ([f64; K], [f64; K]) {
    parts
        .into_iter()
        .fold(([0.0; K], [0.0; K]), |a, b| (add(a.0, b.0), add(a.1, b.1)))
}

/// `p = M^-1 r`; returns `r.r` and `r.z` per column.
fn precondition_start<const K: usize>(
    p: &mut [f64],
    r: &[f64],
    dinv: &[f64],
) -> ([f64; K], [f64; K]) {
    let parts = p
        .par_chunks_mut(CH * K)
        .zip(r.par_chunks(CH * K))
        .enumerate()
        .map(|(ch, (ps, rs))| {
            let mut rr = [0.0; K];
            let mut rz = [0.0; K];
            for (i, (pi, ri)) in ps.chunks_exact_mut(K).zip(rs.chunks_exact(K)).enumerate() {
                let d = dinv[ch * CH + i];
                for c in 0..K {
                    pi[c] = ri[c] * d;
                    rr[c] += ri[c] * ri[c];
                    rz[c] += ri[c] * pi[c];
                }
            }
            (rr, rz)
        })
        .collect::<Vec<_>>();
    add_pairs(parts)
}

/// `p.q` per column.
fn column_dots<const K: usize>(p: &[f64], q: &[f64]) -> [f64; K] {
    p.par_chunks(CH * K)
        .zip(q.par_chunks(CH * K))
        .map(|(ps, qs)| {
            let mut s = [0.0; K];
            for (pi, qi) in ps.chunks_exact(K).zip(qs.chunks_exact(K)) {
                for c in 0..K {
                    s[c] += pi[c] * qi[c];
                }
            }
            s
        })
        .collect::<Vec<_>>()
        .into_iter()
        .fold([0.0; K], add)
}

/// `x += alpha p; r -= alpha q; z = M^-1 r` (stored in `q`); returns the new `r.r` and `r.z`
/// per column.
fn advance<const K: usize>(
    x: &mut [f64],
    r: &mut [f64],
    p: &[f64],
    q: &mut [f64],
    dinv: &[f64],
    alpha: &[f64; K],
) -> ([f64; K], [f64; K]) {
    let parts = x
        .par_chunks_mut(CH * K)
        .zip(r.par_chunks_mut(CH * K))
        .zip(p.par_chunks(CH * K).zip(q.par_chunks_mut(CH * K)))
        .enumerate()
        .map(|(ch, ((xs, rs), (ps, qs)))| {
            let mut rr = [0.0; K];
            let mut rz = [0.0; K];
            for i in 0..xs.len() / K {
                let d = dinv[ch * CH + i];
                for c in 0..K {
                    let o = i * K + c;
                    xs[o] += alpha[c] * ps[o];
                    rs[o] -= alpha[c] * qs[o];
                    let z = rs[o] * d;
                    qs[o] = z;
                    rr[c] += rs[o] * rs[o];
                    rz[c] += rs[o] * z;
                }
            }
            (rr, rz)
        })
        .collect::<Vec<_>>();
    add_pairs(parts)
}

/// `p = z + beta p` for the active columns; finished columns get `p = 0` so that their `x` no
/// longer moves.
fn new_directions<const K: usize>(p: &mut [f64], z: &[f64], active: &[bool; K], beta: &[f64; K]) {
    p.par_chunks_mut(CH * K)
        .zip(z.par_chunks(CH * K))
        .for_each(|(ps, zs)| {
            for (pi, zi) in ps.chunks_exact_mut(K).zip(zs.chunks_exact(K)) {
                for c in 0..K {
                    pi[c] = if active[c] {
                        zi[c] + beta[c] * pi[c]
                    } else {
                        0.0
                    };
                }
            }
        });
}

/// The stopping state of each column of a conjugate-gradient solve.
struct Columns<const K: usize> {
    /// The absolute tolerance `rtol * ref_norm`.
    tol: [f64; K],
    /// Still iterating.
    active: [bool; K],
    /// The residual's reference norm (the given scale, or the norm of the right-hand side).
    ref_norm: [f64; K],
    /// The last relative residual.
    last_rel: [f64; K],
}

impl<const K: usize> Columns<K> {
    /// The columns at the start, from `r.r` of the right-hand sides.
    fn new(rr0: &[f64; K], scale: &[f64], rtol: f64) -> Self {
        let mut cols = Columns {
            tol: [0.0; K],
            active: [false; K],
            ref_norm: [0.0; K],
            last_rel: [0.0; K],
        };
        for c in 0..K {
            let s = if scale[c] > 0.0 {
                scale[c]
            } else {
                rr0[c].sqrt()
            };
            cols.ref_norm[c] = s;
            cols.tol[c] = rtol * s;
            cols.active[c] = s > 0.0 && rr0[c].sqrt() > cols.tol[c];
            cols.last_rel[c] = if s > 0.0 { rr0[c].sqrt() / s } else { 0.0 };
        }
        cols
    }

    /// The largest relative residual.
    fn worst(&self) -> f64 {
        self.last_rel.iter().cloned().fold(0.0, f64::max)
    }
}

impl LinearSolver for PcgSolver {
    fn name(&self) -> &'static str {
        "iterative (Jacobi-preconditioned conjugate gradients)"
    }

    fn update(&mut self, ai: &CsrMatrix) -> Result<()> {
        let d = ai.diagonal();
        if let Some(i) = d.iter().position(|&v| v.is_nan() || v <= 0.0) {
            return Err(WarpError::NonPositiveDiagonal { vertex: i }.into());
        }
        self.inv_diag = d.iter().map(|v| 1.0 / v).collect();
        Ok(())
    }

    fn solve(
        &mut self,
        ai: &CsrMatrix,
        b: &mut [f64],
        k: usize,
        scale: &[f64],
    ) -> Result<SolveInfo> {
        if self.inv_diag.len() != ai.n_rows {
            return Err(WarpError::NoPreconditioner.into());
        }
        match k {
            1 => self.run::<1>(ai, b, scale),
            2 => self.run::<2>(ai, b, scale),
            3 => self.run::<3>(ai, b, scale),
            _ => {
                let n = ai.n_rows;
                let mut info = SolveInfo::default();
                for c in 0..k {
                    let mut col: Vec<f64> = (0..n).map(|j| b[j * k + c]).collect();
                    let i = self.run::<1>(ai, &mut col, &scale[c..c + 1])?;
                    info.iterations = info.iterations.max(i.iterations);
                    info.residual = info.residual.max(i.residual);
                    for j in 0..n {
                        b[j * k + c] = col[j];
                    }
                }
                Ok(info)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::assembly::tests::{jittered_cube, jittered_square};
    use super::super::assembly::{Partition, Stiffness};
    use super::*;

    fn residual(a: &CsrMatrix, x: &[f64], b: &[f64], k: usize) -> f64 {
        let mut y = vec![0.0; x.len()];
        a.mul_interleaved(x, &mut y, k);
        let num: f64 = y.iter().zip(b).map(|(u, v)| (u - v) * (u - v)).sum();
        let den: f64 = b.iter().map(|v| v * v).sum();
        (num / den).sqrt()
    }

    #[test]
    fn both_back_ends_solve_and_agree() {
        let m2 = jittered_square(30, 0.3, 5);
        let m3 = jittered_cube(9, 0.25, 6);
        let systems = [
            Stiffness::new(&m2, &Partition::of_mesh(&m2)).unwrap().ai,
            Stiffness::new(&m3, &Partition::of_mesh(&m3)).unwrap().ai,
        ];
        for (ai, k) in systems.iter().zip([2usize, 3]) {
            let n = ai.n_rows;
            let b: Vec<f64> = (0..n * k).map(|i| ((i * 7919) % 13) as f64 - 6.0).collect();
            let opts = SolverOptions {
                rtol: 1e-13,
                ..Default::default()
            };
            let mut xs = Vec::new();
            for backend in [Backend::Direct, Backend::Iterative] {
                let mut s = make_solver(ai, 3, &SolverOptions { backend, ..opts }).unwrap();
                let mut x = b.clone();
                let info = s.solve(ai, &mut x, k, &vec![0.0; k]).unwrap();
                assert!(residual(ai, &x, &b, k) < 1e-12, "{}", s.name());
                if backend == Backend::Iterative {
                    assert!(info.iterations > 0 && info.residual <= 1e-13);
                }
                xs.push(x);
            }
            let diff: f64 = xs[0].iter().zip(&xs[1]).map(|(u, v)| (u - v).powi(2)).sum();
            let norm: f64 = xs[0].iter().map(|v| v * v).sum();
            assert!((diff / norm).sqrt() < 1e-10);
        }
    }

    #[test]
    fn refactorization_uses_new_values() {
        let m = jittered_square(12, 0.3, 9);
        let mut st = Stiffness::new(&m, &Partition::of_mesh(&m)).unwrap();
        let mut s = DirectSolver::new(&st.ai).unwrap();
        s.update(&st.ai).unwrap();
        let n = st.ai.n_rows;
        let b = vec![1.0; n];
        let mut x1 = b.clone();
        s.solve(&st.ai, &mut x1, 1, &[0.0]).unwrap();
        // Doubling A halves the solution, only if the refactorization sees the new values.
        for v in &mut st.ai.values {
            *v *= 2.0;
        }
        s.update(&st.ai).unwrap();
        let mut x2 = b.clone();
        s.solve(&st.ai, &mut x2, 1, &[0.0]).unwrap();
        for (u, v) in x1.iter().zip(&x2) {
            assert!((u - 2.0 * v).abs() < 1e-12 * u.abs().max(1.0));
        }
    }

    #[test]
    fn cg_reports_non_convergence() {
        let m = jittered_square(20, 0.3, 4);
        let ai = Stiffness::new(&m, &Partition::of_mesh(&m)).unwrap().ai;
        let mut s = PcgSolver::new(1e-14, 3);
        s.update(&ai).unwrap();
        let mut b = vec![1.0; ai.n_rows];
        let e = s.solve(&ai, &mut b, 1, &[0.0]).unwrap_err();
        assert!(e.to_string().contains("did not converge in 3"), "{e}");
        assert_eq!(e.exit_code(), 1);
    }
}
