//! Reading a BIDS dataset: its subjects, each subject's sessions in acquisition order, and the
//! anatomical image of every session (`sub-<label>/ses-<label>/anat/*_<suffix>.nii[.gz]`).

use super::BidsError;
use crate::io::{self, natural_cmp, Table};
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// One session of a subject.
#[derive(Debug, Clone, PartialEq)]
pub struct Session {
    /// The label (`ses-<label>` without `ses-`).
    pub label: String,
    /// Its anatomical image.
    pub image: PathBuf,
    /// Acquisition time in days since 1970-01-01, from `sessions.tsv`.
    pub acq_days: Option<f64>,
}

/// How the scan times of a subject were found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Timing {
    /// Days since the first session, from `acq_time` in `sub-<label>_sessions.tsv`.
    Days,
    /// The session index (0, 1, ...): no `acq_time` for every session.
    SessionIndex,
}

/// A subject and its sessions, in acquisition order.
#[derive(Debug, Clone, PartialEq)]
pub struct Subject {
    /// The label (`sub-<label>` without `sub-`).
    pub label: String,
    /// The sessions, first to last.
    pub sessions: Vec<Session>,
    /// What the scan times are.
    pub timing: Timing,
}

impl Subject {
    /// The scan time of every session: days since the first, or the session index.
    pub fn times(&self) -> Vec<f64> {
        match self.timing {
            Timing::Days => {
                let first = self.sessions[0].acq_days.unwrap_or(0.0);
                let days = |s: &Session| s.acq_days.unwrap_or(first) - first;
                self.sessions.iter().map(days).collect()
            }
            Timing::SessionIndex => (0..self.sessions.len()).map(|i| i as f64).collect(),
        }
    }
}

/// Checks that a BIDS label has letters and digits only.
pub fn check_label(label: &str) -> std::result::Result<(), BidsError> {
    if label.is_empty() || !label.chars().all(|c| c.is_ascii_alphanumeric()) {
        return Err(BidsError::BadLabel {
            label: label.to_string(),
        });
    }
    Ok(())
}

/// The labels of every `sub-<label>` folder under `root`, in natural order.
pub fn subject_labels(root: &Path) -> Result<Vec<String>> {
    let mut labels = entity_folders(root, "sub-")?;
    if labels.is_empty() {
        return Err(BidsError::NoSubjects {
            root: root.to_path_buf(),
        }
        .into());
    }
    labels.sort_by(|a, b| natural_cmp(a, b));
    Ok(labels)
}

/// The labels of the folders `<prefix><label>` in `dir` (valid labels only).
fn entity_folders(dir: &Path, prefix: &str) -> Result<Vec<String>> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut labels = Vec::new();
    for e in entries {
        let e = e.map_err(|e| Error::io(dir, e))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(label) = name.strip_prefix(prefix) {
            if e.path().is_dir() && check_label(label).is_ok() {
                labels.push(label.to_string());
            }
        }
    }
    Ok(labels)
}

/// Reads subject `label`: its sessions, their images of `suffix` (`T1w`, `CT`) and their order
/// (`acq_time` when every session has one, else the natural order of the labels).
pub fn subject(root: &Path, label: &str, suffix: &str) -> Result<Subject> {
    check_label(label)?;
    let dir = root.join(format!("sub-{label}"));
    if !dir.is_dir() {
        return Err(BidsError::UnknownParticipant {
            label: label.to_string(),
        }
        .into());
    }
    let mut labels = entity_folders(&dir, "ses-")?;
    labels.sort_by(|a, b| natural_cmp(a, b));
    let times = acq_times(&dir.join(format!("sub-{label}_sessions.tsv")))?;
    let mut sessions = Vec::with_capacity(labels.len());
    for ses in labels {
        let image = session_image(&dir.join(format!("ses-{ses}")), label, &ses, suffix)?;
        let acq_days = times.iter().find(|(s, _)| *s == ses).map(|t| t.1);
        sessions.push(Session {
            label: ses,
            image,
            acq_days,
        });
    }
    let timing = if !sessions.is_empty() && sessions.iter().all(|s| s.acq_days.is_some()) {
        sessions.sort_by(|a, b| {
            a.acq_days
                .partial_cmp(&b.acq_days)
                .unwrap_or(a.label.cmp(&b.label))
        });
        check_distinct(&sessions)?;
        Timing::Days
    } else {
        Timing::SessionIndex
    };
    Ok(Subject {
        label: label.to_string(),
        sessions,
        timing,
    })
}

