//! A small synthetic BIDS dataset with known truth, from the shipped template crop: subjects
//! with sessions of different seeded deformations (the `phantom` model), `sessions.tsv` with
//! `acq_time`, and the true ventricle masks and volumes under `derivatives/truth/`.
//!
//! The base ventricle mask is made from the crop by a fixed procedure: threshold 100 (the
//! lateral ventricles are about 60-75 in the 2 mm crop, grey matter about 150), 6-connected
//! components, the two largest that do not touch the crop's border (the lateral ventricles;
//! the third ventricle and the cisterns reach the border).
//!
//! The crop is tight: the enlarged ventricles of the first sessions come within 2 voxels of
//! its border, where a box outer boundary would touch them (and the pipeline refuses them).
//! So the phantom is made on the crop padded by [`PAD`] voxels on every side (the border
//! voxels repeated: brain tissue), and every scan and truth mask is then cut to one window: the
//! bounding box of the true ventricles of every session of every subject, grown by [`MARGIN`]
//! voxels. The truth masks and volumes come from that same window (no true voxel is outside
//! it), and no side exceeds [`MAX_SIDE`].

use super::names::{session_file, subject_file};
use crate::image::{self, Noise, PhantomParams, SegmentParams, Side, Volume};
use crate::io::{self, Table};
use crate::{Error, Result};
use std::path::Path;

/// The layout of a synthetic dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct PhantomDataset {
    /// Subjects (`sub-01`, `sub-02`, ...).
    pub subjects: usize,
    /// Sessions per subject (at least 3: the phantom model's key frames).
    pub sessions: usize,
    /// Rician noise level (intensity units).
    pub sigma: f64,
    /// Seed of the first subject; subject `i` uses `seed + i`.
    pub seed: u64,
    /// Shrink of every subject's ventricles past the template's by the last session (mm):
    /// thin parts vanish and thin necks open, as in a follow-up after a shunt.
    pub shrink: f64,
}

impl Default for PhantomDataset {
    fn default() -> Self {
        PhantomDataset {
            subjects: 3,
            sessions: 3,
            sigma: 4.0,
            seed: 11,
            shrink: 0.0,
        }
    }
}

/// Voxels of tissue kept around the true ventricles of every session: the box outer boundary
/// of the workflow's scenario (2 voxels inside the border) and a gap of 4 voxels between it and
/// the ventricles, room for a segmentation a voxel wider than the truth.
pub const MARGIN: usize = 6;
/// Voxels the template crop is padded by on every side before the phantom is made.
pub const PAD: usize = MARGIN + 2;
/// The largest side of a scan of the dataset (voxels).
pub const MAX_SIDE: usize = 64;

/// The base mask of the crop (see the module notes).
fn base_mask(crop: &Volume) -> Result<Volume> {
    let p = SegmentParams {
        filter: None,
        threshold: Some(100.0),
        side: Side::Below,
        connectivity: image::Connectivity::Face,
        seeds: Vec::new(),
        keep: 2,
    };
    Ok(image::segment_ventricles(crop, &p)?.0)
}

/// Writes the dataset into `out` (which must not exist) from the template crop `crop`.
pub fn write_phantom_dataset(crop: &Path, out: &Path, d: &PhantomDataset) -> Result<()> {
    if out.exists() {
        return Err(Error::BadInput(format!(
            "{}: exists; the dataset is written into a new folder",
            out.display()
        )));
    }
    let img = io::read_volume(crop, &io::VolumeReadOptions::default())?;
    let vent = base_mask(&img).map_err(|e| e.in_file(crop))?;
    // The crop is brain tissue up to its border; the brain mask is the default one of
    // `ventrack phantom` (Otsu, holes filled). It does not grow (brain_growth 0).
    let t = image::otsu(&img).map_err(|e| e.in_file(crop))?;
    let brain = image::brain_mask(&img, t, Side::Above, Some(2)).map_err(|e| e.in_file(crop))?;
    let (lo, dims) = padding(&img);
    let (img, vent, brain) = (
        window(&img, lo, dims, None),
        window(&vent, lo, dims, Some(0.0)),
        window(&brain, lo, dims, None),
    );
    let mut subjects = Vec::with_capacity(d.subjects);
    for s in 0..d.subjects {
        let params = PhantomParams {
            times: d.sessions,
            // Every subject its own enlargement before treatment (1.5, 2.0, 2.5 mm, ...).
            enlarge: 1.5 + 0.5 * s as f64,
            brain_growth: 0.0,
            noise: Noise::Mr(d.sigma),
            seed: d.seed + s as u64,
            shrink: d.shrink,
            ..PhantomParams::default()
        };
        subjects.push(image::phantom(&img, &vent, &brain, &params).map_err(|e| e.in_file(crop))?);
    }
    let (lo, dims) = ventricle_window(subjects.iter().flatten(), &img)?;
    let truth = out.join("derivatives").join("truth");
    std::fs::create_dir_all(&truth).map_err(|e| Error::io(&truth, e))?;
    write_json(&out.join("dataset_description.json"), "raw")?;
    write_json(&truth.join("dataset_description.json"), "derivative")?;
    let mut participants = Table {
        header: vec!["participant_id".into()],
        rows: Vec::new(),
    };
    for (s, scans) in subjects.iter().enumerate() {
        let label = format!("{:02}", s + 1);
        let cut = scans
            .iter()
            .map(|scan| cut_scan(scan, lo, dims))
            .collect::<Result<Vec<_>>>()?;
        write_subject(out, &truth, &label, s, &cut)?;
        participants.rows.push(vec![format!("sub-{label}")]);
    }
    io::write_tsv(&out.join("participants.tsv"), &participants)
}

