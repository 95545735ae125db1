//! Kinematics and rigid-body dynamics of a DH tree, eqs. (1)-(9) of Wang et al. (2005).
//!
//! Equation of motion (eq. 7), with the sign convention of the reference data:
//!
//! ```text
//! tau = M(q) qdd + V(q, qd) + G(q) - sum_k J_k(q)^T F_k + K (q - q^N)
//! ```
//!
//! * inverse dynamics: recursive Newton-Euler (Luh, Walker & Paul 1980; Featherstone,
//!   *Rigid Body Dynamics Algorithms*, 2008, table 5.1) in link-local frames, gravity
//!   entered as a base acceleration of -g;
//! * mass matrix: composite rigid body algorithm (Featherstone 2008, table 6.2);
//! * forward dynamics (eq. 9): qdd = M^-1 (tau - RNEA(q, qd, 0)) by Cholesky.
//!
//! Every algorithm has the shape `algorithm(&model, &mut data, ...)`, writes into the
//! preallocated [`Data`] and is generic over the scalar ([`Real`]) so that dual numbers
//! give exact derivatives. Spatial vectors are pairs (angular, linear) of 3-vectors
//! expressed in frame(j) at its origin.

use crate::model::{JointKind, Model};
use crate::spatial::{c, congruence, Real, M3, V3};

/// An external point force acting ON link `link` at `point` (frame(link) coordinates, m);
/// `force` is in world coordinates, N.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExternalForce {
    pub link: usize,
    pub point: [f64; 3],
    pub force: [f64; 3],
}

/// Mass properties about the frame origin: mass m, first moment h = m c and rotational
/// inertia about the origin I_o = I_c - m [c]x^2.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SpatialInertia<S> {
    pub mass: S,
    pub first_moment: V3<S>,
    pub inertia: M3<S>,
}

impl<S: Real> SpatialInertia<S> {
    fn zero() -> Self {
        Self {
            mass: S::zero(),
            first_moment: V3::zero(),
            inertia: M3::zero(),
        }
    }

    /// Force (angular, linear) = I * motion (angular w, linear v).
    #[inline(always)]
    fn apply(&self, w: &V3<S>, v: &V3<S>) -> (V3<S>, V3<S>) {
        let ang = self.inertia.mul_vec(w) + self.first_moment.cross(v);
        let lin = v.scale(self.mass) + w.cross(&self.first_moment);
        (ang, lin)
    }

    /// The same inertia seen from the parent frame, given the child's rotation and origin.
    fn in_parent(&self, rot: &M3<S>, pos: &V3<S>) -> Self {
        let h = rot.mul_vec(&self.first_moment);
        let p = M3::skew(pos);
        let hx = M3::skew(&h);
        let mut inertia = congruence(rot, &self.inertia);
        let pp = p.mul(&p);
        let cross = p.mul(&hx).add(&hx.mul(&p));
        for i in 0..3 {
            for j in 0..3 {
                inertia.0[i][j] -= self.mass * pp.0[i][j] + cross.0[i][j];
            }
        }
        Self {
            mass: self.mass,
            first_moment: h + pos.scale(self.mass),
            inertia,
        }
    }

    fn add(&mut self, o: &Self) {
        self.mass += o.mass;
        self.first_moment += o.first_moment;
        self.inertia = self.inertia.add(&o.inertia);
    }
}

