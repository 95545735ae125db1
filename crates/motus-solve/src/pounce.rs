//! [`NlpSolver`] backend on pounce (a pure-Rust port of IPOPT).
//!
//! pounce drives a `'static` TNLP behind `Rc<RefCell<..>>`, while
//! [`NlpSolver::solve`] only borrows the NLP and the observer. The adapter
//! reaches those borrows through lifetime-erased pointers in a slot that
//! `solve` clears before it returns, also on unwind (the crate's only
//! `unsafe`); everything else the adapter needs is copied up front.

use crate::condensed::CondensedKkt;
use crate::frontend::{Multipliers, Snapshot};
use crate::nlp::{EvalError, Nlp};
use crate::solver::{
    IterationInfo, LinearSolver, NlpSolver, Solution, SolveStatus, SolverOptions, WarmStart,
};
use pounce_feral::FeralSolverInterface;
use pounce_rs::pounce_nlp::live_iterate::with_current_user_iterate;
use pounce_rs::{
    ApplicationReturnStatus, BoundsInfo, IndexStyle, IpoptApplication, IpoptCq, IpoptData,
    IterStats, NlpInfo, Solution as TnlpSolution, SparsityRequest, StartingPoint, TNLP,
};
use std::cell::{Cell, RefCell};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr::NonNull;
use std::rc::Rc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// IPOPT's "infinite bound" sentinel; pounce treats anything beyond 1e19 as absent.
const BOUND_INF: f64 = 2e19;

/// The interior-point solver from the `pounce-rs` crate.
///
/// Options set on every solve (beyond those mapped from [`SolverOptions`]):
/// `mu_strategy=adaptive` (fewer iterations on long-horizon optimal control)
/// with `adaptive_mu_globalization=never-monotone-mode` and `obj_max_inc=2` (see
/// `configure`), `nlp_scaling_method=gradient-based`, `honor_original_bounds=no` (the front
/// end moves the returned point into the declared box where that adds no
/// violation), `print_level=0`, and pounce's automatic re-solves
/// (`mu_strategy_fallback`, `dual_divergence_retry`, `solve_quality_audit`)
/// switched off so one call is one run: the observer sees a single monotone
/// iteration sequence and the result is reproducible.
#[derive(Debug, Clone, Copy, Default)]
pub struct PounceSolver;

