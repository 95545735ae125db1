//! The validated optimal control problem of eqs. (10)-(22): the model, the boundary
//! conditions, the objective terms and the constraints, indices resolved and bounds
//! intersected. The method that transcribes it is apart ([`super::method`]).

use super::spec::{InitialSpec, TaskSpec, TermSpec};
use super::{Ck, TaskError};
use crate::geometry::CollisionCheck;
use motus_model::{resolve_model, ExternalForce, Model};
use std::path::Path;
use std::sync::Arc;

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
    /// sum |F_p|^2 / (m g)^2 over the contact points in touch.
    ContactForces {
        body_weight: f64,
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
            Term::ContactForces { .. } => "contact_forces",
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

/// Points that touch the ground, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    pub name: String,
    /// Model point indices.
    pub points: Vec<usize>,
    /// Intervals of normalized time, sorted, disjoint.
    pub phases: Vec<(f64, f64)>,
    pub friction: f64,
}

impl Contact {
    /// Whether the points touch the ground at normalized time s (phases are closed).
    pub fn active(&self, s: f64) -> bool {
        self.phases.iter().any(|&(a, b)| s >= a && s <= b)
    }
}

/// The horizontal ground plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ground {
    pub height: f64,
    /// Faces of the friction pyramid.
    pub faces: usize,
}

/// Joint positions imposed at one interior normalized time.
#[derive(Debug, Clone, PartialEq)]
pub struct Waypoint {
    /// s = t / T, strictly between 0 and 1.
    pub s: f64,
    /// (joint index, q_j(s T)).
    pub joints: Vec<(usize, f64)>,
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
    /// Joint positions at interior times, in increasing time.
    pub waypoints: Vec<Waypoint>,
    pub terms: Vec<(f64, Term)>,
    /// Bounds on q_j(t) at every evaluation point: joint limits intersected with the task's bounds.
    pub q_bounds: Vec<(f64, f64)>,
    pub torque_bounds: Vec<(f64, f64)>,
    pub velocity_bounds: Vec<f64>,
    pub acceleration_bound: Option<f64>,
    pub point_bounds: Vec<ResolvedPointBound>,
    pub loads: Vec<ExternalForce>,
    /// Clearances to keep at every evaluation point (obstacles and self-collision pairs).
    pub collisions: Vec<CollisionCheck>,
    pub collision_margin: f64,
    /// Points that touch the ground, and the ground.
    pub contacts: Vec<Contact>,
    pub ground: Ground,
    /// Heights of the link COMs at q0, for eq. (12).
    pub initial_heights: Vec<f64>,
}

impl Problem {
    pub fn free_time(&self) -> bool {
        matches!(self.time, FinalTime::Free { .. })
    }

    /// The problem without its obstacles (the model's self-collision pairs kept).
    pub fn without_obstacles(&self) -> Problem {
        let mut p = self.clone();
        p.collisions
            .retain(|c| !matches!(c, CollisionCheck::LinkObstacle { .. }));
        p
    }

    pub fn has_obstacles(&self) -> bool {
        self.collisions
            .iter()
            .any(|c| matches!(c, CollisionCheck::LinkObstacle { .. }))
    }
}

/// Validates the problem part of a parsed task against its model. `base` resolves a
/// relative model path.
/// The most joints of a model a task may be solved for.
pub const MAX_SOLVE_JOINTS: usize = 100;

