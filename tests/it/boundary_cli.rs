//! `ventrack boundary` and `ventrack segment --chan-vese` end to end: masks of a moving ellipse
//! at three times -> boundaries with the same vertex count and order, movement tables; and bad
//! input (exit 2 with a message naming the problem).

use std::path::Path;

use ventrack::image::Volume;
use ventrack::io::write_mask;

use crate::common::{s, ventrack};

fn ellipses(dims: [usize; 3], shapes: &[(f64, f64, f64, f64)]) -> Volume {
    let mut m = Volume::filled(dims, 0.0);
    for j in 0..dims[1] {
        for i in 0..dims[0] {
            let inside = shapes.iter().any(|&(cx, cy, rx, ry)| {
                ((i as f64 - cx) / rx).powi(2) + ((j as f64 - cy) / ry).powi(2) < 1.0
            });
            let idx = m.index(i, j, 0);
            m.data[idx] = inside as u8 as f32;
        }
    }
    m
}

fn read_csv(p: &Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(p).unwrap();
    text.lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect()
}

#[test]
fn three_times_same_count_and_order() {
    let dir = tempfile::tempdir().unwrap();
    let shapes = [
        (40.0, 38.0, 25.0, 18.0),
        (42.0, 37.0, 23.0, 17.0),
        (44.0, 38.0, 21.0, 15.5),
    ];
    let mut inputs = Vec::new();
    for (t, &sh) in shapes.iter().enumerate() {
        let p = dir.path().join(format!("mask{t}.png"));
        write_mask(&p, &ellipses([80, 76, 1], &[sh])).unwrap();
        inputs.push(p);
    }
    let out = dir.path().join("out");
    let mut args = vec!["boundary"];
    args.extend(inputs.iter().map(|p| s(p)));
    args.extend(["--vertex-spacing", "1.37", "--out", s(&out)]);
    let (code, stdout, stderr) = ventrack(&args);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("evolution"), "{stdout}");
    let b: Vec<Vec<Vec<f64>>> = (0..3)
        .map(|t| read_csv(&out.join(format!("boundary_{t:03}.csv"))))
        .collect();
    // The ellipse's perimeter (about 137) over the spacing: about 100 vertices at every time.
    let n = b[0].len();
    assert!((95..=105).contains(&n), "{n}");
    for (t, rows) in b.iter().enumerate() {
        assert_eq!(rows.len(), n);
        let (cx, cy, rx, ry) = shapes[t];
        for (i, r) in rows.iter().enumerate() {
            // id, loop, x, y: one loop.
            assert_eq!((r[0] as usize, r[1]), (i, 0.0));
            // On the ellipse up to the half-voxel staircase of a mask. PNG rows run downward:
            // the reader puts world y upward from the bottom row (76 rows).
            let q = ((r[2] - cx) / rx).powi(2) + ((r[3] - (75.0 - cy)) / ry).powi(2);
            assert!((q.sqrt() - 1.0).abs() < 0.06, "time {t} vertex {i}: {q}");
        }
    }
    // Counter-clockwise in world coordinates at every time (positive shoelace area).
    for rows in &b {
        let n = rows.len();
        let area: f64 = (0..n)
            .map(|i| {
                let (p, q) = (&rows[i], &rows[(i + 1) % n]);
                0.5 * (p[2] * q[3] - q[2] * p[3])
            })
            .sum();
        assert!(area > 0.0, "{area}");
    }
    let mv = read_csv(&out.join("movement_000_001.csv"));
    assert_eq!(mv.len(), n);
    for (i, r) in mv.iter().enumerate() {
        let d = ((b[1][i][2] - b[0][i][2]).powi(2) + (b[1][i][3] - b[0][i][3]).powi(2)).sqrt();
        assert!((r[3] - d).abs() < 1e-9);
        assert!(d < 5.0, "vertex {i} moved {d}");
    }
    let vtp = std::fs::read_to_string(out.join("boundary_002.vtp")).unwrap();
    assert!(vtp.contains(&format!("NumberOfLines=\"{n}\"")));
    // The boundary CSV is what `ventrack mesh --boundary` reads.
    let mesh = out.join("mesh.vtu");
    let (code, _, stderr) = ventrack(&[
        "mesh",
        "--boundary",
        s(&out.join("boundary_000.csv")),
        "-o",
        s(&mesh),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(mesh.exists());
}

#[test]
fn bad_inputs_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.png");
    let two = dir.path().join("two.png");
    let small = dir.path().join("small.png");
    let empty = dir.path().join("empty.png");
    write_mask(&a, &ellipses([60, 60, 1], &[(30.0, 30.0, 15.0, 12.0)])).unwrap();
    write_mask(
        &two,
        &ellipses(
            [60, 60, 1],
            &[(18.0, 30.0, 8.0, 8.0), (42.0, 30.0, 8.0, 8.0)],
        ),
    )
    .unwrap();
    write_mask(&small, &ellipses([50, 60, 1], &[(25.0, 30.0, 15.0, 12.0)])).unwrap();
    write_mask(&empty, &Volume::filled([60, 60, 1], 0.0)).unwrap();
    let out = dir.path().join("out");
    for (b, what) in [(&two, "components"), (&small, "differs"), (&empty, "empty")] {
        let (code, _, stderr) = ventrack(&["boundary", s(&a), s(b), "--out", s(&out)]);
        assert_eq!(code, 2, "{stderr}");
        assert!(stderr.contains(what), "{stderr}");
    }
}

#[test]
fn segment_chan_vese_writes_the_segmentation() {
    let dir = tempfile::tempdir().unwrap();
    let img = dir.path().join("img.png");
    let mut v = ellipses([64, 64, 1], &[(30.0, 33.0, 14.0, 10.0)]);
    v.data.iter_mut().for_each(|x| *x = 40.0 + 150.0 * *x);
    ventrack::io::write_png(&img, &v).unwrap();
    let out = dir.path().join("cv.png");
    let (code, stdout, stderr) = ventrack(&["segment", s(&img), "--chan-vese", "--out", s(&out)]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("Chan-Vese"), "{stdout}");
    let m = ventrack::io::read_volume(&out, &Default::default()).unwrap();
    let truth = ellipses([64, 64, 1], &[(30.0, 33.0, 14.0, 10.0)]);
    let agree = m
        .data
        .iter()
        .zip(&truth.data)
        .filter(|(a, b)| (**a > 0.0) == (**b > 0.0))
        .count();
    assert!(agree as f64 > 0.99 * m.len() as f64, "{agree}");
}
