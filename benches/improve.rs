//! Feasible Newton on the two reference meshes shipped in `data/meshes`, timed like Mesquite's figures (the
//! optimizer alone, no I/O, median of 3 runs), with the ratio to Mesquite 2.99's wall time
//! measured on the same kind of 2-core machine (Mesquite is not installable here, so its
//! figures are the peer's: 0.19 s for the annulus, 2.7 s for the cube).
//!
//! Each mesh runs at both stopping rules: the relative change (the default) and Mesquite's
//! successive improvement, at the same tolerance.
//!
//! `-- sizes`: perturbed 2D meshes of about 5k, 20k and 50k vertices (the disk with an
//! elliptical hole, meshed at 30 degrees, interior vertices moved at random by up to 0.2 of
//! the edge length, cells kept positive), with the time per iteration at both rules.
//!
//! Run: `cargo bench --bench improve` (`-- 2d`, `-- 3d` or `-- sizes` for one set).

use std::path::PathBuf;
use std::time::Instant;
use ventrack::geometry::{Dim, Dimension, Mesh};
use ventrack::io::{read_mesh_d, ReadOptions};
use ventrack::meshing::shapes::disk_with_elliptical_hole;
use ventrack::meshing::{triangulate, TriangulateOptions};
use ventrack::quality::{feasible_newton, NewtonOptions, QualityStats, StoppingRule};

fn reference(name: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join("meshes")
        .join(name);
    p.exists().then_some(p)
}

