//! Mesh quality: the inverse mean ratio of the paper's eq. (7) with its derivatives, the
//! statistics of the paper's tables, and mesh quality improvement (the paper's Section 4.6):
//! feasible Newton on eq. (6), the worst-cell pattern search, and untangling.

mod error;
pub use error::QualityError;

mod metric;
mod stats;
mod step;

pub mod improve;
pub mod newton;
pub mod objective;
pub mod pattern_search;
pub mod untangle;

pub use improve::{hook_from_arg, step_hook, ImproveOptions, ImproveReport, Improver, Method};
pub use metric::{inverse_mean_ratio, inverse_mean_ratio_gradient, CellQuality};
pub use newton::{feasible_newton, NewtonOptions, NewtonReport, StoppingRule, Termination};
pub use objective::{
    cell_q2, cell_q2_hessian, objective, objective_all_cells, CellHessian, Objective,
};
pub use pattern_search::{pattern_search, PatternSearchOptions, PatternSearchReport};
pub use stats::{cell_qualities, QualityStats, HISTOGRAM_EDGES};
pub use step::StepRecord;
pub use untangle::{untangle, UntangleOptions, UntangleReport};

/// Runs `op` on a thread of rayon's pool (in place when already on one). The optimizers make
/// thousands of short parallel calls (one per CG iteration, per line-search trial); from a
/// thread outside the pool each is handed over and waited for, which on the 2D reference mesh
/// cost more than the work itself. From a pool thread a call too small to split runs in place.
pub(crate) fn on_pool<R: Send>(op: impl FnOnce() -> R + Send) -> R {
    rayon::scope(|_| op())
}
