//! Scenarios: a TOML file that describes one patient's scans over time and how to process
//! them. Its sections are the library's option types ([`TrackConfig`]'s fields), so the file,
//! the library and the command line share their defaults.

use super::{BoundaryConfig, MeshConfig, TrackConfig, TrackError};
use crate::image::LeakTest;
use crate::quality::ImproveOptions;
use crate::warp::WarpOptions;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

mod check;
pub(crate) use check::Lines;

/// A scenario file. Paths inside are relative to the file's folder.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name, used in the report.
    pub name: String,
    /// What the scenario shows.
    #[serde(default)]
    pub description: String,
    /// Output folder (relative to the scenario file).
    pub output: PathBuf,
    /// The scans, in time order; at least two.
    pub scans: Vec<ScanEntry>,
    /// Rigid registration of every later scan to the first.
    #[serde(default)]
    pub registration: bool,
    /// How boundaries are found and sampled.
    #[serde(default)]
    pub boundary: BoundaryConfig,
    /// Initial mesh controls.
    #[serde(default)]
    pub mesh: MeshConfig,
    /// FEMWARP and the step control.
    #[serde(default)]
    pub warp: WarpOptions,
    /// Mesh quality improvement after each step.
    #[serde(default)]
    pub improve: ImproveOptions,
    /// The leak test of the seeded segmentations.
    #[serde(default)]
    pub leak: LeakTest,
    /// The file and the line of each field, for the checks that need the images.
    #[serde(skip)]
    pub(crate) origin: Origin,
}

/// Where a scenario came from: its file and the line of each field given.
#[derive(Debug, Clone, Default)]
pub(crate) struct Origin {
    /// The scenario file.
    pub(crate) path: PathBuf,
    /// The line of each field.
    pub(crate) lines: Lines,
}

/// One scan: an image, stack, NIfTI volume or DICOM folder at a time after treatment.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScanEntry {
    /// The image file or folder.
    pub file: PathBuf,
    /// Time of the scan (days or months after treatment; any unit, used as the series time).
    pub time: f64,
    /// Mean filter size k (k x k or k x k x k); none when absent.
    #[serde(default)]
    pub filter: Option<usize>,
    /// Threshold for the ventricles; Otsu's when absent.
    #[serde(default)]
    pub threshold: Option<f64>,
    /// The ventricles are brighter than the threshold (default: darker, as CSF on CT and T1).
    #[serde(default)]
    pub above: bool,
    /// Seed voxels (column, row[, slice]) inside the ventricles; when empty, the largest
    /// components that do not touch the image border are kept.
    #[serde(default)]
    pub seeds: Vec<Vec<usize>>,
    /// Without seeds: how many of the largest components off the border are ventricles.
    #[serde(default = "one")]
    pub keep: usize,
    /// Without seeds, at a later time: the ventricles are the components of the threshold mask
    /// that follow the previous time's ventricles (default); `false`: the `keep` largest.
    #[serde(default = "yes")]
    pub follow: bool,
    /// Threshold of the brain mask (tissue above it); Otsu's when absent.
    #[serde(default)]
    pub brain_threshold: Option<f64>,
    /// Voxel spacing for formats that carry none.
    #[serde(default)]
    pub spacing: Option<Vec<f64>>,
    /// The true ventricle mask, when known (phantoms): the report measures the tracked boundary
    /// against it.
    #[serde(default)]
    pub truth: Option<PathBuf>,
}

fn one() -> usize {
    1
}

fn yes() -> bool {
    true
}

