//! Initial guesses: the inverse-kinematics posture at the final targets and the
//! default joint profile that ends there ([`crate::trajectory::Profile`]), computed
//! once per task by the solve driver and handed to each stage that starts cold.
//!
//! * Inverse kinematics ([`ik_posture`]), a static NLP in q solved by the solver
//!   the task names (`method.solver`) for the optimal control problem:
//!   ```text
//!   min_q  sum_j ((q_j - q0_j) / r_j)^2          r_j = range of joint j (1 if unbounded)
//!   s.t.   x_p(q) = x_p^target                    every final end-effector target (eq. 4)
//!          q_L <= q <= q_U                        joint limits and the task's joint bounds
//!          b_L <= x_p,axis(q) <= b_U              the task's end-effector path bounds
//!          d_c(q) >= margin                       the task's obstacle and self-collision checks
//!   ```
//!   The reference is the start posture q0 (not q^N) so that the guessed motion is as
//!   short as possible; dividing by the range makes radians and metres comparable.
//!   It is solved first with the limits moved a tenth of each range inwards
//!   ([`IK_LIMIT_MARGIN`], where the discomfort's limit penalties rise), and within the
//!   limits themselves when the targets need a joint closer to its limit.
//!   Jacobian rows of points from the analytic point Jacobians, of clearances by
//!   forward-mode AD; the Hessian of the Lagrangian by AD ([`crate::ad`]).
//! * The default profile ([`default_profile`]): from q0 to the IK posture (minimum-jerk
//!   when the task starts at rest and ends at rest or free), to `final.q`, or q0
//!   throughout; `guess = "auto"` (the default) falls back to q0 when the IK fails.

use crate::blocks::ad::{jacobian, AdBuffers, LocalFunction, Scratch, D1, D2};
use crate::blocks::collision::CollisionBlock;
use crate::blocks::kinematic::{point_rows_hessian, KinematicWork};
use crate::task::settle::Placed;
use crate::task::{GuessChoice, Problem};
use crate::trajectory::Profile;
use motus_model::dynamics::{center_of_mass, forward_kinematics, point_jacobian, point_position};
use motus_model::{Data, Model, Real};
use motus_solve::{EvalError, HessianMode, Nlp, NlpDims, NlpSolver, SolverOptions};
use std::sync::Arc;

/// Why a guess cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GuessError {
    #[error("the task has no final end-effector targets to solve the posture for")]
    NoTargets,
    #[error(
        "the inverse-kinematics guess failed: the IK solver found no posture that reaches the \
         final targets from {starts} start postures (status `{status}`; its last iterate is \
         {miss:.3e} m from a target, largest constraint violation {violation:.2e}); the targets \
         may be out of reach within the joint limits or blocked by obstacles, or the IK may not \
         converge from these starts; set `guess = \"linear\"` in [method] to start without it"
    )]
    Ik {
        status: String,
        miss: f64,
        violation: f64,
        starts: usize,
    },
}

impl GuessError {
    /// Whether the IK stopped on the time limit or a stop request rather than failed.
    pub fn out_of_time(&self) -> bool {
        matches!(self, GuessError::Ik { status, .. } if status == "max_time" || status == "user_stop")
    }
}

/// Tolerance on the target distance of an accepted IK posture, m.
const IK_TARGET_TOLERANCE: f64 = 1e-6;

/// Fraction of each bounded joint's range at either end that the IK posture keeps
/// clear of when the targets allow: the bands where the discomfort measure's limit
/// penalties rise (eq. 13). A guess inside them starts the solve at a steep, costly
/// posture it spends its first iterations leaving (docs/performance.md).
const IK_LIMIT_MARGIN: f64 = 0.1;

/// The posture closest to q0 (see the module doc) that reaches every final target.
pub fn ik_posture(p: &Problem, solver: &dyn NlpSolver) -> Result<Vec<f64>, GuessError> {
    ik_posture_with(p, solver, &SolverOptions::default())
}

