//! The P1 stiffness matrix of the Laplacian (the paper's `A`), partitioned into `A_I`
//! (free x free) and `A_B` (free x prescribed).
//!
//! The sparsity pattern depends only on the topology, so it is built once ([`Stiffness::new`])
//! together with a scatter map from every cell's local `(D+1) x (D+1)` matrix to its slots in
//! the two value arrays; re-assembly on a moved mesh ([`Stiffness::assemble`]) only recomputes
//! the values, which is what small-step FEMWARP does at every step.

use super::WarpError;
use crate::geometry::{jacobian, Dim, Dimension, Mesh, Point, UnionFind};
use crate::Result;
use rayon::prelude::*;

/// Which points are prescribed (moved to targets) and which are free (solved for), with the
/// numbering of each class. Free and prescribed indices follow increasing point order. Points
/// that belong to no cell and are not prescribed are in neither class: they never move.
#[derive(Debug, Clone, PartialEq)]
pub struct Partition {
    /// Point index of each free vertex.
    pub free: Vec<u32>,
    /// Point index of each prescribed vertex.
    pub prescribed: Vec<u32>,
    /// Per point: its index among the free or among the prescribed vertices.
    pub slot: Vec<u32>,
    /// Per point: whether it is prescribed.
    pub is_prescribed: Vec<bool>,
}

impl Partition {
    /// The partition of `mesh` given by a per-point mask (`true` = prescribed).
    pub fn from_mask<const D: usize>(mesh: &Mesh<D>, mask: &[bool]) -> Self
    where
        Dim<D>: Dimension<D>,
    {
        let mut used = vec![false; mask.len()];
        for &v in &mesh.cells {
            if let Some(u) = used.get_mut(v as usize) {
                *u = true;
            }
        }
        let mut free = Vec::new();
        let mut prescribed = Vec::new();
        let mut slot = Vec::with_capacity(mask.len());
        for (p, &m) in mask.iter().enumerate() {
            if m {
                slot.push(prescribed.len() as u32);
                prescribed.push(p as u32);
            } else if used[p] {
                slot.push(free.len() as u32);
                free.push(p as u32);
            } else {
                slot.push(u32::MAX);
            }
        }
        Partition {
            free,
            prescribed,
            slot,
            is_prescribed: mask.to_vec(),
        }
    }

    /// The default partition of a mesh: prescribed = `boundary_id > 0`.
    pub fn of_mesh<const D: usize>(mesh: &Mesh<D>) -> Self
    where
        Dim<D>: Dimension<D>,
    {
        let mask: Vec<bool> = mesh.boundary_id.iter().map(|&b| b > 0).collect();
        Self::from_mask(mesh, &mask)
    }

    /// Checks that the partition fits the mesh and that `A_I` is nonsingular: every connected
    /// component of the mesh must hold at least one prescribed vertex.
    pub fn check<const D: usize>(&self, mesh: &Mesh<D>) -> Result<()>
    where
        Dim<D>: Dimension<D>,
    {
        if self.is_prescribed.len() != mesh.n_points() {
            return Err(WarpError::MaskLength {
                mask: self.is_prescribed.len(),
                points: mesh.n_points(),
            }
            .into());
        }
        if self.prescribed.is_empty() {
            return Err(WarpError::NothingPrescribed.into());
        }
        // Union-find over the cells' vertices; a component without a prescribed vertex leaves
        // its free vertices with a singular (pure Neumann) block of A_I.
        let n = mesh.n_points();
        let mut sets = UnionFind::new(n);
        for cell in mesh.cells.chunks_exact(D + 1) {
            for &v in &cell[1..] {
                sets.union(cell[0], v);
            }
        }
        let mut has_prescribed = vec![false; n];
        let mut used = vec![false; n];
        for &v in &mesh.cells {
            used[v as usize] = true;
        }
        for &p in &self.prescribed {
            let r = sets.find(p);
            has_prescribed[r as usize] = true;
        }
        for p in 0..n {
            if !used[p] || self.is_prescribed[p] {
                continue;
            }
            let r = sets.find(p as u32);
            if !has_prescribed[r as usize] {
                let size = (0..n)
                    .filter(|&q| used[q] && sets.find(q as u32) == r)
                    .count();
                return Err(WarpError::UnconstrainedComponent { point: p, size }.into());
            }
        }
        Ok(())
    }
}

