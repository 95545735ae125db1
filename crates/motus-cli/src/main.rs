//! `motus`: predict how a digital human (or any articulated chain) moves to do a task,
//! by solving an optimal control problem (Wang et al. 2005).
//!
//! A thin shell over the libraries: arguments become a validated configuration, then
//! the library calls, then an exit code: 0 success, 1 the solve did not succeed,
//! 2 bad input or usage.

use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use motus_model::dynamics::inverse_dynamics;
use motus_model::file::model_to_spec;
use motus_model::{resolve_model, Data, Model};
use motus_ocp::task::{
    Continuation, Formulation, HessianChoice, LinearSolverChoice, Problem, SolverChoice,
};
use motus_ocp::{load_task, DiscretizationKind, Outcome, Samples, Transcription};
use motus_ocp::{Profile, SolveError, Start, TranscriptionError};
use motus_report::result::{ObjectiveTermValue, ResultFile, StageResult, Trajectory};
use motus_solve::{HessianMode, IterationInfo, LinearSolver, SolveStatus, SolverOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Writes to stdout. A closed pipe (`motus model upper_body | head -3`) is not an error:
/// the reader wants no more, so this and all later output is dropped and the command
/// carries on (files are still written, the exit code is unchanged). Any other write
/// error is returned.
fn write_stdout(args: std::fmt::Arguments) -> Result<()> {
    static CLOSED: AtomicBool = AtomicBool::new(false);
    if CLOSED.load(Ordering::Relaxed) {
        return Ok(());
    }
    let mut out = std::io::stdout().lock();
    match out.write_fmt(args).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {
            CLOSED.store(true, Ordering::Relaxed);
            Ok(())
        }
        Err(e) => Err(anyhow!("cannot write to standard output: {e}")),
    }
}

/// `print!` through [`write_stdout`]; evaluates to `Result<()>`.
macro_rules! out {
    ($($arg:tt)*) => { write_stdout(format_args!($($arg)*)) };
}

/// `println!` through [`write_stdout`]; evaluates to `Result<()>`.
macro_rules! outln {
    ($($arg:tt)*) => { write_stdout(format_args!("{}\n", format_args!($($arg)*))) };
}

