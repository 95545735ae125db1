//! Kinematics and rigid-body dynamics of a DH tree, eqs. (1)-(9) of Wang et al. (2005).
//!
//! Equation of motion (eq. 7), with the sign convention of the reference data:
//!
//! ```text
//! tau = M(q) qdd + V(q, qd) + G(q) - sum_k J_k(q)^T F_k + K (q - q^N)
//! ```
//!
//! * inverse dynamics: recursive Newton-Euler (Luh, Walker & Paul 1980; Featherstone,
//!   *Rigid Body Dynamics Algorithms*, 2008, table 5.1) in joint frames (see
//!   `JointFrame`: the joint axis is z, so every DH step is two planar rotations and two
//!   shifts), gravity entered as a base acceleration of -g;
//! * mass matrix: composite rigid body algorithm (Featherstone 2008, table 6.2), in the
//!   same frames;
//! * forward dynamics (eq. 9): qdd = M^-1 (tau - RNEA(q, qd, 0)) by Cholesky.
//!
//! Every algorithm has the shape `algorithm(&model, &mut data, ...)`, writes into the
//! preallocated [`Data`] and is generic over the scalar ([`Real`]) so that dual numbers
//! give exact derivatives. Spatial vectors ([`SpatialVector`]: angular, linear) and
//! inertias ([`Inertia`]) are expressed in a joint frame at its origin.

use crate::model::{JointKind, Model};
use crate::spatial::{c, congruence, Inertia, Real, SpatialVector, Sym3, Twist, M3, V3};

/// An external point force acting ON link `link` at `point` (frame(link) coordinates, m);
/// `force` is in world coordinates, N.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExternalForce {
    pub link: usize,
    pub point: [f64; 3],
    pub force: [f64; 3],
}

/// Constants of joint `j` for the passes in joint frames. Frame j' ("joint frame") is
/// frame(parent) moved by Rz(theta) Tz(d): its z axis is the joint axis and frame(j) =
/// frame j' Tx(a) Rx(alpha). RNEA and CRBA run in these frames, where a joint's motion
/// subspace is a unit axis and each step is two planar rotations and two shifts along
/// a coordinate axis; zero offsets and alpha in {0, +-pi/2} cost nothing.
#[derive(Debug, Clone, Copy)]
struct JointFrame {
    /// Parent index, [`WORLD`] for the world.
    parent: usize,
    revolute: bool,
    theta0: f64,
    d0: f64,
    /// d can be nonzero (prismatic, or d0 != 0).
    has_d: bool,
    /// sin and cos of theta0 (prismatic joints: constant).
    theta0_sin_cos: (f64, f64),
    /// Tx(a) Rx(alpha) of this joint.
    a: f64,
    twist: Twist,
    /// The same for the parent (identity for the world).
    pa: f64,
    parent_twist: Twist,
    /// No mass and no inertia: no force of its own.
    massless: bool,
    /// The link's mass properties about the origin of frame j', in its axes.
    link: Inertia<f64>,
}

const WORLD: usize = usize::MAX;

impl JointFrame {
    fn new(model: &Model, j: usize) -> Self {
        let joint = &model.joints[j];
        let link = &model.links[j];
        let twist = Twist::new(joint.alpha);
        let (parent, pa, parent_twist) = match joint.parent {
            None => (WORLD, 0.0, Twist::Zero),
            Some(p) => (p, model.joints[p].a, Twist::new(model.joints[p].alpha)),
        };
        // Frame(j) -> j': rotation Rx(alpha), origin (a, 0, 0).
        let (sa, ca) = twist.sin_cos();
        let rx = M3::<f64>([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]]);
        let m = link.mass;
        let com = rx.mul_vec(&V3(link.com)) + V3([joint.a, 0.0, 0.0]);
        let ic = congruence(&rx, &M3(link.inertia));
        let cx = M3::skew(&com);
        let cc = cx.mul(&cx);
        let mut io = ic;
        for (i, row) in io.0.iter_mut().enumerate() {
            for (k, v) in row.iter_mut().enumerate() {
                *v -= m * cc.0[i][k];
            }
        }
        let revolute = joint.kind == JointKind::Revolute;
        Self {
            parent,
            revolute,
            theta0: joint.theta0,
            d0: joint.d0,
            has_d: !revolute || joint.d0 != 0.0,
            theta0_sin_cos: joint.theta0.sin_cos(),
            a: joint.a,
            twist,
            pa,
            parent_twist,
            massless: m == 0.0 && link.inertia == [[0.0; 3]; 3],
            link: Inertia {
                mass: m,
                first_moment: com.scale(m),
                rotational: Sym3::from_m3(&io),
            },
        }
    }
}

