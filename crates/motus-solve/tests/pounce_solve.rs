//! End-to-end solves through the pounce backend.

mod common;

use approx::assert_abs_diff_eq;
use common::{BoxQuadratic, Failing, Hs071, Infeasible, HS071_F, HS071_X};
use motus_solve::{
    HessianMode, IterationInfo, Nlp, NlpSolver, PounceSolver, Solution, SolveStatus, SolverOptions,
    WarmStart,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

fn solve_with(nlp: &mut dyn Nlp, options: &SolverOptions) -> (Solution, Vec<IterationInfo>) {
    let mut seen = Vec::new();
    let sol = PounceSolver.solve(nlp, options, &mut |info| seen.push(*info));
    (sol, seen)
}

fn assert_hs071_optimum(sol: &Solution) {
    assert_eq!(sol.status, SolveStatus::Solved, "{sol:?}");
    assert_abs_diff_eq!(sol.objective, HS071_F, epsilon = 1e-6);
    for (x, want) in sol.x.iter().zip(HS071_X) {
        assert_abs_diff_eq!(*x, want, epsilon = 1e-6);
    }
    assert!(
        sol.constraint_violation < 1e-7,
        "{}",
        sol.constraint_violation
    );
    assert_eq!(sol.constraint_multipliers.len(), 2);
    assert_eq!(sol.bound_multipliers_lower.len(), 4);
    assert_eq!(sol.bound_multipliers_upper.len(), 4);
    // x0 sits on its lower bound.
    assert!(sol.bound_multipliers_lower[0] > 0.1, "{sol:?}");
    assert!(sol.solve_seconds > 0.0);
}

#[test]
fn hs071_exact_hessian() {
    let (sol, seen) = solve_with(&mut Hs071::new(), &SolverOptions::default());
    assert_hs071_optimum(&sol);
    assert!(
        sol.iterations > 0 && sol.iterations < 50,
        "{}",
        sol.iterations
    );
    // One observer call per iteration, starting at the initial point.
    let iters: Vec<usize> = seen.iter().map(|i| i.iteration).collect();
    assert_eq!(iters, (0..=sol.iterations).collect::<Vec<_>>());
    // The last report is the returned point.
    assert_abs_diff_eq!(
        seen[sol.iterations].objective,
        sol.objective,
        epsilon = 1e-6
    );
    assert!(seen[sol.iterations].primal_infeasibility < 1e-7);
}

#[test]
fn hs071_lbfgs() {
    let options = SolverOptions {
        hessian: HessianMode::Lbfgs,
        ..SolverOptions::default()
    };
    let (sol, _) = solve_with(&mut Hs071::new(), &options);
    assert_hs071_optimum(&sol);
}

#[test]
fn exact_mode_without_hessian_falls_back_to_lbfgs() {
    let (sol, _) = solve_with(&mut Hs071::without_hessian(), &SolverOptions::default());
    assert_hs071_optimum(&sol);
}

#[test]
fn solve_is_bit_reproducible() {
    let (a, _) = solve_with(&mut Hs071::new(), &SolverOptions::default());
    let (b, _) = solve_with(&mut Hs071::new(), &SolverOptions::default());
    let bits = |s: &Solution| s.x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.iterations, b.iterations);
}

#[test]
fn active_bounds_match_analytic_optimum() {
    let (sol, _) = solve_with(&mut BoxQuadratic, &SolverOptions::default());
    assert_eq!(sol.status, SolveStatus::Solved, "{sol:?}");
    let want = [2.0, 0.0, 0.5];
    for (x, w) in sol.x.iter().zip(want) {
        assert_abs_diff_eq!(*x, w, epsilon = 1e-7);
    }
    assert_abs_diff_eq!(sol.objective, 2.25, epsilon = 1e-7);
    assert_abs_diff_eq!(sol.constraint_multipliers[0], 1.0, epsilon = 1e-6);
    assert_abs_diff_eq!(sol.bound_multipliers_upper[0], 1.0, epsilon = 1e-6);
    assert_abs_diff_eq!(sol.bound_multipliers_lower[1], 2.0, epsilon = 1e-6);
    assert_abs_diff_eq!(sol.bound_multipliers_lower[2], 0.0, epsilon = 1e-6);
    // Returned point is inside the declared box (honor_original_bounds).
    assert!(sol.x[0] <= 2.0 && sol.x[1] >= 0.0);
}

#[test]
fn iteration_limit_returns_last_iterate() {
    let options = SolverOptions {
        max_iterations: 3,
        ..SolverOptions::default()
    };
    let (sol, seen) = solve_with(&mut Hs071::new(), &options);
    assert_eq!(sol.status, SolveStatus::MaxIterations);
    assert!(!sol.status.is_success());
    assert_eq!(sol.iterations, 3);
    assert_eq!(seen.last().map(|i| i.iteration), Some(3));
    assert_eq!(sol.x.len(), 4);
    assert_ne!(sol.x, vec![1.0, 5.0, 5.0, 1.0], "the start point came back");
    assert!(sol.constraint_violation.is_finite());
    assert!(sol.objective.is_finite());
}

