//! The OpenSim coordinate mappings of the whole-body models (`models/*.opensim.toml`):
//! validation, coverage of the OpenCap coordinates, and the exact entries checked against
//! OpenSim's own kinematics conventions (body-fixed rotations about OpenSim's axes, y up),
//! written out here independently of motus.

use motus_model::dynamics::{forward_kinematics, point_position};
use motus_model::mapping::{parse_opensim_mapping, CONVENTION};
use motus_model::{builtin, builtin_opensim_mapping, resolve_model, Data, Model, ModelError};
use std::f64::consts::FRAC_PI_2;

/// The 33 coordinates of the OpenCap full-body model (LaiUhlrich2022).
const OPENCAP: [&str; 33] = [
    "pelvis_tilt",
    "pelvis_list",
    "pelvis_rotation",
    "pelvis_tx",
    "pelvis_ty",
    "pelvis_tz",
    "hip_flexion_r",
    "hip_adduction_r",
    "hip_rotation_r",
    "knee_angle_r",
    "ankle_angle_r",
    "subtalar_angle_r",
    "mtp_angle_r",
    "hip_flexion_l",
    "hip_adduction_l",
    "hip_rotation_l",
    "knee_angle_l",
    "ankle_angle_l",
    "subtalar_angle_l",
    "mtp_angle_l",
    "lumbar_extension",
    "lumbar_bending",
    "lumbar_rotation",
    "arm_flex_r",
    "arm_add_r",
    "arm_rot_r",
    "elbow_flex_r",
    "pro_sup_r",
    "arm_flex_l",
    "arm_add_l",
    "arm_rot_l",
    "elbow_flex_l",
    "pro_sup_l",
];

const MODELS: [(&str, &str, f64); 2] = [
    (
        "whole_body",
        include_str!("../../../models/whole_body.opensim.toml"),
        1.741,
    ),
    (
        "whole_body_female",
        include_str!("../../../models/whole_body_female.opensim.toml"),
        1.735,
    ),
];

type M3 = [[f64; 3]; 3];

fn mul(a: &M3, b: &M3) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}
fn apply(a: &M3, v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| (0..3).map(|k| a[i][k] * v[k]).sum())
}
/// Rotation by `t` about unit axis `u` (Rodrigues).
fn rot(u: [f64; 3], t: f64) -> M3 {
    let (s, c) = t.sin_cos();
    let [x, y, z] = u;
    [
        [
            c + x * x * (1.0 - c),
            x * y * (1.0 - c) - z * s,
            x * z * (1.0 - c) + y * s,
        ],
        [
            y * x * (1.0 - c) + z * s,
            c + y * y * (1.0 - c),
            y * z * (1.0 - c) - x * s,
        ],
        [
            z * x * (1.0 - c) - y * s,
            z * y * (1.0 - c) + x * s,
            c + z * z * (1.0 - c),
        ],
    ]
}
const OX: [f64; 3] = [1.0, 0.0, 0.0];
const OY: [f64; 3] = [0.0, 1.0, 0.0];
const OZ: [f64; 3] = [0.0, 0.0, 1.0];
fn neg(v: [f64; 3]) -> [f64; 3] {
    [-v[0], -v[1], -v[2]]
}
/// OpenSim ground (y up, z right) to motus world (z up, y left).
fn to_motus_axes(v: [f64; 3]) -> [f64; 3] {
    [v[0], -v[2], v[1]]
}
fn unit(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    [d[0] / n, d[1] / n, d[2] / n]
}

/// Exact up to the rounding of the model file's numbers (12 decimals).
fn assert_close(what: &str, got: [f64; 3], want: [f64; 3]) {
    assert_close_to(what, got, want, 1e-10);
}

fn assert_close_to(what: &str, got: [f64; 3], want: [f64; 3], tol: f64) {
    for (g, w) in got.iter().zip(want) {
        assert!(
            (g - w).abs() < tol,
            "{what}: motus {got:?}, OpenSim {want:?}"
        );
    }
}

