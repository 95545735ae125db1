//! [`AutoSolver`]: the compact interior-point method where it fits, pounce
//! everywhere else and whenever the compact method gives up.

use crate::ipm::InteriorPoint;
use crate::nlp::Nlp;
use crate::pounce::PounceSolver;
use crate::solver::{IterationInfo, NlpSolver, Solution, SolveStatus, SolverOptions};

/// Largest KKT factorization (multiply-adds) given to [`InteriorPoint`]:
/// its LDL^T has no dense kernels, so on denser systems pounce's factors win.
pub const COMPACT_FLOP_LIMIT: f64 = 5e6;

/// Iterations the compact method may take before pounce takes over: the
/// problems it is for converge in tens.
pub const COMPACT_ITERATION_LIMIT: usize = 200;

/// Tries [`InteriorPoint`] on problems with an exact Hessian whose KKT factor
/// costs at most [`COMPACT_FLOP_LIMIT`], and [`PounceSolver`] on the rest.
///
/// When the compact method does not converge to the full tolerance (its line
/// search has no feasibility restoration, its factor does not pivot, and it
/// stops after [`COMPACT_ITERATION_LIMIT`] iterations), pounce solves the
/// problem again from the NLP's own start. The observer then
/// sees pounce's iterations numbered on from the compact method's, and the
/// solution counts the iterations and seconds of both runs.
#[derive(Debug, Clone, Copy, Default)]
pub struct AutoSolver;

impl NlpSolver for AutoSolver {
    fn name(&self) -> &'static str {
        "auto"
    }

    fn solve(
        &self,
        nlp: &mut dyn Nlp,
        options: &SolverOptions,
        observer: &mut dyn FnMut(&IterationInfo),
    ) -> Solution {
        if !options.hessian.wants_exact() {
            return PounceSolver.solve(nlp, options, observer);
        }
        let mut compact_options = options.clone();
        compact_options.max_iterations = options.max_iterations.min(COMPACT_ITERATION_LIMIT);
        let mut reported = 0;
        let mut counted = |info: &IterationInfo| {
            reported += 1;
            observer(info);
        };
        let first =
            InteriorPoint.solve_within(nlp, &compact_options, &mut counted, COMPACT_FLOP_LIMIT);
        let Some(first) = first else {
            // Too dense for the compact factor: pounce alone.
            return PounceSolver.solve(nlp, options, observer);
        };
        let final_verdict = match first.status {
            SolveStatus::Solved => true,
            SolveStatus::UserStop | SolveStatus::MaxTime => true,
            SolveStatus::MaxIterations => options.max_iterations <= COMPACT_ITERATION_LIMIT,
            _ => false,
        };
        if final_verdict {
            return first;
        }
        let mut rest = options.clone();
        if let Some(limit) = options.max_seconds {
            rest.max_seconds = Some(limit - first.solve_seconds);
        }
        rest.max_iterations = options.max_iterations.saturating_sub(first.iterations);
        // Numbered on from the compact method's last report.
        let offset = reported;
        let mut shifted = |info: &IterationInfo| {
            let mut info = *info;
            info.iteration += offset;
            observer(&info);
        };
        let mut second = PounceSolver.solve(nlp, &rest, &mut shifted);
        second.iterations += offset;
        second.solve_seconds += first.solve_seconds;
        second
    }
}
