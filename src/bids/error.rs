//! The typed causes of the cohort command's errors: a BIDS dataset that breaks the layout
//! ventrack reads, and subjects that cannot be tracked.

use std::path::PathBuf;

/// Why a BIDS dataset or a subject of it cannot be processed.
#[derive(Debug, thiserror::Error)]
pub enum BidsError {
    /// The dataset root has no `sub-<label>` folder.
    #[error("{}: no sub-<label> folder: not a BIDS dataset", root.display())]
    NoSubjects {
        /// The dataset root.
        root: PathBuf,
    },
    /// A `--participant-label` that names no subject of the dataset.
    #[error("participant label '{label}' is not in the dataset (sub-{label} is missing)")]
    UnknownParticipant {
        /// The label asked for.
        label: String,
    },
    /// A label with characters BIDS does not allow (letters and digits only).
    #[error("'{label}': a BIDS label has letters and digits only")]
    BadLabel {
        /// The label.
        label: String,
    },
    /// A session folder with no image of the asked suffix, or more than one.
    #[error("{}: expected one {suffix} image (.nii or .nii.gz) in anat/, found {found}", session.display())]
    SessionImage {
        /// The session folder.
        session: PathBuf,
        /// The BIDS suffix asked for.
        suffix: String,
        /// How many candidates were found.
        found: usize,
    },
    /// A TSV table without a column the command needs.
    #[error("no '{column}' column in the header")]
    MissingColumn {
        /// The column.
        column: String,
    },
    /// An `acq_time` that is not an ISO 8601 date-time.
    #[error("line {line}: acq_time '{value}' is not a date-time YYYY-MM-DDThh:mm:ss")]
    BadAcqTime {
        /// 1-based line number.
        line: usize,
        /// The value.
        value: String,
    },
    /// A per-subject override that does not parse.
    #[error("line {line}: column '{column}': {message}")]
    BadOverride {
        /// 1-based line number.
        line: usize,
        /// The column.
        column: String,
        /// What is wrong.
        message: String,
    },
    /// Sessions whose acquisition times do not increase with the session order.
    #[error("sessions {first} and {second} have the same acq_time")]
    SameAcqTime {
        /// The first session.
        first: String,
        /// The second one.
        second: String,
    },
    /// `group` found no subject output to collect.
    #[error("{}: no sub-<label>/*_desc-ventricles_volumes.tsv: run the participant level first", out.display())]
    NothingToCollect {
        /// The output folder.
        out: PathBuf,
    },
    /// Some subjects failed; the others finished.
    #[error("{failed} of {total} subjects failed: {}", labels.join(", "))]
    SubjectsFailed {
        /// Failed subjects.
        failed: usize,
        /// Subjects processed.
        total: usize,
        /// Their labels.
        labels: Vec<String>,
    },
}

impl BidsError {
    /// 2 for a dataset that breaks the layout (bad input), 1 when subjects failed at run time.
    pub fn exit_code(&self) -> i32 {
        match self {
            BidsError::SubjectsFailed { .. } => 1,
            _ => 2,
        }
    }
}
