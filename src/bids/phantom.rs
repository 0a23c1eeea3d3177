//! A small synthetic BIDS dataset with known truth, from the shipped template crop: subjects
//! with sessions of different seeded deformations (the `phantom` model), `sessions.tsv` with
//! `acq_time`, and the true ventricle masks and volumes under `derivatives/truth/`.
//!
//! The base ventricle mask is made from the crop by a fixed procedure: threshold 100 (the
//! lateral ventricles are about 60-75 in the 2 mm crop, grey matter about 150), 6-connected
//! components, the two largest that do not touch the crop's border (the lateral ventricles;
//! the third ventricle and the cisterns reach the border).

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
}

impl Default for PhantomDataset {
    fn default() -> Self {
        PhantomDataset {
            subjects: 3,
            sessions: 3,
            sigma: 4.0,
            seed: 11,
        }
    }
}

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
    let truth = out.join("derivatives").join("truth");
    std::fs::create_dir_all(&truth).map_err(|e| Error::io(&truth, e))?;
    write_json(&out.join("dataset_description.json"), "raw")?;
    write_json(&truth.join("dataset_description.json"), "derivative")?;
    let mut participants = Table {
        header: vec!["participant_id".into()],
        rows: Vec::new(),
    };
    for s in 0..d.subjects {
        let label = format!("{:02}", s + 1);
        let params = PhantomParams {
            times: d.sessions,
            // Every subject its own enlargement before treatment (1.5, 2.0, 2.5 mm, ...).
            enlarge: 1.5 + 0.5 * s as f64,
            brain_growth: 0.0,
            noise: Noise::Mr(d.sigma),
            seed: d.seed + s as u64,
            ..PhantomParams::default()
        };
        let scans = image::phantom(&img, &vent, &brain, &params).map_err(|e| e.in_file(crop))?;
        write_subject(out, &truth, &label, s, &scans)?;
        participants.rows.push(vec![format!("sub-{label}")]);
    }
    io::write_tsv(&out.join("participants.tsv"), &participants)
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
