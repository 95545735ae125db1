//! Task files: the optimal control problem of eqs. (10)-(22) as a person writes it.
//!
//! The format, with every key, unit and default, is documented in `docs/task-format.md`.
//! Loading validates the file against the model and returns a [`Problem`]; errors name
//! the file, the key and what is wrong, and unknown keys are errors.

use crate::discretization::DiscretizationKind;
use motus_model::{resolve_model, ExternalForce, Model, ModelError};
use serde::Deserialize;
use std::path::Path;
use std::sync::Arc;

/// A task file that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TaskError {
    #[error("{file}: cannot read the file: {message}")]
    Io { file: String, message: String },
    #[error("{file}: {message}")]
    Syntax { file: String, message: String },
    #[error("{file}: `{key}`: {message}")]
    Invalid {
        file: String,
        key: String,
        message: String,
    },
    #[error("{file}: `model`: {source}")]
    Model { file: String, source: ModelError },
}

/// Formulation of Table 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
pub enum Formulation {
    /// State variable elimination (direct shooting): torques are the variables.
    #[serde(rename = "sve")]
    StateElimination,
    /// Direct collocation: joint profiles and torques are the variables.
    #[serde(rename = "dc")]
    DirectCollocation,
    /// Differential inclusion: only the joint profiles; torques by inverse dynamics.
    #[serde(rename = "di")]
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

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum HessianChoice {
    /// Exact when the local blocks are small enough to make it cheap, else L-BFGS.
    #[default]
    Auto,
    Exact,
    Lbfgs,
}

/// How the solver factors its KKT systems (`motus_solve::LinearSolver`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum LinearSolverChoice {
    /// Condensed dense factor where it pays (inequality rows over a small dense rest),
    /// else sparse.
    #[default]
    Auto,
    /// Always the sparse factor.
    Sparse,
}

/// Which NLP solver runs (`motus_solve::AutoSolver`, `InteriorPoint`, `PounceSolver`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum SolverChoice {
    /// The compact interior-point method on problems it fits (exact Hessian,
    /// one KKT factorization of at most 5e6 multiply-adds), pounce on the
    /// rest and whenever it falls short of the tolerance.
    #[default]
    Auto,
    /// Only the compact interior-point method.
    Ipm,
    /// Only pounce.
    Pounce,
}

impl SolverChoice {
    /// The backend this choice names.
    pub fn solver(self) -> &'static dyn motus_solve::NlpSolver {
        match self {
            SolverChoice::Auto => &motus_solve::AutoSolver,
            SolverChoice::Ipm => &motus_solve::InteriorPoint,
            SolverChoice::Pounce => &motus_solve::PounceSolver,
        }
    }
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
    /// qd(0); default zeros.
    #[serde(default)]
    pub qd: Option<Vec<f64>>,
}

#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PointTarget {
    pub point: String,
    /// World position, m.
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
    #[serde(default)]
    pub point: [f64; 3],
    /// Force in world coordinates, N.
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
    pub hessian: HessianChoice,
    #[serde(default)]
    pub linear_solver: LinearSolverChoice,
    /// The NLP solver.
    #[serde(default)]
    pub solver: SolverChoice,
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    #[serde(default = "default_max_iterations")]
    pub max_iterations: usize,
    /// Wall-clock limit of the solve, s.
    #[serde(default)]
    pub time_limit: Option<f64>,
    /// The default initial guess (see `crate::guess`).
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
/// starting the next (see [`crate::solve::solve_task`]).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Continuation {
    /// Coarse stages where they pay (central differences on a fine mesh, see
    /// [`crate::solve::auto_coarse_meshes`]), and a cold fine solve where a coarse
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
            hessian: HessianChoice::Auto,
            linear_solver: LinearSolverChoice::Auto,
            solver: SolverChoice::Auto,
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
    pub objective: Vec<TermSpec>,
    #[serde(default)]
    pub constraints: ConstraintSpec,
    #[serde(default)]
    pub loads: Vec<LoadSpec>,
    /// Obstacles (world frame) the model's collision shapes must stay clear of.
    #[serde(default)]
    pub obstacles: Vec<crate::geometry::Obstacle>,
    #[serde(default)]
    pub method: MethodSpec,
}

