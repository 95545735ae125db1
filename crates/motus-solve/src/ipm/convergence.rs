//! IPOPT's scaled optimality error and the tests that end a solve: converged,
//! converged to the acceptable level, or stopped by a limit.

use super::iterate::{max_abs, Iterate};
use super::layout::Layout;
use crate::solver::{IterationInfo, SolveStatus, SolverOptions};
use std::sync::atomic::Ordering;
use std::time::Instant;

/// IPOPT's s_max of the scaled optimality error.
const S_MAX: f64 = 100.0;
/// IPOPT's acceptable_iter: iterations in a row at the acceptable level.
const ACCEPTABLE_ITERATIONS: usize = 15;
/// Iterates beyond this size count as diverging (IPOPT's diverging_iterates_tol).
const DIVERGING: f64 = 1e20;

/// The parts of IPOPT's optimality error E_0 at an iterate (scaled problem).
pub(super) struct OptimalityError {
    /// Max-norm of the dual residual.
    pub dual: f64,
    /// Max-norm of the constraint residual.
    pub primal: f64,
    /// l1 norm of the constraint residual (the line search's theta).
    pub primal_l1: f64,
    /// Largest complementarity product.
    pub complementarity: f64,
    /// The dual and complementarity scaling s_d and s_c.
    pub s_d: f64,
    pub s_c: f64,
    /// E_0 itself.
    pub error: f64,
    /// Max-norm of the constraint residual in the NLP's own units.
    pub unscaled_violation: f64,
}

impl OptimalityError {
    /// From `it`'s residuals (see [`Iterate::residuals`]).
    pub fn at(layout: &Layout, it: &Iterate, row_scale: &[f64]) -> Self {
        let dual = max_abs(&it.dual);
        let primal = max_abs(&it.c);
        let primal_l1: f64 = it.c.iter().map(|v| v.abs()).sum();
        let complementarity = layout
            .bounds
            .iter()
            .zip(&it.z)
            .fold(0.0f64, |a, (b, &z)| a.max(b.slack(&it.w) * z));
        let z_sum: f64 = it.z.iter().sum();
        let lambda_sum: f64 = it.lambda.iter().map(|l| l.abs()).sum();
        let count = layout.bounds.len();
        let s_d = ((lambda_sum + z_sum) / (layout.m + count).max(1) as f64).max(S_MAX) / S_MAX;
        let s_c = (z_sum / count.max(1) as f64).max(S_MAX) / S_MAX;
        let error = (dual / s_d).max(primal).max(complementarity / s_c);
        let unscaled_violation =
            it.c.iter()
                .zip(row_scale)
                .fold(0.0f64, |a, (v, s)| a.max((v / s).abs()));
        Self {
            dual,
            primal,
            primal_l1,
            complementarity,
            s_d,
            s_c,
            error,
            unscaled_violation,
        }
    }

    /// The optimality error of the barrier problem for `mu`: complementarity
    /// measured against mu rather than zero.
    pub fn barrier_error(&self, layout: &Layout, it: &Iterate, mu: f64) -> f64 {
        let mut worst = 0.0f64;
        for (b, &z) in layout.bounds.iter().zip(&it.z) {
            worst = worst.max((b.slack(&it.w) * z - mu).abs());
        }
        (self.dual / self.s_d)
            .max(self.primal)
            .max(worst / self.s_c)
    }

    /// The observer's report of iteration `iteration`.
    pub fn report(&self, iteration: usize, objective: f64, mu: f64) -> IterationInfo {
        IterationInfo {
            iteration,
            objective,
            primal_infeasibility: self.unscaled_violation,
            dual_infeasibility: self.dual,
            mu,
        }
    }
}

/// The termination tests, and the count of acceptable iterations in a row.
#[derive(Default)]
pub(super) struct Convergence {
    acceptable: usize,
}

impl Convergence {
    /// Why the solve ends at iteration `iteration`, if it does. The
    /// tolerance test also asks the unscaled dual residual and
    /// complementarity to be consistent with a solution, as IPOPT does.
    pub fn verdict(
        &mut self,
        e: &OptimalityError,
        objective_scale: f64,
        w: &[f64],
        iteration: usize,
        options: &SolverOptions,
        started: Instant,
    ) -> Option<SolveStatus> {
        let unscaled_dual = e.dual / objective_scale;
        let unscaled_compl = e.complementarity / objective_scale;
        let consistent = unscaled_dual <= 1.0 && unscaled_compl <= 1e-4;
        if e.error <= options.tolerance
            && e.unscaled_violation <= options.constraint_tolerance
            && consistent
        {
            return Some(SolveStatus::Solved);
        }
        let acceptable_violation = options
            .acceptable_tolerance
            .max(options.constraint_tolerance);
        if e.error <= options.acceptable_tolerance && e.unscaled_violation <= acceptable_violation {
            self.acceptable += 1;
            if self.acceptable >= ACCEPTABLE_ITERATIONS {
                return Some(SolveStatus::SolvedToAcceptableLevel);
            }
        } else {
            self.acceptable = 0;
        }
        if iteration >= options.max_iterations {
            return Some(SolveStatus::MaxIterations);
        }
        if options
            .stop
            .as_ref()
            .is_some_and(|s| s.load(Ordering::Relaxed))
        {
            return Some(SolveStatus::UserStop);
        }
        if options
            .max_seconds
            .is_some_and(|limit| started.elapsed().as_secs_f64() >= limit || limit.is_nan())
        {
            return Some(SolveStatus::MaxTime);
        }
        if w.iter().any(|v| v.abs() > DIVERGING) {
            return Some(SolveStatus::DivergingIterates);
        }
        None
    }
}