/// The configuration-dependent part of a joint transform: sin and cos of theta, and d.
#[derive(Debug, Clone, Copy)]
struct JointState<S> {
    st: S,
    ct: S,
    d: S,
}

/// Preallocated workspace for one model and one scalar type. One per thread.
#[derive(Debug, Clone)]
pub struct Data<S> {
    n: usize,
    /// Rotation parent <- frame(j) (by [`forward_kinematics`]).
    pub rotation: Vec<M3<S>>,
    /// Origin of frame(j) in parent coordinates (by [`forward_kinematics`]).
    pub translation: Vec<V3<S>>,
    /// World rotation and origin of frame(j) (by [`forward_kinematics`] and
    /// [`inverse_dynamics`]).
    pub world_rotation: Vec<M3<S>>,
    pub world_translation: Vec<V3<S>>,
    frames: Vec<JointFrame>,
    state: Vec<JointState<S>>,
    composite: Vec<Inertia<S>>,
    velocity: Vec<SpatialVector<S>>,
    acceleration: Vec<SpatialVector<S>>,
    force: Vec<SpatialVector<S>>,
    /// Result of the last inverse dynamics call, length n.
    pub tau: Vec<S>,
    /// Result of the last mass matrix call, row-major n x n (after [`forward_dynamics`]:
    /// its lower Cholesky factor, which that call overwrites it with).
    pub mass_matrix: Vec<S>,
    /// Result of the last forward dynamics call, length n.
    pub qdd: Vec<S>,
    zeros: Vec<S>,
}

impl<S: Real> Data<S> {
    pub fn new(model: &Model) -> Self {
        let n = model.dof();
        let zero = JointState {
            st: S::zero(),
            ct: S::one(),
            d: S::zero(),
        };
        Self {
            n,
            rotation: vec![M3::identity(); n],
            translation: vec![V3::zero(); n],
            world_rotation: vec![M3::identity(); n],
            world_translation: vec![V3::zero(); n],
            frames: (0..n).map(|j| JointFrame::new(model, j)).collect(),
            state: vec![zero; n],
            composite: vec![Inertia::zero(); n],
            velocity: vec![SpatialVector::zero(); n],
            acceleration: vec![SpatialVector::zero(); n],
            force: vec![SpatialVector::zero(); n],
            tau: vec![S::zero(); n],
            mass_matrix: vec![S::zero(); n * n],
            qdd: vec![S::zero(); n],
            zeros: vec![S::zero(); n],
        }
    }

    pub fn dof(&self) -> usize {
        self.n
    }

    /// Bytes this workspace holds, itself and its arrays.
    pub fn bytes(&self) -> usize {
        fn of<T>(v: &Vec<T>) -> usize {
            v.capacity() * std::mem::size_of::<T>()
        }
        std::mem::size_of::<Self>()
            + of(&self.rotation)
            + of(&self.translation)
            + of(&self.world_rotation)
            + of(&self.world_translation)
            + of(&self.frames)
            + of(&self.state)
            + of(&self.composite)
            + of(&self.velocity)
            + of(&self.acceleration)
            + of(&self.force)
            + of(&self.tau)
            + of(&self.mass_matrix)
            + of(&self.qdd)
            + of(&self.zeros)
    }
}

/// sin and cos of theta and d of every joint: the only trigonometry of the passes.
fn joint_states<S: Real>(data: &mut Data<S>, q: &[S]) {
    let q = &q[..data.n];
    for ((s, f), &qj) in data.state.iter_mut().zip(&data.frames).zip(q) {
        *s = if f.revolute {
            let (st, ct) = (qj + f.theta0).sin_cos();
            JointState { st, ct, d: c(f.d0) }
        } else {
            let (st, ct) = f.theta0_sin_cos;
            JointState {
                st: c(st),
                ct: c(ct),
                d: qj + f.d0,
            }
        };
    }
}

