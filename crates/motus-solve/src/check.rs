//! Finite-difference verification of an [`Nlp`]'s derivatives.
//!
//! Wrong derivatives are the most common reason an interior-point solve
//! crawls or fails, and a sparse Jacobian can be wrong in a way no value
//! check sees: a structural non-zero left out of `jacobian_structure`. So the
//! Jacobian is compared densely, every (row, column) pair, against central
//! differences of `g`; the gradient against central differences of `f`; and
//! the Hessian of the Lagrangian against central differences of the exact
//! `∇f + Jᵀλ`. One pair of perturbations per variable serves all three.

use crate::nlp::{EvalError, Nlp};

/// How the check perturbs and what it checks.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckOptions {
    /// Relative step: variable `i` moves by `step * max(1, |x_i|)` each way.
    pub step: f64,
    /// Constraint multipliers for the Hessian check; `None` draws
    /// deterministic pseudo-random values in [-1, 1] so that every
    /// constraint's curvature contributes.
    pub lambda: Option<Vec<f64>>,
    /// Check the Hessian when the NLP provides one.
    pub hessian: bool,
}

impl Default for CheckOptions {
    fn default() -> Self {
        Self {
            step: 1e-6,
            lambda: None,
            hessian: true,
        }
    }
}

/// One compared entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EntryError {
    /// Row (0 for the gradient; `row >= col` for the Hessian).
    pub row: usize,
    /// Column (variable index).
    pub col: usize,
    /// Value from the NLP's derivative (0 for a structural zero).
    pub exact: f64,
    /// Central finite-difference estimate.
    pub finite_difference: f64,
    /// `|exact - fd|` (infinite if either is not finite).
    pub absolute_error: f64,
    /// `|exact - fd| / max(1, |exact|, |fd|)`: relative for large entries,
    /// absolute for small ones, where finite-difference noise dominates.
    pub relative_error: f64,
}

/// Worst errors over one derivative.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PartReport {
    /// Entries compared (dense: structural zeros included).
    pub compared: usize,
    /// Entry with the largest absolute error (`None` if nothing compared).
    pub worst_absolute: Option<EntryError>,
    /// Entry with the largest relative error.
    pub worst_relative: Option<EntryError>,
}

impl PartReport {
    /// Largest absolute error (0 if nothing compared).
    pub fn max_absolute_error(&self) -> f64 {
        self.worst_absolute.map_or(0.0, |e| e.absolute_error)
    }

    /// Largest relative error (0 if nothing compared).
    pub fn max_relative_error(&self) -> f64 {
        self.worst_relative.map_or(0.0, |e| e.relative_error)
    }

    fn add(&mut self, row: usize, col: usize, exact: f64, fd: f64) {
        self.compared += 1;
        let (absolute_error, relative_error) = if exact.is_finite() && fd.is_finite() {
            let abs = (exact - fd).abs();
            (abs, abs / exact.abs().max(fd.abs()).max(1.0))
        } else {
            (f64::INFINITY, f64::INFINITY)
        };
        let e = EntryError {
            row,
            col,
            exact,
            finite_difference: fd,
            absolute_error,
            relative_error,
        };
        // Strict `>` keeps the first of equal errors: deterministic output.
        if self
            .worst_absolute
            .is_none_or(|w| absolute_error > w.absolute_error)
        {
            self.worst_absolute = Some(e);
        }
        if self
            .worst_relative
            .is_none_or(|w| relative_error > w.relative_error)
        {
            self.worst_relative = Some(e);
        }
    }
}

/// Result of [`check_derivatives`].
#[derive(Debug, Clone, PartialEq)]
pub struct DerivativeReport {
    /// Objective gradient (row is always 0).
    pub gradient: PartReport,
    /// Constraint Jacobian, all `m × n` entries.
    pub jacobian: PartReport,
    /// Lower triangle of the Lagrangian Hessian (objective factor 1), or
    /// `None` when the NLP has no Hessian or the check was disabled.
    pub hessian: Option<PartReport>,
    /// The multipliers the Hessian was checked with.
    pub lambda: Vec<f64>,
}

