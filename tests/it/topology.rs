//! Topology events through `pipeline::track`: two discs that merge, one disc whose septum
//! opens, a disc that vanishes (2D), two balls that merge (3D); with `topology = "adapt"` the
//! run remeshes at the event and goes on, with `"preserve"` it keeps the first topology. Also
//! the transfer of the first-scan positions to a new mesh, and the bad inputs of a later time.

use ventrack::adapt::remesh::{transfer, Tracked};
use ventrack::boundary::mesh_boundary;
use ventrack::geometry::{Dim, Dimension, Mesh, Point};
use ventrack::image::Volume;
use ventrack::io::record::Record;
use ventrack::levelset::{self, Contour, Topology};
use ventrack::pipeline::{track, MemorySink, Scan, Segmented, Sink, Step, TrackConfig, Tracking};
use ventrack::quality::QualityStats;

/// A head of `n` voxels a side (`depth` 1 in 2D): tissue (100) in a disc or ball of radius
/// `0.45 n`, air (0) outside, and dark (10) where `vent` holds at the voxel centre
/// (coordinates relative to the centre, in voxels).
fn head(n: usize, depth: usize, vent: impl Fn(f64, f64, f64) -> bool) -> Volume {
    let mut v = Volume::filled([n, n, depth], 0.0);
    let c = (n as f64 - 1.0) / 2.0;
    let cz = (depth as f64 - 1.0) / 2.0;
    for k in 0..depth {
        for j in 0..n {
            for i in 0..n {
                let (x, y, z) = (i as f64 - c, j as f64 - c, k as f64 - cz);
                let r = 0.45 * n as f64;
                if x * x + y * y + z * z < r * r {
                    v.set(i, j, k, if vent(x, y, z) { 10.0 } else { 100.0 });
                }
            }
        }
    }
    v
}

fn disc(x: f64, y: f64, z: f64, cx: f64, r: f64) -> bool {
    (x - cx).powi(2) + y * y + z * z < r * r
}

/// The scans of the images, ventricles below 50, the two largest components kept.
fn scans<const D: usize>(images: Vec<Volume>) -> Vec<Scan<D>> {
    images
        .into_iter()
        .enumerate()
        .map(|(t, im)| {
            let mut s = Scan::<D>::new(format!("scan_t{t}"), t as f64, im).unwrap();
            s.segmentation.threshold = Some(50.0);
            s.segmentation.keep = 2;
            s.brain_threshold = Some(50.0);
            s
        })
        .collect()
}

/// The 2D config: boundary vertices 1.5 voxels apart.
fn config(topology: Topology) -> TrackConfig {
    let mut c = TrackConfig::default();
    c.boundary.spacing = Some(1.5);
    c.boundary.topology = topology;
    c
}

/// Every mesh and step valid; at every time the tracked boundary has as many components as
/// the zero level set of the domain the mesh follows.
fn check<const D: usize>(scans: &[Scan<D>], t: &Tracking<D>, sink: &MemorySink<D>)
where
    Dim<D>: Dimension<D> + Contour<D>,
{
    assert!(t.record.failure.is_none());
    assert_eq!(t.meshes.len(), scans.len());
    for m in t.meshes.iter().chain(sink.steps.iter().map(|s| &s.1)) {
        assert_eq!(QualityStats::of(m).inverted, 0, "an inverted cell");
    }
    for (i, b) in t.boundaries.iter().enumerate() {
        let (_, from_mesh) = mesh_boundary(&t.meshes[i]).unwrap();
        assert_eq!(from_mesh.len(), b.points.len());
        assert!(t.record.times[i]
            .components
            .iter()
            .all(|c| c.mesh.is_some()));
    }
}

/// A memory sink that also keeps the domain level set of every time.
#[derive(Default)]
struct Capture<const D: usize> {
    memory: MemorySink<D>,
    domains: Vec<Volume>,
}

impl<const D: usize> Sink<D> for Capture<D> {
    fn note(&mut self, line: &str) {
        self.memory.note(line);
    }
    fn scans(&mut self, _: &[Scan<D>], segmented: &[Segmented]) -> ventrack::Result<()> {
        self.domains = segmented.iter().map(|d| d.domain.clone()).collect();
        Ok(())
    }
    fn step(&mut self, step: &Step<'_, D>) -> ventrack::Result<()> {
        self.memory.step(step)
    }
    fn finish(&mut self, record: &Record) -> ventrack::Result<()> {
        self.memory.finish(record)
    }
}