/// `eprintln!` that never panics: when stderr is gone (`motus solve ... 2>&1 | head`)
/// the message is dropped and the command carries on, so the result is still written.
macro_rules! errln {
    ($($arg:tt)*) => {{
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

#[derive(Parser)]
#[command(
    name = "motus",
    version,
    about = "Predict human and robot motion by optimal control (Wang et al. 2005)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Solve a task file and write DIR/result.json and DIR/trajectory.csv.
    Solve {
        task: PathBuf,
        #[command(flatten)]
        method: MethodArgs,
        /// Output directory.
        #[arg(long, short, default_value = "out")]
        output: PathBuf,
        /// Start from the solution in this result directory (any method and mesh).
        #[arg(long)]
        guess: Option<PathBuf>,
        /// No progress lines on stderr.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Solve with every formulation x discretization pair and print the paper's table.
    Compare {
        task: PathBuf,
        #[arg(long)]
        intervals: Option<usize>,
        #[arg(long)]
        control_points: Option<usize>,
        /// Wall-clock limit of each pair's solve, s (a pair that hits it is reported
        /// with status max_time).
        #[arg(long)]
        time_limit: Option<f64>,
        /// CSV file for the table.
        #[arg(long, default_value = "out/compare.csv")]
        csv: PathBuf,
    },
    /// Compare the exact Jacobian and Hessian with finite differences at the initial guess.
    Check {
        task: PathBuf,
        #[command(flatten)]
        method: MethodArgs,
    },
    /// Joint torques of a recorded motion by inverse dynamics (eq. 7).
    InverseDynamics {
        /// Model file or built-in model name.
        #[arg(long)]
        model: String,
        /// CSV with a header: time, then q_<joint>..., qd_<joint>..., qdd_<joint>... .
        #[arg(long)]
        states: PathBuf,
        /// Output CSV (time, tau_<joint>...); stdout when omitted.
        #[arg(long)]
        output: Option<PathBuf>,
    },
    /// Summary and validity report of a model file or built-in model.
    Model { model: String },
    /// SVG and PNG figures of a result: joint angles, velocities, torques, stick figures.
    Plot {
        result_dir: PathBuf,
        /// Output directory (default: the result directory).
        #[arg(long)]
        output: Option<PathBuf>,
    },
    /// A self-contained HTML page that plays the motion in 3-D.
    Animate {
        result_dir: PathBuf,
        #[arg(long)]
        output: Option<PathBuf>,
    },
    /// Export a result as BVH, OpenSim .mot or CSV.
    Export {
        result_dir: PathBuf,
        #[arg(long, value_parser = ["bvh", "mot", "csv"])]
        format: String,
        #[arg(long)]
        output: Option<PathBuf>,
        /// Frames per second of the BVH.
        #[arg(long, default_value_t = 60.0)]
        fps: f64,
    },
}

#[derive(Args, Clone, Default)]
struct MethodArgs {
    #[arg(long, value_parser = ["sve", "dc", "di"])]
    formulation: Option<String>,
    #[arg(long, value_parser = ["cd", "hermite", "bspline", "chebyshev"])]
    discretization: Option<String>,
    #[arg(long)]
    intervals: Option<usize>,
    #[arg(long)]
    control_points: Option<usize>,
    #[arg(long)]
    max_iterations: Option<usize>,
    /// Wall-clock limit of the solve, s.
    #[arg(long)]
    time_limit: Option<f64>,
    #[arg(long, value_parser = ["auto", "exact", "lbfgs"])]
    hessian: Option<String>,
    /// KKT factor: `auto` (condensed dense where it pays) or `sparse`.
    #[arg(long, value_parser = ["auto", "sparse"])]
    linear_solver: Option<String>,
    /// NLP solver: `auto` (the compact interior-point method where it fits,
    /// pounce otherwise and as its fallback), `ipm` or `pounce`.
    #[arg(long, value_parser = ["auto", "ipm", "pounce"])]
    solver: Option<String>,
    #[arg(long)]
    tolerance: Option<f64>,
    /// Coarser interval counts solved first, e.g. `10,20`; `auto` (the default: for central
    /// differences from N = 200 on, N = 50 and then tenfold refinements) or `none`.
    #[arg(long)]
    continuation: Option<String>,
}

/// An error that ends the program with a given exit code.
enum Failure {
    /// Bad input or usage: exit code 2.
    Input(anyhow::Error),
    /// The solve did not succeed: exit code 1 (the message was already printed).
    Solve,
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Failure::Input(e)
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Solve) => ExitCode::from(1),
        Err(Failure::Input(e)) => {
            errln!("error: {}", error_text(&e));
            ExitCode::from(2)
        }
    }
}

/// The error and its causes, joined by ": ", leaving out a cause whose text the message
/// already contains (library errors embed their source, e.g. a task's model error).
fn error_text(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !text.contains(&c) {
            text.push_str(": ");
            text.push_str(&c);
        }
    }
    text
}

fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Solve {
            task,
            method,
            output,
            guess,
            quiet,
        } => solve_command(&task, &method, &output, guess.as_deref(), quiet),
        Command::Compare {
            task,
            intervals,
            control_points,
            time_limit,
            csv,
        } => compare_command(&task, intervals, control_points, time_limit, &csv),
        Command::Check { task, method } => check_command(&task, &method),
        Command::InverseDynamics {
            model,
            states,
            output,
        } => Ok(inverse_dynamics_command(
            &model,
            &states,
            output.as_deref(),
        )?),
        Command::Model { model } => Ok(model_command(&model)?),
        Command::Plot { result_dir, output } => {
            let result =
                motus_report::result::read_result_dir(&result_dir).map_err(anyhow::Error::from)?;
            let model = result
                .build_model(&result_dir.join("result.json"))
                .map_err(anyhow::Error::from)?;
            let out = output.unwrap_or_else(|| result_dir.clone());
            let files = motus_report::plot::plot_result(&result, &model, &out)
                .with_context(|| format!("cannot plot {}", result_dir.display()))?;
            for f in files {
                outln!("{}", f.display())?;
            }
            Ok(())
        }
        Command::Animate { result_dir, output } => {
            let result =
                motus_report::result::read_result_dir(&result_dir).map_err(anyhow::Error::from)?;
            let model = result
                .build_model(&result_dir.join("result.json"))
                .map_err(anyhow::Error::from)?;
            let out = output.unwrap_or_else(|| result_dir.join("animation.html"));
            motus_report::animate::write_animation_html(&result, &model, &out)
                .with_context(|| format!("cannot animate {}", result_dir.display()))?;
            outln!("{}", out.display())?;
            Ok(())
        }
        Command::Export {
            result_dir,
            format,
            output,
            fps,
        } => {
            let result =
                motus_report::result::read_result_dir(&result_dir).map_err(anyhow::Error::from)?;
            let model = result
                .build_model(&result_dir.join("result.json"))
                .map_err(anyhow::Error::from)?;
            let out = output.unwrap_or_else(|| result_dir.join(format!("motion.{format}")));
            let written = match format.as_str() {
                "bvh" => {
                    if !(fps.is_finite() && fps > 0.0) {
                        return Err(anyhow!("--fps must be positive, got {fps}").into());
                    }
                    motus_report::export::write_bvh(&result, &model, &out, fps)
                }
                "mot" => motus_report::export::write_opensim_mot(&result, &model, &out),
                _ => motus_report::export::write_csv(&result, &out),
            };
            written.with_context(|| format!("cannot export {}", result_dir.display()))?;
            outln!("{}", out.display())?;
            Ok(())
        }
    }
}

