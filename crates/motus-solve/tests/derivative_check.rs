//! The finite-difference derivative checker on correct and broken NLPs.

mod common;

use common::{BoxQuadratic, Hs071};
use motus_solve::{check_derivatives, CheckOptions, Nlp};

const X: [f64; 4] = [1.3, 4.2, 3.7, 1.9];

#[test]
fn correct_hs071_passes() {
    let report = check_derivatives(&mut Hs071::new(), &X, &CheckOptions::default()).unwrap();
    assert_eq!(report.gradient.compared, 4);
    // Dense comparison: every one of the 2 x 4 entries.
    assert_eq!(report.jacobian.compared, 8);
    let hessian = report.hessian.as_ref().expect("HS071 has a Hessian");
    assert_eq!(hessian.compared, 10);
    assert_eq!(report.lambda.len(), 2);
    assert!(report.gradient.max_relative_error() < 1e-7, "{report:?}");
    assert!(report.jacobian.max_relative_error() < 1e-7, "{report:?}");
    assert!(hessian.max_relative_error() < 1e-6, "{report:?}");
    assert!(report.passes(1e-6));
}

#[test]
fn given_lambda_is_used() {
    let options = CheckOptions {
        lambda: Some(vec![3.0, -2.0]),
        ..CheckOptions::default()
    };
    let report = check_derivatives(&mut Hs071::new(), &X, &options).unwrap();
    assert_eq!(report.lambda, vec![3.0, -2.0]);
    assert!(report.passes(1e-6), "{report:?}");
}

#[test]
fn wrong_jacobian_entry_is_located() {
    // Entry 5 is d g1 / d x1 = 2 x1 = 8.4; report it as 8.4 + 0.5.
    let mut nlp = Hs071::with_jacobian_offset(5, 0.5);
    let report = check_derivatives(&mut nlp, &X, &CheckOptions::default()).unwrap();
    let worst = report.jacobian.worst_absolute.expect("entries compared");
    assert_eq!((worst.row, worst.col), (1, 1));
    assert!((worst.absolute_error - 0.5).abs() < 1e-6, "{worst:?}");
    assert!((worst.finite_difference - 8.4).abs() < 1e-6, "{worst:?}");
    assert!((worst.exact - 8.9).abs() < 1e-12, "{worst:?}");
    let rel = report.jacobian.worst_relative.expect("entries compared");
    assert_eq!((rel.row, rel.col), (1, 1));
    assert!(!report.passes(1e-3));
    // The gradient is still right, and so is the rest of the Jacobian
    // (Hessian check uses the Jacobian too, so it is off as well).
    assert!(report.gradient.max_relative_error() < 1e-7);
}

#[test]
fn omitted_structural_nonzero_is_found() {
    let mut nlp = Hs071::omitting_jacobian_entry();
    assert_eq!(nlp.dims().jacobian_nonzeros, 7);
    let report = check_derivatives(&mut nlp, &X, &CheckOptions::default()).unwrap();
    assert_eq!(
        report.jacobian.compared, 8,
        "structural zeros are compared too"
    );
    let worst = report.jacobian.worst_absolute.expect("entries compared");
    assert_eq!((worst.row, worst.col), (1, 3));
    assert_eq!(worst.exact, 0.0);
    assert!(
        (worst.finite_difference - 2.0 * X[3]).abs() < 1e-6,
        "{worst:?}"
    );
    assert!(report.jacobian.max_relative_error() > 0.5);
}

