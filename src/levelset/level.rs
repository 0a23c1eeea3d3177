//! The iso-level of a segmentation's signed distance that encloses the segmentation's own area
//! or volume.
//!
//! The zero set of a mask's signed distance passes halfway between inside and outside voxel
//! centres, and the (multi)linear surface through those points cuts every convex corner of the
//! voxel staircase: a part one or two voxels across (a horn at 2 mm, a septum) encloses several
//! per cent less than its voxels, a rod one voxel across about half. Voxel counting is the
//! unbiased measure of a threshold segmentation, so the level is raised until the
//! multilinear interpolant encloses the voxel count's measure. The shift stays under half the
//! smallest voxel size, where no voxel centre changes sign: the segmentation and its topology
//! are those of the mask.

use crate::image::Volume;

/// Sub-samples per axis of a grid cell the level crosses (midpoint rule on a smeared
/// Heaviside).
const SAMPLES: usize = 4;
/// The largest shift, as a fraction of the smallest voxel size: below the `h / 2` every voxel
/// centre of a mask's signed distance keeps from the zero level.
const MAX_SHIFT: f64 = 0.45;

/// The values at the corners of a grid cell (the first `2^axes` in use).
type Corners = [f32; 8];

/// The cells of the voxel-centre grid (corners at voxel centres) over the axes in use.
struct Cells<'a> {
    phi: &'a Volume,
    /// Axes with more than one voxel (2 in 2D, 3 in 3D).
    axes: Vec<usize>,
    /// Measure of one cell (the voxel measure over the axes in use).
    cell: f64,
}

impl<'a> Cells<'a> {
    fn of(phi: &'a Volume) -> Self {
        let axes: Vec<usize> = (0..3).filter(|&a| phi.dims[a] > 1).collect();
        let cell = axes.iter().map(|&a| phi.spacing[a]).product();
        Cells { phi, axes, cell }
    }

    /// The corner values of every cell whose values straddle `[lo, hi]` (the level can cross
    /// it), and the number of cells entirely below `lo` (inside at every level in range).
    fn band(&self, lo: f32, hi: f32) -> (Vec<Corners>, usize) {
        let [nx, ny, nz] = self.phi.dims;
        let n = |a: usize| {
            if self.phi.dims[a] > 1 {
                [nx, ny, nz][a] - 1
            } else {
                1
            }
        };
        let (mut band, mut full) = (Vec::new(), 0usize);
        for k in 0..n(2) {
            for j in 0..n(1) {
                for i in 0..n(0) {
                    let c = self.corners([i, j, k]);
                    let (min, max) = c[..self.n_corners()]
                        .iter()
                        .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
                    if max < lo {
                        full += 1;
                    } else if min < hi {
                        band.push(c);
                    }
                }
            }
        }
        (band, full)
    }

    /// Corners of a cell: `2^axes` of them.
    fn n_corners(&self) -> usize {
        1 << self.axes.len()
    }

    /// The corner values of the cell at `at`, the first axis in use fastest.
    fn corners(&self, at: [usize; 3]) -> Corners {
        let mut c = [0.0; 8];
        for (bits, v) in c.iter_mut().enumerate().take(self.n_corners()) {
            let mut ijk = at;
            for (b, &a) in self.axes.iter().enumerate() {
                ijk[a] += (bits >> b) & 1;
            }
            *v = self.phi.get(ijk[0], ijk[1], ijk[2]);
        }
        c
    }

    /// The fraction of a cell with corner values `c` where the multilinear interpolant is
    /// below `level`: the midpoint rule, [`SAMPLES`] per axis, on a Heaviside smeared over
    /// `width` (a sample's spacing, in the units of `phi`), so that the measure grows
    /// continuously with the level instead of by whole samples.
    fn fraction(&self, c: &Corners, level: f32, width: f32) -> f64 {
        let d = self.axes.len() as u32;
        let total = SAMPLES.pow(d);
        let below: f64 = (0..total)
            .map(|s| {
                let mut v = *c;
                let (mut rest, mut n) = (s, self.n_corners());
                // Interpolate along each axis in turn, halving the corners in use.
                for _ in 0..d {
                    let x = ((rest % SAMPLES) as f32 + 0.5) / SAMPLES as f32;
                    rest /= SAMPLES;
                    n /= 2;
                    for m in 0..n {
                        v[m] = v[2 * m] + (v[2 * m + 1] - v[2 * m]) * x;
                    }
                }
                f64::from((0.5 - (v[0] - level) / width).clamp(0.0, 1.0))
            })
            .sum();
        below / total as f64
    }

    /// The smeared Heaviside's width: one sample's spacing along the finest axis.
    fn width(&self) -> f32 {
        (super::min_spacing(self.phi) / SAMPLES as f64) as f32
    }
}

/// The area or volume where the multilinear interpolant of `phi` (between voxel centres) is
/// below `level`.
pub fn enclosed_measure(phi: &Volume, level: f32) -> f64 {
    let cells = Cells::of(phi);
    let w = 0.5 * cells.width();
    let (band, full) = cells.band(level - w, level + w);
    measure_of(&cells, &band, full, level)
}

