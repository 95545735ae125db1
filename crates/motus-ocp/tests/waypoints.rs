//! `[[waypoints]]`: joint positions imposed at interior times hold in the solution of
//! every collocation scheme, move it away from where it would otherwise go, and the
//! default start passes through them; `final.return_to_initial` ends where it started.

use motus_ocp::solve_task;
use motus_ocp::strategy::guess::default_profile;
use motus_ocp::task::{GuessChoice, MethodOverrides, Task};
use motus_ocp::DiscretizationKind;
use motus_solve::{AutoSolver, SolverOptions};
use std::path::Path;

/// The two-link arm, rest to rest from (0, -2) to (1, -1) rad in 1 s, least effort; with
/// `extra` TOML appended.
fn arm(extra: &str, discretization: DiscretizationKind) -> Task {
    let text = format!(
        "model = \"two_link_arm\"\n[time]\nduration = 1.0\n[initial]\nq = [0.0, -2.0]\n\
         [final]\nqd = [0.0, 0.0]\n{extra}\n[[objective]]\nterm = \"effort\"\n\
         [method]\nformulation = \"di\"\nintervals = 10\n"
    );
    let overrides = MethodOverrides {
        discretization: Some(discretization),
        ..Default::default()
    };
    Task::from_toml(&text, "arm.toml", Path::new("."), &overrides).unwrap()
}

/// The task solved with default settings, which must succeed.
fn solved(t: &Task) -> motus_ocp::Outcome {
    let (o, _) = solve_task(t, &AutoSolver, &SolverOptions::default(), None, &mut |_| {}).unwrap();
    assert!(o.solution.status.is_success(), "{:?}", o.solution.status);
    o
}

/// The elbow at t = 0.5 s of the solution (cubic Hermite between the samples around it).
fn elbow_at_half(t: &Task) -> f64 {
    let o = solved(t);
    let tr = &o.trajectory;
    let k = tr.time.partition_point(|&s| s < 0.5).max(1);
    let (a, b) = (k - 1, k);
    let h = tr.time[b] - tr.time[a];
    let s = (0.5 - tr.time[a]) / h;
    let (s2, s3) = (s * s, s * s * s);
    (2.0 * s3 - 3.0 * s2 + 1.0) * tr.q[a][1]
        + (s3 - 2.0 * s2 + s) * h * tr.qd[a][1]
        + (-2.0 * s3 + 3.0 * s2) * tr.q[b][1]
        + (s3 - s2) * h * tr.qd[b][1]
}

#[test]
fn a_waypoint_holds_at_its_time_with_every_collocation_scheme() {
    let waypoint = "q = [1.0, -1.0]\n[[waypoints]]\ntime = 0.5\njoints = { elbow = -0.4 }";
    for d in DiscretizationKind::ALL {
        let free = elbow_at_half(&arm("q = [1.0, -1.0]", d));
        assert!(
            (free + 0.4).abs() > 0.3,
            "{d:?}: the free motion passes at {free}"
        );
        let held = elbow_at_half(&arm(waypoint, d));
        // Exact at a node (CD, Chebyshev with an even N) or on the scheme's own curve
        // (Hermite, B-spline); the sampled motion between nodes is within 1e-4 rad.
        assert!(
            (held + 0.4).abs() < 1e-4,
            "{d:?}: the elbow passes at {held}"
        );
    }
}

#[test]
fn return_to_initial_ends_in_the_start_posture_and_the_guess_passes_the_waypoint() {
    let t = arm(
        "return_to_initial = true\n[[waypoints]]\ntime = 0.5\njoints = { shoulder = 0.4, elbow = -1.7 }",
        DiscretizationKind::CentralDifference,
    );
    assert_eq!(t.problem.q_final.as_deref(), Some(&[0.0, -2.0][..]));
    let (profile, _) = default_profile(
        &t.problem,
        GuessChoice::Auto,
        &AutoSolver,
        &SolverOptions::default(),
    )
    .unwrap();
    let (mut q, mut dq) = (vec![0.0; 2], vec![0.0; 2]);
    profile.eval(0.5, &mut q, &mut dq);
    assert_eq!(q, vec![0.4, -1.7]);
    assert_eq!(
        dq,
        vec![0.0, 0.0],
        "at rest at the waypoint (minimum jerk pieces)"
    );
    profile.eval(1.0, &mut q, &mut dq);
    assert_eq!(q, vec![0.0, -2.0]);
    let o = solved(&t);
    let last = o.trajectory.q.last().unwrap();
    assert!(
        (last[0]).abs() < 1e-9 && (last[1] + 2.0).abs() < 1e-9,
        "{last:?}"
    );
    let peak = o.trajectory.q.iter().map(|q| q[0]).fold(f64::MIN, f64::max);
    assert!(
        peak > 0.399,
        "the shoulder goes out to the waypoint and back: {peak}"
    );
}
