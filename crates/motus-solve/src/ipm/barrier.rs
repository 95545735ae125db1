//! The barrier parameter mu: IPOPT's quality-function oracle while the
//! iterates make progress against a (theta, f) filter (free mode), monotone
//! Fiacco-McCormick decrease once they stop (Nocedal, Waechter and Waltz,
//! SIAM J. Optim. 19, 2009).
//!
//! One addition: the oracle also weighs Mehrotra's second-order corrector
//! (Mehrotra, SIAM J. Optim. 2, 1992; one more solve with the same factor) and
//! keeps whichever direction its model prefers. Bang-bang optima put many
//! bounds near activity, where the corrector pays.

use super::convergence::OptimalityError;
use super::iterate::{Direction, Iterate};
use super::kkt::Newton;
use super::layout::Layout;
use super::line_search::Filter;
use crate::solver::SolverOptions;

/// Smallest barrier parameter.
pub(super) const MU_MIN: f64 = 1e-11;
/// Golden-section steps of the quality-function search over log sigma.
const QUALITY_SECTIONS: usize = 12;
/// Largest centering factor of the barrier-parameter oracle.
const SIGMA_MAX: f64 = 100.0;
/// IPOPT's filter_margin_fact of the free-mode progress test.
const FILTER_MARGIN: f64 = 1e-5;
/// IPOPT's mu_linear_decrease_factor and mu_superlinear_decrease_power.
const KAPPA_MU: f64 = 0.2;
const THETA_MU: f64 = 1.5;
/// IPOPT's barrier_tol_factor: a barrier problem counts as solved at this
/// multiple of mu.
const KAPPA_EPSILON: f64 = 10.0;
/// The first mu of fixed mode, relative to the average complementarity.
const FIXED_MODE_START: f64 = 0.8;
/// The fraction-to-the-boundary rule's floor of tau.
const TAU_MIN: f64 = 0.99;

/// The barrier parameter, its mode, and the work of the quality function.
pub(super) struct Barrier {
    pub mu: f64,
    mu_max: f64,
    /// The quality-function rule (true) or the monotone decrease.
    free_mode: bool,
    /// (theta, f) of the free-mode iterates: progress is judged against it.
    progress: Filter,
    affine: Direction,
    centered: Direction,
    corrected: Direction,
    zeros: Vec<f64>,
    centring: Vec<f64>,
    correction: Vec<f64>,
    /// Per bound, for the trial sigmas: see [`Barrier::best_centring`].
    table: Vec<[f64; 6]>,
    relative: Vec<[f64; 4]>,
}

impl Barrier {
    /// Starts at the average complementarity `complementarity`; room in the
    /// progress filter for `max_iterations` entries.
    pub fn new(layout: &Layout, complementarity: f64, max_iterations: usize) -> Self {
        let count = layout.bounds.len();
        let mu = complementarity.max(MU_MIN);
        Self {
            mu,
            mu_max: 1e3 * mu.max(1.0),
            free_mode: true,
            progress: Filter::for_iterations(max_iterations),
            affine: Direction::new(layout),
            centered: Direction::new(layout),
            corrected: Direction::new(layout),
            zeros: vec![0.0; count],
            centring: vec![0.0; count],
            correction: vec![0.0; count],
            table: Vec::with_capacity(count),
            relative: Vec::with_capacity(count),
        }
    }

