//! A series of scans with known truth, from one image and its ventricle mask: the yardstick of
//! the accuracy tests.
//!
//! # Model
//! Let `phi` be the (slightly smoothed) signed distance of the given ventricle mask (mm,
//! negative inside) and `n = grad phi / |grad phi|` its outward normal. At each time the
//! ventricles are offset along `n` by a smooth amount `a(x)` (mm):
//! - time 0, pre-treatment: enlarged, `a = E` (`enlarge`);
//! - period 1, asymmetric change where a shunt would be: `a = E (0.7 - 0.6 g(x))`, with `g` a
//!   Gaussian bump (sigma = half the ventricles' extent along grid axis 0) centred at the shunt
//!   point, so the ventricles shrink most near the shunt;
//! - period 2, near normal: `a = 0.15 E`;
//! - period 3: `a = 0.1 E`, and the brain boundary grows outward by `G` (`brain_growth`, mm), as
//!   in the paper's Fig. 14.
//!
//! With `times` scans, scan `t` sits at `u = 3 t / (times - 1)` on this key-frame schedule
//! (linear in between). The true ventricle mask is `{phi < a} ∩ brain`; the true brain mask is
//! `{psi < b}` with `psi` the brain's signed distance and `b` the growth at that time.
//!
//! The image: inside the true ventricles, the mean intensity of the given ventricles (CSF);
//! outside, the given image pulled back along the displacement `d(x) = a(x) h(phi(x)) n(x)`,
//! `h = 1` for `phi <= a`, falling linearly to 0 at `phi = R = max(4E, 10 mm)` (the tissue
//! around the ventricles is pushed outward, far tissue is unchanged): value at `x` = the given
//! image at `x - d(x)`. Where the brain grows, the mean intensity of the outer 2 mm of the
//! brain. `d` (world mm) is written as the true displacement field of each time, relative to
//! the given image.
//!
//! On top of this schedule, the changes of real follow-ups (see [`events`]): a shrink past
//! the given ventricles (`shrink`), a part that collapses (`collapse`), a septum that opens
//! (`septa`). They only lower `a`, so the truth is always `{phi < a}`.
//!
//! # Partial volume
//! The true ventricles are rendered with their sub-voxel coverage `c` (each voxel sampled on a
//! `supersample`^D sub-grid of `phi - a`, `phi` interpolated between voxels):
//! the image is `c CSF + (1 - c) T(x - d)`. Near the ventricles the pushed tissue `T` is one
//! level, the median of the given image in a shell 4..6 mm outside the given ventricles (the
//! template's own dark rim is replaced by it within 2 mm, blended back to the image by 4 mm),
//! so the noise-free image crosses halfway between CSF and that tissue level where the true
//! boundary `phi = a` is. The true mask is `c >= 1/2`; the true area or volume is the sum of
//! `c`. `supersample = 1` renders the binary mask of the voxel centres and keeps the given
//! image's rim (the series of earlier versions).
//!
//! Optionally each later scan is moved rigidly (a random rotation up to `rigid_deg` about the
//! grid centre and a shift up to `rigid_mm` per axis, in the image plane in 2D), and noise is
//! added: Gaussian (CT-like) or Rician (MR-like, magnitude of a complex Gaussian) with standard
//! deviation `sigma`. Everything random comes from ChaCha8 seeded with `seed`: the same
//! parameters give the same series.

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use rand::{Rng, SeedableRng};

use super::distance::signed_distance_values;
use super::filter::mean_filter;
use super::register::Transform;
use super::segment::mask_measure;
use super::ImageError;
use super::Volume;
use crate::Result;

mod coverage;
mod events;
mod slab;

use events::Events;

/// Noise added to the phantom images.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Noise {
    /// No noise.
    #[default]
    None,
    /// Additive Gaussian noise of this standard deviation (CT-like).
    Ct(f64),
    /// Rician noise: `|I + n1 + i n2|` with Gaussian `n1`, `n2` of this deviation (MR-like).
    Mr(f64),
}

/// Parameters of [`phantom`]; see the module notes for the model.
#[derive(Debug, Clone)]
pub struct PhantomParams {
    /// Number of scans (at least 3).
    pub times: usize,
    /// Pre-treatment enlargement `E` of the ventricles along their normal (mm).
    pub enlarge: f64,
    /// Outward growth `G` of the brain boundary in the last period (mm).
    pub brain_growth: f64,
    /// Shunt point as a voxel index; `None`: the ventricle voxel with the largest `i`.
    pub shunt: Option<[usize; 3]>,
    /// Largest rotation of the rigid motion between scans (degrees); 0 for none.
    pub rigid_deg: f64,
    /// Largest shift per axis of the rigid motion between scans (mm); 0 for none.
    pub rigid_mm: f64,
    /// Noise model.
    pub noise: Noise,
    /// Seed of the random generator.
    pub seed: u64,
    /// Shrink `S` of the ventricles past the given ones by the last key frame (mm).
    pub shrink: f64,
    /// Points (voxel) in the parts of the given ventricles that collapse.
    pub collapse: Vec<[usize; 3]>,
    /// Points (voxel) where a septum opens between two parts.
    pub septa: Vec<[usize; 3]>,
    /// Deviation of the septum's opening bump (mm).
    pub septum_radius: f64,
    /// Sub-samples per voxel axis of the partial volume; 1 for binary rims.
    pub supersample: usize,
    /// Slices of the given grid averaged into one scan slice (thick slices along the third
    /// axis, partial volume across each); 1 for the given grid.
    pub slab: usize,
}

