//! `ventrack segment` end to end: the shipped MNI data, and bad input (exit 2, a message naming
//! the file and the problem).

use std::path::{Path, PathBuf};

use ventrack::image::Volume;
use ventrack::io::{read_volume, write_png, VolumeReadOptions as ReadOptions};

use crate::common::{s, ventrack};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(name)
}

#[test]
fn segments_the_mni_slice_with_seeds_and_a_brain_mask() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("v.png");
    let brain = dir.path().join("b.png");
    let input = data("mni_axial_ventricles.png");
    let (code, stdout, stderr) = ventrack(&[
        "segment",
        s(&input),
        "--filter",
        "3",
        "--threshold",
        "100",
        "--connectivity",
        "8",
        "--seed-voxel",
        "80,127",
        "--seed-voxel",
        "116,127",
        "--out",
        s(&out),
        "--brain-out",
        s(&brain),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("mm^2"), "{stdout}");
    let img = read_volume(&input, &ReadOptions::default()).unwrap();
    let m = read_volume(&out, &ReadOptions::default()).unwrap();
    let b = read_volume(&brain, &ReadOptions::default()).unwrap();
    assert_eq!(m.dims, img.dims);
    // Both seeds are inside, the corners (air) are not; the ventricles lie inside the brain.
    assert_eq!(m.get(80, 127, 0), 255.0);
    assert_eq!(m.get(116, 127, 0), 255.0);
    assert_eq!(m.get(0, 0, 0), 0.0);
    let inside = m.data.iter().filter(|&&v| v > 0.0).count();
    assert!(inside > 100, "{inside}");
    assert!(m
        .data
        .iter()
        .zip(&b.data)
        .all(|(&v, &w)| v == 0.0 || w > 0.0));
    // The brain is much larger than the ventricles and does not reach the corners.
    let brain_px = b.data.iter().filter(|&&v| v > 0.0).count();
    assert!(brain_px > 50 * inside && b.get(0, 0, 0) == 0.0);
}

#[test]
fn segments_the_mni_crop_in_3d_to_nifti_and_vti() {
    let dir = tempfile::tempdir().unwrap();
    let input = data("mni_ventricles_crop.nii.gz");
    for name in ["v.nii.gz", "v.vti"] {
        let out = dir.path().join(name);
        let (code, stdout, stderr) = ventrack(&[
            "segment",
            s(&input),
            "--filter",
            "3",
            "--threshold",
            "90",
            "--out",
            s(&out),
        ]);
        assert_eq!(code, 0, "{stderr}");
        assert!(stdout.contains("mm^3"), "{stdout}");
    }
    let img = read_volume(&input, &ReadOptions::default()).unwrap();
    let m = read_volume(&dir.path().join("v.nii.gz"), &ReadOptions::default()).unwrap();
    assert_eq!(m.dims, img.dims);
    assert!((m.world([3.0, 4.0, 5.0]) - img.world([3.0, 4.0, 5.0])).norm() < 1e-4);
    let n = m.data.iter().filter(|&&v| v > 0.0).count();
    assert!(n > 50 && n < m.len() / 4, "{n}");
}