/// Preallocated workspace for one model and one scalar type. One per thread.
#[derive(Debug, Clone)]
pub struct Data<S> {
    n: usize,
    /// Rotation parent <- frame(j).
    pub rotation: Vec<M3<S>>,
    /// Origin of frame(j) in parent coordinates.
    pub translation: Vec<V3<S>>,
    /// World rotation and origin of frame(j).
    pub world_rotation: Vec<M3<S>>,
    pub world_translation: Vec<V3<S>>,
    axis_angular: Vec<V3<S>>,
    axis_linear: Vec<V3<S>>,
    inertia: Vec<SpatialInertia<S>>,
    composite: Vec<SpatialInertia<S>>,
    velocity: Vec<(V3<S>, V3<S>)>,
    acceleration: Vec<(V3<S>, V3<S>)>,
    force: Vec<(V3<S>, V3<S>)>,
    /// Result of the last inverse dynamics call, length n.
    pub tau: Vec<S>,
    /// Result of the last mass matrix call, row-major n x n (after [`forward_dynamics`]:
    /// its lower Cholesky factor, which that call overwrites it with).
    pub mass_matrix: Vec<S>,
    /// Result of the last forward dynamics call, length n.
    pub qdd: Vec<S>,
    zeros: Vec<S>,
    /// sin and cos of each joint's constant alpha (trigonometry is a large share of FK).
    alpha_sin_cos: Vec<(f64, f64)>,
}

impl<S: Real> Data<S> {
    pub fn new(model: &Model) -> Self {
        let n = model.dof();
        let mut axis_angular = Vec::with_capacity(n);
        let mut axis_linear = Vec::with_capacity(n);
        let mut inertia = Vec::with_capacity(n);
        for (joint, link) in model.joints.iter().zip(&model.links) {
            let (sa, ca) = joint.alpha.sin_cos();
            // The parent's z axis in frame(j): Rx(alpha)^T e_z.
            let z = V3::from_f64([0.0, sa, ca]);
            match joint.kind {
                JointKind::Revolute => {
                    // Frame(j) origin relative to the parent origin, in frame(j) axes.
                    let r = V3::from_f64([joint.a, joint.d0 * sa, joint.d0 * ca]);
                    axis_angular.push(z);
                    axis_linear.push(z.cross(&r));
                }
                JointKind::Prismatic => {
                    axis_angular.push(V3::zero());
                    axis_linear.push(z);
                }
            }
            let m = link.mass;
            let com = V3::<f64>::from_f64(link.com);
            let cx = M3::skew(&com);
            let cc = cx.mul(&cx);
            let mut io = link.inertia;
            for (i, row) in io.iter_mut().enumerate() {
                for (k, v) in row.iter_mut().enumerate() {
                    *v -= m * cc.0[i][k];
                }
            }
            inertia.push(SpatialInertia {
                mass: c(m),
                first_moment: V3::from_f64(com.scale(m).0),
                inertia: M3::from_f64(io),
            });
        }
        Self {
            n,
            rotation: vec![M3::identity(); n],
            translation: vec![V3::zero(); n],
            world_rotation: vec![M3::identity(); n],
            world_translation: vec![V3::zero(); n],
            axis_angular,
            axis_linear,
            inertia,
            composite: vec![SpatialInertia::zero(); n],
            velocity: vec![(V3::zero(), V3::zero()); n],
            acceleration: vec![(V3::zero(), V3::zero()); n],
            force: vec![(V3::zero(), V3::zero()); n],
            tau: vec![S::zero(); n],
            mass_matrix: vec![S::zero(); n * n],
            qdd: vec![S::zero(); n],
            zeros: vec![S::zero(); n],
            alpha_sin_cos: model.joints.iter().map(|j| j.alpha.sin_cos()).collect(),
        }
    }

    pub fn dof(&self) -> usize {
        self.n
    }
}

