//! The typed causes of this stage's errors: each variant carries the numbers of the failure,
//! its message is derived from them, and [`WarpError::exit_code`] says whose fault it is.

/// Why a FEMWARP warp cannot proceed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WarpError {
    /// The prescribed-vertex mask does not fit the mesh.
    #[error("the prescribed-vertex mask has {mask} entries but the mesh has {points} points")]
    MaskLength {
        /// Entries of the mask.
        mask: usize,
        /// Points of the mesh.
        points: usize,
    },
    /// No vertex is prescribed.
    #[error("no vertex is prescribed: the interior system A_I is singular")]
    NothingPrescribed,
    /// A connected component of the mesh has no prescribed vertex.
    #[error(
        "the connected component of the mesh containing point {point} ({size} points) has no \
         prescribed vertex: A_I is singular; prescribe at least one of its vertices"
    )]
    UnconstrainedComponent {
        /// A free point of the component.
        point: usize,
        /// Points of the component.
        size: usize,
    },
    /// The stiffness matrix does not fit 32-bit indices.
    #[error("the stiffness matrix has {entries} entries, more than 32-bit indices allow")]
    TooManyEntries {
        /// Stored entries of `A_I` and `A_B`.
        entries: usize,
    },
    /// The mesh given to a re-assembly is not the one the pattern was built for.
    #[error("the mesh topology changed since the stiffness pattern was built")]
    TopologyChanged,
    /// A cell is degenerate or inverted at assembly.
    #[error("cannot assemble the stiffness matrix: cell {cell} is degenerate or inverted")]
    DegenerateCell {
        /// The cell.
        cell: usize,
    },
    /// faer's symbolic Cholesky factorization failed.
    #[error("symbolic Cholesky factorization failed: {message}")]
    SymbolicCholesky {
        /// faer's error.
        message: String,
    },
    /// No memory for the workspace of the numeric Cholesky factorization.
    #[error("out of memory for the Cholesky factorization workspace")]
    FactorizationMemory,
    /// No memory for the workspace of the Cholesky solve.
    #[error("out of memory for the Cholesky solve")]
    SolveMemory,
    /// The numeric Cholesky factorization failed.
    #[error(
        "A_I is not positive definite (Cholesky failed: {message}); is every part of the mesh \
         connected to a prescribed vertex?"
    )]
    NotPositiveDefinite {
        /// faer's error.
        message: String,
    },
    /// The direct solver was asked to solve before a factorization.
    #[error("solve called before a factorization")]
    NotFactored,
    /// The iterative solver was asked to solve before its preconditioner.
    #[error("solve called before the preconditioner set-up")]
    NoPreconditioner,
    /// `A_I` has a diagonal entry that is not positive.
    #[error("A_I has a non-positive diagonal entry at free vertex {vertex}")]
    NonPositiveDiagonal {
        /// The free vertex.
        vertex: usize,
    },
    /// Conjugate gradients hit their iteration limit.
    #[error(
        "conjugate gradients did not converge in {iterations} iterations (relative residual \
         {residual:.2e}, tolerance {tolerance:.1e})"
    )]
    NotConverged {
        /// The iteration limit.
        iterations: usize,
        /// The largest relative residual reached.
        residual: f64,
        /// The relative tolerance.
        tolerance: f64,
    },
    /// Conjugate gradients met a direction of non-positive curvature.
    #[error(
        "conjugate gradients broke down: A_I is not positive definite (is every part of the \
         mesh connected to a prescribed vertex?)"
    )]
    Breakdown,
    /// The starting mesh has inverted cells.
    #[error(
        "the mesh is inverted at the start: {inverted} cells with det <= 0 (first: cell \
         {first}); untangle it first with `ventrack improve --method untangle`"
    )]
    InvertedStart {
        /// Cells with `det <= 0`.
        inverted: usize,
        /// The first of them.
        first: usize,
    },
    /// The schedule is empty.
    #[error("no target given")]
    NoTarget,
    /// A target has the wrong number of positions.
    #[error("target {target}: {given} positions given for {prescribed} prescribed vertices")]
    TargetLength {
        /// The target (1-based).
        target: usize,
        /// Positions given.
        given: usize,
        /// Prescribed vertices.
        prescribed: usize,
    },
    /// A target position is NaN or infinite.
    #[error("target {target}: prescribed vertex {vertex} (point {point}) has a non-finite target")]
    NonFiniteTarget {
        /// The target (1-based).
        target: usize,
        /// The prescribed vertex (partition order).
        vertex: usize,
        /// Its point.
        point: u32,
    },
    /// A cell moved by the targets alone is inverted at a target.
    #[error(
        "cell {cell} has all its vertices prescribed and is inverted at target {target} \
         (vertices {vertices:?}): no schedule can reach this target"
    )]
    PrescribedCellInverted {
        /// The cell.
        cell: usize,
        /// The target (1-based).
        target: usize,
        /// Its vertices.
        vertices: Vec<u32>,
    },
    /// The step limit was reached before the last target.
    #[error(
        "step limit reached: {steps} steps accepted and the mesh is at {along:.6} of the way \
         from target {leg} to target {} (schedule position {position:.6}); raise --max-steps \
         or improve the mesh between steps",
        .leg + 1
    )]
    StepLimit {
        /// Steps accepted.
        steps: usize,
        /// The leg: from target `leg` to target `leg + 1` (target 0 is the initial mesh).
        leg: usize,
        /// The position on the leg, 0 to 1.
        along: f64,
        /// The schedule position, `leg + along`.
        position: f64,
    },
    /// The steps' progress toward a target fell so low that the step limit would be reached
    /// well before it.
    #[error(
        "the warp stalled: the last {window} steps moved the boundary {moved:.3e} of the way \
         from target {leg} to target {} (now at {along:.6}, {steps} steps accepted); even at \
         ten times that pace the {left} steps left of the step limit (--max-steps) would not \
         get there: the motion is not reachable without inverting a cell; improve the mesh \
         between steps (--improve), remesh, or raise --max-steps",
        .leg + 1
    )]
    Stalled {
        /// Steps accepted.
        steps: usize,
        /// The leg: from target `leg` to target `leg + 1`.
        leg: usize,
        /// The position on the leg, 0 to 1.
        along: f64,
        /// How far the last `window` steps moved along the leg.
        moved: f64,
        /// The steps measured.
        window: usize,
        /// Steps left before the step limit.
        left: usize,
    },
    /// A step still inverts cells after the most halvings allowed.
    #[error(
        "halving limit reached: step {step} toward target {target} from schedule position \
         {position:.6} still inverts {inverted} cells after {halvings} halvings (fraction \
         {fraction:.3e}); {accepted} steps were accepted; the mesh needs improvement between \
         steps (--improve) or the motion is not reachable"
    )]
    HalvingLimit {
        /// The step that failed (1-based).
        step: usize,
        /// The target approached (1-based).
        target: usize,
        /// The schedule position before the step.
        position: f64,
        /// Cells inverted at the last fraction tried.
        inverted: usize,
        /// Halvings done.
        halvings: u32,
        /// The last fraction tried, `(1/2)^halvings`.
        fraction: f64,
        /// Steps accepted before.
        accepted: usize,
    },
    /// The per-step hook changed the cells or the number of points.
    #[error("step {step}: the per-step hook changed the mesh topology")]
    HookChangedTopology {
        /// The step.
        step: usize,
    },
    /// The per-step hook moved a prescribed point.
    #[error("step {step}: the per-step hook moved prescribed point {point}")]
    HookMovedPrescribed {
        /// The step.
        step: usize,
        /// The point.
        point: u32,
    },
    /// The per-step hook inverted a cell.
    #[error("step {step}: the per-step hook inverted cell {cell}")]
    HookInverted {
        /// The step.
        step: usize,
        /// The first inverted cell.
        cell: usize,
    },
}

