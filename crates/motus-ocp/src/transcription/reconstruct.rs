//! The continuous trajectory of a solution, sampled on a uniform grid with the
//! interpolation the discretization implies: q, qd, qdd from the parameterization; tau
//! by inverse dynamics (differential inclusion), by linear interpolation of the torque
//! variables (direct collocation), or by forward integration with the optimal torques
//! (state variable elimination, where q and qd come from the shooting block's
//! integrator, [`crate::blocks::shooting::integrate`]).

use super::Transcription;
use crate::blocks::ad::Scratch;
use crate::blocks::shooting::integrate;
use crate::task::Formulation;
use crate::trajectory::Samples;
use motus_model::dynamics::{forward_dynamics, inverse_dynamics};
use motus_model::{Data, ExternalForce};

/// Integrator steps per sample of a shooting trajectory.
const STEPS_PER_SAMPLE: usize = 8;

impl Transcription {
    /// Samples the continuous trajectory of a solution vector at `count` uniform times.
    pub fn trajectory(&self, x: &[f64], count: usize) -> Samples {
        let p = &*self.problem;
        let n = p.model.dof();
        let t_final = self.final_time(x);
        let mut out = Samples::default();
        let mut data = Data::<f64>::new(&p.model);
        let s_of = |k: usize| k as f64 / (count - 1) as f64;
        match &self.discretization {
            Some(d) => {
                let xs = &x
                    [self.layout.state_offset..self.layout.state_offset + self.layout.state_count];
                let (mut q, mut dq, mut ddq) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
                // Torque variables of direct collocation, at the evaluation points (sorted in s).
                let tau_vars = self.tau_variables(x);
                let point_s: Vec<f64> = d.points.iter().map(|p| p.s).collect();
                let (at_points, width) = self.forces_at_points(x);
                for k in 0..count {
                    let s = s_of(k);
                    d.sample(xs, s, &mut q, &mut dq, &mut ddq);
                    let qd: Vec<f64> = dq.iter().map(|v| v / t_final).collect();
                    let qdd: Vec<f64> = ddq.iter().map(|v| v / (t_final * t_final)).collect();
                    let forces = interpolate_points(&point_s, &at_points, width, s);
                    let tau = if self.formulation == Formulation::DirectCollocation {
                        interpolate_points(&point_s, tau_vars, n, s)
                    } else {
                        let loads = self.loads_with_contacts(&forces);
                        inverse_dynamics(&p.model, &mut data, &q, &qd, &qdd, &loads).to_vec()
                    };
                    if width > 0 {
                        out.forces.push(forces);
                    }
                    out.time.push(s * t_final);
                    out.q.push(q.clone());
                    out.qd.push(qd);
                    out.qdd.push(qdd);
                    out.tau.push(tau);
                }
            }
            None => {
                // Integrate with a fine step and record the states at the sample times.
                let nint = self.method.intervals();
                let tau_vars = self.tau_variables(x);
                let node_s: Vec<f64> = (0..=nint).map(|i| i as f64 / nint as f64).collect();
                let steps = (count - 1) * STEPS_PER_SAMPLE;
                let tau_at = |s: f64| interpolate_points(&node_s, tau_vars, n, s);
                let mut sc = Scratch::<f64>::new(&p.model);
                integrate(
                    &p.model,
                    &p.loads,
                    &p.q0,
                    &p.qd0,
                    t_final,
                    steps,
                    &mut sc,
                    |step, frac, tau| {
                        tau.copy_from_slice(&tau_at((step as f64 + frac) / steps as f64))
                    },
                    |step, q, qd, _| {
                        if step % STEPS_PER_SAMPLE == 0 {
                            let s = step as f64 / steps as f64;
                            let tau = tau_at(s);
                            let qdd = forward_dynamics(&p.model, &mut data, q, qd, &tau, &p.loads)
                                .map(|a| a.to_vec())
                                .unwrap_or_else(|_| vec![f64::NAN; n]);
                            out.time.push(s * t_final);
                            out.q.push(q.to_vec());
                            out.qd.push(qd.to_vec());
                            out.qdd.push(qdd);
                            out.tau.push(tau);
                        }
                        true
                    },
                );
                // A failed integration leaves the samples it reached; pad with NaN so
                // the trajectory keeps its length and says where it ends.
                while out.time.len() < count {
                    let k = out.time.len();
                    out.time.push(s_of(k) * t_final);
                    for v in [&mut out.q, &mut out.qd, &mut out.qdd, &mut out.tau] {
                        v.push(vec![f64::NAN; n]);
                    }
                }
            }
        }
        out
    }
}

impl Transcription {
    /// The contact forces at the evaluation points, point-major (x, y, z of every
    /// contact point, zero where it is not in touch), and their count per point.
    pub(super) fn forces_at_points(&self, x: &[f64]) -> (Vec<f64>, usize) {
        let cf = &self.contact_forces;
        let width = 3 * cf.points.len();
        let mut at_points = vec![0.0; width * cf.at.len()];
        for (k, active) in cf.at.iter().enumerate() {
            for &(cp, v) in active {
                at_points[k * width + 3 * cp..k * width + 3 * cp + 3].copy_from_slice(&x[v..v + 3]);
            }
        }
        (at_points, width)
    }

    /// The task's loads and the contact forces (x, y, z per contact point) as external forces.
    pub(super) fn loads_with_contacts(&self, forces: &[f64]) -> Vec<ExternalForce> {
        let p = &*self.problem;
        let mut loads = p.loads.clone();
        for (cp, &(_, point)) in self.contact_forces.points.iter().enumerate() {
            let pt = &p.model.points[point];
            let f = &forces[3 * cp..3 * cp + 3];
            if f.iter().any(|v| *v != 0.0) {
                loads.push(ExternalForce {
                    link: pt.link,
                    point: pt.position,
                    force: [f[0], f[1], f[2]],
                });
            }
        }
        loads
    }
}

/// Linear interpolation in s of per-point vectors stored point-major in `values`.
pub(super) fn interpolate_points(ps: &[f64], values: &[f64], n: usize, s: f64) -> Vec<f64> {
    let m = ps.len();
    if m == 0 {
        return vec![0.0; n];
    }
    let k = ps.partition_point(|&x| x <= s).clamp(1, m.max(2) - 1);
    if m == 1 {
        return values[..n].to_vec();
    }
    let (a, b) = (ps[k - 1], ps[k]);
    let u = if b > a {
        ((s - a) / (b - a)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (0..n)
        .map(|j| (1.0 - u) * values[(k - 1) * n + j] + u * values[k * n + j])
        .collect()
}
