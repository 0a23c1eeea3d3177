//! Speed and quality of 3D isosurface stuffing on the cross-check domains: a sphere, an
//! ellipsoid with an ellipsoidal cavity, a sphere given as a signed distance on a grid, and the
//! ventricles of the shipped MNI crop (sizes in mm).
//!
//! `cargo bench --bench mesh3d` prints a table; `-- --json` prints one JSON object per run;
//! `-- --quick` uses the small sizes only; `-- --mask-out F` writes the MNI ventricle mask.
//! `scripts/crosscheck_tetgen.py` times TetGen against the binary on the same domains.

use std::path::Path;
use std::time::Instant;
use ventrack::geometry::Point;
use ventrack::image::Volume;
use ventrack::image::{segment_ventricles, Connectivity, SegmentParams, Side};
use ventrack::io::{read_volume, write_mask, VolumeReadOptions as ReadOptions};
use ventrack::meshing::{
    count_all_prescribed, ellipsoid, sphere, split_prescribed_cells, stuff, volume_level_set,
    Difference, GridLevelSet, LevelSet, StuffingOptions,
};
use ventrack::quality::QualityStats;

struct Run {
    domain: &'static str,
    h: f64,
    /// 0: the uniform lattice; else the graded one.
    grade: f64,
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let json = args.iter().any(|a| a == "--json");
    let quick = args.iter().any(|a| a == "--quick");
    let runs = if quick {
        vec![
            Run {
                domain: "sphere",
                h: 0.08,
                grade: 0.0,
            },
            Run {
                domain: "ellipsoid_cavity",
                h: 0.08,
                grade: 0.0,
            },
            Run {
                domain: "grid_sphere",
                h: 0.08,
                grade: 0.0,
            },
            Run {
                domain: "mni_ventricles",
                h: 2.0,
                grade: 0.0,
            },
        ]
    } else {
        vec![
            Run {
                domain: "sphere",
                h: 0.06,
                grade: 0.0,
            },
            Run {
                domain: "ellipsoid_cavity",
                h: 0.05,
                grade: 0.0,
            },
            Run {
                domain: "grid_sphere",
                h: 0.06,
                grade: 0.0,
            },
            Run {
                domain: "sphere",
                h: 0.037,
                grade: 0.0,
            },
            Run {
                domain: "grid_sphere",
                h: 0.037,
                grade: 0.0,
            },
            Run {
                domain: "mni_ventricles",
                h: 1.0,
                grade: 0.0,
            },
            // Graded: the same boundary as the uniform runs above, coarser inside.
            Run {
                domain: "sphere",
                h: 0.037,
                grade: 1.0,
            },
            Run {
                domain: "grid_sphere",
                h: 0.037,
                grade: 1.0,
            },
            Run {
                domain: "ellipsoid_cavity",
                h: 0.05,
                grade: 1.0,
            },
        ]
    };
    // The grid: signed distance to the unit sphere on 161^3 voxels over [-1.25, 1.25]^3.
    let n = 161;
    let mut vol = Volume::filled([n, n, n], 0.0);
    let sp = 2.5 / (n - 1) as f64;
    vol.spacing = [sp; 3];
    vol.origin = [-1.25; 3];
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let w = vol.world([i as f64, j as f64, k as f64]);
                let idx = vol.index(i, j, k);
                vol.data[idx] = (w.norm() - 1.0) as f32;
            }
        }
    }
    let ball = sphere(Point::<3>::zeros(), 1.0);
    let outer = ellipsoid(Point::<3>::zeros(), Point::<3>::new(1.6, 1.1, 0.9));
    let cavity = ellipsoid(
        Point::<3>::new(0.2, 0.0, 0.0),
        Point::<3>::new(0.6, 0.35, 0.3),
    );
    let shell = Difference {
        outer: &outer,
        cavity: &cavity,
    };
    let grid = GridLevelSet::new(&vol).expect("the grid is valid");
    // The ventricles of the shipped MNI crop (mean filter 3, threshold 90, largest component
    // off the border), as a signed distance; `--mask-out F` writes the mask for the peer.
    let crop = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/mni_ventricles_crop.nii.gz");
    let img = read_volume(&crop, &ReadOptions::default()).expect("the shipped crop reads");
    let params = SegmentParams {
        filter: Some(3),
        threshold: Some(90.0),
        side: Side::Below,
        connectivity: Connectivity::Face,
        seeds: vec![],
        keep: 1,
    };
    let (mask, _) = segment_ventricles(&img, &params).expect("segmentation succeeds");
    if let Some(i) = args.iter().position(|a| a == "--mask-out") {
        write_mask(Path::new(&args[i + 1]), &mask).expect("the mask is written");
    }
    let sd = volume_level_set(&mask)
        .expect("the mask is not empty")
        .into_owned();
    let mni = GridLevelSet::new(&sd).expect("the grid is valid");
    if !json {
        println!(
            "{:<18} {:>6} {:>5} {:>9} {:>8} {:>9} {:>7} {:>7} {:>6} {:>6} {:>6} {:>10} {:>9}",
            "domain",
            "h",
            "grade",
            "cells",
            "points",
            "time_ms",
            "dih_min",
            "dih_max",
            "q_min",
            "q_avg",
            "q_max",
            "allpresc",
            "split_ms"
        );
    }
    for r in runs {
        let phi: &dyn LevelSet = match r.domain {
            "sphere" => &ball,
            "ellipsoid_cavity" => &shell,
            "mni_ventricles" => &mni,
            _ => &grid,
        };
        let opts = StuffingOptions {
            size: r.h,
            grade: r.grade,
            ..Default::default()
        };
        let t0 = Instant::now();
        let m = stuff(phi, &opts).expect("stuffing succeeds");
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        let q = QualityStats::of(&m);
        let before = count_all_prescribed(&m);
        let t1 = Instant::now();
        let s = split_prescribed_cells(&m).expect("split succeeds");
        let split_ms = t1.elapsed().as_secs_f64() * 1e3;
        let qs = QualityStats::of(&s);
        let after = count_all_prescribed(&s);
        if json {
            println!(
                "{{\"domain\":\"{}\",\"h\":{},\"grade\":{},\"volume\":{},\"cells\":{},\"points\":{},\"boundary_points\":{},\
                 \"time_s\":{:.4},\"dih_min\":{:.3},\"dih_max\":{:.3},\"q_min\":{:.4},\
                 \"q_avg\":{:.4},\"q_max\":{:.4},\"all_prescribed\":{},\"split\":{{\"cells\":{},\
                 \"all_prescribed\":{},\"time_s\":{:.4},\"dih_min\":{:.3},\"dih_max\":{:.3},\
                 \"q_avg\":{:.4},\"q_max\":{:.4}}}}}",
                r.domain,
                r.h,
                r.grade,
                m.measure(None),
                m.n_cells(),
                m.n_points(),
                m.prescribed().len(),
                ms / 1e3,
                q.min_angle,
                q.max_angle,
                q.min,
                q.avg,
                q.max,
                before,
                s.n_cells(),
                after,
                split_ms / 1e3,
                qs.min_angle,
                qs.max_angle,
                qs.avg,
                qs.max
            );
        } else {
            println!(
                "{:<18} {:>6.3} {:>5.1} {:>9} {:>8} {:>9.1} {:>7.2} {:>7.2} {:>6.3} {:>6.3} {:>6.3} {:>4}->{:<5} {:>9.1}",
                r.domain,
                r.h,
                r.grade,
                m.n_cells(),
                m.n_points(),
                ms,
                q.min_angle,
                q.max_angle,
                q.min,
                q.avg,
                q.max,
                before,
                after,
                split_ms
            );
            println!(
                "{:<18} {:>6} {:>9} {:>8} {:>9} {:>7.2} {:>7.2} {:>6} {:>6.3} {:>6.3}",
                "  after split",
                "",
                s.n_cells(),
                s.n_points(),
                "",
                qs.min_angle,
                qs.max_angle,
                "",
                qs.avg,
                qs.max
            );
        }
    }
}
