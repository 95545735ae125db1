//! Motion prediction as an optimal control problem (Wang et al. 2005): task files,
//! performance measures, constraints, the four discretizations and the three
//! formulations, transcribed into one sparse NLP with exact derivatives.
//!
//! * [`task`]: the task file and its validation into a [`task::Problem`];
//! * [`discretization`]: central differences, cubic Hermite, cubic B-spline, Chebyshev;
//! * [`blocks`], [`shooting`]: the nonlinear pieces (inverse dynamics at a point,
//!   end-effector targets, forward integration for state variable elimination);
//! * [`ad`]: exact Jacobians and Hessians of those pieces by forward-mode AD;
//! * [`fast`], [`kinematic`]: closed-form derivatives of the point and kinematic blocks;
//! * [`transcription`]: the NLP (variables, bounds, sparsity, evaluations);
//! * [`sites`]: what each variable and row stands for, to move multipliers between meshes;
//! * [`guess`]: initial guesses (inverse kinematics at the targets, warm starts);
//! * [`solve`]: solving, and the continuous trajectory reconstructed from a solution.

pub mod ad;
pub mod blocks;
pub mod collision;
pub mod discretization;
pub mod fast;
pub mod guess;
pub mod kinematic;
pub mod shooting;
pub mod sites;
pub mod solve;
pub mod task;
pub mod transcription;

pub use discretization::DiscretizationKind;
pub use solve::{solve_problem, solve_task, Outcome, Samples, Stage};
pub use task::{load_task, Formulation, Problem, TaskError, TaskSpec};
pub use transcription::{Transcription, TranscriptionError};