/// User + system CPU seconds of this process so far (Linux `/proc/self/stat`), if readable.
fn cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &s[s.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn run<const D: usize>(name: &str, file: &str, mesquite: (f64, usize, f64))
where
    Dim<D>: Dimension<D>,
{
    let Some(path) = reference(file) else {
        println!("{name}: reference mesh {file} not found; skipped");
        return;
    };
    let mesh: Mesh<D> = match read_mesh_d(&path, &ReadOptions::default()) {
        Ok(m) => m,
        Err(e) => {
            println!("{name}: {e}");
            return;
        }
    };
    for stop in [StoppingRule::Relative, StoppingRule::SuccessiveImprovement] {
        run_rule(name, &mesh, stop, mesquite);
    }
}

fn run_rule<const D: usize>(
    name: &str,
    mesh: &Mesh<D>,
    stop: StoppingRule,
    mesquite: (f64, usize, f64),
) where
    Dim<D>: Dimension<D>,
{
    let opts = NewtonOptions {
        stop,
        ..NewtonOptions::default()
    };
    let mut walls = Vec::new();
    let mut cpus = Vec::new();
    let mut last = None;
    for _ in 0..3 {
        let mut m = mesh.clone();
        let c0 = cpu_seconds();
        let t = Instant::now();
        let r = feasible_newton(&mut m, &opts).expect("reference mesh is valid");
        walls.push(t.elapsed().as_secs_f64());
        if let (Some(a), Some(b)) = (c0, cpu_seconds()) {
            cpus.push(b - a);
        }
        last = Some((r, m));
    }
    let (r, m) = last.expect("three runs");
    walls.sort_by(f64::total_cmp);
    cpus.sort_by(f64::total_cmp);
    let wall = walls[1];
    let s = QualityStats::of(&m);
    let (mf, mit, mt) = mesquite;
    println!(
        "{name} [{stop:?}]: {} vertices ({} free), {} cells | f {:.7} -> {:.7} (Mesquite {mf:.7}, rel diff {:.1e}) | {} iterations (Mesquite {mit}), {} CG | wall {:.3} s median of 3 (runs {:.3} {:.3} {:.3}), CPU {} | ratio to Mesquite's {mt} s: {:.2}",
        m.n_points(),
        r.free_vertices,
        m.n_cells(),
        r.f_before,
        r.f_after,
        (r.f_after - mf).abs() / mf,
        r.iterations,
        r.cg_iterations,
        wall,
        walls[0],
        walls[1],
        walls[2],
        cpus.get(1).map_or("n/a".to_string(), |c| format!("{c:.2} s")),
        wall / mt,
    );
    println!("  IMR after: min/avg/rms/max/std {}", s.table_row());
    println!("  result hash {:016x}", result_hash(&m, r.f_after));
}

/// FNV-1a over the bits of the points and of `f` after: equal hashes from two builds say they
/// produced the same iterates.
fn result_hash<const D: usize>(mesh: &Mesh<D>, f: f64) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325_u64;
    let coords = mesh.points.iter().flat_map(|p| p.iter().copied());
    for v in coords.chain(std::iter::once(f)) {
        for b in v.to_bits().to_le_bytes() {
            h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

/// A 2D mesh of about `target` vertices with its interior vertices moved at random (seeded) by
/// up to `0.35 h` in each coordinate; moves that would invert a cell are halved, then dropped.
fn perturbed_disk(target: usize) -> Mesh<2> {
    // About 53.5k vertices at h = 0.0097 (the mesh2d bench); vertices go as 1 / h^2.
    let h = 0.0097 * (53_500.0 / target as f64).sqrt();
    let opts = TriangulateOptions {
        min_angle: 30.0,
        max_area: Some(TriangulateOptions::area_for_size(h)),
        ..Default::default()
    };
    let mut mesh = triangulate(&disk_with_elliptical_hole(h), &opts)
        .expect("the disk meshes")
        .mesh;
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut unit = || {
        // xorshift64*, uniform in [-1, 1).
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    };
    let mut cells_of = vec![Vec::new(); mesh.n_points()];
    for c in 0..mesh.n_cells() {
        for &v in mesh.cell(c) {
            cells_of[v as usize].push(c);
        }
    }
    for (p, around) in cells_of.iter().enumerate() {
        if mesh.is_prescribed(p) {
            continue;
        }
        let step = ventrack::geometry::Point::<2>::new(unit(), unit()) * (0.2 * h);
        let start = mesh.points[p];
        for scale in [1.0, 0.5, 0.25, 0.0] {
            mesh.points[p] = start + step * scale;
            if around.iter().all(|&c| !mesh.is_inverted(c)) {
                break;
            }
        }
    }
    mesh
}

/// Feasible Newton on perturbed meshes of about 5k, 20k and 50k vertices at both rules: time
/// per iteration (median of 3 runs) and iterations.
fn sizes() {
    println!("| vertices | free | cells | rule | iterations | CG | f before -> after | wall s (median of 3) | s per iteration | CPU s per iteration | result hash |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for target in [5_000, 20_000, 50_000] {
        let mesh = perturbed_disk(target);
        for stop in [StoppingRule::Relative, StoppingRule::SuccessiveImprovement] {
            let opts = NewtonOptions {
                stop,
                ..NewtonOptions::default()
            };
            let mut walls = Vec::new();
            let mut cpus = Vec::new();
            let mut last = None;
            for _ in 0..3 {
                let mut m = mesh.clone();
                let c0 = cpu_seconds();
                let t = Instant::now();
                let r = feasible_newton(&mut m, &opts).expect("the perturbed mesh is valid");
                walls.push(t.elapsed().as_secs_f64());
                if let (Some(a), Some(b)) = (c0, cpu_seconds()) {
                    cpus.push(b - a);
                }
                last = Some((r, m));
            }
            walls.sort_by(f64::total_cmp);
            cpus.sort_by(f64::total_cmp);
            let (r, m) = last.expect("three runs");
            println!(
                "| {} | {} | {} | {stop:?} | {} | {} | {:.7} -> {:.7} | {:.4} | {:.2e} | {} | {:016x} |",
                mesh.n_points(),
                r.free_vertices,
                mesh.n_cells(),
                r.iterations,
                r.cg_iterations,
                r.f_before,
                r.f_after,
                walls[1],
                walls[1] / r.iterations.max(1) as f64,
                cpus.get(1).map_or("n/a".to_string(), |c| format!(
                    "{:.2e}",
                    c / r.iterations.max(1) as f64
                )),
                result_hash(&m, r.f_after)
            );
        }
    }
}

fn main() {
    let threads = rayon::current_num_threads();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "improve bench: {threads} rayon threads, load average {}",
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    // `cargo bench --bench improve -- 2d` (or `3d`) runs one mesh; cargo's own flags are ignored.
    let only: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a == "2d" || a == "3d" || a == "sizes")
        .collect();
    let wanted = |d: &str| only.is_empty() || only.iter().any(|a| a == d);
    if wanted("sizes") {
        sizes();
    }
    if wanted("2d") {
        run::<2>(
            "annulus2d",
            "annulus2d_perturbed.vtk.gz",
            (1.0680754, 27, 0.19),
        );
    }
    if wanted("3d") {
        run::<3>(
            "cube_cavity3d",
            "cube_cavity3d_perturbed.vtk.gz",
            (1.4383291, 29, 2.7),
        );
    }
}
