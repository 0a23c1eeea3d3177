//! `--json` in every command that prints a table or figures: stdout is one JSON document (and
//! nothing else), its values are those of the files written and of the text summary.

use std::path::{Path, PathBuf};

use ventrack::geometry::Mesh;
use ventrack::io::{self, ReadOptions, VolumeReadOptions};
use ventrack::quality::QualityStats;
use ventrack::warp::Partition;

use crate::common::{s, shipped_mesh, ventrack};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(name)
}

/// Runs the command, which must succeed, and parses all of its stdout as one JSON document.
fn json(args: &[&str]) -> serde_json::Value {
    let (code, out, err) = ventrack(args);
    assert_eq!(code, 0, "{err}");
    serde_json::from_str(&out)
        .unwrap_or_else(|e| panic!("stdout is not one JSON document: {e}\n{out}"))
}

/// The rows of a CSV file as (header, rows of cells).
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (head, rows)
}

/// Whether a JSON number is `x`: within 2 ulp, as serde_json's default parser (not the
/// printer) may be one ulp off the nearest double.
fn same(v: &serde_json::Value, x: f64) -> bool {
    v.as_f64()
        .is_some_and(|y| (y - x).abs() <= 2.0 * f64::EPSILON * x.abs())
}

fn mesh2(p: &Path) -> Mesh<2> {
    io::read_mesh_d::<2>(p, &ReadOptions::default()).unwrap()
}

#[test]
fn quality_and_improve_give_the_statistics_of_the_files() {
    let dir = tempfile::tempdir().unwrap();
    let input = shipped_mesh("annulus2d_perturbed.vtk.gz");
    let q = json(&["quality", s(&input), "--json"]);
    let before = QualityStats::of(&mesh2(&input));
    assert_eq!(q["stats"]["max"].as_f64(), Some(before.max));
    let out = dir.path().join("better.vtu");
    let v = json(&["improve", s(&input), "-o", s(&out), "--json"]);
    let after = QualityStats::of(&mesh2(&out));
    assert_eq!(v["before"]["max"].as_f64(), Some(before.max));
    assert_eq!(v["after"]["max"].as_f64(), Some(after.max));
    assert_eq!(v["after"]["avg"].as_f64(), Some(after.avg));
    assert!(after.avg < before.avg, "{v}");
    assert!(v["newton"]["iterations"].as_u64().unwrap() > 0, "{v}");
    // The text table's "after" row says the same maximum.
    let (_, text, _) = ventrack(&["improve", s(&input), "-o", s(&out), "--force"]);
    let row = text.lines().find(|l| l.starts_with("| after |")).unwrap();
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    let max: f64 = cells[5].parse().unwrap();
    assert!(
        (max - after.max).abs() < 1e-3 * after.max,
        "{row} vs {}",
        after.max
    );
    // One meaning, one pair of flags: --json with -q is refused.
    let (code, _, err) = ventrack(&["quality", s(&input), "--json", "-q"]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn warp_gives_the_step_table_of_quality_csv() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = shipped_mesh("annulus2d_unperturbed.vtk.gz");
    let m = mesh2(&mesh);
    let part = Partition::of_mesh(&m);
    let mut table = String::from("id,x,y\n");
    for &p in &part.prescribed {
        let q = m.points[p as usize] * 1.3;
        table.push_str(&format!("{p},{},{}\n", q[0], q[1]));
    }
    let targets = dir.path().join("t.csv");
    std::fs::write(&targets, table).unwrap();
    let out = dir.path().join("w");
    let v = json(&[
        "warp",
        "--mesh",
        s(&mesh),
        "--targets",
        s(&targets),
        "--out",
        s(&out),
        "--json",
    ]);
    let (head, rows) = csv(&out.join("quality.csv"));
    let steps = v["steps"].as_array().unwrap();
    assert_eq!(steps.len(), rows.len());
    assert!(!rows.is_empty());
    for (step, row) in steps.iter().zip(&rows) {
        let keys: Vec<&String> = step.as_object().unwrap().keys().collect();
        let mut names: Vec<&String> = head.iter().collect();
        names.sort();
        assert_eq!(
            keys, names,
            "the JSON rows carry quality.csv's column names"
        );
        for (name, cell) in head.iter().zip(row) {
            let x: f64 = cell.parse().unwrap();
            assert!(same(&step[name], x), "{name}: {} vs {x}", step[name]);
        }
    }
    assert_eq!(v["targets"], 1);
}

#[test]
fn mesh_gives_its_report_and_the_counts_of_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let boundary = dir.path().join("b.csv");
    let mut text = String::from("loop,x,y\n");
    for (l, r, ccw) in [(0, 10.0, true), (1, 4.0, false)] {
        for k in 0..40 {
            let a = std::f64::consts::TAU * k as f64 / 40.0 * if ccw { 1.0 } else { -1.0 };
            text.push_str(&format!("{l},{},{}\n", r * a.cos(), r * a.sin()));
        }
    }
    std::fs::write(&boundary, text).unwrap();
    let out = dir.path().join("m.vtu");
    let report = dir.path().join("r.json");
    let v = json(&[
        "mesh",
        "--boundary",
        s(&boundary),
        "-o",
        s(&out),
        "--report",
        s(&report),
        "--json",
    ]);
    let m = mesh2(&out);
    assert_eq!(v["vertices"].as_u64(), Some(m.n_points() as u64));
    assert_eq!(v["cells"].as_u64(), Some(m.n_cells() as u64));
    assert_eq!(v["quality"]["max"].as_f64(), Some(QualityStats::of(&m).max));
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(file, v, "--json prints what --report writes");
}

