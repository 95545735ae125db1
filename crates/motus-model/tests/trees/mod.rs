//! Test models shared by `identities.rs` and `derivatives.rs`: random valid kinematic
//! trees, the 7-DOF reference chain of `shared/reference/dh_chain_7dof.json`, random
//! states, and a small deterministic random number generator.
#![allow(dead_code)]

use motus_model::file::{build_model, InertiaSpec, JointSpec, LinkSpec, ModelSpec, PointSpec};
use motus_model::{builtin, builtin_names, ExternalForce, JointKind, Model};
use proptest::prelude::*;
use std::f64::consts::PI;

/// Deterministic pseudo-random numbers (SplitMix64).
#[derive(Debug, Clone)]
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    pub fn vec(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.range(lo, hi)).collect()
    }
}

/// A random rotation matrix (from a uniformly random unit quaternion).
fn random_rotation(rng: &mut Rng) -> [[f64; 3]; 3] {
    let (u1, u2, u3) = (rng.unit(), rng.unit(), rng.unit());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let (w, x, y, z) = (
        a * (2.0 * PI * u2).sin(),
        a * (2.0 * PI * u2).cos(),
        b * (2.0 * PI * u3).sin(),
        b * (2.0 * PI * u3).cos(),
    );
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// A random rotational inertia about the centre of mass: principal moments
/// (b + c, a + c, a + b) of positive second moments a, b, c of a mass distribution
/// (so the triangle inequality holds), in randomly rotated axes.
fn random_inertia(rng: &mut Rng, mass: f64) -> [[f64; 3]; 3] {
    let s: Vec<f64> = (0..3).map(|_| mass * rng.range(2e-4, 2e-2)).collect();
    let p = [s[1] + s[2], s[0] + s[2], s[0] + s[1]];
    let r = random_rotation(rng);
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| r[i][k] * p[k] * r[j][k]).sum();
        }
    }
    // Exactly symmetric.
    for i in 0..3 {
        for j in 0..i {
            m[i][j] = m[j][i];
        }
    }
    m
}

/// A random valid tree of `n` joints: random parents (a joint's parent is any earlier
/// joint or the world), revolute and prismatic joints, random DH parameters, masses,
/// centres of mass, inertias, stiffnesses and natural postures, random gravity, and
/// one point on a random link. A few non-leaf links are massless intermediate frames.
pub fn random_tree(n: usize, seed: u64) -> Model {
    let mut rng = Rng(seed);
    let mut parents = vec![None; n];
    for (j, p) in parents.iter_mut().enumerate().skip(1) {
        if rng.unit() > 0.1 {
            // Prefer recent joints so that trees are reasonably deep.
            let back = 1 + rng.below(j.min(4));
            *p = Some(j - back.min(j));
            if rng.unit() < 0.25 {
                *p = Some(rng.below(j));
            }
        }
    }
    let has_child: Vec<bool> = (0..n).map(|j| parents.contains(&Some(j))).collect();
    let joints = (0..n)
        .map(|j| {
            let prismatic = rng.unit() < 0.2;
            let massless = has_child[j] && rng.unit() < 0.15;
            let link = if massless {
                None
            } else {
                let mass = rng.range(0.2, 5.0);
                Some(LinkSpec {
                    mass,
                    com: [
                        rng.range(-0.2, 0.2),
                        rng.range(-0.2, 0.2),
                        rng.range(-0.2, 0.2),
                    ],
                    inertia: InertiaSpec::Matrix(random_inertia(&mut rng, mass)),
                    shapes: vec![],
                })
            };
            JointSpec {
                name: format!("j{j}"),
                kind: if prismatic {
                    JointKind::Prismatic
                } else {
                    JointKind::Revolute
                },
                parent: parents[j].map(|p| format!("j{p}")),
                theta0: rng.range(-PI, PI),
                d0: rng.range(-0.3, 0.3),
                a: rng.range(-0.3, 0.3),
                alpha: rng.range(-PI, PI),
                limits: None,
                velocity_limit: None,
                torque_limits: None,
                q_natural: rng.range(-0.5, 0.5),
                stiffness: if rng.unit() < 0.3 {
                    rng.range(0.0, 20.0)
                } else {
                    0.0
                },
                actuated: true,
                link,
            }
        })
        .collect();
    let tip = rng.below(n);
    let gravity = if rng.unit() < 0.5 {
        [0.0, 0.0, -9.81]
    } else {
        [
            rng.range(-5.0, 5.0),
            rng.range(-5.0, 5.0),
            rng.range(-10.0, 0.0),
        ]
    };
    let spec = ModelSpec {
        name: format!("random_tree_{n}_{seed}"),
        description: String::new(),
        gravity,
        reference_stature: None,
        reference_mass: None,
        joints,
        points: vec![PointSpec {
            name: "tip".into(),
            link: format!("j{tip}"),
            position: [
                rng.range(-0.2, 0.2),
                rng.range(-0.2, 0.2),
                rng.range(-0.2, 0.2),
            ],
        }],
        self_collision: vec![],
    };
    build_model(&spec, "random tree").expect("random trees are valid models")
}

