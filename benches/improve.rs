//! Feasible Newton on the two reference meshes shipped in `data/meshes`, timed like Mesquite's figures (the
//! optimizer alone, no I/O, median of 3 runs), with the ratio to Mesquite 2.99's wall time
//! measured on the same kind of 2-core machine (Mesquite is not installable here, so its
//! figures are the peer's: 0.19 s for the annulus, 2.7 s for the cube).
//!
//! Run: `cargo bench --bench improve` (`-- 2d` or `-- 3d` for one mesh).

use std::path::PathBuf;
use std::time::Instant;
use ventrack::geometry::{Dim, Dimension, Mesh};
use ventrack::io::{read_mesh_d, ReadOptions};
use ventrack::quality::{feasible_newton, NewtonOptions, QualityStats};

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
    let opts = NewtonOptions::default();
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
        "{name}: {} vertices ({} free), {} cells | f {:.7} -> {:.7} (Mesquite {mf:.7}, rel diff {:.1e}) | {} iterations (Mesquite {mit}), {} CG | wall {:.3} s median of 3 (runs {:.3} {:.3} {:.3}), CPU {} | ratio to Mesquite's {mt} s: {:.2}",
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
        .filter(|a| a == "2d" || a == "3d")
        .collect();
    let wanted = |d: &str| only.is_empty() || only.iter().any(|a| a == d);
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
