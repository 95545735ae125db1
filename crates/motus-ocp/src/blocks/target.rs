//! End-effector positions at t = T minus their targets (eq. 17), 3 rows per target,
//! with closed-form derivatives over q: the point Jacobians and the closed-form point
//! Hessian.

use super::ad::{LocalFunction, Scratch};
use super::kinematic::{add_point_hessians, KinematicScratch, KinematicWork};
use super::{Block, Derivatives, InputMap, Workspace};
use motus_model::dynamics::{forward_kinematics, point_jacobian, point_position};
use motus_model::spatial::Real;
use motus_model::Model;
use std::sync::Arc;

/// End-effector positions at t = T minus their targets, a function of q; `map` gives
/// q over the block's variables.
#[derive(Debug, Clone)]
pub struct TargetBlock {
    pub model: Arc<Model>,
    /// (point, world target).
    pub targets: Vec<(usize, [f64; 3])>,
    pub map: InputMap,
}

impl LocalFunction for TargetBlock {
    fn inputs(&self) -> usize {
        self.model.dof()
    }
    fn outputs(&self) -> usize {
        3 * self.targets.len()
    }
    fn eval<S: Real>(&self, q: &[S], out: &mut [S], sc: &mut Scratch<S>) {
        let model = &*self.model;
        forward_kinematics(model, &mut sc.data, q);
        for (k, (point, target)) in self.targets.iter().enumerate() {
            let pt = &model.points[*point];
            let pos = point_position(&sc.data, pt.link, &pt.position);
            for a in 0..3 {
                out[3 * k + a] = pos.0[a] - target[a];
            }
        }
    }
}

impl Block for TargetBlock {
    fn variables(&self) -> usize {
        self.map.variables
    }
    fn outputs(&self) -> usize {
        3 * self.targets.len()
    }

    fn derivatives(&self) -> Derivatives {
        Derivatives::ClosedForm
    }

    fn values(&self, x: &[f64], values: &mut [f64], work: &mut Workspace) {
        let sc = work.get::<KinematicScratch>();
        self.map.apply(x, &mut sc.q);
        self.eval(&sc.q, values, &mut sc.s0);
    }

    fn jacobian(&self, x: &[f64], values: &mut [f64], jac: &mut [f64], work: &mut Workspace) {
        let rows = 3 * self.targets.len();
        let sc = work.get::<KinematicScratch>();
        sc.jacobian_through(&self.map, x, rows, values, jac, |q, v, j, kw, _| {
            self.jacobian_closed_form(q, v, j, kw)
        });
    }

    fn hessian(&self, x: &[f64], weights: &[f64], hess: &mut [f64], work: &mut Workspace) {
        let sc = work.get::<KinematicScratch>();
        sc.hessian_through(&self.map, x, hess, |q, h, kw, _, _| {
            self.hessian_closed_form(q, weights, h, kw)
        });
    }
}

impl TargetBlock {
    /// Values and Jacobian (3 rows per target, x n) at q, in closed form.
    pub fn jacobian_closed_form(
        &self,
        q: &[f64],
        values: &mut [f64],
        jac: &mut [f64],
        kw: &mut KinematicWork,
    ) {
        let model = &*self.model;
        let n = model.dof();
        forward_kinematics(model, &mut kw.data, q);
        for (k, (point, target)) in self.targets.iter().enumerate() {
            let pt = &model.points[*point];
            let x = point_position(&kw.data, pt.link, &pt.position);
            for a in 0..3 {
                values[3 * k + a] = x.0[a] - target[a];
            }
            point_jacobian(
                model,
                &kw.data,
                pt.link,
                &pt.position,
                &mut jac[3 * n * k..3 * n * (k + 1)],
            );
        }
    }

    /// Adds the Hessian of `sum_r weights[r] y_r` over q into `hess` (packed lower
    /// triangle), in closed form.
    pub fn hessian_closed_form(
        &self,
        q: &[f64],
        weights: &[f64],
        hess: &mut [f64],
        kw: &mut KinematicWork,
    ) {
        let model = &*self.model;
        let points = self.targets.iter().enumerate().map(|(k, (point, _))| {
            let pt = &model.points[*point];
            let g = [weights[3 * k], weights[3 * k + 1], weights[3 * k + 2]];
            (pt.link, pt.position, g)
        });
        add_point_hessians(model, q, points, hess, kw);
    }
}
