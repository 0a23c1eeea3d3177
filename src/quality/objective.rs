//! The objective of the paper's eq. (6): `f(x) = (1/n) sum_i q_i(x)^2`, the mean square of the
//! inverse mean ratio (Mesquite's `LPtoPTemplate(p = 2)` on `IdealWeightInverseMeanRatio`), with
//! its analytic gradient and Hessian.
//!
//! Per cell, with `T = A W^-1 = X M` (`X` the `D x (D+1)` corner coordinates, `M = E W^-1`,
//! `E = [-1; I]`), `d = det T`, `n = |T|_F^2`, `s = 2/D`, `G = T^-T`, `u_i = T m_i`, `g_i = G m_i`
//! (`m_i` row `i` of `M`):
//!
//! * `dq/dx_ia = d^-s / D (2 u_ia - s n g_ia)`,
//! * `d2q/dx_ia dx_jb = d^-s / D [2 d_ab m_i.m_j - 2s (u_ia g_jb + g_ia u_jb)
//!   + s^2 n g_ia g_jb + s n g_ib g_ja]`,
//!
//! and for `q^2`: gradient `2 q dq`, Hessian `2 dq dq^T + 2 q d2q`, a `(D+1)D x (D+1)D` block
//! stored as `(D+1) x (D+1)` blocks of `D x D`.

use crate::geometry::{jacobian, Dim, Dimension, Jacobian, Mesh, Point};
use rayon::prelude::*;

/// `q^2` of one valid cell with its gradient and Hessian with respect to the corners.
#[derive(Debug, Clone, Copy)]
pub struct CellHessian<const D: usize> {
    /// The inverse mean ratio `q` (not squared).
    pub q: f64,
    /// Gradient of `q^2` at each corner (first `D + 1` entries).
    pub gradient: [Point<D>; 4],
    /// Hessian of `q^2`: block `(i, j)` is `d2(q^2) / dx_i dx_j` (first `D + 1` of each).
    pub hessian: [[Jacobian<D>; 4]; 4],
}

/// The rows `m_i` of `M = E W^-1`: `T = sum_i x_i m_i^T`.
#[inline]
fn reference_rows<const D: usize>() -> [Point<D>; 4]
where
    Dim<D>: Dimension<D>,
{
    let winv = <Dim<D>>::reference_inverse();
    let mut m = [Point::<D>::zeros(); 4];
    for k in 0..D {
        m[k + 1] = winv.row(k).transpose();
        m[0] -= m[k + 1];
    }
    m
}

/// `d^(-2/D)` for `d > 0`, without the general `powf`.
#[inline]
fn det_scale<const D: usize>(d: f64) -> f64
where
    Dim<D>: Dimension<D>,
{
    <Dim<D>>::det_scale(d)
}

/// `q^2` of the simplex with corners `x`, or `None` when `det A <= 0`.
#[inline]
pub fn cell_q2<const D: usize>(x: &[Point<D>]) -> Option<f64>
where
    Dim<D>: Dimension<D>,
{
    let t = jacobian(x) * <Dim<D>>::reference_inverse();
    let d = <Dim<D>>::det(&t);
    if d <= 0.0 {
        return None;
    }
    let q = t.norm_squared() * det_scale::<D>(d) / D as f64;
    q.is_finite().then_some(q * q)
}

/// `q^2`, its gradient and Hessian for the simplex with corners `x`; `None` when `det A <= 0`.
pub fn cell_q2_hessian<const D: usize>(x: &[Point<D>]) -> Option<CellHessian<D>>
where
    Dim<D>: Dimension<D>,
{
    let mut h = CellHessian {
        q: 0.0,
        gradient: [Point::<D>::zeros(); 4],
        hessian: [[Jacobian::<D>::zeros(); 4]; 4],
    };
    if !cell_q2_hessian_into(x, [true; 4], &Reference::new(), &mut h) {
        return None;
    }
    for i in 0..=D {
        for j in 0..i {
            h.hessian[i][j] = h.hessian[j][i].transpose();
        }
    }
    Some(h)
}

/// Constants of the Hessian kernel: the rows `m_i` of `M = E W^-1` and `W^-1` itself.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Reference<const D: usize> {
    winv: Jacobian<D>,
    mm: [[f64; 4]; 4],
}

impl<const D: usize> Reference<D>
where
    Dim<D>: Dimension<D>,
{
    pub(crate) fn new() -> Self {
        let m = reference_rows::<D>();
        let mut mm = [[0.0; 4]; 4];
        for i in 0..=D {
            for j in 0..=D {
                mm[i][j] = m[i].dot(&m[j]);
            }
        }
        Reference {
            winv: <Dim<D>>::reference_inverse(),
            mm,
        }
    }
}

