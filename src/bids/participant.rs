//! The participant level: one subject's sessions tracked as one scenario, its results published
//! under `OUT_DIR/sub-<label>/` with BIDS entities in every name.
//!
//! The run goes to a hidden staging folder (`sub-<label>/.ventrack/`, the usual output folder
//! of `ventrack run`); when it completes, its meshes and boundaries are renamed into the BIDS
//! layout and the staging folder is removed. A run that fails keeps its staging folder (what it
//! completed) and the log says so.

use super::dataset::{Subject, Timing};
use super::names::{session_file, subject_file};
use super::volumes::{ventricle_volumes, VolumeRow};
use super::BidsError;
use crate::geometry::{Dim, Dimension};
use crate::io::record::Provenance;
use crate::io::{self, Table};
use crate::levelset::Contour;
use crate::pipeline::{
    checksum, prepare, track, Figures, Mesher, OutputFolder, Reached, RunOptions, Scan, Scans,
    Scenario, Segmented, Sink, Start, Step,
};
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// The scenario of one subject: the template's sections and per-scan defaults (its `[scan]`
/// table), one scan per session at its time, and the overrides of `(subject, session)`.
pub fn scenario(
    subject: &Subject,
    template: &toml::Table,
    overrides: Option<&Table>,
    out: &Path,
) -> Result<(Scenario, String)> {
    let mut doc = template.clone();
    let defaults = match doc.remove("scan") {
        Some(toml::Value::Table(t)) => t,
        Some(_) => return Err(Error::BadInput("template: [scan] must be a table".into())),
        None => toml::Table::new(),
    };
    let name = format!("sub-{}", subject.label);
    doc.insert("name".into(), name.clone().into());
    doc.entry("description").or_insert_with(|| {
        format!(
            "BIDS subject sub-{}, {} sessions",
            subject.label,
            subject.sessions.len()
        )
        .into()
    });
    doc.insert(
        "output".into(),
        staging(out, &subject.label)
            .to_string_lossy()
            .as_ref()
            .into(),
    );
    let mut scans = Vec::with_capacity(subject.sessions.len());
    for (s, time) in subject.sessions.iter().zip(subject.times()) {
        let mut scan = defaults.clone();
        scan.insert("file".into(), s.image.to_string_lossy().as_ref().into());
        scan.insert("time".into(), time.into());
        if let Some(t) = overrides {
            apply_overrides(&mut scan, t, &subject.label, &s.label)?;
        }
        scans.push(toml::Value::Table(scan));
    }
    doc.insert("scans".into(), toml::Value::Array(scans));
    let text = toml::to_string(&doc).map_err(|e| Error::Failed(format!("{name}: {e}")))?;
    let s = Scenario::parse(
        &text,
        Path::new(&format!("{name} (scenario from the template)")),
    )?;
    Ok((s, text))
}

/// Sets the cells of the overrides row of `(sub, ses)` (or of `sub` with `session_id` `n/a`)
/// in a scan's table; every cell is a TOML value (`120`, `3`, `[[20, 31, 12]]`).
fn apply_overrides(scan: &mut toml::Table, t: &Table, sub: &str, ses: &str) -> Result<()> {
    for r in 0..t.rows.len() {
        let pid = t.get(r, "participant_id");
        let sid = t.get(r, "session_id");
        let mine = pid.map(|p| p.strip_prefix("sub-").unwrap_or(p)) == Some(sub)
            && sid.is_none_or(|s| s.strip_prefix("ses-").unwrap_or(s) == ses);
        if !mine {
            continue;
        }
        for (c, column) in t.header.iter().enumerate() {
            let cell = &t.rows[r][c];
            if column == "participant_id" || column == "session_id" || cell == "n/a" {
                continue;
            }
            let bad = |message: String| BidsError::BadOverride {
                line: r + 2,
                column: column.clone(),
                message,
            };
            let mut v: toml::Table =
                toml::from_str(&format!("v = {cell}")).map_err(|e| bad(e.message().to_string()))?;
            let value = v.remove("v").ok_or_else(|| bad("no value".into()))?;
            scan.insert(column.clone(), value);
        }
    }
    Ok(())
}

/// The staging folder of a subject's run.
pub fn staging(out: &Path, label: &str) -> PathBuf {
    out.join(format!("sub-{label}")).join(".ventrack")
}

