//! Solving a transcribed problem and reconstructing the continuous trajectory.
//!
//! The trajectory is sampled on a uniform grid with the interpolation the
//! discretization implies: q, qd, qdd from the parameterization; tau by inverse
//! dynamics (differential inclusion), by linear interpolation of the torque variables
//! (direct collocation), or by forward integration with the optimal torques (state
//! variable elimination, where q and qd come from the integrator).
//!
//! [`solve_task`] adds coarse-to-fine continuation: the problem is solved on each of
//! `method.continuation`'s coarser meshes in turn, then on `method.intervals`, each
//! stage starting from the previous stage's trajectory ([`crate::guess::warm_start`]),
//! the usual remedy for a fine mesh that fails from a poor guess (Betts 2010, sec. 4.9),
//! and, after a converged stage of the same scheme and obstacles, from its multipliers
//! moved onto the new mesh ([`crate::transcription::sites`]), which the interior-point method takes as
//! a warm start (small bound push and multiplier floor, so a small barrier parameter).
//! With obstacles (and `method.obstacle_continuation`), a first stage on the first mesh
//! leaves them out: its optimum is a far better start than a guess through an obstacle.
//! `continuation = "auto"` (the default) picks the coarse stages itself where they pay
//! ([`auto_coarse_meshes`]) and solves the fine mesh cold where a state constraint is
//! active at the coarse optimum.

use super::{solve_transcription, transcription, Outcome, SolveError, Stage};
use crate::discretization::DiscretizationKind;
use crate::strategy::guess::{default_profile, GuessError};
use crate::task::{Continuation, Task};
use crate::trajectory::{Profile, Samples, Start};
use crate::transcription::Transcription;
use motus_solve::{IterationInfo, NlpSolver, SolveStatus, SolverOptions, WarmStart};

/// `Continuation::Auto` applies from this many final intervals on.
const AUTO_MIN_INTERVALS: usize = 200;
/// Its first stage, which also tells whether a state constraint is active.
const AUTO_FIRST: usize = 50;
/// The refinement between its later stages.
const AUTO_REFINEMENT: usize = 10;

/// The coarser meshes `Continuation::Auto` solves first, if any: for direct collocation
/// and differential inclusion with central differences on N >= `AUTO_MIN_INTERVALS`
/// intervals, without a start trajectory or obstacles (which have their own first
/// stage), N = 50 and then N / 10, N / 100, ... where they exceed 50 (N = 1000: 50, 100).
///
/// From a coarse solution the fine stage takes far fewer iterations than a cold solve
/// on these meshes, and the cost grows no faster than N; the first stage stays at 50,
/// where a wasted stage (a state constraint active) costs least; the other schemes'
/// fine stages were often slower from a coarse solution than cold, so they are solved
/// cold (figures in docs/performance.md).
pub fn auto_coarse_meshes(task: &Task, has_start: bool) -> Vec<usize> {
    let n = task.method.intervals();
    let eligible = task.strategy.continuation == Continuation::Auto
        && task.method.discretization() == Some(DiscretizationKind::CentralDifference)
        && n >= AUTO_MIN_INTERVALS
        && !has_start
        && !task.problem.has_obstacles();
    if !eligible {
        return Vec::new();
    }
    let mut meshes = vec![AUTO_FIRST];
    let mut k = n / AUTO_REFINEMENT;
    let mut finer = Vec::new();
    while k > AUTO_FIRST {
        finer.push(k);
        k /= AUTO_REFINEMENT;
    }
    meshes.extend(finer.into_iter().rev());
    meshes
}

