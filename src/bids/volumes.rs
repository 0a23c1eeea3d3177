//! Ventricle volumes from the tracked mesh, per component and session: the rows of a subject's
//! `_volumes.tsv` and of the cohort table.

use super::dataset::{Subject, Timing};
use crate::geometry::{Dim, Dimension};
use crate::io::Table;
use crate::pipeline::{ventricle_measures, Tracking};

/// One component of one session.
#[derive(Debug, Clone, PartialEq)]
pub struct VolumeRow {
    /// Subject label.
    pub participant: String,
    /// Session label.
    pub session: String,
    /// Session index (0 = first).
    pub index: usize,
    /// Days since the first session, when `acq_time` gives them.
    pub days: Option<f64>,
    /// Ventricle component (0, 1, ...; the same component at every session of a subject).
    pub component: usize,
    /// Its volume from the tracked mesh (mL).
    pub volume_ml: f64,
    /// The segmentation's ventricle volume at this session, all components (mL).
    pub segmented_ml: f64,
}

/// The columns of a volume table.
pub const COLUMNS: [&str; 7] = [
    "participant_id",
    "session_id",
    "session_index",
    "days",
    "component",
    "volume_ml",
    "segmented_ml",
];

/// The volume rows of a tracked subject (mm^3 -> mL).
pub fn ventricle_volumes<const D: usize>(subject: &Subject, t: &Tracking<D>) -> Vec<VolumeRow>
where
    Dim<D>: Dimension<D>,
{
    let times = subject.times();
    let mut rows = Vec::new();
    for (i, (b, ses)) in t.boundaries.iter().zip(&subject.sessions).enumerate() {
        let segmented_ml = t
            .record
            .times
            .get(i)
            .map_or(f64::NAN, |r| r.ventricles_segmented / 1000.0);
        for (component, v) in ventricle_measures(b).into_iter().enumerate() {
            rows.push(VolumeRow {
                participant: subject.label.clone(),
                session: ses.label.clone(),
                index: i,
                days: (subject.timing == Timing::Days).then_some(times[i]),
                component,
                volume_ml: v / 1000.0,
                segmented_ml,
            });
        }
    }
    rows
}

/// The rows as a table (`n/a` for unknown days).
pub fn to_table(rows: &[VolumeRow]) -> Table {
    let rows = rows
        .iter()
        .map(|r| {
            vec![
                format!("sub-{}", r.participant),
                format!("ses-{}", r.session),
                r.index.to_string(),
                r.days.map_or("n/a".into(), |d| format!("{d}")),
                r.component.to_string(),
                format!("{:.6}", r.volume_ml),
                format!("{:.6}", r.segmented_ml),
            ]
        })
        .collect();
    Table {
        header: COLUMNS.iter().map(|c| c.to_string()).collect(),
        rows,
    }
}
