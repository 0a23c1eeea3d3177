//! End-to-end runs of `ventrack run` on the shipped scenarios, 2D and 3D from the same code:
//! every step valid, the boundary at each time where the correspondence put it, the tracked
//! ventricles close to the phantom's truth, and the failure rules (bad scenario, existing
//! output, a run that fails part way keeps what it finished).

use std::path::{Path, PathBuf};
use std::process::Command;
use ventrack::geometry::{Dim, Dimension};
use ventrack::io::{self, AnyMesh, ReadOptions};
use ventrack::quality::QualityStats;

fn ventrack() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ventrack"))
}

fn scenarios() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/scenarios")
}

/// The files a `.pvd` lists, in order.
fn pvd_files(pvd: &Path) -> Vec<PathBuf> {
    let text = std::fs::read_to_string(pvd).unwrap();
    let dir = pvd.parent().unwrap();
    text.split("file=\"")
        .skip(1)
        .map(|s| dir.join(&s[..s.find('"').unwrap()]))
        .collect()
}

fn check_mesh<const D: usize>(m: &ventrack::geometry::Mesh<D>) -> QualityStats
where
    Dim<D>: Dimension<D>,
{
    let q = QualityStats::of(m);
    assert_eq!(q.inverted, 0, "an output mesh has inverted cells");
    q
}

