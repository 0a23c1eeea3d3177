//! `ventrack phantom --bids`: the synthetic cohort's scans hold every session's ventricles
//! with a margin (none reaches the box outer boundary of the workflow), at most 64^3 voxels,
//! and the truth (masks and volumes) comes from the same window as the images.

use ventrack::io::{read_volume, VolumeReadOptions};

#[test]
fn the_synthetic_cohort_keeps_a_margin_around_every_sessions_ventricles() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("bids");
    let (code, _, err) =
        crate::common::ventrack(&["phantom", "--bids", crate::common::s(&root), "-q"]);
    assert_eq!(code, 0, "{err}");
    let margin = ventrack::bids::MARGIN;
    let mut closest = usize::MAX;
    let mut dims = None;
    for sub in ["01", "02", "03"] {
        let table = std::fs::read_to_string(root.join(format!(
            "derivatives/truth/sub-{sub}/sub-{sub}_desc-ventricles_volumes.tsv"
        )))
        .unwrap();
        let rows: Vec<Vec<&str>> = table
            .lines()
            .skip(1)
            .map(|l| l.split('\t').collect())
            .collect();
        assert_eq!(rows.len(), 3, "{table}");
        for (t, row) in rows.iter().enumerate() {
            let ses = format!("{:02}", t + 1);
            assert_eq!(row[1], format!("ses-{ses}"));
            let opts = VolumeReadOptions::default();
            let image = read_volume(
                &root.join(format!(
                    "sub-{sub}/ses-{ses}/anat/sub-{sub}_ses-{ses}_T1w.nii.gz"
                )),
                &opts,
            )
            .unwrap();
            let mask = read_volume(
                &root.join(format!(
                    "derivatives/truth/sub-{sub}/ses-{ses}/anat/\
                     sub-{sub}_ses-{ses}_desc-ventricles_mask.nii.gz"
                )),
                &opts,
            )
            .unwrap();
            // One grid for the image and its truth, the same for every session, at most 64^3.
            assert_eq!(image.dims, mask.dims);
            assert_eq!(*dims.get_or_insert(image.dims), image.dims);
            assert!(image.dims.iter().all(|&n| n <= 64), "{:?}", image.dims);
            for a in 0..3 {
                assert!((image.origin[a] - mask.origin[a]).abs() < 1e-9);
            }
            // The truth volume is the mask's own (no true voxel was cut away).
            let n = mask.data.iter().filter(|&&v| v > 0.0).count();
            let ml: f64 = row[3].parse().unwrap();
            assert!(
                (ml - n as f64 * mask.voxel_measure() / 1000.0).abs() < 1e-5,
                "{row:?}"
            );
            for (idx, _) in mask.data.iter().enumerate().filter(|(_, &v)| v > 0.0) {
                let [nx, ny, nz] = mask.dims;
                let ijk = [idx % nx, (idx / nx) % ny, idx / (nx * ny)];
                for a in 0..3 {
                    closest = closest.min(ijk[a]).min([nx, ny, nz][a] - 1 - ijk[a]);
                }
            }
        }
    }
    // The window is the ventricles' bounding box over every session grown by the margin: the
    // closest true voxel is exactly the margin from the border, well clear of a box 2 voxels in.
    assert_eq!(closest, margin);
}
