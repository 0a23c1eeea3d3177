//! Segmentation (step 4 of Algorithm 1): thresholding at a given value or Otsu's, connected
//! components, selection of the ventricles (by seeds, or the largest components that do not
//! touch the image border), a brain mask, and areas/volumes.
//!
//! A mask is a [`Volume`] of the image's geometry whose values are 1 inside and 0 outside.

use super::filter::mean_filter;
use super::ImageError;
use super::Volume;
use crate::Result;

mod leak;
pub use leak::{confine, Confined, Leak, LeakTest};

/// Which side of the threshold is inside.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Side {
    /// Inside where `value <= t` (CSF is dark on CT and T1 MRI: the default for ventricles).
    #[default]
    Below,
    /// Inside where `value > t` (scikit-image's convention for Otsu, and the brain tissue).
    Above,
}

/// Neighbourhood of a voxel for connected components.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Connectivity {
    /// Neighbours sharing a face: 4 in 2D, 6 in 3D.
    #[default]
    Face,
    /// Neighbours sharing a face, an edge or a corner: 8 in 2D, 26 in 3D.
    Full,
}

impl Connectivity {
    /// From the usual neighbour count: 4 or 6 for [`Connectivity::Face`], 8 or 26 for
    /// [`Connectivity::Full`]; the count must fit the dimension.
    pub fn from_count(n: usize, is_2d: bool) -> Result<Self> {
        match (n, is_2d) {
            (4, true) | (6, false) => Ok(Connectivity::Face),
            (8, true) | (26, false) => Ok(Connectivity::Full),
            _ => Err(ImageError::Connectivity { n, is_2d }.into()),
        }
    }

    /// The neighbour offsets for a volume of the given depth.
    fn offsets(self, is_2d: bool) -> Vec<[isize; 3]> {
        let zr: &[isize] = if is_2d { &[0] } else { &[-1, 0, 1] };
        let mut out = Vec::new();
        for &dz in zr {
            for dy in -1..=1isize {
                for dx in -1..=1isize {
                    let nonzero = (dx != 0) as u8 + (dy != 0) as u8 + (dz != 0) as u8;
                    let keep = match self {
                        Connectivity::Face => nonzero == 1,
                        Connectivity::Full => nonzero >= 1,
                    };
                    if keep {
                        out.push([dx, dy, dz]);
                    }
                }
            }
        }
        out
    }
}

/// The mask `value <= t` ([`Side::Below`]) or `value > t` ([`Side::Above`]).
///
/// Refused (bad input) when `t` is outside the image's intensity range or when the mask would
/// be empty or the whole image, which always means a wrong threshold or side.
pub fn threshold(vol: &Volume, t: f64, side: Side) -> Result<Volume> {
    let (lo, hi) = min_max(vol)?;
    if !(t.is_finite() && t >= lo && t <= hi) {
        return Err(ImageError::ThresholdOutOfRange { t, lo, hi }.into());
    }
    let data: Vec<f32> = vol
        .data
        .iter()
        .map(|&v| {
            let inside = match side {
                Side::Below => (v as f64) <= t,
                Side::Above => (v as f64) > t,
            };
            inside as u8 as f32
        })
        .collect();
    let count = data.iter().filter(|&&v| v > 0.0).count();
    if count == 0 || count == data.len() {
        return Err(ImageError::ThresholdMask {
            t,
            side,
            empty: count == 0,
        }
        .into());
    }
    Ok(vol.with_data(data))
}

fn min_max(vol: &Volume) -> Result<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for &v in &vol.data {
        if v.is_finite() {
            lo = lo.min(v as f64);
            hi = hi.max(v as f64);
        }
    }
    if lo > hi {
        return Err(ImageError::NoFiniteValues.into());
    }
    Ok((lo, hi))
}

/// Otsu's threshold: the value maximising the between-class variance of a 256-bin histogram
/// over the image's range, returned as a bin centre (scikit-image's `threshold_otsu` for float
/// images). Inside is `value > t` for the bright class, `value <= t` for the dark one.
pub fn otsu(vol: &Volume) -> Result<f64> {
    let (lo, hi) = min_max(vol)?;
    if hi <= lo {
        return Err(ImageError::ConstantImage { value: lo }.into());
    }
    const BINS: usize = 256;
    let width = (hi - lo) / BINS as f64;
    let mut hist = [0.0f64; BINS];
    for &v in &vol.data {
        if v.is_finite() {
            let b = (((v as f64 - lo) / width) as usize).min(BINS - 1);
            hist[b] += 1.0;
        }
    }
    let centre = |b: usize| lo + (b as f64 + 0.5) * width;
    // Class weights and means below and above each split.
    let mut w1 = [0.0f64; BINS];
    let mut m1 = [0.0f64; BINS];
    let (mut cw, mut cm) = (0.0, 0.0);
    for b in 0..BINS {
        cw += hist[b];
        cm += hist[b] * centre(b);
        w1[b] = cw;
        m1[b] = if cw > 0.0 { cm / cw } else { 0.0 };
    }
    let mut w2 = [0.0f64; BINS];
    let mut m2 = [0.0f64; BINS];
    let (mut cw, mut cm) = (0.0, 0.0);
    for b in (0..BINS).rev() {
        cw += hist[b];
        cm += hist[b] * centre(b);
        w2[b] = cw;
        m2[b] = if cw > 0.0 { cm / cw } else { 0.0 };
    }
    let mut best = (f64::NEG_INFINITY, 0);
    for b in 0..BINS - 1 {
        let d = m1[b] - m2[b + 1];
        let var = w1[b] * w2[b + 1] * d * d;
        if var > best.0 {
            best = (var, b);
        }
    }
    Ok(centre(best.1))
}

/// Connected components of a mask.
#[derive(Debug, Clone, PartialEq)]
pub struct Components {
    /// Per voxel: 0 outside the mask, else the component number `1..=sizes.len()`.
    pub labels: Vec<u32>,
    /// Voxel count of component `c` at index `c - 1`.
    pub sizes: Vec<usize>,
    /// Whether component `c` (index `c - 1`) has a voxel on the image border.
    pub touches_border: Vec<bool>,
}

