//! The sparse nonlinear program that a transcription builds and a solver backend solves.
//!
//! ```text
//! minimize    f(x)
//! subject to  g_L <= g(x) <= g_U,   x_L <= x <= x_U
//! ```
//!
//! Structure once, values many times (IPOPT's TNLP): the sparsity patterns of the
//! constraint Jacobian and of the Lagrangian Hessian are fixed when the problem is
//! built; every evaluation writes values into caller-owned slices in that order.
//! Infinite bounds are `f64::INFINITY` / `f64::NEG_INFINITY`.

use thiserror::Error;

/// An evaluation could not produce finite values (e.g. NaN from the dynamics).
#[derive(Debug, Clone, Error, PartialEq)]
#[error("evaluation failed: {0}")]
pub struct EvalError(pub String);

/// Sizes of the problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NlpDims {
    /// Number of variables.
    pub variables: usize,
    /// Number of constraints (rows of g).
    pub constraints: usize,
    /// Structural non-zeros of the constraint Jacobian.
    pub jacobian_nonzeros: usize,
    /// Structural non-zeros of the lower triangle of the Lagrangian Hessian
    /// (0 when the problem offers no exact Hessian).
    pub hessian_nonzeros: usize,
}

/// A sparse NLP with exact first (and optionally second) derivatives.
///
/// Evaluation methods take `&mut self` so that implementations can keep
/// preallocated workspaces; they must not allocate per call on hot paths.
pub trait Nlp {
    fn dims(&self) -> NlpDims;

    /// Variable and constraint bounds; each slice has the length given by `dims`.
    fn bounds(
        &self,
        x_lower: &mut [f64],
        x_upper: &mut [f64],
        g_lower: &mut [f64],
        g_upper: &mut [f64],
    );

    /// The initial guess.
    fn initial_point(&self, x: &mut [f64]);

    /// (row, column) of each Jacobian non-zero, 0-based, in the order values are written.
    fn jacobian_structure(&self) -> &[(usize, usize)];

    /// (row, column) with row >= column of each non-zero of the lower triangle of the
    /// Hessian of the Lagrangian, or `None` when only quasi-Newton Hessians are possible.
    fn hessian_structure(&self) -> Option<&[(usize, usize)]>;

    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError>;
    fn gradient(&mut self, x: &[f64], gradient: &mut [f64]) -> Result<(), EvalError>;
    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError>;
    /// Values of the Jacobian in the order of `jacobian_structure`.
    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> Result<(), EvalError>;
    /// Values of the lower triangle of `objective_factor * Hess f + sum_i lambda_i Hess g_i`,
    /// in the order of `hessian_structure`.
    fn hessian_values(
        &mut self,
        x: &[f64],
        objective_factor: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError>;
}
