//! [`InteriorPoint`]: a compact primal-dual interior-point backend for small
//! and medium NLPs with exact Hessians.
//!
//! ```text
//! minimize  f(x)  s.t.  c(w) = [g_E(x) - b; g_I(x) - s] = 0,   w_L <= w = (x, s) <= w_U
//! barrier:  phi_mu(w) = f(x) - mu sum ln(w - w_L) - mu sum ln(w_U - w)
//! Newton:   [ W + Sigma_x + dw I    J^T                  ] [ dx ]   [ -r_x                ]
//!           [ J                    -Sigma_s^-1 - dc I    ] [ dl ] = [ -c - r_s / Sigma_s  ]
//! ```
//!
//! The algorithm is IPOPT's (Waechter and Biegler, Math. Program. 106, 2006):
//! gradient-based scaling, bound relaxation, a least-squares start for the
//! multipliers (or a warm start's, with IPOPT's warm-start bound push and multiplier
//! floor), the scaled optimality error and its termination tests,
//! fraction-to-the-boundary steps with separate primal and dual step sizes,
//! inertia correction of the Hessian block, the filter line search with
//! second-order corrections (Waechter and Biegler, SIAM J. Optim. 16, 2005),
//! and the adaptive barrier parameter: the quality-function oracle while the
//! iterates make progress against a (theta, f) filter, monotone
//! Fiacco-McCormick decrease once they stop (Nocedal, Waechter and Waltz,
//! SIAM J. Optim. 19, 2009).
//!
//! One addition: the oracle also weighs Mehrotra's second-order corrector (one
//! more solve with the same factor) and keeps whichever direction its model
//! prefers. Bang-bang optima put many bounds near activity, where the corrector
//! pays: over the 88-run arm matrix three more runs solve and the 80 that solved
//! both ways take 1575 iterations instead of 1684; case 1 with central differences
//! at N = 50 takes 9 to 10 instead of 12 to 13.
//!
//! It is leaner where that buys speed on optimal-control transcriptions: the
//! slacks are eliminated so the KKT system is quasi-definite and factored by
//! a sparse LDL^T without pivoting ([`ldl`]), the quality function combines
//! three solves with one factor, and everything else is plain vector code.
//!
//! There is no feasibility restoration: a step the line search cannot accept
//! ends the solve as [`SolveStatus::Failed`], and [`crate::AutoSolver`] then
//! hands the problem to pounce, which has one.

pub mod ldl;

use crate::nlp::{EvalError, Nlp};
use crate::solver::{
    check_bounds_and_start, violation_at, IterationInfo, NlpSolver, Solution, SolveStatus,
    SolverOptions,
};
use ldl::QuasiDefiniteLdl;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::Ordering;
use std::time::Instant;

/// IPOPT's bound_push and bound_frac: how far inside its bounds a start is moved.
const BOUND_PUSH: f64 = 1e-2;
/// With a warm start (IPOPT's warm_start_bound_push): the start is near a solution,
/// whose active bounds a 1e-2 push would undo.
const WARM_BOUND_PUSH: f64 = 1e-6;
/// With a warm start, the floor of the bound multipliers (IPOPT's
/// warm_start_mult_bound_push), scaled: the inactive bounds' multipliers are near
/// zero at a solution, and a larger floor would restart the barrier parameter high.
const WARM_MULTIPLIER_FLOOR: f64 = 1e-8;
/// IPOPT's bound_relax_factor.
const BOUND_RELAX: f64 = 1e-8;
/// IPOPT's nlp_scaling_max_gradient.
const SCALING_MAX_GRADIENT: f64 = 100.0;
/// IPOPT's s_max of the scaled optimality error.
const S_MAX: f64 = 100.0;
/// IPOPT's kappa_sigma: bound multipliers stay within this factor of mu / slack.
const KAPPA_SIGMA: f64 = 1e10;
/// Smallest barrier parameter.
const MU_MIN: f64 = 1e-11;
/// Golden-section steps of the quality-function search over log sigma.
const QUALITY_SECTIONS: usize = 12;
/// Largest centering factor of the barrier-parameter oracle.
const SIGMA_MAX: f64 = 100.0;
/// Static regularization of the constraint block: keeps K quasi-definite when
/// J is rank deficient. It moves a step by less than the refinement
/// tolerance; where it (or rounding) moves it more, the solve is refined.
const DELTA_C: f64 = 1e-9;
/// Relative residual below which a KKT solve is not refined.
const REFINEMENT_TOLERANCE: f64 = 1e-8;
/// IPOPT's acceptable_iter: iterations in a row at the acceptable level.
const ACCEPTABLE_ITERATIONS: usize = 15;
/// Iterates beyond this size count as diverging (IPOPT's diverging_iterates_tol).
const DIVERGING: f64 = 1e20;
// The filter line search's constants, IPOPT's defaults.
const GAMMA_THETA: f64 = 1e-5;
const GAMMA_PHI: f64 = 1e-8;
const DELTA_SWITCH: f64 = 1.0;
const S_THETA: f64 = 1.1;
const S_PHI: f64 = 2.3;
const ETA_PHI: f64 = 1e-8;
const ALPHA_MIN_FRAC: f64 = 0.05;
/// IPOPT's filter_margin_fact of the free-mode progress test.
const FILTER_MARGIN: f64 = 1e-5;

/// Pairs (theta, phi) that a new point must improve on in one of the two.
#[derive(Debug, Clone, Default)]
struct Filter {
    entries: Vec<(f64, f64)>,
}

impl Filter {
    fn acceptable(&self, theta: f64, phi: f64, margin: f64) -> bool {
        self.entries
            .iter()
            .all(|&(t, p)| theta <= t - margin || phi <= p - margin)
    }

    /// Adds an entry and drops those it dominates.
    fn add(&mut self, theta: f64, phi: f64) {
        self.entries.retain(|&(t, p)| t < theta || p < phi);
        self.entries.push((theta, phi));
    }

