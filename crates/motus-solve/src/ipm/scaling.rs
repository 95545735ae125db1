//! IPOPT's gradient-based scaling, and the NLP's evaluations in that scaling.
//!
//! The objective and each row are scaled once, at the start point, so that
//! no gradient entry exceeds [`MAX_GRADIENT`]; the method then works on the
//! scaled problem only.

use super::iterate::Point;
use crate::nlp::Nlp;

/// IPOPT's nlp_scaling_max_gradient.
const MAX_GRADIENT: f64 = 100.0;
/// IPOPT's nlp_scaling_min_value.
const MIN_FACTOR: f64 = 1e-8;

/// Factors of the objective and of each row.
pub(super) struct Scaling {
    pub objective: f64,
    pub rows: Vec<f64>,
}

impl Scaling {
    /// From the unscaled gradient and Jacobian at the start; the fixed
    /// variables' entries do not count.
    pub fn gradient_based(
        grad: &[f64],
        jac: &[f64],
        jacobian: &[(usize, usize)],
        fixed: &[bool],
        m: usize,
    ) -> Self {
        let factor = |largest: f64| {
            if largest > MAX_GRADIENT {
                (MAX_GRADIENT / largest).max(MIN_FACTOR)
            } else {
                1.0
            }
        };
        let objective = factor(
            grad.iter()
                .zip(fixed)
                .filter(|(_, &f)| !f)
                .fold(0.0f64, |a, (g, _)| a.max(g.abs())),
        );
        let mut row_max = vec![0.0f64; m];
        for (&(r, c), &v) in jacobian.iter().zip(jac) {
            if !fixed[c] {
                row_max[r] = row_max[r].max(v.abs());
            }
        }
        let rows = row_max.iter().map(|&v| factor(v)).collect();
        Self { objective, rows }
    }

    /// Scales a gradient and Jacobian in place.
    pub fn first_order(&self, jacobian: &[(usize, usize)], grad: &mut [f64], jac: &mut [f64]) {
        for v in grad {
            *v *= self.objective;
        }
        for (&(r, _), v) in jacobian.iter().zip(jac) {
            *v *= self.rows[r];
        }
    }
}

/// An evaluation that failed or was not finite; the NLP's own message is
/// dropped, so that a failed trial point allocates nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Unusable;

/// The NLP as the method sees it: every evaluation scaled and checked finite.
pub(super) struct ScaledNlp<'a> {
    pub nlp: &'a mut dyn Nlp,
    pub scaling: Scaling,
    /// The NLP's multipliers for a Hessian evaluation.
    lambda: Vec<f64>,
}

impl<'a> ScaledNlp<'a> {
    pub fn new(nlp: &'a mut dyn Nlp, scaling: Scaling) -> Self {
        let lambda = vec![0.0; scaling.rows.len()];
        Self {
            nlp,
            scaling,
            lambda,
        }
    }

    /// Objective and constraints at `x`.
    pub fn point(&mut self, x: &[f64], point: &mut Point) -> Result<(), Unusable> {
        let f = self.nlp.objective(x).map_err(|_| Unusable)? * self.scaling.objective;
        self.nlp
            .constraints(x, &mut point.g)
            .map_err(|_| Unusable)?;
        for (v, s) in point.g.iter_mut().zip(&self.scaling.rows) {
            *v *= s;
        }
        point.f = f;
        if !f.is_finite() || point.g.iter().any(|v| !v.is_finite()) {
            return Err(Unusable);
        }
        Ok(())
    }

    /// Objective gradient and Jacobian values at `x`.
    pub fn first_order(
        &mut self,
        x: &[f64],
        jacobian: &[(usize, usize)],
        grad: &mut [f64],
        jac: &mut [f64],
    ) -> Result<(), Unusable> {
        self.nlp.gradient(x, grad).map_err(|_| Unusable)?;
        self.nlp.jacobian_values(x, jac).map_err(|_| Unusable)?;
        self.scaling.first_order(jacobian, grad, jac);
        if grad.iter().chain(jac.iter()).any(|v| !v.is_finite()) {
            return Err(Unusable);
        }
        Ok(())
    }

    /// Hessian of the scaled Lagrangian with multipliers `lambda` of the scaled rows.
    pub fn hessian(&mut self, x: &[f64], lambda: &[f64], hess: &mut [f64]) -> Result<(), Unusable> {
        for ((v, l), s) in self.lambda.iter_mut().zip(lambda).zip(&self.scaling.rows) {
            *v = l * s;
        }
        self.nlp
            .hessian_values(x, self.scaling.objective, &self.lambda, hess)
            .map_err(|_| Unusable)?;
        if hess.iter().any(|v| !v.is_finite()) {
            return Err(Unusable);
        }
        Ok(())
    }
}
