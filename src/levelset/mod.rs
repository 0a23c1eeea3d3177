//! Level sets: Chan-Vese segmentation, constant-speed normal evolution, signed distance and
//! contour extraction; the level set of a segmentation with its zero set at the image's
//! sub-voxel crossing of the threshold.
//!
//! Sign convention, kept everywhere in ventrack: `phi < 0` inside the ventricles, `phi > 0`
//! outside, the zero level set is the boundary, and a signed distance is negative inside. The
//! paper's eq. (1)-(3) use the opposite sign (`phi > 0` inside, `H(phi)` weighting the inside
//! mean `c1`): ventrack's `phi` is the paper's `-phi`. [`chan_vese`] runs the paper's (and
//! scikit-image's) scheme internally and returns ventrack's sign.

mod error;
pub use error::LevelSetError;

mod band;
mod chan_vese;
mod contour;
mod distance;
mod evolve;
mod grid;
mod level;
mod subvoxel;
mod topology;
mod zero_set;

pub use chan_vese::{chan_vese, checkerboard, ChanVeseParams, ChanVeseResult, InitLevelSet};
pub use contour::{contour, marching_squares, marching_tetrahedra, Contour};
pub use distance::{
    distance_transform_edt, min_spacing, redistance, signed_distance, signed_distance_of,
};
pub use evolve::{evolve_to_target, symmetric_difference, EvolveParams, EvolveResult};
pub use grid::{sample, GridMap};
pub use level::{enclosed_measure, level_enclosing, preserving_measure};
pub use subvoxel::{gaussian_smooth, subvoxel_distance};
pub use topology::{preserve_topology, Preserved, Topology};
pub use zero_set::{closest_on_simplex, ZeroSet};
