//! The a-posteriori accuracy of a solution: what the NLP saw only at its evaluation
//! points, evaluated between them on the discretization's smooth interpolant (for
//! central differences the C1 cubic through the nodes with central slopes; the other
//! schemes' own curves): the objective by composite Simpson quadrature on a fine grid,
//! and how far the motion leaves each family of path conditions between the points.

use super::reconstruct::interpolate_points;
use super::Transcription;
use crate::costs::CostPoint;
use crate::geometry::CollisionCheck;
use crate::task::{Formulation, Term};
use motus_model::dynamics::{forward_kinematics, inverse_dynamics, point_position};
use motus_model::Data;

/// Fine sub-intervals per mesh interval (even, for Simpson's rule).
const FINE_PER_INTERVAL: usize = 8;
/// The most fine sub-intervals of one check.
const MAX_FINE: usize = 4000;

/// A relative difference of the objective beyond which a solve is worth a warning.
pub const OBJECTIVE_TOLERANCE: f64 = 0.05;

/// How well a solution's evaluation points represent its motion.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Accuracy {
    /// Fine-grid samples the figures below were taken on.
    pub samples: usize,
    /// The objective as the NLP computed it (quadrature over its evaluation points).
    pub objective_nlp: f64,
    /// The same objective on the fine trajectory.
    pub objective_fine: f64,
    /// |objective_fine - objective_nlp| / max(|objective_nlp|, |objective_fine|): the
    /// relative discretization error of the objective.
    pub objective_relative_error: f64,
    /// Each integral term: (name, weight, value at the points, value on the fine trajectory).
    pub terms: Vec<TermAccuracy>,
    /// The worst excess of every path condition family the task has, between the points.
    pub between_points: Vec<Excess>,
}

/// One integral term of the objective, as the NLP saw it and on the fine trajectory.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TermAccuracy {
    pub name: String,
    pub weight: f64,
    pub nlp: f64,
    pub fine: f64,
}

/// The worst excess of one family of path conditions on the fine trajectory.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Excess {
    /// `joint_limits` (rad or m beyond a bound), `velocity_limits` (rad/s or m/s),
    /// `torque_limits` (N m or N), `dynamics` (direct collocation: |tau needed by the
    /// motion - tau interpolated|), `unactuated` (|generalized force| of an unactuated
    /// joint), `clearance` (m short of the collision margin), `contact_drift` (m a
    /// held point moves during its phase).
    pub family: String,
    /// 0 when the family holds everywhere.
    pub worst: f64,
    /// What tolerance a warning is given above, in the same unit.
    pub tolerance: f64,
    /// The joint, pair or point where the worst excess is, and when (s).
    pub at: String,
    pub time: f64,
}

impl Accuracy {
    /// Whether every figure is a number (a failed solve's point may not give any; JSON
    /// would write them as null and could not read them back).
    pub fn is_finite(&self) -> bool {
        [
            self.objective_nlp,
            self.objective_fine,
            self.objective_relative_error,
        ]
        .iter()
        .chain(self.terms.iter().flat_map(|t| [&t.nlp, &t.fine]))
        .chain(self.between_points.iter().flat_map(|e| [&e.worst, &e.time]))
        .all(|v| v.is_finite())
    }

    /// Warnings worth printing: the objective's relative error above
    /// [`OBJECTIVE_TOLERANCE`], and every family above its tolerance.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if self.objective_relative_error > OBJECTIVE_TOLERANCE {
            w.push(format!(
                "the objective on the fine trajectory is {:.6e}, against {:.6e} at the \
                 evaluation points ({:.1} % apart): refine the mesh or use another discretization",
                self.objective_fine,
                self.objective_nlp,
                100.0 * self.objective_relative_error
            ));
        }
        for e in &self.between_points {
            if e.worst > e.tolerance {
                let what = match e.family.as_str() {
                    "joint_limits" => "joint limits are exceeded by",
                    "velocity_limits" => "velocity limits are exceeded by",
                    "torque_limits" => "torque limits are exceeded by",
                    "dynamics" => "the torques miss the ones the motion needs by",
                    "unactuated" => "an unactuated joint needs a generalized force of",
                    "clearance" => "a collision clearance is short by",
                    "contact_drift" => "a held contact point moves by",
                    other => other,
                };
                w.push(format!(
                    "between the evaluation points, {what} {:.3e} ({} at t = {:.4} s)",
                    e.worst, e.at, e.time
                ));
            }
        }
        w
    }
}