impl NlpSolver for PounceSolver {
    fn name(&self) -> &'static str {
        "pounce"
    }

    fn solve(
        &self,
        nlp: &mut dyn Nlp,
        options: &SolverOptions,
        observer: &mut dyn FnMut(&IterationInfo),
    ) -> Solution {
        let Some(problem) = Snapshot::read(nlp, options) else {
            return Solution::unevaluated(Vec::new(), 0);
        };
        if let Err(status) = problem.check() {
            return problem.unsolved(nlp, status);
        }
        if problem.n == 0 {
            // pounce refuses a problem without variables.
            return problem.without_variables(nlp, options);
        }
        // No time left of a shared budget, or a stop already asked for: pounce's setup
        // alone factors the KKT system once, which can take seconds, so do not start it.
        if options.max_seconds.is_some_and(|t| t <= 0.0 || t.is_nan()) {
            return problem.unsolved(nlp, SolveStatus::MaxTime);
        }
        if options
            .stop
            .as_ref()
            .is_some_and(|s| s.load(Ordering::Relaxed))
        {
            return problem.unsolved(nlp, SolveStatus::UserStop);
        }
        let mut app = IpoptApplication::new();
        // FERAL's serial factor: on KKT systems of this size the parallel one
        // costs more in thread wake-ups than it saves (docs/performance.md).
        let linear_solver = options.linear_solver;
        app.set_linear_backend_factory(Box::new(move |_| match linear_solver {
            LinearSolver::Auto => Box::new(CondensedKkt::new()),
            LinearSolver::Sparse => Box::new(FeralSolverInterface::serial()),
        }));
        if configure(&mut app, options, &problem).is_err() {
            return problem.unsolved(nlp, SolveStatus::Failed);
        }

        let slot = Rc::new(Cell::new(Some(Borrows::new(nlp, observer))));
        let revoke = Revoke(Rc::clone(&slot));
        let adapter = Rc::new(RefCell::new(Adapter::new(&problem, options, slot)));
        let tnlp: Rc<RefCell<dyn TNLP>> = Rc::clone(&adapter) as Rc<RefCell<dyn TNLP>>;

        let started = Instant::now();
        let outcome = catch_unwind(AssertUnwindSafe(|| app.optimize_tnlp(tnlp)));
        let solve_seconds = started.elapsed().as_secs_f64();

        let iterations = app.statistics().iteration_count;
        drop(app);
        // From here on the adapter can no longer reach `nlp` or `observer`.
        drop(revoke);

        let record = match adapter.try_borrow_mut() {
            Ok(mut a) => std::mem::take(&mut a.record),
            Err(_) => Record::default(),
        };
        let (status, restoration_failed) = match outcome {
            Ok(status) => (
                map_status(status, record.eval_errors > 0),
                status == ApplicationReturnStatus::RestorationFailed,
            ),
            Err(_) => (SolveStatus::Failed, false),
        };
        let iterations = usize::try_from(iterations)
            .ok()
            .filter(|&i| i > 0)
            .unwrap_or(record.last_iteration);
        // After a panic (in pounce or in the NLP) the NLP is not trusted again.
        let nlp = if outcome.is_ok() { Some(nlp) } else { None };
        let mut solution = finish(&problem, nlp, status, record, iterations);
        solution.solve_seconds = solve_seconds;
        // pounce ends an infeasible problem in `RestorationFailed` more often
        // than in `InfeasibleProblemDetected`: the feasibility phase could not
        // reduce the violation any further. Stuck at a point that is not even
        // acceptably feasible, that is the "locally infeasible" situation (and
        // its hint is the right advice); near-feasible it stays `Failed`.
        let acceptable_violation = options
            .acceptable_tolerance
            .max(options.constraint_tolerance);
        if restoration_failed
            && solution.status == SolveStatus::Failed
            && solution.constraint_violation > acceptable_violation
        {
            solution.status = SolveStatus::LocallyInfeasible;
        }
        solution
    }
}

/// Maps pounce's verdict onto ours. Evaluation failures are reported to
/// pounce as NaN, which it backtracks from; only when it gives up on them
/// (`InvalidNumberDetected`, or a breakdown after failed evaluations) is the
/// status [`SolveStatus::EvaluationError`].
fn map_status(status: ApplicationReturnStatus, had_eval_errors: bool) -> SolveStatus {
    use ApplicationReturnStatus as A;
    match status {
        A::SolveSucceeded => SolveStatus::Solved,
        A::SolvedToAcceptableLevel => SolveStatus::SolvedToAcceptableLevel,
        A::MaximumIterationsExceeded => SolveStatus::MaxIterations,
        A::MaximumCpuTimeExceeded | A::MaximumWallTimeExceeded => SolveStatus::MaxTime,
        A::InfeasibleProblemDetected => SolveStatus::LocallyInfeasible,
        A::UserRequestedStop => SolveStatus::UserStop,
        A::DivergingIterates => SolveStatus::DivergingIterates,
        A::InvalidNumberDetected => SolveStatus::EvaluationError,
        A::SearchDirectionBecomesTooSmall
        | A::RestorationFailed
        | A::ErrorInStepComputation
        | A::InternalError
        | A::UnrecoverableException
        | A::NonIpoptExceptionThrown
            if had_eval_errors =>
        {
            SolveStatus::EvaluationError
        }
        // FeasiblePointFound only ends square / feasibility-only runs, which
        // says nothing about optimality of a real objective.
        _ => SolveStatus::Failed,
    }
}

/// Orders of magnitude a line-search trial may raise the barrier objective by.
const OBJ_MAX_INC: f64 = 2.0;

/// Option values rejected by pounce's registry.
struct InvalidOption;