/// [`ik_posture`] within the stop flag and time limit of `limits` (a solve's options).
/// A start where the Jacobian of the targets is singular (a straight arm) can keep the
/// solver from converging to a posture that exists, so it is tried again from starts
/// a little away from q0, then from the middle of the joint ranges.
pub fn ik_posture_with(
    p: &Problem,
    solver: &dyn NlpSolver,
    limits: &SolverOptions,
) -> Result<Vec<f64>, GuessError> {
    if p.final_points.is_empty() {
        return Err(GuessError::NoTargets);
    }
    let options = SolverOptions {
        tolerance: 1e-9,
        max_iterations: 500,
        hessian: HessianMode::Exact,
        stop: limits.stop.clone(),
        max_seconds: limits.max_seconds,
        ..SolverOptions::default()
    };
    let started = std::time::Instant::now();
    let starts = ik_starts(p);
    // From q0 within the margin first, then from every start within the joint limits.
    let attempts = std::iter::once((IK_LIMIT_MARGIN, &starts[0]))
        .chain(starts.iter().map(|start| (0.0, start)));
    let mut last = None;
    for (k, (margin, start)) in attempts.enumerate() {
        let mut opts = options.clone();
        if let Some(limit) = options.max_seconds {
            opts.max_seconds = Some(limit - started.elapsed().as_secs_f64());
        }
        let mut nlp = IkNlp::new(p, margin);
        nlp.start = start
            .iter()
            .zip(nlp.x_lower.iter().zip(&nlp.x_upper))
            .map(|(v, (lo, hi))| v.clamp(*lo, *hi))
            .collect();
        let solution = solver.solve(&mut nlp, &opts, &mut |_| {});
        let q = solution.x;
        let miss = if q.len() == p.model.dof() && q.iter().all(|v| v.is_finite()) {
            target_miss(p, &q)
        } else {
            f64::INFINITY
        };
        let within = q
            .iter()
            .zip(&p.q_bounds)
            .all(|(v, (lo, hi))| *v >= lo - 1e-9 && *v <= hi + 1e-9);
        if solution.status.is_success() && miss <= IK_TARGET_TOLERANCE && within {
            // The interior point may sit a hair outside a bound; put it back.
            let q: Vec<f64> = q
                .iter()
                .zip(&p.q_bounds)
                .map(|(v, (lo, hi))| v.clamp(*lo, *hi))
                .collect();
            return Ok(nearest_turn(p, q));
        }
        let out_of_time = matches!(
            solution.status,
            motus_solve::SolveStatus::UserStop | motus_solve::SolveStatus::MaxTime
        );
        last = Some(GuessError::Ik {
            status: solution.status.as_str().to_string(),
            miss,
            violation: solution.constraint_violation,
            // Start postures tried: q0's second attempt (k = 1) is the same posture.
            starts: k.max(1),
        });
        if out_of_time {
            break;
        }
    }
    Err(last.expect("at least one start"))
}

/// `q` with every revolute joint turned by whole turns to within half a turn of q0
/// where that stays within its bounds: the same posture (the kinematics repeat every
/// 2 pi), the shortest motion. From a singular start the IK can land turns away
/// (the straight arm: (24.9, -48.2) rad).
fn nearest_turn(p: &Problem, mut q: Vec<f64>) -> Vec<f64> {
    use std::f64::consts::TAU;
    for (j, v) in q.iter_mut().enumerate() {
        if p.model.joints[j].kind != motus_model::JointKind::Revolute {
            continue;
        }
        let turned = *v - TAU * ((*v - p.q0[j]) / TAU).round();
        let (lo, hi) = p.q_bounds[j];
        if turned >= lo && turned <= hi {
            *v = turned;
        }
    }
    q
}

/// The start postures of the IK: q0, q0 moved by 5 % of each joint's range (1 rad or
/// 1 m when unbounded) with alternating signs, the opposite move, and the middle of the
/// ranges (q0 where unbounded); all within the bounds.
fn ik_starts(p: &Problem) -> Vec<Vec<f64>> {
    let clamp = |q: Vec<f64>| -> Vec<f64> {
        q.iter()
            .zip(&p.q_bounds)
            .map(|(v, (lo, hi))| v.clamp(*lo, *hi))
            .collect()
    };
    let range = |(lo, hi): (f64, f64)| {
        let r = hi - lo;
        if r.is_finite() && r > 0.0 {
            r
        } else {
            1.0
        }
    };
    let moved = |sign: f64| {
        clamp(
            p.q0.iter()
                .zip(&p.q_bounds)
                .enumerate()
                .map(|(j, (v, b))| {
                    let s = if j % 2 == 0 { sign } else { -sign };
                    v + s * 0.05 * range(*b)
                })
                .collect(),
        )
    };
    let middle =
        p.q0.iter()
            .zip(&p.q_bounds)
            .map(|(v, (lo, hi))| {
                if lo.is_finite() && hi.is_finite() {
                    0.5 * (lo + hi)
                } else {
                    *v
                }
            })
            .collect();
    vec![clamp(p.q0.clone()), moved(1.0), moved(-1.0), clamp(middle)]
}

