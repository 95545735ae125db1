//! Physical and algebraic identities of the dynamics (`motus_model::dynamics`) on every
//! built-in model, the 7-DOF reference chain and random kinematic trees:
//!
//! * RNEA(q, qd, qdd) = M(q) qdd + RNEA(q, qd, 0);
//! * forward dynamics inverts inverse dynamics;
//! * M(q) is symmetric positive definite;
//! * the gradient of the potential energy is the gravity torque RNEA(q, 0, 0) (K = 0);
//! * a torque-free simulation (RK4, K = 0) conserves kinetic + potential energy to the
//!   order of the integrator: halving the step shrinks the drift about 16 times;
//! * point Jacobians are the derivatives of point positions;
//! * external forces enter as tau(F) - tau(0) = -J^T F.

mod trees;

use motus_model::dynamics::{
    cholesky_solve, forward_dynamics, forward_kinematics, inverse_dynamics, kinetic_energy,
    mass_matrix, point_jacobian, point_position, potential_energy,
};
use motus_model::{Data, ExternalForce, Model};
use proptest::prelude::*;
use trees::{any_tree, fixed_models, max_abs, random_forces, random_state, without_stiffness, Rng};

/// Central-difference step and the matching tolerance for a function whose value and
/// third derivative are of size `scale` (truncation h^2/6 f''' plus rounding eps f / h,
/// safety factor 100).
const H: f64 = 1e-5;
fn fd_tolerance(scale: f64) -> f64 {
    100.0 * (H * H / 6.0 + f64::EPSILON / H) * (1.0 + scale)
}

fn assert_close(what: &str, model: &Model, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= tol,
            "{}: {what}[{k}]: got {g}, want {w} (error {:e}, tolerance {tol:e})",
            model.name,
            (g - w).abs()
        );
    }
}

fn mat_vec(m: &[f64], x: &[f64]) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|i| (0..n).map(|k| m[i * n + k] * x[k]).sum())
        .collect()
}

/// RNEA(q, qd, qdd) = M(q) qdd + RNEA(q, qd, 0), with external forces and stiffness.
fn check_linear_in_acceleration(model: &Model, rng: &mut Rng) {
    let n = model.dof();
    let (q, qd, qdd) = random_state(model, rng);
    let ext = random_forces(model, rng);
    let mut data = Data::<f64>::new(model);
    let tau = inverse_dynamics(model, &mut data, &q, &qd, &qdd, &ext).to_vec();
    let bias = inverse_dynamics(model, &mut data, &q, &qd, &vec![0.0; n], &ext).to_vec();
    let m = mass_matrix(model, &mut data, &q).to_vec();
    let mq = mat_vec(&m, &qdd);
    let sum: Vec<f64> = mq.iter().zip(&bias).map(|(a, b)| a + b).collect();
    let scale = max_abs(&tau) + max_abs(&bias) + max_abs(&mq);
    assert_close(
        "M qdd + bias",
        model,
        &tau,
        &sum,
        1e-12 * (1.0 + scale) * n as f64,
    );
}

/// forward_dynamics(q, qd, inverse_dynamics(q, qd, qdd)) = qdd.
fn check_forward_inverts_inverse(model: &Model, rng: &mut Rng) {
    let (q, qd, qdd) = random_state(model, rng);
    let ext = random_forces(model, rng);
    let mut data = Data::<f64>::new(model);
    let tau = inverse_dynamics(model, &mut data, &q, &qd, &qdd, &ext).to_vec();
    let back = forward_dynamics(model, &mut data, &q, &qd, &tau, &ext)
        .expect("M is positive definite")
        .to_vec();
    // The error is rounding in tau amplified by the condition number of M.
    let m = mass_matrix(model, &mut data, &q).to_vec();
    let cond = condition_estimate(&m, model.dof());
    let tol = 1e-14 * cond * (1.0 + max_abs(&tau)) * (1.0 + max_abs(&qdd));
    assert_close("forward(inverse(qdd))", model, &back, &qdd, tol.max(1e-12));
}

/// Crude condition number of an SPD matrix: largest diagonal entry over the smallest
/// eigenvalue, bounded below through the Cholesky pivots (a lower bound would do
/// equally: it only sets the tolerance).
fn condition_estimate(m: &[f64], n: usize) -> f64 {
    let mut a = m.to_vec();
    let mut b = vec![0.0; n];
    cholesky_solve(&mut a, n, &mut b).expect("positive definite");
    let pivots: Vec<f64> = (0..n).map(|i| a[i * n + i] * a[i * n + i]).collect();
    let lo = pivots.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = (0..n).map(|i| m[i * n + i]).fold(0.0, f64::max);
    hi / lo
}

