//! Image-stage speed against the Python peers, same inputs, same run.
//!
//! Mean filter on 256^3 (k = 3, 4, 6) against `scipy.ndimage.uniform_filter`; median 3x3x3 on
//! 128^3 against `scipy.ndimage.median_filter`; connected components on 256^3 against
//! `scipy.ndimage.label`; rigid registration (mean squares, multi-resolution) of 256x256 slices
//! (the MNI slice padded) and of 128^3 volumes (the MNI crop resampled) moved by a known rigid
//! motion, against SimpleITK's `ImageRegistrationMethod` (Euler transform, mean squares,
//! regular-step gradient descent, shrink factors 4-2-1) when SimpleITK is importable. Run: `cargo bench --bench image` (the peer script is
//! `scripts/bench_image_peers.py`, run with `$VENTRACK_PYTHON`, else `python`, else `python3`;
//! without Python only our timings are printed).

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use nalgebra::{Matrix3, Rotation3, Vector3};

type PeerRows = Vec<(String, Vec<f64>)>;
use ventrack::image::{
    components, mean_filter, median_filter, register, resample, threshold, Connectivity,
    RegisterParams, Side, Transform, Volume,
};
use ventrack::io::{read_volume, write_nifti, VolumeReadOptions as ReadOptions};

/// `image` moved by `t`: moving(t(x)) = image(x), i.e. moving = image resampled through t^-1.
fn moved(image: &Volume, t: &Transform) -> Volume {
    let rt = t.matrix.transpose();
    let inv = Transform {
        matrix: rt,
        center: t.center,
        translation: -(rt * t.translation),
    };
    resample(image, image, &inv, 0.0)
}

/// Largest displacement error of `got` against `truth` over the corners of the grid, mm.
fn transform_error(grid: &Volume, got: &Transform, truth: &Transform) -> f64 {
    let mut worst = 0f64;
    for c in 0..8usize {
        let ijk = [
            if c & 1 == 1 {
                (grid.dims[0] - 1) as f64
            } else {
                0.0
            },
            if c & 2 == 2 {
                (grid.dims[1] - 1) as f64
            } else {
                0.0
            },
            if c & 4 == 4 {
                (grid.dims[2] - 1) as f64
            } else {
                0.0
            },
        ];
        let x = grid.world(ijk);
        worst = worst.max((got.apply(&x) - truth.apply(&x)).norm());
    }
    worst
}

/// Deterministic pseudo-random volume (xorshift), values in 0..1000.
fn noise(dims: [usize; 3], seed: u64) -> Volume {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut v = Volume::filled(dims, 0.0);
    for x in v.data.iter_mut() {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        *x = (s % 1000) as f32;
    }
    v
}