/// Largest distance of a final end-effector target from its point at posture q, m.
pub fn target_miss(p: &Problem, q: &[f64]) -> f64 {
    let mut data = Data::<f64>::new(&p.model);
    forward_kinematics(&p.model, &mut data, q);
    p.final_points
        .iter()
        .map(|&(pt, target)| {
            let point = &p.model.points[pt];
            let x = point_position(&data, point.link, &point.position).0;
            ((x[0] - target[0]).powi(2) + (x[1] - target[1]).powi(2) + (x[2] - target[2]).powi(2))
                .sqrt()
        })
        .fold(0.0, f64::max)
}

/// The profile a cold solve starts from, and why it is not the IK one `guess = "auto"`
/// asked for, if so: `"auto"` falls back to q0 when the IK fails, `"ik"` returns the
/// error. `solver` solves the IK, within the stop flag and time limit of `limits`.
pub fn default_profile(
    p: &Problem,
    guess: GuessChoice,
    solver: &dyn NlpSolver,
    limits: &SolverOptions,
) -> Result<(Profile, Option<GuessError>), GuessError> {
    let linear = |end: Vec<f64>| Profile {
        start: p.q0.clone(),
        end,
        via: Vec::new(),
        rest_to_rest: false,
    };
    if !p.waypoints.is_empty() {
        let end = p.q_final.as_deref().unwrap_or(&p.q0);
        return Ok((
            through_waypoints(p, end, guess != GuessChoice::Linear),
            None,
        ));
    }
    if let Some(qf) = &p.q_final {
        return Ok((linear(qf.clone()), None));
    }
    if guess == GuessChoice::Linear || p.final_points.is_empty() {
        return Ok((linear(p.q0.clone()), None));
    }
    let end = match ik_posture_with(p, solver, limits) {
        Ok(q) => q,
        // Out of time is not a failed IK: the solve then stops at once, `max_time`.
        Err(e) if guess == GuessChoice::Ik && !e.out_of_time() => return Err(e),
        // `auto`: a task whose targets no posture reaches is the solver's to report.
        Err(e) => return Ok((linear(p.q0.clone()), Some(e))),
    };
    let at_rest = |v: &[f64]| v.iter().all(|x| *x == 0.0);
    let rest_to_rest = at_rest(&p.qd0) && p.qd_final.as_deref().is_none_or(at_rest);
    let profile = Profile {
        start: p.q0.clone(),
        end,
        via: Vec::new(),
        rest_to_rest,
    };
    Ok((profile, None))
}

/// How far a waypoint guess may leave a held contact point, m (a start, not a solution).
const WAYPOINT_GUESS_MISS: f64 = 1e-3;