/// Labels the connected components of `mask` (values > 0), numbered in scan order.
pub fn components(mask: &Volume, conn: Connectivity) -> Components {
    let [nx, ny, nz] = mask.dims;
    let is_2d = mask.is_2d();
    let offsets = conn.offsets(is_2d);
    let on_border = |x: usize, y: usize, z: usize| {
        x == 0 || y == 0 || x + 1 == nx || y + 1 == ny || (!is_2d && (z == 0 || z + 1 == nz))
    };
    let mut labels = vec![0u32; mask.len()];
    let mut sizes = Vec::new();
    let mut touches = Vec::new();
    let mut stack = Vec::new();
    for start in 0..mask.len() {
        if labels[start] != 0 || mask.data[start] <= 0.0 {
            continue;
        }
        let label = sizes.len() as u32 + 1;
        labels[start] = label;
        stack.push(start);
        let (mut size, mut border) = (0usize, false);
        while let Some(p) = stack.pop() {
            size += 1;
            let (x, y, z) = (p % nx, (p / nx) % ny, p / (nx * ny));
            border |= on_border(x, y, z);
            for o in &offsets {
                let (qx, qy, qz) = (x as isize + o[0], y as isize + o[1], z as isize + o[2]);
                if qx < 0
                    || qy < 0
                    || qz < 0
                    || qx >= nx as isize
                    || qy >= ny as isize
                    || qz >= nz as isize
                {
                    continue;
                }
                let q = qx as usize + nx * (qy as usize + ny * qz as usize);
                if labels[q] == 0 && mask.data[q] > 0.0 {
                    labels[q] = label;
                    stack.push(q);
                }
            }
        }
        sizes.push(size);
        touches.push(border);
    }
    Components {
        labels,
        sizes,
        touches_border: touches,
    }
}

/// The mask of the components holding one of the seed voxels `(i, j, k)` (column, row, slice
/// as stored). A seed outside the grid or outside the mask is bad input.
pub fn select_seeded(mask: &Volume, comps: &Components, seeds: &[[usize; 3]]) -> Result<Volume> {
    let mut keep = vec![false; comps.sizes.len() + 1];
    for s in seeds {
        if s[0] >= mask.dims[0] || s[1] >= mask.dims[1] || s[2] >= mask.dims[2] {
            return Err(ImageError::SeedOutside {
                seed: *s,
                dims: mask.dims,
            }
            .into());
        }
        let l = comps.labels[mask.index(s[0], s[1], s[2])];
        if l == 0 {
            return Err(ImageError::SeedNotInside { seed: *s }.into());
        }
        keep[l as usize] = true;
    }
    Ok(mask.with_data(
        comps
            .labels
            .iter()
            .map(|&l| keep[l as usize] as u8 as f32)
            .collect(),
    ))
}

/// The mask of the `n` largest components that do not touch the image border (the air around
/// the head does). Bad input if there is no such component.
pub fn select_largest_inner(mask: &Volume, comps: &Components, n: usize) -> Result<Volume> {
    let mut order: Vec<usize> = (0..comps.sizes.len())
        .filter(|&c| !comps.touches_border[c])
        .collect();
    if order.is_empty() {
        return Err(ImageError::AllTouchBorder {
            components: comps.sizes.len(),
        }
        .into());
    }
    order.sort_by(|&a, &b| comps.sizes[b].cmp(&comps.sizes[a]).then(a.cmp(&b)));
    let mut keep = vec![false; comps.sizes.len() + 1];
    for &c in order.iter().take(n.max(1)) {
        keep[c + 1] = true;
    }
    Ok(mask.with_data(
        comps
            .labels
            .iter()
            .map(|&l| keep[l as usize] as u8 as f32)
            .collect(),
    ))
}

/// The mask of the largest component (of any kind).
pub fn largest_component(mask: &Volume, conn: Connectivity) -> Result<Volume> {
    let comps = components(mask, conn);
    let best = (0..comps.sizes.len())
        .max_by(|&a, &b| comps.sizes[a].cmp(&comps.sizes[b]).then(b.cmp(&a)))
        .ok_or(ImageError::EmptyMask)?;
    let l = best as u32 + 1;
    Ok(mask.with_data(
        comps
            .labels
            .iter()
            .map(|&x| (x == l) as u8 as f32)
            .collect(),
    ))
}

/// Fills the holes of a mask: background regions (face-connected) that do not reach the image
/// border become inside.
pub fn fill_holes(mask: &Volume) -> Volume {
    let inv = mask.with_data(mask.data.iter().map(|&v| (v <= 0.0) as u8 as f32).collect());
    let comps = components(&inv, Connectivity::Face);
    mask.with_data(
        comps
            .labels
            .iter()
            .zip(&mask.data)
            .map(|(&l, &v)| {
                let hole = l != 0 && !comps.touches_border[l as usize - 1];
                (v > 0.0 || hole) as u8 as f32
            })
            .collect(),
    )
}

/// Dilation by a cube (square in 2D) of side `2 r + 1`, through the O(1) box filter.
pub fn dilate(mask: &Volume, r: usize) -> Result<Volume> {
    let m = mean_filter(&binary(mask), 2 * r + 1)?;
    Ok(m.with_data(m.data.iter().map(|&v| (v > 1e-6) as u8 as f32).collect()))
}

/// Erosion by a cube (square in 2D) of side `2 r + 1` (the border mirrored, as the filters).
pub fn erode(mask: &Volume, r: usize) -> Result<Volume> {
    let m = mean_filter(&binary(mask), 2 * r + 1)?;
    Ok(m.with_data(
        m.data
            .iter()
            .map(|&v| (v > 1.0 - 1e-6) as u8 as f32)
            .collect(),
    ))
}

/// Morphological closing (dilate, then erode) by a cube of side `2 r + 1`.
pub fn close(mask: &Volume, r: usize) -> Result<Volume> {
    erode(&dilate(mask, r)?, r)
}

fn binary(mask: &Volume) -> Volume {
    mask.with_data(mask.data.iter().map(|&v| (v > 0.0) as u8 as f32).collect())
}

/// The brain mask (the outer boundary the paper also tracks, Fig. 14): the tissue brighter than
/// `t` (or darker, with [`Side::Below`]), holes filled (which takes in the ventricles), the
/// largest component, and an optional closing of radius `closing` voxels.
pub fn brain_mask(vol: &Volume, t: f64, side: Side, closing: Option<usize>) -> Result<Volume> {
    let m = threshold(vol, t, side)?;
    let m = fill_holes(&m);
    let mut m = largest_component(&m, Connectivity::Face)?;
    if let Some(r) = closing.filter(|&r| r > 0) {
        m = fill_holes(&close(&m, r)?);
    }
    Ok(m)
}

