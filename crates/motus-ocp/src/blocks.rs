//! The nonlinear pieces of a transcription, each a function of a few NLP variables,
//! written once and generic over the scalar so that [`crate::ad`] differentiates them.
//!
//! * [`PointBlock`]: at one evaluation point t_k = s_k T, the joint state from the
//!   discretization (qd = q'/T, qdd = q''/T^2), the torques tau_k = f(q, qd, qdd) of
//!   eq. (23) by inverse dynamics, and what the formulation needs from them: the torques
//!   themselves (differential inclusion, bounded by eq. 20), the defects
//!   tau_var - f(q, qd, qdd) (direct collocation), end-effector coordinates (eq. 18) and
//!   the quadrature contribution w_k T h(t_k) of the integral objective terms (eq. 10).
//! * [`TargetBlock`]: end-effector positions at t = T minus their targets (eq. 17).

use crate::ad::{LocalFunction, Scratch};
use crate::task::{Problem, Term};
use motus_model::dynamics::{com_heights, forward_kinematics, inverse_dynamics, point_position};
use motus_model::spatial::{c, Real};
use std::sync::Arc;

/// G of the discomfort measure, eq. (13) (Marler 2004).
pub const DISCOMFORT_G: f64 = 1.0e6;

/// Sparse linear forms over local variable positions.
pub type LocalForm = Vec<(usize, f64)>;

#[inline(always)]
fn eval_form<S: Real>(f: &LocalForm, x: &[S]) -> S {
    let mut v = S::zero();
    for &(i, a) in f {
        v += x[i] * a;
    }
    v
}

/// What a point block outputs, in this order.
#[derive(Debug, Clone)]
pub struct PointOutputs {
    /// Differential inclusion: tau_j (n rows).
    pub torques: bool,
    /// Direct collocation: tau_var_j - f_j (n rows); positions of tau_var in x.
    pub defects: Option<Vec<usize>>,
    /// (point, axis) world coordinates (eq. 18).
    pub point_coords: Vec<(usize, usize)>,
    /// Quadrature weight w_k (in s) when the block carries the integral objective.
    pub objective_weight: Option<f64>,
}

/// The joint state of one evaluation point.
#[derive(Debug, Clone)]
pub struct PointBlock {
    pub problem: Arc<Problem>,
    /// Local position of T (free time) or None (fixed time).
    pub time: Option<usize>,
    pub fixed_time: f64,
    pub q: Vec<LocalForm>,
    pub dq: Vec<LocalForm>,
    pub ddq: Vec<LocalForm>,
    pub inputs: usize,
    pub outputs: PointOutputs,
}

impl PointBlock {
    fn needs_dynamics(&self) -> bool {
        self.outputs.torques
            || self.outputs.defects.is_some()
            || (self.outputs.objective_weight.is_some()
                && self
                    .problem
                    .terms
                    .iter()
                    .any(|(_, t)| matches!(t, Term::Effort { .. })))
    }

    /// The state w = (q, q', q'', T, tau variables) at this point (T and tau where the
    /// block has them) as linear forms over the block's local variables, with the
    /// positions of T and of the first tau in w. The structured derivatives and the
    /// premap of generic point blocks both work over w.
    pub fn state_forms(&self) -> (Vec<LocalForm>, Option<usize>, Option<usize>) {
        let mut forms: Vec<LocalForm> = Vec::new();
        forms.extend(self.q.iter().cloned());
        forms.extend(self.dq.iter().cloned());
        forms.extend(self.ddq.iter().cloned());
        let time = self.time.map(|t| {
            forms.push(vec![(t, 1.0)]);
            forms.len() - 1
        });
        let tau = self.outputs.defects.as_ref().map(|vars| {
            let start = forms.len();
            forms.extend(vars.iter().map(|&v| vec![(v, 1.0)]));
            start
        });
        (forms, time, tau)
    }

    pub fn output_count(&self) -> usize {
        let n = self.problem.model.dof();
        n * usize::from(self.outputs.torques)
            + self.outputs.defects.as_ref().map_or(0, |_| n)
            + self.outputs.point_coords.len()
            + usize::from(self.outputs.objective_weight.is_some())
    }
}

impl LocalFunction for PointBlock {
    fn inputs(&self) -> usize {
        self.inputs
    }
    fn outputs(&self) -> usize {
        self.output_count()
    }