    fn clear(&mut self) {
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

/// The compact interior-point method of this module.
#[derive(Debug, Clone, Copy, Default)]
pub struct InteriorPoint;

impl NlpSolver for InteriorPoint {
    fn name(&self) -> &'static str {
        "motus-ipm"
    }

    fn solve(
        &self,
        nlp: &mut dyn Nlp,
        options: &SolverOptions,
        observer: &mut dyn FnMut(&IterationInfo),
    ) -> Solution {
        self.solve_within(nlp, options, observer, f64::INFINITY)
            .unwrap_or_else(|| Solution::unevaluated(Vec::new(), 0))
    }
}

impl InteriorPoint {
    /// [`NlpSolver::solve`], unless one factorization of the KKT matrix would
    /// cost more than `flop_limit` multiply-adds: then `None`, before the NLP
    /// is evaluated (the pattern, ordering and symbolic factor are all it takes
    /// to know, and they are kept for the solve).
    pub fn solve_within(
        &self,
        nlp: &mut dyn Nlp,
        options: &SolverOptions,
        observer: &mut dyn FnMut(&IterationInfo),
        flop_limit: f64,
    ) -> Option<Solution> {
        let started = Instant::now();
        let Some(problem) = Problem::read(nlp) else {
            return Some(Solution::unevaluated(Vec::new(), 0));
        };
        let mut solution = match problem.check(options) {
            Err(status) => problem.unsolved(nlp, status),
            Ok(()) if problem.n == 0 => {
                // Nothing to optimise: judge the constant rows.
                let mut solution = problem.unsolved(nlp, SolveStatus::Solved);
                if solution.constraint_violation > options.constraint_tolerance {
                    solution.status = SolveStatus::LocallyInfeasible;
                }
                solution
            }
            Ok(()) => {
                let kkt = Kkt::new(&problem);
                let flops = kkt.ldl.factor_flops();
                if flops.is_nan() || flops > flop_limit {
                    return None;
                }
                let start = problem.x0.clone();
                let m = problem.m;
                let run = catch_unwind(AssertUnwindSafe(|| {
                    Ipm::run(problem, kkt, nlp, options, observer, started)
                }));
                // After a panic the NLP is not evaluated again.
                run.unwrap_or_else(|_| Solution::unevaluated(start, m))
            }
        };
        solution.solve_seconds = started.elapsed().as_secs_f64();
        Some(solution)
    }
}

/// Row kinds after reading the bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Row {
    Equality,
    Inequality,
    Free,
}

impl Row {
    fn of(lower: f64, upper: f64) -> Self {
        if lower == upper {
            Row::Equality
        } else if lower.is_finite() || upper.is_finite() {
            Row::Inequality
        } else {
            Row::Free
        }
    }
}

/// The problem as declared by the NLP.
struct Problem {
    n: usize,
    m: usize,
    x_l: Vec<f64>,
    x_u: Vec<f64>,
    g_l: Vec<f64>,
    g_u: Vec<f64>,
    x0: Vec<f64>,
    jac: Vec<(usize, usize)>,
    hess_rows: Option<Vec<(usize, usize)>>,
    hessian_nonzeros: usize,
    jacobian_nonzeros: usize,
}

impl Problem {
    /// `None` for sizes beyond what any backend here indexes (i32, as pounce),
    /// so absurd dimensions are never allocated.
    fn read(nlp: &dyn Nlp) -> Option<Self> {
        let dims = nlp.dims();
        let (n, m) = (dims.variables, dims.constraints);
        let limit = i32::MAX as usize;
        if n > limit || m > limit || dims.jacobian_nonzeros > limit || dims.hessian_nonzeros > limit
        {
            return None;
        }
        let mut x_l = vec![0.0; n];
        let mut x_u = vec![0.0; n];
        let mut g_l = vec![0.0; m];
        let mut g_u = vec![0.0; m];
        nlp.bounds(&mut x_l, &mut x_u, &mut g_l, &mut g_u);
        let mut x0 = vec![0.0; n];
        nlp.initial_point(&mut x0);
        Some(Self {
            n,
            m,
            x_l,
            x_u,
            g_l,
            g_u,
            x0,
            jac: nlp.jacobian_structure().to_vec(),
            hess_rows: nlp.hessian_structure().map(<[_]>::to_vec),
            hessian_nonzeros: dims.hessian_nonzeros,
            jacobian_nonzeros: dims.jacobian_nonzeros,
        })
    }

    /// What stops a solve before it starts, as pounce judges it: NaN bounds
    /// or starts and malformed structures fail, crossed bounds are
    /// infeasible; the method also needs the exact Hessian.
    fn check(&self, options: &SolverOptions) -> Result<(), SolveStatus> {
        let (n, m) = (self.n, self.m);
        check_bounds_and_start(&self.x_l, &self.x_u, &self.g_l, &self.g_u, &self.x0)?;
        let positive = |v: f64| v > 0.0 && v.is_finite();
        if !positive(options.tolerance)
            || !positive(options.constraint_tolerance)
            || options.acceptable_tolerance.is_nan()
        {
            return Err(SolveStatus::Failed);
        }
        if self.jac.len() != self.jacobian_nonzeros
            || self.jac.iter().any(|&(r, c)| r >= m || c >= n)
        {
            return Err(SolveStatus::Failed);
        }
        match (&self.hess_rows, options.hessian.wants_exact()) {
            (Some(h), true)
                if h.len() == self.hessian_nonzeros && h.iter().all(|&(r, c)| r < n && c < n) =>
            {
                Ok(())
            }
            // No exact Hessian, or a malformed one: this method cannot run.
            _ => Err(SolveStatus::Failed),
        }
    }

    /// Variables whose bounds coincide: they stay at that value.
    fn fixed(&self) -> Vec<bool> {
        self.x_l
            .iter()
            .zip(&self.x_u)
            .map(|(l, u)| l == u)
            .collect()
    }

    fn rows(&self) -> Vec<Row> {
        self.g_l
            .iter()
            .zip(&self.g_u)
            .map(|(&l, &u)| Row::of(l, u))
            .collect()
    }

    /// The start point, judged but not improved.
    fn unsolved(&self, nlp: &mut dyn Nlp, status: SolveStatus) -> Solution {
        let x = self.x0.clone();
        self.finish(
            nlp,
            status,
            x,
            vec![0.0; self.m],
            vec![0.0; self.n],
            vec![0.0; self.n],
            0,
        )
    }

    #[allow(clippy::too_many_arguments)]
    fn finish(
        &self,
        nlp: &mut dyn Nlp,
        status: SolveStatus,
        mut x: Vec<f64>,
        lambda: Vec<f64>,
        z_l: Vec<f64>,
        z_u: Vec<f64>,
        iterations: usize,
    ) -> Solution {
        // Like IPOPT's honor_original_bounds: the relaxation never leaks out.
        for ((v, &l), &u) in x.iter_mut().zip(&self.x_l).zip(&self.x_u) {
            *v = v.max(l).min(u);
        }
        let objective = nlp.objective(&x).unwrap_or(f64::NAN);
        let constraint_violation =
            violation_at(nlp, &x, &self.x_l, &self.x_u, &self.g_l, &self.g_u);
        Solution {
            status,
            x,
            constraint_multipliers: lambda,
            bound_multipliers_lower: z_l,
            bound_multipliers_upper: z_u,
            objective,
            iterations,
            constraint_violation,
            solve_seconds: 0.0,
        }
    }
}

/// Evaluations of the scaled problem at one point.
#[derive(Clone)]
struct Point {
    f: f64,
    g: Vec<f64>,
}