impl Default for PhantomParams {
    fn default() -> Self {
        PhantomParams {
            times: 4,
            enlarge: 3.0,
            brain_growth: 2.0,
            shunt: None,
            rigid_deg: 0.0,
            rigid_mm: 0.0,
            noise: Noise::None,
            seed: 1,
            shrink: 0.0,
            collapse: Vec::new(),
            septa: Vec::new(),
            septum_radius: 2.0,
            supersample: 8,
            slab: 1,
        }
    }
}

/// One scan of the phantom series with its truth.
#[derive(Debug, Clone)]
pub struct PhantomScan {
    /// The image (noisy, moved).
    pub image: Volume,
    /// True ventricle mask (0/1), in the scan's (moved) frame: coverage at least 1/2.
    pub ventricles: Volume,
    /// Fraction of each voxel inside the true ventricles (partial volume).
    pub coverage: Volume,
    /// True brain mask (0/1), in the scan's frame.
    pub brain: Volume,
    /// True displacement (world mm, 3 per voxel) from the given image to this scan's anatomy,
    /// before the rigid motion, resampled into the scan's frame and rotated with it.
    pub displacement: Vec<f32>,
    /// Key-frame parameter `u` in `[0, 3]`.
    pub u: f64,
    /// The rigid motion from the first scan's frame to this scan's.
    pub rigid: Transform,
    /// Area (2D, mm^2) or volume (3D, mm^3) of the true ventricle mask.
    pub ventricle_measure: f64,
    /// True ventricle area or volume from the coverage (the sum of the partial volume).
    pub ventricle_coverage: f64,
    /// The CSF level of the image (inside the ventricles).
    pub csf: f32,
    /// The tissue level around the ventricles (the rim's outer value).
    pub tissue: f32,
    /// True brain area or volume.
    pub brain_measure: f64,
}

pub(super) fn lerp_keys(keys: &[f64; 4], u: f64) -> f64 {
    let u = u.clamp(0.0, 3.0);
    let i = (u.floor() as usize).min(2);
    let f = u - i as f64;
    keys[i] * (1.0 - f) + keys[i + 1] * f
}

/// Builds the phantom series from an image, its ventricle mask and its brain mask (values > 0
/// inside; same grid as the image).
pub fn phantom(
    image: &Volume,
    ventricles: &Volume,
    brain: &Volume,
    p: &PhantomParams,
) -> Result<Vec<PhantomScan>> {
    check_inputs(image, ventricles, brain, p)?;
    let model = Model::new(image, ventricles, brain, p)?;
    let (lo, hi) = image
        .data
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let dims = image.dims;
    let centre = image.world([
        (dims[0] - 1) as f64 / 2.0,
        (dims[1] - 1) as f64 / 2.0,
        (dims[2] - 1) as f64 / 2.0,
    ]);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(p.seed);
    let mut scans = Vec::with_capacity(p.times);
    for t in 0..p.times {
        let u = 3.0 * t as f64 / (p.times - 1) as f64;
        let growth = lerp_keys(&[0.0, 0.0, 0.0, p.brain_growth], u);
        let mut a = model.anatomy(image, u, growth);
        let rigid = if t > 0 && (p.rigid_deg > 0.0 || p.rigid_mm > 0.0) {
            random_rigid(&mut rng, p, image, centre)
        } else {
            Transform::identity(centre)
        };
        if rigid.matrix != Matrix3::identity() || rigid.translation != Vector3::zeros() {
            a.move_rigidly(&rigid);
        }
        if p.slab > 1 {
            a.thicken(p.slab);
        }
        add_noise(&mut a.image.data, p.noise, &mut rng);
        // Keep the given image's intensity range (an 8-bit input stays 8-bit).
        for v in a.image.data.iter_mut() {
            *v = v.clamp(lo, hi);
        }
        let ventricle_measure = mask_measure(&a.ventricles);
        let brain_measure = mask_measure(&a.brain);
        let ventricle_coverage =
            a.coverage.data.iter().map(|&c| c as f64).sum::<f64>() * a.coverage.voxel_measure();
        scans.push(PhantomScan {
            image: a.image,
            ventricles: a.ventricles,
            coverage: a.coverage,
            ventricle_coverage,
            csf: model.csf,
            tissue: model.level,
            brain: a.brain,
            displacement: a.displacement,
            u,
            rigid,
            ventricle_measure,
            brain_measure,
        });
    }
    Ok(scans)
}