fn configure(
    app: &mut IpoptApplication,
    options: &SolverOptions,
    problem: &Snapshot,
) -> Result<(), InvalidOption> {
    let o = app.options_mut();
    let mut s = |k: &str, v: &str| o.set_string_value(k, v, true, true).map(drop);
    s("mu_strategy", "adaptive").map_err(|_| InvalidOption)?;
    // The adaptive rule's safeguard switches to a fixed barrier when its oracle makes
    // too little progress; on the minimum-time reach that held mu at 0.3 for 16
    // iterations while the barrier of 2700 rows pushed T to its upper bound.
    s("adaptive_mu_globalization", "never-monotone-mode").map_err(|_| InvalidOption)?;
    s("nlp_scaling_method", "gradient-based").map_err(|_| InvalidOption)?;
    // The front end's `finish` moves the point into the bounds where that adds no
    // violation (pounce's own move can violate sensitive rows by 1e-4).
    s("honor_original_bounds", "no").map_err(|_| InvalidOption)?;
    s("mu_strategy_fallback", "no").map_err(|_| InvalidOption)?;
    s("dual_divergence_retry", "no").map_err(|_| InvalidOption)?;
    s("solve_quality_audit", "no").map_err(|_| InvalidOption)?;
    s("sb", "yes").map_err(|_| InvalidOption)?;
    let hessian = if problem.hessian.is_some() {
        "exact"
    } else {
        "limited-memory"
    };
    s("hessian_approximation", hessian).map_err(|_| InvalidOption)?;
    if problem.warm_start.is_some() {
        s("warm_start_init_point", "yes").map_err(|_| InvalidOption)?;
    }

    let o = app.options_mut();
    o.set_integer_value("print_level", 0, true, true)
        .map_err(|_| InvalidOption)?;
    let max_iter = i32::try_from(options.max_iterations).unwrap_or(i32::MAX);
    o.set_integer_value("max_iter", max_iter, true, true)
        .map_err(|_| InvalidOption)?;
    let mut n = |k: &str, v: f64| {
        o.set_numeric_value(k, v, true, true)
            .map(drop)
            .map_err(|_| InvalidOption)
    };
    n("tol", options.tolerance)?;
    // A trial point may raise the barrier objective by at most 10^2 x max(10, |phi|)
    // (IPOPT's default: 10^5 x): the discomfort measure's limit penalties (a 100th
    // power, eq. 13) let a step that lowers the violation raise the objective by
    // orders of magnitude, which then takes tens of iterations to undo.
    n("obj_max_inc", OBJ_MAX_INC)?;
    n("acceptable_tol", options.acceptable_tolerance)?;
    n("constr_viol_tol", options.constraint_tolerance)?;
    // IPOPT's default acceptable violation is 1e-2, far too loose for
    // dynamics defects; an "acceptable" answer must still be consistent.
    n(
        "acceptable_constr_viol_tol",
        options
            .acceptable_tolerance
            .max(options.constraint_tolerance),
    )?;
    if let Some(seconds) = options.max_seconds {
        // pounce requires a positive limit; a non-positive (or NaN) budget
        // means "no time at all", so it stops at the first check.
        let seconds = if seconds > 0.0 {
            seconds.min(1e20)
        } else {
            f64::MIN_POSITIVE
        };
        n("max_wall_time", seconds)?;
    }
    Ok(())
}

/// The result at the last iterate pounce reported (the start when it
/// reported none), its objective and violation measured on the NLP when given.
fn finish(
    problem: &Snapshot,
    nlp: Option<&mut dyn Nlp>,
    status: SolveStatus,
    record: Record,
    iterations: usize,
) -> Solution {
    let (n, m) = (problem.n, problem.m);
    let fit = |v: Vec<f64>, len: usize| if v.len() == len { v } else { vec![0.0; len] };
    let (x, multipliers, reported_objective) = match record.last {
        Some(it) if it.x.len() == n => {
            let multipliers = Multipliers {
                constraints: fit(it.lambda, m),
                lower: fit(it.z_l, n),
                upper: fit(it.z_u, n),
            };
            (it.x, multipliers, it.objective)
        }
        _ => (problem.x0.clone(), Multipliers::zeros(n, m), f64::NAN),
    };
    problem.finish(nlp, status, x, multipliers, iterations, reported_objective)
}