/// The joint transform Rz(theta) Tz(d) Tx(a) Rx(alpha) of joint `j`.
#[inline(always)]
fn joint_transform<S: Real>(f: &JointFrame, s: &JointState<S>) -> (M3<S>, V3<S>) {
    let JointState { st, ct, d } = *s;
    let (o, z) = (S::one(), S::zero());
    // Rx applied to each row of Rz.
    let rz = [[ct, -st, z], [st, ct, z], [z, z, o]];
    let rot = M3(rz.map(|row| f.twist.rot_tr(V3(row)).0));
    (rot, V3([ct * f.a, st * f.a, d]))
}

/// World placement of frame(j) from its parent's (`wp`, `tp`), updated in place.
#[inline(always)]
fn place<S: Real>(f: &JointFrame, s: &JointState<S>, wp: &mut M3<S>, tp: &mut V3<S>) {
    let JointState { st, ct, d } = *s;
    // W_p Rz(theta) Rx(alpha) as two planar rotations of each row.
    let mut w = *wp;
    for row in &mut w.0 {
        let [r0, r1, r2] = *row;
        *row = f
            .twist
            .rot_tr(V3([ct * r0 + st * r1, ct * r1 - st * r0, r2]))
            .0;
    }
    // t_p + W_p (a cos theta, a sin theta, d) = t_p + a (W_p Rz).col(0) + d W_p.col(2)
    if f.a != 0.0 {
        *tp += w.col(0).scale(c(f.a));
    }
    if f.has_d {
        *tp += wp.col(2).scale(d);
    }
    *wp = w;
}

/// World placements from the joint states, and the joint transforms if `local`.
fn placements<S: Real>(data: &mut Data<S>, local: bool) {
    let (mut wp, mut tp) = (M3::identity(), V3::zero());
    for j in 0..data.n {
        let f = &data.frames[j];
        let s = &data.state[j];
        if local {
            (data.rotation[j], data.translation[j]) = joint_transform(f, s);
        }
        if f.parent == WORLD {
            (wp, tp) = joint_transform(f, s);
        } else {
            // The parent is mostly the previous joint: keep it in registers.
            if f.parent + 1 != j {
                wp = data.world_rotation[f.parent];
                tp = data.world_translation[f.parent];
            }
            place(f, s, &mut wp, &mut tp);
        }
        data.world_rotation[j] = wp;
        data.world_translation[j] = tp;
    }
}

/// Joint transforms and world placements of every frame (eqs. 2, 5).
pub fn forward_kinematics<S: Real>(model: &Model, data: &mut Data<S>, q: &[S]) {
    debug_assert_eq!(model.dof(), data.n, "data of another model");
    joint_states(data, q);
    placements(data, true);
}

/// World position of a point fixed on `link` (eq. 4). Needs [`forward_kinematics`].
pub fn point_position<S: Real>(data: &Data<S>, link: usize, point: &[f64; 3]) -> V3<S> {
    data.world_translation[link] + data.world_rotation[link].mul_vec(&V3(*point))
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

/// World position and velocity of the whole-body centre of mass at (q, qd): one tangent
/// pass of the forward kinematics along qd (so the velocity is exact, J_com(q) qd).
/// Writes the world placements of `data`.
pub fn center_of_mass_motion(
    model: &Model,
    data: &mut Data<num_dual::Dual64>,
    q: &[f64],
    qd: &[f64],
) -> ([f64; 3], [f64; 3]) {
    let along: Vec<num_dual::Dual64> = (q.iter().zip(qd))
        .map(|(&x, &v)| num_dual::Dual64::new(x, v))
        .collect();
    forward_kinematics(model, data, &along);
    let com = center_of_mass(model, data).0;
    (com.map(|v| v.re), com.map(|v| v.eps))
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
/// Includes gravity, stiffness K (q - q^N) and the external forces. Leaves the world
/// placements of [`forward_kinematics`] in `data` too (callers read points after it),
/// but not the joint transforms `rotation`, `translation`.
pub fn inverse_dynamics<'a, S: Real>(
    model: &Model,
    data: &'a mut Data<S>,
    q: &[S],
    qd: &[S],
    qdd: &[S],
    external: &[ExternalForce],
) -> &'a [S] {
    debug_assert_eq!(model.dof(), data.n, "data of another model");
    joint_states(data, q);
    rnea::<S, true>(model, data, q, qd, qdd, external);
    &data.tau
}