/// The component count of the zero level set of time `t`'s domain.
fn level_set_components<const D: usize>(sink: &Capture<D>, t: usize) -> usize
where
    Dim<D>: Dimension<D> + Contour<D>,
{
    levelset::contour::<D>(&sink.domains[t], 0.0)
        .unwrap()
        .components()
        .1
}

/// Tracks and checks; at every time the tracked boundary has as many components as the
/// zero level set of the domain the mesh follows.
fn run<const D: usize>(scans: &[Scan<D>], c: &TrackConfig) -> (Tracking<D>, Capture<D>)
where
    Dim<D>: Dimension<D> + Contour<D> + ventrack::pipeline::Mesher<D>,
{
    let mut sink = Capture::default();
    let t = track(scans, c, &mut sink).unwrap_or_else(|e| panic!("{e}\n{:#?}", sink.memory.notes));
    check(scans, &t, &sink.memory);
    for (i, b) in t.boundaries.iter().enumerate() {
        assert_eq!(b.components().1, level_set_components(&sink, i), "time {i}");
    }
    (t, sink)
}

#[test]
fn two_discs_that_merge_are_remeshed_as_one() {
    let s = scans::<2>(vec![
        head(64, 1, |x, y, z| {
            disc(x, y, z, -9.0, 5.0) || disc(x, y, z, 9.0, 5.0)
        }),
        head(64, 1, |x, y, z| {
            disc(x, y, z, -6.0, 7.0) || disc(x, y, z, 6.0, 7.0)
        }),
        head(64, 1, |x, y, z| {
            disc(x, y, z, -6.0, 6.5) || disc(x, y, z, 6.0, 6.5)
        }),
    ]);
    let (t, sink) = run(&s, &config(Topology::Adapt));
    assert_eq!(t.generations, vec![0, 1, 1]);
    let comps = |i: usize| t.boundaries[i].components().1;
    // Outer boundary + two ventricles, then outer + one.
    assert_eq!((comps(0), comps(1), comps(2)), (3, 2, 2));
    let c1 = &t.record.times[1].components;
    assert_eq!(c1.len(), 1);
    let mut parents = c1[0].parents.clone();
    parents.sort();
    assert_eq!(parents, vec![1, 2]);
    // The merged part keeps its id after the event, and its measure follows the level set.
    let c2 = &t.record.times[2].components;
    assert_eq!(c2[0].id, c1[0].id);
    let (ls, mesh) = (c2[0].level_set, c2[0].mesh.unwrap());
    assert!((ls - mesh).abs() / ls < 0.05, "{ls} {mesh}");
    assert!(
        sink.memory.notes.iter().any(|n| n.contains("merged into")),
        "{:#?}",
        sink.memory.notes
    );
}

#[test]
fn a_septum_that_opens_and_a_disc_that_vanishes() {
    // One region: two discs joined by a bar; the bar vanishes (the septum opens).
    let bar = |x: f64, y: f64, w: f64| x.abs() < 6.0 && y.abs() < w;
    let s = scans::<2>(vec![
        head(64, 1, |x, y, z| {
            disc(x, y, z, -9.0, 6.0) || disc(x, y, z, 9.0, 6.0) || bar(x, y, 2.5)
        }),
        head(64, 1, |x, y, z| {
            disc(x, y, z, -9.0, 5.5) || disc(x, y, z, 9.0, 5.5)
        }),
        head(64, 1, |x, y, z| disc(x, y, z, -9.0, 5.0)),
    ]);
    let (t, sink) = run(&s, &config(Topology::Adapt));
    assert_eq!(t.generations, vec![0, 1, 2]);
    let comps: Vec<usize> = t.boundaries.iter().map(|b| b.components().1).collect();
    assert_eq!(comps, vec![2, 3, 2]);
    let ids =
        |i: usize| -> Vec<u32> { t.record.times[i].components.iter().map(|c| c.id).collect() };
    // The split: both parts come from component 1; one keeps its id.
    assert!(t.record.times[1]
        .components
        .iter()
        .all(|c| c.parents == vec![1]));
    assert!(ids(1).contains(&1));
    // The vanished part is gone; the kept one keeps its id.
    assert_eq!(ids(2).len(), 1);
    assert!(ids(1).contains(&ids(2)[0]));
    assert!(sink.memory.notes.iter().any(|n| n.contains("split into")));
    assert!(sink.memory.notes.iter().any(|n| n.contains("vanished")));
}

