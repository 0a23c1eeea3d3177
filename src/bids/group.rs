//! The group level: the cohort table `group/volumes.tsv` (every subject's volume rows) and a
//! plot of every subject's total ventricle volume over time.

use super::dataset::subject_labels;
use super::names::subject_file;
use super::volumes::COLUMNS;
use super::BidsError;
use crate::io::{self, Table};
use crate::report::{curves, Curve, Dash};
use crate::{Error, Result};
use plotters::style::{Color, Palette, Palette99};
use std::collections::BTreeMap;
use std::path::Path;

/// Collects the participant level's tables under `out` into `out/group/`; returns the number
/// of subjects collected.
pub fn group(out: &Path) -> Result<usize> {
    let mut cohort = Table {
        header: COLUMNS.iter().map(|c| c.to_string()).collect(),
        rows: Vec::new(),
    };
    let mut subjects = 0;
    for label in subject_labels(out).unwrap_or_default() {
        let path = subject_file(&out.join(format!("sub-{label}")), &label, "volumes.tsv");
        if !path.exists() {
            continue;
        }
        let t = io::read_tsv(&path)?;
        if t.header != cohort.header {
            return Err(Error::bad_file(
                &path,
                format!("expected the columns {}", COLUMNS.join(", ")),
            ));
        }
        cohort.rows.extend(t.rows);
        subjects += 1;
    }
    if subjects == 0 {
        return Err(BidsError::NothingToCollect {
            out: out.to_path_buf(),
        }
        .into());
    }
    let dir = out.join("group");
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    io::write_tsv(&dir.join("volumes.tsv"), &cohort)?;
    plot(&dir.join("volumes.png"), &cohort)?;
    Ok(subjects)
}

/// Total volume per subject and session over days (or over the session index when some
/// subject has no acquisition times).
fn plot(path: &Path, t: &Table) -> Result<()> {
    let by_days = (0..t.rows.len()).all(|r| t.get(r, "days").is_some());
    let x_col = if by_days { "days" } else { "session_index" };
    let mut totals: BTreeMap<String, BTreeMap<String, (f64, f64)>> = BTreeMap::new();
    for r in 0..t.rows.len() {
        let num = |c: &str| t.get(r, c).and_then(|v| v.parse::<f64>().ok());
        let (Some(pid), Some(sid), Some(x), Some(v)) = (
            t.get(r, "participant_id"),
            t.get(r, "session_id"),
            num(x_col),
            num("volume_ml"),
        ) else {
            continue;
        };
        let e = totals
            .entry(pid.to_string())
            .or_default()
            .entry(sid.to_string())
            .or_insert((x, 0.0));
        e.1 += v;
    }
    let series: Vec<Curve> = totals
        .into_iter()
        .enumerate()
        .map(|(i, (pid, sessions))| {
            let mut points: Vec<(f64, f64)> = sessions.into_values().collect();
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            Curve {
                label: pid,
                points,
                style: Palette99::pick(i).stroke_width(2),
                dash: Dash::Solid,
            }
        })
        .collect();
    let x_label = if by_days {
        "days since the first session"
    } else {
        "session index"
    };
    curves(
        path,
        "ventricle volume from the tracked mesh",
        x_label,
        "volume (mL)",
        &series,
    )
}