/// Tracks one subject and publishes its derivatives; returns the rows of its volume table.
pub fn participant(
    subject: &Subject,
    template: &toml::Table,
    overrides: Option<&Table>,
    out: &Path,
    template_file: Option<&Path>,
    quiet: bool,
) -> Result<Vec<VolumeRow>> {
    let dir = out.join(format!("sub-{}", subject.label));
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let (s, text) = scenario(subject, template, overrides, out)?;
    write_text(&subject_file(&dir, &subject.label, "scenario.toml"), &text)?;
    let opts = RunOptions {
        force: true,
        quiet,
        provenance: Some(provenance(&s, template_file)?),
        ..RunOptions::default()
    };
    match prepare(&s)? {
        Scans::D2(_) => Err(Error::BadInput(format!(
            "sub-{}: the images are 2D; BIDS anatomical images are volumes",
            subject.label
        ))),
        Scans::D3(scans) => run_subject(subject, &s, &scans, &opts, &dir),
    }
}

/// The program, the command line, the subject's resolved scenario and the template's checksum.
fn provenance(s: &Scenario, template_file: Option<&Path>) -> Result<Provenance> {
    let settings = serde_json::to_value(s)
        .map_err(|e| Error::Failed(format!("the resolved settings: {e}")))?;
    Ok(Provenance {
        version: format!("ventrack {}", env!("CARGO_PKG_VERSION")),
        command_line: std::env::args().collect(),
        settings,
        inputs: template_file
            .map(checksum)
            .transpose()?
            .into_iter()
            .collect(),
    })
}

fn run_subject<const D: usize>(
    subject: &Subject,
    s: &Scenario,
    scans: &[Scan<D>],
    opts: &RunOptions,
    dir: &Path,
) -> Result<Vec<VolumeRow>>
where
    Dim<D>: Dimension<D> + Contour<D> + Mesher<D> + Figures<D>,
{
    let folder = OutputFolder::create(&s.output, &s.name, &s.description, opts)?;
    let mut sink = MaskSink {
        inner: folder,
        subject,
        dir,
    };
    let timing = match subject.timing {
        Timing::Days => "times are days since the first session (acq_time)",
        Timing::SessionIndex => "times are session indices: no acq_time for every session",
    };
    Sink::<D>::note(
        &mut sink,
        &format!("sub-{}: {} sessions; {timing}", subject.label, scans.len()),
    );
    let tracking = track(scans, &s.config(), &mut sink)?;
    let rows = ventricle_volumes(subject, &tracking);
    let meshes = sink.inner.time_meshes().to_vec();
    drop(sink);
    publish(subject, &s.output, dir, &meshes)?;
    Ok(rows)
}

/// The output folder, plus a NIfTI ventricle mask per session under its BIDS name.
struct MaskSink<'a> {
    inner: OutputFolder,
    subject: &'a Subject,
    dir: &'a Path,
}

impl<const D: usize> Sink<D> for MaskSink<'_>
where
    Dim<D>: Dimension<D> + Figures<D>,
{
    fn note(&mut self, line: &str) {
        Sink::<D>::note(&mut self.inner, line);
    }
    fn stage(&mut self, what: &str) {
        Sink::<D>::stage(&mut self.inner, what);
    }
    fn scans(&mut self, scans: &[Scan<D>], segmented: &[Segmented]) -> Result<()> {
        self.inner.scans(scans, segmented)?;
        for (ses, d) in self.subject.sessions.iter().zip(segmented) {
            let anat = self.dir.join(format!("ses-{}", ses.label)).join("anat");
            std::fs::create_dir_all(&anat).map_err(|e| Error::io(&anat, e))?;
            let name = session_file(&anat, &self.subject.label, &ses.label, "mask.nii.gz");
            io::write_mask(&name, &d.ventricles)?;
        }
        Ok(())
    }
    fn initial(&mut self, s: &Start<'_, D>) -> Result<()> {
        self.inner.initial(s)
    }
    fn step(&mut self, s: &Step<'_, D>) -> Result<()> {
        self.inner.step(s)
    }
    fn time(&mut self, r: &Reached<'_, D>) -> Result<()> {
        self.inner.time(r)
    }
    fn record(&mut self, r: &crate::io::record::Record) -> Result<()> {
        Sink::<D>::record(&mut self.inner, r)
    }
    fn finish(&mut self, r: &crate::io::record::Record) -> Result<()> {
        Sink::<D>::finish(&mut self.inner, r)
    }
}