/// Area (2D, world units squared, mm^2) or volume (3D, mm^3) of a mask: inside voxels times
/// the voxel measure.
pub fn mask_measure(mask: &Volume) -> f64 {
    mask.data.iter().filter(|&&v| v > 0.0).count() as f64 * mask.voxel_measure()
}

/// Parameters of [`segment_ventricles`], the paper's steps 3-4 in one call.
#[derive(Debug, Clone, Default)]
pub struct SegmentParams {
    /// Mean filter size `k` (the paper's mask filter); `None` or 1 for no filtering.
    pub filter: Option<usize>,
    /// Threshold; `None` for Otsu's.
    pub threshold: Option<f64>,
    /// Which side of the threshold is ventricle.
    pub side: Side,
    /// Neighbourhood for the components.
    pub connectivity: Connectivity,
    /// Seed voxels `(i, j, k)`; empty to keep the largest components off the border.
    pub seeds: Vec<[usize; 3]>,
    /// How many components to keep without seeds (at least 1).
    pub keep: usize,
}

/// Denoise, threshold (given or Otsu), label the components and keep the ventricles (the
/// components holding the seeds, or the largest ones not touching the border). Returns the
/// mask and the threshold used.
pub fn segment_ventricles(vol: &Volume, p: &SegmentParams) -> Result<(Volume, f64)> {
    let filtered;
    let img = match p.filter {
        Some(k) if k != 1 => {
            filtered = mean_filter(vol, k)?;
            &filtered
        }
        _ => vol,
    };
    let t = match p.threshold {
        Some(t) => t,
        None => otsu(img)?,
    };
    let m = threshold(img, t, p.side)?;
    let comps = components(&m, p.connectivity);
    let out = if p.seeds.is_empty() {
        select_largest_inner(&m, &comps, p.keep.max(1))?
    } else {
        select_seeded(&m, &comps, &p.seeds)?
    };
    Ok((out, t))
}

/// A connected region that held several seeds, split between them along its thinnest neck.
#[derive(Debug, Clone, PartialEq)]
pub struct Split {
    /// The seeds that fell in the region, in the order given.
    pub seeds: Vec<[usize; 3]>,
    /// The width of the neck where the parts met (twice the distance to the background at the
    /// pass point of the watershed), world units.
    pub neck: f64,
    /// The width at the centre of the shallower of the two parts the neck joined (twice its
    /// largest distance to the background), world units.
    pub centres: f64,
    /// A voxel of the neck.
    pub at: [usize; 3],
    /// Voxels taken out of the mask to separate the parts.
    pub removed: usize,
}

/// Two seeds that lie in one ventricle part: their watershed basins meet without a neck
/// ([`NECK_RATIO`]), so the part is one component.
#[derive(Debug, Clone, PartialEq)]
pub struct Joined {
    /// The two seeds whose basins met.
    pub seeds: [[usize; 3]; 2],
    /// The width where the basins met (twice the pass level), world units.
    pub narrowest: f64,
    /// The width at the shallower basin's centre (twice its largest distance to the
    /// background), world units.
    pub centres: f64,
}

/// What [`split_by_seeds`] made: the mask of the seeded components, the regions it split
/// between seeds and the seeds it found in one part.
#[derive(Debug, Clone)]
pub struct SeedParts {
    /// The mask, the parts separated by at least one voxel.
    pub mask: Volume,
    /// The regions split between their seeds.
    pub splits: Vec<Split>,
    /// The pairs of seeds tracked as one component.
    pub joined: Vec<Joined>,
}

/// A component that the denoising filter made of several parts of the unfiltered threshold
/// mask (a septum thinner than the filter).
#[derive(Debug, Clone, PartialEq)]
pub struct Merged {
    /// A voxel of the component.
    pub at: [usize; 3],
    /// Parts of the unfiltered mask it holds (each at least 2% of it).
    pub parts: usize,
}

/// What [`segment_ventricles_split`] made: the mask, the threshold, the splits it made
/// between seeds, and the components the filter merged.
#[derive(Debug, Clone)]
pub struct Segmentation {
    /// The ventricle mask.
    pub mask: Volume,
    /// The threshold used.
    pub threshold: f64,
    /// The regions split between their seeds.
    pub splits: Vec<Split>,
    /// The pairs of seeds found in one ventricle part (no neck between them).
    pub joined: Vec<Joined>,
    /// The components the filter merged from separate parts.
    pub merged: Vec<Merged>,
    /// What the leak test left out, when it ran.
    pub confined: Option<Confined>,
}

/// The voxel `(i, j, k)` of flat index `p`.
fn ijk(dims: [usize; 3], p: usize) -> [usize; 3] {
    [
        p % dims[0],
        (p / dims[0]) % dims[1],
        p / (dims[0] * dims[1]),
    ]
}

/// The flat indices of the neighbours of `p` by `offsets`, inside the grid.
fn neighbours(
    dims: [usize; 3],
    p: usize,
    offsets: &[[isize; 3]],
) -> impl Iterator<Item = usize> + '_ {
    let c = ijk(dims, p);
    offsets.iter().filter_map(move |o| {
        let q: Vec<isize> = (0..3).map(|a| c[a] as isize + o[a]).collect();
        let inside = (0..3).all(|a| q[a] >= 0 && q[a] < dims[a] as isize);
        inside.then(|| q[0] as usize + dims[0] * (q[1] as usize + dims[1] * q[2] as usize))
    })
}

/// A voxel in the watershed's queue (distance to the background, order of arrival, voxel):
/// the highest distance first, and the first to arrive among equals, so that the parts grow
/// evenly over a plateau.
#[derive(PartialEq)]
struct Queued(f64, usize, usize);
impl Eq for Queued {}
impl PartialOrd for Queued {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Queued {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0).then(o.1.cmp(&self.1))
    }
}

