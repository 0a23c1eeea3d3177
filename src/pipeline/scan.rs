//! The scans of a run and what the first stages make of each: registration to the first scan,
//! denoising and segmentation, the level sets of the ventricles, of the outer boundary and of
//! the meshed domain (`max(outer, -ventricles)`), and the constant-speed evolution from the
//! previous time (Simulation 3).

use std::marker::PhantomData;

use super::events;
use super::{BoundaryMethod, Level, Outer, Sink, TrackConfig, TrackError};
use crate::image::{self, Connectivity, SegmentParams, Side, Volume};
use crate::levelset::{self, EvolveParams, Topology};
use crate::{Error, Result};

/// One scan of a `D`-dimensional run: an image at a time, how to segment it, and its true
/// ventricle mask when known (phantoms).
#[derive(Debug, Clone)]
pub struct Scan<const D: usize> {
    /// A name for messages and the report (the file it came from, say).
    pub name: String,
    /// Time of the scan (any unit; the series time).
    pub time: f64,
    /// The image (depth 1 in 2D).
    pub image: Volume,
    /// Denoising, threshold, seeds and components of the ventricle segmentation.
    pub segmentation: SegmentParams,
    /// Threshold of the brain mask (tissue above it); Otsu's when `None`.
    pub brain_threshold: Option<f64>,
    /// Without seeds at a later time: the ventricles are the components that follow the
    /// previous time's (`true`, the default), not the `keep` largest.
    pub follow: bool,
    /// The true ventricle mask, same grid as the image.
    pub truth: Option<Volume>,
    dim: PhantomData<[(); D]>,
}

impl<const D: usize> Scan<D> {
    /// A scan with the default segmentation (Otsu's threshold, ventricles darker, the largest
    /// component off the border). Refuses an image of another dimension than `D`.
    pub fn new(name: impl Into<String>, time: f64, image: Volume) -> Result<Self> {
        let found = if image.is_2d() { 2 } else { 3 };
        if found != D {
            return Err(TrackError::WrongDimension { found, expected: D }.into());
        }
        Ok(Scan {
            name: name.into(),
            time,
            image,
            segmentation: SegmentParams {
                keep: 1,
                connectivity: Connectivity::Face,
                ..SegmentParams::default()
            },
            brain_threshold: None,
            follow: true,
            truth: None,
            dim: PhantomData,
        })
    }

    /// The true mask, checked against the image's grid (and for a boundary) and binarised.
    pub fn with_truth(mut self, truth: Volume) -> Result<Self> {
        if truth.dims != self.image.dims {
            return Err(TrackError::TruthSizeDiffers {
                found: truth.dims,
                scan: self.image.dims,
            }
            .into());
        }
        let inside = truth.data.iter().filter(|&&v| v > 0.0).count();
        if inside == 0 || inside == truth.data.len() {
            return Err(TrackError::TruthEmpty.into());
        }
        let binary = truth.data.iter().map(|&v| f32::from(u8::from(v > 0.0)));
        self.truth = Some(truth.with_data(binary.collect()));
        Ok(self)
    }
}

/// A scan after registration, segmentation and level sets.
#[derive(Debug, Clone)]
pub struct Segmented {
    /// The image (registered to the first scan when asked).
    pub image: Volume,
    /// The ventricle mask.
    pub ventricles: Volume,
    /// The outer (brain or box) mask.
    pub outer: Volume,
    /// Level set of the ventricles (`< 0` inside).
    pub phi: Volume,
    /// Level set of the outer boundary.
    pub psi: Volume,
    /// Level set of the meshed domain: its zero set is every boundary and interface.
    pub domain: Volume,
    /// The ventricle threshold used.
    pub threshold: f64,
    /// The constant-speed evolution from the previous time.
    pub evolution: Option<Evolution>,
    /// The path of the meshed domain's level set from the previous time to this one: the
    /// domain at every checkpoint of the evolution (a front at most a few voxels from the
    /// last), the last being [`Segmented::domain`]; the outer level set is blended linearly
    /// along it. Just `domain` when nothing evolved; empty at the first time.
    pub fronts: Vec<Volume>,
    /// What the registration did.
    pub registration: Option<String>,
}

/// What the constant-speed evolution from the previous time did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Evolution {
    /// Iterations to the best level set.
    pub iterations: usize,
    /// Symmetric difference with the segmentation at the start (voxels).
    pub start: usize,
    /// Symmetric difference at the best iteration (voxels).
    pub best: usize,
}

