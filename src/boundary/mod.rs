//! Boundary vertices: resampling, orientation and one-to-one correspondence across times.
//!
//! The 2D boundary is the resampled contour of the first time ([`resample`], [`stride`]); the 3D
//! boundary is a mesh's boundary vertices ([`mesh_boundary`]), since the 3D mesher places its
//! own. [`follow`] carries it along the level-set evolution from one time to the next (many small
//! moves, each projected on the current front, with tangential redistribution), [`carry`] in
//! one jump, [`track`] through the later times' level sets, so that vertex `i` is the same at
//! every time.

mod error;
pub use error::BoundaryError;

mod apart;
mod correspond;
mod resample;

pub use apart::{nearest_on_segment, resample_spaced_apart, Apart, MIN_GAP};
pub use correspond::{
    carry, first_crossing, follow, is_simple, mesh_boundary, track, Carried, CarryParams,
};
pub use resample::{
    loop_length, loops_of, resample, resample_loop, resample_spaced, stride, stride_loop,
    MIN_LOOP_VERTICES,
};