/// Two seeds' watershed basins are kept apart only where their pass (the highest place where
/// they meet, as a distance to the background) is below this fraction of the shallower
/// basin's depth (its largest distance to the background).
///
/// Why a ratio and not a dynamic (depth minus pass) in voxels: two seeds in one convex part
/// meet at a pass close to the part's own depth wherever they sit, while two horns joined by a
/// neck meet at the neck's half width; a ratio tells these apart at every size of part (a
/// 1-voxel dynamic is within what partial voxels and noise move the distance of a 20-voxel
/// horn, and more than the whole depth of a collapsing one). At one half the neck is narrower
/// than half the part it joins, the septum a filter bridged (distance 0 on the unfiltered
/// mask's background) is always a neck, and a part whose two seeds the tracking placed a few
/// voxels apart is never cut through its middle.
pub const NECK_RATIO: f64 = 0.5;

/// The components of `mask` holding the seeds; a component with several seeds is split
/// between them by a seeded watershed on the distance to the background (the parts meet at
/// the thinnest neck) where the basins meet at a neck ([`NECK_RATIO`]); basins that meet
/// without one are one part (the cut is only between different parts). The voxels of the
/// higher-numbered part that touch a lower-numbered one are taken out, so that no two parts
/// touch even by a corner. The background of the distance is outside `mask`, and also
/// outside `relief` when given (the unfiltered mask, in which a septum that the filter
/// bridged is still there). A seed outside the grid, or outside the mask, or whose component
/// reaches the image border, is bad input.
pub fn split_by_seeds(
    mask: &Volume,
    conn: Connectivity,
    seeds: &[[usize; 3]],
    relief: Option<&Volume>,
) -> Result<SeedParts> {
    let comps = components(mask, conn);
    let mut label = vec![0u32; mask.len()];
    let mut heap = std::collections::BinaryHeap::new();
    let background: Vec<bool> = match relief {
        Some(r) => mask
            .data
            .iter()
            .zip(&r.data)
            .map(|(&v, &w)| v <= 0.0 || w <= 0.0)
            .collect(),
        None => mask.data.iter().map(|&v| v <= 0.0).collect(),
    };
    let dist = super::distance_transform_edt(&background, mask.dims, mask.spacing);
    let mut by_comp: Vec<Vec<usize>> = vec![Vec::new(); comps.sizes.len() + 1];
    for (n, s) in seeds.iter().enumerate() {
        let p = seed_voxel(mask, &comps, *s)?;
        if label[p] == 0 {
            label[p] = n as u32 + 1;
            by_comp[comps.labels[p] as usize].push(n);
            heap.push(Queued(dist[p], heap.len(), p));
        }
    }
    let pass = flood(
        mask.dims,
        &comps,
        &dist,
        conn.offsets(mask.is_2d()),
        &mut label,
        heap,
    );
    let mut depth = vec![0.0f64; seeds.len() + 1];
    for (&l, &d) in label.iter().zip(&dist) {
        depth[l as usize] = depth[l as usize].max(d);
    }
    let groups = Groups::of(&pass, &depth);
    let part: Vec<u32> = label.iter().map(|&l| groups.root[l as usize]).collect();
    let (out, removed) = cut_between(mask, &comps, seeds, &part);
    // Fragments the cut left without a seed are not ventricles.
    let out = select_seeded(&out, &components(&out, conn), seeds)?;
    let splits = (1..by_comp.len())
        .filter_map(|c| groups.split_of(&by_comp[c], seeds, mask.dims, removed[c]))
        .collect();
    let joined = groups
        .joins
        .iter()
        .map(|&(a, b, level, centre)| Joined {
            seeds: [seeds[a as usize - 1], seeds[b as usize - 1]],
            narrowest: 2.0 * level,
            centres: 2.0 * centre,
        })
        .collect();
    Ok(SeedParts {
        mask: out,
        splits,
        joined,
    })
}

/// The flat index of a seed voxel; bad input when it is outside the grid or the mask, or its
/// component reaches the image border.
fn seed_voxel(mask: &Volume, comps: &Components, s: [usize; 3]) -> Result<usize> {
    if s[0] >= mask.dims[0] || s[1] >= mask.dims[1] || s[2] >= mask.dims[2] {
        let e = ImageError::SeedOutside {
            seed: s,
            dims: mask.dims,
        };
        return Err(e.into());
    }
    let p = mask.index(s[0], s[1], s[2]);
    let l = comps.labels[p];
    if l == 0 {
        return Err(ImageError::SeedNotInside { seed: s }.into());
    }
    if comps.touches_border[l as usize - 1] {
        return Err(ImageError::SeedTouchesBorder { seed: s }.into());
    }
    Ok(p)
}

/// The mask without the voxels of each part (`part`, 0 outside) that touch, by a face, an
/// edge or a corner, a lower-numbered part (seeds are kept), and the voxels taken out per
/// component of `comps`.
fn cut_between(
    mask: &Volume,
    comps: &Components,
    seeds: &[[usize; 3]],
    part: &[u32],
) -> (Volume, Vec<usize>) {
    let mut is_seed = vec![false; mask.len()];
    seeds
        .iter()
        .for_each(|s| is_seed[mask.index(s[0], s[1], s[2])] = true);
    let full = Connectivity::Full.offsets(mask.is_2d());
    let cut: Vec<usize> = (0..mask.len())
        .filter(|&p| part[p] != 0 && !is_seed[p])
        .filter(|&p| neighbours(mask.dims, p, &full).any(|q| part[q] != 0 && part[q] < part[p]))
        .collect();
    let mut removed = vec![0usize; comps.sizes.len() + 1];
    let mut keep: Vec<bool> = part.iter().map(|&l| l != 0).collect();
    for &p in &cut {
        removed[comps.labels[p] as usize] += 1;
        keep[p] = false;
    }
    let out = mask.with_data(keep.iter().map(|&k| f32::from(u8::from(k))).collect());
    (out, removed)
}

/// The passes of a seeded watershed: per pair of basins `(a, b)`, `a < b`, that meet, the
/// highest place where they do (distance, voxel).
type Passes = std::collections::BTreeMap<(u32, u32), (f64, usize)>;

/// The seeds' basins grouped into ventricle parts: basins taken pair by pair from the highest
/// pass down, and joined when the pass is at least [`NECK_RATIO`] of the shallower group's
/// depth (a group's depth is its deepest basin's).
struct Groups {
    /// Per basin label (index 0 for outside): the label of its group's first basin.
    root: Vec<u32>,
    /// The pairs joined: basins, pass level, the shallower group's depth.
    joins: Vec<(u32, u32, f64, f64)>,
    /// The pairs kept apart: basins, pass level, pass voxel, the shallower group's depth.
    cuts: Vec<(u32, u32, f64, usize, f64)>,
}

