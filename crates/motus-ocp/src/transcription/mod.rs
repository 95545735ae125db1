//! Transcription of a [`Problem`] into one sparse NLP (Table 1 of Wang et al. 2005).
//!
//! Variables, in this order: T (when free), the discretization's state variables
//! (direct collocation and differential inclusion), the torques at the evaluation points
//! (direct collocation) or at the grid points (state variable elimination).
//!
//! Constraints: the rows of the nonlinear blocks (equations of motion or torque limits
//! at every evaluation point, end-effector targets and bounds), then linear rows
//! (boundary conditions that are not a single variable, path bounds on q where q is a
//! combination of variables, velocity and acceleration limits, Hermite continuity).
//! A condition on a quantity that *is* one variable becomes a bound on that variable,
//! which is why central differences give Table 4's counts exactly.
//!
//! Building is pure ([`build`], [`start`]): it lays out variables, rows and sparsity
//! patterns and takes the starting motion it is given. Evaluation is one loop over the
//! blocks ([`Transcription::sweep`]): gather each block's variables, let the block
//! evaluate itself ([`crate::blocks::Block`]), scatter its outputs.

pub mod accuracy;
mod build;
mod contacts;
pub use build::ContactForces;
mod reconstruct;
pub mod sites;
mod start;

use crate::blocks::{Block, Workspace};
use crate::costs::Costs;
use crate::discretization::{Discretization, DiscretizationKind};
use crate::task::{Formulation, Method, Problem};
use crate::trajectory::Start;
use motus_solve::HessianMode;
use motus_solve::{EvalError, Nlp, NlpDims, WarmStart};
use sites::{transfer, Site};
use std::collections::HashMap;
use std::sync::Arc;

/// Why a problem cannot be transcribed with the chosen method.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TranscriptionError {
    #[error("{0}")]
    Discretization(#[from] crate::discretization::DiscretizationError),
    #[error("{0}")]
    Unsupported(String),
    /// The starting trajectory cannot start this transcription.
    #[error("warm start: {0}")]
    Start(String),
}

/// A block and where it sits in the NLP.
#[derive(Debug)]
struct Slot {
    block: Box<dyn Block>,
    /// Global index of each local variable.
    vars: Vec<usize>,
    /// Global constraint row of each output; the objective output (if any) is last.
    rows: Vec<usize>,
    /// Positions in the Jacobian values of (output row r, local var m), row-major.
    jac_pos: Vec<usize>,
    /// Positions in the Hessian values of the packed local lower triangle.
    hess_pos: Vec<usize>,
}

/// value = sum c x + t_coef T^t_power, a row linear in x.
#[derive(Debug, Clone)]
struct LinearRow {
    row: usize,
    terms: Vec<(usize, f64)>,
    t_coef: f64,
    t_power: i32,
    jac_pos: Vec<usize>,
    t_jac_pos: Option<usize>,
    t_hess_pos: Option<usize>,
}

/// Where the variables are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout {
    pub time: Option<usize>,
    pub state_offset: usize,
    pub state_count: usize,
    pub tau_offset: usize,
    pub tau_count: usize,
    /// Ground reaction forces, 3 per contact point in contact per evaluation point.
    pub force_offset: usize,
    pub force_count: usize,
}

/// Relative distance from a bound within which [`Transcription::state_constraint_active`]
/// counts it active: well above the solver's bound relaxation and constraint tolerance
/// (1e-8), well below the margins of bounds a solution does not touch.
const ACTIVE_TOLERANCE: f64 = 1e-6;

/// What one sweep over the blocks evaluates.
#[derive(Clone, Copy)]
enum Sweep<'a> {
    /// Values (f and g) into the values cache.
    Values,
    /// Values, objective gradient and Jacobian into the first-order cache.
    FirstOrder,
    /// The Hessian of the Lagrangian into the caller's values.
    Hessian {
        objective_factor: f64,
        lambda: &'a [f64],
    },
}

