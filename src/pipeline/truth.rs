//! The tracked ventricle boundary against the true one (phantoms): mean and Hausdorff
//! distance between the tracked vertices (and points on their facets) and the zero level set
//! of the true mask's signed distance.

use rayon::prelude::*;

use super::{Segmented, TrackError};
use crate::geometry::{barycentric_lattice, Dim, Dimension, Point, Surface};
use crate::image::Volume;
use crate::io::record::TruthDistance;
use crate::levelset::{self, Contour, GridMap};
use crate::Result;

/// Distances between the ventricle points of `s` (those nearer the ventricles than the outer
/// boundary) and the boundary of the `truth` mask.
pub fn truth_distance<const D: usize>(
    s: &Surface<D>,
    d: &Segmented,
    truth: &Volume,
) -> Result<Option<TruthDistance>>
where
    Dim<D>: Dimension<D> + Contour<D>,
{
    let sd = levelset::signed_distance(truth).ok_or(TrackError::TruthEmpty)?;
    let (Some(map), Some(map_d)) = (GridMap::<D>::of(&sd), GridMap::<D>::of(&d.phi)) else {
        return Ok(None);
    };
    let is_ventricle = |p: &Point<D>| {
        let (phi, _) = levelset::sample(&d.phi, &map_d, p);
        let (psi, _) = levelset::sample(&d.psi, &map_d, p);
        phi.abs() <= psi.abs()
    };
    let tracked: Vec<Point<D>> = s
        .points
        .iter()
        .filter(|p| is_ventricle(p))
        .copied()
        .collect();
    if tracked.is_empty() {
        return Ok(None);
    }
    // The tracked boundary between its vertices too, for the distance from the true boundary.
    let mut on_facets: Vec<Point<D>> = Vec::new();
    for f in s.facets.chunks_exact(D) {
        let v: Vec<Point<D>> = f.iter().map(|&i| s.points[i as usize]).collect();
        if v.iter().all(is_ventricle) {
            on_facets.extend(barycentric_lattice(&v, 4));
        }
    }
    let (mut far, mut sum) = (0.0f64, 0.0);
    for p in &tracked {
        let v = levelset::sample(&sd, &map, p).0.abs();
        far = far.max(v);
        sum += v;
    }
    let true_boundary = levelset::contour::<D>(&sd, 0.0)?;
    let back = true_boundary
        .points
        .par_iter()
        .map(|q| {
            on_facets
                .iter()
                .chain(&tracked)
                .map(|p| (p - q).norm())
                .fold(f64::INFINITY, f64::min)
        })
        .reduce(|| 0.0, f64::max);
    let h = levelset::min_spacing(&sd);
    let mean = sum / tracked.len() as f64;
    let haus = far.max(back);
    Ok(Some(TruthDistance {
        mean_mm: mean,
        hausdorff_mm: haus,
        mean_px: mean / h,
        hausdorff_px: haus / h,
    }))
}