/// The KKT matrix: pattern, factor, and where each value goes.
struct Kkt {
    ldl: QuasiDefiniteLdl,
    /// Where each Hessian and Jacobian value goes in `exact`; values the KKT
    /// matrix leaves out (fixed variables, free rows) go to its last, unused slot.
    hess_slot: Vec<u32>,
    jac_slot: Vec<u32>,
    diag_slot: Vec<usize>,
    /// The Newton matrix without the constraint block's static regularization,
    /// and the unused slot.
    exact: Vec<f64>,
    last_delta_w: f64,
    residual: Vec<f64>,
    correction: Vec<f64>,
    /// Whether the last factor's first solve has been checked...
    checked: bool,
    /// ...and found accurate without refinement.
    accurate: bool,
}

impl Kkt {
    fn new(problem: &Problem) -> Self {
        let (n, m) = (problem.n, problem.m);
        let (fixed, rows) = (problem.fixed(), problem.rows());
        let hess_rows = problem.hess_rows.as_deref().unwrap_or(&[]);
        // Sized at once: growing by doubling reallocates, copies and touches fresh memory.
        let mut entries: Vec<(usize, usize)> =
            Vec::with_capacity(n + m + hess_rows.len() + problem.jac.len());
        entries.extend((0..n + m).map(|i| (i, i)));
        let hess_kept = |&(r, c): &(usize, usize)| !fixed[r] && !fixed[c];
        let jac_kept = |&(r, c): &(usize, usize)| !fixed[c] && rows[r] != Row::Free;
        entries.extend(hess_rows.iter().filter(|e| hess_kept(e)));
        entries.extend(
            problem
                .jac
                .iter()
                .filter(|e| jac_kept(e))
                .map(|&(r, c)| (n + r, c)),
        );
        let (ldl, slots) = QuasiDefiniteLdl::new(n + m, &entries, Some(n));
        drop(entries);
        let size = ldl.values().len();
        // The kept entries' slots follow the diagonal's, in the order pushed.
        let mut next = n + m;
        let mut slot_of = |kept: bool| {
            if kept {
                next += 1;
                slots[next - 1] as u32
            } else {
                size as u32
            }
        };
        let hess_slot: Vec<u32> = hess_rows.iter().map(|e| slot_of(hess_kept(e))).collect();
        let jac_slot: Vec<u32> = problem.jac.iter().map(|e| slot_of(jac_kept(e))).collect();
        Self {
            hess_slot,
            jac_slot,
            diag_slot: slots[..n + m].to_vec(),
            ldl,
            exact: vec![0.0; size + 1],
            last_delta_w: 0.0,
            residual: vec![0.0; n + m],
            correction: vec![0.0; n + m],
            checked: false,
            accurate: false,
        }
    }

    /// Assembles and factors K with the smallest Hessian shift `delta_w` that
    /// gives it the inertia (n, m, 0), following IPOPT's update rule.
    /// `diagonal` holds K's diagonal without the shift. False when no shift
    /// up to 1e40 gives that inertia.
    fn factor(
        &mut self,
        n: usize,
        hess: &[f64],
        jac: &[f64],
        diagonal: &[f64],
        fixed: &[bool],
    ) -> bool {
        self.exact.iter_mut().for_each(|v| *v = 0.0);
        for (&s, &v) in self.hess_slot.iter().zip(hess) {
            self.exact[s as usize] += v;
        }
        for (&s, &v) in self.jac_slot.iter().zip(jac) {
            self.exact[s as usize] += v;
        }
        let size = self.exact.len() - 1;
        for (&s, &d) in self.diag_slot.iter().zip(diagonal) {
            self.exact[s] += d;
        }
        let mut delta_w = 0.0;
        for attempt in 0.. {
            self.ldl.values_mut().copy_from_slice(&self.exact[..size]);
            for (i, &s) in self.diag_slot.iter().enumerate() {
                if i < n {
                    if !fixed[i] {
                        self.ldl.values_mut()[s] += delta_w;
                    }
                } else {
                    self.ldl.values_mut()[s] -= DELTA_C;
                }
            }
            if let Ok(positive) = self.ldl.factor() {
                if positive == n {
                    break;
                }
            }
            delta_w = if attempt == 0 {
                if self.last_delta_w == 0.0 {
                    1e-4
                } else {
                    (self.last_delta_w / 3.0).max(1e-20)
                }
            } else if self.last_delta_w == 0.0 {
                100.0 * delta_w
            } else {
                8.0 * delta_w
            };
            if delta_w > 1e40 {
                return false;
            }
        }
        if delta_w > 0.0 {
            self.last_delta_w = delta_w;
        }
        self.checked = false;
        self.accurate = false;
        // The exact matrix of the step includes the Hessian shift.
        for (i, &s) in self.diag_slot[..n].iter().enumerate() {
            if !fixed[i] {
                self.exact[s] += delta_w;
            }
        }
        true
    }

    /// Solves with the last factor. The first solve after a factorization
    /// measures its residual against the unregularized matrix; only when that
    /// is not negligible are this and later solves iteratively refined.
    fn solve(&mut self, rhs: &[f64], x: &mut [f64]) {
        x.copy_from_slice(rhs);
        self.ldl.solve_in_place(x);
        if self.accurate {
            return;
        }
        // IPOPT's residual ratio: relative to the solution and right side.
        let rhs_norm = max_abs(rhs);
        for step in 0..3 {
            let scale = max_abs(x).min(1e6 * rhs_norm) + rhs_norm;
            let size = self.exact.len() - 1;
            self.ldl
                .multiply(&self.exact[..size], x, &mut self.residual);
            let mut worst = 0.0f64;
            for (r, &b) in self.residual.iter_mut().zip(rhs) {
                *r = b - *r;
                worst = worst.max(r.abs());
            }
            if worst.is_nan() || worst <= REFINEMENT_TOLERANCE * scale || scale == 0.0 {
                if step == 0 && !self.checked {
                    self.accurate = true;
                }
                break;
            }
            self.correction.copy_from_slice(&self.residual);
            self.ldl.solve_in_place(&mut self.correction);
            for (v, d) in x.iter_mut().zip(&self.correction) {
                *v += d;
            }
        }
        self.checked = true;
    }
}

/// A bound of the primal vector w = (x, s): its index and side.
#[derive(Debug, Clone, Copy)]
struct Bound {
    index: usize,
    value: f64,
    upper: bool,
}

impl Bound {
    /// Distance of `w` from the bound (positive inside).
    fn slack(&self, w: &[f64]) -> f64 {
        if self.upper {
            self.value - w[self.index]
        } else {
            w[self.index] - self.value
        }
    }
    /// Rate of change of the slack along `dw`.
    fn rate(&self, dw: &[f64]) -> f64 {
        if self.upper {
            -dw[self.index]
        } else {
            dw[self.index]
        }
    }
}

/// A search direction in all unknowns.
#[derive(Clone)]
struct Direction {
    w: Vec<f64>,
    lambda: Vec<f64>,
    z: Vec<f64>,
}

