//! Untangling: moves free vertices until no cell is inverted, so that feasible Newton (which
//! needs a valid start, as Mesquite's does) can run. It minimizes Mesquite's untangle-beta
//! objective `sum_c max(0, beta_c - det A_c)^2` vertex by vertex: with the other vertices held,
//! `det A_c` is affine in a vertex's position, so each local problem is a convex piecewise
//! quadratic solved by a few active-set least-squares steps.

use super::pattern_search::Stars;
use super::QualityError;
use crate::geometry::{jacobian, Dim, Dimension, Mesh, Point};
use crate::Result;

/// Parameters of [`untangle`].
#[derive(Debug, Clone, PartialEq)]
pub struct UntangleOptions {
    /// Target `det A` of a cell as a fraction of that of the equilateral simplex with the
    /// cell's RMS edge length.
    pub beta: f64,
    /// Sweep limit.
    pub max_sweeps: usize,
}

impl Default for UntangleOptions {
    fn default() -> Self {
        UntangleOptions {
            beta: 0.1,
            max_sweeps: 200,
        }
    }
}

/// What [`untangle`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct UntangleReport {
    /// Inverted (or degenerate) cells before.
    pub inverted_before: usize,
    /// Inverted cells after (0 on success).
    pub inverted_after: usize,
    /// Sweeps over the vertices of the cells below their target.
    pub sweeps: usize,
}

fn is_bad<const D: usize>(mesh: &Mesh<D>, c: usize) -> bool
where
    Dim<D>: Dimension<D>,
{
    let x = mesh.cell_points(c);
    let q = super::inverse_mean_ratio(&x[..D + 1]);
    q.inverted || !q.q.is_finite()
}

/// `det A` of cell `c` and its gradient with respect to the position of its local vertex `i`.
fn det_and_gradient<const D: usize>(mesh: &Mesh<D>, c: usize, i: usize) -> (f64, Point<D>)
where
    Dim<D>: Dimension<D>,
{
    let x = mesh.cell_points(c);
    let a = jacobian(&x[..D + 1]);
    let cof = <Dim<D>>::cofactor(&a);
    let g = if i == 0 {
        -(0..D).fold(Point::<D>::zeros(), |s, k| s + cof.column(k))
    } else {
        cof.column(i - 1).into_owned()
    };
    (<Dim<D>>::det(&a), g)
}

/// Minimizes `sum max(0, beta_c - det_c)^2` over the position of free vertex `p`.
fn relax_vertex<const D: usize>(mesh: &mut Mesh<D>, stars: &Stars, p: usize, beta: &[f64])
where
    Dim<D>: Dimension<D>,
{
    let star = stars.of(p);
    let local: Vec<(usize, usize)> = star
        .iter()
        .map(|&c| {
            let c = c as usize;
            let i = mesh
                .cell(c)
                .iter()
                .position(|&v| v as usize == p)
                .unwrap_or(0);
            (c, i)
        })
        .collect();
    // Affine models det_c(x0 + dx) = d_c + a_c . dx, exact for a single vertex.
    let models: Vec<(f64, Point<D>, f64)> = local
        .iter()
        .map(|&(c, i)| {
            let (d, a) = det_and_gradient(mesh, c, i);
            (d, a, beta[c])
        })
        .collect();
    let phi = |dx: &Point<D>| -> f64 {
        models
            .iter()
            .map(|(d, a, b)| (b - d - a.dot(dx)).max(0.0).powi(2))
            .sum()
    };
    let mut dx = Point::<D>::zeros();
    let mut f = phi(&dx);
    for _ in 0..20 {
        if f == 0.0 {
            break;
        }
        let mut h = crate::geometry::Jacobian::<D>::zeros();
        let mut r = Point::<D>::zeros();
        for (d, a, b) in &models {
            let res = b - d - a.dot(&dx);
            if res > 0.0 {
                h += a * a.transpose();
                r += a * res;
            }
        }
        let reg = 1e-10 * h.trace().max(f64::MIN_POSITIVE);
        h += crate::geometry::Jacobian::<D>::identity() * reg;
        let Some(step) = h.cholesky().map(|ch| ch.solve(&r)) else {
            break;
        };
        let mut t = 1.0;
        let mut moved = false;
        while t > 1e-6 {
            let trial = dx + step * t;
            let ft = phi(&trial);
            if ft < f {
                dx = trial;
                f = ft;
                moved = true;
                break;
            }
            t *= 0.5;
        }
        if !moved {
            break;
        }
    }
    mesh.points[p] += dx;
}

