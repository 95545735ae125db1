//! The built-in whole-body models (`models/whole_body.toml`, `models/whole_body_female.toml`):
//! structure, de Leva (1996) masses, the standing posture (feet flat on z = 0, COM over the
//! feet), positive definite mass matrices, the documented geometry and joint senses,
//! left/right mirror symmetry, scaling and self-collision clearance.

use motus_model::builtin::builtin_spec;
use motus_model::dynamics::{
    center_of_mass, forward_kinematics, inverse_dynamics, mass_matrix, point_position,
};
use motus_model::{builtin, resolve_model, Data, JointKind, Model, Shape};

const MODELS: [&str; 2] = ["whole_body", "whole_body_female"];

/// de Leva (1996), Table 4: (stature m, body mass kg) and, per segment, (mass %, length mm).
struct Table {
    stature: f64,
    mass: f64,
    head: (f64, f64),
    upper_trunk: (f64, f64),
    middle_trunk: (f64, f64),
    lower_trunk: (f64, f64),
    upper_arm: (f64, f64),
    forearm: (f64, f64),
    hand: (f64, f64),
    thigh: (f64, f64),
    shank: (f64, f64),
    foot: (f64, f64),
}

const MALE: Table = Table {
    stature: 1.741,
    mass: 73.0,
    head: (6.94, 242.9),
    upper_trunk: (15.96, 170.7),
    middle_trunk: (16.33, 215.5),
    lower_trunk: (11.17, 145.7),
    upper_arm: (2.71, 281.7),
    forearm: (1.62, 268.9),
    hand: (0.61, 86.2),
    thigh: (14.16, 422.2),
    shank: (4.33, 434.0),
    foot: (1.37, 258.1),
};

const FEMALE: Table = Table {
    stature: 1.735,
    mass: 61.9,
    head: (6.68, 243.7),
    upper_trunk: (15.45, 142.5),
    middle_trunk: (14.65, 205.3),
    lower_trunk: (12.47, 181.5),
    upper_arm: (2.55, 275.1),
    forearm: (1.38, 264.3),
    hand: (0.56, 78.0),
    thigh: (14.78, 368.5),
    shank: (4.81, 432.3),
    foot: (1.29, 228.3),
};

fn table(name: &str) -> &'static Table {
    if name == "whole_body" {
        &MALE
    } else {
        &FEMALE
    }
}

impl Table {
    fn percent_sum(&self) -> f64 {
        self.head.0
            + self.upper_trunk.0
            + self.middle_trunk.0
            + self.lower_trunk.0
            + 2.0
                * (self.upper_arm.0
                    + self.forearm.0
                    + self.hand.0
                    + self.thigh.0
                    + self.shank.0
                    + self.foot.0)
    }
    /// Segment mass in kg, the percentages normalised to add up to 100.
    fn kg(&self, seg: (f64, f64)) -> f64 {
        seg.0 / self.percent_sum() * self.mass
    }
    /// Ankle joint centre height (0.039 H), hip joint centre height (MIDH).
    fn heights(&self) -> (f64, f64) {
        let ankle = 0.039 * self.stature;
        (ankle, ankle + self.shank.1 / 1000.0 + self.thigh.1 / 1000.0)
    }
}

fn model(name: &str) -> Model {
    builtin(name).unwrap_or_else(|e| panic!("built-in {name}: {e}"))
}

fn idx(m: &Model, name: &str) -> usize {
    m.joint_index(name)
        .unwrap_or_else(|| panic!("{}: no joint `{name}`", m.name))
}

fn points_at(m: &Model, q: &[f64]) -> Vec<[f64; 3]> {
    let mut d = Data::<f64>::new(m);
    forward_kinematics(m, &mut d, q);
    m.points
        .iter()
        .map(|p| point_position(&d, p.link, &p.position).0)
        .collect()
}

fn point(m: &Model, q: &[f64], name: &str) -> [f64; 3] {
    let i = m
        .point_index(name)
        .unwrap_or_else(|| panic!("{}: no point `{name}`", m.name));
    points_at(m, q)[i]
}

fn with(m: &Model, base: &[f64], changes: &[(&str, f64)]) -> Vec<f64> {
    let mut q = base.to_vec();
    for &(name, v) in changes {
        q[idx(m, name)] += v;
    }
    q
}

