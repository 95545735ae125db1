//! Initial guesses and continuation: the inverse-kinematics posture, the guess it gives
//! the upper-body reach, warm starts across meshes and formulations, and coarse-to-fine
//! continuation on a mesh that fails from the default guess.

mod common;

use common::{example, problem, reference_json};
use motus_ocp::strategy::guess::{ik_posture, target_miss, GuessError};
use motus_ocp::task::{load_task, Task};
use motus_ocp::task::{Continuation, GuessChoice};
use motus_ocp::{solve_problem, solve_task, DiscretizationKind, Formulation, Outcome};
use motus_ocp::{transcribe, Start, Transcription, TranscriptionError};
use motus_solve::{AutoSolver, PounceSolver, SolverOptions};

fn reach() -> Task {
    load_task(&example("upper-body/reach.toml"), &Default::default()).unwrap()
}

fn solve_from(t: Task, start: Option<&motus_ocp::Samples>) -> Outcome {
    solve_task(
        &t,
        &AutoSolver,
        &SolverOptions::default(),
        start,
        &mut |_| {},
    )
    .expect("transcription")
    .0
}

#[test]
fn ik_posture_reaches_the_upper_body_target_within_the_joint_limits() {
    let t = reach();
    let p = &t.problem;
    let q = ik_posture(p, &PounceSolver).expect("the reach target is reachable");
    assert!(target_miss(p, &q) < 1e-6, "miss {}", target_miss(p, &q));
    assert!(
        target_miss(p, &p.q0) > 0.1,
        "the start posture is not at the target"
    );
    for (j, joint) in p.model.joints.iter().enumerate() {
        assert!(
            q[j] >= joint.q_lower && q[j] <= joint.q_upper,
            "{} = {} outside [{}, {}]",
            joint.name,
            q[j],
            joint.q_lower,
            joint.q_upper
        );
    }
    // Clear of the discomfort's limit bands (the outer tenth of each range): the
    // posture with the lumbar flexion 2 % of its range from its limit is no guess.
    for (j, &(lo, hi)) in p.q_bounds.iter().enumerate() {
        let inset = 0.1 * (hi - lo) - 1e-6;
        assert!(
            q[j] >= lo + inset && q[j] <= hi - inset,
            "{} = {} within a tenth of [{lo}, {hi}]",
            p.model.joints[j].name,
            q[j]
        );
    }
    // The default guess of the transcription ends at that posture.
    let (nlp, _) = transcribe(&t).unwrap();
    let samples = nlp.trajectory(nlp.initial_guess(), 11);
    let end = samples.q.last().unwrap();
    assert!(
        target_miss(p, end) < 1e-6,
        "guess ends {}",
        target_miss(p, end)
    );
    for (a, b) in samples.q[0].iter().zip(&p.q0) {
        assert!((a - b).abs() < 1e-12, "the guess starts at q0");
    }
}

/// Clear of the limit bands, the default guess starts near the optimum's objective
/// (the IK nearest q0 alone bent the lumbar spine to 2.3 % of its range from its
/// limit: a start objective of 23 against 0.012 at the optimum).
#[test]
fn the_reach_guess_starts_near_the_optimum_objective() {
    use motus_solve::Nlp;
    let (mut nlp, _) = transcribe(&reach()).unwrap();
    let x0 = nlp.initial_guess().to_vec();
    let start = nlp.objective(&x0).unwrap();
    assert!(start < 0.1, "start objective {start}");
}

#[test]
fn ik_posture_goes_into_the_limit_bands_when_only_there_the_target_is_reached() {
    // The reach's hand where q0 with the lumbar flexion 1 % of its range above its
    // limit puts it, every other joint held within 1 mrad of q0: only the lumbar
    // flexion in the outer tenth of its range reaches it.
    let mut t = reach();
    let p = &mut t.problem;
    let lumbar = p.model.joint_index("lumbar_flexion").unwrap();
    let (lo, hi) = p.q_bounds[lumbar];
    let mut at = p.q0.clone();
    at[lumbar] = lo + 0.01 * (hi - lo);
    for (j, b) in p.q_bounds.iter_mut().enumerate() {
        if j != lumbar {
            *b = (at[j] - 1e-3, at[j] + 1e-3);
        }
    }
    let hand = p.final_points[0].0;
    p.final_points = vec![(hand, [0.0; 3])];
    let mut data = motus_model::Data::<f64>::new(&p.model);
    motus_model::dynamics::forward_kinematics(&p.model, &mut data, &at);
    let point = &p.model.points[hand];
    let x = motus_model::dynamics::point_position(&data, point.link, &point.position).0;
    p.final_points = vec![(hand, [x[0], x[1], x[2]])];
    let q = ik_posture(p, &PounceSolver).expect("the target is reachable");
    assert!(target_miss(p, &q) < 1e-6, "miss {}", target_miss(p, &q));
    assert!(
        q[lumbar] < lo + 0.1 * (hi - lo),
        "lumbar flexion {}",
        q[lumbar]
    );
}