pub(super) fn build_problem(spec: &TaskSpec, ck: &Ck, base: &Path) -> Result<Problem, TaskError> {
    let file = ck.file;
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
    if n > MAX_SOLVE_JOINTS {
        return Err(ck.err(
            "model",
            format!(
                "the model has {n} joints; motus solves tasks for models of at most \
                 {MAX_SOLVE_JOINTS} joints (the dense per-point blocks grow with the cube of \
                 the joint count: a 500-joint chain did not finish one iteration in a minute)"
            ),
        ));
    }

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

    let initial = spec.initial.clone().unwrap_or(InitialSpec {
        q: None,
        joints: Default::default(),
        qd: None,
        on_ground: false,
    });
    let mut q0 = initial.q.unwrap_or_else(|| model.q_natural());
    ck.per_joint("initial.q", &q0, n)?;
    for (name, &v) in &initial.joints {
        let key = format!("initial.joints.{name}");
        let Some(j) = model.joints.iter().position(|j| &j.name == name) else {
            return Err(ck.err(key, format!("`{name}` is not a joint of the model")));
        };
        ck.finite(&key, &[v])?;
        q0[j] = v;
    }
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
    if let Some(q) = &spec.final_.q {
        check_posture("final.q", q)?;
    }
    // An unactuated joint's generalized force is zero (eq. 7 without an actuator).
    let torque_bounds = model
        .joints
        .iter()
        .map(|j| {
            if !j.actuated {
                (0.0, 0.0)
            } else if c.torque_limits {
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

    let (contacts, ground) = contacts(spec, ck, &model, &mut q0, initial.on_ground, find_point)?;
    check_posture("initial.q", &q0)?;
    let q_final = if spec.final_.return_to_initial {
        if spec.final_.q.is_some() {
            return Err(ck.err(
                "final.return_to_initial",
                "give `final.q` or `final.return_to_initial = true`, not both",
            ));
        }
        Some(q0.clone())
    } else {
        spec.final_.q.clone()
    };
    let waypoints = waypoints(spec, ck, &model, &q_bounds)?;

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
                    // A sum of squares with a negative weight could go below zero.
                    if let Some((k, v)) = w.iter().enumerate().find(|(_, v)| **v < 0.0) {
                        return Err(ck.err(
                            format!("{key}.joint_weights[{k}]"),
                            format!("must be a non-negative number, got {v}"),
                        ));
                    }
                    Ok(w.clone())
                }
                // Unactuated joints (a floating base) are not the body's to choose.
                None => Ok(model
                    .joints
                    .iter()
                    .map(|j| if j.actuated { 1.0 } else { 0.0 })
                    .collect()),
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
                // Unactuated joints have no torque, so no effort.
                let scale = if *normalized {
                    let mut s = Vec::with_capacity(n);
                    for j in &model.joints {
                        if !j.actuated {
                            s.push(0.0);
                            continue;
                        }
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
                    let on = |j: &motus_model::Joint| if j.actuated { 1.0 } else { 0.0 };
                    model.joints.iter().map(on).collect()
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
                for j in model.joints.iter().filter(|j| j.actuated) {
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
            TermSpec::ContactForces { weight } => {
                if contacts.is_empty() {
                    return Err(ck.err(&key, "contact_forces needs [[contacts]]"));
                }
                let g = model.gravity.iter().map(|v| v * v).sum::<f64>().sqrt();
                let body_weight = model.total_mass() * g;
                if !(body_weight.is_finite() && body_weight > 0.0) {
                    return Err(ck.err(
                        &key,
                        "contact_forces is scaled by the body's weight, and this model has none",
                    ));
                }
                (*weight, Term::ContactForces { body_weight })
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
    Ok(Problem {
        model: Arc::new(model),
        time,
        q0,
        qd0,
        q_final,
        qd_final: spec.final_.qd.clone(),
        final_points,
        waypoints,
        terms,
        q_bounds,
        torque_bounds,
        velocity_bounds,
        acceleration_bound: c.acceleration_limit,
        point_bounds,
        loads,
        collisions,
        collision_margin: c.collision_margin,
        contacts,
        ground,
        initial_heights,
    })
}

/// The task's `[[waypoints]]`, checked (times inside (0, 1) and distinct, known joints,
/// finite values within the joints' bounds) and sorted by time.
fn waypoints(
    spec: &TaskSpec,
    ck: &Ck,
    model: &Model,
    q_bounds: &[(f64, f64)],
) -> Result<Vec<Waypoint>, TaskError> {
    let mut out: Vec<(usize, Waypoint)> = Vec::with_capacity(spec.waypoints.len());
    for (i, w) in spec.waypoints.iter().enumerate() {
        let key = format!("waypoints[{i}]");
        if !(w.time.is_finite() && w.time > 0.0 && w.time < 1.0) {
            return Err(ck.err(
                format!("{key}.time"),
                format!(
                    "must be a normalized time s = t / T strictly between 0 and 1 (the ends are `initial` and `final`), got {}",
                    w.time
                ),
            ));
        }
        if let Some((k, _)) = out.iter().find(|(_, o)| o.s == w.time) {
            return Err(ck.err(
                format!("{key}.time"),
                format!(
                    "s = {} is also the time of waypoints[{k}]; give the joints of one time in one table",
                    w.time
                ),
            ));
        }
        if w.joints.is_empty() {
            return Err(ck.err(format!("{key}.joints"), "needs at least one joint"));
        }
        let mut joints = Vec::with_capacity(w.joints.len());
        for (name, &v) in &w.joints {
            let jkey = format!("{key}.joints.{name}");
            let j = model
                .joint_index(name)
                .ok_or_else(|| ck.err(&jkey, format!("`{name}` is not a joint of the model")))?;
            ck.finite(&jkey, &[v])?;
            let (lo, hi) = q_bounds[j];
            if v < lo - 1e-12 || v > hi + 1e-12 {
                return Err(ck.err(
                    &jkey,
                    format!(
                        "{v} is outside the bounds of `{name}` [{lo}, {hi}] (joint limits intersected with `joint_bounds`)"
                    ),
                ));
            }
            joints.push((j, v));
        }
        out.push((i, Waypoint { s: w.time, joints }));
    }
    out.sort_by(|a, b| a.1.s.total_cmp(&b.1.s));
    Ok(out.into_iter().map(|(_, w)| w).collect())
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

/// Most faces of a friction pyramid.
const MAX_FRICTION_FACES: usize = 64;
/// How far from the ground a contact point may start, m.
const GROUND_TOLERANCE: f64 = 1e-6;

/// The task's contacts and ground, checked: known points, each in one contact;
/// phases inside [0, 1], increasing and disjoint; positive friction; a contact that
/// touches the ground at t = 0 starts there (its points on the plane at q0).
fn contacts(
    spec: &TaskSpec,
    ck: &Ck,
    model: &Model,
    q0: &mut [f64],
    on_ground: bool,
    find_point: impl Fn(&str, &str) -> Result<usize, TaskError>,
) -> Result<(Vec<Contact>, Ground), TaskError> {
    let g = &spec.ground;
    ck.finite("ground.height", &[g.height])?;
    let friction_ok = |f: f64| f.is_finite() && f > 0.0;
    if !friction_ok(g.friction) {
        return Err(ck.err(
            "ground.friction",
            format!("must be a positive coefficient, got {}", g.friction),
        ));
    }
    if !(3..=MAX_FRICTION_FACES).contains(&g.friction_faces) {
        return Err(ck.err(
            "ground.friction_faces",
            format!(
                "must be between 3 and {MAX_FRICTION_FACES}, got {}",
                g.friction_faces
            ),
        ));
    }
    let ground = Ground {
        height: g.height,
        faces: g.friction_faces,
    };
    let mut out: Vec<Contact> = Vec::new();
    for (i, c) in spec.contacts.iter().enumerate() {
        let key = format!("contacts[{i}]");
        if c.points.is_empty() {
            return Err(ck.err(format!("{key}.points"), "needs at least one point"));
        }
        let mut points = Vec::new();
        for (k, name) in c.points.iter().enumerate() {
            let p = find_point(&format!("{key}.points[{k}]"), name)?;
            let taken = points.contains(&p) || out.iter().any(|o| o.points.contains(&p));
            if taken {
                return Err(ck.err(
                    format!("{key}.points[{k}]"),
                    format!("point `{name}` is in a contact already"),
                ));
            }
            points.push(p);
        }
        let phases: Vec<(f64, f64)> = match &c.phases {
            None => vec![(0.0, 1.0)],
            Some(list) => list.iter().map(|&[a, b]| (a, b)).collect(),
        };
        if phases.is_empty() {
            return Err(ck.err(format!("{key}.phases"), "needs at least one phase"));
        }
        for (k, &(a, b)) in phases.iter().enumerate() {
            let valid = a.is_finite() && b.is_finite() && 0.0 <= a && a < b && b <= 1.0;
            if !valid {
                return Err(ck.err(
                    format!("{key}.phases[{k}]"),
                    format!("[{a}, {b}] is not an interval of normalized time: need 0 <= start < end <= 1"),
                ));
            }
            if k > 0 && a <= phases[k - 1].1 {
                return Err(ck.err(
                    format!("{key}.phases[{k}]"),
                    format!(
                        "starts at {a}, not after the end of the phase before ({})",
                        phases[k - 1].1
                    ),
                ));
            }
        }
        let friction = c.friction.unwrap_or(g.friction);
        if !friction_ok(friction) {
            return Err(ck.err(
                format!("{key}.friction"),
                format!("must be a positive coefficient, got {friction}"),
            ));
        }
        let name = c.name.clone().unwrap_or_else(|| format!("contact{i}"));
        if out.iter().any(|o| o.name == name) {
            return Err(ck.err(
                format!("{key}.name"),
                format!("`{name}` names another contact"),
            ));
        }
        out.push(Contact {
            name,
            points,
            phases,
            friction,
        });
    }
    let touching: Vec<usize> = (out.iter())
        .filter(|c| c.phases[0].0 == 0.0)
        .flat_map(|c| c.points.iter().copied())
        .collect();
    if on_ground {
        super::settle::settle(model, q0, &touching, g.height)
            .map_err(|e| ck.err("initial.on_ground", e))?;
    }
    let mut data = motus_model::Data::<f64>::new(model);
    motus_model::dynamics::forward_kinematics(model, &mut data, q0);
    for &p in &touching {
        let pt = &model.points[p];
        let z = motus_model::dynamics::point_position(&data, pt.link, &pt.position).0[2];
        let gap = z - g.height;
        if gap.abs() > GROUND_TOLERANCE {
            let contact = out
                .iter()
                .find(|c| c.points.contains(&p))
                .expect("listed above");
            let i = out
                .iter()
                .position(|c| c.points.contains(&p))
                .expect("listed above");
            return Err(ck.err(
                format!("contacts[{i}]"),
                format!(
                    "`{}` touches the ground at t = 0, but point `{}` is {gap:.6} m from \
                     it at initial.q (ground.height = {}); start the motion with the \
                     contact points on the ground, or set initial.on_ground = true",
                    contact.name, pt.name, g.height
                ),
            ));
        }
    }
    Ok((out, ground))
}