fn assert_bad(args: &[&str], file: &str, words: &str) {
    let (code, _, stderr) = ventrack(args);
    assert_eq!(code, 2, "{args:?}: {stderr}");
    assert!(
        stderr.contains(file),
        "{args:?}: missing '{file}' in {stderr}"
    );
    assert!(
        stderr.contains(words),
        "{args:?}: missing '{words}' in {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn bad_input_exits_2_naming_the_file_and_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.png");
    let outs = s(&out).to_string();
    let input = data("mni_axial_ventricles.png");
    let inp = s(&input).to_string();
    // Not an image.
    let fake = dir.path().join("scan.png");
    std::fs::write(&fake, b"hello").unwrap();
    assert_bad(
        &["segment", s(&fake), "--out", &outs],
        "scan.png",
        "not a readable PNG",
    );
    // Threshold outside the intensity range.
    assert_bad(
        &["segment", &inp, "--threshold", "300", "--out", &outs],
        "mni_axial_ventricles.png",
        "outside the intensity range",
    );
    // Empty and all-foreground segmentations: the threshold at the image's maximum.
    let img = read_volume(&input, &ReadOptions::default()).unwrap();
    let max = img.data.iter().fold(0f32, |a, &b| a.max(b)).to_string();
    assert_bad(
        &["segment", &inp, "--threshold", &max, "--out", &outs],
        "mni_axial_ventricles.png",
        "all-foreground",
    );
    assert_bad(
        &[
            "segment",
            &inp,
            "--threshold",
            &max,
            "--above",
            "--out",
            &outs,
        ],
        "mni_axial_ventricles.png",
        "empty",
    );
    // A seed outside the image, and one outside the segmented region.
    assert_bad(
        &[
            "segment",
            &inp,
            "--threshold",
            "100",
            "--seed-voxel",
            "500,3",
            "--out",
            &outs,
        ],
        "mni_axial_ventricles.png",
        "outside the image",
    );
    assert_bad(
        &[
            "segment",
            &inp,
            "--threshold",
            "100",
            "--seed-voxel",
            "98,60",
            "--out",
            &outs,
        ],
        "mni_axial_ventricles.png",
        "not inside the segmented region",
    );
    // A stack whose slices differ in size, then in bit depth.
    let stack = dir.path().join("stack");
    std::fs::create_dir(&stack).unwrap();
    write_png(&stack.join("s1.png"), &Volume::filled([8, 8, 1], 10.0)).unwrap();
    write_png(&stack.join("s2.png"), &Volume::filled([9, 8, 1], 10.0)).unwrap();
    assert_bad(
        &["segment", s(&stack), "--out", &outs],
        "s2.png",
        "same size",
    );
    write_png(&stack.join("s2.png"), &Volume::filled([8, 8, 1], 1000.0)).unwrap();
    assert_bad(
        &["segment", s(&stack), "--out", &outs],
        "s2.png",
        "bit depth",
    );
    // A missing input, a wrong connectivity, an output over the input.
    assert_bad(
        &["segment", "no/such/scan.nii.gz", "--out", &outs],
        "scan.nii.gz",
        "no such file",
    );
    let (code, _, _) = ventrack(&["segment", &inp, "--connectivity", "6", "--out", &outs]);
    assert_eq!(code, 2);
    assert_bad(
        &["segment", &inp, "--out", &inp],
        "mni_axial_ventricles.png",
        "overwrite",
    );
    // A 3D mask cannot go to PNG.
    let crop = data("mni_ventricles_crop.nii.gz");
    assert_bad(
        &["segment", s(&crop), "--threshold", "90", "--out", &outs],
        "m.png",
        "PNG holds one slice",
    );
    assert!(!out.exists());
}