/// Joint transforms and world placements of every frame (eqs. 2, 5).
pub fn forward_kinematics<S: Real>(model: &Model, data: &mut Data<S>, q: &[S]) {
    for (j, joint) in model.joints.iter().enumerate() {
        let (theta, d) = match joint.kind {
            JointKind::Revolute => (q[j] + joint.theta0, c::<S>(joint.d0)),
            JointKind::Prismatic => (c::<S>(joint.theta0), q[j] + joint.d0),
        };
        let (st, ct) = theta.sin_cos();
        let (sa, ca) = data.alpha_sin_cos[j];
        let z = S::zero();
        data.rotation[j] = M3([
            [ct, -st * ca, st * sa],
            [st, ct * ca, -ct * sa],
            [z, c(sa), c(ca)],
        ]);
        data.translation[j] = V3([ct * joint.a, st * joint.a, d]);
        match joint.parent {
            None => {
                data.world_rotation[j] = data.rotation[j];
                data.world_translation[j] = data.translation[j];
            }
            Some(p) => {
                data.world_rotation[j] = data.world_rotation[p].mul(&data.rotation[j]);
                data.world_translation[j] = data.world_translation[p]
                    + data.world_rotation[p].mul_vec(&data.translation[j]);
            }
        }
    }
}

/// World position of a point fixed on `link` (eq. 4). Needs [`forward_kinematics`].
pub fn point_position<S: Real>(data: &Data<S>, link: usize, point: &[f64; 3]) -> V3<S> {
    data.world_translation[link] + data.world_rotation[link].mul_vec(&V3::from_f64(*point))
}

/// World z axis and origin of the frame a joint moves in (its parent's frame).
pub(crate) fn joint_axis<S: Real>(model: &Model, data: &Data<S>, j: usize) -> (V3<S>, V3<S>) {
    match model.joints[j].parent {
        None => (V3::from_f64([0.0, 0.0, 1.0]), V3::zero()),
        Some(p) => (data.world_rotation[p].col(2), data.world_translation[p]),
    }
}

/// Translational Jacobian d x / d q (3 x n, row-major) of a point fixed on `link`, in
/// world coordinates. Needs [`forward_kinematics`].
pub fn point_jacobian<S: Real>(
    model: &Model,
    data: &Data<S>,
    link: usize,
    point: &[f64; 3],
    jacobian: &mut [S],
) {
    let n = model.dof();
    jacobian[..3 * n].iter_mut().for_each(|v| *v = S::zero());
    let x = point_position(data, link, point);
    let mut k = Some(link);
    while let Some(j) = k {
        let (z, o) = joint_axis(model, data, j);
        let col = match model.joints[j].kind {
            JointKind::Revolute => z.cross(&(x - o)),
            JointKind::Prismatic => z,
        };
        for r in 0..3 {
            jacobian[r * n + j] = col.0[r];
        }
        k = model.joints[j].parent;
    }
}

/// Spatial Jacobian (6 x n, row-major; rows 0-2 angular, 3-5 linear velocity of the
/// point) of a point fixed on `link`, world coordinates. Needs [`forward_kinematics`].
pub fn spatial_jacobian<S: Real>(
    model: &Model,
    data: &Data<S>,
    link: usize,
    point: &[f64; 3],
    jacobian: &mut [S],
) {
    let n = model.dof();
    jacobian[..6 * n].iter_mut().for_each(|v| *v = S::zero());
    let x = point_position(data, link, point);
    let mut k = Some(link);
    while let Some(j) = k {
        let (z, o) = joint_axis(model, data, j);
        let (w, v) = match model.joints[j].kind {
            JointKind::Revolute => (z, z.cross(&(x - o))),
            JointKind::Prismatic => (V3::zero(), z),
        };
        for r in 0..3 {
            jacobian[r * n + j] = w.0[r];
            jacobian[(r + 3) * n + j] = v.0[r];
        }
        k = model.joints[j].parent;
    }
}

/// World position of the whole-body centre of mass. Needs [`forward_kinematics`].
pub fn center_of_mass<S: Real>(model: &Model, data: &Data<S>) -> V3<S> {
    let mut sum = V3::zero();
    for (j, link) in model.links.iter().enumerate() {
        sum += point_position(data, j, &link.com).scale(c(link.mass));
    }
    sum.scale(c(1.0 / model.total_mass()))
}