/// The kernel of [`cell_q2_hessian`], writing into `out`: the gradient at every corner and the
/// Hessian blocks `(i, j)`, `i <= j`, of the corners flagged in `free` only (the others are left
/// as they were). Returns `false` when `det A <= 0`.
///
/// Expanding `2 dq dq^T + 2 q d2q` with `dq_i = c (2 u_i - s n g_i)`, `c = d^-s / D`:
/// `H_ij = u_i a_j^T + g_i b_j^T + e g_j g_i^T + 4 n c^2 (m_i.m_j) I`, `a = 8c^2 (u - s n g)`,
/// `b = 4 s n c^2 (s n g - 2 u)`, `e = 2 s n^2 c^2`.
#[inline]
pub(crate) fn cell_q2_hessian_into<const D: usize>(
    x: &[Point<D>],
    free: [bool; 4],
    r: &Reference<D>,
    out: &mut CellHessian<D>,
) -> bool
where
    Dim<D>: Dimension<D>,
{
    let a_mat = jacobian(x);
    let t = a_mat * r.winv;
    let d = <Dim<D>>::det(&t);
    if d <= 0.0 {
        return false;
    }
    let dd = D as f64;
    let s = 2.0 / dd;
    let n = t.norm_squared();
    let c = det_scale::<D>(d) / dd;
    let q = n * c;
    if !q.is_finite() {
        return false;
    }
    out.q = q;
    // Rows i >= 1 of M are the rows of W^-1, so u_i = T m_i are the columns of T W^-T, and
    // likewise g_i; u_0 = -sum u_i.
    let g_mat = <Dim<D>>::cofactor(&t) / d;
    let tw = t * r.winv.transpose();
    let gw = g_mat * r.winv.transpose();
    let mut u = [Point::<D>::zeros(); 4];
    let mut g = [Point::<D>::zeros(); 4];
    for i in 0..D {
        u[i + 1] = tw.column(i).into_owned();
        g[i + 1] = gw.column(i).into_owned();
        u[0] -= u[i + 1];
        g[0] -= g[i + 1];
    }
    let c2 = c * c;
    let sn = s * n;
    let mut av = [Point::<D>::zeros(); 4];
    let mut bv = [Point::<D>::zeros(); 4];
    let mut ev = [Point::<D>::zeros(); 4];
    for i in 0..=D {
        out.gradient[i] = (u[i] * 2.0 - g[i] * sn) * (2.0 * q * c);
        av[i] = (u[i] - g[i] * sn) * (8.0 * c2);
        bv[i] = (g[i] * sn - u[i] * 2.0) * (4.0 * sn * c2);
        ev[i] = g[i] * (2.0 * sn * n * c2);
    }
    let id = 4.0 * n * c2;
    for i in 0..=D {
        if !free[i] {
            continue;
        }
        for j in i..=D {
            if !free[j] {
                continue;
            }
            let mut h =
                u[i] * av[j].transpose() + g[i] * bv[j].transpose() + g[j] * ev[i].transpose();
            let diag = id * r.mm[i][j];
            for a in 0..D {
                h[(a, a)] += diag;
            }
            out.hessian[i][j] = h;
        }
    }
    true
}

/// Which vertices move and which cells enter the objective: the cells with at least one free
/// (not prescribed) vertex, as Mesquite does, or every cell (the paper's eq. (6) read literally).
#[derive(Debug, Clone)]
pub struct Objective {
    /// Index of each point among the free vertices, `u32::MAX` for a prescribed one.
    pub free_index: Vec<u32>,
    /// The free points, in a breadth-first (Cuthill-McKee) order that keeps neighbours close in
    /// memory.
    pub free: Vec<u32>,
    /// The cells in the objective.
    pub cells: Vec<u32>,
    /// The `n` of `(1/n) sum q^2`.
    pub n: usize,
    /// The connectivity of `cells`, copied in their order (stride `D + 1`) for locality.
    conn: Vec<u32>,
    /// `D + 1`.
    nv: usize,
}

impl Objective {
    /// The objective of a mesh over the cells with a free vertex (Mesquite's convention).
    pub fn new<const D: usize>(mesh: &Mesh<D>) -> Self
    where
        Dim<D>: Dimension<D>,
    {
        let np = mesh.n_points();
        let is_free: Vec<bool> = (0..np).map(|p| !mesh.is_prescribed(p)).collect();
        let mut cells: Vec<u32> = (0..mesh.n_cells())
            .filter(|&c| mesh.cell(c).iter().any(|&v| is_free[v as usize]))
            .map(|c| c as u32)
            .collect();
        let free = breadth_first_order(mesh, &cells, &is_free);
        let mut free_index = vec![u32::MAX; np];
        for (k, &p) in free.iter().enumerate() {
            free_index[p as usize] = k as u32;
        }
        // Cells in the order of their first free vertex, so that assembly walks the Hessian
        // rows nearly in order.
        cells.sort_by_key(|&c| {
            mesh.cell(c as usize)
                .iter()
                .map(|&v| free_index[v as usize])
                .min()
                .unwrap_or(u32::MAX)
        });
        let n = cells.len();
        let conn = cells
            .iter()
            .flat_map(|&c| mesh.cell(c as usize).iter().copied())
            .collect();
        Objective {
            free_index,
            free,
            cells,
            n,
            conn,
            nv: D + 1,
        }
    }

