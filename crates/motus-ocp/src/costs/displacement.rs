//! Joint displacement (eq. 11): the integral of sum_j w_j (q_j - q^N_j)^2.

use super::{CostPoint, JointArgument, JointCost};
use motus_model::spatial::Real;
use motus_model::Model;

#[derive(Debug, Clone, PartialEq)]
pub struct JointDisplacement {
    pub weight: f64,
    pub joint_weights: Vec<f64>,
    /// q^N of every joint.
    natural: Vec<f64>,
}

impl JointDisplacement {
    pub fn new(weight: f64, joint_weights: Vec<f64>, model: &Model) -> Self {
        Self {
            weight,
            joint_weights,
            natural: model.q_natural(),
        }
    }

    pub fn value<S: Real>(&self, at: &CostPoint<S>, weight: f64) -> S {
        let mut v = S::zero();
        for j in 0..self.natural.len() {
            let d = at.q[j] - self.natural[j];
            v += d * d * self.joint_weights[j];
        }
        v * weight
    }
}

impl JointCost for JointDisplacement {
    fn argument(&self) -> JointArgument {
        JointArgument::Position
    }
    fn slope(&self, j: usize, q: f64, factor: f64) -> f64 {
        factor * 2.0 * self.weight * self.joint_weights[j] * (q - self.natural[j])
    }
    fn curvature(&self, j: usize, _q: f64, factor: f64) -> f64 {
        factor * 2.0 * self.weight * self.joint_weights[j]
    }
}