/// Registers, segments and computes the level sets of every scan in order, up to the first
/// scan that fails: the scans before it, and its error naming the scan and the time.
pub fn segment_all<const D: usize>(
    scans: &[Scan<D>],
    config: &TrackConfig,
    sink: &mut dyn Sink<D>,
) -> (Vec<Segmented>, Option<Error>) {
    let mut out: Vec<Segmented> = Vec::with_capacity(scans.len());
    for (t, scan) in scans.iter().enumerate() {
        crate::report::profile::switch(crate::report::profile::Stage::Register);
        let s = register(scans, t, config, sink).and_then(|image| {
            let scan = super::seeds::inherit(scans, t, &image.0, &out, sink)?;
            segment_one(&scan, image, t, &out, config, sink)
        });
        match s {
            Ok(s) => out.push(s),
            Err(e) => return (out, Some(super::track::at_time(e, t, &scan.name))),
        }
    }
    (out, None)
}

/// Scan `t`'s image, rigidly registered to the first scan when the configuration asks.
fn register<const D: usize>(
    scans: &[Scan<D>],
    t: usize,
    config: &TrackConfig,
    sink: &mut dyn Sink<D>,
) -> Result<(Volume, Option<String>)> {
    let img = &scans[t].image;
    if !config.registration || t == 0 {
        return Ok((img.clone(), None));
    }
    sink.stage(&format!("registering {}", scans[t].name));
    let fixed = &scans[0].image;
    let r = image::register(fixed, img, &image::RegisterParams::default())
        .map_err(|e| e.in_file(&scans[t].name))?;
    let note = format!(
        "rotation {:.3} deg, mean squared difference {:.4} -> {:.4}",
        r.transform.angle_deg(),
        r.mse_before,
        r.mse_after
    );
    sink.note(&format!("time {t}: registered to the first scan: {note}"));
    Ok((image::resample(img, fixed, &r.transform, 0.0), Some(note)))
}

/// Segmentation, outer mask and level sets of one scan.
fn segment_one<const D: usize>(
    scan: &Scan<D>,
    (img, registration): (Volume, Option<String>),
    t: usize,
    before: &[Segmented],
    config: &TrackConfig,
    sink: &mut dyn Sink<D>,
) -> Result<Segmented> {
    sink.stage(&format!("segmenting {}", scan.name));
    let seg = super::seeds::segment(scan, &img, t, before, config, sink)?;
    super::events::note_segmentation(t, scan, &seg, sink);
    let preserve = config.boundary.topology == Topology::Preserve;
    let (ventricles, threshold) = match before.last() {
        Some(prev) if preserve => (
            events::preserved(t, scan, prev, &seg.mask, sink),
            seg.threshold,
        ),
        _ => (seg.mask, seg.threshold),
    };
    let outer = outer_mask(scan, &img, before.first(), config)?;
    let seg_phi = levelset::signed_distance(&ventricles).ok_or(TrackError::EmptySegmentation)?;
    let seg_phi = at_level(seg_phi, &ventricles, config.boundary.level, t, sink);
    let psi = levelset::signed_distance(&outer).ok_or(TrackError::EmptyOuter)?;
    let (phi, evolution, path) = match (config.boundary.method, before.last()) {
        // A part that appears away from every earlier one cannot be reached by the evolution
        // (the front vanishes first): the level set is then this scan's own.
        (BoundaryMethod::LevelSet, Some(prev)) if !preserve => {
            match evolve(scan, t, prev, &seg_phi, config, sink) {
                // The path ends on this scan's own level set, not on the evolution's best
                // front: the two agree in sign at every voxel at best, but a front that keeps
                // its speed until the last voxel flips has moved the others past their
                // crossing (inward when shrinking), and the carried boundary would stay there.
                Ok((_, evolution, path)) => (seg_phi, evolution, path),
                Err(Error::LevelSet(e)) => {
                    sink.note(&format!(
                        "time {t}: {e}; the level set is this scan's segmentation"
                    ));
                    (seg_phi, None, Vec::new())
                }
                Err(e) => return Err(e),
            }
        }
        _ => (seg_phi, None, Vec::new()),
    };
    let domain = domain_of(&psi, &phi);
    let fronts = match before.last() {
        Some(prev) => domain_path(prev, &psi, &path, &domain),
        None => Vec::new(),
    };
    sink.note(&format!(
        "time {t} ({}, t = {}): threshold {threshold:.2}, ventricles {:.1} (segmented), \
         outer {:.1}",
        scan.name,
        scan.time,
        image::mask_measure(&ventricles),
        image::mask_measure(&outer)
    ));
    Ok(Segmented {
        image: img,
        ventricles,
        outer,
        phi,
        psi,
        domain,
        threshold,
        evolution,
        fronts,
        registration,
    })
}

/// The segmentation's signed distance with its zero at the scenario's [`Level`].
fn at_level<const D: usize>(
    phi: Volume,
    ventricles: &Volume,
    level: Level,
    t: usize,
    sink: &mut dyn Sink<D>,
) -> Volume {
    match level {
        Level::Halfway => phi,
        Level::Measure => {
            let measure = image::mask_measure(ventricles);
            let (phi, shift) = levelset::preserving_measure(&phi, measure);
            sink.note(&format!(
                "time {t}: ventricle boundary {shift:.3} outside halfway, where it encloses \
                 the segmented {measure:.1}"
            ));
            phi
        }
    }
}

