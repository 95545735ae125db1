//! The exact derivatives of `motus_model::derivatives` against each other (analytic
//! algorithm, forward-mode AD of the RNEA, hyper-dual numbers) and against central
//! finite differences, on every built-in model, the 7-DOF reference chain and random
//! trees.

mod trees;

use motus_model::derivatives::{
    inverse_dynamics_by_passes, inverse_dynamics_derivatives, inverse_dynamics_derivatives_ad,
    inverse_dynamics_weighted_gradient, inverse_dynamics_weighted_gradient_hessian,
    inverse_dynamics_weighted_hessian, inverse_dynamics_weighted_hessian_hyperdual,
    point_jacobian_ad, point_weighted_hessian, point_weighted_hessian_add, DerivativeWorkspace,
    InverseDynamicsDerivatives, PointPasses,
};
use motus_model::dynamics::{
    forward_kinematics, inverse_dynamics, mass_matrix, point_jacobian, point_position,
};
use motus_model::{Data, ExternalForce, Model};
use proptest::prelude::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use trees::{
    any_tree, fixed_models, max_abs, random_forces, random_state, random_state_and_forces, Rng,
};

/// Counts heap allocations per thread, to check that the derivative functions do not
/// allocate once their workspace exists.
struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|a| a.set(a.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn allocations() -> usize {
    ALLOCATIONS.with(|a| a.get())
}

/// Central-difference step.
const H: f64 = 1e-5;

/// Tolerance of a central difference with step H of a function whose values, first and
/// third derivatives are of size `scale`: truncation h^2/6 |f'''| plus rounding
/// eps |f| / h, with a safety factor of 100.
fn fd_tolerance(scale: f64) -> f64 {
    100.0 * (H * H / 6.0 + f64::EPSILON / H) * (1.0 + scale)
}

fn assert_matrix_close(what: &str, model: &Model, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    let cols = (want.len() as f64).sqrt().round() as usize;
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= tol,
            "{}: {what}[{}, {}]: got {g}, want {w} (error {:e}, tolerance {tol:e})",
            model.name,
            k / cols.max(1),
            k % cols.max(1),
            (g - w).abs()
        );
    }
}

/// d tau / d (q | qd | qdd) by central differences of the RNEA, n x n row-major each.
fn fd_derivatives(
    model: &Model,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    ext: &[ExternalForce],
) -> [Vec<f64>; 3] {
    let n = model.dof();
    let mut data = Data::<f64>::new(model);
    let mut out = [vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n * n]];
    for (which, m) in out.iter_mut().enumerate() {
        for k in 0..n {
            let mut x = [q.to_vec(), qd.to_vec(), qdd.to_vec()];
            x[which][k] += H;
            let plus = inverse_dynamics(model, &mut data, &x[0], &x[1], &x[2], ext).to_vec();
            x[which][k] -= 2.0 * H;
            let minus = inverse_dynamics(model, &mut data, &x[0], &x[1], &x[2], ext).to_vec();
            for i in 0..n {
                m[i * n + k] = (plus[i] - minus[i]) / (2.0 * H);
            }
        }
    }
    out
}

fn scale_of(d: &InverseDynamicsDerivatives) -> f64 {
    [&d.tau, &d.dtau_dq, &d.dtau_dqd, &d.dtau_dqdd]
        .iter()
        .map(|v| max_abs(v))
        .fold(0.0, f64::max)
}

