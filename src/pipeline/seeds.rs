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
    let mut seg = image::segment_filtered(img, &filtered, &scan.segmentation, confinement)?;
    if let Some(c) = &seg.confined {
        note_confined(t, scan, c, test, brain.is_some(), sink);
    }
    let unseeded = scan.segmentation.seeds.is_empty();
    if t > 0 && unseeded && scan.follow && !before.is_empty() {
        follow(t, scan, &filtered, before, &mut seg, sink)?;
    }
    profile::switch(Stage::LevelSet);
    Ok(seg)
}

/// An unseeded later scan tracks what the earlier times' ventricles became: its ventricles
/// are the components of its threshold mask that follow them ([`followed`]; a part that
/// vanished and comes back where it was included) rather than its `keep` largest, which drop
/// a part when a ventricle splits as it shrinks and take a piece of CSF elsewhere once every
/// part is smaller. Keep's components stay when none follows (a scan that moved,
/// unregistered). Says in the report what changed.
fn follow<const D: usize>(
    t: usize,
    scan: &Scan<D>,
    filtered: &Volume,
    before: &[Segmented],
    seg: &mut Segmentation,
    sink: &mut dyn Sink<D>,
) -> Result<()> {
    let found = image::threshold(filtered, seg.threshold, scan.segmentation.side)?;
    let conn = scan.segmentation.connectivity;
    let mut earlier = found.with_data(vec![0.0; found.data.len()]);
    for b in before {
        for (e, &v) in earlier.data.iter_mut().zip(&b.ventricles.data) {
            *e = e.max(f32::from(u8::from(v > 0.0)));
        }
    }
    let previous = &before[before.len() - 1].ventricles;
    let (mask, n) = followed(&found, previous, &earlier, conn);
    if n == 0 || mask.data == seg.mask.data {
        return Ok(());
    }
    let count = |m: &Volume| m.data.iter().filter(|&&v| v > 0.0).count();
    let (kept, now) = (count(&seg.mask), count(&mask));
    let both = (seg.mask.data.iter().zip(&mask.data))
        .filter(|(&a, &b)| a > 0.0 && b > 0.0)
        .count();
    sink.segmentation(&format!(
        "time {t} ({}): the ventricles are the {n} components of the threshold mask that follow \
         the earlier times' (each mostly inside them, or holding most of one): {now} voxels, {} \
         more than the {} largest (keep) and {} of theirs left out, outside the earlier times' \
         ventricles",
        scan.name,
        now - both,
        scan.segmentation.keep.max(1),
        kept - both,
    ));
    seg.mask = mask;
    Ok(())
}

/// The components of the threshold mask `found` off the image border that follow the
/// `previous` time's ventricles or came back into the `earlier` times' (all of them
/// together): more than half of a component's voxels lie in the earlier ventricles, or it
/// holds more than half of a previous component (a part that grew); it is two voxels across
/// and, where it overlaps a previous component, at least [`MIN_PART`] of that one. Also how
/// many there are.
fn followed(
    found: &Volume,
    previous: &Volume,
    earlier: &Volume,
    conn: Connectivity,
) -> (Volume, usize) {
    let comps = image::components(found, conn);
    let before = image::components(previous, Connectivity::Face);
    // A part smaller than two voxels across is below what a one-voxel lattice resolves.
    let smallest = if found.is_2d() { 4 } else { 8 };
    let n = comps.sizes.len() + 1;
    let (mut inside, mut in_previous) = (vec![0usize; n], vec![0usize; n]);
    let mut host = vec![0u32; n];
    for (p, &l) in comps.labels.iter().enumerate() {
        let l = l as usize;
        inside[l] += usize::from(earlier.data[p] > 0.0);
        if previous.data[p] > 0.0 {
            in_previous[l] += 1;
            host[l] = before.labels[p];
        }
    }
    let keep: Vec<bool> = (0..n)
        .map(|l| {
            if l == 0 || comps.touches_border[l - 1] {
                return false;
            }
            let size = comps.sizes[l - 1];
            let of_host = match host[l] as usize {
                0 => None,
                h => Some(before.sizes[h - 1]),
            };
            let grew = of_host.is_some_and(|h| 2 * in_previous[l] > h);
            let large = of_host.is_none_or(|h| size as f64 >= MIN_PART * h as f64);
            (2 * inside[l] > size || grew) && size >= smallest && large
        })
        .collect();
    let data = (comps.labels.iter())
        .map(|&l| f32::from(u8::from(keep[l as usize])))
        .collect();
    let count = keep.iter().filter(|&&k| k).count();
    (found.with_data(data), count)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2D mask of 40 x 30 pixels, 1 inside the rectangles `[x0, x1) x [y0, y1)`.
    fn mask(rects: &[[usize; 4]]) -> Volume {
        let mut v = Volume::filled([40, 30, 1], 0.0);
        for &[x0, x1, y0, y1] in rects {
            for y in y0..y1 {
                for x in x0..x1 {
                    v.set(x, y, 0, 1.0);
                }
            }
        }
        v
    }

    #[test]
    fn the_parts_of_a_ventricle_that_split_are_followed_and_a_piece_elsewhere_is_not() {
        // The previous ventricle spans x 4..24; it split into two parts of 30 and 24 pixels.
        // Beside it a piece of CSF larger than either (48 pixels), which the largest
        // components would take; a fragment of 2 pixels; a part that touches the border.
        let previous = mask(&[[4, 24, 5, 15]]);
        let found = mask(&[
            [5, 11, 6, 11],
            [16, 22, 8, 12],
            [28, 36, 20, 26],
            [12, 14, 13, 14],
            [0, 3, 0, 3],
        ]);
        let (kept, n) = followed(&found, &previous, &previous, Connectivity::Face);
        assert_eq!(n, 2);
        let want = mask(&[[5, 11, 6, 11], [16, 22, 8, 12]]);
        assert_eq!(kept.data, want.data);
    }

    #[test]
    fn a_part_that_grew_is_followed_and_none_when_nothing_overlaps() {
        // Grown to four times its size: most of it lies outside the previous part, but it
        // holds all of that.
        let previous = mask(&[[10, 15, 10, 15]]);
        let found = mask(&[[8, 19, 8, 17]]);
        let (kept, n) = followed(&found, &previous, &previous, Connectivity::Face);
        assert_eq!((n, kept.data), (1, found.data));
        // Moved away entirely: nothing follows (keep's components then stay).
        let moved = mask(&[[25, 30, 10, 15]]);
        assert_eq!(
            followed(&moved, &previous, &previous, Connectivity::Face).1,
            0
        );
    }

    #[test]
    fn a_part_that_comes_back_where_it_was_is_followed_however_small_the_rest() {
        // An earlier time had a large ventricle and a second part; the previous time only a
        // remnant of the first. The second comes back (16 pixels, less than 2% of the
        // earlier ventricle), and the remnant is still followed.
        let earlier = mask(&[[2, 30, 2, 28], [32, 38, 10, 16]]);
        let previous = mask(&[[10, 14, 10, 14]]);
        let found = mask(&[[11, 14, 11, 14], [33, 37, 11, 15]]);
        let (kept, n) = followed(&found, &previous, &earlier, Connectivity::Face);
        assert_eq!((n, kept.data), (2, found.data));
    }
}
