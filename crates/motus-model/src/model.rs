//! The immutable model: a kinematic tree of Denavit-Hartenberg joints with rigid links.
//!
//! Convention (Wang et al. 2005, eq. 2; standard DH): joint `j` produces frame(j) from
//! the frame of its parent joint (or the fixed world frame for the base) by
//!
//! ```text
//! T_j = Rz(theta_j) Tz(d_j) Tx(a_j) Rx(alpha_j),  p_parent = T_j p_j
//! revolute:  theta_j = theta0_j + q_j,  d_j = d0_j
//! prismatic: theta_j = theta0_j,        d_j = d0_j + q_j
//! ```
//!
//! so joint `j` rotates about (slides along) the z axis of its parent's frame, and
//! link `j` is rigidly attached to frame(j). Indices are 0-based; parents precede
//! children. SI units: m, kg, kg m^2, rad, N m (N for prismatic joints).

/// Kind of a single-DOF joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    Revolute,
    Prismatic,
}

/// A collision shape fixed to a link, in frame(link) coordinates.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    Sphere {
        center: [f64; 3],
        radius: f64,
    },
    /// The set of points within `radius` of the segment from `a` to `b`.
    Capsule {
        a: [f64; 3],
        b: [f64; 3],
        radius: f64,
    },
}

/// Mass properties of the link attached to frame(j).
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// kg
    pub mass: f64,
    /// Centre of mass in frame(j) coordinates, m.
    pub com: [f64; 3],
    /// Rotational inertia about the centre of mass in frame(j) axes, kg m^2.
    pub inertia: [[f64; 3]; 3],
    /// Collision geometry (may be empty).
    pub shapes: Vec<Shape>,
}

/// One joint and its limits.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    /// Index of the parent joint, `None` for the world frame.
    pub parent: Option<usize>,
    pub theta0: f64,
    pub d0: f64,
    pub a: f64,
    pub alpha: f64,
    /// Position limits q^L, q^U (eq. 19).
    pub q_lower: f64,
    pub q_upper: f64,
    /// |qd| <= velocity_limit (infinite when not given).
    pub velocity_limit: f64,
    /// Torque limits tau^L, tau^U (eq. 20).
    pub tau_lower: f64,
    pub tau_upper: f64,
    /// Natural posture q^N (eqs. 7, 11).
    pub q_natural: f64,
    /// Stiffness K of the term K (q - q^N) in eq. (7).
    pub stiffness: f64,
    /// Whether an actuator drives the joint. An unactuated joint (a floating base's
    /// joints) has infinite torque limits and no stiffness; its generalized force in
    /// eq. (7) must be zero, which is the optimal-control layer's to impose: the dynamics
    /// functions compute tau for every joint alike.
    pub actuated: bool,
}

/// A named point of interest (hand, marker, tool point) fixed on a link.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    pub name: String,
    pub link: usize,
    /// Position in frame(link) coordinates, m.
    pub position: [f64; 3],
}

/// A pair of links whose collision shapes must not intersect.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CollisionPair(pub usize, pub usize);

/// The model: topology, DH parameters, inertias, limits. Immutable once built.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub name: String,
    pub joints: Vec<Joint>,
    pub links: Vec<Link>,
    pub points: Vec<Point>,
    /// Gravity acceleration in world coordinates, m/s^2 (world +z up: (0, 0, -9.81)).
    pub gravity: [f64; 3],
    pub self_collision: Vec<CollisionPair>,
    /// Free-text description of sources and units, carried through from the file.
    pub description: String,
}

impl Model {
    /// Number of degrees of freedom (= joints = moving links).
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    pub fn total_mass(&self) -> f64 {
        self.links.iter().map(|l| l.mass).sum()
    }

    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    pub fn point_index(&self, name: &str) -> Option<usize> {
        self.points.iter().position(|p| p.name == name)
    }

    /// Whether joint `ancestor` lies on the path from the world to link `link` (inclusive).
    pub fn supports(&self, ancestor: usize, link: usize) -> bool {
        let mut k = Some(link);
        while let Some(j) = k {
            if j == ancestor {
                return true;
            }
            k = self.joints[j].parent;
        }
        false
    }

    /// Parent indices as a flat array (`usize::MAX` for the world).
    pub fn parents(&self) -> Vec<usize> {
        self.joints
            .iter()
            .map(|j| j.parent.unwrap_or(usize::MAX))
            .collect()
    }

    pub fn q_natural(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.q_natural).collect()
    }

    /// Indices of the actuated joints, ascending.
    pub fn actuated_joints(&self) -> Vec<usize> {
        (0..self.dof())
            .filter(|&j| self.joints[j].actuated)
            .collect()
    }

    /// Indices of the unactuated joints (`actuated = false`), ascending.
    pub fn unactuated_joints(&self) -> Vec<usize> {
        (0..self.dof())
            .filter(|&j| !self.joints[j].actuated)
            .collect()
    }

    /// Whether every joint is actuated (a fixed-base model).
    pub fn is_fully_actuated(&self) -> bool {
        self.joints.iter().all(|j| j.actuated)
    }
}
