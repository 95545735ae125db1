//! State variable elimination (direct shooting, Table 1): the torques at the N+1 grid
//! points (linearly interpolated in time) and T are the variables; q and qd follow from
//! integrating the state equations (eq. 9) with the classical 4th-order Runge-Kutta
//! method at every evaluation. Derivatives are exact: forward-mode AD through the
//! integrator (the direct differentiation method of the paper's "design sensitivity
//! analysis"), never finite differences.
//!
//! Outputs: q(T) - q_f and qd(T) - qd_f (where given), end-effector positions at T minus
//! their targets, q_j at grid points 1..N for joints with finite path bounds, and the
//! trapezoid quadrature of the integral objective over the grid.

use crate::ad::{LocalFunction, Scratch};
use crate::blocks::integrand;
use crate::task::Problem;
use motus_model::dynamics::{forward_dynamics, point_position};
use motus_model::spatial::{c, Real};
use std::sync::Arc;

#[derive(Debug, Clone)]
pub struct ShootingBlock {
    pub problem: Arc<Problem>,
    pub intervals: usize,
    pub substeps: usize,
    /// Local position of T, or None for fixed time.
    pub time: Option<usize>,
    pub fixed_time: f64,
    /// Local position of tau(node 0, joint 0); tau(i, j) at tau_offset + i n + j.
    pub tau_offset: usize,
    pub inputs: usize,
    /// Joints with finite path bounds (rows at nodes 1..N).
    pub bounded_joints: Vec<usize>,
    pub with_objective: bool,
}

impl ShootingBlock {
    pub fn final_rows(&self) -> usize {
        let p = &self.problem;
        let n = p.model.dof();
        n * usize::from(p.q_final.is_some())
            + n * usize::from(p.qd_final.is_some())
            + 3 * p.final_points.len()
    }

    /// Integrates and calls `visit(node, q, qd, tau)` at every grid node 0..=N.
    /// Returns false if the dynamics failed (singular mass matrix or non-finite state).
    pub fn simulate<S: Real>(
        &self,
        x: &[S],
        sc: &mut Scratch<S>,
        mut visit: impl FnMut(usize, &[S], &[S], &[S], &mut Scratch<S>),
    ) -> bool {
        let p = &*self.problem;
        let model = &p.model;
        let n = model.dof();
        let t = self.time.map_or(c::<S>(self.fixed_time), |i| x[i]);
        let dt = t * (1.0 / (self.intervals * self.substeps) as f64);
        let mut q: Vec<S> = p.q0.iter().map(|&v| c(v)).collect();
        let mut qd: Vec<S> = p.qd0.iter().map(|&v| c(v)).collect();
        let tau_at = |i: usize, j: usize| x[self.tau_offset + i * n + j];
        let mut tau = vec![S::zero(); n];
        let mut k = vec![[S::zero(); 4]; 2 * n];
        let mut qs = vec![S::zero(); n];
        let mut qds = vec![S::zero(); n];
        for j in 0..n {
            tau[j] = tau_at(0, j);
        }
        let mut tau0 = tau.clone();
        visit(0, &q, &qd, &tau, sc);
        for i in 0..self.intervals {
            for sub in 0..self.substeps {
                // Stages at u = sub/m, (sub + 1/2)/m, (sub + 1)/m of the interval.
                for (stage, frac) in [(0usize, 0.0), (1, 0.5), (2, 0.5), (3, 1.0)] {
                    let u = (sub as f64 + frac) / self.substeps as f64;
                    for j in 0..n {
                        tau[j] = tau_at(i, j) * (1.0 - u) + tau_at(i + 1, j) * u;
                        let (dq_prev, dqd_prev, h) = match stage {
                            0 => (S::zero(), S::zero(), 0.0),
                            1 => (k[j][0], k[n + j][0], 0.5),
                            2 => (k[j][1], k[n + j][1], 0.5),
                            _ => (k[j][2], k[n + j][2], 1.0),
                        };
                        qs[j] = q[j] + dq_prev * dt * h;
                        qds[j] = qd[j] + dqd_prev * dt * h;
                    }
                    let Ok(acc) = forward_dynamics(model, &mut sc.data, &qs, &qds, &tau, &p.loads)
                    else {
                        return false;
                    };
                    for j in 0..n {
                        k[j][stage] = qds[j];
                        k[n + j][stage] = acc[j];
                    }
                }
                for j in 0..n {
                    q[j] += (k[j][0] + k[j][1] * 2.0 + k[j][2] * 2.0 + k[j][3]) * dt * (1.0 / 6.0);
                    qd[j] += (k[n + j][0] + k[n + j][1] * 2.0 + k[n + j][2] * 2.0 + k[n + j][3])
                        * dt
                        * (1.0 / 6.0);
                }
            }
            if !q.iter().chain(&qd).all(|v| v.re().is_finite()) {
                return false;
            }
            for j in 0..n {
                tau0[j] = tau_at(i + 1, j);
            }
            visit(i + 1, &q, &qd, &tau0, sc);
        }
        true
    }
}

impl LocalFunction for ShootingBlock {
    fn inputs(&self) -> usize {
        self.inputs
    }
    fn outputs(&self) -> usize {
        self.final_rows()
            + self.bounded_joints.len() * self.intervals
            + usize::from(self.with_objective)
    }

    fn eval<S: Real>(&self, x: &[S], out: &mut [S], sc: &mut Scratch<S>) {
        let p = Arc::clone(&self.problem);
        let n = p.model.dof();
        let nint = self.intervals;
        let t = self.time.map_or(c::<S>(self.fixed_time), |i| x[i]);
        let final_rows = self.final_rows();
        let path_rows = self.bounded_joints.len() * nint;
        let mut objective = S::zero();
        let mut final_state: Option<(Vec<S>, Vec<S>)> = None;
        let ok = self.simulate(x, sc, |node, q, qd, tau, sc| {
            if node > 0 {
                for (b, &j) in self.bounded_joints.iter().enumerate() {
                    out[final_rows + b * nint + node - 1] = q[j];
                }
            }
            if self.with_objective {
                let w = if node == 0 || node == nint { 0.5 } else { 1.0 } / nint as f64;
                sc.q.copy_from_slice(q);
                sc.qd.copy_from_slice(qd);
                sc.tau.copy_from_slice(tau);
                motus_model::dynamics::forward_kinematics(&p.model, &mut sc.data, q);
                objective += integrand(&p, sc) * w;
            }
            if node == nint {
                final_state = Some((q.to_vec(), qd.to_vec()));
            }
        });
        let nan = S::from(f64::NAN);
        let Some((q, qd)) = final_state.filter(|_| ok) else {
            out.iter_mut().for_each(|v| *v = nan);
            return;
        };
        let mut r = 0;
        if let Some(qf) = &p.q_final {
            for j in 0..n {
                out[r] = q[j] - qf[j];
                r += 1;
            }
        }
        if let Some(qdf) = &p.qd_final {
            for j in 0..n {
                out[r] = qd[j] - qdf[j];
                r += 1;
            }
        }
        if !p.final_points.is_empty() {
            motus_model::dynamics::forward_kinematics(&p.model, &mut sc.data, &q);
            for (point, target) in &p.final_points {
                let pt = &p.model.points[*point];
                let pos = point_position(&sc.data, pt.link, &pt.position);
                for a in 0..3 {
                    out[r] = pos.0[a] - target[a];
                    r += 1;
                }
            }
        }
        debug_assert_eq!(r, final_rows);
        if self.with_objective {
            out[final_rows + path_rows] = objective * t;
        }
    }
}