#[test]
fn unreachable_target_within_the_joint_limits_is_an_error() {
    // The two-link arm (links 0.4 m) reaching behind itself: within the chain's reach
    // but not within |q2| <= 2 rad, the task's joint bound.
    let mut p = problem(
        "2",
        Formulation::DifferentialInclusion,
        DiscretizationKind::CentralDifference,
        None,
    );
    p.problem.q_final = None;
    let hand = p.problem.model.point_index("hand").unwrap();
    p.problem.final_points = vec![(hand, [0.05, 0.0, 0.0])];
    match ik_posture(&p.problem, &PounceSolver) {
        Err(GuessError::Ik { miss, .. }) => assert!(miss > 1e-3, "miss {miss}"),
        other => panic!("expected an IK error, got {other:?}"),
    }
    // `auto` falls back to the linear guess; `ik` insists.
    assert!(transcribe(&p).is_ok());
    p.strategy.guess = GuessChoice::Ik;
    let err = transcribe(&p).err().expect("the IK guess fails");
    assert!(err.to_string().contains("guess = \"linear\""), "{err}");
}

#[test]
fn reach_converges_faster_from_the_ik_guess() {
    let ik = solve_from(reach(), None);
    let mut p = reach();
    p.strategy.guess = GuessChoice::Linear;
    let linear = solve_from(p, None);
    assert!(ik.solution.status.is_success(), "{:?}", ik.solution.status);
    assert!(
        linear.solution.status.is_success(),
        "{:?}",
        linear.solution.status
    );
    eprintln!(
        "reach: {} iterations from the IK guess, {} from the linear one",
        ik.solution.iterations, linear.solution.iterations
    );
    assert!(
        ik.solution.iterations < linear.solution.iterations,
        "IK guess {} iterations, linear guess {}",
        ik.solution.iterations,
        linear.solution.iterations
    );
    let rel = (ik.solution.objective - linear.solution.objective).abs() / linear.solution.objective;
    assert!(
        rel < 1e-3,
        "objectives {} vs {}",
        ik.solution.objective,
        linear.solution.objective
    );
}

#[test]
fn warm_start_from_a_coarse_mesh_converges_quickly_to_the_same_optimum() {
    let di_cd = |n| {
        problem(
            "1",
            Formulation::DifferentialInclusion,
            DiscretizationKind::CentralDifference,
            Some(n),
        )
    };
    let coarse = solve_from(di_cd(20), None);
    assert!(coarse.solution.status.is_success());
    let cold = solve_from(di_cd(80), None);
    let warm = solve_from(di_cd(80), Some(&coarse.trajectory));
    assert!(cold.solution.status.is_success() && warm.solution.status.is_success());
    eprintln!(
        "case 1 di-cd N = 80: {} iterations cold, {} warm from N = 20",
        cold.solution.iterations, warm.solution.iterations
    );
    // From the trajectory alone the multipliers restart (least squares), so the gain
    // is small; with them (a continuation stage) it is large, see
    // `continuation_carries_the_multipliers_to_the_fine_mesh`.
    assert!(
        warm.solution.iterations <= cold.solution.iterations,
        "warm {} vs cold {} iterations",
        warm.solution.iterations,
        cold.solution.iterations
    );
    assert!(
        (warm.final_time - cold.final_time).abs() < 1e-6,
        "T = {} warm vs {} cold",
        warm.final_time,
        cold.final_time
    );
    // Into another formulation and discretization.
    let target = || {
        problem(
            "1",
            Formulation::DirectCollocation,
            DiscretizationKind::Hermite,
            Some(40),
        )
    };
    let cold = solve_from(target(), None);
    let warm = solve_from(target(), Some(&coarse.trajectory));
    eprintln!(
        "case 1 dc-hermite N = 40: {} iterations cold, {} warm from di-cd N = 20",
        cold.solution.iterations, warm.solution.iterations
    );
    assert!(
        warm.solution.status.is_success(),
        "{:?}",
        warm.solution.status
    );
    assert!(
        (warm.final_time - cold.final_time).abs() < 1e-6,
        "T = {} warm vs {} cold",
        warm.final_time,
        cold.final_time
    );
}