/// A block's local variables, outputs, Jacobian, weights and Hessian, as the sweep
/// gathers and scatters them.
#[derive(Default)]
struct Local {
    x: Vec<f64>,
    values: Vec<f64>,
    jac: Vec<f64>,
    weights: Vec<f64>,
    hess: Vec<f64>,
}

/// The transcribed problem, an [`Nlp`].
pub struct Transcription {
    pub problem: Arc<Problem>,
    pub method: Method,
    pub formulation: Formulation,
    /// The discretization (for state variable elimination: none).
    pub discretization: Option<Discretization>,
    pub layout: Layout,
    /// The task's integral costs, in its order.
    pub costs: Arc<Costs>,
    /// Where the ground reaction forces are.
    pub contact_forces: build::ContactForces,
    n_vars: usize,
    n_cons: usize,
    x_lower: Vec<f64>,
    x_upper: Vec<f64>,
    g_lower: Vec<f64>,
    g_upper: Vec<f64>,
    x0: Vec<f64>,
    /// What each variable and row stands for (multiplier transfer between meshes).
    var_sites: Vec<Site>,
    row_sites: Vec<Site>,
    blocks: Vec<Slot>,
    linear: Vec<LinearRow>,
    /// Linear objective terms (global var, coefficient): the time term.
    objective_linear: Vec<(usize, f64)>,
    objective_constant: f64,
    jac_structure: Vec<(usize, usize)>,
    hess_structure: Option<Vec<(usize, usize)>>,
    work: Workspace,
    local: Local,
    // First-order cache: x, objective gradient, Jacobian values.
    cache_x: Vec<f64>,
    cache_valid: bool,
    cache_grad: Vec<f64>,
    cache_jac: Vec<f64>,
    cache_g: Vec<f64>,
    cache_f: f64,
    // Values cache: f and g at values_x, so that a trial point's objective and
    // constraints (asked for one after the other) cost one evaluation.
    values_x: Vec<f64>,
    values_valid: bool,
    values_g: Vec<f64>,
    values_f: f64,
}

impl Transcription {
    /// Lays out the NLP of `problem` transcribed by `method`, with an exact Hessian as
    /// `hessian` asks (`Auto`: where every block's is cheap), and starts it at `start`;
    /// solves nothing.
    pub fn new(
        problem: Problem,
        method: Method,
        hessian: HessianMode,
        start: Start,
    ) -> Result<Self, TranscriptionError> {
        let problem = Arc::new(problem);
        let laid = build::lay_out(&problem, &method)?;
        let x0 = start::initial_point(
            &problem,
            &laid.layout,
            laid.discretization.as_ref(),
            &laid.contact_forces,
            method.intervals(),
            start,
            (&laid.x_lower, &laid.x_upper),
        )?;
        let (n_vars, n_cons) = (laid.x_lower.len(), laid.g_lower.len());
        let mut t = Transcription {
            method,
            formulation: method.formulation(),
            discretization: laid.discretization,
            layout: laid.layout,
            costs: laid.costs,
            contact_forces: laid.contact_forces,
            n_vars,
            n_cons,
            x_lower: laid.x_lower,
            x_upper: laid.x_upper,
            g_lower: laid.g_lower,
            g_upper: laid.g_upper,
            x0,
            var_sites: laid.var_sites,
            row_sites: laid.row_sites,
            blocks: laid.blocks,
            linear: laid.linear,
            objective_linear: laid.objective_linear,
            objective_constant: 0.0,
            jac_structure: vec![],
            hess_structure: None,
            work: Workspace::new(Arc::clone(&problem.model)),
            local: Local::default(),
            cache_x: vec![],
            cache_valid: false,
            cache_grad: vec![0.0; n_vars],
            cache_jac: vec![],
            cache_g: vec![0.0; n_cons],
            cache_f: 0.0,
            values_x: vec![],
            values_valid: false,
            values_g: vec![0.0; n_cons],
            values_f: 0.0,
            problem,
        };
        debug_assert_eq!((t.var_sites.len(), t.row_sites.len()), (n_vars, n_cons));
        t.build_structure(hessian);
        Ok(t)
    }