/// Lifetime-erased pointers to the caller's borrows of the NLP and observer.
#[derive(Clone, Copy)]
struct Borrows {
    nlp: NonNull<dyn Nlp>,
    observer: NonNull<dyn FnMut(&IterationInfo)>,
}

impl Borrows {
    fn new<'a>(
        nlp: &'a mut (dyn Nlp + 'a),
        observer: &'a mut (dyn FnMut(&IterationInfo) + 'a),
    ) -> Self {
        let nlp: NonNull<dyn Nlp + 'a> = NonNull::from(nlp);
        let observer: NonNull<dyn FnMut(&IterationInfo) + 'a> = NonNull::from(observer);
        // SAFETY: only the trait-object lifetime bound changes; layout is
        // identical. The pointers are dereferenced solely while `solve` holds
        // the `'a` borrows; see `Adapter::nlp` for the full argument.
        unsafe {
            Self {
                nlp: std::mem::transmute::<NonNull<dyn Nlp + 'a>, NonNull<dyn Nlp>>(nlp),
                observer: std::mem::transmute::<
                    NonNull<dyn FnMut(&IterationInfo) + 'a>,
                    NonNull<dyn FnMut(&IterationInfo)>,
                >(observer),
            }
        }
    }
}

/// Clears the borrow slot when dropped, also on unwind, so no pointer in it
/// outlives `solve`.
struct Revoke(Rc<Cell<Option<Borrows>>>);

impl Drop for Revoke {
    fn drop(&mut self) {
        self.0.set(None);
    }
}

/// A point reported by pounce, with its multipliers.
#[derive(Default)]
struct Iterate {
    x: Vec<f64>,
    lambda: Vec<f64>,
    z_l: Vec<f64>,
    z_u: Vec<f64>,
    objective: f64,
}

/// What the adapter observed during the solve.
#[derive(Default)]
struct Record {
    /// The final iterate from `finalize_solution`, else the last live one.
    last: Option<Iterate>,
    last_iteration: usize,
    eval_errors: usize,
    /// pounce's objective over the problem's at the last live iterate (0: not known).
    objective_scale: f64,
}

/// The TNLP pounce calls back into.
struct Adapter {
    n: usize,
    m: usize,
    x_l: Vec<f64>,
    x_u: Vec<f64>,
    g_l: Vec<f64>,
    g_u: Vec<f64>,
    x0: Vec<f64>,
    jac_rows: Vec<i32>,
    jac_cols: Vec<i32>,
    hess_rows: Vec<i32>,
    hess_cols: Vec<i32>,
    exact_hessian: bool,
    warm_start: Option<WarmStart>,
    stop: Option<Arc<AtomicBool>>,
    slot: Rc<Cell<Option<Borrows>>>,
    record: Record,
}

impl Adapter {
    fn new(p: &Snapshot, options: &SolverOptions, slot: Rc<Cell<Option<Borrows>>>) -> Self {
        let sentinel = |v: &[f64]| -> Vec<f64> {
            v.iter()
                .map(|&b| {
                    if b.is_infinite() {
                        b.signum() * BOUND_INF
                    } else {
                        b
                    }
                })
                .collect()
        };
        // The structures fit in i32 (`Snapshot::check`).
        let hess = p.hessian.as_deref().unwrap_or(&[]);
        Adapter {
            n: p.n,
            m: p.m,
            x_l: sentinel(&p.x_l),
            x_u: sentinel(&p.x_u),
            g_l: sentinel(&p.g_l),
            g_u: sentinel(&p.g_u),
            x0: p.x0.clone(),
            jac_rows: p.jacobian.iter().map(|&(r, _)| r as i32).collect(),
            jac_cols: p.jacobian.iter().map(|&(_, c)| c as i32).collect(),
            // An upper-triangle entry is the same number as its mirror.
            hess_rows: hess.iter().map(|&(r, c)| r.max(c) as i32).collect(),
            hess_cols: hess.iter().map(|&(r, c)| r.min(c) as i32).collect(),
            exact_hessian: p.hessian.is_some(),
            warm_start: p.warm_start.clone(),
            stop: options.stop.clone(),
            slot,
            record: Record::default(),
        }
    }

