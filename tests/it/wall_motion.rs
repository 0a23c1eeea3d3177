//! Wall motion along the normal: a boundary whose masks did not change reads about 0 (below
//! 0.05 voxel) even where the tracking slid its vertices along it, and a shrinking ventricle
//! reads negative.

use ventrack::geometry::{Dim, Dimension, Surface};
use ventrack::image::{phantom, synthetic_head, PhantomParams};
use ventrack::levelset::Contour;
use ventrack::pipeline::{
    component_measures, signed_normal_displacement, track, MemorySink, Mesher, Scan, TrackConfig,
};

/// Scans of the synthetic head; `pair`: the same image twice, else a phantom series whose
/// brain does not grow.
fn scans<const D: usize>(n: usize, depth: usize, spacing: f64, pair: bool) -> Vec<Scan<D>> {
    let (image, vent, brain) = synthetic_head(n, depth, spacing);
    let images = if pair {
        vec![image.clone(), image]
    } else {
        let p = PhantomParams {
            times: 3,
            enlarge: 1.5 * spacing,
            brain_growth: 0.0,
            ..PhantomParams::default()
        };
        let series = phantom(&image, &vent, &brain, &p).unwrap();
        series.into_iter().take(2).map(|s| s.image).collect()
    };
    images
        .into_iter()
        .enumerate()
        .map(|(t, im)| {
            let mut scan = Scan::<D>::new(format!("t{t}"), t as f64, im).unwrap();
            scan.segmentation.threshold = Some(60.0);
            scan.segmentation.keep = 2;
            scan.brain_threshold = Some(50.0);
            scan
        })
        .collect()
}

/// The signed normal displacement from the first to the second time, and per vertex whether
/// it is on the outline (not a ventricle wall).
fn motion<const D: usize>(scans: &[Scan<D>]) -> (Vec<f64>, Vec<f64>, Vec<bool>)
where
    Dim<D>: Dimension<D> + Contour<D> + Mesher<D>,
{
    let tracking = track(scans, &TrackConfig::default(), &mut MemorySink::default()).unwrap();
    let (a, b): (&Surface<D>, &Surface<D>) = (&tracking.boundaries[0], &tracking.boundaries[1]);
    let signed = signed_normal_displacement(a, b).unwrap();
    let moved: Vec<f64> = a
        .points
        .iter()
        .zip(&b.points)
        .map(|(p, q)| (q - p).norm())
        .collect();
    let (label, _) = a.components();
    let m = component_measures(a);
    let mut outline = vec![false; a.points.len()];
    for (f, &c) in a.facets.chunks_exact(D).zip(&label) {
        for &v in f {
            outline[v as usize] = m[c as usize] > 0.0;
        }
    }
    (signed, moved, outline)
}

fn mean_abs(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0), |(s, n), x| (s + x.abs(), n + 1));
    s / n.max(1) as f64
}

#[test]
fn identical_masks_read_no_normal_displacement_2d() {
    let spacing = 1.0;
    let (signed, _, _) = motion(&scans::<2>(96, 1, spacing, true));
    let m = mean_abs(signed.iter().copied());
    assert!(m < 0.05 * spacing, "mean |signed normal displacement| {m}");
}

#[test]
fn an_unchanged_outline_reads_no_normal_displacement_while_the_ventricles_shrink_2d() {
    let spacing = 1.0;
    let (signed, moved, outline) = motion(&scans::<2>(96, 1, spacing, false));
    let on = |want: bool| signed.iter().zip(&outline).filter(move |(_, &o)| o == want);
    // The outline is carried along with the ventricles (re-projected within 0.1 voxel of each
    // time's level set), so it reads the carry's residual, not the 0 of identical masks: 0.052
    // voxel here.
    let outline_mean = mean_abs(on(true).map(|(s, _)| *s));
    assert!(
        outline_mean < 0.1 * spacing,
        "outline: mean |signed normal displacement| {outline_mean}"
    );
    // The phantom shrinks the enlarged ventricles from the first to the second scan.
    let (sum, n) = on(false).fold((0.0, 0), |(s, n), (x, _)| (s + x, n + 1));
    assert!(
        n > 0 && sum / (n as f64) < -0.2 * spacing,
        "ventricle walls: {}",
        sum / n as f64
    );
    // The unsigned movement of the outline vertices is larger: they slid along it.
    let slid = mean_abs(
        moved
            .iter()
            .zip(&outline)
            .filter(|(_, &o)| o)
            .map(|(m, _)| *m),
    );
    assert!(slid >= outline_mean, "{slid} {outline_mean}");
}

#[test]
fn identical_masks_read_no_normal_displacement_3d() {
    let spacing = 2.0;
    let (signed, _, _) = motion(&scans::<3>(40, 40, spacing, true));
    let m = mean_abs(signed.iter().copied());
    assert!(m < 0.05 * spacing, "mean |signed normal displacement| {m}");
}