/// Best wall time of `reps` runs, seconds.
fn best<T>(reps: usize, mut f: impl FnMut() -> T) -> f64 {
    (0..reps)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(f());
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn peer(script: &Path, args: &[String]) -> Option<PeerRows> {
    let candidates = match std::env::var("VENTRACK_PYTHON") {
        Ok(p) => vec![p],
        Err(_) => vec!["python".to_string(), "python3".to_string()],
    };
    for py in candidates {
        let Ok(out) = Command::new(&py).arg(script).args(args).output() else {
            continue;
        };
        if !out.status.success() {
            eprintln!(
                "peer script failed with {py}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            continue;
        }
        let text = String::from_utf8_lossy(&out.stdout);
        let rows = text
            .lines()
            .filter_map(|l| {
                let mut it = l.split_whitespace();
                let name = it.next()?.to_string();
                let vals: Vec<f64> = it.filter_map(|x| x.parse().ok()).collect();
                (!vals.is_empty()).then_some((name, vals))
            })
            .collect();
        return Some(rows);
    }
    None
}

fn main() {
    let dir = tempfile::tempdir().expect("temporary folder");
    let big = noise([256, 256, 256], 1);
    let mid = noise([128, 128, 128], 2);
    let mask = threshold(&big, 300.0, Side::Below).expect("a valid threshold");
    let big_path = dir.path().join("big.nii");
    let mid_path = dir.path().join("mid.nii");
    write_nifti(&big_path, &big).expect("write");
    write_nifti(&mid_path, &mid).expect("write");

    // `cargo bench --bench image -- mean` runs only the tasks whose name contains "mean".
    let only: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let wanted = |name: &str| only.is_empty() || only.iter().any(|o| name.contains(o.as_str()));
    let mut ours: Vec<(String, String, f64)> = Vec::new();
    for k in [3, 4, 6] {
        let name = format!("mean_k{k}");
        if wanted(&name) {
            let t = best(3, || mean_filter(&big, k).expect("k > 0"));
            ours.push((name, "256^3".into(), t));
        }
    }
    if wanted("median_k3") {
        let t = best(1, || median_filter(&mid, 3).expect("k > 0"));
        ours.push(("median_k3".into(), "128^3".into(), t));
    }
    if wanted("label_6") {
        let t = best(3, || components(&mask, Connectivity::Face));
        ours.push(("label_6".into(), "256^3".into(), t));
    }

    // Registration inputs: the MNI slice padded to 256x256, the MNI crop resampled to 128^3.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
    let slice = read_volume(
        &root.join("mni_axial_ventricles.png"),
        &ReadOptions::default(),
    )
    .expect("the shipped slice");
    let mut f2 = Volume::filled([256, 256, 1], 0.0);
    f2.direction = slice.direction;
    f2.origin = [0.0, 255.0, 0.0];
    let (ox, oy) = ((256 - slice.dims[0]) / 2, (256 - slice.dims[1]) / 2);
    for j in 0..slice.dims[1] {
        for i in 0..slice.dims[0] {
            f2.set(i + ox, j + oy, 0, slice.get(i, j, 0));
        }
    }
    let crop = read_volume(
        &root.join("mni_ventricles_crop.nii.gz"),
        &ReadOptions::default(),
    )
    .expect("the shipped crop");
    let mut f3 = Volume::filled([128, 128, 128], 0.0);
    f3.direction = crop.direction;
    f3.origin = crop.origin;
    for a in 0..3 {
        f3.spacing[a] = crop.spacing[a] * (crop.dims[a] - 1) as f64 / 127.0;
    }
    for k in 0..128 {
        for j in 0..128 {
            for i in 0..128 {
                let q = crop.index_of(&f3.world([i as f64, j as f64, k as f64]));
                f3.set(i, j, k, crop.sample(q));
            }
        }
    }
    let c2 = f2.world([127.5, 127.5, 0.0]);
    let t2 = Transform {
        matrix: *Rotation3::from_axis_angle(&Vector3::z_axis(), 4f64.to_radians()).matrix(),
        center: c2,
        translation: Vector3::new(3.0, -2.0, 0.0),
    };
    let c3 = f3.world([63.5, 63.5, 63.5]);
    let t3 = Transform {
        matrix: *Rotation3::new(Vector3::new(0.03, -0.04, 0.05)).matrix(),
        center: c3,
        translation: Vector3::new(2.0, -1.5, 1.0),
    };
    let m2 = moved(&f2, &t2);
    let m3 = moved(&f3, &t3);
    let reg_paths: Vec<_> = ["f2.nii", "m2.nii", "f3.nii", "m3.nii"]
        .iter()
        .map(|n| dir.path().join(n))
        .collect();
    for (p, v) in reg_paths.iter().zip([&f2, &m2, &f3, &m3]) {
        write_nifti(p, v).expect("write");
    }
    let mut errors: Vec<(String, f64)> = Vec::new();
    if wanted("reg2d") {
        let mut r = None;
        let t = best(3, || {
            r = Some(register(&f2, &m2, &RegisterParams::default()))
        });
        let r = r.expect("ran").expect("registration succeeds");
        errors.push(("reg2d".into(), transform_error(&f2, &r.transform, &t2)));
        ours.push(("reg2d".into(), "256^2".into(), t));
    }
    if wanted("reg3d") {
        let mut r = None;
        let t = best(1, || {
            r = Some(register(&f3, &m3, &RegisterParams::default()))
        });
        let r = r.expect("ran").expect("registration succeeds");
        errors.push(("reg3d".into(), transform_error(&f3, &r.transform, &t3)));
        ours.push(("reg3d".into(), "128^3".into(), t));
    }

    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/bench_image_peers.py");
    let mut args = vec![
        big_path.display().to_string(),
        mid_path.display().to_string(),
    ];
    args.extend(reg_paths.iter().map(|p| p.display().to_string()));
    args.extend(ours.iter().map(|(n, _, _)| n.clone()));
    let peers = peer(&script, &args);
    println!(
        "{:12} {:>7} {:>12} {:>12} {:>8}",
        "task", "size", "ventrack s", "peer s", "ratio"
    );
    for (name, size, t) in &ours {
        let p = peers
            .as_ref()
            .and_then(|v| v.iter().find(|(n, _)| n == name).map(|(_, s)| s[0]));
        match p {
            Some(p) => println!("{name:12} {size:>7} {t:12.4} {p:12.4} {:8.2}", t / p),
            None => println!("{name:12} {size:>7} {t:12.4} {:>12} {:>8}", "-", "-"),
        }
    }
    for (name, e) in &errors {
        let truth = if name == "reg2d" { &t2 } else { &t3 };
        let grid = if name == "reg2d" { &f2 } else { &f3 };
        // The peer prints its transform as: matrix (9, row-major), centre (3), translation (3).
        let peer_err = peers.as_ref().and_then(|v| {
            let (_, p) = v.iter().find(|(n, _)| *n == format!("{name}_tf"))?;
            if p.len() < 15 {
                return None;
            }
            let t = Transform {
                matrix: Matrix3::from_row_slice(&p[..9]),
                center: Vector3::new(p[9], p[10], p[11]),
                translation: Vector3::new(p[12], p[13], p[14]),
            };
            Some(transform_error(grid, &t, truth))
        });
        println!(
            "{name}: worst corner error ventrack {e:.3} mm, peer {} (true rotation {:.2} deg)",
            peer_err.map_or("-".to_string(), |p| format!("{p:.3} mm")),
            truth.angle_deg()
        );
    }
    if peers.is_none() {
        println!("(no Python peer: set VENTRACK_PYTHON to a Python with numpy, scipy, nibabel)");
    }
    println!("ratio = ventrack time / peer time (below 1: ventrack faster)");
}
