//! `motus`: predict how a digital human (or any articulated chain) moves to do a task,
//! by solving an optimal control problem (Wang et al. 2005).
//!
//! A thin shell over the libraries: arguments become a validated task, then the
//! library calls, then what they say and an exit code: 0 success, 1 the solve did not
//! succeed, 2 bad input or usage, 3 an output could not be written.

use anyhow::{anyhow, Context, Result};
use clap::Parser;
use motus_model::dynamics::{check_mass_matrix, inverse_dynamics};
use motus_model::{resolve_model, Data};
use motus_ocp::strategy::compare::{method_pairs, PairError};
use motus_ocp::task::{load_task, Task, TaskError};
use motus_ocp::{solve_with_settings, Outcome, SolveError};
use motus_report::result::{read_result_dir, write_result_dir, ResultFile};
use motus_report::{
    check_writable_dir, check_writable_file, result_file, table, write_atomically, ReportError,
};
use motus_solve::{IterationInfo, WarmStart};
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

mod args;
mod output;
mod population;
use args::{Cli, Command, ExportFormat, MethodArgs};
use output::{errln, outln};

/// An error that ends the program with a given exit code.
enum Failure {
    /// Bad input or usage: exit code 2; an output that cannot be written
    /// ([`ReportError::Write`] in the chain): exit code 3.
    Input(anyhow::Error),
    /// The solve did not succeed: exit code 1 (the message was already printed).
    Solve,
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Failure::Input(e)
    }
}

impl From<ReportError> for Failure {
    fn from(e: ReportError) -> Self {
        Failure::Input(e.into())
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
            errln!("error: {}", output::error_text(&e));
            ExitCode::from(if is_write_error(&e) { 3 } else { 2 })
        }
    }
}

/// Whether the error is that an output could not be written (exit code 3), not bad input.
fn is_write_error(e: &anyhow::Error) -> bool {
    e.chain()
        .any(|c| matches!(c.downcast_ref(), Some(ReportError::Write { .. })))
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
        } => {
            let args = MethodArgs {
                intervals,
                control_points,
                time_limit,
                ..MethodArgs::default()
            };
            compare_command(&task, &args, &csv)
        }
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
        Command::Subject(a) => Ok(population::subject_command(&a)?),
        Command::Ergonomics {
            result_dir,
            task,
            json,
        } => Ok(population::ergonomics_command(
            &result_dir,
            task.as_deref(),
            json.as_deref(),
        )?),
        Command::Batch(a) => population::batch_command(&a),
        Command::Plot { result_dir, output } => {
            let (result, model) = read_result(&result_dir)?;
            let out = output.unwrap_or_else(|| result_dir.clone());
            let files = motus_report::plot::plot_result(&result, &model, &out)
                .with_context(|| format!("cannot plot {}", result_dir.display()))?;
            for f in files {
                outln!("{}", f.display())?;
            }
            Ok(())
        }
        Command::Animate { result_dir, output } => {
            let (result, model) = read_result(&result_dir)?;
            let out = output.unwrap_or_else(|| result_dir.join("animation.html"));
            check_writable_file(&out)?;
            motus_report::animate::write_animation_html(&result, &model, &out)
                .with_context(|| format!("cannot animate {}", result_dir.display()))?;
            Ok(outln!("{}", out.display())?)
        }
        Command::Export {
            result_dir,
            format,
            output,
            fps,
        } => {
            let (result, model) = read_result(&result_dir)?;
            let name = ["bvh", "mot", "csv"][format as usize];
            let out = output.unwrap_or_else(|| result_dir.join(format!("motion.{name}")));
            check_writable_file(&out)?;
            let written = match format {
                ExportFormat::Bvh => {
                    if !(fps.is_finite() && fps > 0.0) {
                        return Err(anyhow!("--fps must be positive, got {fps}").into());
                    }
                    motus_report::export::write_bvh(&result, &model, &out, fps)
                }
                ExportFormat::Mot => motus_report::export::write_opensim_mot(&result, &model, &out),
                ExportFormat::Csv => motus_report::export::write_csv(&result, &out),
            };
            written.with_context(|| format!("cannot export {}", result_dir.display()))?;
            Ok(outln!("{}", out.display())?)
        }
        Command::CompareMotion {
            result_dir,
            measured,
            mapping,
            csv,
            plot,
            from,
            to,
        } => {
            let (result, model) = read_result(&result_dir)?;
            let result_file = result_dir.join("result.json");
            let mapping = motus_report::compare_motion::result_mapping(
                &result,
                &model,
                mapping.as_deref(),
                &result_file,
            )?;
            let storage = motus_report::compare_motion::read_storage(&measured)?;
            let comparison = motus_report::compare_motion::compare_motion(
                &result,
                &model,
                &mapping,
                &storage,
                from,
                to,
                &result_file,
            )?;
            let csv = csv.unwrap_or_else(|| result_dir.join("compare_motion.csv"));
            let plot = plot.unwrap_or_else(|| result_dir.join("compare_motion.svg"));
            for (flag, path) in [("--csv", &csv), ("--plot", &plot)] {
                if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(dir).map_err(|e| ReportError::Write {
                        file: dir.display().to_string(),
                        message: format!("cannot create the directory for {flag}: {e}"),
                    })?;
                }
                check_writable_file(path).map_err(|e| anyhow!("{flag}: {e}"))?;
            }
            outln!("{}", comparison.markdown().trim_end())?;
            write_atomically(&csv, comparison.csv().as_bytes()).map_err(anyhow::Error::from)?;
            comparison
                .write_svg(
                    &plot,
                    &result_dir.display().to_string(),
                    &measured.display().to_string(),
                )
                .map_err(anyhow::Error::from)?;
            errln!("wrote {}", csv.display());
            errln!("wrote {}", plot.display());
            Ok(())
        }
    }
}

