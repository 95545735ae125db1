//! The solver settings a task file or a command line chooses, validated in one
//! place and turned into a backend and its [`SolverOptions`].
//!
//! The names are those of the task files: `solver = "ipm"`, `hessian =
//! "lbfgs"`, `linear_solver = "sparse"`, `tolerance`, `max_iterations`,
//! `time_limit`.

use crate::auto::AutoSolver;
use crate::ipm::InteriorPoint;
use crate::pounce::PounceSolver;
use crate::solver::{NlpSolver, SolverOptions};
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use thiserror::Error;

pub use crate::solver::{HessianMode, LinearSolver};

/// The most iterations a setting may ask for: far beyond any solve that
/// makes progress, and within the room the interior-point method's filters
/// reserve (one entry per iteration), so its iterations never allocate.
pub const MAX_ITERATIONS: usize = 1_000_000;

/// Which NLP solver runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// [`AutoSolver`]: the compact interior-point method where it fits,
    /// pounce on the rest and whenever it falls short of the tolerance.
    #[default]
    Auto,
    /// Only the compact interior-point method ([`InteriorPoint`]).
    Ipm,
    /// Only pounce ([`PounceSolver`]).
    Pounce,
}

impl Backend {
    /// The name in task files and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Ipm => "ipm",
            Self::Pounce => "pounce",
        }
    }
}

/// A setting that no solve can run with.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SettingsError {
    /// `key` is the setting's name in a task file.
    #[error("`{key}`: {message}")]
    Invalid { key: &'static str, message: String },
}

/// The backend, its algorithm choices and its termination criteria.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SolverSettings {
    /// Written `solver` in a task file.
    #[serde(rename = "solver")]
    pub backend: Backend,
    pub hessian: HessianMode,
    pub linear_solver: LinearSolver,
    /// Scaled KKT error at which the problem counts as solved.
    pub tolerance: f64,
    pub max_iterations: usize,
    /// Wall-clock limit in seconds.
    pub time_limit: Option<f64>,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            backend: Backend::Auto,
            hessian: HessianMode::Auto,
            linear_solver: LinearSolver::Auto,
            tolerance: 1e-8,
            max_iterations: 3000,
            time_limit: None,
        }
    }
}