/// The largest N a task file may ask for (checked by `build_problem`); the same for
/// `--intervals`.
const MAX_INTERVALS: usize = 100_000;

impl MethodArgs {
    /// The method flags given on the command line, as typed (for error messages).
    fn overrides(&self) -> Vec<String> {
        let mut v = Vec::new();
        let mut add = |flag: &str, value: Option<String>| {
            if let Some(value) = value {
                v.push(format!("--{flag} {value}"));
            }
        };
        add("formulation", self.formulation.clone());
        add("discretization", self.discretization.clone());
        add("intervals", self.intervals.map(|n| n.to_string()));
        add("control-points", self.control_points.map(|n| n.to_string()));
        add("max-iterations", self.max_iterations.map(|n| n.to_string()));
        add("time-limit", self.time_limit.map(|t| t.to_string()));
        add("hessian", self.hessian.clone());
        add("linear-solver", self.linear_solver.clone());
        add("solver", self.solver.clone());
        add("tolerance", self.tolerance.map(|t| t.to_string()));
        add("continuation", self.continuation.clone());
        v
    }
}

/// A transcription error (too few intervals, bad control points, an unsupported
/// combination) as an input error naming the task file and the overriding flags.
fn method_error(task: &Path, m: &MethodArgs, e: impl std::fmt::Display) -> anyhow::Error {
    let flags = m.overrides();
    let with = if flags.is_empty() {
        String::new()
    } else {
        format!(" (with {} from the command line)", flags.join(" "))
    };
    anyhow!("{}: `method`{with}: {e}", task.display())
}

/// Loads a task and applies the command-line overrides.
fn load_problem(task: &Path, m: &MethodArgs) -> Result<Problem> {
    let (_, mut p) = load_task(task)?;
    if let Some(f) = &m.formulation {
        p.method.formulation =
            Formulation::parse(f).ok_or_else(|| anyhow!("unknown formulation `{f}`"))?;
    }
    if let Some(d) = &m.discretization {
        p.method.discretization =
            DiscretizationKind::parse(d).ok_or_else(|| anyhow!("unknown discretization `{d}`"))?;
    }
    if let Some(n) = m.intervals {
        if n > MAX_INTERVALS {
            bail!("--intervals {n} is more than {MAX_INTERVALS}");
        }
        p.method.intervals = n;
        // A coarser --intervals than the file's B-spline control points allow falls
        // back to the default count for the new mesh rather than failing.
        if m.control_points.is_none() && p.method.control_points.is_some_and(|k| k > n + 3) {
            p.method.control_points = None;
        }
    }
    if let Some(k) = m.control_points {
        p.method.control_points = Some(k);
    }
    if let Some(k) = m.max_iterations {
        p.method.max_iterations = k;
    }
    if let Some(t) = m.time_limit {
        if !(t.is_finite() && t > 0.0) {
            bail!("--time-limit must be a positive number of seconds, got {t}");
        }
        p.method.time_limit = Some(t);
    }
    if let Some(t) = m.tolerance {
        if !(t.is_finite() && t > 0.0) {
            bail!("--tolerance must be positive, got {t}");
        }
        p.method.tolerance = t;
    }
    match &m.continuation {
        Some(list) => {
            p.method.continuation =
                parse_continuation(list).with_context(|| task.display().to_string())?;
            motus_ocp::task::check_continuation(p.method.continuation.meshes(), p.method.intervals)
                .map_err(|e| anyhow!("{}: --continuation {list}: {e}", task.display()))?;
        }
        // A finer file list than --intervals keeps only the stages that are coarser.
        None if m.intervals.is_some() => {
            let n = p.method.intervals;
            if let Continuation::Meshes(stages) = &mut p.method.continuation {
                stages.retain(|&k| k < n);
            }
        }
        None => {}
    }
    if let Some(h) = &m.hessian {
        p.method.hessian = match h.as_str() {
            "exact" => HessianChoice::Exact,
            "lbfgs" => HessianChoice::Lbfgs,
            _ => HessianChoice::Auto,
        };
    }
    if let Some(l) = &m.linear_solver {
        p.method.linear_solver = match l.as_str() {
            "sparse" => LinearSolverChoice::Sparse,
            _ => LinearSolverChoice::Auto,
        };
    }
    if let Some(l) = &m.solver {
        p.method.solver = match l.as_str() {
            "ipm" => SolverChoice::Ipm,
            "pounce" => SolverChoice::Pounce,
            _ => SolverChoice::Auto,
        };
    }
    Ok(p)
}

