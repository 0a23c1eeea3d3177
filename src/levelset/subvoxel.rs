//! The level set of a segmentation with its zero set where the image puts the boundary.
//!
//! The signed distance of a binary mask ([`super::signed_distance`]) crosses zero half way
//! between an inside and an outside voxel centre: a staircase whose contour cuts the corners,
//! so that small parts lose area or volume in proportion to their perimeter (more so on thick
//! slices). A scan with partial volume crosses the segmentation's threshold at the boundary
//! itself, between those two centres. [`subvoxel_distance`] keeps the mask's sign (which
//! voxels are inside, its components and topology) and moves only each crossing between an
//! inside and an outside face neighbour to where the image, interpolated linearly between the
//! two, meets the threshold; then re-initialises to a signed distance (world units) as
//! [`super::redistance`] does.

use super::distance::signed_from_crossings;
use super::LevelSetError;
use crate::image::{Side, Volume};
use crate::Result;

/// The closest a crossing comes to a voxel centre, as a fraction of the pair's spacing: keeps
/// that voxel off the zero set (no degenerate facet), its sign the mask's.
const FLOOR: f64 = 0.02;

/// The signed distance (world units, `< 0` inside) to the front of `mask` (`> 0.5` inside),
/// each crossing between an inside and an outside face neighbour placed where `image` meets
/// `threshold` on the segment between them when the two values are on the mask's sides of it
/// (`side` tells which is inside), half way otherwise (noise, a filled hole, a seed choice, a NaN value).
/// Every voxel keeps the mask's sign. `Ok(None)` for a mask without boundary (empty or full).
/// Errors (bad input): an image on another grid.
pub fn subvoxel_distance(
    mask: &Volume,
    image: &Volume,
    threshold: f64,
    side: Side,
) -> Result<Option<Volume>> {
    if mask.dims != image.dims {
        return Err(LevelSetError::ImageSize {
            mask: mask.dims,
            image: image.dims,
        }
        .into());
    }
    let inside: Vec<bool> = mask.data.iter().map(|&v| v > 0.5).collect();
    // How far past the threshold toward the outside: <= 0 on the inside's side.
    let past: Vec<f64> = image
        .data
        .iter()
        .map(|&v| match side {
            Side::Below => v as f64 - threshold,
            Side::Above => threshold - v as f64,
        })
        .collect();
    let h = mask.spacing;
    Ok(signed_from_crossings(mask, &inside, true, |a, b, axis| {
        h[axis] * crossing_fraction(past[a], past[b], inside[a])
    }))
}

/// Where the image meets the threshold between voxel `a` and its neighbour `b` across the
/// mask's front, as a fraction of the way from `a` (`ga`, `gb`: how far past the threshold
/// toward the outside; `a_in`: `a` is inside): linear between the two when the inside's value
/// is on the inside's side and the outside's on the outside's, else one half.
fn crossing_fraction(ga: f64, gb: f64, a_in: bool) -> f64 {
    let (gi, go) = if a_in { (ga, gb) } else { (gb, ga) };
    if !(gi <= 0.0 && go >= 0.0 && go > gi) {
        return 0.5;
    }
    (ga.abs() / (go - gi)).clamp(FLOOR, 1.0 - FLOOR)
}

/// `image` smoothed by a Gaussian of standard deviation `sigma` (world units) along every axis
/// in use (so in fewer voxels along a thick slice's axis), borders replicated; `sigma <= 0` or
/// under a tenth of a voxel along an axis leaves that axis as it is.
pub fn gaussian_smooth(image: &Volume, sigma: f64) -> Volume {
    let mut cur = image.data.clone();
    for axis in 0..3 {
        let s = sigma / image.spacing[axis];
        if image.dims[axis] > 1 && s >= 0.1 {
            cur = smooth_axis(&cur, image.dims, axis, &kernel(s));
        }
    }
    image.with_data(cur)
}

