//! `ventrack run --resume`: a run stopped part way (the hidden, test-only `--stop-after`
//! stops it as SIGINT does, at a given step or time) and resumed writes the same files as an
//! uninterrupted run, byte for byte except the command line in the provenance; a folder of
//! another scenario, one whose scans changed, or one with no complete time, is refused with
//! exit 2.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::common::{s, ventrack};

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data")
}

/// A small 3D scenario (the synthetic head, three scans, a 5 mm lattice) in `dir`.
fn small_3d(dir: &Path) -> PathBuf {
    let mut text = String::from("name = \"small 3D\"\noutput = \"out\"\n");
    for (t, time) in [0, 3, 6].into_iter().enumerate() {
        let file = data().join(format!("synthetic3d/image_t{t}.nii.gz"));
        text += &format!(
            "[[scans]]\nfile = \"{}\"\ntime = {time}\nthreshold = 100\nkeep = 2\n\
             brain_threshold = 25\n",
            file.display()
        );
    }
    text += "[boundary]\nmethod = \"level-set\"\n[mesh]\nsize = 5.0\n[warp]\n\
             mode = \"small-step\"\nschedule = \"auto\"\n[improve]\nmethod = \"all\"\n";
    let path = dir.join("small3d.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// The shipped 2D Simulation 3 with absolute paths and one ventricle kept from the third scan
/// on: the run remeshes at time 2 (mesh generation 1) and goes on to time 3.
fn remeshing_2d(dir: &Path) -> PathBuf {
    let scenarios = data().join("scenarios");
    let text = std::fs::read_to_string(scenarios.join("phantom2d_sim3.toml"))
        .unwrap()
        .replace(
            "../phantom2d/",
            &format!("{}/", data().join("phantom2d").display()),
        );
    let (head, tail) = text.split_at(text.find("image_t2.png").unwrap());
    let path = dir.join("remesh2d.toml");
    std::fs::write(
        &path,
        format!(
            "{head}{}",
            tail.replace("keep = 2", "keep = 1\nfollow = false")
        ),
    )
    .unwrap();
    path
}

/// `ventrack run SCENARIO --out OUT ARGS... --quiet`: exit code and standard error.
fn run(scenario: &Path, out: &Path, args: &[&str]) -> (i32, String) {
    let mut all = vec!["run", s(scenario), "--out", s(out), "--quiet"];
    all.extend_from_slice(args);
    let (code, _, err) = ventrack(&all);
    (code, err)
}

/// Every file under `dir` (relative path -> bytes), with the command line taken out of the
/// provenance of `quality.json` and `report.md` (the one part that must differ) and
/// `report.md` cut before its time per stage (wall-clock seconds).
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                todo.push(p);
                continue;
            }
            let rel = p.strip_prefix(dir).unwrap().to_path_buf();
            let mut bytes = std::fs::read(&p).unwrap();
            if rel == Path::new("quality.json") {
                let mut json: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                let cl = &mut json["provenance"]["command_line"];
                assert!(cl.is_array(), "quality.json records the command line");
                *cl = serde_json::Value::Null;
                bytes = serde_json::to_vec(&json).unwrap();
            } else if rel == Path::new("report.md") {
                let mut text = String::from_utf8(bytes).unwrap();
                // The wall-clock time per stage, its last section (a finished run's), is
                // never compared.
                if let Some(at) = text.find(ventrack::report::profile::SECTION) {
                    text.truncate(at);
                }
                let kept: Vec<&str> = text
                    .lines()
                    .filter(|l| !l.starts_with("- command: "))
                    .collect();
                assert!(
                    kept.len() < text.lines().count(),
                    "report.md has the command"
                );
                bytes = kept.join("\n").into_bytes();
            }
            out.insert(rel, bytes);
        }
    }
    out
}

/// Asserts two run folders hold the same files with the same bytes.
fn assert_same_files(full: &Path, resumed: &Path) {
    let (a, b) = (files(full), files(resumed));
    let names = |m: &BTreeMap<PathBuf, Vec<u8>>| m.keys().cloned().collect::<Vec<_>>();
    assert_eq!(names(&a), names(&b), "the same files");
    for (name, bytes) in &a {
        assert!(bytes == &b[name], "{} differs", name.display());
    }
}

/// Runs `scenario` uninterrupted into `out` (then moved aside), and again into `out` stopped
/// at every point of `stops` in turn and resumed after each; returns the uninterrupted
/// folder and the log lines of the stopped runs.
fn full_and_resumed(scenario: &Path, out: &Path, stops: &[&str]) -> PathBuf {
    let (code, err) = run(scenario, out, &[]);
    assert_eq!(code, 0, "{err}");
    let full = out.with_extension("full");
    std::fs::rename(out, &full).unwrap();
    for (i, stop) in stops.iter().enumerate() {
        let mut args = vec!["--stop-after", stop];
        if i > 0 {
            args.push("--resume");
        }
        let (code, err) = run(scenario, out, &args);
        assert_eq!(code, 130, "stopped as by SIGINT at {stop}: {err}");
        let left: Vec<_> = files(out)
            .into_keys()
            .filter(|p| p.to_string_lossy().contains(".tmp"))
            .collect();
        assert!(left.is_empty(), "no temporary file left: {left:?}");
    }
    let (code, err) = run(scenario, out, &["--resume"]);
    assert_eq!(code, 0, "{err}");
    for folder in [&full, out] {
        assert!(
            !folder.join("resume").exists(),
            "a finished run keeps no checkpoint"
        );
    }
    let (code, err) = run(scenario, out, &["--resume"]);
    assert!(code == 2 && err.contains("the run finished"), "{err}");
    full
}

