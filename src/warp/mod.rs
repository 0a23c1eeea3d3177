//! FEMWARP (the paper's section 3.2 and Algorithm 1, lines 12-27): the P1 stiffness matrix of
//! the Laplacian partitioned into free and prescribed vertices ([`assembly`]), the interior
//! solve of eq. (5) with a direct and an iterative back end ([`solve`]), and the step control
//! that halves toward the reached boundary until no cell inverts ([`step_control`]). One code
//! path for triangles and tetrahedra. Validity is geometry (`det > 0`); mesh quality reaches
//! the step control from above, as the per-step hook and the observer.

mod error;
pub use error::WarpError;

pub mod assembly;
pub mod solve;
pub mod step_control;

pub use assembly::{local_stiffness, CsrMatrix, Partition, Stiffness};
pub use solve::{
    make_solver, Backend, DirectSolver, LinearSolver, PcgSolver, SolveInfo, SolverOptions,
};
pub use step_control::{
    check_inputs, count_inverted, first_inverted, no_improvement, prescribed_positions, warp, Mode,
    Schedule, StepHook, StepInfo, StepObserver, WarpOptions,
};
