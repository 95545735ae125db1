//! Task files: the optimal control problem of eqs. (10)-(22) as a person writes it, and
//! its validation into what the rest of the crate uses, kept apart:
//!
//! * [`spec`]: the file ([`TaskSpec`]) and the overrides a caller may put in place of
//!   its method settings ([`MethodOverrides`]);
//! * [`problem`]: the validated [`Problem`] (model, conditions, objective, constraints);
//! * [`method`]: the validated [`Method`] and [`Strategy`]; the solver settings are
//!   motus-solve's [`SolverSettings`].
//!
//! The format, with every key, unit and default, is documented in `docs/task-format.md`.
//! Errors name the file, the key and what is wrong, and unknown keys are errors.

pub mod lifting;
pub mod method;
pub mod problem;
pub(crate) mod settle;
pub mod spec;

pub use lifting::{check_lifting, Coupling, LiftDuration, LiftingSpec};
pub use method::{check_continuation, Collocation, Method, Scheme, Strategy, MAX_INTERVALS};
pub use problem::{FinalTime, Problem, ResolvedPointBound, Term, Waypoint};
pub use spec::*;

use motus_model::ModelError;
use motus_solve::SolverSettings;
use std::path::{Path, PathBuf};

/// A task file that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TaskError {
    #[error("{file}: cannot read the file: {message}")]
    Io { file: String, message: String },
    #[error("{file}: {message}")]
    Syntax { file: String, message: String },
    #[error("{file}: `{key}`: {message}")]
    Invalid {
        file: String,
        key: String,
        message: String,
    },
    #[error("{file}: `model`: {source}")]
    Model { file: String, source: ModelError },
}

impl TaskError {
    /// The key an invalid value was found under.
    pub fn key(&self) -> Option<&str> {
        match self {
            TaskError::Invalid { key, .. } => Some(key),
            _ => None,
        }
    }
}

/// A validated task: the problem, the method that transcribes it, the strategy around
/// the solves and the solver settings, each checked once.
#[derive(Debug, Clone)]
pub struct Task {
    /// The file as read (with any overrides in place).
    pub spec: TaskSpec,
    /// The file's name in errors, and the folder a relative model path starts from.
    pub file: String,
    pub base: PathBuf,
    pub problem: Problem,
    pub method: Method,
    pub strategy: Strategy,
    pub solver: SolverSettings,
}

impl Task {
    /// The same task with `overrides` in place of its method settings, validated.
    pub fn with_overrides(&self, overrides: &MethodOverrides) -> Result<Task, TaskError> {
        let mut spec = self.spec.clone();
        spec.method.apply(overrides);
        build_task(spec, &self.file, &self.base)
    }

    /// The task of a file's text (TOML), named `file` in errors, a relative model path
    /// resolved from `base`.
    pub fn from_toml(
        text: &str,
        file: &str,
        base: &Path,
        overrides: &MethodOverrides,
    ) -> Result<Task, TaskError> {
        let text = motus_model::input::strip_bom(text);
        let mut spec: TaskSpec = toml::from_str(text).map_err(|e| TaskError::Syntax {
            file: file.to_string(),
            message: motus_model::input::cut_long_lines(
                e.to_string().trim_end(),
                motus_model::file::MAX_QUOTED_LINE,
            ),
        })?;
        spec.method.apply(overrides);
        build_task(spec, file, base)
    }
}

/// Reads a task file, puts `overrides` in place of its method settings, and validates
/// it.
pub fn load_task(path: &Path, overrides: &MethodOverrides) -> Result<Task, TaskError> {
    let file = path.display().to_string();
    let text = motus_model::input::read_text(path, motus_model::input::MAX_SPEC_FILE_BYTES)
        .map_err(|message| TaskError::Io {
            file: file.clone(),
            message,
        })?;
    let base = path.parent().unwrap_or(Path::new("."));
    Task::from_toml(&text, &file, base, overrides)
}

/// Validates a parsed task (overrides already in place) against its model; `file`
/// names it in errors and `base` resolves a relative model path.
pub fn build_task(spec: TaskSpec, file: &str, base: &Path) -> Result<Task, TaskError> {
    let ck = Ck { file };
    let problem = problem::build_problem(&spec, &ck, base)?;
    if let Some(l) = &spec.lifting {
        check_lifting(l, &problem.model, &problem.loads).map_err(|(k, m)| ck.err(k, m))?;
    }
    let m = &spec.method;
    let in_method = |(key, message): (&str, String)| ck.err(format!("method.{key}"), message);
    let method = Method::of_spec(m).map_err(in_method)?;
    let strategy = Strategy::of_spec(m).map_err(in_method)?;
    let solver = SolverSettings {
        backend: m.solver,
        hessian: m.hessian,
        linear_solver: m.linear_solver,
        tolerance: m.tolerance,
        max_iterations: m.max_iterations,
        time_limit: m.time_limit,
    };
    solver.validate().map_err(|e| match e {
        motus_solve::SettingsError::Invalid { key, message } => in_method((key, message)),
    })?;
    if strategy.guess == GuessChoice::Ik
        && (problem.final_points.is_empty() || problem.q_final.is_some())
    {
        return Err(ck.err(
            "method.guess",
            "\"ik\" needs end-effector targets (final.points) and no final.q",
        ));
    }
    Ok(Task {
        spec,
        file: file.to_string(),
        base: base.to_path_buf(),
        problem,
        method,
        strategy,
        solver,
    })
}

pub(crate) struct Ck<'a> {
    pub file: &'a str,
}

impl Ck<'_> {
    pub fn err(&self, key: impl Into<String>, message: impl Into<String>) -> TaskError {
        TaskError::Invalid {
            file: self.file.to_string(),
            key: key.into(),
            message: message.into(),
        }
    }
    pub fn finite(&self, key: &str, v: &[f64]) -> Result<(), TaskError> {
        match v.iter().find(|x| !x.is_finite()) {
            Some(x) => Err(self.err(key, format!("must be finite, got {x}"))),
            None => Ok(()),
        }
    }
    pub fn per_joint(&self, key: &str, v: &[f64], n: usize) -> Result<(), TaskError> {
        if v.len() != n {
            return Err(self.err(
                key,
                format!("needs one value per joint ({n}), got {}", v.len()),
            ));
        }
        self.finite(key, v)
    }
}
