//! `ventrack bids BIDS_ROOT OUT_DIR participant|group`: the BIDS-App convention. The
//! participant level tracks each selected subject (a failure stays with its subject: the
//! others finish, then the exit code is 1); the group level writes the cohort table and plot.

use crate::bids::{self, BidsError, Outcome, ParticipantOptions};
use crate::Result;
use std::path::PathBuf;

/// The analysis level (BIDS Apps).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Level {
    /// Track every selected subject.
    Participant,
    /// Collect the cohort's volume table and plot.
    Group,
}

/// Arguments of `ventrack bids`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The BIDS dataset (sub-<label>/ses-<label>/anat/*_<suffix>.nii[.gz]).
    pub bids_root: PathBuf,
    /// The derivatives folder (written only under OUT_DIR/sub-<label>/ and OUT_DIR/group/).
    pub out_dir: PathBuf,
    /// participant or group.
    #[arg(value_enum)]
    pub level: Level,
    /// Subjects to run (labels, with or without `sub-`); default every subject.
    #[arg(long = "participant-label", num_args = 1..)]
    pub participant_label: Vec<String>,
    /// Scenario template: a TOML file with the sections of a scenario ([boundary], [mesh],
    /// [warp], [improve], registration) and a [scan] table of per-scan settings (filter,
    /// threshold, keep, ...); no name, output or scans.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Per-subject overrides: a TSV with participant_id, session_id (n/a: every session) and
    /// any [scan] setting as a column, each cell a TOML value.
    #[arg(long)]
    pub overrides: Option<PathBuf>,
    /// The image suffix to track.
    #[arg(long, default_value = "T1w")]
    pub suffix: String,
    /// No progress output (each subject's log is still written).
    #[arg(long, short)]
    pub quiet: bool,
}

/// Runs `ventrack bids`.
pub fn run(a: Args) -> Result<()> {
    match a.level {
        Level::Group => {
            let n = bids::group(&a.out_dir)?;
            if !a.quiet {
                println!(
                    "{n} subjects collected into {}",
                    a.out_dir.join("group").display()
                );
            }
            Ok(())
        }
        Level::Participant => participant(a),
    }
}

fn participant(a: Args) -> Result<()> {
    let o = ParticipantOptions {
        root: a.bids_root,
        out: a.out_dir,
        labels: a.participant_label,
        template: a.scenario,
        overrides: a.overrides,
        suffix: a.suffix,
        command: std::env::args().collect::<Vec<_>>().join(" "),
        quiet: a.quiet,
    };
    let outcomes = bids::participants(&o)?;
    let mut failed = Vec::new();
    for (label, outcome) in &outcomes {
        match outcome {
            Outcome::Tracked(rows) if !a.quiet => {
                println!("sub-{label}: tracked, {} volume rows", rows.len())
            }
            Outcome::Tracked(_) => {}
            Outcome::Skipped(n) => {
                eprintln!("sub-{label}: skipped: {n} session(s), tracking needs at least two")
            }
            Outcome::Failed(e) => {
                eprintln!("sub-{label}: failed: {e}");
                failed.push(label.clone());
            }
        }
    }
    if failed.is_empty() {
        return Ok(());
    }
    Err(BidsError::SubjectsFailed {
        failed: failed.len(),
        total: outcomes.len(),
        labels: failed,
    }
    .into())
}
