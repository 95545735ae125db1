//! Ground contact: a block on a floating base, held up only by the forces at its four
//! lower corners, swings an arm. The predicted forces must obey Newton's second law for
//! the whole body (sum F + m g = m a_COM, the COM's acceleration taken from the motion
//! by finite differences, independently of the equations of motion), the corners must
//! stay where they are, the forces inside their friction pyramids, and the unactuated
//! joints must carry no torque.

mod common;

use motus_model::dynamics::{forward_kinematics, point_position};
use motus_model::{Data, Model};
use motus_ocp::strategy::check::check_at_guess;
use motus_ocp::task::Task;
use motus_ocp::DiscretizationKind::{self, BSpline, CentralDifference, Chebyshev, Hermite};
use motus_ocp::Formulation::{self, DifferentialInclusion, DirectCollocation};
use motus_ocp::{solve_task, transcribe, Outcome};
use motus_solve::{AutoSolver, SolverOptions};

fn task(formulation: Formulation, scheme: DiscretizationKind, intervals: usize) -> Task {
    common::block_swing(formulation, scheme, intervals)
}

fn solve(t: &Task) -> Outcome {
    let (o, _) = solve_task(t, &AutoSolver, &SolverOptions::default(), None, &mut |_| {}).unwrap();
    assert!(o.solution.status.is_success(), "{:?}", o.solution.status);
    o
}

fn com(model: &Model, data: &mut Data<f64>, q: &[f64]) -> [f64; 3] {
    forward_kinematics(model, data, q);
    motus_model::dynamics::center_of_mass(model, data).0
}

/// Newton's second law for the whole body at the interior samples, with the COM's
/// acceleration by central differences of its positions on the sampled motion.
fn assert_newton(t: &Task, o: &Outcome, tolerance: f64) {
    let model = &t.problem.model;
    let tr = &o.trajectory;
    let mass = model.total_mass();
    let g = model.gravity;
    let mut data = Data::<f64>::new(model);
    let coms: Vec<[f64; 3]> = tr.q.iter().map(|q| com(model, &mut data, q)).collect();
    let mut worst: f64 = 0.0;
    for k in 2..tr.time.len() - 2 {
        let h = tr.time[k + 1] - tr.time[k];
        let f = &tr.forces[k];
        for a in 0..3 {
            let acc = (coms[k + 1][a] - 2.0 * coms[k][a] + coms[k - 1][a]) / (h * h);
            let total: f64 = (0..f.len() / 3).map(|p| f[3 * p + a]).sum();
            let residual = total + mass * g[a] - mass * acc;
            worst = worst.max(residual.abs() / (mass * 9.81));
        }
    }
    assert!(
        worst < tolerance,
        "sum F + m g - m a_COM is {worst:.2e} of the body's weight"
    );
}

fn assert_contact_holds(t: &Task, o: &Outcome) {
    let p = &t.problem;
    let model = &p.model;
    let mut data = Data::<f64>::new(model);
    let contact = &p.contacts[0];
    let start: Vec<[f64; 3]> = {
        forward_kinematics(model, &mut data, &p.q0);
        (contact.points.iter())
            .map(|&i| point_position(&data, model.points[i].link, &model.points[i].position).0)
            .collect()
    };
    let tr = &o.trajectory;
    for (q, f) in tr.q.iter().zip(&tr.forces) {
        forward_kinematics(model, &mut data, q);
        for (c, &i) in contact.points.iter().enumerate() {
            let x = point_position(&data, model.points[i].link, &model.points[i].position).0;
            for a in 0..3 {
                // Held at the evaluation points; the samples between them interpolate.
                assert!(
                    (x[a] - start[c][a]).abs() < 2e-3,
                    "{} moved to {x:?}",
                    model.points[i].name
                );
            }
            let (fx, fy, fz) = (f[3 * c], f[3 * c + 1], f[3 * c + 2]);
            assert!(fz >= -1e-6, "the ground pulls: {fz}");
            // The pyramid's faces lie inside the cone of the same coefficient.
            assert!(
                (fx * fx + fy * fy).sqrt() <= contact.friction * fz * (1.0 + 1e-6) + 1e-6,
                "outside the friction cone: ({fx}, {fy}, {fz})"
            );
        }
    }
    // Zero at the evaluation points (constraints of the solved NLP); between them the
    // samples' forces are interpolated linearly and their torques follow the motion.
    let weight = model.total_mass() * 9.81;
    for tau in &tr.tau {
        for (j, joint) in model.joints.iter().enumerate() {
            if !joint.actuated {
                let carried = tau[j].abs() / weight;
                assert!(
                    carried < 1e-2,
                    "unactuated {} carries {}",
                    joint.name,
                    tau[j]
                );
            }
        }
    }
}

#[test]
fn a_block_swinging_its_arm_is_held_up_by_its_contact_forces() {
    for (formulation, scheme) in [
        (DifferentialInclusion, Hermite),
        (DirectCollocation, Hermite),
        (DifferentialInclusion, BSpline),
    ] {
        let t = task(formulation, scheme, 12);
        let o = solve(&t);
        assert_contact_holds(&t, &o);
        assert_newton(&t, &o, 2e-2);
        // Rest to rest, the ground's vertical impulse is the weight's: the mean of
        // sum F_z over the motion is m g (trapezoid rule on the samples).
        let tr = &o.trajectory;
        let weight = t.problem.model.total_mass() * 9.81;
        let up = |k: usize| -> f64 { (0..4).map(|p| tr.forces[k][3 * p + 2]).sum() };
        let impulse: f64 = (1..tr.time.len())
            .map(|k| 0.5 * (up(k) + up(k - 1)) * (tr.time[k] - tr.time[k - 1]))
            .sum();
        let mean = impulse / o.final_time;
        assert!(
            (mean - weight).abs() < 1e-2 * weight,
            "{mean} N up for {weight} N"
        );
    }
}

#[test]
fn contact_derivatives_are_exact() {
    for (formulation, scheme, intervals) in [
        (DifferentialInclusion, CentralDifference, 6),
        (DirectCollocation, Hermite, 4),
        (DifferentialInclusion, Chebyshev, 5),
    ] {
        let t = task(formulation, scheme, intervals);
        let (mut nlp, _) = transcribe(&t).unwrap();
        let check = check_at_guess(&mut nlp).unwrap();
        assert!(
            check.passes,
            "{formulation:?} {scheme:?}\n{}",
            check.summary
        );
    }
}