/// `10,20` -> [10, 20]; `none` -> []; `auto`.
fn parse_continuation(list: &str) -> Result<Continuation> {
    if let Ok(word) = Continuation::from_word(list.trim()) {
        return Ok(word);
    }
    list.split(',')
        .map(|v| {
            v.trim().parse::<usize>().map_err(|_| {
                anyhow!(
                    "--continuation {list}: `{}` is not a number of intervals (give e.g. 10,20, auto or none)",
                    v.trim()
                )
            })
        })
        .collect::<Result<Vec<usize>>>()
        .map(Continuation::Meshes)
}

fn solver_options(p: &Problem, stop: Option<Arc<AtomicBool>>) -> SolverOptions {
    SolverOptions {
        tolerance: p.method.tolerance,
        max_iterations: p.method.max_iterations,
        max_seconds: p.method.time_limit,
        hessian: if p.method.hessian == HessianChoice::Lbfgs {
            HessianMode::Lbfgs
        } else {
            HessianMode::Exact
        },
        linear_solver: match p.method.linear_solver {
            LinearSolverChoice::Auto => LinearSolver::Auto,
            LinearSolverChoice::Sparse => LinearSolver::Sparse,
        },
        stop,
        ..SolverOptions::default()
    }
}

/// Solves (through the task's continuation stages, from `start` when given); bad method
/// settings come back as errors before any solve (see [`method_error`]).
fn solve(
    p: Problem,
    stop: Option<Arc<AtomicBool>>,
    start: Option<&Samples>,
    observer: &mut dyn FnMut(&IterationInfo),
) -> Result<(Outcome, Transcription), SolveError> {
    let options = solver_options(&p, stop);
    let solver = p.method.solver.solver();
    motus_ocp::solve_task(p, solver, &options, start, observer)
}

fn result_file(task: &Path, model: &Model, nlp: &Transcription, o: &Outcome) -> ResultFile {
    let p = &nlp.problem;
    let status = o.solution.status;
    let stages = if o.stages.is_empty() {
        String::new()
    } else {
        let each: Vec<String> = o
            .stages
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let without = if s.obstacles {
                    ""
                } else {
                    " without obstacles"
                };
                let cold = if i > 0 && !s.from_previous {
                    " from the guess"
                } else {
                    ""
                };
                format!("N = {}{without}{cold}: {}", s.intervals, s.iterations)
            })
            .collect();
        format!(" ({})", each.join(", "))
    };
    let message = if status.is_success() {
        format!("solved in {} iterations{stages}", o.total_iterations())
    } else {
        format!(
            "the solve did not succeed ({}): {}",
            status.as_str(),
            status.hint()
        )
    };
    let discretization = if nlp.formulation == Formulation::StateElimination {
        "grid".to_string()
    } else {
        p.method.discretization.as_str().to_string()
    };
    ResultFile {
        status: status.as_str().to_string(),
        message,
        formulation: nlp.formulation.as_str().to_string(),
        discretization: discretization.clone(),
        intervals: p.method.intervals,
        control_points: (discretization == "bspline").then(|| p.control_points()),
        final_time: o.final_time,
        objective: o.solution.objective,
        iterations: o.total_iterations(),
        solve_seconds: o.total_seconds(),
        stages: o
            .stages
            .iter()
            .map(|s| StageResult {
                intervals: s.intervals,
                obstacles: s.obstacles,
                from_previous: s.from_previous,
                status: s.status.as_str().to_string(),
                iterations: s.iterations,
                solve_seconds: s.solve_seconds,
            })
            .collect(),
        variables: o.variables,
        constraints: o.constraints,
        jacobian_nonzeros: o.jacobian_nonzeros,
        jacobian_dense_nonzeros: o.variables * o.constraints,
        constraint_violation: o.solution.constraint_violation,
        objective_terms: o
            .objective_terms
            .iter()
            .map(|(name, weight, value)| ObjectiveTermValue {
                name: name.clone(),
                weight: *weight,
                value: *value,
            })
            .collect(),
        task: task.display().to_string(),
        model: model_to_spec(model),
        trajectory: Trajectory {
            joint_names: model.joints.iter().map(|j| j.name.clone()).collect(),
            time: o.trajectory.time.clone(),
            q: o.trajectory.q.clone(),
            qd: o.trajectory.qd.clone(),
            qdd: o.trajectory.qdd.clone(),
            tau: o.trajectory.tau.clone(),
        },
    }
}