/// Gravitational potential energy U = -sum_i m_i g . c_i (J), zero at the world origin;
/// the term behind eq. (12). Needs [`forward_kinematics`].
pub fn potential_energy<S: Real>(model: &Model, data: &Data<S>) -> S {
    let g = V3::<S>::from_f64(model.gravity);
    let mut u = S::zero();
    for (j, link) in model.links.iter().enumerate() {
        u -= point_position(data, j, &link.com).dot(&g) * link.mass;
    }
    u
}

/// Height (along -g) of each link's centre of mass, for eq. (12); world +z when g = 0.
pub fn com_heights<S: Real>(model: &Model, data: &Data<S>, heights: &mut [S]) {
    let g = model.gravity;
    let norm = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    let up = if norm > 0.0 {
        [-g[0] / norm, -g[1] / norm, -g[2] / norm]
    } else {
        [0.0, 0.0, 1.0]
    };
    let up = V3::<S>::from_f64(up);
    for (j, link) in model.links.iter().enumerate() {
        heights[j] = point_position(data, j, &link.com).dot(&up);
    }
}

/// Inverse dynamics by recursive Newton-Euler, eq. (7): writes `data.tau` and returns it.
/// Includes gravity, stiffness K (q - q^N) and the external forces.
pub fn inverse_dynamics<'a, S: Real>(
    model: &Model,
    data: &'a mut Data<S>,
    q: &[S],
    qd: &[S],
    qdd: &[S],
    external: &[ExternalForce],
) -> &'a [S] {
    forward_kinematics(model, data, q);
    let g = V3::<S>::from_f64(model.gravity);
    for (j, joint) in model.joints.iter().enumerate() {
        let rot = data.rotation[j];
        let pos = data.translation[j];
        let (wp, vp, ap_ang, ap_lin) = match joint.parent {
            None => (V3::zero(), V3::zero(), V3::zero(), -g),
            Some(p) => (
                data.velocity[p].0,
                data.velocity[p].1,
                data.acceleration[p].0,
                data.acceleration[p].1,
            ),
        };
        let sw = data.axis_angular[j];
        let sv = data.axis_linear[j];
        let sw_qd = sw.scale(qd[j]);
        let sv_qd = sv.scale(qd[j]);
        let w = rot.tr_mul_vec(&wp) + sw_qd;
        let v = rot.tr_mul_vec(&(vp + wp.cross(&pos))) + sv_qd;
        let a_ang = rot.tr_mul_vec(&ap_ang) + sw.scale(qdd[j]) + w.cross(&sw_qd);
        let a_lin = rot.tr_mul_vec(&(ap_lin + ap_ang.cross(&pos)))
            + sv.scale(qdd[j])
            + w.cross(&sv_qd)
            + v.cross(&sw_qd);
        data.velocity[j] = (w, v);
        data.acceleration[j] = (a_ang, a_lin);
        let inertia = &data.inertia[j];
        let (ia_ang, ia_lin) = inertia.apply(&a_ang, &a_lin);
        let (h_ang, h_lin) = inertia.apply(&w, &v);
        let f_ang = ia_ang + w.cross(&h_ang) + v.cross(&h_lin);
        let f_lin = ia_lin + w.cross(&h_lin);
        data.force[j] = (f_ang, f_lin);
    }
    for ext in external {
        let k = ext.link;
        let f_local = data.world_rotation[k].tr_mul_vec(&V3::from_f64(ext.force));
        let p = V3::<S>::from_f64(ext.point);
        data.force[k].0 -= p.cross(&f_local);
        data.force[k].1 -= f_local;
    }
    for j in (0..model.dof()).rev() {
        let joint = &model.joints[j];
        let (f_ang, f_lin) = data.force[j];
        data.tau[j] = data.axis_angular[j].dot(&f_ang) + data.axis_linear[j].dot(&f_lin);
        if joint.stiffness != 0.0 {
            data.tau[j] += (q[j] - joint.q_natural) * joint.stiffness;
        }
        if let Some(p) = joint.parent {
            let rot = data.rotation[j];
            let rf = rot.mul_vec(&f_lin);
            let rn = rot.mul_vec(&f_ang) + data.translation[j].cross(&rf);
            data.force[p].0 += rn;
            data.force[p].1 += rf;
        }
    }
    &data.tau
}

