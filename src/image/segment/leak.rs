//! The leak test of the seeded segmentation: region growing from the seeds, confined to the
//! brain, that refuses to cross a thin neck into a large dark region.
//!
//! On a real scan a threshold halfway between CSF and grey matter joins the lateral ventricles
//! through the foramina (a few voxels wide) to the third ventricle, the cisterns and, through
//! them, the dark background. The test cuts the threshold mask at its necks: the cores of the
//! mask (its voxels farther than half a neck from the background) fall apart at every neck;
//! every mask voxel joins its geodesically nearest core; the region starts from the seeds'
//! cores and takes in, one growth step at a time, what lies beyond each of its necks (all the
//! cores reachable from the neck without passing back through the region) unless that adds
//! more than [`LeakTest::fraction`] of the region. Where nothing lies beyond a neck (a thin
//! horn's tip) the region takes it whole, so a ventricle that really grows is kept whole.

use std::collections::{HashMap, VecDeque};

use serde::{Deserialize, Serialize};

use super::{components, erode, Connectivity, Volume};
use crate::geometry::UnionFind;
use crate::Result;

/// Settings of the leak test: the scenario's `[leak]` section.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LeakTest {
    /// Run the test on seeded segmentations (off by default: on the acceptance suite's 3D
    /// crop it left parts of the ventricles out; see the report's Segmentation section).
    pub enabled: bool,
    /// The largest part of the region (as a fraction of its voxels) that one growth step
    /// through a neck may add.
    pub fraction: f64,
    /// The widest channel that counts as a neck, in voxels (of the smallest voxel size); the
    /// distance is sampled at voxel centres, so a width `w` cuts channels up to `w` voxels
    /// wide for even `w`.
    pub neck: f64,
    /// The erosion of the brain mask that confines the growth, in voxels (when the outer
    /// boundary is the brain).
    pub brain_erosion: usize,
}

impl Default for LeakTest {
    fn default() -> Self {
        LeakTest {
            enabled: false,
            fraction: 0.5,
            neck: 2.0,
            brain_erosion: 2,
        }
    }
}

/// A growth step the test refused: what lay beyond a neck.
#[derive(Debug, Clone, PartialEq)]
pub struct Leak {
    /// Voxels beyond the neck, left out of the region.
    pub voxels: usize,
    /// The region's voxels when the step was refused.
    pub region: usize,
    /// A voxel of the neck, on the region's side.
    pub at: [usize; 3],
    /// The neck's width (twice the distance to the background at its widest contact), world
    /// units.
    pub width: f64,
    /// The centre of what was left out (voxel coordinates).
    pub centre: [f64; 3],
}

/// What [`confine`] made: the mask grown from the seeds and what it left out.
#[derive(Debug, Clone)]
pub struct Confined {
    /// The mask: the region grown from the seeds (the seed voxels included).
    pub mask: Volume,
    /// Voxels of the seeded components of the input mask left out by the brain (outside the
    /// eroded brain mask, or joined to the seeds only through it).
    pub outside_brain: usize,
    /// The refused growth steps, largest first.
    pub leaks: Vec<Leak>,
}

/// The region grown from `seeds` in `mask`, confined to `brain` eroded by
/// [`LeakTest::brain_erosion`] voxels when given, refusing every growth step through a neck
/// that adds more than [`LeakTest::fraction`] of the region (module doc). The seed voxels are
/// checked by the segmentation that follows (a seed outside the mask stays outside).
pub fn confine(
    mask: &Volume,
    seeds: &[[usize; 3]],
    conn: Connectivity,
    test: &LeakTest,
    brain: Option<&Volume>,
) -> Result<Confined> {
    let inside = |p: usize| mask.data[p] > 0.0;
    let seed_at: Vec<usize> = seeds
        .iter()
        .filter(|s| s[0] < mask.dims[0] && s[1] < mask.dims[1] && s[2] < mask.dims[2])
        .map(|s| mask.index(s[0], s[1], s[2]))
        .filter(|&p| inside(p))
        .collect();
    let mut candidate: Vec<bool> = (0..mask.len()).map(inside).collect();
    if let Some(b) = brain {
        let kept = erode(b, test.brain_erosion)?;
        for (c, &k) in candidate.iter_mut().zip(&kept.data) {
            *c &= k > 0.0;
        }
        for &p in &seed_at {
            candidate[p] = true;
        }
    }
    let before = seeded_voxels(
        mask,
        &(0..mask.len()).map(inside).collect::<Vec<_>>(),
        &seed_at,
        conn,
    );
    let cut = mask.with_data(candidate.iter().map(|&c| f32::from(u8::from(c))).collect());
    let reachable = seeded_voxels(&cut, &candidate, &seed_at, conn);
    let background: Vec<bool> = candidate.iter().map(|&c| !c).collect();
    let dist = super::super::distance_transform_edt(&background, mask.dims, mask.spacing);
    let voxel = mask.spacing.iter().copied().fold(f64::INFINITY, f64::min);
    let deep = (test.neck / 2.0 + 0.5) * voxel;
    let label = basins(&cut, &candidate, &dist, deep, &seed_at, conn);
    let graph = Graph::of(&cut, &label, &dist, conn);
    let mut region = vec![false; graph.sizes.len()];
    for &p in &seed_at {
        region[label[p] as usize] = true;
    }
    let leaks = graph.grow(&mut region, test.fraction, &label, mask.dims);
    let out = label
        .iter()
        .map(|&l| f32::from(u8::from(l > 0 && region[l as usize])));
    Ok(Confined {
        mask: mask.with_data(out.collect()),
        outside_brain: before.saturating_sub(reachable),
        leaks,
    })
}

