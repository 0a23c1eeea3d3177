//! `ventrack segment` on a DICOM series: a synthetic CT (extensionless files, as scanners write
//! them) with a dark box of known size, and a folder mixing DICOM files with PNG slices.

use std::path::Path;

use ventrack::io::{read_volume, VolumeReadOptions as ReadOptions};

use crate::common::dicom::{write_slice as write_dicom, Slice};
use crate::common::ventrack;

const NX: usize = 12;
const NY: usize = 10;
const NZ: usize = 5;

/// Hounsfield value of voxel `(i, j, k)`: brain-like 40 HU, a CSF-like 0 HU box of 4 x 4 x 3
/// voxels inside.
fn hu(i: usize, j: usize, k: usize) -> i32 {
    if (4..8).contains(&i) && (3..7).contains(&j) && (1..4).contains(&k) {
        0
    } else {
        40
    }
}

/// Slice `k` of an axial CT series: 0.8 x 0.5 mm pixels, 2.5 mm apart, stored as
/// `(HU + 1024) / 2` (slope 2, intercept -1024).
fn write_slice(path: &Path, k: usize) {
    let stored = (0..NY)
        .flat_map(|j| (0..NX).map(move |i| ((hu(i, j, k) + 1024) / 2) as u16))
        .collect();
    let slice = Slice {
        sop_class: "1.2.840.10008.5.1.4.1.1.2",
        series: "1.2.826.0.1.7".into(),
        instance: format!("1.2.826.0.1.7.{k}"),
        size: [NX, NY],
        pixel_spacing: [0.5, 0.8],
        position: [-4.0, -2.0, 10.0 + 2.5 * k as f64],
        rescale: [-1024.0, 2.0],
        stored,
        extra: Vec::new(),
    };
    write_dicom(path, slice);
}

#[test]
fn segments_a_dicom_series_folder_in_hounsfield_units() {
    let dir = tempfile::tempdir().unwrap();
    let series = dir.path().join("series");
    std::fs::create_dir(&series).unwrap();
    // Written in reverse, named IM1..IM5 against position order; a stray note beside them.
    for k in 0..NZ {
        write_slice(&series.join(format!("IM{}", NZ - k)), k);
    }
    std::fs::write(series.join("notes.txt"), "scanner export").unwrap();
    let out = dir.path().join("v.nii.gz");
    let (code, stdout, stderr) = ventrack(&[
        "segment",
        series.to_str().unwrap(),
        "--threshold",
        "20",
        "--seed-voxel",
        "5,4,2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    // 48 voxels of 0.8 x 0.5 x 2.5 mm = 48 mm^3: the threshold sits between 0 and 40 HU, so
    // the values must have been rescaled (stored values are 512 and 532).
    assert!(stdout.contains("ventricles 48.000 mm^3"), "{stdout}");
    let img = read_volume(&series, &ReadOptions::default()).unwrap();
    let mask = read_volume(&out, &ReadOptions::default()).unwrap();
    assert_eq!(mask.dims, [NX, NY, NZ]);
    assert!((mask.world([5.0, 4.0, 2.0]) - img.world([5.0, 4.0, 2.0])).norm() < 1e-4);
    for k in 0..NZ {
        for j in 0..NY {
            for i in 0..NX {
                assert_eq!(mask.get(i, j, k) > 0.0, hu(i, j, k) == 0, "({i}, {j}, {k})");
            }
        }
    }
}

#[test]
fn a_folder_mixing_dicom_and_png_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    write_slice(&dir.path().join("a.dcm"), 0);
    let png = ventrack::image::Volume::filled([2, 2, 1], 3.0);
    ventrack::io::write_png(&dir.path().join("b.png"), &png).unwrap();
    let (code, _, stderr) = ventrack(&[
        "segment",
        dir.path().to_str().unwrap(),
        "--otsu",
        "--out",
        dir.path().join("m.png").to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("b.png") && stderr.contains("both DICOM"),
        "{stderr}"
    );
}