    /// The point indices of the `k`-th objective cell.
    #[inline]
    pub fn cell(&self, k: usize) -> &[u32] {
        &self.conn[k * self.nv..(k + 1) * self.nv]
    }

    /// The corners of the `k`-th objective cell (first `D + 1` entries).
    #[inline]
    pub fn corners<const D: usize>(&self, k: usize, points: &[Point<D>]) -> [Point<D>; 4] {
        let mut x = [Point::<D>::zeros(); 4];
        for (i, &v) in self.cell(k).iter().enumerate() {
            x[i] = points[v as usize];
        }
        x
    }

    /// `f = (1/n) sum q^2` over the objective's cells, `None` when one of them is inverted or
    /// degenerate (the point is infeasible).
    pub fn value<const D: usize>(&self, mesh: &Mesh<D>) -> Option<f64>
    where
        Dim<D>: Dimension<D>,
    {
        if self.n == 0 {
            return Some(0.0);
        }
        let sum = chunked_sum(self.cells.len(), |r| {
            let mut s = 0.0;
            for k in r {
                let x = self.corners(k, &mesh.points);
                s += cell_q2(&x[..D + 1])?;
            }
            Some(s)
        })?;
        let f = sum / self.n as f64;
        f.is_finite().then_some(f)
    }
}

/// The free vertices in Cuthill-McKee order: breadth first through the cells, each component
/// started at its lowest-degree vertex, neighbours visited by increasing degree.
fn breadth_first_order<const D: usize>(mesh: &Mesh<D>, cells: &[u32], is_free: &[bool]) -> Vec<u32>
where
    Dim<D>: Dimension<D>,
{
    let np = mesh.n_points();
    let mut start = vec![0u32; np + 1];
    for &c in cells {
        for &v in mesh.cell(c as usize) {
            start[v as usize + 1] += 1;
        }
    }
    for p in 0..np {
        start[p + 1] += start[p];
    }
    let mut fill = start.clone();
    let mut adj_cells = vec![0u32; start[np] as usize];
    for &c in cells {
        for &v in mesh.cell(c as usize) {
            adj_cells[fill[v as usize] as usize] = c;
            fill[v as usize] += 1;
        }
    }
    let degree = |p: usize| start[p + 1] - start[p];
    let mut seeds: Vec<u32> = (0..np as u32).filter(|&p| is_free[p as usize]).collect();
    seeds.sort_by_key(|&p| (degree(p as usize), p));
    let mut seen = vec![false; np];
    let mut order = Vec::with_capacity(seeds.len());
    let mut nbrs = Vec::new();
    for &s in &seeds {
        if seen[s as usize] {
            continue;
        }
        seen[s as usize] = true;
        let mut head = order.len();
        order.push(s);
        while head < order.len() {
            let p = order[head] as usize;
            head += 1;
            nbrs.clear();
            for &c in &adj_cells[start[p] as usize..start[p + 1] as usize] {
                for &v in mesh.cell(c as usize) {
                    if is_free[v as usize] && !seen[v as usize] {
                        seen[v as usize] = true;
                        nbrs.push(v);
                    }
                }
            }
            nbrs.sort_by_key(|&v| (degree(v as usize), v));
            order.extend_from_slice(&nbrs);
        }
    }
    order
}

/// Chunk length of the parallel reductions: fixed, so sums are the same for any thread count.
pub(crate) const CHUNK: usize = 2048;

/// `sum f(range)` over `0..n` cut into [`CHUNK`]-long ranges evaluated in parallel (two at least
/// per task: one is too little work to hand to another thread) and added in order, so the
/// result does not depend on the number of threads; `None` if any part is `None`.
pub(crate) fn chunked_sum(
    n: usize,
    f: impl Fn(std::ops::Range<usize>) -> Option<f64> + Sync,
) -> Option<f64> {
    let parts: Vec<Option<f64>> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .with_min_len(2)
        .map(|k| f(k * CHUNK..((k + 1) * CHUNK).min(n)))
        .collect();
    parts.into_iter().sum()
}

