//! The primal-dual iterate, the evaluations at it and the residuals derived
//! from them; search directions in the same unknowns.

use super::layout::Layout;

/// IPOPT's kappa_sigma: bound multipliers stay within this factor of mu / slack.
const KAPPA_SIGMA: f64 = 1e10;

/// Evaluations of the scaled problem at one point.
pub(super) struct Point {
    pub f: f64,
    pub g: Vec<f64>,
}

impl Point {
    pub fn new(m: usize) -> Self {
        Self {
            f: 0.0,
            g: vec![0.0; m],
        }
    }
}

/// A search direction in all unknowns.
pub(super) struct Direction {
    pub w: Vec<f64>,
    pub lambda: Vec<f64>,
    pub z: Vec<f64>,
}

impl Direction {
    pub fn new(layout: &Layout) -> Self {
        Self {
            w: vec![0.0; layout.n + layout.m],
            lambda: vec![0.0; layout.m],
            z: vec![0.0; layout.bounds.len()],
        }
    }
}

/// The iterate (w, lambda, z) and what the method knows at it.
pub(super) struct Iterate {
    pub w: Vec<f64>,
    /// One per row.
    pub lambda: Vec<f64>,
    /// One per bound of the layout.
    pub z: Vec<f64>,
    pub at: Point,
    /// Scaled objective gradient.
    pub grad: Vec<f64>,
    /// Scaled Jacobian values.
    pub jac: Vec<f64>,
    /// Hessian values, evaluated only once the iterate is known not to be optimal.
    pub hess: Vec<f64>,
    /// Constraint residual c(w).
    pub c: Vec<f64>,
    /// Gradient of the Lagrangian in w without the bound multipliers.
    pub grad_lag: Vec<f64>,
    /// ... and with them: the dual residual.
    pub dual: Vec<f64>,
}

impl Iterate {
    /// At `x` (slacks zero), all multipliers zero, with room for the derivatives.
    pub fn new(layout: &Layout, x: &[f64], hessian_nonzeros: usize) -> Self {
        let (n, m) = (layout.n, layout.m);
        let mut w = vec![0.0; n + m];
        w[..n].copy_from_slice(x);
        Self {
            w,
            lambda: vec![0.0; m],
            z: vec![0.0; layout.bounds.len()],
            at: Point::new(m),
            grad: vec![0.0; n],
            jac: vec![0.0; layout.jacobian.len()],
            hess: vec![0.0; hessian_nonzeros],
            c: vec![0.0; m],
            grad_lag: vec![0.0; n + m],
            dual: vec![0.0; n + m],
        }
    }

    /// Updates `c`, `grad_lag` and `dual` from the iterate and its evaluations.
    pub fn residuals(&mut self, layout: &Layout) {
        layout.residual(&self.at.g, &self.w, &mut self.c);
        layout.lagrangian_gradient(&self.grad, &self.jac, &self.lambda, &mut self.grad_lag);
        self.dual.copy_from_slice(&self.grad_lag);
        for (b, &z) in layout.bounds.iter().zip(&self.z) {
            self.dual[b.index] += if b.upper { z } else { -z };
        }
    }

    /// Average complementarity.
    pub fn average_complementarity(&self, layout: &Layout) -> f64 {
        if layout.bounds.is_empty() {
            return 0.0;
        }
        let total: f64 = layout
            .bounds
            .iter()
            .enumerate()
            .map(|(k, b)| b.slack(&self.w) * self.z[k])
            .sum();
        total / layout.bounds.len() as f64
    }

    /// Largest steps in (0, 1] that keep slacks and multipliers a fraction
    /// `tau` of their distance from zero: (primal, dual).
    pub fn step_to_boundary(&self, layout: &Layout, d: &Direction, tau: f64) -> (f64, f64) {
        let mut alpha_p: f64 = 1.0;
        let mut alpha_d: f64 = 1.0;
        for (k, b) in layout.bounds.iter().enumerate() {
            let rate = b.rate(&d.w);
            if rate < 0.0 {
                alpha_p = alpha_p.min(-tau * b.slack(&self.w) / rate);
            }
            if d.z[k] < 0.0 {
                alpha_d = alpha_d.min(-tau * self.z[k] / d.z[k]);
            }
        }
        (alpha_p, alpha_d)
    }

    /// Moves by `alpha` along the primal part of `d` and lambda, by `alpha_z`
    /// along the bound multipliers, which then stay within a factor
    /// [`KAPPA_SIGMA`] of `mu / slack` (IPOPT's safeguard).
    pub fn advance(&mut self, layout: &Layout, d: &Direction, alpha: f64, alpha_z: f64, mu: f64) {
        for (v, dv) in self.w.iter_mut().zip(&d.w) {
            *v += alpha * dv;
        }
        for (v, dv) in self.lambda.iter_mut().zip(&d.lambda) {
            *v += alpha * dv;
        }
        for (k, b) in layout.bounds.iter().enumerate() {
            let z = self.z[k] + alpha_z * d.z[k];
            let s = b.slack(&self.w);
            let (lo, hi) = (mu / (KAPPA_SIGMA * s), KAPPA_SIGMA * mu / s);
            self.z[k] = z.clamp(lo, hi.max(lo));
        }
    }
}

pub(super) fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}
