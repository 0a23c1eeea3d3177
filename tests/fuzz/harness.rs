//! A stable-Rust mutation fuzzer for every reader and the scenario parser: seeds from `data/`
//! (and small files made by the writers), mutated with a seeded ChaCha generator, so a run of
//! N cases is the same on every machine. Each case is written to a file with the reader's
//! extension and read in-process; a panic is a failure (allocation failures abort the
//! process, which fails the run too). Used by `tests/it/fuzz_readers.rs` (a short run in the
//! test command) and `examples/fuzz.rs` (long runs outside CI).

#![allow(dead_code)]

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ventrack::geometry::{Mesh, Point, Surface};
use ventrack::image::Volume;
use ventrack::io::{self, Fields, ReadOptions, VolumeReadOptions};

/// A reader under test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    Nifti,
    NiftiGz,
    Png,
    Tiff,
    Dicom,
    Vti,
    Vtu,
    Vtp,
    Legacy,
    Obj,
    PolylineCsv,
    PointTable,
    Scenario,
}

impl Target {
    /// Every target.
    pub const ALL: [Target; 13] = [
        Target::Nifti,
        Target::NiftiGz,
        Target::Png,
        Target::Tiff,
        Target::Dicom,
        Target::Vti,
        Target::Vtu,
        Target::Vtp,
        Target::Legacy,
        Target::Obj,
        Target::PolylineCsv,
        Target::PointTable,
        Target::Scenario,
    ];

    /// The target named `name` (its lower-case variant name).
    pub fn named(name: &str) -> Option<Target> {
        Target::ALL
            .into_iter()
            .find(|t| format!("{t:?}").eq_ignore_ascii_case(name))
    }

    fn file_name(self) -> &'static str {
        match self {
            Target::Nifti => "case.nii",
            Target::NiftiGz => "case.nii.gz",
            Target::Png => "case.png",
            Target::Tiff => "case.tif",
            Target::Dicom => "case.dcm",
            Target::Vti => "case.vti",
            Target::Vtu => "case.vtu",
            Target::Vtp => "case.vtp",
            Target::Legacy => "case.vtk",
            Target::Obj => "case.obj",
            Target::PolylineCsv => "case.csv",
            Target::PointTable => "targets.csv",
            Target::Scenario => "case.toml",
        }
    }

    /// Whether the seeds are gzip whose content is mutated (and re-compressed half the time).
    fn gzipped(self) -> bool {
        self == Target::NiftiGz
    }

    fn is_text(self) -> bool {
        matches!(
            self,
            Target::Obj
                | Target::PolylineCsv
                | Target::PointTable
                | Target::Scenario
                | Target::Legacy
        )
    }

    /// Reads `path` with this target's reader; the result itself does not matter.
    pub fn read(self, path: &Path) -> bool {
        let v = VolumeReadOptions::default();
        let m = ReadOptions::default();
        match self {
            Target::Nifti | Target::NiftiGz | Target::Png | Target::Tiff | Target::Dicom => {
                io::read_volume(path, &v).is_ok()
            }
            Target::Vti => io::read_vti(path).is_ok(),
            Target::Vtu => io::read_vtu(path, &m).is_ok(),
            Target::Vtp => io::read_vtp(path).is_ok(),
            Target::Legacy => io::read_legacy_vtk_any(path, &m).is_ok(),
            Target::Obj => io::read_obj(path).is_ok(),
            Target::PolylineCsv => io::read_polyline_csv(path).is_ok(),
            Target::PointTable => io::read_point_table(path).is_ok(),
            Target::Scenario => ventrack::pipeline::Scenario::load(path).is_ok(),
        }
    }
}

/// A file of the crate's `data/` (found from the root crate and from the `fuzz/` crate).
fn data(rel: &str) -> PathBuf {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let root = if here.join("data").is_dir() {
        here
    } else {
        here.parent().unwrap_or(here)
    };
    root.join("data").join(rel)
}