/// The start of a solve of `task` from the result in `dir`, validated like any result
/// (a note when it was solved for another model), with its multipliers when it was
/// solved on the same transcription.
fn guess_start(dir: &Path, task: &Task) -> Result<(motus_ocp::Samples, Option<WarmStart>)> {
    let result = read_result_dir(dir)?;
    let (samples, note) = result.guess_for(dir, &task.problem.model)?;
    if let Some(note) = note {
        errln!("note: {note}");
    }
    Ok((samples, result.warm_start_for(task)))
}

fn read_result(dir: &Path) -> Result<(ResultFile, motus_model::Model)> {
    let result = read_result_dir(dir)?;
    let model = result.build_model(&dir.join("result.json"))?;
    Ok((result, model))
}

/// Loads a task with the command line's method settings; an error in one of them says
/// which flag set it.
fn load(task: &Path, m: &MethodArgs) -> Result<Task> {
    let overrides = m
        .overrides()
        .map_err(|e| anyhow!("{}: {e}", task.display()))?;
    load_task(task, &overrides).map_err(|e| {
        let flag = e
            .key()
            .and_then(|k| k.strip_prefix("method."))
            .and_then(|k| m.flag(k));
        match (flag, e) {
            (Some(flag), TaskError::Invalid { file, key, message }) => {
                anyhow!("{file}: `{key}` ({flag} on the command line): {message}")
            }
            (_, e) => e.into(),
        }
    })
}

/// A solve error as input: it names the task file and the key it concerns.
fn solve_error(task: &Path, e: SolveError) -> anyhow::Error {
    anyhow!("{}", e.message(&task.display().to_string(), "result.json"))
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

/// Solves a task through its continuation, from `start` when given.
fn solve(
    t: &Task,
    stop: Option<Arc<AtomicBool>>,
    start: Option<&motus_ocp::Samples>,
    observer: &mut dyn FnMut(&IterationInfo),
) -> Result<Outcome, SolveError> {
    solve_with_settings(t, stop, start, observer)
}

fn solve_command(
    task: &Path,
    m: &MethodArgs,
    output: &Path,
    guess: Option<&Path>,
    quiet: bool,
) -> Result<(), Failure> {
    let t = load(task, m)?;
    // Fail before a long solve, not after it, when the result cannot be written.
    check_writable_dir(output)?;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        // Ctrl-C and SIGTERM (schedulers, `timeout`); a second one while stopping kills
        // the process the usual way.
        let _ = ctrlc::set_handler(move || {
            if stop.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        });
    }
    let (start, warm) = match guess {
        Some(dir) => {
            let (samples, warm) = guess_start(dir, &t)?;
            (Some(samples), warm)
        }
        None => (None, None),
    };
    let mut printer = progress_printer(quiet);
    let guess_file = guess.unwrap_or(Path::new(".")).join("result.json");
    let mut options = t.solver.options(Some(stop));
    options.warm_start = warm;
    let solved = motus_ocp::solve_task(
        &t,
        t.solver.solver(),
        &options,
        start.as_ref(),
        &mut printer,
    );
    let outcome = solved.map(|(o, _)| o).map_err(|e| {
        anyhow!(
            "{}",
            e.message(
                &task.display().to_string(),
                &guess_file.display().to_string()
            )
        )
    })?;
    let result = result_file(&task.display().to_string(), &t, &outcome);
    let status = outcome.solution.status;
    if let Some(why) = &outcome.guess_fallback {
        errln!(
            "note: the solve started from the linear guess, not the inverse-kinematics one: {why}"
        );
    }
    // The summary comes first, so that it is not lost if the files cannot be written.
    errln!(
        "{}: T = {} s, objective = {:.9e}, {} iterations, {:.3} s, max constraint violation {:.2e}",
        status.as_str(),
        output::seconds(outcome.final_time),
        outcome.solution.objective,
        outcome.total_iterations(),
        outcome.total_seconds(),
        outcome.solution.constraint_violation
    );
    if let Some(a) = &outcome.accuracy {
        for w in a.warnings() {
            errln!("warning: {w}");
        }
    }
    write_result_dir(output, &result).map_err(anyhow::Error::from)?;
    errln!("wrote {}", output.join("result.json").display());
    if status.is_success() {
        return Ok(());
    }
    errln!(
        "{}: the solve did not succeed ({}); the result holds the last iterate",
        task.display(),
        status.as_str()
    );
    errln!("hint: {}", status.hint());
    if let Some(list) = motus_ocp::strategy::continuation::suggested_continuation(&t, &outcome) {
        errln!("hint: on fine meshes a coarse-to-fine continuation often converges where the direct solve does not: --continuation {list}");
    }
    Err(Failure::Solve)
}

