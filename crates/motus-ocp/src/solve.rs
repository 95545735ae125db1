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
//! moved onto the new mesh ([`crate::sites`]), which the interior-point method takes as
//! a warm start (small bound push and multiplier floor, so a small barrier parameter).
//! With obstacles (and `method.obstacle_continuation`), a first stage on the first mesh
//! leaves them out: its optimum is a far better start than a guess through an obstacle.
//! `continuation = "auto"` (the default) picks the coarse stages itself where they pay
//! ([`auto_coarse_meshes`]) and solves the fine mesh cold where a state constraint is
//! active at the coarse optimum.

use crate::collision::CollisionCheck;
use crate::discretization::DiscretizationKind;
use crate::task::{Continuation, Formulation, Problem};
use crate::transcription::{Transcription, TranscriptionError};
use motus_model::dynamics::{forward_dynamics, inverse_dynamics};
use motus_model::Data;
use motus_solve::{IterationInfo, Nlp, NlpSolver, Solution, SolveStatus, SolverOptions, WarmStart};

/// A trajectory sampled at increasing times, arrays indexed [sample][joint].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Samples {
    pub time: Vec<f64>,
    pub q: Vec<Vec<f64>>,
    pub qd: Vec<Vec<f64>>,
    pub qdd: Vec<Vec<f64>>,
    pub tau: Vec<Vec<f64>>,
}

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
    pub guess_fallback: Option<crate::guess::GuessError>,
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
/// Measured on the arm's cases 1, 3 and 3r (DI and DC, N = 200 to 1000), the fine stage
/// from the coarse solution takes 2 to 9 iterations where a cold solve takes 7 to 16,
/// and fewer when the last refinement is at most 10x (case 1 DI-CD at N = 1000: 9 from
/// N = 50, 5 from N = 100, which itself takes 4 from N = 50), so that the cost grows
/// no faster than N. The first stage stays at 50: it is wasted where a state constraint turns
/// out active, and case 2 takes 28 and 29 iterations there against 97 to 141 at 100.
/// With Hermite, B-splines and Chebyshev the fine stage often took longer than a cold
/// solve (case 1 DC-Hermite at N = 1000: 98 iterations in all against 51), so they are
/// solved cold.
pub fn auto_coarse_meshes(problem: &Problem, has_start: bool) -> Vec<usize> {
    let m = &problem.method;
    let eligible = m.continuation == Continuation::Auto
        && m.discretization == DiscretizationKind::CentralDifference
        && m.formulation != Formulation::StateElimination
        && m.intervals >= AUTO_MIN_INTERVALS
        && !has_start
        && !has_obstacles(problem);
    if !eligible {
        return Vec::new();
    }
    let mut meshes = vec![AUTO_FIRST];
    let mut k = m.intervals / AUTO_REFINEMENT;
    let mut finer = Vec::new();
    while k > AUTO_FIRST {
        finer.push(k);
        k /= AUTO_REFINEMENT;
    }
    meshes.extend(finer.into_iter().rev());
    meshes
}