fn progress_printer(quiet: bool) -> impl FnMut(&IterationInfo) {
    let mut header = false;
    move |it: &IterationInfo| {
        if quiet {
            return;
        }
        // A header per stage: a continuation restarts the count.
        if !header || it.iteration == 0 {
            errln!(
                "{:>5} {:>16} {:>10} {:>10}",
                "iter",
                "objective",
                "inf_pr",
                "inf_du"
            );
            header = true;
        }
        errln!(
            "{:>5} {:>16.9e} {:>10.2e} {:>10.2e}",
            it.iteration,
            it.objective,
            it.primal_infeasibility,
            it.dual_infeasibility
        );
    }
}

/// The trajectory of a previous result, as a warm start for any method and mesh.
fn guess_from_result(dir: &Path, dof: usize) -> Result<Samples> {
    let r = motus_report::result::read_result_dir(dir)?;
    let traj = r.trajectory;
    if traj.joint_names.len() != dof {
        bail!(
            "{}: the result has {} joints but the task's model has {dof}",
            dir.display(),
            traj.joint_names.len(),
        );
    }
    let file = dir.join("result.json");
    let t = r.final_time;
    if !(t.is_finite() && t > 0.0) {
        bail!(
            "{}: `final_time` is {t}; a guess needs a positive final time",
            file.display()
        );
    }
    let m = traj.time.len();
    if m < 2 || traj.time[m - 1] <= traj.time[0] {
        bail!(
            "{}: a guess needs a trajectory of at least two samples over a positive time, \
             this one has {m} sample(s)",
            file.display()
        );
    }
    if let Some((i, _)) = traj
        .q
        .iter()
        .zip(&traj.qd)
        .enumerate()
        .find(|(_, (q, qd))| q.iter().chain(qd.iter()).any(|v| !v.is_finite()))
    {
        bail!(
            "{}: trajectory sample {i} has a non-finite q or qd; it cannot be a guess",
            file.display()
        );
    }
    Ok(Samples {
        time: traj.time,
        q: traj.q,
        qd: traj.qd,
        qdd: traj.qdd,
        tau: traj.tau,
    })
}

fn solve_command(
    task: &Path,
    m: &MethodArgs,
    output: &Path,
    guess: Option<&Path>,
    quiet: bool,
) -> Result<(), Failure> {
    let p = load_problem(task, m)?;
    // Fail before a long solve, not after it, when the result cannot be written.
    check_output_dir(output)?;
    let model = p.model.clone();
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        // A second Ctrl-C while stopping kills the process the usual way.
        let _ = ctrlc::set_handler(move || {
            if stop.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        });
    }
    let initial = match guess {
        Some(dir) => Some(guess_from_result(dir, p.model.dof())?),
        None => None,
    };
    let mut printer = progress_printer(quiet);
    let (outcome, nlp) =
        solve(p, Some(stop), initial.as_ref(), &mut printer).map_err(|e| match (e, guess) {
            (SolveError::Transcription(e @ TranscriptionError::Start(_)), Some(dir)) => {
                anyhow!("{}: {e}", dir.join("result.json").display())
            }
            (e, _) => method_error(task, m, e),
        })?;
    let result = result_file(task, &model, &nlp, &outcome);
    let status = outcome.solution.status;
    if let Some(why) = &outcome.guess_fallback {
        errln!(
            "note: the solve started from the linear guess, not the inverse-kinematics one: {why}"
        );
    }
    // The summary comes first, so that it is not lost if the files cannot be written.
    errln!(
        "{}: T = {:.6} s, objective = {:.9e}, {} iterations, {:.3} s, max constraint violation {:.2e}",
        status.as_str(),
        outcome.final_time,
        outcome.solution.objective,
        outcome.total_iterations(),
        outcome.total_seconds(),
        outcome.solution.constraint_violation
    );
    motus_report::result::write_result_dir(output, &result).map_err(anyhow::Error::from)?;
    errln!("wrote {}", output.join("result.json").display());
    if status.is_success() {
        // The solver judges convergence on its scaled problem; say so when the
        // unscaled constraints are visibly violated (exit code unchanged).
        let violation = outcome.solution.constraint_violation;
        if violation > SUSPECT_VIOLATION {
            errln!(
                "warning: the solver reports success but the largest constraint violation is \
                 {violation:.2e} (more than {SUSPECT_VIOLATION:e}); check the solution, or try \
                 another discretization or fewer intervals"
            );
        }
        Ok(())
    } else {
        errln!(
            "{}: the solve did not succeed ({}); the result holds the last iterate",
            task.display(),
            status.as_str()
        );
        errln!("hint: {}", status.hint());
        let n = nlp.problem.method.intervals;
        let from_guess = matches!(
            status,
            SolveStatus::LocallyInfeasible | SolveStatus::Failed | SolveStatus::MaxIterations
        );
        if from_guess
            && outcome.stages.is_empty()
            && n >= 40
            && nlp.problem.method.formulation != Formulation::StateElimination
        {
            // Measured on case 2 with dc at N = 100 to 1000: failing from the guess,
            // solved through halvings from about N / 8.
            errln!(
                "hint: on fine meshes a coarse-to-fine continuation often converges where the direct solve does not: --continuation {},{},{}",
                n / 8,
                n / 4,
                n / 2
            );
        }
        Err(Failure::Solve)
    }
}

