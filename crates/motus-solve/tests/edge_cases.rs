//! Degenerate and hostile inputs: the solver must answer, never panic.

use motus_solve::{
    AutoSolver, EvalError, HessianMode, InteriorPoint, Nlp, NlpDims, NlpSolver, PounceSolver,
    SolveStatus, SolverOptions,
};

/// `min sum (x_i - 1)^2` over `n` variables with configurable bounds, start
/// and misbehaviour.
struct Toy {
    n: usize,
    x_l: f64,
    x_u: f64,
    start: f64,
    nan_gradient: bool,
    hess: Vec<(usize, usize)>,
    /// Misreport the Hessian size in `dims`.
    claimed_hessian_nonzeros: Option<usize>,
}

impl Toy {
    fn new(n: usize) -> Self {
        Self {
            n,
            x_l: -10.0,
            x_u: 10.0,
            start: 0.0,
            nan_gradient: false,
            hess: (0..n).map(|i| (i, i)).collect(),
            claimed_hessian_nonzeros: None,
        }
    }
}

impl Nlp for Toy {
    fn dims(&self) -> NlpDims {
        NlpDims {
            variables: self.n,
            constraints: 0,
            jacobian_nonzeros: 0,
            hessian_nonzeros: self.claimed_hessian_nonzeros.unwrap_or(self.hess.len()),
        }
    }
    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64], _g_l: &mut [f64], _g_u: &mut [f64]) {
        x_l.fill(self.x_l);
        x_u.fill(self.x_u);
    }
    fn initial_point(&self, x: &mut [f64]) {
        x.fill(self.start);
    }
    fn jacobian_structure(&self) -> &[(usize, usize)] {
        &[]
    }
    fn hessian_structure(&self) -> Option<&[(usize, usize)]> {
        Some(&self.hess)
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        Ok(x.iter().map(|v| (v - 1.0).powi(2)).sum())
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        for (g, v) in g.iter_mut().zip(x) {
            *g = if self.nan_gradient {
                f64::NAN
            } else {
                2.0 * (v - 1.0)
            };
        }
        Ok(())
    }
    fn constraints(&mut self, _x: &[f64], _g: &mut [f64]) -> Result<(), EvalError> {
        Ok(())
    }
    fn jacobian_values(&mut self, _x: &[f64], _v: &mut [f64]) -> Result<(), EvalError> {
        Ok(())
    }
    fn hessian_values(
        &mut self,
        _x: &[f64],
        of: f64,
        _l: &[f64],
        v: &mut [f64],
    ) -> Result<(), EvalError> {
        v.fill(2.0 * of);
        Ok(())
    }
}

/// Pounce's verdict, checked to be the default solver's and (with the exact
/// Hessian it needs) the compact method's too.
fn solve(nlp: &mut dyn Nlp, options: &SolverOptions) -> motus_solve::Solution {
    let pounce = PounceSolver.solve(nlp, options, &mut |_| {});
    let mut others: Vec<(&str, motus_solve::Solution)> =
        vec![("auto", AutoSolver.solve(nlp, options, &mut |_| {}))];
    if options.hessian.wants_exact() {
        others.push(("ipm", InteriorPoint.solve(nlp, options, &mut |_| {})));
    }
    for (name, other) in others {
        assert_eq!(
            other.status, pounce.status,
            "{name}: {other:?}\npounce: {pounce:?}"
        );
        assert_eq!(other.x.len(), pounce.x.len(), "{name}");
        if pounce.status.is_success() {
            for (a, b) in other.x.iter().zip(&pounce.x) {
                assert!(
                    (a - b).abs() < 1e-6,
                    "{name}: {other:?}\npounce: {pounce:?}"
                );
            }
        }
    }
    pounce
}

