//! The paper's two-link arm (Tables 4 and 5) against the independent solutions in
//! `shared/reference/two_link_arm.json` (CasADi+IPOPT, Drake, OpenSim Moco).

mod common;

use common::{pairs, problem, reference_json, solve};
use motus_ocp::{DiscretizationKind, Formulation};

fn converged(case: &str) -> f64 {
    let r = reference_json("two_link_arm.json");
    let c = &r["converged_estimates"][case];
    0.5 * (c["min_over_N400_runs"].as_f64().unwrap() + c["max_over_N400_runs"].as_f64().unwrap())
}

/// Chebyshev is global: a moderate degree resolves these problems; higher ones are
/// ill-conditioned (the differentiation matrix grows like N^2 per derivative).
fn default_mesh(d: DiscretizationKind) -> Option<usize> {
    (d == DiscretizationKind::Chebyshev).then_some(30)
}

fn check_case(case: &str) {
    let reference = converged(case);
    for (f, d) in pairs() {
        let o = solve(&problem(case, f, d, default_mesh(d)));
        assert!(
            o.solution.status.is_success(),
            "{case} {f:?} {d:?}: {:?}",
            o.solution.status
        );
        let err = (o.final_time - reference).abs() / reference;
        assert!(
            err < 5e-3,
            "{case} {f:?} {d:?}: T = {} vs {reference} ({:.3} %)",
            o.final_time,
            100.0 * err
        );
        // Violations are in the rows' units (N m for the torque rows); IPOPT's tolerance
        // applies to the scaled rows.
        assert!(
            o.solution.constraint_violation < 1e-3,
            "{case} {f:?} {d:?}: violation {}",
            o.solution.constraint_violation
        );
        // Torques within the limits everywhere on the reconstructed trajectory (Chebyshev
        // imposes them at its nodes only; its global polynomial overshoots in between).
        if d == DiscretizationKind::Chebyshev {
            continue;
        }
        let worst = o
            .trajectory
            .tau
            .iter()
            .flatten()
            .fold(0.0f64, |m, t| m.max(t.abs()));
        assert!(
            worst < 10.0 * 1.02,
            "{case} {f:?} {d:?}: |tau| reaches {worst}"
        );
    }
}

#[test]
fn case1_every_pair_within_half_a_percent_of_the_reference() {
    check_case("1");
}

#[test]
fn case2_every_pair_within_half_a_percent_of_the_reference() {
    check_case("2");
}

#[test]
fn refined_meshes_converge_to_within_0_05_percent() {
    for case in ["1", "2"] {
        let reference = converged(case);
        for (f, d, n) in [
            (
                Formulation::DifferentialInclusion,
                DiscretizationKind::CentralDifference,
                200,
            ),
            (
                Formulation::DifferentialInclusion,
                DiscretizationKind::Hermite,
                100,
            ),
            (
                Formulation::DifferentialInclusion,
                DiscretizationKind::BSpline,
                200,
            ),
            (
                Formulation::DirectCollocation,
                DiscretizationKind::Hermite,
                100,
            ),
        ] {
            // Control points by default: N / 2 + 3, refined with the mesh.
            let p = common::edited(&problem(case, f, d, Some(n)), |s| {
                s.method.control_points = None
            });
            let o = solve(&p);
            assert!(
                o.solution.status.is_success(),
                "case {case} {f:?} {d:?} N={n}: {:?}",
                o.solution.status
            );
            let err = (o.final_time - reference).abs() / reference;
            assert!(
                err < 5e-4,
                "case {case} {f:?} {d:?} N={n}: T = {} vs {reference} ({:.4} %)",
                o.final_time,
                100.0 * err
            );
        }
    }
}