/// Deterministic pseudo-random numbers in [0, 1) (SplitMix64).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform within every joint's limits (translations within +-1 m).
    fn posture(&mut self, m: &Model) -> Vec<f64> {
        m.joints
            .iter()
            .map(|j| {
                let (lo, hi) = (j.q_lower.max(-1.0e3), j.q_upper.min(1.0e3));
                let (lo, hi) = if j.kind == JointKind::Prismatic {
                    (lo.max(-1.0), hi.min(1.0))
                } else {
                    (lo, hi)
                };
                lo + (hi - lo) * self.next()
            })
            .collect()
    }
}

const FLOATING: [&str; 6] = [
    "pelvis_z",
    "pelvis_y",
    "pelvis_x",
    "pelvis_tilt",
    "pelvis_list",
    "pelvis_rotation",
];
const LEG: [&str; 7] = [
    "hip_flexion",
    "hip_adduction",
    "hip_rotation",
    "knee_flexion",
    "ankle_dorsiflexion",
    "subtalar_inversion",
    "mtp_flexion",
];
const ARM: [&str; 8] = [
    "clavicle_elevation",
    "shoulder_flexion",
    "shoulder_abduction",
    "shoulder_rotation",
    "elbow_flexion",
    "forearm_pronation",
    "wrist_flexion",
    "wrist_deviation",
];
const FOOT_POINTS: [&str; 4] = ["heel", "mt1", "mt5", "toe_tip"];

#[test]
fn forty_nine_named_joints_on_an_unactuated_floating_pelvis() {
    for name in MODELS {
        let m = model(name);
        assert_eq!(m.dof(), 49, "{name}");
        // The six floating joints come first: three prismatic, then three revolute, a
        // chain from the world, all unactuated, without torque and stiffness.
        for (i, f) in FLOATING.iter().enumerate() {
            let j = &m.joints[i];
            assert_eq!(j.name, *f, "{name}");
            let kind = if i < 3 {
                JointKind::Prismatic
            } else {
                JointKind::Revolute
            };
            assert_eq!(j.kind, kind, "{name}: {f}");
            assert_eq!(j.parent, i.checked_sub(1), "{name}: {f}");
            assert!(!j.actuated, "{name}: {f}");
            assert!(j.tau_lower == f64::NEG_INFINITY && j.tau_upper == f64::INFINITY);
            assert_eq!(j.stiffness, 0.0);
            assert_eq!(
                m.links[i].mass > 0.0,
                i == 5,
                "{name}: only the pelvis has mass"
            );
        }
        assert_eq!(m.unactuated_joints(), (0..6).collect::<Vec<_>>());
        assert_eq!(m.actuated_joints().len(), 43);
        let mut names: Vec<String> = vec![
            "lumbar_extension".into(),
            "lumbar_bending".into(),
            "lumbar_rotation".into(),
            "r_clavicle_protraction".into(),
            "l_clavicle_retraction".into(),
        ];
        names.push("thoracic_flexion".into());
        names.push("thoracic_lateral_bending".into());
        for g in ["upper_thoracic", "neck"] {
            for dof in ["flexion", "lateral_bending", "axial_rotation"] {
                names.push(format!("{g}_{dof}"));
            }
        }
        for s in ["r", "l"] {
            names.extend(LEG.iter().map(|j| format!("{s}_{j}")));
            names.extend(ARM.iter().map(|j| format!("{s}_{j}")));
        }
        assert_eq!(names.len() + 6, 49);
        for n in &names {
            let j = &m.joints[idx(&m, n)];
            assert!(j.actuated && j.kind == JointKind::Revolute, "{name}: {n}");
            assert!(
                j.tau_lower < 0.0 && j.tau_upper > 0.0 && j.tau_lower.is_finite(),
                "{name}: {n} torque limits"
            );
        }
        for j in &m.joints {
            assert!(
                j.q_lower < 0.0 && 0.0 < j.q_upper,
                "{name}: {} at q = 0",
                j.name
            );
            assert!(
                j.q_lower <= j.q_natural && j.q_natural <= j.q_upper,
                "{name}: {}",
                j.name
            );
            assert!(j.velocity_limit.is_finite() && j.velocity_limit > 0.0);
            if j.kind == JointKind::Revolute {
                assert!(j.q_upper - j.q_lower <= std::f64::consts::TAU + 1e-3);
            }
        }
        // The middle DOF of every 3-DOF group stays away from 90 deg (gimbal lock).
        for n in [
            "pelvis_list",
            "r_hip_adduction",
            "l_hip_adduction",
            "lumbar_bending",
            "thoracic_lateral_bending",
            "upper_thoracic_lateral_bending",
            "neck_lateral_bending",
            "r_shoulder_abduction",
            "l_shoulder_abduction",
        ] {
            let j = &m.joints[idx(&m, n)];
            assert!(j.q_lower > -1.45 && j.q_upper < 1.45, "{name}: {n}");
        }
        let mut points = vec!["head_top".to_string(), "sternum".into(), "l5s1".into()];
        for s in ["r", "l"] {
            for p in ["shoulder", "elbow", "wrist", "hand", "fingertip"]
                .iter()
                .chain(&["hip", "knee", "ankle", "mtp"])
                .chain(&FOOT_POINTS)
            {
                points.push(format!("{s}_{p}"));
            }
        }
        for p in &points {
            assert!(m.point_index(p).is_some(), "{name}: point `{p}`");
        }
        let (spec, _) = builtin_spec(name).unwrap();
        let t = table(name);
        assert_eq!(spec.reference_stature, Some(t.stature));
        assert_eq!(spec.reference_mass, Some(t.mass));
        assert!(m.description.contains("de Leva"), "{name}");
    }
}

