//! Closed-form derivatives of the kinematic blocks ([`CollisionBlock`] clearances and
//! [`TargetBlock`] end-effector targets) over the joint values q.
//!
//! Every output is a function of a few world points fixed on links,
//! `y_r = f_r(x_1(q), ..., x_P(q))`, so by the chain rule
//!
//! ```text
//! dy_r/dq          = sum_k (df_r/dx_k) J_k
//! d^2 (w . y)/dq^2 = sum_{k,l} J_k^T (d^2 (w . f)/dx_k dx_l) J_l + sum_k d^2 (g_k . x_k)/dq^2,
//!                    g_k = d (w . f)/dx_k
//! ```
//!
//! with J_k the point Jacobians ([`point_jacobian`]) and the last term in closed form
//! ([`point_weighted_hessian_add`]). The derivatives of f over the (at most 12) point
//! coordinates of one collision check come from forward-mode AD ([`crate::ad`]); a
//! target is `f = x - target`, whose second derivative vanishes. Forward kinematics thus
//! runs once, on f64, instead of once per Hessian entry on hyper-dual numbers: on the
//! 30-DOF reach that was 465 kinematics passes per evaluation point. The generic
//! [`LocalFunction`] implementations of the blocks stay as the reference.

use crate::ad::{jacobian, weighted_hessian, AdBuffers, LocalFunction, Scratch, D1, D2};
use crate::blocks::TargetBlock;
use crate::collision::{shape_distance, CollisionBlock, CollisionCheck, WorldShape};
use motus_model::derivatives::point_weighted_hessian_add;
use motus_model::dynamics::{forward_kinematics, point_jacobian, point_position};
use motus_model::spatial::{Real, V3};
use motus_model::{Data, Model, Shape};

/// Most shape points one check depends on: two capsules.
const MAX_POINTS: usize = 4;

/// Scratch space of the closed-form path, one per transcription.
pub struct KinematicWork {
    data: Data<f64>,
    /// Point Jacobians of one check (or of the targets), 3 x n each, row-major.
    jac: Vec<f64>,
    /// World coordinates of the check's points.
    coords: Vec<f64>,
    /// df/dx of one check, and its packed Hessian.
    grad: Vec<f64>,
    hess: Vec<f64>,
    /// D J of one check, (3 points) x n.
    dj: Vec<f64>,
    /// The n x n Hessian over q, full.
    hq: Vec<f64>,
    ad: AdBuffers,
}

impl KinematicWork {
    pub fn new(model: &Model) -> Self {
        let n = model.dof();
        Self {
            data: Data::new(model),
            jac: vec![0.0; 3 * n * MAX_POINTS],
            coords: Vec::with_capacity(3 * MAX_POINTS),
            grad: Vec::with_capacity(3 * MAX_POINTS),
            hess: Vec::with_capacity(78),
            dj: vec![0.0; 3 * n * MAX_POINTS],
            hq: vec![0.0; n * n],
            ad: AdBuffers::default(),
        }
    }
}

/// The core points of a shape in its link's frame: a sphere's centre, a capsule's ends.
fn shape_points(shape: &Shape) -> ([f64; 3], Option<[f64; 3]>) {
    match shape {
        Shape::Sphere { center, .. } => (*center, None),
        Shape::Capsule { a, b, .. } => (*a, Some(*b)),
    }
}

/// The points (link, link-frame position) a check depends on, written into `out`.
fn check_points(
    model: &Model,
    check: &CollisionCheck,
    out: &mut [(usize, [f64; 3]); MAX_POINTS],
) -> usize {
    let mut count = 0;
    let mut push = |link: usize, k: usize| {
        let (a, b) = shape_points(&model.links[link].shapes[k]);
        out[count] = (link, a);
        count += 1;
        if let Some(b) = b {
            out[count] = (link, b);
            count += 1;
        }
    };
    match *check {
        CollisionCheck::LinkObstacle { link, shape, .. } => push(link, shape),
        CollisionCheck::SelfPair {
            link_a,
            shape_a,
            link_b,
            shape_b,
        } => {
            push(link_a, shape_a);
            push(link_b, shape_b);
        }
    }
    count
}

/// The clearance of one check as a function of the world coordinates of its points
/// (3 per point, in [`check_points`] order).
struct CheckDistance<'a> {
    model: &'a Model,
    check: &'a CollisionCheck,
    inputs: usize,
}

impl CheckDistance<'_> {
    fn shape<S: Real>(&self, link: usize, k: usize, x: &[S]) -> (WorldShape<S>, usize) {
        let at = |i: usize| V3([x[i], x[i + 1], x[i + 2]]);
        match self.model.links[link].shapes[k] {
            Shape::Sphere { radius, .. } => (
                WorldShape::Sphere {
                    center: at(0),
                    radius,
                },
                3,
            ),
            Shape::Capsule { radius, .. } => (
                WorldShape::Capsule {
                    a: at(0),
                    b: at(3),
                    radius,
                },
                6,
            ),
        }
    }
}

