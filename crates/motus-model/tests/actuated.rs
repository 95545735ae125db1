//! `actuated` in the model format: its default, the rules for unactuated joints (no
//! torque limits, no stiffness), the helpers on `Model` and the round trip through
//! `model_to_spec`.

use motus_model::file::{build_model, model_to_spec, parse_model_spec, scale_model, ModelError};
use motus_model::Model;

/// A two-joint arm whose first joint's extra keys are `first`.
fn arm(first: &str) -> String {
    format!(
        r#"
name = "arm"
reference_stature = 1.8
reference_mass = 80.0
[[joints]]
name = "slider"
type = "prismatic"
{first}
[[joints]]
name = "shoulder"
type = "revolute"
parent = "slider"
a = 0.4
torque_limits = [-10.0, 10.0]
stiffness = 2.0
link = {{ mass = 0.5, com = [-0.2, 0.0, 0.0], inertia = [0.001, 0.1, 0.1, 0.0, 0.0, 0.0] }}
"#
    )
}

fn build(text: &str) -> Result<Model, ModelError> {
    let spec = parse_model_spec(text, false, "arm.toml")?;
    build_model(&spec, "arm.toml")
}

fn invalid(text: &str) -> (String, String) {
    match build(text) {
        Err(ModelError::Invalid { file, key, message }) => {
            assert_eq!(file, "arm.toml");
            (key, message)
        }
        other => panic!("expected a validation error, got {other:?}"),
    }
}

#[test]
fn joints_are_actuated_unless_the_file_says_otherwise() {
    let m = build(&arm("")).unwrap();
    assert!(m.joints.iter().all(|j| j.actuated));
    assert!(m.is_fully_actuated());
    assert_eq!(m.actuated_joints(), vec![0, 1]);
    assert!(m.unactuated_joints().is_empty());

    let m = build(&arm(
        "actuated = false\nlimits = [-1.0, 1.0]\nvelocity_limit = 2.0",
    ))
    .unwrap();
    assert!(!m.joints[0].actuated && m.joints[1].actuated);
    assert!(!m.is_fully_actuated());
    assert_eq!(m.actuated_joints(), vec![1]);
    assert_eq!(m.unactuated_joints(), vec![0]);
    // No torque to limit: the limits are infinite, and position and velocity limits stay.
    let j = &m.joints[0];
    assert!(j.tau_lower == f64::NEG_INFINITY && j.tau_upper == f64::INFINITY);
    assert_eq!((j.q_lower, j.q_upper, j.velocity_limit), (-1.0, 1.0, 2.0));

    // An explicit `actuated = true` is the default.
    assert_eq!(
        build(&arm("actuated = true")).unwrap(),
        build(&arm("")).unwrap()
    );
}

#[test]
fn an_unactuated_joint_has_no_torque_limits() {
    let (key, message) = invalid(&arm("actuated = false\ntorque_limits = [-5.0, 5.0]"));
    assert_eq!(key, "joints[0] (slider).torque_limits");
    assert!(
        message.contains("[-5, 5]") && message.contains("unactuated joint (`actuated = false`)"),
        "{message}"
    );
    // The full message names file, joint and key.
    let text = build(&arm("actuated = false\ntorque_limits = [-5.0, 5.0]"))
        .unwrap_err()
        .to_string();
    assert!(
        text.starts_with("arm.toml: `joints[0] (slider).torque_limits`: "),
        "{text}"
    );
}

#[test]
fn an_unactuated_joint_has_no_stiffness() {
    let (key, message) = invalid(&arm("actuated = false\nstiffness = 3.0"));
    assert_eq!(key, "joints[0] (slider).stiffness");
    assert!(
        message.contains("must be 0") && message.contains("got 3"),
        "{message}"
    );
    // A zero stiffness, written out, is allowed, and so is a natural posture.
    let m = build(&arm("actuated = false\nstiffness = 0.0\nq_natural = 0.1")).unwrap();
    assert_eq!(m.joints[0].stiffness, 0.0);
    // The older checks still come first: a negative stiffness is reported as such.
    let (key, message) = invalid(&arm("actuated = false\nstiffness = -1.0"));
    assert_eq!(key, "joints[0] (slider).stiffness");
    assert!(message.contains(">= 0"), "{message}");
}

#[test]
fn actuated_must_be_a_boolean() {
    let err = build(&arm("actuated = \"no\"")).unwrap_err();
    assert!(
        matches!(&err, ModelError::Syntax { file, message } if file == "arm.toml" && message.contains("expected a boolean")),
        "{err}"
    );
}

#[test]
fn model_to_spec_round_trips_actuated() {
    let m = build(&arm("actuated = false\nlimits = [-1.0, 1.0]")).unwrap();
    let spec = model_to_spec(&m);
    assert!(!spec.joints[0].actuated && spec.joints[1].actuated);
    assert_eq!(spec.joints[0].torque_limits, None);
    assert_eq!(build_model(&spec, "round trip").unwrap(), m);
    // Through JSON, as result files carry the model: `actuated` is written only when false.
    let json = serde_json::to_string(&spec).unwrap();
    assert_eq!(json.matches("\"actuated\"").count(), 1, "{json}");
    let back: motus_model::file::ModelSpec = serde_json::from_str(&json).unwrap();
    assert_eq!(build_model(&back, "json").unwrap(), m);
}

#[test]
fn scaling_keeps_an_unactuated_joint_unactuated_and_without_torque() {
    let spec = parse_model_spec(
        &arm("actuated = false\nlimits = [-1.0, 1.0]"),
        false,
        "arm.toml",
    )
    .unwrap();
    let scaled = scale_model(&spec, 1.62, 60.0, "arm.toml").unwrap();
    let m = build_model(&scaled, "arm.toml").unwrap();
    assert!(!m.joints[0].actuated);
    assert_eq!(m.joints[0].tau_upper, f64::INFINITY);
    assert_eq!(m.joints[0].stiffness, 0.0);
    // Prismatic limits scale with the stature (0.9 here); the actuated joint's stiffness
    // and torque limits as before.
    assert!((m.joints[0].q_upper - 0.9).abs() < 1e-12);
    let (r, s) = (60.0 / 80.0, 1.62 / 1.8);
    assert!((m.joints[1].tau_upper - 10.0 * r * s).abs() < 1e-12);
    assert!((m.joints[1].stiffness - 2.0 * r * s * s).abs() < 1e-12);
}