impl Groups {
    fn of(pass: &Passes, depth: &[f64]) -> Self {
        let mut parent: Vec<u32> = (0..depth.len() as u32).collect();
        let mut deepest = depth.to_vec();
        let find = |parent: &[u32], mut a: u32| {
            while parent[a as usize] != a {
                a = parent[a as usize];
            }
            a
        };
        let mut order: Vec<((u32, u32), (f64, usize))> =
            pass.iter().map(|(&k, &v)| (k, v)).collect();
        order.sort_by(|x, y| y.1 .0.total_cmp(&x.1 .0).then(x.0.cmp(&y.0)));
        let (mut joins, mut cuts) = (Vec::new(), Vec::new());
        for ((a, b), (level, at)) in order {
            let (ra, rb) = (find(&parent, a), find(&parent, b));
            if ra == rb {
                continue;
            }
            let centre = deepest[ra as usize].min(deepest[rb as usize]);
            if level >= NECK_RATIO * centre {
                let (lo, hi) = (ra.min(rb), ra.max(rb));
                parent[hi as usize] = lo;
                deepest[lo as usize] = deepest[ra as usize].max(deepest[rb as usize]);
                joins.push((a, b, level, centre));
            } else {
                cuts.push((a, b, level, at, centre));
            }
        }
        let root = (0..depth.len() as u32).map(|l| find(&parent, l)).collect();
        // A pair cut before its basins were joined through a third is not a cut.
        let cuts = cuts
            .into_iter()
            .filter(|c| find(&parent, c.0) != find(&parent, c.1))
            .collect();
        Groups { root, joins, cuts }
    }

    /// The split of the component holding the seeds `members` (by index), when they fall in
    /// several groups: at its highest pass between different groups.
    fn split_of(
        &self,
        members: &[usize],
        seeds: &[[usize; 3]],
        dims: [usize; 3],
        removed: usize,
    ) -> Option<Split> {
        let labels: Vec<u32> = members.iter().map(|&n| n as u32 + 1).collect();
        let best = self
            .cuts
            .iter()
            .filter(|c| labels.contains(&c.0))
            .max_by(|x, y| x.2.total_cmp(&y.2))?;
        Some(Split {
            seeds: members.iter().map(|&n| seeds[n]).collect(),
            neck: 2.0 * best.2,
            centres: 2.0 * best.4,
            at: ijk(dims, best.3),
            removed,
        })
    }
}

/// The seeded watershed: floods `label` from the queued seeds within their components,
/// highest distance first. Returns the passes between the basins that meet.
fn flood(
    dims: [usize; 3],
    comps: &Components,
    dist: &[f64],
    offsets: Vec<[isize; 3]>,
    label: &mut [u32],
    mut heap: std::collections::BinaryHeap<Queued>,
) -> Passes {
    let mut pass = Passes::new();
    let mut arrived = heap.len();
    while let Some(Queued(d, _, p)) = heap.pop() {
        for q in neighbours(dims, p, &offsets) {
            if comps.labels[q] == 0 {
                continue;
            }
            if label[q] == 0 {
                label[q] = label[p];
                arrived += 1;
                heap.push(Queued(dist[q], arrived, q));
            } else if label[q] != label[p] {
                let key = (label[p].min(label[q]), label[p].max(label[q]));
                let level = d.min(dist[q]);
                let e = pass.entry(key).or_insert((level, p));
                if level > e.0 {
                    *e = (level, p);
                }
            }
        }
    }
    pass
}

/// The components of `out` that hold several parts (each at least 2% of the component, and 4
/// voxels) of the mask `raw`.
fn merged_parts(out: &Volume, raw: &Volume, conn: Connectivity) -> Vec<Merged> {
    let (a, b) = (components(out, conn), components(raw, conn));
    let mut overlap: std::collections::BTreeMap<(u32, u32), usize> = Default::default();
    for (&la, &lb) in a.labels.iter().zip(&b.labels) {
        if la != 0 && lb != 0 {
            *overlap.entry((la, lb)).or_default() += 1;
        }
    }
    let mut parts = vec![0usize; a.sizes.len() + 1];
    for (&(la, _), &n) in &overlap {
        if n >= 4 && n * 50 >= a.sizes[la as usize - 1] {
            parts[la as usize] += 1;
        }
    }
    (1..parts.len())
        .filter(|&l| parts[l] > 1)
        .map(|l| {
            let p = a.labels.iter().position(|&x| x == l as u32).unwrap_or(0);
            Merged {
                at: ijk(out.dims, p),
                parts: parts[l],
            }
        })
        .collect()
}

/// [`segment_ventricles`] with the seeds as components: two seeds in one connected region
/// split it along its thinnest neck where there is one, else they are one component
/// ([`split_by_seeds`]), and a seeded component that reaches
/// the image border is refused. Also says which components the filter merged from separate
/// parts of the unfiltered threshold mask.
pub fn segment_ventricles_split(vol: &Volume, p: &SegmentParams) -> Result<Segmentation> {
    segment_filtered(vol, &denoised(vol, p)?, p, None)
}

/// `vol` through the mean filter of `p` (itself when there is none): the first half of
/// [`segment_ventricles_split`], apart so that a caller can time it.
pub fn denoised(vol: &Volume, p: &SegmentParams) -> Result<Volume> {
    match p.filter {
        Some(k) if k != 1 => mean_filter(vol, k),
        _ => Ok(vol.clone()),
    }
}

/// The leak test of a seeded segmentation and the brain mask that confines it.
#[derive(Debug, Clone, Copy)]
pub struct Confinement<'a> {
    /// The test's settings.
    pub test: &'a LeakTest,
    /// The brain mask (eroded by the test before use), when there is one.
    pub brain: Option<&'a Volume>,
}

/// The threshold mask a seeded segmentation starts from (the filtered mask with the
/// unfiltered rim), its threshold, and the unfiltered mask when there is a filter.
pub fn seeded_candidate(
    vol: &Volume,
    filtered: &Volume,
    p: &SegmentParams,
) -> Result<(Volume, f64, Option<Volume>)> {
    let t = match p.threshold {
        Some(t) => t,
        None => otsu(filtered)?,
    };
    let mut m = threshold(filtered, t, p.side)?;
    let raw = match p.filter {
        Some(k) if k > 1 => threshold(vol, t, p.side).ok(),
        _ => None,
    };
    if let (Some(k), Some(raw)) = (p.filter, raw.as_ref()) {
        m = unfiltered_rim(&m, raw, k / 2)?;
    }
    Ok((m, t, raw))
}

