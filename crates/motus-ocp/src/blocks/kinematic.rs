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
//! coordinates of a check between spheres and capsules are closed-form too, by the
//! envelope theorem over the closest pair ([`core_distance_derivatives`]); checks
//! against boxes use forward-mode AD ([`crate::ad`]). A target is `f = x - target`,
//! whose second derivative vanishes. Forward kinematics thus
//! runs once, on f64, instead of once per Hessian entry on hyper-dual numbers: on the
//! 30-DOF reach that was 465 kinematics passes per evaluation point. The generic
//! [`LocalFunction`] implementations of the blocks stay as the reference.

use super::ad::{AdBuffers, Scratch, D1, D2};
use super::{BlockScratch, InputMap};
use motus_model::derivatives::point_weighted_hessian_add;
use motus_model::dynamics::forward_kinematics;
use motus_model::{Data, Model};

/// Most shape points one check depends on: two capsules.
pub(super) const MAX_POINTS: usize = 4;

/// Scratch space of the closed-form path, one per transcription.
pub struct KinematicWork {
    pub(super) data: Data<f64>,
    /// Point Jacobians of one check (or of the targets), 3 x n each, row-major.
    pub(super) jac: Vec<f64>,
    /// World coordinates of the check's points.
    pub(super) coords: Vec<f64>,
    /// df/dx of one check, and its packed Hessian.
    pub(super) grad: Vec<f64>,
    pub(super) hess: Vec<f64>,
    /// D J of one check, (3 points) x n.
    pub(super) dj: Vec<f64>,
    /// The n x n Hessian over q, full.
    pub(super) hq: Vec<f64>,
    pub(super) ad: AdBuffers,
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

/// The scratch space of the kinematic blocks: the closed-form path's, a workspace per
/// scalar type, and the function's inputs (q), Jacobian and Hessian behind the map.
pub struct KinematicScratch {
    pub kw: KinematicWork,
    pub s0: Scratch<f64>,
    pub s1: Scratch<D1>,
    pub s2: Scratch<D2>,
    pub q: Vec<f64>,
    pub jq: Vec<f64>,
    pub hq: Vec<f64>,
}

impl BlockScratch for KinematicScratch {
    fn new(model: &Model) -> Self {
        Self {
            kw: KinematicWork::new(model),
            s0: Scratch::new(model),
            s1: Scratch::new(model),
            s2: Scratch::new(model),
            q: Vec::new(),
            jq: Vec::new(),
            hq: Vec::new(),
        }
    }
}

impl KinematicScratch {
    /// Values and Jacobian over x of a function of q = A x (`map`), from its closed
    /// form `f(q, values, jac_q, scratch)` over q (`rows` outputs).
    pub fn jacobian_through(
        &mut self,
        map: &InputMap,
        x: &[f64],
        rows: usize,
        values: &mut [f64],
        jac: &mut [f64],
        f: impl FnOnce(&[f64], &mut [f64], &mut [f64], &mut KinematicWork, &mut Scratch<D1>),
    ) {
        let n = self.kw.data.dof();
        map.apply(x, &mut self.q);
        self.jq.resize(rows * n, 0.0);
        f(&self.q, values, &mut self.jq, &mut self.kw, &mut self.s1);
        map.chain_jacobian(&self.jq, rows, jac);
    }

    /// Adds the Hessian over x of a function of q = A x (`map`) into `hess`, from its
    /// closed form `f(q, hess_q, scratch)` that adds into the packed `hess_q`.
    pub fn hessian_through(
        &mut self,
        map: &InputMap,
        x: &[f64],
        hess: &mut [f64],
        f: impl FnOnce(&[f64], &mut [f64], &mut KinematicWork, &mut Scratch<D1>, &mut Scratch<D2>),
    ) {
        let n = self.kw.data.dof();
        map.apply(x, &mut self.q);
        self.hq.clear();
        self.hq.resize(n * (n + 1) / 2, 0.0);
        f(
            &self.q,
            &mut self.hq,
            &mut self.kw,
            &mut self.s1,
            &mut self.s2,
        );
        map.chain_hessian(&self.hq, hess);
    }
}

/// Packed lower-triangle index of (i, j), i >= j.
pub(super) fn packed(i: usize, j: usize) -> usize {
    i * (i + 1) / 2 + j
}

/// Adds the lower triangle of a full symmetric n x n matrix into a packed one.
pub(super) fn add_packed(full: &[f64], n: usize, packed_out: &mut [f64]) {
    for i in 0..n {
        for j in 0..=i {
            packed_out[packed(i, j)] += full[i * n + j];
        }
    }
}

/// Adds the Hessian over q of sum_r weights[r] x_r into `hess` (packed lower
/// triangle), each x_r the world coordinate `axis` of the point `position` fixed on
/// `link`: the rows of the inverse-kinematics posture ([`crate::strategy::guess`]).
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
pub(super) fn add_point_hessians(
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