    fn eval<S: Real>(&self, x: &[S], out: &mut [S], sc: &mut Scratch<S>) {
        let p = &*self.problem;
        let model = &p.model;
        let n = model.dof();
        let t = self.time.map_or(c::<S>(self.fixed_time), |i| x[i]);
        let inv_t = t.recip();
        let inv_t2 = inv_t * inv_t;
        for j in 0..n {
            sc.q[j] = eval_form(&self.q[j], x);
            sc.qd[j] = eval_form(&self.dq[j], x) * inv_t;
            sc.qdd[j] = eval_form(&self.ddq[j], x) * inv_t2;
        }
        if self.needs_dynamics() {
            let tau = inverse_dynamics(model, &mut sc.data, &sc.q, &sc.qd, &sc.qdd, &p.loads);
            sc.tau.copy_from_slice(tau);
        } else {
            forward_kinematics(model, &mut sc.data, &sc.q);
        }
        let mut r = 0;
        if self.outputs.torques {
            out[..n].copy_from_slice(&sc.tau);
            r += n;
        }
        if let Some(vars) = &self.outputs.defects {
            for j in 0..n {
                out[r + j] = x[vars[j]] - sc.tau[j];
            }
            r += n;
        }
        for &(point, axis) in &self.outputs.point_coords {
            let pt = &model.points[point];
            out[r] = point_position(&sc.data, pt.link, &pt.position).0[axis];
            r += 1;
        }
        if let Some(w) = self.outputs.objective_weight {
            // Torques in the objective: the variables in direct collocation, else f.
            if let Some(vars) = &self.outputs.defects {
                for j in 0..n {
                    sc.tau[j] = x[vars[j]];
                }
            }
            out[r] = integrand(p, sc) * t * w;
        }
    }
}

/// h(t) of eq. (10): the weighted sum of the integral terms at the state in `sc`
/// (q, qd, qdd, tau and the kinematics in `sc.data`).
pub fn integrand<S: Real>(p: &Problem, sc: &mut Scratch<S>) -> S {
    let model = &p.model;
    let n = model.dof();
    let mut h = S::zero();
    for (weight, term) in &p.terms {
        let weight = *weight;
        if weight == 0.0 {
            continue;
        }
        let mut v = S::zero();
        match term {
            Term::Time => continue,
            Term::Effort { scale } => {
                for j in 0..n {
                    let u = sc.tau[j] * scale[j];
                    v += u * u;
                }
            }
            Term::JointDisplacement { weights } => {
                for j in 0..n {
                    let d = sc.q[j] - model.joints[j].q_natural;
                    v += d * d * weights[j];
                }
            }
            Term::DeltaPotentialEnergy => {
                let g2 = model.gravity.iter().map(|g| g * g).sum::<f64>();
                sc.extra.resize(n, S::zero());
                com_heights(model, &sc.data, &mut sc.extra);
                for (i, link) in model.links.iter().enumerate() {
                    if link.mass > 0.0 {
                        let dh = sc.extra[i] - p.initial_heights[i];
                        v += dh * dh * (link.mass * link.mass * g2);
                    }
                }
            }
            Term::Discomfort { weights } => {
                for (j, joint) in model.joints.iter().enumerate() {
                    v += discomfort(
                        sc.q[j],
                        joint.q_natural,
                        joint.q_lower,
                        joint.q_upper,
                        weights[j],
                    );
                }
                v *= 1.0 / DISCOMFORT_G;
            }
            Term::LineTracking { point, from, to } => {
                let pt = &model.points[*point];
                let x = point_position(&sc.data, pt.link, &pt.position);
                let slope = (to[1] - from[1]) / (to[0] - from[0]);
                let e = x.0[1] - (x.0[0] - from[0]) * slope - from[1];
                v = e * e;
            }
        }
        h += v * weight;
    }
    h
}

/// One joint's share of eq. (13): w (dq_norm)^2 + G (QU + QL), with Marler's penalties
/// QU = (0.5 sin(5 pi (qU - q)/(qU - qL) + 1.571) + 0.5)^100, active within 10 % of the
/// range from a limit (beyond that the sine would rise again).
pub(crate) fn discomfort<S: Real>(q: S, qn: f64, lo: f64, hi: f64, w: f64) -> S {
    let range = hi - lo;
    let dn = (q - qn) * (1.0 / range);
    let mut v = dn * dn * w;
    let penalty = |d: S| -> S {
        if d.re() < 0.1 {
            let b = (d * (5.0 * std::f64::consts::PI) + 1.571).sin() * 0.5 + 0.5;
            b.powi(100) * DISCOMFORT_G
        } else {
            S::zero()
        }
    };
    v += penalty((-q + hi) * (1.0 / range));
    v += penalty((q - lo) * (1.0 / range));
    v
}

/// End-effector positions at t = T minus their targets (3 rows per target).
#[derive(Debug, Clone)]
pub struct TargetBlock {
    pub problem: Arc<Problem>,
    pub q: Vec<LocalForm>,
    pub inputs: usize,
}

impl LocalFunction for TargetBlock {
    fn inputs(&self) -> usize {
        self.inputs
    }
    fn outputs(&self) -> usize {
        3 * self.problem.final_points.len()
    }
    fn eval<S: Real>(&self, x: &[S], out: &mut [S], sc: &mut Scratch<S>) {
        let model = &self.problem.model;
        for j in 0..model.dof() {
            sc.q[j] = eval_form(&self.q[j], x);
        }
        forward_kinematics(model, &mut sc.data, &sc.q);
        for (k, (point, target)) in self.problem.final_points.iter().enumerate() {
            let pt = &model.points[*point];
            let pos = point_position(&sc.data, pt.link, &pt.position);
            for a in 0..3 {
                out[3 * k + a] = pos.0[a] - target[a];
            }
        }
    }
}