/// Two sessions at one acquisition time cannot be ordered.
fn check_distinct(sessions: &[Session]) -> Result<()> {
    for w in sessions.windows(2) {
        if w[0].acq_days == w[1].acq_days {
            return Err(BidsError::SameAcqTime {
                first: w[0].label.clone(),
                second: w[1].label.clone(),
            }
            .into());
        }
    }
    Ok(())
}

/// The one `sub-<s>_ses-<t>[_...]_<suffix>.nii[.gz]` in `session/anat`.
fn session_image(session: &Path, sub: &str, ses: &str, suffix: &str) -> Result<PathBuf> {
    let anat = session.join("anat");
    let prefix = format!("sub-{sub}_ses-{ses}_");
    let mut found = Vec::new();
    if anat.is_dir() {
        for e in std::fs::read_dir(&anat).map_err(|e| Error::io(&anat, e))? {
            let e = e.map_err(|e| Error::io(&anat, e))?;
            let name = e.file_name().to_string_lossy().into_owned();
            let stem = name
                .strip_suffix(".nii.gz")
                .or_else(|| name.strip_suffix(".nii"));
            if let Some(stem) = stem {
                if name.starts_with(&prefix) && stem.ends_with(&format!("_{suffix}")) {
                    found.push(e.path());
                }
            }
        }
    }
    if found.len() != 1 {
        return Err(BidsError::SessionImage {
            session: session.to_path_buf(),
            suffix: suffix.to_string(),
            found: found.len(),
        }
        .into());
    }
    Ok(found.remove(0))
}

/// `(session label, days)` of every session with an `acq_time` in `sessions.tsv` (none when
/// the file is absent).
fn acq_times(path: &Path) -> Result<Vec<(String, f64)>> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let table = io::read_tsv(path)?;
    sessions_acq_times(&table).map_err(|e| Error::from(e).in_file(path))
}

/// The `acq_time` column of a sessions table, in days.
fn sessions_acq_times(t: &Table) -> std::result::Result<Vec<(String, f64)>, BidsError> {
    if t.column("session_id").is_none() {
        return Err(BidsError::MissingColumn {
            column: "session_id".into(),
        });
    }
    let mut out = Vec::new();
    for r in 0..t.rows.len() {
        let (Some(id), Some(v)) = (t.get(r, "session_id"), t.get(r, "acq_time")) else {
            continue;
        };
        let days = days_of(v).ok_or_else(|| BidsError::BadAcqTime {
            line: r + 2,
            value: v.to_string(),
        })?;
        out.push((id.strip_prefix("ses-").unwrap_or(id).to_string(), days));
    }
    Ok(out)
}

/// Days since 1970-01-01 of an ISO 8601 date or date-time (`YYYY-MM-DD[Thh:mm[:ss[.f]]][Z]`;
/// BIDS writes local times without a zone, which are read as they are).
pub fn days_of(s: &str) -> Option<f64> {
    let s = s.trim().trim_end_matches('Z');
    let (date, time) = s.split_once('T').unwrap_or((s, "00:00:00"));
    let d: Vec<&str> = date.split('-').collect();
    let [y, m, day] = d[..] else { return None };
    let (y, m, day): (i64, u32, u32) = (y.parse().ok()?, m.parse().ok()?, day.parse().ok()?);
    if !(1..=12).contains(&m) || !(1..=31).contains(&day) {
        return None;
    }
    let t: Vec<&str> = time.split(':').collect();
    if t.len() < 2 || t.len() > 3 {
        return None;
    }
    let h: f64 = t[0].parse().ok()?;
    let min: f64 = t[1].parse().ok()?;
    let sec: f64 = t.get(2).map_or(Some(0.0), |v| v.parse().ok())?;
    if !(0.0..24.0).contains(&h) || !(0.0..60.0).contains(&min) || !(0.0..61.0).contains(&sec) {
        return None;
    }
    Some(days_from_civil(y, m, day) as f64 + (h * 3600.0 + min * 60.0 + sec) / 86400.0)
}