/// [`segment_ventricles_split`] of `vol` given its `filtered` image ([`denoised`]), with the
/// seeded region grown under the leak test of `leak` when given ([`confine`]).
pub fn segment_filtered(
    vol: &Volume,
    filtered: &Volume,
    p: &SegmentParams,
    leak: Option<Confinement<'_>>,
) -> Result<Segmentation> {
    if p.seeds.is_empty() {
        let t = match p.threshold {
            Some(t) => t,
            None => otsu(filtered)?,
        };
        let m = threshold(filtered, t, p.side)?;
        let mask = select_largest_inner(&m, &components(&m, p.connectivity), p.keep.max(1))?;
        let merged = merged_by_filter(vol, &mask, t, p);
        return Ok(Segmentation {
            mask,
            threshold: t,
            splits: Vec::new(),
            joined: Vec::new(),
            merged,
            confined: None,
        });
    }
    let (mut m, t, raw) = seeded_candidate(vol, filtered, p)?;
    let confined = match leak.filter(|c| c.test.enabled) {
        Some(c) => {
            let r = confine(&m, &p.seeds, p.connectivity, c.test, c.brain)?;
            m = r.mask.clone();
            Some(r)
        }
        None => None,
    };
    let parts = split_by_seeds(&m, p.connectivity, &p.seeds, raw.as_ref())?;
    let merged = merged_by_filter(vol, &parts.mask, t, p);
    Ok(Segmentation {
        mask: parts.mask,
        threshold: t,
        splits: parts.splits,
        joined: parts.joined,
        merged,
        confined,
    })
}

/// The filtered threshold mask `filtered` with its rim, the voxels within `r` of its
/// boundary (the filter's half width), taken from the unfiltered mask `raw`: the filter keeps
/// the noise out of the inside and decides what its core joins (a septum it bridged is still
/// bridged there, for [`split_by_seeds`] to cut), but at the rim it moves the boundary, and
/// most at a horn's tip, which a mean filter rounds off by up to `r` voxels.
fn unfiltered_rim(filtered: &Volume, raw: &Volume, r: usize) -> Result<Volume> {
    if r == 0 {
        return Ok(filtered.clone());
    }
    let core = erode(filtered, r)?;
    let reach = dilate(filtered, r)?;
    let data = (core.data.iter().zip(&reach.data).zip(&raw.data))
        .map(|((&c, &n), &w)| f32::from(u8::from(c > 0.0 || (n > 0.0 && w > 0.0))))
        .collect();
    Ok(filtered.with_data(data))
}