/// Whether `b` starts with the gzip magic.
fn is_gzip(b: &[u8]) -> bool {
    b.starts_with(&[0x1F, 0x8B])
}

/// The entry point of the cargo-fuzz targets: reads `bytes` with the reader of `t`, in a work
/// folder made once per process. A panic or an allocation past libFuzzer's limit is a finding.
pub fn fuzz_one(t: Target, bytes: &[u8]) {
    static WORK: std::sync::OnceLock<tempfile::TempDir> = std::sync::OnceLock::new();
    let work = WORK.get_or_init(|| tempfile::tempdir().expect("a work folder"));
    read_bytes(t, bytes, work.path());
}

/// The seed files of a cargo-fuzz target: [`seeds`], and for a gzipped target the shipped
/// gzip file too (a target's input is its file's content, gzipped by [`read_bytes`] unless
/// it is gzip already).
pub fn fuzz_seeds(t: Target, dir: &Path) -> Vec<Vec<u8>> {
    let mut s = seeds(t, dir);
    if t.gzipped() {
        s.push(
            std::fs::read(data("mni_ventricles_crop_ventricles.nii.gz")).expect("a shipped seed"),
        );
    }
    s
}

/// Reads `bytes` with the reader of `t` (written to the target's file name in `dir`, and
/// gzipped first for a gzipped target unless they are gzip already): the entry point of the
/// cargo-fuzz targets in `fuzz/`.
pub fn read_bytes(t: Target, bytes: &[u8], dir: &Path) -> bool {
    let path = dir.join(t.file_name());
    let written = if t.gzipped() && !is_gzip(bytes) {
        std::fs::write(&path, gzip(bytes))
    } else {
        std::fs::write(&path, bytes)
    };
    written.expect("the case is written");
    t.read(&path)
}

fn gunzip(b: &[u8]) -> Vec<u8> {
    use std::io::Read as _;
    let mut out = Vec::new();
    let _ = flate2::read::MultiGzDecoder::new(b).read_to_end(&mut out);
    out
}

fn gzip(b: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    let _ = e.write_all(b);
    e.finish().unwrap_or_default()
}

/// A small volume with a bright ball, for the volume writers.
fn small_volume(dims: [usize; 3]) -> Volume {
    let mut v = Volume::filled(dims, 10.0);
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let r = (i as f64 - 3.0).powi(2) + (j as f64 - 3.0).powi(2);
                let idx = v.index(i, j, k);
                v.data[idx] = if r < 5.0 { 200.0 } else { 10.0 };
            }
        }
    }
    v
}

fn square_mesh() -> Mesh<2> {
    let p = vec![
        Point::<2>::new(0.0, 0.0),
        Point::<2>::new(1.0, 0.0),
        Point::<2>::new(1.0, 1.0),
        Point::<2>::new(0.0, 1.0),
        Point::<2>::new(0.5, 0.5),
    ];
    let cells = vec![0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4];
    Mesh::<2>::new(p, cells, None, false).expect("a valid square")
}

fn tet_mesh() -> Mesh<3> {
    let p = vec![
        Point::<3>::new(0.0, 0.0, 0.0),
        Point::<3>::new(1.0, 0.0, 0.0),
        Point::<3>::new(0.0, 1.0, 0.0),
        Point::<3>::new(0.0, 0.0, 1.0),
        Point::<3>::new(1.0, 1.0, 1.0),
    ];
    Mesh::<3>::new(p, vec![0, 1, 2, 3, 1, 2, 3, 4], None, true).expect("two tetrahedra")
}

/// A closed tetrahedron surface.
fn tet_surface() -> Surface<3> {
    let p = tet_mesh().points[..4].to_vec();
    Surface::new(p, vec![0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3]).expect("a closed surface")
}

/// The unit square's boundary loop.
fn square_loop() -> Surface<2> {
    let p = square_mesh().points[..4].to_vec();
    Surface::new(p, vec![0, 1, 1, 2, 2, 3, 3, 0]).expect("a closed loop")
}

