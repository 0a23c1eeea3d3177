//! Distance transforms: the signed distance of a mask (on the image module's exact Euclidean
//! distance transform, Felzenszwalb-Huttenlocher, separable, O(n)), and
//! re-initialisation of a level set to a signed distance by fast sweeping (Zhao 2005), which keeps
//! the zero level set where it is.
//!
//! Sign convention (everywhere in ventrack): `phi < 0` inside, `phi > 0` outside, the zero level
//! set is the boundary. Distances are in world units (the grid spacing is honoured per axis).

use super::band::Cut;
pub use crate::image::distance_transform_edt;
use crate::image::Volume;

/// Signed distance of a mask (`value > 0.5` inside, so both 0/1 and 0/255 masks work): for an
/// outside voxel, its distance to the nearest inside voxel minus `h / 2`; for an inside voxel,
/// minus its distance to the nearest outside voxel plus `h / 2`, with `h` the smallest spacing.
/// Neighbours across the boundary thus hold `-h/2` and `+h/2` and the zero level set passes half
/// way between them. An empty or full mask has no boundary: `None`.
pub fn signed_distance(mask: &Volume) -> Option<Volume> {
    let inside: Vec<bool> = mask.data.iter().map(|&v| v > 0.5).collect();
    signed_distance_of(&inside, mask)
}

/// [`signed_distance`] of a boolean inside set on the grid of `like`.
pub fn signed_distance_of(inside: &[bool], like: &Volume) -> Option<Volume> {
    let n_in = inside.iter().filter(|&&b| b).count();
    if n_in == 0 || n_in == inside.len() {
        return None;
    }
    let h = min_spacing(like);
    let d_to_in = distance_transform_edt(inside, like.dims, like.spacing);
    let outside: Vec<bool> = inside.iter().map(|&b| !b).collect();
    let d_to_out = distance_transform_edt(&outside, like.dims, like.spacing);
    let data = inside
        .iter()
        .zip(d_to_in.iter().zip(&d_to_out))
        .map(|(&b, (&di, &dout))| {
            if b {
                (-(dout - 0.5 * h)) as f32
            } else {
                (di - 0.5 * h) as f32
            }
        })
        .collect();
    Some(like.with_data(data))
}

/// The smallest grid spacing over the axes in use.
pub fn min_spacing(v: &Volume) -> f64 {
    let mut h = f64::INFINITY;
    for a in 0..3 {
        if v.dims[a] > 1 {
            h = h.min(v.spacing[a]);
        }
    }
    if h.is_finite() {
        h
    } else {
        v.spacing[0]
    }
}

/// Re-initialises a level set to a signed distance function without moving its zero level set:
/// voxels next to a sign change keep the distance to the linearly interpolated crossing (the
/// distance to the plane through the crossings along each axis), every other voxel gets the
/// viscosity solution of `|grad u| = 1` by fast sweeping (2^dim Gauss-Seidel sweeps, Godunov
/// upwind, per-axis spacing). Returns `None` if the level set has no zero crossing.
pub fn redistance(phi: &Volume) -> Option<Volume> {
    let p = &phi.data;
    let inside: Vec<bool> = p.iter().map(|&v| v < 0.0).collect();
    let h = phi.spacing;
    signed_from_crossings(phi, &inside, false, |a, b, axis| {
        let (a, b) = (p[a] as f64, p[b] as f64);
        h[axis] * a.abs() / (a - b).abs().max(1e-300)
    })
}

/// The signed distance (negative where `inside`) to a front given by its crossings: for every
/// pair of face neighbours `a`, `b` on either side, `crossing(a, b, axis)` is the distance
/// (world units, within the pair's spacing) from `a`'s centre to where the front cuts the
/// segment between them. The voxels next to the front keep the distance to the plane through
/// their crossings along each axis; every other voxel gets the fast-sweeping solution. `None`
/// without a pair on either side. With `fit`, the band values are fitted to the crossings
/// ([`super::band::fit_crossings`]) so that a curved front is not moved inward.
pub(super) fn signed_from_crossings(
    like: &Volume,
    inside: &[bool],
    fit: bool,
    crossing: impl Fn(usize, usize, usize) -> f64,
) -> Option<Volume> {
    let (mut u, frozen, cuts) = crossing_band(like, inside, crossing)?;
    if fit {
        super::band::fit_crossings(&mut u, inside, &cuts, min_spacing(like));
    }
    fast_sweep(&mut u, &frozen, like.dims, like.spacing);
    let data = u
        .iter()
        .zip(inside)
        .map(|(&d, &b)| if b { -d as f32 } else { d as f32 })
        .collect();
    Some(like.with_data(data))
}

