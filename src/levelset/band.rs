//! The values of the voxels next to a front, fitted to its crossings.
//!
//! The distance of each such voxel to the plane through its nearest crossing along each axis
//! is exact for a flat front, but on a curved one the linear interpolation of two neighbours'
//! values no longer crosses zero where the front cuts their segment: at a convex part an
//! outside voxel with one inside neighbour holds the whole distance along the axis while that
//! neighbour, cut along two axes, holds less, and the interpolated crossing moves inward
//! (small parts lose area at every re-initialisation). [`fit_crossings`] moves the values, by
//! least squares, so that every cut segment's interpolant crosses zero at its crossing, held
//! near the plane distances by a weak anchor.

/// A pair of face neighbours on either side of the front: the first, the second, and the
/// crossing's fraction of the way from the first.
pub(super) type Cut = (usize, usize, f64);

/// Weight of the plane distances against the crossings (the crossings win).
const ANCHOR: f64 = 0.05;

/// Conjugate-gradient steps of the fit (the system is small: one unknown per band voxel).
const STEPS: usize = 60;

/// Fits the unsigned band values `u` (finite on the voxels next to the front) so that along
/// every cut `(a, b, f)` the signed values (negative where `inside`) satisfy
/// `(1 - f) phi_a + f phi_b = 0`, in least squares with the anchor `ANCHOR (phi - phi_0)^2` to
/// the starting values. A value never changes sign: one the fit would flip, or bring under
/// `1e-3 h`, is held at `1e-3 h`.
pub(super) fn fit_crossings(u: &mut [f64], inside: &[bool], cuts: &[Cut], h: f64) {
    let band: Vec<usize> = (0..u.len()).filter(|&i| u[i].is_finite()).collect();
    if band.is_empty() || cuts.is_empty() {
        return;
    }
    let mut at = vec![u32::MAX; u.len()];
    for (q, &i) in band.iter().enumerate() {
        at[i] = q as u32;
    }
    // Cuts on the band's numbering (both ends of a cut are band voxels).
    let local: Vec<(usize, usize, f64)> = cuts
        .iter()
        .map(|&(a, b, f)| (at[a] as usize, at[b] as usize, f))
        .collect();
    let sign = |i: usize| if inside[i] { -1.0 } else { 1.0 };
    let start: Vec<f64> = band.iter().map(|&i| sign(i) * u[i]).collect();
    let rhs: Vec<f64> = start.iter().map(|v| ANCHOR * v).collect();
    let x = conjugate_gradient(&local, &rhs, start);
    let floor = 1e-3 * h;
    for (q, &i) in band.iter().enumerate() {
        let v = sign(i) * x[q];
        u[i] = if v.is_finite() { v.max(floor) } else { u[i] };
    }
}

/// `ANCHOR x + sum over cuts of c (c . x)`, with `c` the cut's row `(1 - f, f)`.
fn apply(cuts: &[(usize, usize, f64)], x: &[f64]) -> Vec<f64> {
    let mut y: Vec<f64> = x.iter().map(|v| ANCHOR * v).collect();
    for &(a, b, f) in cuts {
        let r = (1.0 - f) * x[a] + f * x[b];
        y[a] += (1.0 - f) * r;
        y[b] += f * r;
    }
    y
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Conjugate gradients on the symmetric positive definite normal equations of the fit (the
/// anchor makes them definite), from `x`.
fn conjugate_gradient(cuts: &[(usize, usize, f64)], rhs: &[f64], mut x: Vec<f64>) -> Vec<f64> {
    let ax = apply(cuts, &x);
    let mut r: Vec<f64> = rhs.iter().zip(&ax).map(|(b, a)| b - a).collect();
    let mut p = r.clone();
    let mut rr = dot(&r, &r);
    let stop = 1e-20 * dot(rhs, rhs).max(1e-300);
    for _ in 0..STEPS {
        if rr <= stop {
            break;
        }
        let ap = apply(cuts, &p);
        let alpha = rr / dot(&p, &ap);
        for q in 0..x.len() {
            x[q] += alpha * p[q];
            r[q] -= alpha * ap[q];
        }
        let next = dot(&r, &r);
        let beta = next / rr;
        rr = next;
        for q in 0..p.len() {
            p[q] = r[q] + beta * p[q];
        }
    }
    x
}