    /// The caller's NLP, or `None` once `solve` has returned.
    fn nlp(&mut self) -> Option<&mut dyn Nlp> {
        let borrows = self.slot.get()?;
        // SAFETY: `borrows.nlp` comes from the `&mut dyn Nlp` that `solve`
        // holds for its whole body, during which `solve` itself does not touch
        // the NLP. The slot is cleared (by `Revoke`, also on unwind) before
        // that borrow ends, so a live pointer is always valid. pounce calls
        // the TNLP synchronously on this thread (the `Rc<RefCell<..>>` is
        // `!Send`) and through `RefCell::borrow_mut`, so calls never overlap;
        // the returned reference is tied to `&mut self` and dies with the call.
        Some(unsafe { &mut *borrows.nlp.as_ptr() })
    }

    /// The caller's observer, under the same rules as [`Adapter::nlp`].
    fn observer(&mut self) -> Option<&mut dyn FnMut(&IterationInfo)> {
        let borrows = self.slot.get()?;
        // SAFETY: as in `Adapter::nlp`; the observer borrow is disjoint from
        // the NLP borrow, and only one of the two is dereferenced per callback.
        Some(unsafe { &mut *borrows.observer.as_ptr() })
    }

    /// Runs one evaluation, turning `Err` (and a revoked slot) into `false`,
    /// which pounce treats as IPOPT's evaluation error and backtracks from.
    fn eval(&mut self, f: impl FnOnce(&mut dyn Nlp) -> Result<(), EvalError>) -> bool {
        let ok = match self.nlp() {
            Some(nlp) => f(nlp).is_ok(),
            None => false,
        };
        if !ok {
            self.record.eval_errors += 1;
        }
        ok
    }

    fn stop_requested(&self) -> bool {
        self.stop
            .as_ref()
            .is_some_and(|s| s.load(Ordering::Relaxed))
    }
}

fn fill_structure(irow: &mut [i32], jcol: &mut [i32], rows: &[i32], cols: &[i32]) -> bool {
    if irow.len() != rows.len() || jcol.len() != cols.len() {
        return false;
    }
    irow.copy_from_slice(rows);
    jcol.copy_from_slice(cols);
    true
}

impl TNLP for Adapter {
    fn get_nlp_info(&mut self) -> Option<NlpInfo> {
        // Sizes were checked to fit in i32 by `Snapshot::check`.
        Some(NlpInfo {
            n: i32::try_from(self.n).ok()?,
            m: i32::try_from(self.m).ok()?,
            nnz_jac_g: i32::try_from(self.jac_rows.len()).ok()?,
            nnz_h_lag: i32::try_from(self.hess_rows.len()).ok()?,
            index_style: IndexStyle::C,
        })
    }

    fn get_bounds_info(&mut self, b: BoundsInfo<'_>) -> bool {
        if b.x_l.len() != self.n
            || b.x_u.len() != self.n
            || b.g_l.len() != self.m
            || b.g_u.len() != self.m
        {
            return false;
        }
        b.x_l.copy_from_slice(&self.x_l);
        b.x_u.copy_from_slice(&self.x_u);
        b.g_l.copy_from_slice(&self.g_l);
        b.g_u.copy_from_slice(&self.g_u);
        true
    }

    fn get_starting_point(&mut self, sp: StartingPoint<'_>) -> bool {
        if sp.x.len() != self.n {
            return false;
        }
        sp.x.copy_from_slice(&self.x0);
        if sp.init_z || sp.init_lambda {
            let Some(w) = self.warm_start.as_ref() else {
                return false;
            };
            if sp.init_z {
                if sp.z_l.len() != self.n || sp.z_u.len() != self.n {
                    return false;
                }
                sp.z_l.copy_from_slice(&w.bound_multipliers_lower);
                sp.z_u.copy_from_slice(&w.bound_multipliers_upper);
            }
            if sp.init_lambda {
                if sp.lambda.len() != self.m {
                    return false;
                }
                sp.lambda.copy_from_slice(&w.constraint_multipliers);
            }
        }
        true
    }

