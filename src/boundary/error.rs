//! The typed causes of this stage's errors: each variant carries the numbers of the failure,
//! its message is derived from them, and [`BoundaryError::exit_code`] says whose fault it is.

/// Why boundary vertices cannot be resampled or carried.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BoundaryError {
    /// Resampling was asked for fewer than 3 vertices per boundary.
    #[error("resampling: need at least 3 vertices per boundary, got {n}")]
    TooFewVertices {
        /// The requested count.
        n: usize,
    },
    /// The boundary spacing is not a positive length.
    #[error("resampling: the boundary spacing must be a positive length, got {spacing}")]
    BadSpacing {
        /// The spacing given.
        spacing: f64,
    },
    /// A boundary to resample has fewer than 3 vertices.
    #[error("resampling: a boundary has only {m} vertices")]
    ShortBoundary {
        /// Its vertex count.
        m: usize,
    },
    /// A boundary to resample has zero (or non-finite) length.
    #[error("resampling: a boundary has zero length")]
    ZeroLength,
    /// The stride rule was given a zero stride or an empty boundary.
    #[error("resampling: the stride must be positive")]
    ZeroStride,
    /// The stride rule keeps fewer than 3 vertices of a boundary.
    #[error("resampling: stride {stride} leaves {count} of {m} vertices (need 3)")]
    StrideTooLarge {
        /// The stride.
        stride: usize,
        /// The vertices it keeps.
        count: usize,
        /// The boundary's vertex count.
        m: usize,
    },
    /// A 2D boundary is not made of closed polylines.
    #[error("boundary: the polylines are not closed and simple")]
    NotClosed,
    /// The correspondence target is not a grid of the boundary's dimension.
    #[error(
        "correspondence: the target has dims {dims:?}, not a {dim}D grid with invertible axes"
    )]
    TargetNotAGrid {
        /// The target's grid size.
        dims: [usize; 3],
        /// The boundary's dimension.
        dim: usize,
    },
    /// The correspondence target has no inside.
    #[error("correspondence: the target segmentation is empty")]
    EmptyTarget,
    /// The target's boundary has another number of connected components: the topology changed
    /// (bad input, exit code 2).
    #[error(
        "correspondence: the boundary has {from} components but the target's has {target}; the \
         topology changed between the two times"
    )]
    ComponentCount {
        /// Components of the carried boundary.
        from: usize,
        /// Components of the target's boundary.
        target: usize,
    },
    /// A carried point did not reach a checkpoint's zero level set.
    #[error(
        "correspondence: carried vertex {vertex} stays {residual:.3} voxels from the front at \
         checkpoint {checkpoint} of {checkpoints} (true distance to its zero set; tolerance \
         {tolerance})"
    )]
    Residual {
        /// The farthest vertex (index in the carried boundary).
        vertex: usize,
        /// Its distance to the front, in voxels.
        residual: f64,
        /// The accepted distance.
        tolerance: f64,
        /// The checkpoint (1-based; the last is the next time's front).
        checkpoint: usize,
        /// Checkpoints on the path.
        checkpoints: usize,
    },
    /// A path of fronts without any front.
    #[error("correspondence: the path to the next time has no front")]
    EmptyPath,
    /// The fronts of a path lie on different grids.
    #[error("correspondence: a front of the path has dims {found:?}, the target {target:?}")]
    PathGridsDiffer {
        /// The differing front's grid size.
        found: [usize; 3],
        /// The target's grid size.
        target: [usize; 3],
    },
    /// A check that failed at one checkpoint of the path.
    #[error("checkpoint {checkpoint} of {checkpoints}: {cause}")]
    AtCheckpoint {
        /// The checkpoint (1-based).
        checkpoint: usize,
        /// Checkpoints on the path.
        checkpoints: usize,
        /// What went wrong there.
        cause: Box<BoundaryError>,
    },
    /// The carried polylines cross themselves or each other.
    #[error(
        "correspondence: the carried polylines cross themselves or each other (fold-over): the \
         segment of vertices {vertices:?} meets that of {other:?} near ({:.2}, {:.2})",
        at[0], at[1]
    )]
    PolylinesCross {
        /// The vertices of one of the segments that meet.
        vertices: [usize; 2],
        /// The vertices of the other.
        other: [usize; 2],
        /// The first segment's midpoint (world x, y).
        at: [f64; 2],
    },
    /// A carried polyline runs the other way round.
    #[error("correspondence: a carried polyline reversed its orientation")]
    PolylineReversed,
    /// A carried triangle turned its normal around (or the whole surface did).
    #[error(
        "correspondence: carried triangle {facet} folded over (its normal turned around); the \
         change between the two times is too large for this boundary resolution"
    )]
    TriangleFolded {
        /// The facet index.
        facet: usize,
    },
    /// The carried vertices are spaced much less evenly than at the start.
    #[error(
        "correspondence: the spacing of the carried vertices is {ratio:.2} times less even than \
         at the start (limit {limit})"
    )]
    Spacing {
        /// The change factor of the relative spacing's extremes.
        ratio: f64,
        /// [`super::CarryParams::max_spacing_ratio`].
        limit: f64,
    },
    /// Boundary adaptation parameters out of range.
    #[error(
        "boundary adaptation: the spacing must be a positive length and the bounds [low, high] \
         with 0 < 2 low <= high (got spacing {spacing}, bounds {bounds:?})"
    )]
    BadAdaptParams {
        /// The spacing given.
        spacing: f64,
        /// The bounds given.
        bounds: [f64; 2],
    },
    /// The vertex ids or a tracked array do not have one entry per mesh vertex.
    #[error("boundary adaptation: ids and tracked arrays need one entry per vertex ({vertices})")]
    AdaptSizes {
        /// The mesh's vertex count.
        vertices: usize,
    },
    /// A failure of [`super::track`] at one time.
    #[error("time {time}: {cause}")]
    AtTime {
        /// The time (1 for the first target).
        time: usize,
        /// What went wrong there.
        cause: Box<BoundaryError>,
    },
}

impl BoundaryError {
    /// 2 when the input is at fault, 1 for a limit or a failure at run time.
    pub fn exit_code(&self) -> i32 {
        use BoundaryError::*;
        match self {
            TooFewVertices { .. }
            | BadSpacing { .. }
            | BadAdaptParams { .. }
            | AdaptSizes { .. }
            | ShortBoundary { .. }
            | ZeroLength
            | ZeroStride
            | StrideTooLarge { .. }
            | NotClosed
            | TargetNotAGrid { .. }
            | EmptyTarget
            | EmptyPath
            | PathGridsDiffer { .. }
            | ComponentCount { .. } => 2,
            Residual { .. }
            | PolylinesCross { .. }
            | PolylineReversed
            | TriangleFolded { .. }
            | Spacing { .. } => 1,
            AtTime { cause, .. } | AtCheckpoint { cause, .. } => cause.exit_code(),
        }
    }
}