struct Ipm<'a> {
    p: Problem,
    nlp: &'a mut dyn Nlp,
    n: usize,
    m: usize,
    fixed: Vec<bool>,
    rows: Vec<Row>,
    /// Scaled constraint targets of the equality rows.
    target: Vec<f64>,
    obj_scale: f64,
    row_scale: Vec<f64>,
    bounds: Vec<Bound>,
    kkt: Kkt,
    // Iterate.
    w: Vec<f64>,
    lambda: Vec<f64>,
    z: Vec<f64>,
    // Evaluations at the iterate.
    at: Point,
    grad: Vec<f64>,
    jac: Vec<f64>,
    hess: Vec<f64>,
    /// Gradient of the Lagrangian in w without the bound multipliers.
    grad_lag: Vec<f64>,
    mu: f64,
    /// The quality-function rule (true) or the monotone decrease.
    free_mode: bool,
    /// (theta, f) of the free-mode iterates: progress is judged against it.
    progress: Filter,
    /// The line search's filter of (theta, phi) pairs.
    filter: Filter,
    theta_max: f64,
    theta_min: f64,
}

impl<'a> Ipm<'a> {
    fn run(
        p: Problem,
        kkt: Kkt,
        nlp: &'a mut dyn Nlp,
        options: &SolverOptions,
        observer: &mut dyn FnMut(&IterationInfo),
        started: Instant,
    ) -> Solution {
        let mut ipm = match Ipm::start(p, kkt, nlp, options) {
            Ok(ipm) => ipm,
            Err(failed) => {
                let (p, nlp) = *failed;
                return p.unsolved(nlp, SolveStatus::EvaluationError);
            }
        };
        let (status, iterations) = ipm.iterate(options, observer, started);
        ipm.conclude(status, iterations)
    }

    fn start(
        p: Problem,
        kkt: Kkt,
        nlp: &'a mut dyn Nlp,
        options: &SolverOptions,
    ) -> Result<Self, Box<(Problem, &'a mut dyn Nlp)>> {
        let (n, m) = (p.n, p.m);
        let fixed = p.fixed();
        let mut x = p.x0.clone();
        // Like pounce: a warm start that does not fit, or is not finite, is ignored.
        let warm = options.warm_start.as_ref().filter(|ws| {
            ws.constraint_multipliers.len() == m
                && ws.bound_multipliers_lower.len() == n
                && ws.bound_multipliers_upper.len() == n
                && ws
                    .constraint_multipliers
                    .iter()
                    .chain(&ws.bound_multipliers_lower)
                    .chain(&ws.bound_multipliers_upper)
                    .all(|v| v.is_finite())
        });
        let push = if warm.is_some() {
            WARM_BOUND_PUSH
        } else {
            BOUND_PUSH
        };
        for j in 0..n {
            x[j] = if fixed[j] {
                p.x_l[j]
            } else {
                push_inside(x[j], p.x_l[j], p.x_u[j], push)
            };
        }
        // Gradient-based scaling at the start point (IPOPT's default).
        let mut grad = vec![0.0; n];
        let mut jac = vec![0.0; p.jac.len()];
        if nlp.gradient(&x, &mut grad).is_err()
            || nlp.jacobian_values(&x, &mut jac).is_err()
            || grad.iter().chain(&jac).any(|v| !v.is_finite())
        {
            return Err(Box::new((p, nlp)));
        }
        let largest = |v: f64| {
            if v > SCALING_MAX_GRADIENT {
                (SCALING_MAX_GRADIENT / v).max(1e-8)
            } else {
                1.0
            }
        };
        let obj_scale = largest(
            grad.iter()
                .zip(&fixed)
                .filter(|(_, &f)| !f)
                .fold(0.0f64, |a, (g, _)| a.max(g.abs())),
        );
        let mut row_max = vec![0.0f64; m];
        for (&(r, c), &v) in p.jac.iter().zip(&jac) {
            if !fixed[c] {
                row_max[r] = row_max[r].max(v.abs());
            }
        }
        let row_scale: Vec<f64> = row_max.iter().map(|&v| largest(v)).collect();

        let mut rows = Vec::with_capacity(m);
        let mut target = vec![0.0; m];
        let mut w = x.clone();
        w.resize(n + m, 0.0);
        let mut bounds = Vec::new();
        let relax = |v: f64, down: bool| {
            let r = BOUND_RELAX * v.abs().max(1.0);
            if down {
                v - r
            } else {
                v + r
            }
        };
        for j in 0..n {
            if fixed[j] {
                continue;
            }
            if p.x_l[j].is_finite() {
                bounds.push(Bound {
                    index: j,
                    value: relax(p.x_l[j], true),
                    upper: false,
                });
            }
            if p.x_u[j].is_finite() {
                bounds.push(Bound {
                    index: j,
                    value: relax(p.x_u[j], false),
                    upper: true,
                });
            }
        }
        // Slack bounds (scaled), for the start of the slacks below.
        let mut slack_bounds = vec![(f64::NEG_INFINITY, f64::INFINITY); m];
        for i in 0..m {
            // Relaxed in the NLP's own units, like the variable bounds.
            let (l, u) = (p.g_l[i], p.g_u[i]);
            let row = Row::of(l, u);
            match row {
                Row::Equality => target[i] = l * row_scale[i],
                Row::Inequality => {
                    let (l, u) = (
                        relax(l, true) * row_scale[i],
                        relax(u, false) * row_scale[i],
                    );
                    for (value, upper) in [(l, false), (u, true)] {
                        if value.is_finite() {
                            bounds.push(Bound {
                                index: n + i,
                                value,
                                upper,
                            });
                        }
                    }
                    slack_bounds[i] = (l, u);
                }
                Row::Free => {}
            }
            rows.push(row);
        }
        let hess = vec![0.0; p.hess_rows.as_ref().map_or(0, Vec::len)];
        let mut ipm = Ipm {
            nlp,
            n,
            m,
            fixed,
            rows,
            target,
            obj_scale,
            row_scale,
            bounds,
            kkt,
            w,
            lambda: vec![0.0; m],
            z: Vec::new(),
            at: Point {
                f: 0.0,
                g: vec![0.0; m],
            },
            grad,
            jac,
            hess,
            grad_lag: Vec::new(),
            mu: 0.1,
            free_mode: true,
            progress: Filter::default(),
            filter: Filter::default(),
            theta_max: 0.0,
            theta_min: 0.0,
            p,
        };
        ipm.scale_first_order();
        let x = ipm.w[..n].to_vec();
        match ipm.evaluate(&x) {
            Ok(at) => ipm.at = at,
            Err(_) => return Err(Box::new((ipm.p, ipm.nlp))),
        }
        // Slacks start at the constraint values, pushed inside their bounds.
        for (i, &(l, u)) in slack_bounds.iter().enumerate() {
            if ipm.rows[i] == Row::Inequality {
                ipm.w[n + i] = push_inside(ipm.at.g[i], l, u, push);
            }
        }
        ipm.z = vec![1.0; ipm.bounds.len()];
        if let Some(ws) = warm {
            for i in 0..m {
                ipm.lambda[i] = ws.constraint_multipliers[i] * obj_scale / ipm.row_scale[i];
            }
            for (k, b) in ipm.bounds.iter().enumerate() {
                let v = if b.index < n {
                    let zs = if b.upper {
                        &ws.bound_multipliers_upper
                    } else {
                        &ws.bound_multipliers_lower
                    };
                    zs[b.index] * obj_scale
                } else {
                    // Stationarity in the slack: -lambda - z_L + z_U = 0.
                    let l = ipm.lambda[b.index - n];
                    if b.upper {
                        l
                    } else {
                        -l
                    }
                };
                ipm.z[k] = v.max(WARM_MULTIPLIER_FLOOR);
            }
        } else {
            ipm.least_squares_multipliers();
        }
        let compl = ipm.average_complementarity(None, 0.0, 0.0);
        ipm.mu = compl.max(MU_MIN);
        Ok(ipm)
    }