/// The masks must be on the image's grid and neither empty nor the whole image; at least 3
/// times; finite sizes.
fn check_inputs(
    image: &Volume,
    ventricles: &Volume,
    brain: &Volume,
    p: &PhantomParams,
) -> Result<()> {
    for (what, m) in [("ventricle mask", ventricles), ("brain mask", brain)] {
        if m.dims != image.dims {
            return Err(ImageError::PhantomMaskSize {
                what: what.to_string(),
                dims: m.dims,
                image_dims: image.dims,
            }
            .into());
        }
        let n = m.data.iter().filter(|&&v| v > 0.0).count();
        if n == 0 || n == m.len() {
            return Err(ImageError::PhantomMaskCoverage {
                what: what.to_string(),
                empty: n == 0,
            }
            .into());
        }
    }
    if p.times < 3 {
        return Err(ImageError::PhantomTimes { times: p.times }.into());
    }
    if !(p.enlarge.is_finite() && p.enlarge >= 0.0 && p.brain_growth.is_finite()) {
        return Err(ImageError::PhantomGrowth.into());
    }
    let setting = |m: &str| Err(ImageError::PhantomSetting(m.to_string()).into());
    if !(p.shrink.is_finite() && p.shrink >= 0.0) {
        return setting("the shrink must be finite and >= 0 (mm)");
    }
    if !(p.septum_radius.is_finite() && p.septum_radius > 0.0) {
        return setting("the septum radius must be finite and > 0 (mm)");
    }
    if !(1..=16).contains(&p.supersample) {
        return setting("the partial-volume sub-sampling must be 1 to 16 per axis");
    }
    if p.slab == 0 || (p.slab > 1 && 2 * p.slab > image.dims[2]) {
        return setting(&format!(
            "thick slices of {} slices need a 3D image of at least {} slices (it has {})",
            p.slab,
            2 * p.slab.max(1),
            image.dims[2]
        ));
    }
    Ok(())
}

/// What every time of the series is built from (see the module notes).
struct Model {
    /// Smoothed signed distance of the given ventricles (mm).
    phi: Vec<f64>,
    /// The same on the image's grid, for sampling between voxels.
    phi_grid: Volume,
    /// Smoothed signed distance of the given brain (mm).
    psi: Vec<f64>,
    /// Outward unit normal of the ventricles (grid axes).
    normal: Vec<[f64; 3]>,
    /// Mean intensity of the given ventricles.
    csf: f32,
    /// The tissue level around the ventricles (partial volume) or the mean CSF (binary).
    level: f32,
    /// Mean intensity of the outer 2 mm of the brain.
    rim: f32,
    /// The shunt voxel.
    shunt: [usize; 3],
    /// Deviation of the Gaussian bump around the shunt (mm).
    sigma: f64,
    /// The image with the ventricles filled from their surroundings.
    tissue: Volume,
    /// The enlargement `E` (mm).
    enlarge: f64,
    /// Where the push falls to 0 (mm from the ventricles).
    r_far: f64,
    /// Shrink, collapse and septum.
    events: Events,
    /// Sub-samples per axis of the partial volume.
    supersample: usize,
}

impl Model {
    fn new(
        image: &Volume,
        ventricles: &Volume,
        brain: &Volume,
        p: &PhantomParams,
    ) -> Result<Model> {
        let dims = image.dims;
        let h = image.spacing;
        let smooth = |m: &Volume| -> Result<Vec<f64>> {
            let sd = image.with_data(
                signed_distance_values(m)
                    .iter()
                    .map(|&v| v as f32)
                    .collect(),
            );
            Ok(mean_filter(&sd, 3)?
                .data
                .into_iter()
                .map(f64::from)
                .collect())
        };
        let phi = smooth(ventricles)?;
        let psi = smooth(brain)?;
        let normal = gradient_normals(&phi, dims, h);
        let (csf, imin, imax, last) = ventricle_stats(image, ventricles);
        let shunt = p.shunt.unwrap_or(last);
        if (0..3).any(|a| shunt[a] >= dims[a]) {
            return Err(ImageError::ShuntOutside { shunt }.into());
        }
        let sigma = (0.5 * (imax - imin + 1) as f64 * h[0]).max(2.0 * h[0]);
        let rim = mean_where(image, &psi, -2.0, 0.0).unwrap_or(csf);
        // The tissue to push outward, with the given ventricles filled from their surroundings
        // so that no CSF bleeds outside the true masks through the interpolation.
        let mut tissue = inpaint(image, ventricles);
        let mut level = csf;
        if p.supersample > 1 {
            level = shell_median(image, &phi, &psi).unwrap_or(rim);
            flatten_rim(&mut tissue, &phi, level);
        }
        let e = p.enlarge;
        let events = Events::new(
            ventricles,
            &phi,
            e,
            p.shrink,
            &p.collapse,
            &p.septa,
            p.septum_radius,
        )?;
        Ok(Model {
            phi_grid: image.with_data(phi.iter().map(|&v| v as f32).collect()),
            phi,
            psi,
            normal,
            csf,
            level,
            rim,
            shunt,
            sigma,
            tissue,
            enlarge: e,
            r_far: (4.0 * e).max(10.0),
            events,
            supersample: p.supersample,
        })
    }

    /// The normal offset `a` (mm) at fractional index `x`, key-frame parameter `u`.
    fn offset(&self, x: [f64; 3], h: [f64; 3], u: f64) -> f64 {
        let s = self.shunt;
        let d2: f64 = (0..3).map(|a| ((x[a] - s[a] as f64) * h[a]).powi(2)).sum();
        let g = (-d2 / (2.0 * self.sigma * self.sigma)).exp();
        self.enlarge * lerp_keys(&[1.0, 0.7 - 0.6 * g, 0.15, 0.1], u) - self.events.inward(x, u)
    }