#[test]
fn wrong_hessian_is_located() {
    /// BoxQuadratic with the Hessian of x1 reported as 3 instead of 2.
    struct BadHessian;
    impl Nlp for BadHessian {
        fn dims(&self) -> motus_solve::NlpDims {
            BoxQuadratic.dims()
        }
        fn bounds(&self, a: &mut [f64], b: &mut [f64], c: &mut [f64], d: &mut [f64]) {
            BoxQuadratic.bounds(a, b, c, d)
        }
        fn initial_point(&self, x: &mut [f64]) {
            BoxQuadratic.initial_point(x)
        }
        fn jacobian_structure(&self) -> &[(usize, usize)] {
            &[(0, 0), (0, 2)]
        }
        fn hessian_structure(&self) -> Option<&[(usize, usize)]> {
            Some(&[(0, 0), (1, 1), (2, 2)])
        }
        fn objective(&mut self, x: &[f64]) -> Result<f64, motus_solve::EvalError> {
            BoxQuadratic.objective(x)
        }
        fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), motus_solve::EvalError> {
            BoxQuadratic.gradient(x, g)
        }
        fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), motus_solve::EvalError> {
            BoxQuadratic.constraints(x, g)
        }
        fn jacobian_values(
            &mut self,
            x: &[f64],
            v: &mut [f64],
        ) -> Result<(), motus_solve::EvalError> {
            BoxQuadratic.jacobian_values(x, v)
        }
        fn hessian_values(
            &mut self,
            x: &[f64],
            of: f64,
            l: &[f64],
            v: &mut [f64],
        ) -> Result<(), motus_solve::EvalError> {
            BoxQuadratic.hessian_values(x, of, l, v)?;
            v[1] = 3.0 * of;
            Ok(())
        }
    }
    let report =
        check_derivatives(&mut BadHessian, &[0.3, 0.7, -0.2], &CheckOptions::default()).unwrap();
    assert!(report.gradient.max_relative_error() < 1e-8);
    assert!(report.jacobian.max_relative_error() < 1e-8);
    let h = report.hessian.expect("has Hessian");
    assert_eq!(h.compared, 6);
    let worst = h.worst_absolute.expect("entries compared");
    assert_eq!((worst.row, worst.col), (1, 1));
    assert!((worst.absolute_error - 1.0).abs() < 1e-6, "{worst:?}");
}

#[test]
fn hessian_check_can_be_skipped() {
    let options = CheckOptions {
        hessian: false,
        ..CheckOptions::default()
    };
    let report = check_derivatives(&mut Hs071::new(), &X, &options).unwrap();
    assert!(report.hessian.is_none());
    let report =
        check_derivatives(&mut Hs071::without_hessian(), &X, &CheckOptions::default()).unwrap();
    assert!(report.hessian.is_none());
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let mut nlp = Hs071::new();
    assert!(check_derivatives(&mut nlp, &[1.0, 2.0], &CheckOptions::default()).is_err());
    assert!(check_derivatives(
        &mut nlp,
        &[1.0, f64::NAN, 1.0, 1.0],
        &CheckOptions::default()
    )
    .is_err());
    let zero_step = CheckOptions {
        step: 0.0,
        ..CheckOptions::default()
    };
    assert!(check_derivatives(&mut nlp, &X, &zero_step).is_err());
    let short_lambda = CheckOptions {
        lambda: Some(vec![1.0]),
        ..CheckOptions::default()
    };
    assert!(check_derivatives(&mut nlp, &X, &short_lambda).is_err());
}

#[test]
fn evaluation_error_is_propagated() {
    let mut nlp = common::Failing::new(0.0, 0.0);
    let err = check_derivatives(&mut nlp, &[0.5], &CheckOptions::default()).unwrap_err();
    assert!(err.0.contains("beyond"), "{err}");
}

#[test]
fn two_thousand_variables_check_quickly() {
    let mut nlp = common::Chain::new(2000);
    let x: Vec<f64> = (0..2000).map(|i| (i as f64 * 0.37).sin()).collect();
    let started = std::time::Instant::now();
    let report = check_derivatives(&mut nlp, &x, &CheckOptions::default()).unwrap();
    let elapsed = started.elapsed();
    assert_eq!(report.jacobian.compared, 1999 * 2000);
    assert_eq!(
        report.hessian.as_ref().map(|h| h.compared),
        Some(2000 * 2001 / 2)
    );
    assert!(report.passes(1e-6), "{report:?}");
    assert!(elapsed.as_secs_f64() < 20.0, "{elapsed:?}");
}