    fn scale_first_order(&mut self) {
        for v in &mut self.grad {
            *v *= self.obj_scale;
        }
        for (&(r, _), v) in self.p.jac.iter().zip(&mut self.jac) {
            *v *= self.row_scale[r];
        }
    }

    /// Objective and constraints of the scaled problem at `x`.
    fn evaluate(&mut self, x: &[f64]) -> Result<Point, EvalError> {
        let f = self.nlp.objective(x)? * self.obj_scale;
        let mut g = vec![0.0; self.m];
        self.nlp.constraints(x, &mut g)?;
        for (v, s) in g.iter_mut().zip(&self.row_scale) {
            *v *= s;
        }
        if !f.is_finite() || g.iter().any(|v| !v.is_finite()) {
            return Err(EvalError("non-finite value".into()));
        }
        Ok(Point { f, g })
    }

    /// Gradient and Jacobian at the current iterate (the Hessian waits until
    /// the iterate is known not to be optimal).
    fn evaluate_derivatives(&mut self) -> Result<(), EvalError> {
        let x = &self.w[..self.n];
        self.nlp.gradient(x, &mut self.grad)?;
        self.nlp.jacobian_values(x, &mut self.jac)?;
        self.scale_first_order();
        if self.grad.iter().chain(&self.jac).any(|v| !v.is_finite()) {
            return Err(EvalError("non-finite derivative".into()));
        }
        Ok(())
    }

    fn evaluate_hessian(&mut self) -> Result<(), EvalError> {
        let lambda: Vec<f64> = self
            .lambda
            .iter()
            .zip(&self.row_scale)
            .map(|(l, s)| l * s)
            .collect();
        let x = &self.w[..self.n];
        self.nlp
            .hessian_values(x, self.obj_scale, &lambda, &mut self.hess)?;
        if self.hess.iter().any(|v| !v.is_finite()) {
            return Err(EvalError("non-finite Hessian".into()));
        }
        Ok(())
    }

    /// Constraint residual c(w) of the scaled problem.
    fn residual(&self, point: &Point, w: &[f64]) -> Vec<f64> {
        (0..self.m)
            .map(|i| match self.rows[i] {
                Row::Equality => point.g[i] - self.target[i],
                Row::Inequality => point.g[i] - w[self.n + i],
                Row::Free => 0.0,
            })
            .collect()
    }

    /// Gradient of the Lagrangian in w without the bound multipliers.
    fn lagrangian_gradient(&self) -> Vec<f64> {
        let n = self.n;
        let mut r = vec![0.0; n + self.m];
        r[..n].copy_from_slice(&self.grad);
        for (&(row, col), &v) in self.p.jac.iter().zip(&self.jac) {
            r[col] += v * self.lambda[row];
        }
        for i in 0..self.m {
            if self.rows[i] == Row::Inequality {
                r[n + i] = -self.lambda[i];
            }
        }
        for j in 0..n {
            if self.fixed[j] {
                r[j] = 0.0;
            }
        }
        r
    }

    /// Least-squares estimate of lambda at the start (IPOPT's
    /// constr_mult_init_max = 1000 discards a large one).
    fn least_squares_multipliers(&mut self) {
        let (n, m) = (self.n, self.m);
        let mut gl = self.lagrangian_gradient();
        for (b, &z) in self.bounds.iter().zip(&self.z) {
            gl[b.index] += if b.upper { z } else { -z };
        }
        // [I J^T; J -I_s] [dw; lambda] = [-grad f + z; 0] over (x, rows).
        let mut diagonal = vec![1.0; n + m];
        for i in 0..m {
            diagonal[n + i] = match self.rows[i] {
                Row::Inequality => -1.0,
                Row::Equality => 0.0,
                Row::Free => -1.0,
            };
        }
        let zero_hess = vec![0.0; self.hess.len()];
        let jac = self.jac.clone();
        if !self.kkt.factor(n, &zero_hess, &jac, &diagonal, &self.fixed) {
            return;
        }
        self.kkt.last_delta_w = 0.0;
        let mut rhs = vec![0.0; n + m];
        for j in 0..n {
            if !self.fixed[j] {
                // gl includes J^T lambda with lambda = 0 here.
                rhs[j] = -gl[j];
            }
        }
        for i in 0..m {
            if self.rows[i] == Row::Inequality {
                // Eliminated slack: J_I y_x - lambda_I = -(grad of L in s).
                rhs[n + i] = -gl[n + i];
            }
        }
        let mut sol = vec![0.0; n + m];
        self.kkt.solve(&rhs, &mut sol);
        let lambda = &sol[n..];
        if lambda.iter().all(|l| l.is_finite()) && lambda.iter().all(|l| l.abs() <= 1e3) {
            self.lambda.copy_from_slice(lambda);
            for i in 0..m {
                if self.rows[i] == Row::Free {
                    self.lambda[i] = 0.0;
                }
            }
        }
    }

    /// Average complementarity, optionally after steps `alpha_p` (primal)
    /// and `alpha_d` (dual) along `d`.
    fn average_complementarity(&self, d: Option<&Direction>, alpha_p: f64, alpha_d: f64) -> f64 {
        if self.bounds.is_empty() {
            return 0.0;
        }
        let total: f64 = self
            .bounds
            .iter()
            .enumerate()
            .map(|(k, b)| {
                let (s, z) = (b.slack(&self.w), self.z[k]);
                match d {
                    Some(d) => (s + alpha_p * b.rate(&d.w)) * (z + alpha_d * d.z[k]),
                    None => s * z,
                }
            })
            .sum();
        total / self.bounds.len() as f64
    }