#[test]
fn warm_start_reproduces_the_previous_trajectory() {
    let p = problem(
        "1",
        Formulation::DifferentialInclusion,
        DiscretizationKind::CentralDifference,
        Some(30),
    );
    let o = solve_from(p.clone(), None);
    let finer = p.method.with_intervals(60);
    let hessian = p.solver.hessian;
    let start = Start::Trajectory(&o.trajectory);
    let nlp = Transcription::new(p.problem.clone(), finer, hessian, start).unwrap();
    let x = nlp.initial_guess().to_vec();
    let again = nlp.trajectory(&x, o.trajectory.time.len());
    assert!((nlp.final_time(&x) - o.final_time).abs() < 1e-12);
    for (a, b) in again.q.iter().zip(&o.trajectory.q) {
        for (u, v) in a.iter().zip(b) {
            assert!((u - v).abs() < 2e-3, "{u} vs {v}");
        }
    }
    let bad = motus_ocp::Samples {
        time: vec![0.0],
        ..Default::default()
    };
    assert!(matches!(
        Transcription::new(p.problem.clone(), finer, hessian, Start::Trajectory(&bad)),
        Err(TranscriptionError::Start(_))
    ));
}

#[test]
fn continuation_solves_case2_with_direct_collocation_at_200_intervals() {
    let mut p = problem(
        "2",
        Formulation::DirectCollocation,
        DiscretizationKind::CentralDifference,
        Some(200),
    );
    p.strategy.continuation = Continuation::Meshes(vec![25, 50, 100]);
    let o = solve_from(p, None);
    assert!(o.solution.status.is_success(), "{:?}", o.solution.status);
    assert_eq!(
        o.stages.iter().map(|s| s.intervals).collect::<Vec<_>>(),
        [25, 50, 100, 200]
    );
    assert!(
        o.stages.iter().all(|s| s.status.is_success()),
        "{:?}",
        o.stages
    );
    eprintln!("case 2 dc-cd N = 200 by continuation: {:?}", o.stages);
    assert_eq!(
        o.total_iterations(),
        o.stages.iter().map(|s| s.iterations).sum::<usize>()
    );
    let r = reference_json("two_link_arm.json");
    let c = &r["converged_estimates"]["2"];
    let reference = 0.5
        * (c["min_over_N400_runs"].as_f64().unwrap() + c["max_over_N400_runs"].as_f64().unwrap());
    let err = (o.final_time - reference).abs() / reference;
    assert!(err < 5e-3, "T = {} vs {reference}", o.final_time);
    // The single-stage primitive ignores the continuation list.
    let mut single = problem(
        "2",
        Formulation::DirectCollocation,
        DiscretizationKind::CentralDifference,
        Some(10),
    );
    single.strategy.continuation = Continuation::Meshes(vec![5]);
    let (s, _) = solve_problem(
        &single,
        &AutoSolver,
        &SolverOptions::default(),
        None,
        &mut |_| {},
    )
    .unwrap();
    assert!(s.stages.is_empty());
}

/// Whether each variable is free (its bounds differ).
fn free_variables(nlp: &Transcription) -> Vec<bool> {
    use motus_solve::Nlp;
    let (n, m) = (nlp.variables(), nlp.constraint_count());
    let (mut xl, mut xu) = (vec![0.0; n], vec![0.0; n]);
    let (mut gl, mut gu) = (vec![0.0; m], vec![0.0; m]);
    nlp.bounds(&mut xl, &mut xu, &mut gl, &mut gu);
    xl.iter().zip(&xu).map(|(l, u)| l != u).collect()
}

