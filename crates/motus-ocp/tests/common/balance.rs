//! The laws a solved motion on the ground must obey, computed from the written
//! trajectory and the model alone (forward kinematics, never the NLP's rows or the
//! inverse dynamics it uses): Newton and Euler for the whole body, the contact points
//! held, the forces pushing and inside their friction pyramids, the limits.
//!
//! The whole-body momentum rates come from second-order dual numbers through the
//! forward kinematics: with q(t + e) = q + qd e + qdd e^2 / 2 every link's COM c and
//! rotation R come out with their first and second time derivatives, so
//! dP/dt = sum m_i c_i'' and, about the world origin,
//! dH/dt = sum m_i c_i x c_i'' + I_i alpha_i + omega_i x I_i omega_i with
//! I_i = R I_c R^T, [omega]x = R' R^T and [alpha]x = R'' R^T + R' R'^T.

use motus_model::dynamics::{forward_kinematics, inverse_dynamics, point_position};
use motus_model::{Data, ExternalForce};
use motus_ocp::task::{Problem, Task};
use motus_ocp::{solve_task, Outcome, Samples};
use motus_solve::{AutoSolver, SolverOptions};
use num_dual::Dual2_64;

/// Residuals of Newton (N) and Euler (N m, about the world origin) at one sample:
/// external forces (gravity, contact forces at their points, loads) minus the rate of
/// the whole body's linear and angular momentum.
pub fn newton_euler_residual(
    p: &Problem,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    forces: &[f64],
) -> ([f64; 3], [f64; 3]) {
    let model = &p.model;
    let mut data = Data::<Dual2_64>::new(model);
    let curve: Vec<Dual2_64> = (0..q.len())
        .map(|j| Dual2_64::new(q[j], qd[j], qdd[j]))
        .collect();
    forward_kinematics(model, &mut data, &curve);
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let (mut force, mut moment) = ([0.0; 3], [0.0; 3]);
    let mut push = |at: [f64; 3], f: [f64; 3]| {
        let m = cross(at, f);
        for a in 0..3 {
            force[a] += f[a];
            moment[a] += m[a];
        }
    };
    let (mut dp, mut dh) = ([0.0; 3], [0.0; 3]);
    for (j, link) in model.links.iter().enumerate() {
        let c = point_position(&data, j, &link.com).0;
        let x = c.map(|v| v.re);
        let acc = c.map(|v| v.v2);
        push(x, model.gravity.map(|g| g * link.mass));
        let r = data.world_rotation[j].0;
        let (r0, r1, r2) = (
            r.map(|row| row.map(|v| v.re)),
            r.map(|row| row.map(|v| v.v1)),
            r.map(|row| row.map(|v| v.v2)),
        );
        let product = |a: &[[f64; 3]; 3], b: &[[f64; 3]; 3], transpose_b: bool| {
            let mut out = [[0.0; 3]; 3];
            for i in 0..3 {
                for k in 0..3 {
                    out[i][k] = (0..3)
                        .map(|l| a[i][l] * if transpose_b { b[k][l] } else { b[l][k] })
                        .sum();
                }
            }
            out
        };
        let w = product(&r1, &r0, true);
        let omega = [w[2][1], w[0][2], w[1][0]];
        let (a1, a2) = (product(&r2, &r0, true), product(&r1, &r1, true));
        let alpha = [
            a1[2][1] + a2[2][1],
            a1[0][2] + a2[0][2],
            a1[1][0] + a2[1][0],
        ];
        let inertia = product(&product(&r0, &link.inertia, false), &r0, true);
        let apply = |v: [f64; 3]| -> [f64; 3] {
            [0, 1, 2].map(|i| (0..3).map(|k| inertia[i][k] * v[k]).sum())
        };
        let spin = cross(omega, apply(omega));
        let ia = apply(alpha);
        let orbit = cross(x, acc);
        for a in 0..3 {
            dp[a] += link.mass * acc[a];
            dh[a] += link.mass * orbit[a] + ia[a] + spin[a];
        }
    }
    let mut real = Data::<f64>::new(model);
    forward_kinematics(model, &mut real, q);
    let contact_points: Vec<usize> = p.contacts.iter().flat_map(|c| c.points.clone()).collect();
    for (k, &i) in contact_points.iter().enumerate() {
        let pt = &model.points[i];
        let at = point_position(&real, pt.link, &pt.position).0;
        push(at, [forces[3 * k], forces[3 * k + 1], forces[3 * k + 2]]);
    }
    for load in &p.loads {
        push(point_position(&real, load.link, &load.point).0, load.force);
    }
    (
        [0, 1, 2].map(|a| force[a] - dp[a]),
        [0, 1, 2].map(|a| moment[a] - dh[a]),
    )
}