/// All first-derivative checks at one state of one model.
fn check_first_derivatives(model: &Model, rng: &mut Rng, with_forces: bool) {
    let n = model.dof();
    let (q, qd, qdd, ext) = random_state_and_forces(model, rng, with_forces);
    let mut ws = DerivativeWorkspace::new(model);
    let analytic = inverse_dynamics_derivatives(model, &mut ws, &q, &qd, &qdd, &ext).clone();
    let ad = inverse_dynamics_derivatives_ad(model, &mut ws, &q, &qd, &qdd, &ext).clone();
    let scale = scale_of(&ad);
    // The analytic algorithm and AD are both exact: they agree to rounding.
    let exact_tol = 1e-13 * (1.0 + scale) * n as f64;
    let mut data = Data::<f64>::new(model);
    let tau = inverse_dynamics(model, &mut data, &q, &qd, &qdd, &ext).to_vec();
    assert_matrix_close("tau (analytic)", model, &analytic.tau, &tau, exact_tol);
    assert_matrix_close("tau (AD)", model, &ad.tau, &tau, exact_tol);
    assert_matrix_close("dtau/dq", model, &analytic.dtau_dq, &ad.dtau_dq, exact_tol);
    assert_matrix_close(
        "dtau/dqd",
        model,
        &analytic.dtau_dqd,
        &ad.dtau_dqd,
        exact_tol,
    );
    let m = mass_matrix(model, &mut data, &q).to_vec();
    assert_matrix_close("dtau/dqdd = M", model, &analytic.dtau_dqdd, &m, exact_tol);
    // Both against finite differences.
    let fd = fd_derivatives(model, &q, &qd, &qdd, &ext);
    let tol = fd_tolerance(scale);
    assert_matrix_close("dtau/dq vs FD", model, &analytic.dtau_dq, &fd[0], tol);
    assert_matrix_close("dtau/dqd vs FD", model, &analytic.dtau_dqd, &fd[1], tol);
    assert_matrix_close("dtau/dqdd vs FD", model, &analytic.dtau_dqdd, &fd[2], tol);
}

#[test]
fn first_derivatives_match_ad_and_finite_differences_on_fixed_models() {
    let mut rng = Rng(1);
    for model in fixed_models() {
        for s in 0..4 {
            check_first_derivatives(&model, &mut rng, s % 2 == 1);
        }
    }
}

#[test]
fn derivatives_at_rest_without_gravity_are_the_stiffness_only() {
    // At q = qd = qdd = 0 with no gravity the only q-dependence left is K (q - qN):
    // d tau/dq = diag(K) and d tau/dqd = 0 (velocity terms are quadratic in qd).
    for model in fixed_models() {
        let mut model = model;
        model.gravity = [0.0; 3];
        let n = model.dof();
        let z = vec![0.0; n];
        let mut ws = DerivativeWorkspace::new(&model);
        let d = inverse_dynamics_derivatives(&model, &mut ws, &z, &z, &z, &[]);
        for i in 0..n {
            for k in 0..n {
                let want = if i == k {
                    model.joints[i].stiffness
                } else {
                    0.0
                };
                assert!(
                    (d.dtau_dq[i * n + k] - want).abs() < 1e-12,
                    "{}",
                    model.name
                );
                assert!(d.dtau_dqd[i * n + k].abs() < 1e-12, "{}", model.name);
            }
        }
    }
}

#[test]
fn workspace_reuse_leaves_no_state_behind() {
    let mut rng = Rng(2);
    for model in fixed_models() {
        let (q1, qd1, qdd1) = random_state(&model, &mut rng);
        let (q2, qd2, qdd2) = random_state(&model, &mut rng);
        let ext = random_forces(&model, &mut rng);
        let mut ws = DerivativeWorkspace::new(&model);
        let first = inverse_dynamics_derivatives(&model, &mut ws, &q1, &qd1, &qdd1, &ext).clone();
        inverse_dynamics_derivatives(&model, &mut ws, &q2, &qd2, &qdd2, &[]);
        let again = inverse_dynamics_derivatives(&model, &mut ws, &q1, &qd1, &qdd1, &ext);
        assert_eq!(&first, again, "{}", model.name);
        let mut ws2 = DerivativeWorkspace::new(&model);
        let fresh = inverse_dynamics_derivatives(&model, &mut ws2, &q1, &qd1, &qdd1, &ext);
        assert_eq!(&first, fresh, "{}", model.name);
    }
}