#[test]
fn preserve_keeps_the_first_topology_and_says_where_it_differs() {
    let s = scans::<2>(vec![
        head(64, 1, |x, y, z| {
            disc(x, y, z, -9.0, 5.0) || disc(x, y, z, 9.0, 5.0)
        }),
        head(64, 1, |x, y, z| {
            disc(x, y, z, -6.0, 7.0) || disc(x, y, z, 6.0, 7.0)
        }),
    ]);
    let (t, sink) = run(&s, &config(Topology::Preserve));
    assert_eq!(t.generations, vec![0, 0], "{:#?}", sink.memory.notes);
    assert_eq!(t.boundaries[1].components().1, 3);
    assert_eq!(t.record.times[1].components.len(), 2);
    let note = sink
        .memory
        .notes
        .iter()
        .find(|n| n.contains("topology preserved"))
        .unwrap();
    assert!(note.contains("differs from the segmentation"), "{note}");
}

#[test]
fn two_balls_that_merge_in_3d() {
    let ball = |x: f64, y: f64, z: f64, cx: f64, r: f64| (x - cx).powi(2) + y * y + z * z < r * r;
    let s = scans::<3>(vec![
        head(36, 36, |x, y, z| {
            ball(x, y, z, -6.0, 4.0) || ball(x, y, z, 6.0, 4.0)
        }),
        head(36, 36, |x, y, z| {
            ball(x, y, z, -4.0, 5.0) || ball(x, y, z, 4.0, 5.0)
        }),
    ]);
    let (t, _) = run(&s, &TrackConfig::default());
    assert_eq!(t.generations, vec![0, 1]);
    assert_eq!(t.boundaries[0].components().1, 3);
    assert_eq!(t.boundaries[1].components().1, 2);
    assert_eq!(t.record.times[1].components.len(), 1);
}

/// A grid mesh of the unit square or cube, `n` cells a side.
fn grid<const D: usize>(n: usize) -> Mesh<D>
where
    Dim<D>: Dimension<D>,
{
    let per = n + 1;
    let count = per.pow(D as u32);
    let at = |c: &[usize]| c.iter().rev().fold(0, |a, &x| a * per + x) as u32;
    let points: Vec<Point<D>> = (0..count)
        .map(|p| Point::<D>::from_fn(|a, _| ((p / per.pow(a as u32)) % per) as f64 / n as f64))
        .collect();
    let mut cells = Vec::new();
    for p in 0..n.pow(D as u32) {
        let c: Vec<usize> = (0..D).map(|a| (p / n.pow(a as u32)) % n).collect();
        // Kuhn simplices: one per axis order, walking the cube's corners.
        for o in permutations(D) {
            let mut corner = c.clone();
            cells.push(at(&corner));
            for a in o {
                corner[a] += 1;
                cells.push(at(&corner));
            }
        }
    }
    Mesh::new(points, cells, None, true).unwrap()
}

/// Every order of `0..n`.
fn permutations(n: usize) -> Vec<Vec<usize>> {
    if n == 0 {
        return vec![Vec::new()];
    }
    let mut out = Vec::new();
    for p in permutations(n - 1) {
        for i in 0..=p.len() {
            let mut q = p.clone();
            q.insert(i, n - 1);
            out.push(q);
        }
    }
    out
}