/// The normalised Gaussian of standard deviation `s` voxels, out to three of them.
fn kernel(s: f64) -> Vec<f64> {
    let r = (3.0 * s).ceil() as isize;
    let w: Vec<f64> = (-r..=r)
        .map(|x| (-(x * x) as f64 / (2.0 * s * s)).exp())
        .collect();
    let total: f64 = w.iter().sum();
    w.iter().map(|v| v / total).collect()
}

/// One pass of the odd kernel `w` along `axis`, borders replicated.
fn smooth_axis(src: &[f32], dims: [usize; 3], axis: usize, w: &[f64]) -> Vec<f32> {
    let stride = [1, dims[0], dims[0] * dims[1]][axis];
    let n = dims[axis] as isize;
    let r = (w.len() / 2) as isize;
    let mut out = vec![0f32; src.len()];
    for (idx, o) in out.iter_mut().enumerate() {
        let c = ((idx / stride) % dims[axis]) as isize;
        let base = idx - c as usize * stride;
        let mut acc = 0.0;
        for (q, &wq) in w.iter().enumerate() {
            let t = (c + q as isize - r).clamp(0, n - 1) as usize;
            acc += wq * src[base + t * stride] as f64;
        }
        *o = acc as f32;
    }
    out
}

/// Test scans: a ball rendered with partial volume, as the phantoms do.
#[cfg(test)]
pub(crate) mod testing {
    use crate::image::Volume;
    use rand::{Rng, SeedableRng};

    /// CSF and tissue levels of [`ball`]; its threshold is half way.
    pub const LEVELS: (f32, f32) = (80.0, 210.0);

