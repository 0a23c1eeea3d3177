//! Worst-cell improvement by pattern search (the paper's PS step, its ref. 57): the vertices
//! of the worst cells are moved one at a time by a derivative-free pattern search that
//! minimizes the largest inverse mean ratio of the cells around the vertex (polling the
//! `3^D - 1` axis and diagonal directions, rotating the pattern before a step is halved, so the
//! search does not stall on the kinks where two cells tie), with shrinking steps; a trial
//! position that inverts a cell is never taken.

use super::metric::inverse_mean_ratio;
use super::newton::check_valid;
use crate::geometry::{Dim, Dimension, Mesh, Point};
use crate::Result;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Parameters of [`pattern_search`].
#[derive(Debug, Clone, PartialEq)]
pub struct PatternSearchOptions {
    /// Worst cells (with a free vertex) whose vertices are searched in one pass.
    pub worst_cells: usize,
    /// Pass limit.
    pub max_passes: usize,
    /// First step, as a fraction of the shortest edge around the vertex.
    pub initial_step: f64,
    /// The search of a vertex stops when the step falls below this fraction of that edge.
    pub min_step: f64,
    /// A pass that lowers the worst `q` by less than this fraction ends the search.
    pub tol: f64,
    /// Polls with a freshly rotated pattern at a step before the step is halved: at a kink
    /// the descent directions may form a narrow cone that one fixed pattern misses.
    pub rotations: usize,
}

impl Default for PatternSearchOptions {
    fn default() -> Self {
        PatternSearchOptions {
            worst_cells: 16,
            max_passes: 200,
            initial_step: 0.25,
            min_step: 1e-4,
            tol: 1e-6,
            rotations: 4,
        }
    }
}

/// What [`pattern_search`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct PatternSearchReport {
    /// Worst `q` of the cells with a free vertex, before.
    pub worst_before: f64,
    /// Worst `q` of the cells with a free vertex, after.
    pub worst_after: f64,
    /// Mean `q` over all cells, before.
    pub avg_before: f64,
    /// Mean `q` over all cells, after.
    pub avg_after: f64,
    /// Passes made.
    pub passes: usize,
    /// Vertex moves accepted.
    pub moves: usize,
}

/// Cells around each point (CSR).
pub(crate) struct Stars {
    start: Vec<u32>,
    cells: Vec<u32>,
}

impl Stars {
    pub(crate) fn new<const D: usize>(mesh: &Mesh<D>) -> Self
    where
        Dim<D>: Dimension<D>,
    {
        let np = mesh.n_points();
        let mut start = vec![0u32; np + 1];
        for &v in &mesh.cells {
            start[v as usize + 1] += 1;
        }
        for p in 0..np {
            start[p + 1] += start[p];
        }
        let mut fill = start.clone();
        let mut cells = vec![0u32; mesh.cells.len()];
        for c in 0..mesh.n_cells() {
            for &v in mesh.cell(c) {
                cells[fill[v as usize] as usize] = c as u32;
                fill[v as usize] += 1;
            }
        }
        Stars { start, cells }
    }

    /// The cells around point `p`.
    pub(crate) fn of(&self, p: usize) -> &[u32] {
        &self.cells[self.start[p] as usize..self.start[p + 1] as usize]
    }
}

/// The largest `q` over `cells` (infinite if one is inverted).
fn star_max<const D: usize>(mesh: &Mesh<D>, cells: &[u32]) -> f64
where
    Dim<D>: Dimension<D>,
{
    let mut worst: f64 = 0.0;
    for &c in cells {
        let x = mesh.cell_points(c as usize);
        let q = inverse_mean_ratio(&x[..D + 1]);
        if q.inverted || !q.q.is_finite() {
            return f64::INFINITY;
        }
        worst = worst.max(q.q);
    }
    worst
}

/// The poll directions: the `3^D - 1` nonzero vectors with entries in {-1, 0, 1}, scaled to
/// unit length. The objective (the largest `q` of a star) has kinks where two cells tie, and at
/// such a point the descent directions can form a cone that misses every coordinate axis; the
/// diagonals cover such cones far better than the `2 D` compass directions.
fn poll_directions<const D: usize>() -> Vec<Point<D>> {
    let mut dirs = Vec::new();
    for code in 0..3usize.pow(D as u32) {
        let mut d = Point::<D>::zeros();
        let mut c = code;
        for a in 0..D {
            d[a] = (c % 3) as f64 - 1.0;
            c /= 3;
        }
        if d != Point::<D>::zeros() {
            dirs.push(d.normalize());
        }
    }
    dirs
}

/// A random orthonormal basis (Gram-Schmidt on Gaussian-like vectors), to rotate the pattern.
fn random_basis<const D: usize>(rng: &mut ChaCha8Rng) -> [Point<D>; D] {
    let mut e = [Point::<D>::zeros(); D];
    let mut a = 0;
    while a < D {
        let mut v = Point::<D>::from_fn(|_, _| rng.gen_range(-1.0..1.0));
        for b in e.iter().take(a) {
            v -= b * b.dot(&v);
        }
        let n = v.norm();
        // A draw (nearly) in the span of the vectors so far is drawn again.
        if n > 1e-3 {
            e[a] = v / n;
            a += 1;
        }
    }
    e
}