/// A profile from q0 to `end` through a posture at each waypoint: the posture of the
/// straight profile there with the waypoint's joints at their values, moved the least
/// (minimum-norm Gauss-Newton steps of the other joints that carry a held point) that
/// keeps the points of the contacts that touch the ground at the start and then where
/// they are at q0, with the centre of mass over the same point of the floor (started a
/// tenth of each joint's range inside its limits, each step put back inside them); the
/// waypoint's values alone where no such posture is found. Piecewise linear, or with
/// `smooth` and a task that starts and ends at rest, a minimum-jerk blend on every piece
/// (at rest at the waypoints too).
fn through_waypoints(p: &Problem, end: &[f64], smooth: bool) -> Profile {
    let model = &p.model;
    let mut data = motus_model::Data::<f64>::new(model);
    forward_kinematics(model, &mut data, &p.q0);
    let held_at = |s: f64| -> Vec<(Placed, usize, f64)> {
        let mut rows = Vec::new();
        for c in p.contacts.iter().filter(|c| c.active(0.0) && c.active(s)) {
            for &pt in &c.points {
                let point = &model.points[pt];
                let x = point_position(&data, point.link, &point.position).0;
                rows.extend((0..3).map(|axis| (Placed::Point(pt), axis, x[axis])));
            }
        }
        // Balanced as at the start: the centre of mass over the same point of the
        // floor (else the nearest posture leans forward on its ankles, knees straight).
        if !rows.is_empty() {
            let com = center_of_mass(model, &data).0;
            rows.extend((0..2).map(|axis| (Placed::CenterOfMass, axis, com[axis])));
        }
        rows
    };
    let via = p
        .waypoints
        .iter()
        .map(|w| {
            let mut q: Vec<f64> =
                p.q0.iter()
                    .zip(end)
                    .map(|(a, b)| a + w.s * (b - a))
                    .collect();
            for &(j, v) in &w.joints {
                q[j] = v;
            }
            let plain = q.clone();
            let rows = held_at(w.s);
            // Only the joints that carry a held point move (for feet: the legs and the
            // floating base), the rest of the body keeps its posture.
            let mut carries = vec![false; model.dof()];
            for &(what, _, _) in &rows {
                if let Placed::Point(pt) = what {
                    let mut k = Some(model.points[pt].link);
                    while let Some(j) = k {
                        carries[j] = true;
                        k = model.joints[j].parent;
                    }
                }
            }
            let fixed: Vec<usize> = (0..model.dof())
                .filter(|&j| !carries[j] || w.joints.iter().any(|&(k, _)| k == j))
                .collect();
            // From a straight knee the steps cannot tell bending from hyperextending it
            // (the leg's length changes with the square of the angle): start with every
            // free joint at least a tenth of its range inside its limits.
            for (j, v) in q.iter_mut().enumerate() {
                let joint = &model.joints[j];
                let margin = 0.1 * (joint.q_upper - joint.q_lower);
                if !fixed.contains(&j) && margin.is_finite() && margin > 0.0 {
                    *v = v.clamp(joint.q_lower + margin, joint.q_upper - margin);
                }
            }
            let miss = crate::task::settle::place_points(model, &mut q, &rows, &fixed, true);
            let within = crate::task::settle::check_limits(model, &q).is_ok();
            (
                w.s,
                if miss <= WAYPOINT_GUESS_MISS && within {
                    q
                } else {
                    plain
                },
            )
        })
        .collect();
    let at_rest = |v: &[f64]| v.iter().all(|x| *x == 0.0);
    Profile {
        start: p.q0.clone(),
        end: end.to_vec(),
        via,
        rest_to_rest: smooth && at_rest(&p.qd0) && p.qd_final.as_deref().is_some_and(at_rest),
    }
}

/// Per final target and world axis, the point's coordinate when it does not depend on
/// q (its Jacobian row vanishes at q0 and at three postures far from it), else `None`.
fn constant_coordinates(p: &Problem) -> Vec<[Option<f64>; 3]> {
    let n = p.model.dof();
    let probes: Vec<Vec<f64>> = (0..4)
        .map(|k| {
            (0..n)
                .map(|j| p.q0[j] + 0.7 * (k as f64 * (j as f64 + 1.3)).sin())
                .collect()
        })
        .collect();
    let mut data = Data::<f64>::new(&p.model);
    let mut jac = vec![0.0; 3 * n];
    let mut moves = vec![[false; 3]; p.final_points.len()];
    for q in &probes {
        forward_kinematics(&p.model, &mut data, q);
        for (k, &(pt, _)) in p.final_points.iter().enumerate() {
            let point = &p.model.points[pt];
            point_jacobian(&p.model, &data, point.link, &point.position, &mut jac);
            for (axis, m) in moves[k].iter_mut().enumerate() {
                *m |= jac[axis * n..(axis + 1) * n].iter().any(|v| *v != 0.0);
            }
        }
    }
    forward_kinematics(&p.model, &mut data, &p.q0);
    p.final_points
        .iter()
        .zip(&moves)
        .map(|(&(pt, _), m)| {
            let point = &p.model.points[pt];
            let x = point_position(&data, point.link, &point.position).0;
            [0, 1, 2].map(|a| (!m[a]).then_some(x[a]))
        })
        .collect()
}

/// The NLP of [`ik_posture`]: variables q, rows (targets x, y, z per point), (path
/// bounds), (clearances).
struct IkNlp {
    rows: IkRows,
    reference: Vec<f64>,
    weights: Vec<f64>,
    start: Vec<f64>,
    x_lower: Vec<f64>,
    x_upper: Vec<f64>,
    g_lower: Vec<f64>,
    g_upper: Vec<f64>,
    jac_structure: Vec<(usize, usize)>,
    hess_structure: Vec<(usize, usize)>,
    data: Data<f64>,
    kw: KinematicWork,
    s0: Scratch<f64>,
    s1: Scratch<D1>,
    s2: Scratch<D2>,
    ad: AdBuffers,
    point_jac: Vec<f64>,
    values: Vec<f64>,
    collision_jac: Vec<f64>,
}

