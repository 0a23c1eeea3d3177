//! VTU write speed and size on a mesh of a real run, against meshio and pyvista on the same
//! mesh in the same run: ventrack writes the mesh zlib-compressed (its default) and
//! uncompressed, then `scripts/bench_vtu_write_peers.py` (with `$PYTHON`, default `python3`)
//! writes it with meshio (zlib and uncompressed) and pyvista, and prints every time, size and
//! ratio.
//!
//! Run: `cargo bench --bench vtu_write -- MESH.vtu` (a step of `ventrack demo`, say
//! `ventrack-demo/3d/steps/step_0003.vtu`).

use std::path::PathBuf;
use std::time::Instant;
use ventrack::geometry::{Dim, Dimension, Mesh, Point};
use ventrack::io::{read_mesh, write_vtu_with, AnyMesh, Fields, ReadOptions, VtuOptions};
use ventrack::quality::cell_qualities;

/// Median of `reps` timings of `f`, in seconds.
fn time(reps: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[reps / 2]
}

/// The arrays a run writes with every step: displacement, quality, the inverted flag.
fn fields<const D: usize>(m: &Mesh<D>) -> Fields
where
    Dim<D>: Dimension<D>,
{
    let q = cell_qualities(m);
    let disp: Vec<f64> = m
        .points
        .iter()
        .flat_map(|p: &Point<D>| (0..3).map(move |c| if c < D { 0.1 * p[c] } else { 0.0 }))
        .collect();
    Fields::default()
        .point("displacement", disp, 3)
        .cell("inverse_mean_ratio", q.iter().map(|c| c.q).collect(), 1)
        .cell_int(
            "inverted",
            q.iter().map(|c| i32::from(c.inverted)).collect(),
            1,
        )
        .at_time(1.0)
}

fn bench<const D: usize>(m: &Mesh<D>, dir: &std::path::Path) -> serde_json::Value
where
    Dim<D>: Dimension<D>,
{
    let f = fields(m);
    let mut out = serde_json::Map::new();
    for (name, compress) in [("zlib", true), ("raw", false)] {
        let path = dir.join(format!("ventrack_{name}.vtu"));
        let opts = VtuOptions { compress };
        let t = time(5, || write_vtu_with(&path, m, &f, &opts).expect("write"));
        let size = std::fs::metadata(&path).map(|x| x.len()).unwrap_or(0);
        println!("ventrack write, {name:4}: {t:.4} s, {size} bytes");
        out.insert(format!("write_{name}"), t.into());
        out.insert(format!("size_{name}"), size.into());
        out.insert(format!("file_{name}"), path.display().to_string().into());
    }
    out.insert("points".into(), m.n_points().into());
    out.insert("cells".into(), m.n_cells().into());
    serde_json::Value::Object(out)
}

fn main() {
    let Some(input) = std::env::args().skip(1).find(|a| a.ends_with(".vtu")) else {
        eprintln!("usage: cargo bench --bench vtu_write -- MESH.vtu");
        std::process::exit(2);
    };
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/bench-vtu-write");
    std::fs::create_dir_all(&dir).expect("create target/bench-vtu-write");
    let mesh = read_mesh(input.as_ref(), &ReadOptions::default()).expect("read the mesh");
    let result = match &mesh {
        AnyMesh::D2(m) => bench(m, &dir),
        AnyMesh::D3(m) => bench(m, &dir),
    };
    println!(
        "{} points, {} cells, {} threads",
        result["points"],
        result["cells"],
        rayon::current_num_threads()
    );
    let json = dir.join("ventrack.json");
    std::fs::write(&json, result.to_string()).expect("write the times");
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scripts/bench_vtu_write_peers.py");
    let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    let status = std::process::Command::new(python)
        .arg(script)
        .arg(&json)
        .status();
    if !matches!(status, Ok(s) if s.success()) {
        eprintln!("the peer script did not run (set PYTHON to a Python with meshio and pyvista)");
    }
}
