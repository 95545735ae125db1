//! The initial point: the start pushed inside its bounds, the scaling taken
//! there, slacks at the constraint values, and multipliers from a warm start
//! (with IPOPT's warm-start bound push and multiplier floor) or from least
//! squares.

use super::iterate::Iterate;
use super::kkt::Newton;
use super::layout::{fixed_variables, Layout, Row};
use super::scaling::{ScaledNlp, Scaling};
use crate::frontend::Snapshot;
use crate::nlp::Nlp;

/// IPOPT's bound_push and bound_frac: how far inside its bounds a start is moved.
const BOUND_PUSH: f64 = 1e-2;
/// With a warm start (IPOPT's warm_start_bound_push): the start is near a solution,
/// whose active bounds a 1e-2 push would undo.
const WARM_BOUND_PUSH: f64 = 1e-6;
/// With a warm start, the floor of the bound multipliers (IPOPT's
/// warm_start_mult_bound_push), scaled: the inactive bounds' multipliers are near
/// zero at a solution, and a larger floor would restart the barrier parameter high.
const WARM_MULTIPLIER_FLOOR: f64 = 1e-8;

/// The scaled problem, its layout and the initial iterate.
pub(super) struct Start<'a> {
    pub nlp: ScaledNlp<'a>,
    pub layout: Layout<'a>,
    pub it: Iterate,
}

/// The initial point of `problem`, factoring with `newton` for the
/// least-squares multipliers; `Err` gives the NLP back when it cannot be
/// evaluated there.
pub(super) fn start<'a>(
    problem: &'a Snapshot,
    nlp: &'a mut dyn Nlp,
    newton: &mut Newton,
) -> Result<Start<'a>, &'a mut dyn Nlp> {
    let (n, m) = (problem.n, problem.m);
    let fixed = fixed_variables(problem);
    let warm = problem.warm_start.as_ref();
    let push = if warm.is_some() {
        WARM_BOUND_PUSH
    } else {
        BOUND_PUSH
    };
    let x: Vec<f64> = (0..n)
        .map(|j| {
            if fixed[j] {
                problem.x_l[j]
            } else {
                push_inside(problem.x0[j], problem.x_l[j], problem.x_u[j], push)
            }
        })
        .collect();
    let mut grad = vec![0.0; n];
    let mut jac = vec![0.0; problem.jacobian.len()];
    if nlp.gradient(&x, &mut grad).is_err()
        || nlp.jacobian_values(&x, &mut jac).is_err()
        || grad.iter().chain(&jac).any(|v| !v.is_finite())
    {
        return Err(nlp);
    }
    let scaling = Scaling::gradient_based(&grad, &jac, &problem.jacobian, &fixed, m);
    let layout = Layout::new(problem, &scaling.rows);
    let hessian_nonzeros = problem.hessian.as_ref().map_or(0, Vec::len);
    let mut it = Iterate::new(&layout, &x, hessian_nonzeros);
    scaling.first_order(&problem.jacobian, &mut grad, &mut jac);
    (it.grad, it.jac) = (grad, jac);
    let mut nlp = ScaledNlp::new(nlp, scaling);
    if nlp.point(&x, &mut it.at).is_err() {
        return Err(nlp.nlp);
    }
    // Slacks start at the constraint values, pushed inside their bounds.
    for (i, &(l, u)) in layout.slack_bounds.iter().enumerate() {
        if layout.rows[i] == Row::Inequality {
            it.w[n + i] = push_inside(it.at.g[i], l, u, push);
        }
    }
    it.z.fill(1.0);
    match warm {
        Some(ws) => {
            let scaling = &nlp.scaling;
            for i in 0..m {
                it.lambda[i] = ws.constraint_multipliers[i] * scaling.objective / scaling.rows[i];
            }
            for (k, b) in layout.bounds.iter().enumerate() {
                let v = if b.index < n {
                    let zs = if b.upper {
                        &ws.bound_multipliers_upper
                    } else {
                        &ws.bound_multipliers_lower
                    };
                    zs[b.index] * scaling.objective
                } else {
                    // Stationarity in the slack: -lambda - z_L + z_U = 0.
                    let l = it.lambda[b.index - n];
                    if b.upper {
                        l
                    } else {
                        -l
                    }
                };
                it.z[k] = v.max(WARM_MULTIPLIER_FLOOR);
            }
        }
        None => {
            it.residuals(&layout);
            newton.least_squares_multipliers(&layout, &mut it);
        }
    }
    Ok(Start { nlp, layout, it })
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