impl Scenario {
    /// Parses a scenario; unknown fields and values out of range are errors that name the
    /// field and its line.
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let mut s: Scenario =
            toml::from_str(text).map_err(|e| Error::bad_file(path, e.to_string()))?;
        s.origin = Origin {
            path: path.to_path_buf(),
            lines: Lines::of(text),
        };
        s.check().map_err(|e| Error::from(e).in_file(path))?;
        Ok(s)
    }

    /// Reads a scenario file and makes its paths absolute (relative to the file's folder).
    pub fn load(path: &Path) -> Result<Self> {
        let bytes = crate::io::read_input(path)?;
        let text =
            String::from_utf8(bytes).map_err(|_| Error::from(TrackError::NotText).in_file(path))?;
        let mut s = Self::parse(&text, path)?;
        let base = path.parent().unwrap_or(Path::new("."));
        s.output = base.join(&s.output);
        for scan in &mut s.scans {
            scan.file = base.join(&scan.file);
            if let Some(t) = &scan.truth {
                scan.truth = Some(base.join(t));
            }
        }
        Ok(s)
    }

    /// The settings of the run, as the library takes them.
    pub fn config(&self) -> TrackConfig {
        TrackConfig {
            registration: self.registration,
            boundary: self.boundary.clone(),
            mesh: self.mesh.clone(),
            warp: self.warp,
            improve: self.improve,
            leak: self.leak,
        }
    }

    fn check(&self) -> std::result::Result<(), TrackError> {
        let lines = &self.origin.lines;
        if self.output.as_os_str().is_empty() {
            let rule = "a folder (empty, it would write into the scenario's own folder)";
            return Err(lines.refuse("output", rule, "\"\""));
        }
        if self.scans.len() < 2 {
            return Err(TrackError::TooFewScans {
                found: self.scans.len(),
            });
        }
        check::check(self, lines)
    }

    /// The refusal of `field`'s value `found`, which breaks `rule`, naming its line and the
    /// scenario file (for the checks made once the images are read).
    pub(crate) fn refuse(
        &self,
        field: &str,
        rule: impl Into<String>,
        found: impl std::fmt::Display,
    ) -> Error {
        Error::from(self.origin.lines.refuse(field, rule, found)).in_file(&self.origin.path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
name = "test"
output = "out"

[[scans]]
file = "t0.png"
time = 0

[[scans]]
file = "t1.png"
time = 3
filter = 4
threshold = 20
"#;

    #[test]
    fn minimal_scenario_gets_defaults() {
        let s = Scenario::parse(MINIMAL, Path::new("s.toml")).unwrap();
        assert_eq!(s.scans.len(), 2);
        assert_eq!(s.scans[1].filter, Some(4));
        assert_eq!(s.boundary.spacing, None);
        assert_eq!(s.boundary.spacing_or(0.8), 0.8);
        assert_eq!(s.boundary.method, super::super::BoundaryMethod::LevelSet);
        assert_eq!(s.warp.schedule, crate::warp::Schedule::Auto);
        assert_eq!(s.improve.method, crate::quality::Method::All);
    }

    #[test]
    fn unknown_field_names_its_line() {
        let text = MINIMAL.replace("filter = 4", "filtre = 4");
        let e = Scenario::parse(&text, Path::new("s.toml")).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("s.toml") && msg.contains("line 12") && msg.contains("filtre"),
            "{msg}"
        );
        assert_eq!(e.exit_code(), 2);
    }

    #[test]
    fn an_empty_output_or_a_binary_file_is_refused() {
        let text = MINIMAL.replace("output = \"out\"", "output = \"\"");
        let e = Scenario::parse(&text, Path::new("s.toml")).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("output"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let png = dir.path().join("image.png");
        std::fs::write(&png, [0x89u8, b'P', b'N', b'G', 0xff, 0xfe]).unwrap();
        let e = Scenario::load(&png).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(
            e.to_string().contains("image.png") && e.to_string().contains(".toml"),
            "{e}"
        );
    }

    #[test]
    fn removed_vertex_counts_point_to_spacing() {
        for field in ["vertices", "brain_vertices"] {
            let text = format!("{MINIMAL}\n[boundary]\n{field} = 100\n");
            let e = Scenario::parse(&text, Path::new("s.toml")).unwrap_err();
            let msg = e.to_string();
            assert_eq!(e.exit_code(), 2);
            assert!(
                msg.contains("s.toml") && msg.contains(field) && msg.contains("spacing"),
                "{msg}"
            );
        }
        let text = format!("{MINIMAL}\n[boundary]\nspacing = 0.75\n");
        let s = Scenario::parse(&text, Path::new("s.toml")).unwrap();
        assert_eq!(s.boundary.spacing, Some(0.75));
        let text = format!("{MINIMAL}\n[boundary]\nspacing = -1\n");
        assert_eq!(
            Scenario::parse(&text, Path::new("s.toml"))
                .unwrap_err()
                .exit_code(),
            2
        );
    }

    #[test]
    fn bad_values_are_rejected() {
        let text = MINIMAL.replace("time = 3", "time = 0");
        assert!(Scenario::parse(&text, Path::new("s.toml"))
            .unwrap_err()
            .to_string()
            .contains("must increase"));
        let text = format!("{MINIMAL}\n[mesh]\nmin_angle = 50\n");
        assert!(Scenario::parse(&text, Path::new("s.toml")).is_err());
    }
}