/// M(q) symmetric, Cholesky succeeds, x^T M x > 0 and 1/2 qd^T M qd is the kinetic
/// energy computed link by link from the link velocities.
fn check_mass_matrix(model: &Model, rng: &mut Rng) {
    let n = model.dof();
    let (q, qd, _) = random_state(model, rng);
    let mut data = Data::<f64>::new(model);
    let m = mass_matrix(model, &mut data, &q).to_vec();
    for i in 0..n {
        for k in 0..n {
            assert_eq!(m[i * n + k], m[k * n + i], "{}: M symmetric", model.name);
        }
        assert!(m[i * n + i] > 0.0, "{}: M[{i},{i}] > 0", model.name);
    }
    let mut a = m.clone();
    let mut b = vec![1.0; n];
    assert!(
        cholesky_solve(&mut a, n, &mut b).is_ok(),
        "{}: M not positive definite",
        model.name
    );
    for _ in 0..4 {
        let x = rng.vec(n, -1.0, 1.0);
        let xmx: f64 = x.iter().zip(mat_vec(&m, &x)).map(|(a, b)| a * b).sum();
        assert!(xmx > 0.0, "{}: x^T M x = {xmx}", model.name);
    }
    // 1/2 qd^T M qd = sum over links of 1/2 m |v_c|^2 + 1/2 w^T I w, the link velocities
    // from the point Jacobians (independent of the CRBA).
    forward_kinematics(model, &mut data, &q);
    let mut ke_links = 0.0;
    let mut jac = vec![0.0; 6 * n];
    for (j, link) in model.links.iter().enumerate() {
        motus_model::dynamics::spatial_jacobian(model, &data, j, &link.com, &mut jac);
        let vel: Vec<f64> = (0..6)
            .map(|r| (0..n).map(|k| jac[r * n + k] * qd[k]).sum())
            .collect();
        let r = data.world_rotation[j].0;
        // Angular velocity in link axes, w_l = R^T w.
        let wl: Vec<f64> = (0..3)
            .map(|c| (0..3).map(|k| r[k][c] * vel[k]).sum())
            .collect();
        let iw: f64 = (0..3)
            .map(|a| {
                (0..3)
                    .map(|b| wl[a] * link.inertia[a][b] * wl[b])
                    .sum::<f64>()
            })
            .sum();
        let v2: f64 = vel[3..].iter().map(|v| v * v).sum();
        ke_links += 0.5 * link.mass * v2 + 0.5 * iw;
    }
    let ke = kinetic_energy(model, &mut data, &q, &qd);
    assert_close(
        "kinetic energy",
        model,
        &[ke],
        &[ke_links],
        1e-12 * (1.0 + ke),
    );
}

/// dU/dq (central differences) = RNEA(q, 0, 0) for the model without stiffness.
fn check_gravity_is_potential_gradient(model: &Model, rng: &mut Rng) {
    let model = without_stiffness(model);
    let n = model.dof();
    let (q, _, _) = random_state(&model, rng);
    let mut data = Data::<f64>::new(&model);
    let z = vec![0.0; n];
    let gravity = inverse_dynamics(&model, &mut data, &q, &z, &z, &[]).to_vec();
    let mut grad = vec![0.0; n];
    let mut qp = q.clone();
    let mut u_scale: f64 = 0.0;
    for k in 0..n {
        qp[k] = q[k] + H;
        forward_kinematics(&model, &mut data, &qp);
        let up = potential_energy(&model, &data);
        qp[k] = q[k] - H;
        forward_kinematics(&model, &mut data, &qp);
        let um = potential_energy(&model, &data);
        qp[k] = q[k];
        grad[k] = (up - um) / (2.0 * H);
        u_scale = u_scale.max(up.abs()).max(um.abs());
    }
    let tol = fd_tolerance(u_scale + max_abs(&gravity));
    assert_close("dU/dq vs RNEA(q, 0, 0)", &model, &grad, &gravity, tol);
}