/// The unsigned distances of the voxels next to the front (to the plane through their nearest
/// crossing along each axis, see [`signed_from_crossings`]), infinite elsewhere, which voxels
/// they are (frozen for the sweeps), and every cut pair with its crossing's fraction of the way
/// from the first. `None` without a pair on either side.
fn crossing_band(
    like: &Volume,
    inside: &[bool],
    crossing: impl Fn(usize, usize, usize) -> f64,
) -> Option<(Vec<f64>, Vec<bool>, Vec<Cut>)> {
    let [nx, ny, nz] = like.dims;
    let n = like.len();
    let strides = [1isize, nx as isize, (nx * ny) as isize];
    let h = like.spacing;
    let mut u = vec![f64::INFINITY; n];
    let mut frozen = vec![false; n];
    let mut cuts: Vec<Cut> = Vec::new();
    let mut any = false;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let idx = like.index(i, j, k);
                let c = [i, j, k];
                let mut inv2 = 0.0;
                for axis in 0..3 {
                    let mut tmin = f64::INFINITY;
                    for dir in [-1isize, 1] {
                        let cc = c[axis] as isize + dir;
                        if cc < 0 || cc >= like.dims[axis] as isize {
                            continue;
                        }
                        let nb = (idx as isize + dir * strides[axis]) as usize;
                        if inside[idx] != inside[nb] {
                            let t = crossing(idx, nb, axis);
                            tmin = tmin.min(t);
                            if idx < nb {
                                cuts.push((idx, nb, (t / h[axis]).clamp(0.0, 1.0)));
                            }
                        }
                    }
                    if tmin.is_finite() {
                        let t = tmin.max(1e-12 * h[axis]);
                        inv2 += 1.0 / (t * t);
                    }
                }
                if inv2 > 0.0 {
                    u[idx] = 1.0 / inv2.sqrt();
                    frozen[idx] = true;
                    any = true;
                }
            }
        }
    }
    any.then_some((u, frozen, cuts))
}

/// Fast sweeping: `2^dim` Gauss-Seidel sweeps of the Godunov upwind update of `|grad u| = 1`
/// over the voxels not `frozen`, with per-axis spacing `h`.
fn fast_sweep(u: &mut [f64], frozen: &[bool], dims: [usize; 3], h: [f64; 3]) {
    let [nx, ny, nz] = dims;
    let strides = [1isize, nx as isize, (nx * ny) as isize];
    let n_dirs = if nz > 1 { 8 } else { 4 };
    for sweep in 0..n_dirs {
        let rev = [sweep & 1 != 0, sweep & 2 != 0, sweep & 4 != 0];
        for kk in 0..nz {
            let k = if rev[2] { nz - 1 - kk } else { kk };
            for jj in 0..ny {
                let j = if rev[1] { ny - 1 - jj } else { jj };
                for ii in 0..nx {
                    let i = if rev[0] { nx - 1 - ii } else { ii };
                    let idx = i + nx * (j + ny * k);
                    if frozen[idx] {
                        continue;
                    }
                    let c = [i, j, k];
                    // Smallest neighbour per axis, with its spacing.
                    let mut a = [(f64::INFINITY, 1.0); 3];
                    let mut m = 0;
                    for axis in 0..3 {
                        if dims[axis] <= 1 {
                            continue;
                        }
                        let mut best = f64::INFINITY;
                        if c[axis] > 0 {
                            best = best.min(u[(idx as isize - strides[axis]) as usize]);
                        }
                        if c[axis] + 1 < dims[axis] {
                            best = best.min(u[(idx as isize + strides[axis]) as usize]);
                        }
                        if best.is_finite() {
                            a[m] = (best, h[axis]);
                            m += 1;
                        }
                    }
                    if m == 0 {
                        continue;
                    }
                    let x = godunov(&mut a[..m]);
                    if x < u[idx] {
                        u[idx] = x;
                    }
                }
            }
        }
    }
}