/// Moves a force (moment at the origin, force) from joint frame j' to the joint frame
/// of the parent: Tz(d), Rz(theta), then Rx(alpha_p), Tx(a_p).
#[inline(always)]
fn force_to_parent<S: Real>(
    f: &JointFrame,
    s: &JointState<S>,
    force: SpatialVector<S>,
) -> SpatialVector<S> {
    let SpatialVector { ang: mut n, lin: l } = force;
    if f.has_d {
        // += (0, 0, d) x l
        n.0[0] -= s.d * l.0[1];
        n.0[1] += s.d * l.0[0];
    }
    let mut n = f.parent_twist.rot(n.rot_z(s.ct, s.st));
    let l = f.parent_twist.rot(l.rot_z(s.ct, s.st));
    if f.pa != 0.0 {
        // += (a_p, 0, 0) x l
        n.0[1] -= l.0[2] * f.pa;
        n.0[2] += l.0[1] * f.pa;
    }
    SpatialVector::new(n, l)
}

/// Moves a motion (angular, linear at the origin) from the parent's joint frame to
/// joint frame j': Tx(a_p), Rx(alpha_p)^T, then Rz(theta)^T, Tz(d).
#[inline(always)]
fn motion_from_parent<S: Real>(
    f: &JointFrame,
    s: &JointState<S>,
    motion: SpatialVector<S>,
) -> SpatialVector<S> {
    let SpatialVector { ang: w, lin: mut v } = motion;
    if f.pa != 0.0 {
        // += w x (a_p, 0, 0)
        v.0[1] += w.0[2] * f.pa;
        v.0[2] -= w.0[1] * f.pa;
    }
    let w = f.parent_twist.rot_tr(w).rot_z_tr(s.ct, s.st);
    let mut v = f.parent_twist.rot_tr(v).rot_z_tr(s.ct, s.st);
    if f.has_d {
        // += w x (0, 0, d)
        v.0[0] += w.0[1] * s.d;
        v.0[1] -= w.0[0] * s.d;
    }
    SpatialVector::new(w, v)
}

