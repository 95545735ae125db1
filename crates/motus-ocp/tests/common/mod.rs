//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod balance;

use motus_ocp::task::{load_task, MethodOverrides, Task};
use motus_ocp::{solve_problem, DiscretizationKind, Formulation, Outcome};
use motus_solve::{AutoSolver, SolverOptions};
use std::path::PathBuf;

pub fn example(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name)
}

/// tests/data/block_swing.toml (a block on the ground swinging its arm) with the given method.
pub fn block_swing(f: Formulation, d: DiscretizationKind, intervals: usize) -> Task {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/block_swing.toml");
    let method = MethodOverrides {
        formulation: Some(f),
        discretization: Some(d),
        intervals: Some(intervals),
        ..Default::default()
    };
    load_task(&path, &method).unwrap()
}

pub fn reference_json(name: &str) -> serde_json::Value {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/reference")
        .join(name);
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).expect("reference JSON")
}

/// The arm's case `case` with formulation `f`, discretization `d` and, when given,
/// `intervals`.
pub fn problem(
    case: &str,
    f: Formulation,
    d: DiscretizationKind,
    intervals: Option<usize>,
) -> Task {
    let overrides = MethodOverrides {
        formulation: Some(f),
        discretization: Some(d),
        intervals,
        ..Default::default()
    };
    load_task(&example(&format!("arm/case{case}.toml")), &overrides).expect("example task loads")
}

/// The task with its file edited by `edit`, validated again.
pub fn edited(t: &Task, edit: impl FnOnce(&mut motus_ocp::TaskSpec)) -> Task {
    let mut spec = t.spec.clone();
    edit(&mut spec);
    motus_ocp::task::build_task(spec, &t.file, &t.base).expect("edited task")
}

/// An example task with `overrides`.
pub fn task(name: &str, overrides: &MethodOverrides) -> Task {
    load_task(&example(name), overrides).expect("example task loads")
}

/// Solves once on the task's mesh with the default solver.
pub fn solve(t: &Task) -> Outcome {
    let (o, _) = solve_problem(t, &AutoSolver, &SolverOptions::default(), None, &mut |_| {})
        .expect("transcription");
    o
}

/// Every pair of Table 4, plus Chebyshev with dc and di.
pub fn pairs() -> Vec<(Formulation, DiscretizationKind)> {
    use DiscretizationKind::*;
    use Formulation::*;
    vec![
        (StateElimination, CentralDifference),
        (DirectCollocation, CentralDifference),
        (DirectCollocation, Hermite),
        (DirectCollocation, BSpline),
        (DirectCollocation, Chebyshev),
        (DifferentialInclusion, CentralDifference),
        (DifferentialInclusion, Hermite),
        (DifferentialInclusion, BSpline),
        (DifferentialInclusion, Chebyshev),
    ]
}

/// Writes `model_toml` as `model_file` into a fresh temporary directory and builds the
/// task `task_toml` (which refers to the model by that file name) from there.
pub fn problem_with_model_file(model_file: &str, model_toml: &str, task_toml: &str) -> Task {
    // One directory per call: tests run in parallel threads of one process, and two
    // writing the same file let one read it half-written.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!(
        "motus-test-{}-{call}-{model_file}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(model_file), model_toml).unwrap();
    Task::from_toml(
        task_toml,
        "test-task.toml",
        &dir,
        &MethodOverrides::default(),
    )
    .unwrap()
}