/// The translational Jacobian of every model point and of a random point is the
/// central difference of the point position.
fn check_point_jacobians(model: &Model, rng: &mut Rng) {
    let n = model.dof();
    let (q, _, _) = random_state(model, rng);
    let mut data = Data::<f64>::new(model);
    let mut points: Vec<(usize, [f64; 3])> =
        model.points.iter().map(|p| (p.link, p.position)).collect();
    points.push((rng.below(n), [rng.range(-0.3, 0.3), rng.unit(), rng.unit()]));
    for (link, p) in points {
        forward_kinematics(model, &mut data, &q);
        let mut jac = vec![0.0; 3 * n];
        point_jacobian(model, &data, link, &p, &mut jac);
        let x0 = point_position(&data, link, &p).0;
        let mut fd = vec![0.0; 3 * n];
        let mut qp = q.clone();
        for k in 0..n {
            qp[k] = q[k] + H;
            forward_kinematics(model, &mut data, &qp);
            let xp = point_position(&data, link, &p).0;
            qp[k] = q[k] - H;
            forward_kinematics(model, &mut data, &qp);
            let xm = point_position(&data, link, &p).0;
            qp[k] = q[k];
            for r in 0..3 {
                fd[r * n + k] = (xp[r] - xm[r]) / (2.0 * H);
            }
        }
        let tol = fd_tolerance(max_abs(&x0) + max_abs(&jac));
        assert_close("point Jacobian vs FD", model, &jac, &fd, tol);
    }
}

/// tau(with F) - tau(without F) = -sum_k J_k^T F_k, J_k the Jacobian of the point of
/// application.
fn check_external_forces(model: &Model, rng: &mut Rng) {
    let n = model.dof();
    let (q, qd, qdd) = random_state(model, rng);
    let ext: Vec<ExternalForce> = random_forces(model, rng);
    let mut data = Data::<f64>::new(model);
    let with = inverse_dynamics(model, &mut data, &q, &qd, &qdd, &ext).to_vec();
    let without = inverse_dynamics(model, &mut data, &q, &qd, &qdd, &[]).to_vec();
    forward_kinematics(model, &mut data, &q);
    let mut want = vec![0.0; n];
    let mut jac = vec![0.0; 3 * n];
    for e in &ext {
        point_jacobian(model, &data, e.link, &e.point, &mut jac);
        for (k, w) in want.iter_mut().enumerate() {
            *w -= (0..3).map(|r| jac[r * n + k] * e.force[r]).sum::<f64>();
        }
    }
    let diff: Vec<f64> = with.iter().zip(&without).map(|(a, b)| a - b).collect();
    let scale = max_abs(&with) + max_abs(&without);
    assert_close(
        "tau(F) - tau(0)",
        model,
        &diff,
        &want,
        1e-12 * (1.0 + scale) * n as f64,
    );
    // And a force through the origin of the world with no moment arm on a link that
    // does not move would give zero: check instead that a zero force changes nothing.
    let zero = [ExternalForce {
        link: ext[0].link,
        point: ext[0].point,
        force: [0.0; 3],
    }];
    let same = inverse_dynamics(model, &mut data, &q, &qd, &qdd, &zero).to_vec();
    assert_eq!(same, without, "{}: zero force", model.name);
}

fn check_all(model: &Model, rng: &mut Rng) {
    check_linear_in_acceleration(model, rng);
    check_forward_inverts_inverse(model, rng);
    check_mass_matrix(model, rng);
    check_gravity_is_potential_gradient(model, rng);
    check_point_jacobians(model, rng);
    check_external_forces(model, rng);
}

#[test]
fn identities_hold_on_builtin_models_and_the_reference_chain() {
    let mut rng = Rng(10);
    for model in fixed_models() {
        for _ in 0..5 {
            check_all(&model, &mut rng);
        }
    }
}

// ---------------------------------------------------------------------------------
// Energy conservation.
// ---------------------------------------------------------------------------------

/// Total energy T + U.
fn energy(model: &Model, data: &mut Data<f64>, q: &[f64], qd: &[f64]) -> f64 {
    let t = kinetic_energy(model, data, q, qd);
    forward_kinematics(model, data, q);
    t + potential_energy(model, data)
}