/// The paper's eq. (6) over every cell of the mesh; `None` when a cell is inverted.
pub fn objective_all_cells<const D: usize>(mesh: &Mesh<D>) -> Option<f64>
where
    Dim<D>: Dimension<D>,
{
    let mut sum = 0.0;
    for c in 0..mesh.n_cells() {
        let x = mesh.cell_points(c);
        sum += cell_q2(&x[..D + 1])?;
    }
    Some(sum / mesh.n_cells() as f64)
}

/// Mesquite's objective: `(1/n) sum q^2` over the cells with a free vertex; `None` when one of
/// them is inverted, `Some(0)` when every vertex is prescribed.
pub fn objective<const D: usize>(mesh: &Mesh<D>) -> Option<f64>
where
    Dim<D>: Dimension<D>,
{
    Objective::new(mesh).value(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::quality::inverse_mean_ratio;

    fn check<const D: usize>(x: Vec<Point<D>>)
    where
        Dim<D>: Dimension<D>,
    {
        let h = cell_q2_hessian(&x).unwrap();
        let q = inverse_mean_ratio(&x).q;
        assert!((h.q - q).abs() < 1e-13 * q);
        let f = |y: &[Point<D>]| cell_q2(y).unwrap();
        let eps = 1e-5;
        for v in 0..=D {
            for a in 0..D {
                let mut xp = x.clone();
                let mut xm = x.clone();
                xp[v][a] += eps;
                xm[v][a] -= eps;
                let fd = (f(&xp) - f(&xm)) / (2.0 * eps);
                let an = h.gradient[v][a];
                assert!((fd - an).abs() < 1e-6 * (1.0 + an.abs()), "grad {v},{a}");
                // Hessian column (v, a) from central differences of the analytic gradient.
                let gp = cell_q2_hessian(&xp).unwrap().gradient;
                let gm = cell_q2_hessian(&xm).unwrap().gradient;
                for w in 0..=D {
                    for b in 0..D {
                        let fd = (gp[w][b] - gm[w][b]) / (2.0 * eps);
                        let an = h.hessian[w][v][(b, a)];
                        assert!(
                            (fd - an).abs() < 1e-5 * (1.0 + an.abs()),
                            "hess ({w},{b}),({v},{a}): fd {fd} analytic {an}"
                        );
                        assert!((an - h.hessian[v][w][(a, b)]).abs() < 1e-12 * (1.0 + an.abs()));
                    }
                }
            }
        }
    }

    #[test]
    fn hessian_matches_finite_differences() {
        let p2 = |x, y| Point::<2>::new(x, y);
        check(vec![p2(0.1, 0.2), p2(1.3, -0.1), p2(0.4, 0.9)]);
        check(vec![p2(0.0, 0.0), p2(1.0, 0.0), p2(0.5, 0.08)]);
        let p3 = |x, y, z| Point::<3>::new(x, y, z);
        check(vec![
            p3(0.1, 0.0, 0.3),
            p3(1.2, 0.1, 0.0),
            p3(0.3, 0.8, 0.1),
            p3(0.2, 0.3, 0.9),
        ]);
        check(vec![
            p3(0.0, 0.0, 0.0),
            p3(1.0, 0.0, 0.0),
            p3(0.0, 1.0, 0.0),
            p3(0.3, 0.3, 0.05),
        ]);
    }

    #[test]
    fn equilateral_is_stationary() {
        let s = 3f64.sqrt() / 2.0;
        let x = vec![
            Point::<2>::new(0.0, 0.0),
            Point::<2>::new(1.0, 0.0),
            Point::<2>::new(0.5, s),
        ];
        let h = cell_q2_hessian(&x).unwrap();
        assert!((h.q - 1.0).abs() < 1e-14);
        for g in &h.gradient[..3] {
            assert!(g.norm() < 1e-13);
        }
        let mut y = x.clone();
        y.swap(1, 2);
        assert!(cell_q2_hessian(&y).is_none() && cell_q2(&y).is_none());
    }

    #[test]
    fn objective_counts_cells_with_a_free_vertex() {
        let m = crate::geometry::Mesh::<2>::new(
            vec![
                Point::<2>::new(0.0, 0.0),
                Point::<2>::new(1.0, 0.0),
                Point::<2>::new(1.0, 1.0),
                Point::<2>::new(0.0, 1.0),
            ],
            vec![0, 1, 2, 0, 2, 3],
            None,
            false,
        )
        .unwrap();
        // Every vertex is on the boundary: nothing free, nothing in the objective.
        let o = Objective::new(&m);
        assert_eq!((o.n, o.free.len()), (0, 0));
        let q = 2.0 / 3f64.sqrt();
        assert!((objective_all_cells(&m).unwrap() - q * q).abs() < 1e-14);
    }
}
