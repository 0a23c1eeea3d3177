//! Persistent boundary vertex ids through a run, and the boundary adaptation in the run: in a
//! run whose ventricles shrink a lot, every `boundary_T.vtp` and step file carries
//! `vertex_id`, `parent_ids` and the mesh `generation`; a kept vertex keeps its id from time to
//! time and the files' point order maps by id (the point with an id at one time moved by the
//! file's `movement` from the point with that id at the time before); an inserted vertex has
//! two parents that existed; no written mesh has an inverted cell. A boundary carried onto
//! itself does not move (beyond a fraction of a voxel) and is not adapted.

use std::collections::HashMap;
use std::path::Path;

use ventrack::geometry::{Point, Surface};
use ventrack::image::{phantom, synthetic_head, PhantomParams};
use ventrack::io::{self, read_float_array, read_int_array, AnySurface};
use ventrack::pipeline::{track, MemorySink, OutputFolder, RunOptions, Scan, TrackConfig};

/// 2D scans of the synthetic head: the same image `times` times (`shrink = None`), or a phantom
/// series whose ventricles start enlarged by `enlarge` voxels and shrink back to the base
/// ventricles and `shrink` voxels past them.
fn scans(times: usize, shrink: Option<(f64, f64)>) -> Vec<Scan<2>> {
    let (image, vent, brain) = synthetic_head(96, 1, 1.0);
    let images: Vec<_> = match shrink {
        None => vec![image; times],
        Some((enlarge, shrink)) => {
            let p = PhantomParams {
                times,
                enlarge,
                shrink,
                brain_growth: 0.0,
                ..PhantomParams::default()
            };
            let series = phantom(&image, &vent, &brain, &p).unwrap();
            series.into_iter().map(|s| s.image).collect()
        }
    };
    images
        .into_iter()
        .enumerate()
        .map(|(t, im)| {
            let mut scan = Scan::<2>::new(format!("t{t}"), t as f64, im).unwrap();
            scan.segmentation.threshold = Some(60.0);
            scan.segmentation.keep = 2;
            scan.brain_threshold = Some(50.0);
            scan
        })
        .collect()
}

fn ints(file: &Path, section: &str, name: &str) -> (Vec<i64>, usize) {
    read_int_array(file, section, name)
        .unwrap()
        .unwrap_or_else(|| panic!("{}: no {section} array {name}", file.display()))
}

/// The boundary file of one time: points, ids, parents, movement and generation.
struct BoundaryFile {
    points: Vec<Point<2>>,
    ids: Vec<i64>,
    parents: Vec<i64>,
    movement: Vec<f64>,
    generation: i64,
}

fn boundary_file(out: &Path, t: usize) -> BoundaryFile {
    let file = out.join(format!("boundary_{t:03}.vtp"));
    let AnySurface::D2(s) = io::read_surface(&file).unwrap() else {
        panic!("2D expected")
    };
    let (ids, c) = ints(&file, "PointData", "vertex_id");
    assert_eq!((ids.len(), c), (s.points.len(), 1));
    let (parents, c) = ints(&file, "PointData", "parent_ids");
    assert_eq!((parents.len(), c), (2 * s.points.len(), 2));
    let (movement, _) = read_float_array(&file, "PointData", "movement")
        .unwrap()
        .unwrap();
    let (generation, _) = ints(&file, "FieldData", "generation");
    BoundaryFile {
        points: s.points,
        ids,
        parents,
        movement,
        generation: generation[0],
    }
}

/// Every step file: ids for every mesh vertex, the generation as field data, no inverted cell.
fn check_step_files(out: &Path) -> usize {
    let mut n = 0;
    for entry in std::fs::read_dir(out.join("steps")).unwrap() {
        let file = entry.unwrap().path();
        let io::AnyMesh::D2(m) = io::read_mesh(&file, &Default::default()).unwrap() else {
            panic!("2D expected")
        };
        let (ids, _) = ints(&file, "PointData", "vertex_id");
        assert_eq!(ids.len(), m.n_points(), "{}", file.display());
        let (inverted, _) = ints(&file, "CellData", "inverted");
        assert_eq!(inverted.iter().sum::<i64>(), 0, "{}", file.display());
        assert_eq!(ints(&file, "FieldData", "generation").0.len(), 1);
        n += 1;
    }
    n
}