    /// The coverage of the true ventricles `{phi < a}` (brain not applied).
    fn coverage(&self, image: &Volume, u: f64) -> Vec<f32> {
        let h = image.spacing;
        let diag = if image.is_2d() {
            h[0].hypot(h[1])
        } else {
            (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt()
        };
        // phi - a changes by at most about a voxel diagonal over a voxel; the events' bumps
        // (slopes up to about 1) double that.
        let band = if self.events.is_empty() {
            diag
        } else {
            2.0 * diag
        };
        let f = |x: [f64; 3]| self.phi_grid.sample(x) as f64 - self.offset(x, h, u);
        coverage::coverage(image.dims, f, self.supersample, band)
    }

    /// The true anatomy at key-frame parameter `u` with brain growth `growth`, in the given
    /// image's frame.
    fn anatomy(&self, image: &Volume, u: f64, growth: f64) -> Anatomy {
        let (dims, h) = (image.dims, image.spacing);
        let (phi, psi, r_far) = (&self.phi, &self.psi, self.r_far);
        let nvox = image.len();
        let mut cov = self.coverage(image, u);
        let mut img = vec![0f32; nvox];
        let mut vent = vec![0f32; nvox];
        let mut br = vec![0f32; nvox];
        let mut disp = vec![0f32; 3 * nvox];
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let n = image.index(i, j, k);
                    let x = [i as f64, j as f64, k as f64];
                    let a = self.offset(x, h, u);
                    let inside_brain = psi[n] < growth;
                    br[n] = inside_brain as u8 as f32;
                    if !inside_brain {
                        cov[n] = 0.0;
                    }
                    let c = cov[n];
                    vent[n] = (c >= 0.5) as u8 as f32;
                    let hf = if phi[n] <= a {
                        1.0
                    } else {
                        ((r_far - phi[n]) / (r_far - a).max(1e-9)).clamp(0.0, 1.0)
                    };
                    let nv = self.normal[n];
                    let d = [a * hf * nv[0], a * hf * nv[1], a * hf * nv[2]];
                    let dw = image.direction * Vector3::new(d[0], d[1], d[2]);
                    disp[3 * n..3 * n + 3].copy_from_slice(&[
                        dw.x as f32,
                        dw.y as f32,
                        dw.z as f32,
                    ]);
                    img[n] = if c >= 1.0 {
                        self.csf
                    } else if psi[n] >= 0.0 && inside_brain && c == 0.0 {
                        self.rim
                    } else {
                        let t = self.tissue.sample([
                            x[0] - d[0] / h[0],
                            x[1] - d[1] / h[1],
                            x[2] - d[2] / h[2],
                        ]);
                        coverage::mix(c, self.csf, t)
                    };
                }
            }
        }
        Anatomy {
            image: image.with_data(img),
            ventricles: image.with_data(vent),
            coverage: image.with_data(cov),
            brain: image.with_data(br),
            displacement: disp,
        }
    }
}

/// The mean of the image where `lo <= f <= hi`; `None` where there is no such voxel.
fn mean_where(image: &Volume, f: &[f64], lo: f64, hi: f64) -> Option<f32> {
    let (mut s, mut c) = (0.0, 0.0);
    for (n, &v) in f.iter().enumerate() {
        if (lo..=hi).contains(&v) {
            s += image.data[n] as f64;
            c += 1.0;
        }
    }
    (c > 0.0).then(|| (s / c) as f32)
}

/// Inner and outer distance (mm) of the blend from the tissue level back to the image.
const RIM_FLAT: f64 = 2.0;
const RIM_BLEND: f64 = 4.0;

/// The median of the image in the brain, `RIM_BLEND..RIM_BLEND + 2` mm outside the ventricles.
fn shell_median(image: &Volume, phi: &[f64], psi: &[f64]) -> Option<f32> {
    let mut v: Vec<f32> = (0..phi.len())
        .filter(|&n| (RIM_BLEND..=RIM_BLEND + 2.0).contains(&phi[n]) && psi[n] < 0.0)
        .map(|n| image.data[n])
        .collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f32::total_cmp);
    Some(v[v.len() / 2])
}

/// Sets the tissue to `level` up to `RIM_FLAT` mm outside the ventricles (and inside them),
/// blended linearly back to its own values by `RIM_BLEND` mm.
fn flatten_rim(tissue: &mut Volume, phi: &[f64], level: f32) {
    for (v, &d) in tissue.data.iter_mut().zip(phi) {
        let w = ((d - RIM_FLAT) / (RIM_BLEND - RIM_FLAT)).clamp(0.0, 1.0) as f32;
        *v = level * (1.0 - w) + *v * w;
    }
}