#[test]
fn stop_flag_raised_by_observer_stops_the_solve() {
    let stop = Arc::new(AtomicBool::new(false));
    let options = SolverOptions {
        stop: Some(Arc::clone(&stop)),
        ..SolverOptions::default()
    };
    let mut seen = Vec::new();
    let sol = PounceSolver.solve(&mut Hs071::new(), &options, &mut |info| {
        seen.push(info.iteration);
        if info.iteration == 2 {
            stop.store(true, Ordering::Relaxed);
        }
    });
    assert_eq!(sol.status, SolveStatus::UserStop);
    assert_eq!(seen, vec![0, 1, 2]);
    assert_eq!(sol.iterations, 2);
    assert_eq!(sol.x.len(), 4);
    assert!(sol.constraint_violation.is_finite());
}

#[test]
fn stop_flag_raised_by_another_thread_stops_the_solve() {
    let stop = Arc::new(AtomicBool::new(false));
    let options = SolverOptions {
        stop: Some(Arc::clone(&stop)),
        ..SolverOptions::default()
    };
    let (request, requests) = std::sync::mpsc::channel::<()>();
    let (ack, acks) = std::sync::mpsc::channel::<()>();
    let handler = std::thread::spawn(move || {
        // Plays the Ctrl-C handler: raises the flag when asked.
        if requests.recv().is_ok() {
            stop.store(true, Ordering::SeqCst);
            let _ = ack.send(());
        }
    });
    let sol = PounceSolver.solve(&mut common::Chain::new(200), &options, &mut |info| {
        if info.iteration == 1 {
            let _ = request.send(());
            let _ = acks.recv();
        }
    });
    handler.join().unwrap();
    assert_eq!(sol.status, SolveStatus::UserStop);
    assert_eq!(sol.iterations, 1);
}

#[test]
fn stop_flag_set_before_solve_stops_at_start() {
    let options = SolverOptions {
        stop: Some(Arc::new(AtomicBool::new(true))),
        ..SolverOptions::default()
    };
    let (sol, seen) = solve_with(&mut Hs071::new(), &options);
    assert_eq!(sol.status, SolveStatus::UserStop);
    assert_eq!(seen.len(), 1);
    assert_eq!(sol.iterations, 0);
}

#[test]
fn zero_time_budget_gives_max_time() {
    let options = SolverOptions {
        max_seconds: Some(0.0),
        ..SolverOptions::default()
    };
    let (sol, _) = solve_with(&mut Hs071::new(), &options);
    assert_eq!(sol.status, SolveStatus::MaxTime, "{sol:?}");
}

#[test]
fn failing_evaluations_end_without_panic() {
    let (sol, _) = solve_with(
        &mut Failing::new(f64::NEG_INFINITY, 0.0),
        &SolverOptions::default(),
    );
    assert!(!sol.status.is_success(), "{sol:?}");
    assert_eq!(sol.status, SolveStatus::EvaluationError, "{sol:?}");
    assert_eq!(sol.x.len(), 1);
    assert!(sol.objective.is_nan());
    assert_eq!(sol.constraint_violation, f64::INFINITY);
}

#[test]
fn evaluation_errors_away_from_optimum_are_backtracked() {
    let mut nlp = Failing::new(1.5, -9.0);
    let (sol, _) = solve_with(&mut nlp, &SolverOptions::default());
    assert!(
        nlp.errors.get() > 0,
        "the test never reached the failing region"
    );
    assert_eq!(sol.status, SolveStatus::Solved, "{sol:?}");
    assert_abs_diff_eq!(sol.x[0], 1.0, epsilon = 1e-7);
}

#[test]
fn contradictory_rows_are_infeasible() {
    let (sol, _) = solve_with(&mut Infeasible { circle: false }, &SolverOptions::default());
    assert_eq!(sol.status, SolveStatus::LocallyInfeasible, "{sol:?}");
    assert!(sol.constraint_violation > 0.1, "{sol:?}");
}

#[test]
fn impossible_circle_is_not_solved() {
    let (sol, _) = solve_with(&mut Infeasible { circle: true }, &SolverOptions::default());
    assert!(!sol.status.is_success(), "{sol:?}");
    assert_eq!(sol.status, SolveStatus::LocallyInfeasible, "{sol:?}");
    assert!(sol.constraint_violation >= 1.0 - 1e-6, "{sol:?}");
}

