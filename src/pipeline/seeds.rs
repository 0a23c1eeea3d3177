//! Where each scan's seeds come from, and its seeded segmentation under the leak test.
//!
//! A scenario may give seeds for the first scan only: a later scan without seeds is then
//! seeded from the previous time's ventricles, one seed per part of this scan's threshold mask
//! inside each of their components (the part's voxel deepest inside the component; two when a
//! septum opened), so that it tracks the same components as with seeds at every time; a
//! scan's own seeds still override. The seeded
//! region is grown confined to the brain and stopped at thin necks ([`image::confine`]); the
//! log and the report say per scan where its seeds came from and what the test left out.

use std::borrow::Cow;

use super::{Outer, Scan, Segmented, Sink, TrackConfig};
use crate::image::{self, Confinement, Connectivity, Segmentation, Side, Volume};
use crate::report::profile::{self, Stage};
use crate::Result;

/// Scan `t` with its seeds: its own; else, when the first scan has seeds, one per part of this
/// scan's threshold mask of `img` in each component of the previous time's ventricles; else none
/// (the largest components off the border). Says which in the report.
pub(super) fn inherit<'a, const D: usize>(
    scans: &'a [Scan<D>],
    t: usize,
    img: &Volume,
    before: &[Segmented],
    sink: &mut dyn Sink<D>,
) -> Result<Cow<'a, Scan<D>>> {
    let scan = &scans[t];
    let given = &scan.segmentation.seeds;
    let first_seeded = !scans[0].segmentation.seeds.is_empty();
    let (Some(prev), true, true) = (before.last(), given.is_empty(), first_seeded) else {
        let line = match given.len() {
            0 => format!(
                "no seeds: the {} largest components off the border (keep)",
                scan.segmentation.keep.max(1)
            ),
            n => format!("seeds {n} from the scenario: {}", voxels(given)),
        };
        sink.segmentation(&format!("time {t} ({}): {line}", scan.name));
        return Ok(Cow::Borrowed(scan));
    };
    let _clock = profile::enter(Stage::Segment);
    let filtered = image::denoised(img, &scan.segmentation)?;
    let (candidate, _, _) = image::seeded_candidate(img, &filtered, &scan.segmentation)?;
    let (seeds, lost) = deepest(&prev.ventricles, &candidate, scan.segmentation.connectivity);
    let mut line = format!(
        "time {t} ({}): seeds {} from time {}'s ventricles (the scenario seeds the first scan \
         only): {}",
        scan.name,
        seeds.len(),
        t - 1,
        voxels(&seeds)
    );
    if lost > 0 {
        line += &format!(
            "; {lost} of its components hold no voxel of this scan's threshold mask (off the \
             image border) and are not seeded"
        );
    }
    if seeds.is_empty() {
        line += "; without seeds, the scenario's keep applies";
    }
    sink.segmentation(&line);
    let mut scan = scan.clone();
    scan.segmentation.seeds = seeds;
    Ok(Cow::Owned(scan))
}

/// The seeds of a scan from the `previous` time's ventricles: one per part of this scan's
/// `candidate` inside each of their face-connected components (a component whose septum
/// opened since holds two), each part at least [`MIN_PART`] of its component and in a
/// component of `candidate` that does not reach the image border; the seed is the part's
/// voxel farthest inside the previous component (the first in index order on ties). Also
/// the count of previous components that got none.
fn deepest(previous: &Volume, candidate: &Volume, conn: Connectivity) -> (Vec<[usize; 3]>, usize) {
    let comps = image::components(previous, Connectivity::Face);
    let inner = image::components(candidate, conn);
    let both = candidate.with_data(
        (previous.data.iter().zip(&candidate.data))
            .map(|(&a, &b)| f32::from(u8::from(a > 0.0 && b > 0.0)))
            .collect(),
    );
    let pieces = image::components(&both, conn);
    let outside: Vec<bool> = previous.data.iter().map(|&v| v <= 0.0).collect();
    let depth = image::distance_transform_edt(&outside, previous.dims, previous.spacing);
    let mut best: Vec<Option<(f64, usize)>> = vec![None; pieces.sizes.len() + 1];
    let mut of_comp = vec![0u32; pieces.sizes.len() + 1];
    for (p, &k) in pieces.labels.iter().enumerate() {
        let l = inner.labels[p];
        if k == 0 || inner.touches_border[l as usize - 1] {
            continue;
        }
        of_comp[k as usize] = comps.labels[p];
        let b = &mut best[k as usize];
        if b.is_none_or(|(d, _)| depth[p] > d) {
            *b = Some((depth[p], p));
        }
    }
    let mut seeded = vec![false; comps.sizes.len() + 1];
    let [nx, ny, _] = previous.dims;
    let mut seeds = Vec::new();
    for k in 1..best.len() {
        let c = of_comp[k] as usize;
        let large = pieces.sizes[k - 1] as f64 >= MIN_PART * comps.sizes[c.max(1) - 1] as f64;
        if let (Some((_, p)), true) = (best[k], large && c > 0) {
            seeds.push([p % nx, (p / nx) % ny, p / (nx * ny)]);
            seeded[c] = true;
        }
    }
    let lost = seeded[1..].iter().filter(|&&s| !s).count();
    (seeds, lost)
}