/// Deterministic pseudo-random numbers in [lo, hi) (SplitMix64).
struct Rng(u64);
impl Rng {
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        lo + (hi - lo) * (((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64)
    }
}

#[test]
fn every_opencap_coordinate_is_mapped_once_to_an_existing_joint() {
    for (name, _, _) in MODELS {
        let m = builtin(name).unwrap();
        let map = builtin_opensim_mapping(&m, 1.0)
            .expect("a shipped mapping")
            .unwrap();
        assert_eq!(map.model, name);
        assert_eq!(map.opensim_model, "LaiUhlrich2022");
        let mut names = map.opensim_names();
        names.sort_unstable();
        let mut want = OPENCAP.to_vec();
        want.sort_unstable();
        assert_eq!(names, want, "{name}");
        let mut joints: Vec<usize> = map.coordinates.iter().map(|c| c.joint).collect();
        joints.sort_unstable();
        joints.dedup();
        assert_eq!(joints.len(), 33, "{name}: one motus joint per coordinate");
        let entry = |os: &str| {
            let c = map.coordinates.iter().find(|c| c.opensim == os).unwrap();
            (m.joints[c.joint].name.as_str(), c.sign, c.offset)
        };
        // The senses read off OpenSim's joint axes (see the file's header).
        assert_eq!(entry("knee_angle_r"), ("r_knee_flexion", 1.0, 0.0));
        assert_eq!(entry("ankle_angle_l"), ("l_ankle_dorsiflexion", 1.0, 0.0));
        assert_eq!(
            entry("subtalar_angle_r"),
            ("r_subtalar_inversion", 1.0, 0.0)
        );
        assert_eq!(entry("mtp_angle_l"), ("l_mtp_flexion", 1.0, 0.0));
        assert_eq!(entry("lumbar_extension"), ("lumbar_extension", 1.0, 0.0));
        assert_eq!(entry("arm_add_l"), ("l_shoulder_abduction", -1.0, 0.0));
        assert_eq!(entry("pro_sup_r"), ("r_forearm_pronation", 1.0, -FRAC_PI_2));
        assert_eq!(entry("pelvis_tz").0, "pelvis_y");
        assert_eq!(entry("pelvis_tz").1, -1.0);
        // Unmapped motus joints (OpenSim's rigid torso, welded hands) stay at 0.
        let q = map.to_motus(&m, &vec![0.3; 33]);
        for j in [
            "thoracic_flexion",
            "neck_flexion",
            "r_wrist_flexion",
            "l_clavicle_retraction",
        ] {
            assert_eq!(q[m.joint_index(j).unwrap()], 0.0, "{name}: {j}");
        }
        // A model without a shipped mapping has none.
        assert!(builtin_opensim_mapping(&builtin("upper_body").unwrap(), 1.0).is_none());
    }
}

/// One random frame of OpenSim coordinates (pelvis, hips, lumbar, shoulders; the oblique
/// joints at 0, pro_sup at neutral).
fn random_frame(rng: &mut Rng, names: &[&str]) -> Vec<f64> {
    names
        .iter()
        .map(|n| match *n {
            "pelvis_tilt" | "pelvis_list" => rng.range(-0.5, 0.5),
            "pelvis_rotation" => rng.range(-1.5, 1.5),
            "pelvis_tx" | "pelvis_tz" => rng.range(-2.0, 2.0),
            "pelvis_ty" => rng.range(0.6, 1.2),
            n if ["hip_", "lumbar_", "arm_"].iter().any(|p| n.starts_with(p)) => {
                rng.range(-0.6, 0.6)
            }
            n if n.starts_with("pro_sup") => FRAC_PI_2,
            _ => 0.0,
        })
        .collect()
}

/// The exact entries against OpenSim's kinematics: ground -> pelvis is the translation
/// (tx, ty, tz) then body-fixed rotations about z (tilt), x (list), y (rotation); the
/// hips, back and shoulders are body-fixed z, x, y rotations (the left side about -x and
/// -y for adduction and rotation). The generic LaiUhlrich2022 hip joint centre is at
/// (-0.056276, -0.07849, +-0.07726) m from the pelvis origin (times the female factor).
fn check_against_opensim(m: &Model, map_text: &str, file: &str, scale: f64, hip_factor: f64) {
    let map = parse_opensim_mapping(map_text, file, m, scale).unwrap();
    let names = map.opensim_names();
    let mut rng = Rng(1234);
    let mut d = Data::<f64>::new(m);
    for _ in 0..25 {
        let v = random_frame(&mut rng, &names);
        let os = |n: &str| v[names.iter().position(|x| *x == n).unwrap()];
        let q = map.to_motus(m, &v);
        forward_kinematics(m, &mut d, &q);
        let pt = |n: &str| {
            let p = &m.points[m.point_index(n).unwrap()];
            point_position(&d, p.link, &p.position).0
        };
        let pelvis = mul(
            &mul(&rot(OZ, os("pelvis_tilt")), &rot(OX, os("pelvis_list"))),
            &rot(OY, os("pelvis_rotation")),
        );
        let origin = [os("pelvis_tx"), os("pelvis_ty"), os("pelvis_tz")];
        // The pelvis frame: motus pelvis axes x, y, z are OpenSim's pelvis x, y, z.
        let r5 = d.world_rotation[m.joint_index("pelvis_rotation").unwrap()].0;
        for c in 0..3 {
            let want = to_motus_axes(apply(&pelvis, [OX, OY, OZ][c]));
            assert_close("pelvis axes", std::array::from_fn(|r| r5[r][c]), want);
        }
        for (s, side) in [("r", 1.0), ("l", -1.0)] {
            let hip_local = [
                -0.056276 * hip_factor * scale,
                -0.07849 * hip_factor * scale,
                side * 0.07726 * hip_factor * scale,
            ];
            let hip = apply(&pelvis, hip_local);
            let hip = to_motus_axes([hip[0] + origin[0], hip[1] + origin[1], hip[2] + origin[2]]);
            assert_close(&format!("{s}_hip"), pt(&format!("{s}_hip")), hip);
            let (ax, ay) = if s == "r" {
                (OX, OY)
            } else {
                (neg(OX), neg(OY))
            };
            let femur = mul(
                &mul(
                    &mul(&pelvis, &rot(OZ, os(&format!("hip_flexion_{s}")))),
                    &rot(ax, os(&format!("hip_adduction_{s}"))),
                ),
                &rot(ay, os(&format!("hip_rotation_{s}"))),
            );
            assert_close(
                "thigh long axis",
                unit(pt(&format!("{s}_hip")), pt(&format!("{s}_knee"))),
                to_motus_axes(apply(&femur, neg(OY))),
            );
            assert_close(
                "foot long axis (knee and ankle at 0)",
                unit(pt(&format!("{s}_heel")), pt(&format!("{s}_toe_tip"))),
                to_motus_axes(apply(&femur, OX)),
            );
        }
        let torso = mul(
            &mul(
                &mul(&pelvis, &rot(OZ, os("lumbar_extension"))),
                &rot(OX, os("lumbar_bending")),
            ),
            &rot(OY, os("lumbar_rotation")),
        );
        assert_close(
            "trunk long axis",
            unit(pt("l5s1"), pt("head_top")),
            to_motus_axes(apply(&torso, OY)),
        );
        assert_close(
            "shoulder line",
            unit(pt("l_shoulder"), pt("r_shoulder")),
            to_motus_axes(apply(&torso, OZ)),
        );
        for s in ["r", "l"] {
            let (ax, ay) = if s == "r" {
                (OX, OY)
            } else {
                (neg(OX), neg(OY))
            };
            let humerus = mul(
                &mul(
                    &mul(&torso, &rot(OZ, os(&format!("arm_flex_{s}")))),
                    &rot(ax, os(&format!("arm_add_{s}"))),
                ),
                &rot(ay, os(&format!("arm_rot_{s}"))),
            );
            assert_close(
                "upper arm long axis (elbow straight)",
                unit(pt(&format!("{s}_elbow")), pt(&format!("{s}_wrist"))),
                to_motus_axes(apply(&humerus, neg(OY))),
            );
            let elbow_axis =
                d.world_rotation[m.joint_index(&format!("{s}_shoulder_rotation")).unwrap()].0;
            assert_close(
                "humerus medio-lateral axis (the motus elbow axis)",
                std::array::from_fn(|r| elbow_axis[r][2]),
                to_motus_axes(apply(&humerus, OZ)),
            );
        }
        // And back: the mapped coordinates are recovered.
        let back = map.to_opensim(m, &q);
        for (a, b) in back.iter().zip(&v) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }
}

#[test]
fn pelvis_hips_lumbar_and_shoulders_map_exactly() {
    for (name, text, stature) in MODELS {
        let m = builtin(name).unwrap();
        let hip_factor = if name == "whole_body" {
            1.0
        } else {
            stature / 1.741
        };
        check_against_opensim(&m, text, name, 1.0, hip_factor);
        // A scaled model with the mapping scaled to it.
        let s = 1.96 / stature;
        let scaled = resolve_model(name, Some((1.96, 78.2))).unwrap();
        check_against_opensim(&scaled, text, name, s, hip_factor);
    }
}

#[test]
fn oblique_joints_map_to_the_like_named_motion() {
    let m = builtin("whole_body").unwrap();
    let map = builtin_opensim_mapping(&m, 1.0).unwrap().unwrap();
    let names = map.opensim_names();
    let neutral: Vec<f64> = names
        .iter()
        .map(|n| match *n {
            "pelvis_ty" => 1.0026,
            n if n.starts_with("pro_sup") => FRAC_PI_2,
            _ => 0.0,
        })
        .collect();
    let mut d = Data::<f64>::new(&m);
    let at = |vals: &[f64], p: &str, d: &mut Data<f64>| {
        forward_kinematics(&m, d, &map.to_motus(&m, vals));
        let p = &m.points[m.point_index(p).unwrap()];
        point_position(d, p.link, &p.position).0
    };
    // The generic model's standing pelvis height puts the feet on the floor.
    assert!(at(&neutral, "r_heel", &mut d)[2].abs() < 1e-4);
    let set = |n: &str, v: f64| {
        let mut x = neutral.clone();
        x[names.iter().position(|k| *k == n).unwrap()] = v;
        x
    };
    let d0 = at(&neutral, "r_ankle", &mut d);
    // knee_angle > 0 is flexion: the ankle goes back; ankle_angle > 0 is dorsiflexion: the
    // toes go up; mtp_angle > 0 is flexion: the toe tip goes down; pro_sup = 0 is full
    // supination: the thumb side (forearm radial side) faces out.
    assert!(at(&set("knee_angle_r", 0.5), "r_ankle", &mut d)[0] < d0[0] - 0.1);
    let t0 = at(&neutral, "r_toe_tip", &mut d);
    assert!(at(&set("ankle_angle_r", 0.3), "r_toe_tip", &mut d)[2] > t0[2] + 0.03);
    assert!(at(&set("mtp_angle_l", 0.4), "l_toe_tip", &mut d)[2] < t0[2] - 0.01);
    let q = map.to_motus(&m, &set("pro_sup_r", 0.0));
    assert_eq!(q[m.joint_index("r_forearm_pronation").unwrap()], -FRAC_PI_2);
}

fn error(text: &str, m: &Model) -> ModelError {
    parse_opensim_mapping(text, "map.toml", m, 1.0).unwrap_err()
}

fn invalid(text: &str, m: &Model) -> (String, String) {
    match error(text, m) {
        ModelError::Invalid { file, key, message } => {
            assert_eq!(file, "map.toml");
            (key, message)
        }
        e => panic!("expected a validation error, got {e}"),
    }
}

#[test]
fn bad_mappings_are_rejected_naming_file_and_key() {
    let m = builtin("whole_body").unwrap();
    let good = MODELS[0].1;
    let replaced = |from: &str, to: &str| {
        assert!(good.contains(from), "{from}");
        good.replacen(from, to, 1)
    };
    // Unknown keys are syntax errors with the file name.
    match error(&replaced("sign = 1.0", "sing = 1.0"), &m) {
        ModelError::Syntax { file, message } => {
            assert_eq!(file, "map.toml");
            assert!(message.contains("unknown field `sing`"), "{message}");
        }
        e => panic!("{e}"),
    }
    let cases: Vec<(String, &str, &str)> = vec![
        (
            replaced(
                &format!("convention = \"{CONVENTION}\""),
                "convention = \"opensim = sign * motus + offset\"",
            ),
            "convention",
            "must be \"motus = sign * opensim + offset\"",
        ),
        (
            replaced("model = \"whole_body\"", "model = \"upper_body\""),
            "model",
            "the mapping is for model `upper_body`, not for `whole_body`",
        ),
        (
            replaced("motus = \"r_knee_flexion\"", "motus = \"r_knee\""),
            "coordinates[9] (knee_angle_r).motus",
            "unknown joint `r_knee` in model `whole_body`",
        ),
        (
            replaced("motus = \"l_knee_flexion\"", "motus = \"r_knee_flexion\""),
            "coordinates[16] (knee_angle_l).motus",
            "joint `r_knee_flexion` is already given by coordinates[9] (knee_angle_r)",
        ),
        (
            replaced("opensim = \"knee_angle_l\"", "opensim = \"knee_angle_r\""),
            "coordinates[16] (knee_angle_r).opensim",
            "mapped twice (also coordinates[9])",
        ),
        (
            replaced("sign = -1.0", "sign = -2.0"),
            "coordinates[5] (pelvis_tz).sign",
            "must be 1.0 or -1.0, got -2",
        ),
        (
            replaced("offset = -1.002589", "offset = -0.9"),
            "pelvis_origin.position",
            "the offset should be -1.00258",
        ),
        (
            replaced("link = \"pelvis_rotation\"", "link = \"pelvis\""),
            "pelvis_origin.link",
            "unknown joint/link `pelvis`",
        ),
        (
            replaced("link = \"pelvis_rotation\"", "link = \"lumbar_bending\""),
            "pelvis_origin.link",
            "move its origin",
        ),
    ];
    for (text, key, fragment) in cases {
        let (k, msg) = invalid(&text, &m);
        assert_eq!(k, key, "{msg}");
        assert!(msg.contains(fragment), "{key}: {msg}");
    }
    // A translation that is not mapped.
    let unmapped = good.replacen("motus = \"pelvis_x\"", "motus = \"r_wrist_flexion\"", 1);
    let (k, msg) = invalid(&unmapped, &m);
    assert_eq!(k, "pelvis_origin.link");
    assert!(
        msg.contains("`pelvis_x` has no [[coordinates]] entry"),
        "{msg}"
    );
    // The mapping of one model is not valid for a model of another stature unless scaled.
    let scaled = resolve_model("whole_body", Some((1.9, 80.0))).unwrap();
    assert!(parse_opensim_mapping(good, "map.toml", &scaled, 1.0).is_err());
    assert!(parse_opensim_mapping(good, "map.toml", &scaled, 1.9 / 1.741).is_ok());
    let (k, _) = match parse_opensim_mapping(good, "map.toml", &m, 0.0).unwrap_err() {
        ModelError::Invalid { key, message, .. } => (key, message),
        e => panic!("{e}"),
    };
    assert_eq!(k, "length_scale");
}
