//! The Newton system: assembly of the quasi-definite KKT matrix, its
//! factorization with IPOPT's inertia correction, solves with iterative
//! refinement, and the directions recovered from them.
//!
//! ```text
//! [ W + Sigma_x + dw I    J^T                  ] [ dx ]   [ -r_x                ]
//! [ J                    -Sigma_s^-1 - dc I    ] [ dl ] = [ -c - r_s / Sigma_s  ]
//! ```
//!
//! The slacks are eliminated, so K is quasi-definite and its LDL^T needs no
//! pivoting ([`QuasiDefiniteLdl`]).

use super::iterate::{max_abs, Direction, Iterate};
use super::layout::{fixed_variables, row_kinds, Layout, Row};
use super::ldl::QuasiDefiniteLdl;
use crate::frontend::Snapshot;

/// Static regularization of the constraint block: keeps K quasi-definite when
/// J is rank deficient. It moves a step by less than the refinement
/// tolerance; where it (or rounding) moves it more, the solve is refined.
const DELTA_C: f64 = 1e-9;
/// Relative residual below which a KKT solve is not refined.
const REFINEMENT_TOLERANCE: f64 = 1e-8;
/// Largest Hessian shift tried before the factorization gives up.
const DELTA_W_MAX: f64 = 1e40;