/// Runs a scenario and checks the series it writes; returns the report's JSON.
fn run_and_check(scenario: &str, dim: usize) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let st = ventrack()
        .arg("run")
        .arg(scenarios().join(scenario))
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .status()
        .unwrap();
    assert!(st.success(), "{scenario} failed");
    let series = pvd_files(&out.join("series.pvd"));
    let deformed = pvd_files(&out.join("deformed.pvd"));
    assert_eq!(series.len(), deformed.len());
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("quality.json")).unwrap()).unwrap();
    let steps = json["steps"].as_array().unwrap();
    assert_eq!(steps.len() + 1, series.len(), "one file per accepted step");
    // Every step, straight out of FEMWARP and improved, is valid with the same topology, and
    // the improvement never moved a prescribed vertex.
    let first = io::read_mesh(&series[0], &ReadOptions::default()).unwrap();
    for (a, b) in series.iter().zip(&deformed) {
        let (ma, mb) = (
            io::read_mesh(a, &ReadOptions::default()).unwrap(),
            io::read_mesh(b, &ReadOptions::default()).unwrap(),
        );
        match (&first, &ma, &mb) {
            (AnyMesh::D2(f), AnyMesh::D2(x), AnyMesh::D2(y)) => {
                assert_eq!(dim, 2);
                check_mesh(x);
                check_mesh(y);
                assert_eq!(f.cells, x.cells);
                for p in x.prescribed() {
                    assert_eq!(x.points[p], y.points[p], "improvement moved vertex {p}");
                }
            }
            (AnyMesh::D3(f), AnyMesh::D3(x), AnyMesh::D3(y)) => {
                assert_eq!(dim, 3);
                check_mesh(x);
                check_mesh(y);
                assert_eq!(f.cells, x.cells);
                for p in x.prescribed() {
                    assert_eq!(x.points[p], y.points[p], "improvement moved vertex {p}");
                }
            }
            _ => panic!("a step of another dimension"),
        }
    }
    // At each time the mesh's prescribed vertices are the carried boundary points: the area or
    // volume inside them follows the segmentation, and the ventricles are near the truth.
    let times = json["times"].as_array().unwrap();
    assert!(times.len() >= 2);
    let pvd_times = |name: &str| -> Vec<f64> {
        let text = std::fs::read_to_string(out.join(name)).unwrap();
        text.split("timestep=\"")
            .skip(1)
            .map(|s| s[..s.find('"').unwrap()].parse().unwrap())
            .collect()
    };
    // The mesh at each scan time carries that scan's time; steps run through them in order.
    let scan_times: Vec<f64> = times.iter().map(|t| t["time"].as_f64().unwrap()).collect();
    assert_eq!(pvd_times("times.pvd"), scan_times);
    let st = pvd_times("series.pvd");
    assert!(
        st.windows(2).all(|w| w[0] < w[1]),
        "series times not increasing: {st:?}"
    );
    assert_eq!(st.last(), scan_times.last());
    for t in times {
        // At most 1 pixel mean and 2 pixels Hausdorff distance to the phantom's truth.
        let mean_px = t["truth"]["mean_px"].as_f64().unwrap();
        let haus_px = t["truth"]["hausdorff_px"].as_f64().unwrap();
        assert!(
            mean_px <= 1.0 && haus_px <= 2.0,
            "tracked boundary far from the truth: {t}"
        );
        if let Some(r) = t["carried_max_residual_voxels"].as_f64() {
            assert!(r <= 0.1);
        }
    }
    // The improvement leaves no cell with a free vertex worse than q = 3 at any scan time.
    for t in times.iter().skip(1) {
        let worst = t["quality"]["max"].as_f64().unwrap();
        assert!(
            worst < 3.0,
            "worst q {worst} after improvement at {}",
            t["time"]
        );
    }
    for f in [
        "report.md",
        "quality.csv",
        "times.pvd",
        "scans.pvd",
        "log.txt",
        "figures/quality_histograms.png",
        "figures/movement_000_001.png",
        "boundary_001.vtp",
        "boundary.pvd",
        "volumes.csv",
        "figures/volumes.png",
        "scans/ventricles_000.nii.gz",
        "scans/level_set_001.nii.gz",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    // One file per step: the scan times list the step files they reached, no copies.
    assert!(!out.join("time_001.vtu").exists());
    let series_files = pvd_files(&out.join("series.pvd"));
    for f in pvd_files(&out.join("times.pvd")) {
        assert!(
            series_files.contains(&f),
            "{} is not a step file",
            f.display()
        );
    }
    // The boundaries play at the scan times.
    assert_eq!(pvd_times("boundary.pvd"), scan_times);
    // The ventricles' size from the tracked mesh is within 8% of the truth's at every time,
    // and the report says which program, command and inputs made it.
    let volumes = json["volumes"].as_array().unwrap();
    assert_eq!(volumes.len(), times.len());
    for v in volumes {
        let (total, truth) = (v["total"].as_f64().unwrap(), v["truth"].as_f64().unwrap());
        assert!(
            (total - truth).abs() < 0.08 * truth,
            "tracked {total}, truth {truth}"
        );
        let each: f64 = v["ventricles"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .sum();
        assert!((each - total).abs() < 1e-9 * total);
    }
    let prov = &json["provenance"];
    assert!(prov["version"].as_str().unwrap().starts_with("ventrack "));
    assert_eq!(prov["inputs"].as_array().unwrap().len(), times.len() + 1);
    assert!(prov["settings"]["warp"].is_object());
    // Output that exists is not overwritten without --force.
    let o = ventrack()
        .arg("run")
        .arg(scenarios().join(scenario))
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    json
}

#[test]
fn simulation3_on_the_2d_phantom() {
    let json = run_and_check("phantom2d_sim3.toml", 2);
    // Quality after improvement: the averages stay near the initial mesh's (Tables 5-6 of the
    // paper stay within a few percent).
    let init = json["initial"]["avg"].as_f64().unwrap();
    for t in json["times"].as_array().unwrap() {
        assert!(t["quality"]["avg"].as_f64().unwrap() < 1.1 * init);
    }
}

#[test]
fn simulation1_one_step_on_the_2d_phantom() {
    let json = run_and_check("phantom2d_sim1.toml", 2);
    assert_eq!(json["steps"].as_array().unwrap().len(), 1);
}

#[test]
fn simulation2_intermediate_targets_on_the_2d_phantom() {
    let json = run_and_check("phantom2d_sim2.toml", 2);
    // Four intermediate targets per later time, none halved on this series.
    let steps = json["steps"].as_array().unwrap();
    assert!(steps.len() >= 8, "{} steps", steps.len());
}

#[test]
fn simulation3_on_the_3d_synthetic_head() {
    run_and_check("synthetic3d_sim3.toml", 3);
}

/// The shipped 2D scenario with its relative paths made absolute, `edit` applied to the text
/// from the third scan on, written into `dir`.
fn edited_scenario(dir: &Path, edit: impl Fn(&str) -> String) -> PathBuf {
    let text = std::fs::read_to_string(scenarios().join("phantom2d_sim3.toml"))
        .unwrap()
        .replace(
            "../phantom2d/",
            &format!("{}/", scenarios().join("../phantom2d").display()),
        );
    let (head, tail) = text.split_at(text.find("image_t2.png").unwrap());
    let s = dir.join("s.toml");
    std::fs::write(&s, format!("{head}{}", edit(tail))).unwrap();
    s
}

fn run_scenario(s: &Path, out: &Path) -> std::process::Output {
    ventrack()
        .arg("run")
        .arg(s)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .output()
        .unwrap()
}

#[test]
fn a_ventricle_that_vanishes_is_remeshed_and_the_run_goes_on() {
    // At the third scan only the largest component is kept (`follow = false`: not the parts
    // that follow the earlier ventricles): the boundary loses a component. The run remeshes
    // there from the level set (mesh generation 1); at the fourth the second ventricle is back
    // (it appears away from the tracked one, where it was at the earlier times, so it follows
    // them), and the run remeshes again (generation 2) rather than lose it.
    let dir = tempfile::tempdir().unwrap();
    let s = edited_scenario(dir.path(), |t| {
        t.replacen("keep = 2", "keep = 1\nfollow = false", 1)
    });
    let out = dir.path().join("out");
    let o = run_scenario(&s, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("quality.json")).unwrap()).unwrap();
    let times = json["times"].as_array().unwrap();
    assert_eq!(times.len(), 4);
    let generation: Vec<u64> = times
        .iter()
        .map(|t| t["generation"].as_u64().unwrap())
        .collect();
    assert_eq!(generation, vec![0, 0, 1, 2]);
    let ids = |t: usize| -> Vec<u64> {
        times[t]["components"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["id"].as_u64().unwrap())
            .collect()
    };
    assert_eq!(ids(1).len(), 2);
    assert_eq!(ids(2).len(), 1);
    assert_eq!(ids(3).len(), 2);
    assert!(
        ids(1).contains(&ids(2)[0]) && ids(3).contains(&ids(2)[0]),
        "the kept ventricle keeps its id"
    );
    let log = std::fs::read_to_string(out.join("log.txt")).unwrap();
    assert!(
        log.contains("time 2: topology event") && log.contains("vanished"),
        "{log}"
    );
    assert!(
        log.contains("time 3: topology event") && log.contains("appeared"),
        "{log}"
    );
    // Every mesh written is valid; the boundary has the outer boundary and one ventricle at
    // the third time, two at the fourth.
    for f in pvd_files(&out.join("series.pvd")) {
        match io::read_mesh(&f, &ReadOptions::default()).unwrap() {
            AnyMesh::D2(m) => {
                check_mesh(&m);
            }
            AnyMesh::D3(_) => panic!("a 3D mesh in a 2D run"),
        }
    }
    let at_times = pvd_files(&out.join("times.pvd"));
    for (t, parts) in at_times[2..4].iter().zip([2, 3]) {
        let AnyMesh::D2(m) = io::read_mesh(t, &ReadOptions::default()).unwrap() else {
            panic!("{} is not 2D", t.display());
        };
        let (b, _) = ventrack::boundary::mesh_boundary(&m).unwrap();
        assert_eq!(b.components().1, parts, "{}", t.display());
    }
}

