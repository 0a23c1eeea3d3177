//! The settings of a tracking run, one type per concept: the scenario file's sections and the
//! library's [`TrackConfig`] are the same types, so a default lives in one place.

use crate::image::LeakTest;
use crate::meshing::RegionMode;
use crate::quality::ImproveOptions;
use crate::warp::WarpOptions;
use serde::{Deserialize, Serialize};

/// Everything [`track`](super::track) needs besides the scans.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackConfig {
    /// Rigid registration of every later scan to the first.
    pub registration: bool,
    /// How boundaries are found and sampled.
    pub boundary: BoundaryConfig,
    /// Initial mesh controls.
    pub mesh: MeshConfig,
    /// FEMWARP and the step control.
    pub warp: WarpOptions,
    /// Mesh quality improvement after each step.
    pub improve: ImproveOptions,
    /// The leak test of the seeded segmentations.
    pub leak: LeakTest,
}

/// How the boundaries are found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BoundaryMethod {
    /// Trace each time's segmentation independently and resample it (Simulations 1 and 2).
    Traced,
    /// Carry the first time's vertices to each later segmentation by the constant-speed
    /// normal evolution of the level set (Simulation 3).
    #[default]
    LevelSet,
}

/// The outer boundary of the meshed domain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Outer {
    /// The brain mask's boundary (threshold, hole filling, largest component).
    #[default]
    Brain,
    /// A box inset `box_margin` voxels from the image border, held fixed.
    Box,
}

/// Where the ventricle boundary lies between inside and outside voxel centres.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Level {
    /// The level (less than half a voxel from halfway) whose surface encloses the segmented
    /// area or volume: the halfway surface cuts the staircase's convex corners, several per
    /// cent of a part one or two voxels across. Every new or warped mesh's ventricle walls
    /// are then moved out along their normals by one distance (at most a fifth of a voxel),
    /// so that the mesh encloses it too: its facets are chords of the level set.
    Measure,
    /// Halfway between inside and outside voxel centres (the zero of the mask's signed
    /// distance). The default: with `Measure` the 3D lattice can pinch the tissue between a
    /// ventricle and a near brain surface.
    #[default]
    Halfway,
}

/// Boundary controls: the scenario's `[boundary]` section.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BoundaryConfig {
    /// Traced or level set.
    pub method: BoundaryMethod,
    /// The boundary resolution as a length (world units): the spacing of the boundary vertices
    /// on every loop in 2D, and the spacing the boundary adaptation keeps within
    /// [`BoundaryConfig::spacing_bounds`] in 2D and 3D. When absent, the scan's smallest voxel
    /// size.
    pub spacing: Option<f64>,
    /// Removed: the count of vertices per ventricle loop; refused with a pointer to `spacing`.
    #[serde(skip_serializing, deserialize_with = "refuse_vertices")]
    pub vertices: Removed,
    /// Removed: the count of vertices on the brain loop; refused with a pointer to `spacing`.
    #[serde(skip_serializing, deserialize_with = "refuse_brain_vertices")]
    pub brain_vertices: Removed,
    /// The boundary adaptation keeps every boundary edge between these multiples of `spacing`:
    /// a longer one is split, a shorter one collapsed (where the cells allow).
    pub spacing_bounds: [f64; 2],
    /// Track the outer brain boundary too (it grows in the paper's Fig. 14); when false it is
    /// held fixed.
    pub track_brain: bool,
    /// The outer boundary of the domain: the brain mask's, or a box inset from the image border
    /// (for crops that hold brain tissue up to their border); the box is held fixed.
    pub outer: Outer,
    /// Inset of the box from the image border, in voxels (`outer = "box"`).
    pub box_margin: usize,
    /// Constant-speed evolution stops after this many iterations without a lower symmetric
    /// difference with the target segmentation.
    pub patience: usize,
    /// Correspondence: largest distance of a carried vertex to the target boundary (voxels).
    pub tolerance: f64,
    /// Correspondence: bound on the change of the extremes of the relative vertex spacing.
    pub max_spacing_ratio: f64,
    /// At a topology event: remesh ("adapt") or keep the first scan's topology ("preserve").
    pub topology: crate::levelset::Topology,
    /// Where the ventricle boundary lies between inside and outside voxel centres.
    pub level: Level,
}