/// Solves a task as its method says: from `start` (a previous trajectory) or the
/// default guess, through the continuation stages, if any, to `method.intervals`.
///
/// With `Continuation::Auto` and coarse meshes from [`auto_coarse_meshes`], each stage
/// starts from the previous one's solution and multipliers as long as the stages
/// converge with no state path constraint active
/// ([`Transcription::state_constraint_active`]). Once one is active (or a stage fails),
/// the remaining coarse stages are skipped and the fine mesh is solved from the
/// default guess: the multiplier of a state constraint can concentrate at the
/// junctions of its arcs, which move on a finer mesh. If the fine solve does not
/// succeed (and was not stopped), it is run again from the other start; every attempt
/// is a [`Stage`].
pub fn solve_task(
    task: &Task,
    solver: &dyn NlpSolver,
    options: &SolverOptions,
    start: Option<&Samples>,
    observer: &mut dyn FnMut(&IterationInfo),
) -> Result<(Outcome, Transcription), SolveError> {
    let auto_meshes = auto_coarse_meshes(task, start.is_some());
    let auto = !auto_meshes.is_empty();
    let coarse = if auto {
        auto_meshes
    } else {
        task.strategy.continuation.meshes().to_vec()
    };
    let mut meshes: Vec<(usize, bool)> = coarse
        .iter()
        .chain([&task.method.intervals()])
        .map(|&m| (m, true))
        .collect();
    if task.problem.has_obstacles() && task.strategy.obstacle_continuation && start.is_none() {
        meshes.insert(0, (meshes[0].0, false));
    }
    let mut stager = Stager {
        task,
        solver,
        options,
        observer,
        started: std::time::Instant::now(),
        stages: Vec::new(),
        profiles: [None, None],
        first_fallback: None,
        several: meshes.len() > 1,
    };
    let mut previous: Option<Samples> = start.cloned();
    // The previous converged stage: its transcription and multipliers, whether it had
    // the obstacles (the obstacle stage starts without multipliers: an obstacle-free
    // path crosses the obstacles, where multipliers from nothing would pin the
    // clearances near zero), and whether a state path constraint is active there.
    let mut solved: Option<(Transcription, WarmStart, bool, bool)> = None;
    let last = meshes.len() - 1;
    for (k, &(intervals, obstacles)) in meshes.iter().enumerate() {
        let warm = solved
            .as_ref()
            .filter(|s| s.2 == obstacles)
            .map(|s| (&s.0, &s.1));
        // Auto: once a stage failed or found a state constraint active, on to the
        // fine mesh.
        let cold_fine = solved.as_ref().is_none_or(|s| s.3);
        if auto && k > 0 && k < last && cold_fine {
            continue;
        }
        if k == last && auto {
            let starts: &[bool] = match (warm.is_some(), cold_fine) {
                (true, false) => &[true, false],
                (true, true) => &[false, true],
                (false, _) => &[false],
            };
            for (i, &from_coarse) in starts.iter().enumerate() {
                let (outcome, nlp) = if from_coarse {
                    stager.run(intervals, obstacles, previous.as_ref(), warm)?
                } else {
                    stager.run(intervals, obstacles, None, None)?
                };
                if succeeded(outcome.solution.status)
                    || stopped(outcome.solution.status)
                    || i + 1 == starts.len()
                {
                    return Ok(stager.finish(outcome, nlp));
                }
            }
        }
        let (outcome, mut nlp) = stager.run(intervals, obstacles, previous.as_ref(), warm)?;
        let usable = outcome.trajectory.q.iter().flatten().all(|v| v.is_finite())
            && outcome.trajectory.time.len() >= 2;
        if k == last || stopped(outcome.solution.status) || (!usable && !auto) {
            return Ok(stager.finish(outcome, nlp));
        }
        if !usable {
            (previous, solved) = (None, None);
            continue;
        }
        solved = if succeeded(outcome.solution.status) {
            let active = auto
                && nlp
                    .state_constraint_active(&outcome.solution.x)
                    .unwrap_or(true);
            let multipliers = WarmStart::from_solution(&outcome.solution);
            previous = Some(handover(&nlp, &outcome.solution.x, outcome.trajectory));
            Some((nlp, multipliers, obstacles, active))
        } else {
            previous = Some(handover(&nlp, &outcome.solution.x, outcome.trajectory));
            None
        };
    }
    unreachable!("the last mesh returns")
}

fn succeeded(status: SolveStatus) -> bool {
    matches!(
        status,
        SolveStatus::Solved | SolveStatus::SolvedToAcceptableLevel
    )
}

fn stopped(status: SolveStatus) -> bool {
    matches!(status, SolveStatus::UserStop | SolveStatus::MaxTime)
}

/// Runs the stages of one [`solve_task`] and keeps their record.
struct Stager<'a, 'o> {
    task: &'a Task,
    solver: &'a dyn NlpSolver,
    options: &'a SolverOptions,
    observer: &'o mut dyn FnMut(&IterationInfo),
    started: std::time::Instant,
    stages: Vec<Stage>,
    /// The default profile of the stages without and with the obstacles, computed the
    /// first time a stage starts cold (the IK posture depends on the obstacles only).
    profiles: [Option<Profile>; 2],
    /// Why the first stage's default guess is not the IK one, if so.
    first_fallback: Option<GuessError>,
    /// Whether the task has more than one stage (then `stages` is reported).
    several: bool,
}

