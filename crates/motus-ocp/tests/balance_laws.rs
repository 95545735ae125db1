//! Newton and Euler for a whole body on the ground, from the written trajectory and the
//! model alone (tests/common/balance.rs): a block held up only by the forces at its four
//! lower corners swings its arm (tests/data/block_swing.toml). At the evaluation points
//! the laws hold to the solver's tolerance; between them the sampled motion is the
//! discretization's interpolation, which central differences do not make consistent
//! with the linearly interpolated forces (docs/whole-body.md says by how much).

mod common;

use common::balance::{newton_euler_residual, solve_and_check};
use common::block_swing;
use motus_ocp::DiscretizationKind::{self, CentralDifference, Hermite};
use motus_ocp::Formulation::{self, DifferentialInclusion, DirectCollocation};

fn check(formulation: Formulation, scheme: DiscretizationKind, intervals: usize) {
    let t = block_swing(formulation, scheme, intervals);
    let (o, r) = solve_and_check(&t);
    let tr = &o.trajectory;
    // Not vacuous: without its ground forces the body would fall (the arm's swing takes
    // a little of the weight).
    let k = tr.time.len() / 2;
    let (newton, _) = newton_euler_residual(
        &t.problem,
        &tr.q[k],
        &tr.qd[k],
        &tr.qdd[k],
        &vec![0.0; tr.forces[k].len()],
    );
    let weight = t.problem.model.total_mass() * 9.81;
    assert!(newton[2] < -0.9 * weight, "{newton:?} for {weight} N");
    r.assert_laws(&format!("{formulation:?} {scheme:?} N = {intervals}"));
}

#[test]
fn newton_and_euler_hold_at_the_evaluation_points_of_differential_inclusion() {
    check(DifferentialInclusion, CentralDifference, 10);
    check(DifferentialInclusion, Hermite, 10);
}

#[test]
fn newton_and_euler_hold_at_the_evaluation_points_of_direct_collocation() {
    check(DirectCollocation, Hermite, 10);
}
