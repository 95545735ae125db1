//! The shipped 30-DOF upper-body reach solves from its file with default settings.

use motus_model::dynamics::{forward_kinematics, point_position};
use motus_ocp::{load_task, solve_problem};
use motus_solve::{PounceSolver, SolverOptions};
use std::path::PathBuf;

#[test]
fn upper_body_reach_solves_and_stops_at_the_target() {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/upper-body/reach.toml");
    let (_, p) = load_task(&path).unwrap();
    let model = p.model.clone();
    let (point, target) = p.final_points[0];
    assert!(
        !p.collisions.is_empty(),
        "the model's self-collision pairs are enforced"
    );
    let (o, nlp) = solve_problem(
        p,
        &PounceSolver,
        &SolverOptions::default(),
        None,
        &mut |_| {},
    )
    .unwrap();
    assert!(nlp.has_exact_hessian());
    assert!(o.solution.status.is_success(), "{:?}", o.solution.status);
    let tr = &o.trajectory;
    let mut data = motus_model::Data::<f64>::new(&model);
    forward_kinematics(&model, &mut data, tr.q.last().unwrap());
    let pt = &model.points[point];
    let x = point_position(&data, pt.link, &pt.position).0;
    for a in 0..3 {
        assert!(
            (x[a] - target[a]).abs() < 1e-6,
            "hand {x:?} vs target {target:?}"
        );
    }
    assert!(
        tr.qd.last().unwrap().iter().all(|v| v.abs() < 1e-6),
        "the motion ends at rest"
    );
    // Joint and torque limits hold on the reconstructed motion (small tolerance between points).
    for (q, tau) in tr.q.iter().zip(&tr.tau) {
        for (j, joint) in model.joints.iter().enumerate() {
            assert!(
                q[j] >= joint.q_lower - 1e-3 && q[j] <= joint.q_upper + 1e-3,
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