/// Pattern search on vertex `p` over [`poll_directions`]: the best improving poll point is
/// taken; after a failed poll the pattern is rotated at random (up to `opts.rotations` times)
/// before the step is halved. Returns whether the vertex moved. The rotations are drawn from a
/// generator seeded by `p`, so the result does not depend on the order of other work.
fn search_vertex<const D: usize>(
    mesh: &mut Mesh<D>,
    stars: &Stars,
    p: usize,
    opts: &PatternSearchOptions,
) -> bool
where
    Dim<D>: Dimension<D>,
{
    let star = stars.of(p);
    let mut h_min = f64::INFINITY;
    for &c in star {
        for &v in mesh.cell(c as usize) {
            if v as usize != p {
                h_min = h_min.min((mesh.points[v as usize] - mesh.points[p]).norm());
            }
        }
    }
    if !h_min.is_finite() || h_min <= 0.0 {
        return false;
    }
    let base = poll_directions::<D>();
    let mut dirs = base.clone();
    let mut rng = ChaCha8Rng::seed_from_u64(p as u64);
    let mut best = star_max(mesh, star);
    let mut step = opts.initial_step * h_min;
    let mut moved = false;
    let mut failed = 0usize;
    while step > opts.min_step * h_min {
        let x0 = mesh.points[p];
        let mut best_x = x0;
        for d in &dirs {
            let x = x0 + d * step;
            mesh.points[p] = x;
            let v = star_max(mesh, star);
            if v < best {
                best = v;
                best_x = x;
            }
        }
        mesh.points[p] = best_x;
        if best_x != x0 {
            moved = true;
            failed = 0;
        } else if failed < opts.rotations {
            failed += 1;
            let e = random_basis::<D>(&mut rng);
            for (d, b) in dirs.iter_mut().zip(&base) {
                *d = (0..D).fold(Point::<D>::zeros(), |acc, a| acc + e[a] * b[a]);
            }
        } else {
            failed = 0;
            step *= 0.5;
        }
    }
    moved
}

/// The worst `q` over the cells with a free vertex and the mean `q` over all cells.
fn worst_and_avg<const D: usize>(mesh: &Mesh<D>) -> (f64, f64)
where
    Dim<D>: Dimension<D>,
{
    let q = super::cell_qualities(mesh);
    let avg = q.iter().map(|c| c.q).sum::<f64>() / q.len().max(1) as f64;
    let worst = (0..mesh.n_cells())
        .filter(|&c| {
            mesh.cell(c)
                .iter()
                .any(|&v| !mesh.is_prescribed(v as usize))
        })
        .map(|c| q[c].q)
        .fold(0.0, f64::max);
    (worst, avg)
}

