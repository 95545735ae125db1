//! The built-in whole-body model against Pinocchio (`tests/data/whole_body_pinocchio.json`,
//! made by `tools/whole_body_pinocchio.py` from `models/whole_body.toml` and cross-checked
//! there against an own numpy Newton-Euler): inverse dynamics with external point forces,
//! the mass matrix, the named points and the centre of mass, to 1e-9 relative (absolute
//! below 1).

use motus_model::dynamics::{
    center_of_mass, forward_kinematics, inverse_dynamics, mass_matrix, point_position,
};
use motus_model::{builtin, Data, ExternalForce};
use serde_json::Value;

fn reference() -> Value {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/whole_body_pinocchio.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).expect("reference JSON")
}

fn vec_of(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn arr3(v: &Value) -> [f64; 3] {
    let x = vec_of(v);
    [x[0], x[1], x[2]]
}

fn assert_close(what: &str, id: i64, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what} length, sample {id}");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= tol * w.abs().max(1.0),
            "{what}[{k}] of sample {id}: motus {g}, Pinocchio {w}, difference {:e} (if the model \
             file changed, regenerate with tools/whole_body_pinocchio.py)",
            (g - w).abs()
        );
    }
}

#[test]
fn whole_body_matches_pinocchio() {
    let root = reference();
    let tol = root["tolerance"].as_f64().unwrap();
    assert!(tol <= 1e-9);
    let model = builtin("whole_body").unwrap();
    let n = model.dof();
    assert_eq!(root["model"]["n"].as_u64(), Some(n as u64));
    let joints: Vec<&str> = root["model"]["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let names: Vec<&str> = model.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(joints, names, "joint order");
    let points: Vec<&str> = root["model"]["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let model_points: Vec<&str> = model.points.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(points, model_points, "point order");

    let mut data = Data::<f64>::new(&model);
    let samples = root["samples"].as_array().unwrap();
    assert!(samples.len() >= 20);
    let mut with_force = 0;
    for s in samples {
        let id = s["id"].as_i64().unwrap();
        let (q, qd, qdd) = (vec_of(&s["q"]), vec_of(&s["qd"]), vec_of(&s["qdd"]));
        let ext: Vec<ExternalForce> = s["external_forces"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| {
                let link = e["link"].as_u64().unwrap() as usize;
                assert_eq!(model.joints[link].name, e["link_name"].as_str().unwrap());
                ExternalForce {
                    link,
                    point: arr3(&e["point"]),
                    force: arr3(&e["force"]),
                }
            })
            .collect();
        with_force += usize::from(!ext.is_empty());
        let tau = inverse_dynamics(&model, &mut data, &q, &qd, &qdd, &ext).to_vec();
        assert_close("tau", id, &tau, &vec_of(&s["tau"]), tol);
        let m = mass_matrix(&model, &mut data, &q).to_vec();
        let lower: Vec<f64> = (0..n)
            .flat_map(|r| (0..=r).map(move |c| (r, c)))
            .map(|(r, c)| m[r * n + c])
            .collect();
        assert_close(
            "M (lower triangle)",
            id,
            &lower,
            &vec_of(&s["M_lower"]),
            tol,
        );
        forward_kinematics(&model, &mut data, &q);
        for (i, (p, want)) in model
            .points
            .iter()
            .zip(s["points"].as_array().unwrap())
            .enumerate()
        {
            let x = point_position(&data, p.link, &p.position).0;
            assert_close(
                &format!("point {i} ({})", p.name),
                id,
                &x,
                &vec_of(want),
                tol,
            );
        }
        let com = center_of_mass(&model, &data).0;
        assert_close("centre of mass", id, &com, &vec_of(&s["com"]), tol);
    }
    assert!(
        with_force >= 5,
        "samples with external forces: {with_force}"
    );
}