/// Every variable and row has a site, and moving multipliers onto the same mesh keeps
/// every one of them but the reactions of fixed variables: each family's sites are
/// told apart by their times (or order).
#[test]
fn multipliers_moved_onto_the_same_mesh_are_unchanged() {
    let mut tasks: Vec<Task> = Vec::new();
    for (f, d) in common::pairs() {
        let n = if d == DiscretizationKind::Chebyshev {
            8
        } else {
            12
        };
        let p = common::edited(&problem("2", f, d, Some(n)), |s| {
            s.method.control_points = None
        });
        tasks.push(p);
    }
    for name in [
        "upper-body/reach-around-obstacle.toml",
        "upper-body/reach.toml",
    ] {
        tasks.push(load_task(&example(name), &Default::default()).unwrap());
    }
    for p in tasks {
        let label = format!("{:?}", p.method);
        let a = transcribe(&p).unwrap().0;
        let b = transcribe(&p).unwrap().0;
        let (n, m) = (a.variables(), a.constraint_count());
        assert_eq!(
            (a.variable_sites().len(), a.row_sites().len()),
            (n, m),
            "{label}"
        );
        let pattern = |k: usize, c: f64| -> Vec<f64> {
            (0..k).map(|i| ((i as f64 + 1.0) * c).sin()).collect()
        };
        let solution = motus_solve::WarmStart {
            constraint_multipliers: pattern(m, 0.7),
            bound_multipliers_lower: pattern(n, 1.3).iter().map(|v| v.abs()).collect(),
            bound_multipliers_upper: pattern(n, 2.1).iter().map(|v| v.abs()).collect(),
        };
        let moved = b.multipliers_from(&a, &solution).expect("same scheme");
        let free = free_variables(&a);
        for (name, got, want) in [
            (
                "rows",
                &moved.constraint_multipliers,
                &solution.constraint_multipliers,
            ),
            (
                "lower",
                &moved.bound_multipliers_lower,
                &solution.bound_multipliers_lower,
            ),
            (
                "upper",
                &moved.bound_multipliers_upper,
                &solution.bound_multipliers_upper,
            ),
        ] {
            for (i, (g, w)) in got.iter().zip(want.iter()).enumerate() {
                // A fixed variable's multiplier is a boundary reaction, not moved.
                if name != "rows" && !free[i] {
                    continue;
                }
                assert!(
                    (g - w).abs() <= 1e-14 * w.abs().max(1.0),
                    "{label} {name} {i}: {g} vs {w}"
                );
            }
        }
    }
    // The reactions of the fixed end states do not leak into the free nodes' bound
    // multipliers of a finer mesh (as densities they would be spread over the first
    // and last coarse intervals).
    for (f, d) in [
        (
            Formulation::DifferentialInclusion,
            DiscretizationKind::CentralDifference,
        ),
        (Formulation::DirectCollocation, DiscretizationKind::Hermite),
    ] {
        let a = transcribe(&problem("2", f, d, Some(12))).unwrap().0;
        let b = transcribe(&problem("2", f, d, Some(24))).unwrap().0;
        let reaction = |free: &[bool]| -> Vec<f64> {
            free.iter().map(|&v| if v { 0.0 } else { 1e3 }).collect()
        };
        let free_a = free_variables(&a);
        assert!(
            free_a.iter().any(|v| !v),
            "{f:?} {d:?} fixes the end states"
        );
        let solution = motus_solve::WarmStart {
            constraint_multipliers: vec![0.0; a.constraint_count()],
            bound_multipliers_lower: reaction(&free_a),
            bound_multipliers_upper: reaction(&free_a),
        };
        let moved = b.multipliers_from(&a, &solution).expect("same scheme");
        for (i, &free) in free_variables(&b).iter().enumerate() {
            if free {
                assert_eq!(moved.bound_multipliers_lower[i], 0.0, "{f:?} {d:?} {i}");
                assert_eq!(moved.bound_multipliers_upper[i], 0.0, "{f:?} {d:?} {i}");
            }
        }
    }
    // Another scheme gives no multipliers.
    let a = transcribe(&problem(
        "1",
        Formulation::DirectCollocation,
        DiscretizationKind::Hermite,
        Some(6),
    ))
    .unwrap()
    .0;
    let b = transcribe(&problem(
        "1",
        Formulation::DifferentialInclusion,
        DiscretizationKind::Hermite,
        Some(6),
    ))
    .unwrap()
    .0;
    let solution = motus_solve::WarmStart {
        constraint_multipliers: vec![0.0; a.constraint_count()],
        bound_multipliers_lower: vec![0.0; a.variables()],
        bound_multipliers_upper: vec![0.0; a.variables()],
    };
    assert!(b.multipliers_from(&a, &solution).is_none());
}