    fn build_structure(&mut self, hessian: HessianMode) {
        let mut jac = Vec::new();
        for slot in &mut self.blocks {
            let ni = slot.vars.len();
            slot.jac_pos.clear();
            for &r in &slot.rows {
                for m in 0..ni {
                    slot.jac_pos.push(jac.len());
                    jac.push((r, slot.vars[m]));
                }
            }
        }
        for lr in &mut self.linear {
            lr.jac_pos = lr
                .terms
                .iter()
                .map(|&(v, _)| {
                    jac.push((lr.row, v));
                    jac.len() - 1
                })
                .collect();
            if let (Some(tv), true) = (self.layout.time, lr.t_power >= 1 && lr.t_coef != 0.0) {
                jac.push((lr.row, tv));
                lr.t_jac_pos = Some(jac.len() - 1);
            }
        }
        self.jac_structure = jac;
        self.cache_jac = vec![0.0; self.jac_structure.len()];

        let exact = match hessian {
            HessianMode::Exact => true,
            HessianMode::Lbfgs => false,
            HessianMode::Auto => {
                self.formulation != Formulation::StateElimination
                    && self.blocks.iter().all(|s| s.block.cheap_hessian())
            }
        };
        if !exact {
            self.hess_structure = None;
            return;
        }
        let mut map: HashMap<(usize, usize), usize> = HashMap::new();
        let mut hess = Vec::new();
        let mut index = |i: usize, j: usize, hess: &mut Vec<(usize, usize)>| -> usize {
            let key = if i >= j { (i, j) } else { (j, i) };
            *map.entry(key).or_insert_with(|| {
                hess.push(key);
                hess.len() - 1
            })
        };
        for slot in &mut self.blocks {
            let ni = slot.vars.len();
            slot.hess_pos.clear();
            for i in 0..ni {
                for j in 0..=i {
                    slot.hess_pos
                        .push(index(slot.vars[i], slot.vars[j], &mut hess));
                }
            }
        }
        if let Some(tv) = self.layout.time {
            for lr in &mut self.linear {
                if lr.t_power == 2 && lr.t_coef != 0.0 {
                    lr.t_hess_pos = Some(index(tv, tv, &mut hess));
                }
            }
        }
        self.hess_structure = Some(hess);
    }

    /// What each variable stands for (see [`sites`]).
    pub fn variable_sites(&self) -> &[Site] {
        &self.var_sites
    }

    /// What each constraint row stands for (see [`sites`]).
    pub fn row_sites(&self) -> &[Site] {
        &self.row_sites
    }

    /// Multipliers for this transcription from those of `from`, the same task on
    /// another mesh (see [`sites`]); `None` when the formulation or the
    /// discretization differ, or the multipliers do not fit `from`.
    pub fn multipliers_from(
        &self,
        from: &Transcription,
        multipliers: &WarmStart,
    ) -> Option<WarmStart> {
        let same_scheme = self.formulation == from.formulation
            && self.discretization_kind() == from.discretization_kind();
        let fits = multipliers.constraint_multipliers.len() == from.n_cons
            && multipliers.bound_multipliers_lower.len() == from.n_vars
            && multipliers.bound_multipliers_upper.len() == from.n_vars;
        if !same_scheme || !fits {
            return None;
        }
        // A fixed variable's bound multiplier is the reaction of the boundary
        // condition that fixes it, not a bound density: interpolated, it would put a
        // spurious multiplier on the fine mesh's free bounds near that end.
        let (free_sites, free): (Vec<Site>, Vec<usize>) = (0..from.n_vars)
            .filter(|&j| from.x_lower[j] != from.x_upper[j])
            .map(|j| (from.var_sites[j], j))
            .unzip();
        let vars = |v: &[f64]| {
            let values: Vec<f64> = free.iter().map(|&j| v[j]).collect();
            transfer(&free_sites, &values, &self.var_sites)
        };
        Some(WarmStart {
            constraint_multipliers: transfer(
                &from.row_sites,
                &multipliers.constraint_multipliers,
                &self.row_sites,
            ),
            bound_multipliers_lower: vars(&multipliers.bound_multipliers_lower),
            bound_multipliers_upper: vars(&multipliers.bound_multipliers_upper),
        })
    }