/// The upwind solution `x` of `sum ((x - a_i) / h_i)^2 = 1` over the smallest neighbour values
/// `a_i` (with their spacings `h_i`) that stay below `x`; sorts `a`.
fn godunov(a: &mut [(f64, f64)]) -> f64 {
    let m = a.len();
    a.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut x = a[0].0 + a[0].1;
    for q in 2..=m {
        if x <= a[q - 1].0 {
            break;
        }
        let (mut s1, mut s2, mut s0) = (0.0, 0.0, -1.0);
        for &(ai, hi) in &a[..q] {
            let w = 1.0 / (hi * hi);
            s2 += w;
            s1 += -2.0 * ai * w;
            s0 += ai * ai * w;
        }
        let disc = s1 * s1 - 4.0 * s2 * s0;
        if disc < 0.0 {
            break;
        }
        x = (-s1 + disc.sqrt()) / (2.0 * s2);
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn brute(features: &[bool], dims: [usize; 3], sp: [f64; 3]) -> Vec<f64> {
        let mut out = vec![f64::INFINITY; features.len()];
        let idx = |i: usize, j: usize, k: usize| i + dims[0] * (j + dims[1] * k);
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let mut best = f64::INFINITY;
                    for c in 0..dims[2] {
                        for b in 0..dims[1] {
                            for a in 0..dims[0] {
                                if features[idx(a, b, c)] {
                                    let d = ((i as f64 - a as f64) * sp[0]).powi(2)
                                        + ((j as f64 - b as f64) * sp[1]).powi(2)
                                        + ((k as f64 - c as f64) * sp[2]).powi(2);
                                    best = best.min(d);
                                }
                            }
                        }
                    }
                    out[idx(i, j, k)] = best.sqrt();
                }
            }
        }
        out
    }

    #[test]
    fn edt_matches_brute_force_2d_and_3d_anisotropic() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for (dims, sp) in [
            ([17, 13, 1], [1.0, 1.0, 1.0]),
            ([9, 11, 7], [0.7, 1.3, 2.1]),
        ] {
            let n = dims[0] * dims[1] * dims[2];
            let f: Vec<bool> = (0..n).map(|_| rng.gen_bool(0.05)).collect();
            let fast = distance_transform_edt(&f, dims, sp);
            let slow = brute(&f, dims, sp);
            for (a, b) in fast.iter().zip(&slow) {
                assert!((a - b).abs() < 1e-9, "{a} vs {b}");
            }
        }
    }

    #[test]
    fn edt_without_features_is_infinite() {
        let d = distance_transform_edt(&[false; 6], [3, 2, 1], [1.0; 3]);
        assert!(d.iter().all(|x| x.is_infinite()));
    }

    fn disk_phi(n: usize, r: f64) -> Volume {
        let mut v = Volume::filled([n, n, 1], 0.0);
        let c = (n as f64 - 1.0) / 2.0 + 0.3;
        for j in 0..n {
            for i in 0..n {
                let d = ((i as f64 - c).powi(2) + (j as f64 - c).powi(2)).sqrt() - r;
                let idx = v.index(i, j, 0);
                // A level set with the right zero set but not a distance function.
                v.data[idx] = (d * (1.0 + 0.5 * (i as f64 / n as f64))).powi(3) as f32;
            }
        }
        v
    }

    #[test]
    fn redistance_gives_distance_and_keeps_zero_set() {
        let n = 48;
        let r = 14.0;
        let phi = disk_phi(n, r);
        let sd = redistance(&phi).unwrap();
        let c = (n as f64 - 1.0) / 2.0 + 0.3;
        let mut worst: f64 = 0.0;
        for j in 0..n {
            for i in 0..n {
                let exact = ((i as f64 - c).powi(2) + (j as f64 - c).powi(2)).sqrt() - r;
                let got = sd.get(i, j, 0) as f64;
                assert_eq!(got < 0.0, phi.get(i, j, 0) < 0.0);
                worst = worst.max((got - exact).abs());
            }
        }
        // First-order fast sweeping on a circle of radius 14: well under a pixel.
        assert!(worst < 0.7, "worst error {worst}");
    }

    #[test]
    fn signed_distance_of_mask_is_half_pixel_at_boundary() {
        let mut m = Volume::filled([10, 10, 3], 0.0);
        for k in 0..3 {
            for j in 3..7 {
                for i in 2..8 {
                    let idx = m.index(i, j, k);
                    m.data[idx] = 1.0;
                }
            }
        }
        let sd = signed_distance(&m).unwrap();
        assert_eq!(sd.get(2, 4, 1), -0.5);
        assert_eq!(sd.get(1, 4, 1), 0.5);
        assert_eq!(sd.get(0, 4, 1), 1.5);
        assert!(sd.get(4, 4, 1) < -1.0);
        assert!(signed_distance(&Volume::filled([4, 4, 1], 0.0)).is_none());
        assert!(signed_distance(&Volume::filled([4, 4, 1], 1.0)).is_none());
    }
}
