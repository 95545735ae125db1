//! The task file as a person writes it (`docs/task-format.md` has every key, unit and
//! default), and the method settings that a command line or a caller may put in place
//! of the file's before the task is validated ([`MethodOverrides`]).

use crate::discretization::DiscretizationKind;
use crate::geometry::Obstacle;
use motus_solve::settings::{Backend, HessianMode, LinearSolver};
use serde::Deserialize;

/// Formulation of Table 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Formulation {
    /// State variable elimination (direct shooting): torques are the variables.
    #[serde(rename = "sve")]
    #[cfg_attr(feature = "clap", value(name = "sve"))]
    StateElimination,
    /// Direct collocation: joint profiles and torques are the variables.
    #[serde(rename = "dc")]
    #[cfg_attr(feature = "clap", value(name = "dc"))]
    DirectCollocation,
    /// Differential inclusion: only the joint profiles; torques by inverse dynamics.
    #[serde(rename = "di")]
    #[cfg_attr(feature = "clap", value(name = "di"))]
    DifferentialInclusion,
}

impl Formulation {
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::StateElimination => "sve",
            Self::DirectCollocation => "dc",
            Self::DifferentialInclusion => "di",
        }
    }
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "sve" => Some(Self::StateElimination),
            "dc" => Some(Self::DirectCollocation),
            "di" => Some(Self::DifferentialInclusion),
            _ => None,
        }
    }
    pub const ALL: [Self; 3] = [
        Self::StateElimination,
        Self::DirectCollocation,
        Self::DifferentialInclusion,
    ];
}

#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// Fixed duration T (s).
    #[serde(default)]
    pub duration: Option<f64>,
    /// Bounds of a free final time (eq. 22), s.
    #[serde(default)]
    pub lower: Option<f64>,
    #[serde(default)]
    pub upper: Option<f64>,
    /// Initial guess of a free final time, s (default: mid-point of the bounds).
    #[serde(default)]
    pub guess: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// q(0), one value per joint (eq. 16). Default: the model's natural posture.
    #[serde(default)]
    pub q: Option<Vec<f64>>,
    /// q(0) of named joints, the others from `q` or the natural posture.
    #[serde(default)]
    pub joints: std::collections::BTreeMap<String, f64>,
    /// qd(0); default zeros.
    #[serde(default)]
    pub qd: Option<Vec<f64>>,
    /// Move q(0) to the nearest posture (least squares) that puts the points of the
    /// contacts touching at t = 0 on the ground.
    #[serde(default)]
    pub on_ground: bool,
}

#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PointTarget {
    pub point: String,
    /// World position, m.
    #[serde(deserialize_with = "fixed::position")]
    pub position: [f64; 3],
}

#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct FinalSpec {
    /// q(T), one value per joint (eq. 17); omitted: free.
    #[serde(default)]
    pub q: Option<Vec<f64>>,
    /// qd(T); omitted: free.
    #[serde(default)]
    pub qd: Option<Vec<f64>>,
    /// End-effector points that must reach a position at t = T.
    #[serde(default)]
    pub points: Vec<PointTarget>,
    /// q(T) = q(0), the initial posture after `initial.on_ground` (a motion that comes
    /// back to where it started); not together with `q`.
    #[serde(default)]
    pub return_to_initial: bool,
}

/// Joint positions imposed at one interior time (`[[waypoints]]`).
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WaypointSpec {
    /// Normalized time s = t / T, 0 < s < 1.
    pub time: f64,
    /// q(s T) of named joints, rad or m.
    pub joints: std::collections::BTreeMap<String, f64>,
}

/// One term of the weighted-sum objective (eq. 14).
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(tag = "term", rename_all = "snake_case", deny_unknown_fields)]
pub enum TermSpec {
    /// T (eq. 21).
    Time {
        #[serde(default = "one")]
        weight: f64,
    },
    /// Integral of sum tau_j^2 (N^2 m^2 s), or of (tau_j / tau_max_j)^2 when normalized.
    Effort {
        #[serde(default = "one")]
        weight: f64,
        #[serde(default)]
        normalized: bool,
    },
    /// Integral of sum w_j (q_j - q^N_j)^2 (eq. 11).
    JointDisplacement {
        #[serde(default = "one")]
        weight: f64,
        #[serde(default)]
        joint_weights: Option<Vec<f64>>,
    },
    /// Integral of sum_i (m_i g)^2 (h_i(q) - h_i(q(0)))^2 (eq. 12).
    DeltaPotentialEnergy {
        #[serde(default = "one")]
        weight: f64,
    },
    /// Integral of the discomfort of eq. (13) (Marler 2004), with joint-limit penalties.
    Discomfort {
        #[serde(default = "one")]
        weight: f64,
        #[serde(default)]
        joint_weights: Option<Vec<f64>>,
    },
    /// Integral of (y_p - y_des(x_p))^2 with y_des the straight line through the start and
    /// end positions of `point` (the paper's case 3, eq. 43), world x-y plane.
    LineTracking {
        #[serde(default = "one")]
        weight: f64,
        point: String,
    },
    /// Integral of sum_p |F_p|^2 / (m g)^2 over the contact points in touch.
    ContactForces {
        #[serde(default = "one")]
        weight: f64,
    },
}