    /// Chooses mu for the step from `it` (whose Newton matrix `newton` has
    /// factored); clears the line search's `filter` whenever that starts a new
    /// barrier problem. True when the oracle has also left the step's
    /// direction in `step`.
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        newton: &mut Newton,
        layout: &Layout,
        it: &Iterate,
        e: &OptimalityError,
        options: &SolverOptions,
        iteration: usize,
        filter: &mut Filter,
        step: &mut Direction,
    ) -> bool {
        let count = layout.bounds.len();
        let mu_now = it.average_complementarity(layout);
        if self.free_mode && count > 0 {
            let margin = FILTER_MARGIN * e.error.min(1.0);
            if self.progress.acceptable(e.primal_l1, it.at.f, margin) {
                self.progress.add(e.primal_l1, it.at.f);
            } else {
                self.free_mode = false;
                self.mu = (FIXED_MODE_START * mu_now).clamp(MU_MIN, self.mu_max);
                filter.clear();
            }
        }
        if self.free_mode && count > 0 {
            // The first iteration goes without the corrector: at the guess its
            // second-order term misleads the oracle into a tiny sigma.
            let sigma =
                self.quality_function_direction(newton, layout, it, mu_now, iteration > 0, step);
            self.mu = (sigma * mu_now).clamp(MU_MIN, self.mu_max);
            filter.clear();
            return true;
        }
        if !self.free_mode {
            // Decrease mu once the barrier problem is solved well enough.
            let floor = (options.tolerance / (KAPPA_EPSILON + 1.0)).max(MU_MIN);
            if e.barrier_error(layout, it, self.mu) <= KAPPA_EPSILON * self.mu && self.mu > floor {
                self.mu = (KAPPA_MU * self.mu).min(self.mu.powf(THETA_MU)).max(floor);
                filter.clear();
            }
        }
        false
    }

    /// tau of the fraction-to-the-boundary rule, given the optimality error.
    pub fn fraction_to_boundary(&self, error: f64) -> f64 {
        if self.free_mode {
            (1.0 - error).max(TAU_MIN)
        } else {
            (1.0 - self.mu).max(TAU_MIN)
        }
    }

    /// IPOPT's quality-function oracle: the directions for complementarity
    /// targets sigma * mu_now are d_aff + sigma d_cen; pick the sigma whose
    /// fraction-to-the-boundary step leaves the smallest linearized KKT error,
    /// by golden section on log sigma. With `corrector`, also with Mehrotra's
    /// correction of the targets (-ds_aff dz_aff per bound), which the
    /// linearity of the direction in the targets gives for one more solve; the
    /// pair with the smaller error wins. Three solves per iteration, whatever
    /// the number of trials. Leaves the direction in `step`, returns sigma.
    fn quality_function_direction(
        &mut self,
        newton: &mut Newton,
        layout: &Layout,
        it: &Iterate,
        mu_now: f64,
        corrector: bool,
        step: &mut Direction,
    ) -> f64 {
        newton.direction(layout, it, &it.c, &self.zeros, &mut self.affine);
        self.centring.fill(mu_now);
        newton.direction(layout, it, &it.c, &self.centring, &mut self.centered);
        let plain = self.best_centring(layout, it, Base::Affine, mu_now);
        let (mut use_corrected, mut best) = (false, plain.0);
        if corrector {
            for ((t, b), dz) in self
                .correction
                .iter_mut()
                .zip(&layout.bounds)
                .zip(&self.affine.z)
            {
                *t = -b.rate(&self.affine.w) * dz;
            }
            // d(correction + sigma mu_now) = d(correction) + sigma (d(mu_now) - d(0)).
            newton.direction(layout, it, &it.c, &self.correction, &mut self.corrected);
            let second = self.best_centring(layout, it, Base::Corrected, mu_now);
            if second.1 < plain.1 {
                (use_corrected, best) = (true, second.0);
            }
        }
        let base = if use_corrected {
            &self.corrected
        } else {
            &self.affine
        };
        // base + sigma (d(mu_now) - d(0)).
        let (a, c) = (&self.affine, &self.centered);
        let mix = |out: &mut [f64], b: &[f64], a: &[f64], m: &[f64]| {
            for (((o, b), a), m) in out.iter_mut().zip(b).zip(a).zip(m) {
                *o = b + best * (m - a);
            }
        };
        mix(&mut step.w, &base.w, &a.w, &c.w);
        mix(&mut step.lambda, &base.lambda, &a.lambda, &c.lambda);
        mix(&mut step.z, &base.z, &a.z, &c.z);
        best
    }

    /// The centring sigma of `base + sigma (centered - affine)` with the smallest
    /// linearized KKT error after its fraction-to-the-boundary step, and that error.
    fn best_centring(
        &mut self,
        layout: &Layout,
        it: &Iterate,
        base: Base,
        mu_now: f64,
    ) -> (f64, f64) {
        let count = layout.bounds.len();
        let (affine, centered) = (&self.affine, &self.centered);
        let base = match base {
            Base::Affine => &self.affine,
            Base::Corrected => &self.corrected,
        };
        // Per bound: slack, its rates along the base and d_cen, z and its rates; and the
        // rates relative to the slack and to z, (-rate / slack) = p + s q, so that
        // the fraction to the boundary needs no division per trial sigma.
        self.table.clear();
        self.relative.clear();
        for (k, b) in layout.bounds.iter().enumerate() {
            let slack = b.slack(&it.w);
            let rate_base = b.rate(&base.w);
            let rate_cen = b.rate(&centered.w) - b.rate(&affine.w);
            let z_cen = centered.z[k] - affine.z[k];
            let (inv_slack, inv_z) = (1.0 / slack, 1.0 / it.z[k]);
            self.table
                .push([slack, rate_base, rate_cen, it.z[k], base.z[k], z_cen]);
            self.relative.push([
                -rate_base * inv_slack,
                -rate_cen * inv_slack,
                -base.z[k] * inv_z,
                -z_cen * inv_z,
            ]);
        }
        let (table, relative) = (&self.table, &self.relative);
        let (dual, c) = (&it.dual, &it.c);
        let dual_sq: f64 = dual.iter().map(|v| v * v).sum::<f64>() / dual.len().max(1) as f64;
        let primal_sq: f64 = c.iter().map(|v| v * v).sum::<f64>() / c.len().max(1) as f64;
        let tau = TAU_MIN.max(1.0 - mu_now);
        let quality = |s: f64| -> f64 {
            // The largest steps with slack + a rate >= (1 - tau) slack (likewise z):
            // a = tau / max(tau, max_k -rate_k / slack_k).
            // Four independent maxima and sums, so that the loops pipeline (the
            // maximum is exact in any order).
            let (mut mp, mut md) = ([tau; 4], [tau; 4]);
            let quads = relative.chunks_exact(4);
            let rest = quads.remainder();
            for quad in quads {
                for l in 0..4 {
                    let [p, q, pd, qd] = quad[l];
                    mp[l] = mp[l].max(p + s * q);
                    md[l] = md[l].max(pd + s * qd);
                }
            }
            for &[p, q, pd, qd] in rest {
                mp[0] = mp[0].max(p + s * q);
                md[0] = md[0].max(pd + s * qd);
            }
            let ap = tau / mp[0].max(mp[1]).max(mp[2].max(mp[3]));
            let ad = tau / md[0].max(md[1]).max(md[2].max(md[3]));
            let term = |&[slack, ra, rc, z, za, zc]: &[f64; 6]| {
                let v = (slack + ap * (ra + s * rc)) * (z + ad * (za + s * zc));
                v * v
            };
            let mut sums = [0.0; 4];
            let quads = table.chunks_exact(4);
            let rest = quads.remainder();
            for quad in quads {
                for l in 0..4 {
                    sums[l] += term(&quad[l]);
                }
            }
            for b in rest {
                sums[0] += term(b);
            }
            let compl = ((sums[0] + sums[1]) + (sums[2] + sums[3])) / count as f64;
            (1.0 - ad).powi(2) * dual_sq + (1.0 - ap).powi(2) * primal_sq + compl
        };
        let lo = (MU_MIN / mu_now).max(1e-9).ln();
        let hi = SIGMA_MAX.min(self.mu_max / mu_now).max(1e-9).ln();
        let golden = 0.5 * (5f64.sqrt() - 1.0);
        let (mut a, mut b) = (lo, hi.max(lo));
        let mut x1 = b - golden * (b - a);
        let mut x2 = a + golden * (b - a);
        let mut q1 = quality(x1.exp());
        let mut q2 = quality(x2.exp());
        for _ in 0..QUALITY_SECTIONS {
            if q1 <= q2 {
                b = x2;
                x2 = x1;
                q2 = q1;
                x1 = b - golden * (b - a);
                q1 = quality(x1.exp());
            } else {
                a = x1;
                x1 = x2;
                q1 = q2;
                x2 = a + golden * (b - a);
                q2 = quality(x2.exp());
            }
        }
        if q1 <= q2 {
            (x1.exp(), q1)
        } else {
            (x2.exp(), q2)
        }
    }
}

/// The direction a centring search starts from.
#[derive(Clone, Copy)]
enum Base {
    Affine,
    Corrected,
}