/// The running worst of one family.
struct Worst {
    family: &'static str,
    tolerance: f64,
    worst: f64,
    at: String,
    time: f64,
}

impl Worst {
    fn new(family: &'static str, tolerance: f64) -> Self {
        Self {
            family,
            tolerance,
            worst: 0.0,
            at: String::new(),
            time: 0.0,
        }
    }
    fn see(&mut self, excess: f64, at: impl FnOnce() -> String, time: f64) {
        if excess > self.worst {
            self.worst = excess;
            self.at = at();
            self.time = time;
        }
    }
    fn excess(self) -> Excess {
        Excess {
            family: self.family.to_string(),
            worst: self.worst,
            tolerance: self.tolerance,
            at: self.at,
            time: self.time,
        }
    }
}

impl Transcription {
    /// The accuracy of solution `x` on its fine trajectory; None for state variable
    /// elimination, whose motion is its integrator's and has no points in between, and
    /// where a figure is not a number.
    pub fn accuracy(&mut self, x: &[f64]) -> Option<Accuracy> {
        self.discretization.as_ref()?;
        let terms_nlp = self.objective_terms(x);
        let d = self.discretization.as_ref()?;
        let p = &*self.problem;
        let model = &*p.model;
        let n = model.dof();
        let t_final = self.final_time(x);
        let xs = &x[self.layout.state_offset..self.layout.state_offset + self.layout.state_count];
        let fine = ((FINE_PER_INTERVAL * d.intervals).min(MAX_FINE) / 2) * 2;
        let point_s: Vec<f64> = d.points.iter().map(|p| p.s).collect();
        let collocation = self.formulation == Formulation::DirectCollocation;
        let tau_vars = self.tau_variables(x);
        let (at_points, width) = self.forces_at_points(x);
        let cf = &self.contact_forces;
        let costs = &self.costs.costs;
        let mut integrals = vec![0.0; costs.len()];
        let mut data = Data::<f64>::new(model);
        let mut scratch = Vec::new();
        let (mut q, mut dq, mut ddq) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let (mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n]);
        let has_unactuated = model.joints.iter().any(|j| !j.actuated);
        let mut joint = Worst::new("joint_limits", 1e-4);
        let mut velocity = Worst::new("velocity_limits", 1e-3);
        let mut torque = Worst::new("torque_limits", 1e-2);
        let mut dynamics = Worst::new("dynamics", 1e-2);
        let mut unactuated = Worst::new("unactuated", 1e-2);
        let mut clearance = Worst::new("clearance", 1e-4);
        let mut drift = Worst::new("contact_drift", 1e-4);
        // Each contact point's held spans (first and last evaluation point of a phase)
        // and its position at the span's start, where the NLP holds it.
        let mut spans: Vec<Vec<(f64, f64, [f64; 3])>> = Vec::with_capacity(cf.points.len());
        for &(contact, point) in &cf.points {
            let pt = &model.points[point];
            let mut held = Vec::new();
            for &(a, b) in &p.contacts[contact].phases {
                let mut inside = point_s.iter().copied().filter(|&s| s >= a && s <= b);
                let Some(first) = inside.next() else { continue };
                let last = inside.next_back().unwrap_or(first);
                d.smooth_sample(xs, first, &mut q, &mut dq, &mut ddq);
                forward_kinematics(model, &mut data, &q);
                let r = point_position(&data, pt.link, &pt.position);
                held.push((first, last, r.0));
            }
            spans.push(held);
        }
        for k in 0..=fine {
            let s = k as f64 / fine as f64;
            let time = s * t_final;
            d.smooth_sample(xs, s, &mut q, &mut dq, &mut ddq);
            for j in 0..n {
                qd[j] = dq[j] / t_final;
                qdd[j] = ddq[j] / (t_final * t_final);
            }
            let forces = interpolate_points(&point_s, &at_points, width, s);
            let loads = self.loads_with_contacts(&forces);
            let needed = inverse_dynamics(model, &mut data, &q, &qd, &qdd, &loads).to_vec();
            let tau = if collocation {
                interpolate_points(&point_s, tau_vars, n, s)
            } else {
                needed.clone()
            };
            forward_kinematics(model, &mut data, &q);
            let simpson = if k == 0 || k == fine {
                1.0
            } else if k % 2 == 1 {
                4.0
            } else {
                2.0
            } / (3.0 * fine as f64);
            let at = CostPoint {
                model,
                q: &q,
                tau: &tau,
                forces: &forces,
                data: Some(&data),
            };
            for (integral, cost) in integrals.iter_mut().zip(costs) {
                *integral += simpson * t_final * cost.value(&at, 1.0, &mut scratch);
            }
            for (j, jt) in model.joints.iter().enumerate() {
                let name = || jt.name.clone();
                let (lo, hi) = p.q_bounds[j];
                joint.see((q[j] - hi).max(lo - q[j]), name, time);
                velocity.see(qd[j].abs() - p.velocity_bounds[j], name, time);
                if jt.actuated {
                    let (lo, hi) = p.torque_bounds[j];
                    torque.see((needed[j] - hi).max(lo - needed[j]), name, time);
                    if collocation {
                        dynamics.see((needed[j] - tau[j]).abs(), name, time);
                    }
                } else {
                    unactuated.see(needed[j].abs(), name, time);
                }
            }
            for check in &p.collisions {
                let distance = check.distance(model, &data);
                // Link j moves with joint j.
                let link = |l: usize| model.joints[l].name.as_str();
                let what = || match check {
                    CollisionCheck::LinkObstacle { link: l, .. } => {
                        format!("the link of {} and an obstacle", link(*l))
                    }
                    CollisionCheck::SelfPair { link_a, link_b, .. } => {
                        format!("the links of {} and {}", link(*link_a), link(*link_b))
                    }
                };
                clearance.see(p.collision_margin - distance, what, time);
            }
            for (cp, &(_, point)) in cf.points.iter().enumerate() {
                let pt = &model.points[point];
                for &(from, to, r) in &spans[cp] {
                    if s >= from && s <= to {
                        let now = point_position(&data, pt.link, &pt.position);
                        let moved = (0..3)
                            .map(|c| (now.0[c] - r[c]).powi(2))
                            .sum::<f64>()
                            .sqrt();
                        drift.see(moved, || pt.name.clone(), time);
                    }
                }
            }
        }
        let mut integrals = integrals.into_iter();
        let mut terms = Vec::new();
        let (mut objective_nlp, mut objective_fine) = (0.0, 0.0);
        for ((name, weight, nlp), (_, term)) in terms_nlp.into_iter().zip(&p.terms) {
            let fine = match term {
                Term::Time => nlp,
                _ => integrals.next().unwrap_or(nlp),
            };
            objective_nlp += weight * nlp;
            objective_fine += weight * fine;
            terms.push(TermAccuracy {
                name,
                weight,
                nlp,
                fine,
            });
        }
        let scale = objective_nlp.abs().max(objective_fine.abs());
        let objective_relative_error = if scale > 0.0 {
            (objective_fine - objective_nlp).abs() / scale
        } else {
            0.0
        };
        let mut between_points = vec![joint.excess()];
        if p.velocity_bounds.iter().any(|v| v.is_finite()) {
            between_points.push(velocity.excess());
        }
        if p.torque_bounds
            .iter()
            .any(|b| b.0.is_finite() || b.1.is_finite())
            && model.joints.iter().any(|j| j.actuated)
        {
            between_points.push(torque.excess());
        }
        if collocation {
            between_points.push(dynamics.excess());
        }
        if has_unactuated {
            between_points.push(unactuated.excess());
        }
        if !p.collisions.is_empty() {
            between_points.push(clearance.excess());
        }
        if !cf.points.is_empty() {
            between_points.push(drift.excess());
        }
        let accuracy = Accuracy {
            samples: fine + 1,
            objective_nlp,
            objective_fine,
            objective_relative_error,
            terms,
            between_points,
        };
        accuracy.is_finite().then_some(accuracy)
    }
}
