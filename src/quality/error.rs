//! The typed causes of this stage's errors: each variant carries the numbers of the failure,
//! its message is derived from them, and [`QualityError::exit_code`] says whose fault it is.

/// Why a mesh cannot be improved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QualityError {
    /// An improvement method that does not exist.
    #[error("unknown improvement method '{name}' (expected none, newton, ps, untangle or all)")]
    UnknownMethod {
        /// The name given.
        name: String,
    },
    /// A point coordinate is NaN or infinite, so the optimizer cannot start.
    #[error("point {point} has a non-finite coordinate: {method} needs a valid mesh")]
    NonFinitePoint {
        /// The point.
        point: usize,
        /// The optimizer ("feasible Newton", "pattern search").
        method: String,
    },
    /// The mesh has inverted or degenerate cells, so the optimizer cannot start.
    #[error(
        "{count} inverted or degenerate cell(s) (first: cell {first}): {method} needs a mesh \
         without inverted cells; untangle it first (`ventrack improve --method untangle`)"
    )]
    InvertedCells {
        /// Cells with `det <= 0`.
        count: usize,
        /// The first of them.
        first: usize,
        /// The optimizer.
        method: String,
    },
    /// The objective is undefined on a mesh checked valid.
    #[error("objective undefined on a valid mesh")]
    ObjectiveUndefined,
    /// Feasible Newton's iterate has an inverted cell (the line search keeps them out).
    #[error("feasible Newton reached an inverted cell")]
    NewtonInverted,
    /// A point coordinate is NaN or infinite, so untangling cannot start.
    #[error("point {point} has a non-finite coordinate: cannot untangle")]
    UntangleNonFinite {
        /// The point.
        point: usize,
    },
    /// Inverted cells remain after the last sweep of untangling.
    #[error(
        "untangling left {left} of {before} inverted cells after {sweeps} sweeps (cells whose \
         vertices are all prescribed cannot be untangled)"
    )]
    UntangleIncomplete {
        /// Inverted cells left.
        left: usize,
        /// Inverted cells before.
        before: usize,
        /// Sweeps done.
        sweeps: usize,
    },
}

impl QualityError {
    /// 2 when the input is at fault, 1 for a limit or a failure at run time.
    pub fn exit_code(&self) -> i32 {
        use QualityError::*;
        match self {
            UnknownMethod { .. }
            | NonFinitePoint { .. }
            | InvertedCells { .. }
            | UntangleNonFinite { .. } => 2,
            ObjectiveUndefined | NewtonInverted | UntangleIncomplete { .. } => 1,
        }
    }
}