/// RNEA in joint frames from the joint states; writes `data.tau`. With `PLACE` it also
/// computes the world placements, in the forward pass where they overlap with its
/// dependency chain (without, external forces need them computed before).
fn rnea<S: Real, const PLACE: bool>(
    model: &Model,
    data: &mut Data<S>,
    q: &[S],
    qd: &[S],
    qdd: &[S],
    external: &[ExternalForce],
) {
    let n = data.n;
    let (q, qd, qdd) = (&q[..n], &qd[..n], &qdd[..n]);
    let zero = SpatialVector::zero();
    let base = (
        zero,
        SpatialVector::new(V3::zero(), -V3::<S>::from_f64(model.gravity)),
    );
    // Velocity and acceleration of the previous joint, the usual parent.
    let (mut vel, mut acc) = base;
    let (mut wp, mut tp) = (M3::identity(), V3::zero());
    for j in 0..n {
        let f = &data.frames[j];
        let s = &data.state[j];
        if f.parent == WORLD {
            (vel, acc) = base;
            if PLACE {
                (wp, tp) = joint_transform(f, s);
            }
        } else {
            if f.parent + 1 != j {
                vel = data.velocity[f.parent];
                acc = data.acceleration[f.parent];
                if PLACE {
                    wp = data.world_rotation[f.parent];
                    tp = data.world_translation[f.parent];
                }
            }
            if PLACE {
                place(f, s, &mut wp, &mut tp);
            }
        }
        if PLACE {
            data.world_rotation[j] = wp;
            data.world_translation[j] = tp;
        }
        let SpatialVector {
            ang: mut w,
            lin: mut v,
        } = motion_from_parent(f, s, vel);
        let SpatialVector {
            ang: mut aw,
            lin: mut av,
        } = motion_from_parent(f, s, acc);
        // Joint motion S qd along z and the velocity product v x S qd.
        let (qdj, qddj) = (qd[j], qdd[j]);
        if f.revolute {
            w.0[2] += qdj;
            aw += V3([w.0[1] * qdj, -(w.0[0] * qdj), qddj]);
            av += V3([v.0[1] * qdj, -(v.0[0] * qdj), S::zero()]);
        } else {
            v.0[2] += qdj;
            av += V3([w.0[1] * qdj, -(w.0[0] * qdj), qddj]);
        }
        (vel, acc) = (SpatialVector::new(w, v), SpatialVector::new(aw, av));
        data.velocity[j] = vel;
        data.acceleration[j] = acc;
        data.force[j] = if f.massless {
            zero
        } else {
            // I a + v x* I v, with v x (m v + w x h) = v x (w x h).
            let i = &f.link;
            let wh = -w.crossed_by(&i.first_moment);
            let iv_ang = i.rotational.mul_vec(&w) + v.crossed_by(&i.first_moment);
            let iv_lin = v.scale(c(i.mass)) + wh;
            let f_ang = i.rotational.mul_vec(&aw)
                + av.crossed_by(&i.first_moment)
                + w.cross(&iv_ang)
                + v.cross(&wh);
            let f_lin = av.scale(c(i.mass)) - aw.crossed_by(&i.first_moment) + w.cross(&iv_lin);
            SpatialVector::new(f_ang, f_lin)
        };
    }
    for ext in external {
        let k = ext.link;
        let f = &data.frames[k];
        // World -> frame(k) -> k': Rx(alpha_k), origin (a_k, 0, 0).
        let force = f
            .twist
            .rot(data.world_rotation[k].tr_mul_vec(&V3(ext.force)));
        let p = f.twist.rot(V3::<S>::from_f64(ext.point)) + V3::from_f64([f.a, 0.0, 0.0]);
        data.force[k] -= SpatialVector::new(p.cross(&force), force);
    }
    // The force from joint j + 1 when j is its parent, kept in registers.
    let mut carry = zero;
    for (j, joint) in model.joints.iter().enumerate().rev() {
        let f = &data.frames[j];
        let force = data.force[j] + carry;
        let mut tau = if f.revolute {
            force.ang.0[2]
        } else {
            force.lin.0[2]
        };
        if joint.stiffness != 0.0 {
            tau += (q[j] - joint.q_natural) * joint.stiffness;
        }
        data.tau[j] = tau;
        carry = zero;
        if f.parent != WORLD {
            let to_parent = force_to_parent(f, &data.state[j], force);
            if f.parent + 1 == j {
                carry = to_parent;
            } else {
                data.force[f.parent] += to_parent;
            }
        }
    }
}

/// Joint-space mass matrix M(q) by the composite rigid body algorithm; writes
/// `data.mass_matrix` (row-major n x n). Computes the joint transforms it needs itself;
/// does not update the placements of [`forward_kinematics`].
pub fn mass_matrix<'a, S: Real>(model: &Model, data: &'a mut Data<S>, q: &[S]) -> &'a [S] {
    debug_assert_eq!(model.dof(), data.n, "data of another model");
    joint_states(data, q);
    crba(data);
    &data.mass_matrix
}