impl SolverSettings {
    /// Refuses a tolerance or time limit that is not a positive finite number,
    /// and more than [`MAX_ITERATIONS`] iterations.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let invalid = |key, message| Err(SettingsError::Invalid { key, message });
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !positive(self.tolerance) {
            return invalid(
                "tolerance",
                format!("must be positive and finite, got {}", self.tolerance),
            );
        }
        if self.max_iterations > MAX_ITERATIONS {
            return invalid(
                "max_iterations",
                format!(
                    "must be at most {MAX_ITERATIONS}, got {}",
                    self.max_iterations
                ),
            );
        }
        if let Some(t) = self.time_limit.filter(|&t| !positive(t)) {
            return invalid(
                "time_limit",
                format!("must be a positive and finite number of seconds, got {t}"),
            );
        }
        Ok(())
    }

    /// The backend these settings name.
    pub fn solver(&self) -> &'static dyn NlpSolver {
        match self.backend {
            Backend::Auto => &AutoSolver,
            Backend::Ipm => &InteriorPoint,
            Backend::Pounce => &PounceSolver,
        }
    }

    /// The options of a solve with these settings; `stop` cancels it when raised.
    pub fn options(&self, stop: Option<Arc<AtomicBool>>) -> SolverOptions {
        SolverOptions {
            tolerance: self.tolerance,
            max_iterations: self.max_iterations,
            max_seconds: self.time_limit,
            hessian: self.hessian,
            linear_solver: self.linear_solver,
            stop,
            ..SolverOptions::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_give_the_default_options_and_solver() {
        let settings = SolverSettings::default();
        assert_eq!(settings.validate(), Ok(()));
        assert_eq!(settings.solver().name(), AutoSolver.name());
        let (options, default) = (settings.options(None), SolverOptions::default());
        assert_eq!(options.tolerance, default.tolerance);
        assert_eq!(options.acceptable_tolerance, default.acceptable_tolerance);
        assert_eq!(options.constraint_tolerance, default.constraint_tolerance);
        assert_eq!(options.max_iterations, default.max_iterations);
        assert_eq!(options.max_seconds, None);
        assert_eq!(options.hessian, default.hessian);
        assert_eq!(options.linear_solver, default.linear_solver);
        assert!(options.stop.is_none() && options.warm_start.is_none());
    }

    #[test]
    fn options_carry_every_setting() {
        let stop = Arc::new(AtomicBool::new(false));
        let settings = SolverSettings {
            backend: Backend::Pounce,
            hessian: HessianMode::Lbfgs,
            linear_solver: LinearSolver::Sparse,
            tolerance: 1e-6,
            max_iterations: 17,
            time_limit: Some(2.5),
        };
        let options = settings.options(Some(Arc::clone(&stop)));
        assert_eq!(options.tolerance, 1e-6);
        assert_eq!(options.max_iterations, 17);
        assert_eq!(options.max_seconds, Some(2.5));
        assert_eq!(options.hessian, HessianMode::Lbfgs);
        assert_eq!(options.linear_solver, LinearSolver::Sparse);
        assert!(Arc::ptr_eq(options.stop.as_ref().unwrap(), &stop));
        assert_eq!(settings.solver().name(), PounceSolver.name());
        let ipm = SolverSettings {
            backend: Backend::Ipm,
            ..settings
        };
        assert_eq!(ipm.solver().name(), InteriorPoint.name());
    }

    #[test]
    fn invalid_settings_name_their_key_and_value() {
        let message = |settings: SolverSettings| settings.validate().unwrap_err().to_string();
        let base = SolverSettings::default();
        for (tolerance, shown) in [
            (-1.0, "-1"),
            (0.0, "0"),
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
        ] {
            assert_eq!(
                message(SolverSettings { tolerance, ..base }),
                format!("`tolerance`: must be positive and finite, got {shown}")
            );
        }
        assert_eq!(
            message(SolverSettings {
                max_iterations: MAX_ITERATIONS + 1,
                ..base
            }),
            "`max_iterations`: must be at most 1000000, got 1000001"
        );
        for (limit, shown) in [(0.0, "0"), (-3.5, "-3.5"), (f64::NAN, "NaN")] {
            assert_eq!(
                message(SolverSettings {
                    time_limit: Some(limit),
                    ..base
                }),
                format!(
                    "`time_limit`: must be a positive and finite number of seconds, got {shown}"
                )
            );
        }
        let edges = SolverSettings {
            max_iterations: MAX_ITERATIONS,
            time_limit: Some(1e-3),
            tolerance: f64::MIN_POSITIVE,
            ..base
        };
        assert_eq!(edges.validate(), Ok(()));
    }

    #[test]
    fn task_file_keys_and_names_round_trip() {
        let text = "solver = \"ipm\"\nhessian = \"lbfgs\"\nlinear_solver = \"sparse\"\n\
                    tolerance = 1e-6\nmax_iterations = 40\ntime_limit = 2.5\n";
        let settings: SolverSettings = toml::from_str(text).unwrap();
        let expected = SolverSettings {
            backend: Backend::Ipm,
            hessian: HessianMode::Lbfgs,
            linear_solver: LinearSolver::Sparse,
            tolerance: 1e-6,
            max_iterations: 40,
            time_limit: Some(2.5),
        };
        assert_eq!(settings, expected);
        let written = toml::to_string(&settings).unwrap();
        assert_eq!(
            toml::from_str::<SolverSettings>(&written).unwrap(),
            settings
        );
        // Keys left out take their defaults.
        let empty: SolverSettings = toml::from_str("").unwrap();
        assert_eq!(empty, SolverSettings::default());
    }

    #[test]
    fn as_str_is_the_serde_name() {
        let parse = |key: &str, name: &str| -> SolverSettings {
            toml::from_str(&format!("{key} = \"{name}\"")).unwrap()
        };
        for backend in [Backend::Auto, Backend::Ipm, Backend::Pounce] {
            assert_eq!(parse("solver", backend.as_str()).backend, backend);
        }
        for hessian in [HessianMode::Auto, HessianMode::Exact, HessianMode::Lbfgs] {
            assert_eq!(parse("hessian", hessian.as_str()).hessian, hessian);
        }
        for linear in [LinearSolver::Auto, LinearSolver::Sparse] {
            assert_eq!(
                parse("linear_solver", linear.as_str()).linear_solver,
                linear
            );
        }
        assert!(toml::from_str::<SolverSettings>("solver = \"Ipm\"").is_err());
    }

    #[cfg(feature = "clap")]
    #[test]
    fn clap_names_are_the_task_files() {
        use clap::ValueEnum;
        fn names<T: ValueEnum>(as_str: impl Fn(&T) -> &'static str) {
            for v in T::value_variants() {
                let value = v.to_possible_value().expect("no variant is skipped");
                assert_eq!(value.get_name(), as_str(v));
            }
        }
        names::<Backend>(|v| v.as_str());
        names::<HessianMode>(|v| v.as_str());
        names::<LinearSolver>(|v| v.as_str());
    }
}