impl Default for BoundaryConfig {
    fn default() -> Self {
        let carry = crate::boundary::CarryParams::default();
        BoundaryConfig {
            method: BoundaryMethod::default(),
            spacing: None,
            vertices: Removed,
            brain_vertices: Removed,
            spacing_bounds: [0.5, 2.0],
            track_brain: true,
            outer: Outer::default(),
            box_margin: 2,
            patience: crate::levelset::EvolveParams::default().patience,
            tolerance: carry.tolerance,
            max_spacing_ratio: carry.max_spacing_ratio,
            topology: crate::levelset::Topology::default(),
            level: Level::default(),
        }
    }
}

impl BoundaryConfig {
    /// The boundary spacing for a scan whose smallest voxel size is `voxel`: as given, else
    /// one voxel.
    pub fn spacing_or(&self, voxel: f64) -> f64 {
        self.spacing.unwrap_or(voxel)
    }
}

/// A setting that was removed: absent in every valid configuration; present in a file, it is
/// refused with a message that names it and its replacement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Removed;

/// The refusal of a removed boundary count.
fn removed_count<E: serde::de::Error>(field: &str) -> E {
    E::custom(format!(
        "`[boundary] {field}` was removed: the boundary resolution is now a length, \
         `[boundary] spacing` (world units, e.g. mm; default the scan's smallest voxel size); \
         replace `{field}` with `spacing`"
    ))
}

fn refuse_vertices<'de, De: serde::Deserializer<'de>>(_: De) -> Result<Removed, De::Error> {
    Err(removed_count("vertices"))
}

fn refuse_brain_vertices<'de, De: serde::Deserializer<'de>>(_: De) -> Result<Removed, De::Error> {
    Err(removed_count("brain_vertices"))
}

/// Initial mesh controls: the scenario's `[mesh]` section.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MeshConfig {
    /// Minimum angle in degrees (2D).
    pub min_angle: f64,
    /// Target edge length near the ventricles (world units; in 3D the finest lattice spacing);
    /// when absent, from the boundary spacing in 2D and the smallest voxel size in 3D (so
    /// that ventricle parts a few voxels thick are resolved).
    pub size: Option<f64>,
    /// Grading: the edge length grows as `h0 + grade * d` with the distance `d` to the
    /// boundary (0 = uniform). When absent: [`DEFAULT_GRADE_2D`] in 2D,
    /// [`DEFAULT_GRADE_3D`] in 3D (octree levels of the lattice, inside the domain).
    pub grade: Option<f64>,
    /// Holes or a CSF region.
    pub regions: RegionMode,
}

impl Default for MeshConfig {
    fn default() -> Self {
        MeshConfig {
            min_angle: crate::meshing::TriangulateOptions::default().min_angle,
            size: None,
            grade: None,
            regions: RegionMode::default(),
        }
    }
}

/// The 2D mesher's default grading.
pub const DEFAULT_GRADE_2D: f64 = 0.3;

/// The 3D mesher's default grading: the one-voxel lattice at the surfaces coarsens by octree
/// levels inside the domain, so the fine size costs cells only where the boundary is.
pub const DEFAULT_GRADE_3D: f64 = 0.5;

impl MeshConfig {
    /// The grading in dimension `dim`: as given, else [`DEFAULT_GRADE_2D`] in 2D and
    /// [`DEFAULT_GRADE_3D`] in 3D.
    pub fn grade(&self, dim: usize) -> f64 {
        self.grade.unwrap_or(if dim == 2 {
            DEFAULT_GRADE_2D
        } else {
            DEFAULT_GRADE_3D
        })
    }

    /// The 3D lattice spacing for a scan whose smallest voxel size is `voxel`: as given,
    /// else one voxel (a lattice of two voxels merges parts two voxels apart).
    pub fn size_3d(&self, voxel: f64) -> f64 {
        self.size.unwrap_or(voxel)
    }
}