/// A continuation stage starts from the previous stage's multipliers as well as its
/// trajectory, so the fine mesh needs fewer iterations than from the trajectory alone
/// (and than from the default guess), and finds the same optimum.
#[test]
fn continuation_carries_the_multipliers_to_the_fine_mesh() {
    for f in [
        Formulation::DifferentialInclusion,
        Formulation::DirectCollocation,
    ] {
        let fine = || {
            let mut p = problem("1", f, DiscretizationKind::CentralDifference, Some(400));
            p.strategy.continuation = Continuation::Meshes(Vec::new());
            p
        };
        let cold = solve_from(fine(), None);
        let coarse = solve_from(
            problem("1", f, DiscretizationKind::CentralDifference, Some(50)),
            None,
        );
        let primal_only = solve_from(fine(), Some(&coarse.trajectory));
        // The default, `Continuation::Auto`, stages N = 400 from N = 50: nothing in
        // case 1 limits the state.
        let staged = solve_from(
            problem("1", f, DiscretizationKind::CentralDifference, Some(400)),
            None,
        );
        assert_eq!(starts(&staged), [(50, false), (400, true)], "{f:?}");
        let fine_stage = staged.stages.last().unwrap();
        eprintln!(
            "case 1 {f:?} CD N = 400: {} iterations cold, {} from the N = 50 trajectory, {} with its multipliers",
            cold.solution.iterations, primal_only.solution.iterations, fine_stage.iterations
        );
        for o in [&cold, &primal_only, &staged] {
            assert!(o.solution.status.is_success(), "{:?}", o.solution.status);
        }
        assert!(
            fine_stage.iterations < primal_only.solution.iterations
                && 3 * fine_stage.iterations <= 2 * cold.solution.iterations,
            "fine stage {} vs {} from the trajectory, {} cold",
            fine_stage.iterations,
            primal_only.solution.iterations,
            cold.solution.iterations
        );
        let rel = (staged.final_time - cold.final_time).abs() / cold.final_time;
        assert!(
            rel < 1e-9,
            "T = {} staged vs {} cold",
            staged.final_time,
            cold.final_time
        );
    }
}

/// (intervals, started from the previous stage) of each stage.
fn starts(o: &Outcome) -> Vec<(usize, bool)> {
    o.stages
        .iter()
        .map(|s| (s.intervals, s.from_previous))
        .collect()
}

#[test]
fn auto_continuation_solves_the_fine_mesh_cold_when_a_state_constraint_is_active() {
    // Case 2's |q2| <= 2 is active at the N = 50 optimum: the fine stage starts from
    // the guess, so it is the cold solve itself, after the coarse probe.
    let f = Formulation::DifferentialInclusion;
    let mut cold = problem("2", f, DiscretizationKind::CentralDifference, Some(400));
    cold.strategy.continuation = Continuation::Meshes(Vec::new());
    let cold = solve_from(cold, None);
    let auto = solve_from(
        problem("2", f, DiscretizationKind::CentralDifference, Some(400)),
        None,
    );
    assert_eq!(starts(&auto), [(50, false), (400, false)]);
    assert!(auto.solution.status.is_success(), "{:?}", auto.stages);
    assert_eq!(auto.stages[1].iterations, cold.solution.iterations);
    assert_eq!(auto.final_time, cold.final_time);
    // The activity test itself, on the two coarse optima.
    for (case, active) in [("1", false), ("2", true)] {
        let mut p = problem(case, f, DiscretizationKind::CentralDifference, Some(50));
        p.strategy.continuation = Continuation::Meshes(Vec::new());
        let (o, mut nlp) = solve_task(
            &p,
            &AutoSolver,
            &SolverOptions::default(),
            None,
            &mut |_| {},
        )
        .unwrap();
        assert_eq!(
            nlp.state_constraint_active(&o.solution.x).unwrap(),
            active,
            "case {case}"
        );
    }
}