fn has_obstacles(problem: &Problem) -> bool {
    problem
        .collisions
        .iter()
        .any(|c| matches!(c, CollisionCheck::LinkObstacle { .. }))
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
/// junctions of its arcs, which move on a finer mesh (case 2 at N = 1000, with
/// |q2| <= 2 active: 111 fine-stage iterations from the N = 50 solution, 34 cold). If
/// the fine solve does not succeed (and was not stopped), it is run again from the
/// other start; every attempt is a [`Stage`].
pub fn solve_task(
    problem: Problem,
    solver: &dyn NlpSolver,
    options: &SolverOptions,
    start: Option<&Samples>,
    observer: &mut dyn FnMut(&IterationInfo),
) -> Result<(Outcome, Transcription), TranscriptionError> {
    let auto_meshes = auto_coarse_meshes(&problem, start.is_some());
    let auto = !auto_meshes.is_empty();
    let coarse = if auto {
        auto_meshes
    } else {
        problem.method.continuation.meshes().to_vec()
    };
    let mut meshes: Vec<(usize, bool)> = coarse
        .iter()
        .chain([&problem.method.intervals])
        .map(|&m| (m, true))
        .collect();
    if has_obstacles(&problem) && problem.method.obstacle_continuation && start.is_none() {
        meshes.insert(0, (meshes[0].0, false));
    }
    let mut stager = Stager {
        problem: &problem,
        solver,
        options,
        observer,
        started: std::time::Instant::now(),
        stages: Vec::new(),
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
    problem: &'a Problem,
    solver: &'a dyn NlpSolver,
    options: &'a SolverOptions,
    observer: &'o mut dyn FnMut(&IterationInfo),
    started: std::time::Instant,
    stages: Vec<Stage>,
    /// Why the first stage's default guess is not the IK one, if so.
    first_fallback: Option<crate::guess::GuessError>,
    /// Whether the task has more than one stage (then `stages` is reported).
    several: bool,
}

impl Stager<'_, '_> {
    /// One stage on `intervals`, from `previous`'s trajectory (else the default
    /// guess) and, with `warm`, from its solution's multipliers.
    fn run(
        &mut self,
        intervals: usize,
        obstacles: bool,
        previous: Option<&Samples>,
        warm: Option<(&Transcription, &WarmStart)>,
    ) -> Result<(Outcome, Transcription), TranscriptionError> {
        let p = stage_problem(self.problem, intervals, obstacles, previous.is_some());
        let mut nlp = Transcription::new(p)?;
        if let Some(prev) = previous {
            let x = crate::guess::warm_start(&nlp, prev)?;
            nlp.set_initial_point(&x);
        }
        let mut opts = self.options.clone();
        if let Some((from, multipliers)) = warm {
            opts.warm_start = nlp.multipliers_from(from, multipliers);
        }
        if let Some(limit) = self.options.max_seconds {
            // One budget for all stages.
            opts.max_seconds = Some((limit - self.started.elapsed().as_secs_f64()).max(1e-3));
        }
        let (outcome, nlp) = solve_transcription(nlp, self.solver, &opts, self.observer);
        if self.stages.is_empty() {
            self.first_fallback = outcome.guess_fallback.clone();
        }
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

    /// The task's outcome: the last stage's, with the record of all.
    fn finish(self, mut outcome: Outcome, nlp: Transcription) -> (Outcome, Transcription) {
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
    let central = d.kind == crate::discretization::DiscretizationKind::CentralDifference;
    let (mut dq, mut ddq) = (vec![0.0; d.dof], vec![0.0; d.dof]);
    for ((t, q), qd) in samples.time.iter().zip(&mut samples.q).zip(&mut samples.qd) {
        let s = t / t_final;
        if central {
            d.central_difference_c1(xs, s, q, &mut dq);
        } else {
            d.sample(xs, s, q, &mut dq, &mut ddq);
        }
        for (v, d) in qd.iter_mut().zip(&dq) {
            *v = d / t_final;
        }
    }
    samples
}

/// The problem of one continuation stage: `intervals` intervals, the file's B-spline
/// control points where they fit that mesh (else its default), the obstacles or not,
/// no further stages, and no IK guess when a warm start replaces it anyway.
fn stage_problem(problem: &Problem, intervals: usize, obstacles: bool, warm: bool) -> Problem {
    let mut p = problem.clone();
    p.method.continuation = Continuation::Meshes(Vec::new());
    if !obstacles {
        p.collisions
            .retain(|c| !matches!(c, CollisionCheck::LinkObstacle { .. }));
    }
    if intervals != p.method.intervals {
        p.method.intervals = intervals;
        if p.method.control_points.is_some_and(|k| k > intervals + 3) {
            p.method.control_points = None;
        }
    }
    if warm {
        p.method.guess = crate::task::GuessChoice::Linear;
    }
    p
}

/// Builds the NLP, solves it once on `method.intervals` (ignoring
/// `method.continuation`, see [`solve_task`]) and reconstructs the trajectory.
pub fn solve_problem(
    problem: Problem,
    solver: &dyn NlpSolver,
    options: &SolverOptions,
    initial: Option<&[f64]>,
    observer: &mut dyn FnMut(&IterationInfo),
) -> Result<(Outcome, Transcription), TranscriptionError> {
    let mut nlp = Transcription::new(problem)?;
    if let Some(x) = initial {
        if x.len() == nlp.variables() {
            nlp.set_initial_point(x);
        }
    }
    Ok(solve_transcription(nlp, solver, options, observer))
}

fn solve_transcription(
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
    let samples_count = (10 * nlp.problem.method.intervals + 1).clamp(101, 2001);
    let trajectory = reconstruct(nlp, &x, samples_count);
    let objective_terms = nlp.objective_terms(&x);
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
        guess_fallback: nlp.guess_fallback().cloned(),
    }
}

/// Samples the continuous trajectory of a solution vector at `count` uniform times.
pub fn reconstruct(nlp: &Transcription, x: &[f64], count: usize) -> Samples {
    let p: &Problem = &nlp.problem;
    let n = p.model.dof();
    let t_final = nlp.final_time(x);
    let mut out = Samples::default();
    let mut data = Data::<f64>::new(&p.model);
    let s_of = |k: usize| k as f64 / (count - 1) as f64;
    match (&nlp.discretization, nlp.shooting_block()) {
        (Some(d), _) => {
            let xs = &x[nlp.layout.state_offset..nlp.layout.state_offset + nlp.layout.state_count];
            let (mut q, mut dq, mut ddq) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            // Torque variables of direct collocation, at the evaluation points (sorted in s).
            let tau_vars = nlp.tau_variables(x);
            for k in 0..count {
                let s = s_of(k);
                d.sample(xs, s, &mut q, &mut dq, &mut ddq);
                let qd: Vec<f64> = dq.iter().map(|v| v / t_final).collect();
                let qdd: Vec<f64> = ddq.iter().map(|v| v / (t_final * t_final)).collect();
                let tau = if nlp.formulation == Formulation::DirectCollocation {
                    interpolate_points(d.points.iter().map(|p| p.s), tau_vars, n, s)
                } else {
                    inverse_dynamics(&p.model, &mut data, &q, &qd, &qdd, &p.loads).to_vec()
                };
                out.time.push(s * t_final);
                out.q.push(q.clone());
                out.qd.push(qd);
                out.qdd.push(qdd);
                out.tau.push(tau);
            }
        }
        (None, Some(shoot)) => {
            // Integrate with a fine step and record the states at the sample times.
            let nint = shoot.intervals;
            let tau_vars = nlp.tau_variables(x);
            let node_s: Vec<f64> = (0..=nint).map(|i| i as f64 / nint as f64).collect();
            let steps = (count - 1) * 8;
            let dt = t_final / steps as f64;
            let mut q = p.q0.clone();
            let mut qd = p.qd0.clone();
            let tau_at = |s: f64| interpolate_points(node_s.iter().copied(), tau_vars, n, s);
            let accel = |q: &[f64], qd: &[f64], s: f64, data: &mut Data<f64>| -> Vec<f64> {
                let tau = tau_at(s);
                forward_dynamics(&p.model, data, q, qd, &tau, &p.loads)
                    .map(|a| a.to_vec())
                    .unwrap_or_else(|_| vec![f64::NAN; n])
            };
            for step in 0..=steps {
                let s = step as f64 / steps as f64;
                if step % 8 == 0 {
                    let qdd = accel(&q, &qd, s, &mut data);
                    out.time.push(s * t_final);
                    out.q.push(q.clone());
                    out.qd.push(qd.clone());
                    out.qdd.push(qdd);
                    out.tau.push(tau_at(s));
                }
                if step == steps {
                    break;
                }
                let ds = 1.0 / steps as f64;
                let k1v = qd.clone();
                let k1a = accel(&q, &qd, s, &mut data);
                let mid = |base: &[f64], k: &[f64], h: f64| -> Vec<f64> {
                    base.iter().zip(k).map(|(b, k)| b + h * dt * k).collect()
                };
                let (q2, qd2) = (mid(&q, &k1v, 0.5), mid(&qd, &k1a, 0.5));
                let k2a = accel(&q2, &qd2, s + 0.5 * ds, &mut data);
                let (q3, qd3) = (mid(&q, &qd2, 0.5), mid(&qd, &k2a, 0.5));
                let k3a = accel(&q3, &qd3, s + 0.5 * ds, &mut data);
                let (q4, qd4) = (mid(&q, &qd3, 1.0), mid(&qd, &k3a, 1.0));
                let k4a = accel(&q4, &qd4, s + ds, &mut data);
                for j in 0..n {
                    q[j] += dt / 6.0 * (k1v[j] + 2.0 * qd2[j] + 2.0 * qd3[j] + qd4[j]);
                    qd[j] += dt / 6.0 * (k1a[j] + 2.0 * k2a[j] + 2.0 * k3a[j] + k4a[j]);
                }
            }
        }
        (None, None) => {}
    }
    out
}

/// Linear interpolation in s of per-point vectors stored point-major in `values`.
fn interpolate_points(
    points: impl Iterator<Item = f64>,
    values: &[f64],
    n: usize,
    s: f64,
) -> Vec<f64> {
    let ps: Vec<f64> = points.collect();
    let m = ps.len();
    if m == 0 {
        return vec![0.0; n];
    }
    let k = ps.partition_point(|&x| x <= s).clamp(1, m.max(2) - 1);
    if m == 1 {
        return values[..n].to_vec();
    }
    let (a, b) = (ps[k - 1], ps[k]);
    let u = if b > a {
        ((s - a) / (b - a)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (0..n)
        .map(|j| (1.0 - u) * values[(k - 1) * n + j] + u * values[k * n + j])
        .collect()
}