/// tau by the derivative passes is the RNEA's (to rounding) at each point, runs the
/// passes again at a new point, and the first derivatives that follow at the same
/// point (reusing those passes) are a fresh workspace's, bit for bit.
#[test]
fn torques_by_passes_match_the_rnea_and_serve_the_derivatives() {
    let mut rng = Rng(13);
    for model in fixed_models() {
        let n = model.dof();
        let ext = random_forces(&model, &mut rng);
        let mut ws = DerivativeWorkspace::new(&model);
        let mut data = Data::<f64>::new(&model);
        let mut previous: Option<Vec<f64>> = None;
        for _ in 0..2 {
            let (q, qd, qdd) = random_state(&model, &mut rng);
            let want = inverse_dynamics(&model, &mut data, &q, &qd, &qdd, &ext).to_vec();
            let got = inverse_dynamics_by_passes(&model, &mut ws, &q, &qd, &qdd, &ext).to_vec();
            let tol = 1e-13 * (1.0 + max_abs(&want)) * n as f64;
            assert_matrix_close("tau by passes", &model, &got, &want, tol);
            assert_ne!(
                previous.as_ref(),
                Some(&got),
                "{}: stale torques",
                model.name
            );
            let after = inverse_dynamics_derivatives(&model, &mut ws, &q, &qd, &qdd, &ext).clone();
            let mut fresh_ws = DerivativeWorkspace::new(&model);
            let fresh = inverse_dynamics_derivatives(&model, &mut fresh_ws, &q, &qd, &qdd, &ext);
            assert_eq!(&after, fresh, "{}", model.name);
            previous = Some(got);
        }
    }
}

/// The f64 passes kept from one call serve the next at the same point only: the
/// Hessian after the first derivatives at the same point, after a call elsewhere,
/// with other external forces, and through kept points swapped in and out are all
/// bit for bit the Hessian of a fresh workspace.
#[test]
fn kept_passes_serve_only_their_own_point() {
    let mut rng = Rng(11);
    for model in fixed_models() {
        let n = model.dof();
        let (q1, qd1, qdd1) = random_state(&model, &mut rng);
        let (q2, qd2, qdd2) = random_state(&model, &mut rng);
        let ext = random_forces(&model, &mut rng);
        let lambda = rng.vec(n, -1.0, 1.0);
        let hessian = |ws: &mut DerivativeWorkspace,
                       q: &[f64],
                       qd: &[f64],
                       qdd: &[f64],
                       e: &[ExternalForce]| {
            let (mut g, mut h) = (vec![0.0; 3 * n], vec![0.0; 9 * n * n]);
            inverse_dynamics_weighted_gradient_hessian(
                &model, ws, q, qd, qdd, e, &lambda, &mut g, &mut h,
            );
            (g, h)
        };
        let bits = |v: &(Vec<f64>, Vec<f64>)| -> Vec<u64> {
            v.0.iter().chain(&v.1).map(|x| x.to_bits()).collect()
        };
        let fresh1 = bits(&hessian(
            &mut DerivativeWorkspace::new(&model),
            &q1,
            &qd1,
            &qdd1,
            &ext,
        ));
        let fresh2 = bits(&hessian(
            &mut DerivativeWorkspace::new(&model),
            &q2,
            &qd2,
            &qdd2,
            &ext,
        ));
        assert_ne!(fresh1, fresh2, "{}", model.name);

        let mut ws = DerivativeWorkspace::new(&model);
        inverse_dynamics_derivatives(&model, &mut ws, &q1, &qd1, &qdd1, &ext);
        assert_eq!(
            bits(&hessian(&mut ws, &q1, &qd1, &qdd1, &ext)),
            fresh1,
            "{}: same point",
            model.name
        );
        assert_eq!(
            bits(&hessian(&mut ws, &q2, &qd2, &qdd2, &ext)),
            fresh2,
            "{}: moved",
            model.name
        );
        // Only qdd differs, then only the external forces.
        let moved = bits(&hessian(&mut ws, &q2, &qd2, &qdd1, &ext));
        assert_eq!(
            moved,
            bits(&hessian(
                &mut DerivativeWorkspace::new(&model),
                &q2,
                &qd2,
                &qdd1,
                &ext
            )),
            "{}",
            model.name
        );
        let unloaded = bits(&hessian(&mut ws, &q2, &qd2, &qdd1, &[]));
        assert_eq!(
            unloaded,
            bits(&hessian(
                &mut DerivativeWorkspace::new(&model),
                &q2,
                &qd2,
                &qdd1,
                &[]
            )),
            "{}",
            model.name
        );

        // Two kept points, each evaluated first-order and swapped out, then their Hessians.
        let mut kept = [
            Box::new(PointPasses::new(&model)),
            Box::new(PointPasses::new(&model)),
        ];
        for (slot, (q, qd, qdd)) in [(&q1, &qd1, &qdd1), (&q2, &qd2, &qdd2)]
            .into_iter()
            .enumerate()
        {
            ws.swap_point(&mut kept[slot]);
            inverse_dynamics_derivatives(&model, &mut ws, q, qd, qdd, &ext);
            ws.swap_point(&mut kept[slot]);
        }
        for (slot, (q, qd, qdd), fresh) in [
            (0, (&q1, &qd1, &qdd1), &fresh1),
            (1, (&q2, &qd2, &qdd2), &fresh2),
        ] {
            ws.swap_point(&mut kept[slot]);
            assert_eq!(
                &bits(&hessian(&mut ws, q, qd, qdd, &ext)),
                fresh,
                "{}: slot {slot}",
                model.name
            );
            ws.swap_point(&mut kept[slot]);
        }
    }
}