/// The generalized forces of the unactuated joints at one sample: the model's inverse
/// dynamics with the contact forces as point loads.
pub fn unactuated_forces(
    p: &Problem,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    forces: &[f64],
) -> Vec<f64> {
    let model = &p.model;
    let mut loads = p.loads.clone();
    let contact_points: Vec<usize> = p.contacts.iter().flat_map(|c| c.points.clone()).collect();
    for (k, &i) in contact_points.iter().enumerate() {
        let pt = &model.points[i];
        loads.push(ExternalForce {
            link: pt.link,
            point: pt.position,
            force: [forces[3 * k], forces[3 * k + 1], forces[3 * k + 2]],
        });
    }
    let mut data = Data::<f64>::new(model);
    let tau = inverse_dynamics(model, &mut data, q, qd, qdd, &loads);
    model.unactuated_joints().iter().map(|&j| tau[j]).collect()
}

/// The sample indices of `tr` whose normalized time is one of `points_s`.
pub fn samples_at(tr: &Samples, points_s: &[f64]) -> Vec<usize> {
    let t_final = tr.time[tr.time.len() - 1];
    let found: Vec<usize> = (0..tr.time.len())
        .filter(|&k| {
            points_s
                .iter()
                .any(|&s| (tr.time[k] / t_final - s).abs() < 1e-12)
        })
        .collect();
    assert_eq!(
        found.len(),
        points_s.len(),
        "every evaluation point is a sample of the written trajectory"
    );
    found
}

/// What the laws give on a solved trajectory, relative to the body's weight m g (and
/// m g x 1 m for moments).
#[derive(Debug, Default)]
pub struct BalanceReport {
    /// Worst Newton and Euler residuals at the evaluation points.
    pub newton_at_points: f64,
    pub euler_at_points: f64,
    /// The same between them.
    pub newton_between: f64,
    pub euler_between: f64,
    /// Worst |tau| of an unactuated joint at the evaluation points (N or N m).
    pub unactuated_at_points: f64,
    /// Worst displacement of a contact point while in touch at the evaluation points
    /// (from where it was held first), m.
    pub contact_drift_at_points: f64,
    /// Worst height of a contact point above or below the ground while in touch, m.
    pub contact_height_at_points: f64,
}

impl BalanceReport {
    /// The laws at the evaluation points, as issue 17 asks: Newton and Euler to 1e-6 of
    /// the body's weight (x 1 m), the unactuated joints' forces to 1e-8, the contact
    /// points held on the ground to 1e-6 m. Prints the report (with what happens between
    /// the evaluation points, which docs/whole-body.md quotes).
    pub fn assert_laws(&self, what: &str) {
        eprintln!("{what}: {self:?}");
        for (value, bound, law) in [
            (self.newton_at_points, 1e-6, "sum F + m g - dP/dt"),
            (self.euler_at_points, 1e-6, "sum r x F - dH/dt"),
            (
                self.unactuated_at_points,
                1e-8,
                "an unactuated joint's force",
            ),
            (
                self.contact_drift_at_points,
                1e-6,
                "a contact point's drift",
            ),
            (
                self.contact_height_at_points,
                1e-6,
                "a contact point's height",
            ),
        ] {
            assert!(
                value < bound,
                "{law} is {value:e} (at most {bound:e}), {what}: {self:?}"
            );
        }
    }
}

