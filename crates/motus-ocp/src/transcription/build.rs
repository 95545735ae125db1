//! Laying out a transcription: variables and their bounds, constraint rows (nonlinear
//! blocks and linear rows), and the sites every variable and row stands for.

use super::sites::{spacings, Family, PathBound, Site};
use super::{Layout, LinearRow, Slot, TranscriptionError};
use crate::blocks::collision::CollisionBlock;
use crate::blocks::contact::ContactBlock;
use crate::blocks::point::{PointBlock, PointFunction, PointOutputs};
use crate::blocks::shooting::ShootingBlock;
use crate::blocks::target::TargetBlock;
use crate::blocks::{Block, InputMap, LocalForm};
use crate::costs::Costs;
use crate::discretization::{Discretization, LinearForm, PointForms};
use crate::task::{FinalTime, Method, Problem, Term};
use motus_model::{ExternalForce, Model};
use std::collections::HashMap;
use std::sync::Arc;

/// Everything the layout produces, before the sparsity patterns.
pub(super) struct Laid {
    pub discretization: Option<Discretization>,
    pub layout: Layout,
    pub x_lower: Vec<f64>,
    pub x_upper: Vec<f64>,
    pub g_lower: Vec<f64>,
    pub g_upper: Vec<f64>,
    pub var_sites: Vec<Site>,
    pub row_sites: Vec<Site>,
    pub blocks: Vec<Slot>,
    pub linear: Vec<LinearRow>,
    pub objective_linear: Vec<(usize, f64)>,
    pub costs: Arc<Costs>,
    pub contact_forces: ContactForces,
}

/// Where the ground reaction forces are: every contact point as (contact, model point),
/// and at each evaluation point the contact points in contact there with the first of
/// their three force variables.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ContactForces {
    pub points: Vec<(usize, usize)>,
    pub at: Vec<Vec<(usize, usize)>>,
}

