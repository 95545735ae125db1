//! Problems with known answers and exact-derivative checks.

mod common;

use common::{pairs, problem};
use motus_ocp::blocks::Derivatives;
use motus_ocp::task::{MethodOverrides, Task};
use motus_ocp::{solve_problem, transcribe, DiscretizationKind, Formulation};
use motus_solve::{check_derivatives, AutoSolver, CheckOptions, SolverOptions};

/// A unit mass on a prismatic joint, |F| <= 1, rest to rest over a distance of 1:
/// bang-bang with the switch at T/2 and T* = 2 s.
const SLIDER_MODEL: &str = r#"
name = "slider"
gravity = [0.0, 0.0, 0.0]
[[joints]]
name = "x"
type = "prismatic"
torque_limits = [-1.0, 1.0]
link = { mass = 1.0, inertia = [0.1, 0.1, 0.1, 0.0, 0.0, 0.0] }
"#;

fn slider_task(formulation: &str, discretization: &str) -> Task {
    let task = format!(
        r#"
model = "slider.toml"
[time]
lower = 0.5
upper = 5.0
guess = 1.5
[initial]
q = [0.0]
[final]
q = [1.0]
qd = [0.0]
[[objective]]
term = "time"
[method]
formulation = "{formulation}"
discretization = "{discretization}"
intervals = 40
control_points = 23
"#
    );
    common::problem_with_model_file("slider.toml", SLIDER_MODEL, &task)
}

#[test]
fn double_integrator_minimum_time_is_bang_bang_with_the_known_switch() {
    for (f, d) in [
        ("di", "cd"),
        ("dc", "cd"),
        ("dc", "hermite"),
        ("di", "hermite"),
        ("sve", "cd"),
    ] {
        let p = slider_task(f, d);
        let (o, _) = solve_problem(
            &p,
            &AutoSolver,
            &SolverOptions::default(),
            None,
            &mut |_| {},
        )
        .unwrap();
        assert!(
            o.solution.status.is_success(),
            "{f}-{d}: {:?}",
            o.solution.status
        );
        assert!(
            (o.final_time - 2.0).abs() < 2e-2,
            "{f}-{d}: T = {}",
            o.final_time
        );
        let tr = &o.trajectory;
        // Force +1 before T/2, -1 after (away from the switch).
        for (t, tau) in tr.time.iter().zip(&tr.tau) {
            let s = t / o.final_time;
            if s < 0.4 {
                assert!(tau[0] > 0.9, "{f}-{d}: tau({t}) = {}", tau[0]);
            } else if s > 0.6 {
                assert!(tau[0] < -0.9, "{f}-{d}: tau({t}) = {}", tau[0]);
            }
        }
        // Peak speed at the switch: v = T/2 * 1 = 1 m/s.
        let vmax = tr.qd.iter().map(|v| v[0]).fold(0.0f64, f64::max);
        assert!((vmax - 1.0).abs() < 0.05, "{f}-{d}: peak speed {vmax}");
    }
}

/// Deterministic pseudo-random perturbation so no derivative vanishes by symmetry.
fn perturbed(x: &[f64]) -> Vec<f64> {
    x.iter()
        .enumerate()
        .map(|(i, v)| v + 1e-2 * ((i as f64 * 0.618_033_988_7).fract() - 0.5))
        .collect()
}

#[test]
fn exact_jacobians_and_hessians_match_finite_differences_for_every_pair() {
    for case in ["2", "3r"] {
        for (f, d) in pairs() {
            let overrides = MethodOverrides {
                formulation: Some(f),
                discretization: Some(d),
                intervals: Some(8),
                control_points: Some(7),
                ..Default::default()
            };
            let p = common::task(&format!("arm/case{case}.toml"), &overrides);
            let mut nlp = transcribe(&p).unwrap().0;
            let x = perturbed(nlp.initial_guess());
            let options = CheckOptions {
                hessian: nlp.has_exact_hessian(),
                ..Default::default()
            };
            let report = check_derivatives(&mut nlp, &x, &options).unwrap();
            assert!(report.jacobian.compared > 0);
            assert!(report.passes(1e-5), "case {case} {f:?} {d:?}: {report:?}");
            if f != Formulation::StateElimination {
                assert!(
                    report.hessian.is_some(),
                    "{f:?} {d:?} should have an exact Hessian"
                );
            }
        }
    }
}