impl LocalFunction for CheckDistance<'_> {
    fn inputs(&self) -> usize {
        self.inputs
    }
    fn outputs(&self) -> usize {
        1
    }
    fn eval<S: Real>(&self, x: &[S], out: &mut [S], _: &mut Scratch<S>) {
        out[0] = match self.check {
            CollisionCheck::LinkObstacle {
                link,
                shape,
                obstacle,
            } => shape_distance(&self.shape(*link, *shape, x).0, &obstacle.world()),
            CollisionCheck::SelfPair {
                link_a,
                shape_a,
                link_b,
                shape_b,
            } => {
                let (a, used) = self.shape(*link_a, *shape_a, x);
                let (b, _) = self.shape(*link_b, *shape_b, &x[used..]);
                shape_distance(&a, &b)
            }
        };
    }
}

/// Start in [`KinematicWork::jac`] of the Jacobian row of point coordinate `c`
/// (point c / 3, axis c % 3).
fn row_of(c: usize, n: usize) -> usize {
    (c / 3) * 3 * n + (c % 3) * n
}

/// Packed lower-triangle index of (i, j), i >= j.
fn packed(i: usize, j: usize) -> usize {
    i * (i + 1) / 2 + j
}

impl CollisionBlock {
    /// The points of one check (into `points`), their world coordinates (into
    /// `kw.coords`) and Jacobians (into `kw.jac`); returns how many. Needs forward
    /// kinematics in `kw.data`.
    fn prepare(
        &self,
        check: &CollisionCheck,
        kw: &mut KinematicWork,
        points: &mut [(usize, [f64; 3]); MAX_POINTS],
    ) -> usize {
        let model = &self.problem.model;
        let n = model.dof();
        let count = check_points(model, check, points);
        kw.coords.clear();
        for (k, (link, p)) in points[..count].iter().enumerate() {
            let x = point_position(&kw.data, *link, p);
            kw.coords.extend_from_slice(&x.0);
            point_jacobian(
                model,
                &kw.data,
                *link,
                p,
                &mut kw.jac[3 * n * k..3 * n * (k + 1)],
            );
        }
        count
    }

    /// Values and Jacobian (outputs x n, row-major) at q, in closed form.
    pub fn jacobian_closed_form(
        &self,
        q: &[f64],
        values: &mut [f64],
        jac: &mut [f64],
        kw: &mut KinematicWork,
        scratch: &mut Scratch<D1>,
    ) {
        let model = &self.problem.model;
        let n = model.dof();
        forward_kinematics(model, &mut kw.data, q);
        let mut points = [(0, [0.0; 3]); MAX_POINTS];
        for (r, check) in self.pairs.iter().enumerate() {
            let count = self.prepare(check, kw, &mut points);
            let f = CheckDistance {
                model,
                check,
                inputs: 3 * count,
            };
            kw.grad.resize(3 * count, 0.0);
            let mut value = [0.0];
            jacobian(
                &f,
                &kw.coords,
                &mut value,
                &mut kw.grad,
                scratch,
                &mut kw.ad,
            );
            values[r] = value[0];
            let row = &mut jac[r * n..(r + 1) * n];
            row.iter_mut().for_each(|v| *v = 0.0);
            for (c, &g) in kw.grad.iter().enumerate() {
                if g != 0.0 {
                    let jr = &kw.jac[row_of(c, n)..][..n];
                    row.iter_mut().zip(jr).for_each(|(v, j)| *v += g * j);
                }
            }
        }
    }