fn compare_command(task: &Path, args: &MethodArgs, csv: &Path) -> Result<(), Failure> {
    let t = load(task, args)?;
    // Every pair must be buildable (and the table writable) before any is solved, so
    // that bad input is reported at once rather than after minutes of solving.
    let pairs = method_pairs(&t).map_err(|e| match e {
        PairError::Method { pair, key, message } => {
            anyhow!("{}: `method.{key}` (for {pair}): {message}", task.display())
        }
        PairError::Solve { pair, source } => {
            anyhow!("{}: `method` (for {pair}): {source}", task.display())
        }
    })?;
    let dir = csv.parent().filter(|d| !d.as_os_str().is_empty());
    check_writable_file(csv).map_err(|e| anyhow!("--csv: {e}"))?;
    for (pair, why) in &pairs.skipped {
        errln!("skipping {pair}: {why}");
    }
    let mut rows = Vec::new();
    let mut failed = false;
    for (pair, pt) in &pairs.runnable {
        errln!("solving {pair} ...");
        let o = solve(pt, None, None, &mut |_| {}).map_err(|e| solve_error(task, e))?;
        failed |= !o.solution.status.is_success();
        let r = result_file(&task.display().to_string(), pt, &o);
        let vars =
            table::variables_description(&r.formulation, &r.discretization, t.problem.free_time());
        rows.push(table::ComparisonRow::from_result(&r, vars));
    }
    outln!("{}", table::comparison_markdown(&rows))?;
    for (pair, why) in &pairs.skipped {
        outln!("\nNot run: {pair} ({why}).")?;
    }
    if let Some(dir) = dir {
        std::fs::create_dir_all(dir).map_err(|e| ReportError::Write {
            file: dir.display().to_string(),
            message: format!("cannot create the directory: {e}"),
        })?;
    }
    write_atomically(csv, table::comparison_csv(&rows).as_bytes()).map_err(anyhow::Error::from)?;
    errln!("wrote {}", csv.display());
    if failed {
        errln!("some pairs did not solve; see the Status column");
        return Err(Failure::Solve);
    }
    Ok(())
}

fn check_command(task: &Path, m: &MethodArgs) -> Result<(), Failure> {
    let t = load(task, m)?;
    let (mut nlp, _) = motus_ocp::transcribe(&t).map_err(|e| solve_error(task, e))?;
    let report =
        motus_ocp::strategy::check::check_at_guess(&mut nlp).map_err(|e| anyhow!("{e}"))?;
    outln!("{}", report.summary)?;
    if report.passes {
        Ok(())
    } else {
        Err(Failure::Solve)
    }
}

fn model_command(name: &str) -> Result<()> {
    let model = resolve_model(name, None)?;
    outln!("{}", table::model_summary(&model).trim_end())?;
    // Validity report: the model loaded, so its file is valid; check the dynamics too.
    match check_mass_matrix(&model, &model.q_natural()) {
        Ok(()) => outln!("valid: mass matrix positive definite at the natural posture")?,
        Err(e) => outln!("warning: {e} at the natural posture (a massless chain end?)")?,
    }
    Ok(())
}

fn inverse_dynamics_command(model_name: &str, states: &Path, output: Option<&Path>) -> Result<()> {
    let model = resolve_model(model_name, None)?;
    let rows = motus_report::states::read_states(states, &model)?;
    let mut data = Data::<f64>::new(&model);
    let times: Vec<f64> = rows.iter().map(|r| r.time).collect();
    let torques: Vec<Vec<f64>> = rows
        .iter()
        .map(|r| inverse_dynamics(&model, &mut data, &r.q, &r.qd, &r.qdd, &[]).to_vec())
        .collect();
    let text = motus_report::states::torques_csv(&model, &times, &torques);
    match output {
        Some(path) => {
            check_writable_file(path)?;
            write_atomically(path, text.as_bytes())?;
            errln!("wrote {}", path.display());
        }
        None => output::out!("{text}")?,
    }
    Ok(())
}