#[test]
fn segment_masses_are_de_leva_fractions_and_add_up_to_the_reference_mass() {
    for name in MODELS {
        let m = model(name);
        let t = table(name);
        assert!(
            (m.total_mass() - t.mass).abs() <= 1e-9 * t.mass,
            "{name}: total mass {} vs {}",
            m.total_mass(),
            t.mass
        );
        let mass = |link: &str| m.links[idx(&m, link)].mass;
        let close = |a: f64, b: f64, what: &str| {
            assert!((a - b).abs() < 1e-9, "{name}: {what}: {a} vs {b}");
        };
        close(mass("neck_flexion"), t.kg(t.head), "head");
        close(
            mass("upper_thoracic_axial_rotation"),
            t.kg(t.upper_trunk),
            "upper trunk",
        );
        close(
            mass("thoracic_lateral_bending"),
            t.kg(t.middle_trunk),
            "middle trunk",
        );
        close(
            mass("pelvis_rotation"),
            t.kg(t.lower_trunk),
            "lower trunk on the pelvis",
        );
        for s in ["r", "l"] {
            close(
                mass(&format!("{s}_shoulder_rotation")),
                t.kg(t.upper_arm),
                "upper arm",
            );
            close(
                mass(&format!("{s}_forearm_pronation")),
                t.kg(t.forearm),
                "forearm",
            );
            close(mass(&format!("{s}_wrist_deviation")), t.kg(t.hand), "hand");
            close(mass(&format!("{s}_hip_rotation")), t.kg(t.thigh), "thigh");
            close(mass(&format!("{s}_knee_flexion")), t.kg(t.shank), "shank");
            // The foot is split into the foot proper and the toes, 0.2166 / 1.5666 of it
            // (OpenSim's LaiUhlrich2022 toes / talus + calcaneus + toes).
            let foot = mass(&format!("{s}_subtalar_inversion"));
            let toes = mass(&format!("{s}_mtp_flexion"));
            close(foot + toes, t.kg(t.foot), "foot + toes");
            close(toes / (foot + toes), 0.2166 / 1.5666, "toes fraction");
        }
        let massive = m.links.iter().filter(|l| l.mass > 0.0).count();
        assert_eq!(massive, 4 + 2 * 3 + 2 * 4, "{name}");
    }
}

fn smallest_eigenvalue(m: &Model, q: &[f64]) -> f64 {
    let n = m.dof();
    let mut d = Data::<f64>::new(m);
    let a = mass_matrix(m, &mut d, q).to_vec();
    for i in 0..n {
        for k in 0..i {
            assert!(
                (a[i * n + k] - a[k * n + i]).abs() <= 1e-12 * (1.0 + a[i * n + i].abs()),
                "{}: M not symmetric at ({i}, {k})",
                m.name
            );
        }
    }
    nalgebra::DMatrix::from_row_slice(n, n, &a)
        .symmetric_eigen()
        .eigenvalues
        .min()
}