    /// Adds the Hessian of `sum_r weights[r] y_r` over q into `hess` (packed lower
    /// triangle, n (n + 1) / 2), in closed form.
    pub fn hessian_closed_form(
        &self,
        q: &[f64],
        weights: &[f64],
        hess: &mut [f64],
        kw: &mut KinematicWork,
        s1: &mut Scratch<D1>,
        s2: &mut Scratch<D2>,
    ) {
        let model = &self.problem.model;
        let n = model.dof();
        forward_kinematics(model, &mut kw.data, q);
        kw.hq.iter_mut().for_each(|v| *v = 0.0);
        let mut points = [(0, [0.0; 3]); MAX_POINTS];
        for (check, &w) in self.pairs.iter().zip(weights) {
            if w == 0.0 {
                continue;
            }
            let count = self.prepare(check, kw, &mut points);
            let m = 3 * count;
            let f = CheckDistance {
                model,
                check,
                inputs: m,
            };
            kw.grad.resize(m, 0.0);
            let mut value = [0.0];
            jacobian(&f, &kw.coords, &mut value, &mut kw.grad, s1, &mut kw.ad);
            kw.hess.clear();
            kw.hess.resize(m * (m + 1) / 2, 0.0);
            weighted_hessian(&f, &kw.coords, &[w], &mut kw.hess, s2, &mut kw.ad);
            // sum_a J_a^T (D J)_a over the point coordinates a: D J first, m x n.
            kw.dj.clear();
            kw.dj.resize(m * n, 0.0);
            for a in 0..m {
                for b in 0..m {
                    let d = kw.hess[packed(a.max(b), a.min(b))];
                    if d != 0.0 {
                        let jb = &kw.jac[row_of(b, n)..][..n];
                        let out = &mut kw.dj[a * n..(a + 1) * n];
                        out.iter_mut().zip(jb).for_each(|(o, &j)| *o += d * j);
                    }
                }
            }
            for a in 0..m {
                let ja = &kw.jac[row_of(a, n)..][..n];
                let dja = &kw.dj[a * n..(a + 1) * n];
                for (i, &ji) in ja.iter().enumerate() {
                    if ji != 0.0 {
                        let row = &mut kw.hq[i * n..(i + 1) * n];
                        row.iter_mut().zip(dja).for_each(|(h, &v)| *h += ji * v);
                    }
                }
            }
            for (k, (link, p)) in points[..count].iter().enumerate() {
                let g = [
                    w * kw.grad[3 * k],
                    w * kw.grad[3 * k + 1],
                    w * kw.grad[3 * k + 2],
                ];
                point_weighted_hessian_add(model, &kw.data, *link, p, &g, &mut kw.hq);
            }
        }
        add_packed(&kw.hq, n, hess);
    }
}

/// Adds the lower triangle of a full symmetric n x n matrix into a packed one.
fn add_packed(full: &[f64], n: usize, packed_out: &mut [f64]) {
    for i in 0..n {
        for j in 0..=i {
            packed_out[packed(i, j)] += full[i * n + j];
        }
    }
}

impl TargetBlock {
    /// Values and Jacobian (3 rows per target, x n) at q, in closed form.
    pub fn jacobian_closed_form(
        &self,
        q: &[f64],
        values: &mut [f64],
        jac: &mut [f64],
        kw: &mut KinematicWork,
    ) {
        let model = &self.problem.model;
        let n = model.dof();
        forward_kinematics(model, &mut kw.data, q);
        for (k, (point, target)) in self.problem.final_points.iter().enumerate() {
            let pt = &model.points[*point];
            let x = point_position(&kw.data, pt.link, &pt.position);
            for a in 0..3 {
                values[3 * k + a] = x.0[a] - target[a];
            }
            point_jacobian(
                model,
                &kw.data,
                pt.link,
                &pt.position,
                &mut jac[3 * n * k..3 * n * (k + 1)],
            );
        }
    }

    /// Adds the Hessian of `sum_r weights[r] y_r` over q into `hess` (packed lower
    /// triangle), in closed form.
    pub fn hessian_closed_form(
        &self,
        q: &[f64],
        weights: &[f64],
        hess: &mut [f64],
        kw: &mut KinematicWork,
    ) {
        let model = &self.problem.model;
        let points = self
            .problem
            .final_points
            .iter()
            .enumerate()
            .map(|(k, (point, _))| {
                let pt = &model.points[*point];
                let g = [weights[3 * k], weights[3 * k + 1], weights[3 * k + 2]];
                (pt.link, pt.position, g)
            });
        add_point_hessians(model, q, points, hess, kw);
    }
}

/// Adds the Hessian over q of sum_r weights[r] x_r into `hess` (packed lower
/// triangle), each x_r the world coordinate `axis` of the point `position` fixed on
/// `link`: the rows of the inverse-kinematics posture ([`crate::guess`]).
pub fn point_rows_hessian(
    model: &Model,
    rows: &[(usize, [f64; 3], usize)],
    q: &[f64],
    weights: &[f64],
    hess: &mut [f64],
    kw: &mut KinematicWork,
) {
    let points = rows
        .iter()
        .zip(weights)
        .map(|(&(link, position, axis), &w)| {
            let mut g = [0.0; 3];
            g[axis] = w;
            (link, position, g)
        });
    add_point_hessians(model, q, points, hess, kw);
}

/// Adds sum_k d^2 (g_k . x_k)/dq^2 over points x_k (link, position in its frame) into
/// `hess` (packed lower triangle).
fn add_point_hessians(
    model: &Model,
    q: &[f64],
    points: impl Iterator<Item = (usize, [f64; 3], [f64; 3])>,
    hess: &mut [f64],
    kw: &mut KinematicWork,
) {
    forward_kinematics(model, &mut kw.data, q);
    kw.hq.iter_mut().for_each(|v| *v = 0.0);
    for (link, position, g) in points {
        if g != [0.0; 3] {
            point_weighted_hessian_add(model, &kw.data, link, &position, &g, &mut kw.hq);
        }
    }
    add_packed(&kw.hq, model.dof(), hess);
}
