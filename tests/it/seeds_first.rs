//! Seeds for the first scan only: a later scan without seeds is seeded from the previous
//! time's ventricles, so a series seeded at time 0 only segments the same components as the
//! same series seeded at every time (2D and 3D), and the log says where each scan's seeds
//! came from. A scan's own seeds still override.

use ventrack::geometry::{Dim, Dimension};
use ventrack::image::Volume;
use ventrack::levelset::Contour;
use ventrack::pipeline::{track, Mesher, Scan, Segmented, Sink, TrackConfig};

/// A head of `n` voxels a side (`depth` 1 in 2D): tissue (100) in a disc or ball of radius
/// `0.45 n`, air (0) outside, dark (10) in the balls `(centre x, radius)` on the x axis.
fn head(n: usize, depth: usize, balls: &[(f64, f64)]) -> Volume {
    let mut v = Volume::filled([n, n, depth], 0.0);
    let c = (n as f64 - 1.0) / 2.0;
    let cz = (depth as f64 - 1.0) / 2.0;
    for k in 0..depth {
        for j in 0..n {
            for i in 0..n {
                let (x, y, z) = (i as f64 - c, j as f64 - c, k as f64 - cz);
                let r = 0.45 * n as f64;
                if x * x + y * y + z * z < r * r {
                    let dark = balls
                        .iter()
                        .any(|&(bx, br)| (x - bx).powi(2) + y * y + z * z < br * br);
                    v.set(i, j, k, if dark { 10.0 } else { 100.0 });
                }
            }
        }
    }
    v
}

/// Where the unseeded ball is, as a fraction of the head's size from its centre.
const BALL: f64 = 0.33;

/// Three times: two seeded ventricles that move right and shrink, and an unseeded dark ball
/// (it stays, and must never be segmented).
fn series(n: usize, depth: usize) -> (Vec<Volume>, Vec<Vec<[usize; 3]>>) {
    let c = (n as f64 - 1.0) / 2.0;
    let mut images = Vec::new();
    let mut seeds = Vec::new();
    for t in 0..3 {
        let shift = t as f64;
        let r = 0.12 * n as f64 - shift;
        let (a, b) = (-0.25 * n as f64 + shift, 0.1 * n as f64 + shift);
        images.push(head(n, depth, &[(a, r), (b, r), (BALL * n as f64, 2.0)]));
        let at = |x: f64| [(c + x).round() as usize, c.round() as usize, depth / 2];
        seeds.push(vec![at(a), at(b)]);
    }
    (images, seeds)
}

/// A sink that keeps the notes and every scan's ventricle mask, and stops the run there.
#[derive(Default)]
struct Masks {
    notes: Vec<String>,
    ventricles: Vec<Volume>,
}

impl<const D: usize> Sink<D> for Masks {
    fn note(&mut self, line: &str) {
        self.notes.push(line.to_string());
    }
    fn scans(&mut self, _: &[Scan<D>], segmented: &[Segmented]) -> ventrack::Result<()> {
        self.ventricles = segmented.iter().map(|s| s.ventricles.clone()).collect();
        Err(ventrack::Error::Failed("segmentation only".into()))
    }
}

/// The ventricle masks of the series with the seeds of `seeded` times only.
fn masks<const D: usize>(n: usize, depth: usize, seeded: &[usize], config: &TrackConfig) -> Masks
where
    Dim<D>: Dimension<D> + Contour<D> + Mesher<D>,
{
    let (images, seeds) = series(n, depth);
    segmented(images, &seeds, seeded, config)
}

/// The ventricle masks of `images` with the `seeds` of `seeded` times only.
fn segmented<const D: usize>(
    images: Vec<Volume>,
    seeds: &[Vec<[usize; 3]>],
    seeded: &[usize],
    config: &TrackConfig,
) -> Masks
where
    Dim<D>: Dimension<D> + Contour<D> + Mesher<D>,
{
    let scans: Vec<Scan<D>> = images
        .into_iter()
        .enumerate()
        .map(|(t, im)| {
            let mut s = Scan::<D>::new(format!("scan_t{t}"), t as f64, im).unwrap();
            s.segmentation.threshold = Some(50.0);
            s.brain_threshold = Some(50.0);
            if seeded.contains(&t) {
                s.segmentation.seeds = seeds[t].clone();
            }
            s
        })
        .collect();
    let mut sink = Masks::default();
    assert!(track(&scans, config, &mut sink).is_err());
    assert_eq!(sink.ventricles.len(), 3, "{:?}", sink.notes);
    sink
}

fn inside(m: &Volume) -> usize {
    m.data.iter().filter(|&&v| v > 0.0).count()
}