    /// Whether a state path constraint ([`sites::Family::is_state_constraint`]) is
    /// active at `x`: a free variable or an inequality row within `ACTIVE_TOLERANCE`
    /// (relative) of one of its bounds.
    pub fn state_constraint_active(&mut self, x: &[f64]) -> Result<bool, EvalError> {
        let near = |v: f64, bound: f64| {
            bound.is_finite() && (v - bound).abs() <= ACTIVE_TOLERANCE * bound.abs().max(1.0)
        };
        let any_active = |v: &[f64], lo: &[f64], hi: &[f64], sites: &[Site]| {
            (0..v.len()).any(|i| {
                lo[i] != hi[i]
                    && sites[i].family.is_state_constraint()
                    && (near(v[i], lo[i]) || near(v[i], hi[i]))
            })
        };
        if any_active(x, &self.x_lower, &self.x_upper, &self.var_sites) {
            return Ok(true);
        }
        let mut g = vec![0.0; self.n_cons];
        self.constraints(x, &mut g)?;
        Ok(any_active(
            &g,
            &self.g_lower,
            &self.g_upper,
            &self.row_sites,
        ))
    }

    pub fn variables(&self) -> usize {
        self.n_vars
    }
    pub fn constraint_count(&self) -> usize {
        self.n_cons
    }

    /// How many blocks differentiate themselves by `how`.
    pub fn blocks_with(&self, how: crate::blocks::Derivatives) -> usize {
        self.blocks
            .iter()
            .filter(|s| s.block.derivatives() == how)
            .count()
    }

    pub fn has_exact_hessian(&self) -> bool {
        self.hess_structure.is_some()
    }

    /// The final time of a solution vector.
    pub fn final_time(&self, x: &[f64]) -> f64 {
        self.layout
            .time
            .map_or(build::t_value(&self.problem), |i| x[i])
    }

