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
//! The sparsity patterns are fixed here; evaluations write values in that order.

use crate::ad::{jacobian, weighted_hessian, AdBuffers, LocalFunction, Scratch, D1, D2};
use crate::blocks::{LocalForm, PointBlock, PointOutputs, TargetBlock};
use crate::collision::CollisionBlock;
use crate::discretization::{Discretization, DiscretizationKind, LinearForm, PointForms};
use crate::fast::{FastPlan, FastWork};
use crate::kinematic::KinematicWork;
use crate::shooting::ShootingBlock;
use crate::sites::{spacings, transfer, Family, PathBound, Site};
use crate::task::{FinalTime, Formulation, HessianChoice, Problem, Term};
use motus_solve::{EvalError, Nlp, NlpDims, WarmStart};
use std::collections::HashMap;
use std::sync::Arc;

/// Why a problem cannot be transcribed with the chosen method.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TranscriptionError {
    #[error("{0}")]
    Discretization(#[from] crate::discretization::DiscretizationError),
    #[error("{0}")]
    Unsupported(String),
    #[error("{0}")]
    Guess(#[from] crate::guess::GuessError),
}

/// A nonlinear block of the NLP.
#[derive(Debug, Clone)]
enum BlockFn {
    Point(PointBlock),
    Target(TargetBlock),
    Shooting(ShootingBlock),
    Collision(CollisionBlock),
}

impl LocalFunction for BlockFn {
    fn inputs(&self) -> usize {
        match self {
            BlockFn::Point(b) => b.inputs(),
            BlockFn::Target(b) => b.inputs(),
            BlockFn::Shooting(b) => b.inputs(),
            BlockFn::Collision(b) => b.inputs(),
        }
    }
    fn outputs(&self) -> usize {
        match self {
            BlockFn::Point(b) => b.outputs(),
            BlockFn::Target(b) => b.outputs(),
            BlockFn::Shooting(b) => b.outputs(),
            BlockFn::Collision(b) => b.outputs(),
        }
    }
    fn eval<S: motus_model::Real>(&self, x: &[S], out: &mut [S], sc: &mut Scratch<S>) {
        match self {
            BlockFn::Point(b) => b.eval(x, out, sc),
            BlockFn::Target(b) => b.eval(x, out, sc),
            BlockFn::Shooting(b) => b.eval(x, out, sc),
            BlockFn::Collision(b) => b.eval(x, out, sc),
        }
    }
}

#[derive(Debug, Clone)]
struct Block {
    f: BlockFn,
    /// Global index of each local variable.
    vars: Vec<usize>,
    /// Global constraint row of each output; the objective output (if any) is last.
    rows: Vec<usize>,
    has_objective: bool,
    /// The function's inputs as linear forms of the local variables (None: the local
    /// variables themselves). Kinematic blocks depend on x only through q, so their AD
    /// runs over n inputs however many variables the discretization couples.
    premap: Option<Vec<LocalForm>>,
    /// Structured derivatives of a point block (None: generic AD).
    fast: Option<FastPlan>,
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
}

/// Relative distance from a bound within which [`Transcription::state_constraint_active`]
/// counts it active: well above the solver's bound relaxation and constraint tolerance
/// (1e-8), well below the margins of bounds a solution does not touch.
const ACTIVE_TOLERANCE: f64 = 1e-6;

/// The transcribed problem, an [`Nlp`].
pub struct Transcription {
    pub problem: Arc<Problem>,
    pub formulation: Formulation,
    /// The discretization (for state variable elimination: none).
    pub discretization: Option<Discretization>,
    pub layout: Layout,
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
    /// Why the default guess is not the IK one `guess = "auto"` asked for, if so.
    guess_fallback: Option<crate::guess::GuessError>,
    blocks: Vec<Block>,
    linear: Vec<LinearRow>,
    /// Linear objective terms (global var, coefficient): the time term.
    objective_linear: Vec<(usize, f64)>,
    objective_constant: f64,
    jac_structure: Vec<(usize, usize)>,
    hess_structure: Option<Vec<(usize, usize)>>,
    // Workspaces.
    s0: Scratch<f64>,
    s1: Scratch<D1>,
    s2: Scratch<D2>,
    fw: FastWork,
    kw: KinematicWork,
    ad: AdBuffers,
    local_tmp: Vec<f64>,
    local_x: Vec<f64>,
    local_y: Vec<f64>,
    local_jac: Vec<f64>,
    local_w: Vec<f64>,
    local_h: Vec<f64>,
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

fn t_value(p: &Problem) -> f64 {
    match p.time {
        FinalTime::Fixed(t) => t,
        FinalTime::Free { guess, .. } => guess,
    }
}

struct Builder {
    n_cons: usize,
    g_lower: Vec<f64>,
    g_upper: Vec<f64>,
    sites: Vec<Site>,
    linear: Vec<LinearRow>,
}

impl Builder {
    fn row(&mut self, lo: f64, hi: f64, site: Site) -> usize {
        self.g_lower.push(lo);
        self.g_upper.push(hi);
        self.sites.push(site);
        self.n_cons += 1;
        self.n_cons - 1
    }
    #[allow(clippy::too_many_arguments)]
    fn linear_row(
        &mut self,
        terms: Vec<(usize, f64)>,
        t_coef: f64,
        t_power: i32,
        lo: f64,
        hi: f64,
        site: Site,
    ) {
        let row = self.row(lo, hi, site);
        self.linear.push(LinearRow {
            row,
            terms,
            t_coef,
            t_power,
            jac_pos: vec![],
            t_jac_pos: None,
            t_hess_pos: None,
        });
    }
}

impl Transcription {
    pub fn new(problem: Problem) -> Result<Self, TranscriptionError> {
        let problem = Arc::new(problem);
        let p = &*problem;
        let n = p.model.dof();
        let method = &p.method;
        let formulation = method.formulation;
        let free = p.free_time();
        let mut n_vars = 0;
        let time_var = if free {
            n_vars += 1;
            Some(0)
        } else {
            None
        };
        let fixed_t = t_value(p);
        let mut x_lower = Vec::new();
        let mut x_upper = Vec::new();
        if let FinalTime::Free { lower, upper, .. } = p.time {
            x_lower.push(lower);
            x_upper.push(upper);
        }
        let mut b = Builder {
            n_cons: 0,
            g_lower: vec![],
            g_upper: vec![],
            sites: vec![],
            linear: vec![],
        };
        let mut var_sites: Vec<Site> = time_var
            .map(|_| Site::fixed(Family::Time))
            .into_iter()
            .collect();
        let mut blocks = Vec::new();
        let mut objective_linear = Vec::new();
        let has_integral = p
            .terms
            .iter()
            .any(|(w, t)| *w != 0.0 && !matches!(t, Term::Time));
        for (w, t) in &p.terms {
            if matches!(t, Term::Time) {
                if let Some(tv) = time_var {
                    objective_linear.push((tv, *w));
                }
            }
        }
        let discretization;
        let layout;
        let mut x0;
        let guess_fallback;

        if formulation == Formulation::StateElimination {
            if p.acceleration_bound.is_some()
                || !p.point_bounds.is_empty()
                || !p.collisions.is_empty()
                || p.velocity_bounds.iter().any(|v| v.is_finite())
            {
                return Err(TranscriptionError::Unsupported(
                    "state variable elimination supports joint-position path bounds only; velocity, acceleration and end-effector path bounds need dc or di".into(),
                ));
            }
            let nint = method.intervals;
            if nint < 1 {
                return Err(TranscriptionError::Unsupported(
                    "`intervals` must be at least 1".into(),
                ));
            }
            let tau_offset = n_vars;
            let tau_count = (nint + 1) * n;
            let grid: Vec<f64> = (0..=nint).map(|i| i as f64 / nint as f64).collect();
            let grid_weights = spacings(&grid);
            for i in 0..=nint {
                for (j, &(lo, hi)) in p.torque_bounds.iter().enumerate() {
                    x_lower.push(lo);
                    x_upper.push(hi);
                    var_sites.push(Site::path(Family::Tau(j), grid[i], grid_weights[i]));
                }
            }
            n_vars += tau_count;
            layout = Layout {
                time: time_var,
                state_offset: tau_offset,
                state_count: 0,
                tau_offset,
                tau_count,
            };
            let bounded_joints: Vec<usize> = (0..n)
                .filter(|&j| p.q_bounds[j].0.is_finite() || p.q_bounds[j].1.is_finite())
                .collect();
            let block = ShootingBlock {
                problem: Arc::clone(&problem),
                intervals: nint,
                substeps: method.shooting_substeps,
                time: time_var,
                fixed_time: fixed_t,
                tau_offset,
                inputs: n_vars,
                bounded_joints: bounded_joints.clone(),
                with_objective: has_integral,
            };
            let mut rows = Vec::new();
            for r in 0..block.final_rows() {
                rows.push(b.row(0.0, 0.0, Site::fixed(Family::ShootingFinal(r))));
            }
            for (r, &j) in bounded_joints.iter().enumerate() {
                for i in 1..=nint {
                    let site = Site::path(Family::ShootingBound(r), grid[i], grid_weights[i]);
                    rows.push(b.row(p.q_bounds[j].0, p.q_bounds[j].1, site));
                }
            }
            blocks.push(Block {
                f: BlockFn::Shooting(block),
                vars: (0..n_vars).collect(),
                rows,
                has_objective: has_integral,
                premap: None,
                fast: None,
                jac_pos: vec![],
                hess_pos: vec![],
            });
            discretization = None;
            x0 = vec![0.0; n_vars];
            if let Some(tv) = time_var {
                x0[tv] = fixed_t;
            }
            // Torques of the inverse dynamics of the default guess.
            let guess = guess_profile(p)?;
            guess_fallback = guess.fallback.clone();
            let mut data = motus_model::Data::<f64>::new(&p.model);
            let (mut q, mut dq) = (vec![0.0; n], vec![0.0; n]);
            for i in 0..=nint {
                let s = i as f64 / nint as f64;
                guess.eval(s, &mut q, &mut dq);
                let qd: Vec<f64> = dq.iter().map(|v| v / fixed_t).collect();
                let tau = motus_model::dynamics::inverse_dynamics(
                    &p.model,
                    &mut data,
                    &q,
                    &qd,
                    &vec![0.0; n],
                    &p.loads,
                );
                for j in 0..n {
                    let (lo, hi) = p.torque_bounds[j];
                    x0[tau_offset + i * n + j] = tau[j].clamp(lo, hi);
                }
            }
        } else {
            let kind = method.discretization;
            let d = Discretization::new(kind, n, method.intervals, p.control_points())?;
            let state_offset = n_vars;
            n_vars += d.state_variables;
            x_lower.resize(n_vars, f64::NEG_INFINITY);
            x_upper.resize(n_vars, f64::INFINITY);
            let node_weights = spacings(&d.node_times);
            let per_node = d.state_variables / d.node_times.len();
            for v in 0..d.state_variables {
                let (m, r) = (v / per_node, v % per_node);
                let family = if r < n {
                    Family::State(r)
                } else {
                    Family::StateRate(r - n)
                };
                var_sites.push(Site::path(family, d.node_times[m], node_weights[m]));
            }
            let points = d.points.len();
            let (tau_offset, tau_count) = if formulation == Formulation::DirectCollocation {
                let off = n_vars;
                for (pf, &w) in d.points.iter().zip(&d.weights) {
                    for (j, &(lo, hi)) in p.torque_bounds.iter().enumerate() {
                        x_lower.push(lo);
                        x_upper.push(hi);
                        var_sites.push(Site::path(Family::Tau(j), pf.s, w));
                    }
                }
                n_vars += points * n;
                (off, points * n)
            } else {
                (n_vars, 0)
            };
            layout = Layout {
                time: time_var,
                state_offset,
                state_count: d.state_variables,
                tau_offset,
                tau_count,
            };
            let shift = |f: &LinearForm| -> Vec<(usize, f64)> {
                f.terms
                    .iter()
                    .map(|&(i, c)| (i + state_offset, c))
                    .collect()
            };
            let torque_limited = p
                .torque_bounds
                .iter()
                .any(|(lo, hi)| lo.is_finite() || hi.is_finite());

            // Point blocks.
            for (k, pf) in d.points.iter().enumerate() {
                let torques = formulation == Formulation::DifferentialInclusion && torque_limited;
                let defects = (formulation == Formulation::DirectCollocation)
                    .then(|| (0..n).map(|j| tau_offset + k * n + j).collect::<Vec<_>>());
                let point_coords: Vec<(usize, usize)> = p
                    .point_bounds
                    .iter()
                    .map(|pb| (pb.point, pb.axis))
                    .collect();
                let objective_weight = has_integral.then_some(d.weights[k]);
                if !torques
                    && defects.is_none()
                    && point_coords.is_empty()
                    && objective_weight.is_none()
                {
                    continue;
                }
                let mut vars: Vec<usize> = time_var.into_iter().collect();
                vars.extend(pf.variables().into_iter().map(|v| v + state_offset));
                let tau_globals = defects.clone();
                if let Some(t) = &tau_globals {
                    vars.extend(t.iter().copied());
                }
                let local: HashMap<usize, usize> =
                    vars.iter().enumerate().map(|(i, &g)| (g, i)).collect();
                let to_local = |f: &LinearForm| -> LocalForm {
                    f.terms
                        .iter()
                        .map(|&(i, c)| (local[&(i + state_offset)], c))
                        .collect()
                };
                let mut rows = Vec::new();
                let mut bounds: Vec<(f64, f64, Family)> = Vec::new();
                if torques {
                    bounds.extend(
                        (p.torque_bounds.iter().enumerate())
                            .map(|(j, &(lo, hi))| (lo, hi, Family::TorqueLimit(j))),
                    );
                }
                if defects.is_some() {
                    bounds.extend((0..n).map(|j| (0.0, 0.0, Family::Defect(j))));
                }
                bounds.extend(
                    (p.point_bounds.iter().enumerate())
                        .map(|(r, pb)| (pb.lower, pb.upper, Family::PointBound(r))),
                );
                for (lo, hi, family) in bounds {
                    rows.push(b.row(lo, hi, Site::path(family, pf.s, d.weights[k])));
                }
                let block = PointBlock {
                    problem: Arc::clone(&problem),
                    time: time_var.map(|_| 0),
                    fixed_time: fixed_t,
                    q: pf.q.iter().map(to_local).collect(),
                    dq: pf.dq.iter().map(to_local).collect(),
                    ddq: pf.ddq.iter().map(to_local).collect(),
                    inputs: vars.len(),
                    outputs: PointOutputs {
                        torques,
                        defects: tau_globals.map(|t| t.iter().map(|g| local[g]).collect()),
                        point_coords,
                        objective_weight,
                    },
                };
                let previous = blocks.last().and_then(|b: &Block| b.fast.as_ref());
                let fast = FastPlan::new(&block, previous);
                let (block, premap) = if fast.is_none() {
                    let (block, forms) = state_premapped(block);
                    (block, Some(forms))
                } else {
                    (block, None)
                };
                blocks.push(Block {
                    f: BlockFn::Point(block),
                    vars,
                    rows,
                    has_objective: objective_weight.is_some(),
                    premap,
                    fast,
                    jac_pos: vec![],
                    hess_pos: vec![],
                });
            }

            // Collision clearances at every evaluation point.
            if !p.collisions.is_empty() {
                for (pf, &w) in d.points.iter().zip(&d.weights) {
                    let rows = (0..p.collisions.len())
                        .map(|c| {
                            let site = Site::path(Family::Collision(c), pf.s, w);
                            b.row(p.collision_margin, f64::INFINITY, site)
                        })
                        .collect();
                    let f = BlockFn::Collision(CollisionBlock {
                        problem: Arc::clone(&problem),
                        q: identity_forms(n),
                        inputs: n,
                        pairs: p.collisions.clone(),
                    });
                    blocks.push(kinematic_block(f, &pf.q, state_offset, rows));
                }
            }

            // Final end-effector targets.
            if !p.final_points.is_empty() {
                let rows = (0..3 * p.final_points.len())
                    .map(|r| b.row(0.0, 0.0, Site::fixed(Family::Target(r))))
                    .collect();
                let f = BlockFn::Target(TargetBlock {
                    problem: Arc::clone(&problem),
                    q: identity_forms(n),
                    inputs: n,
                });
                blocks.push(kinematic_block(f, &d.end.q, state_offset, rows));
            }

            // Boundary conditions: q(0) = q0, q'(0) = T qd0, and the given final ones.
            let mut conditions: Vec<(&PointForms, &[f64], &[f64])> = Vec::new();
            let zeros = vec![f64::NAN; n];
            conditions.push((&d.start, &p.q0, &p.qd0));
            let qf = p.q_final.as_deref().unwrap_or(&zeros);
            let qdf = p.qd_final.as_deref().unwrap_or(&zeros);
            conditions.push((&d.end, qf, qdf));
            let mut condition = 0;
            for (forms, q, qd) in conditions {
                for j in 0..n {
                    for (value, form, t_coef, rhs) in [
                        (q[j], &forms.q[j], 0.0, q[j]),
                        (qd[j], &forms.dq[j], qd[j], 0.0),
                    ] {
                        if !value.is_nan() {
                            equate(
                                &mut b,
                                &mut x_lower,
                                &mut x_upper,
                                shift(form),
                                t_coef,
                                rhs,
                                time_var,
                                fixed_t,
                                Site::fixed(Family::Boundary(condition)),
                            );
                        }
                        condition += 1;
                    }
                }
            }
            for (r, e) in d.equalities.iter().enumerate() {
                // At the mean time of its nodes, one interval wide.
                let s = e
                    .terms
                    .iter()
                    .map(|&(v, _)| d.node_times[v / per_node])
                    .sum::<f64>()
                    / e.terms.len().max(1) as f64;
                let site = Site::path(Family::Continuity(r % n), s, 1.0 / d.intervals as f64);
                b.linear_row(shift(e), 0.0, 0, 0.0, 0.0, site);
            }
            // Point-wise bounds at the evaluation points.
            for (pf, &w) in d.points.iter().zip(&d.weights) {
                let at =
                    |j: usize, what: PathBound| Site::path(Family::PathBound(j, what), pf.s, w);
                for j in 0..n {
                    let (lo, hi) = p.q_bounds[j];
                    if lo.is_finite() || hi.is_finite() {
                        let f = shift(&pf.q[j]);
                        match pf.q[j].single_variable() {
                            Some(v) => {
                                let v = v + state_offset;
                                x_lower[v] = x_lower[v].max(lo);
                                x_upper[v] = x_upper[v].min(hi);
                            }
                            None => b.linear_row(f, 0.0, 0, lo, hi, at(j, PathBound::Position)),
                        }
                    }
                    for (limit, form, power, kinds) in [
                        (
                            p.velocity_bounds[j],
                            &pf.dq[j],
                            1,
                            [
                                PathBound::VelocityBelow,
                                PathBound::VelocityAbove,
                                PathBound::Velocity,
                            ],
                        ),
                        (
                            p.acceleration_bound.unwrap_or(f64::INFINITY),
                            &pf.ddq[j],
                            2,
                            [
                                PathBound::AccelerationBelow,
                                PathBound::AccelerationAbove,
                                PathBound::Acceleration,
                            ],
                        ),
                    ] {
                        if !limit.is_finite() {
                            continue;
                        }
                        let f = shift(form);
                        if time_var.is_some() {
                            let (below, above) = (at(j, kinds[0]), at(j, kinds[1]));
                            b.linear_row(f.clone(), -limit, power, f64::NEG_INFINITY, 0.0, below);
                            b.linear_row(f, limit, power, 0.0, f64::INFINITY, above);
                        } else {
                            let m = limit * fixed_t.powi(power);
                            match form.single_variable() {
                                Some(v) => {
                                    let v = v + state_offset;
                                    x_lower[v] = x_lower[v].max(-m);
                                    x_upper[v] = x_upper[v].min(m);
                                }
                                None => b.linear_row(f, 0.0, 0, -m, m, at(j, kinds[2])),
                            }
                        }
                    }
                }
            }
            // Initial guess: the profile fitted by the discretization, torques by inverse dynamics.
            x0 = vec![0.0; n_vars];
            if let Some(tv) = time_var {
                x0[tv] = fixed_t;
            }
            let guess = guess_profile(p)?;
            guess_fallback = guess.fallback.clone();
            let xs = d.fit(&|s, q: &mut [f64], dq: &mut [f64]| guess.eval(s, q, dq));
            x0[state_offset..state_offset + d.state_variables].copy_from_slice(&xs);
            if formulation == Formulation::DirectCollocation {
                let mut data = motus_model::Data::<f64>::new(&p.model);
                let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
                for (k, pf) in d.points.iter().enumerate() {
                    for j in 0..n {
                        q[j] = pf.q[j].eval(&xs);
                        qd[j] = pf.dq[j].eval(&xs) / fixed_t;
                        qdd[j] = pf.ddq[j].eval(&xs) / (fixed_t * fixed_t);
                    }
                    let tau = motus_model::dynamics::inverse_dynamics(
                        &p.model, &mut data, &q, &qd, &qdd, &p.loads,
                    );
                    for j in 0..n {
                        x0[tau_offset + k * n + j] = tau[j];
                    }
                }
            }
            discretization = Some(d);
        }
        for (lo, hi) in x_lower.iter().zip(&x_upper) {
            if lo > hi {
                return Err(TranscriptionError::Unsupported(
                    "the bounds contradict each other (e.g. a boundary condition outside a path bound)".into(),
                ));
            }
        }
        // Project the guess into the bounds.
        for ((x, lo), hi) in x0.iter_mut().zip(&x_lower).zip(&x_upper) {
            *x = x.clamp(*lo, *hi);
        }

        let n_cons = b.n_cons;
        let mut t = Transcription {
            formulation,
            discretization,
            layout,
            n_vars,
            n_cons,
            x_lower,
            x_upper,
            g_lower: b.g_lower,
            g_upper: b.g_upper,
            x0,
            var_sites,
            row_sites: b.sites,
            guess_fallback,
            blocks,
            linear: b.linear,
            objective_linear,
            objective_constant: 0.0,
            jac_structure: vec![],
            hess_structure: None,
            s0: Scratch::new(&p.model),
            s1: Scratch::new(&p.model),
            s2: Scratch::new(&p.model),
            fw: FastWork::new(&p.model),
            kw: KinematicWork::new(&p.model),
            local_tmp: vec![],
            ad: AdBuffers::default(),
            local_x: vec![],
            local_y: vec![],
            local_jac: vec![],
            local_w: vec![],
            local_h: vec![],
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
            problem: Arc::clone(&problem),
        };
        debug_assert_eq!((t.var_sites.len(), t.row_sites.len()), (n_vars, n_cons));
        t.build_structure();
        if t.problem.method.solver == crate::task::SolverChoice::Ipm && !t.has_exact_hessian() {
            return Err(TranscriptionError::Unsupported(
                "solver = \"ipm\" needs the exact Hessian, and this task uses L-BFGS \
                 (hessian = \"lbfgs\", or state variable elimination, or a block too \
                 large for the exact one); use solver = \"auto\" or \"pounce\""
                    .into(),
            ));
        }
        if t.blocks.iter().any(|b| b.fast.is_some()) {
            // Workspaces belong to the build, not to the solve.
            let slots = t.blocks.len();
            t.fw.keep_points(&t.problem.model, slots);
        }
        Ok(t)
    }

    fn build_structure(&mut self) {
        let mut jac = Vec::new();
        for blk in &mut self.blocks {
            let ni = blk.vars.len();
            blk.jac_pos.clear();
            for &r in &blk.rows {
                for m in 0..ni {
                    blk.jac_pos.push(jac.len());
                    jac.push((r, blk.vars[m]));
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

        let exact = match self.problem.method.hessian {
            HessianChoice::Exact => true,
            HessianChoice::Lbfgs => false,
            HessianChoice::Auto => {
                // Structured point blocks are cheap at any size; generic AD blocks only when small.
                self.formulation != Formulation::StateElimination
                    && self
                        .blocks
                        .iter()
                        .all(|b| b.fast.is_some() || b.f.inputs() <= 48)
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
        for blk in &mut self.blocks {
            let ni = blk.vars.len();
            blk.hess_pos.clear();
            for i in 0..ni {
                for j in 0..=i {
                    blk.hess_pos
                        .push(index(blk.vars[i], blk.vars[j], &mut hess));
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

    /// What each variable stands for (see [`crate::sites`]).
    pub fn variable_sites(&self) -> &[Site] {
        &self.var_sites
    }

    /// What each constraint row stands for (see [`crate::sites`]).
    pub fn row_sites(&self) -> &[Site] {
        &self.row_sites
    }

    /// Multipliers for this transcription from those of `from`, the same task on
    /// another mesh (see [`crate::sites`]); `None` when the formulation or the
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

    /// Whether a state path constraint ([`Family::is_state_constraint`]) is active at
    /// `x`: a free variable or an inequality row within `ACTIVE_TOLERANCE` (relative)
    /// of one of its bounds.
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
    /// Number of point blocks on the structured-derivative path of [`crate::fast`].
    pub fn structured_blocks(&self) -> usize {
        self.blocks.iter().filter(|b| b.fast.is_some()).count()
    }

    pub fn has_exact_hessian(&self) -> bool {
        self.hess_structure.is_some()
    }

    /// The final time of a solution vector.
    pub fn final_time(&self, x: &[f64]) -> f64 {
        self.layout.time.map_or(t_value(&self.problem), |i| x[i])
    }

    fn gather(vars: &[usize], x: &[f64], local: &mut Vec<f64>) {
        local.clear();
        local.extend(vars.iter().map(|&v| x[v]));
    }

    /// The function inputs of a block with a premap: w = A x_local, written into `x_local`.
    fn apply_premap(premap: &Option<Vec<LocalForm>>, local: &mut Vec<f64>, tmp: &mut Vec<f64>) {
        if let Some(forms) = premap {
            tmp.clear();
            tmp.extend(
                forms
                    .iter()
                    .map(|f| f.iter().map(|&(i, c)| c * local[i]).sum::<f64>()),
            );
            std::mem::swap(local, tmp);
        }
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
        for bi in 0..self.blocks.len() {
            let blk = &self.blocks[bi];
            Self::gather(&blk.vars, x, &mut self.local_x);
            Self::apply_premap(&blk.premap, &mut self.local_x, &mut self.local_tmp);
            self.local_y.resize(blk.f.outputs(), 0.0);
            let by_plan = match (&blk.f, &blk.fast) {
                (BlockFn::Point(pb), Some(plan)) => {
                    plan.values(pb, bi, &self.local_x, &mut self.local_y, &mut self.fw)
                }
                _ => false,
            };
            if !by_plan {
                blk.f.eval(&self.local_x, &mut self.local_y, &mut self.s0);
            }
            for (r, &row) in blk.rows.iter().enumerate() {
                self.values_g[row] = self.local_y[r];
            }
            if blk.has_objective {
                f += self.local_y[blk.rows.len()];
            }
        }
        for lr in &self.linear {
            self.values_g[lr.row] = self.linear_value(lr, x);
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
        for bi in 0..self.blocks.len() {
            let blk = &self.blocks[bi];
            let (ni, no) = (blk.vars.len(), blk.f.outputs());
            Self::gather(&blk.vars, x, &mut self.local_x);
            Self::apply_premap(&blk.premap, &mut self.local_x, &mut self.local_tmp);
            let nw = blk.f.inputs();
            self.local_y.resize(no, 0.0);
            self.local_jac.resize(no * nw, 0.0);
            match (&blk.f, &blk.fast) {
                (BlockFn::Point(pb), Some(plan)) => plan.jacobian(
                    pb,
                    bi,
                    &self.local_x,
                    &mut self.local_y,
                    &mut self.local_jac,
                    &mut self.fw,
                ),
                (BlockFn::Collision(cb), _) => cb.jacobian_closed_form(
                    &self.local_x,
                    &mut self.local_y,
                    &mut self.local_jac,
                    &mut self.kw,
                    &mut self.s1,
                ),
                (BlockFn::Target(tb), _) => tb.jacobian_closed_form(
                    &self.local_x,
                    &mut self.local_y,
                    &mut self.local_jac,
                    &mut self.kw,
                ),
                _ => jacobian(
                    &blk.f,
                    &self.local_x,
                    &mut self.local_y,
                    &mut self.local_jac,
                    &mut self.s1,
                    &mut self.ad,
                ),
            }
            if let Some(forms) = &blk.premap {
                // J_x = J_w A
                self.local_tmp.clear();
                self.local_tmp.resize(no * ni, 0.0);
                for r in 0..no {
                    for (a, form) in forms.iter().enumerate() {
                        let d = self.local_jac[r * nw + a];
                        for &(m, c) in form {
                            self.local_tmp[r * ni + m] += d * c;
                        }
                    }
                }
                std::mem::swap(&mut self.local_jac, &mut self.local_tmp);
            }
            for (r, &row) in blk.rows.iter().enumerate() {
                self.cache_g[row] = self.local_y[r];
                for m in 0..ni {
                    self.cache_jac[blk.jac_pos[r * ni + m]] = self.local_jac[r * ni + m];
                }
            }
            if blk.has_objective {
                let r = blk.rows.len();
                f += self.local_y[r];
                for m in 0..ni {
                    self.cache_grad[blk.vars[m]] += self.local_jac[r * ni + m];
                }
            }
        }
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

    /// Objective value split by term, for the result file: (name, weight, value).
    pub fn objective_terms(&mut self, x: &[f64]) -> Vec<(String, f64, f64)> {
        let p = Arc::clone(&self.problem);
        let mut out = Vec::new();
        for (k, (w, term)) in p.terms.iter().enumerate() {
            let value = match term {
                Term::Time => self.final_time(x),
                _ => {
                    // Evaluate the objective with only this term weighted 1.
                    let mut single = (*p).clone();
                    single.terms = p
                        .terms
                        .iter()
                        .enumerate()
                        .map(|(i, (_, t))| (if i == k { 1.0 } else { 0.0 }, t.clone()))
                        .collect();
                    let single = Arc::new(single);
                    let mut f = 0.0;
                    for blk in &self.blocks {
                        if !blk.has_objective {
                            continue;
                        }
                        let mut bf = blk.f.clone();
                        match &mut bf {
                            BlockFn::Point(b) => b.problem = Arc::clone(&single),
                            BlockFn::Shooting(b) => b.problem = Arc::clone(&single),
                            BlockFn::Target(_) | BlockFn::Collision(_) => {}
                        }
                        Self::gather(&blk.vars, x, &mut self.local_x);
                        self.local_y.resize(bf.outputs(), 0.0);
                        bf.eval(&self.local_x, &mut self.local_y, &mut self.s0);
                        f += self.local_y[blk.rows.len()];
                    }
                    f
                }
            };
            out.push((term.name().to_string(), *w, value));
        }
        out
    }

    /// The torques of direct collocation / shooting variables, and the discretization
    /// kind, for trajectory reconstruction.
    pub fn tau_variables<'a>(&self, x: &'a [f64]) -> &'a [f64] {
        &x[self.layout.tau_offset..self.layout.tau_offset + self.layout.tau_count]
    }

    pub fn discretization_kind(&self) -> Option<DiscretizationKind> {
        self.discretization.as_ref().map(|d| d.kind)
    }

    pub fn shooting_block(&self) -> Option<&ShootingBlock> {
        self.blocks.iter().find_map(|b| match &b.f {
            BlockFn::Shooting(s) => Some(s),
            _ => None,
        })
    }

    /// Replaces the initial guess (e.g. from a previous result); length = variables().
    pub fn set_initial_point(&mut self, x: &[f64]) {
        for (i, v) in x.iter().enumerate().take(self.n_vars) {
            self.x0[i] = v.clamp(self.x_lower[i], self.x_upper[i]);
        }
    }

    /// When `guess = "auto"` could not use the inverse-kinematics posture: why (the
    /// default guess is then the linear one).
    pub fn guess_fallback(&self) -> Option<&crate::guess::GuessError> {
        self.guess_fallback.as_ref()
    }

    pub fn initial_guess(&self) -> &[f64] {
        &self.x0
    }
}

/// The variables (global, sorted) that joint-position forms use, and the forms over
/// the positions of those variables: the premap of a kinematic block.
fn kinematic_inputs(q: &[LinearForm], state_offset: usize) -> (Vec<usize>, Vec<LocalForm>) {
    let vars: Vec<usize> = q
        .iter()
        .flat_map(|f| f.terms.iter().map(|t| t.0 + state_offset))
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let local: HashMap<usize, usize> = vars.iter().enumerate().map(|(i, &g)| (g, i)).collect();
    let forms = q
        .iter()
        .map(|f| {
            f.terms
                .iter()
                .map(|&(i, c)| (local[&(i + state_offset)], c))
                .collect()
        })
        .collect();
    (vars, forms)
}

/// A point block rewritten over its state w ([`PointBlock::state_forms`]), with the
/// forms of w over the block's variables as its premap: the generic AD then runs over
/// at most 4n + 1 inputs, however many variables the discretization couples
/// (Chebyshev couples all nodes, 2N + 2 per joint).
fn state_premapped(block: PointBlock) -> (PointBlock, Vec<LocalForm>) {
    let n = block.q.len();
    let (forms, time, tau) = block.state_forms();
    let identity =
        |offset: usize| -> Vec<LocalForm> { (0..n).map(|j| vec![(offset + j, 1.0)]).collect() };
    let premapped = PointBlock {
        time,
        q: identity(0),
        dq: identity(n),
        ddq: identity(2 * n),
        inputs: forms.len(),
        outputs: PointOutputs {
            defects: tau.map(|start| (start..start + n).collect()),
            ..block.outputs
        },
        ..block
    };
    (premapped, forms)
}

/// A block that depends on x only through the joint positions `q` (forms over the
/// state variables): it is evaluated over the n joint values, its premap.
fn kinematic_block(f: BlockFn, q: &[LinearForm], state_offset: usize, rows: Vec<usize>) -> Block {
    let (vars, premap) = kinematic_inputs(q, state_offset);
    Block {
        f,
        vars,
        rows,
        has_objective: false,
        premap: Some(premap),
        fast: None,
        jac_pos: vec![],
        hess_pos: vec![],
    }
}

fn identity_forms(n: usize) -> Vec<LocalForm> {
    (0..n).map(|j| vec![(j, 1.0)]).collect()
}

/// Adds the condition `form = value + t_coef T` (T the final time): a bound when the form
/// is one variable and the right side is constant, else a linear row.
#[allow(clippy::too_many_arguments)]
fn equate(
    b: &mut Builder,
    x_lower: &mut [f64],
    x_upper: &mut [f64],
    form: Vec<(usize, f64)>,
    t_coef: f64,
    value: f64,
    time_var: Option<usize>,
    fixed_t: f64,
    site: Site,
) {
    let constant_rhs = t_coef == 0.0 || time_var.is_none();
    let rhs = value
        + if time_var.is_none() {
            t_coef * fixed_t
        } else {
            0.0
        };
    if constant_rhs {
        if let [(v, c)] = form.as_slice() {
            if *c == 1.0 {
                x_lower[*v] = rhs;
                x_upper[*v] = rhs;
                return;
            }
        }
        b.linear_row(form, 0.0, 0, rhs, rhs, site);
    } else {
        b.linear_row(form, -t_coef, 1, value, value, site);
    }
}

/// The default initial guess as q(s) and dq/ds: see [`crate::guess::default_profile`].
pub fn guess_profile(p: &Problem) -> Result<crate::guess::Profile, crate::guess::GuessError> {
    crate::guess::default_profile(p)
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
        for bi in 0..self.blocks.len() {
            let blk = &self.blocks[bi];
            let ni = blk.vars.len();
            Self::gather(&blk.vars, x, &mut self.local_x);
            Self::apply_premap(&blk.premap, &mut self.local_x, &mut self.local_tmp);
            let nw = blk.f.inputs();
            self.local_w.clear();
            self.local_w.extend(blk.rows.iter().map(|&r| lambda[r]));
            if blk.has_objective {
                self.local_w.push(objective_factor);
            }
            self.local_h.clear();
            self.local_h.resize(nw * (nw + 1) / 2, 0.0);
            match (&blk.f, &blk.fast) {
                (BlockFn::Point(pb), Some(plan)) => plan.hessian(
                    pb,
                    bi,
                    &self.local_x,
                    &self.local_w,
                    &mut self.local_h,
                    &mut self.fw,
                ),
                (BlockFn::Collision(cb), _) => cb.hessian_closed_form(
                    &self.local_x,
                    &self.local_w,
                    &mut self.local_h,
                    &mut self.kw,
                    &mut self.s1,
                    &mut self.s2,
                ),
                (BlockFn::Target(tb), _) => tb.hessian_closed_form(
                    &self.local_x,
                    &self.local_w,
                    &mut self.local_h,
                    &mut self.kw,
                ),
                _ => weighted_hessian(
                    &blk.f,
                    &self.local_x,
                    &self.local_w,
                    &mut self.local_h,
                    &mut self.s2,
                    &mut self.ad,
                ),
            }
            if let Some(forms) = &blk.premap {
                // H_x = A^T H_w A (packed lower triangles).
                self.local_tmp.clear();
                self.local_tmp.resize(ni * (ni + 1) / 2, 0.0);
                for a in 0..nw {
                    for b in 0..=a {
                        let h = self.local_h[a * (a + 1) / 2 + b];
                        if h == 0.0 {
                            continue;
                        }
                        // a > b stands for both (a, b) and (b, a) of the full H_w.
                        for &(m, ca) in &forms[a] {
                            for &(k, cb) in &forms[b] {
                                if a == b && m < k {
                                    continue;
                                }
                                let v = h * ca * cb;
                                let (i, j) = if m >= k { (m, k) } else { (k, m) };
                                self.local_tmp[i * (i + 1) / 2 + j] +=
                                    if a != b && m == k { 2.0 * v } else { v };
                            }
                        }
                    }
                }
                std::mem::swap(&mut self.local_h, &mut self.local_tmp);
            }
            for (k, &pos) in blk.hess_pos.iter().enumerate() {
                values[pos] += self.local_h[k];
            }
        }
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
    use crate::task::{build_problem, TaskSpec};
    use crate::Formulation;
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
        let mut p = build_problem(&spec, "case1.toml", &dir).expect("problem");
        p.method.formulation = f;
        p.method.intervals = intervals;
        let t = Transcription::new(p).expect("transcription");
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
            let (kept, blocks) = (t.fw.kept_points(), t.structured_blocks());
            assert!(
                kept > 0 && kept < blocks,
                "{f:?}: {kept} of {blocks} blocks kept"
            );
            // Jacobian entries reach 5e5 here (1/h^2 = 1.6e5): a step of 1e-5 keeps the
            // rounding of the differenced Jacobian (eps 5e5 / step) near 1e-5, and the
            // truncation in T (which enters as 1/T^2) below that; a wrong block would
            // be off by far more.
            let options = motus_solve::CheckOptions {
                step: 1e-5,
                ..Default::default()
            };
            let report = motus_solve::check_derivatives(&mut t, &x, &options).unwrap();
            assert!(report.hessian.is_some(), "{f:?}: no Hessian checked");
            assert!(
                report.passes(1e-4),
                "{f:?}: worst relative error {}",
                report.max_relative_error()
            );
        }
    }

    /// The point blocks' values by their structured plans (the f64 derivative passes)
    /// equal the blocks' own evaluation (the plain inverse dynamics) to rounding, for
    /// torque rows (differential inclusion), defect rows (direct collocation) and an
    /// effort objective.
    #[test]
    fn plan_values_equal_the_blocks_own_evaluation() {
        for f in [
            Formulation::DifferentialInclusion,
            Formulation::DirectCollocation,
        ] {
            let (mut t, x) = case1_with_effort(f, 10, |i| 0.05 * (i as f64).sin());
            let mut compared = 0;
            for bi in 0..t.blocks.len() {
                let blk = &t.blocks[bi];
                let (BlockFn::Point(pb), Some(plan)) = (&blk.f, &blk.fast) else {
                    continue;
                };
                let mut local = vec![];
                Transcription::gather(&blk.vars, &x, &mut local);
                let outputs = blk.f.outputs();
                let (mut by_plan, mut own) = (vec![0.0; outputs], vec![0.0; outputs]);
                assert!(plan.values(pb, bi, &local, &mut by_plan, &mut t.fw));
                blk.f.eval(&local, &mut own, &mut t.s0);
                let scale = own.iter().fold(1.0f64, |m, v| m.max(v.abs()));
                for (r, (a, b)) in by_plan.iter().zip(&own).enumerate() {
                    assert!(
                        (a - b).abs() <= 1e-12 * scale,
                        "{f:?} block {bi} row {r}: {a} vs {b}"
                    );
                }
                assert!(blk.has_objective, "{f:?} block {bi}: no effort output");
                assert!(
                    own.iter().all(|v| *v != 0.0),
                    "{f:?} block {bi}: a zero output"
                );
                compared += 1;
            }
            assert!(compared > 0, "{f:?}: no point block has a plan");
        }
    }
}