/// Voxels of the components of `on` (as a mask `like`) holding a seed.
fn seeded_voxels(like: &Volume, on: &[bool], seeds: &[usize], conn: Connectivity) -> usize {
    let m = like.with_data(on.iter().map(|&c| f32::from(u8::from(c))).collect());
    let comps = components(&m, conn);
    let mut keep = vec![false; comps.sizes.len() + 1];
    for &p in seeds {
        keep[comps.labels[p] as usize] = true;
    }
    (1..keep.len())
        .filter(|&c| keep[c])
        .map(|c| comps.sizes[c - 1])
        .sum()
}

/// Every voxel of `on` labelled with its geodesically nearest core (breadth first, within
/// `on`): the cores are the components of the voxels deeper than `deep`, joined by faces,
/// edges and corners (cores that touch diagonally meet without a neck). A seed that no core
/// reaches (in a part of `on` too thin for one) floods its part as a basin of its own. 0
/// where nothing is reachable.
fn basins(
    like: &Volume,
    on: &[bool],
    dist: &[f64],
    deep: f64,
    seeds: &[usize],
    conn: Connectivity,
) -> Vec<u32> {
    let core = like.with_data(
        on.iter()
            .zip(dist)
            .map(|(&c, &d)| f32::from(u8::from(c && d > deep)))
            .collect(),
    );
    let mut label = components(&core, Connectivity::Full).labels;
    let offsets = conn.offsets(like.is_2d());
    let cores: Vec<usize> = (0..label.len()).filter(|&p| label[p] > 0).collect();
    flood(like.dims, on, &offsets, &mut label, cores);
    let mut next = label.iter().copied().max().unwrap_or(0);
    for &p in seeds {
        if label[p] == 0 {
            next += 1;
            label[p] = next;
            flood(like.dims, on, &offsets, &mut label, vec![p]);
        }
    }
    label
}

/// Breadth-first flood of the unlabelled voxels of `on` from the labelled voxels `from`.
fn flood(
    dims: [usize; 3],
    on: &[bool],
    offsets: &[[isize; 3]],
    label: &mut [u32],
    from: Vec<usize>,
) {
    let mut queue = VecDeque::from(from);
    while let Some(p) = queue.pop_front() {
        for q in neighbours_of(dims, p, offsets) {
            if on[q] && label[q] == 0 {
                label[q] = label[p];
                queue.push_back(q);
            }
        }
    }
}

/// The in-grid neighbours of voxel `p` at `offsets`.
fn neighbours_of<'a>(
    dims: [usize; 3],
    p: usize,
    offsets: &'a [[isize; 3]],
) -> impl Iterator<Item = usize> + 'a {
    let at = super::ijk(dims, p);
    offsets.iter().filter_map(move |o| {
        let step = |a: usize| {
            let v = at[a] as isize + o[a];
            (v >= 0 && v < dims[a] as isize).then_some(v as usize)
        };
        let (x, y, z) = (step(0)?, step(1)?, step(2)?);
        Some(x + dims[0] * (y + dims[1] * z))
    })
}

/// The growth steps out of a region, by the root of the set of basins each would add: its
/// voxels, and the width and region-side voxel of its widest contact with the region.
type Steps = HashMap<u32, (usize, f64, usize)>;

/// The basins as a graph: their sizes (index = label, 0 unused) and, for every pair that
/// touches, the widest contact (width, the voxel on the lower label's side, the other voxel).
struct Graph {
    sizes: Vec<usize>,
    contacts: Vec<(u32, u32, f64, usize, usize)>,
}