fn same_components<const D: usize>(n: usize, depth: usize)
where
    Dim<D>: Dimension<D> + Contour<D> + Mesher<D>,
{
    // With the leak test off (the default) and on.
    for leak in [false, true] {
        let mut config = TrackConfig::default();
        config.leak.enabled = leak;
        same_components_with::<D>(n, depth, &config);
    }
}

fn same_components_with<const D: usize>(n: usize, depth: usize, config: &TrackConfig)
where
    Dim<D>: Dimension<D> + Contour<D> + Mesher<D>,
{
    let every = masks::<D>(n, depth, &[0, 1, 2], config);
    let first = masks::<D>(n, depth, &[0], config);
    for t in 0..3 {
        assert!(inside(&every.ventricles[t]) > 0);
        assert_eq!(
            every.ventricles[t].data, first.ventricles[t].data,
            "time {t}: {:?}",
            first.notes
        );
        // The unseeded ball is never taken in.
        let c = (n as f64 - 1.0) / 2.0;
        let ball = [
            (c + BALL * n as f64).round() as usize,
            c.round() as usize,
            depth / 2,
        ];
        assert_eq!(first.ventricles[t].get(ball[0], ball[1], ball[2]), 0.0);
    }
    for t in 1..3 {
        let from = format!(
            "time {t} (scan_t{t}): seeds 2 from time {}'s ventricles",
            t - 1
        );
        assert!(
            first.notes.iter().any(|l| l.starts_with(&from)),
            "{:?}",
            first.notes
        );
        let given = format!("time {t} (scan_t{t}): seeds 2 from the scenario");
        assert!(
            every.notes.iter().any(|l| l.starts_with(&given)),
            "{:?}",
            every.notes
        );
    }
}

#[test]
fn a_2d_series_seeded_at_time_0_tracks_the_same_components() {
    same_components::<2>(64, 1);
}

#[test]
fn a_3d_series_seeded_at_time_0_tracks_the_same_components() {
    same_components::<3>(40, 40);
}

#[test]
fn a_scan_s_own_seeds_override_the_previous_time_s() {
    // Time 1 seeds only the first ventricle: it alone is segmented there, and time 2
    // (unseeded) follows time 1's one component.
    let (images, seeds) = series(64, 1);
    let scans: Vec<Scan<2>> = images
        .into_iter()
        .enumerate()
        .map(|(t, im)| {
            let mut s = Scan::<2>::new(format!("scan_t{t}"), t as f64, im).unwrap();
            s.segmentation.threshold = Some(50.0);
            s.brain_threshold = Some(50.0);
            s.segmentation.seeds = match t {
                0 => seeds[0].clone(),
                1 => vec![seeds[1][0]],
                _ => Vec::new(),
            };
            s
        })
        .collect();
    let mut sink = Masks::default();
    assert!(track(&scans, &TrackConfig::default(), &mut sink).is_err());
    let all = masks::<2>(64, 1, &[0, 1, 2], &TrackConfig::default());
    for t in 1..3 {
        let n = inside(&sink.ventricles[t]);
        assert!(
            n > 0 && 2 * n < inside(&all.ventricles[t]) + 10,
            "time {t}: {n}"
        );
    }
    assert!(sink
        .notes
        .iter()
        .any(|l| l.starts_with("time 2 (scan_t2): seeds 1 from time 1's ventricles")));
}

#[test]
fn a_part_whose_septum_opens_gets_a_seed_in_each_half() {
    // Two discs joined by a wide bridge (one part, both seeds in it) at times 0 and 1; the
    // bridge is gone at time 2: seeded from time 1's one component, time 2 gets two seeds.
    let image = |bridge: bool| {
        let mut balls = vec![(-10.0, 7.0), (10.0, 7.0)];
        if bridge {
            balls.extend((-10..=10).map(|x| (f64::from(x), 5.0)));
        }
        head(64, 1, &balls)
    };
    let images = || vec![image(true), image(true), image(false)];
    let seeds = vec![vec![[22, 32, 0], [42, 32, 0]]; 3];
    let config = TrackConfig::default();
    let every = segmented::<2>(images(), &seeds, &[0, 1, 2], &config);
    let first = segmented::<2>(images(), &seeds, &[0], &config);
    for t in 0..3 {
        assert_eq!(
            every.ventricles[t].data, first.ventricles[t].data,
            "time {t}"
        );
    }
    assert!(first
        .notes
        .iter()
        .any(|l| l.starts_with("time 2 (scan_t2): seeds 2 from time 1's ventricles")));
    assert!(first
        .notes
        .iter()
        .any(|l| l.starts_with("time 1 (scan_t1): seeds 1 from time 0's ventricles")));
}