/// Above this unscaled constraint violation a successful solve gets a warning.
const SUSPECT_VIOLATION: f64 = 1e-3;

/// Checks that `dir` is, or can become, a directory: it is a directory, or it does not
/// exist and its nearest existing ancestor is a directory. Creates nothing.
fn check_output_dir(dir: &Path) -> Result<()> {
    use std::io::ErrorKind;
    let mut path = dir;
    loop {
        match std::fs::metadata(path) {
            Ok(meta) if meta.is_dir() => return Ok(()),
            Ok(_) => bail!(
                "{}: cannot write the result there: {} is not a directory",
                dir.display(),
                path.display()
            ),
            Err(e) if matches!(e.kind(), ErrorKind::NotFound | ErrorKind::NotADirectory) => {
                match path.parent() {
                    Some(parent) if !parent.as_os_str().is_empty() => path = parent,
                    _ => return Ok(()),
                }
            }
            Err(e) => bail!(
                "{}: cannot write the result there: {}: {e}",
                dir.display(),
                path.display()
            ),
        }
    }
}

fn variables_description(f: Formulation, d: DiscretizationKind, free_time: bool) -> String {
    let t = if free_time { "T, " } else { "" };
    let q = match d {
        DiscretizationKind::CentralDifference | DiscretizationKind::Chebyshev => "q",
        DiscretizationKind::Hermite => "q, qd",
        DiscretizationKind::BSpline => "P_q",
    };
    match f {
        Formulation::StateElimination => format!("{t}tau"),
        Formulation::DirectCollocation => format!("{t}{q}, tau"),
        Formulation::DifferentialInclusion => format!("{t}{q}"),
    }
}

fn compare_command(
    task: &Path,
    intervals: Option<usize>,
    control_points: Option<usize>,
    time_limit: Option<f64>,
    csv: &Path,
) -> Result<(), Failure> {
    let args = MethodArgs {
        intervals,
        control_points,
        time_limit,
        ..MethodArgs::default()
    };
    let base = load_problem(task, &args)?;
    let pairs: Vec<(Formulation, DiscretizationKind)> = Formulation::ALL
        .into_iter()
        .flat_map(|f| DiscretizationKind::ALL.into_iter().map(move |d| (f, d)))
        .filter(|&(f, d)| {
            f != Formulation::StateElimination || d == DiscretizationKind::CentralDifference
        })
        .collect();
    let problem_of = |f, d| {
        let mut p = base.clone();
        p.method.formulation = f;
        p.method.discretization = d;
        p
    };
    // Every pair must be buildable (and the table writable) before any is solved, so
    // that bad input is reported at once rather than after minutes of solving. A pair
    // that cannot express the task (e.g. sve with velocity limits) is left out, and said.
    let mut skipped = Vec::new();
    let mut runnable = Vec::new();
    for &(f, d) in &pairs {
        // Building is pure: the start does not matter for the check.
        let checked = problem_of(f, d);
        let still = Profile {
            start: checked.q0.clone(),
            end: checked.q0.clone(),
            rest_to_rest: false,
        };
        match Transcription::new(checked, Start::Profile(&still)) {
            Ok(_) => runnable.push((f, d)),
            Err(TranscriptionError::Unsupported(why)) => skipped.push((f, d, why)),
            Err(e) => {
                let pair = MethodArgs {
                    formulation: Some(f.as_str().to_string()),
                    discretization: Some(d.as_str().to_string()),
                    ..args.clone()
                };
                return Err(method_error(task, &pair, e).into());
            }
        }
    }
    let pair_name = |f: Formulation, d: DiscretizationKind| {
        if f == Formulation::StateElimination {
            format!("{} grid", f.as_str())
        } else {
            format!("{} {}", f.as_str(), d.as_str())
        }
    };
    if csv.is_dir() {
        return Err(anyhow!("--csv {}: is a directory, not a file", csv.display()).into());
    }
    if let Some(dir) = csv.parent().filter(|d| !d.as_os_str().is_empty()) {
        check_output_dir(dir)?;
    }
    let mut rows = Vec::new();
    let mut failed = false;
    for (f, d, why) in &skipped {
        errln!("skipping {}: {why}", pair_name(*f, *d));
    }
    for (f, d) in runnable {
        let p = problem_of(f, d);
        let model = p.model.clone();
        let free = p.free_time();
        errln!("solving {} ...", pair_name(f, d));
        let (o, nlp) =
            solve(p, None, None, &mut |_| {}).map_err(|e| method_error(task, &args, e))?;
        failed |= !o.solution.status.is_success();
        let r = result_file(task, &model, &nlp, &o);
        rows.push(motus_report::table::ComparisonRow::from_result(
            &r,
            variables_description(f, d, free),
        ));
    }
    outln!("{}", motus_report::table::comparison_markdown(&rows))?;
    for (f, d, why) in &skipped {
        outln!("\nNot run: {} ({why}).", pair_name(*f, *d))?;
    }
    if let Some(dir) = csv.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    motus_report::result::write_atomically(
        csv,
        motus_report::table::comparison_csv(&rows).as_bytes(),
    )
    .map_err(anyhow::Error::from)?;
    errln!("wrote {}", csv.display());
    if failed {
        errln!("some pairs did not solve; see the Status column");
        return Err(Failure::Solve);
    }
    Ok(())
}