/// Final time: fixed or free within bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FinalTime {
    Fixed(f64),
    Free { lower: f64, upper: f64, guess: f64 },
}

/// A validated objective term with indices resolved.
#[derive(Debug, Clone, PartialEq)]
pub enum Term {
    Time,
    Effort {
        scale: Vec<f64>,
    },
    JointDisplacement {
        weights: Vec<f64>,
    },
    DeltaPotentialEnergy,
    Discomfort {
        weights: Vec<f64>,
    },
    LineTracking {
        point: usize,
        from: [f64; 2],
        to: [f64; 2],
    },
}

impl Term {
    pub fn name(&self) -> &'static str {
        match self {
            Term::Time => "time",
            Term::Effort { .. } => "effort",
            Term::JointDisplacement { .. } => "joint_displacement",
            Term::DeltaPotentialEnergy => "delta_potential_energy",
            Term::Discomfort { .. } => "discomfort",
            Term::LineTracking { .. } => "line_tracking",
        }
    }
}

/// A point bound resolved to indices: point, world axis 0..3, bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResolvedPointBound {
    pub point: usize,
    pub axis: usize,
    pub lower: f64,
    pub upper: f64,
}

/// The validated optimal control problem.
#[derive(Debug, Clone)]
pub struct Problem {
    pub model: Arc<Model>,
    pub time: FinalTime,
    pub q0: Vec<f64>,
    pub qd0: Vec<f64>,
    pub q_final: Option<Vec<f64>>,
    pub qd_final: Option<Vec<f64>>,
    /// (point index, world target)
    pub final_points: Vec<(usize, [f64; 3])>,
    pub terms: Vec<(f64, Term)>,
    /// Bounds on q_j(t) at every evaluation point: joint limits intersected with the task's bounds.
    pub q_bounds: Vec<(f64, f64)>,
    pub torque_bounds: Vec<(f64, f64)>,
    pub velocity_bounds: Vec<f64>,
    pub acceleration_bound: Option<f64>,
    pub point_bounds: Vec<ResolvedPointBound>,
    pub loads: Vec<ExternalForce>,
    /// Clearances to keep at every evaluation point (obstacles and self-collision pairs).
    pub collisions: Vec<crate::geometry::CollisionCheck>,
    pub collision_margin: f64,
    pub method: MethodSpec,
    /// Heights of the link COMs at q0, for eq. (12).
    pub initial_heights: Vec<f64>,
}

impl Problem {
    /// B-spline control points actually used.
    pub fn control_points(&self) -> usize {
        self.method
            .control_points
            .unwrap_or((self.method.intervals / 2 + 3).max(4))
    }
    pub fn free_time(&self) -> bool {
        matches!(self.time, FinalTime::Free { .. })
    }
}

/// Reads and validates a task file.
pub fn load_task(path: &Path) -> Result<(TaskSpec, Problem), TaskError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| TaskError::Io {
        file: file.clone(),
        message: e.to_string(),
    })?;
    let spec: TaskSpec = toml::from_str(&text).map_err(|e| TaskError::Syntax {
        file: file.clone(),
        message: e.to_string().trim_end().to_string(),
    })?;
    let base = path.parent().unwrap_or(Path::new("."));
    let problem = build_problem(&spec, &file, base)?;
    Ok((spec, problem))
}

struct Ck<'a> {
    file: &'a str,
}

impl Ck<'_> {
    fn err(&self, key: impl Into<String>, message: impl Into<String>) -> TaskError {
        TaskError::Invalid {
            file: self.file.to_string(),
            key: key.into(),
            message: message.into(),
        }
    }
    fn finite(&self, key: &str, v: &[f64]) -> Result<(), TaskError> {
        match v.iter().find(|x| !x.is_finite()) {
            Some(x) => Err(self.err(key, format!("must be finite, got {x}"))),
            None => Ok(()),
        }
    }
    fn per_joint(&self, key: &str, v: &[f64], n: usize) -> Result<(), TaskError> {
        if v.len() != n {
            return Err(self.err(
                key,
                format!("needs one value per joint ({n}), got {}", v.len()),
            ));
        }
        self.finite(key, v)
    }
}