/// A one-slice DICOM file of 6 x 5 pixels (16-bit, explicit VR little endian).
fn dicom_seed(path: &Path) {
    use dicom_core::value::PrimitiveValue;
    use dicom_core::{dicom_value, Tag, VR};
    use dicom_object::mem::InMemElement;
    use dicom_object::meta::FileMetaTableBuilder;
    let el = |g, e, vr, v| InMemElement::new(Tag(g, e), vr, v);
    let ds = |v: &[f64]| PrimitiveValue::Strs(v.iter().map(|x| x.to_string()).collect());
    let pixels: Vec<u16> = (0..30).map(|n| (n * 37 % 500) as u16).collect();
    let obj = dicom_object::InMemDicomObject::from_element_iter([
        el(
            0x0008,
            0x0016,
            VR::UI,
            dicom_value!(Str, "1.2.840.10008.5.1.4.1.1.2"),
        ),
        el(0x0008, 0x0018, VR::UI, dicom_value!(Str, "1.2.3.4")),
        el(0x0020, 0x000E, VR::UI, dicom_value!(Str, "1.2.3")),
        el(0x0020, 0x0032, VR::DS, ds(&[0.0, 0.0, 0.0])),
        el(0x0020, 0x0037, VR::DS, ds(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0])),
        el(0x0028, 0x0002, VR::US, dicom_value!(U16, 1)),
        el(0x0028, 0x0008, VR::IS, dicom_value!(Str, "1")),
        el(0x0028, 0x0010, VR::US, dicom_value!(U16, 5)),
        el(0x0028, 0x0011, VR::US, dicom_value!(U16, 6)),
        el(0x0028, 0x0030, VR::DS, ds(&[0.5, 0.5])),
        el(0x0028, 0x0100, VR::US, dicom_value!(U16, 16)),
        el(0x0028, 0x0101, VR::US, dicom_value!(U16, 12)),
        el(0x0028, 0x0102, VR::US, dicom_value!(U16, 11)),
        el(0x0028, 0x0103, VR::US, dicom_value!(U16, 0)),
        el(0x7FE0, 0x0010, VR::OW, PrimitiveValue::U16(pixels.into())),
    ]);
    obj.with_meta(
        FileMetaTableBuilder::new()
            .transfer_syntax("1.2.840.10008.1.2.1")
            .media_storage_sop_class_uid("1.2.840.10008.5.1.4.1.1.2")
            .media_storage_sop_instance_uid("1.2.3.4"),
    )
    .expect("a meta group")
    .write_to_file(path)
    .expect("the seed is written");
}