#[test]
fn mass_matrix_is_positive_definite_within_the_limits() {
    for name in MODELS {
        let m = model(name);
        // The lightest motions (a toe, a hand spin) have inertias of order 1e-5 kg m^2.
        let zero = vec![0.0; m.dof()];
        let e0 = smallest_eigenvalue(&m, &zero);
        assert!(e0 > 1e-6, "{name}: smallest eigenvalue {e0} at q = 0");
        assert!(smallest_eigenvalue(&m, &m.q_natural()) > 1e-6, "{name}");
        let mut rng = Rng(20250101);
        for _ in 0..20 {
            let q = rng.posture(&m);
            let e = smallest_eigenvalue(&m, &q);
            assert!(e > 1e-7, "{name}: smallest eigenvalue {e} at {q:?}");
        }
        // The check can fail: at pelvis_list = 90 deg (gimbal lock, outside the limits)
        // the tilt and rotation axes line up and M is singular.
        let q = with(&m, &zero, &[("pelvis_list", std::f64::consts::FRAC_PI_2)]);
        let e = smallest_eigenvalue(&m, &q);
        assert!(e.abs() < 1e-9, "{name}: gimbal lock gives {e}");
    }
}

#[test]
fn feet_are_flat_on_the_floor_at_q_zero() {
    for name in MODELS {
        let m = model(name);
        let zero = vec![0.0; m.dof()];
        let pts = points_at(&m, &zero);
        for s in ["r", "l"] {
            for p in FOOT_POINTS {
                let z = pts[m.point_index(&format!("{s}_{p}")).unwrap()][2];
                assert!(z.abs() < 1e-9, "{name}: {s}_{p} at z = {z}");
            }
            // Heel behind the ankle, behind the metatarsal heads, behind the toe tip.
            let x = |p: &str| point(&m, &zero, &format!("{s}_{p}"))[0];
            assert!(x("heel") < x("ankle") && x("ankle") < x("mt5"));
            assert!(x("mt5") < x("mt1") && x("mt1") < x("toe_tip"));
        }
        // Nothing is below the floor: points, frame origins, centres of mass and shapes.
        let mut d = Data::<f64>::new(&m);
        forward_kinematics(&m, &mut d, &zero);
        for p in &pts {
            assert!(p[2] > -1e-9, "{name}: a point below the floor: {p:?}");
        }
        for (j, l) in m.links.iter().enumerate() {
            assert!(d.world_translation[j].0[2] > -1e-9);
            assert!(point_position(&d, j, &l.com).0[2] > 0.0);
            for s in &l.shapes {
                let (a, b, r) = match s {
                    Shape::Capsule { a, b, radius } => (*a, *b, *radius),
                    Shape::Sphere { center, radius } => (*center, *center, *radius),
                };
                for e in [a, b] {
                    let z = point_position(&d, j, &e).0[2];
                    assert!(z - r > -1e-9, "{name}: a shape of {} below the floor", j);
                }
            }
        }
    }
}