#[test]
fn segment_and_register_give_the_figures_of_their_text() {
    let dir = tempfile::tempdir().unwrap();
    let image = data("phantom2d/image_t0.png");
    let mask = dir.path().join("v.png");
    let args = [
        "segment",
        s(&image),
        "--filter",
        "3",
        "--threshold",
        "120",
        "--keep",
        "2",
    ];
    let v = json(&[&args[..], &["-o", s(&mask), "--json"]].concat());
    let written = io::read_volume(&mask, &VolumeReadOptions::default()).unwrap();
    let size = ventrack::image::mask_measure(
        &written.with_data(
            written
                .data
                .iter()
                .map(|&x| f32::from(u8::from(x > 0.0)))
                .collect(),
        ),
    );
    assert_eq!(v["ventricles_segmented"].as_f64(), Some(size));
    assert_eq!(v["threshold"].as_f64(), Some(120.0));
    let (_, text, _) = ventrack(&[&args[..], &["-o", s(&mask), "--force"]].concat());
    assert!(text.contains(&format!("ventricles {size:.3}")), "{text}");

    let moved = dir.path().join("r.png");
    let fixed = data("phantom2d/image_t0.png");
    let moving = data("phantom2d/image_t1.png");
    let v = json(&["register", s(&fixed), s(&moving), "-o", s(&moved), "--json"]);
    let (_, text, _) = ventrack(&[
        "register",
        s(&fixed),
        s(&moving),
        "-o",
        s(&moved),
        "--force",
    ]);
    let deg = v["rotation_deg"].as_f64().unwrap();
    assert!(
        text.starts_with(&format!("rotation {deg:.4} deg")),
        "{text} vs {deg}"
    );
    assert!(v["mse_after"].as_f64() < v["mse_before"].as_f64(), "{v}");
}

#[test]
fn boundary_and_phantom_give_their_tables() {
    let dir = tempfile::tempdir().unwrap();
    let masks = [
        data("phantom2d/ventricles_t0.png"),
        data("phantom2d/ventricles_t1.png"),
    ];
    let out = dir.path().join("b");
    let v = json(&[
        "boundary",
        s(&masks[0]),
        s(&masks[1]),
        "-o",
        s(&out),
        "--json",
    ]);
    let times = v["times"].as_array().unwrap();
    assert_eq!(times.len(), 2);
    for (t, row) in times.iter().enumerate() {
        let (_, rows) = csv(&out.join(format!("boundary_{t:03}.csv")));
        assert_eq!(row["vertices"].as_u64(), Some(rows.len() as u64));
    }
    assert!(times[1]["carried_max_residual_voxels"].as_f64().unwrap() <= 0.1 + 1e-12);
    assert!(times[0]["evolution_iterations"].is_null());

    let ph = dir.path().join("ph");
    let v = json(&[
        "phantom",
        s(&data("mni_axial_z10.png")),
        "--mask",
        s(&data("mni_axial_z10_ventricles.png")),
        "-o",
        s(&ph),
        "--times",
        "3",
        "--json",
    ]);
    let (head, rows) = csv(&ph.join("truth.csv"));
    let times = v["times"].as_array().unwrap();
    assert_eq!(times.len(), 3);
    for (row, cells) in times.iter().zip(&rows) {
        for (name, cell) in head.iter().zip(cells) {
            assert_eq!(
                row[name].as_f64(),
                Some(cell.parse::<f64>().unwrap()),
                "{name}"
            );
        }
    }
}

#[test]
fn run_and_demo_give_the_record_of_quality_json() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let sc = data("scenarios/phantom2d_sim1.toml");
    let v = json(&["run", s(&sc), "-o", s(&out), "--json"]);
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("quality.json")).unwrap()).unwrap();
    assert_eq!(v, file);
    assert_eq!(v["dim"], 2);
    let demo = dir.path().join("demo");
    let v = json(&["demo", "--only-2d", "-o", s(&demo), "--json"]);
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(demo.join("2d/quality.json")).unwrap())
            .unwrap();
    assert_eq!(v["2d"], file);
    assert!(v.get("3d").is_none());
}
