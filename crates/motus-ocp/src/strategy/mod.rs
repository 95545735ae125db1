//! Solving a task: the initial guess (computed once per task), the single solve of one
//! transcription, and coarse-to-fine continuation over several meshes.
//!
//! * [`guess`]: the inverse-kinematics posture at the targets and the default profile;
//! * [`continuation`]: [`solve_task`], the stages of a task's continuation;
//! * [`compare`]: the formulation x discretization pairs of a task (Table 4);
//! * [`check`]: exact derivatives against finite differences at the start.

pub mod check;
pub mod compare;
pub mod continuation;
pub mod guess;

pub use continuation::{auto_coarse_meshes, solve_task};

/// Why a task cannot be solved as asked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    #[error(transparent)]
    Transcription(#[from] TranscriptionError),
    #[error(transparent)]
    Guess(#[from] GuessError),
}

impl SolveError {
    /// The error as a front end reports it: the file and task-file key it concerns
    /// (`method.guess` for the initial guess, `method` otherwise), then what is wrong.
    /// A trajectory that cannot start the solve is the guess's fault, so it names
    /// `guess_file`, the result file the trajectory came from.
    pub fn message(&self, task_file: &str, guess_file: &str) -> String {
        match self {
            SolveError::Transcription(e @ TranscriptionError::Start(_)) => {
                format!("{guess_file}: {e}")
            }
            SolveError::Guess(_) => format!("{task_file}: `method.guess`: {self}"),
            SolveError::Transcription(_) => format!("{task_file}: `method`: {self}"),
        }
    }
}

/// Solves a task through its continuation (see [`solve_task`]) with its own solver
/// settings, from `start` when given; raising `stop` ends the solve at the next
/// iteration with the current iterate.
pub fn solve_with_settings(
    task: &Task,
    stop: Option<Arc<AtomicBool>>,
    start: Option<&Samples>,
    observer: &mut dyn FnMut(&IterationInfo),
) -> Result<Outcome, SolveError> {
    let options = task.solver.options(stop);
    Ok(solve_task(task, task.solver.solver(), &options, start, observer)?.0)
}

use crate::task::{Method, Problem, Task};
use crate::trajectory::{Samples, Start};
use crate::transcription::accuracy::Accuracy;
use crate::transcription::{Transcription, TranscriptionError};
use guess::{default_profile, GuessError};
use motus_solve::{Backend, IterationInfo, Nlp, NlpSolver, Solution, SolveStatus, SolverOptions};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// The result of one solve.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub solution: Solution,
    pub final_time: f64,
    pub trajectory: Samples,
    /// (term name, weight, unweighted value)
    pub objective_terms: Vec<(String, f64, f64)>,
    pub variables: usize,
    pub constraints: usize,
    pub jacobian_nonzeros: usize,
    pub exact_hessian: bool,
    /// Every stage of a continuation, the final one last (empty for a single solve).
    pub stages: Vec<Stage>,
    /// Why the default guess of the first solve is not the IK one `guess = "auto"`
    /// asked for, if so.
    pub guess_fallback: Option<GuessError>,
    /// The solution on its fine trajectory (None for state variable elimination).
    pub accuracy: Option<Accuracy>,
}

/// One stage of a continuation.
#[derive(Debug, Clone, PartialEq)]
pub struct Stage {
    pub intervals: usize,
    /// Whether the stage had the task's obstacles (see `method.obstacle_continuation`).
    pub obstacles: bool,
    /// Whether it started from the previous stage's solution (else from the guess).
    pub from_previous: bool,
    pub status: SolveStatus,
    pub iterations: usize,
    pub solve_seconds: f64,
}

impl Outcome {
    /// Iterations of all stages (of the solve when there are none).
    pub fn total_iterations(&self) -> usize {
        if self.stages.is_empty() {
            self.solution.iterations
        } else {
            self.stages.iter().map(|s| s.iterations).sum()
        }
    }
    /// Solver time of all stages, s.
    pub fn total_seconds(&self) -> f64 {
        if self.stages.is_empty() {
            self.solution.solve_seconds
        } else {
            self.stages.iter().map(|s| s.solve_seconds).sum()
        }
    }
}

