//! Reproducibility: the same scenario run twice gives the same files, byte for byte, except the
//! fields that name the run (the command line and the resolved settings' output folder, in
//! `report.md` and `quality.json`) and the wall-clock time per stage (`report.md`'s last
//! section, `ventrack::report::profile::SECTION`, which is cut off before comparing and
//! checked to be last). And no DICOM patient tag reaches an output.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

use dicom_core::value::PrimitiveValue;
use dicom_core::{Tag, VR};
use dicom_object::mem::InMemElement;
use ventrack::image::Volume;
use ventrack::io::{read_volume, VolumeReadOptions};

use crate::common::dicom::{write_slice, Slice};
use crate::common::{s, ventrack};

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data")
}

/// Every file under `dir` (relative path -> bytes), the folders walked in name order.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// Runs `scenario` into `out`; panics with stderr on failure.
fn run(scenario: &Path, out: &Path) {
    let (code, _, err) = ventrack(&["run", s(scenario), "--out", s(out), "-q"]);
    assert_eq!(code, 0, "{err}");
}

/// The files that may name the run (its command line and output folder): `report.md` and
/// `quality.json` (the reproducibility fields), and the log's closing line.
const NAMING_THE_RUN: [&str; 3] = ["report.md", "quality.json", "log.txt"];

/// Runs `scenario` into two folders whose names have the same length and compares every file:
/// byte-identical, except the run-naming files, which are identical once the second folder's
/// name is written as the first's. Returns the first folder's files.
fn twice(scenario: &Path, dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let (a, b) = (dir.join("run_a"), dir.join("run_b"));
    run(scenario, &a);
    run(scenario, &b);
    let (fa, fb) = (without_timings(files(&a)), without_timings(files(&b)));
    assert_eq!(
        fa.keys().collect::<Vec<_>>(),
        fb.keys().collect::<Vec<_>>(),
        "the two runs wrote different files"
    );
    assert!(fa.contains_key("quality.json") && fa.contains_key("series.pvd"));
    let (na, nb) = (s(&a).as_bytes(), s(&b).as_bytes());
    for (name, x) in &fa {
        let y = &fb[name];
        if x == y {
            continue;
        }
        assert!(
            NAMING_THE_RUN.contains(&name.as_str()),
            "{name} differs between two runs of the same scenario"
        );
        let renamed = replace(y, nb, na);
        assert!(
            renamed == *x,
            "{name} differs in more than the run's folder:\n{}",
            first_difference(x, &renamed)
        );
    }
    fa
}

/// The files with `report.md` cut before its time per stage, which must be its last section
/// (timings are never compared; everything before them is).
fn without_timings(mut files: BTreeMap<String, Vec<u8>>) -> BTreeMap<String, Vec<u8>> {
    let section = ventrack::report::profile::SECTION;
    if let Some(report) = files.get_mut("report.md") {
        let text = String::from_utf8(report.clone()).unwrap();
        let at = text
            .find(section)
            .expect("report.md has its time per stage");
        assert!(
            !text[at + section.len()..].contains("\n## "),
            "the time per stage is not report.md's last section"
        );
        report.truncate(at);
    }
    files
}

/// `text` with every `from` replaced by `to`.
fn replace(text: &[u8], from: &[u8], to: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(text.len());
    let mut i = 0;
    while i < text.len() {
        if text[i..].starts_with(from) {
            out.extend_from_slice(to);
            i += from.len();
        } else {
            out.push(text[i]);
            i += 1;
        }
    }
    out
}

/// The first line where two texts differ.
fn first_difference(a: &[u8], b: &[u8]) -> String {
    let (a, b) = (String::from_utf8_lossy(a), String::from_utf8_lossy(b));
    a.lines()
        .zip(b.lines())
        .find(|(x, y)| x != y)
        .map_or("(lengths differ)".into(), |(x, y)| format!("< {x}\n> {y}"))
}

/// A scenario file in `dir` from `text` with `{data}` standing for the shipped data folder.
fn scenario(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("scenario.toml");
    std::fs::write(&p, text.replace("{data}", s(&data()))).unwrap();
    p
}

#[test]
fn a_2d_run_twice_writes_the_same_files() {
    let dir = tempfile::tempdir().unwrap();
    let sc = data().join("scenarios/phantom2d_sim3.toml");
    let fa = twice(&sc, dir.path());
    // The reproducibility fields are there, and the same inputs give the same checksums.
    let q: serde_json::Value = serde_json::from_slice(&fa["quality.json"]).unwrap();
    assert!(q.to_string().contains(env!("CARGO_PKG_VERSION")), "{q}");
    let report = String::from_utf8_lossy(&fa["report.md"]).into_owned();
    assert!(report.contains("image_t0.png"), "{report}");
}

/// A 2-time 3D scenario on the synthetic head with a coarse lattice.
const SMALL_3D: &str = r#"
name = "small 3D"
output = "unused"

[[scans]]
file = "{data}/synthetic3d/image_t0.nii.gz"
time = 0
threshold = 100
keep = 2
brain_threshold = 25

[[scans]]
file = "{data}/synthetic3d/image_t1.nii.gz"
time = 3
threshold = 100
keep = 2
brain_threshold = 25

[mesh]
size = 4.0
"#;

#[test]
fn a_3d_run_twice_writes_the_same_files() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenario(dir.path(), SMALL_3D);
    twice(&sc, dir.path());
}