#[test]
fn no_allocation_once_the_workspace_exists() {
    let mut rng = Rng(5);
    for model in fixed_models() {
        let n = model.dof();
        let (q, qd, qdd) = random_state(&model, &mut rng);
        let ext = random_forces(&model, &mut rng);
        let lambda = rng.vec(n, -1.0, 1.0);
        let mut g = vec![0.0; 3 * n];
        let mut h = vec![0.0; 9 * n * n];
        let mut jac = vec![0.0; 3 * n];
        let mut ph = vec![0.0; n * n];
        let (link, point) = (n - 1, [0.1, 0.2, 0.3]);
        let mut ws = DerivativeWorkspace::new(&model);
        let mut run = |ws: &mut DerivativeWorkspace| {
            inverse_dynamics_derivatives(&model, ws, &q, &qd, &qdd, &ext);
            inverse_dynamics_derivatives_ad(&model, ws, &q, &qd, &qdd, &ext);
            inverse_dynamics_weighted_gradient(&model, ws, &q, &qd, &qdd, &ext, &lambda, &mut g);
            inverse_dynamics_weighted_hessian(&model, ws, &q, &qd, &qdd, &ext, &lambda, &mut h);
            inverse_dynamics_weighted_gradient_hessian(
                &model, ws, &q, &qd, &qdd, &ext, &lambda, &mut g, &mut h,
            );
            point_jacobian_ad(&model, ws, &q, link, &point, &mut jac);
            point_weighted_hessian(&model, ws, &q, link, &point, &[1.0, -1.0, 0.5], &mut ph);
        };
        let before = allocations();
        run(&mut ws);
        run(&mut ws);
        assert_eq!(allocations(), before, "{}: allocations", model.name);
    }
}

/// lambda^T (dtau/dq | dtau/dqd | dtau/dqdd).
fn contract(d: &InverseDynamicsDerivatives, lambda: &[f64]) -> Vec<f64> {
    let n = d.dof();
    let mut g = vec![0.0; 3 * n];
    for (b, m) in [&d.dtau_dq, &d.dtau_dqd, &d.dtau_dqdd].iter().enumerate() {
        for k in 0..n {
            g[b * n + k] = (0..n).map(|i| lambda[i] * m[i * n + k]).sum();
        }
    }
    g
}

fn weighted_gradient(
    model: &Model,
    ws: &mut DerivativeWorkspace,
    x: &[f64],
    ext: &[ExternalForce],
    lambda: &[f64],
) -> Vec<f64> {
    let n = model.dof();
    let mut g = vec![0.0; 3 * n];
    inverse_dynamics_weighted_gradient(
        model,
        ws,
        &x[..n],
        &x[n..2 * n],
        &x[2 * n..],
        ext,
        lambda,
        &mut g,
    );
    g
}