/// The corner and size of the crop padded by [`PAD`] along every axis of more than one voxel.
fn padding(v: &Volume) -> ([isize; 3], [usize; 3]) {
    let mut lo = [0isize; 3];
    let mut dims = v.dims;
    for a in 0..3 {
        if v.dims[a] > 1 {
            lo[a] = -(PAD as isize);
            dims[a] += 2 * PAD;
        }
    }
    (lo, dims)
}

/// The window of `dims` voxels of `v` from voxel `lo` (which may lie outside `v`), with the
/// geometry that keeps every voxel at its world position. Outside `v`: `outside`, or the
/// nearest border voxel's value when `None`.
fn window(v: &Volume, lo: [isize; 3], dims: [usize; 3], outside: Option<f32>) -> Volume {
    let mut data = Vec::with_capacity(dims[0] * dims[1] * dims[2]);
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let q = [lo[0] + i as isize, lo[1] + j as isize, lo[2] + k as isize];
                let inside = (0..3).all(|a| q[a] >= 0 && (q[a] as usize) < v.dims[a]);
                let c = |a: usize| q[a].clamp(0, v.dims[a] as isize - 1) as usize;
                data.push(match outside {
                    Some(x) if !inside => x,
                    _ => v.get(c(0), c(1), c(2)),
                });
            }
        }
    }
    let origin = v.world([lo[0] as f64, lo[1] as f64, lo[2] as f64]);
    Volume {
        dims,
        spacing: v.spacing,
        origin: [origin.x, origin.y, origin.z],
        direction: v.direction,
        data,
    }
}

/// The bounding box of the true ventricles of every scan, grown by [`MARGIN`] voxels along
/// every axis of more than one voxel: its corner and size. Refused (a failure of the shipped
/// template, not of the user's input) when the padded grid cannot hold the margin or a side
/// exceeds [`MAX_SIDE`].
fn ventricle_window<'a>(
    scans: impl Iterator<Item = &'a image::PhantomScan>,
    grid: &Volume,
) -> Result<([isize; 3], [usize; 3])> {
    let (mut lo, mut hi) = ([usize::MAX; 3], [0usize; 3]);
    for scan in scans {
        let m = &scan.ventricles;
        for (n, _) in m.data.iter().enumerate().filter(|(_, &v)| v > 0.0) {
            let ijk = [
                n % m.dims[0],
                (n / m.dims[0]) % m.dims[1],
                n / (m.dims[0] * m.dims[1]),
            ];
            for a in 0..3 {
                lo[a] = lo[a].min(ijk[a]);
                hi[a] = hi[a].max(ijk[a]);
            }
        }
    }
    let (mut corner, mut dims) = ([0isize; 3], grid.dims);
    for a in (0..3).filter(|&a| grid.dims[a] > 1) {
        let fits = lo[a] <= hi[a] && lo[a] >= MARGIN && hi[a] + MARGIN < grid.dims[a];
        let side = hi[a].saturating_sub(lo[a]) + 1 + 2 * MARGIN;
        if !fits || side > MAX_SIDE {
            return Err(Error::Failed(format!(
                "the synthetic cohort's ventricles (voxels {}..={} along axis {a} of {}) need a \
                 window of {side} voxels with a margin of {MARGIN}: more than the padded \
                 template or {MAX_SIDE} voxels",
                lo[a], hi[a], grid.dims[a]
            )));
        }
        corner[a] = (lo[a] - MARGIN) as isize;
        dims[a] = side;
    }
    Ok((corner, dims))
}