fn one() -> f64 {
    1.0
}

#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JointBound {
    pub joint: String,
    #[serde(default)]
    pub lower: Option<f64>,
    #[serde(default)]
    pub upper: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PointBound {
    pub point: String,
    /// "x", "y" or "z" (world).
    pub axis: String,
    #[serde(default)]
    pub lower: Option<f64>,
    #[serde(default)]
    pub upper: Option<f64>,
}

fn yes() -> bool {
    true
}

#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ConstraintSpec {
    /// Joint position limits of the model (eq. 19).
    #[serde(default = "yes")]
    pub joint_limits: bool,
    /// Torque limits of the model (eq. 20).
    #[serde(default = "yes")]
    pub torque_limits: bool,
    /// Velocity limits of the model.
    #[serde(default = "yes")]
    pub velocity_limits: bool,
    /// |qdd_j| <= value (rad/s^2), for every joint.
    #[serde(default)]
    pub acceleration_limit: Option<f64>,
    /// Point-wise joint bounds such as |q2(t)| <= 2 (eq. 42).
    #[serde(default)]
    pub joint_bounds: Vec<JointBound>,
    /// Point-wise end-effector bounds (eq. 18).
    #[serde(default)]
    pub point_bounds: Vec<PointBound>,
    /// Enforce the model's self-collision pairs.
    #[serde(default = "yes")]
    pub self_collision: bool,
    /// Smallest allowed clearance between collision shapes, m.
    #[serde(default)]
    pub collision_margin: f64,
}

impl Default for ConstraintSpec {
    fn default() -> Self {
        Self {
            joint_limits: true,
            torque_limits: true,
            velocity_limits: true,
            acceleration_limit: None,
            joint_bounds: vec![],
            point_bounds: vec![],
            self_collision: true,
            collision_margin: 0.0,
        }
    }
}

#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LoadSpec {
    /// Joint (link) name the force acts on.
    pub link: String,
    /// Point of application in frame(link) coordinates, m.
    #[serde(default, deserialize_with = "fixed::point")]
    pub point: [f64; 3],
    /// Force in world coordinates, N.
    #[serde(deserialize_with = "fixed::force")]
    pub force: [f64; 3],
}

#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MethodSpec {
    #[serde(default = "default_formulation")]
    pub formulation: Formulation,
    #[serde(default = "default_discretization")]
    pub discretization: DiscretizationKind,
    #[serde(default = "default_intervals")]
    pub intervals: usize,
    /// B-spline control points per joint (default: intervals / 2 + 3, at least 4).
    #[serde(default)]
    pub control_points: Option<usize>,
    /// RK4 steps per interval in state variable elimination.
    #[serde(default = "default_substeps")]
    pub shooting_substeps: usize,
    #[serde(default)]
    pub hessian: HessianMode,
    #[serde(default)]
    pub linear_solver: LinearSolver,
    /// The NLP solver.
    #[serde(default)]
    pub solver: Backend,
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    #[serde(default = "default_max_iterations")]
    pub max_iterations: usize,
    /// Wall-clock limit of the solve, s.
    #[serde(default)]
    pub time_limit: Option<f64>,
    /// The default initial guess (see [`crate::strategy::guess`]).
    #[serde(default)]
    pub guess: GuessChoice,
    /// Coarser meshes solved first (see [`Continuation`]).
    #[serde(default)]
    pub continuation: Continuation,
    /// With obstacles, solve first without them (on the first mesh) and warm-start the
    /// solve with them from that motion.
    #[serde(default = "default_true")]
    pub obstacle_continuation: bool,
}

/// Coarse-to-fine continuation: which coarser meshes are solved first, each stage
/// starting the next (see [`crate::strategy::solve_task`]).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Continuation {
    /// Coarse stages where they pay (central differences on a fine mesh, see
    /// [`crate::strategy::auto_coarse_meshes`]), and a cold fine solve where a coarse
    /// solution has a state constraint active; `"auto"` in a task file.
    #[default]
    Auto,
    /// These interval counts first, in increasing order; none for `[]` or `"none"`.
    Meshes(Vec<usize>),
}