/// Removes the inverted cells of a mesh by moving its free vertices (prescribed vertices stay
/// bit-for-bit). Fails with [`QualityError::UntangleIncomplete`] (exit code 1) when inverted
/// cells remain after `max_sweeps`
/// (for instance a cell whose vertices are all prescribed).
pub fn untangle<const D: usize>(
    mesh: &mut Mesh<D>,
    opts: &UntangleOptions,
) -> Result<UntangleReport>
where
    Dim<D>: Dimension<D>,
{
    super::on_pool(|| {
        if let Some(p) = mesh
            .points
            .iter()
            .position(|p| p.iter().any(|c| !c.is_finite()))
        {
            return Err(QualityError::UntangleNonFinite { point: p }.into());
        }
        let bad_cells = |m: &Mesh<D>| (0..m.n_cells()).filter(|&c| is_bad(m, c)).count();
        let inverted_before = bad_cells(mesh);
        let mut report = UntangleReport {
            inverted_before,
            inverted_after: inverted_before,
            sweeps: 0,
        };
        if inverted_before == 0 {
            return Ok(report);
        }
        let w_det = <Dim<D>>::reference_det();
        let beta: Vec<f64> = (0..mesh.n_cells())
            .map(|c| {
                let x = mesh.cell_points(c);
                let l2 = <Dim<D>>::EDGES
                    .iter()
                    .map(|e| (x[e[0]] - x[e[1]]).norm_squared())
                    .sum::<f64>()
                    / <Dim<D>>::EDGES.len() as f64;
                opts.beta * w_det * l2.powf(D as f64 / 2.0)
            })
            .collect();
        let stars = Stars::new(mesh);
        while report.sweeps < opts.max_sweeps && report.inverted_after > 0 {
            report.sweeps += 1;
            // The free vertices of the cells below target, and of their neighbours' cells once
            // a sweep has not been enough.
            let mut verts: Vec<usize> = Vec::new();
            let mut mark = vec![false; mesh.n_points()];
            for (c, &b) in beta.iter().enumerate() {
                if mesh.cell_det(c) < b && (report.sweeps > 1 || is_bad(mesh, c)) {
                    for &v in mesh.cell(c) {
                        let v = v as usize;
                        if !mesh.is_prescribed(v) && !mark[v] {
                            mark[v] = true;
                            verts.push(v);
                        }
                    }
                }
            }
            if verts.is_empty() {
                break;
            }
            for v in verts {
                relax_vertex(mesh, &stars, v, &beta);
            }
            report.inverted_after = bad_cells(mesh);
        }
        if report.inverted_after > 0 {
            return Err(QualityError::UntangleIncomplete {
                left: report.inverted_after,
                before: report.inverted_before,
                sweeps: report.sweeps,
            }
            .into());
        }
        Ok(report)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn untangles_a_folded_grid_and_keeps_the_boundary() {
        // A 4x4 grid with one interior vertex pushed across its neighbours.
        let n = 4;
        let mut p = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                p.push(Point::<2>::new(i as f64, j as f64));
            }
        }
        let w = (n + 1) as u32;
        let mut cells = Vec::new();
        for j in 0..n as u32 {
            for i in 0..n as u32 {
                let a = j * w + i;
                cells.extend([a, a + 1, a + w + 1, a, a + w + 1, a + w]);
            }
        }
        let mut m = Mesh::new(p, cells, None, false).unwrap();
        let before = m.clone();
        let v = (2 * w + 2) as usize;
        m.points[v] = Point::<2>::new(3.6, 1.3);
        let bad = (0..m.n_cells()).filter(|&c| m.cell_det(c) <= 0.0).count();
        assert!(bad > 0);
        let r = untangle(&mut m, &UntangleOptions::default()).unwrap();
        assert_eq!(r.inverted_before, bad);
        assert_eq!(r.inverted_after, 0);
        assert!((0..m.n_cells()).all(|c| m.cell_det(c) > 0.0));
        for q in before.prescribed() {
            assert_eq!(before.points[q], m.points[q]);
        }
    }
}