/// The mean intensity of the ventricles, their extent `(imin, imax)` along grid axis 0, and
/// the ventricle voxel with the largest `i` (the last in storage order among those).
fn ventricle_stats(image: &Volume, ventricles: &Volume) -> (f32, usize, usize, [usize; 3]) {
    let dims = image.dims;
    let mut csf = 0.0;
    let mut count = 0.0;
    let (mut imin, mut imax) = (usize::MAX, 0usize);
    let mut shunt = [0usize; 3];
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let n = image.index(i, j, k);
                if ventricles.data[n] > 0.0 {
                    csf += image.data[n] as f64;
                    count += 1.0;
                    imin = imin.min(i);
                    if i >= imax {
                        imax = i;
                        shunt = [i, j, k];
                    }
                }
            }
        }
    }
    ((csf / count) as f32, imin, imax, shunt)
}

/// One scan's image, true masks and true displacement (world mm, 3 per voxel).
struct Anatomy {
    image: Volume,
    ventricles: Volume,
    coverage: Volume,
    brain: Volume,
    displacement: Vec<f32>,
}

impl Anatomy {
    /// The scan taken with slices `k` times as thick: image, coverage, brain and displacement
    /// averaged over each slab, the ventricle and brain masks at 1/2 of their averages.
    fn thicken(&mut self, k: usize) {
        let at_half = |v: &Volume| {
            v.with_data(
                v.data
                    .iter()
                    .map(|&c| f32::from(u8::from(c >= 0.5)))
                    .collect(),
            )
        };
        let dims = self.image.dims;
        self.image = slab::thick(&self.image, k);
        self.coverage = slab::thick(&self.coverage, k);
        self.ventricles = at_half(&self.coverage);
        self.brain = at_half(&slab::thick(&self.brain, k));
        self.displacement = slab::average_slabs(&self.displacement, dims, 3, k);
    }

    /// Moves the scan by `rigid`: the images, coverage and brain mask resampled (the ventricle
    /// mask is the moved coverage at 1/2), the displacement resampled and rotated.
    fn move_rigidly(&mut self, rigid: &Transform) {
        let dims = self.image.dims;
        let nvox = self.image.len();
        let moved = |v: &Volume, binary: bool| -> Volume {
            let mut out = v.clone();
            for k in 0..dims[2] {
                for j in 0..dims[1] {
                    for i in 0..dims[0] {
                        let y = v.world([i as f64, j as f64, k as f64]);
                        let x = rigid.apply_inverse(&y);
                        let s = v.sample(v.index_of(&x));
                        let n = v.index(i, j, k);
                        out.data[n] = if binary { (s > 0.5) as u8 as f32 } else { s };
                    }
                }
            }
            out
        };
        self.image = moved(&self.image, false);
        self.coverage = moved(&self.coverage, false);
        self.ventricles = self.coverage.with_data(
            self.coverage
                .data
                .iter()
                .map(|&c| (c >= 0.5) as u8 as f32)
                .collect(),
        );
        self.brain = moved(&self.brain, true);
        let disp = &mut self.displacement;
        let mut moved_disp = vec![0f32; 3 * nvox];
        for c in 0..3 {
            let comp = self
                .image
                .with_data((0..nvox).map(|n| disp[3 * n + c]).collect());
            let m = moved(&comp, false);
            for n in 0..nvox {
                moved_disp[3 * n + c] = m.data[n];
            }
        }
        for n in 0..nvox {
            let v = rigid.matrix
                * Vector3::new(
                    moved_disp[3 * n] as f64,
                    moved_disp[3 * n + 1] as f64,
                    moved_disp[3 * n + 2] as f64,
                );
            disp[3 * n..3 * n + 3].copy_from_slice(&[v.x as f32, v.y as f32, v.z as f32]);
        }
    }
}

/// A random rigid motion about `centre`: a rotation up to `rigid_deg` (about the image plane's
/// normal in 2D) and a shift up to `rigid_mm` per axis (in the image plane in 2D).
fn random_rigid(
    rng: &mut impl Rng,
    p: &PhantomParams,
    image: &Volume,
    centre: Vector3<f64>,
) -> Transform {
    let is_2d = image.is_2d();
    let ang = rng.gen_range(-1.0..=1.0) * p.rigid_deg.to_radians();
    let axis = if is_2d {
        Vector3::z()
    } else {
        let v = Vector3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        );
        if v.norm() < 1e-6 {
            Vector3::z()
        } else {
            v
        }
    };
    // In 2D the rotation is about the image plane's normal.
    let axis = if is_2d { image.direction * axis } else { axis };
    let rot = Rotation3::from_axis_angle(&Unit::new_normalize(axis), ang);
    let mut shift = Vector3::new(
        rng.gen_range(-1.0..=1.0) * p.rigid_mm,
        rng.gen_range(-1.0..=1.0) * p.rigid_mm,
        rng.gen_range(-1.0..=1.0) * p.rigid_mm,
    );
    if is_2d {
        // Keep the shift in the image plane.
        let nz = image.direction.column(2).into_owned();
        shift -= nz * nz.dot(&shift);
    }
    Transform {
        matrix: *rot.matrix(),
        center: centre,
        translation: shift,
    }
}

/// Adds Gaussian (CT) or Rician (MR) noise to the values.
fn add_noise(data: &mut [f32], noise: Noise, rng: &mut impl Rng) {
    match noise {
        Noise::None => {}
        Noise::Ct(s) | Noise::Mr(s) => {
            let rician = matches!(noise, Noise::Mr(_));
            for v in data.iter_mut() {
                let (n1, n2) = gauss_pair(rng);
                let x = *v as f64;
                let y = if rician {
                    ((x + s * n1).powi(2) + (s * n2).powi(2)).sqrt()
                } else {
                    x + s * n1
                };
                *v = y as f32;
            }
        }
    }
}

