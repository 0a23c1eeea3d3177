//! Seeds as components through `pipeline::track`: two seeds in one ventricle part with no
//! neck between them are one component (and the log says so); when the part later splits,
//! the split is a topology event with both parts coming from that one component.

use ventrack::image::Volume;
use ventrack::pipeline::{track, MemorySink, Scan, TrackConfig};

/// A 2D head of 64 voxels a side: tissue (100) in a disc of radius 28.8, air (0) outside, and
/// dark (10) where `vent` holds at the voxel centre (coordinates from the centre, voxels).
fn head(vent: impl Fn(f64, f64) -> bool) -> Volume {
    let mut v = Volume::filled([64, 64, 1], 0.0);
    let c = 31.5;
    for j in 0..64 {
        for i in 0..64 {
            let (x, y) = (i as f64 - c, j as f64 - c);
            if x * x + y * y < 28.8f64.powi(2) {
                v.set(i, j, 0, if vent(x, y) { 10.0 } else { 100.0 });
            }
        }
    }
    v
}

fn disc(x: f64, y: f64, cx: f64, r: f64) -> bool {
    (x - cx).powi(2) + y * y < r * r
}

#[test]
fn two_seeds_in_one_part_are_one_component_until_it_splits() {
    // Time 0: two overlapping discs, a waist 9 wide against 12 at their centres (no neck);
    // time 1: two discs apart. A seed in each half at both times.
    let images = [
        head(|x, y| disc(x, y, -3.5, 6.0) || disc(x, y, 3.5, 6.0)),
        head(|x, y| disc(x, y, -9.0, 5.5) || disc(x, y, 9.0, 5.5)),
    ];
    let seeds = [[[28, 32, 0], [35, 32, 0]], [[22, 32, 0], [41, 32, 0]]];
    let scans: Vec<Scan<2>> = images
        .into_iter()
        .zip(seeds)
        .enumerate()
        .map(|(t, (im, seeds))| {
            let mut s = Scan::<2>::new(format!("scan_t{t}"), t as f64, im).unwrap();
            s.segmentation.threshold = Some(50.0);
            s.segmentation.seeds = seeds.to_vec();
            s.brain_threshold = Some(50.0);
            s
        })
        .collect();
    let mut c = TrackConfig::default();
    c.boundary.spacing = Some(1.5);
    let mut sink = MemorySink::<2>::default();
    let t = track(&scans, &c, &mut sink).unwrap_or_else(|e| panic!("{e}\n{:#?}", sink.notes));
    // One ventricle part (and the brain) at time 0: not cut between the seeds.
    let comps: Vec<usize> = t.boundaries.iter().map(|b| b.components().1).collect();
    assert_eq!(comps, vec![2, 3]);
    let c0 = &t.record.times[0].components;
    assert_eq!(c0.len(), 1);
    let joined: Vec<&String> = sink
        .notes
        .iter()
        .filter(|n| n.contains("lie in one ventricle part: no neck between them"))
        .collect();
    assert_eq!(joined.len(), 1, "{:#?}", sink.notes);
    assert!(joined[0].starts_with("time 0"), "{}", joined[0]);
    assert!(
        joined[0].contains("(28,32,0) and (35,32,0)"),
        "{}",
        joined[0]
    );
    assert!(!sink.notes.iter().any(|n| n.contains("fell in one")));
    // Time 1: both parts come from it, one keeps its id, and the split is said.
    let c1 = &t.record.times[1].components;
    assert_eq!(c1.len(), 2);
    assert!(c1.iter().all(|c| c.parents == vec![c0[0].id]), "{c1:?}");
    assert!(c1.iter().any(|c| c.id == c0[0].id));
    assert!(sink.notes.iter().any(|n| n.contains("split into")));
}
