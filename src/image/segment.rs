//! Segmentation (step 4 of Algorithm 1): thresholding at a given value or Otsu's, connected
//! components, selection of the ventricles (by seeds, or the largest components that do not
//! touch the image border), a brain mask, and areas/volumes.
//!
//! A mask is a [`Volume`] of the image's geometry whose values are 1 inside and 0 outside.

use super::filter::mean_filter;
use super::ImageError;
use super::Volume;
use crate::Result;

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
