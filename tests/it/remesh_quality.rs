//! The quality of the 2D mesh made at a topology event: two ventricle parts one or two voxels
//! apart, as a seeded split or an opening septum leaves them, meshed by `Mesher<2>` from their
//! level set and improved, have no cell worse than inverse mean ratio 3, no inverted cell, the
//! level set's component count and their boundary on its contour (within half the narrowest
//! gap where a gap was opened).

use ventrack::boundary::MIN_GAP;
use ventrack::geometry::{Dim, Point};
use ventrack::image::Volume;
use ventrack::levelset::{self, signed_distance};
use ventrack::pipeline::{Mesher, Segmented, TrackConfig};
use ventrack::quality::QualityStats;

const N: usize = 72;

/// The 0/1 mask of `inside(x, y)` at the voxel centres of an `N` x `N` slice.
fn mask(inside: impl Fn(f64, f64) -> bool) -> Volume {
    let mut v = Volume::filled([N, N, 1], 0.0);
    for j in 0..N {
        for i in 0..N {
            v.set(i, j, 0, if inside(i as f64, j as f64) { 1.0 } else { 0.0 });
        }
    }
    v
}

/// The first time of a head (a disc of radius 32) holding one ventricle (an ellipse) cut in two
/// by `width` voxel columns at `x = 36, ...` where its level set holds `cut` (an evolution just
/// past the cut leaves a small positive value there; a signed distance holds 0.5 beside the
/// ventricle).
fn split_ventricle(width: usize, cut: f32) -> Segmented {
    let in_cut = |x: f64| x >= 36.0 && x < 36.0 + width as f64;
    let vent =
        mask(|x, y| ((x - 36.0) / 18.0).powi(2) + ((y - 36.0) / 8.0).powi(2) < 1.0 && !in_cut(x));
    let outer = mask(|x, y| (x - 35.5).powi(2) + (y - 35.5).powi(2) < 32.0 * 32.0);
    let mut phi = signed_distance(&vent).unwrap();
    for j in 0..N {
        for i in 0..N {
            if in_cut(i as f64) && phi.get(i, j, 0) < 1.0 {
                phi.set(i, j, 0, cut);
            }
        }
    }
    let psi = signed_distance(&outer).unwrap();
    let domain = psi.with_data(
        psi.data
            .iter()
            .zip(&phi.data)
            .map(|(&a, &b)| a.max(-b))
            .collect(),
    );
    Segmented {
        image: vent.clone(),
        ventricles: vent,
        outer,
        phi,
        psi,
        domain,
        threshold: 0.5,
        evolution: None,
        fronts: Vec::new(),
        registration: None,
    }
}

/// The distance from `p` to the nearest segment of the closed polylines of `c`.
fn distance_to(c: &ventrack::geometry::Surface<2>, p: &Point<2>) -> f64 {
    c.facets
        .chunks_exact(2)
        .map(|f| {
            let (a, b) = (c.points[f[0] as usize], c.points[f[1] as usize]);
            let t = ((p - a).dot(&(b - a)) / (b - a).norm_squared()).clamp(0.0, 1.0);
            (p - (a + (b - a) * t)).norm()
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn the_mesh_of_two_parts_a_voxel_apart_is_good_after_improvement() {
    let config = TrackConfig::default();
    // A cut of 1 voxel with the level set just positive in it (the gaps between the two
    // contours are then 0.11 and 0.25 voxel), with a signed distance's 0.5 (gap 1), and a cut
    // of 2 voxels.
    for (width, cut) in [(1, 0.03), (1, 0.07), (1, 0.5), (2, 0.07)] {
        let t0 = split_ventricle(width, cut);
        let init = <Dim<2> as Mesher<2>>::initial_mesh(&config, &t0).unwrap();
        let mut mesh = init.mesh;
        let made = QualityStats::of(&mesh);
        config.improve.improver().improve(&mut mesh).unwrap();
        let q = QualityStats::of(&mesh);
        let case = format!("cut {width} voxels at {cut}: {}", init.note);
        assert_eq!(made.inverted, 0, "{case}");
        assert_eq!(q.inverted, 0, "{case}");
        assert!(q.max < 3.0, "worst {} made {}; {case}", q.max, made.max);
        // The brain's outline and the two ventricle parts.
        let ventricles = levelset::contour::<2>(&t0.phi, 0.0).unwrap();
        let outline = levelset::contour::<2>(&t0.psi, 0.0).unwrap();
        assert_eq!(ventricles.loops().unwrap().len(), 2, "{case}");
        let ids = mesh.topological_boundary_ids();
        assert_eq!(ids.iter().copied().max(), Some(3), "{case}");
        // Every boundary vertex on a contour, or moved out of a narrow gap by at most half
        // the narrowest gap; those are the only ones off it.
        let most = 0.5 * MIN_GAP * levelset::min_spacing(&t0.phi);
        let mut off = 0;
        for (v, &b) in ids.iter().enumerate() {
            if b > 0 {
                let p = mesh.points[v];
                let d = distance_to(&ventricles, &p).min(distance_to(&outline, &p));
                assert!(d <= most + 1e-9, "vertex {v} {d} off the contour; {case}");
                off += usize::from(d > 1e-9);
            }
        }
        // Only the two cuts whose contours are closer than the narrowest gap were opened.
        let opened = width == 1 && cut < 0.1;
        assert_eq!(off > 0, opened, "{off} vertices off the contour; {case}");
    }
}