/// The constraint functions of the IK, generic over the scalar (for AD).
struct IkRows {
    /// (link, local position, axis) of each point row; targets first.
    points: Vec<(usize, [f64; 3], usize)>,
    collisions: CollisionBlock,
    model: Arc<Model>,
}

impl LocalFunction for IkRows {
    fn inputs(&self) -> usize {
        self.model.dof()
    }
    fn outputs(&self) -> usize {
        self.points.len() + self.collisions.checks.len()
    }
    fn eval<S: Real>(&self, x: &[S], out: &mut [S], sc: &mut Scratch<S>) {
        forward_kinematics(&self.model, &mut sc.data, x);
        for (o, &(link, pos, axis)) in out.iter_mut().zip(&self.points) {
            *o = point_position(&sc.data, link, &pos).0[axis];
        }
        let np = self.points.len();
        if !self.collisions.checks.is_empty() {
            self.collisions.eval(x, &mut out[np..], sc);
        }
    }
}

impl IkNlp {
    /// The IK within the joint bounds moved inwards by `margin` of each finite range.
    fn new(p: &Problem, margin: f64) -> Self {
        let n = p.model.dof();
        let mut points = Vec::new();
        let (mut g_lower, mut g_upper) = (Vec::new(), Vec::new());
        let constant = constant_coordinates(p);
        for (k, &(pt, target)) in p.final_points.iter().enumerate() {
            let point = &p.model.points[pt];
            for (axis, &t) in target.iter().enumerate() {
                // A row with no gradient anywhere (z of a planar arm) breaks the
                // constraint qualification of every posture; met, it says nothing.
                if let Some(v) = constant[k][axis] {
                    if (v - t).abs() <= IK_TARGET_TOLERANCE {
                        continue;
                    }
                }
                points.push((point.link, point.position, axis));
                g_lower.push(t);
                g_upper.push(t);
            }
        }
        for b in &p.point_bounds {
            let point = &p.model.points[b.point];
            points.push((point.link, point.position, b.axis));
            g_lower.push(b.lower);
            g_upper.push(b.upper);
        }
        for _ in &p.collisions {
            g_lower.push(p.collision_margin);
            g_upper.push(f64::INFINITY);
        }
        let collisions = CollisionBlock {
            model: Arc::clone(&p.model),
            checks: p.collisions.clone(),
            map: None,
        };
        let rows = IkRows {
            points,
            collisions,
            model: Arc::clone(&p.model),
        };
        let m = rows.outputs();
        let jac_structure = (0..m).flat_map(|r| (0..n).map(move |c| (r, c))).collect();
        let hess_structure = (0..n).flat_map(|i| (0..=i).map(move |j| (i, j))).collect();
        let (x_lower, x_upper): (Vec<f64>, Vec<f64>) = p
            .q_bounds
            .iter()
            .map(|&(lo, hi)| {
                let inset = margin * (hi - lo);
                if inset.is_finite() {
                    (lo + inset, hi - inset)
                } else {
                    (lo, hi)
                }
            })
            .unzip();
        let weights = p
            .q_bounds
            .iter()
            .map(|&(lo, hi)| {
                let r = hi - lo;
                if r.is_finite() && r > 0.0 {
                    1.0 / (r * r)
                } else {
                    1.0
                }
            })
            .collect();
        let start =
            p.q0.iter()
                .zip(&p.q_bounds)
                .map(|(v, (lo, hi))| v.clamp(*lo, *hi))
                .collect();
        let np = rows.points.len();
        Self {
            reference: p.q0.clone(),
            weights,
            start,
            x_lower,
            x_upper,
            g_lower,
            g_upper,
            jac_structure,
            hess_structure,
            data: Data::new(&p.model),
            kw: KinematicWork::new(&p.model),
            s0: Scratch::new(&p.model),
            s1: Scratch::new(&p.model),
            s2: Scratch::new(&p.model),
            ad: AdBuffers::default(),
            point_jac: vec![0.0; 3 * n],
            values: vec![0.0; m - np],
            collision_jac: vec![0.0; (m - np) * n],
            rows,
        }
    }

    fn n(&self) -> usize {
        self.reference.len()
    }
}

fn finite(values: &[f64]) -> Result<(), EvalError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(EvalError("non-finite kinematics".into()))
    }
}

