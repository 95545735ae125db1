//! Ergonomic measures: the NIOSH lifting equation's arithmetic, the net L5/S1 moment
//! against the lumbar joints' torques (the moment about each lumbar axis through
//! L5/S1 is that joint's torque), and the torque statistics of a result.

use motus_model::dynamics::inverse_dynamics;
use motus_model::{builtin, Data, ExternalForce};
use motus_ocp::task::{Coupling, LiftDuration};
use motus_report::ergonomics::*;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn niosh_multipliers_follow_the_applications_manual() {
    // Equations 1-6 of the manual's section 1.3 and its Tables 5 and 7.
    assert_eq!(horizontal_multiplier(20.0), 1.0);
    assert!(close(horizontal_multiplier(50.0), 0.5, 1e-12));
    assert_eq!(horizontal_multiplier(64.0), 0.0);
    assert_eq!(vertical_multiplier(75.0), 1.0);
    assert!(close(vertical_multiplier(0.0), 0.775, 1e-12));
    assert!(close(vertical_multiplier(175.0), 0.7, 1e-12));
    assert_eq!(vertical_multiplier(176.0), 0.0);
    assert_eq!(distance_multiplier(10.0), 1.0);
    assert!(close(distance_multiplier(175.0), 0.82 + 4.5 / 175.0, 1e-12));
    assert_eq!(distance_multiplier(176.0), 0.0);
    assert!(close(asymmetric_multiplier(90.0), 0.712, 1e-12));
    assert_eq!(asymmetric_multiplier(136.0), 0.0);
    // Table 5 entries, and the frequencies between them linear.
    assert_eq!(frequency_multiplier(0.1, LiftDuration::Short, 30.0), 1.0);
    assert_eq!(
        frequency_multiplier(4.0, LiftDuration::Moderate, 30.0),
        0.72
    );
    assert_eq!(frequency_multiplier(9.0, LiftDuration::Long, 30.0), 0.0);
    assert_eq!(frequency_multiplier(9.0, LiftDuration::Long, 80.0), 0.15);
    assert_eq!(frequency_multiplier(13.0, LiftDuration::Short, 70.0), 0.0);
    assert_eq!(frequency_multiplier(13.0, LiftDuration::Short, 80.0), 0.34);
    assert!(close(
        frequency_multiplier(2.5, LiftDuration::Short, 80.0),
        0.895,
        1e-12
    ));
    assert_eq!(frequency_multiplier(16.0, LiftDuration::Short, 80.0), 0.0);
    // Table 7.
    assert_eq!(coupling_multiplier(Coupling::Fair, 74.0), 0.95);
    assert_eq!(coupling_multiplier(Coupling::Fair, 75.0), 1.0);
    assert_eq!(coupling_multiplier(Coupling::Poor, 100.0), 0.90);
}