/// Lowers the worst inverse mean ratio: each pass takes the `worst_cells` worst cells with a
/// free vertex and runs a pattern search on each of their free vertices; stops when a pass no
/// longer lowers the worst `q`. The mesh must be valid; no cell is ever inverted; prescribed
/// vertices do not move.
pub fn pattern_search<const D: usize>(
    mesh: &mut Mesh<D>,
    opts: &PatternSearchOptions,
) -> Result<PatternSearchReport>
where
    Dim<D>: Dimension<D>,
{
    super::on_pool(|| {
        check_valid(mesh, "pattern search")?;
        let stars = Stars::new(mesh);
        let (worst_before, avg_before) = worst_and_avg(mesh);
        let mut report = PatternSearchReport {
            worst_before,
            worst_after: worst_before,
            avg_before,
            avg_after: avg_before,
            passes: 0,
            moves: 0,
        };
        let candidates: Vec<usize> = (0..mesh.n_cells())
            .filter(|&c| {
                mesh.cell(c)
                    .iter()
                    .any(|&v| !mesh.is_prescribed(v as usize))
            })
            .collect();
        if candidates.is_empty() {
            return Ok(report);
        }
        let mut worst = worst_before;
        while report.passes < opts.max_passes {
            report.passes += 1;
            let q = super::cell_qualities(mesh);
            let mut order = candidates.clone();
            let k = opts.worst_cells.clamp(1, order.len());
            order.select_nth_unstable_by(k - 1, |&a, &b| q[b].q.total_cmp(&q[a].q).then(a.cmp(&b)));
            order.truncate(k);
            order.sort_by(|&a, &b| q[b].q.total_cmp(&q[a].q).then(a.cmp(&b)));
            let mut verts: Vec<usize> = Vec::new();
            for &c in &order {
                for &v in mesh.cell(c) {
                    let v = v as usize;
                    if !mesh.is_prescribed(v) && !verts.contains(&v) {
                        verts.push(v);
                    }
                }
            }
            for v in verts {
                if search_vertex(mesh, &stars, v, opts) {
                    report.moves += 1;
                }
            }
            let (w, _) = worst_and_avg(mesh);
            let improved = w < worst * (1.0 - opts.tol);
            worst = worst.min(w);
            if !improved {
                break;
            }
        }
        let (w, a) = worst_and_avg(mesh);
        report.worst_after = w;
        report.avg_after = a;
        Ok(report)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 5x5 grid of the unit square, each square cut in two, with interior vertices moved.
    pub(crate) fn distorted_grid(shift: f64) -> Mesh<2> {
        let n = 5;
        let mut p = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                let mut x = Point::<2>::new(i as f64 / n as f64, j as f64 / n as f64);
                if i > 0 && i < n && j > 0 && j < n {
                    let s = ((i * 7 + j * 3) % 5) as f64 / 4.0 - 0.5;
                    x += Point::<2>::new(shift * s, -shift * 0.7 * s) / n as f64;
                }
                p.push(x);
            }
        }
        let mut cells = Vec::new();
        let w = (n + 1) as u32;
        for j in 0..n as u32 {
            for i in 0..n as u32 {
                let a = j * w + i;
                cells.extend([a, a + 1, a + w + 1, a, a + w + 1, a + w]);
            }
        }
        Mesh::new(p, cells, None, false).unwrap()
    }

    #[test]
    fn lowers_the_worst_cell_without_inverting_or_moving_the_boundary() {
        let mut m = distorted_grid(0.5);
        let before = m.clone();
        let r = pattern_search(&mut m, &PatternSearchOptions::default()).unwrap();
        assert!(r.worst_after < r.worst_before * 0.9, "{r:?}");
        assert_eq!(m.orientation().negative, 0);
        assert!(super::super::cell_qualities(&m).iter().all(|q| !q.inverted));
        for p in before.prescribed() {
            assert_eq!(before.points[p], m.points[p]);
        }
    }

    /// A fan of triangles around one free vertex, its ring of prescribed vertices irregular.
    fn fan(seed: u64) -> Mesh<2> {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let n = 7;
        let mut p = vec![Point::<2>::new(
            rng.gen_range(-0.2..0.2),
            rng.gen_range(-0.2..0.2),
        )];
        for i in 0..n {
            let a = (i as f64 + rng.gen_range(-0.3..0.3)) * std::f64::consts::TAU / n as f64;
            let r = rng.gen_range(0.6..1.4);
            p.push(Point::<2>::new(r * a.cos(), r * a.sin()));
        }
        let cells = (0..n as u32)
            .flat_map(|i| [0, 1 + i, 1 + (i + 1) % n as u32])
            .collect();
        Mesh::new(p, cells, None, false).unwrap()
    }

    /// The smallest largest `q` of the star over positions of vertex 0: a grid over the ring's
    /// bounding box, then a shrinking random search from the best grid point.
    fn brute_min_max(mesh: &Mesh<2>) -> f64 {
        use rand::{Rng, SeedableRng};
        let mut m = mesh.clone();
        let all: Vec<u32> = (0..m.n_cells() as u32).collect();
        let (mut best, mut best_x) = (f64::INFINITY, m.points[0]);
        let k = 400;
        for i in 0..=k {
            for j in 0..=k {
                let x = Point::<2>::new(
                    -1.4 + 2.8 * i as f64 / k as f64,
                    -1.4 + 2.8 * j as f64 / k as f64,
                );
                m.points[0] = x;
                let v = star_max(&m, &all);
                if v < best {
                    (best, best_x) = (v, x);
                }
            }
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut step = 0.01;
        while step > 1e-10 {
            let mut improved = false;
            for _ in 0..400 {
                let a = rng.gen_range(0.0..std::f64::consts::TAU);
                let x = best_x + Point::<2>::new(a.cos(), a.sin()) * step;
                m.points[0] = x;
                let v = star_max(&m, &all);
                if v < best {
                    (best, best_x, improved) = (v, x, true);
                }
            }
            if !improved {
                step *= 0.5;
            }
        }
        best
    }

    /// The optimum of a star's largest `q` lies on a kink where cells tie; the search must
    /// not stall there short of it (with one fixed pattern of 8 directions it stalled up to
    /// 4e-3 above on 9 of these 20 fans).
    #[test]
    fn reaches_the_min_max_of_a_single_free_vertex() {
        for seed in 0..20 {
            let mut m = fan(seed);
            assert!(m.is_prescribed(1) && !m.is_prescribed(0));
            let best = brute_min_max(&m);
            let r = pattern_search(&mut m, &PatternSearchOptions::default()).unwrap();
            assert!(
                r.worst_after >= best * (1.0 - 1e-5),
                "seed {seed}: {r:?} below the reference {best}"
            );
            assert!(
                r.worst_after <= best * (1.0 + 1e-4),
                "seed {seed}: {} stalled above the min-max {best}",
                r.worst_after
            );
        }
    }
}