/// Validates a parsed task against its model. `base` resolves a relative model path.
pub fn build_problem(spec: &TaskSpec, file: &str, base: &Path) -> Result<Problem, TaskError> {
    let ck = Ck { file };
    let scale = match (spec.stature, spec.body_mass) {
        (Some(h), Some(m)) => Some((h, m)),
        (None, None) => None,
        _ => return Err(ck.err("stature", "give both `stature` and `body_mass`, or neither")),
    };
    let model_ref = {
        let p = base.join(&spec.model);
        if p.exists() {
            p.display().to_string()
        } else {
            spec.model.clone()
        }
    };
    let model = resolve_model(&model_ref, scale).map_err(|source| TaskError::Model {
        file: file.to_string(),
        source,
    })?;
    let n = model.dof();

    let time =
        match (spec.time.duration, spec.time.lower, spec.time.upper) {
            (Some(t), None, None) => {
                if !(t.is_finite() && t > 0.0) {
                    return Err(ck.err(
                        "time.duration",
                        format!("must be a positive number of seconds, got {t}"),
                    ));
                }
                if spec.time.guess.is_some() {
                    return Err(ck.err(
                        "time.guess",
                        "only a free final time (time.lower/upper) takes a guess",
                    ));
                }
                FinalTime::Fixed(t)
            }
            (None, Some(lo), Some(hi)) => {
                ck.finite("time.lower", &[lo])?;
                ck.finite("time.upper", &[hi])?;
                if lo <= 0.0 {
                    return Err(ck.err("time.lower", format!("must be positive, got {lo}")));
                }
                if lo > hi {
                    return Err(ck.err(
                        "time.lower",
                        format!("T^L = {lo} s is greater than T^U = {hi} s"),
                    ));
                }
                let guess = spec.time.guess.unwrap_or(0.5 * (lo + hi));
                if !(guess.is_finite() && guess >= lo && guess <= hi) {
                    return Err(ck.err("time.guess", format!("{guess} s is outside [{lo}, {hi}]")));
                }
                FinalTime::Free {
                    lower: lo,
                    upper: hi,
                    guess,
                }
            }
            (Some(_), _, _) => return Err(ck.err(
                "time",
                "give either `duration` (fixed time) or `lower` and `upper` (free time), not both",
            )),
            _ => {
                return Err(ck.err(
                    "time",
                    "give `duration` (fixed time) or both `lower` and `upper` (free time)",
                ))
            }
        };

    let initial = spec
        .initial
        .clone()
        .unwrap_or(InitialSpec { q: None, qd: None });
    let q0 = initial.q.unwrap_or_else(|| model.q_natural());
    ck.per_joint("initial.q", &q0, n)?;
    let qd0 = initial.qd.unwrap_or_else(|| vec![0.0; n]);
    ck.per_joint("initial.qd", &qd0, n)?;
    if let Some(q) = &spec.final_.q {
        ck.per_joint("final.q", q, n)?;
    }
    if let Some(q) = &spec.final_.qd {
        ck.per_joint("final.qd", q, n)?;
    }

    let c = &spec.constraints;
    let mut q_bounds: Vec<(f64, f64)> = model
        .joints
        .iter()
        .map(|j| {
            if c.joint_limits {
                (j.q_lower, j.q_upper)
            } else {
                (f64::NEG_INFINITY, f64::INFINITY)
            }
        })
        .collect();
    for (i, b) in c.joint_bounds.iter().enumerate() {
        let key = format!("constraints.joint_bounds[{i}]");
        let j = model.joint_index(&b.joint).ok_or_else(|| {
            ck.err(
                format!("{key}.joint"),
                format!("unknown joint `{}`", b.joint),
            )
        })?;
        let lo = b.lower.unwrap_or(f64::NEG_INFINITY);
        let hi = b.upper.unwrap_or(f64::INFINITY);
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return Err(ck.err(&key, format!("lower {lo} must not exceed upper {hi}")));
        }
        q_bounds[j] = (q_bounds[j].0.max(lo), q_bounds[j].1.min(hi));
        if q_bounds[j].0 > q_bounds[j].1 {
            return Err(ck.err(
                &key,
                format!(
                    "contradicts the joint limits of `{}`: nothing is left between them",
                    b.joint
                ),
            ));
        }
    }
    let check_posture = |key: &str, q: &[f64]| -> Result<(), TaskError> {
        for (j, (&v, &(lo, hi))) in q.iter().zip(&q_bounds).enumerate() {
            if v < lo - 1e-12 || v > hi + 1e-12 {
                return Err(ck.err(
                    key,
                    format!(
                        "joint `{}` = {v} is outside its bounds [{lo}, {hi}]",
                        model.joints[j].name
                    ),
                ));
            }
        }
        Ok(())
    };
    check_posture("initial.q", &q0)?;
    if let Some(q) = &spec.final_.q {
        check_posture("final.q", q)?;
    }
    let torque_bounds = model
        .joints
        .iter()
        .map(|j| {
            if c.torque_limits {
                (j.tau_lower, j.tau_upper)
            } else {
                (f64::NEG_INFINITY, f64::INFINITY)
            }
        })
        .collect();
    let velocity_bounds: Vec<f64> = model
        .joints
        .iter()
        .map(|j| {
            if c.velocity_limits {
                j.velocity_limit
            } else {
                f64::INFINITY
            }
        })
        .collect();
    for (j, (&v, &lim)) in qd0.iter().zip(&velocity_bounds).enumerate() {
        if v.abs() > lim {
            return Err(ck.err(
                "initial.qd",
                format!(
                    "joint `{}` velocity {v} exceeds its limit {lim}",
                    model.joints[j].name
                ),
            ));
        }
    }
    if let Some(a) = c.acceleration_limit {
        if !(a.is_finite() && a > 0.0) {
            return Err(ck.err(
                "constraints.acceleration_limit",
                format!("must be positive, got {a}"),
            ));
        }
    }

    let find_point = |key: &str, name: &str| {
        model.point_index(name).ok_or_else(|| {
            let names: Vec<&str> = model.points.iter().map(|p| p.name.as_str()).collect();
            ck.err(
                key,
                format!(
                    "unknown point `{name}` (the model has: {})",
                    names.join(", ")
                ),
            )
        })
    };
    let reach = reach_radius(&model);
    let mut final_points = Vec::new();
    for (i, t) in spec.final_.points.iter().enumerate() {
        let key = format!("final.points[{i}]");
        let p = find_point(&format!("{key}.point"), &t.point)?;
        ck.finite(&format!("{key}.position"), &t.position)?;
        let d = (t.position[0].powi(2) + t.position[1].powi(2) + t.position[2].powi(2)).sqrt();
        if d > reach {
            return Err(ck.err(
                format!("{key}.position"),
                format!("target is {d:.3} m from the base but the chain reaches at most {reach:.3} m: unreachable"),
            ));
        }
        final_points.push((p, t.position));
    }
    let mut point_bounds = Vec::new();
    for (i, b) in c.point_bounds.iter().enumerate() {
        let key = format!("constraints.point_bounds[{i}]");
        let point = find_point(&format!("{key}.point"), &b.point)?;
        let axis = match b.axis.as_str() {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            a => {
                return Err(ck.err(
                    format!("{key}.axis"),
                    format!("must be \"x\", \"y\" or \"z\", got \"{a}\""),
                ))
            }
        };
        let lower = b.lower.unwrap_or(f64::NEG_INFINITY);
        let upper = b.upper.unwrap_or(f64::INFINITY);
        if lower.is_nan() || upper.is_nan() || lower > upper {
            return Err(ck.err(&key, format!("lower {lower} must not exceed upper {upper}")));
        }
        point_bounds.push(ResolvedPointBound {
            point,
            axis,
            lower,
            upper,
        });
    }

    let mut loads = Vec::new();
    for (i, l) in spec.loads.iter().enumerate() {
        let key = format!("loads[{i}]");
        let link = model.joint_index(&l.link).ok_or_else(|| {
            ck.err(
                format!("{key}.link"),
                format!("unknown joint/link `{}`", l.link),
            )
        })?;
        ck.finite(&format!("{key}.point"), &l.point)?;
        ck.finite(&format!("{key}.force"), &l.force)?;
        loads.push(ExternalForce {
            link,
            point: l.point,
            force: l.force,
        });
    }

    for (i, o) in spec.obstacles.iter().enumerate() {
        o.validate()
            .map_err(|m| ck.err(format!("obstacles[{i}]"), m))?;
    }
    if !(c.collision_margin.is_finite() && c.collision_margin >= 0.0) {
        return Err(ck.err(
            "constraints.collision_margin",
            format!(
                "must be a non-negative distance in m, got {}",
                c.collision_margin
            ),
        ));
    }
    if !spec.obstacles.is_empty() && model.links.iter().all(|l| l.shapes.is_empty()) {
        return Err(ck.err(
            "obstacles",
            "the model has no collision shapes, so obstacles cannot be avoided",
        ));
    }
    let mut collision_model = model.clone();
    if !c.self_collision {
        collision_model.self_collision.clear();
    }
    let collisions = crate::geometry::collision_checks(&collision_model, &spec.obstacles);

    if spec.objective.is_empty() {
        return Err(ck.err("objective", "needs at least one term"));
    }
    let mut data = motus_model::Data::<f64>::new(&model);
    motus_model::dynamics::forward_kinematics(&model, &mut data, &q0);
    let mut initial_heights = vec![0.0; n];
    motus_model::dynamics::com_heights(&model, &data, &mut initial_heights);
    let mut terms = Vec::new();
    for (i, t) in spec.objective.iter().enumerate() {
        let key = format!("objective[{i}]");
        let weights_or_ones = |w: &Option<Vec<f64>>| -> Result<Vec<f64>, TaskError> {
            match w {
                Some(w) => {
                    ck.per_joint(&format!("{key}.joint_weights"), w, n)?;
                    Ok(w.clone())
                }
                None => Ok(vec![1.0; n]),
            }
        };
        let (weight, term) = match t {
            TermSpec::Time { weight } => {
                if !matches!(time, FinalTime::Free { .. }) {
                    return Err(ck.err(
                        &key,
                        "the `time` term needs a free final time (time.lower and time.upper)",
                    ));
                }
                (*weight, Term::Time)
            }
            TermSpec::Effort { weight, normalized } => {
                let scale = if *normalized {
                    let mut s = Vec::with_capacity(n);
                    for j in &model.joints {
                        let m = j.tau_lower.abs().max(j.tau_upper.abs());
                        if !m.is_finite() || m == 0.0 {
                            return Err(ck.err(
                                format!("{key}.normalized"),
                                format!(
                                    "joint `{}` has no finite torque limit to normalize by",
                                    j.name
                                ),
                            ));
                        }
                        s.push(1.0 / m);
                    }
                    s
                } else {
                    vec![1.0; n]
                };
                (*weight, Term::Effort { scale })
            }
            TermSpec::JointDisplacement {
                weight,
                joint_weights,
            } => (
                *weight,
                Term::JointDisplacement {
                    weights: weights_or_ones(joint_weights)?,
                },
            ),
            TermSpec::DeltaPotentialEnergy { weight } => (*weight, Term::DeltaPotentialEnergy),
            TermSpec::Discomfort {
                weight,
                joint_weights,
            } => {
                for j in &model.joints {
                    if !(j.q_lower.is_finite() && j.q_upper.is_finite()) || j.q_upper <= j.q_lower {
                        return Err(ck.err(
                            &key,
                            format!(
                                "discomfort needs finite joint limits; joint `{}` has none",
                                j.name
                            ),
                        ));
                    }
                }
                (
                    *weight,
                    Term::Discomfort {
                        weights: weights_or_ones(joint_weights)?,
                    },
                )
            }
            TermSpec::LineTracking { weight, point } => {
                let p = find_point(&format!("{key}.point"), point)?;
                let qf = spec.final_.q.as_ref().ok_or_else(|| {
                    ck.err(&key, "line tracking needs final.q to define the line's end")
                })?;
                let pt = &model.points[p];
                let from = motus_model::dynamics::point_position(&data, pt.link, &pt.position).0;
                let mut d2 = motus_model::Data::<f64>::new(&model);
                motus_model::dynamics::forward_kinematics(&model, &mut d2, qf);
                let to = motus_model::dynamics::point_position(&d2, pt.link, &pt.position).0;
                if (to[0] - from[0]).abs() < 1e-9 {
                    return Err(ck.err(
                        &key,
                        "the start and end points have the same x: y_des(x) is undefined",
                    ));
                }
                (
                    *weight,
                    Term::LineTracking {
                        point: p,
                        from: [from[0], from[1]],
                        to: [to[0], to[1]],
                    },
                )
            }
        };
        if !(weight.is_finite() && weight >= 0.0) {
            return Err(ck.err(
                format!("{key}.weight"),
                format!("must be a non-negative number, got {weight}"),
            ));
        }
        terms.push((weight, term));
    }

    let m = &spec.method;
    if m.intervals > 100_000 {
        return Err(ck.err(
            "method.intervals",
            format!("{} is more than 100000", m.intervals),
        ));
    }
    if !(m.tolerance.is_finite() && m.tolerance > 0.0) {
        return Err(ck.err(
            "method.tolerance",
            format!("must be positive, got {}", m.tolerance),
        ));
    }
    if m.shooting_substeps == 0 {
        return Err(ck.err("method.shooting_substeps", "must be at least 1"));
    }
    if let Some(t) = m.time_limit {
        if !(t.is_finite() && t > 0.0) {
            return Err(ck.err(
                "method.time_limit",
                format!("must be a positive number of seconds, got {t}"),
            ));
        }
    }
    check_continuation(m.continuation.meshes(), m.intervals)
        .map_err(|e| ck.err("method.continuation", e))?;
    if m.guess == GuessChoice::Ik && (final_points.is_empty() || spec.final_.q.is_some()) {
        return Err(ck.err(
            "method.guess",
            "\"ik\" needs end-effector targets (final.points) and no final.q",
        ));
    }
    Ok(Problem {
        model: Arc::new(model),
        time,
        q0,
        qd0,
        q_final: spec.final_.q.clone(),
        qd_final: spec.final_.qd.clone(),
        final_points,
        terms,
        q_bounds,
        torque_bounds,
        velocity_bounds,
        acceleration_bound: c.acceleration_limit,
        point_bounds,
        loads,
        collisions,
        collision_margin: c.collision_margin,
        method: m.clone(),
        initial_heights,
    })
}

