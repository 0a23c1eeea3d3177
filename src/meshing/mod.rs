//! Mesh generation: 2D constrained Delaunay with refinement, 3D tetrahedra from a level set.

mod error;
pub use error::{MeshingError, OpenEdges};

/// Region label of brain tissue.
pub const TISSUE: i32 = 0;
/// Region label of cerebrospinal fluid (the ventricles, when meshed).
pub const CSF: i32 = 1;

/// How the ventricles enter the mesh: the scenario's `[mesh] regions` and `mesh --regions`.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum RegionMode {
    /// The ventricles are holes (2D) or a cavity (3D): only the tissue is meshed.
    #[default]
    #[value(alias = "cavity")]
    #[serde(alias = "cavity")]
    Holes,
    /// The ventricles are meshed as a second region ([`CSF`]) sharing a conforming interface
    /// with the tissue.
    Csf,
}

mod domain;
pub mod shapes;
mod triangulate;

pub use domain::Domain;
pub use triangulate::{
    triangulate, BoundarySteiner, SmallAngle, SmallAngleCause, TriangulateOptions,
    TriangulateReport,
};
mod graded;
mod implicit;
mod intersect;
mod split;
mod stuffing;
mod surface;
mod ventricles;

pub use implicit::{
    ellipsoid, region_reaches_outside, sphere, volume_level_set, Difference, FnLevelSet,
    GridLevelSet, LevelSet, Union,
};
pub use intersect::{self_intersections, SelfIntersections, TriangleContact};
pub use split::{count_all_prescribed, split_prescribed_cells};
pub use stuffing::{
    stuff, stuff_regions, StuffingOptions, ALPHA_LONG, ALPHA_SHORT, MAX_GRADED_LEVELS,
    TRANSITION_MAX_DIHEDRAL, TRANSITION_MIN_DIHEDRAL,
};
pub use surface::{check_surface, is_closed, surface_level_set, MAX_SURFACE_GRID_VOXELS};
pub use ventricles::stuff_with_ventricles;