/// Weighted gradient and Hessian checks at one state of one model.
fn check_second_derivatives(model: &Model, rng: &mut Rng, with_forces: bool, hyperdual: bool) {
    let n = model.dof();
    let nv = 3 * n;
    let (q, qd, qdd, ext) = random_state_and_forces(model, rng, with_forces);
    let lambda = rng.vec(n, -1.0, 1.0);
    let mut ws = DerivativeWorkspace::new(model);
    let x: Vec<f64> = q.iter().chain(&qd).chain(&qdd).copied().collect();

    // The O(n) weighted gradient is lambda^T times the full matrices.
    let d = inverse_dynamics_derivatives(model, &mut ws, &q, &qd, &qdd, &ext).clone();
    let g = weighted_gradient(model, &mut ws, &x, &ext, &lambda);
    let gscale = max_abs(&g);
    assert_matrix_close(
        "weighted gradient",
        model,
        &g,
        &contract(&d, &lambda),
        1e-13 * (1.0 + scale_of(&d)) * n as f64,
    );

    let mut hess = vec![0.0; nv * nv];
    inverse_dynamics_weighted_hessian(model, &mut ws, &q, &qd, &qdd, &ext, &lambda, &mut hess);
    let hscale = max_abs(&hess);
    for r in 0..nv {
        for c in 0..nv {
            assert_eq!(hess[r * nv + c], hess[c * nv + r], "symmetric");
            if r >= n && c >= 2 * n {
                // qd-qdd and qdd-qdd blocks: tau is linear in qdd, M(q) has no qd.
                assert_eq!(hess[r * nv + c], 0.0, "{}: H[{r}, {c}]", model.name);
            }
        }
    }
    // Against central differences of the exact gradient.
    let mut fd = vec![0.0; nv * nv];
    let mut xp = x.clone();
    for c in 0..nv {
        xp[c] = x[c] + H;
        let gp = weighted_gradient(model, &mut ws, &xp, &ext, &lambda);
        xp[c] = x[c] - H;
        let gm = weighted_gradient(model, &mut ws, &xp, &ext, &lambda);
        xp[c] = x[c];
        for r in 0..nv {
            fd[r * nv + c] = (gp[r] - gm[r]) / (2.0 * H);
        }
    }
    let tol = fd_tolerance(gscale.max(hscale));
    assert_matrix_close("Hessian vs FD of the gradient", model, &hess, &fd, tol);

    if hyperdual {
        let mut reference = vec![0.0; nv * nv];
        inverse_dynamics_weighted_hessian_hyperdual(
            model,
            &mut ws,
            &q,
            &qd,
            &qdd,
            &ext,
            &lambda,
            &mut reference,
        );
        assert_matrix_close(
            "Hessian vs hyper-dual",
            model,
            &hess,
            &reference,
            1e-13 * (1.0 + hscale) * n as f64,
        );
    }
}

#[test]
fn weighted_hessian_matches_finite_differences_and_hyper_duals_on_fixed_models() {
    let mut rng = Rng(3);
    for model in fixed_models() {
        for s in 0..2 {
            check_second_derivatives(&model, &mut rng, s == 1, model.dof() <= 30);
        }
    }
}

/// The gradient and Hessian of one `inverse_dynamics_weighted_gradient_hessian` call
/// against the separate O(n) gradient (to rounding) and the hyper-dual reference Hessian.
fn check_gradient_hessian(model: &Model, rng: &mut Rng, with_forces: bool) {
    let n = model.dof();
    let nv = 3 * n;
    let (q, qd, qdd, ext) = random_state_and_forces(model, rng, with_forces);
    let lambda = rng.vec(n, -1.0, 1.0);
    let mut ws = DerivativeWorkspace::new(model);
    let (mut g, mut h) = (vec![0.0; nv], vec![0.0; nv * nv]);
    inverse_dynamics_weighted_gradient_hessian(
        model, &mut ws, &q, &qd, &qdd, &ext, &lambda, &mut g, &mut h,
    );
    let mut g_ref = vec![0.0; nv];
    inverse_dynamics_weighted_gradient(model, &mut ws, &q, &qd, &qdd, &ext, &lambda, &mut g_ref);
    // Two algorithms (second-order recursions, subtree sums of the first derivatives):
    // equal to rounding.
    let gtol = 1e-12 * (1.0 + max_abs(&g_ref));
    assert_matrix_close("gradient-Hessian's gradient", model, &g, &g_ref, gtol);
    let mut h_ref = vec![0.0; nv * nv];
    inverse_dynamics_weighted_hessian_hyperdual(
        model, &mut ws, &q, &qd, &qdd, &ext, &lambda, &mut h_ref,
    );
    let tol = 1e-10 * (1.0 + max_abs(&h_ref));
    assert_matrix_close("gradient-Hessian vs hyper-dual", model, &h, &h_ref, tol);
    // The Hessian-only entry point gives the same matrix.
    let mut h_only = vec![0.0; nv * nv];
    inverse_dynamics_weighted_hessian(model, &mut ws, &q, &qd, &qdd, &ext, &lambda, &mut h_only);
    assert_eq!(h, h_only, "{}: Hessian", model.name);
}