/// A sparse matrix in compressed sparse row form with `u32` indices.
#[derive(Debug, Clone, PartialEq)]
pub struct CsrMatrix {
    /// Number of rows.
    pub n_rows: usize,
    /// Number of columns.
    pub n_cols: usize,
    /// Start of each row in `col_idx` and `values` (`n_rows + 1` entries).
    pub row_ptr: Vec<u32>,
    /// Column of each stored entry, increasing within a row.
    pub col_idx: Vec<u32>,
    /// Value of each stored entry.
    pub values: Vec<f64>,
}

impl CsrMatrix {
    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.col_idx.len()
    }

    /// `y = A x` for `k` right-hand sides stored interleaved (`x[j * k + c]`), rows in
    /// parallel.
    pub fn mul_interleaved(&self, x: &[f64], y: &mut [f64], k: usize) {
        match k {
            1 => self.mul_k::<1>(x, y),
            2 => self.mul_k::<2>(x, y),
            3 => self.mul_k::<3>(x, y),
            _ => {
                for c in 0..k {
                    let xc: Vec<f64> = (0..self.n_cols).map(|j| x[j * k + c]).collect();
                    let mut yc = vec![0.0; self.n_rows];
                    self.mul_k::<1>(&xc, &mut yc);
                    for (i, v) in yc.into_iter().enumerate() {
                        y[i * k + c] = v;
                    }
                }
            }
        }
    }

    fn mul_k<const K: usize>(&self, x: &[f64], y: &mut [f64]) {
        const CHUNK: usize = 4096;
        y.par_chunks_mut(CHUNK * K)
            .enumerate()
            .for_each(|(chunk, ys)| {
                let r0 = chunk * CHUNK;
                for (ri, yr) in ys.chunks_exact_mut(K).enumerate() {
                    let i = r0 + ri;
                    let (s, e) = (self.row_ptr[i] as usize, self.row_ptr[i + 1] as usize);
                    let mut acc = [0.0; K];
                    for (&j, &a) in self.col_idx[s..e].iter().zip(&self.values[s..e]) {
                        let xj = &x[j as usize * K..j as usize * K + K];
                        for c in 0..K {
                            acc[c] += a * xj[c];
                        }
                    }
                    yr.copy_from_slice(&acc);
                }
            });
    }

    /// The diagonal (zero where no entry is stored).
    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.n_rows)
            .map(|i| {
                let (s, e) = (self.row_ptr[i] as usize, self.row_ptr[i + 1] as usize);
                self.col_idx[s..e]
                    .binary_search(&(i as u32))
                    .map(|k| self.values[s + k])
                    .unwrap_or(0.0)
            })
            .collect()
    }
}

/// The partitioned stiffness matrix with its scatter map.
#[derive(Debug, Clone)]
pub struct Stiffness {
    /// `A_I`: rows and columns of the free vertices (symmetric, both triangles stored).
    pub ai: CsrMatrix,
    /// `A_B`: rows of the free vertices, columns of the prescribed vertices.
    pub ab: CsrMatrix,
    /// Per cell, `(D+1)^2` slots, row-major over local vertices: an index into `ai.values`,
    /// `ai.nnz() + ` an index into `ab.values`, or `u32::MAX` for rows of prescribed vertices.
    scatter: Vec<u32>,
}

/// The local P1 stiffness matrix of a simplex, `K_ab = |T| grad(phi_a) . grad(phi_b)`, from the
/// cofactor matrix of its Jacobian: `grad(phi_a) = cof(J) e_a / det J` for `a >= 1`, and
/// `grad(phi_0)` is minus their sum, so `K_ab = c_a . c_b / (D! det J)`. `None` when the simplex
/// is degenerate or inverted (`det <= 0`).
#[inline]
pub fn local_stiffness<const D: usize>(x: &[Point<D>]) -> Option<[[f64; 4]; 4]>
where
    Dim<D>: Dimension<D>,
{
    let j = jacobian(&x[..D + 1]);
    let det = <Dim<D>>::det(&j);
    if det.is_nan() || det <= 0.0 {
        return None;
    }
    let cof = <Dim<D>>::cofactor(&j);
    let mut c = [Point::<D>::zeros(); 4];
    for a in 1..=D {
        c[a] = cof.column(a - 1).into_owned();
        c[0] -= c[a];
    }
    let fact: f64 = (1..=D).map(|i| i as f64).product();
    let s = 1.0 / (fact * det);
    let mut k = [[0.0; 4]; 4];
    for a in 0..=D {
        for b in a..=D {
            let v = c[a].dot(&c[b]) * s;
            k[a][b] = v;
            k[b][a] = v;
        }
    }
    Some(k)
}