#[test]
fn unconstrained_problem_solves_with_every_hessian_mode() {
    for hessian in [HessianMode::Auto, HessianMode::Exact, HessianMode::Lbfgs] {
        let options = SolverOptions {
            hessian,
            ..SolverOptions::default()
        };
        let sol = solve(&mut Toy::new(3), &options);
        assert_eq!(sol.status, SolveStatus::Solved, "{hessian:?}");
        assert!(sol.x.iter().all(|v| (v - 1.0).abs() < 1e-7), "{sol:?}");
        assert!(sol.constraint_multipliers.is_empty());
    }
}

#[test]
fn start_outside_bounds_is_handled() {
    let mut nlp = Toy::new(2);
    nlp.start = 50.0;
    let sol = solve(&mut nlp, &SolverOptions::default());
    assert_eq!(sol.status, SolveStatus::Solved, "{sol:?}");
}

#[test]
fn no_variables_does_not_panic() {
    let sol = solve(&mut Toy::new(0), &SolverOptions::default());
    assert_eq!(sol.status, SolveStatus::Solved);
    assert!(sol.x.is_empty());
    assert_eq!(sol.constraint_violation, 0.0);
}

#[test]
fn crossed_bounds_are_infeasible_without_solving() {
    let mut nlp = Toy::new(2);
    nlp.x_l = 1.0;
    nlp.x_u = 0.0;
    let sol = solve(&mut nlp, &SolverOptions::default());
    assert_eq!(sol.status, SolveStatus::LocallyInfeasible);
    assert_eq!(sol.iterations, 0);
}

#[test]
fn nan_bound_or_start_fails_without_solving() {
    let mut nlp = Toy::new(2);
    nlp.x_u = f64::NAN;
    assert_eq!(
        solve(&mut nlp, &SolverOptions::default()).status,
        SolveStatus::Failed
    );
    let mut nlp = Toy::new(2);
    nlp.start = f64::NAN;
    assert_eq!(
        solve(&mut nlp, &SolverOptions::default()).status,
        SolveStatus::Failed
    );
}

#[test]
fn nan_gradient_is_an_evaluation_error() {
    let mut nlp = Toy::new(2);
    nlp.nan_gradient = true;
    let sol = solve(&mut nlp, &SolverOptions::default());
    assert_eq!(sol.status, SolveStatus::EvaluationError, "{sol:?}");
}

#[test]
fn hessian_size_mismatch_fails_but_lbfgs_ignores_it() {
    let mut nlp = Toy::new(2);
    nlp.claimed_hessian_nonzeros = Some(3);
    let sol = solve(&mut nlp, &SolverOptions::default());
    assert_eq!(sol.status, SolveStatus::Failed);
    let options = SolverOptions {
        hessian: HessianMode::Lbfgs,
        ..SolverOptions::default()
    };
    assert_eq!(solve(&mut nlp, &options).status, SolveStatus::Solved);
}