impl DerivativeReport {
    /// Largest relative error over all checked parts.
    pub fn max_relative_error(&self) -> f64 {
        let h = self
            .hessian
            .as_ref()
            .map_or(0.0, PartReport::max_relative_error);
        self.gradient
            .max_relative_error()
            .max(self.jacobian.max_relative_error())
            .max(h)
    }

    /// Whether every part is within `tolerance` (relative, see [`EntryError`]).
    pub fn passes(&self, tolerance: f64) -> bool {
        self.max_relative_error() <= tolerance
    }
}

/// Compares the NLP's derivatives at `x` with central finite differences.
///
/// Costs two objective and two constraint evaluations per variable, plus two
/// gradient and two Jacobian evaluations per variable when the Hessian is
/// checked. Errors: evaluation failures, and inputs that do not match the
/// NLP's dimensions or sparsity (reported as [`EvalError`] too, since no
/// check is possible).
pub fn check_derivatives(
    nlp: &mut dyn Nlp,
    x: &[f64],
    options: &CheckOptions,
) -> Result<DerivativeReport, EvalError> {
    let dims = nlp.dims();
    let (n, m) = (dims.variables, dims.constraints);
    if x.len() != n {
        return Err(EvalError(format!(
            "x has {} entries, the NLP {n} variables",
            x.len()
        )));
    }
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(EvalError(format!("x[{i}] is not finite")));
    }
    if !(options.step.is_finite() && options.step > 0.0) {
        return Err(EvalError(format!("step {} must be positive", options.step)));
    }

    let jac: Vec<(usize, usize)> = nlp.jacobian_structure().to_vec();
    if jac.len() != dims.jacobian_nonzeros {
        return Err(EvalError(format!(
            "jacobian_structure has {} entries, dims say {}",
            jac.len(),
            dims.jacobian_nonzeros
        )));
    }
    if let Some(&(r, c)) = jac.iter().find(|&&(r, c)| r >= m || c >= n) {
        return Err(EvalError(format!(
            "Jacobian entry ({r}, {c}) is outside {m}x{n}"
        )));
    }
    let hess: Option<Vec<(usize, usize)>> = if options.hessian {
        nlp.hessian_structure().map(<[_]>::to_vec)
    } else {
        None
    };
    if let Some(h) = &hess {
        if h.len() != dims.hessian_nonzeros {
            return Err(EvalError(format!(
                "hessian_structure has {} entries, dims say {}",
                h.len(),
                dims.hessian_nonzeros
            )));
        }
        if let Some(&(r, c)) = h.iter().find(|&&(r, c)| r >= n || c >= n) {
            return Err(EvalError(format!(
                "Hessian entry ({r}, {c}) is outside {n}x{n}"
            )));
        }
    }
    let lambda = match &options.lambda {
        Some(l) if l.len() == m => l.clone(),
        Some(l) => {
            return Err(EvalError(format!(
                "lambda has {} entries, the NLP {m} constraints",
                l.len()
            )))
        }
        None => pseudo_random_lambda(m),
    };

    // Exact derivatives at x.
    let mut grad = vec![0.0; n];
    nlp.gradient(x, &mut grad)?;
    let mut jac_vals = vec![0.0; jac.len()];
    nlp.jacobian_values(x, &mut jac_vals)?;
    let jac_cols = by_column(n, jac.iter().map(|&(r, c)| (r, c)));

    // Hessian columns, lower triangle only (`row >= col`); an upper-triangle
    // entry is filed at its mirror.
    let hess_check = match &hess {
        Some(h) => {
            let mut vals = vec![0.0; h.len()];
            nlp.hessian_values(x, 1.0, &lambda, &mut vals)?;
            let cols = by_column(n, h.iter().map(|&(r, c)| (r.max(c), r.min(c))));
            Some((vals, cols))
        }
        None => None,
    };

    let mut report = DerivativeReport {
        gradient: PartReport::default(),
        jacobian: PartReport::default(),
        hessian: hess_check.as_ref().map(|_| PartReport::default()),
        lambda,
    };

    // Scratch, reused for every column.
    let mut xp = x.to_vec();
    let (mut g_plus, mut g_minus) = (vec![0.0; m], vec![0.0; m]);
    let mut dense_col_m = vec![0.0; m];
    let mut dense_col_n = vec![0.0; n];
    let (mut lg_plus, mut lg_minus) = (vec![0.0; n], vec![0.0; n]);
    let mut jac_scratch = vec![0.0; jac.len()];

    for j in 0..n {
        let h = options.step * x[j].abs().max(1.0);
        let (hi, lo) = (x[j] + h, x[j] - h);
        // The step actually taken after rounding.
        let width = hi - lo;

        xp[j] = hi;
        let f_plus = nlp.objective(&xp)?;
        nlp.constraints(&xp, &mut g_plus)?;
        if hess_check.is_some() {
            lagrangian_gradient(
                nlp,
                &xp,
                &jac,
                &report.lambda,
                &mut jac_scratch,
                &mut lg_plus,
            )?;
        }
        xp[j] = lo;
        let f_minus = nlp.objective(&xp)?;
        nlp.constraints(&xp, &mut g_minus)?;
        if hess_check.is_some() {
            lagrangian_gradient(
                nlp,
                &xp,
                &jac,
                &report.lambda,
                &mut jac_scratch,
                &mut lg_minus,
            )?;
        }
        xp[j] = x[j];

        report
            .gradient
            .add(0, j, grad[j], (f_plus - f_minus) / width);

        for &(r, k) in &jac_cols[j] {
            dense_col_m[r] += jac_vals[k];
        }
        for i in 0..m {
            report
                .jacobian
                .add(i, j, dense_col_m[i], (g_plus[i] - g_minus[i]) / width);
        }
        for &(r, _) in &jac_cols[j] {
            dense_col_m[r] = 0.0;
        }

        if let (Some((vals, cols)), Some(part)) = (&hess_check, report.hessian.as_mut()) {
            for &(r, k) in &cols[j] {
                dense_col_n[r] += vals[k];
            }
            for i in j..n {
                part.add(i, j, dense_col_n[i], (lg_plus[i] - lg_minus[i]) / width);
            }
            for &(r, _) in &cols[j] {
                dense_col_n[r] = 0.0;
            }
        }
    }
    Ok(report)
}