/// Whether `p` is inside the convex hull of `pts` (all in the xy plane), with the
/// distance to the nearest hull edge.
fn inside_hull(pts: &[[f64; 2]], p: [f64; 2]) -> (bool, f64) {
    // Andrew's monotone chain.
    let mut v: Vec<[f64; 2]> = pts.to_vec();
    v.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let it: Vec<[f64; 2]> = if pass == 0 {
            v.clone()
        } else {
            v.iter().rev().copied().collect()
        };
        for q in it {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    let mut inside = true;
    let mut dist = f64::INFINITY;
    for i in 0..hull.len() {
        let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let c = cross(a, b, p) / len;
        inside &= c >= 0.0;
        dist = dist.min(c.abs());
    }
    (inside, dist)
}

#[test]
fn centre_of_mass_is_over_the_feet_at_q_zero() {
    for name in MODELS {
        let m = model(name);
        let zero = vec![0.0; m.dof()];
        let support = |q: &[f64]| -> Vec<[f64; 2]> {
            let pts = points_at(&m, q);
            ["r", "l"]
                .iter()
                .flat_map(|s| FOOT_POINTS.iter().map(move |p| format!("{s}_{p}")))
                .map(|n| {
                    let p = pts[m.point_index(&n).unwrap()];
                    [p[0], p[1]]
                })
                .collect()
        };
        let com = |q: &[f64]| {
            let mut d = Data::<f64>::new(&m);
            forward_kinematics(&m, &mut d, q);
            center_of_mass(&m, &d).0
        };
        let c = com(&zero);
        let (inside, margin) = inside_hull(&support(&zero), [c[0], c[1]]);
        assert!(
            inside && margin > 0.03,
            "{name}: COM {c:?}, margin {margin}"
        );
        assert!(c[1].abs() < 1e-9, "{name}: COM off the mid-plane {c:?}");
        let t = table(name);
        assert!(
            c[2] > 0.5 * t.stature && c[2] < 0.6 * t.stature,
            "{name}: COM height {}",
            c[2]
        );
        // The check can fail: a hip hinge (pelvis tilted forward over vertical legs) with
        // the lumbar spine flexed and the arms forward brings the COM in front of the toes.
        let bent = with(
            &m,
            &zero,
            &[
                ("pelvis_tilt", -0.8),
                ("r_hip_flexion", 0.8),
                ("l_hip_flexion", 0.8),
                ("lumbar_extension", -0.85),
                ("r_shoulder_flexion", 1.5),
                ("l_shoulder_flexion", 1.5),
            ],
        );
        for p in FOOT_POINTS {
            assert!(
                point(&m, &bent, &format!("r_{p}"))[2].abs() < 1e-9,
                "legs vertical"
            );
        }
        let c = com(&bent);
        assert!(
            !inside_hull(&support(&bent), [c[0], c[1]]).0,
            "{name}: {c:?}"
        );
    }
}

/// The mirror image (y -> -y) of posture `q` (see the model header).
fn mirror_posture(m: &Model, q: &[f64]) -> Vec<f64> {
    let mut out = q.to_vec();
    for n in [
        "pelvis_y",
        "pelvis_list",
        "pelvis_rotation",
        "lumbar_bending",
        "lumbar_rotation",
        "thoracic_lateral_bending",
        "upper_thoracic_lateral_bending",
        "upper_thoracic_axial_rotation",
        "neck_lateral_bending",
        "neck_axial_rotation",
    ] {
        let i = idx(m, n);
        out[i] = -q[i];
    }
    let (rp, lr) = (
        idx(m, "r_clavicle_protraction"),
        idx(m, "l_clavicle_retraction"),
    );
    out[lr] = -q[rp];
    out[rp] = -q[lr];
    for j in ARM.iter().chain(&LEG) {
        let (r, l) = (idx(m, &format!("r_{j}")), idx(m, &format!("l_{j}")));
        out[l] = q[r];
        out[r] = q[l];
    }
    out
}

fn mirrored_name(n: &str) -> String {
    match (n.strip_prefix("r_"), n.strip_prefix("l_")) {
        (Some(rest), _) => format!("l_{rest}"),
        (_, Some(rest)) => format!("r_{rest}"),
        _ => n.to_string(),
    }
}

#[test]
fn left_and_right_are_mirror_images() {
    for name in MODELS {
        let m = model(name);
        let mut rng = Rng(7);
        let mut postures = vec![vec![0.0; m.dof()], m.q_natural()];
        postures.extend((0..20).map(|_| rng.posture(&m)));
        for q in &postures {
            let qm = mirror_posture(&m, q);
            let (a, b) = (points_at(&m, q), points_at(&m, &qm));
            for (i, p) in m.points.iter().enumerate() {
                let k = m.point_index(&mirrored_name(&p.name)).unwrap();
                for (x, y) in a[i].iter().zip([b[k][0], -b[k][1], b[k][2]]) {
                    assert!(
                        (x - y).abs() < 1e-9,
                        "{name}: {}: {:?} vs mirrored {:?}",
                        p.name,
                        a[i],
                        b[k]
                    );
                }
            }
            for (j, v) in m.joints.iter().zip(&qm) {
                assert!(j.q_lower - 1e-12 <= *v && *v <= j.q_upper + 1e-12);
            }
        }
        // Masses and world inertias of mirrored links at q = 0.
        let mut d = Data::<f64>::new(&m);
        forward_kinematics(&m, &mut d, &vec![0.0; m.dof()]);
        let world_inertia = |j: usize| {
            let r = d.world_rotation[j].0;
            let i = m.links[j].inertia;
            let mut w = [[0.0; 3]; 3];
            for (a, row) in w.iter_mut().enumerate() {
                for (b, v) in row.iter_mut().enumerate() {
                    *v = (0..3)
                        .map(|k| (0..3).map(|l| r[a][k] * i[k][l] * r[b][l]).sum::<f64>())
                        .sum();
                }
            }
            w
        };
        for (j, joint) in m.joints.iter().enumerate() {
            if !joint.name.starts_with("r_") || m.links[j].mass == 0.0 {
                continue;
            }
            let k = idx(&m, &mirrored_name(&joint.name));
            assert_eq!(m.links[j].mass, m.links[k].mass, "{name}: {}", joint.name);
            let (a, b) = (world_inertia(j), world_inertia(k));
            for r in 0..3 {
                for c in 0..3 {
                    // y -> -y flips the sign of the xy and yz products.
                    let s = if (r == 1) != (c == 1) { -1.0 } else { 1.0 };
                    assert!(
                        (a[r][c] - s * b[r][c]).abs() < 1e-12,
                        "{name}: {} inertia",
                        joint.name
                    );
                }
            }
        }
    }
}

/// Heights and offsets documented in the model headers, recomputed from de Leva's table.
#[test]
fn points_are_where_the_header_says() {
    for name in MODELS {
        let m = model(name);
        let t = table(name);
        let zero = vec![0.0; m.dof()];
        let (ankle, hip) = t.heights();
        let male = name == "whole_body";
        let hip_y = if male {
            0.07726
        } else {
            0.07726 * t.stature / 1.741
        };
        let lf = t.foot.1 / 1000.0;
        let close = |p: &str, want: [f64; 3]| {
            let got = point(&m, &zero, p);
            for (g, w) in got.iter().zip(want) {
                assert!(
                    (g - w).abs() < 1e-9,
                    "{name}: {p} at {got:?}, header {want:?}"
                );
            }
        };
        for (s, y) in [("r", -hip_y), ("l", hip_y)] {
            close(&format!("{s}_hip"), [0.0, y, hip]);
            close(&format!("{s}_knee"), [0.0, y, hip - t.thigh.1 / 1000.0]);
            close(&format!("{s}_ankle"), [0.0, y, ankle]);
            // heel contact 0.06 L in front of the pternion, 0.31 L behind the ankle; toe tip
            // L in front of the pternion; metatarsal heads 0.726 L / 0.63 L from it, 0.10 L
            // medial / 0.20 L lateral.
            let medial = -y.signum();
            close(&format!("{s}_heel"), [-0.25 * lf, y, 0.0]);
            close(&format!("{s}_toe_tip"), [0.69 * lf, y, 0.0]);
            close(
                &format!("{s}_mt1"),
                [(0.726 - 0.31) * lf, y + medial * 0.10 * lf, 0.0],
            );
            close(
                &format!("{s}_mt5"),
                [(0.63 - 0.31) * lf, y - medial * 0.20 * lf, 0.0],
            );
        }
        if male {
            // The upper body of models/upper_body.toml on top of MIDH.
            close("head_top", [0.0, 0.0, hip + 0.575 + 0.2429]);
            close("l5s1", [0.0, 0.0, hip + 0.100]);
            close("r_shoulder", [0.0, -0.200, hip + 0.500]);
            close("l_shoulder", [0.0, 0.200, hip + 0.500]);
            close("r_elbow", [0.0, -0.180, hip + 0.430 - 0.2817]);
            close("r_wrist", [0.0, -0.180, hip + 0.430 - 0.2817 - 0.2689]);
            close("sternum", [0.07, 0.0, hip + 0.500]);
        } else {
            // The vertex at the table stature.
            close("head_top", [0.0, 0.0, t.stature]);
            let c7 = t.stature - hip - t.head.1 / 1000.0;
            close("l5s1", [0.0, 0.0, hip + 0.100 * c7 / 0.575]);
            let trunk = (t.upper_trunk.1 + t.middle_trunk.1 + t.lower_trunk.1) / 1000.0;
            let biacromial = 0.225 * t.stature;
            close("r_shoulder", [0.0, -biacromial / 2.0, hip + trunk]);
        }
    }
}

#[test]
fn joint_senses_are_the_documented_ones() {
    for name in MODELS {
        let m = model(name);
        let z = vec![0.0; m.dof()];
        let moved = |changes: &[(&str, f64)], p: &str| {
            let (a, b) = (point(&m, &z, p), point(&m, &with(&m, &z, changes), p));
            [b[0] - a[0], b[1] - a[1], b[2] - a[2]]
        };
        // Floating base: translations along world z, y, x; posterior tilt moves the head
        // back, list to the right moves it to the right, rotation to the left turns the
        // right hip forward.
        assert!((moved(&[("pelvis_z", 0.1)], "head_top")[2] - 0.1).abs() < 1e-12);
        assert!((moved(&[("pelvis_y", 0.1)], "head_top")[1] - 0.1).abs() < 1e-12);
        assert!((moved(&[("pelvis_x", 0.1)], "head_top")[0] - 0.1).abs() < 1e-12);
        assert!(moved(&[("pelvis_tilt", 0.2)], "head_top")[0] < -0.1);
        assert!(moved(&[("pelvis_list", 0.2)], "head_top")[1] < -0.1);
        assert!(moved(&[("pelvis_rotation", 0.3)], "r_hip")[0] > 0.01);
        assert!(moved(&[("lumbar_extension", 0.2)], "head_top")[0] < -0.1);
        assert!(moved(&[("lumbar_bending", 0.2)], "head_top")[1] < -0.1);
        assert!(moved(&[("lumbar_rotation", 0.3)], "r_shoulder")[0] > 0.03);
        assert!(moved(&[("thoracic_flexion", 0.2)], "head_top")[0] > 0.05);
        for (s, medial) in [("r", 1.0), ("l", -1.0)] {
            let j = |n: &str| format!("{s}_{n}");
            // Hip flexion: knee forward; adduction: knee medially; internal rotation: the
            // toes turn medially.
            assert!(moved(&[(&j("hip_flexion"), 0.3)], &j("knee"))[0] > 0.1);
            assert!(medial * moved(&[(&j("hip_adduction"), 0.2)], &j("knee"))[1] > 0.05);
            assert!(medial * moved(&[(&j("hip_rotation"), 0.3)], &j("toe_tip"))[1] > 0.03);
            // Knee flexion: ankle backward; dorsiflexion: toes up; inversion: the first
            // metatarsal head rises; MTP flexion: the toe tip goes down.
            assert!(moved(&[(&j("knee_flexion"), 0.5)], &j("ankle"))[0] < -0.1);
            assert!(moved(&[(&j("ankle_dorsiflexion"), 0.3)], &j("toe_tip"))[2] > 0.03);
            assert!(moved(&[(&j("subtalar_inversion"), 0.3)], &j("mt1"))[2] > 0.005);
            assert!(moved(&[(&j("subtalar_inversion"), 0.3)], &j("mt5"))[2] < -0.005);
            assert!(moved(&[(&j("mtp_flexion"), 0.4)], &j("toe_tip"))[2] < -0.01);
            assert!(moved(&[(&j("shoulder_flexion"), 0.6)], &j("hand"))[0] > 0.2);
            assert!(-medial * moved(&[(&j("shoulder_abduction"), 0.4)], &j("hand"))[1] > 0.1);
        }
    }
}

#[test]
fn standing_needs_the_body_weight_from_the_unactuated_vertical_joint() {
    for name in MODELS {
        let m = model(name);
        let n = m.dof();
        let zero = vec![0.0; n];
        let mut d = Data::<f64>::new(&m);
        let tau = inverse_dynamics(&m, &mut d, &zero, &zero, &zero, &[]).to_vec();
        let weight = m.total_mass() * 9.81;
        assert!(
            (tau[0] - weight).abs() < 1e-9 * weight,
            "{name}: {}",
            tau[0]
        );
        assert!(
            tau[1].abs() < 1e-9 && tau[2].abs() < 1e-9,
            "{name}: {tau:?}"
        );
    }
}

#[test]
fn scales_to_other_statures_and_masses_with_the_feet_on_the_floor() {
    for name in MODELS {
        let m = model(name);
        let t = table(name);
        let s = resolve_model(name, Some((1.96, 78.2))).unwrap();
        assert!((s.total_mass() - 78.2).abs() < 1e-9);
        let zero = vec![0.0; s.dof()];
        for p in FOOT_POINTS {
            assert!(point(&s, &zero, &format!("r_{p}"))[2].abs() < 1e-9);
        }
        let ratio = point(&s, &zero, "head_top")[2] / point(&m, &zero, "head_top")[2];
        assert!((ratio - 1.96 / t.stature).abs() < 1e-12, "{name}: {ratio}");
        assert!(!s.joints[0].actuated && s.joints[0].tau_upper == f64::INFINITY);
    }
}

// ----------------------------------------------------------------------------- collision

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Distance between segments p1-q1 and p2-q2 (Ericson, Real-Time Collision Detection).
fn segment_distance(p1: [f64; 3], q1: [f64; 3], p2: [f64; 3], q2: [f64; 3]) -> f64 {
    let (d1, d2, r) = (sub(q1, p1), sub(q2, p2), sub(p1, p2));
    let (a, e, f) = (dot(d1, d1), dot(d2, d2), dot(d2, r));
    let eps = 1e-15;
    let (s, t) = if a <= eps && e <= eps {
        (0.0, 0.0)
    } else if a <= eps {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = dot(d1, r);
        if e <= eps {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = dot(d1, d2);
            let den = a * e - b * b;
            let mut s = if den > eps {
                ((b * f - c * e) / den).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    let c1 = [p1[0] + d1[0] * s, p1[1] + d1[1] * s, p1[2] + d1[2] * s];
    let c2 = [p2[0] + d2[0] * t, p2[1] + d2[1] * t, p2[2] + d2[2] * t];
    dot(sub(c1, c2), sub(c1, c2)).sqrt()
}

fn clearances(m: &Model, q: &[f64]) -> Vec<(String, f64)> {
    let mut d = Data::<f64>::new(m);
    forward_kinematics(m, &mut d, q);
    let world = |j: usize, s: &Shape| match s {
        Shape::Sphere { center, radius } => {
            let c = point_position(&d, j, center).0;
            (c, c, *radius)
        }
        Shape::Capsule { a, b, radius } => (
            point_position(&d, j, a).0,
            point_position(&d, j, b).0,
            *radius,
        ),
    };
    m.self_collision
        .iter()
        .map(|p| {
            let mut best = f64::INFINITY;
            for sa in &m.links[p.0].shapes {
                for sb in &m.links[p.1].shapes {
                    let ((a0, a1, ra), (b0, b1, rb)) = (world(p.0, sa), world(p.1, sb));
                    best = best.min(segment_distance(a0, a1, b0, b1) - ra - rb);
                }
            }
            (
                format!("{} / {}", m.joints[p.0].name, m.joints[p.1].name),
                best,
            )
        })
        .collect()
}

#[test]
fn no_self_collision_standing_and_legs_can_collide() {
    for name in MODELS {
        let m = model(name);
        assert_eq!(m.self_collision.len(), 20, "{name}");
        for q in [vec![0.0; m.dof()], m.q_natural()] {
            // At least 4 mm (the forearms hang 5 mm from the lower-trunk capsule at q = 0,
            // as in upper_body; the thighs are 14 mm apart).
            for (pair, c) in clearances(&m, &q) {
                assert!(c > 0.004, "{name}: {pair} clearance {c} m");
            }
        }
        // The check can fail: both hips adducted by 0.1 rad bring the knees (the thighs'
        // lower ends) together, and a foot swung across in front of the other shank (right
        // hip flexed and adducted, knee bent) meets it.
        let knees = with(
            &m,
            &m.q_natural(),
            &[("r_hip_adduction", 0.1), ("l_hip_adduction", 0.1)],
        );
        let c = clearances(&m, &knees);
        assert!(
            c.iter()
                .any(|(p, c)| p == "r_hip_rotation / l_hip_rotation" && *c < 0.0),
            "{name}: {c:?}"
        );
        let across = with(
            &m,
            &m.q_natural(),
            &[
                ("r_hip_flexion", 0.6),
                ("r_hip_adduction", 0.3),
                ("r_knee_flexion", 1.2),
            ],
        );
        let c = clearances(&m, &across);
        assert!(
            c.iter()
                .any(|(p, c)| p.starts_with("r_") && p.contains(" / l_") && *c < 0.0),
            "{name}: {c:?}"
        );
    }
}
