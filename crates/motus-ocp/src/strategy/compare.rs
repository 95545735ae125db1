//! The formulation x discretization pairs of the paper's Table 4 for one task: every
//! pair with a discretization for direct collocation and differential inclusion, and
//! state variable elimination on its grid; a pair that cannot express the task (say,
//! state variable elimination with velocity limits) is left out with the reason.

use super::{transcription, SolveError};
use crate::discretization::DiscretizationKind;
use crate::task::{Formulation, Method, Task};
use crate::trajectory::{Profile, Start};
use crate::transcription::TranscriptionError;

/// A pair that cannot be built from the task's settings: bad input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PairError {
    #[error("{pair}: `method.{key}`: {message}")]
    Method {
        pair: String,
        key: &'static str,
        message: String,
    },
    #[error("{pair}: {source}")]
    Solve { pair: String, source: SolveError },
}

/// The pairs of a task.
#[derive(Debug, Clone)]
pub struct Pairs {
    /// (label, the task with the pair's method), in the order of Table 4.
    pub runnable: Vec<(String, Task)>,
    /// (label, why the pair cannot express the task).
    pub skipped: Vec<(String, String)>,
}

/// The name of a pair in tables: "dc hermite", "sve grid".
pub fn pair_label(method: &Method) -> String {
    format!(
        "{} {}",
        method.formulation().as_str(),
        method.discretization_name()
    )
}

/// Every pair of the task, its interval count and control points kept, each checked by
/// building its transcription (which solves nothing).
pub fn method_pairs(task: &Task) -> Result<Pairs, PairError> {
    let m = &task.spec.method;
    let mut pairs = Pairs {
        runnable: Vec::new(),
        skipped: Vec::new(),
    };
    let still = Profile {
        start: task.problem.q0.clone(),
        end: task.problem.q0.clone(),
        via: Vec::new(),
        rest_to_rest: false,
    };
    for f in Formulation::ALL {
        for d in DiscretizationKind::ALL {
            if f == Formulation::StateElimination && d != DiscretizationKind::CentralDifference {
                continue;
            }
            let label = |method: Option<&Method>| match method {
                Some(method) => pair_label(method),
                None => format!("{} {}", f.as_str(), d.as_str()),
            };
            let method = Method::new(f, d, m.intervals, m.control_points, m.shooting_substeps)
                .map_err(|(key, message)| PairError::Method {
                    pair: label(None),
                    key,
                    message,
                })?;
            let pair = label(Some(&method));
            let start = Start::Profile(&still);
            match transcription(task, task.problem.clone(), method, start) {
                Ok(_) => {
                    let mut t = task.clone();
                    t.method = method;
                    pairs.runnable.push((pair, t));
                }
                Err(SolveError::Transcription(TranscriptionError::Unsupported(why))) => {
                    pairs.skipped.push((pair, why))
                }
                Err(source) => return Err(PairError::Solve { pair, source }),
            }
        }
    }
    Ok(pairs)
}