#[test]
fn an_interrupted_3d_run_resumed_gives_the_same_files() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = small_3d(dir.path());
    let out = dir.path().join("out");
    // Step 2 is the first of time 2: time 1 is complete, time 2 has its step files only.
    let full = full_and_resumed(&scenario, &out, &["step:2"]);
    let steps = std::fs::read_to_string(full.join("quality.csv")).unwrap();
    assert!(
        steps.lines().count() >= 3,
        "at least one step per time:\n{steps}"
    );
    assert_same_files(&full, &out);
}

#[test]
fn an_interrupted_2d_run_resumed_across_a_remesh_gives_the_same_files() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = remeshing_2d(dir.path());
    let out = dir.path().join("out");
    // Stopped in time 1 (resumed from time 0), then right after the remesh of time 2 (the
    // next mesh generation is what the last resume starts from).
    let full = full_and_resumed(&scenario, &out, &["step:1", "time:2"]);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(full.join("quality.json")).unwrap()).unwrap();
    let generations: Vec<u64> = (json["times"].as_array().unwrap().iter())
        .map(|t| t["generation"].as_u64().unwrap())
        .collect();
    assert_eq!(generations, [0, 0, 1, 1], "remeshed at time 2");
    assert_same_files(&full, &out);
}

#[test]
fn resume_refuses_another_scenario_and_a_folder_without_a_complete_time() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = remeshing_2d(dir.path());
    let out = dir.path().join("out");
    let (code, err) = run(&scenario, &out, &["--stop-after", "time:1"]);
    assert_eq!(code, 130, "{err}");
    let before = files(&out);

    // Another scenario: the shipped one keeps both ventricles at the third scan.
    let other = dir.path().join("other.toml");
    let text = std::fs::read_to_string(&scenario).unwrap();
    std::fs::write(&other, text.replace("keep = 1", "keep = 2")).unwrap();
    let (code, err) = run(&other, &out, &["--resume"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(s(&out)) && err.contains("another scenario") && err.contains("keep"),
        "names the folder and the setting: {err}"
    );
    assert!(files(&out) == before, "a refused resume changes nothing");

    // No such folder; a folder whose manifest lists no checkpoint.
    let (code, err) = run(&scenario, &dir.path().join("none"), &["--resume"]);
    assert!(code == 2 && err.contains("nothing to resume"), "{err}");
    let manifest = out.join(ventrack::io::MANIFEST);
    let lines = std::fs::read_to_string(&manifest).unwrap();
    let kept: String = (lines.lines())
        .filter(|l| !l.starts_with("resume/"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&manifest, kept).unwrap();
    let (code, err) = run(&scenario, &out, &["--resume"]);
    assert!(code == 2 && err.contains("completed no time"), "{err}");
    let (code, err) = run(&scenario, &out, &["--resume", "--force"]);
    assert_eq!(code, 2, "--resume and --force exclude each other: {err}");
}

/// The shipped 2D series copied beside its scenario in `dir` (so that a scan can change), run
/// and stopped after time 1: the scenario, the scans' folder and the output folder.
fn stopped_copy(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let scans = dir.join("phantom2d");
    std::fs::create_dir(&scans).unwrap();
    for e in std::fs::read_dir(data().join("phantom2d")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), scans.join(e.file_name())).unwrap();
    }
    let text = std::fs::read_to_string(data().join("scenarios/phantom2d_sim3.toml"))
        .unwrap()
        .replace("../phantom2d/", &format!("{}/", scans.display()));
    let scenario = dir.join("sim3.toml");
    std::fs::write(&scenario, text).unwrap();
    let out = dir.join("out");
    let (code, err) = run(&scenario, &out, &["--stop-after", "time:1"]);
    assert_eq!(code, 130, "{err}");
    (scenario, scans, out)
}

#[test]
fn resume_refuses_a_scan_that_changed_and_leaves_the_folder_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let (scenario, scans, out) = stopped_copy(dir.path());
    let before = files(&out);

    // The second scan replaced by the third: a valid image, other bytes.
    std::fs::copy(scans.join("image_t2.png"), scans.join("image_t1.png")).unwrap();
    let (code, err) = run(&scenario, &out, &["--resume"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("image_t1.png") && err.contains("changed"),
        "names the scan that changed: {err}"
    );
    assert!(files(&out) == before, "a refused resume changes nothing");
}

#[test]
fn a_changed_scan_is_refused_before_any_scan_is_segmented() {
    let dir = tempfile::tempdir().unwrap();
    let (scenario, scans, out) = stopped_copy(dir.path());
    let before = files(&out);

    // The second scan made black: it reads, but its segmentation fails, so only a check made
    // before segmenting names the change (after, the run would stop at that scan instead).
    let t1 = scans.join("image_t1.png");
    let (w, h) = image::image_dimensions(&t1).unwrap();
    image::GrayImage::new(w, h).save(&t1).unwrap();
    let (code, err) = run(&scenario, &out, &["--resume"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("image_t1.png") && err.contains("changed since the folder was written"),
        "names the scan that changed, not its segmentation: {err}"
    );
    assert!(files(&out) == before, "a refused resume changes nothing");
}