/// Entries grouped by column: `out[col]` lists `(row, index into values)`.
fn by_column(n: usize, entries: impl Iterator<Item = (usize, usize)>) -> Vec<Vec<(usize, usize)>> {
    let mut cols = vec![Vec::new(); n];
    for (k, (r, c)) in entries.enumerate() {
        cols[c].push((r, k));
    }
    cols
}

/// `∇f(x) + J(x)ᵀλ` into `out`.
fn lagrangian_gradient(
    nlp: &mut dyn Nlp,
    x: &[f64],
    jac: &[(usize, usize)],
    lambda: &[f64],
    jac_vals: &mut [f64],
    out: &mut [f64],
) -> Result<(), EvalError> {
    nlp.gradient(x, out)?;
    nlp.jacobian_values(x, jac_vals)?;
    for (&(r, c), &v) in jac.iter().zip(jac_vals.iter()) {
        out[c] += v * lambda[r];
    }
    Ok(())
}

/// Deterministic multipliers in [-1, 1] (SplitMix64), so a check is
/// reproducible and no constraint's curvature cancels by symmetry.
fn pseudo_random_lambda(m: usize) -> Vec<f64> {
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    (0..m)
        .map(|_| {
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            // 53 random bits -> [0, 1) -> [-1, 1).
            (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lambda_is_deterministic_and_in_range() {
        let a = pseudo_random_lambda(100);
        assert_eq!(a, pseudo_random_lambda(100));
        assert!(a.iter().all(|v| (-1.0..1.0).contains(v)));
        assert!(a.iter().any(|&v| v < -0.5) && a.iter().any(|&v| v > 0.5));
    }

    #[test]
    fn part_report_tracks_worst_and_non_finite() {
        let mut p = PartReport::default();
        p.add(0, 0, 1.0, 1.0);
        p.add(1, 0, 100.0, 90.0);
        p.add(2, 0, 0.0, 0.5);
        assert_eq!(p.compared, 3);
        assert_eq!(p.worst_absolute.map(|e| e.row), Some(1));
        assert_eq!(p.worst_relative.map(|e| e.row), Some(2));
        p.add(3, 1, f64::NAN, 0.0);
        assert_eq!(p.max_relative_error(), f64::INFINITY);
        assert_eq!(p.worst_relative.map(|e| (e.row, e.col)), Some((3, 1)));
    }
}