#[test]
fn upper_triangle_hessian_entries_are_accepted() {
    /// Coupled quadratic `(x0 - x1)^2 + x0^2` with its off-diagonal given
    /// as (0, 1).
    struct Upper;
    impl Nlp for Upper {
        fn dims(&self) -> NlpDims {
            NlpDims {
                variables: 2,
                constraints: 0,
                jacobian_nonzeros: 0,
                hessian_nonzeros: 3,
            }
        }
        fn bounds(&self, l: &mut [f64], u: &mut [f64], _: &mut [f64], _: &mut [f64]) {
            l.fill(f64::NEG_INFINITY);
            u.fill(f64::INFINITY);
        }
        fn initial_point(&self, x: &mut [f64]) {
            x.copy_from_slice(&[3.0, -2.0]);
        }
        fn jacobian_structure(&self) -> &[(usize, usize)] {
            &[]
        }
        fn hessian_structure(&self) -> Option<&[(usize, usize)]> {
            Some(&[(0, 0), (0, 1), (1, 1)])
        }
        fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
            Ok((x[0] - x[1] - 1.0).powi(2) + x[0] * x[0])
        }
        fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
            let d = x[0] - x[1] - 1.0;
            g.copy_from_slice(&[2.0 * d + 2.0 * x[0], -2.0 * d]);
            Ok(())
        }
        fn constraints(&mut self, _: &[f64], _: &mut [f64]) -> Result<(), EvalError> {
            Ok(())
        }
        fn jacobian_values(&mut self, _: &[f64], _: &mut [f64]) -> Result<(), EvalError> {
            Ok(())
        }
        fn hessian_values(
            &mut self,
            _: &[f64],
            of: f64,
            _: &[f64],
            v: &mut [f64],
        ) -> Result<(), EvalError> {
            v.copy_from_slice(&[4.0 * of, -2.0 * of, 2.0 * of]);
            Ok(())
        }
    }
    let sol = solve(&mut Upper, &SolverOptions::default());
    assert_eq!(sol.status, SolveStatus::Solved);
    assert!(
        (sol.x[0]).abs() < 1e-8 && (sol.x[1] + 1.0).abs() < 1e-8,
        "{sol:?}"
    );
    assert!(
        sol.iterations <= 3,
        "exact Newton on a quadratic: {}",
        sol.iterations
    );
}

#[test]
fn huge_iteration_limit_and_time_limit_are_accepted() {
    let options = SolverOptions {
        max_iterations: usize::MAX,
        max_seconds: Some(f64::INFINITY),
        ..SolverOptions::default()
    };
    assert_eq!(
        solve(&mut Toy::new(2), &options).status,
        SolveStatus::Solved
    );
    let options = SolverOptions {
        max_seconds: Some(f64::NAN),
        ..SolverOptions::default()
    };
    assert_eq!(
        solve(&mut Toy::new(2), &options).status,
        SolveStatus::MaxTime
    );
}

#[test]
fn mismatched_warm_start_is_ignored() {
    let options = SolverOptions {
        warm_start: Some(motus_solve::WarmStart {
            constraint_multipliers: vec![1.0; 5],
            bound_multipliers_lower: vec![],
            bound_multipliers_upper: vec![],
        }),
        ..SolverOptions::default()
    };
    assert_eq!(
        solve(&mut Toy::new(2), &options).status,
        SolveStatus::Solved
    );
}

#[test]
fn panicking_nlp_is_contained() {
    /// Panics on the third gradient evaluation.
    struct Panicky(Toy, usize);
    impl Nlp for Panicky {
        fn dims(&self) -> NlpDims {
            self.0.dims()
        }
        fn bounds(&self, a: &mut [f64], b: &mut [f64], c: &mut [f64], d: &mut [f64]) {
            self.0.bounds(a, b, c, d)
        }
        fn initial_point(&self, x: &mut [f64]) {
            x.fill(-5.0)
        }
        fn jacobian_structure(&self) -> &[(usize, usize)] {
            &[]
        }
        fn hessian_structure(&self) -> Option<&[(usize, usize)]> {
            self.0.hessian_structure()
        }
        fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
            self.0.objective(x)
        }
        fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
            self.1 += 1;
            assert!(self.1 < 3, "deliberate panic in the model");
            self.0.gradient(x, g)
        }
        fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
            self.0.constraints(x, g)
        }
        fn jacobian_values(&mut self, x: &[f64], v: &mut [f64]) -> Result<(), EvalError> {
            self.0.jacobian_values(x, v)
        }
        fn hessian_values(
            &mut self,
            x: &[f64],
            of: f64,
            l: &[f64],
            v: &mut [f64],
        ) -> Result<(), EvalError> {
            self.0.hessian_values(x, of, l, v)
        }
    }
    let sol = solve(&mut Panicky(Toy::new(2), 0), &SolverOptions::default());
    assert_eq!(sol.status, SolveStatus::Failed);
    assert_eq!(sol.x.len(), 2);
}
