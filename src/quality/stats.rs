//! The statistics of the paper's tables: min, avg, rms, max and (population) std of the inverse
//! mean ratio over the valid cells, the inverted count, a histogram and the angle range.

use super::metric::{inverse_mean_ratio, CellQuality};
use crate::geometry::{simplex_angles, Dim, Dimension, Mesh};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Histogram bin edges: bins of 0.2 from 1 to 3, then one bin for everything above 3.
pub const HISTOGRAM_EDGES: [f64; 11] = [1.0, 1.2, 1.4, 1.6, 1.8, 2.0, 2.2, 2.4, 2.6, 2.8, 3.0];

/// The inverse mean ratio of every cell, computed in parallel.
pub fn cell_qualities<const D: usize>(mesh: &Mesh<D>) -> Vec<CellQuality>
where
    Dim<D>: Dimension<D>,
{
    (0..mesh.n_cells())
        .into_par_iter()
        .with_min_len(4096)
        .map(|c| {
            let x = mesh.cell_points(c);
            inverse_mean_ratio(&x[..D + 1])
        })
        .collect()
}

/// Quality statistics of a mesh, as in the paper's Tables 1-4. Inverted cells are left out of
/// every figure except `inverted`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QualityStats {
    /// Number of cells.
    pub cells: usize,
    /// Number of inverted (or degenerate) cells, not included in the other figures.
    pub inverted: usize,
    /// Smallest inverse mean ratio.
    pub min: f64,
    /// Mean.
    pub avg: f64,
    /// Root mean square.
    pub rms: f64,
    /// Largest inverse mean ratio (the worst cell).
    pub max: f64,
    /// Population standard deviation.
    pub std: f64,
    /// Cells per bin of [`HISTOGRAM_EDGES`]: `[1, 1.2)`, ..., `[2.8, 3)`, then `>= 3`.
    pub histogram: [usize; 11],
    /// Smallest angle in degrees (interior angle in 2D, dihedral angle in 3D).
    pub min_angle: f64,
    /// Largest angle in degrees.
    pub max_angle: f64,
}

impl QualityStats {
    /// Statistics of a mesh.
    pub fn of<const D: usize>(mesh: &Mesh<D>) -> Self
    where
        Dim<D>: Dimension<D>,
    {
        let q = cell_qualities(mesh);
        let (min_angle, max_angle) = (0..mesh.n_cells())
            .into_par_iter()
            .with_min_len(4096)
            .filter(|&c| !q[c].inverted)
            .map(|c| {
                let x = mesh.cell_points(c);
                simplex_angles(&x[..D + 1])
            })
            .reduce(
                || (f64::INFINITY, f64::NEG_INFINITY),
                |a, b| (a.0.min(b.0), a.1.max(b.1)),
            );
        let mut s = Self::from_qualities(&q);
        s.min_angle = min_angle;
        s.max_angle = max_angle;
        s
    }

    /// Statistics of given cell qualities (angles left NaN).
    pub fn from_qualities(q: &[CellQuality]) -> Self {
        let valid: Vec<f64> = q.iter().filter(|c| !c.inverted).map(|c| c.q).collect();
        let n = valid.len() as f64;
        let (mut min, mut max, mut sum, mut sum2) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0.0);
        let mut histogram = [0usize; 11];
        for &v in &valid {
            min = min.min(v);
            max = max.max(v);
            sum += v;
            sum2 += v * v;
            let bin = if v >= 3.0 {
                10
            } else {
                (((v - 1.0) / 0.2).floor().max(0.0) as usize).min(9)
            };
            histogram[bin] += 1;
        }
        let avg = sum / n;
        // Two-pass variance for accuracy.
        let var = valid.iter().map(|v| (v - avg) * (v - avg)).sum::<f64>() / n;
        QualityStats {
            cells: q.len(),
            inverted: q.len() - valid.len(),
            min,
            avg,
            rms: (sum2 / n).sqrt(),
            max,
            std: var.sqrt(),
            histogram,
            min_angle: f64::NAN,
            max_angle: f64::NAN,
        }
    }

    /// The paper's table row: `min avg rms max std` with the precision of its tables.
    pub fn table_row(&self) -> String {
        format!(
            "{:.5} | {:.5} | {:.5} | {:.4} | {:.5}",
            self.min, self.avg, self.rms, self.max, self.std
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Point;

    #[test]
    fn statistics_of_known_values() {
        let q: Vec<CellQuality> = [1.0, 1.1, 1.5, 4.0]
            .iter()
            .map(|&q| CellQuality { q, inverted: false })
            .chain([CellQuality {
                q: 9.0,
                inverted: true,
            }])
            .collect();
        let s = QualityStats::from_qualities(&q);
        assert_eq!(s.cells, 5);
        assert_eq!(s.inverted, 1);
        assert_eq!(s.min, 1.0);
        assert_eq!(s.max, 4.0);
        assert!((s.avg - 1.9).abs() < 1e-15);
        let rms = ((1.0 + 1.21 + 2.25 + 16.0) / 4.0f64).sqrt();
        assert!((s.rms - rms).abs() < 1e-15);
        let std = ((0.81 + 0.64 + 0.16 + 4.41) / 4.0f64).sqrt();
        assert!((s.std - std).abs() < 1e-15);
        assert_eq!(s.histogram, [2, 0, 1, 0, 0, 0, 0, 0, 0, 0, 1]);
    }

    #[test]
    fn square_mesh_statistics() {
        let p = vec![
            Point::<2>::new(0.0, 0.0),
            Point::<2>::new(1.0, 0.0),
            Point::<2>::new(1.0, 1.0),
            Point::<2>::new(0.0, 1.0),
        ];
        let m = Mesh::<2>::new(p, vec![0, 1, 2, 0, 2, 3], None, false).unwrap();
        let s = QualityStats::of(&m);
        let q = 2.0 / 3f64.sqrt();
        assert!((s.min - q).abs() < 1e-15 && (s.max - q).abs() < 1e-15);
        assert!((s.min_angle - 45.0).abs() < 1e-12 && (s.max_angle - 90.0).abs() < 1e-12);
        assert_eq!(s.std, 0.0);
    }
}
