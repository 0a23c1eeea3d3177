//! Thick slices: `k` consecutive slices of the phantom's grid averaged into one, as a scanner
//! with thick slices integrates the anatomy across each slice (partial volume along the third
//! axis), before the noise is added at the scan's own resolution. Follow-up CT is often taken
//! so (0.5 x 0.5 x 5 mm, say).

use crate::image::Volume;

/// `values` (`per_voxel` numbers per voxel of a grid of `dims`, voxel-major) with every `k`
/// consecutive slices along the third axis averaged into one; trailing slices that make no
/// whole slab are dropped.
pub(super) fn average_slabs(
    values: &[f32],
    dims: [usize; 3],
    per_voxel: usize,
    k: usize,
) -> Vec<f32> {
    let plane = dims[0] * dims[1] * per_voxel;
    let slabs = dims[2] / k;
    let mut out = vec![0f32; plane * slabs];
    for (z, slab) in out.chunks_exact_mut(plane).enumerate() {
        for s in 0..k {
            let src = &values[(z * k + s) * plane..][..plane];
            for (o, &v) in slab.iter_mut().zip(src) {
                *o += v;
            }
        }
        slab.iter_mut().for_each(|o| *o /= k as f32);
    }
    out
}

/// `v` on the thick-slice grid: slabs of `k` slices averaged, the slab's centre its position,
/// the third spacing `k` times as large.
pub(super) fn thick(v: &Volume, k: usize) -> Volume {
    let [nx, ny, nz] = v.dims;
    let shift = v.direction.column(2) * (v.spacing[2] * (k as f64 - 1.0) / 2.0);
    Volume {
        dims: [nx, ny, nz / k],
        spacing: [v.spacing[0], v.spacing[1], v.spacing[2] * k as f64],
        origin: [
            v.origin[0] + shift.x,
            v.origin[1] + shift.y,
            v.origin[2] + shift.z,
        ],
        direction: v.direction,
        data: average_slabs(&v.data, v.dims, 1, k),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slab_is_the_mean_of_its_slices_at_their_centre() {
        let mut v = Volume::filled([2, 1, 7], 0.0);
        v.spacing = [1.0, 1.0, 2.0];
        v.origin = [0.0, 0.0, 10.0];
        for k in 0..7 {
            for i in 0..2 {
                let n = v.index(i, 0, k);
                v.data[n] = (k * 10 + i) as f32;
            }
        }
        let t = thick(&v, 3);
        assert_eq!(t.dims, [2, 1, 2]);
        assert_eq!(t.spacing, [1.0, 1.0, 6.0]);
        // Slab 0 holds slices 0..3 (z = 10, 12, 14): centre 12; slab 1 slices 3..6: centre 18.
        assert!((t.world([0.0, 0.0, 0.0]).z - 12.0).abs() < 1e-12);
        assert!((t.world([0.0, 0.0, 1.0]).z - 18.0).abs() < 1e-12);
        assert_eq!(t.get(1, 0, 0), 11.0);
        assert_eq!(t.get(0, 0, 1), 40.0);
    }

    #[test]
    fn vector_values_average_per_component() {
        // Two voxels in a plane, 3 numbers each, 2 slices: slab of 2.
        let vals: Vec<f32> = (0..12).map(|x| x as f32).collect();
        let out = average_slabs(&vals, [2, 1, 2], 3, 2);
        assert_eq!(out, vec![3.0, 4.0, 5.0, 6.0, 7.0, 8.0]);
    }

    #[test]
    fn thick_slices_keep_the_true_volume_and_refuse_a_2d_image() {
        use super::super::{phantom, synthetic_head, PhantomParams};
        let (image, vent, brain) = synthetic_head(32, 24, 2.0);
        let thin = phantom(&image, &vent, &brain, &PhantomParams::default()).unwrap();
        let p = PhantomParams {
            slab: 3,
            ..PhantomParams::default()
        };
        let thick = phantom(&image, &vent, &brain, &p).unwrap();
        for (a, b) in thin.iter().zip(&thick) {
            assert_eq!(b.image.dims, [32, 32, 8]);
            assert_eq!(b.image.spacing, [2.0, 2.0, 6.0]);
            assert_eq!(b.ventricles.dims, b.image.dims);
            assert_eq!(b.displacement.len(), 3 * b.image.len());
            // 24 slices make 8 whole slabs: the partial volume integrates to the same volume.
            let rel = (a.ventricle_coverage - b.ventricle_coverage).abs() / a.ventricle_coverage;
            assert!(
                rel < 1e-5,
                "{} vs {}",
                a.ventricle_coverage,
                b.ventricle_coverage
            );
        }
        let (flat, fv, fb) = synthetic_head(32, 1, 1.0);
        assert!(phantom(&flat, &fv, &fb, &p).is_err());
    }
}