#[test]
fn results_are_deterministic() {
    let run = || {
        let p = problem(
            "2",
            Formulation::DirectCollocation,
            DiscretizationKind::BSpline,
            Some(30),
        );
        let (o, _) = solve_problem(
            &p,
            &AutoSolver,
            &SolverOptions::default(),
            None,
            &mut |_| {},
        )
        .unwrap();
        o.solution.x
    };
    let a = run();
    let b = run();
    assert_eq!(
        a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        b.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
}

/// The structured derivatives of the point blocks (effort, joint displacement and
/// discomfort objectives; free and fixed time) against finite differences.
#[test]
fn structured_point_derivatives_match_finite_differences() {
    let arm_terms = r#"
[[objective]]
term = "time"
[[objective]]
term = "effort"
weight = 0.01
[[objective]]
term = "joint_displacement"
weight = 0.5
"#;
    let body_terms = r#"
[[objective]]
term = "effort"
normalized = true
[[objective]]
term = "discomfort"
weight = 2.0
[[objective]]
term = "joint_displacement"
"#;
    let cases = [
        ("two_link_arm", "[time]\nlower = 0.2\nupper = 2.0\nguess = 0.6\n[initial]\nq = [0.0, -2.0]\n[final]\nq = [1.0, -1.0]\nqd = [0.0, 0.0]\n", arm_terms),
        ("upper_body", "[time]\nduration = 0.8\n", body_terms),
    ];
    for (model, time, terms) in cases {
        for f in ["di", "dc"] {
            for d in ["cd", "hermite", "bspline", "chebyshev"] {
                let text = format!("model = \"{model}\"\n{time}{terms}\n[method]\nformulation = \"{f}\"\ndiscretization = \"{d}\"\nintervals = 4\ncontrol_points = 5\n");
                let here = std::path::Path::new(".");
                let p =
                    Task::from_toml(&text, "structured.toml", here, &MethodOverrides::default())
                        .unwrap();
                let mut nlp = transcribe(&p).unwrap().0;
                assert!(
                    nlp.blocks_with(Derivatives::Structured) > 0,
                    "{model} {f}-{d}: the structured path is not used"
                );
                let x: Vec<f64> = nlp
                    .initial_guess()
                    .iter()
                    .enumerate()
                    .map(|(i, v)| v + 2e-2 * ((i as f64 * 0.618_033_988_7).fract() - 0.5))
                    .collect();
                let options = CheckOptions {
                    hessian: true,
                    ..Default::default()
                };
                let report = check_derivatives(&mut nlp, &x, &options).unwrap();
                assert!(
                    report.hessian.is_some(),
                    "{model} {f}-{d}: no exact Hessian"
                );
                assert!(report.passes(1e-5), "{model} {f}-{d}: {report:?}");
            }
        }
    }
}

/// The slider moved a distance of 1 in T = 1 s from rest to rest with the least
/// integral of F^2 (no force limit): F = 6 (1 - 2 t), q = 3 t^2 - 2 t^3, J* = 12.
fn slider_effort_task(discretization: &str, intervals: usize) -> Task {
    let task = format!(
        r#"
model = "slider.toml"
[time]
duration = 1.0
[initial]
q = [0.0]
[final]
q = [1.0]
qd = [0.0]
[[objective]]
term = "effort"
[constraints]
torque_limits = false
[method]
formulation = "di"
discretization = "{discretization}"
intervals = {intervals}
"#
    );
    common::problem_with_model_file("slider.toml", SLIDER_MODEL, &task)
}

#[test]
fn the_fine_trajectory_objective_is_the_continuous_optimum() {
    for (d, n, tol) in [
        // Cubic curves hold the exact optimum, so the NLP's and the fine objective are 12.
        ("hermite", 4, 1e-6),
        ("bspline", 4, 1e-6),
        ("chebyshev", 4, 1e-6),
        // Central differences: the node values, and between them the C1 cubic through
        // them, are second-order accurate.
        ("cd", 20, 2e-2),
    ] {
        let o = common::solve(&slider_effort_task(d, n));
        assert!(
            o.solution.status.is_success(),
            "{d}: {:?}",
            o.solution.status
        );
        let a = o.accuracy.expect("collocation has an accuracy report");
        assert!(
            (a.objective_nlp - o.solution.objective).abs() <= 1e-9 * o.solution.objective,
            "{d}: the report's NLP objective {} is the solve's {}",
            a.objective_nlp,
            o.solution.objective
        );
        assert!(
            (a.objective_fine - 12.0).abs() <= tol * 12.0,
            "{d}: fine objective {} against J* = 12",
            a.objective_fine
        );
        let rel =
            (a.objective_fine - a.objective_nlp).abs() / a.objective_fine.max(a.objective_nlp);
        assert!((a.objective_relative_error - rel).abs() < 1e-15, "{d}");
        assert_eq!(
            a.between_points
                .iter()
                .find(|e| e.family == "joint_limits")
                .map(|e| e.worst),
            Some(0.0)
        );
    }
}

#[test]
fn a_bang_bang_force_between_the_nodes_is_reported() {
    // At the nodes of DI-CD the force holds |F| <= 1; the C1 cubic through them needs
    // more around the switch, where the nodes' second differences jump.
    let o = common::solve(&slider_task("di", "cd"));
    assert!(o.solution.status.is_success());
    let a = o.accuracy.unwrap();
    let torque = a
        .between_points
        .iter()
        .find(|e| e.family == "torque_limits")
        .unwrap();
    assert!(torque.worst > 1e-2, "{torque:?}");
    assert_eq!(torque.at, "x");
    let switch = torque.time / o.final_time;
    assert!((switch - 0.5).abs() < 0.1, "worst at s = {switch}");
    assert!(
        a.warnings().iter().any(|w| w.contains("torque limits")),
        "{:?}",
        a.warnings()
    );
    // Minimum time: the objective is T itself, exact on any mesh.
    assert_eq!(a.objective_relative_error, 0.0);
}

#[test]
fn a_point_that_is_not_a_number_has_no_accuracy_report() {
    // JSON writes NaN as null and cannot read it back into a number, so a failed
    // solve's result file must not carry such figures.
    let (mut nlp, _) = transcribe(&slider_effort_task("cd", 10)).unwrap();
    let x0 = nlp.initial_guess().to_vec();
    assert!(nlp.accuracy(&x0).is_some_and(|a| a.is_finite()));
    let nan = vec![f64::NAN; x0.len()];
    assert!(nlp.accuracy(&nan).is_none());
}
