//! The built-in 30-DOF upper body (`models/upper_body.toml`): structure, de Leva (1996)
//! masses, the neutral posture, positive definiteness of the mass matrix, scaling, the
//! documented joint senses, left/right mirror symmetry and self-collision clearance.

use motus_model::builtin::builtin_spec;
use motus_model::dynamics::{
    center_of_mass, cholesky_solve, forward_kinematics, inverse_dynamics, mass_matrix,
    point_position,
};
use motus_model::{builtin, resolve_model, Data, Model, Shape};

const STATURE: f64 = 1.741;
const BODY_MASS: f64 = 73.0;

/// de Leva (1996), Table 4, male mass fractions used by the model.
const HEAD_NECK: f64 = 0.0694;
const UPPER_TRUNK: f64 = 0.1596;
const MIDDLE_TRUNK: f64 = 0.1633;
const LOWER_TRUNK: f64 = 0.1117;
const UPPER_ARM: f64 = 0.0271;
const FOREARM: f64 = 0.0162;
const HAND: f64 = 0.0061;

const SPINE_GROUPS: [&str; 4] = ["lumbar", "thoracic", "upper_thoracic", "neck"];
const ARM_JOINTS: [&str; 8] = [
    "clavicle_elevation",
    "shoulder_flexion",
    "shoulder_abduction",
    "shoulder_rotation",
    "elbow_flexion",
    "forearm_pronation",
    "wrist_flexion",
    "wrist_deviation",
];

fn model() -> Model {
    builtin("upper_body").expect("the built-in upper body loads")
}

fn idx(m: &Model, name: &str) -> usize {
    m.joint_index(name)
        .unwrap_or_else(|| panic!("no joint `{name}`"))
}

/// World position of a named point at posture `q`.
fn point(m: &Model, q: &[f64], name: &str) -> [f64; 3] {
    let mut d = Data::<f64>::new(m);
    forward_kinematics(m, &mut d, q);
    let p = &m.points[m
        .point_index(name)
        .unwrap_or_else(|| panic!("no point `{name}`"))];
    point_position(&d, p.link, &p.position).0
}

