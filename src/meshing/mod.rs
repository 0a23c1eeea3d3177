//! Mesh generation: 2D constrained Delaunay with refinement, 3D tetrahedra from a level set.

mod domain;
pub mod shapes;
mod triangulate;

pub use domain::Domain;
pub use triangulate::{
    triangulate, BoundarySteiner, RegionMode, SmallAngle, SmallAngleCause, TriangulateOptions,
    TriangulateReport, CSF, TISSUE,
};
mod graded;
mod implicit;
mod intersect;
mod split;
mod stuffing;
mod surface;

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
