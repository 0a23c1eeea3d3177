//! The typed causes of this stage's errors: each variant carries the numbers of the failure,
//! its message is derived from them, and [`MeshingError::exit_code`] says whose fault it is.

/// Why the initial mesh cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshingError {
    // The 2D boundary (loops of segments).
    /// The boundary has no points or no segments.
    #[error("the boundary is empty")]
    EmptyBoundary,
    /// A point is not on exactly one closed loop (an open polyline, a branch, an unused point).
    #[error(
        "the boundary is not made of closed loops: point {point} at {} has {incoming} incoming \
         and {outgoing} outgoing segments (expected 1 and 1: an open polyline, a branch or an \
         unused point)",
        fmt_point2(.at)
    )]
    PointNotOnOneLoop {
        /// The point's index.
        point: usize,
        /// Where it is.
        at: [f64; 2],
        /// Segments ending at it.
        incoming: u32,
        /// Segments starting at it.
        outgoing: u32,
    },
    /// The segments do not form closed loops.
    #[error("the boundary is not made of closed loops")]
    NotClosedLoops,
    /// A loop has fewer than 3 points.
    #[error("boundary loop {loop_index} has only {points} points (at least 3 needed)")]
    ShortLoop {
        /// The loop, counted from 0.
        loop_index: usize,
        /// Its number of points.
        points: usize,
    },
    /// Two boundary points coincide.
    #[error("boundary points {first} and {second} are the same point {}", fmt_point2(.at))]
    RepeatedPoint {
        /// The smaller index.
        first: u32,
        /// The larger index.
        second: u32,
        /// Where they are.
        at: [f64; 2],
    },
    /// Two boundary segments touch or cross (of one loop or of two).
    #[error("{}", fmt_segments_meet(.loops, .p, .p_at, .q, .q_at))]
    SegmentsMeet {
        /// The loops of the two segments.
        loops: [u32; 2],
        /// The first segment's end points.
        p: [u32; 2],
        /// Their positions.
        p_at: [[f64; 2]; 2],
        /// The second segment's end points.
        q: [u32; 2],
        /// Their positions.
        q_at: [[f64; 2]; 2],
    },
    /// A clockwise loop (a hole) outside every outer boundary.
    #[error(
        "boundary loop {loop_index} is clockwise (a hole) but lies outside every outer boundary \
         (outer boundaries run counter-clockwise)"
    )]
    HoleOutside {
        /// The loop.
        loop_index: usize,
    },
    /// A clockwise loop inside a hole.
    #[error(
        "boundary loop {loop_index} is clockwise (a hole) but lies inside hole {hole}: a loop \
         inside a hole must be counter-clockwise"
    )]
    HoleInHole {
        /// The loop.
        loop_index: usize,
        /// The hole that holds it.
        hole: usize,
    },
    /// A counter-clockwise loop inside an outer boundary.
    #[error(
        "boundary loop {loop_index} is counter-clockwise (an outer boundary) but lies inside \
         outer boundary {outer}: holes must run clockwise"
    )]
    OuterInOuter {
        /// The loop.
        loop_index: usize,
        /// The outer boundary that holds it.
        outer: usize,
    },

    // Triangulation (2D).
    /// A minimum angle outside what refinement can reach.
    #[error(
        "minimum angle {angle} is outside [0, 34] degrees (refinement does not terminate above \
         ~34)"
    )]
    MinAngle {
        /// The angle asked for, degrees.
        angle: f64,
    },
    /// A maximum area that is not positive.
    #[error("maximum area {area} must be positive")]
    MaxArea {
        /// The area asked for.
        area: f64,
    },
    /// A negative or non-finite 2D grade.
    #[error("grade {grade} must be zero or positive")]
    TriangulateGrade {
        /// The grade asked for.
        grade: f64,
    },
    /// The triangulator refused the boundary (its message).
    #[error("the boundary cannot be triangulated: {message}")]
    CannotTriangulate {
        /// The triangulator's message.
        message: String,
    },
    /// A boundary segment crosses another.
    #[error("boundary segments meet: the segment {a}-{b} crosses another")]
    SegmentCrossesAnother {
        /// The segment's first point.
        a: usize,
        /// Its second point.
        b: usize,
    },
    /// The triangulator merged boundary points.
    #[error("the boundary has repeated points")]
    RepeatedBoundaryPoints,
    /// The boundary points cannot be indexed for the size field (the triangulator's message).
    #[error("bad boundary points: {message}")]
    BadBoundaryPoints {
        /// The triangulator's message.
        message: String,
    },
    /// Refinement hit the vertex limit.
    #[error(
        "mesh refinement stopped at the vertex limit ({vertices} vertices, limit {limit}): ask \
         for a larger size, a smaller minimum angle or a higher limit"
    )]
    VertexLimit {
        /// Vertices when it stopped.
        vertices: usize,
        /// The limit.
        limit: usize,
    },
    /// Inserting a point during refinement failed (the triangulator's message).
    #[error("mesh refinement failed: {message}")]
    RefinementFailed {
        /// The triangulator's message.
        message: String,
    },
    /// A boundary segment could not be followed through the refined mesh.
    #[error("lost track of the boundary segment {a}-{b} after refinement")]
    LostSegment {
        /// The segment's first point.
        a: usize,
        /// Its second point.
        b: usize,
    },
    /// A refined triangle is not counter-clockwise.
    #[error("internal error: triangle {triangle} of the refined mesh is not counter-clockwise")]
    NotCounterClockwise {
        /// The triangle.
        triangle: usize,
    },

    // Level sets on grids (3D).
    /// A grid too small along some axis for trilinear interpolation.
    #[error("a 3D level set needs at least 2 voxels along each axis, got {dims:?}")]
    GridTooSmall {
        /// The grid's dimensions.
        dims: [usize; 3],
    },
    /// The volume's data does not fill its dimensions.
    #[error("volume data length does not match its dimensions")]
    DataLength,
    /// A non-positive or non-finite voxel spacing.
    #[error("volume spacing must be positive, got {spacing:?}")]
    BadSpacing {
        /// The spacing.
        spacing: [f64; 3],
    },
    /// The volume's direction matrix cannot be inverted.
    #[error("volume direction matrix is singular")]
    SingularDirection,
    /// A mask with no voxel inside.
    #[error("the mask is empty: no voxel is inside")]
    EmptyMask,
    /// A mask with every voxel inside.
    #[error("the mask is full: every voxel is inside, no boundary")]
    FullMask,

    // Closed triangle surfaces (3D).
    /// Too few triangles to close a surface.
    #[error(
        "the surface is not closed: it has {triangles} triangle(s), a closed surface at least 4"
    )]
    TooFewTriangles {
        /// Its number of triangles.
        triangles: usize,
    },
    /// Edges of one triangle or of more than two.
    #[error("{}", fmt_not_closed(.0))]
    SurfaceNotClosed(Box<OpenEdges>),
    /// Two triangles of the surface intersect.
    #[error(
        "the surface intersects itself: triangles {a} and {b} (counted from 0) meet at {}; \
         {pairs} pair(s) of triangles intersect in all",
        fmt_point3(.at)
    )]
    SelfIntersecting {
        /// One triangle.
        a: usize,
        /// The other.
        b: usize,
        /// A point where they meet.
        at: [f64; 3],
        /// All intersecting pairs.
        pairs: usize,
    },
    /// A non-positive voxel size or band for a surface's level set.
    #[error("surface level set: need a positive voxel size and band, got {h} and {band}")]
    SurfaceGridParameters {
        /// The voxel size.
        h: f64,
        /// The band of exact distances.
        band: f64,
    },
    /// A surface's grid beyond [`super::MAX_SURFACE_GRID_VOXELS`].
    #[error(
        "surface level set: a grid of {dims:?} voxels of size {h} is too large (at most {max}); \
         use a larger size",
        max = super::MAX_SURFACE_GRID_VOXELS
    )]
    SurfaceGridTooLarge {
        /// The grid's dimensions.
        dims: [usize; 3],
        /// The voxel size.
        h: f64,
    },
    /// A grid line crosses the surface an odd number of times.
    #[error(
        "the surface is not watertight: the line y = {y}, z = {z} crosses it {crossings} times"
    )]
    NotWatertight {
        /// The line's y.
        y: f64,
        /// The line's z.
        z: f64,
        /// How often it crosses.
        crossings: usize,
    },
    /// No voxel centre lies inside the surface.
    #[error("the surface encloses no voxel of the grid: use a smaller size")]
    EnclosesNoVoxel,

    // Isosurface stuffing (3D).
    /// A negative or non-finite 3D grade.
    #[error("the grade must be a non-negative number, got {grade}")]
    Grade {
        /// The grade asked for.
        grade: f64,
    },
    /// A non-positive or non-finite lattice size.
    #[error("the lattice size must be positive and finite, got {size}")]
    LatticeSize {
        /// The size asked for.
        size: f64,
    },
    /// The level set's bounding box is empty or not finite.
    #[error("the domain's bounding box is empty or not finite")]
    EmptyBox,
    /// A lattice size larger than the domain.
    #[error(
        "the lattice size {size} is larger than the domain (extent {:.4} x {:.4} x {:.4})",
        .extent[0], .extent[1], .extent[2]
    )]
    SizeLargerThanDomain {
        /// The size asked for.
        size: f64,
        /// The domain's extent along each axis.
        extent: [f64; 3],
    },
    /// A lattice beyond the vertex limit.
    #[error(
        "lattice of {vertices} vertices ({} x {} x {} cubes) is too large; use a larger size",
        .cubes[0], .cubes[1], .cubes[2]
    )]
    LatticeTooLarge {
        /// Its vertices.
        vertices: usize,
        /// Its cubes along each axis.
        cubes: [i64; 3],
    },
    /// The two surfaces of a two-region mesh cross the same lattice edge.
    #[error(
        "the inner surface comes within one lattice cell of the outer one near ({:.3}, {:.3}, \
         {:.3}); use a smaller size",
        .near[0], .near[1], .near[2]
    )]
    SurfacesTooClose {
        /// A lattice vertex there.
        near: [f64; 3],
    },
    /// No cell is inside the domain.
    #[error(
        "the domain is empty at this lattice size: the level set is nowhere negative enough \
         (empty mask, or a size larger than the domain)"
    )]
    EmptyDomain,
    /// A stencil's prism got cyclic quad diagonals (proven not to happen).
    #[error("isosurface stuffing: cyclic prism")]
    CyclicPrism,
    /// A surface reaches a coarse cell of a graded lattice.
    #[error(
        "graded stuffing: the surface reaches a coarse cell near ({:.4}, {:.4}, {:.4}); the \
         level set is far from a distance there (use a smaller grade)",
        .near[0], .near[1], .near[2]
    )]
    CoarseCellCut {
        /// A vertex of the cell.
        near: [f64; 3],
    },
    /// Ventricles meshed as a CSF region reach the outside of the domain.
    #[error(
        "the ventricles reach the outside of the domain ({faces} voxel faces, one near ({:.3}, \
         {:.3}, {:.3})): a CSF region must be enclosed by tissue",
        .near[0], .near[1], .near[2]
    )]
    CsfReachesOutside {
        /// Voxel faces of the ventricles outside the domain.
        faces: usize,
        /// A grid point one step out of the ventricles there.
        near: [f64; 3],
    },
}