impl Continuation {
    /// The explicit stages (none for `Auto`, whose stages depend on the mesh).
    pub fn meshes(&self) -> &[usize] {
        match self {
            Continuation::Auto => &[],
            Continuation::Meshes(m) => m,
        }
    }

    /// `"auto"` or `"none"`.
    pub fn from_word(word: &str) -> Result<Self, String> {
        match word {
            "auto" => Ok(Continuation::Auto),
            "none" => Ok(Continuation::Meshes(Vec::new())),
            other => Err(format!(
                "`{other}` is not \"auto\", \"none\" or a list of interval counts"
            )),
        }
    }
}

/// Written as `"auto"`, `"none"` or a list of interval counts.
impl<'de> Deserialize<'de> for Continuation {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Written;
        impl<'de> serde::de::Visitor<'de> for Written {
            type Value = Continuation;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("\"auto\", \"none\" or a list of interval counts")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Continuation, E> {
                Continuation::from_word(v).map_err(E::custom)
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<Continuation, A::Error> {
                let mut stages = Vec::new();
                while let Some(k) = seq.next_element::<usize>()? {
                    stages.push(k);
                }
                Ok(Continuation::Meshes(stages))
            }
        }
        d.deserialize_any(Written)
    }
}

impl serde::Serialize for Continuation {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Continuation::Auto => s.serialize_str("auto"),
            Continuation::Meshes(m) => m.serialize(s),
        }
    }
}

/// How the default initial guess is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum GuessChoice {
    /// `Ik` where it applies and the IK succeeds, else `Linear`.
    #[default]
    Auto,
    /// From q0 to the inverse-kinematics posture at the end-effector targets; needs
    /// targets and no `final.q`, and fails when no posture reaches them.
    Ik,
    /// q linear from q0 to `final.q` (q0 throughout when there is none).
    Linear,
}

fn default_true() -> bool {
    true
}
fn default_formulation() -> Formulation {
    Formulation::DifferentialInclusion
}
fn default_discretization() -> DiscretizationKind {
    DiscretizationKind::CentralDifference
}
fn default_intervals() -> usize {
    50
}
fn default_substeps() -> usize {
    4
}
fn default_tolerance() -> f64 {
    1e-8
}
fn default_max_iterations() -> usize {
    3000
}

impl Default for MethodSpec {
    fn default() -> Self {
        Self {
            formulation: default_formulation(),
            discretization: default_discretization(),
            intervals: default_intervals(),
            control_points: None,
            shooting_substeps: default_substeps(),
            hessian: HessianMode::Auto,
            linear_solver: LinearSolver::Auto,
            solver: Backend::Auto,
            tolerance: default_tolerance(),
            max_iterations: default_max_iterations(),
            time_limit: None,
            guess: GuessChoice::Auto,
            continuation: Continuation::Auto,
            obstacle_continuation: true,
        }
    }
}

/// The task file.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    /// Built-in model name or path (relative to the task file).
    pub model: String,
    #[serde(default)]
    pub description: String,
    /// Scale the model to this stature (m) and body mass (kg); both or neither.
    #[serde(default)]
    pub stature: Option<f64>,
    #[serde(default)]
    pub body_mass: Option<f64>,
    pub time: TimeSpec,
    #[serde(default)]
    pub initial: Option<InitialSpec>,
    #[serde(default, rename = "final")]
    pub final_: FinalSpec,
    /// Joint positions at interior times.
    #[serde(default)]
    pub waypoints: Vec<WaypointSpec>,
    /// Lifting settings for the NIOSH lifting equation; omitted: not a lifting task.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lifting: Option<super::lifting::LiftingSpec>,
    pub objective: Vec<TermSpec>,
    #[serde(default)]
    pub constraints: ConstraintSpec,
    #[serde(default)]
    pub loads: Vec<LoadSpec>,
    /// Obstacles (world frame) the model's collision shapes must stay clear of.
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    /// The ground the contacts stand on.
    #[serde(default)]
    pub ground: GroundSpec,
    /// Model points that touch the ground, and when.
    #[serde(default)]
    pub contacts: Vec<ContactSpec>,
    #[serde(default)]
    pub method: MethodSpec,
}

/// The ground: the horizontal plane z = `height` (world), with Coulomb friction.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GroundSpec {
    /// m.
    #[serde(default)]
    pub height: f64,
    /// Coulomb friction coefficient of the contacts (shoe sole on a floor: about 0.6
    /// to 1).
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// Faces of the pyramid inscribed in the friction cone that bounds each contact
    /// force (4 or more).
    #[serde(default = "default_friction_faces")]
    pub friction_faces: usize,
}