/// The scan cut to the window: image and true mask on one grid, the true volume unchanged
/// (every true voxel is inside the window; checked).
fn cut_scan(
    scan: &image::PhantomScan,
    lo: [isize; 3],
    dims: [usize; 3],
) -> Result<image::PhantomScan> {
    let ventricles = window(&scan.ventricles, lo, dims, Some(0.0));
    let measure = image::mask_measure(&ventricles);
    if measure != scan.ventricle_measure {
        return Err(Error::Failed(format!(
            "the window of the synthetic cohort cuts its true ventricles: {measure} of {} mm^3",
            scan.ventricle_measure
        )));
    }
    Ok(image::PhantomScan {
        image: window(&scan.image, lo, dims, None),
        ventricles,
        coverage: window(&scan.coverage, lo, dims, Some(0.0)),
        brain: window(&scan.brain, lo, dims, None),
        displacement: Vec::new(),
        ..scan.clone()
    })
}

/// One subject: its images, `sessions.tsv`, and the truth (masks, volumes).
fn write_subject(
    out: &Path,
    truth: &Path,
    label: &str,
    s: usize,
    scans: &[image::PhantomScan],
) -> Result<()> {
    let mut sessions = Table {
        header: vec!["session_id".into(), "acq_time".into()],
        rows: Vec::new(),
    };
    let mut volumes = Table {
        header: vec![
            "participant_id".into(),
            "session_id".into(),
            "days".into(),
            "volume_ml".into(),
        ],
        rows: Vec::new(),
    };
    for (t, scan) in scans.iter().enumerate() {
        let ses = format!("{:02}", t + 1);
        // Follow-ups a month or so and half a year after the first scan, per subject.
        let day = [0, 28 + 7 * s, 170 + 11 * s, 360 + 5 * s]
            .get(t)
            .copied()
            .unwrap_or(365 * t);
        let anat = out.join(format!("sub-{label}/ses-{ses}/anat"));
        let tanat = truth.join(format!("sub-{label}/ses-{ses}/anat"));
        for dir in [&anat, &tanat] {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
        io::write_volume(
            &anat.join(format!("sub-{label}_ses-{ses}_T1w.nii.gz")),
            &scan.image,
            "image",
        )?;
        io::write_mask(
            &session_file(&tanat, label, &ses, "mask.nii.gz"),
            &scan.ventricles,
        )?;
        sessions.rows.push(vec![
            format!("ses-{ses}"),
            acq_time(2021, 1 + s as u32, day),
        ]);
        volumes.rows.push(vec![
            format!("sub-{label}"),
            format!("ses-{ses}"),
            day.to_string(),
            format!("{:.6}", scan.ventricle_measure / 1000.0),
        ]);
    }
    let sub = out.join(format!("sub-{label}"));
    io::write_tsv(&sub.join(format!("sub-{label}_sessions.tsv")), &sessions)?;
    let tsub = truth.join(format!("sub-{label}"));
    io::write_tsv(&subject_file(&tsub, label, "volumes.tsv"), &volumes)
}

/// `YYYY-MM-DDT09:30:00`, `day` days after the 10th of `month` of `year`.
fn acq_time(year: i64, month: u32, day: usize) -> String {
    let mut days = [31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31];
    let (mut y, mut m, mut d) = (year, month, 10 + day);
    loop {
        days[1] = if (y % 4 == 0 && y % 100 != 0) || y % 400 == 0 {
            29
        } else {
            28
        };
        let len = days[(m - 1) as usize];
        if d <= len {
            break;
        }
        d -= len;
        m += 1;
        if m > 12 {
            m = 1;
            y += 1;
        }
    }
    format!("{y:04}-{m:02}-{d:02}T09:30:00")
}

fn write_json(path: &Path, kind: &str) -> Result<()> {
    let j = serde_json::json!({
        "Name": if kind == "raw" { "ventrack synthetic cohort" } else { "true ventricle masks" },
        "BIDSVersion": "1.9.0",
        "DatasetType": kind,
        "GeneratedBy": [{ "Name": "ventrack", "Version": env!("CARGO_PKG_VERSION"), "Description": "ventrack phantom --bids" }],
    });
    let text = serde_json::to_string_pretty(&j).map_err(|e| Error::Failed(e.to_string()))?;
    io::write_atomic(path, |w| w.write_all(text.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn acquisition_dates_roll_over_months_and_match_the_day_count() {
        assert_eq!(acq_time(2021, 1, 0), "2021-01-10T09:30:00");
        assert_eq!(acq_time(2021, 1, 25), "2021-02-04T09:30:00");
        let a = super::super::days_of(&acq_time(2021, 3, 0)).unwrap();
        let b = super::super::days_of(&acq_time(2021, 3, 372)).unwrap();
        assert_eq!(b - a, 372.0);
    }
}