/// The edges that keep a triangle surface from being closed, with an example of each kind.
#[derive(Debug, Clone, PartialEq)]
pub struct OpenEdges {
    /// Edges of one triangle.
    pub open: usize,
    /// One of them: its end points and its triangle (counted from 0).
    pub open_edge: Option<([f64; 3], [f64; 3], usize)>,
    /// Edges of more than two triangles.
    pub many: usize,
    /// One of them (as `open_edge`), and how many other triangles share it.
    pub many_edge: Option<([f64; 3], [f64; 3], usize, usize)>,
}

impl MeshingError {
    /// 2 when the input is at fault, 1 for a limit or a failure at run time.
    pub fn exit_code(&self) -> i32 {
        use MeshingError::*;
        match self {
            VertexLimit { .. }
            | RefinementFailed { .. }
            | LostSegment { .. }
            | NotCounterClockwise { .. }
            | CyclicPrism
            | CoarseCellCut { .. } => 1,
            _ => 2,
        }
    }
}

/// A 2D point with 6 decimals.
fn fmt_point2(p: &[f64; 2]) -> String {
    format!("({:.6}, {:.6})", p[0], p[1])
}

/// A 3D point with up to 6 decimals, without trailing zeros.
fn fmt_point3(p: &[f64; 3]) -> String {
    format!("({}, {}, {})", fmt_num(p[0]), fmt_num(p[1]), fmt_num(p[2]))
}

