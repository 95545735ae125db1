//! The shipped 30-DOF upper-body tasks solve from their files with default settings,
//! and their motions do what the files ask.

use motus_model::dynamics::{forward_kinematics, point_position};
use motus_model::Model;
use motus_ocp::blocks::ad::{LocalFunction, Scratch};
use motus_ocp::blocks::collision::CollisionBlock;
use motus_ocp::geometry::CollisionCheck;
use motus_ocp::task::{load_task, MethodOverrides, Task};
use motus_ocp::{solve_task, DiscretizationKind, Outcome};
use motus_solve::{AutoSolver, SolverOptions};
use std::path::PathBuf;
use std::sync::Arc;

fn example(name: &str) -> Task {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/upper-body")
        .join(format!("{name}.toml"));
    load_task(&path, &Default::default()).unwrap()
}

fn solve(t: &Task) -> Outcome {
    let (o, nlp) =
        solve_task(t, &AutoSolver, &SolverOptions::default(), None, &mut |_| {}).unwrap();
    assert!(nlp.has_exact_hessian());
    assert!(o.solution.status.is_success(), "{:?}", o.solution.status);
    o
}

/// The solve ends at the optimum of `objective` (to 1e-8 relative) in at most `iterations`.
fn assert_optimum_within(o: &Outcome, objective: f64, iterations: usize) {
    let f = o.solution.objective;
    assert!(
        (f - objective).abs() <= 1e-8 * objective.abs(),
        "objective {f:e}, not {objective:e}"
    );
    assert!(
        o.solution.iterations <= iterations,
        "{} iterations, more than {iterations}",
        o.solution.iterations
    );
}

/// The end-effector targets are reached and the motion ends at rest (to `tolerance`,
/// m and rad/s).
fn assert_targets_reached_at_rest(t: &Task, o: &Outcome, tolerance: f64) {
    let p = &t.problem;
    let model = &p.model;
    let tr = &o.trajectory;
    let mut data = motus_model::Data::<f64>::new(model);
    forward_kinematics(model, &mut data, tr.q.last().unwrap());
    for &(point, target) in &p.final_points {
        let pt = &model.points[point];
        let x = point_position(&data, pt.link, &pt.position).0;
        for a in 0..3 {
            assert!(
                (x[a] - target[a]).abs() < tolerance,
                "{} at {x:?}, target {target:?}",
                pt.name
            );
        }
    }
    assert!(
        tr.qd.last().unwrap().iter().all(|v| v.abs() < tolerance),
        "the motion ends at rest"
    );
}

/// Joint and torque limits hold on the reconstructed motion (within a tolerance
/// between the evaluation points, where they are not imposed).
fn assert_limits_hold(model: &Model, o: &Outcome, q_tolerance: f64) {
    for (q, tau) in o.trajectory.q.iter().zip(&o.trajectory.tau) {
        for (j, joint) in model.joints.iter().enumerate() {
            assert!(
                q[j] >= joint.q_lower - q_tolerance && q[j] <= joint.q_upper + q_tolerance,
                "{} = {}",
                joint.name,
                q[j]
            );
            assert!(
                tau[j] >= joint.tau_lower * 1.05 - 1e-3 && tau[j] <= joint.tau_upper * 1.05 + 1e-3,
                "tau {} = {}",
                joint.name,
                tau[j]
            );
        }
    }
}

/// The smallest clearance to the task's obstacles over the sampled motion, m.
fn obstacle_clearance(t: &Task, o: &Outcome) -> f64 {
    let p = &t.problem;
    let model = &p.model;
    let block = CollisionBlock {
        model: Arc::clone(model),
        checks: p
            .collisions
            .iter()
            .filter(|c| matches!(c, CollisionCheck::LinkObstacle { .. }))
            .cloned()
            .collect(),
        map: None,
    };
    assert!(!block.checks.is_empty());
    let mut sc = Scratch::<f64>::new(model);
    let mut out = vec![0.0; block.outputs()];
    let mut least = f64::INFINITY;
    for q in &o.trajectory.q {
        block.eval(q, &mut out, &mut sc);
        least = out.iter().copied().fold(least, f64::min);
    }
    least
}

