//! Change of potential energy (eq. 12): the integral of
//! sum_i (m_i g)^2 (h_i(q) - h_i(q(0)))^2, h_i the height of link i's centre of mass.

use super::CostPoint;
use motus_model::dynamics::com_heights;
use motus_model::spatial::Real;
use motus_model::Model;

#[derive(Debug, Clone, PartialEq)]
pub struct DeltaPotentialEnergy {
    pub weight: f64,
    /// Link COM heights at q(0).
    initial_heights: Vec<f64>,
    /// (m_i |g|)^2 of every link.
    factors: Vec<f64>,
}

impl DeltaPotentialEnergy {
    pub fn new(weight: f64, model: &Model, initial_heights: Vec<f64>) -> Self {
        let g2 = model.gravity.iter().map(|g| g * g).sum::<f64>();
        Self {
            weight,
            initial_heights,
            factors: model.links.iter().map(|l| l.mass * l.mass * g2).collect(),
        }
    }

    pub fn value<S: Real>(&self, at: &CostPoint<S>, weight: f64, heights: &mut Vec<S>) -> S {
        let n = at.model.dof();
        heights.resize(n, S::zero());
        com_heights(at.model, at.kinematics(), heights);
        let mut v = S::zero();
        for (i, link) in at.model.links.iter().enumerate() {
            if link.mass > 0.0 {
                let dh = heights[i] - self.initial_heights[i];
                v += dh * dh * self.factors[i];
            }
        }
        v * weight
    }
}
