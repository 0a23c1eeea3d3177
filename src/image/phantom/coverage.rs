//! Partial volume: the fraction of each voxel inside a region given by a level function, so
//! that a rendered image crosses halfway between its two intensities where the region's
//! boundary is (the rim a scanner's point spread makes, without its blur).

/// The fraction of each voxel of a `dims` grid inside `{f < 0}`, `f` taking a fractional voxel
/// index. Each voxel is sampled on a `ss` x `ss` (x `ss`) sub-grid (axes of size 1 are not
/// sampled across); a voxel whose centre value is at least `band` away from 0 (same units as
/// `f`) is taken as wholly inside or outside without sub-sampling, so `band` must bound
/// `|f(centre) - f(x)|` over the voxel (e.g. the voxel diagonal for a distance in mm). With
/// `ss = 1` the result is the binary mask of the centres.
pub(super) fn coverage(
    dims: [usize; 3],
    f: impl Fn([f64; 3]) -> f64,
    ss: usize,
    band: f64,
) -> Vec<f32> {
    let ss = ss.max(1);
    let offsets: Vec<f64> = (0..ss)
        .map(|s| (s as f64 + 0.5) / ss as f64 - 0.5)
        .collect();
    let axis = |a: usize| -> &[f64] {
        if dims[a] > 1 {
            &offsets
        } else {
            &[0.0]
        }
    };
    let (ox, oy, oz) = (axis(0), axis(1), axis(2));
    let samples = (ox.len() * oy.len() * oz.len()) as f32;
    let mut out = vec![0f32; dims[0] * dims[1] * dims[2]];
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let c = [i as f64, j as f64, k as f64];
                let fc = f(c);
                let n = i + dims[0] * (j + dims[1] * k);
                if ss == 1 || fc.abs() >= band {
                    out[n] = (fc < 0.0) as u8 as f32;
                    continue;
                }
                let mut inside = 0u32;
                for &dz in oz {
                    for &dy in oy {
                        for &dx in ox {
                            inside += (f([c[0] + dx, c[1] + dy, c[2] + dz]) < 0.0) as u32;
                        }
                    }
                }
                out[n] = inside as f32 / samples;
            }
        }
    }
    out
}

/// The value of a two-level image at a voxel covered by the fraction `c` of the first level.
pub(super) fn mix(c: f32, inside: f32, outside: f32) -> f32 {
    c * inside + (1.0 - c) * outside
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::Volume;

    /// The distances (voxels) from a disc's analytic circle of the points where the image's
    /// linear interpolation between neighbouring voxel centres (rows and columns, as marching
    /// squares does) crosses `half`.
    fn crossings(img: &Volume, half: f32, centre: (f64, f64), r: f64) -> Vec<f64> {
        let n = img.dims[0];
        let mut out = Vec::new();
        for j in 0..n {
            for i in 0..n {
                for (di, dj) in [(1, 0), (0, 1)] {
                    if i + di >= n || j + dj >= n {
                        continue;
                    }
                    let (a, b) = (img.get(i, j, 0), img.get(i + di, j + dj, 0));
                    if (a - half) * (b - half) < 0.0 {
                        let t = ((a - half) / (a - b)) as f64;
                        let x = i as f64 + t * di as f64 - centre.0;
                        let y = j as f64 + t * dj as f64 - centre.1;
                        out.push((x.hypot(y) - r).abs());
                    }
                }
            }
        }
        out
    }

    /// The 0.5 crossing of the noise-free image of a disc lies within 0.1 voxel of the disc's
    /// analytic circle: on average a few hundredths, at worst the floor of linear
    /// interpolation across a sampled partial-volume ramp (about 0.1 at some angles); and the
    /// coverage itself (the box-filtered disc, between voxel centres) crosses 1/2 on the
    /// circle.
    #[test]
    fn the_halfway_crossing_of_a_rendered_disc_is_its_circle() {
        let n = 48;
        let (cx, cy, r) = (23.3, 24.6, 9.7);
        let f = |p: [f64; 3]| ((p[0] - cx).powi(2) + (p[1] - cy).powi(2)).sqrt() - r;
        let cov = coverage([n, n, 1], f, 8, 1.5);
        let (csf, tissue) = (20.0f32, 100.0f32);
        let mut img = Volume::filled([n, n, 1], 0.0);
        for (v, &c) in img.data.iter_mut().zip(&cov) {
            *v = mix(c, csf, tissue);
        }
        let d = crossings(&img, 0.5 * (csf + tissue), (cx, cy), r);
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        let worst = d.iter().fold(0.0f64, |m, &x| m.max(x));
        assert!(d.len() > 60, "{} crossings", d.len());
        assert!(mean < 0.05, "mean crossing {mean} voxels from the circle");
        assert!(
            worst < 0.12,
            "worst crossing {worst} voxels from the circle"
        );
        // The box-filtered disc at any point: the coverage of a one-voxel grid centred there.
        for ray in 0..36 {
            let th = ray as f64 * std::f64::consts::TAU / 36.0;
            let at = |s: f64| {
                let (x, y) = (cx + s * th.cos(), cy + s * th.sin());
                let g = |p: [f64; 3]| f([p[0] + x, p[1] + y, 0.0]);
                // Voxel (0, 0) of a 2x2 grid (a size-1 axis is not sub-sampled), centred there.
                let c = coverage([2, 2, 1], |p| g([p[0], p[1], 0.0]), 64, 2.0);
                c[0]
            };
            let (mut lo, mut hi) = (r - 2.0, r + 2.0);
            for _ in 0..30 {
                let mid = 0.5 * (lo + hi);
                if at(mid) > 0.5 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let err = (0.5 * (lo + hi) - r).abs();
            assert!(
                err < 0.02,
                "coverage crosses 1/2 {err} voxels from the circle"
            );
        }
        // The covered area is the disc's, to the sub-sampling's resolution.
        let area: f64 = cov.iter().map(|&c| c as f64).sum();
        let exact = std::f64::consts::PI * r * r;
        assert!((area - exact).abs() < 0.005 * exact, "{area} vs {exact}");
        // Without sub-sampling the same disc is a binary mask.
        let binary = coverage([n, n, 1], f, 1, 1.5);
        assert!(binary.iter().all(|&c| c == 0.0 || c == 1.0));
        eprintln!(
            "crossings: {} mean {mean:.4} worst {worst:.4} voxels",
            d.len()
        );
    }

    /// Far from the boundary (beyond the band) voxels are wholly in or out; a voxel on a plane
    /// through its centre is half covered, in 3D too.
    #[test]
    fn a_plane_through_voxel_centres_covers_them_by_half() {
        let f = |p: [f64; 3]| p[2] - 3.0;
        let cov = coverage([4, 4, 7], f, 4, 1.0);
        for k in 0..7 {
            let c = cov[4 * 4 * k];
            let expect = match k {
                0..=2 => 1.0,
                3 => 0.5,
                _ => 0.0,
            };
            assert_eq!(c, expect, "slice {k}");
        }
    }
}