/// The smallest part of a previous component, as a fraction of its voxels, that gets a seed
/// (smaller ones are noise at the threshold).
const MIN_PART: f64 = 0.02;

/// The seeded segmentation of scan `t` (its image `img`, registered): the filter, then the
/// threshold, the leak test confined to the brain mask (when the outer boundary is the brain)
/// and the seeds' components; what the test left out goes to the report. Times the filter and
/// the segmentation apart; what follows is the level sets'.
pub(super) fn segment<const D: usize>(
    scan: &Scan<D>,
    img: &Volume,
    t: usize,
    before: &[Segmented],
    config: &TrackConfig,
    sink: &mut dyn Sink<D>,
) -> Result<Segmentation> {
    profile::switch(Stage::Filter);
    let filtered = image::denoised(img, &scan.segmentation)?;
    profile::switch(Stage::Segment);
    let test = &config.leak;
    let testing = test.enabled && !scan.segmentation.seeds.is_empty();
    let brain = match (config.boundary.outer, before.first()) {
        (Outer::Brain, _) if !testing => None,
        (Outer::Brain, Some(first)) if !config.boundary.track_brain => {
            Some(Cow::Borrowed(&first.outer))
        }
        (Outer::Brain, _) => {
            let bt = match scan.brain_threshold {
                Some(bt) => bt,
                None => image::otsu(img)?,
            };
            Some(Cow::Owned(image::brain_mask(
                img,
                bt,
                Side::Above,
                Some(1),
            )?))
        }
        (Outer::Box, _) => None,
    };
    let confinement = testing.then_some(Confinement {
        test,
        brain: brain.as_deref(),
    });
    let seg = image::segment_filtered(img, &filtered, &scan.segmentation, confinement)?;
    if let Some(c) = &seg.confined {
        note_confined(t, scan, c, test, brain.is_some(), sink);
    }
    profile::switch(Stage::LevelSet);
    Ok(seg)
}

/// What the leak test left out of scan `t`, and why.
fn note_confined<const D: usize>(
    t: usize,
    scan: &Scan<D>,
    c: &image::Confined,
    test: &image::LeakTest,
    brain: bool,
    sink: &mut dyn Sink<D>,
) {
    let at = format!("time {t} ({}): leak test", scan.name);
    if brain && c.outside_brain > 0 {
        sink.segmentation(&format!(
            "{at}: {} voxels of the seeded components lie outside the brain mask eroded by {} \
             voxels, or join the seeds only through it: left out",
            c.outside_brain, test.brain_erosion
        ));
    }
    for l in &c.leaks {
        sink.segmentation(&format!(
            "{at}: refused a growth step of {} voxels (centred at ({:.0},{:.0},{:.0})) through \
             a neck {:.2} wide at voxel {}: more than {} of the region's {} voxels; left out",
            l.voxels,
            l.centre[0],
            l.centre[1],
            l.centre[2],
            l.width,
            voxels(&[l.at]),
            test.fraction,
            l.region
        ));
    }
    if c.leaks.is_empty() && (c.outside_brain == 0 || !brain) {
        sink.segmentation(&format!(
            "{at}: nothing left out (no neck narrower than {} voxels leads to more than {} of \
             the region)",
            test.neck, test.fraction
        ));
    }
}

/// Voxels as `(i,j,k), ...`.
fn voxels(v: &[[usize; 3]]) -> String {
    let all: Vec<String> = v
        .iter()
        .map(|s| format!("({},{},{})", s[0], s[1], s[2]))
        .collect();
    all.join(", ")
}