#[test]
fn a_run_that_fails_part_way_keeps_what_it_did() {
    // At the third scan a seed lies outside every component: bad input of that scan, exit 2,
    // naming the scan and the time; the first two times are done by then.
    let dir = tempfile::tempdir().unwrap();
    let s = edited_scenario(dir.path(), |t| {
        t.replacen("keep = 2", "seeds = [[5, 5]]", 1)
    });
    let out = dir.path().join("out");
    let o = run_scenario(&s, &out);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("time 2") && err.contains("image_t2.png") && err.contains("seed"),
        "{err}"
    );
    // Time 1 was finished and kept (times.pvd lists its step file); the report says what
    // failed.
    let at_times = pvd_files(&out.join("times.pvd"));
    assert_eq!(at_times.len(), 2);
    assert!(at_times.iter().all(|f| f.exists()));
    assert!(out.join("boundary_001.vtp").exists());
    assert!(!out.join("boundary_002.vtp").exists());
    assert_eq!(pvd_files(&out.join("boundary.pvd")).len(), 2);
    let series = pvd_files(&out.join("series.pvd"));
    assert!(series.len() >= 2 && series.iter().all(|f| f.exists()));
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("The run failed"), "{report}");
}

#[test]
fn bad_scenarios_are_refused_with_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(scenarios().join("phantom2d_sim3.toml"))
        .unwrap()
        .replace("grade = 0.3", "grade = 0.3\ngrading = 2");
    let s = dir.path().join("bad.toml");
    std::fs::write(&s, text).unwrap();
    let o = ventrack().arg("run").arg(&s).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad.toml") && err.contains("grading") && err.contains("line"),
        "{err}"
    );
    // A missing scan names the file; nothing is written.
    let text = std::fs::read_to_string(scenarios().join("phantom2d_sim3.toml"))
        .unwrap()
        .replace("image_t2.png", "image_t9.png")
        .replace(
            "../phantom2d/",
            &format!("{}/", scenarios().join("../phantom2d").display()),
        );
    std::fs::write(&s, text).unwrap();
    let out = dir.path().join("out");
    let o = ventrack()
        .arg("run")
        .arg(&s)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("image_t9.png"));
    assert!(!out.exists(), "a refused run wrote its output folder");
}

