//! ventrack tracks how the brain ventricles change after treatment of hydrocephalus, from
//! medical images taken at several times, following the combined level set / mesh warping
//! method (Algorithm 1 of the paper):
//!
//! images -> [`image`] (denoise, segment) -> [`levelset`] (Chan-Vese, normal evolution) ->
//! [`boundary`] (vertices with one-to-one correspondence) -> [`meshing`] -> [`warp`] (FEMWARP
//! with step control) -> [`quality`] (feasible Newton, pattern search) -> [`io`] (VTU series).
//!
//! Everything is generic over the dimension `D` (triangles in 2D, tetrahedra in 3D):
//!
//! ```
//! use ventrack::geometry::{Mesh, Point};
//! use ventrack::quality::QualityStats;
//!
//! // Two counter-clockwise triangles on the unit square.
//! let points = vec![
//!     Point::<2>::new(0.0, 0.0),
//!     Point::<2>::new(1.0, 0.0),
//!     Point::<2>::new(1.0, 1.0),
//!     Point::<2>::new(0.0, 1.0),
//! ];
//! let mesh = Mesh::<2>::new(points, vec![0, 1, 2, 0, 2, 3], None, false).unwrap();
//! let stats = QualityStats::of(&mesh);
//! assert!((stats.max - 2.0 / 3f64.sqrt()).abs() < 1e-12);
//! ```
#![warn(missing_docs)]

pub mod adapt;
pub mod boundary;
pub mod cli;
pub mod error;
pub mod geometry;
pub mod image;
pub mod io;
pub mod levelset;
pub mod meshing;
pub mod pipeline;
pub mod quality;
pub mod report;
pub mod warp;

pub use error::{Error, Result};

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