impl Stiffness {
    /// Builds the sparsity pattern of `A_I` and `A_B` for the mesh topology and partition, and
    /// assembles the values on `mesh`'s current coordinates.
    pub fn new<const D: usize>(mesh: &Mesh<D>, part: &Partition) -> Result<Self>
    where
        Dim<D>: Dimension<D>,
    {
        let rows = RowColumns::of(mesh, part);
        let (ai, ab) = rows.split(part)?;
        let scatter = scatter_map(mesh, part, &ai, &ab);
        let mut st = Stiffness { ai, ab, scatter };
        st.assemble(mesh)?;
        Ok(st)
    }

    /// Re-assembles the values on `mesh`'s current coordinates (same topology and partition as
    /// at construction). Fails when a cell is degenerate or inverted.
    pub fn assemble<const D: usize>(&mut self, mesh: &Mesh<D>) -> Result<()>
    where
        Dim<D>: Dimension<D>,
    {
        let nv = D + 1;
        if self.scatter.len() != mesh.n_cells() * nv * nv {
            return Err(WarpError::TopologyChanged.into());
        }
        self.ai.values.fill(0.0);
        self.ab.values.fill(0.0);
        let ai_nnz = self.ai.values.len();
        for (c, cell) in mesh.cells.chunks_exact(nv).enumerate() {
            let slots = &self.scatter[c * nv * nv..(c + 1) * nv * nv];
            if slots.iter().all(|&s| s == u32::MAX) {
                continue;
            }
            let mut x = [Point::<D>::zeros(); 4];
            for (k, &v) in cell.iter().enumerate() {
                x[k] = mesh.points[v as usize];
            }
            let Some(k) = local_stiffness::<D>(&x[..nv]) else {
                return Err(WarpError::DegenerateCell { cell: c }.into());
            };
            for a in 0..nv {
                for b in 0..nv {
                    let s = slots[a * nv + b];
                    if s == u32::MAX {
                        continue;
                    }
                    let s = s as usize;
                    if s < ai_nnz {
                        self.ai.values[s] += k[a][b];
                    } else {
                        self.ab.values[s - ai_nnz] += k[a][b];
                    }
                }
            }
        }
        Ok(())
    }
}

/// The columns (point indices) of every free row of the stiffness matrix: row `i` is
/// `points[start[i]..start[i] + len[i]]`, sorted and distinct.
struct RowColumns {
    start: Vec<u32>,
    points: Vec<u32>,
    len: Vec<usize>,
}

