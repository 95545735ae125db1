//! The shipped whole-body task solves from its file with default settings: the target is
//! reached (the squat: its depth), the feet stay flat where they stood, the ground only
//! pushes, and the whole body obeys Newton and Euler at the evaluation points
//! (tests/common/balance.rs).

mod common;

use motus_model::dynamics::{forward_kinematics, point_position};
use motus_model::Data;
use motus_solve::{AutoSolver, SolverOptions};

#[test]
fn reach_high_reaches_the_shelf_standing_on_both_feet() {
    let t = common::task("whole-body/reach-high.toml", &Default::default());
    let (o, r) = common::balance::solve_and_check(&t);
    let p = &t.problem;
    let model = &p.model;
    let tr = &o.trajectory;
    let mut data = Data::<f64>::new(model);
    let position = |data: &Data<f64>, i: usize| {
        point_position(data, model.points[i].link, &model.points[i].position).0
    };
    forward_kinematics(model, &mut data, &p.q0);
    let feet: Vec<usize> = p.contacts.iter().flat_map(|c| c.points.clone()).collect();
    let start: Vec<[f64; 3]> = feet.iter().map(|&i| position(&data, i)).collect();
    assert!(
        start.iter().all(|x| x[2].abs() < 1e-9),
        "the feet start on the floor"
    );
    forward_kinematics(model, &mut data, tr.q.last().unwrap());
    for &(point, target) in &p.final_points {
        let x = position(&data, point);
        for a in 0..3 {
            assert!((x[a] - target[a]).abs() < 1e-5, "{x:?} for {target:?}");
        }
    }
    // The feet are held at the evaluation points, so at the last sample (a node).
    for (c, &i) in feet.iter().enumerate() {
        let x = position(&data, i);
        for a in 0..3 {
            assert!(
                (x[a] - start[c][a]).abs() < 1e-6,
                "{} moved",
                model.points[i].name
            );
        }
    }
    r.assert_laws("reach-high");
    assert_the_ground_only_pushes(model, &tr.forces);
}

/// The squat from its file (Chebyshev on 10 intervals; coarser meshes end locally
/// infeasible): the pelvis reaches the depth half way, the body comes back to where it
/// started, the feet stay planted and the ground only pushes.
#[test]
fn the_squat_reaches_its_depth_and_stands_up_again() {
    let t = common::task("whole-body/squat.toml", &Default::default());
    let o = common::solve(&t);
    assert!(o.solution.status.is_success(), "{:?}", o.solution.status);
    let p = &t.problem;
    let model = &p.model;
    let tr = &o.trajectory;
    let pelvis = model.joint_index("pelvis_z").unwrap();
    let (s, depth) = (p.waypoints[0].s, p.waypoints[0].joints[0].1);
    assert_eq!(p.waypoints[0].joints[0].0, pelvis);
    // The depth at s (a Chebyshev node of this mesh), the lowest the pelvis goes to
    // within a centimetre, and a real squat: 0.2 m and more below the start.
    let t_half = s * tr.time.last().unwrap();
    let k = (0..tr.time.len())
        .min_by(|&a, &b| {
            (tr.time[a] - t_half)
                .abs()
                .total_cmp(&(tr.time[b] - t_half).abs())
        })
        .unwrap();
    assert!(
        (tr.time[k] - t_half).abs() < 1e-9,
        "a sample at the waypoint"
    );
    assert!(
        (tr.q[k][pelvis] - depth).abs() < 1e-6,
        "{} vs {depth}",
        tr.q[k][pelvis]
    );
    let lowest = tr.q.iter().map(|q| q[pelvis]).fold(f64::INFINITY, f64::min);
    assert!(lowest > depth - 0.01, "the pelvis went down to {lowest}");
    assert!(p.q0[pelvis] - depth > 0.2);
    let knee = model.joint_index("r_knee_flexion").unwrap();
    assert!(tr.q[k][knee] > 0.8, "the knees bend: {}", tr.q[k][knee]);
    let last = tr.q.last().unwrap();
    for (j, (a, b)) in last.iter().zip(&p.q0).enumerate() {
        assert!(
            (a - b).abs() < 1e-6,
            "joint {j} ends at {a}, started at {b}"
        );
    }
    assert_feet_where_they_stood(p, &tr.q[k], 1e-6);
    assert_the_ground_only_pushes(model, &tr.forces);
}

/// The squat's start passes, half way, through a crouch found without solving the task:
/// the pelvis at its depth, the feet where they stood, the centre of mass over the same
/// point of the floor, the knees bent, every joint within its limits.
#[test]
fn the_squat_starts_from_a_crouch_with_the_feet_planted_and_the_body_balanced() {
    use motus_model::dynamics::center_of_mass;
    use motus_ocp::strategy::guess::default_profile;
    let t = common::task("whole-body/squat.toml", &Default::default());
    let p = &t.problem;
    let model = &p.model;
    let (profile, _) =
        default_profile(p, t.strategy.guess, &AutoSolver, &SolverOptions::default()).unwrap();
    let (s, crouch) = &profile.via[0];
    assert_eq!(*s, 0.5);
    let pelvis = model.joint_index("pelvis_z").unwrap();
    assert_eq!(crouch[pelvis], p.waypoints[0].joints[0].1);
    assert_feet_where_they_stood(p, crouch, 1e-3);
    let mut data = Data::<f64>::new(model);
    forward_kinematics(model, &mut data, &p.q0);
    let com0 = center_of_mass(model, &data).0;
    forward_kinematics(model, &mut data, crouch);
    let com = center_of_mass(model, &data).0;
    assert!((com[0] - com0[0]).abs() < 1e-3 && (com[1] - com0[1]).abs() < 1e-3);
    for (j, joint) in model.joints.iter().enumerate() {
        assert!(
            crouch[j] >= joint.q_lower && crouch[j] <= joint.q_upper,
            "{}",
            joint.name
        );
    }
    for knee in ["r_knee_flexion", "l_knee_flexion"] {
        let k = crouch[model.joint_index(knee).unwrap()];
        assert!(k > 0.5, "{knee} = {k}");
    }
}

/// Every contact point is at posture `q` within `tolerance` (m) of where it is at q0.
fn assert_feet_where_they_stood(p: &motus_ocp::Problem, q: &[f64], tolerance: f64) {
    let model = &p.model;
    let mut data = Data::<f64>::new(model);
    let positions = |data: &mut Data<f64>, q: &[f64]| -> Vec<[f64; 3]> {
        forward_kinematics(model, data, q);
        (p.contacts.iter().flat_map(|c| c.points.clone()))
            .map(|i| point_position(data, model.points[i].link, &model.points[i].position).0)
            .collect()
    };
    let start = positions(&mut data, &p.q0);
    let now = positions(&mut data, q);
    for (k, (a, b)) in now.iter().zip(&start).enumerate() {
        for axis in 0..3 {
            assert!(
                (a[axis] - b[axis]).abs() < tolerance,
                "contact point {k} moved: {a:?} from {b:?}"
            );
        }
    }
}

/// Every contact force's vertical component is non-negative (to 1e-6 of body weight).
fn assert_the_ground_only_pushes(model: &motus_model::Model, forces: &[Vec<f64>]) {
    let weight = model.total_mass() * 9.81;
    for f in forces {
        assert!(
            f.chunks(3).all(|p| p[2] >= -1e-6 * weight),
            "the ground pulls: {f:?}"
        );
    }
}