/// Checks a continuation list against the final interval count: every stage at least
/// one interval, strictly increasing, all fewer than `intervals`.
pub fn check_continuation(stages: &[usize], intervals: usize) -> Result<(), String> {
    for (i, &k) in stages.iter().enumerate() {
        if k == 0 {
            return Err(format!(
                "stage {i} has 0 intervals; every stage needs at least 1"
            ));
        }
        if i > 0 && k <= stages[i - 1] {
            return Err(format!(
                "must increase strictly, but {k} follows {}",
                stages[i - 1]
            ));
        }
        if k >= intervals {
            return Err(format!(
                "{k} is not fewer than the final method.intervals = {intervals}; \
                 continuation stages are coarser meshes solved first"
            ));
        }
    }
    Ok(())
}

/// An upper bound on the distance from the world origin of any point of the model:
/// the sum of all DH offsets (prismatic strokes at their limits) and point offsets.
fn reach_radius(model: &Model) -> f64 {
    let mut r: f64 = 0.0;
    for j in &model.joints {
        let stroke = match j.kind {
            motus_model::JointKind::Prismatic => j.q_lower.abs().max(j.q_upper.abs()),
            motus_model::JointKind::Revolute => 0.0,
        };
        r += j.a.abs() + j.d0.abs() + stroke;
    }
    let p = model
        .points
        .iter()
        .map(|p| (p.position[0].powi(2) + p.position[1].powi(2) + p.position[2].powi(2)).sqrt())
        .fold(0.0, f64::max);
    r + p
}
