mod common;

use bvh_anim::ChannelType;
use common::*;
use motus_model::dynamics::{forward_kinematics, point_position};
use motus_model::{Data, JointKind, Model};
use motus_report::{write_bvh, write_opensim_mot, ResultFile};
use std::collections::HashMap;
use std::fs;

#[test]
fn opensim_mot_has_the_storage_header_and_degrees() {
    let (result, model) = two_link_result(11);
    let dir = temp_dir("mot");
    let path = dir.join("motion.mot");
    write_opensim_mot(&result, &model, &path).unwrap();
    let text = fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[..6],
        [
            "two_link_arm",
            "version=1",
            "nRows=11",
            "nColumns=3",
            "inDegrees=yes",
            "endheader"
        ]
    );
    assert_eq!(lines[6], "time\tshoulder\telbow");
    assert_eq!(lines.len(), 7 + 11);
    let row: Vec<f64> = lines[7].split('\t').map(|v| v.parse().unwrap()).collect();
    assert_eq!(row, vec![0.0, 0.0, -2.0f64.to_degrees()]);
    assert!((row[2] + 114.59155902616465).abs() < 1e-12);
    for (i, line) in lines[7..].iter().enumerate() {
        let row: Vec<f64> = line.split('\t').map(|v| v.parse().unwrap()).collect();
        assert_eq!(row.len(), 3);
        assert_eq!(row[0], result.trajectory.time[i]);
        assert!((row[1] - result.trajectory.q[i][0].to_degrees()).abs() < 1e-12);
    }
}

#[test]
fn opensim_mot_keeps_prismatic_joints_in_metres() {
    let (result, model) = tree3d_result(6);
    let path = temp_dir("mot3d").join("m.mot");
    write_opensim_mot(&result, &model, &path).unwrap();
    let text = fs::read_to_string(&path).unwrap();
    let last: Vec<f64> = text
        .lines()
        .last()
        .unwrap()
        .split('\t')
        .map(|v| v.parse().unwrap())
        .collect();
    let q = &result.trajectory.q[5];
    assert_eq!(last.len(), 1 + model.dof());
    assert_eq!(last[1], q[0], "prismatic lift is in m");
    assert!(
        (last[2] - q[1].to_degrees()).abs() < 1e-12,
        "revolute waist is in degrees"
    );
    assert!(text.contains("nColumns=8\n"));
}

// ---- BVH: an independent BVH forward kinematics on the file parsed by bvh_anim ----

type V = [f64; 3];
type M = [[f64; 3]; 3];

