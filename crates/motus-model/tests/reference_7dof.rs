//! The 7-joint DH chain of `shared/reference/dh_chain_7dof.json` (Pinocchio, cross-checked
//! with Drake and two other implementations), loaded through the project's own
//! model-building path, must match every stored value to 1e-9.

mod common;
mod trees;

use common::reference_json;
use motus_model::dynamics::{
    forward_kinematics, inverse_dynamics, kinetic_energy, mass_matrix, point_jacobian,
    point_position, potential_energy,
};
use motus_model::{Data, ExternalForce};
use serde_json::Value;

fn f(v: &Value) -> f64 {
    v.as_f64().expect("number")
}
fn vec_of(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(f).collect()
}
fn arr3(v: &Value) -> [f64; 3] {
    let x = vec_of(v);
    [x[0], x[1], x[2]]
}

fn assert_close(what: &str, id: i64, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{what} length, sample {id}");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= 1e-9,
            "{what}[{k}] of sample {id}: got {g}, reference {w}, error {:e}",
            (g - w).abs()
        );
    }
}

#[test]
fn every_reference_value_matches() {
    let root = reference_json("dh_chain_7dof.json");
    // Built through the model-file path (ModelSpec -> build_model) by the shared helper.
    let model = trees::reference_chain();
    let n = model.dof();
    assert_eq!(n, 7);
    let mut data = Data::<f64>::new(&model);
    let samples = root["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 70);
    let mut with_force = 0;
    for s in samples {
        let id = s["id"].as_i64().unwrap();
        let (q, qd, qdd) = (vec_of(&s["q"]), vec_of(&s["qd"]), vec_of(&s["qdd"]));
        let ext: Vec<ExternalForce> = s["external_forces"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| ExternalForce {
                link: e["link"].as_u64().unwrap() as usize,
                point: arr3(&e["point"]),
                force: arr3(&e["force"]),
            })
            .collect();
        with_force += usize::from(!ext.is_empty());
        let tau = inverse_dynamics(&model, &mut data, &q, &qd, &qdd, &ext).to_vec();
        assert_close("tau", id, &tau, &vec_of(&s["tau"]));
        let m = mass_matrix(&model, &mut data, &q).to_vec();
        assert_close("M", id, &m, &vec_of(&s["M"]));
        forward_kinematics(&model, &mut data, &q);
        let frames = s["frame_transforms"].as_array().unwrap();
        for (j, t) in frames.iter().enumerate() {
            let t = vec_of(t);
            let r = data.world_rotation[j].0;
            let p = data.world_translation[j].0;
            let got: Vec<f64> = (0..3)
                .flat_map(|i| [r[i][0], r[i][1], r[i][2], p[i]])
                .chain([0.0, 0.0, 0.0, 1.0])
                .collect();
            assert_close("frame transform", id, &got, &t);
        }
        for (t, tip) in model.points.iter().enumerate() {
            let x = point_position(&data, tip.link, &tip.position).0;
            assert_close("tip position", id, &x, &vec_of(&s["tip_positions"][t]));
            let mut jac = vec![0.0; 3 * n];
            point_jacobian(&model, &data, tip.link, &tip.position, &mut jac);
            assert_close("tip Jacobian", id, &jac, &vec_of(&s["tip_jacobians"][t]));
        }
        let u = potential_energy(&model, &data);
        assert_close("potential energy", id, &[u], &[f(&s["potential_energy"])]);
        let ke = kinetic_energy(&model, &mut data, &q, &qd);
        assert_close("kinetic energy", id, &[ke], &[f(&s["kinetic_energy"])]);
    }
    assert_eq!(with_force, 20);
}