impl Graph {
    fn of(like: &Volume, label: &[u32], dist: &[f64], conn: Connectivity) -> Self {
        let n = label.iter().copied().max().unwrap_or(0) as usize;
        let mut sizes = vec![0usize; n + 1];
        let mut widest: HashMap<(u32, u32), (f64, usize, usize)> = HashMap::new();
        let offsets = conn.offsets(like.is_2d());
        for (p, &a) in label.iter().enumerate() {
            if a == 0 {
                continue;
            }
            sizes[a as usize] += 1;
            for q in neighbours_of(like.dims, p, &offsets) {
                let b = label[q];
                if b == 0 || b <= a {
                    continue;
                }
                let w = dist[p].min(dist[q]);
                let e = widest.entry((a, b)).or_insert((w, p, q));
                if w > e.0 {
                    *e = (w, p, q);
                }
            }
        }
        let mut contacts: Vec<_> = widest
            .into_iter()
            .map(|((a, b), (w, p, q))| (a, b, w, p, q))
            .collect();
        contacts.sort_by_key(|c| (c.0, c.1));
        Graph { sizes, contacts }
    }

    /// Grows `region` (per basin) by every growth step of at most `fraction` of it, until none
    /// is left; returns the refused ones.
    fn grow(
        &self,
        region: &mut [bool],
        fraction: f64,
        label: &[u32],
        dims: [usize; 3],
    ) -> Vec<Leak> {
        loop {
            let size: usize = (0..region.len())
                .filter(|&b| region[b])
                .map(|b| self.sizes[b])
                .sum();
            let (mut sets, beyond) = self.beyond(region);
            let limit = fraction * size as f64;
            let accepted: std::collections::HashSet<u32> = beyond
                .iter()
                .filter(|(_, step)| step.0 as f64 <= limit)
                .map(|(&root, _)| root)
                .collect();
            if accepted.is_empty() {
                return self.refused(&beyond, &mut sets, label, dims, size);
            }
            for (b, inside) in region.iter_mut().enumerate().skip(1) {
                if !*inside && accepted.contains(&sets.find(b as u32)) {
                    *inside = true;
                }
            }
        }
    }

    /// The sets of basins outside `region` joined by contacts outside it, and for each set
    /// that touches the region (by its root): its voxels and the widest contact with the
    /// region (width, the region's voxel).
    fn beyond(&self, region: &[bool]) -> (UnionFind, Steps) {
        let mut sets = UnionFind::new(region.len());
        for &(a, b, ..) in &self.contacts {
            if !region[a as usize] && !region[b as usize] {
                sets.union(a, b);
            }
        }
        let mut voxels: HashMap<u32, usize> = HashMap::new();
        for (b, (&inside, &n)) in region.iter().zip(&self.sizes).enumerate().skip(1) {
            if !inside {
                *voxels.entry(sets.find(b as u32)).or_insert(0) += n;
            }
        }
        let mut out = Steps::new();
        for &(a, b, w, p, q) in &self.contacts {
            let (outer, at) = match (region[a as usize], region[b as usize]) {
                (true, false) => (b, p),
                (false, true) => (a, q),
                _ => continue,
            };
            let root = sets.find(outer);
            let e = out.entry(root).or_insert((voxels[&root], w, at));
            if w > e.1 {
                (e.1, e.2) = (w, at);
            }
        }
        (sets, out)
    }

