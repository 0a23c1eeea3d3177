//! Cohorts: a BIDS longitudinal dataset in (`sub-<label>/ses-<label>/anat/*_T1w.nii.gz`, with
//! `sub-<label>_sessions.tsv`), BIDS derivatives out, in the BIDS-App layout: the
//! `participant` level tracks each selected subject on its own (one job per subject on a
//! workflow engine), the `group` level collects the cohort's volume table and plot.

mod dataset;
mod error;
mod group;
mod names;
mod participant;
mod phantom;
mod volumes;

pub use dataset::{days_of, subject, subject_labels, Session, Subject, Timing};
pub use error::BidsError;
pub use group::group;
pub use names::{is_bids_name, session_file, subject_file, DESC};
pub use participant::{participant, scenario, staging};
pub use phantom::{write_phantom_dataset, PhantomDataset, MARGIN, MAX_SIDE, PAD};
pub use volumes::{to_table, ventricle_volumes, VolumeRow, COLUMNS};

use crate::io::{self, Table};
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// What the participant level runs on.
#[derive(Debug, Clone)]
pub struct ParticipantOptions {
    /// The BIDS dataset.
    pub root: PathBuf,
    /// The derivatives folder.
    pub out: PathBuf,
    /// Subjects to run (labels without `sub-`); empty: every subject.
    pub labels: Vec<String>,
    /// The scenario template (TOML: `[boundary]`, `[mesh]`, `[warp]`, `[improve]`, and `[scan]`
    /// with the per-scan settings); `None`: the defaults.
    pub template: Option<PathBuf>,
    /// Per-subject/session overrides (TSV keyed by `participant_id` and `session_id`).
    pub overrides: Option<PathBuf>,
    /// The image suffix (`T1w`, `CT`, ...).
    pub suffix: String,
    /// The command line, for `dataset_description.json`.
    pub command: String,
    /// No progress output.
    pub quiet: bool,
}

/// How one subject ended.
#[derive(Debug)]
pub enum Outcome {
    /// Tracked; its volume rows.
    Tracked(Vec<VolumeRow>),
    /// Fewer than two sessions: nothing to track.
    Skipped(usize),
    /// Failed, with the reason.
    Failed(Error),
}

/// Runs the participant level: every selected subject in turn, each failure kept to its
/// subject. Returns each subject's outcome; the caller decides the exit code.
pub fn participants(o: &ParticipantOptions) -> Result<Vec<(String, Outcome)>> {
    let labels = if o.labels.is_empty() {
        subject_labels(&o.root)?
    } else {
        o.labels
            .iter()
            .map(|l| l.strip_prefix("sub-").unwrap_or(l).to_string())
            .collect()
    };
    let template = read_template(o.template.as_deref())?;
    let overrides = o.overrides.as_deref().map(io::read_tsv).transpose()?;
    std::fs::create_dir_all(&o.out).map_err(|e| Error::io(&o.out, e))?;
    write_description(&o.out, &o.command)?;
    let mut outcomes = Vec::with_capacity(labels.len());
    for label in labels {
        let outcome = one_subject(o, &label, &template, overrides.as_ref());
        if let Outcome::Failed(e) = &outcome {
            log_failure(&o.out, &label, e);
        }
        outcomes.push((label, outcome));
    }
    Ok(outcomes)
}

fn one_subject(
    o: &ParticipantOptions,
    label: &str,
    template: &toml::Table,
    overrides: Option<&Table>,
) -> Outcome {
    let s = match subject(&o.root, label, &o.suffix) {
        Ok(s) => s,
        Err(e) => return Outcome::Failed(e),
    };
    let dir = o.out.join(format!("sub-{label}"));
    if s.sessions.len() < 2 {
        return skipped(&dir, label, s.sessions.len());
    }
    let run = participant(
        &s,
        template,
        overrides,
        &o.out,
        o.template.as_deref(),
        o.quiet,
    )
    .and_then(|rows| {
        io::write_tsv(&subject_file(&dir, label, "volumes.tsv"), &to_table(&rows))?;
        Ok(rows)
    });
    match run {
        Ok(rows) => Outcome::Tracked(rows),
        Err(e) => Outcome::Failed(e),
    }
}

/// A subject with fewer than two sessions: an empty volume table (so a workflow sees it done)
/// and a log that says why.
fn skipped(dir: &Path, label: &str, n: usize) -> Outcome {
    let text = format!("sub-{label}: {n} session(s): skipped, tracking needs at least two\n");
    let done = std::fs::create_dir_all(dir)
        .map_err(|e| Error::io(dir, e))
        .and_then(|_| io::write_atomic(&dir.join("log.txt"), |w| w.write_all(text.as_bytes())))
        .and_then(|_| io::write_tsv(&subject_file(dir, label, "volumes.tsv"), &to_table(&[])));
    match done {
        Ok(()) => Outcome::Skipped(n),
        Err(e) => Outcome::Failed(e),
    }
}

/// Appends the failure to `sub-<label>/log.txt` (after the run's own log, kept in the staging
/// folder with what the run completed).
fn log_failure(out: &Path, label: &str, e: &Error) {
    let dir = out.join(format!("sub-{label}"));
    let staging = staging(out, label);
    let mut text = std::fs::read_to_string(staging.join("log.txt")).unwrap_or_default();
    text.push_str(&format!("sub-{label} failed: {e}\n"));
    if staging.exists() {
        text.push_str(&format!(
            "what the run completed is kept in {}\n",
            staging.display()
        ));
    }
    // The failure is also returned to the caller, which prints it; a log that cannot be
    // written loses only this copy.
    if std::fs::create_dir_all(&dir).is_ok() {
        let _ = io::write_atomic(&dir.join("log.txt"), |w| w.write_all(text.as_bytes()));
    }
}

/// The template as a TOML table (empty without a template).
fn read_template(path: Option<&Path>) -> Result<toml::Table> {
    let Some(path) = path else {
        return Ok(toml::Table::new());
    };
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let text = String::from_utf8(bytes)
        .map_err(|_| Error::bad_file(path, "not a scenario template: expected TOML text"))?;
    let t: toml::Table = toml::from_str(&text).map_err(|e| Error::bad_file(path, e.to_string()))?;
    for key in ["name", "output", "scans"] {
        if t.contains_key(key) {
            return Err(Error::bad_file(
                path,
                format!("a template sets no '{key}': it comes from the dataset"),
            ));
        }
    }
    Ok(t)
}

/// `dataset_description.json` of the derivatives, written atomically (parallel subject jobs
/// each write the same content; the last rename wins and no reader sees a partial file).
pub fn write_description(out: &Path, command: &str) -> Result<()> {
    let d = serde_json::json!({
        "Name": "ventrack ventricle tracking",
        "BIDSVersion": "1.9.0",
        "DatasetType": "derivative",
        "GeneratedBy": [{
            "Name": "ventrack",
            "Version": env!("CARGO_PKG_VERSION"),
            "Description": "ventricle segmentation, level-set boundaries, FEMWARP mesh tracking",
            "CommandLine": command,
        }],
    });
    let text = serde_json::to_string_pretty(&d).map_err(|e| Error::Failed(e.to_string()))?;
    let path = out.join("dataset_description.json");
    io::write_atomic(&path, |w| w.write_all(text.as_bytes()))
}