/// The level set of the meshed domain: inside the outer boundary (`psi < 0`) and outside the
/// ventricles (`phi > 0`).
fn domain_of(psi: &Volume, phi: &Volume) -> Volume {
    psi.with_data(
        psi.data
            .iter()
            .zip(&phi.data)
            .map(|(&a, &b)| a.max(-b))
            .collect(),
    )
}

/// The domain at every checkpoint `(iteration, phi)` of the evolution, its best front
/// included (the outer level set blended from the previous time's by the fraction of the
/// iterations), then `domain`: the last hop, from the best front onto this scan's own level
/// set, is short.
fn domain_path(
    prev: &Segmented,
    psi: &Volume,
    path: &[(usize, Volume)],
    domain: &Volume,
) -> Vec<Volume> {
    let last = path.last().map_or(0, |p| p.0);
    let mut out: Vec<Volume> = path
        .iter()
        .filter(|(it, _)| *it <= last)
        .map(|(it, phi)| {
            // The fraction of the evolution done (all of it when the best front is the start).
            let s = if last == 0 {
                1.0
            } else {
                *it as f32 / last as f32
            };
            let blend = psi.with_data(
                prev.psi
                    .data
                    .iter()
                    .zip(&psi.data)
                    .map(|(&a, &b)| a + (b - a) * s)
                    .collect(),
            );
            domain_of(&blend, phi)
        })
        .collect();
    out.push(domain.clone());
    out
}

/// The outer mask: the brain mask of this scan (or of the first when the brain is not
/// tracked), or a box inset from the image border.
fn outer_mask<const D: usize>(
    scan: &Scan<D>,
    img: &Volume,
    first: Option<&Segmented>,
    config: &TrackConfig,
) -> Result<Volume> {
    let b = &config.boundary;
    match (b.outer, first) {
        (Outer::Brain, Some(first)) if !b.track_brain => Ok(first.outer.clone()),
        (Outer::Brain, _) => {
            let bt = match scan.brain_threshold {
                Some(t) => t,
                None => image::otsu(img)?,
            };
            image::brain_mask(img, bt, Side::Above, Some(1))
        }
        (Outer::Box, _) => box_mask(img, b.box_margin),
    }
}

/// The evolved level set, what the evolution did, and its checkpoints.
type Evolved = (Volume, Option<Evolution>, Vec<(usize, Volume)>);

/// The constant-speed evolution from the previous time's level set toward this scan's
/// segmentation (Simulation 3).
/// Returns the level set, what the evolution did and its checkpoints (see
/// [`levelset::EvolveResult::fronts`]).
fn evolve<const D: usize>(
    scan: &Scan<D>,
    t: usize,
    prev: &Segmented,
    target: &Volume,
    config: &TrackConfig,
    sink: &mut dyn Sink<D>,
) -> Result<Evolved> {
    sink.stage(&format!("constant-speed evolution to {}", scan.name));
    let ev = EvolveParams {
        patience: config.boundary.patience,
        ..EvolveParams::default()
    };
    let r = levelset::evolve_to_target(&prev.phi, target, &ev)?;
    let first = r.history.first().copied().unwrap_or(0);
    let best = r.history.get(r.iterations).copied().unwrap_or(first);
    sink.note(&format!(
        "time {t}: constant-speed evolution from time {}: {} iterations, symmetric \
         difference {first} -> {best} voxels",
        t - 1,
        r.iterations
    ));
    let evolution = Evolution {
        iterations: r.iterations,
        start: first,
        best,
    };
    Ok((r.phi, Some(evolution), r.fronts))
}

/// A box mask inset `margin` voxels from the border of `like`.
fn box_mask(like: &Volume, margin: usize) -> Result<Volume> {
    let [nx, ny, nz] = like.dims;
    let mz = if nz > 1 { margin } else { 0 };
    if nx <= 2 * margin + 2 || ny <= 2 * margin + 2 || (nz > 1 && nz <= 2 * margin + 2) {
        return Err(Error::from(TrackError::BoxMarginTooLarge {
            margin,
            dims: like.dims,
        }));
    }
    let mut m = like.with_data(vec![0.0; like.len()]);
    for k in mz..nz - mz {
        for j in margin..ny - margin {
            for i in margin..nx - margin {
                m.set(i, j, k, 1.0);
            }
        }
    }
    Ok(m)
}

/// Area or volume inside the zero level set (voxel count times voxel measure).
pub fn level_set_measure(phi: &Volume) -> f64 {
    phi.data.iter().filter(|&&v| v < 0.0).count() as f64 * phi.voxel_measure()
}