/// The image with the voxels of `mask` replaced, layer by layer from the outside in, by the
/// mean of their already known face neighbours.
fn inpaint(image: &Volume, mask: &Volume) -> Volume {
    let dims = image.dims;
    let mut out = image.clone();
    let mut known: Vec<bool> = mask.data.iter().map(|&v| v <= 0.0).collect();
    let neighbours = |n: usize| {
        let (i, j, k) = (
            n % dims[0],
            (n / dims[0]) % dims[1],
            n / (dims[0] * dims[1]),
        );
        let mut v = [usize::MAX; 6];
        let s = [1, dims[0], dims[0] * dims[1]];
        let c = [i, j, k];
        for a in 0..3 {
            if c[a] > 0 {
                v[2 * a] = n - s[a];
            }
            if c[a] + 1 < dims[a] {
                v[2 * a + 1] = n + s[a];
            }
        }
        v
    };
    let mut todo: Vec<usize> = (0..known.len()).filter(|&n| !known[n]).collect();
    while !todo.is_empty() {
        let mut filled = Vec::new();
        let mut rest = Vec::new();
        for &n in &todo {
            let (mut s, mut c) = (0.0f64, 0.0f64);
            for q in neighbours(n) {
                if q != usize::MAX && known[q] {
                    s += out.data[q] as f64;
                    c += 1.0;
                }
            }
            if c > 0.0 {
                filled.push((n, (s / c) as f32));
            } else {
                rest.push(n);
            }
        }
        if filled.is_empty() {
            break; // Only when nothing is known at all (a mask of the whole image).
        }
        for (n, v) in filled {
            out.data[n] = v;
            known[n] = true;
        }
        todo = rest;
    }
    out
}

/// Two independent standard normal values (Box-Muller).
fn gauss_pair(rng: &mut impl Rng) -> (f64, f64) {
    let u1: f64 = 1.0 - rng.gen::<f64>(); // in (0, 1]
    let u2: f64 = rng.gen::<f64>();
    let r = (-2.0 * u1.ln()).sqrt();
    let th = std::f64::consts::TAU * u2;
    (r * th.cos(), r * th.sin())
}

/// Unit gradients (grid axes, per mm) of a field by central differences (one-sided at the
/// border); zero where the gradient vanishes.
fn gradient_normals(f: &[f64], dims: [usize; 3], h: [f64; 3]) -> Vec<[f64; 3]> {
    let idx = |i: usize, j: usize, k: usize| i + dims[0] * (j + dims[1] * k);
    let mut out = vec![[0.0; 3]; f.len()];
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let c = [i, j, k];
                let mut g = [0.0; 3];
                for a in 0..3 {
                    if dims[a] == 1 {
                        continue;
                    }
                    let mut lo = c;
                    let mut hi = c;
                    lo[a] = c[a].saturating_sub(1);
                    hi[a] = (c[a] + 1).min(dims[a] - 1);
                    let span = (hi[a] - lo[a]) as f64 * h[a];
                    g[a] = (f[idx(hi[0], hi[1], hi[2])] - f[idx(lo[0], lo[1], lo[2])]) / span;
                }
                let n = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
                if n > 1e-12 {
                    out[idx(i, j, k)] = [g[0] / n, g[1] / n, g[2] / n];
                }
            }
        }
    }
    out
}