    /// Largest steps in (0, 1] that keep slacks and multipliers a fraction
    /// `tau` of their distance from zero.
    fn step_to_boundary(&self, d: &Direction, tau: f64) -> (f64, f64) {
        let mut alpha_p: f64 = 1.0;
        let mut alpha_d: f64 = 1.0;
        for (k, b) in self.bounds.iter().enumerate() {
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

    /// The Newton direction for complementarity targets `targets` (one per
    /// bound), with the current factor.
    fn direction(&mut self, sigma: &[f64], c: &[f64], targets: &[f64]) -> Direction {
        let (n, m) = (self.n, self.m);
        // r_w: gradient of the barrier Lagrangian at the targets.
        let mut r = self.grad_lag.clone();
        for (b, &t) in self.bounds.iter().zip(targets) {
            let s = b.slack(&self.w);
            r[b.index] += if b.upper { t / s } else { -t / s };
        }
        let mut rhs = vec![0.0; n + m];
        for j in 0..n {
            if !self.fixed[j] {
                rhs[j] = -r[j];
            }
        }
        for i in 0..m {
            rhs[n + i] = match self.rows[i] {
                Row::Equality => -c[i],
                Row::Inequality => -c[i] - r[n + i] / sigma[n + i],
                Row::Free => 0.0,
            };
        }
        let mut sol = vec![0.0; n + m];
        self.kkt.solve(&rhs, &mut sol);
        let mut dw = vec![0.0; n + m];
        dw[..n].copy_from_slice(&sol[..n]);
        let lambda = sol[n..].to_vec();
        for i in 0..m {
            if self.rows[i] == Row::Inequality {
                dw[n + i] = (lambda[i] - r[n + i]) / sigma[n + i];
            }
        }
        let dz = self
            .bounds
            .iter()
            .enumerate()
            .map(|(k, b)| {
                let s = b.slack(&self.w);
                (targets[k] - s * self.z[k] - self.z[k] * b.rate(&dw)) / s
            })
            .collect();
        Direction {
            w: dw,
            lambda,
            z: dz,
        }
    }

    /// Barrier objective at `w` for the current mu.
    fn barrier(&self, f: f64, w: &[f64]) -> f64 {
        let logs: f64 = self.bounds.iter().map(|b| b.slack(w).ln()).sum();
        f - self.mu * logs
    }

    fn iterate(
        &mut self,
        options: &SolverOptions,
        observer: &mut dyn FnMut(&IterationInfo),
        started: Instant,
    ) -> (SolveStatus, usize) {
        let (n, m) = (self.n, self.m);
        let mu_max = 1e3 * self.mu.max(1.0);
        let mut acceptable_count = 0;
        for iteration in 0.. {
            // Optimality error (IPOPT's scaled E_0) and the report.
            let c = self.residual(&self.at, &self.w);
            self.grad_lag = self.lagrangian_gradient();
            let mut dual = self.grad_lag.clone();
            for (b, &z) in self.bounds.iter().zip(&self.z) {
                dual[b.index] += if b.upper { z } else { -z };
            }
            let dual_inf = max_abs(&dual);
            let primal_inf = max_abs(&c);
            let primal_inf_1: f64 = c.iter().map(|v| v.abs()).sum();
            if iteration == 0 {
                self.theta_max = 1e4 * primal_inf_1.max(1.0);
                self.theta_min = 1e-4 * primal_inf_1.max(1.0);
            }
            let compl = self
                .bounds
                .iter()
                .zip(&self.z)
                .fold(0.0f64, |a, (b, &z)| a.max(b.slack(&self.w) * z));
            let z_sum: f64 = self.z.iter().sum();
            let lambda_sum: f64 = self.lambda.iter().map(|l| l.abs()).sum();
            let count = self.bounds.len();
            let s_d = ((lambda_sum + z_sum) / (m + count).max(1) as f64).max(S_MAX) / S_MAX;
            let s_c = (z_sum / count.max(1) as f64).max(S_MAX) / S_MAX;
            let error = (dual_inf / s_d).max(primal_inf).max(compl / s_c);
            let unscaled_violation = c
                .iter()
                .zip(&self.row_scale)
                .fold(0.0f64, |a, (v, s)| a.max((v / s).abs()));
            observer(&IterationInfo {
                iteration,
                objective: self.at.f / self.obj_scale,
                primal_infeasibility: unscaled_violation,
                dual_infeasibility: dual_inf,
                mu: self.mu,
            });
            let unscaled_dual = dual_inf / self.obj_scale;
            let unscaled_compl = compl / self.obj_scale;
            let consistent = unscaled_dual <= 1.0 && unscaled_compl <= 1e-4;
            if error <= options.tolerance
                && unscaled_violation <= options.constraint_tolerance
                && consistent
            {
                return (SolveStatus::Solved, iteration);
            }
            let acceptable_violation = options
                .acceptable_tolerance
                .max(options.constraint_tolerance);
            if error <= options.acceptable_tolerance && unscaled_violation <= acceptable_violation {
                acceptable_count += 1;
                if acceptable_count >= ACCEPTABLE_ITERATIONS {
                    return (SolveStatus::SolvedToAcceptableLevel, iteration);
                }
            } else {
                acceptable_count = 0;
            }
            if iteration >= options.max_iterations {
                return (SolveStatus::MaxIterations, iteration);
            }
            if options
                .stop
                .as_ref()
                .is_some_and(|s| s.load(Ordering::Relaxed))
            {
                return (SolveStatus::UserStop, iteration);
            }
            if options
                .max_seconds
                .is_some_and(|limit| started.elapsed().as_secs_f64() >= limit || limit.is_nan())
            {
                return (SolveStatus::MaxTime, iteration);
            }
            if self.w.iter().any(|v| v.abs() > DIVERGING) {
                return (SolveStatus::DivergingIterates, iteration);
            }

            // The Hessian only now: a converged iterate does not need it.
            if self.evaluate_hessian().is_err() {
                return (SolveStatus::EvaluationError, iteration);
            }
            // Factor the Newton matrix.
            let mut sigma = vec![0.0; n + m];
            for (b, &z) in self.bounds.iter().zip(&self.z) {
                sigma[b.index] += z / b.slack(&self.w);
            }
            let mut diagonal = vec![0.0; n + m];
            for j in 0..n {
                diagonal[j] = if self.fixed[j] { 1.0 } else { sigma[j] };
            }
            for i in 0..m {
                diagonal[n + i] = match self.rows[i] {
                    Row::Equality => 0.0,
                    Row::Inequality => -1.0 / sigma[n + i],
                    Row::Free => -1.0,
                };
            }
            if !self
                .kkt
                .factor(n, &self.hess, &self.jac, &diagonal, &self.fixed)
            {
                return (SolveStatus::Failed, iteration);
            }

            // The barrier parameter: the quality-function oracle while the
            // iterates make progress (free mode), IPOPT's monotone
            // Fiacco-McCormick decrease once they stop (fixed mode).
            let mu_now = self.average_complementarity(None, 0.0, 0.0);
            if self.free_mode && count > 0 {
                let f_now = self.at.f;
                let margin = FILTER_MARGIN * error.min(1.0);
                if self.progress.acceptable(primal_inf_1, f_now, margin) {
                    self.progress.add(primal_inf_1, f_now);
                } else {
                    self.free_mode = false;
                    self.mu = (0.8 * mu_now).clamp(MU_MIN, mu_max);
                    self.filter.clear();
                }
            }
            let mut chosen = None;
            if self.free_mode && count > 0 {
                let (d, sigma_best) = self.quality_function_direction(
                    &sigma,
                    &c,
                    &dual,
                    mu_now,
                    mu_max,
                    iteration > 0,
                );
                self.mu = (sigma_best * mu_now).clamp(MU_MIN, mu_max);
                self.filter.clear();
                chosen = Some(d);
            } else if !self.free_mode {
                // Decrease mu once the barrier problem is solved well enough.
                let mut barrier_error = 0.0f64;
                for (b, &z) in self.bounds.iter().zip(&self.z) {
                    barrier_error = barrier_error.max((b.slack(&self.w) * z - self.mu).abs());
                }
                barrier_error = (dual_inf / s_d).max(primal_inf).max(barrier_error / s_c);
                let floor = (options.tolerance / 11.0).max(MU_MIN);
                if barrier_error <= 10.0 * self.mu && self.mu > floor {
                    self.mu = (0.2 * self.mu).min(self.mu.powf(1.5)).max(floor);
                    self.filter.clear();
                }
            }
            let tau = if self.free_mode {
                (1.0 - error).max(0.99)
            } else {
                (1.0 - self.mu).max(0.99)
            };
            let plain = vec![self.mu; count];
            let d = match chosen {
                Some(d) => d,
                None => self.direction(&sigma, &c, &plain),
            };
            let step = self.line_search(d, &sigma, &c, &plain, tau);
            let Ok(Accepted {
                direction: d,
                alpha,
                alpha_z,
                point: trial,
            }) = step
            else {
                return (SolveStatus::Failed, iteration);
            };
            for (v, dv) in self.w.iter_mut().zip(&d.w) {
                *v += alpha * dv;
            }
            for (v, dv) in self.lambda.iter_mut().zip(&d.lambda) {
                *v += alpha * dv;
            }
            for (k, b) in self.bounds.iter().enumerate() {
                let z = self.z[k] + alpha_z * d.z[k];
                let s = b.slack(&self.w);
                let (lo, hi) = (self.mu / (KAPPA_SIGMA * s), KAPPA_SIGMA * self.mu / s);
                self.z[k] = z.clamp(lo, hi.max(lo));
            }
            self.at = trial;
            if self.evaluate_derivatives().is_err() {
                return (SolveStatus::EvaluationError, iteration + 1);
            }
        }
        unreachable!("the loop returns")
    }

    /// IPOPT's quality-function oracle (Nocedal, Waechter and Waltz, 2009):
    /// the directions for complementarity targets sigma * mu_now are
    /// d_aff + sigma d_cen; pick the sigma whose fraction-to-the-boundary
    /// step leaves the smallest linearized KKT error, by golden section on
    /// log sigma. With `corrector`, also with Mehrotra's second-order correction
    /// of the targets (-ds_aff dz_aff per bound; Mehrotra, SIAM J. Optim. 2, 1992),
    /// which the linearity of the direction in the targets gives for one more
    /// solve; the pair with the smaller error wins. Three solves per iteration,
    /// whatever the number of trials. The first iteration goes without: at the
    /// guess the second-order term misleads the oracle into a tiny sigma (case 1
    /// DI-CD at N = 1000 then took 37 iterations instead of 13).
    fn quality_function_direction(
        &mut self,
        sigma: &[f64],
        c: &[f64],
        dual: &[f64],
        mu_now: f64,
        mu_max: f64,
        corrector: bool,
    ) -> (Direction, f64) {
        let count = self.bounds.len();
        let affine = self.direction(sigma, c, &vec![0.0; count]);
        let centered = self.direction(sigma, c, &vec![mu_now; count]);
        let plain = self.best_centring(&affine, &affine, &centered, c, dual, mu_now, mu_max);
        let (mut corrected, mut best) = (None, plain.0);
        if corrector {
            let correction: Vec<f64> = self
                .bounds
                .iter()
                .zip(&affine.z)
                .map(|(b, dz)| -b.rate(&affine.w) * dz)
                .collect();
            // d(correction + sigma mu_now) = d(correction) + sigma (d(mu_now) - d(0)).
            let d = self.direction(sigma, c, &correction);
            let second = self.best_centring(&d, &affine, &centered, c, dual, mu_now, mu_max);
            if second.1 < plain.1 {
                (corrected, best) = (Some(d), second.0);
            }
        }
        let base = corrected.as_ref().unwrap_or(&affine);
        // base + sigma (d(mu_now) - d(0)).
        let mix = |b: &[f64], a: &[f64], m: &[f64]| -> Vec<f64> {
            b.iter()
                .zip(a)
                .zip(m)
                .map(|((b, a), m)| b + best * (m - a))
                .collect()
        };
        let d = Direction {
            w: mix(&base.w, &affine.w, &centered.w),
            lambda: mix(&base.lambda, &affine.lambda, &centered.lambda),
            z: mix(&base.z, &affine.z, &centered.z),
        };
        (d, best)
    }

    /// The centring sigma of `base + sigma (centered - affine)` with the smallest
    /// linearized KKT error after its fraction-to-the-boundary step, and that error.
    #[allow(clippy::too_many_arguments)]
    fn best_centring(
        &self,
        base: &Direction,
        affine: &Direction,
        centered: &Direction,
        c: &[f64],
        dual: &[f64],
        mu_now: f64,
        mu_max: f64,
    ) -> (f64, f64) {
        let count = self.bounds.len();
        // Per bound: slack, its rates along the base and d_cen, z and its rates; and the
        // rates relative to the slack and to z, (-rate / slack) = p + s q, so that
        // the fraction to the boundary needs no division per trial sigma.
        let mut table: Vec<[f64; 6]> = Vec::with_capacity(count);
        let mut relative: Vec<[f64; 4]> = Vec::with_capacity(count);
        for (k, b) in self.bounds.iter().enumerate() {
            let slack = b.slack(&self.w);
            let rate_base = b.rate(&base.w);
            let rate_cen = b.rate(&centered.w) - b.rate(&affine.w);
            let z_cen = centered.z[k] - affine.z[k];
            let (inv_slack, inv_z) = (1.0 / slack, 1.0 / self.z[k]);
            table.push([slack, rate_base, rate_cen, self.z[k], base.z[k], z_cen]);
            relative.push([
                -rate_base * inv_slack,
                -rate_cen * inv_slack,
                -base.z[k] * inv_z,
                -z_cen * inv_z,
            ]);
        }
        let dual_sq: f64 = dual.iter().map(|v| v * v).sum::<f64>() / dual.len().max(1) as f64;
        let primal_sq: f64 = c.iter().map(|v| v * v).sum::<f64>() / c.len().max(1) as f64;
        let tau = 0.99f64.max(1.0 - mu_now);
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
        let hi = SIGMA_MAX.min(mu_max / mu_now).max(1e-9).ln();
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

    /// IPOPT's filter line search (Waechter and Biegler, SIAM J. Optim. 16,
    /// 2005) on the barrier objective and the l1 constraint violation, with
    /// second-order corrections when a full step raises the violation.
    fn line_search(
        &mut self,
        d: Direction,
        sigma: &[f64],
        c: &[f64],
        targets: &[f64],
        tau: f64,
    ) -> Result<Accepted, SolveStatus> {
        let n = self.n;
        let theta: f64 = c.iter().map(|v| v.abs()).sum();
        let phi = self.barrier(self.at.f, &self.w);
        let mut slope: f64 = self.grad.iter().zip(&d.w[..n]).map(|(g, v)| g * v).sum();
        for b in &self.bounds {
            slope -= self.mu * b.rate(&d.w) / b.slack(&self.w);
        }
        if !slope.is_finite() {
            return Err(SolveStatus::Failed);
        }
        let (alpha_max, alpha_z) = self.step_to_boundary(&d, tau);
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
            let (trial_w, point) = match self.trial(&d, alpha) {
                Some(t) => t,
                None => {
                    alpha *= 0.5;
                    first = false;
                    if alpha < alpha_min {
                        return Err(SolveStatus::Failed);
                    }
                    continue;
                }
            };
            let (c_trial, theta_trial, phi_trial) = self.measure(&point, &trial_w);
            if self.filter_accepts(theta, phi, slope, alpha, theta_trial, phi_trial) {
                return Ok(Accepted {
                    direction: d,
                    alpha,
                    alpha_z,
                    point,
                });
            }
            if first && theta_trial >= theta {
                // Second-order corrections (IPOPT's max_soc = 4, kappa_soc = 0.99).
                let mut c_soc: Vec<f64> =
                    c.iter().zip(&c_trial).map(|(a, b)| alpha * a + b).collect();
                let mut theta_prev = theta_trial;
                for _ in 0..4 {
                    let soc = self.direction(sigma, &c_soc, targets);
                    let (alpha_soc, az_soc) = self.step_to_boundary(&soc, tau);
                    let Some((w_soc, p_soc)) = self.trial(&soc, alpha_soc) else {
                        break;
                    };
                    let (c_new, theta_soc, phi_soc) = self.measure(&p_soc, &w_soc);
                    if self.filter_accepts(theta, phi, slope, alpha, theta_soc, phi_soc) {
                        return Ok(Accepted {
                            direction: soc,
                            alpha: alpha_soc,
                            alpha_z: az_soc,
                            point: p_soc,
                        });
                    }
                    if theta_soc > 0.99 * theta_prev {
                        break;
                    }
                    theta_prev = theta_soc;
                    for (v, cn) in c_soc.iter_mut().zip(&c_new) {
                        *v = alpha_soc * *v + cn;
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

    /// The primal point `w + alpha d` and its evaluations, if finite.
    fn trial(&mut self, d: &Direction, alpha: f64) -> Option<(Vec<f64>, Point)> {
        let trial_w: Vec<f64> = self
            .w
            .iter()
            .zip(&d.w)
            .map(|(w, dv)| w + alpha * dv)
            .collect();
        let point = self.evaluate(&trial_w[..self.n]).ok()?;
        Some((trial_w, point))
    }

    /// A trial's constraint residual, its l1 norm and its barrier objective.
    fn measure(&self, point: &Point, w: &[f64]) -> (Vec<f64>, f64, f64) {
        let c = self.residual(point, w);
        let theta = c.iter().map(|v| v.abs()).sum();
        (c, theta, self.barrier(point.f, w))
    }

    /// Whether the filter accepts a trial; an accepted step that is not
    /// f-type enters the filter.
    fn filter_accepts(
        &mut self,
        theta: f64,
        phi: f64,
        slope: f64,
        alpha: f64,
        theta_trial: f64,
        phi_trial: f64,
    ) -> bool {
        match self.acceptable(theta, phi, slope, alpha, theta_trial, phi_trial) {
            Some(f_type) => {
                if !f_type {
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
        theta: f64,
        phi: f64,
        slope: f64,
        alpha: f64,
        theta_trial: f64,
        phi_trial: f64,
    ) -> Option<bool> {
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

    /// The solution in the NLP's own scaling and sign conventions.
    fn conclude(self, status: SolveStatus, iterations: usize) -> Solution {
        let (n, m) = (self.n, self.m);
        let x = self.w[..n].to_vec();
        let lambda: Vec<f64> = (0..m)
            .map(|i| self.lambda[i] * self.row_scale[i] / self.obj_scale)
            .collect();
        let mut z_l = vec![0.0; n];
        let mut z_u = vec![0.0; n];
        for (b, &z) in self.bounds.iter().zip(&self.z) {
            if b.index < n {
                let v = z / self.obj_scale;
                if b.upper {
                    z_u[b.index] = v;
                } else {
                    z_l[b.index] = v;
                }
            }
        }
        // Fixed variables: their multiplier is the Lagrangian's gradient.
        let mut gl = self.grad.clone();
        for (&(row, col), &v) in self.p.jac.iter().zip(&self.jac) {
            gl[col] += v * self.lambda[row];
        }
        for j in 0..n {
            if self.fixed[j] {
                let r = gl[j] / self.obj_scale;
                z_l[j] = r.max(0.0);
                z_u[j] = (-r).max(0.0);
            }
        }
        let Ipm { p, nlp, .. } = self;
        p.finish(nlp, status, x, lambda, z_l, z_u, iterations)
    }
}

/// A step the line search accepted: the iterate moves by `alpha` along the
/// primal part and lambda, by `alpha_z` along the bound multipliers.
struct Accepted {
    direction: Direction,
    alpha: f64,
    alpha_z: f64,
    point: Point,
}

/// IPOPT's initial-point rule: at least `push` (relative) inside each finite bound,
/// and never past the middle of a narrow box.
fn push_inside(v: f64, l: f64, u: f64, push: f64) -> f64 {
    // With an infinite width, the relative push alone.
    let margin = |bound: f64| (push * bound.abs().max(1.0)).min(push * (u - l));
    let mut v = v;
    if l.is_finite() {
        v = v.max(l + margin(l));
    }
    if u.is_finite() {
        v = v.min(u - margin(u));
    }
    if l.is_finite() && u.is_finite() && !(v > l && v < u) {
        v = 0.5 * (l + u);
    }
    v
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}