    /// The refused growth steps, largest first, with the centre of what each left out.
    fn refused(
        &self,
        beyond: &Steps,
        sets: &mut UnionFind,
        label: &[u32],
        dims: [usize; 3],
        region: usize,
    ) -> Vec<Leak> {
        let mut sums: HashMap<u32, [f64; 3]> = HashMap::new();
        for (p, &l) in label.iter().enumerate() {
            if l == 0 {
                continue;
            }
            let root = sets.find(l);
            if let Some(s) = beyond
                .get(&root)
                .map(|_| sums.entry(root).or_insert([0.0; 3]))
            {
                for (s, v) in s.iter_mut().zip(super::ijk(dims, p)) {
                    *s += v as f64;
                }
            }
        }
        let mut out: Vec<Leak> = beyond
            .iter()
            .map(|(root, &(voxels, w, at))| {
                let s = sums.get(root).copied().unwrap_or([0.0; 3]);
                Leak {
                    voxels,
                    region,
                    at: super::ijk(dims, at),
                    width: 2.0 * w,
                    centre: s.map(|x| x / voxels.max(1) as f64),
                }
            })
            .collect();
        out.sort_by(|a, b| b.voxels.cmp(&a.voxels).then(a.at.cmp(&b.at)));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2D mask: a ventricle (disc of radius 8 at (20, 32)) and, when `channel` is given, a
    /// channel of that width from it to a large dark region (the right part of the image,
    /// x >= 40).
    fn ventricle_and_region(channel: Option<usize>) -> Volume {
        let mut m = Volume::filled([80, 64, 1], 0.0);
        for y in 0..64 {
            for x in 0..80 {
                let (fx, fy) = (x as f64 - 20.0, y as f64 - 32.0);
                let disc = fx * fx + fy * fy <= 64.0;
                let region = (40..78).contains(&x) && (2..62).contains(&y);
                let lane =
                    channel.is_some_and(|w| (27..40).contains(&x) && (32..32 + w).contains(&y));
                if disc || region || lane {
                    m.set(x, y, 0, 1.0);
                }
            }
        }
        m
    }

    fn on() -> LeakTest {
        LeakTest {
            enabled: true,
            ..LeakTest::default()
        }
    }

    fn count(m: &Volume) -> usize {
        m.data.iter().filter(|&&v| v > 0.0).count()
    }

    fn disc_voxels() -> usize {
        count(&ventricle_and_region(None)) - 38 * 60
    }

    #[test]
    fn a_ventricle_behind_a_thin_channel_is_kept_without_the_region() {
        for w in [1, 2] {
            let m = ventricle_and_region(Some(w));
            let c = confine(&m, &[[20, 32, 0]], Connectivity::Face, &on(), None).unwrap();
            // The whole disc, at most the channel beside it, none of the region.
            let n = count(&c.mask);
            assert!(
                n >= disc_voxels() && n <= disc_voxels() + 13 * w,
                "{w}: {n}"
            );
            for y in 0..64 {
                for x in 40..80 {
                    assert_eq!(c.mask.get(x, y, 0), 0.0, "{w}: ({x}, {y}) kept");
                }
            }
            assert_eq!(c.leaks.len(), 1, "{w}: {:?}", c.leaks);
            let leak = &c.leaks[0];
            assert!(
                leak.voxels >= 38 * 60 && leak.voxels <= 38 * 60 + 13 * w,
                "{leak:?}"
            );
            assert!(leak.centre[0] > 40.0, "{leak:?}");
            assert!((27..40).contains(&leak.at[0]), "{leak:?}");
        }
    }

    #[test]
    fn a_wide_opening_or_a_large_fraction_keeps_everything() {
        // A channel 6 voxels wide is no neck.
        let m = ventricle_and_region(Some(6));
        let c = confine(&m, &[[20, 32, 0]], Connectivity::Face, &on(), None).unwrap();
        assert_eq!(count(&c.mask), count(&m));
        assert!(c.leaks.is_empty());
        // A thin channel, but a step may add up to 20 times the region (the dark region is
        // about 11 times the disc).
        let m = ventricle_and_region(Some(1));
        let test = LeakTest {
            fraction: 20.0,
            ..on()
        };
        let c = confine(&m, &[[20, 32, 0]], Connectivity::Face, &test, None).unwrap();
        assert_eq!(count(&c.mask), count(&m));
    }

    /// A 3D ventricle that grew: a ball with a thin horn (2 voxels wide, 12 long) and a small
    /// bump behind a neck, nothing large beyond either.
    #[test]
    fn a_ventricle_that_grows_without_a_leak_is_kept_whole() {
        let mut m = Volume::filled([40, 32, 32], 0.0);
        for z in 0..32 {
            for y in 0..32 {
                for x in 0..40 {
                    let (fx, fy, fz) = (x as f64 - 14.0, y as f64 - 16.0, z as f64 - 16.0);
                    let ball = fx * fx + fy * fy + fz * fz <= 49.0;
                    let horn =
                        (20..34).contains(&x) && (15..17).contains(&y) && (15..17).contains(&z);
                    let (bx, by, bz) = (x as f64 - 14.0, y as f64 - 16.0, z as f64 - 26.0);
                    let bump = bx * bx + by * by + bz * bz <= 4.0;
                    let neck = x == 14 && y == 16 && (22..25).contains(&z);
                    if ball || horn || bump || neck {
                        m.set(x, y, z, 1.0);
                    }
                }
            }
        }
        let c = confine(&m, &[[14, 16, 16]], Connectivity::Face, &on(), None).unwrap();
        assert_eq!(count(&c.mask), count(&m));
        assert!(c.leaks.is_empty(), "{:?}", c.leaks);
    }

    #[test]
    fn the_brain_confines_the_growth() {
        // The region is outside the brain (x < 36 only): it is left out, and counted.
        let m = ventricle_and_region(Some(6));
        let mut brain = Volume::filled([80, 64, 1], 0.0);
        for y in 0..64 {
            for x in 0..38 {
                brain.set(x, y, 0, 1.0);
            }
        }
        let c = confine(&m, &[[20, 32, 0]], Connectivity::Face, &on(), Some(&brain)).unwrap();
        let n = count(&c.mask);
        assert!(n >= disc_voxels() && n < disc_voxels() + 6 * 10, "{n}");
        assert!(c.outside_brain >= 38 * 60, "{}", c.outside_brain);
        assert_eq!(c.mask.get(50, 30, 0), 0.0);
    }
}