/// The seed files of a target: from `data/` where one is small enough, else made by the
/// writers of the library (the content, ungzipped, for gzipped targets).
pub fn seeds(t: Target, dir: &Path) -> Vec<Vec<u8>> {
    let made = |name: &str, write: &dyn Fn(&Path)| {
        let p = dir.join(name);
        write(&p);
        std::fs::read(&p).expect("a seed")
    };
    let read = |rel: &str| std::fs::read(data(rel)).expect("a shipped seed");
    let vol = small_volume([7, 6, 3]);
    match t {
        Target::Nifti => vec![made("s.nii", &|p| io::write_nifti(p, &vol).unwrap())],
        Target::NiftiGz => vec![
            gunzip(&read("mni_ventricles_crop.nii.gz")),
            made("s.nii", &|p| io::write_nifti(p, &vol).unwrap()),
        ],
        Target::Png => vec![
            read("phantom2d/ventricles_t0.png"),
            made("s.png", &|p| {
                io::write_png(p, &small_volume([7, 6, 1])).unwrap()
            }),
        ],
        Target::Tiff => vec![made("s.tif", &|p| {
            let f = std::fs::File::create(p).unwrap();
            let mut enc = tiff::encoder::TiffEncoder::new(f).unwrap();
            let px: Vec<u16> = (0..42).map(|n| n * 100).collect();
            enc.write_image::<tiff::encoder::colortype::Gray16>(7, 6, &px)
                .unwrap();
            enc.write_image::<tiff::encoder::colortype::Gray16>(7, 6, &px)
                .unwrap();
        })],
        Target::Dicom => vec![made("s.dcm", &|p| dicom_seed(p))],
        Target::Vti => vec![made("s.vti", &|p| io::write_vti(p, &vol, "image").unwrap())],
        Target::Vtu => vec![
            made("s.vtu", &|p| {
                io::write_vtu(p, &square_mesh(), &Fields::default()).unwrap()
            }),
            made("t.vtu", &|p| {
                io::write_vtu(p, &tet_mesh(), &Fields::default()).unwrap()
            }),
        ],
        Target::Vtp => vec![made("s.vtp", &|p| {
            io::write_vtp(p, &tet_surface(), &Fields::default()).unwrap()
        })],
        Target::Legacy => vec![
            made("s.vtk", &|p| {
                io::write_legacy_vtk(p, &square_mesh(), &Fields::default()).unwrap()
            }),
            made("t.vtk", &|p| {
                io::write_legacy_vtk(p, &tet_mesh(), &Fields::default()).unwrap()
            }),
        ],
        Target::Obj => vec![made("s.obj", &|p| {
            io::write_obj(p, &tet_surface()).unwrap()
        })],
        Target::PolylineCsv => vec![made("s.csv", &|p| {
            io::write_polyline_csv(p, &square_loop()).unwrap()
        })],
        Target::PointTable => vec![b"id,x,y\n0,0,0\n1,1.1,0\n2,1.1,1\n3,0,1\n".to_vec()],
        Target::Scenario => vec![
            read("scenarios/phantom2d_sim3.toml"),
            read("scenarios/synthetic3d_sim3.toml"),
        ],
    }
}

/// Byte patterns that break sizes and offsets.
const INTERESTING_U32: [u32; 10] = [
    0,
    1,
    0x7F,
    0xFF,
    0xFFFF,
    0x7FFF_FFFF,
    0xEFFF_FFFE,
    0xFFFF_FFFF,
    0x4E6E_6B28, // 1e9 as f32
    0x7FC0_0000, // NaN as f32
];

/// Numbers that break text formats.
const INTERESTING_TEXT: [&str; 14] = [
    "0",
    "-1",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "4294967296",
    "18446744073709551615",
    "1000000000000",
    "34",
    "1e-300",
    "2147483648",
    "-0",
    "\u{ff}",
];

/// One mutation of `b`.
fn mutate_once(b: &mut Vec<u8>, rng: &mut ChaCha8Rng, text: bool) {
    if b.is_empty() {
        b.push(rng.gen());
        return;
    }
    let at = rng.gen_range(0..b.len());
    match rng.gen_range(0..8) {
        0 => b[at] ^= 1 << rng.gen_range(0..8),
        1 => b[at] = [0u8, 0xFF, 0x7F, 0x80, b'0', b'\n'][rng.gen_range(0..6)],
        2 => {
            let v = INTERESTING_U32[rng.gen_range(0..INTERESTING_U32.len())];
            let bytes = if rng.gen() {
                v.to_le_bytes()
            } else {
                v.to_be_bytes()
            };
            let end = (at + 4).min(b.len());
            b[at..end].copy_from_slice(&bytes[..end - at]);
        }
        3 => {
            let n = rng.gen_range(1..=64.min(b.len() - at));
            b.drain(at..at + n);
        }
        4 => {
            let n = rng.gen_range(1..=64.min(b.len() - at));
            let chunk: Vec<u8> = b[at..at + n].to_vec();
            let to = rng.gen_range(0..=b.len());
            b.splice(to..to, chunk);
        }
        5 => b.truncate(at),
        6 if text => replace_number(b, at, rng),
        _ => {
            let n = rng.gen_range(1..=16);
            let noise: Vec<u8> = (0..n).map(|_| rng.gen()).collect();
            b.splice(at..at, noise);
        }
    }
}