#[test]
fn auto_continuation_falls_back_to_the_coarse_solution_when_the_cold_fine_solve_fails() {
    // Case 2 with DC-CD at N = 200 ends locally infeasible from the guess (with either
    // solver, `--continuation none`); auto continuation then starts it from the N = 50
    // optimum. Should the cold solve ever succeed here, this test needs another case.
    let p = problem(
        "2",
        Formulation::DirectCollocation,
        DiscretizationKind::CentralDifference,
        Some(200),
    );
    let o = solve_from(p, None);
    let record: Vec<(usize, bool, bool)> = (o.stages.iter())
        .map(|s| (s.intervals, s.from_previous, s.status.is_success()))
        .collect();
    assert_eq!(
        record,
        [(50, false, true), (200, false, false), (200, true, true)]
    );
    assert!(o.solution.status.is_success());
    let r = reference_json("two_link_arm.json");
    let c = &r["converged_estimates"]["2"];
    let reference = 0.5
        * (c["min_over_N400_runs"].as_f64().unwrap() + c["max_over_N400_runs"].as_f64().unwrap());
    let err = (o.final_time - reference).abs() / reference;
    assert!(err < 5e-3, "T = {} vs {reference}", o.final_time);
    assert_eq!(
        o.total_iterations(),
        o.stages.iter().map(|s| s.iterations).sum::<usize>()
    );
}

#[test]
fn auto_continuation_stages_fine_central_difference_meshes_by_tenfold_refinements() {
    use motus_ocp::strategy::auto_coarse_meshes;
    let cd = DiscretizationKind::CentralDifference;
    let f = Formulation::DifferentialInclusion;
    for (n, want) in [
        (100, vec![]),
        (199, vec![]),
        (200, vec![50]),
        (500, vec![50]),
        (600, vec![50, 60]),
        (1000, vec![50, 100]),
        (10_000, vec![50, 100, 1000]),
    ] {
        assert_eq!(
            auto_coarse_meshes(&problem("1", f, cd, Some(n)), false),
            want,
            "N = {n}"
        );
    }
    let p = |f, d| problem("1", f, d, Some(1000));
    for q in [
        p(f, DiscretizationKind::Hermite),
        p(f, DiscretizationKind::BSpline),
        p(Formulation::StateElimination, cd),
    ] {
        assert!(auto_coarse_meshes(&q, false).is_empty());
    }
    assert!(
        auto_coarse_meshes(&p(f, cd), true).is_empty(),
        "a start trajectory"
    );
    let mut listed = p(f, cd);
    listed.strategy.continuation = Continuation::Meshes(vec![]);
    assert!(auto_coarse_meshes(&listed, false).is_empty());

    // Case 1 DI-CD at N = 1000: 50, 100, 1000, each from the previous; the fine stage
    // needs at most half the cold solve's iterations, for the same optimum.
    let auto = solve_from(p(f, cd), None);
    assert_eq!(starts(&auto), [(50, false), (100, true), (1000, true)]);
    let cold = solve_from(listed, None);
    assert!(auto.solution.status.is_success() && cold.solution.status.is_success());
    let fine = auto.stages.last().unwrap().iterations;
    assert!(
        2 * fine <= cold.solution.iterations,
        "fine stage {fine}, cold {}",
        cold.solution.iterations
    );
    let rel = (auto.final_time - cold.final_time).abs() / cold.final_time;
    assert!(rel < 1e-9, "T = {} vs {}", auto.final_time, cold.final_time);
}

/// The arm straight (its natural posture, where the hand's Jacobian is singular) with a
/// reachable hand target: the task of issue 20 that used to fail with "no posture
/// reaches the final targets". The IK failed at once from every start: the planar
/// arm's hand z has no gradient anywhere, and that row broke the solver's constraint
/// qualification; it is now left out when the target already meets it.
const SINGULAR_START: &str = r#"
model = "two_link_arm"
[time]
duration = 1.0
[final]
qd = [0.0, 0.0]
[[final.points]]
point = "hand"
position = [0.3, 0.3, 0.0]
[[objective]]
term = "effort"
[method]
intervals = 20
guess = "ik"
"#;

#[test]
fn the_ik_guess_reaches_a_reachable_target_from_a_singular_start() {
    let here = std::path::Path::new(".");
    let t = Task::from_toml(SINGULAR_START, "singular.toml", here, &Default::default()).unwrap();
    let p = &t.problem;
    assert!(
        p.q0.iter().all(|q| *q == 0.0),
        "the start is the straight arm"
    );
    let q = ik_posture(p, &PounceSolver).expect("the target is reachable");
    assert!(target_miss(p, &q) < 1e-6, "miss {}", target_miss(p, &q));
    let o = solve_from(t, None);
    assert!(o.solution.status.is_success(), "{:?}", o.solution.status);
}