/// Proptest strategy: a random tree of 1 to `max_joints` joints.
pub fn any_tree(max_joints: usize) -> impl Strategy<Value = Model> {
    (1..=max_joints, any::<u64>()).prop_map(|(n, seed)| random_tree(n, seed))
}

/// The 7-joint DH chain of the Pinocchio reference data (6 revolute + 1 prismatic,
/// gravity, stiffness on three joints), built through the model-file path.
pub fn reference_chain() -> Model {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/reference/dh_chain_7dof.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let root: serde_json::Value = serde_json::from_str(&text).expect("reference JSON");
    let m = &root["model"];
    let joints_json = m["joints"].as_array().expect("joints");
    let f = |v: &serde_json::Value| v.as_f64().expect("number");
    let arr3 = |v: &serde_json::Value| {
        let a = v.as_array().expect("array");
        [f(&a[0]), f(&a[1]), f(&a[2])]
    };
    let name_of = |i: i64| {
        joints_json[i as usize]["name"]
            .as_str()
            .unwrap()
            .to_string()
    };
    let joints = joints_json
        .iter()
        .map(|j| {
            let rows = j["inertia"].as_array().unwrap();
            JointSpec {
                name: j["name"].as_str().unwrap().to_string(),
                kind: if j["type"] == "prismatic" {
                    JointKind::Prismatic
                } else {
                    JointKind::Revolute
                },
                parent: match j["parent"].as_i64().unwrap() {
                    -1 => None,
                    p => Some(name_of(p)),
                },
                theta0: f(&j["theta0"]),
                d0: f(&j["d0"]),
                a: f(&j["a"]),
                alpha: f(&j["alpha"]),
                limits: None,
                velocity_limit: None,
                torque_limits: None,
                q_natural: f(&j["qN"]),
                stiffness: f(&j["K"]),
                actuated: true,
                link: Some(LinkSpec {
                    mass: f(&j["mass"]),
                    com: arr3(&j["com"]),
                    inertia: InertiaSpec::Matrix([arr3(&rows[0]), arr3(&rows[1]), arr3(&rows[2])]),
                    shapes: vec![],
                }),
            }
        })
        .collect();
    let points = m["tips"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| PointSpec {
            name: t["name"].as_str().unwrap().to_string(),
            link: name_of(t["link"].as_i64().unwrap()),
            position: arr3(&t["point"]),
        })
        .collect();
    let spec = ModelSpec {
        name: "dh_chain_7dof".into(),
        description: String::new(),
        gravity: arr3(&m["gravity"]),
        reference_stature: None,
        reference_mass: None,
        joints,
        points,
        self_collision: vec![],
    };
    build_model(&spec, "dh_chain_7dof.json").expect("valid reference model")
}

/// Every built-in model, the 7-DOF reference chain and a few fixed random trees.
pub fn fixed_models() -> Vec<Model> {
    let mut v: Vec<Model> = builtin_names()
        .into_iter()
        .map(|n| builtin(n).expect("built-in model loads"))
        .collect();
    v.push(reference_chain());
    for (n, seed) in [(1, 11), (5, 12), (17, 13), (40, 14)] {
        v.push(random_tree(n, seed));
    }
    v
}

/// A random state: q within the joint limits (or +-1.5 where unlimited), qd and qdd
/// of moderate size.
pub fn random_state(model: &Model, rng: &mut Rng) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let q = model
        .joints
        .iter()
        .map(|j| {
            let (lo, hi) = (j.q_lower.max(-1.5), j.q_upper.min(1.5));
            if lo < hi {
                rng.range(lo, hi)
            } else {
                0.5 * (j.q_lower + j.q_upper)
            }
        })
        .collect();
    let n = model.dof();
    (q, rng.vec(n, -2.0, 2.0), rng.vec(n, -3.0, 3.0))
}

/// A random state and, `with_forces`, two random external forces (else none).
pub fn random_state_and_forces(
    model: &Model,
    rng: &mut Rng,
    with_forces: bool,
) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<ExternalForce>) {
    let (q, qd, qdd) = random_state(model, rng);
    let ext = if with_forces {
        random_forces(model, rng)
    } else {
        vec![]
    };
    (q, qd, qdd, ext)
}

/// Two random external point forces on random links.
pub fn random_forces(model: &Model, rng: &mut Rng) -> Vec<ExternalForce> {
    (0..2)
        .map(|_| ExternalForce {
            link: rng.below(model.dof()),
            point: [
                rng.range(-0.2, 0.2),
                rng.range(-0.2, 0.2),
                rng.range(-0.2, 0.2),
            ],
            force: [
                rng.range(-30.0, 30.0),
                rng.range(-30.0, 30.0),
                rng.range(-30.0, 30.0),
            ],
        })
        .collect()
}

/// A copy of the model with every stiffness set to zero.
pub fn without_stiffness(model: &Model) -> Model {
    let mut m = model.clone();
    m.joints.iter_mut().for_each(|j| j.stiffness = 0.0);
    m
}

/// Largest absolute value.
pub fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}