/// The transcription of `problem` by `method` from `start`, with the exact Hessian
/// as the task's settings ask; refuses `solver = "ipm"` where there is none.
pub fn transcription(
    task: &Task,
    problem: Problem,
    method: Method,
    start: Start,
) -> Result<Transcription, SolveError> {
    let nlp = Transcription::new(problem, method, task.solver.hessian, start)?;
    if task.solver.backend == Backend::Ipm && !nlp.has_exact_hessian() {
        return Err(SolveError::Transcription(TranscriptionError::Unsupported(
            "solver = \"ipm\" needs the exact Hessian, and this task uses L-BFGS \
             (hessian = \"lbfgs\", or state variable elimination, or a block too \
             large for the exact one); use solver = \"auto\" or \"pounce\""
                .into(),
        )));
    }
    Ok(nlp)
}

/// The transcription of a task on its own mesh, started from its default profile (the
/// inverse-kinematics posture solved where the task asks for it), and why that profile
/// is not the IK one `guess = "auto"` asked for, if so.
pub fn transcribe(task: &Task) -> Result<(Transcription, Option<GuessError>), SolveError> {
    let (profile, fallback) = default_profile(
        &task.problem,
        task.strategy.guess,
        task.solver.solver(),
        &motus_solve::SolverOptions::default(),
    )?;
    let nlp = transcription(
        task,
        task.problem.clone(),
        task.method,
        Start::Profile(&profile),
    )?;
    Ok((nlp, fallback))
}

/// Builds the NLP on the task's own mesh (ignoring its continuation, see
/// [`solve_task`]), from `start` or the default profile, solves it once with `solver`
/// and reconstructs the trajectory.
pub fn solve_problem(
    task: &Task,
    solver: &dyn NlpSolver,
    options: &SolverOptions,
    start: Option<&Samples>,
    observer: &mut dyn FnMut(&IterationInfo),
) -> Result<(Outcome, Transcription), SolveError> {
    let (nlp, fallback) = match start {
        Some(samples) => (
            transcription(
                task,
                task.problem.clone(),
                task.method,
                Start::Trajectory(samples),
            )?,
            None,
        ),
        None => transcribe(task)?,
    };
    let (mut outcome, nlp) = solve_transcription(nlp, solver, options, observer);
    outcome.guess_fallback = fallback;
    Ok((outcome, nlp))
}

pub(crate) fn solve_transcription(
    mut nlp: Transcription,
    solver: &dyn NlpSolver,
    options: &SolverOptions,
    observer: &mut dyn FnMut(&IterationInfo),
) -> (Outcome, Transcription) {
    let mut options = options.clone();
    if !nlp.has_exact_hessian() {
        options.hessian = motus_solve::HessianMode::Lbfgs;
    }
    let solution = solver.solve(&mut nlp, &options, observer);
    let outcome = outcome_of(&mut nlp, solution);
    (outcome, nlp)
}

/// Packs a solution with its reconstructed trajectory.
pub fn outcome_of(nlp: &mut Transcription, solution: Solution) -> Outcome {
    let dims = nlp.dims();
    let x = solution.x.clone();
    let final_time = nlp.final_time(&x);
    let samples_count = (10 * nlp.method.intervals() + 1).clamp(101, 2001);
    let trajectory = nlp.trajectory(&x, samples_count);
    let objective_terms = nlp.objective_terms(&x);
    let accuracy = nlp.accuracy(&x);
    Outcome {
        solution,
        final_time,
        trajectory,
        objective_terms,
        variables: dims.variables,
        constraints: dims.constraints,
        jacobian_nonzeros: dims.jacobian_nonzeros,
        exact_hessian: nlp.has_exact_hessian(),
        stages: Vec::new(),
        guess_fallback: None,
        accuracy,
    }
}