/// Torque-free RK4 simulation for `duration` seconds with step `h`; returns the largest
/// deviation of T + U from its initial value.
fn energy_drift(model: &Model, q0: &[f64], qd0: &[f64], h: f64, duration: f64) -> f64 {
    let n = model.dof();
    let mut data = Data::<f64>::new(model);
    let tau = vec![0.0; n];
    // A step too large for the motion can blow up to a non-finite state: that counts
    // as an infinite drift.
    let mut acc = |q: &[f64], qd: &[f64]| -> Option<Vec<f64>> {
        forward_dynamics(model, &mut data, q, qd, &tau, &[])
            .ok()
            .map(|a| a.to_vec())
    };
    let axpy = |x: &[f64], a: f64, y: &[f64]| -> Vec<f64> {
        x.iter().zip(y).map(|(x, y)| x + a * y).collect()
    };
    let (mut q, mut qd) = (q0.to_vec(), qd0.to_vec());
    let mut e_data = Data::<f64>::new(model);
    let e0 = energy(model, &mut e_data, &q, &qd);
    let mut drift: f64 = 0.0;
    let steps = (duration / h).round() as usize;
    for _ in 0..steps {
        let k1q = qd.clone();
        let Some(k1v) = acc(&q, &qd) else {
            return f64::INFINITY;
        };
        let (q2, v2) = (axpy(&q, 0.5 * h, &k1q), axpy(&qd, 0.5 * h, &k1v));
        let Some(k2v) = acc(&q2, &v2) else {
            return f64::INFINITY;
        };
        let (q3, v3) = (axpy(&q, 0.5 * h, &v2), axpy(&qd, 0.5 * h, &k2v));
        let Some(k3v) = acc(&q3, &v3) else {
            return f64::INFINITY;
        };
        let (q4, v4) = (axpy(&q, h, &v3), axpy(&qd, h, &k3v));
        let Some(k4v) = acc(&q4, &v4) else {
            return f64::INFINITY;
        };
        for i in 0..n {
            q[i] += h / 6.0 * (k1q[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            qd[i] += h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
        }
        let e = energy(model, &mut e_data, &q, &qd);
        if !e.is_finite() {
            return f64::INFINITY;
        }
        drift = drift.max((e - e0).abs());
    }
    drift
}

/// Checks energy conservation of a torque-free RK4 simulation (K = 0) from a random
/// state with joint speeds up to `speed`, and its order: the step is halved from
/// 1/64 s until the relative drift is below 1e-6; from there, on halving the step
/// further (at most four times), the drift must shrink by a factor between 12 and 20
/// (2^4 = 16 for a fourth-order method; the first halvings may still be
/// pre-asymptotic). Returns that factor, or `None` when the drift reaches rounding
/// level first (motions RK4 integrates exactly: one prismatic joint, a rotation about
/// the vertical, ...), which leaves no order to measure.
fn check_energy_conservation(
    model: &Model,
    rng: &mut Rng,
    speed: f64,
    duration: f64,
) -> Option<f64> {
    let model = without_stiffness(model);
    let n = model.dof();
    let (q, _, _) = random_state(&model, rng);
    let qd = rng.vec(n, -speed, speed);
    let mut data = Data::<f64>::new(&model);
    // Energy scale: kinetic energy plus the potential energy of lifting the whole
    // mass by 1 m.
    let g = model.gravity;
    let gnorm = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    let scale = kinetic_energy(&model, &mut data, &q, &qd) + model.total_mass() * gnorm;
    // Rounding alone leaves a drift of about 1e-15 * scale.
    let floor = 1e-13 * scale;
    let mut h = 1.0 / 64.0;
    let mut d1 = energy_drift(&model, &q, &qd, h, duration);
    while d1 > 1e-6 * scale {
        h /= 2.0;
        assert!(h > 1e-4, "{}: energy drift {d1:e} at step {h}", model.name);
        d1 = energy_drift(&model, &q, &qd, h, duration);
    }
    let mut drifts = vec![(h, d1)];
    for _ in 0..4 {
        if d1 <= floor {
            return None;
        }
        h /= 2.0;
        let d2 = energy_drift(&model, &q, &qd, h, duration);
        drifts.push((h, d2));
        let ratio = d1 / d2;
        if (12.0..=20.0).contains(&ratio) {
            return Some(ratio);
        }
        d1 = d2;
    }
    panic!(
        "{}: the energy drift does not shrink ~16x per halved step: (step, drift) {drifts:?}",
        model.name
    );
}

#[test]
fn torque_free_motion_conserves_energy_to_fourth_order() {
    let mut rng = Rng(20);
    for model in fixed_models() {
        // The light, gravity-free two-link arm needs fast motion to leave rounding. A
        // torque-free motion ignores the joint limits, which keep the middle DOF of every
        // 3-DOF group away from gimbal lock; the whole-body models (a floating pelvis and
        // 11 such groups) move slowly enough not to reach one within the 0.5 s.
        let speed = if model.dof() <= 2 {
            10.0
        } else if model.name.starts_with("whole_body") {
            0.5
        } else {
            2.0
        };
        for _ in 0..2 {
            let ratio = check_energy_conservation(&model, &mut rng, speed, 0.5);
            if model.dof() > 1 {
                assert!(ratio.is_some(), "{}: no measurable drift", model.name);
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
    fn identities_hold_on_random_trees(model in any_tree(40), seed in any::<u64>()) {
        let mut rng = Rng(seed);
        check_all(&model, &mut rng);
    }

    #[test]
    fn energy_is_conserved_on_random_trees(model in any_tree(40), seed in any::<u64>()) {
        let mut rng = Rng(seed);
        check_energy_conservation(&model, &mut rng, 2.0, 0.25);
    }
}