#[test]
fn niosh_recommended_weight_limit_and_lifting_index() {
    // The ideal lift: H 25, V 75, D <= 25, symmetric, rare, good coupling: RWL = LC.
    let ideal = LiftEnd {
        h: 25.0,
        v: 75.0,
        a: 0.0,
    };
    let r = niosh(
        23.0,
        ideal,
        LiftEnd { v: 90.0, ..ideal },
        0.2,
        LiftDuration::Short,
        Coupling::Good,
    );
    assert!(close(r.origin.rwl, 23.0, 1e-12) && close(r.origin.lifting_index, 1.0, 1e-12));
    // The destination 15 cm above the ideal height: VM = 1 - 0.003 * 15; the lift is
    // rated by its worse end.
    let destination_rwl = 23.0 * (1.0 - 0.003 * 15.0);
    assert!(close(r.destination.rwl, destination_rwl, 1e-12));
    assert!(close(r.rwl, destination_rwl, 1e-12));
    assert!(close(r.lifting_index, 23.0 / destination_rwl, 1e-12));
    // A floor-to-shelf lift worked by hand from the manual's equations:
    // origin H 40, V 15, A 30; destination H 30, V 140, A 0; D 125; 3 lifts/min for
    // 1-2 h (FM 0.79 at both ends); fair coupling (CM 0.95 below 75 cm, 1.00 above).
    let o = LiftEnd {
        h: 40.0,
        v: 15.0,
        a: 30.0,
    };
    let d = LiftEnd {
        h: 30.0,
        v: 140.0,
        a: 0.0,
    };
    let r = niosh(12.0, o, d, 3.0, LiftDuration::Moderate, Coupling::Fair);
    let dm = 0.82 + 4.5 / 125.0;
    let rwl_o =
        23.0 * (25.0 / 40.0) * (1.0 - 0.003 * 60.0) * dm * (1.0 - 0.0032 * 30.0) * 0.79 * 0.95;
    let rwl_d = 23.0 * (25.0 / 30.0) * (1.0 - 0.003 * 65.0) * dm * 1.0 * 0.79 * 1.0;
    assert!(close(r.d_cm, 125.0, 1e-12));
    assert!(
        close(r.origin.rwl, rwl_o, 1e-12),
        "{} vs {rwl_o}",
        r.origin.rwl
    );
    assert!(close(r.destination.rwl, rwl_d, 1e-12));
    // To 0.01 kg as the manual rounds: 6.85 kg at the origin, 10.43 kg at the destination.
    assert!(close(r.origin.rwl, 6.85, 0.005), "{}", r.origin.rwl);
    assert!(
        close(r.destination.rwl, 10.43, 0.005),
        "{}",
        r.destination.rwl
    );
    assert!(close(r.rwl, r.origin.rwl, 0.0) && close(r.lifting_index, 12.0 / r.origin.rwl, 1e-12));
    assert!(close(r.lifting_index, 1.75, 0.005), "{}", r.lifting_index);
}

#[test]
fn the_l5s1_moment_about_each_lumbar_axis_is_that_joints_torque() {
    let model = builtin("upper_body").unwrap();
    let n = model.dof();
    let root = model.joint_index("lumbar_axial_rotation").unwrap();
    let hand = model.joint_index("r_wrist_deviation").unwrap();
    let loads = [ExternalForce {
        link: hand,
        point: [0.07, 0.0, 0.0],
        force: [5.0, -3.0, -40.0],
    }];
    let mut data = Data::<f64>::new(&model);
    for seed in 0..5u64 {
        let f = |i: usize, k: u64| {
            ((i as u64 * 7919 + k * 104729 + seed * 15485863) % 2000) as f64 / 1000.0 - 1.0
        };
        let q: Vec<f64> = (0..n).map(|i| 0.4 * f(i, 1)).collect();
        let qd: Vec<f64> = (0..n).map(|i| 1.5 * f(i, 2)).collect();
        let qdd: Vec<f64> = (0..n).map(|i| 4.0 * f(i, 3)).collect();
        let tau = inverse_dynamics(&model, &mut data, &q, &qd, &qdd, &loads).to_vec();
        let m = spine_moment(&model, root, &q, &qd, &qdd, &loads);
        // Each lumbar joint turns about the z axis of its parent's frame, through L5/S1.
        motus_model::dynamics::forward_kinematics(&model, &mut data, &q);
        for name in [
            "lumbar_axial_rotation",
            "lumbar_lateral_bending",
            "lumbar_flexion",
        ] {
            let j = model.joint_index(name).unwrap();
            let axis = match model.joints[j].parent {
                None => [0.0, 0.0, 1.0],
                Some(p) => data.world_rotation[p].col(2).re(),
            };
            let about = axis[0] * m[0] + axis[1] * m[1] + axis[2] * m[2];
            let spring = model.joints[j].stiffness * (q[j] - model.joints[j].q_natural);
            assert!(
                (about - (tau[j] - spring)).abs() < 1e-9 * (1.0 + tau[j].abs()),
                "seed {seed} {name}: {about} vs {}",
                tau[j]
            );
        }
    }
}
