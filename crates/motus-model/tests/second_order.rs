//! The weighted Hessian of lambda^T tau by second-order recursions
//! (`inverse_dynamics_weighted_gradient_hessian`) against the two independent ways of
//! computing it (hyper-dual numbers through the RNEA, tangent passes over the analytic
//! gradient) and its gradient against the O(n) analytic gradient and central finite
//! differences of lambda^T tau, on the built-in models, their scaled subjects, the
//! 7-DOF reference chain and random trees (prismatic and unactuated joints, massless
//! links, stiffness, external forces).

mod trees;

use motus_model::derivatives::{
    inverse_dynamics_weighted_gradient, inverse_dynamics_weighted_gradient_hessian,
    inverse_dynamics_weighted_gradient_hessian_tangents,
    inverse_dynamics_weighted_hessian_hyperdual, DerivativeWorkspace,
};
use motus_model::dynamics::inverse_dynamics;
use motus_model::{builtin_names, resolve_model, Data, ExternalForce, Model};
use proptest::prelude::*;
use trees::{any_tree, fixed_models, max_abs, random_state_and_forces, Rng};

/// Largest entry of `got - want` relative to the largest entry of `want` (1 if smaller).
fn relative_error(got: &[f64], want: &[f64]) -> (f64, usize) {
    assert_eq!(got.len(), want.len());
    let scale = max_abs(want).max(1.0);
    got.iter()
        .zip(want)
        .enumerate()
        .map(|(i, (a, b))| ((a - b).abs() / scale, i))
        .fold((0.0, 0), |m, x| if x.0 > m.0 { x } else { m })
}

fn lambda_tau(
    model: &Model,
    data: &mut Data<f64>,
    x: &[f64],
    ext: &[ExternalForce],
    l: &[f64],
) -> f64 {
    let n = model.dof();
    let tau = inverse_dynamics(model, data, &x[..n], &x[n..2 * n], &x[2 * n..], ext);
    tau.iter().zip(l).map(|(t, l)| t * l).sum()
}

/// Checks the kernel at one random state of `model`; the hyper-dual reference only
/// when `hyperdual` (it is the slow one).
fn check(model: &Model, rng: &mut Rng, with_forces: bool, hyperdual: bool) {
    let n = model.dof();
    let nv = 3 * n;
    let (q, qd, qdd, ext) = random_state_and_forces(model, rng, with_forces);
    let lambda = rng.vec(n, -1.0, 1.0);
    let mut ws = DerivativeWorkspace::new(model);
    let (mut g, mut h) = (vec![0.0; nv], vec![0.0; nv * nv]);
    inverse_dynamics_weighted_gradient_hessian(
        model, &mut ws, &q, &qd, &qdd, &ext, &lambda, &mut g, &mut h,
    );
    for r in 0..nv {
        for c in 0..nv {
            assert_eq!(h[r * nv + c], h[c * nv + r], "{}: symmetric", model.name);
            if r >= n && c >= 2 * n {
                assert_eq!(h[r * nv + c], 0.0, "{}: H[{r}, {c}]", model.name);
            }
        }
    }

    let (mut g_t, mut h_t) = (vec![0.0; nv], vec![0.0; nv * nv]);
    inverse_dynamics_weighted_gradient_hessian_tangents(
        model, &mut ws, &q, &qd, &qdd, &ext, &lambda, &mut g_t, &mut h_t,
    );
    let (err, at) = relative_error(&h, &h_t);
    assert!(
        err <= 1e-10,
        "{}: Hessian vs tangent passes: {err:e} at ({}, {})",
        model.name,
        at / nv,
        at % nv
    );
    let mut g_ref = vec![0.0; nv];
    inverse_dynamics_weighted_gradient(model, &mut ws, &q, &qd, &qdd, &ext, &lambda, &mut g_ref);
    let (err, at) = relative_error(&g, &g_ref);
    assert!(
        err <= 1e-12,
        "{}: gradient vs analytic: {err:e} at {at}",
        model.name
    );

    if hyperdual {
        let mut h_ref = vec![0.0; nv * nv];
        inverse_dynamics_weighted_hessian_hyperdual(
            model, &mut ws, &q, &qd, &qdd, &ext, &lambda, &mut h_ref,
        );
        let (err, at) = relative_error(&h, &h_ref);
        assert!(
            err <= 1e-10,
            "{}: Hessian vs hyper-dual: {err:e} at ({}, {})",
            model.name,
            at / nv,
            at % nv
        );
    }

    // The gradient against central differences of lambda^T tau: truncation h^2/6
    // |f'''| plus rounding eps |f| / h, with a safety factor.
    let step = 1e-5;
    let mut data = Data::<f64>::new(model);
    let x: Vec<f64> = q.iter().chain(&qd).chain(&qdd).copied().collect();
    let f0 = lambda_tau(model, &mut data, &x, &ext, &lambda);
    let scale = 1.0 + f0.abs() + max_abs(&g) + max_abs(&h);
    let tol = 100.0 * (step * step / 6.0 + f64::EPSILON / step) * scale;
    let mut xp = x.clone();
    for c in 0..nv {
        xp[c] = x[c] + step;
        let fp = lambda_tau(model, &mut data, &xp, &ext, &lambda);
        xp[c] = x[c] - step;
        let fm = lambda_tau(model, &mut data, &xp, &ext, &lambda);
        xp[c] = x[c];
        let fd = (fp - fm) / (2.0 * step);
        assert!(
            (g[c] - fd).abs() <= tol,
            "{}: gradient[{c}] = {} vs central difference {fd} (tolerance {tol:e})",
            model.name,
            g[c]
        );
    }
}

/// The built-in models at their reference size and scaled to two other subjects.
fn subjects() -> Vec<Model> {
    let mut v = fixed_models();
    for name in builtin_names() {
        for scale in [(1.55, 52.0), (1.92, 101.0)] {
            if let Ok(m) = resolve_model(name, Some(scale)) {
                v.push(m);
            }
        }
    }
    v
}

#[test]
fn second_order_hessian_matches_references_on_fixed_models_and_subjects() {
    let mut rng = Rng(29);
    let models = subjects();
    assert!(models
        .iter()
        .any(|m| m.dof() >= 45 && !m.is_fully_actuated()));
    for model in &models {
        for with_forces in [false, true] {
            check(model, &mut rng, with_forces, true);
        }
    }
}

/// A random tree with some joints unactuated (as a floating base's are).
fn with_unactuated(mut model: Model, seed: u64) -> Model {
    let mut rng = Rng(seed ^ 0x5eed);
    for j in &mut model.joints {
        if rng.unit() < 0.3 {
            j.actuated = false;
        }
    }
    model
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 48,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn second_order_hessian_on_random_trees(model in any_tree(24), seed in any::<u64>()) {
        let model = with_unactuated(model, seed);
        let mut rng = Rng(seed);
        check(&model, &mut rng, seed % 3 != 0, model.dof() <= 16);
    }
}
