//! Shared fixtures: models and made-up motions.
#![allow(dead_code)]

use motus_model::builtin::builtin_spec;
use motus_model::file::{build_model, parse_model_spec, ModelSpec};
use motus_model::Model;
use motus_report::{ObjectiveTermValue, ResultFile, Trajectory};
use std::path::PathBuf;

/// A fresh empty directory under Cargo's temporary directory for integration tests
/// (`target/tmp`), kept after the test so that its files can be looked at.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("motus-report-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A 3-D tree: a torso on a vertical slide, two arms branching off it (DH alpha,
/// theta0 and d0 all non-zero somewhere), points of interest on several links.
pub const ARM3D: &str = r#"
name = "tree3d"
gravity = [0.0, 0.0, -9.81]

[[joints]]
name = "lift"
type = "prismatic"
theta0 = 0.3
d0 = 0.1
alpha = -1.5707963267948966
limits = [-0.2, 0.4]
link = { mass = 1.0, inertia = [0.01, 0.01, 0.01, 0.0, 0.0, 0.0] }

[[joints]]
name = "waist"
type = "revolute"
parent = "lift"
a = 0.05
alpha = 1.5707963267948966
d0 = 0.02
limits = [-1.0, 1.0]
torque_limits = [-50.0, 50.0]
link = { mass = 1.0, inertia = [0.01, 0.01, 0.01, 0.0, 0.0, 0.0] }

[[joints]]
name = "r_shoulder"
type = "revolute"
parent = "waist"
theta0 = 0.4
d0 = 0.35
a = 0.08
alpha = 1.2
link = { mass = 1.0, inertia = [0.01, 0.01, 0.01, 0.0, 0.0, 0.0] }

[[joints]]
name = "r_elbow"
type = "revolute"
parent = "r_shoulder"
a = 0.3
alpha = -0.7
link = { mass = 1.0, inertia = [0.01, 0.01, 0.01, 0.0, 0.0, 0.0] }

[[joints]]
name = "r_wrist"
type = "revolute"
parent = "r_elbow"
a = 0.25
d0 = 0.03
alpha = 1.5707963267948966
link = { mass = 1.0, inertia = [0.01, 0.01, 0.01, 0.0, 0.0, 0.0] }

[[joints]]
name = "l_shoulder"
type = "revolute"
parent = "waist"
theta0 = -0.5
d0 = 0.33
a = -0.09
alpha = -1.1
link = { mass = 1.0, inertia = [0.01, 0.01, 0.01, 0.0, 0.0, 0.0] }

[[joints]]
name = "l_elbow"
type = "revolute"
parent = "l_shoulder"
a = 0.28
theta0 = 0.2
link = { mass = 1.0, inertia = [0.01, 0.01, 0.01, 0.0, 0.0, 0.0] }

[[points]]
name = "r_hand"
link = "r_wrist"
position = [0.05, 0.01, -0.02]

[[points]]
name = "l_hand"
link = "l_elbow"
position = [0.0, 0.0, 0.0]

[[points]]
name = "sternum"
link = "waist"
position = [0.0, 0.1, 0.05]

[[points]]
name = "l_thumb"
link = "l_elbow"
position = [0.03, 0.02, 0.0]
"#;

pub fn spec_from_toml(text: &str) -> ModelSpec {
    parse_model_spec(text, false, "test model").unwrap()
}

pub fn model_of(spec: &ModelSpec) -> Model {
    build_model(spec, "test model").unwrap()
}

pub fn two_link() -> (ModelSpec, Model) {
    let (spec, _) = builtin_spec("two_link_arm").unwrap();
    let model = model_of(&spec);
    (spec, model)
}

pub fn tree3d() -> (ModelSpec, Model) {
    let spec = spec_from_toml(ARM3D);
    let model = model_of(&spec);
    (spec, model)
}

/// A chain of `n` revolute joints twisting in 3-D (like a 30-DOF body).
pub fn chain(n: usize) -> (ModelSpec, Model) {
    let mut text = String::from("name = \"chain\"\n");
    for i in 0..n {
        let parent = if i == 0 {
            "base".to_string()
        } else {
            format!("j{:02}", i - 1)
        };
        let alpha = if i % 2 == 0 {
            std::f64::consts::FRAC_PI_2
        } else {
            -std::f64::consts::FRAC_PI_2
        };
        text += &format!(
            "[[joints]]\nname = \"j{i:02}\"\ntype = \"revolute\"\nparent = \"{parent}\"\na = 0.05\nd0 = 0.02\nalpha = {alpha}\nlimits = [-1.2, 1.2]\ntorque_limits = [-20.0, 20.0]\nvelocity_limit = 4.0\nlink = {{ mass = 1.0, inertia = [0.01, 0.01, 0.01, 0.0, 0.0, 0.0] }}\n"
        );
    }
    text += &format!(
        "[[points]]\nname = \"tip\"\nlink = \"j{:02}\"\nposition = [0.02, 0.0, 0.0]\n",
        n - 1
    );
    let spec = spec_from_toml(&text);
    let model = model_of(&spec);
    (spec, model)
}