fn default_friction() -> f64 {
    0.8
}
fn default_friction_faces() -> usize {
    4
}

impl Default for GroundSpec {
    fn default() -> Self {
        Self {
            height: 0.0,
            friction: default_friction(),
            friction_faces: default_friction_faces(),
        }
    }
}

/// Points of the model that touch the ground: while in contact they do not move, and
/// each carries a ground reaction force (non-negative normal, inside the friction
/// cone) that enters the equations of motion.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// A name for reports (say `right_foot`); default `contact<i>`.
    #[serde(default)]
    pub name: Option<String>,
    /// Model points (say a foot's heel and metatarsal heads).
    pub points: Vec<String>,
    /// Intervals of normalized time [start, end] (0 <= start < end <= 1) when the
    /// points touch the ground; omitted: the whole motion.
    #[serde(default)]
    pub phases: Option<Vec<[f64; 2]>>,
    /// Friction coefficient of this contact, in place of the ground's.
    #[serde(default)]
    pub friction: Option<f64>,
}

/// Method settings given outside the file (a command line, keyword arguments), put in
/// place of the file's before the task is validated, so that validation happens once
/// and names the key either way.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MethodOverrides {
    pub formulation: Option<Formulation>,
    pub discretization: Option<DiscretizationKind>,
    pub intervals: Option<usize>,
    pub control_points: Option<usize>,
    pub max_iterations: Option<usize>,
    pub time_limit: Option<f64>,
    pub hessian: Option<HessianMode>,
    pub linear_solver: Option<LinearSolver>,
    pub solver: Option<Backend>,
    pub tolerance: Option<f64>,
    pub continuation: Option<Continuation>,
}

impl MethodOverrides {
    /// The `method` keys these overrides set, as written in a task file.
    pub fn keys(&self) -> Vec<&'static str> {
        let set = [
            ("formulation", self.formulation.is_some()),
            ("discretization", self.discretization.is_some()),
            ("intervals", self.intervals.is_some()),
            ("control_points", self.control_points.is_some()),
            ("max_iterations", self.max_iterations.is_some()),
            ("time_limit", self.time_limit.is_some()),
            ("hessian", self.hessian.is_some()),
            ("linear_solver", self.linear_solver.is_some()),
            ("solver", self.solver.is_some()),
            ("tolerance", self.tolerance.is_some()),
            ("continuation", self.continuation.is_some()),
        ];
        set.iter().filter(|(_, s)| *s).map(|(k, _)| *k).collect()
    }
}

impl MethodSpec {
    /// Puts the overrides in place of the file's settings. A finer `intervals` than the
    /// file's B-spline control points allow falls back to the default count of the new
    /// mesh, and a file's continuation list keeps only the stages coarser than the
    /// new mesh, unless the overrides set those too.
    pub fn apply(&mut self, o: &MethodOverrides) {
        if let Some(f) = o.formulation {
            self.formulation = f;
        }
        if let Some(d) = o.discretization {
            self.discretization = d;
        }
        if let Some(n) = o.intervals {
            self.intervals = n;
            if o.control_points.is_none() && self.control_points.is_some_and(|k| k > n + 3) {
                self.control_points = None;
            }
            if o.continuation.is_none() {
                if let Continuation::Meshes(stages) = &mut self.continuation {
                    stages.retain(|&k| k < n);
                }
            }
        }
        if let Some(k) = o.control_points {
            self.control_points = Some(k);
        }
        if let Some(k) = o.max_iterations {
            self.max_iterations = k;
        }
        if let Some(t) = o.time_limit {
            self.time_limit = Some(t);
        }
        if let Some(h) = o.hessian {
            self.hessian = h;
        }
        if let Some(l) = o.linear_solver {
            self.linear_solver = l;
        }
        if let Some(s) = o.solver {
            self.solver = s;
        }
        if let Some(t) = o.tolerance {
            self.tolerance = t;
        }
        if let Some(c) = &o.continuation {
            self.continuation = c.clone();
        }
    }
}

/// The fixed-length arrays of a task file, read so that a wrong length is an error.
mod fixed {
    use motus_model::input::exact_len;
    use serde::Deserializer;

    type Xyz = [f64; 3];
    pub fn position<'de, D: Deserializer<'de>>(d: D) -> Result<Xyz, D::Error> {
        exact_len(d, "position")
    }
    pub fn point<'de, D: Deserializer<'de>>(d: D) -> Result<Xyz, D::Error> {
        exact_len(d, "point")
    }
    pub fn force<'de, D: Deserializer<'de>>(d: D) -> Result<Xyz, D::Error> {
        exact_len(d, "force")
    }
}
