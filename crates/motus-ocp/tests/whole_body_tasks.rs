//! The shipped whole-body task solves from its file with default settings: the target is
//! reached, the feet stay flat where they stood, the ground only pushes, and the whole
//! body obeys Newton and Euler at the evaluation points (tests/common/balance.rs).

mod common;

use motus_model::dynamics::{forward_kinematics, point_position};
use motus_model::Data;
use motus_ocp::task::load_task;
use std::path::PathBuf;

#[test]
fn reach_high_reaches_the_shelf_standing_on_both_feet() {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/whole-body/reach-high.toml");
    let t = load_task(&path, &Default::default()).unwrap();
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
    let weight = model.total_mass() * 9.81;
    for f in &tr.forces {
        assert!(
            f.chunks(3).all(|p| p[2] >= -1e-6 * weight),
            "the ground pulls: {f:?}"
        );
    }
}