/// Days from 1970-01-01 to a proleptic Gregorian date (H. Hinnant's algorithm).
fn days_from_civil(y: i64, m: u32, d: u32) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m as i64 + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d as i64 - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146097 + doe - 719468
}

#[cfg(test)]
mod tests {
    use super::*;

    fn touch(p: &Path) {
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, b"").unwrap();
    }

    #[test]
    fn dates_count_days_across_leap_years() {
        assert_eq!(days_of("1970-01-01"), Some(0.0));
        assert_eq!(days_of("2000-03-01T00:00:00"), Some(11017.0));
        let a = days_of("2020-02-28T12:00:00").unwrap();
        let b = days_of("2020-03-01T12:00:00").unwrap();
        assert_eq!(b - a, 2.0, "2020 is a leap year");
        assert_eq!(
            days_of("2021-01-01T06:00:00.25Z").map(|d| (d.fract() * 86400.0).round()),
            Some(21600.0)
        );
        for bad in ["2020-13-01", "2020-01-01T25:00", "yesterday", "2020-01"] {
            assert_eq!(days_of(bad), None, "{bad}");
        }
    }

    #[test]
    fn sessions_follow_acq_time_else_natural_order() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        for (sub, ses) in [
            ("01", "10"),
            ("01", "2"),
            ("01", "1"),
            ("02", "b"),
            ("02", "a"),
        ] {
            touch(&root.join(format!(
                "sub-{sub}/ses-{ses}/anat/sub-{sub}_ses-{ses}_T1w.nii.gz"
            )));
        }
        // Without acq_time: natural order, ses-2 before ses-10.
        let s = subject(root, "01", "T1w").unwrap();
        let labels: Vec<&str> = s.sessions.iter().map(|s| s.label.as_str()).collect();
        assert_eq!(labels, ["1", "2", "10"]);
        assert_eq!(
            (s.timing, s.times()),
            (Timing::SessionIndex, vec![0.0, 1.0, 2.0])
        );
        // With acq_time: acquisition order (b before a), days since the first.
        std::fs::write(
            root.join("sub-02/sub-02_sessions.tsv"),
            "session_id\tacq_time\nses-a\t2021-01-11T09:00:00\nses-b\t2021-01-01T09:00:00\n",
        )
        .unwrap();
        let s = subject(root, "02", "T1w").unwrap();
        let labels: Vec<&str> = s.sessions.iter().map(|s| s.label.as_str()).collect();
        assert_eq!(labels, ["b", "a"]);
        assert_eq!((s.timing, s.times()), (Timing::Days, vec![0.0, 10.0]));
        assert_eq!(subject_labels(root).unwrap(), ["01", "02"]);
    }

    #[test]
    fn layout_errors_are_bad_input_naming_where() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        assert_eq!(subject_labels(root).unwrap_err().exit_code(), 2);
        touch(&root.join("sub-01/ses-1/anat/sub-01_ses-1_T2w.nii.gz"));
        let e = subject(root, "01", "T1w").unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(
            e.to_string().contains("ses-1") && e.to_string().contains("found 0"),
            "{e}"
        );
        assert_eq!(subject(root, "9", "T1w").unwrap_err().exit_code(), 2);
        assert_eq!(subject(root, "0_1", "T1w").unwrap_err().exit_code(), 2);
        std::fs::write(
            root.join("sub-01/sub-01_sessions.tsv"),
            "session_id\tacq_time\nses-1\tnoon\n",
        )
        .unwrap();
        let e = subject(root, "01", "T2w").unwrap_err();
        assert!(
            e.to_string().contains("sub-01_sessions.tsv") && e.to_string().contains("line 2"),
            "{e}"
        );
    }
}
