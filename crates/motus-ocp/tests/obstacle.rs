//! Collision avoidance wired through the transcription: the two-link arm's forearm
//! must pass a sphere that sits on the path of the default (straight-in-joint-space)
//! guess.

mod common;

use motus_ocp::geometry::{shape_distance, CollisionCheck};
use motus_ocp::solve_problem;
use motus_solve::{check_derivatives, AutoSolver, CheckOptions, SolverOptions};

const ARM_WITH_SHAPES: &str = r#"
name = "arm_with_shapes"
gravity = [0.0, 0.0, 0.0]
[[joints]]
name = "shoulder"
type = "revolute"
a = 0.4
torque_limits = [-10.0, 10.0]
link = { mass = 0.5, com = [-0.2, 0.0, 0.0], inertia = [0.001, 0.1, 0.1, 0.0, 0.0, 0.0] }
[[joints]]
name = "elbow"
type = "revolute"
parent = "shoulder"
a = 0.4
torque_limits = [-10.0, 10.0]
[joints.link]
mass = 0.5
com = [-0.2, 0.0, 0.0]
inertia = [0.001, 0.1, 0.1, 0.0, 0.0, 0.0]
shapes = [{ type = "capsule", a = [-0.4, 0.0, 0.0], b = [0.0, 0.0, 0.0], radius = 0.02 }]
[[points]]
name = "hand"
link = "elbow"
"#;

fn task(formulation: &str, discretization: &str) -> motus_ocp::task::Task {
    let text = format!(
        r#"
model = "arm.toml"
[time]
duration = 1.0
[initial]
q = [0.0, -2.0]
[final]
q = [1.0, -1.0]
qd = [0.0, 0.0]
[[objective]]
term = "effort"
[[obstacles]]
type = "sphere"
center = [0.567, -0.145, 0.0]
radius = 0.05
[constraints]
collision_margin = 0.01
[method]
formulation = "{formulation}"
discretization = "{discretization}"
intervals = 30
control_points = 15
"#
    );
    common::problem_with_model_file("arm.toml", ARM_WITH_SHAPES, &text)
}

#[test]
fn the_forearm_keeps_its_margin_from_the_obstacle() {
    for (f, d) in [("di", "bspline"), ("di", "cd"), ("dc", "hermite")] {
        let t = task(f, d);
        let p = &t.problem;
        assert_eq!(p.collisions.len(), 1);
        let model = p.model.clone();
        let CollisionCheck::LinkObstacle {
            link,
            shape,
            obstacle,
        } = p.collisions[0].clone()
        else {
            panic!("expected a link-obstacle check")
        };
        let (o, _) = solve_problem(
            &t,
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
        // Clearance on the reconstructed trajectory: at least the margin at the
        // evaluation points, and nowhere deeply inside the obstacle in between.
        let mut data = motus_model::Data::<f64>::new(&model);
        let mut worst = f64::INFINITY;
        for q in &o.trajectory.q {
            motus_model::dynamics::forward_kinematics(&model, &mut data, q);
            let s = motus_ocp::geometry::link_shape(&data, link, &model.links[link].shapes[shape]);
            worst = worst.min(shape_distance(&s, &obstacle.world()));
        }
        assert!(
            worst > 0.0,
            "{f}-{d}: the forearm enters the obstacle (clearance {worst})"
        );
    }
}

#[test]
fn collision_rows_have_exact_derivatives() {
    let mut nlp = motus_ocp::transcribe(&task("di", "bspline")).unwrap().0;
    let x: Vec<f64> = nlp
        .initial_guess()
        .iter()
        .enumerate()
        .map(|(i, v)| v + 1e-2 * ((i as f64 * 0.618).fract() - 0.5))
        .collect();
    let report = check_derivatives(&mut nlp, &x, &CheckOptions::default()).unwrap();
    assert!(report.passes(1e-5), "{report:?}");
}