fn measure_of(cells: &Cells, band: &[Corners], full: usize, level: f32) -> f64 {
    let width = cells.width();
    let part: f64 = band.iter().map(|c| cells.fraction(c, level, width)).sum();
    (full as f64 + part) * cells.cell
}

/// The level, within `MAX_SHIFT` times the smallest voxel size of zero, at which the
/// interpolant of `phi` encloses `measure` (bisection; the enclosed measure grows with the
/// level). A measure out of reach gives the nearest end of the range.
pub fn level_enclosing(phi: &Volume, measure: f64) -> f32 {
    let reach = (MAX_SHIFT * super::min_spacing(phi)) as f32;
    let cells = Cells::of(phi);
    let w = 0.5 * cells.width();
    let (band, full) = cells.band(-reach - w, reach + w);
    let (mut lo, mut hi) = (-reach, reach);
    for _ in 0..24 {
        let mid = 0.5 * (lo + hi);
        if measure_of(&cells, &band, full, mid) < measure {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// `phi` shifted so its zero set encloses `measure` (see the module notes), and the shift.
pub fn preserving_measure(phi: &Volume, measure: f64) -> (Volume, f32) {
    let level = level_enclosing(phi, measure);
    let data = phi.data.iter().map(|&v| v - level).collect();
    (phi.with_data(data), level)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::levelset::signed_distance;

    /// A mask of the voxels whose centre is within `r` of `c`.
    fn ball(dims: [usize; 3], c: [f64; 3], r: f64) -> Volume {
        let mut m = Volume::filled(dims, 0.0);
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let d2 = (i as f64 - c[0]).powi(2)
                        + (j as f64 - c[1]).powi(2)
                        + (k as f64 - c[2]).powi(2);
                    if d2 <= r * r {
                        m.set(i, j, k, 1.0);
                    }
                }
            }
        }
        m
    }

    #[test]
    fn a_half_space_encloses_its_voxels_at_level_zero() {
        // A plane between voxel layers: the interpolant's zero is the plane itself.
        let mut m = Volume::filled([6, 5, 4], 0.0);
        for (n, v) in m.data.iter_mut().enumerate() {
            if n % 6 < 3 {
                *v = 1.0;
            }
        }
        let phi = signed_distance(&m).unwrap();
        // Cells span voxel centres 0..5: the inside is 2.5 of their 5 along x.
        let inside = enclosed_measure(&phi, 0.0);
        assert!((inside - 2.5 * 4.0 * 3.0).abs() < 1e-9, "{inside}");
        // The sampled measure is a step function: the level found is within a sample's reach.
        assert!(level_enclosing(&phi, inside).abs() <= 0.125 + 1e-6);
    }

    #[test]
    fn a_thin_rod_gets_its_voxel_count_back_without_changing_a_sign() {
        // A rod two voxels across: the halfway surface cuts its four edges.
        let mut m = Volume::filled([10, 10, 12], 0.0);
        for k in 2..10 {
            for (i, j) in [(4, 4), (4, 5), (5, 4), (5, 5)] {
                m.set(i, j, k, 1.0);
            }
        }
        let phi = signed_distance(&m).unwrap();
        let voxels = 32.0;
        let at_zero = enclosed_measure(&phi, 0.0);
        assert!(
            at_zero < 0.95 * voxels,
            "halfway surface encloses {at_zero}"
        );
        let (shifted, level) = preserving_measure(&phi, voxels);
        assert!(level > 0.0 && level < 0.45, "level {level}");
        let got = enclosed_measure(&shifted, 0.0);
        assert!((got - voxels).abs() < 0.02 * voxels, "{got} vs {voxels}");
        for (a, b) in phi.data.iter().zip(&shifted.data) {
            assert_eq!(*a < 0.0, *b < 0.0, "a voxel changed sign");
        }
    }

    #[test]
    fn balls_and_disks_move_toward_their_voxel_count_in_2d_and_3d() {
        for (dims, c) in [
            ([24, 24, 1], [11.3, 12.1, 0.0]),
            ([20, 20, 20], [9.6, 10.2, 9.9]),
        ] {
            for r in [2.2, 3.7, 6.1] {
                let m = ball(dims, c, r);
                let voxels = m.data.iter().filter(|&&v| v > 0.5).count() as f64;
                let phi = signed_distance(&m).unwrap();
                let before = enclosed_measure(&phi, 0.0);
                let (shifted, _) = preserving_measure(&phi, voxels);
                let after = enclosed_measure(&shifted, 0.0);
                assert!(before < voxels, "r {r}: {before} vs {voxels}");
                assert!(
                    (after - voxels).abs() < 0.01 * voxels,
                    "r {r}: {after} vs {voxels}"
                );
            }
        }
    }

    #[test]
    fn an_unreachable_measure_stops_at_the_end_of_the_range() {
        let m = ball([12, 12, 12], [6.0, 6.0, 6.0], 2.5);
        let phi = signed_distance(&m).unwrap();
        let level = level_enclosing(&phi, 1e6);
        assert!((level - 0.45).abs() < 1e-4, "{level}");
        let level = level_enclosing(&phi, 0.0);
        assert!((level + 0.45).abs() < 1e-4, "{level}");
    }
}