#[test]
fn central_differences_match_casadi_at_the_same_mesh() {
    // CasADi's `cd` transcription is the paper's DI-CD with the same ghost-node treatment
    // (case 1; in case 2 the bound |q2| <= 2 is placed slightly differently, 4e-5 relative).
    let r = reference_json("two_link_arm.json");
    for run in r["runs"].as_array().unwrap() {
        if run["tool"] != "casadi" || run["transcription"] != "cd" || run["case"] != "1" {
            continue;
        }
        let n = run["N"].as_u64().unwrap() as usize;
        if n > 100 {
            continue;
        }
        let case = run["case"].as_str().unwrap();
        let o = solve(&problem(
            case,
            Formulation::DifferentialInclusion,
            DiscretizationKind::CentralDifference,
            Some(n),
        ));
        let t = run["T"].as_f64().unwrap();
        assert!(
            (o.final_time - t).abs() < 1e-6,
            "case {case} N={n}: {} vs CasADi {t}",
            o.final_time
        );
    }
}

#[test]
fn variable_and_constraint_counts_follow_table_4() {
    for n in [10, 50] {
        let o = solve(&problem(
            "1",
            Formulation::DifferentialInclusion,
            DiscretizationKind::CentralDifference,
            Some(n),
        ));
        assert_eq!(
            (o.variables, o.constraints),
            (2 * n + 7, 2 * n + 6),
            "DI-CD N={n}"
        );
        let o = solve(&problem(
            "1",
            Formulation::DirectCollocation,
            DiscretizationKind::CentralDifference,
            Some(n),
        ));
        assert_eq!(
            (o.variables, o.constraints),
            (4 * n + 9, 2 * n + 6),
            "DC-CD N={n}"
        );
        let p = problem(
            "1",
            Formulation::DifferentialInclusion,
            DiscretizationKind::BSpline,
            Some(n),
        );
        let p = common::edited(&p, |s| s.method.control_points = Some(8));
        let o = solve(&p);
        assert_eq!(o.variables, 2 * 8 + 1, "DI-B-spline variables 2 nct + 1");
        let o = solve(&problem(
            "1",
            Formulation::StateElimination,
            DiscretizationKind::CentralDifference,
            Some(n),
        ));
        assert_eq!((o.variables, o.constraints), (2 * n + 3, 4), "SVE N={n}");
    }
}

#[test]
fn case1_torques_are_bang_bang() {
    let o = solve(&problem(
        "1",
        Formulation::DifferentialInclusion,
        DiscretizationKind::CentralDifference,
        Some(100),
    ));
    for j in 0..2 {
        let tau: Vec<f64> = o.trajectory.tau.iter().map(|t| t[j]).collect();
        let saturated = tau.iter().filter(|t| t.abs() > 9.5).count() as f64 / tau.len() as f64;
        assert!(
            saturated > 0.85,
            "joint {j}: only {:.0} % saturated",
            100.0 * saturated
        );
    }
    // tau1: +10 then -10 from t ~ 0.196 (reference); one sign change.
    let tau1: Vec<(f64, f64)> = o
        .trajectory
        .time
        .iter()
        .zip(&o.trajectory.tau)
        .map(|(t, v)| (*t, v[0]))
        .collect();
    let changes: Vec<f64> = tau1
        .windows(2)
        .filter(|w| w[0].1.signum() != w[1].1.signum())
        .map(|w| w[1].0)
        .collect();
    assert_eq!(changes.len(), 1, "tau1 sign changes at {changes:?}");
    assert!(
        (changes[0] - 0.1959).abs() < 0.01,
        "switch at {}",
        changes[0]
    );
    assert!(tau1[0].1 > 9.5 && tau1.last().unwrap().1 < -9.5);
}

#[test]
fn case3r_reaches_the_unique_optimum() {
    let r = reference_json("two_link_arm.json");
    let c = &r["converged_estimates"]["3r"];
    let reference = c["min_over_N400_runs"].as_f64().unwrap();
    for (f, d) in pairs() {
        if f == Formulation::StateElimination {
            continue; // see the closing note of the formulations issue: L-BFGS stalls on 3r
        }
        // The file's mesh (N = 50) for every discretization: Chebyshev point blocks
        // couple all 51 nodes, and their exact Hessian over (q, q', q'') keeps it solvable.
        let o = solve(&problem("3r", f, d, None));
        assert!(
            o.solution.status.is_success(),
            "3r {f:?} {d:?}: {:?}",
            o.solution.status
        );
        let err = (o.solution.objective - reference).abs() / reference;
        assert!(
            err < 5e-3,
            "3r {f:?} {d:?}: J = {:e} vs {reference:e}",
            o.solution.objective
        );
    }
}

