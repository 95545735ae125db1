//! The unknowns of the barrier problem and their bounds: w = (x, s), with a
//! slack s_i for each inequality row, fixed for the whole solve.
//!
//! ```text
//! c(w) = [g_E(x) - b; g_I(x) - s] = 0,   w_L <= w <= w_U
//! ```

use crate::frontend::Snapshot;

/// IPOPT's bound_relax_factor.
const BOUND_RELAX: f64 = 1e-8;

/// Row kinds after reading the bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Row {
    Equality,
    Inequality,
    Free,
}

impl Row {
    pub fn of(lower: f64, upper: f64) -> Self {
        if lower == upper {
            Row::Equality
        } else if lower.is_finite() || upper.is_finite() {
            Row::Inequality
        } else {
            Row::Free
        }
    }
}

/// Variables whose bounds coincide: they stay at that value.
pub(super) fn fixed_variables(problem: &Snapshot) -> Vec<bool> {
    problem
        .x_l
        .iter()
        .zip(&problem.x_u)
        .map(|(l, u)| l == u)
        .collect()
}

pub(super) fn row_kinds(problem: &Snapshot) -> Vec<Row> {
    problem
        .g_l
        .iter()
        .zip(&problem.g_u)
        .map(|(&l, &u)| Row::of(l, u))
        .collect()
}

/// A bound of the primal vector w = (x, s): its index and side.
#[derive(Debug, Clone, Copy)]
pub(super) struct Bound {
    pub index: usize,
    pub value: f64,
    pub upper: bool,
}

impl Bound {
    /// Distance of `w` from the bound (positive inside).
    pub fn slack(&self, w: &[f64]) -> f64 {
        if self.upper {
            self.value - w[self.index]
        } else {
            w[self.index] - self.value
        }
    }

    /// Rate of change of the slack along `dw`.
    pub fn rate(&self, dw: &[f64]) -> f64 {
        if self.upper {
            -dw[self.index]
        } else {
            dw[self.index]
        }
    }
}

/// Which unknowns there are, which rows and which bounds.
pub(super) struct Layout<'a> {
    pub n: usize,
    pub m: usize,
    pub fixed: Vec<bool>,
    pub rows: Vec<Row>,
    /// (row, column) of each Jacobian value.
    pub jacobian: &'a [(usize, usize)],
    /// Scaled constraint targets of the equality rows.
    pub target: Vec<f64>,
    /// The finite bounds of w, relaxed: the variables' first, then the slacks'.
    pub bounds: Vec<Bound>,
    /// Scaled (lower, upper) bound of each row's slack, infinite on rows
    /// without one: where the slacks start.
    pub slack_bounds: Vec<(f64, f64)>,
}

impl<'a> Layout<'a> {
    /// Bounds are relaxed in the NLP's own units (IPOPT's bound_relax_factor),
    /// and the rows' then scaled by `row_scale`.
    pub fn new(problem: &'a Snapshot, row_scale: &[f64]) -> Self {
        let (n, m) = (problem.n, problem.m);
        let fixed = fixed_variables(problem);
        let relax = |v: f64, down: bool| {
            let r = BOUND_RELAX * v.abs().max(1.0);
            if down {
                v - r
            } else {
                v + r
            }
        };
        let mut bounds = Vec::new();
        for j in 0..n {
            if fixed[j] {
                continue;
            }
            if problem.x_l[j].is_finite() {
                bounds.push(Bound {
                    index: j,
                    value: relax(problem.x_l[j], true),
                    upper: false,
                });
            }
            if problem.x_u[j].is_finite() {
                bounds.push(Bound {
                    index: j,
                    value: relax(problem.x_u[j], false),
                    upper: true,
                });
            }
        }
        let mut rows = Vec::with_capacity(m);
        let mut target = vec![0.0; m];
        let mut slack_bounds = vec![(f64::NEG_INFINITY, f64::INFINITY); m];
        for i in 0..m {
            let (l, u) = (problem.g_l[i], problem.g_u[i]);
            let row = Row::of(l, u);
            let scale = row_scale[i];
            match row {
                Row::Equality => target[i] = l * scale,
                Row::Inequality => {
                    let (l, u) = (relax(l, true) * scale, relax(u, false) * scale);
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
        Self {
            n,
            m,
            fixed,
            rows,
            jacobian: &problem.jacobian,
            target,
            bounds,
            slack_bounds,
        }
    }

    /// Constraint residual c(w) of the scaled problem, given its rows `g` at w.
    pub fn residual(&self, g: &[f64], w: &[f64], c: &mut [f64]) {
        for (i, c) in c.iter_mut().enumerate() {
            *c = match self.rows[i] {
                Row::Equality => g[i] - self.target[i],
                Row::Inequality => g[i] - w[self.n + i],
                Row::Free => 0.0,
            };
        }
    }

    /// Gradient of the Lagrangian in w without the bound multipliers; zero
    /// in the fixed variables.
    pub fn lagrangian_gradient(&self, grad: &[f64], jac: &[f64], lambda: &[f64], r: &mut [f64]) {
        let n = self.n;
        r[..n].copy_from_slice(grad);
        r[n..].fill(0.0);
        for (&(row, col), &v) in self.jacobian.iter().zip(jac) {
            r[col] += v * lambda[row];
        }
        for i in 0..self.m {
            if self.rows[i] == Row::Inequality {
                r[n + i] = -lambda[i];
            }
        }
        for j in 0..n {
            if self.fixed[j] {
                r[j] = 0.0;
            }
        }
    }

    /// Barrier objective at `w` for `mu`, given the scaled objective `f` there.
    pub fn barrier(&self, mu: f64, f: f64, w: &[f64]) -> f64 {
        let logs: f64 = self.bounds.iter().map(|b| b.slack(w).ln()).sum();
        f - mu * logs
    }
}