#[test]
fn warm_start_from_solution_converges_faster() {
    let (cold, _) = solve_with(&mut Hs071::new(), &SolverOptions::default());
    assert_eq!(cold.status, SolveStatus::Solved);

    /// HS071 started at a given point.
    struct From(Hs071, Vec<f64>);
    impl Nlp for From {
        fn dims(&self) -> motus_solve::NlpDims {
            self.0.dims()
        }
        fn bounds(&self, a: &mut [f64], b: &mut [f64], c: &mut [f64], d: &mut [f64]) {
            self.0.bounds(a, b, c, d)
        }
        fn initial_point(&self, x: &mut [f64]) {
            x.copy_from_slice(&self.1)
        }
        fn jacobian_structure(&self) -> &[(usize, usize)] {
            self.0.jacobian_structure()
        }
        fn hessian_structure(&self) -> Option<&[(usize, usize)]> {
            self.0.hessian_structure()
        }
        fn objective(&mut self, x: &[f64]) -> Result<f64, motus_solve::EvalError> {
            self.0.objective(x)
        }
        fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), motus_solve::EvalError> {
            self.0.gradient(x, g)
        }
        fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), motus_solve::EvalError> {
            self.0.constraints(x, g)
        }
        fn jacobian_values(
            &mut self,
            x: &[f64],
            v: &mut [f64],
        ) -> Result<(), motus_solve::EvalError> {
            self.0.jacobian_values(x, v)
        }
        fn hessian_values(
            &mut self,
            x: &[f64],
            of: f64,
            l: &[f64],
            v: &mut [f64],
        ) -> Result<(), motus_solve::EvalError> {
            self.0.hessian_values(x, of, l, v)
        }
    }

    let options = SolverOptions {
        warm_start: Some(WarmStart::from_solution(&cold)),
        ..SolverOptions::default()
    };
    let (warm, _) = solve_with(&mut From(Hs071::new(), cold.x.clone()), &options);
    assert!(warm.status.is_success(), "{warm:?}");
    assert_abs_diff_eq!(warm.objective, HS071_F, epsilon = 1e-6);
    assert!(
        warm.iterations < cold.iterations,
        "warm {} vs cold {}",
        warm.iterations,
        cold.iterations
    );
}

/// An NLP whose Jacobian structure points outside the matrix.
struct BadStructure(Hs071);

impl Nlp for BadStructure {
    fn dims(&self) -> motus_solve::NlpDims {
        self.0.dims()
    }
    fn bounds(&self, a: &mut [f64], b: &mut [f64], c: &mut [f64], d: &mut [f64]) {
        self.0.bounds(a, b, c, d)
    }
    fn initial_point(&self, x: &mut [f64]) {
        self.0.initial_point(x)
    }
    fn jacobian_structure(&self) -> &[(usize, usize)] {
        &[
            (0, 0),
            (0, 1),
            (0, 2),
            (0, 3),
            (1, 0),
            (1, 1),
            (1, 2),
            (7, 3),
        ]
    }
    fn hessian_structure(&self) -> Option<&[(usize, usize)]> {
        self.0.hessian_structure()
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, motus_solve::EvalError> {
        self.0.objective(x)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), motus_solve::EvalError> {
        self.0.gradient(x, g)
    }
    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), motus_solve::EvalError> {
        self.0.constraints(x, g)
    }
    fn jacobian_values(&mut self, x: &[f64], v: &mut [f64]) -> Result<(), motus_solve::EvalError> {
        self.0.jacobian_values(x, v)
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        of: f64,
        l: &[f64],
        v: &mut [f64],
    ) -> Result<(), motus_solve::EvalError> {
        self.0.hessian_values(x, of, l, v)
    }
}

#[test]
fn invalid_structure_fails_without_running() {
    let (sol, seen) = solve_with(&mut BadStructure(Hs071::new()), &SolverOptions::default());
    assert_eq!(sol.status, SolveStatus::Failed);
    assert!(seen.is_empty());
    assert_eq!(sol.x, vec![1.0, 5.0, 5.0, 1.0]);
    assert_eq!(sol.iterations, 0);
}

#[test]
fn invalid_tolerance_fails_without_panic() {
    let options = SolverOptions {
        tolerance: -1.0,
        ..SolverOptions::default()
    };
    let (sol, seen) = solve_with(&mut Hs071::new(), &options);
    assert_eq!(sol.status, SolveStatus::Failed);
    assert!(seen.is_empty());
}

#[test]
fn long_chain_solves_with_both_hessians() {
    for hessian in [HessianMode::Exact, HessianMode::Lbfgs] {
        let options = SolverOptions {
            hessian,
            ..SolverOptions::default()
        };
        let (sol, seen) = solve_with(&mut common::Chain::new(2000), &options);
        assert_eq!(sol.status, SolveStatus::Solved, "{hessian:?}");
        assert_eq!(seen.len(), sol.iterations + 1);
        assert!(sol.constraint_violation <= 1e-8);
        assert_eq!(sol.x[0], 0.0);
    }
}