#[test]
fn reach_and_reach_around_obstacle_solve_and_the_obstacle_changes_the_motion() {
    let reach = example("reach");
    assert!(
        !reach.problem.collisions.is_empty(),
        "the model's self-collision pairs are enforced"
    );
    let o = solve(&reach);
    assert_targets_reached_at_rest(&reach, &o, 1e-6);
    assert_limits_hold(&reach.problem.model, &o, 1e-3);
    // The optimum pounce also reaches without scaling (to 3e-12), in 25 iterations from
    // an IK guess clear of the discomfort's limit bands (33 from one in them).
    assert_optimum_within(&o, 1.176459782478e-2, 25);

    let around = example("reach-around-obstacle");
    let margin = around.problem.collision_margin;
    assert!(margin > 0.0);
    let free_clearance = obstacle_clearance(&around, &o);
    // The ball sits where the free reach's hand passes.
    assert!(
        free_clearance < 0.0,
        "free reach clearance {free_clearance} m"
    );
    let oa = solve(&around);
    assert_targets_reached_at_rest(&around, &oa, 1e-6);
    assert_limits_hold(&around.problem.model, &oa, 1e-3);
    // First without the ball, then with it.
    assert_eq!(oa.stages.len(), 2);
    assert!(!oa.stages[0].obstacles && oa.stages[1].obstacles);
    // The margin holds at the evaluation points; between them the sampled motion
    // still clears the ball.
    let clearance = obstacle_clearance(&around, &oa);
    assert!(clearance > 0.5 * margin, "clearance {clearance} m");
    assert!(oa.solution.objective > o.solution.objective);
}

#[test]
fn minimum_time_reach_is_limited_by_the_model() {
    let p = example("reach-min-time");
    let motus_ocp::task::FinalTime::Free { lower, upper, .. } = p.problem.time else {
        panic!("free final time");
    };
    let o = solve(&p);
    // In 59 iterations (113 while a fixed barrier pushed T to its upper bound first).
    assert_optimum_within(&o, 1.160810159052e-1, 60);
    // The solver stops on its scaled problem, here with rows up to 2e-5 off
    // (velocities of about 10 rad/s).
    assert_targets_reached_at_rest(&p, &o, 1e-4);
    // A 0.11 s motion on 20 intervals: up to 2 mrad past a limit between points.
    assert_limits_hold(&p.problem.model, &o, 5e-3);
    // Strictly inside the time bounds, faster than the 1 s reach: some torque or
    // velocity limit is what stops it.
    assert!(o.final_time > lower * 1.1 && o.final_time < 0.5 * upper.min(1.0));
    let saturated = o
        .trajectory
        .tau
        .iter()
        .zip(&o.trajectory.qd)
        .any(|(tau, qd)| {
            p.problem.model.joints.iter().enumerate().any(|(j, joint)| {
                tau[j] >= 0.99 * joint.tau_upper
                    || tau[j] <= 0.99 * joint.tau_lower
                    || qd[j].abs() >= 0.99 * joint.velocity_limit
            })
        });
    assert!(saturated, "no limit is active at T = {}", o.final_time);
}

#[test]
fn lift_and_place_carries_the_box_to_the_shelf() {
    let t = example("lift-and-place");
    let p = &t.problem;
    assert_eq!(p.loads.len(), 2);
    assert!(p.loads.iter().all(|l| l.force[2] < 0.0));
    let o = solve(&t);
    assert_targets_reached_at_rest(&t, &o, 1e-6);
    assert_limits_hold(&p.model, &o, 1e-3);
    // The optimum the file's comment names, in 96 iterations (150 while a step into
    // the discomfort's limit penalties could raise the objective 4000-fold; 91 with the
    // tangent Hessian kernel, whose rounding differs: the count follows rounding).
    assert_optimum_within(&o, 8.349011866078e-2, 105);
    // Holding the box still at the start costs more torque than holding the arms.
    let mut data = motus_model::Data::<f64>::new(&p.model);
    let zeros = vec![0.0; p.model.dof()];
    let q0 = &o.trajectory.q[0];
    let free: Vec<f64> =
        motus_model::dynamics::inverse_dynamics(&p.model, &mut data, q0, &zeros, &zeros, &[])
            .to_vec();
    let held =
        motus_model::dynamics::inverse_dynamics(&p.model, &mut data, q0, &zeros, &zeros, &p.loads);
    let shoulder = p.model.joint_index("r_shoulder_flexion").unwrap();
    assert!(held[shoulder].abs() > free[shoulder].abs() + 5.0);
}

/// The reach without self-collision at N = 20 (issue 19's case): central differences'
/// optimum zigzags from node to node, which only the fine trajectory shows; the
/// B-spline's holds between its points.
#[test]
fn the_accuracy_report_finds_the_odd_even_mode_of_central_differences() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/upper-body");
    let text = std::fs::read_to_string(dir.join("reach.toml"))
        .unwrap()
        .replace(
            "[method]",
            "[constraints]\nself_collision = false\n\n[method]",
        );
    let fine_error = |d: DiscretizationKind| {
        let overrides = MethodOverrides {
            discretization: Some(d),
            intervals: Some(20),
            ..Default::default()
        };
        let t = Task::from_toml(&text, "reach.toml", &dir, &overrides).unwrap();
        let o = solve(&t);
        o.accuracy.unwrap().objective_relative_error
    };
    let cd = fine_error(DiscretizationKind::CentralDifference);
    assert!(cd > 0.5, "central differences: {cd}");
    let bspline = fine_error(DiscretizationKind::BSpline);
    assert!(bspline < 0.05, "B-spline: {bspline}");
}