fn with(m: &Model, base: &[f64], changes: &[(&str, f64)]) -> Vec<f64> {
    let mut q = base.to_vec();
    for &(name, dq) in changes {
        q[idx(m, name)] += dq;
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
    fn posture(&mut self, m: &Model) -> Vec<f64> {
        m.joints
            .iter()
            .map(|j| j.q_lower + (j.q_upper - j.q_lower) * self.next())
            .collect()
    }
}

fn expected_total_mass() -> f64 {
    BODY_MASS
        * (HEAD_NECK
            + UPPER_TRUNK
            + MIDDLE_TRUNK
            + LOWER_TRUNK
            + 2.0 * (UPPER_ARM + FOREARM + HAND))
}

#[test]
fn loads_with_thirty_named_degrees_of_freedom() {
    let m = model();
    assert_eq!(m.dof(), 30);
    let mut names: Vec<String> = Vec::new();
    for g in SPINE_GROUPS {
        for dof in ["axial_rotation", "lateral_bending", "flexion"] {
            names.push(format!("{g}_{dof}"));
        }
    }
    names.push("r_clavicle_protraction".into());
    names.push("l_clavicle_retraction".into());
    for side in ["r", "l"] {
        for j in ARM_JOINTS {
            names.push(format!("{side}_{j}"));
        }
    }
    assert_eq!(names.len(), 30);
    for n in &names {
        assert!(m.joint_index(n).is_some(), "missing joint `{n}`");
    }
    for p in [
        "head_top",
        "sternum",
        "r_hand",
        "l_hand",
        "r_fingertip",
        "l_fingertip",
        "r_shoulder",
        "l_shoulder",
    ] {
        assert!(m.point_index(p).is_some(), "missing point `{p}`");
    }
    let (spec, _) = builtin_spec("upper_body").unwrap();
    assert_eq!(spec.reference_stature, Some(STATURE));
    assert_eq!(spec.reference_mass, Some(BODY_MASS));
    assert!(spec.description.contains("de Leva"));
    for j in &m.joints {
        assert!(
            j.q_lower.is_finite() && j.q_upper.is_finite() && j.q_lower < j.q_upper,
            "{}: limits",
            j.name
        );
        assert!(
            j.velocity_limit.is_finite() && j.velocity_limit > 0.0,
            "{}: velocity limit",
            j.name
        );
        assert!(
            j.tau_lower < 0.0
                && j.tau_upper > 0.0
                && j.tau_lower.is_finite()
                && j.tau_upper.is_finite(),
            "{}: torque limits",
            j.name
        );
        // Ranges stay within a full turn and the middle DOFs stay away from gimbal lock.
        assert!(j.q_upper - j.q_lower <= std::f64::consts::TAU, "{}", j.name);
    }
    for j in m
        .joints
        .iter()
        .filter(|j| j.name.ends_with("lateral_bending") || j.name.ends_with("shoulder_abduction"))
    {
        assert!(
            j.q_lower.abs() < 1.45 && j.q_upper.abs() < 1.45,
            "{}: middle DOF too close to 90 deg",
            j.name
        );
    }
}

#[test]
fn total_and_segment_masses_are_de_leva_fractions_of_73_kg() {
    let m = model();
    let expected = expected_total_mass();
    assert!((expected - 44.0044).abs() < 1e-9);
    assert!(
        (m.total_mass() - expected).abs() <= 1e-9 * expected,
        "total mass {} != {expected}",
        m.total_mass()
    );
    let segments = [
        ("neck_flexion", HEAD_NECK),
        ("upper_thoracic_flexion", UPPER_TRUNK),
        ("thoracic_flexion", MIDDLE_TRUNK),
        ("lumbar_flexion", LOWER_TRUNK),
        ("r_shoulder_rotation", UPPER_ARM),
        ("l_shoulder_rotation", UPPER_ARM),
        ("r_forearm_pronation", FOREARM),
        ("l_forearm_pronation", FOREARM),
        ("r_wrist_deviation", HAND),
        ("l_wrist_deviation", HAND),
    ];
    for (link, fraction) in segments {
        let mass = m.links[idx(&m, link)].mass;
        assert!(
            (mass - fraction * BODY_MASS).abs() < 1e-9,
            "{link}: {mass} kg"
        );
    }
    // Every other frame is a massless intermediate DH frame.
    let massive = m.links.iter().filter(|l| l.mass > 0.0).count();
    assert_eq!(massive, segments.len());
}

#[test]
fn natural_posture_is_within_the_limits() {
    let m = model();
    for j in &m.joints {
        assert!(
            j.q_lower <= j.q_natural && j.q_natural <= j.q_upper,
            "{}: q_natural {} outside [{}, {}]",
            j.name,
            j.q_natural,
            j.q_lower,
            j.q_upper
        );
        assert!(
            j.q_lower <= 0.0 && 0.0 <= j.q_upper,
            "{}: q = 0 outside the limits",
            j.name
        );
    }
}

#[test]
fn neutral_posture_geometry() {
    let m = model();
    let qn = m.q_natural();
    let mut d = Data::<f64>::new(&m);
    forward_kinematics(&m, &mut d, &qn);
    let head = point(&m, &qn, "head_top");
    // Highest of all points, frame origins and segment centres of mass.
    for p in &m.points {
        if p.name != "head_top" {
            assert!(
                point_position(&d, p.link, &p.position).0[2] < head[2],
                "{} above head_top",
                p.name
            );
        }
    }
    for (j, link) in m.links.iter().enumerate() {
        assert!(d.world_translation[j].0[2] < head[2]);
        assert!(point_position(&d, j, &link.com).0[2] < head[2]);
    }
    // Vertex above the hip centres: stature minus the hip-centre height (de Leva thigh
    // 0.4222 + shank 0.4340 + malleolus height 0.039 H) = 0.817 m, i.e. 0.47 H. (The brief
    // guessed 0.6-0.8 m; the anthropometry puts it just above, hence the 0.85 bound.)
    let hip_height = 0.4222 + 0.4340 + 0.039 * STATURE;
    assert!(head[2] > 0.6 && head[2] < 0.85, "head_top z = {}", head[2]);
    assert!(
        (head[2] - (STATURE - hip_height)).abs() < 0.01,
        "head_top z = {}",
        head[2]
    );
    assert!(head[0].abs() < 1e-9 && head[1].abs() < 1e-9);

    let (rh, lh) = (point(&m, &qn, "r_hand"), point(&m, &qn, "l_hand"));
    let (rs, ls) = (point(&m, &qn, "r_shoulder"), point(&m, &qn, "l_shoulder"));
    assert!(
        rh[2] < rs[2] - 0.4 && lh[2] < ls[2] - 0.4,
        "hands hang below the shoulders: {rh:?} {rs:?}"
    );
    assert!(rh[1] < -0.15 && lh[1] > 0.15, "{rh:?} {lh:?}");
    assert!(rs[1] < 0.0 && ls[1] > 0.0);
    // Mirror symmetry of every left/right point pair.
    for p in m.points.iter().filter(|p| p.name.starts_with("r_")) {
        let r = point(&m, &qn, &p.name);
        let l = point(&m, &qn, &format!("l_{}", &p.name[2..]));
        for (a, b) in r.iter().zip([l[0], -l[1], l[2]]) {
            assert!((a - b).abs() < 1e-9, "{}: {r:?} vs mirrored {l:?}", p.name);
        }
    }
    // Acromia 0.40 m apart (biacromial breadth 0.23 H), at about 0.5 m.
    assert!((ls[1] - rs[1] - 0.400).abs() < 1e-6);
    let com = center_of_mass(&m, &d).0;
    assert!(com[0].abs() < 0.02 && com[1].abs() < 1e-9, "COM {com:?}");
    assert!(com[2] > 0.15 && com[2] < 0.45, "COM {com:?}");
}

fn assert_spd(m: &Model, q: &[f64]) {
    let n = m.dof();
    let mut d = Data::<f64>::new(m);
    let mut a = mass_matrix(m, &mut d, q).to_vec();
    let scale = (0..n).map(|i| a[i * n + i]).fold(0.0_f64, f64::max);
    for i in 0..n {
        assert!(
            a[i * n + i] > 0.0,
            "M[{i}][{i}] = {} at {q:?}",
            a[i * n + i]
        );
        for k in 0..i {
            assert!(
                (a[i * n + k] - a[k * n + i]).abs() <= 1e-12 * scale,
                "M not symmetric at ({i},{k})"
            );
        }
    }
    // Smallest eigenvalue well above zero (the lightest motion, a hand or upper-arm spin,
    // has an inertia of order 1e-4 kg m^2).
    let eig = nalgebra::DMatrix::from_row_slice(n, n, &a)
        .symmetric_eigen()
        .eigenvalues;
    assert!(
        eig.min() > 1e-5,
        "smallest eigenvalue of M {} at {q:?}",
        eig.min()
    );
    let m0 = a.clone();
    let mut b: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
    let rhs = b.clone();
    cholesky_solve(&mut a, n, &mut b).unwrap_or_else(|e| panic!("{e} at {q:?}"));
    // The solve is accurate: M x = b.
    for i in 0..n {
        let mx: f64 = (0..n).map(|k| m0[i * n + k] * b[k]).sum();
        assert!(
            (mx - rhs[i]).abs() < 1e-6 * (1.0 + rhs[i].abs()),
            "row {i}: {mx} vs {}",
            rhs[i]
        );
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let m = model();
    assert_spd(&m, &m.q_natural());
    assert_spd(&m, &vec![0.0; m.dof()]);
    let mut rng = Rng(20050101);
    for _ in 0..20 {
        let q = rng.posture(&m);
        assert_spd(&m, &q);
    }
}

#[test]
fn scales_to_other_statures_and_masses() {
    let m = model();
    let s = resolve_model("upper_body", Some((1.90, 90.0))).unwrap();
    assert_eq!(s.dof(), 30);
    let ratio = s.total_mass() / m.total_mass();
    assert!((ratio - 90.0 / 73.0).abs() < 1e-12, "mass ratio {ratio}");
    let h0 = point(&m, &m.q_natural(), "head_top")[2];
    let h1 = point(&s, &s.q_natural(), "head_top")[2];
    assert!(
        (h1 / h0 - 1.90 / STATURE).abs() < 1e-9,
        "height ratio {}",
        h1 / h0
    );
    let i = idx(&s, "r_elbow_flexion");
    assert!(
        (s.joints[i].tau_upper / m.joints[i].tau_upper - 90.0 / 73.0 * 1.90 / STATURE).abs()
            < 1e-12
    );
}

#[test]
fn shoulder_and_elbow_flexion_move_the_hand_forward() {
    let m = model();
    let qn = m.q_natural();
    for side in ["r", "l"] {
        let hand = format!("{side}_hand");
        let h0 = point(&m, &qn, &hand);
        let h1 = point(
            &m,
            &with(&m, &qn, &[(&format!("{side}_shoulder_flexion"), 0.6)]),
            &hand,
        );
        assert!(
            h1[0] > h0[0] + 0.2 && h1[2] > h0[2] + 0.05,
            "{side} shoulder flexion: {h0:?} -> {h1:?}"
        );
        let h2 = point(
            &m,
            &with(&m, &qn, &[(&format!("{side}_elbow_flexion"), 0.6)]),
            &hand,
        );
        assert!(
            h2[0] > h0[0] + 0.1 && h2[2] > h0[2],
            "{side} elbow flexion: {h0:?} -> {h2:?}"
        );
        // Shoulder flexion to 90 deg points the straight arm forward at shoulder height.
        let elbow = format!("{side}_elbow_flexion");
        let h3 = point(
            &m,
            &with(
                &m,
                &qn,
                &[
                    (
                        &format!("{side}_shoulder_flexion"),
                        std::f64::consts::FRAC_PI_2,
                    ),
                    // Straighten the elbow (q^N flexes it 15 deg); `with` adds.
                    (&elbow, -qn[idx(&m, &elbow)]),
                ],
            ),
            &hand,
        );
        let sh = point(&m, &qn, &format!("{side}_shoulder"));
        assert!(
            h3[0] > 0.55 && (h3[2] - (sh[2] - 0.07)).abs() < 0.01,
            "{side}: {h3:?}"
        );
    }
}

#[test]
fn documented_joint_senses() {
    let m = model();
    let qn = m.q_natural();
    let p = |q: &[f64], name: &str| point(&m, q, name);
    let moved = |changes: &[(&str, f64)], name: &str| {
        let a = p(&qn, name);
        let b = p(&with(&m, &qn, changes), name);
        [b[0] - a[0], b[1] - a[1], b[2] - a[2]]
    };
    for g in ["lumbar", "thoracic", "upper_thoracic", "neck"] {
        // Flexion: forward; lateral bending: to the right (-y); axial rotation: to the left.
        assert!(
            moved(&[(&format!("{g}_flexion"), 0.15)], "head_top")[0] > 0.01,
            "{g} flexion"
        );
        assert!(
            moved(&[(&format!("{g}_lateral_bending"), 0.15)], "head_top")[1] < -0.01,
            "{g} lateral bending"
        );
    }
    for g in ["lumbar", "thoracic", "upper_thoracic"] {
        let d = moved(&[(&format!("{g}_axial_rotation"), 0.15)], "r_shoulder");
        assert!(
            d[0] > 0.01,
            "{g} axial rotation turns the front to the left: {d:?}"
        );
    }
    // Neck axial rotation (+ = to the left): a point in front of the face moves to +y.
    let head_link = idx(&m, "neck_flexion");
    let face = |q: &[f64]| {
        let mut d = Data::<f64>::new(&m);
        forward_kinematics(&m, &mut d, q);
        // Frame(neck_flexion): x up the head, z = the flexion axis (left), so y is forward.
        point_position(&d, head_link, &[0.12, 0.1, 0.0]).0
    };
    let f0 = face(&qn);
    assert!(f0[0] > 0.09, "head frame y points forward: {f0:?}");
    let f1 = face(&with(&m, &qn, &[("neck_axial_rotation", 0.5)]));
    assert!(
        f1[1] > f0[1] + 0.04,
        "neck rotation turns the face to the left: {f0:?} -> {f1:?}"
    );

    // Shoulder girdle.
    assert!(moved(&[("r_clavicle_elevation", 0.3)], "r_shoulder")[2] > 0.03);
    assert!(moved(&[("l_clavicle_elevation", 0.3)], "l_shoulder")[2] > 0.03);
    assert!(moved(&[("r_clavicle_protraction", 0.3)], "r_shoulder")[0] > 0.03);
    assert!(moved(&[("l_clavicle_retraction", 0.3)], "l_shoulder")[0] < -0.03);
    // Abduction: the hand moves laterally and up.
    let d = moved(&[("r_shoulder_abduction", 0.5)], "r_hand");
    assert!(d[1] < -0.1 && d[2] > 0.03, "{d:?}");
    let d = moved(&[("l_shoulder_abduction", 0.5)], "l_hand");
    assert!(d[1] > 0.1 && d[2] > 0.03, "{d:?}");
    // Internal rotation with the elbow at 90 deg swings the hand medially.
    let bent = with(
        &m,
        &qn,
        &[
            ("r_elbow_flexion", std::f64::consts::FRAC_PI_2),
            ("l_elbow_flexion", std::f64::consts::FRAC_PI_2),
        ],
    );
    let rot = |name: &str, pt: &str| {
        let a = p(&bent, pt);
        let b = p(&with(&m, &bent, &[(name, 0.5)]), pt);
        b[1] - a[1]
    };
    assert!(rot("r_shoulder_rotation", "r_hand") > 0.1);
    assert!(rot("l_shoulder_rotation", "l_hand") < -0.1);
    // Wrist flexion moves the fingertip to the palm side (medially at q = 0); ulnar
    // deviation moves it backward; pronation of a flexed wrist turns the palm backward.
    assert!(moved(&[("r_wrist_flexion", 0.5)], "r_fingertip")[1] > 0.05);
    assert!(moved(&[("l_wrist_flexion", 0.5)], "l_fingertip")[1] < -0.05);
    assert!(moved(&[("r_wrist_deviation", 0.4)], "r_fingertip")[0] < -0.03);
    assert!(moved(&[("l_wrist_deviation", 0.4)], "l_fingertip")[0] < -0.03);
    for side in ["r", "l"] {
        let q = with(
            &m,
            &qn,
            &[
                (&format!("{side}_wrist_flexion"), 0.6),
                (
                    &format!("{side}_forearm_pronation"),
                    std::f64::consts::FRAC_PI_2,
                ),
            ],
        );
        let tip = p(&q, &format!("{side}_fingertip"));
        let wrist = p(&q, &format!("{side}_wrist"));
        assert!(
            tip[0] - wrist[0] < -0.05,
            "{side} pronation: palm faces backward"
        );
    }
}

/// The mirror image (y -> -y) of posture `q`: sagittal DOFs unchanged, lateral bending and
/// axial rotation negated, left and right arms swapped.
fn mirror_posture(m: &Model, q: &[f64]) -> Vec<f64> {
    let mut out = q.to_vec();
    for g in SPINE_GROUPS {
        for dof in ["axial_rotation", "lateral_bending"] {
            let i = idx(m, &format!("{g}_{dof}"));
            out[i] = -q[i];
        }
    }
    let (rp, lr) = (
        idx(m, "r_clavicle_protraction"),
        idx(m, "l_clavicle_retraction"),
    );
    out[lr] = -q[rp];
    out[rp] = -q[lr];
    for j in ARM_JOINTS {
        let (r, l) = (idx(m, &format!("r_{j}")), idx(m, &format!("l_{j}")));
        out[l] = q[r];
        out[r] = q[l];
    }
    out
}

#[test]
fn left_and_right_senses_are_mirror_images() {
    let m = model();
    let mut rng = Rng(7);
    for _ in 0..20 {
        let q = rng.posture(&m);
        let qm = mirror_posture(&m, &q);
        for p in &m.points {
            let mirrored_name = match p.name.strip_prefix("r_") {
                Some(rest) => format!("l_{rest}"),
                None => match p.name.strip_prefix("l_") {
                    Some(rest) => format!("r_{rest}"),
                    None => p.name.clone(),
                },
            };
            let a = point(&m, &q, &p.name);
            let b = point(&m, &qm, &mirrored_name);
            for (x, y) in a.iter().zip([b[0], -b[1], b[2]]) {
                assert!((x - y).abs() < 1e-9, "{}: {a:?} vs mirrored {b:?}", p.name);
            }
        }
        // The mirrored posture is within the limits too.
        for (j, v) in m.joints.iter().zip(&qm) {
            assert!(
                j.q_lower - 1e-12 <= *v && *v <= j.q_upper + 1e-12,
                "{}",
                j.name
            );
        }
    }
}

#[test]
fn neutral_and_forward_bent_postures_are_within_torque_limits() {
    let m = model();
    let n = m.dof();
    let zero = vec![0.0; n];
    let mut d = Data::<f64>::new(&m);
    let bent = with(
        &m,
        &m.q_natural(),
        &[
            ("lumbar_flexion", 0.87),
            ("thoracic_flexion", 0.34),
            ("upper_thoracic_flexion", 0.17),
            ("r_shoulder_flexion", 1.57),
            ("l_shoulder_flexion", 1.57),
        ],
    );
    for q in [m.q_natural(), bent] {
        let tau = inverse_dynamics(&m, &mut d, &q, &zero, &zero, &[]).to_vec();
        for (j, t) in m.joints.iter().zip(&tau) {
            assert!(
                t.is_finite() && *t > 0.8 * j.tau_lower && *t < 0.8 * j.tau_upper,
                "{}: gravity torque {t} vs [{}, {}]",
                j.name,
                j.tau_lower,
                j.tau_upper
            );
        }
    }
    // Forward bending needs extension (negative) torque at the lumbar group: statically
    // tau = -g sum m_i x_i over the links it carries (the flexion axis is world +y through
    // x = 0 when the lumbar rotation and lateral bending are 0).
    let bent_lumbar = with(&m, &m.q_natural(), &[("lumbar_flexion", 0.6)]);
    let lf = idx(&m, "lumbar_flexion");
    let tau = inverse_dynamics(&m, &mut d, &bent_lumbar, &zero, &zero, &[])[lf];
    let moment: f64 = (0..n)
        .filter(|&j| m.supports(lf, j))
        .map(|j| m.links[j].mass * point_position(&d, j, &m.links[j].com).0[0])
        .sum();
    assert!(
        (tau + 9.81 * moment).abs() < 1e-9 * tau.abs(),
        "lumbar torque {tau} vs {}",
        -9.81 * moment
    );
    assert!(tau < -30.0, "lumbar torque {tau}");
}

// ----------------------------------------------------------------------------- collision

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Distance between segments p1-q1 and p2-q2 (Ericson, Real-Time Collision Detection, 5.1.9).
fn segment_distance(p1: [f64; 3], q1: [f64; 3], p2: [f64; 3], q2: [f64; 3]) -> f64 {
    let d1 = sub(q1, p1);
    let d2 = sub(q2, p2);
    let r = sub(p1, p2);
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
            let denom = a * e - b * b;
            let mut s = if denom > eps {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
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
    let g = sub(c1, c2);
    dot(g, g).sqrt()
}

/// A shape in world coordinates as a segment (a sphere is a degenerate one) and a radius.
fn world_shape(d: &Data<f64>, link: usize, s: &Shape) -> ([f64; 3], [f64; 3], f64) {
    match s {
        Shape::Sphere { center, radius } => {
            let c = point_position(d, link, center).0;
            (c, c, *radius)
        }
        Shape::Capsule { a, b, radius } => (
            point_position(d, link, a).0,
            point_position(d, link, b).0,
            *radius,
        ),
    }
}

/// Smallest signed clearance (distance minus radii) over the model's self-collision pairs.
fn clearances(m: &Model, q: &[f64]) -> Vec<(String, f64)> {
    let mut d = Data::<f64>::new(m);
    forward_kinematics(m, &mut d, q);
    m.self_collision
        .iter()
        .map(|pair| {
            let mut best = f64::INFINITY;
            for sa in &m.links[pair.0].shapes {
                for sb in &m.links[pair.1].shapes {
                    let (a0, a1, ra) = world_shape(&d, pair.0, sa);
                    let (b0, b1, rb) = world_shape(&d, pair.1, sb);
                    best = best.min(segment_distance(a0, a1, b0, b1) - ra - rb);
                }
            }
            (
                format!("{} / {}", m.joints[pair.0].name, m.joints[pair.1].name),
                best,
            )
        })
        .collect()
}

#[test]
fn segment_distance_is_right() {
    let d = segment_distance(
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.5, 1.0, -1.0],
        [0.5, 1.0, 1.0],
    );
    assert!((d - 1.0).abs() < 1e-12);
    let d = segment_distance(
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [3.0, 0.0, 0.0],
    );
    assert!((d - 1.0).abs() < 1e-12);
    let d = segment_distance(
        [0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [1.0, 1.0, 0.0],
    );
    assert!((d - 2f64.sqrt()).abs() < 1e-12);
    let d = segment_distance(
        [0.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 0.0, 0.0],
    );
    assert!(d.abs() < 1e-12);
}

#[test]
fn no_self_collision_at_the_natural_posture() {
    let m = model();
    assert_eq!(m.self_collision.len(), 12);
    for q in [m.q_natural(), vec![0.0; m.dof()]] {
        for (pair, c) in clearances(&m, &q) {
            assert!(c > 0.0, "{pair} intersects by {} m at {q:?}", -c);
        }
    }
    // At q_natural the forearms and hands clear the trunk by at least 3 cm.
    let min = clearances(&m, &m.q_natural())
        .iter()
        .map(|c| c.1)
        .fold(f64::INFINITY, f64::min);
    assert!(min > 0.03, "smallest clearance {min} m");
    // The check can fail: the right forearm folded across the belly hits the trunk, and
    // the two hands brought together touch.
    let across = with(
        &m,
        &m.q_natural(),
        &[
            ("r_shoulder_abduction", -0.1),
            ("r_shoulder_rotation", 1.2),
            ("r_elbow_flexion", 1.6),
        ],
    );
    assert!(clearances(&m, &across)
        .iter()
        .any(|(pair, c)| pair.starts_with("r_forearm_pronation / ")
            && pair.ends_with("_flexion")
            && *c < 0.0));
    let clasp = with(
        &m,
        &m.q_natural(),
        &[
            ("r_shoulder_abduction", -0.1),
            ("l_shoulder_abduction", -0.1),
            ("r_shoulder_flexion", 1.2),
            ("l_shoulder_flexion", 1.2),
            ("r_shoulder_rotation", 0.9),
            ("l_shoulder_rotation", 0.9),
            ("r_elbow_flexion", 0.6),
            ("l_elbow_flexion", 0.6),
        ],
    );
    assert!(
        clearances(&m, &clasp)
            .iter()
            .any(|(pair, c)| pair == "r_wrist_deviation / l_wrist_deviation" && *c < 0.0),
        "{:?}",
        clearances(&m, &clasp)
    );
}

/// The q = 0 geometry stated in the model file's comments (heights above the hip centres).
#[test]
fn documented_geometry_at_q_zero() {
    let m = model();
    let q = vec![0.0; m.dof()];
    let mut d = Data::<f64>::new(&m);
    forward_kinematics(&m, &mut d, &q);
    let close = |a: [f64; 3], b: [f64; 3], what: &str| {
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() < 1e-4, "{what}: {a:?} vs documented {b:?}");
        }
    };
    let origin = |name: &str| d.world_translation[idx(&m, name)].0;
    let com = |name: &str| {
        let j = idx(&m, name);
        point_position(&d, j, &m.links[j].com).0
    };
    close(origin("lumbar_flexion"), [0.0, 0.0, 0.100], "L5/S1");
    close(origin("thoracic_flexion"), [0.0, 0.0, 0.260], "T12/L1");
    close(origin("upper_thoracic_flexion"), [0.0, 0.0, 0.400], "T6/T7");
    close(origin("neck_flexion"), [0.0, 0.0, 0.575], "C7/T1");
    close(
        origin("r_shoulder_abduction"),
        [0.0, -0.180, 0.430],
        "right shoulder joint centre",
    );
    close(
        origin("l_shoulder_abduction"),
        [0.0, 0.180, 0.430],
        "left shoulder joint centre",
    );
    close(
        point(&m, &q, "r_elbow"),
        [0.0, -0.180, 0.1483],
        "right elbow",
    );
    close(
        point(&m, &q, "r_wrist"),
        [0.0, -0.180, -0.1206],
        "right wrist",
    );
    close(
        point(&m, &q, "r_shoulder"),
        [0.0, -0.200, 0.500],
        "right acromion",
    );
    close(point(&m, &q, "head_top"), [0.0, 0.0, 0.8179], "vertex");
    close(com("lumbar_flexion"), [0.0, 0.0, 0.0532], "lower trunk COM");
    close(
        com("thoracic_flexion"),
        [0.0, 0.0, 0.2483],
        "middle trunk COM",
    );
    close(
        com("upper_thoracic_flexion"),
        [0.0, 0.0, 0.4519],
        "upper trunk COM",
    );
    close(com("neck_flexion"), [0.0, 0.0, 0.6964], "head COM");
    close(
        com("r_shoulder_rotation"),
        [0.0, -0.180, 0.430 - 0.5772 * 0.2817],
        "upper arm COM",
    );
    close(
        com("r_forearm_pronation"),
        [0.0, -0.180, 0.1483 - 0.4574 * 0.2689],
        "forearm COM",
    );
    close(
        com("r_wrist_deviation"),
        [0.0, -0.180, -0.1206 - 0.79 * 0.0862],
        "hand COM",
    );
    // Principal moments along the world axes at q = 0: I = m (r L)^2 with de Leva's radii
    // (sagittal about x, transverse about y, longitudinal about z; forearm and hand in
    // neutral rotation have sagittal and transverse swapped).
    let world_inertia = |name: &str| {
        let j = idx(&m, name);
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
    let segments: [(&str, f64, f64, [f64; 3]); 10] = [
        ("neck_flexion", HEAD_NECK, 0.2429, [0.303, 0.315, 0.261]),
        (
            "upper_thoracic_flexion",
            UPPER_TRUNK,
            0.1707,
            [0.716, 0.454, 0.659],
        ),
        (
            "thoracic_flexion",
            MIDDLE_TRUNK,
            0.2155,
            [0.482, 0.383, 0.468],
        ),
        ("lumbar_flexion", LOWER_TRUNK, 0.1457, [0.615, 0.551, 0.587]),
        (
            "r_shoulder_rotation",
            UPPER_ARM,
            0.2817,
            [0.285, 0.269, 0.158],
        ),
        (
            "l_shoulder_rotation",
            UPPER_ARM,
            0.2817,
            [0.285, 0.269, 0.158],
        ),
        (
            "r_forearm_pronation",
            FOREARM,
            0.2689,
            [0.265, 0.276, 0.121],
        ),
        (
            "l_forearm_pronation",
            FOREARM,
            0.2689,
            [0.265, 0.276, 0.121],
        ),
        ("r_wrist_deviation", HAND, 0.0862, [0.513, 0.628, 0.401]),
        ("l_wrist_deviation", HAND, 0.0862, [0.513, 0.628, 0.401]),
    ];
    for (name, fraction, length, radii) in segments {
        let w = world_inertia(name);
        for (a, (row, r)) in w.iter().zip(radii).enumerate() {
            let expected = fraction * BODY_MASS * (r * length).powi(2);
            assert!(
                (row[a] - expected).abs() < 1e-6 * expected.max(1e-3),
                "{name}: I[{a}][{a}] = {} vs {expected}",
                row[a]
            );
            for (b, v) in row.iter().enumerate() {
                if a != b {
                    assert!(v.abs() < 1e-9, "{name}: product of inertia {v}");
                }
            }
        }
    }
}