#[test]
fn ids_follow_each_vertex_through_a_shrinking_run_with_adaptation() {
    let scans = scans(4, Some((6.0, 2.0)));
    let mut config = TrackConfig::default();
    // Narrow bounds, so that the shrink takes the edges out of them.
    config.boundary.spacing_bounds = [0.75, 1.5];
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let opts = RunOptions {
        quiet: true,
        ..RunOptions::default()
    };
    let mut folder = OutputFolder::create(&out, "ids", "", &opts).unwrap();
    let tracking = track(&scans, &config, &mut folder).unwrap();
    drop(folder);
    let rec = &tracking.record;
    let adapted: Vec<[usize; 2]> = rec.times.iter().filter_map(|r| r.adapted).collect();
    assert!(
        adapted.iter().any(|[s, c]| s + c > 0),
        "the shrink adapted no boundary: {adapted:?}"
    );
    let files: Vec<BoundaryFile> = (0..scans.len()).map(|t| boundary_file(&out, t)).collect();
    for (t, f) in files.iter().enumerate() {
        assert_eq!(f.generation, tracking.generations[t] as i64);
        let mem: Vec<i64> = tracking.vertex_ids[t].iter().map(|&i| i as i64).collect();
        assert_eq!(f.ids, mem, "time {t}: the file's ids are the tracking's");
        let mut unique = f.ids.clone();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), f.ids.len(), "time {t}: ids repeat");
        assert!(
            f.ids.iter().all(|&i| i >= 0),
            "time {t}: a boundary point without id"
        );
    }
    let mut kept = 0;
    for t in 1..files.len() {
        let (before, now) = (&files[t - 1], &files[t]);
        if before.generation != now.generation {
            continue;
        }
        let at: HashMap<i64, usize> = before
            .ids
            .iter()
            .enumerate()
            .map(|(i, &id)| (id, i))
            .collect();
        let here: HashMap<i64, usize> =
            now.ids.iter().enumerate().map(|(i, &id)| (id, i)).collect();
        for (j, id) in now.ids.iter().enumerate() {
            let parents = [now.parents[2 * j], now.parents[2 * j + 1]];
            match at.get(id) {
                Some(&i) => {
                    // The same vertex: it moved by its movement from where it was.
                    let d = (now.points[j] - before.points[i]).norm();
                    assert!(
                        (d - now.movement[j]).abs() < 1e-9 * (1.0 + d),
                        "time {t}, id {id}: moved {d}, movement {}",
                        now.movement[j]
                    );
                    kept += 1;
                }
                None => assert!(
                    parents
                        .iter()
                        .all(|p| at.contains_key(p) || here.contains_key(p)),
                    "time {t}: inserted id {id} has parents {parents:?} that never existed"
                ),
            }
            assert!(
                parents == [-1, -1] || parents.iter().all(|&p| p >= 0 && p < *id),
                "time {t}, id {id}: parents {parents:?}"
            );
        }
    }
    assert!(kept > 0);
    assert!(check_step_files(&out) >= 2 * rec.steps.len());
}

#[test]
fn a_boundary_carried_onto_itself_does_not_move_and_is_not_adapted() {
    let scans = scans(4, None);
    let tracking = track(&scans, &TrackConfig::default(), &mut MemorySink::default()).unwrap();
    for t in 1..scans.len() {
        let row = &tracking.record.times[t];
        assert_eq!(row.adapted, None, "time {t}");
        assert_eq!(tracking.generations[t], 0);
        assert_eq!(tracking.vertex_ids[t], tracking.vertex_ids[0], "time {t}");
        assert_eq!(tracking.meshes[t].n_cells(), tracking.meshes[0].n_cells());
        let (b0, bt): (&Surface<2>, &Surface<2>) =
            (&tracking.boundaries[t - 1], &tracking.boundaries[t]);
        assert_eq!(bt.facets, b0.facets);
        let moved = (b0.points.iter().zip(&bt.points))
            .map(|(p, q)| (p - q).norm())
            .fold(0.0, f64::max);
        // The carry itself leaves a boundary on its own front where it is (`carry.rs`, to
        // 1e-9); along the run's evolution path, re-projected on each time's front, a point
        // moves a fraction of a voxel (0.143 voxel at time 1 and 0.078 at time 2 here): far
        // below what the adaptation reacts to.
        assert!(moved < 0.25, "time {t}: a point moved {moved} voxels");
    }
}
