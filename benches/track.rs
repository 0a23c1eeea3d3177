//! `pipeline::track` end to end on phantoms built in memory (no file read or written): the
//! time of each stage, as the sink sees the stages go by, and the mesh sizes. There is no peer
//! for the whole pipeline; the stages' peers are in the other benches.
//!
//! Run: `cargo bench --bench track [-- 2d|3d]`.

use std::collections::BTreeMap;
use std::time::Instant;
use ventrack::image::{phantom, synthetic_head, PhantomParams};
use ventrack::pipeline::{track, Scan, Sink, Step, TrackConfig};

fn scans<const D: usize>(n: usize, depth: usize, spacing: f64) -> Vec<Scan<D>> {
    let (image, vent, brain) = synthetic_head(n, depth, spacing);
    let p = PhantomParams {
        times: 3,
        enlarge: 1.5 * spacing,
        brain_growth: spacing,
        ..PhantomParams::default()
    };
    let series = phantom(&image, &vent, &brain, &p).expect("the phantom's masks are valid");
    series
        .into_iter()
        .enumerate()
        .map(|(t, s)| {
            let mut scan = Scan::<D>::new(format!("t{t}"), t as f64, s.image).expect("dimension");
            scan.segmentation.threshold = Some(60.0);
            scan.segmentation.keep = 2;
            scan.brain_threshold = Some(50.0);
            scan
        })
        .collect()
}

/// Time spent in each stage (the stage's first word), and the last mesh size.
struct Timing<const D: usize> {
    at: Instant,
    stage: String,
    seconds: BTreeMap<String, f64>,
    cells: usize,
}

impl<const D: usize> Timing<D> {
    fn lap(&mut self, next: &str) {
        let now = Instant::now();
        let key = std::mem::replace(&mut self.stage, next.to_string());
        *self.seconds.entry(key).or_default() += (now - self.at).as_secs_f64();
        self.at = now;
    }
}

impl<const D: usize> Sink<D> for Timing<D> {
    fn note(&mut self, _: &str) {}
    fn stage(&mut self, what: &str) {
        let word = what.split_whitespace().next().unwrap_or("other");
        self.lap(word);
    }
    fn step(&mut self, s: &Step<'_, D>) -> ventrack::Result<()> {
        self.cells = s.improved.cells.len() / (D + 1);
        Ok(())
    }
}

fn bench<const D: usize>(label: &str, scans: &[Scan<D>])
where
    ventrack::geometry::Dim<D>: ventrack::geometry::Dimension<D>
        + ventrack::levelset::Contour<D>
        + ventrack::pipeline::Mesher<D>,
{
    let mut sink = Timing::<D> {
        at: Instant::now(),
        stage: "start".into(),
        seconds: BTreeMap::new(),
        cells: 0,
    };
    let t0 = Instant::now();
    let tracking = track(scans, &TrackConfig::default(), &mut sink).expect("the phantom tracks");
    sink.lap("end");
    let total = t0.elapsed().as_secs_f64();
    let [nx, ny, nz] = scans[0].image.dims;
    println!(
        "{label}: {nx}x{ny}x{nz} voxels, {} scans, {} steps, {} cells: {total:.3} s",
        scans.len(),
        tracking.record.steps.len(),
        sink.cells
    );
    for (stage, s) in &sink.seconds {
        println!("  {stage:<14} {s:8.3} s");
    }
}

fn main() {
    let which: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let want = |d: &str| which.is_empty() || which.iter().any(|w| w == d);
    if want("2d") {
        bench("2D phantom", &scans::<2>(256, 1, 1.0));
    }
    if want("3d") {
        bench("3D phantom", &scans::<3>(64, 64, 2.0));
    }
}