/// The shipped MNI crop through `ventrack run` in 3D. Its ventricles touch dark voxels that
/// reach the crop's border, so the brain mask leaves them open; at a lattice of two voxels
/// (the former default) their thin parts split. Each problem is said at time 0 with its
/// remedy, and the remedies work: a box as the outer boundary, with the default one-voxel
/// lattice, meshes the ventricles as holes or as a CSF region and carries them to the next
/// time.
#[test]
fn a_crop_is_refused_at_time_0_with_the_remedy_and_runs_with_it() {
    let dir = tempfile::tempdir().unwrap();
    let crop = scenarios().join("../mni_ventricles_crop.nii.gz");
    let scan = |t: u32| {
        format!(
            "[[scans]]\nfile = {:?}\ntime = {t}\nthreshold = 90\nfilter = 3\n",
            crop.display().to_string()
        )
    };
    let run = |name: &str, extra: &str| {
        let s = dir.path().join(format!("{name}.toml"));
        std::fs::write(
            &s,
            format!(
                "name = \"{name}\"\noutput = \"{name}\"\n{}{}{extra}",
                scan(0),
                scan(1)
            ),
        )
        .unwrap();
        let o = ventrack()
            .arg("run")
            .arg(&s)
            .arg("--quiet")
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (code, err) = run("open", "[mesh]\nregions = \"csf\"\nsize = 2\n");
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("mni_ventricles_crop.nii.gz")
            && err.contains("time 0")
            && err.contains("reach the outside")
            && err.contains("outer = \"box\""),
        "{err}"
    );
    let (code, err) = run("coarse", "[boundary]\nouter = \"box\"\n[mesh]\nsize = 4\n");
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("time 0") && err.contains("does not resolve") && err.contains("[mesh] size"),
        "{err}"
    );
    let (code, err) = run("default", "[boundary]\nouter = \"box\"\n");
    assert_eq!(code, Some(0), "{err}");
    assert!(dir.path().join("default/series.pvd").exists());
    let (code, err) = run(
        "fine",
        "[boundary]\nouter = \"box\"\n[mesh]\nregions = \"csf\"\nsize = 2\n",
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(dir.path().join("fine/series.pvd").exists());
}
