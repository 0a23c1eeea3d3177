//! A ventricle that grows onto the outer boundary is refused at the time it touches: exit 2,
//! the scan, the time, the component and the remedy named, the times before it kept.

use std::path::Path;

use ventrack::image::Volume;

/// A 40 x 40 slice: tissue (100) with a dark (20) ellipse of semi-axes `a` x 6 px at the centre.
fn slice(path: &Path, a: f64) {
    let mut v = Volume::filled([40, 40, 1], 100.0);
    for j in 0..40 {
        for i in 0..40 {
            let (x, y) = (i as f64 - 20.0, j as f64 - 20.0);
            if (x / a).powi(2) + (y / 6.0).powi(2) < 1.0 {
                v.set(i, j, 0, 20.0);
            }
        }
    }
    ventrack::io::write_volume(path, &v, "image").unwrap();
}

#[test]
fn a_ventricle_touching_the_box_at_time_1_is_refused_and_time_0_kept() {
    let dir = tempfile::tempdir().unwrap();
    // Time 1 reaches pixel 37 along x: the box 2 pixels inside the border ends there.
    slice(&dir.path().join("t0.png"), 10.0);
    slice(&dir.path().join("t1.png"), 17.6);
    let scan = |f: &str, t: u32| format!("[[scans]]\nfile = \"{f}\"\ntime = {t}\nthreshold = 60\n");
    let s = dir.path().join("s.toml");
    std::fs::write(
        &s,
        format!(
            "name = \"touch\"\noutput = \"out\"\n{}{}[boundary]\nouter = \"box\"\n",
            scan("t0.png", 0),
            scan("t1.png", 1)
        ),
    )
    .unwrap();
    let out = dir.path().join("out");
    let (code, _, err) = crate::common::ventrack(&["run", crate::common::s(&s), "--quiet"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("t1.png")
            && err.contains("time 1")
            && err.contains("ventricle component 1 of 1")
            && err.contains("at voxel (37, ")
            && err.contains("the box 2 voxels inside the image border")
            && err.contains("larger margin around the ventricles")
            && err.contains("box_margin (now 2"),
        "{err}"
    );
    // Time 0 was meshed and kept; nothing of time 1 was written; the report says why.
    assert!(out.join("boundary_000.vtp").exists());
    assert!(!out.join("boundary_001.vtp").exists());
    let times = std::fs::read_to_string(out.join("times.pvd")).unwrap();
    assert_eq!(times.matches("file=\"").count(), 1, "{times}");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains("The run failed") && report.contains("touches"),
        "{report}"
    );
    // The same series with a smaller time 1 (clear of the box) runs through.
    slice(&dir.path().join("t1.png"), 15.0);
    let (code, _, err) =
        crate::common::ventrack(&["run", crate::common::s(&s), "--quiet", "--force"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.join("boundary_001.vtp").exists());
}