fn affine_transfer_is_exact<const D: usize>()
where
    Dim<D>: Dimension<D>,
{
    // The old mesh moved from its first-scan position by an affine map x = A X + b.
    let a = ventrack::geometry::Jacobian::<D>::from_fn(|r, c| {
        if r == c {
            1.2
        } else {
            0.1 * (r + 2 * c) as f64
        }
    });
    let b = Point::<D>::from_fn(|r, _| 0.3 - 0.1 * r as f64);
    let inv = a.try_inverse().unwrap();
    let old = grid::<D>(6);
    let moved = Mesh {
        points: old.points.iter().map(|x| a * x + b).collect(),
        ..old.clone()
    };
    let (old_b, old_v) = mesh_boundary(&moved).unwrap();
    let new = grid::<D>(5);
    let new = Mesh {
        points: new.points.iter().map(|x| a * x + b).collect(),
        ..new
    };
    let (new_b, new_v) = mesh_boundary(&new).unwrap();
    let tracked = Tracked {
        mesh: &moved,
        initial_points: &old.points,
        boundary: &old_b,
        vertex_of: &old_v,
    };
    let tr = transfer(&tracked, &new, &new_b, &new_v).unwrap();
    for (x, x0) in new.points.iter().zip(&tr.initial_points) {
        let want = inv * (x - b);
        assert!((x0 - want).norm() < 1e-9, "{x0} vs {want}");
    }
    assert_eq!(tr.located, new.n_points() - new_v.len());
    assert!(tr.largest_gap < 1e-9);
    assert_eq!(tr.parents, vec![vec![0]]);
}

#[test]
fn transferred_displacement_of_an_affine_motion_is_exact() {
    affine_transfer_is_exact::<2>();
    affine_transfer_is_exact::<3>();
}

#[test]
fn bad_input_at_a_later_time_keeps_the_times_before() {
    let two = |x: f64, y: f64, z: f64| disc(x, y, z, -9.0, 5.0) || disc(x, y, z, 9.0, 5.0);
    let mut s = scans::<2>(vec![head(64, 1, two), head(64, 1, two), head(64, 1, two)]);
    let cases: [(&str, Vec<[usize; 3]>, Volume); 3] = [
        // A seed outside every component.
        (
            "not inside",
            vec![[22, 32, 0], [31, 10, 0]],
            head(64, 1, two),
        ),
        // The ventricles vanish entirely: the seed is in tissue.
        (
            "not inside",
            vec![[22, 32, 0]],
            head(64, 1, |_, _, _| false),
        ),
        // A component that reaches the image border.
        (
            // The dark bar runs out of the head into the (dark) air.
            "border",
            vec![[22, 32, 0]],
            head(64, 1, |x, y, z| {
                disc(x, y, z, -9.0, 5.0) || (y.abs() < 2.0 && x < -9.0)
            }),
        ),
    ];
    for (what, seeds, image) in cases {
        for scan in s.iter_mut() {
            scan.segmentation.seeds = vec![[22, 32, 0]];
        }
        s[2].image = image;
        s[2].segmentation.seeds = seeds;
        let mut sink = MemorySink::default();
        let e = track(&s, &config(Topology::Adapt), &mut sink).unwrap_err();
        assert_eq!(e.exit_code(), 2, "{e}");
        let m = e.to_string();
        assert!(
            m.contains("scan_t2") && m.contains("time 2") && m.contains(what),
            "{m}"
        );
        // Times 0 and 1 were reached and kept; the record says why the run stopped.
        let rec = sink.record.unwrap();
        assert_eq!(rec.times.len(), 2);
        assert!(rec.failure.is_some());
    }
}

#[test]
fn a_part_that_appears_away_from_every_earlier_one() {
    // The ventricle of the second scan does not overlap the first's: the evolution cannot
    // reach it (its front vanishes first), so the level set is the scan's own; one part
    // vanished and one appeared, and the run remeshes.
    let s = scans::<2>(vec![
        head(64, 1, |x, y, z| disc(x, y, z, -10.0, 6.0)),
        head(64, 1, |x, y, z| disc(x, y, z, 14.0, 6.0)),
    ]);
    let (t, sink) = run(&s, &config(Topology::Adapt));
    assert_eq!(t.generations, vec![0, 1]);
    let c = &t.record.times[1].components;
    assert_eq!(c.len(), 1);
    assert!(c[0].parents.is_empty() && c[0].id == 2, "{c:?}");
    let notes = &sink.memory.notes;
    assert!(notes
        .iter()
        .any(|n| n.contains("vanished") && n.contains("appeared")));
    assert!(notes
        .iter()
        .any(|n| n.contains("the level set is this scan's segmentation")));
}