/// The final time of a fixed-time task, or the guess of a free one.
pub(super) fn t_value(p: &Problem) -> f64 {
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

fn slot(block: Box<dyn Block>, vars: Vec<usize>, rows: Vec<usize>) -> Slot {
    Slot {
        block,
        vars,
        rows,
        jac_pos: vec![],
        hess_pos: vec![],
    }
}

pub(super) fn lay_out(p: &Problem, method: &Method) -> Result<Laid, TranscriptionError> {
    let model: Arc<Model> = Arc::clone(&p.model);
    let loads: Arc<[ExternalForce]> = Arc::from(p.loads.as_slice());
    let costs = Arc::new(Costs::of_terms(&p.terms, &model, &p.initial_heights));
    let n = model.dof();
    let formulation = method.formulation();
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
    let mut blocks: Vec<Slot> = Vec::new();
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
    // Every contact point, as (contact, model point), in the task's order.
    let contact_points: Vec<(usize, usize)> = (p.contacts.iter().enumerate())
        .flat_map(|(c, contact)| contact.points.iter().map(move |&pt| (c, pt)))
        .collect();
    let discretization;
    let layout;
    let mut contact_forces = ContactForces {
        points: contact_points.clone(),
        at: Vec::new(),
    };

    if let Method::Shooting {
        intervals: nint,
        substeps,
    } = *method
    {
        if !p.contacts.is_empty() {
            return Err(TranscriptionError::Unsupported(
                "state variable elimination integrates the motion forward from the torques \
                 alone, with no ground reaction forces to solve for; contacts need dc or di"
                    .into(),
            ));
        }
        if !p.waypoints.is_empty() {
            return Err(TranscriptionError::Unsupported(
                "state variable elimination has no joint positions between its ends to impose \
                 `waypoints` on (the motion is integrated from the torques); waypoints need dc or di"
                    .into(),
            ));
        }
        if p.acceleration_bound.is_some()
            || !p.point_bounds.is_empty()
            || !p.collisions.is_empty()
            || p.velocity_bounds.iter().any(|v| v.is_finite())
        {
            return Err(TranscriptionError::Unsupported(
                "state variable elimination supports joint-position path bounds only; velocity, acceleration and end-effector path bounds need dc or di".into(),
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
            force_offset: n_vars,
            force_count: 0,
        };
        let bounded_joints: Vec<usize> = (0..n)
            .filter(|&j| p.q_bounds[j].0.is_finite() || p.q_bounds[j].1.is_finite())
            .collect();
        let block = ShootingBlock {
            model: Arc::clone(&model),
            loads: Arc::clone(&loads),
            costs: Arc::clone(&costs),
            q0: p.q0.clone(),
            qd0: p.qd0.clone(),
            q_final: p.q_final.clone(),
            qd_final: p.qd_final.clone(),
            targets: p.final_points.clone(),
            intervals: nint,
            substeps,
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
        blocks.push(slot(Box::new(block), (0..n_vars).collect(), rows));
        discretization = None;
    } else if let Method::Collocation {
        scheme, intervals, ..
    } = *method
    {
        let control_points = method.control_points().unwrap_or(0);
        let d = Discretization::new(scheme.kind(), n, intervals, control_points)?;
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
        let (tau_offset, tau_count) = if formulation == crate::Formulation::DirectCollocation {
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
        // Ground reaction forces of the points in contact at each evaluation point:
        // (x, y, z) world components, the normal one non-negative.
        let force_offset = n_vars;
        let mut forces_at: Vec<Vec<(usize, usize)>> = vec![Vec::new(); points];
        for (k, (pf, &w)) in d.points.iter().zip(&d.weights).enumerate() {
            for (cp, &(c, _)) in contact_points.iter().enumerate() {
                if p.contacts[c].active(pf.s) {
                    forces_at[k].push((cp, n_vars));
                    for axis in 0..3 {
                        x_lower.push(if axis == 2 { 0.0 } else { f64::NEG_INFINITY });
                        x_upper.push(f64::INFINITY);
                        var_sites.push(Site::path(Family::ContactForce(cp, axis), pf.s, w));
                    }
                    n_vars += 3;
                }
            }
        }
        layout = Layout {
            time: time_var,
            state_offset,
            state_count: d.state_variables,
            tau_offset,
            tau_count,
            force_offset,
            force_count: n_vars - force_offset,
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
        let mut point_blocks: Vec<(PointBlock, Vec<usize>, Vec<usize>)> = Vec::new();
        for (k, pf) in d.points.iter().enumerate() {
            let torques =
                formulation == crate::Formulation::DifferentialInclusion && torque_limited;
            let defects = formulation == crate::Formulation::DirectCollocation;
            let point_coords: Vec<(usize, usize)> = p
                .point_bounds
                .iter()
                .map(|pb| (pb.point, pb.axis))
                .collect();
            let objective_weight = has_integral.then_some(d.weights[k]);
            if !torques && !defects && point_coords.is_empty() && objective_weight.is_none() {
                continue;
            }
            let mut vars: Vec<usize> = time_var.into_iter().collect();
            vars.extend(pf.variables().into_iter().map(|v| v + state_offset));
            if defects {
                vars.extend((0..n).map(|j| tau_offset + k * n + j));
            }
            vars.extend(forces_at[k].iter().flat_map(|&(_, v)| v..v + 3));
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
            if defects {
                bounds.extend((0..n).map(|j| (0.0, 0.0, Family::Defect(j))));
            }
            bounds.extend(
                (p.point_bounds.iter().enumerate())
                    .map(|(r, pb)| (pb.lower, pb.upper, Family::PointBound(r))),
            );
            for (lo, hi, family) in bounds {
                rows.push(b.row(lo, hi, Site::path(family, pf.s, d.weights[k])));
            }
            // w = (q, q', q'', [T], [tau]) over the local variables.
            let mut forms: Vec<LocalForm> = Vec::with_capacity(4 * n + 1);
            forms.extend(pf.q.iter().map(to_local));
            forms.extend(pf.dq.iter().map(to_local));
            forms.extend(pf.ddq.iter().map(to_local));
            let time = time_var.map(|_| {
                forms.push(vec![(0, 1.0)]);
                forms.len() - 1
            });
            let tau = defects.then(|| {
                let start = forms.len();
                forms.extend((0..n).map(|j| vec![(local[&(tau_offset + k * n + j)], 1.0)]));
                start
            });
            let forces = forms.len();
            forms.extend(
                forces_at[k]
                    .iter()
                    .flat_map(|&(_, v)| (v..v + 3).map(|g| vec![(local[&g], 1.0)])),
            );
            let contacts = forces_at[k]
                .iter()
                .map(|&(cp, _)| {
                    let pt = &model.points[contact_points[cp].1];
                    (pt.link, pt.position)
                })
                .collect();
            let f = PointFunction {
                model: Arc::clone(&model),
                loads: Arc::clone(&loads),
                costs: Arc::clone(&costs),
                time,
                fixed_time: fixed_t,
                tau,
                contacts,
                forces,
                outputs: PointOutputs {
                    torques,
                    defects,
                    point_coords,
                    objective_weight,
                },
            };
            let previous = point_blocks.last().map(|(b, _, _)| b);
            let block = PointBlock::new(f, forms, vars.len(), point_blocks.len(), previous);
            point_blocks.push((block, vars, rows));
        }
        for (block, vars, rows) in point_blocks {
            blocks.push(slot(Box::new(block), vars, rows));
        }

        // Contacts: friction pyramids (linear) and the points held on the ground.
        for (k, (pf, &w)) in d.points.iter().zip(&d.weights).enumerate() {
            for &(cp, v) in &forces_at[k] {
                let contact = &p.contacts[contact_points[cp].0];
                let faces = p.ground.faces;
                let mu = contact.friction * (std::f64::consts::PI / faces as f64).cos();
                for face in 0..faces {
                    let angle = 2.0 * std::f64::consts::PI * face as f64 / faces as f64;
                    let terms = vec![(v, angle.cos()), (v + 1, angle.sin()), (v + 2, -mu)];
                    let site = Site::path(Family::Friction(cp, face), pf.s, w);
                    b.linear_row(terms, 0.0, 0, f64::NEG_INFINITY, 0.0, site);
                }
            }
        }
        contact_forces.at = forces_at.clone();
        let holds = super::contacts::holds(p, &contact_points, &d)?;
        for hold in holds {
            let k = hold.at;
            let (pf, w) = (&d.points[k], d.weights[k]);
            let mut forms: Vec<&LinearForm> = pf.q.iter().collect();
            if let Some(r) = hold.reference {
                forms.extend(d.points[r].q.iter());
            }
            let (vars, map) = kinematic_inputs_of(&forms, state_offset);
            let rows = (hold.rows.iter())
                .map(|&(cp, axis)| {
                    let site = Site::path(Family::ContactHold(cp, axis), pf.s, w);
                    b.row(0.0, 0.0, site)
                })
                .collect();
            let block = ContactBlock {
                model: Arc::clone(&model),
                rows: hold
                    .rows
                    .iter()
                    .map(|&(cp, axis)| (contact_points[cp].1, axis))
                    .collect(),
                hold: hold.hold,
                map,
            };
            blocks.push(slot(Box::new(block), vars, rows));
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
                let (vars, map) = kinematic_inputs(&pf.q, state_offset);
                let block = CollisionBlock {
                    model: Arc::clone(&model),
                    checks: p.collisions.clone(),
                    map: Some(map),
                };
                blocks.push(slot(Box::new(block), vars, rows));
            }
        }

        // Final end-effector targets.
        if !p.final_points.is_empty() {
            let rows = (0..3 * p.final_points.len())
                .map(|r| b.row(0.0, 0.0, Site::fixed(Family::Target(r))))
                .collect();
            let (vars, map) = kinematic_inputs(&d.end.q, state_offset);
            let block = TargetBlock {
                model: Arc::clone(&model),
                targets: p.final_points.clone(),
                map,
            };
            blocks.push(slot(Box::new(block), vars, rows));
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
        // Waypoints: q_j(s) = value at interior times.
        for (w, waypoint) in p.waypoints.iter().enumerate() {
            for &(j, value) in &waypoint.joints {
                let form = d.position_form_at(j, waypoint.s);
                equate(
                    &mut b,
                    &mut x_lower,
                    &mut x_upper,
                    shift(&form),
                    0.0,
                    value,
                    time_var,
                    fixed_t,
                    Site::fixed(Family::Waypoint(w)),
                );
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
            let at = |j: usize, what: PathBound| Site::path(Family::PathBound(j, what), pf.s, w);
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
        discretization = Some(d);
    } else {
        unreachable!("a method is shooting or collocation");
    }
    debug_assert_eq!(x_lower.len(), n_vars);
    for (lo, hi) in x_lower.iter().zip(&x_upper) {
        if lo > hi {
            return Err(TranscriptionError::Unsupported(
                "the bounds contradict each other (e.g. a boundary condition outside a path bound)"
                    .into(),
            ));
        }
    }
    Ok(Laid {
        discretization,
        layout,
        x_lower,
        x_upper,
        g_lower: b.g_lower,
        g_upper: b.g_upper,
        var_sites,
        row_sites: b.sites,
        blocks,
        linear: b.linear,
        objective_linear,
        costs,
        contact_forces,
    })
}

/// The variables (global, sorted) that joint-position forms use, and the map of q over
/// the positions of those variables: the inputs of a kinematic block.
fn kinematic_inputs(q: &[LinearForm], state_offset: usize) -> (Vec<usize>, InputMap) {
    let forms: Vec<&LinearForm> = q.iter().collect();
    kinematic_inputs_of(&forms, state_offset)
}

/// [`kinematic_inputs`] of forms given by reference (q at several points).
fn kinematic_inputs_of(q: &[&LinearForm], state_offset: usize) -> (Vec<usize>, InputMap) {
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
    let map = InputMap::new(forms, vars.len());
    (vars, map)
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