impl WarpError {
    /// 2 when the input is at fault, 1 for a limit or a failure at run time.
    pub fn exit_code(&self) -> i32 {
        use WarpError::*;
        match self {
            MaskLength { .. }
            | NothingPrescribed
            | UnconstrainedComponent { .. }
            | TopologyChanged
            | InvertedStart { .. }
            | NoTarget
            | TargetLength { .. }
            | NonFiniteTarget { .. }
            | PrescribedCellInverted { .. } => 2,
            TooManyEntries { .. }
            | DegenerateCell { .. }
            | SymbolicCholesky { .. }
            | FactorizationMemory
            | SolveMemory
            | NotPositiveDefinite { .. }
            | NotFactored
            | NoPreconditioner
            | NonPositiveDiagonal { .. }
            | NotConverged { .. }
            | Breakdown
            | StepLimit { .. }
            | Stalled { .. }
            | HalvingLimit { .. }
            | HookChangedTopology { .. }
            | HookMovedPrescribed { .. }
            | HookInverted { .. } => 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_keep_their_numbers() {
        let e = WarpError::StepLimit {
            steps: 2,
            leg: 0,
            along: 0.25,
            position: 0.25,
        };
        assert_eq!(
            e.to_string(),
            "step limit reached: 2 steps accepted and the mesh is at 0.250000 of the way from \
             target 0 to target 1 (schedule position 0.250000); raise --max-steps or improve \
             the mesh between steps"
        );
        assert_eq!(e.exit_code(), 1);
        let e = WarpError::NotConverged {
            iterations: 3,
            residual: 0.0123,
            tolerance: 1e-14,
        };
        assert_eq!(
            e.to_string(),
            "conjugate gradients did not converge in 3 iterations (relative residual 1.23e-2, \
             tolerance 1.0e-14)"
        );
        let e = WarpError::PrescribedCellInverted {
            cell: 4,
            target: 1,
            vertices: vec![1, 2, 3],
        };
        assert!(e.to_string().contains("(vertices [1, 2, 3])"), "{e}");
        assert_eq!(e.exit_code(), 2);
    }
}