impl Stager<'_, '_> {
    /// One stage on `intervals`, from `previous`'s trajectory (else the default
    /// profile) and, with `warm`, from its solution's multipliers.
    fn run(
        &mut self,
        intervals: usize,
        obstacles: bool,
        previous: Option<&Samples>,
        warm: Option<(&Transcription, &WarmStart)>,
    ) -> Result<(Outcome, Transcription), SolveError> {
        let task = self.task;
        let p = if obstacles {
            task.problem.clone()
        } else {
            task.problem.without_obstacles()
        };
        let method = task.method.with_intervals(intervals);
        let nlp = match previous {
            Some(prev) => transcription(task, p, method, Start::Trajectory(prev))?,
            None => {
                let slot = usize::from(obstacles);
                if self.profiles[slot].is_none() {
                    let guess = task.strategy.guess;
                    let limits = self.remaining();
                    let (profile, fallback) =
                        default_profile(&p, guess, task.solver.solver(), &limits)?;
                    if self.stages.is_empty() {
                        self.first_fallback = fallback;
                    }
                    self.profiles[slot] = Some(profile);
                }
                let profile = self.profiles[slot].as_ref().expect("made above");
                transcription(task, p, method, Start::Profile(profile))?
            }
        };
        let mut opts = self.remaining();
        if let Some((from, multipliers)) = warm {
            opts.warm_start = nlp.multipliers_from(from, multipliers);
        }
        let (outcome, nlp) = solve_transcription(nlp, self.solver, &opts, self.observer);
        self.stages.push(Stage {
            intervals,
            obstacles,
            from_previous: previous.is_some() && !self.stages.is_empty(),
            status: outcome.solution.status,
            iterations: outcome.solution.iterations,
            solve_seconds: outcome.solution.solve_seconds,
        });
        Ok((outcome, nlp))
    }

    /// The options with what is left of the time limit: one budget for the guess, the
    /// transcriptions and all stages.
    fn remaining(&self) -> SolverOptions {
        let mut opts = self.options.clone();
        if let Some(limit) = self.options.max_seconds {
            // Spent (zero or less): the solver returns the start at once, `max_time`.
            opts.max_seconds = Some(limit - self.started.elapsed().as_secs_f64());
        }
        opts
    }

    /// The task's outcome: the last stage's, with the record of all.
    /// A success whose point violates a row or bound by more than
    /// [`motus_solve::SOLVED_VIOLATION`] is not reported as one.
    fn finish(self, mut outcome: Outcome, nlp: Transcription) -> (Outcome, Transcription) {
        let s = &mut outcome.solution;
        // NaN counts as violated.
        let violated = s.constraint_violation > motus_solve::SOLVED_VIOLATION
            || s.constraint_violation.is_nan();
        if s.status.is_success() && violated {
            s.status = SolveStatus::ConstraintsViolated;
        }
        outcome.guess_fallback = self.first_fallback;
        if self.several {
            outcome.stages = self.stages;
        }
        (outcome, nlp)
    }
}

/// The trajectory the next stage starts from: the stage's own, with q and qd
/// resampled at the sample times, for central differences on a C1 curve
/// ([`crate::discretization::Discretization::central_difference_c1`]).
fn handover(nlp: &Transcription, x: &[f64], mut samples: Samples) -> Samples {
    let Some(d) = &nlp.discretization else {
        return samples;
    };
    let xs = &x[nlp.layout.state_offset..nlp.layout.state_offset + nlp.layout.state_count];
    let t_final = nlp.final_time(x);
    let (mut dq, mut ddq) = (vec![0.0; d.dof], vec![0.0; d.dof]);
    for ((t, q), qd) in samples.time.iter().zip(&mut samples.q).zip(&mut samples.qd) {
        let s = t / t_final;
        d.smooth_sample(xs, s, q, &mut dq, &mut ddq);
        for (v, d) in qd.iter_mut().zip(&dq) {
            *v = d / t_final;
        }
    }
    samples
}

/// Fine meshes from which a continuation often converges where a direct solve does
/// not (case 2 with direct collocation at N = 100 to 1000, failing from the guess,
/// solved through halvings from about N / 8): N / 8, N / 4, N / 2 after a failed
/// single solve of a collocation method on N >= 40, as a `--continuation` list, when
/// the first of those meshes solves (a task that is infeasible on it too gets none).
pub fn suggested_continuation(task: &Task, outcome: &Outcome) -> Option<String> {
    let n = task.method.intervals();
    let from_guess = matches!(
        outcome.solution.status,
        SolveStatus::LocallyInfeasible | SolveStatus::Failed | SolveStatus::MaxIterations
    );
    let collocation = task.method.discretization().is_some();
    if !(from_guess && outcome.stages.is_empty() && n >= 40 && collocation) {
        return None;
    }
    let mut coarse = task.clone();
    coarse.method = task.method.with_intervals(n / 8);
    coarse.strategy.continuation = Continuation::Meshes(Vec::new());
    let options = task.solver.options(None);
    let (first, _) = solve_task(&coarse, task.solver.solver(), &options, None, &mut |_| {}).ok()?;
    succeeded(first.solution.status).then(|| format!("{},{},{}", n / 8, n / 4, n / 2))
}