    /// The torques of direct collocation / shooting variables.
    pub fn tau_variables<'a>(&self, x: &'a [f64]) -> &'a [f64] {
        &x[self.layout.tau_offset..self.layout.tau_offset + self.layout.tau_count]
    }

    pub fn discretization_kind(&self) -> Option<DiscretizationKind> {
        self.discretization.as_ref().map(|d| d.kind)
    }

    /// Replaces the starting point; length = variables(), projected into the bounds.
    pub fn set_initial_point(&mut self, x: &[f64]) {
        for (i, v) in x.iter().enumerate().take(self.n_vars) {
            self.x0[i] = v.clamp(self.x_lower[i], self.x_upper[i]);
        }
    }

    pub fn initial_guess(&self) -> &[f64] {
        &self.x0
    }

    fn linear_value(&self, lr: &LinearRow, x: &[f64]) -> f64 {
        let t = self.final_time(x);
        let mut v: f64 = lr.terms.iter().map(|&(i, c)| c * x[i]).sum();
        if lr.t_power >= 1 && self.layout.time.is_some() {
            v += lr.t_coef * t.powi(lr.t_power);
        }
        v
    }

    fn check_finite(values: &[f64], what: &str) -> Result<(), EvalError> {
        if values.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(EvalError(format!(
                "{what} is not finite (the dynamics failed at this iterate)"
            )))
        }
    }

    /// The one loop over blocks: gather each block's variables, let the block evaluate
    /// what `sweep` asks for, scatter its outputs; the blocks' shares of the objective
    /// are added to `f` (values and first order), the Hessian into `hessian`.
    fn sweep(&mut self, x: &[f64], sweep: Sweep, f: &mut f64, hessian: &mut [f64]) {
        let local = &mut self.local;
        for slot in &self.blocks {
            let block = &*slot.block;
            let (ni, no) = (slot.vars.len(), block.outputs());
            local.x.clear();
            local.x.extend(slot.vars.iter().map(|&v| x[v]));
            local.values.resize(no, 0.0);
            match sweep {
                Sweep::Values => {
                    block.values(&local.x, &mut local.values, &mut self.work);
                    for (r, &row) in slot.rows.iter().enumerate() {
                        self.values_g[row] = local.values[r];
                    }
                    if block.has_objective() {
                        *f += local.values[slot.rows.len()];
                    }
                }
                Sweep::FirstOrder => {
                    local.jac.resize(no * ni, 0.0);
                    block.jacobian(&local.x, &mut local.values, &mut local.jac, &mut self.work);
                    for (r, &row) in slot.rows.iter().enumerate() {
                        self.cache_g[row] = local.values[r];
                        for m in 0..ni {
                            self.cache_jac[slot.jac_pos[r * ni + m]] = local.jac[r * ni + m];
                        }
                    }
                    if block.has_objective() {
                        let r = slot.rows.len();
                        *f += local.values[r];
                        for m in 0..ni {
                            self.cache_grad[slot.vars[m]] += local.jac[r * ni + m];
                        }
                    }
                }
                Sweep::Hessian {
                    objective_factor,
                    lambda,
                } => {
                    local.weights.clear();
                    local.weights.extend(slot.rows.iter().map(|&r| lambda[r]));
                    if block.has_objective() {
                        local.weights.push(objective_factor);
                    }
                    local.hess.clear();
                    local.hess.resize(ni * (ni + 1) / 2, 0.0);
                    block.hessian(&local.x, &local.weights, &mut local.hess, &mut self.work);
                    for (k, &pos) in slot.hess_pos.iter().enumerate() {
                        hessian[pos] += local.hess[k];
                    }
                }
            }
        }
    }

    /// Values of f and g at x (f64 only), cached in `values_*`; not checked
    /// for finiteness (the callers check what they return).
    fn ensure_values(&mut self, x: &[f64]) {
        if self.values_valid && self.values_x == x {
            return;
        }
        let mut f = self.objective_constant
            + self
                .objective_linear
                .iter()
                .map(|&(i, c)| c * x[i])
                .sum::<f64>();
        self.sweep(x, Sweep::Values, &mut f, &mut []);
        for li in 0..self.linear.len() {
            self.values_g[self.linear[li].row] = self.linear_value(&self.linear[li], x);
        }
        self.values_f = f;
        self.values_x.clear();
        self.values_x.extend_from_slice(x);
        self.values_valid = true;
    }

    /// Values, objective gradient and Jacobian at x, cached.
    fn ensure_first_order(&mut self, x: &[f64]) -> Result<(), EvalError> {
        if self.cache_valid && self.cache_x == x {
            return Ok(());
        }
        self.cache_valid = false;
        self.cache_grad.iter_mut().for_each(|v| *v = 0.0);
        let mut f = self.objective_constant;
        for &(i, c) in &self.objective_linear {
            f += c * x[i];
            self.cache_grad[i] += c;
        }
        self.sweep(x, Sweep::FirstOrder, &mut f, &mut []);
        let t = self.final_time(x);
        for li in 0..self.linear.len() {
            let lr = &self.linear[li];
            self.cache_g[lr.row] = self.linear_value(lr, x);
            for (k, &(_, c)) in lr.terms.iter().enumerate() {
                self.cache_jac[lr.jac_pos[k]] = c;
            }
            if let Some(pos) = lr.t_jac_pos {
                self.cache_jac[pos] = lr.t_coef * lr.t_power as f64 * t.powi(lr.t_power - 1);
            }
        }
        Self::check_finite(&self.cache_jac, "the constraint Jacobian")?;
        Self::check_finite(&self.cache_grad, "the objective gradient")?;
        Self::check_finite(&self.cache_g, "a constraint")?;
        self.cache_f = f;
        self.cache_x.clear();
        self.cache_x.extend_from_slice(x);
        self.cache_valid = true;
        Ok(())
    }

    /// Objective value split by term, for the result file: (name, weight, value), the
    /// task's terms in its order.
    pub fn objective_terms(&mut self, x: &[f64]) -> Vec<(String, f64, f64)> {
        let mut integrals = vec![0.0; self.costs.costs.len()];
        for slot in &self.blocks {
            if !slot.block.has_objective() {
                continue;
            }
            self.local.x.clear();
            self.local.x.extend(slot.vars.iter().map(|&v| x[v]));
            slot.block
                .cost_terms(&self.local.x, &mut integrals, &mut self.work);
        }
        let mut integrals = integrals.into_iter();
        let t = self.final_time(x);
        self.problem
            .terms
            .iter()
            .map(|(w, term)| {
                let value = match term {
                    crate::task::Term::Time => t,
                    _ => integrals.next().unwrap_or(0.0),
                };
                (term.name().to_string(), *w, value)
            })
            .collect()
    }
}