/// Up to 6 decimals, without trailing zeros.
fn fmt_num(x: f64) -> String {
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

/// The message of [`MeshingError::SegmentsMeet`]: which loops, then both segments.
fn fmt_segments_meet(
    loops: &[u32; 2],
    p: &[u32; 2],
    p_at: &[[f64; 2]; 2],
    q: &[u32; 2],
    q_at: &[[f64; 2]; 2],
) -> String {
    let [lp, lq] = *loops;
    let what = if lp == lq {
        format!("boundary loop {lp} intersects itself")
    } else {
        format!("boundary loops {} and {} cross", lp.min(lq), lp.max(lq))
    };
    format!(
        "{what}: segment {}-{} {}-{} meets segment {}-{} {}-{}",
        p[0],
        p[1],
        fmt_point2(&p_at[0]),
        fmt_point2(&p_at[1]),
        q[0],
        q[1],
        fmt_point2(&q_at[0]),
        fmt_point2(&q_at[1])
    )
}

/// The message of [`MeshingError::SurfaceNotClosed`]: the open edges, the edges of more than
/// two triangles, one example of each.
fn fmt_not_closed(e: &OpenEdges) -> String {
    let OpenEdges {
        open,
        open_edge,
        many,
        many_edge,
    } = e;
    let mut what = Vec::new();
    if let Some((a, b, t)) = open_edge {
        what.push(format!(
            "{open} edge(s) belong to one triangle only (e.g. the edge {} - {} of triangle {t})",
            fmt_point3(a),
            fmt_point3(b)
        ));
    }
    if let Some((a, b, t, others)) = many_edge {
        what.push(format!(
            "{many} edge(s) are shared by more than two triangles (e.g. the edge {} - {} of \
             triangle {t} and {others} others)",
            fmt_point3(a),
            fmt_point3(b),
        ));
    }
    format!(
        "the surface is not closed: every edge must be shared by exactly two triangles, but {} \
         (triangles counted from 0)",
        what.join(", and ")
    )
}