/// A smooth made-up motion over [0, t_final] with `samples` samples: joint j goes from
/// `start[j]` to `end[j]` along a cosine ramp plus a sine wiggle; qd and qdd are the
/// exact derivatives; tau is made up.
pub fn motion(
    model: &Model,
    start: &[f64],
    end: &[f64],
    t_final: f64,
    samples: usize,
) -> Trajectory {
    let n = model.dof();
    let pi = std::f64::consts::PI;
    let mut traj = Trajectory {
        joint_names: model.joints.iter().map(|j| j.name.clone()).collect(),
        ..Default::default()
    };
    for i in 0..samples {
        let t = t_final * i as f64 / (samples - 1) as f64;
        let s = t / t_final;
        let w = pi / t_final;
        let (mut q, mut qd, mut qdd, mut tau) = (vec![], vec![], vec![], vec![]);
        for j in 0..n {
            let d = end[j] - start[j];
            let b = 0.2 * (j as f64 + 1.0).sqrt();
            q.push(start[j] + 0.5 * d * (1.0 - (pi * s).cos()) + b * (2.0 * pi * s).sin() * 0.3);
            qd.push(0.5 * d * w * (pi * s).sin() + b * 0.3 * 2.0 * w * (2.0 * pi * s).cos());
            qdd.push(
                0.5 * d * w * w * (pi * s).cos() - b * 0.3 * 4.0 * w * w * (2.0 * pi * s).sin(),
            );
            tau.push(10.0 * (pi * s + j as f64).cos() * if j % 2 == 0 { 1.0 } else { -0.8 });
        }
        traj.time.push(t);
        traj.q.push(q);
        traj.qd.push(qd);
        traj.qdd.push(qdd);
        traj.tau.push(tau);
    }
    traj
}

pub fn result_for(spec: &ModelSpec, traj: Trajectory, task: &str) -> ResultFile {
    let t_final = traj.time.last().copied().unwrap_or(0.0);
    ResultFile {
        status: "solved".into(),
        message: "Optimal solution found.".into(),
        formulation: "differential_inclusion".into(),
        discretization: "central_difference".into(),
        intervals: traj.len().saturating_sub(1),
        control_points: None,
        final_time: t_final,
        objective: t_final,
        iterations: 15,
        solve_seconds: 0.0123,
        stages: vec![],
        variables: 2 * traj.len() + 7,
        constraints: 2 * traj.len() + 6,
        jacobian_nonzeros: 14 * traj.len() + 22,
        jacobian_dense_nonzeros: (2 * traj.len() + 7) * (2 * traj.len() + 6),
        constraint_violation: 3.5e-11,
        objective_terms: vec![ObjectiveTermValue {
            name: "time".into(),
            weight: 1.0,
            value: t_final,
        }],
        task: task.into(),
        trajectory_csv_checksum: None,
        model: spec.clone(),
        trajectory: traj,
        ergonomics: None,
        accuracy: None,
        multipliers: None,
    }
}

/// The two-link arm moving from (0, -2) to (1, -1) in 0.4 s (Case 1 of the paper).
pub fn two_link_result(samples: usize) -> (ResultFile, Model) {
    let (spec, model) = two_link();
    let traj = motion(&model, &[0.0, -2.0], &[1.0, -1.0], 0.4, samples);
    (result_for(&spec, traj, "examples/arm/case1.toml"), model)
}

pub fn tree3d_result(samples: usize) -> (ResultFile, Model) {
    let (spec, model) = tree3d();
    let n = model.dof();
    let start: Vec<f64> = (0..n)
        .map(|j| if j == 0 { 0.0 } else { 0.3 * (j as f64).sin() })
        .collect();
    let end: Vec<f64> = (0..n)
        .map(|j| if j == 0 { 0.25 } else { -0.9 + 0.4 * j as f64 })
        .collect();
    let traj = motion(&model, &start, &end, 1.0, samples);
    (result_for(&spec, traj, "reach3d"), model)
}

/// Decodes a PNG: (width, height, RGB(A) bytes, bytes per pixel).
pub fn decode_png(bytes: &[u8]) -> (u32, u32, Vec<u8>, usize) {
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    let bpp = info.color_type.samples() * (info.bit_depth as usize).div_ceil(8);
    (info.width, info.height, buf, bpp)
}

/// Number of distinct pixel colours.
pub fn distinct_colours(pixels: &[u8], bpp: usize) -> usize {
    let mut set = std::collections::HashSet::new();
    for px in pixels.chunks(bpp) {
        set.insert(px.to_vec());
    }
    set.len()
}

/// motus-ocp's tests/data/block_swing.toml solved with its own method (a block on the
/// ground on four corners, one contact, swinging its arm), as a result file.
pub fn solved_block() -> (ResultFile, Model) {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../motus-ocp/tests/data/block_swing.toml");
    let t = motus_ocp::load_task(&path, &Default::default()).unwrap();
    let (o, _) = motus_ocp::solve_task(
        &t,
        &motus_solve::AutoSolver,
        &motus_solve::SolverOptions::default(),
        None,
        &mut |_| {},
    )
    .unwrap();
    assert!(o.solution.status.is_success());
    let model = (*t.problem.model).clone();
    (motus_report::result_file("block_swing.toml", &t, &o), model)
}