impl RowColumns {
    /// The rows of `mesh`'s free vertices under `part`.
    fn of<const D: usize>(mesh: &Mesh<D>, part: &Partition) -> Self
    where
        Dim<D>: Dimension<D>,
    {
        let nv = D + 1;
        let n_free = part.free.len();
        // Count (with repetitions) the entries of each free row, then fill and deduplicate.
        let mut count = vec![0u32; n_free + 1];
        for cell in mesh.cells.chunks_exact(nv) {
            for &a in cell {
                if !part.is_prescribed[a as usize] {
                    count[part.slot[a as usize] as usize + 1] += nv as u32;
                }
            }
        }
        for i in 0..n_free {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut raw = vec![0u32; count[n_free] as usize];
        for cell in mesh.cells.chunks_exact(nv) {
            for &a in cell {
                if !part.is_prescribed[a as usize] {
                    let r = part.slot[a as usize] as usize;
                    let at = fill[r] as usize;
                    raw[at..at + nv].copy_from_slice(cell);
                    fill[r] += nv as u32;
                }
            }
        }
        drop(fill);
        // Sort and deduplicate each row (columns as point indices), in parallel over rows.
        let mut rows: Vec<&mut [u32]> = Vec::with_capacity(n_free);
        let mut rest: &mut [u32] = &mut raw;
        for i in 0..n_free {
            let (head, tail) = rest.split_at_mut((count[i + 1] - count[i]) as usize);
            rows.push(head);
            rest = tail;
        }
        let len: Vec<usize> = rows
            .par_iter_mut()
            .map(|r| {
                r.sort_unstable();
                let mut w = 0;
                for k in 0..r.len() {
                    if k == 0 || r[k] != r[w - 1] {
                        r[w] = r[k];
                        w += 1;
                    }
                }
                w
            })
            .collect();
        drop(rows);
        RowColumns {
            start: count,
            points: raw,
            len,
        }
    }

    /// `A_I` and `A_B` with these rows' pattern (values zero): every row split into its free
    /// and its prescribed columns.
    fn split(self, part: &Partition) -> Result<(CsrMatrix, CsrMatrix)> {
        let n_free = self.len.len();
        let mut ai_ptr = Vec::with_capacity(n_free + 1);
        let mut ab_ptr = Vec::with_capacity(n_free + 1);
        ai_ptr.push(0u32);
        ab_ptr.push(0u32);
        let mut ai_col = Vec::new();
        let mut ab_col = Vec::new();
        for i in 0..n_free {
            let s = self.start[i] as usize;
            for &p in &self.points[s..s + self.len[i]] {
                if part.is_prescribed[p as usize] {
                    ab_col.push(part.slot[p as usize]);
                } else {
                    ai_col.push(part.slot[p as usize]);
                }
            }
            ai_ptr.push(ai_col.len() as u32);
            ab_ptr.push(ab_col.len() as u32);
        }
        drop(self);
        let entries = ai_col.len() + ab_col.len();
        if entries >= u32::MAX as usize {
            return Err(WarpError::TooManyEntries { entries }.into());
        }
        let ai = CsrMatrix {
            n_rows: n_free,
            n_cols: n_free,
            values: vec![0.0; ai_col.len()],
            row_ptr: ai_ptr,
            col_idx: ai_col,
        };
        let ab = CsrMatrix {
            n_rows: n_free,
            n_cols: part.prescribed.len(),
            values: vec![0.0; ab_col.len()],
            row_ptr: ab_ptr,
            col_idx: ab_col,
        };
        Ok((ai, ab))
    }
}

/// The scatter map of [`Stiffness`]: where each local entry of each cell lands in the values
/// of `ai` and `ab` (see `Stiffness::scatter`).
fn scatter_map<const D: usize>(
    mesh: &Mesh<D>,
    part: &Partition,
    ai: &CsrMatrix,
    ab: &CsrMatrix,
) -> Vec<u32>
where
    Dim<D>: Dimension<D>,
{
    let nv = D + 1;
    let ai_nnz = ai.nnz() as u32;
    let mut scatter = vec![u32::MAX; mesh.n_cells() * nv * nv];
    scatter
        .par_chunks_mut(nv * nv)
        .zip(mesh.cells.par_chunks_exact(nv))
        .for_each(|(slots, cell)| {
            for (la, &a) in cell.iter().enumerate() {
                if part.is_prescribed[a as usize] {
                    continue;
                }
                let r = part.slot[a as usize] as usize;
                for (lb, &b) in cell.iter().enumerate() {
                    let col = part.slot[b as usize];
                    // The column is in the row by construction (it came from this cell),
                    // so the search cannot fail.
                    slots[la * nv + lb] = if part.is_prescribed[b as usize] {
                        let (s, e) = (ab.row_ptr[r] as usize, ab.row_ptr[r + 1] as usize);
                        let k = ab.col_idx[s..e].binary_search(&col).unwrap_or(0);
                        ai_nnz + (s + k) as u32
                    } else {
                        let (s, e) = (ai.row_ptr[r] as usize, ai.row_ptr[r + 1] as usize);
                        (s + ai.col_idx[s..e].binary_search(&col).unwrap_or(0)) as u32
                    };
                }
            }
        });
    scatter
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A structured `n x n`-vertex triangle mesh of the unit square whose interior vertices are
    /// jittered by up to `jitter` of the spacing (unstructured-looking, still valid).
    pub fn jittered_square(n: usize, jitter: f64, seed: u64) -> Mesh<2> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let h = 1.0 / (n - 1) as f64;
        let mut p = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let mut q = Point::<2>::new(i as f64 * h, j as f64 * h);
                if i > 0 && j > 0 && i < n - 1 && j < n - 1 {
                    q.x += jitter * h * rng.gen_range(-1.0..1.0);
                    q.y += jitter * h * rng.gen_range(-1.0..1.0);
                }
                p.push(q);
            }
        }
        let mut cells = Vec::new();
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let a = (j * n + i) as u32;
                let (b, c, d) = (a + 1, a + 1 + n as u32, a + n as u32);
                // Alternate the diagonal so the mesh is not a single direction.
                if (i + j) % 2 == 0 {
                    cells.extend([a, b, c, a, c, d]);
                } else {
                    cells.extend([a, b, d, b, c, d]);
                }
            }
        }
        Mesh::new(p, cells, None, false).unwrap()
    }

    /// A structured `n^3`-vertex cube of 6 tetrahedra per sub-cube, interior jittered.
    pub fn jittered_cube(n: usize, jitter: f64, seed: u64) -> Mesh<3> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let h = 1.0 / (n - 1) as f64;
        let id = |i: usize, j: usize, k: usize| (k * n * n + j * n + i) as u32;
        let mut p = Vec::new();
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let mut q = Point::<3>::new(i as f64 * h, j as f64 * h, k as f64 * h);
                    let inner = |t: usize| t > 0 && t < n - 1;
                    if inner(i) && inner(j) && inner(k) {
                        for c in 0..3 {
                            q[c] += jitter * h * rng.gen_range(-1.0..1.0);
                        }
                    }
                    p.push(q);
                }
            }
        }
        let mut cells = Vec::new();
        for k in 0..n - 1 {
            for j in 0..n - 1 {
                for i in 0..n - 1 {
                    let v = |b: usize| id(i + (b & 1), j + ((b >> 1) & 1), k + ((b >> 2) & 1));
                    for t in [
                        [0, 1, 3, 7],
                        [0, 3, 2, 7],
                        [0, 2, 6, 7],
                        [0, 6, 4, 7],
                        [0, 4, 5, 7],
                        [0, 5, 1, 7],
                    ] {
                        cells.extend(t.iter().map(|&b| v(b)));
                    }
                }
            }
        }
        Mesh::new(p, cells, None, true).unwrap()
    }

    /// Dense `n x n` Laplacian over all points, assembled naively cell by cell.
    fn dense<const D: usize>(mesh: &Mesh<D>) -> Vec<Vec<f64>>
    where
        Dim<D>: Dimension<D>,
    {
        let n = mesh.n_points();
        let mut a = vec![vec![0.0; n]; n];
        for c in 0..mesh.n_cells() {
            let x = mesh.cell_points(c);
            let k = local_stiffness::<D>(&x[..D + 1]).unwrap();
            let cell = mesh.cell(c);
            for i in 0..=D {
                for j in 0..=D {
                    a[cell[i] as usize][cell[j] as usize] += k[i][j];
                }
            }
        }
        a
    }

    #[test]
    fn local_stiffness_of_the_unit_right_triangle() {
        let x = [
            Point::<2>::new(0.0, 0.0),
            Point::<2>::new(1.0, 0.0),
            Point::<2>::new(0.0, 1.0),
        ];
        let k = local_stiffness::<2>(&x).unwrap();
        let expect = [[1.0, -0.5, -0.5], [-0.5, 0.5, 0.0], [-0.5, 0.0, 0.5]];
        for a in 0..3 {
            for b in 0..3 {
                assert!(
                    (k[a][b] - expect[a][b]).abs() < 1e-15,
                    "{a} {b}: {}",
                    k[a][b]
                );
            }
        }
        let bad = [x[0], x[2], x[1]];
        assert!(local_stiffness::<2>(&bad).is_none());
    }

    fn check_partitioned<const D: usize>(mesh: &Mesh<D>)
    where
        Dim<D>: Dimension<D>,
    {
        let part = Partition::of_mesh(mesh);
        let st = Stiffness::new(mesh, &part).unwrap();
        let a = dense(mesh);
        // Every stored entry matches the dense matrix and the stored patterns cover all its
        // nonzeros in the free rows.
        let mut covered = 0;
        for (i, &pi) in part.free.iter().enumerate() {
            for (m, cls) in [(&st.ai, &part.free), (&st.ab, &part.prescribed)] {
                let (s, e) = (m.row_ptr[i] as usize, m.row_ptr[i + 1] as usize);
                for k in s..e {
                    let pj = cls[m.col_idx[k] as usize] as usize;
                    assert!((m.values[k] - a[pi as usize][pj]).abs() < 1e-12);
                    covered += 1;
                }
            }
            let nnz = a[pi as usize].iter().filter(|v| v.abs() > 1e-14).count();
            assert!(covered >= nnz);
            covered = 0;
        }
        // Linear functions are discrete-harmonic at free vertices: A_I x_I + A_B x_B = 0.
        for d in 0..D {
            let xi: Vec<f64> = part
                .free
                .iter()
                .map(|&p| mesh.points[p as usize][d])
                .collect();
            let xb: Vec<f64> = part
                .prescribed
                .iter()
                .map(|&p| mesh.points[p as usize][d])
                .collect();
            let mut yi = vec![0.0; xi.len()];
            let mut yb = vec![0.0; xi.len()];
            st.ai.mul_interleaved(&xi, &mut yi, 1);
            st.ab.mul_interleaved(&xb, &mut yb, 1);
            for (u, v) in yi.iter().zip(&yb) {
                assert!(
                    (u + v).abs() < 1e-12,
                    "linear reproduction fails: {}",
                    u + v
                );
            }
        }
        // Symmetry of A_I.
        for i in 0..st.ai.n_rows {
            for k in st.ai.row_ptr[i] as usize..st.ai.row_ptr[i + 1] as usize {
                let j = st.ai.col_idx[k] as usize;
                let (s, e) = (st.ai.row_ptr[j] as usize, st.ai.row_ptr[j + 1] as usize);
                let t = st.ai.col_idx[s..e].binary_search(&(i as u32)).unwrap();
                assert_eq!(st.ai.values[k], st.ai.values[s + t]);
            }
        }
    }

    #[test]
    fn partitioned_assembly_matches_dense_2d_and_3d() {
        check_partitioned(&jittered_square(9, 0.3, 1));
        check_partitioned(&jittered_cube(5, 0.25, 2));
    }

    #[test]
    fn interleaved_product_matches_columns() {
        let m = jittered_square(7, 0.3, 3);
        let part = Partition::of_mesh(&m);
        let st = Stiffness::new(&m, &part).unwrap();
        let n = st.ai.n_rows;
        let x: Vec<f64> = (0..3 * n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut y3 = vec![0.0; 3 * n];
        st.ai.mul_interleaved(&x, &mut y3, 3);
        let mut y5 = vec![0.0; 5 * n];
        let x5: Vec<f64> = (0..5 * n).map(|i| x[(i / 5) * 3 + (i % 5) % 3]).collect();
        st.ai.mul_interleaved(&x5, &mut y5, 5);
        for i in 0..n {
            for c in 0..5 {
                assert!((y5[i * 5 + c] - y3[i * 3 + c % 3]).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn component_without_prescribed_vertex_is_rejected() {
        // Two disjoint triangles; prescribe only the first one's vertices.
        let p = vec![
            Point::<2>::new(0.0, 0.0),
            Point::<2>::new(1.0, 0.0),
            Point::<2>::new(0.0, 1.0),
            Point::<2>::new(5.0, 0.0),
            Point::<2>::new(6.0, 0.0),
            Point::<2>::new(5.0, 1.0),
        ];
        let m = Mesh::<2>::new(p, vec![0, 1, 2, 3, 4, 5], None, false).unwrap();
        let part = Partition::from_mask(&m, &[true, true, true, false, false, false]);
        let e = part.check(&m).unwrap_err();
        assert!(e.to_string().contains("no prescribed vertex"), "{e}");
        assert_eq!(e.exit_code(), 2);
        let ok = Partition::from_mask(&m, &[true, true, true, false, true, false]);
        ok.check(&m).unwrap();
    }
}
