//! Effort: the integral of sum_j (s_j tau_j)^2, s_j = 1 (N^2 m^2 s) or 1 / tau_max_j
//! when normalized.

use super::{CostPoint, JointArgument, JointCost};
use motus_model::spatial::Real;

#[derive(Debug, Clone, PartialEq)]
pub struct Effort {
    pub weight: f64,
    pub scale: Vec<f64>,
    /// s_j^2.
    scale2: Vec<f64>,
}

impl Effort {
    pub fn new(weight: f64, scale: Vec<f64>) -> Self {
        let scale2 = scale.iter().map(|s| s * s).collect();
        Self {
            weight,
            scale,
            scale2,
        }
    }

    pub fn value<S: Real>(&self, at: &CostPoint<S>, weight: f64) -> S {
        let mut v = S::zero();
        for (t, s) in at.tau.iter().zip(&self.scale) {
            let u = *t * *s;
            v += u * u;
        }
        v * weight
    }
}

impl JointCost for Effort {
    fn argument(&self) -> JointArgument {
        JointArgument::Torque
    }
    fn slope(&self, j: usize, tau: f64, factor: f64) -> f64 {
        factor * 2.0 * self.weight * self.scale2[j] * tau
    }
    fn curvature(&self, j: usize, _tau: f64, factor: f64) -> f64 {
        factor * 2.0 * self.weight * self.scale2[j]
    }
}