fn check_command(task: &Path, m: &MethodArgs) -> Result<(), Failure> {
    let p = load_problem(task, m)?;
    let solver = p.method.solver.solver();
    let (profile, _) = motus_ocp::strategy::guess::default_profile(&p, solver)
        .map_err(|e| method_error(task, m, e))?;
    let mut nlp =
        Transcription::new(p, Start::Profile(&profile)).map_err(|e| method_error(task, m, e))?;
    let mut x = nlp.initial_guess().to_vec();
    // Move off the (often symmetric) guess deterministically so no entry vanishes by accident.
    for (i, v) in x.iter_mut().enumerate() {
        *v += 1e-3 * ((i as f64 * 0.7548776662).fract() - 0.5);
    }
    let dims = motus_solve::Nlp::dims(&nlp);
    let options = motus_solve::CheckOptions {
        hessian: nlp.has_exact_hessian(),
        ..Default::default()
    };
    let report =
        motus_solve::check_derivatives(&mut nlp, &x, &options).map_err(|e| anyhow!("{e}"))?;
    outln!(
        "variables {}, constraints {}, Jacobian non-zeros {}, Hessian non-zeros {}",
        dims.variables,
        dims.constraints,
        dims.jacobian_nonzeros,
        dims.hessian_nonzeros
    )?;
    let show = |name: &str, part: &motus_solve::PartReport| {
        let worst = part.worst_relative.as_ref();
        match worst {
            Some(w) => outln!(
                "{name:<9} {} entries, worst relative error {:.2e} at ({}, {}): exact {:.9e}, finite difference {:.9e}",
                part.compared, w.relative_error, w.row, w.col, w.exact, w.finite_difference
            ),
            None => outln!("{name:<9} {} entries", part.compared),
        }
    };
    show("gradient", &report.gradient)?;
    show("jacobian", &report.jacobian)?;
    match &report.hessian {
        Some(h) => show("hessian", h)?,
        None => outln!("hessian   not checked (L-BFGS)")?,
    }
    let tol = 1e-5;
    if report.passes(tol) {
        outln!("ok: all derivatives agree with finite differences to {tol:e} (relative)")?;
        Ok(())
    } else {
        outln!("MISMATCH: some derivative differs from finite differences by more than {tol:e}")?;
        Err(Failure::Solve)
    }
}

