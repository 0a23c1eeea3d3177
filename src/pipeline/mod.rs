//! Scenarios: a TOML file that describes one patient's scans over time and how to process them,
//! and the run of Algorithm 1 over them (register -> denoise -> segment -> boundaries with
//! correspondence -> initial mesh -> for each later time: warp with step control, improve each
//! step -> write).

use crate::meshing::RegionMode;
use crate::quality::ImproveOptions;
use crate::warp::WarpOptions;
use crate::{Error, Result};
use serde::Deserialize;
use std::path::{Path, PathBuf};

mod error;
mod run;

pub use error::TrackError;

pub use run::{run, RunOptions, RunSummary};

/// A scenario file. Paths inside are relative to the file's folder.
#[derive(Debug, Clone, Deserialize)]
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
    pub scans: Vec<Scan>,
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
}

/// One scan: an image, stack, NIfTI volume or DICOM folder at a time after treatment.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scan {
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

/// How the boundaries are found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum BoundaryMethod {
    /// Trace each time's segmentation independently and resample it (Simulations 1 and 2).
    Traced,
    /// Carry the first time's vertices to each later segmentation by the constant-speed
    /// normal evolution of the level set (Simulation 3).
    #[default]
    LevelSet,
}

/// Boundary controls.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundaryConfig {
    /// Traced or level set.
    #[serde(default)]
    pub method: BoundaryMethod,
    /// Vertices per ventricle boundary component (the paper used 225).
    #[serde(default = "default_vertices")]
    pub vertices: usize,
    /// Vertices on the outer brain boundary.
    #[serde(default = "default_brain_vertices")]
    pub brain_vertices: usize,
    /// Track the outer brain boundary too (it grows in the paper's Fig. 14); when false it is
    /// held fixed.
    #[serde(default = "yes")]
    pub track_brain: bool,
    /// The outer boundary of the domain: the brain mask's, or a box inset from the image border
    /// (for crops that hold brain tissue up to their border); the box is held fixed.
    #[serde(default)]
    pub outer: Outer,
    /// Inset of the box from the image border, in voxels (`outer = "box"`).
    #[serde(default = "default_margin")]
    pub box_margin: usize,
    /// Constant-speed evolution stops after this many iterations without a lower symmetric
    /// difference with the target segmentation.
    #[serde(default = "default_patience")]
    pub patience: usize,
    /// Correspondence: largest distance of a carried vertex to the target boundary (voxels).
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// Correspondence: bound on the change of the extremes of the relative vertex spacing.
    #[serde(default = "default_spacing_ratio")]
    pub max_spacing_ratio: f64,
}

/// The outer boundary of the meshed domain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Outer {
    /// The brain mask's boundary (threshold, hole filling, largest component).
    #[default]
    Brain,
    /// A box inset `box_margin` voxels from the image border, held fixed.
    Box,
}

impl Default for BoundaryConfig {
    fn default() -> Self {
        BoundaryConfig {
            method: BoundaryMethod::default(),
            vertices: default_vertices(),
            brain_vertices: default_brain_vertices(),
            track_brain: true,
            outer: Outer::default(),
            box_margin: default_margin(),
            patience: default_patience(),
            tolerance: default_tolerance(),
            max_spacing_ratio: default_spacing_ratio(),
        }
    }
}

/// Initial mesh controls.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshConfig {
    /// Minimum angle in degrees (2D).
    #[serde(default = "default_min_angle")]
    pub min_angle: f64,
    /// Target edge length near the ventricles (world units; in 3D the lattice spacing); when
    /// absent, from the boundary spacing in 2D and twice the voxel size in 3D.
    #[serde(default)]
    pub size: Option<f64>,
    /// Grading: the edge length grows as `h0 + grade * d` with the distance `d` to the
    /// boundary (0 = uniform). When absent: 0.3 in 2D, 0 (the uniform lattice) in 3D.
    #[serde(default)]
    pub grade: Option<f64>,
    /// Holes or a CSF region.
    #[serde(default)]
    pub regions: RegionMode,
}

impl Default for MeshConfig {
    fn default() -> Self {
        MeshConfig {
            min_angle: default_min_angle(),
            size: None,
            grade: None,
            regions: RegionMode::default(),
        }
    }
}

fn default_vertices() -> usize {
    225
}
fn default_brain_vertices() -> usize {
    200
}
fn one() -> usize {
    1
}
fn default_margin() -> usize {
    2
}
fn default_patience() -> usize {
    5
}
fn default_tolerance() -> f64 {
    0.1
}
fn default_spacing_ratio() -> f64 {
    2.0
}
fn yes() -> bool {
    true
}
fn default_min_angle() -> f64 {
    30.0
}
/// The 2D mesher's default grading.
pub const DEFAULT_GRADE_2D: f64 = 0.3;

impl MeshConfig {
    /// The grading in dimension `dim`: as given, else 0.3 in 2D and 0 in 3D.
    pub fn grade(&self, dim: usize) -> f64 {
        self.grade
            .unwrap_or(if dim == 2 { DEFAULT_GRADE_2D } else { 0.0 })
    }
}

impl Scenario {
    /// Parses a scenario; unknown fields and bad values are errors that name the line.
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let s: Scenario = toml::from_str(text).map_err(|e| Error::bad_file(path, e.to_string()))?;
        s.check().map_err(|m| Error::bad_file(path, m))?;
        Ok(s)
    }

    /// Reads a scenario file and makes its paths absolute (relative to the file's folder).
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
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

    fn check(&self) -> std::result::Result<(), String> {
        if self.scans.len() < 2 {
            return Err(format!(
                "a scenario needs at least two scans, found {}",
                self.scans.len()
            ));
        }
        for w in self.scans.windows(2) {
            if w[1].time.is_nan() || w[1].time <= w[0].time {
                return Err(format!(
                    "scan times must increase: {} is followed by {}",
                    w[0].time, w[1].time
                ));
            }
        }
        for s in &self.scans {
            if s.filter == Some(0) {
                return Err(format!(
                    "{}: filter size must be at least 1",
                    s.file.display()
                ));
            }
        }
        for s in &self.scans {
            if s.keep == 0 {
                return Err(format!("{}: keep must be at least 1", s.file.display()));
            }
        }
        if let Some(h) = self.mesh.size {
            if !(h.is_finite() && h > 0.0) {
                return Err(format!("mesh.size must be positive, found {h}"));
            }
        }
        if let Some(g) = self.mesh.grade {
            if !(g.is_finite() && g >= 0.0) {
                return Err(format!("mesh.grade must be at least 0, found {g}"));
            }
        }
        if self.boundary.max_spacing_ratio.is_nan() || self.boundary.max_spacing_ratio < 1.0 {
            return Err("boundary.max_spacing_ratio must be at least 1".into());
        }
        if self.boundary.tolerance.is_nan() || self.boundary.tolerance <= 0.0 {
            return Err("boundary.tolerance must be positive".into());
        }
        if self.warp.steps == 0 {
            return Err("warp.steps must be at least 1".into());
        }
        if self.boundary.vertices < 3 {
            return Err("boundary.vertices must be at least 3".into());
        }
        if !(self.mesh.min_angle > 0.0 && self.mesh.min_angle <= 34.0) {
            return Err(format!(
                "mesh.min_angle must be in (0, 34] degrees, found {}",
                self.mesh.min_angle
            ));
        }
        if self.improve.tol.is_nan() || self.improve.tol <= 0.0 {
            return Err("improve.tol must be positive".into());
        }
        Ok(())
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
        assert_eq!(s.boundary.vertices, 225);
        assert_eq!(s.boundary.method, BoundaryMethod::LevelSet);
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