/// Joint-space mass matrix M(q) by the composite rigid body algorithm; writes
/// `data.mass_matrix` (row-major n x n). Computes the kinematics itself.
pub fn mass_matrix<'a, S: Real>(model: &Model, data: &'a mut Data<S>, q: &[S]) -> &'a [S] {
    forward_kinematics(model, data, q);
    let n = model.dof();
    data.composite.copy_from_slice(&data.inertia);
    // Entries between joints on different branches stay zero.
    data.mass_matrix.iter_mut().for_each(|m| *m = S::zero());
    for j in (0..n).rev() {
        if let Some(p) = model.joints[j].parent {
            let child = data.composite[j].in_parent(&data.rotation[j], &data.translation[j]);
            data.composite[p].add(&child);
        }
    }
    for j in 0..n {
        let (mut f_ang, mut f_lin) =
            data.composite[j].apply(&data.axis_angular[j], &data.axis_linear[j]);
        data.mass_matrix[j * n + j] =
            data.axis_angular[j].dot(&f_ang) + data.axis_linear[j].dot(&f_lin);
        let mut i = j;
        while let Some(p) = model.joints[i].parent {
            let rot = data.rotation[i];
            let rf = rot.mul_vec(&f_lin);
            f_ang = rot.mul_vec(&f_ang) + data.translation[i].cross(&rf);
            f_lin = rf;
            i = p;
            let mij = data.axis_angular[i].dot(&f_ang) + data.axis_linear[i].dot(&f_lin);
            data.mass_matrix[i * n + j] = mij;
            data.mass_matrix[j * n + i] = mij;
        }
    }
    &data.mass_matrix
}

/// Kinetic energy 1/2 qd^T M(q) qd (J).
pub fn kinetic_energy<S: Real>(model: &Model, data: &mut Data<S>, q: &[S], qd: &[S]) -> S {
    let n = model.dof();
    mass_matrix(model, data, q);
    let mut e = S::zero();
    for i in 0..n {
        for j in 0..n {
            e += data.mass_matrix[i * n + j] * qd[i] * qd[j];
        }
    }
    e * 0.5
}

/// Error of forward dynamics: the mass matrix is not positive definite (a model with a
/// massless chain end, for example).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("mass matrix is not positive definite at joint {0}")]
pub struct SingularMassMatrix(pub usize);

/// Forward dynamics, eq. (9): qdd = M^-1 (tau - RNEA(q, qd, 0)); writes `data.qdd`.
pub fn forward_dynamics<'a, S: Real>(
    model: &Model,
    data: &'a mut Data<S>,
    q: &[S],
    qd: &[S],
    tau: &[S],
    external: &[ExternalForce],
) -> Result<&'a [S], SingularMassMatrix> {
    let n = model.dof();
    let zeros = std::mem::take(&mut data.zeros);
    inverse_dynamics(model, data, q, qd, &zeros, external);
    data.zeros = zeros;
    for i in 0..n {
        data.qdd[i] = tau[i] - data.tau[i];
    }
    mass_matrix(model, data, q);
    cholesky_solve(&mut data.mass_matrix, n, &mut data.qdd)?;
    Ok(&data.qdd)
}

/// Solves A x = b in place for symmetric positive definite A (row-major, overwritten by
/// its Cholesky factor).
pub fn cholesky_solve<S: Real>(
    a: &mut [S],
    n: usize,
    b: &mut [S],
) -> Result<(), SingularMassMatrix> {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if d.re() <= 0.0 || !d.re().is_finite() {
            return Err(SingularMassMatrix(j));
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    Ok(())
}