/// A synthetic head for tests, benchmarks and examples: `n` voxels a side (depth `depth`, 1 for
/// a 2D image) of size `spacing`, brain tissue (100) in an ellipse or ellipsoid and two
/// ventricles (20) left and right of the centre, background 0. Returns the image and the
/// ventricle and brain masks (0/1), the inputs of [`phantom`].
pub fn synthetic_head(n: usize, depth: usize, spacing: f64) -> (Volume, Volume, Volume) {
    let mut image = Volume::filled([n, n, depth], 0.0);
    image.spacing = [spacing; 3];
    let (mut vent, mut brain) = (image.clone(), image.clone());
    let c = (n as f64 - 1.0) / 2.0;
    let cz = (depth as f64 - 1.0) / 2.0;
    for k in 0..depth {
        for j in 0..n {
            for i in 0..n {
                let (x, y) = ((i as f64 - c) / c, (j as f64 - c) / c);
                let z = if depth > 1 { (k as f64 - cz) / cz } else { 0.0 };
                let lobe = |x0: f64| (x - x0).powi(2) / 0.02 + y * y / 0.08 + z * z / 0.05 < 1.0;
                let v = lobe(-0.35) || lobe(0.35);
                let idx = image.index(i, j, k);
                if x * x / 0.8 + y * y / 0.6 + z * z / 0.6 < 1.0 {
                    brain.data[idx] = 1.0;
                    vent.data[idx] = f32::from(u8::from(v));
                    image.data[idx] = if v { 20.0 } else { 100.0 };
                }
            }
        }
    }
    (image, vent, brain)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::segment::{segment_ventricles, SegmentParams};

    /// A bright disc (brain, radius 30) with a dark ellipse (ventricle) in it, 2D, 0.5 mm.
    fn head() -> (Volume, Volume, Volume) {
        let mut img = Volume::filled([96, 96, 1], 0.0);
        img.spacing = [0.5, 0.5, 1.0];
        let mut v = img.clone();
        let mut b = img.clone();
        for y in 0..96 {
            for x in 0..96 {
                let (fx, fy) = (x as f64 - 48.0, y as f64 - 48.0);
                if fx * fx + fy * fy < 900.0 {
                    img.set(x, y, 0, 100.0);
                    b.set(x, y, 0, 1.0);
                }
                if (fx / 10.0).powi(2) + (fy / 5.0).powi(2) < 1.0 {
                    img.set(x, y, 0, 20.0);
                    v.set(x, y, 0, 1.0);
                }
            }
        }
        (img, v, b)
    }

    #[test]
    fn the_series_enlarges_then_shrinks_asymmetrically_then_the_brain_grows() {
        let (img, v, b) = head();
        let p = PhantomParams {
            times: 4,
            enlarge: 2.0,
            brain_growth: 1.5,
            ..Default::default()
        };
        let s = phantom(&img, &v, &b, &p).unwrap();
        assert_eq!(s.len(), 4);
        let given = mask_measure(&v);
        let vm: Vec<f64> = s.iter().map(|x| x.ventricle_measure).collect();
        // Enlarged first, then decreasing, and never below the given ventricles.
        assert!(vm[0] > 1.5 * given, "{vm:?} vs {given}");
        assert!(
            vm[0] > vm[1] && vm[1] > vm[2] && vm[2] > vm[3] * 0.999,
            "{vm:?}"
        );
        assert!(vm[3] >= given);
        // Period 1 is asymmetric: the shunt side (largest i) has shrunk more.
        let half = |m: &Volume, right: bool| {
            (0..96)
                .flat_map(|y| (0..96).map(move |x| (x, y)))
                .filter(|&(x, y)| x != 48 && (x > 48) == right && m.get(x, y, 0) > 0.0)
                .count() as f64
        };
        let (l, r) = (half(&s[1].ventricles, false), half(&s[1].ventricles, true));
        let (l0, r0) = (half(&s[0].ventricles, false), half(&s[0].ventricles, true));
        assert!((l0 - r0).abs() <= 0.05 * l0, "{l0} {r0}");
        assert!(
            r0 - r > 1.5 * (l0 - l),
            "shrink left {} right {}",
            l0 - l,
            r0 - r
        );
        // The brain grows only in the last period, by about 2 pi r G.
        assert_eq!(s[0].brain_measure, s[2].brain_measure);
        let grown = s[3].brain_measure - s[2].brain_measure;
        let expect = 2.0 * std::f64::consts::PI * 15.0 * 1.5;
        assert!(
            (grown - expect).abs() < 0.25 * expect,
            "{grown} vs {expect}"
        );
        // The image agrees with its truth: segmenting it recovers the true mask.
        for scan in &s {
            let (m, _) = segment_ventricles(
                &scan.image,
                &SegmentParams {
                    threshold: Some(60.0),
                    ..Default::default()
                },
            )
            .unwrap();
            let diff = m
                .data
                .iter()
                .zip(&scan.ventricles.data)
                .filter(|(a, b)| a != b)
                .count();
            assert!(diff <= 8, "{diff} voxels differ");
        }
        // The true displacement at the given boundary is the offset along the outward normal:
        // just above the ellipse's top (x = 48, y = 53) it points along +y (identity direction).
        let n = img.index(48, 53, 0);
        let d = &s[0].displacement[3 * n..3 * n + 3];
        assert!(d[1] > 1.5 && d[0].abs() < 0.3, "{d:?}");
    }

    #[test]
    fn rigid_motion_and_noise_are_seeded_and_move_the_truth_too() {
        let (img, v, b) = head();
        let p = PhantomParams {
            times: 3,
            rigid_deg: 5.0,
            rigid_mm: 2.0,
            noise: Noise::Mr(3.0),
            seed: 7,
            ..Default::default()
        };
        let a = phantom(&img, &v, &b, &p).unwrap();
        let again = phantom(&img, &v, &b, &p).unwrap();
        assert_eq!(a[2].image.data, again[2].image.data);
        assert_eq!(a[0].rigid, Transform::identity(a[0].rigid.center));
        assert!(a[1].rigid.angle_deg() <= 5.0 + 1e-9);
        assert!(a[1].rigid.translation.z.abs() < 1e-12);
        // The moved mask's centroid is the moved unmoved centroid (within a voxel).
        let unmoved = phantom(
            &img,
            &v,
            &b,
            &PhantomParams {
                rigid_deg: 0.0,
                rigid_mm: 0.0,
                noise: Noise::None,
                ..p.clone()
            },
        )
        .unwrap();
        let centroid = |m: &Volume| {
            let mut c = Vector3::zeros();
            let mut n = 0.0;
            for y in 0..96 {
                for x in 0..96 {
                    if m.get(x, y, 0) > 0.0 {
                        c += m.world([x as f64, y as f64, 0.0]);
                        n += 1.0;
                    }
                }
            }
            c / n
        };
        let expect = a[2].rigid.apply(&centroid(&unmoved[2].ventricles));
        assert!((centroid(&a[2].ventricles) - expect).norm() < 0.5);
        let other = phantom(&img, &v, &b, &PhantomParams { seed: 8, ..p }).unwrap();
        assert_ne!(other[2].image.data, a[2].image.data);
    }

    /// Connected parts (face neighbours) of a 2D mask.
    fn parts(m: &Volume) -> usize {
        let (w, h) = (m.dims[0], m.dims[1]);
        let mut seen = vec![false; m.len()];
        let mut count = 0;
        for start in 0..m.len() {
            if seen[start] || m.data[start] <= 0.0 {
                continue;
            }
            count += 1;
            seen[start] = true;
            let mut stack = vec![start];
            while let Some(n) = stack.pop() {
                let (x, y) = (n % w, n / w);
                let near = [
                    (x > 0).then(|| n - 1),
                    (x + 1 < w).then(|| n + 1),
                    (y > 0).then(|| n - w),
                    (y + 1 < h).then(|| n + w),
                ];
                for q in near.into_iter().flatten() {
                    if !seen[q] && m.data[q] > 0.0 {
                        seen[q] = true;
                        stack.push(q);
                    }
                }
            }
        }
        count
    }

    /// Two horns joined by a thin neck and a small third part, in the disc head of [`head`].
    fn horns() -> (Volume, Volume, Volume) {
        // Tissue (100) outside the brain disc too: a large inward offset pulls tissue from up
        // to `R` plus the offset outside the ventricles, here beyond the small disc's edge.
        let (mut img, _, b) = head();
        img.data.iter_mut().for_each(|v| *v = 100.0);
        let mut v = b.with_data(vec![0.0; b.len()]);
        for y in 0..96 {
            for x in 0..96 {
                let (fx, fy) = (x as f64 - 48.0, y as f64 - 44.0);
                let horn = |cx: f64| (fx - cx).powi(2) + fy * fy < 36.0;
                let neck = fx.abs() < 6.0 && fy.abs() < 1.0;
                let small = (fx).powi(2) + (y as f64 - 62.0).powi(2) < 9.0;
                if horn(-7.0) || horn(7.0) || neck || small {
                    v.set(x, y, 0, 1.0);
                    img.set(x, y, 0, 20.0);
                }
            }
        }
        (img, v, b)
    }

    /// Shrink, septum and collapse: the area halves and more, the neck opens (two parts from
    /// one), the small part is gone; the image keeps agreeing with its truth at the halfway
    /// threshold.
    #[test]
    fn a_shrink_opens_the_septum_and_a_horn_collapses() {
        let (img, v, b) = horns();
        assert_eq!(parts(&v), 2);
        let p = PhantomParams {
            times: 4,
            enlarge: 1.0,
            brain_growth: 0.0,
            shrink: 1.0,
            septa: vec![[48, 44, 0]],
            collapse: vec![[48, 62, 0]],
            ..Default::default()
        };
        let s = phantom(&img, &v, &b, &p).unwrap();
        let n: Vec<usize> = s.iter().map(|x| parts(&x.ventricles)).collect();
        assert_eq!(n[0], 2, "{n:?}");
        assert_eq!(n[3], 2, "{n:?}");
        // The two left at the end are the horns: nothing near the small part's centre.
        assert_eq!(s[3].coverage.get(48, 62, 0), 0.0);
        assert_eq!(s[3].coverage.get(48, 44, 0), 0.0);
        assert!(s[3].coverage.get(41, 44, 0) == 1.0 && s[3].coverage.get(55, 44, 0) == 1.0);
        let area: Vec<f64> = s.iter().map(|x| x.ventricle_coverage).collect();
        assert!(area[3] < 0.5 * area[0], "{area:?}");
        assert!(area.windows(2).all(|w| w[1] < w[0]), "{area:?}");
        // Levels: CSF 20, tissue 100; the halfway threshold (at or below) recovers the true
        // masks (coverage at least 1/2).
        assert_eq!((s[0].csf, s[0].tissue), (20.0, 100.0));
        for scan in &s {
            let diff = scan
                .image
                .data
                .iter()
                .zip(&scan.ventricles.data)
                .zip(&scan.brain.data)
                .filter(|((&i, &m), &br)| br > 0.0 && (i <= 60.0) != (m > 0.0))
                .count();
            assert!(diff <= 2, "{diff} voxels differ");
        }
        let bad = PhantomParams {
            collapse: vec![[5, 5, 0]],
            ..p
        };
        assert!(phantom(&img, &v, &b, &bad).is_err());
    }

    #[test]
    fn bad_masks_and_parameters_are_refused() {
        let (img, v, b) = head();
        let empty = v.with_data(vec![0.0; v.len()]);
        assert!(phantom(&img, &empty, &b, &PhantomParams::default()).is_err());
        let p = PhantomParams {
            times: 2,
            ..Default::default()
        };
        assert!(phantom(&img, &v, &b, &p).is_err());
        let small = Volume::filled([5, 5, 1], 1.0);
        assert!(phantom(&img, &small, &b, &PhantomParams::default()).is_err());
    }
}