/// Replaces the number (run of digits, signs, dots, exponents) at or after `at` with an
/// interesting one.
fn replace_number(b: &mut Vec<u8>, at: usize, rng: &mut ChaCha8Rng) {
    let is_num = |c: u8| c.is_ascii_digit() || matches!(c, b'-' | b'+' | b'.' | b'e' | b'E');
    let Some(start) = (at..b.len()).find(|&i| b[i].is_ascii_digit()) else {
        return;
    };
    let mut s = start;
    while s > 0 && is_num(b[s - 1]) {
        s -= 1;
    }
    let mut e = start;
    while e < b.len() && is_num(b[e]) {
        e += 1;
    }
    let new = INTERESTING_TEXT[rng.gen_range(0..INTERESTING_TEXT.len())];
    b.splice(s..e, new.bytes());
}

/// What a run found.
#[derive(Debug, Default)]
pub struct Report {
    /// Cases read.
    pub executions: u64,
    /// Cases the reader accepted.
    pub accepted: u64,
    /// Cases that panicked, with the file kept for each.
    pub panics: Vec<PathBuf>,
    /// The slowest case and its time.
    pub slowest: (Duration, u64),
}

/// How long a run goes: a number of cases (deterministic) or a wall-clock time.
#[derive(Debug, Clone, Copy)]
pub enum Length {
    /// Exactly this many cases.
    Cases(u64),
    /// Until this much time has passed.
    Time(Duration),
}

/// The generator of a run of target `t` from `seed`.
fn generator(t: Target, seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed ^ (t as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

/// The next case: 1 to 4 mutations stacked on one of the seeds (gzipped half the time for a
/// gzipped target).
fn next_case(t: Target, corpus: &[Vec<u8>], rng: &mut ChaCha8Rng) -> Vec<u8> {
    let mut b = corpus[rng.gen_range(0..corpus.len())].clone();
    for _ in 0..rng.gen_range(1..=4) {
        mutate_once(&mut b, rng, t.is_text());
    }
    if t.gzipped() && rng.gen_bool(0.5) {
        b = gzip(&b);
    }
    b
}

/// The bytes of case `n` (counted from 0) of the run of `t` from `seed`, without reading any:
/// a case a long run reports (slow, or a panic) is reproduced from its number.
pub fn case(t: Target, seed: u64, n: u64, work: &Path) -> Vec<u8> {
    let corpus = seeds(t, work);
    let mut rng = generator(t, seed);
    for _ in 0..n {
        next_case(t, &corpus, &mut rng);
    }
    next_case(t, &corpus, &mut rng)
}

/// Runs target `t` from `seed`: each case stacks 1 to 4 mutations on one of the seeds. Files
/// that made the reader panic are kept in `keep`.
pub fn run(t: Target, seed: u64, length: Length, work: &Path, keep: &Path) -> Report {
    let corpus = seeds(t, work);
    let mut rng = generator(t, seed);
    let path = work.join(t.file_name());
    let start = Instant::now();
    let mut r = Report::default();
    loop {
        let done = match length {
            Length::Cases(n) => r.executions >= n,
            Length::Time(d) => start.elapsed() >= d,
        };
        if done {
            return r;
        }
        let b = next_case(t, &corpus, &mut rng);
        std::fs::write(&path, &b).expect("the case is written");
        let t0 = Instant::now();
        let outcome = std::panic::catch_unwind(|| t.read(&path));
        let took = t0.elapsed();
        if took > r.slowest.0 {
            r.slowest = (took, r.executions);
        }
        match outcome {
            Ok(ok) => r.accepted += u64::from(ok),
            Err(_) => {
                let _ = std::fs::create_dir_all(keep);
                let kept = keep.join(format!("{:?}-{seed}-{}-{}", t, r.executions, t.file_name()));
                let _ = std::fs::write(&kept, &b);
                r.panics.push(kept);
            }
        }
        r.executions += 1;
    }
}