/// The components of `mask` that the filter of `p` merged from parts of the unfiltered mask.
fn merged_by_filter(vol: &Volume, mask: &Volume, t: f64, p: &SegmentParams) -> Vec<Merged> {
    match (p.filter, threshold(vol, t, p.side)) {
        (Some(k), Ok(raw)) if k > 1 => merged_parts(mask, &raw, p.connectivity),
        _ => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2D image: bright disc (brain) of radius 20 on dark air, with two dark holes (ventricles).
    fn head() -> Volume {
        let mut v = Volume::filled([64, 64, 1], 5.0);
        for y in 0..64 {
            for x in 0..64 {
                let (fx, fy) = (x as f64 - 32.0, y as f64 - 32.0);
                let i = v.index(x, y, 0);
                if fx * fx + fy * fy < 400.0 {
                    v.data[i] = 100.0;
                }
                if (fx + 6.0).powi(2) + fy * fy < 16.0 || (fx - 7.0).powi(2) + fy * fy < 9.0 {
                    v.data[i] = 10.0;
                }
            }
        }
        v
    }

    #[test]
    fn threshold_refuses_out_of_range_empty_and_full() {
        let v = head();
        assert!(threshold(&v, 500.0, Side::Below).is_err());
        assert!(threshold(&v, -1.0, Side::Below).is_err());
        // t = max with Below is the whole image.
        assert!(threshold(&v, 100.0, Side::Below).is_err());
        assert!(threshold(&v, 100.0, Side::Above).is_err());
        let m = threshold(&v, 20.0, Side::Below).unwrap();
        let n = m.data.iter().filter(|&&x| x > 0.0).count();
        let dark = v.data.iter().filter(|&&x| x <= 20.0).count();
        assert_eq!(n, dark);
    }

    #[test]
    fn otsu_splits_two_levels_between_them() {
        let v = head();
        let t = otsu(&v).unwrap();
        assert!(t > 10.0 && t < 100.0, "{t}");
        assert!(otsu(&Volume::filled([3, 3, 1], 1.0)).is_err());
    }

    #[test]
    fn components_count_by_connectivity_and_border() {
        // Two diagonal voxels: one component with 8-connectivity, two with 4.
        let mut m = Volume::filled([4, 4, 1], 0.0);
        m.set(1, 1, 0, 1.0);
        m.set(2, 2, 0, 1.0);
        m.set(3, 0, 0, 1.0);
        let f = components(&m, Connectivity::Face);
        assert_eq!(f.sizes, vec![1, 1, 1]);
        assert_eq!(f.touches_border, vec![true, false, false]);
        let g = components(&m, Connectivity::Full);
        assert_eq!(g.sizes.len(), 2);
        // 3D: 6 vs 26.
        let mut c = Volume::filled([3, 3, 3], 0.0);
        c.set(0, 0, 0, 1.0);
        c.set(1, 1, 1, 1.0);
        assert_eq!(components(&c, Connectivity::Face).sizes.len(), 2);
        assert_eq!(components(&c, Connectivity::Full).sizes, vec![2]);
        assert!(Connectivity::from_count(6, true).is_err());
        assert_eq!(
            Connectivity::from_count(26, false).unwrap(),
            Connectivity::Full
        );
    }

    #[test]
    fn ventricles_by_seed_or_largest_inner_component() {
        let v = head();
        let p = SegmentParams {
            threshold: Some(50.0),
            ..Default::default()
        };
        // The air touches the border and is dropped; the larger ventricle (radius 4) is kept.
        let (m, _) = segment_ventricles(&v, &p).unwrap();
        assert_eq!(m.get(26, 32, 0), 1.0);
        assert_eq!(m.get(39, 32, 0), 0.0);
        assert_eq!(m.get(0, 0, 0), 0.0);
        let two = SegmentParams {
            keep: 2,
            ..p.clone()
        };
        let (m2, _) = segment_ventricles(&v, &two).unwrap();
        assert_eq!(m2.get(39, 32, 0), 1.0);
        let seeded = SegmentParams {
            seeds: vec![[39, 32, 0]],
            ..p.clone()
        };
        let (ms, _) = segment_ventricles(&v, &seeded).unwrap();
        assert_eq!((ms.get(39, 32, 0), ms.get(26, 32, 0)), (1.0, 0.0));
        let bad = SegmentParams {
            seeds: vec![[32, 20, 0]],
            ..p.clone()
        };
        assert!(segment_ventricles(&v, &bad).is_err());
        let outside = SegmentParams {
            seeds: vec![[64, 0, 0]],
            ..p
        };
        assert!(segment_ventricles(&v, &outside).is_err());
    }

    #[test]
    fn brain_mask_fills_the_ventricles_and_measures_the_disc() {
        let mut v = head();
        v.spacing = [0.5, 0.5, 1.0];
        let b = brain_mask(&v, 50.0, Side::Above, Some(1)).unwrap();
        let inside_disc = head().data.iter().filter(|&&x| x != 5.0).count();
        assert_eq!(b.data.iter().filter(|&&x| x > 0.0).count(), inside_disc);
        assert!((mask_measure(&b) - inside_disc as f64 * 0.25).abs() < 1e-9);
        // The disc of radius 20 voxels = 10 mm: area close to pi r^2.
        let area = std::f64::consts::PI * 100.0;
        assert!((mask_measure(&b) - area).abs() / area < 0.03);
    }

    /// Two discs of radius 8 joined by a bar `w` voxels thick.
    fn dumbbell(w: usize) -> Volume {
        let mut m = Volume::filled([48, 32, 1], 0.0);
        for j in 0..32 {
            for i in 0..48 {
                let d = |cx: f64| ((i as f64 - cx).powi(2) + (j as f64 - 16.0).powi(2)).sqrt();
                let bar = (14..34).contains(&i) && j >= 16 - w / 2 && j < 16 - w / 2 + w;
                m.set(
                    i,
                    j,
                    0,
                    f32::from(u8::from(d(12.0) < 8.0 || d(36.0) < 8.0 || bar)),
                );
            }
        }
        m
    }

    #[test]
    fn two_seeds_in_one_region_split_it_at_the_neck() {
        let m = dumbbell(3);
        assert_eq!(components(&m, Connectivity::Face).sizes.len(), 1);
        let r = split_by_seeds(&m, Connectivity::Face, &[[12, 16, 0], [36, 16, 0]], None).unwrap();
        let (out, splits) = (r.mask, r.splits);
        assert!(r.joined.is_empty());
        let c = components(&out, Connectivity::Full);
        assert_eq!(c.sizes.len(), 2, "the parts still touch");
        assert_eq!(splits.len(), 1);
        // The neck is the bar (3 voxels thick), met between the discs.
        let s = &splits[0];
        assert!(s.neck >= 2.0 && s.neck <= 4.0, "{}", s.neck);
        assert!((18..=30).contains(&s.at[0]), "{:?}", s.at);
        assert!(s.removed >= 3 && s.removed <= 9, "{}", s.removed);
        assert!((s.centres - 16.0).abs() < 1e-9, "{}", s.centres);
        // Each part is one disc and about half the bar.
        assert!(c.sizes[0].abs_diff(c.sizes[1]) <= 12, "{:?}", c.sizes);
        // One seed: the region is kept whole.
        let one = split_by_seeds(&m, Connectivity::Face, &[[12, 16, 0]], None).unwrap();
        assert!(one.splits.is_empty() && one.joined.is_empty());
        assert_eq!(one.mask.data, m.data);
        // A seed in the background, or in a region that reaches the border, is refused.
        assert!(split_by_seeds(&m, Connectivity::Face, &[[1, 1, 0]], None).is_err());
        let mut b = m.clone();
        b.set(0, 16, 0, 1.0);
        (1..6).for_each(|i| b.set(i, 16, 0, 1.0));
        let e = split_by_seeds(&b, Connectivity::Face, &[[12, 16, 0]], None).unwrap_err();
        assert!(e.to_string().contains("border"), "{e}");
    }

    #[test]
    fn a_neck_is_narrower_than_half_the_shallower_part() {
        // Discs of depth 8: a bar 5 thick passes at 3 (3/8 < 1/2): split; a bar 9 thick passes
        // at 5 (5/8 >= 1/2): one part, said, and the mask kept whole.
        let seeds = [[12, 16, 0], [36, 16, 0]];
        let thin = split_by_seeds(&dumbbell(5), Connectivity::Face, &seeds, None).unwrap();
        assert_eq!(thin.splits.len(), 1);
        assert!(
            (thin.splits[0].neck - 6.0).abs() < 1e-9,
            "{:?}",
            thin.splits
        );
        assert!(thin.joined.is_empty());
        assert_eq!(components(&thin.mask, Connectivity::Full).sizes.len(), 2);
        let m = dumbbell(9);
        let wide = split_by_seeds(&m, Connectivity::Face, &seeds, None).unwrap();
        assert!(wide.splits.is_empty(), "{:?}", wide.splits);
        assert_eq!(wide.mask.data, m.data);
        assert_eq!(wide.joined.len(), 1);
        let j = &wide.joined[0];
        assert_eq!(j.seeds, seeds);
        assert!((j.narrowest - 10.0).abs() < 1e-9, "{j:?}");
        assert!((j.centres - 16.0).abs() < 1e-9, "{j:?}");
    }

    /// A disc of radius `r` centred at `(cx, cy)` drawn into `m`.
    fn disc(m: &mut Volume, cx: f64, cy: f64, r: f64) {
        for j in 0..m.dims[1] {
            for i in 0..m.dims[0] {
                if (i as f64 - cx).powi(2) + (j as f64 - cy).powi(2) < r * r {
                    m.set(i, j, 0, 1.0);
                }
            }
        }
    }

    #[test]
    fn two_seeds_near_each_other_in_one_disc_are_one_part() {
        let mut m = Volume::filled([40, 40, 1], 0.0);
        disc(&mut m, 20.0, 20.0, 10.0);
        // A voxel apart at the centre, and far apart off the centre: never cut.
        for seeds in [[[20, 20, 0], [21, 19, 0]], [[14, 20, 0], [26, 20, 0]]] {
            let r = split_by_seeds(&m, Connectivity::Face, &seeds, None).unwrap();
            assert!(r.splits.is_empty(), "{seeds:?}: {:?}", r.splits);
            assert_eq!(r.mask.data, m.data, "{seeds:?}");
            assert_eq!(r.joined.len(), 1);
            let j = &r.joined[0];
            assert!(j.narrowest >= NECK_RATIO * j.centres, "{j:?}");
            assert!(j.centres <= 20.0, "{j:?}");
        }
        // A third seed across a thin neck: the two in the disc are one part, the third its
        // own, and the cut is only between them (at the neck, not through the disc).
        let mut big = Volume::filled([56, 40, 1], 0.0);
        disc(&mut big, 20.0, 20.0, 10.0);
        disc(&mut big, 43.0, 20.0, 8.0);
        for (i, j) in (28..38).flat_map(|i| (19..22).map(move |j| (i, j))) {
            big.set(i, j, 0, 1.0);
        }
        let seeds = [[20, 20, 0], [21, 19, 0], [43, 20, 0]];
        let r = split_by_seeds(&big, Connectivity::Face, &seeds, None).unwrap();
        assert_eq!(r.joined.len(), 1, "{:?}", r.joined);
        assert_eq!(r.joined[0].seeds, [seeds[0], seeds[1]]);
        assert_eq!(r.splits.len(), 1);
        assert_eq!(r.splits[0].seeds.len(), 3);
        assert!((29..=36).contains(&r.splits[0].at[0]), "{:?}", r.splits[0]);
        let c = components(&r.mask, Connectivity::Full);
        assert_eq!(c.sizes.len(), 2);
        let l = |v: [usize; 3]| c.labels[big.index(v[0], v[1], v[2])];
        assert_eq!(l(seeds[0]), l(seeds[1]));
        assert_ne!(l(seeds[0]), l(seeds[2]));
        // The disc is whole but for its rim at the neck.
        for (i, j) in (0..40).flat_map(|i| (0..40).map(move |j| (i, j))) {
            if (i as f64 - 20.0).powi(2) + (j as f64 - 20.0).powi(2) < 81.0 {
                assert_eq!(r.mask.get(i, j, 0), 1.0, "({i},{j})");
            }
        }
    }

    #[test]
    fn a_filter_that_bridges_a_septum_is_said() {
        // Two bars one voxel apart: a 3x3 mean filter merges them at this threshold.
        let mut v = Volume::filled([24, 20, 1], 100.0);
        for j in 4..16 {
            for i in (4..10).chain(11..17) {
                v.set(i, j, 0, 0.0);
            }
        }
        let p = SegmentParams {
            filter: Some(3),
            threshold: Some(50.0),
            ..SegmentParams::default()
        };
        let s = segment_ventricles_split(&v, &p).unwrap();
        assert_eq!(s.merged.len(), 1);
        assert_eq!(s.merged[0].parts, 2);
        // Seeds in both bars split them again.
        let seeded = SegmentParams {
            seeds: vec![[6, 10, 0], [14, 10, 0]],
            ..p
        };
        let s = segment_ventricles_split(&v, &seeded).unwrap();
        assert_eq!(s.splits.len(), 1);
        assert!(s.joined.is_empty());
        assert!(s.merged.is_empty());
        let c = components(&s.mask, Connectivity::Full);
        assert_eq!(c.sizes.len(), 2);
        // Along the septum: its width on the unfiltered mask is nothing, and each part holds
        // one bar whole but for the column next to the septum (the cut is there, one voxel).
        let split = &s.splits[0];
        assert!(split.neck < 1e-9 && split.centres >= 4.0, "{split:?}");
        assert!((9..=11).contains(&split.at[0]), "{split:?}");
        for (bar, seed) in [(4..9, [6, 10, 0]), (12..17, [14, 10, 0])] {
            let l = c.labels[v.index(seed[0], seed[1], 0)];
            for (i, j) in bar.clone().flat_map(|i| (5..15).map(move |j| (i, j))) {
                assert_eq!(c.labels[v.index(i, j, 0)], l, "({i},{j})");
            }
        }
    }

    #[test]
    fn the_rim_is_the_unfiltered_threshold_and_the_inside_the_filtered_one() {
        // A dark wedge whose tip a 3x3 mean filter rounds off, with a bright noise voxel deep
        // inside it.
        let mut v = Volume::filled([32, 32, 1], 100.0);
        for j in 4..26usize {
            let w = (j - 4) / 2;
            (16 - w..=16 + w).for_each(|i| v.set(i, j, 0, 0.0));
        }
        let raw = threshold(&v, 50.0, Side::Below).unwrap();
        v.set(16, 20, 0, 100.0);
        let p = SegmentParams {
            filter: Some(3),
            threshold: Some(50.0),
            seeds: vec![[16, 16, 0]],
            ..SegmentParams::default()
        };
        let filtered = threshold(&mean_filter(&v, 3).unwrap(), 50.0, Side::Below).unwrap();
        let lost = |m: &Volume| (0..m.len()).filter(|&i| raw.data[i] > m.data[i]).count();
        assert!(lost(&filtered) >= 3, "{}", lost(&filtered));
        let s = segment_ventricles_split(&v, &p).unwrap();
        // The tip is back, and the noise voxel is no hole.
        assert_eq!(s.mask.data, raw.data);
    }

    #[test]
    fn closing_bridges_a_one_voxel_gap() {
        let mut m = Volume::filled([9, 5, 1], 0.0);
        for x in 1..8 {
            if x != 4 {
                let i = m.index(x, 2, 0);
                m.data[i] = 1.0;
            }
        }
        let c = close(&m, 1).unwrap();
        assert_eq!(c.get(4, 2, 0), 1.0);
        assert_eq!(c.get(4, 0, 0), 0.0);
        assert_eq!(erode(&m, 1).unwrap().data.iter().sum::<f32>(), 0.0);
    }
}