#[test]
fn weighted_gradient_hessian_matches_hyper_duals_on_fixed_models() {
    let mut rng = Rng(11);
    for model in fixed_models() {
        for s in 0..2 {
            check_gradient_hessian(&model, &mut rng, s == 1);
        }
    }
}

#[test]
fn point_jacobian_and_hessians_match_ad_and_finite_differences() {
    let mut rng = Rng(4);
    for model in fixed_models() {
        let n = model.dof();
        let mut ws = DerivativeWorkspace::new(&model);
        let mut data = Data::<f64>::new(&model);
        for _ in 0..3 {
            let (q, _, _) = random_state(&model, &mut rng);
            let mut points: Vec<(usize, [f64; 3])> =
                model.points.iter().map(|p| (p.link, p.position)).collect();
            points.push((rng.below(n), [rng.unit(), rng.unit(), rng.unit()]));
            for (link, p) in points {
                forward_kinematics(&model, &mut data, &q);
                let mut jac = vec![0.0; 3 * n];
                point_jacobian(&model, &data, link, &p, &mut jac);
                let mut jad = vec![0.0; 3 * n];
                point_jacobian_ad(&model, &mut ws, &q, link, &p, &mut jad);
                assert_matrix_close("point Jacobian vs AD", &model, &jac, &jad, 1e-12);
                let w = [
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                ];
                let mut hess = vec![0.0; n * n];
                point_weighted_hessian(&model, &mut ws, &q, link, &p, &w, &mut hess);
                // The closed form against the dual numbers (it adds into its output).
                forward_kinematics(&model, &mut data, &q);
                let mut closed = vec![1.0; n * n];
                point_weighted_hessian_add(&model, &data, link, &p, &w, &mut closed);
                closed.iter_mut().for_each(|v| *v -= 1.0);
                assert_matrix_close(
                    "point Hessian closed form vs AD",
                    &model,
                    &closed,
                    &hess,
                    1e-12,
                );
                // Against central differences of the analytic Jacobian.
                let wj = |q: &[f64], data: &mut Data<f64>| {
                    forward_kinematics(&model, data, q);
                    let mut jac = vec![0.0; 3 * n];
                    point_jacobian(&model, data, link, &p, &mut jac);
                    (0..n)
                        .map(|k| (0..3).map(|r| w[r] * jac[r * n + k]).sum())
                        .collect::<Vec<f64>>()
                };
                let mut fd = vec![0.0; n * n];
                let mut qp = q.clone();
                for c in 0..n {
                    qp[c] = q[c] + H;
                    let gp = wj(&qp, &mut data);
                    qp[c] = q[c] - H;
                    let gm = wj(&qp, &mut data);
                    qp[c] = q[c];
                    for r in 0..n {
                        fd[r * n + c] = (gp[r] - gm[r]) / (2.0 * H);
                    }
                }
                forward_kinematics(&model, &mut data, &q);
                let x = point_position(&data, link, &p).0;
                let scale = max_abs(&x) + max_abs(&jac) + max_abs(&hess);
                assert_matrix_close(
                    "point Hessian vs FD",
                    &model,
                    &hess,
                    &fd,
                    fd_tolerance(scale),
                );
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 32,
        // Failing cases are printed; nothing is written into the source tree.
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn first_derivatives_on_random_trees(model in any_tree(40), seed in any::<u64>()) {
        let mut rng = Rng(seed);
        check_first_derivatives(&model, &mut rng, seed % 2 == 0);
    }

    #[test]
    fn weighted_gradient_hessian_on_random_trees(model in any_tree(16), seed in any::<u64>()) {
        let mut rng = Rng(seed);
        check_gradient_hessian(&model, &mut rng, seed % 2 == 0);
    }

    #[test]
    fn weighted_hessian_on_random_trees(model in any_tree(40), seed in any::<u64>()) {
        let mut rng = Rng(seed);
        let small = model.dof() <= 12;
        check_second_derivatives(&model, &mut rng, seed % 2 == 0, small);
    }
}