#[test]
fn case3_tracks_the_line_exactly() {
    let o = solve(&problem(
        "3",
        Formulation::DifferentialInclusion,
        DiscretizationKind::CentralDifference,
        None,
    ));
    assert!(o.solution.status.is_success());
    assert!(
        o.solution.objective.abs() < 1e-10,
        "J = {}",
        o.solution.objective
    );
}

#[test]
fn optimal_torques_replayed_by_forward_simulation_reach_the_target_better_with_finer_meshes() {
    use motus_model::dynamics::forward_dynamics;
    let mut errors = Vec::new();
    for n in [20, 80] {
        let p = problem(
            "1",
            Formulation::DifferentialInclusion,
            DiscretizationKind::CentralDifference,
            Some(n),
        );
        let model = p.problem.model.clone();
        let o = solve(&p);
        let traj = &o.trajectory;
        let mut data = motus_model::Data::<f64>::new(&model);
        let (mut q, mut qd) = (vec![0.0, -2.0], vec![0.0, 0.0]);
        // Explicit midpoint steps on the sampled torque profile (linear between samples).
        for k in 0..traj.time.len() - 1 {
            let dt = traj.time[k + 1] - traj.time[k];
            let tau_mid: Vec<f64> = (0..2)
                .map(|j| 0.5 * (traj.tau[k][j] + traj.tau[k + 1][j]))
                .collect();
            let a0 = forward_dynamics(&model, &mut data, &q, &qd, &traj.tau[k], &[])
                .unwrap()
                .to_vec();
            let qm: Vec<f64> = (0..2).map(|j| q[j] + 0.5 * dt * qd[j]).collect();
            let qdm: Vec<f64> = (0..2).map(|j| qd[j] + 0.5 * dt * a0[j]).collect();
            let am = forward_dynamics(&model, &mut data, &qm, &qdm, &tau_mid, &[])
                .unwrap()
                .to_vec();
            for j in 0..2 {
                q[j] += dt * qdm[j];
                qd[j] += dt * am[j];
            }
        }
        let err =
            ((q[0] - 1.0).powi(2) + (q[1] + 1.0).powi(2) + qd[0].powi(2) + qd[1].powi(2)).sqrt();
        errors.push(err);
    }
    assert!(
        errors[1] < 0.5 * errors[0],
        "final-state errors {errors:?} do not shrink with N"
    );
    assert!(
        errors[1] < 0.05,
        "final-state error {} at N = 80",
        errors[1]
    );
}

/// The condensed dense KKT factor (the default) and FERAL's sparse one solve the same
/// systems, so on a well-posed case they take the same path: same iterations, same
/// optimum to rounding.
#[test]
fn condensed_and_sparse_kkt_factors_take_the_same_path() {
    use motus_ocp::solve_problem;
    use motus_solve::{LinearSolver, PounceSolver, SolverOptions};
    for (case, f, d) in [
        (
            "1",
            Formulation::DifferentialInclusion,
            DiscretizationKind::CentralDifference,
        ),
        (
            "2",
            Formulation::DifferentialInclusion,
            DiscretizationKind::BSpline,
        ),
        (
            "2",
            Formulation::DirectCollocation,
            DiscretizationKind::Hermite,
        ),
    ] {
        let run = |linear_solver| {
            let options = SolverOptions {
                linear_solver,
                ..SolverOptions::default()
            };
            let p = problem(case, f, d, None);
            let (o, _) = solve_problem(&p, &PounceSolver, &options, None, &mut |_| {}).unwrap();
            assert!(o.solution.status.is_success(), "{case} {f:?} {d:?}");
            o
        };
        let (condensed, sparse) = (run(LinearSolver::Auto), run(LinearSolver::Sparse));
        assert_eq!(
            condensed.solution.iterations, sparse.solution.iterations,
            "{case} {f:?} {d:?}"
        );
        let gap = (condensed.final_time - sparse.final_time).abs();
        assert!(gap < 1e-9, "{case} {f:?} {d:?}: T differs by {gap:e}");
    }
}
