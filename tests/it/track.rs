//! `pipeline::track` as a library call: a phantom built in memory (no file read or written),
//! tracked in 2D and in 3D through one code path, with the results taken from the returned
//! [`Tracking`] and a [`MemorySink`].

use ventrack::geometry::{Dim, Dimension, Mesh};
use ventrack::image::{phantom, synthetic_head, PhantomParams};
use ventrack::levelset::Contour;
use ventrack::pipeline::{track, Level, MemorySink, Mesher, Scan, TrackConfig, Tracking};
use ventrack::quality::QualityStats;
use ventrack::warp::Partition;

/// The phantom series of `head` as scans with their truths.
fn scans<const D: usize>(n: usize, depth: usize, spacing: f64) -> Vec<Scan<D>> {
    let (image, vent, brain) = synthetic_head(n, depth, spacing);
    let p = PhantomParams {
        times: 3,
        enlarge: 1.5 * spacing,
        brain_growth: spacing,
        ..PhantomParams::default()
    };
    let series = phantom(&image, &vent, &brain, &p).unwrap();
    series
        .into_iter()
        .enumerate()
        .map(|(t, s)| {
            let mut scan = Scan::<D>::new(format!("phantom t{t}"), t as f64, s.image).unwrap();
            scan.segmentation.threshold = Some(60.0);
            scan.segmentation.keep = 2;
            scan.brain_threshold = Some(50.0);
            scan.with_truth(s.ventricles).unwrap()
        })
        .collect()
}

/// Every step valid, one mesh and boundary per time with the same points within a mesh
/// generation, prescribed vertices
/// on the tracked boundary, and the tracked ventricles near the truth.
fn check<const D: usize>(tracking: &Tracking<D>, sink: &MemorySink<D>, times: usize)
where
    Dim<D>: Dimension<D>,
{
    assert_eq!(tracking.meshes.len(), times);
    assert_eq!(tracking.boundaries.len(), times);
    assert_eq!(tracking.record.times.len(), times);
    assert!(tracking.record.failure.is_none());
    assert_eq!(sink.steps.len(), tracking.record.steps.len());
    assert!(!sink.steps.is_empty());
    let valid = |m: &Mesh<D>| QualityStats::of(m).inverted == 0;
    assert!(
        sink.steps.iter().all(|(_, m)| valid(m)),
        "a step inverted a cell"
    );
    // Within one mesh generation the boundary keeps its points but for the adaptation's
    // splits and collapses (a remesh makes new ones).
    let rows = &tracking.record.times;
    for (t, b) in tracking.boundaries.iter().enumerate().skip(1) {
        if rows[t].generation == rows[t - 1].generation {
            let [splits, collapses] = rows[t].adapted.unwrap_or([0, 0]);
            let n = tracking.boundaries[t - 1].points.len() + splits - collapses;
            assert_eq!(b.points.len(), n, "time {t}: {:#?}", sink.notes);
        }
    }
    let times_of_steps: Vec<f64> = sink.steps.iter().map(|s| s.0).collect();
    // Steps go forward in time; a time's adaptation is one more step at that time.
    let adapted = rows.iter().filter(|r| r.adapted.is_some()).count();
    let repeated = times_of_steps.windows(2).filter(|w| w[0] == w[1]).count();
    assert!(
        times_of_steps.windows(2).all(|w| w[0] <= w[1]) && repeated == adapted,
        "{times_of_steps:?}, {adapted} adaptations"
    );
    // The last mesh's prescribed vertices are where the correspondence put the boundary.
    let last = tracking.meshes.last().unwrap();
    let part = Partition::of_mesh(last);
    let boundary = tracking.boundaries.last().unwrap();
    for &p in &part.prescribed {
        let x = last.points[p as usize];
        let d = boundary
            .points
            .iter()
            .map(|b| (b - x).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(
            d < 1e-9,
            "prescribed vertex {p} is {d} from the tracked boundary"
        );
    }
    for r in &tracking.record.times {
        let t = r.truth.expect("every time has a truth");
        assert!(
            t.mean_px < 0.5 && t.hausdorff_px < 2.0,
            "time {}: {t:?}",
            r.index
        );
    }
    assert!(sink.notes.iter().any(|l| l.contains("reached")));
}

fn run<const D: usize>(scans: &[Scan<D>], config: &TrackConfig) -> (Tracking<D>, MemorySink<D>)
where
    Dim<D>: Dimension<D> + Contour<D> + Mesher<D>,
{
    let mut sink = MemorySink::default();
    let tracking = track(scans, config, &mut sink).unwrap();
    (tracking, sink)
}

#[test]
fn track_a_2d_phantom_in_memory() {
    let scans = scans::<2>(96, 1, 1.0);
    let (tracking, sink) = run(&scans, &TrackConfig::default());
    check(&tracking, &sink, 3);
}

#[test]
fn track_a_3d_phantom_in_memory() {
    let scans = scans::<3>(40, 40, 2.0);
    let (tracking, sink) = run(&scans, &TrackConfig::default());
    check(&tracking, &sink, 3);
}

#[test]
fn a_scan_of_the_wrong_dimension_or_size_is_refused() {
    let (image, _, _) = synthetic_head(32, 1, 1.0);
    let e = Scan::<3>::new("flat", 0.0, image.clone()).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("2D scan in a 3D run"), "{e}");
    let (small, _, _) = synthetic_head(24, 1, 1.0);
    let scans = vec![
        Scan::<2>::new("a", 0.0, image).unwrap(),
        Scan::<2>::new("b", 1.0, small).unwrap(),
    ];
    let e = track(&scans, &TrackConfig::default(), &mut MemorySink::default()).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().starts_with("b: size"), "{e}");
}

/// With `[boundary] level = "measure"` the mesh itself encloses the segmented area or volume
/// at every time, not only its level set: the mesh's facets are chords of the level set, and
/// the ventricle walls are moved out by what the chords lose.
fn mesh_encloses_the_segmentation<const D: usize>(scans: &[Scan<D>])
where
    Dim<D>: Dimension<D> + Contour<D> + Mesher<D>,
{
    let mut config = TrackConfig::default();
    config.boundary.level = Level::Measure;
    let (tracking, sink) = run(scans, &config);
    check(&tracking, &sink, scans.len());
    for r in &tracking.record.times {
        let mesh: f64 = r.components.iter().filter_map(|c| c.mesh).sum();
        let error = mesh / r.ventricles_segmented - 1.0;
        assert!(error.abs() < 1e-6, "time {}: {error:e}", r.index);
    }
    let moved = sink.notes.iter().filter(|l| l.contains("walls moved out"));
    assert!(moved.count() >= scans.len(), "{:#?}", sink.notes);
}

#[test]
fn the_mesh_encloses_the_segmented_area_at_the_measure_level() {
    mesh_encloses_the_segmentation(&scans::<2>(96, 1, 1.0));
}

#[test]
fn the_mesh_encloses_the_segmented_volume_at_the_measure_level() {
    mesh_encloses_the_segmentation(&scans::<3>(40, 40, 2.0));
}