/// Tags that identify the patient, with values no output may hold.
const PATIENT: [(Tag, &str); 3] = [
    (Tag(0x0010, 0x0010), "Doe^Jane^Q"),
    (Tag(0x0010, 0x0020), "PID-7301946"),
    (Tag(0x0010, 0x0030), "19520317"),
];

/// Writes `vol` as an axial DICOM series (one file per slice, stored value = 10 x intensity,
/// rescale slope 0.1) carrying the patient tags.
fn write_series(dir: &Path, vol: &Volume, series: usize) {
    std::fs::create_dir_all(dir).unwrap();
    let [nx, ny, nz] = vol.dims;
    let [dx, dy, dz] = vol.spacing;
    for k in 0..nz {
        let stored = (0..ny)
            .flat_map(|j| (0..nx).map(move |i| (i, j)))
            .map(|(i, j)| (10.0 * vol.data[vol.index(i, j, k)]).round().max(0.0) as u16)
            .collect();
        let extra = PATIENT
            .iter()
            .map(|&(tag, value)| {
                let vr = match tag.element() {
                    0x0010 => VR::PN,
                    0x0030 => VR::DA,
                    _ => VR::LO,
                };
                InMemElement::new(tag, vr, PrimitiveValue::from(value))
            })
            .collect();
        let slice = Slice {
            sop_class: "1.2.840.10008.5.1.4.1.1.4",
            series: format!("1.2.826.0.1.9.{series}"),
            instance: format!("1.2.826.0.1.9.{series}.{k}"),
            size: [nx, ny],
            pixel_spacing: [dy, dx],
            position: [0.0, 0.0, dz * k as f64],
            rescale: [0.0, 0.1],
            stored,
            extra,
        };
        write_slice(&dir.join(format!("IM{k:03}")), slice);
    }
}

/// The bytes of a file as stored and, for gzip files, decompressed.
fn contents(name: &str, bytes: &[u8]) -> Vec<u8> {
    let mut all = bytes.to_vec();
    if name.ends_with(".gz") {
        let mut d = flate2::read::GzDecoder::new(bytes);
        d.read_to_end(&mut all).unwrap();
    }
    all
}

#[test]
fn no_dicom_patient_tag_reaches_an_output() {
    let dir = tempfile::tempdir().unwrap();
    let opts = VolumeReadOptions::default();
    for t in 0..2 {
        let v = read_volume(
            &data().join(format!("synthetic3d/image_t{t}.nii.gz")),
            &opts,
        )
        .unwrap();
        write_series(&dir.path().join(format!("dicom_t{t}")), &v, t);
    }
    // The series reads back with the patient tags in it, so the test can see them leak.
    let raw = std::fs::read(dir.path().join("dicom_t0/IM000")).unwrap();
    assert!(raw.windows(10).any(|w| w == b"Doe^Jane^Q"));
    let text = SMALL_3D
        .replace(
            "{data}/synthetic3d/image_t0.nii.gz",
            s(&dir.path().join("dicom_t0")),
        )
        .replace(
            "{data}/synthetic3d/image_t1.nii.gz",
            s(&dir.path().join("dicom_t1")),
        );
    let sc = scenario(dir.path(), &text);
    let out = dir.path().join("out");
    run(&sc, &out);
    let written = files(&out);
    assert!(
        written.keys().any(|k| k.ends_with(".nii.gz")),
        "{:?}",
        written.keys()
    );
    for (name, bytes) in &written {
        let all = contents(name, bytes);
        for (tag, value) in PATIENT {
            let v = value.as_bytes();
            assert!(
                !all.windows(v.len()).any(|w| w == v),
                "{name} holds the patient tag {tag} ({value})"
            );
        }
    }
}

/// The file of the last `DataSet` of a `.pvd` in `dir`.
fn last_in_pvd(dir: &Path, pvd: &str) -> PathBuf {
    let text = std::fs::read_to_string(dir.join(pvd)).unwrap();
    let last = text.split("file=\"").last().unwrap();
    dir.join(&last[..last.find('"').unwrap()])
}

#[test]
fn a_3d_run_s_boundary_file_is_a_warp_target_of_its_initial_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenario(dir.path(), SMALL_3D);
    let run_dir = dir.path().join("run");
    run(&sc, &run_dir);
    let target = run_dir.join("boundary_001.vtp");
    let out = dir.path().join("warp");
    let (code, _, err) = ventrack(&[
        "warp",
        "--mesh",
        s(&run_dir.join("steps/step_0000.vtu")),
        "--targets",
        s(&target),
        "--out",
        s(&out),
        "-q",
    ]);
    assert_eq!(code, 0, "{err}");
    let warped = crate::common::read3(&last_in_pvd(&out, "series.pvd"));
    let tracked = crate::common::read3(&last_in_pvd(&run_dir, "times.pvd"));
    let boundary = match ventrack::io::read_surface(&target).unwrap() {
        ventrack::io::AnySurface::D3(b) => b,
        ventrack::io::AnySurface::D2(_) => panic!("a 2D boundary from a 3D run"),
    };
    let prescribed = warped.prescribed();
    assert_eq!(prescribed.len(), boundary.points.len());
    assert_eq!(prescribed, tracked.prescribed());
    for (k, &p) in prescribed.iter().enumerate() {
        // Point k of the boundary file is the k-th prescribed vertex: the warp puts it there,
        // where the run's own mesh at that time has it.
        assert!(
            (warped.points[p] - boundary.points[k]).norm() < 1e-9,
            "vertex {p}"
        );
        assert!(
            (warped.points[p] - tracked.points[p]).norm() < 1e-9,
            "vertex {p}"
        );
    }
}
