//! Speed of the quality statistics and of VTU writing and reading on the 1M-tetrahedron
//! structured cube (56^3 vertices, 6 tetrahedra per cube), against VTK, meshio and pyvista on the
//! same cube: after timing ventrack this runs `scripts/bench_io_peers.py` (with `$PYTHON`, default
//! `python3`) on the VTU it wrote, which prints the ratios.
//!
//! Run: `cargo bench --bench io_quality` (optional argument: vertices per side, default 56).

use std::path::PathBuf;
use std::time::Instant;
use ventrack::geometry::{Mesh, Point};
use ventrack::io::{read_vtu, write_vtu_with, Fields, ReadOptions, VtuOptions};
use ventrack::quality::{cell_qualities, QualityStats};

/// The structured cube [0,1]^3 with `n` vertices per side, each small cube split into the 6
/// tetrahedra around its main diagonal (Kuhn), all positively oriented.
fn cube(n: usize) -> Mesh<3> {
    let h = 1.0 / (n - 1) as f64;
    let id = |i: usize, j: usize, k: usize| (i + n * (j + n * k)) as u32;
    let mut points = Vec::with_capacity(n * n * n);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                points.push(Point::<3>::new(i as f64 * h, j as f64 * h, k as f64 * h));
            }
        }
    }
    let perms = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let mut cells = Vec::with_capacity((n - 1).pow(3) * 24);
    for k in 0..n - 1 {
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                for (p, perm) in perms.iter().enumerate() {
                    let mut c = [i, j, k];
                    let mut tet = [id(i, j, k), 0, 0, 0];
                    for (s, &axis) in perm.iter().enumerate() {
                        c[axis] += 1;
                        tet[s + 1] = id(c[0], c[1], c[2]);
                    }
                    // Odd permutations give negative tetrahedra: swap the last two.
                    if [1, 2, 5].contains(&p) {
                        tet.swap(2, 3);
                    }
                    cells.extend_from_slice(&tet);
                }
            }
        }
    }
    Mesh::new(points, cells, None, false).expect("the Kuhn cube is a valid mesh")
}

/// Median of `reps` timings of `f`, in seconds.
fn time<T>(reps: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut t = Vec::with_capacity(reps);
    let mut out = None;
    for _ in 0..reps {
        let s = Instant::now();
        out = Some(f());
        t.push(s.elapsed().as_secs_f64());
    }
    t.sort_by(f64::total_cmp);
    (t[reps / 2], out.expect("reps >= 1"))
}

fn main() {
    let n: usize = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(56);
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("target")
        .join("bench-io");
    std::fs::create_dir_all(&dir).expect("create target/bench-io");
    let s = Instant::now();
    let mesh = cube(n);
    println!(
        "structured cube: {} points, {} tetrahedra (built and validated in {:.3} s), {} threads",
        mesh.n_points(),
        mesh.n_cells(),
        s.elapsed().as_secs_f64(),
        rayon::current_num_threads()
    );
    let reps = 5;
    let (t_q, q) = time(reps, || cell_qualities(&mesh));
    assert_eq!(q.len(), mesh.n_cells());
    let (t_table, _) = time(reps, || {
        QualityStats::from_qualities(&cell_qualities(&mesh))
    });
    let (t_stats, stats) = time(reps, || QualityStats::of(&mesh));
    let (t_new, _) = time(3, || {
        Mesh::<3>::new(mesh.points.clone(), mesh.cells.clone(), None, false).expect("valid")
    });
    let vtu = dir.join("cube.vtu");
    let plain = VtuOptions { compress: false };
    let (t_write, _) = time(reps, || {
        write_vtu_with(&vtu, &mesh, &Fields::default(), &plain).expect("write")
    });
    let size = std::fs::metadata(&vtu).map(|m| m.len()).unwrap_or(0);
    let zvtu = dir.join("cube_zlib.vtu");
    let opts = VtuOptions { compress: true };
    let (t_zwrite, _) = time(3, || {
        write_vtu_with(&zvtu, &mesh, &Fields::default(), &opts).expect("write")
    });
    let zsize = std::fs::metadata(&zvtu).map(|m| m.len()).unwrap_or(0);
    let (t_read, back) = time(reps, || {
        read_vtu(&vtu, &ReadOptions::default()).expect("read")
    });
    assert!(matches!(back, ventrack::io::AnyMesh::D3(ref m) if *m == mesh));
    let (t_zread, _) = time(3, || {
        read_vtu(&zvtu, &ReadOptions::default()).expect("read")
    });
    println!(
        "quality stats: min {:.6} max {:.6} avg {:.6}",
        stats.min, stats.max, stats.avg
    );
    println!("{:<44} {:>10}", "ventrack (median of runs)", "seconds");
    let rows = [
        ("inverse mean ratio per cell", t_q),
        ("table statistics (q, min/avg/rms/max/std)", t_table),
        ("QualityStats::of (the above + angles)", t_stats),
        ("Mesh::new alone (validate, orient, boundary)", t_new),
        ("write VTU, binary, uncompressed", t_write),
        ("read VTU, uncompressed (parse + validate)", t_read),
        ("write VTU, zlib", t_zwrite),
        ("read VTU, zlib", t_zread),
    ];
    for (name, t) in rows {
        println!("{name:<44} {t:>10.3}");
    }
    println!(
        "VTU sizes: {:.1} MB uncompressed, {:.1} MB zlib; read+write uncompressed {:.3} s",
        size as f64 / 1e6,
        zsize as f64 / 1e6,
        t_read + t_write
    );
    let json = dir.join("ventrack_times.json");
    let text = format!(
        "{{\"cells\": {}, \"points\": {}, \"quality\": {t_q}, \"table\": {t_table}, \"stats\": {t_stats}, \"mesh_new\": {t_new}, \"write\": {t_write}, \"read\": {t_read}, \"write_zlib\": {t_zwrite}, \"read_zlib\": {t_zread}, \"vtu_bytes\": {size}}}\n",
        mesh.n_cells(),
        mesh.n_points()
    );
    std::fs::write(&json, text).expect("write timings");
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scripts")
        .join("bench_io_peers.py");
    let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    match std::process::Command::new(&python)
        .arg(&script)
        .arg(&vtu)
        .arg(&json)
        .status()
    {
        Ok(s) if s.success() => {}
        Ok(s) => {
            println!("peer script failed ({s}); set PYTHON to a Python with vtk, meshio, pyvista")
        }
        Err(e) => println!("could not run {python} for the peer script: {e}"),
    }
}