    /// An image on `dims` (unit voxels) of a ball of radius `r` at `c` (voxel coordinates):
    /// every voxel the mix of CSF and tissue by its coverage (`sub^dim` samples), plus
    /// Gaussian noise of `sigma` from `seed`; and the true measure (the summed coverage).
    pub fn ball(dims: [usize; 3], c: [f64; 3], r: f64, sigma: f64, seed: u64) -> (Volume, f64) {
        let sub = 8;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        // Box-Muller.
        let mut noise = move || {
            let (u, v): (f64, f64) = (rng.gen_range(1e-12..1.0), rng.gen());
            sigma * (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        let mut img = Volume::filled(dims, 0.0);
        let axes = |n: usize| if n > 1 { sub } else { 1 };
        let (sx, sy, sz) = (axes(dims[0]), axes(dims[1]), axes(dims[2]));
        let mut total = 0.0;
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let mut hits = 0;
                    for (a, b, e) in itertools(sx, sy, sz) {
                        let at = |v: usize, s: usize, q: usize| {
                            v as f64
                                + if s > 1 {
                                    (q as f64 + 0.5) / s as f64 - 0.5
                                } else {
                                    0.0
                                }
                        };
                        let p = [at(i, sx, a), at(j, sy, b), at(k, sz, e)];
                        let d2: f64 = (0..3).map(|x| (p[x] - c[x]).powi(2)).sum();
                        hits += usize::from(d2 < r * r);
                    }
                    let cov = hits as f64 / (sx * sy * sz) as f64;
                    total += cov;
                    let v = LEVELS.1 as f64 + (LEVELS.0 - LEVELS.1) as f64 * cov;
                    let n = noise();
                    img.set(i, j, k, (v + n) as f32);
                }
            }
        }
        (img, total)
    }

    fn itertools(a: usize, b: usize, c: usize) -> impl Iterator<Item = (usize, usize, usize)> {
        (0..c).flat_map(move |z| (0..b).flat_map(move |y| (0..a).map(move |x| (x, y, z))))
    }

    /// The threshold half way between the levels.
    pub fn halfway() -> f64 {
        0.5 * (LEVELS.0 + LEVELS.1) as f64
    }

    /// The voxels at or below the threshold: the segmentation.
    pub fn mask_of(img: &Volume) -> Volume {
        let t = halfway() as f32;
        img.with_data(
            img.data
                .iter()
                .map(|&v| f32::from(u8::from(v <= t)))
                .collect(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::testing::{ball, halfway, mask_of};
    use super::*;
    use crate::levelset::{contour, redistance, signed_distance};

    fn enclosed<const D: usize>(phi: &Volume) -> f64
    where
        crate::geometry::Dim<D>: crate::levelset::Contour<D> + crate::geometry::Dimension<D>,
    {
        contour::<D>(phi, 0.0).unwrap().enclosed_measure().abs()
    }

    /// Mean distance of the contour's points from the sphere of radius `r` at `c`.
    fn radial_error<const D: usize>(phi: &Volume, c: [f64; 3], r: f64) -> f64
    where
        crate::geometry::Dim<D>: crate::levelset::Contour<D> + crate::geometry::Dimension<D>,
    {
        let s = contour::<D>(phi, 0.0).unwrap();
        let d: f64 = s
            .points
            .iter()
            .map(|p| ((0..D).map(|a| (p[a] - c[a]).powi(2)).sum::<f64>().sqrt() - r).abs())
            .sum();
        d / s.points.len() as f64
    }

    fn signs_are_the_masks(phi: &Volume, mask: &Volume) {
        for (p, m) in phi.data.iter().zip(&mask.data) {
            assert_eq!(*p < 0.0, *m > 0.5);
        }
    }

    /// A noisy partial-volume ball of radius `r` at `c`, and its sub-voxel level set against
    /// the binary one: the sub-voxel one's relative area or volume error, then the radial
    /// error of each, and a line that says all three with the binary one's measure error.
    fn against_binary<const D: usize>(
        dims: [usize; 3],
        c: [f64; 3],
        r: f64,
        seed: u64,
    ) -> (f64, f64, f64, String)
    where
        crate::geometry::Dim<D>: crate::levelset::Contour<D> + crate::geometry::Dimension<D>,
    {
        let (img, truth) = ball(dims, c, r, 3.0, seed);
        let mask = mask_of(&img);
        let phi = subvoxel_distance(&mask, &img, halfway(), Side::Below)
            .unwrap()
            .unwrap();
        signs_are_the_masks(&phi, &mask);
        let bin = signed_distance(&mask).unwrap();
        let sub = enclosed::<D>(&phi) / truth - 1.0;
        let binary = enclosed::<D>(&bin) / truth - 1.0;
        let (e_sub, e_bin) = (radial_error::<D>(&phi, c, r), radial_error::<D>(&bin, c, r));
        let says = format!("measure {sub:+.4} ({binary:+.4}), radial {e_sub:.4} ({e_bin:.4})");
        (sub, e_sub, e_bin, says)
    }

    #[test]
    fn a_noisy_disk_is_found_where_the_binary_level_set_misses_it() {
        // Radius 9.6 voxels, noise 3 against a contrast of 130.
        for (seed, c) in [
            (5, [13.3, 12.6, 0.0]),
            (6, [12.0, 12.5, 0.0]),
            (7, [12.8, 13.1, 0.0]),
        ] {
            let (sub, e_sub, e_bin, says) = against_binary::<2>([26, 26, 1], c, 9.6, seed);
            // The binary one's area is right on average (its staircase gains and loses), but
            // its boundary is off by a fifth of a voxel; the sub-voxel one is on it.
            assert!(
                sub.abs() < 0.006 && e_sub < 0.06 && e_bin > 3.0 * e_sub,
                "{says}"
            );
        }
    }

    #[test]
    fn a_noisy_sphere_is_found_where_the_binary_level_set_misses_it() {
        let c = [9.4, 9.7, 10.1];
        let (sub, e_sub, e_bin, says) = against_binary::<3>([20, 20, 20], c, 7.3, 9);
        assert!(
            sub.abs() < 0.02 && e_sub < 0.06 && e_bin > 3.0 * e_sub,
            "{says}"
        );
    }

    /// A straight edge `n . x = c` (world units) of an image linear across it, on a grid of
    /// spacing `h`: the level set, its sign the mask's, and the grid.
    fn edge(h: [f64; 3], dims: [usize; 3], n: [f64; 3], c: f64, side: Side) -> (Volume, Volume) {
        let mut img = Volume::filled(dims, 0.0);
        img.spacing = h;
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let x = [i as f64 * h[0], j as f64 * h[1], k as f64 * h[2]];
                    let s: f64 = (0..3).map(|a| n[a] * x[a]).sum::<f64>() - c;
                    let v = if side == Side::Below { s } else { -s };
                    img.set(i, j, k, (100.0 + 40.0 * v) as f32);
                }
            }
        }
        let inside = |v: f32| match side {
            Side::Below => v <= 100.0,
            Side::Above => v > 100.0,
        };
        let mask = img.with_data(
            img.data
                .iter()
                .map(|&v| f32::from(u8::from(inside(v))))
                .collect(),
        );
        let phi = subvoxel_distance(&mask, &img, 100.0, side)
            .unwrap()
            .unwrap();
        signs_are_the_masks(&phi, &mask);
        (phi, mask)
    }

    #[test]
    fn a_straight_edge_at_a_sub_voxel_offset_is_reproduced_in_world_units() {
        // Axis-aligned at 0.3 of a voxel past a centre, and tilted, on anisotropic grids.
        let a = 1.0 / 5f64.sqrt();
        // The tolerance: first-order fast sweeping away from the band shows on the 3D
        // contour's diagonal edges.
        for (h, dims, n, c, side, tol) in [
            (
                [1.0, 1.0, 1.0],
                [12, 6, 1],
                [1.0, 0.0, 0.0],
                5.3,
                Side::Below,
                1e-4,
            ),
            (
                [0.8, 1.6, 1.0],
                [16, 10, 1],
                [a, 2.0 * a, 0.0],
                7.05,
                Side::Above,
                3e-3,
            ),
            (
                [1.0, 1.0, 3.0],
                [10, 8, 8],
                [0.0, a, 2.0 * a],
                11.2,
                Side::Below,
                0.03,
            ),
        ] {
            let (phi, _) = edge(h, dims, n, c, side);
            let s = if phi.is_2d() {
                contour::<2>(&phi, 0.0)
                    .unwrap()
                    .points
                    .iter()
                    .map(|p| [p[0], p[1], 0.0])
                    .collect::<Vec<_>>()
            } else {
                contour::<3>(&phi, 0.0)
                    .unwrap()
                    .points
                    .iter()
                    .map(|p| [p[0], p[1], p[2]])
                    .collect()
            };
            // Off the grid's border, where the contour closes.
            let hi = [0, 1, 2].map(|a| (phi.dims[a] as f64 - 1.0) * h[a]);
            let interior: Vec<[f64; 3]> = s
                .into_iter()
                .filter(|p| (0..3).all(|a| phi.dims[a] == 1 || (p[a] > 0.0 && p[a] < hi[a])))
                .collect();
            assert!(interior.len() > 2, "{interior:?}");
            for p in interior {
                let d: f64 = (0..3).map(|q| n[q] * p[q]).sum::<f64>() - c;
                assert!(d.abs() < tol, "{h:?} {n:?}: {p:?} is {d} off the edge");
            }
            // A signed distance: one spacing further from the edge, one spacing more.
            let (nx, ny) = (phi.dims[0], phi.dims[1]);
            if n[1] == 0.0 {
                for i in 0..nx - 1 {
                    let step = phi.get(i + 1, ny / 2, 0) - phi.get(i, ny / 2, 0);
                    assert!((step as f64 - h[0]).abs() < 1e-3, "{step}");
                }
            }
        }
    }

    #[test]
    fn pairs_off_the_threshold_fall_back_to_half_way() {
        // A flat image: no pair straddles, the crossings sit half way, as the binary one's.
        let mut mask = Volume::filled([10, 9, 1], 0.0);
        for j in 2..7 {
            for i in 3..8 {
                mask.set(i, j, 0, 1.0);
            }
        }
        let flat = mask.with_data(vec![150.0; mask.len()]);
        let phi = subvoxel_distance(&mask, &flat, 100.0, Side::Below)
            .unwrap()
            .unwrap();
        signs_are_the_masks(&phi, &mask);
        assert!((phi.get(3, 4, 0) + 0.5).abs() < 1e-6 && (phi.get(2, 4, 0) - 0.5).abs() < 1e-6);
        // The image on the mask's other side at one voxel: that pair only falls back, the
        // sign stays the mask's.
        let mut img = mask.with_data(
            mask.data
                .iter()
                .map(|&m| if m > 0.5 { 50.0 } else { 150.0 })
                .collect(),
        );
        img.set(7, 4, 0, 140.0);
        let phi = subvoxel_distance(&mask, &img, 100.0, Side::Below)
            .unwrap()
            .unwrap();
        signs_are_the_masks(&phi, &mask);
        assert!((phi.get(7, 4, 0) + 0.5).abs() < 1e-6 && (phi.get(8, 4, 0) - 0.5).abs() < 1e-6);
        // Elsewhere the crossing is where the image meets 100: 0.5 of the way (50 -> 150).
        assert!((phi.get(3, 4, 0) + 0.5).abs() < 1e-6);
        let e = subvoxel_distance(&mask, &Volume::filled([9, 9, 1], 0.0), 1.0, Side::Below);
        assert_eq!(e.unwrap_err().exit_code(), 2);
        assert!(subvoxel_distance(&flat, &flat, 1.0, Side::Below)
            .unwrap()
            .is_none());
    }

    #[test]
    fn a_fitted_reinitialisation_keeps_the_sub_voxel_crossings() {
        // A small disk: re-initialised with the band fitted to its crossings, its area stays;
        // the plane distances of redistance alone move the curved front inward.
        let (img, truth) = ball([24, 24, 1], [11.3, 12.6, 0.0], 4.3, 0.0, 1);
        let mask = mask_of(&img);
        let phi = subvoxel_distance(&mask, &img, halfway(), Side::Below)
            .unwrap()
            .unwrap();
        let p = &phi.data;
        let inside: Vec<bool> = p.iter().map(|&v| v < 0.0).collect();
        let fitted = signed_from_crossings(&phi, &inside, true, |a, b, _| {
            (p[a] as f64).abs() / (p[a] as f64 - p[b] as f64).abs()
        })
        .unwrap();
        let plain = redistance(&phi).unwrap();
        let (a, b, c) = (
            enclosed::<2>(&phi),
            enclosed::<2>(&fitted),
            enclosed::<2>(&plain),
        );
        let says = format!("{a} -> fitted {b}, plain {c} (truth {truth})");
        assert!((a / b - 1.0).abs() < 2e-3 && c < a * (1.0 - 4e-3), "{says}");
    }

    #[test]
    fn smoothing_keeps_constants_and_follows_the_spacing() {
        let mut v = Volume::filled([9, 7, 5], 3.0);
        v.spacing = [1.0, 1.0, 4.0];
        assert!(gaussian_smooth(&v, 1.0)
            .data
            .iter()
            .all(|&x| (x - 3.0).abs() < 1e-5));
        v.set(4, 3, 2, 10.0);
        let s = gaussian_smooth(&v, 1.0);
        // Spread in-plane, hardly along the thick axis (sigma a quarter of a slice).
        assert!(s.get(5, 3, 2) > 3.5 && s.get(4, 3, 3) < 3.01);
        let total: f32 = s.data.iter().map(|x| x - 3.0).sum();
        assert!((total - 7.0).abs() < 1e-3, "{total}");
    }
}