/// Links a finished run's per-session meshes and boundaries, and moves its report, record and
/// log, into the BIDS names; writes the series; removes the staging folder. `meshes` is the
/// mesh file (relative to the staging folder) at every scan time, with its time.
fn publish(subject: &Subject, staging: &Path, dir: &Path, meshes: &[(f64, String)]) -> Result<()> {
    let sub = &subject.label;
    let mut series = Vec::new();
    let mut boundaries = Vec::new();
    for (t, (ses, (time, mesh))) in subject.sessions.iter().zip(meshes).enumerate() {
        let anat = dir.join(format!("ses-{}", ses.label)).join("anat");
        for (from, what, list) in [
            (mesh.clone(), "mesh.vtu", &mut series),
            (
                format!("boundary_{t:03}.vtp"),
                "boundary.vtp",
                &mut boundaries,
            ),
        ] {
            let to = session_file(&anat, sub, &ses.label, what);
            link(&staging.join(from), &to)?;
            list.push((*time, relative(dir, &to)));
        }
    }
    io::write_pvd(&subject_file(dir, sub, "series.pvd"), &series)?;
    io::write_pvd(&subject_file(dir, sub, "boundary.pvd"), &boundaries)?;
    for (from, what) in [("report.md", "report.md"), ("quality.json", "quality.json")] {
        link(&staging.join(from), &subject_file(dir, sub, what))?;
    }
    link(&staging.join("log.txt"), &dir.join("log.txt"))?;
    std::fs::remove_dir_all(staging).map_err(|e| Error::io(staging, e))
}

/// `to` becomes `from`'s content: a hard link (no copy; one step file can be the mesh of two
/// times), or a copy where the file system has no links. An older `to` is replaced.
fn link(from: &Path, to: &Path) -> Result<()> {
    if to.exists() {
        std::fs::remove_file(to).map_err(|e| Error::io(to, e))?;
    }
    if std::fs::hard_link(from, to).is_ok() {
        return Ok(());
    }
    std::fs::copy(from, to)
        .map(|_| ())
        .map_err(|e| Error::io(from, e))
}

/// `path` relative to `dir`, with `/` separators (as `.pvd` files reference their parts).
fn relative(dir: &Path, path: &Path) -> String {
    let rel = path.strip_prefix(dir).unwrap_or(path);
    rel.components()
        .map(|c| c.as_os_str().to_string_lossy())
        .collect::<Vec<_>>()
        .join("/")
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    io::write_atomic(path, |w| w.write_all(text.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bids::Session;

    fn subject() -> Subject {
        let session = |label: &str, days| Session {
            label: label.into(),
            image: PathBuf::from(format!(
                "/d/sub-01/ses-{label}/anat/sub-01_ses-{label}_T1w.nii.gz"
            )),
            acq_days: Some(days),
        };
        Subject {
            label: "01".into(),
            sessions: vec![session("a", 100.0), session("b", 130.5)],
            timing: Timing::Days,
        }
    }

    #[test]
    fn the_scenario_is_the_template_with_one_scan_per_session_and_its_overrides() {
        let template: toml::Table =
            toml::from_str("[scan]\nthreshold = 100\nkeep = 2\n[mesh]\nsize = 2.0\n").unwrap();
        let overrides = Table::parse(
            "participant_id\tsession_id\tthreshold\tseeds\nsub-01\tses-b\t90\t[[3, 4, 5]]\nsub-02\tn/a\t70\tn/a\n",
        )
        .unwrap();
        let (s, text) = scenario(&subject(), &template, Some(&overrides), Path::new("/o")).unwrap();
        assert_eq!(s.name, "sub-01");
        assert_eq!(s.output, Path::new("/o/sub-01/.ventrack"));
        assert_eq!(s.mesh.size, Some(2.0));
        let times: Vec<f64> = s.scans.iter().map(|x| x.time).collect();
        assert_eq!(times, [0.0, 30.5]);
        assert_eq!((s.scans[0].threshold, s.scans[0].keep), (Some(100.0), 2));
        assert_eq!(s.scans[1].threshold, Some(90.0));
        assert_eq!(s.scans[1].seeds, vec![vec![3, 4, 5]]);
        assert!(s.scans[0].seeds.is_empty());
        // The text written beside the results is the same scenario.
        let again = Scenario::parse(&text, Path::new("x.toml")).unwrap();
        assert_eq!(again.scans.len(), 2);
    }

    #[test]
    fn a_bad_override_names_its_line_and_column() {
        let overrides =
            Table::parse("participant_id\tsession_id\tthreshold\nsub-01\tses-a\tninety\n").unwrap();
        let e = scenario(
            &subject(),
            &toml::Table::new(),
            Some(&overrides),
            Path::new("/o"),
        )
        .unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(
            e.to_string().contains("line 2") && e.to_string().contains("threshold"),
            "{e}"
        );
        let typo =
            Table::parse("participant_id\tsession_id\tthreshhold\nsub-01\tses-a\t90\n").unwrap();
        let e = scenario(
            &subject(),
            &toml::Table::new(),
            Some(&typo),
            Path::new("/o"),
        )
        .unwrap_err();
        assert!(e.to_string().contains("threshhold"), "{e}");
    }
}
