//! IPOPT's filter line search (Waechter and Biegler, SIAM J. Optim. 16, 2005)
//! on the barrier objective phi and the l1 constraint violation theta, with
//! second-order corrections when a full step raises the violation.
//!
//! There is no feasibility restoration: a step that cannot be accepted ends
//! the solve.

use super::iterate::{Direction, Iterate, Point};
use super::kkt::Newton;
use super::layout::Layout;
use super::scaling::ScaledNlp;
use crate::solver::SolveStatus;

// The filter line search's constants, IPOPT's defaults.
const GAMMA_THETA: f64 = 1e-5;
const GAMMA_PHI: f64 = 1e-8;
const DELTA_SWITCH: f64 = 1.0;
const S_THETA: f64 = 1.1;
const S_PHI: f64 = 2.3;
const ETA_PHI: f64 = 1e-8;
const ALPHA_MIN_FRAC: f64 = 0.05;
/// IPOPT's max_soc.
const MAX_SECOND_ORDER_CORRECTIONS: usize = 4;
/// IPOPT's kappa_soc: corrections go on while each cuts theta by this factor.
const KAPPA_SOC: f64 = 0.99;

/// Pairs (theta, phi) that a new point must improve on in one of the two.
pub(super) struct Filter {
    entries: Vec<(f64, f64)>,
}

/// The most entries a filter reserves room for: at least the iteration limit
/// that [`crate::settings::SolverSettings`] accepts, so that no validated
/// solve grows one.
const MAX_RESERVED: usize = 1 << 20;

impl Filter {
    /// Room for the entries of `iterations` iterations (a filter gains at most
    /// one per iteration), up to [`MAX_RESERVED`]; beyond, it grows.
    pub fn for_iterations(iterations: usize) -> Self {
        Self {
            entries: Vec::with_capacity(iterations.min(MAX_RESERVED) + 1),
        }
    }

    pub fn acceptable(&self, theta: f64, phi: f64, margin: f64) -> bool {
        self.entries
            .iter()
            .all(|&(t, p)| theta <= t - margin || phi <= p - margin)
    }

    /// Adds an entry and drops those it dominates.
    pub fn add(&mut self, theta: f64, phi: f64) {
        self.entries.retain(|&(t, p)| t < theta || p < phi);
        self.entries.push((theta, phi));
    }

    pub fn clear(&mut self) {
        self.entries.clear();
    }
}

/// `lhs <= rhs` up to the rounding of quantities of the size of `base`, as IPOPT
/// compares in its line search (10 machine epsilons): near the solution the barrier
/// objective's change is at its rounding level, and an exact test would reject
/// every step.
fn at_most(lhs: f64, rhs: f64, base: f64) -> bool {
    lhs - rhs <= 10.0 * f64::EPSILON * base.abs()
}

/// Step sizes of an accepted step: primal part and lambda, bound multipliers.
pub(super) struct Step {
    pub alpha: f64,
    pub alpha_z: f64,
}

/// A trial point: its primal part, evaluations and constraint residual.
pub(super) struct Trial {
    w: Vec<f64>,
    pub point: Point,
    c: Vec<f64>,
}

impl Trial {
    /// Evaluates `it.w + alpha d`; false when that is not possible or not finite.
    fn evaluate(
        &mut self,
        nlp: &mut ScaledNlp,
        layout: &Layout,
        it: &Iterate,
        d: &Direction,
        alpha: f64,
    ) -> bool {
        for ((t, w), dv) in self.w.iter_mut().zip(&it.w).zip(&d.w) {
            *t = w + alpha * dv;
        }
        nlp.point(&self.w[..layout.n], &mut self.point).is_ok()
    }

    /// The constraint residual (kept in `c`), its l1 norm theta and the barrier
    /// objective phi.
    fn measure(&mut self, layout: &Layout, mu: f64) -> (f64, f64) {
        layout.residual(&self.point.g, &self.w, &mut self.c);
        let theta = self.c.iter().map(|v| v.abs()).sum();
        (theta, layout.barrier(mu, self.point.f, &self.w))
    }
}

/// The filter, the violation limits, and the work vectors of the trials.
pub(super) struct LineSearch {
    pub filter: Filter,
    theta_max: f64,
    theta_min: f64,
    /// The last trial: the accepted point after a successful search.
    pub trial: Trial,
    c_soc: Vec<f64>,
    soc: Direction,
}

/// What stays fixed during one search: the iterate's theta and phi, and the
/// directional derivative of phi.
struct Reference {
    theta: f64,
    phi: f64,
    slope: f64,
}

impl LineSearch {
    /// Sized for `layout`, with room in the filter for `max_iterations` entries.
    pub fn new(layout: &Layout, max_iterations: usize) -> Self {
        let (n, m) = (layout.n, layout.m);
        Self {
            filter: Filter::for_iterations(max_iterations),
            theta_max: 0.0,
            theta_min: 0.0,
            trial: Trial {
                w: vec![0.0; n + m],
                point: Point::new(m),
                c: vec![0.0; m],
            },
            c_soc: vec![0.0; m],
            soc: Direction::new(layout),
        }
    }

    /// IPOPT's theta_max and theta_min, from the start's violation.
    pub fn set_violation_limits(&mut self, theta_start: f64) {
        self.theta_max = 1e4 * theta_start.max(1.0);
        self.theta_min = 1e-4 * theta_start.max(1.0);
    }