/// CRBA in joint frames from the joint states; writes `data.mass_matrix`.
fn crba<S: Real>(data: &mut Data<S>) {
    let n = data.n;
    for (ic, f) in data.composite.iter_mut().zip(&data.frames) {
        *ic = f.link.lift();
    }
    let mut carry: Option<Inertia<S>> = None;
    for j in (0..n).rev() {
        let f = &data.frames[j];
        let mut ic = data.composite[j];
        if let Some(child) = carry.take() {
            ic += child;
            data.composite[j] = ic;
        }
        if f.parent == WORLD {
            continue;
        }
        let s = &data.state[j];
        // j' -> parent frame -> parent joint frame, as in `force_to_parent`.
        ic.rotational = ic.rotational.rot_z(s.ct, s.st);
        ic.first_moment = ic.first_moment.rot_z(s.ct, s.st);
        if f.has_d {
            ic.shift_z(s.d);
        }
        ic.rotational = f.parent_twist.congruence(ic.rotational);
        ic.first_moment = f.parent_twist.rot(ic.first_moment);
        if f.pa != 0.0 {
            ic.shift_x(f.pa);
        }
        if f.parent + 1 == j {
            carry = Some(ic);
        } else {
            data.composite[f.parent] += ic;
        }
    }
    // Entries between joints on different branches stay zero.
    data.mass_matrix.iter_mut().for_each(|m| *m = S::zero());
    for j in 0..n {
        let ic = &data.composite[j];
        let [_, _, zz, _, xz, yz] = ic.rotational.0;
        let [hx, hy, _] = ic.first_moment.0;
        let z = S::zero();
        // F = I_c S for S = (e_z, 0) or (0, e_z).
        let (mut force, diagonal) = if data.frames[j].revolute {
            (SpatialVector::new(V3([xz, yz, zz]), V3([-hy, hx, z])), zz)
        } else {
            (
                SpatialVector::new(V3([hy, -hx, z]), V3([z, z, ic.mass])),
                ic.mass,
            )
        };
        data.mass_matrix[j * n + j] = diagonal;
        let mut i = j;
        loop {
            let f = &data.frames[i];
            if f.parent == WORLD {
                break;
            }
            force = force_to_parent(f, &data.state[i], force);
            i = f.parent;
            let mij = if data.frames[i].revolute {
                force.ang.0[2]
            } else {
                force.lin.0[2]
            };
            data.mass_matrix[i * n + j] = mij;
            data.mass_matrix[j * n + i] = mij;
        }
    }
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
/// Does not update the placements of [`forward_kinematics`].
pub fn forward_dynamics<'a, S: Real>(
    model: &Model,
    data: &'a mut Data<S>,
    q: &[S],
    qd: &[S],
    tau: &[S],
    external: &[ExternalForce],
) -> Result<&'a [S], SingularMassMatrix> {
    let n = model.dof();
    debug_assert_eq!(n, data.n, "data of another model");
    // One set of joint transforms for both passes; placements only for external forces.
    joint_states(data, q);
    if !external.is_empty() {
        placements(data, false);
    }
    let zeros = std::mem::take(&mut data.zeros);
    rnea::<S, false>(model, data, q, qd, &zeros, external);
    data.zeros = zeros;
    for i in 0..n {
        data.qdd[i] = tau[i] - data.tau[i];
    }
    crba(data);
    cholesky_solve(&mut data.mass_matrix, n, &mut data.qdd)?;
    Ok(&data.qdd)
}

/// Whether the mass matrix at posture q is positive definite (by its Cholesky factor).
pub fn check_mass_matrix(model: &Model, q: &[f64]) -> Result<(), SingularMassMatrix> {
    let mut data = Data::<f64>::new(model);
    let n = model.dof();
    let mut m = mass_matrix(model, &mut data, q).to_vec();
    let mut rhs = vec![1.0; n];
    cholesky_solve(&mut m, n, &mut rhs)
}

/// Solves A x = b in place for symmetric positive definite A (row-major, overwritten by
/// its Cholesky factor).
pub fn cholesky_solve<S: Real>(
    a: &mut [S],
    n: usize,
    b: &mut [S],
) -> Result<(), SingularMassMatrix> {
    let (a, b) = (&mut a[..n * n], &mut b[..n]);
    // Row slices instead of indexing: no bounds checks in the inner products.
    for j in 0..n {
        let (row_j, below) = a[j * n..].split_at_mut(n);
        let mut d = row_j[j];
        for &v in &row_j[..j] {
            d -= v * v;
        }
        if d.re() <= 0.0 || !d.re().is_finite() {
            return Err(SingularMassMatrix(j));
        }
        let d = d.sqrt();
        row_j[j] = d;
        let lj = &row_j[..j];
        for row_i in below.chunks_exact_mut(n) {
            let (li, rest) = row_i.split_at_mut(j);
            let mut s = rest[0];
            for (&x, &y) in li.iter().zip(lj) {
                s -= x * y;
            }
            rest[0] = s / d;
        }
    }
    for (i, row) in a.chunks_exact(n).enumerate() {
        let mut s = b[i];
        for (&l, &x) in row[..i].iter().zip(&b[..i]) {
            s -= l * x;
        }
        b[i] = s / row[i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for (row, &x) in a[(i + 1) * n..].chunks_exact(n).zip(&b[i + 1..]) {
            s -= row[i] * x;
        }
        b[i] = s / a[i * n + i];
    }
    Ok(())
}