#[test]
fn phantom_writes_a_deterministic_series_with_its_truth_in_2d_and_3d() {
    let dir = tempfile::tempdir().unwrap();
    // 2D: the MNI slice, its posterior horns as the ventricle mask.
    let input = data("mni_axial_ventricles.png");
    let mask = dir.path().join("v.png");
    let (code, _, stderr) = ventrack(&[
        "segment",
        s(&input),
        "--filter",
        "3",
        "--threshold",
        "100",
        "--connectivity",
        "8",
        "--seed-voxel",
        "80,127",
        "--seed-voxel",
        "116,127",
        "--out",
        s(&mask),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let run = |out: &Path, seed: &str| {
        let (code, stdout, stderr) = ventrack(&[
            "phantom",
            s(&input),
            "--mask",
            s(&mask),
            "--out",
            s(out),
            "--noise",
            "ct",
            "--sigma",
            "4",
            "--rigid-deg",
            "3",
            "--rigid-mm",
            "2",
            "--seed",
            seed,
        ]);
        assert_eq!(code, 0, "{stderr}");
        stdout
    };
    let (a, b, c) = (
        dir.path().join("a"),
        dir.path().join("b"),
        dir.path().join("c"),
    );
    run(&a, "3");
    run(&b, "3");
    run(&c, "4");
    for t in 0..4 {
        for what in ["image", "ventricles", "brain"] {
            assert!(a.join(format!("{what}_t{t}.png")).exists());
        }
        assert!(a.join(format!("truth_t{t}.vti")).exists());
    }
    let bytes = |p: PathBuf| std::fs::read(p).unwrap();
    assert_eq!(bytes(a.join("image_t2.png")), bytes(b.join("image_t2.png")));
    assert_ne!(bytes(a.join("image_t2.png")), bytes(c.join("image_t2.png")));
    // The truth table: ventricles largest first, then smaller; the brain grows last.
    let csv = std::fs::read_to_string(a.join("truth.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 4);
    assert!(rows[0][2] > rows[1][2] && rows[1][2] > rows[2][2]);
    assert!(rows[3][3] > rows[2][3]);
    // The true mask of each time has the area the table gives.
    for (t, row) in rows.iter().enumerate() {
        let m = read_volume(
            &a.join(format!("ventricles_t{t}.png")),
            &ReadOptions::default(),
        )
        .unwrap();
        let n = m.data.iter().filter(|&&v| v > 0.0).count() as f64;
        assert_eq!(n, row[2]);
    }
    // Refuses a non-empty output folder without --force.
    let (code, _, stderr) = ventrack(&["phantom", s(&input), "--mask", s(&mask), "--out", s(&a)]);
    assert_eq!(code, 2, "{stderr}");

    // 3D: the MNI crop.
    let crop = data("mni_ventricles_crop.nii.gz");
    let vmask = dir.path().join("v.nii.gz");
    let (code, _, stderr) = ventrack(&[
        "segment",
        s(&crop),
        "--filter",
        "3",
        "--threshold",
        "90",
        "--out",
        s(&vmask),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let out3 = dir.path().join("p3");
    let (code, _, stderr) = ventrack(&[
        "phantom",
        s(&crop),
        "--mask",
        s(&vmask),
        "--out",
        s(&out3),
        "--times",
        "3",
        "--noise",
        "mr",
        "--rigid-deg",
        "2",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v0 = read_volume(&out3.join("ventricles_t0.nii.gz"), &ReadOptions::default()).unwrap();
    let v2 = read_volume(&out3.join("ventricles_t2.nii.gz"), &ReadOptions::default()).unwrap();
    let img = read_volume(&crop, &ReadOptions::default()).unwrap();
    assert_eq!(v0.dims, img.dims);
    let count = |v: &Volume| v.data.iter().filter(|&&x| x > 0.0).count();
    assert!(count(&v0) > count(&v2), "{} vs {}", count(&v0), count(&v2));
}

#[test]
fn register_recovers_the_phantom_rigid_motion() {
    let dir = tempfile::tempdir().unwrap();
    let input = data("mni_axial_ventricles.png");
    let mask = dir.path().join("v.png");
    let (code, _, stderr) = ventrack(&[
        "segment",
        s(&input),
        "--filter",
        "3",
        "--threshold",
        "100",
        "--connectivity",
        "8",
        "--seed-voxel",
        "80,127",
        "--seed-voxel",
        "116,127",
        "--out",
        s(&mask),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let ph = dir.path().join("ph");
    let (code, _, stderr) = ventrack(&[
        "phantom",
        s(&input),
        "--mask",
        s(&mask),
        "--out",
        s(&ph),
        "--noise",
        "ct",
        "--sigma",
        "4",
        "--rigid-deg",
        "5",
        "--rigid-mm",
        "4",
        "--seed",
        "11",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let csv = std::fs::read_to_string(ph.join("truth.csv")).unwrap();
    let truth: Vec<f64> = csv
        .lines()
        .nth(2)
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    let json = dir.path().join("t.json");
    let out = dir.path().join("reg.png");
    let (code, stdout, stderr) = ventrack(&[
        "register",
        s(&ph.join("image_t0.png")),
        s(&ph.join("image_t1.png")),
        "--out",
        s(&out),
        "--transform",
        s(&json),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("rotation"), "{stdout}");
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rot = t["rotation_deg"].as_f64().unwrap();
    assert!((rot - truth[4]).abs() < 0.2, "{rot} vs {}", truth[4]);
    for a in 0..2 {
        let got = t["translation"][a].as_f64().unwrap();
        assert!(
            (got - truth[17 + a]).abs() < 0.5,
            "axis {a}: {got} vs {}",
            truth[17 + a]
        );
    }
    assert!(t["mse_after"].as_f64().unwrap() < 0.2 * t["mse_before"].as_f64().unwrap());
    assert!(out.exists());
    // 2D against 3D is bad input.
    let crop = data("mni_ventricles_crop.nii.gz");
    let (code, _, stderr) =
        ventrack(&["register", s(&input), s(&crop), "--out", s(&out), "--force"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("mni_ventricles_crop.nii.gz"), "{stderr}");
}