    /// Searches along `d` from `it` (constraint violation `theta` there) for
    /// barrier parameter `mu`; the second-order corrections solve for
    /// `targets`. On success `d` holds the accepted direction and
    /// [`Self::trial`] the accepted point.
    #[allow(clippy::too_many_arguments)]
    pub fn search(
        &mut self,
        nlp: &mut ScaledNlp,
        newton: &mut Newton,
        layout: &Layout,
        it: &Iterate,
        theta: f64,
        mu: f64,
        targets: &[f64],
        tau: f64,
        d: &mut Direction,
    ) -> Result<Step, SolveStatus> {
        let n = layout.n;
        let phi = layout.barrier(mu, it.at.f, &it.w);
        let mut slope: f64 = it.grad.iter().zip(&d.w[..n]).map(|(g, v)| g * v).sum();
        for b in &layout.bounds {
            slope -= mu * b.rate(&d.w) / b.slack(&it.w);
        }
        if !slope.is_finite() {
            return Err(SolveStatus::Failed);
        }
        let reference = Reference { theta, phi, slope };
        let (alpha_max, alpha_z) = it.step_to_boundary(layout, d, tau);
        // IPOPT's smallest step before it would restore feasibility.
        let alpha_min = ALPHA_MIN_FRAC
            * if slope < 0.0 {
                let base = GAMMA_THETA.min(GAMMA_PHI * theta / -slope);
                if theta <= self.theta_min {
                    base.min(DELTA_SWITCH * theta.powf(S_THETA) / (-slope).powf(S_PHI))
                } else {
                    base
                }
            } else {
                GAMMA_THETA
            };
        let mut alpha = alpha_max;
        let mut first = true;
        loop {
            if self.trial.evaluate(nlp, layout, it, d, alpha) {
                let (theta_trial, phi_trial) = self.trial.measure(layout, mu);
                if self.accept(&reference, alpha, theta_trial, phi_trial) {
                    return Ok(Step { alpha, alpha_z });
                }
                if first && theta_trial >= theta {
                    let corrected = self.second_order_corrections(
                        nlp,
                        newton,
                        layout,
                        it,
                        &reference,
                        alpha,
                        mu,
                        targets,
                        tau,
                        theta_trial,
                    );
                    if let Some(step) = corrected {
                        std::mem::swap(d, &mut self.soc);
                        return Ok(step);
                    }
                }
            }
            first = false;
            alpha *= 0.5;
            if alpha < alpha_min {
                return Err(SolveStatus::Failed);
            }
        }
    }

    /// Up to [`MAX_SECOND_ORDER_CORRECTIONS`] corrections of a rejected full
    /// step `alpha`, whose trial is in [`Self::trial`]; the accepted one's
    /// step, its direction then in `soc`.
    #[allow(clippy::too_many_arguments)]
    fn second_order_corrections(
        &mut self,
        nlp: &mut ScaledNlp,
        newton: &mut Newton,
        layout: &Layout,
        it: &Iterate,
        reference: &Reference,
        alpha: f64,
        mu: f64,
        targets: &[f64],
        tau: f64,
        theta_trial: f64,
    ) -> Option<Step> {
        for ((v, a), b) in self.c_soc.iter_mut().zip(&it.c).zip(&self.trial.c) {
            *v = alpha * a + b;
        }
        let mut theta_prev = theta_trial;
        for _ in 0..MAX_SECOND_ORDER_CORRECTIONS {
            newton.direction(layout, it, &self.c_soc, targets, &mut self.soc);
            let (alpha_soc, alpha_z) = it.step_to_boundary(layout, &self.soc, tau);
            if !self.trial.evaluate(nlp, layout, it, &self.soc, alpha_soc) {
                return None;
            }
            let (theta_soc, phi_soc) = self.trial.measure(layout, mu);
            if self.accept(reference, alpha, theta_soc, phi_soc) {
                return Some(Step {
                    alpha: alpha_soc,
                    alpha_z,
                });
            }
            if theta_soc > KAPPA_SOC * theta_prev {
                return None;
            }
            theta_prev = theta_soc;
            for (v, cn) in self.c_soc.iter_mut().zip(&self.trial.c) {
                *v = alpha_soc * *v + cn;
            }
        }
        None
    }

    /// Whether the filter accepts a trial; an accepted step that is not
    /// f-type enters the filter.
    fn accept(
        &mut self,
        reference: &Reference,
        alpha: f64,
        theta_trial: f64,
        phi_trial: f64,
    ) -> bool {
        match self.acceptable(reference, alpha, theta_trial, phi_trial) {
            Some(f_type) => {
                if !f_type {
                    let Reference { theta, phi, .. } = *reference;
                    self.filter
                        .add((1.0 - GAMMA_THETA) * theta, phi - GAMMA_PHI * theta);
                }
                true
            }
            None => false,
        }
    }

    /// Whether a trial point is acceptable; `Some(true)` for an f-type step
    /// (switching condition and Armijo), which leaves the filter unchanged.
    fn acceptable(
        &self,
        reference: &Reference,
        alpha: f64,
        theta_trial: f64,
        phi_trial: f64,
    ) -> Option<bool> {
        let Reference { theta, phi, slope } = *reference;
        if theta_trial.is_nan() || theta_trial > self.theta_max || !phi_trial.is_finite() {
            return None;
        }
        if !self.filter.acceptable(theta_trial, phi_trial, 0.0) {
            return None;
        }
        let switching =
            slope < 0.0 && alpha * (-slope).powf(S_PHI) > DELTA_SWITCH * theta.powf(S_THETA);
        if theta <= self.theta_min && switching {
            return at_most(phi_trial - phi, ETA_PHI * alpha * slope, phi).then_some(true);
        }
        let decrease = at_most(theta_trial, (1.0 - GAMMA_THETA) * theta, theta)
            || at_most(phi_trial - phi, -GAMMA_PHI * theta, phi);
        decrease.then_some(false)
    }
}