    fn eval_f(&mut self, x: &[f64], _new_x: bool) -> Option<f64> {
        let mut value = None;
        let ok = self.eval(|nlp| {
            value = Some(nlp.objective(x)?);
            Ok(())
        });
        if ok {
            value
        } else {
            None
        }
    }

    fn eval_grad_f(&mut self, x: &[f64], _new_x: bool, grad_f: &mut [f64]) -> bool {
        self.eval(|nlp| nlp.gradient(x, grad_f))
    }

    fn eval_g(&mut self, x: &[f64], _new_x: bool, g: &mut [f64]) -> bool {
        self.eval(|nlp| nlp.constraints(x, g))
    }

    fn eval_jac_g(&mut self, x: Option<&[f64]>, _new_x: bool, mode: SparsityRequest<'_>) -> bool {
        match mode {
            SparsityRequest::Structure { irow, jcol } => {
                fill_structure(irow, jcol, &self.jac_rows, &self.jac_cols)
            }
            SparsityRequest::Values { values } => match x {
                Some(x) if values.len() == self.jac_rows.len() => {
                    self.eval(|nlp| nlp.jacobian_values(x, values))
                }
                _ => false,
            },
        }
    }

    fn eval_h(
        &mut self,
        x: Option<&[f64]>,
        _new_x: bool,
        obj_factor: f64,
        lambda: Option<&[f64]>,
        _new_lambda: bool,
        mode: SparsityRequest<'_>,
    ) -> bool {
        if !self.exact_hessian {
            return false;
        }
        match mode {
            SparsityRequest::Structure { irow, jcol } => {
                fill_structure(irow, jcol, &self.hess_rows, &self.hess_cols)
            }
            SparsityRequest::Values { values } => match (x, lambda) {
                (Some(x), Some(lambda)) if values.len() == self.hess_rows.len() => {
                    self.eval(|nlp| nlp.hessian_values(x, obj_factor, lambda, values))
                }
                _ => false,
            },
        }
    }

    fn wants_current_iterate(&self) -> bool {
        true
    }

    fn intermediate_callback(&mut self, stats: IterStats, _d: &IpoptData, _q: &IpoptCq) -> bool {
        let iteration = usize::try_from(stats.iter).unwrap_or(0);
        self.record.last_iteration = iteration;
        // Absent during restoration, whose iterate is not the user's problem.
        let live = with_current_user_iterate(|it| Iterate {
            x: it.x.clone(),
            lambda: it.lambda.clone(),
            z_l: it.z_l.clone(),
            z_u: it.z_u.clone(),
            objective: stats.obj_value,
        });
        // pounce reports its scaled objective; the progress lines show the problem's own,
        // as the compact method's do. During restoration (no live iterate) the last
        // known scale factor converts.
        if let Some(it) = &live {
            let f = self.nlp().and_then(|nlp| nlp.objective(&it.x).ok());
            if let Some(f) = f.filter(|f| *f != 0.0 && f.is_finite()) {
                self.record.objective_scale = stats.obj_value / f;
            }
        }
        if let Some(it) = live {
            self.record.last = Some(it);
        }
        let scale = self.record.objective_scale;
        let info = IterationInfo {
            iteration,
            objective: if scale.is_finite() && scale != 0.0 {
                stats.obj_value / scale
            } else {
                stats.obj_value
            },
            primal_infeasibility: stats.inf_pr,
            dual_infeasibility: stats.inf_du,
            mu: stats.mu,
        };
        match self.observer() {
            Some(observer) => observer(&info),
            None => return false,
        }
        !self.stop_requested()
    }

    fn finalize_solution(&mut self, sol: TnlpSolution<'_>, _d: &IpoptData, _q: &IpoptCq) {
        if sol.x.len() == self.n {
            self.record.last = Some(Iterate {
                x: sol.x.to_vec(),
                lambda: sol.lambda.to_vec(),
                z_l: sol.z_l.to_vec(),
                z_u: sol.z_u.to_vec(),
                objective: sol.obj_value,
            });
        }
    }
}