/// The KKT matrix: pattern, factor, and where each value goes.
pub(super) struct Kkt {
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
    /// The pattern, ordering and symbolic factor of the problem's KKT matrix.
    pub fn new(problem: &Snapshot) -> Self {
        let (n, m) = (problem.n, problem.m);
        let (fixed, rows) = (fixed_variables(problem), row_kinds(problem));
        let hess_rows = problem.hessian.as_deref().unwrap_or(&[]);
        // Sized at once: growing by doubling reallocates, copies and touches fresh memory.
        let mut entries: Vec<(usize, usize)> =
            Vec::with_capacity(n + m + hess_rows.len() + problem.jacobian.len());
        entries.extend((0..n + m).map(|i| (i, i)));
        let hess_kept = |&(r, c): &(usize, usize)| !fixed[r] && !fixed[c];
        let jac_kept = |&(r, c): &(usize, usize)| !fixed[c] && rows[r] != Row::Free;
        entries.extend(hess_rows.iter().filter(|e| hess_kept(e)));
        entries.extend(
            problem
                .jacobian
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
        let jac_slot: Vec<u32> = problem
            .jacobian
            .iter()
            .map(|e| slot_of(jac_kept(e)))
            .collect();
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

    /// Multiply-adds of one numeric factorization.
    pub fn factor_flops(&self) -> f64 {
        self.ldl.factor_flops()
    }

    /// Assembles and factors K with the smallest Hessian shift `delta_w` that
    /// gives it the inertia (n, m, 0), following IPOPT's update rule.
    /// `diagonal` holds K's diagonal without the shift; an empty `hess` is a
    /// zero Hessian. False when no shift up to [`DELTA_W_MAX`] gives that inertia.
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
            if delta_w > DELTA_W_MAX {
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

/// The KKT matrix at the iterate and the work vectors of its directions.
pub(super) struct Newton {
    kkt: Kkt,
    /// Sigma = Z / S, summed per unknown of w.
    sigma: Vec<f64>,
    diagonal: Vec<f64>,
    /// Gradient of the barrier Lagrangian at a direction's targets.
    gradient: Vec<f64>,
    rhs: Vec<f64>,
}

impl Newton {
    pub fn new(kkt: Kkt, n: usize, m: usize) -> Self {
        Self {
            kkt,
            sigma: vec![0.0; n + m],
            diagonal: vec![0.0; n + m],
            gradient: vec![0.0; n + m],
            rhs: vec![0.0; n + m],
        }
    }

    /// Factors the Newton matrix at `it` (see [`Kkt::factor`]).
    pub fn factor(&mut self, layout: &Layout, it: &Iterate) -> bool {
        let n = layout.n;
        self.sigma.fill(0.0);
        for (b, &z) in layout.bounds.iter().zip(&it.z) {
            self.sigma[b.index] += z / b.slack(&it.w);
        }
        for j in 0..n {
            self.diagonal[j] = if layout.fixed[j] { 1.0 } else { self.sigma[j] };
        }
        for i in 0..layout.m {
            self.diagonal[n + i] = match layout.rows[i] {
                Row::Equality => 0.0,
                Row::Inequality => -1.0 / self.sigma[n + i],
                Row::Free => -1.0,
            };
        }
        self.kkt
            .factor(n, &it.hess, &it.jac, &self.diagonal, &layout.fixed)
    }

    /// The Newton direction at `it` for the constraint residual `c` and the
    /// complementarity targets `targets` (one per bound), with the last factor.
    pub fn direction(
        &mut self,
        layout: &Layout,
        it: &Iterate,
        c: &[f64],
        targets: &[f64],
        d: &mut Direction,
    ) {
        let (n, m) = (layout.n, layout.m);
        let r = &mut self.gradient;
        r.copy_from_slice(&it.grad_lag);
        for (b, &t) in layout.bounds.iter().zip(targets) {
            let s = b.slack(&it.w);
            r[b.index] += if b.upper { t / s } else { -t / s };
        }
        for j in 0..n {
            self.rhs[j] = if layout.fixed[j] { 0.0 } else { -r[j] };
        }
        for i in 0..m {
            self.rhs[n + i] = match layout.rows[i] {
                Row::Equality => -c[i],
                Row::Inequality => -c[i] - r[n + i] / self.sigma[n + i],
                Row::Free => 0.0,
            };
        }
        // The solution is (dx, dlambda); the slacks' part of dw follows.
        self.kkt.solve(&self.rhs, &mut d.w);
        d.lambda.copy_from_slice(&d.w[n..]);
        for i in 0..m {
            d.w[n + i] = if layout.rows[i] == Row::Inequality {
                (d.lambda[i] - r[n + i]) / self.sigma[n + i]
            } else {
                0.0
            };
        }
        for (k, b) in layout.bounds.iter().enumerate() {
            let s = b.slack(&it.w);
            d.z[k] = (targets[k] - s * it.z[k] - it.z[k] * b.rate(&d.w)) / s;
        }
    }

    /// Least-squares estimate of lambda at the start (IPOPT's
    /// constr_mult_init_max = 1000 discards a large one): `it.dual` must be
    /// up to date, with lambda zero.
    pub fn least_squares_multipliers(&mut self, layout: &Layout, it: &mut Iterate) {
        let (n, m) = (layout.n, layout.m);
        // [I J^T; J -I_s] [dw; lambda] = [-grad f + z; 0] over (x, rows).
        self.diagonal[..n].fill(1.0);
        for i in 0..m {
            self.diagonal[n + i] = match layout.rows[i] {
                Row::Inequality => -1.0,
                Row::Equality => 0.0,
                Row::Free => -1.0,
            };
        }
        if !self
            .kkt
            .factor(n, &[], &it.jac, &self.diagonal, &layout.fixed)
        {
            return;
        }
        self.kkt.last_delta_w = 0.0;
        let gl = &it.dual;
        for j in 0..n {
            // gl includes J^T lambda with lambda = 0 here.
            self.rhs[j] = if layout.fixed[j] { 0.0 } else { -gl[j] };
        }
        for i in 0..m {
            // Eliminated slack: J_I y_x - lambda_I = -(grad of L in s).
            self.rhs[n + i] = if layout.rows[i] == Row::Inequality {
                -gl[n + i]
            } else {
                0.0
            };
        }
        let sol = &mut self.gradient;
        self.kkt.solve(&self.rhs, sol);
        let lambda = &sol[n..];
        if lambda.iter().all(|l| l.is_finite()) && lambda.iter().all(|l| l.abs() <= 1e3) {
            it.lambda.copy_from_slice(lambda);
            for i in 0..m {
                if layout.rows[i] == Row::Free {
                    it.lambda[i] = 0.0;
                }
            }
        }
    }
}
