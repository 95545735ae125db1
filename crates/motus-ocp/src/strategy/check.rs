//! The derivative check of `motus check`: the exact gradient, Jacobian and Hessian of a
//! transcription against finite differences near its starting point.

use crate::transcription::Transcription;
use motus_solve::{check_derivatives, CheckOptions, DerivativeReport, Nlp, NlpDims, PartReport};
use std::fmt::Write as _;

/// Largest relative error of an exact derivative against its finite difference that
/// the check accepts.
pub const CHECK_TOLERANCE: f64 = 1e-5;

/// A derivative check and its verdict.
#[derive(Debug, Clone)]
pub struct DerivativeCheck {
    pub dims: NlpDims,
    pub report: DerivativeReport,
    pub passes: bool,
    /// The report as lines of text.
    pub summary: String,
}

/// Checks the derivatives of `nlp` at its starting point moved off it deterministically
/// (a symmetric guess could make an entry vanish by accident).
pub fn check_at_guess(nlp: &mut Transcription) -> Result<DerivativeCheck, String> {
    let mut x = nlp.initial_guess().to_vec();
    for (i, v) in x.iter_mut().enumerate() {
        *v += 1e-3 * ((i as f64 * 0.7548776662).fract() - 0.5);
    }
    let dims = nlp.dims();
    let options = CheckOptions {
        hessian: nlp.has_exact_hessian(),
        ..Default::default()
    };
    let report = check_derivatives(nlp, &x, &options).map_err(|e| e.to_string())?;
    let passes = report.passes(CHECK_TOLERANCE);
    let mut summary = format!(
        "variables {}, constraints {}, Jacobian non-zeros {}, Hessian non-zeros {}\n",
        dims.variables, dims.constraints, dims.jacobian_nonzeros, dims.hessian_nonzeros
    );
    let mut part = |name: &str, part: &PartReport| {
        let _ = match part.worst_relative.as_ref() {
            Some(w) => writeln!(
                summary,
                "{name:<9} {} entries, worst relative error {:.2e} at ({}, {}): exact {:.9e}, finite difference {:.9e}",
                part.compared, w.relative_error, w.row, w.col, w.exact, w.finite_difference
            ),
            None => writeln!(summary, "{name:<9} {} entries", part.compared),
        };
    };
    part("gradient", &report.gradient);
    part("jacobian", &report.jacobian);
    match &report.hessian {
        Some(h) => part("hessian", h),
        None => summary.push_str("hessian   not checked (L-BFGS)\n"),
    }
    summary.push_str(&if passes {
        format!("ok: all derivatives agree with finite differences to {CHECK_TOLERANCE:e} (relative)")
    } else {
        format!(
            "MISMATCH: some derivative differs from finite differences by more than {CHECK_TOLERANCE:e}"
        )
    });
    Ok(DerivativeCheck {
        dims,
        report,
        passes,
        summary,
    })
}