/// Checks the laws on `tr` (a solved trajectory of `p`), the evaluation points at
/// normalized times `points_s`, and returns what it measured. Asserts, at every
/// evaluation point, that the normal forces push and every force lies in its friction
/// pyramid, and on every sample the joint limits and the actuated joints' torque limits
/// (at the evaluation points the NLP imposes them; between them they hold on the tasks
/// tested, which the solution need not guarantee).
pub fn balance_report(p: &Problem, tr: &Samples, points_s: &[f64]) -> BalanceReport {
    let model = &p.model;
    let weight = model.total_mass() * 9.81;
    let nodes = samples_at(tr, points_s);
    let t_final = tr.time[tr.time.len() - 1];
    let contact_of: Vec<usize> = (p.contacts.iter().enumerate())
        .flat_map(|(c, contact)| contact.points.iter().map(move |_| c))
        .collect();
    let contact_points: Vec<usize> = p.contacts.iter().flat_map(|c| c.points.clone()).collect();
    let mut report = BalanceReport::default();
    let mut held: Vec<Option<[f64; 3]>> = vec![None; contact_points.len()];
    let mut data = Data::<f64>::new(model);
    for k in 0..tr.time.len() {
        let (q, qd, qdd, f) = (&tr.q[k], &tr.qd[k], &tr.qdd[k], &tr.forces[k]);
        // The interior-point solvers relax bounds by 1e-8 (IPOPT's bound_relax_factor).
        let slack = |bound: f64| 1e-8 * bound.abs().max(1.0);
        for (j, joint) in model.joints.iter().enumerate() {
            assert!(
                q[j] >= joint.q_lower - slack(joint.q_lower)
                    && q[j] <= joint.q_upper + slack(joint.q_upper),
                "{} = {} outside its limits at t = {}",
                joint.name,
                q[j],
                tr.time[k]
            );
            let tau = tr.tau[k][j];
            assert!(
                !joint.actuated
                    || (tau >= joint.tau_lower - slack(joint.tau_lower)
                        && tau <= joint.tau_upper + slack(joint.tau_upper)),
                "{} carries {tau} outside its torque limits at t = {}",
                joint.name,
                tr.time[k]
            );
        }
        let (newton, euler) = newton_euler_residual(p, q, qd, qdd, f);
        let norm = |v: [f64; 3]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let (newton, euler) = (norm(newton) / weight, norm(euler) / weight);
        if !nodes.contains(&k) {
            report.newton_between = report.newton_between.max(newton);
            report.euler_between = report.euler_between.max(euler);
            continue;
        }
        report.newton_at_points = report.newton_at_points.max(newton);
        report.euler_at_points = report.euler_at_points.max(euler);
        for tau in unactuated_forces(p, q, qd, qdd, f) {
            report.unactuated_at_points = report.unactuated_at_points.max(tau.abs());
        }
        forward_kinematics(model, &mut data, q);
        let s = tr.time[k] / t_final;
        for (cp, &i) in contact_points.iter().enumerate() {
            let contact = &p.contacts[contact_of[cp]];
            let (fx, fy, fz) = (f[3 * cp], f[3 * cp + 1], f[3 * cp + 2]);
            if !contact.active(s) {
                held[cp] = None;
                assert!(fx == 0.0 && fy == 0.0 && fz == 0.0, "a force out of touch");
                continue;
            }
            let pt = &model.points[i];
            let x = point_position(&data, pt.link, &pt.position).0;
            let first = *held[cp].get_or_insert(x);
            let drift = (0..3)
                .map(|a| (x[a] - first[a]).powi(2))
                .sum::<f64>()
                .sqrt();
            report.contact_drift_at_points = report.contact_drift_at_points.max(drift);
            report.contact_height_at_points =
                (report.contact_height_at_points).max((x[2] - p.ground.height).abs());
            assert!(fz >= -1e-8 * weight, "{} pulls: {fz} N", pt.name);
            let faces = p.ground.faces;
            let mu = contact.friction * (std::f64::consts::PI / faces as f64).cos();
            for face in 0..faces {
                let angle = 2.0 * std::f64::consts::PI * face as f64 / faces as f64;
                let outside = fx * angle.cos() + fy * angle.sin() - mu * fz;
                assert!(
                    outside <= 1e-8 * weight,
                    "{} leaves face {face} of its friction pyramid by {outside} N: ({fx}, {fy}, {fz})",
                    pt.name
                );
            }
        }
    }
    report
}

/// Solves `task` with the default solver (which must succeed) and checks the laws on
/// its trajectory at the final transcription's evaluation points.
pub fn solve_and_check(task: &Task) -> (Outcome, BalanceReport) {
    let (o, nlp) = solve_task(
        task,
        &AutoSolver,
        &SolverOptions::default(),
        None,
        &mut |_| {},
    )
    .unwrap();
    assert!(o.solution.status.is_success(), "{:?}", o.solution.status);
    let points: Vec<f64> = (nlp.discretization.as_ref().unwrap().points.iter())
        .map(|p| p.s)
        .collect();
    let report = balance_report(&task.problem, &o.trajectory, &points);
    (o, report)
}