fn mat_mul(a: &M, b: &M) -> M {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

fn mat_vec(a: &M, v: V) -> V {
    [0, 1, 2].map(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
}

/// Rotation about a coordinate axis by `deg` degrees.
fn axis_rotation(axis: usize, deg: f64) -> M {
    let (s, c) = deg.to_radians().sin_cos();
    match axis {
        0 => [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]],
        1 => [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]],
        _ => [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
    }
}

/// BVH (Y-up) -> motus world (Z-up), as documented: (X, Y, Z) = (x, z, -y).
fn from_bvh(v: V) -> V {
    [v[0], -v[2], v[1]]
}

fn to_bvh(v: V) -> V {
    [v[0], v[2], -v[1]]
}

struct BvhPose {
    /// Head position (motus world) and world rotation (BVH axes) per BVH joint name.
    joints: HashMap<String, (V, M)>,
    /// End site positions (motus world) by the name of the joint holding them.
    end_sites: HashMap<String, V>,
    /// Local rotation (BVH axes) per joint name.
    local: HashMap<String, M>,
    /// Position channel values (BVH axes) per joint name.
    translation: HashMap<String, V>,
}

/// Standard BVH forward kinematics: local = Translate(OFFSET + position channels) then
/// the rotation channels in the listed order.
fn bvh_fk(bvh: &bvh_anim::Bvh, frame: &bvh_anim::Frame) -> BvhPose {
    let mut pose = BvhPose {
        joints: HashMap::new(),
        end_sites: HashMap::new(),
        local: HashMap::new(),
        translation: HashMap::new(),
    };
    let mut by_index: HashMap<usize, (V, M)> = HashMap::new();
    for joint in bvh.joints() {
        let d = joint.data();
        let name = d.name().to_string();
        let o = d.offset();
        let mut t = [o.x as f64, o.y as f64, o.z as f64];
        let mut pos_ch = [0.0; 3];
        let mut rot = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        for ch in d.channels() {
            let v = *frame.get(ch).unwrap() as f64;
            match ch.channel_type() {
                ChannelType::PositionX => pos_ch[0] += v,
                ChannelType::PositionY => pos_ch[1] += v,
                ChannelType::PositionZ => pos_ch[2] += v,
                ChannelType::RotationX => rot = mat_mul(&rot, &axis_rotation(0, v)),
                ChannelType::RotationY => rot = mat_mul(&rot, &axis_rotation(1, v)),
                ChannelType::RotationZ => rot = mat_mul(&rot, &axis_rotation(2, v)),
            }
        }
        for a in 0..3 {
            t[a] += pos_ch[a];
        }
        let (head, world) = match d.parent_index() {
            None => (t, rot),
            Some(p) => {
                let (ph, pr) = by_index[&p];
                let h = mat_vec(&pr, t);
                (
                    [ph[0] + h[0], ph[1] + h[1], ph[2] + h[2]],
                    mat_mul(&pr, &rot),
                )
            }
        };
        by_index.insert(d.index(), (head, world));
        if let Some(e) = d.end_site() {
            let v = mat_vec(&world, [e.x as f64, e.y as f64, e.z as f64]);
            pose.end_sites.insert(
                name.clone(),
                from_bvh([head[0] + v[0], head[1] + v[1], head[2] + v[2]]),
            );
        }
        pose.local.insert(name.clone(), rot);
        pose.translation.insert(name.clone(), pos_ch);
        pose.joints.insert(name, (from_bvh(head), world));
    }
    pose
}

fn dist(a: V, b: V) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Checks every BVH node against motus FK at joint positions `q` (model order) and
/// recovers q from the channels; returns the largest position error, m.
fn check_frame(model: &Model, pose: &BvhPose, q: &[f64]) -> f64 {
    let mut data = Data::<f64>::new(model);
    forward_kinematics(model, &mut data, q);
    let origin = |k: Option<usize>| k.map_or([0.0; 3], |k| data.world_translation[k].0);
    let mut rest = Data::<f64>::new(model);
    forward_kinematics(model, &mut rest, &vec![0.0; model.dof()]);
    let mut worst: f64 = 0.0;
    let mut covered = vec![false; model.dof()];
    let mut check = |what: &str, bvh: V, motus: V| {
        let e = dist(bvh, motus);
        assert!(e < 1e-6, "{what}: BVH {bvh:?} vs motus {motus:?} ({e:e} m)");
        worst = worst.max(e);
    };
    for (k, joint) in model.joints.iter().enumerate() {
        // The BVH joint of DH joint k sits at its pivot, the origin of the parent frame.
        let (head, _) = pose.joints[&joint.name];
        check(
            &format!("head of {}", joint.name),
            head,
            origin(joint.parent),
        );
        if let Some(p) = joint.parent {
            covered[p] = true;
        }
        // Frames without child joints: the end site or the `<k>_end` joint.
        let holder = if joint.kind == JointKind::Prismatic {
            format!("{}_slide", joint.name)
        } else {
            joint.name.clone()
        };
        if let Some(&end) = pose.end_sites.get(&holder) {
            check(&format!("end site of {}", joint.name), end, origin(Some(k)));
            covered[k] = true;
        }
        if let Some(&(tip, _)) = pose.joints.get(&format!("{}_end", joint.name)) {
            check(&format!("{}_end", joint.name), tip, origin(Some(k)));
            covered[k] = true;
        }
        // Joint angles back from the channels: a rotation by q about the rest axis.
        let axis = to_bvh(match joint.parent {
            None => [0.0, 0.0, 1.0],
            Some(p) => {
                let r = rest.world_rotation[p].0;
                [r[0][2], r[1][2], r[2][2]]
            }
        });
        match joint.kind {
            JointKind::Revolute => {
                let l = pose.local[&joint.name];
                let s = 0.5
                    * ((l[2][1] - l[1][2]) * axis[0]
                        + (l[0][2] - l[2][0]) * axis[1]
                        + (l[1][0] - l[0][1]) * axis[2]);
                let c = 0.5 * (l[0][0] + l[1][1] + l[2][2] - 1.0);
                let angle = s.atan2(c);
                let diff = (angle - q[k] + std::f64::consts::PI)
                    .rem_euclid(2.0 * std::f64::consts::PI)
                    - std::f64::consts::PI;
                assert!(
                    diff.abs() < 1e-5,
                    "{}: angle from BVH {angle} vs q {}",
                    joint.name,
                    q[k]
                );
            }
            JointKind::Prismatic => {
                let t = pose.translation[&holder];
                let slide = t[0] * axis[0] + t[1] * axis[1] + t[2] * axis[2];
                assert!(
                    (slide - q[k]).abs() < 1e-6,
                    "{}: slide from BVH {slide} vs q {}",
                    joint.name,
                    q[k]
                );
            }
        }
    }
    for (p, point) in model.points.iter().enumerate() {
        if point.position == [0.0; 3] {
            covered[point.link] = true;
        }
        let (head, _) = pose.joints[&point.name];
        check(
            &format!("point {}", point.name),
            head,
            point_position(&data, model.points[p].link, &point.position).re(),
        );
    }
    assert!(
        covered.iter().all(|&c| c),
        "some frame origin has no BVH node: {covered:?}"
    );
    worst
}

fn model_order_q(result: &ResultFile, model: &Model, row: &[f64]) -> Vec<f64> {
    model
        .joints
        .iter()
        .map(|j| {
            row[result
                .trajectory
                .joint_names
                .iter()
                .position(|n| *n == j.name)
                .unwrap()]
        })
        .collect()
}

fn check_bvh(result: &ResultFile, model: &Model, fps: f64, name: &str) -> bvh_anim::Bvh {
    let path = temp_dir(name).join("motion.bvh");
    write_bvh(result, model, &path, fps).unwrap();
    let bytes = fs::read(&path).unwrap();
    let bvh = bvh_anim::from_bytes(&bytes).unwrap();
    let traj = &result.trajectory;
    let (t0, t1) = (traj.time[0], *traj.time.last().unwrap());
    let frames = bvh.num_frames();
    let expected_frames = ((t1 - t0) * fps - 1e-9).ceil() as usize + 1;
    assert_eq!(frames, expected_frames);
    let dt = bvh.frame_time().as_secs_f64();
    assert!(
        (dt * (frames - 1) as f64 - (t1 - t0)).abs() < 1e-6,
        "frame time {dt}"
    );
    assert!(dt <= 1.0 / fps + 1e-9);
    let mut worst: f64 = 0.0;
    for (f, frame) in bvh.frames().enumerate() {
        let t = if f + 1 == frames {
            t1
        } else {
            t0 + f as f64 * (t1 - t0) / (frames - 1) as f64
        };
        let q = model_order_q(result, model, &traj.q_at(t));
        worst = worst.max(check_frame(model, &bvh_fk(&bvh, frame), &q));
    }
    assert!(worst < 1e-6);
    eprintln!("{name}: {frames} frames, largest BVH position error {worst:.2e} m");
    bvh
}

#[test]
fn bvh_reproduces_the_two_link_arm() {
    let (result, model) = two_link_result(41);
    // 0.4 s at 100 fps: one frame per sample, first and last frames at the end postures.
    let bvh = check_bvh(&result, &model, 100.0, "bvh2");
    assert_eq!(bvh.num_frames(), 41);
    let names: Vec<String> = bvh.joints().map(|j| j.data().name().to_string()).collect();
    assert_eq!(names, ["base", "shoulder", "elbow", "hand"]);
    // The last frame holds the final posture: the hand at the final position.
    let last = bvh.frames().last().unwrap();
    let pose = bvh_fk(&bvh, last);
    let q = &result.trajectory.q[40];
    let hand = [
        0.4 * q[0].cos() + 0.4 * (q[0] + q[1]).cos(),
        0.4 * q[0].sin() + 0.4 * (q[0] + q[1]).sin(),
        0.0,
    ];
    assert!(dist(pose.joints["hand"].0, hand) < 1e-6);
}

#[test]
fn bvh_reproduces_a_3d_tree_with_a_prismatic_joint() {
    let (result, model) = tree3d_result(21);
    check_bvh(&result, &model, 20.0, "bvh3d");
    // A frame rate that does not divide the duration: frames between samples follow the
    // Hermite interpolation of the samples.
    let bvh = check_bvh(&result, &model, 33.0, "bvh3d-33");
    assert_eq!(bvh.num_frames(), 34);
    let names: Vec<String> = bvh.joints().map(|j| j.data().name().to_string()).collect();
    for expected in [
        "lift",
        "lift_slide",
        "waist",
        "r_shoulder",
        "r_wrist",
        "r_hand",
        "sternum",
        "l_elbow",
        "l_hand",
        "l_thumb",
    ] {
        assert!(
            names.iter().any(|n| n == expected),
            "{expected} missing from {names:?}"
        );
    }
}

#[test]
fn bvh_of_a_long_chain_stays_exact() {
    let (spec, model) = chain(30);
    let n = model.dof();
    let start: Vec<f64> = (0..n).map(|j| 0.4 * (j as f64 * 0.7).sin()).collect();
    let end: Vec<f64> = (0..n).map(|j| -0.5 * (j as f64 * 0.3).cos()).collect();
    let result = result_for(&spec, motion(&model, &start, &end, 0.5, 11), "chain");
    check_bvh(&result, &model, 20.0, "bvh-chain");
}

#[test]
fn bvh_rejects_bad_input_with_the_file_named() {
    let (mut result, model) = two_link_result(5);
    let path = temp_dir("bvh-bad").join("x.bvh");
    let err = write_bvh(&result, &model, &path, 0.0)
        .unwrap_err()
        .to_string();
    assert!(err.contains("x.bvh") && err.contains("frame rate"), "{err}");
    result.trajectory.q[2][1] = f64::NAN;
    let err = write_bvh(&result, &model, &path, 30.0)
        .unwrap_err()
        .to_string();
    assert!(err.contains("x.bvh") && err.contains("elbow"), "{err}");
    assert!(!path.exists());
    let (other, _) = tree3d_result(3);
    let err = write_bvh(&other, &model, &path, 30.0)
        .unwrap_err()
        .to_string();
    assert!(err.contains("shoulder"), "{err}");
}

#[test]
fn exports_are_deterministic() {
    let (result, model) = tree3d_result(9);
    let dir = temp_dir("det-export");
    for name in ["a", "b"] {
        write_bvh(&result, &model, dir.join(format!("{name}.bvh")), 24.0).unwrap();
        write_opensim_mot(&result, &model, dir.join(format!("{name}.mot"))).unwrap();
    }
    assert_eq!(
        fs::read(dir.join("a.bvh")).unwrap(),
        fs::read(dir.join("b.bvh")).unwrap()
    );
    assert_eq!(
        fs::read(dir.join("a.mot")).unwrap(),
        fs::read(dir.join("b.mot")).unwrap()
    );
}