impl Nlp for Transcription {
    fn dims(&self) -> NlpDims {
        NlpDims {
            variables: self.n_vars,
            constraints: self.n_cons,
            jacobian_nonzeros: self.jac_structure.len(),
            hessian_nonzeros: self.hess_structure.as_ref().map_or(0, |h| h.len()),
        }
    }

    fn bounds(
        &self,
        x_lower: &mut [f64],
        x_upper: &mut [f64],
        g_lower: &mut [f64],
        g_upper: &mut [f64],
    ) {
        x_lower.copy_from_slice(&self.x_lower);
        x_upper.copy_from_slice(&self.x_upper);
        g_lower.copy_from_slice(&self.g_lower);
        g_upper.copy_from_slice(&self.g_upper);
    }

    fn initial_point(&self, x: &mut [f64]) {
        x.copy_from_slice(&self.x0);
    }

    fn jacobian_structure(&self) -> &[(usize, usize)] {
        &self.jac_structure
    }

    fn hessian_structure(&self) -> Option<&[(usize, usize)]> {
        self.hess_structure.as_deref()
    }

    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        if self.cache_valid && self.cache_x == x {
            return Ok(self.cache_f);
        }
        self.ensure_values(x);
        Self::check_finite(&[self.values_f], "the objective")?;
        Ok(self.values_f)
    }

    fn gradient(&mut self, x: &[f64], gradient: &mut [f64]) -> Result<(), EvalError> {
        self.ensure_first_order(x)?;
        gradient.copy_from_slice(&self.cache_grad);
        Ok(())
    }

    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        if self.cache_valid && self.cache_x == x {
            g.copy_from_slice(&self.cache_g);
            return Ok(());
        }
        self.ensure_values(x);
        Self::check_finite(&self.values_g, "a constraint")?;
        g.copy_from_slice(&self.values_g);
        Ok(())
    }

    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> Result<(), EvalError> {
        self.ensure_first_order(x)?;
        values.copy_from_slice(&self.cache_jac);
        Ok(())
    }

    fn hessian_values(
        &mut self,
        x: &[f64],
        objective_factor: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        values.iter_mut().for_each(|v| *v = 0.0);
        let sweep = Sweep::Hessian {
            objective_factor,
            lambda,
        };
        self.sweep(x, sweep, &mut 0.0, values);
        for lr in &self.linear {
            if let Some(pos) = lr.t_hess_pos {
                values[pos] += lambda[lr.row] * lr.t_coef * 2.0;
            }
        }
        Self::check_finite(values, "the Hessian")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blocks::ad::{self, AdScratch};
    use crate::blocks::point::derivatives::StructuredWork;
    use crate::blocks::point::PointBlock;
    use crate::blocks::Derivatives;
    use crate::task::{build_task, TaskSpec};
    use std::any::Any;
    use std::path::PathBuf;

    /// Case 1 of the arm plus an effort term, with formulation `f` on `intervals`,
    /// and a point near its default guess.
    fn case1_with_effort(
        f: Formulation,
        intervals: usize,
        shift: impl Fn(usize) -> f64,
    ) -> (Transcription, Vec<f64>) {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/arm");
        let case1 = std::fs::read_to_string(dir.join("case1.toml")).expect("example");
        let effort = "[[objective]]\nterm = \"effort\"\nweight = 0.01\n\n[method]";
        let spec: TaskSpec = toml::from_str(&case1.replacen("[method]", effort, 1)).unwrap();
        let mut spec = spec;
        spec.method.formulation = f;
        spec.method.intervals = intervals;
        let task = build_task(spec, "case1.toml", &dir).expect("task");
        let (t, _) = crate::transcribe(&task).expect("transcription");
        let x = t
            .initial_guess()
            .iter()
            .enumerate()
            .map(|(i, v)| v + shift(i))
            .collect();
        (t, x)
    }

    /// Past the kept-passes budget the point blocks recompute their passes; with blocks
    /// of both kinds the values, Jacobian and Hessian still match finite differences.
    #[test]
    fn blocks_past_the_kept_passes_budget_have_exact_derivatives() {
        for f in [
            Formulation::DifferentialInclusion,
            Formulation::DirectCollocation,
        ] {
            let shift = |i: usize| 1e-2 * ((i as f64 * 0.618_033_988_7).fract() - 0.5);
            let (mut t, x) = case1_with_effort(f, 400, shift);
            // Jacobian entries reach 5e5 here (1/h^2 = 1.6e5): a step of 1e-5 keeps the
            // rounding of the differenced Jacobian (eps 5e5 / step) near 1e-5, and the
            // truncation in T (which enters as 1/T^2) below that; a wrong block would
            // be off by far more.
            let options = motus_solve::CheckOptions {
                step: 1e-5,
                ..Default::default()
            };
            let report = motus_solve::check_derivatives(&mut t, &x, &options).unwrap();
            let blocks = t.blocks_with(Derivatives::Structured);
            let kept = t.work.get::<StructuredWork>().kept_points();
            assert!(
                kept > 0 && kept < blocks,
                "{f:?}: {kept} of {blocks} blocks kept"
            );
            assert!(report.hessian.is_some(), "{f:?}: no Hessian checked");
            assert!(
                report.passes(1e-4),
                "{f:?}: worst relative error {}",
                report.max_relative_error()
            );
        }
    }

    /// The point blocks' values by their structured plans (the f64 derivative passes)
    /// equal the generic evaluation (the plain inverse dynamics) to rounding, for
    /// torque rows (differential inclusion), defect rows (direct collocation) and an
    /// effort objective.
    #[test]
    fn plan_values_equal_the_generic_evaluation() {
        for f in [
            Formulation::DifferentialInclusion,
            Formulation::DirectCollocation,
        ] {
            let (mut t, x) = case1_with_effort(f, 10, |i| 0.05 * (i as f64).sin());
            let mut compared = 0;
            for slot in &t.blocks {
                let any: &dyn Any = slot.block.as_ref();
                let Some(pb) = any.downcast_ref::<PointBlock>() else {
                    continue;
                };
                assert!(pb.plan.is_some(), "{f:?}: a point block without a plan");
                let local: Vec<f64> = slot.vars.iter().map(|&v| x[v]).collect();
                let outputs = pb.outputs();
                let (mut by_plan, mut own) = (vec![0.0; outputs], vec![0.0; outputs]);
                pb.values(&local, &mut by_plan, &mut t.work);
                let sc = t.work.get::<AdScratch>();
                ad::values_through(&pb.f, Some(&pb.map), &local, &mut own, sc);
                let scale = own.iter().fold(1.0f64, |m, v| m.max(v.abs()));
                for (r, (a, b)) in by_plan.iter().zip(&own).enumerate() {
                    assert!((a - b).abs() <= 1e-12 * scale, "{f:?} row {r}: {a} vs {b}");
                }
                assert!(pb.has_objective(), "{f:?}: no effort output");
                assert!(own.iter().all(|v| *v != 0.0), "{f:?}: a zero output");
                compared += 1;
            }
            assert!(compared > 0, "{f:?}: no point block");
        }
    }
}