impl Nlp for IkNlp {
    fn dims(&self) -> NlpDims {
        NlpDims {
            variables: self.n(),
            constraints: self.g_lower.len(),
            jacobian_nonzeros: self.jac_structure.len(),
            hessian_nonzeros: self.hess_structure.len(),
        }
    }
    fn bounds(&self, xl: &mut [f64], xu: &mut [f64], gl: &mut [f64], gu: &mut [f64]) {
        xl.copy_from_slice(&self.x_lower);
        xu.copy_from_slice(&self.x_upper);
        gl.copy_from_slice(&self.g_lower);
        gu.copy_from_slice(&self.g_upper);
    }
    fn initial_point(&self, x: &mut [f64]) {
        x.copy_from_slice(&self.start);
    }
    fn jacobian_structure(&self) -> &[(usize, usize)] {
        &self.jac_structure
    }
    fn hessian_structure(&self) -> Option<&[(usize, usize)]> {
        Some(&self.hess_structure)
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        let f = (0..self.n())
            .map(|j| self.weights[j] * (x[j] - self.reference[j]).powi(2))
            .sum::<f64>();
        finite(&[f])?;
        Ok(f)
    }
    fn gradient(&mut self, x: &[f64], gradient: &mut [f64]) -> Result<(), EvalError> {
        for j in 0..self.n() {
            gradient[j] = 2.0 * self.weights[j] * (x[j] - self.reference[j]);
        }
        finite(gradient)
    }
    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        self.rows.eval(x, g, &mut self.s0);
        finite(g)
    }
    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> Result<(), EvalError> {
        let n = self.n();
        let model = &*self.rows.model;
        forward_kinematics(model, &mut self.data, x);
        for (r, &(link, pos, axis)) in self.rows.points.iter().enumerate() {
            point_jacobian(model, &self.data, link, &pos, &mut self.point_jac);
            values[r * n..(r + 1) * n].copy_from_slice(&self.point_jac[axis * n..(axis + 1) * n]);
        }
        let np = self.rows.points.len();
        if !self.rows.collisions.checks.is_empty() {
            jacobian(
                &self.rows.collisions,
                x,
                &mut self.values,
                &mut self.collision_jac,
                &mut self.s1,
                &mut self.ad,
            );
            values[np * n..].copy_from_slice(&self.collision_jac);
        }
        finite(values)
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        objective_factor: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        values.iter_mut().for_each(|v| *v = 0.0);
        let np = self.rows.points.len();
        let model = &*self.rows.model;
        point_rows_hessian(
            model,
            &self.rows.points,
            x,
            &lambda[..np],
            values,
            &mut self.kw,
        );
        if !self.rows.collisions.checks.is_empty() {
            self.rows.collisions.hessian_closed_form(
                x,
                &lambda[np..],
                values,
                &mut self.kw,
                &mut self.s1,
                &mut self.s2,
            );
        }
        for j in 0..self.n() {
            values[j * (j + 1) / 2 + j] += 2.0 * objective_factor * self.weights[j];
        }
        finite(values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blocks::ad::weighted_hessian;
    use crate::task::load_task;
    use std::path::Path;

    /// The closed-form IK Hessian (targets and collision clearances) equals the generic
    /// hyper-dual AD of the same rows.
    #[test]
    fn closed_form_ik_hessian_equals_the_generic_ad() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../examples/upper-body/reach-around-obstacle.toml");
        let task = load_task(&path, &Default::default()).expect("example task");
        let mut nlp = IkNlp::new(&task.problem, 0.0);
        assert!(!nlp.rows.collisions.checks.is_empty() && !nlp.rows.points.is_empty());
        let n = nlp.n();
        let x: Vec<f64> = (0..n).map(|j| 0.3 * ((j as f64) * 1.7).sin()).collect();
        let m = nlp.g_lower.len();
        let lambda: Vec<f64> = (0..m).map(|r| ((r as f64) * 0.9).cos()).collect();
        let mut closed = vec![0.0; nlp.hess_structure.len()];
        nlp.hessian_values(&x, 0.0, &lambda, &mut closed).unwrap();
        let mut generic = vec![0.0; closed.len()];
        weighted_hessian(
            &nlp.rows,
            &x,
            &lambda,
            &mut generic,
            &mut nlp.s2,
            &mut nlp.ad,
        );
        let scale = generic.iter().fold(1.0f64, |a, v| a.max(v.abs()));
        for (k, (c, g)) in closed.iter().zip(&generic).enumerate() {
            assert!((c - g).abs() <= 1e-10 * scale, "entry {k}: {c} vs {g}");
        }
    }
}
