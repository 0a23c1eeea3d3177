//! The typed causes of this stage's errors: each variant carries the numbers of the failure,
//! its message is derived from them, and [`LevelSetError::exit_code`] says whose fault it is.

use super::{ChanVeseParams, EvolveParams};

/// Why a level set computation cannot proceed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LevelSetError {
    /// Chan-Vese was given an image without voxels.
    #[error("Chan-Vese: empty image")]
    EmptyImage,
    /// Chan-Vese was given an image with NaN or infinite values.
    #[error("Chan-Vese: the image has non-finite values")]
    NonFiniteImage,
    /// Chan-Vese parameters out of range.
    #[error("Chan-Vese: need dt > 0, epsilon > 0, mu >= 0, tol >= 0 (got {params:?})")]
    BadChanVeseParams {
        /// The parameters given.
        params: ChanVeseParams,
    },
    /// The starting level set of Chan-Vese is not on the image's grid.
    #[error("Chan-Vese: the starting level set has size {init:?}, the image {image:?}")]
    InitSize {
        /// Its size.
        init: [usize; 3],
        /// The image's size.
        image: [usize; 3],
    },
    /// The starting mask of Chan-Vese has no boundary.
    #[error("Chan-Vese: the starting mask is empty or full")]
    EmptyMask,
    /// The starting level set of Chan-Vese has NaN or infinite values.
    #[error("Chan-Vese: the starting level set has non-finite values")]
    NonFiniteInit,
    /// Chan-Vese ended with no inside or no outside.
    #[error(
        "Chan-Vese: the level set vanished after {iterations} iterations (the segmentation is \
         {}); try another starting level set or smaller mu",
        if *.whole { "the whole image" } else { "empty" }
    )]
    Vanished {
        /// Iterations done.
        iterations: usize,
        /// The segmentation is the whole image (else it is empty).
        whole: bool,
    },
    /// A contour of one dimension was asked of a level set of the other.
    #[error("contour: a {d}D contour needs a {d}D level set, got dims {dims:?}")]
    ContourDimension {
        /// The contour's dimension.
        d: usize,
        /// The level set's size.
        dims: [usize; 3],
    },
    /// The contour level is NaN or infinite.
    #[error("contour: the level is not finite")]
    LevelNotFinite,
    /// No value of the level set is below the contour level.
    #[error("contour: the level set has no inside (no value below {level})")]
    NoInside {
        /// The level.
        level: f64,
    },
    /// The grid's axes do not span the space.
    #[error("contour: degenerate {} axes", if *.d == 2 { "image" } else { "volume" })]
    DegenerateAxes {
        /// The dimension of the contour.
        d: usize,
    },
    /// Marching squares left a loop open (a failure, not the input's fault).
    #[error("marching squares produced an open contour")]
    OpenContour,
    /// The evolving level set and its target are on different grids.
    #[error("evolution: the level set has size {phi:?} but the target {target:?}")]
    TargetSize {
        /// The level set's size.
        phi: [usize; 3],
        /// The target's size.
        target: [usize; 3],
    },
    /// The target of the evolution has no inside.
    #[error("evolution: the target segmentation is empty")]
    EmptyTarget,
    /// Evolution parameters out of range.
    #[error("evolution: need speed > 0 and 0 < cfl <= 1 (got {params:?})")]
    BadEvolveParams {
        /// The parameters given.
        params: EvolveParams,
    },
    /// The starting level set of the evolution has no zero crossing.
    #[error("evolution: the starting level set has no boundary")]
    NoBoundary,
    /// The image of a sub-voxel level set is not on its mask's grid.
    #[error("sub-voxel level set: the mask has size {mask:?} but the image {image:?}")]
    ImageSize {
        /// The mask's size.
        mask: [usize; 3],
        /// The image's size.
        image: [usize; 3],
    },
    /// The evolving level set lost its inside or its outside.
    #[error(
        "evolution: the level set vanished at iteration {iteration} (no {} left)",
        if *.inside { "inside" } else { "outside" }
    )]
    EvolutionVanished {
        /// The iteration.
        iteration: usize,
        /// No inside is left (else no outside).
        inside: bool,
    },
}

impl LevelSetError {
    /// 2 when the input is at fault, 1 for a limit or a failure at run time.
    pub fn exit_code(&self) -> i32 {
        use LevelSetError::*;
        match self {
            EmptyImage
            | NonFiniteImage
            | BadChanVeseParams { .. }
            | InitSize { .. }
            | EmptyMask
            | NonFiniteInit
            | Vanished { .. }
            | ContourDimension { .. }
            | LevelNotFinite
            | NoInside { .. }
            | DegenerateAxes { .. }
            | TargetSize { .. }
            | EmptyTarget
            | BadEvolveParams { .. }
            | NoBoundary
            | ImageSize { .. }
            | EvolutionVanished { .. } => 2,
            OpenContour => 1,
        }
    }
}
