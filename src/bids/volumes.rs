//! Ventricle volumes from the tracked mesh, per component and session: the rows of a subject's
//! `_volumes.tsv` and of the cohort table.

use super::dataset::{Subject, Timing};
use crate::geometry::{Dim, Dimension, Surface};
use crate::io::Table;
use crate::pipeline::Tracking;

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

/// The enclosed measure of every component of a closed surface but the outer one (the
/// component of largest |measure|: the brain or box boundary encloses every ventricle),
/// in the order of [`Surface::components`].
pub fn inner_measures<const D: usize>(s: &Surface<D>) -> Vec<f64>
where
    Dim<D>: Dimension<D>,
{
    let (label, n) = s.components();
    let mut m = vec![0.0; n];
    for (f, &l) in s.facets.chunks_exact(D).zip(&label) {
        m[l as usize] += <Dim<D>>::cone_measure(&s.points, f);
    }
    let m: Vec<f64> = m.into_iter().map(f64::abs).collect();
    let outer = (0..n).max_by(|&a, &b| m[a].total_cmp(&m[b]));
    (0..n).filter(|&c| Some(c) != outer).map(|c| m[c]).collect()
}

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
        for (component, v) in inner_measures(b).into_iter().enumerate() {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Point;

    fn square(c: [f64; 2], h: f64, ccw: bool) -> Vec<Point<2>> {
        let mut v = vec![
            Point::from([c[0] - h, c[1] - h]),
            Point::from([c[0] + h, c[1] - h]),
            Point::from([c[0] + h, c[1] + h]),
            Point::from([c[0] - h, c[1] + h]),
        ];
        if !ccw {
            v.reverse();
        }
        v
    }

    #[test]
    fn inner_components_measure_their_area_whatever_their_orientation() {
        let loops = [
            square([0.0, 0.0], 10.0, true),
            square([-4.0, 0.0], 1.0, false),
            square([4.0, 0.0], 2.0, true),
        ];
        let s = Surface::from_loops(&loops).unwrap();
        let m = inner_measures(&s);
        assert_eq!(m.len(), 2);
        let mut m = m;
        m.sort_by(f64::total_cmp);
        assert!(
            (m[0] - 4.0).abs() < 1e-12 && (m[1] - 16.0).abs() < 1e-12,
            "{m:?}"
        );
    }
}