fn model_command(name: &str) -> Result<()> {
    let model = resolve_model(name, None)?;
    let n = model.dof();
    outln!(
        "model {} ({} DOF, {} links with mass, total mass {:.3} kg)",
        model.name,
        n,
        model.links.iter().filter(|l| l.mass > 0.0).count(),
        model.total_mass()
    )?;
    if !model.description.is_empty() {
        outln!("{}", model.description)?;
    }
    outln!("gravity {:?} m/s^2", model.gravity)?;
    outln!(
        "{:>3} {:<24} {:<9} {:<24} {:>8} {:>21} {:>9} {:>21} {:>8}",
        "#",
        "joint",
        "type",
        "parent",
        "mass",
        "q limits",
        "qd max",
        "tau limits",
        "q_N"
    )?;
    let fmt_pair = |a: f64, b: f64| {
        if a.is_finite() || b.is_finite() {
            format!("[{a:.3}, {b:.3}]")
        } else {
            "none".into()
        }
    };
    for (i, (j, l)) in model.joints.iter().zip(&model.links).enumerate() {
        let parent = j
            .parent
            .map_or("base".to_string(), |p| model.joints[p].name.clone());
        let kind = format!("{:?}", j.kind).to_lowercase();
        let vel = if j.velocity_limit.is_finite() {
            format!("{:.2}", j.velocity_limit)
        } else {
            "none".into()
        };
        outln!(
            "{i:>3} {:<24} {:<9} {:<24} {:>8.3} {:>21} {:>9} {:>21} {:>8.3}",
            j.name,
            kind,
            parent,
            l.mass,
            fmt_pair(j.q_lower, j.q_upper),
            vel,
            fmt_pair(j.tau_lower, j.tau_upper),
            j.q_natural
        )?;
    }
    for p in &model.points {
        outln!(
            "point {} on {} at {:?} m",
            p.name,
            model.joints[p.link].name,
            p.position
        )?;
    }
    if !model.self_collision.is_empty() {
        outln!("self-collision pairs: {}", model.self_collision.len())?;
    }
    // Validity report: the model loaded, so its file is valid; check the dynamics too.
    let mut data = Data::<f64>::new(&model);
    let q = model.q_natural();
    let m = motus_model::dynamics::mass_matrix(&model, &mut data, &q).to_vec();
    let mut chol = m.clone();
    let mut rhs = vec![1.0; n];
    match motus_model::dynamics::cholesky_solve(&mut chol, n, &mut rhs) {
        Ok(()) => outln!("valid: mass matrix positive definite at the natural posture")?,
        Err(e) => outln!("warning: {e} at the natural posture (a massless chain end?)")?,
    }
    Ok(())
}

/// Parses the states CSV of `inverse-dynamics`.
fn inverse_dynamics_command(model_name: &str, states: &Path, output: Option<&Path>) -> Result<()> {
    let model = resolve_model(model_name, None)?;
    let n = model.dof();
    let file = states.display().to_string();
    let text =
        std::fs::read_to_string(states).with_context(|| format!("{file}: cannot read the file"))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines
        .next()
        .ok_or_else(|| anyhow!("{file}: the file is empty; it needs a header line"))?;
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let find = |name: &str| cols.iter().position(|c| *c == name);
    let time_col =
        find("time").ok_or_else(|| anyhow!("{file}: line 1: no `time` column in the header"))?;
    let index = |prefix: &str| -> Result<Vec<usize>> {
        model
            .joints
            .iter()
            .map(|j| {
                find(&format!("{prefix}_{}", j.name))
                    .ok_or_else(|| anyhow!("{file}: line 1: missing column `{prefix}_{}`", j.name))
            })
            .collect()
    };
    let (iq, iqd, iqdd) = (index("q")?, index("qd")?, index("qdd")?);
    let mut data = Data::<f64>::new(&model);
    let mut out = String::from("time");
    for j in &model.joints {
        out.push_str(&format!(",tau_{}", j.name));
    }
    out.push('\n');
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for (ln, line) in lines {
        let vals: Vec<&str> = line.split(',').map(str::trim).collect();
        if vals.len() != cols.len() {
            bail!(
                "{file}: line {}: {} values but the header has {} columns",
                ln + 1,
                vals.len(),
                cols.len()
            );
        }
        let num = |c: usize| -> Result<f64> {
            let v: f64 = vals[c].parse().map_err(|_| {
                anyhow!(
                    "{file}: line {}: column `{}`: `{}` is not a number",
                    ln + 1,
                    cols[c],
                    vals[c]
                )
            })?;
            if !v.is_finite() {
                bail!(
                    "{file}: line {}: column `{}`: {v} is not finite",
                    ln + 1,
                    cols[c]
                );
            }
            Ok(v)
        };
        let t = num(time_col)?;
        for j in 0..n {
            q[j] = num(iq[j])?;
            qd[j] = num(iqd[j])?;
            qdd[j] = num(iqdd[j])?;
        }
        let tau = inverse_dynamics(&model, &mut data, &q, &qd, &qdd, &[]);
        out.push_str(&format!("{t}"));
        for v in tau {
            out.push_str(&format!(",{v}"));
        }
        out.push('\n');
    }
    match output {
        Some(path) => {
            motus_report::result::write_atomically(path, out.as_bytes())?;
            errln!("wrote {}", path.display());
        }
        None => out!("{out}")?,
    }
    Ok(())
}
