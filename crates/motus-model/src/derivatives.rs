//! Exact first and second derivatives of inverse dynamics (eq. 7 of Wang et al. 2005)
//! and of point positions.
//!
//! # What is computed
//!
//! For the inverse dynamics of [`crate::dynamics::inverse_dynamics`],
//!
//! ```text
//! tau(q, qd, qdd) = M(q) qdd + V(q, qd) + G(q) - sum_k J_k(q)^T F_k + K (q - q^N)
//! ```
//!
//! * [`inverse_dynamics_derivatives`]: tau, d tau/dq, d tau/dqd and d tau/dqdd = M(q)
//!   (n x n, row-major), exact (analytic algorithm below);
//! * [`inverse_dynamics_weighted_gradient`]: lambda^T d tau/d(q, qd, qdd) in O(n),
//!   without forming the matrices;
//! * [`inverse_dynamics_weighted_hessian`]: the exact Hessian of lambda^T tau with
//!   respect to x = (q, qd, qdd), 3n x 3n (the dynamics part of a Lagrangian Hessian),
//!   and [`inverse_dynamics_weighted_gradient_hessian`], the gradient with it, by
//!   second-order recursions ([`inverse_dynamics_weighted_gradient_hessian_tangents`],
//!   by tangent passes, is their reference);
//! * [`point_jacobian_ad`] (a check of the analytic
//!   [`point_jacobian`]) and [`point_weighted_hessian`]
//!   (second derivatives of w . x(q) for a point x fixed on a link, by dual numbers;
//!   [`point_weighted_hessian_add`] is the closed form used in the transcriptions);
//! * independent references, slower, for tests: [`inverse_dynamics_derivatives_ad`]
//!   (forward-mode AD of the generic RNEA with [`Dual`] = `DualSVec64<8>`, 8 of the 2n
//!   directions (q, qd) per pass, and M from the CRBA) and
//!   [`inverse_dynamics_weighted_hessian_hyperdual`] (hyper-dual numbers
//!   `HyperDualSVec64<8, 8>` through the RNEA, one 8 x 8 block per pass).
//!
//! All of them work in a [`DerivativeWorkspace`] allocated once per model and thread.
//!
//! # Method: analytic derivatives of the RNEA
//!
//! In the spirit of Carpentier & Mansard (2018, "Analytical derivatives of rigid body
//! dynamics algorithms", RSS), everything is expressed in world coordinates: spatial
//! vectors are Plücker vectors at the world origin (motion: angular velocity and
//! velocity of the point at the origin; force: moment about the origin and force),
//! `x` is the motion and `x*` the force cross product, `.` the pairing, `l(j)` the
//! parent of joint j and "i below k" means i is k or a descendant. Per joint, parents
//! first, then children first:
//!
//! ```text
//! S_j  = (z, o x z) revolute, (0, z) prismatic   (z axis and origin o of the parent frame)
//! v_j  = v_l(j) + S_j qd_j
//! a_j  = a_l(j) + S_j qdd_j + (v_j x S_j) qd_j,     a_world = (0, -g)
//! f_j  = I_j a_j + v_j x* I_j v_j - sum of the external forces (p x F, F) on link j
//! F_j  = sum of f over the subtree of j,   tau_j = S_j . F_j + K_j (q_j - q^N_j)
//! ```
//!
//! Changing q_k moves the subtree of k rigidly: d S_j/dq_k = S_k x S_j and
//! d I_j/dq_k = S_k x* I_j - I_j (S_k x) for j below k. With u_k = S_k x v_l(k) and
//! w_k = S_k x a_l(k) - u_k x v_l(k), for j below k
//!
//! ```text
//! d v_j/dq_k  = S_k x v_j - u_k          d a_j/dq_k  = S_k x a_j - w_k - u_k x v_j
//! d v_j/dqd_k = S_k                      d a_j/dqd_k = S_k x v_j - 2 u_k
//! ```
//!
//! The rigid part S_k x* f_j of d f_j/dq_k cancels against d S_i/dq_k in
//! d tau_i/dq_k; what remains is linear in w_k, u_k and the axis direction omega_k with
//! coefficients summed over subtrees: the composite inertia I^c_i; the sum B^c_i of
//! B_j u = I_j (u x v_j) + u x* (I_j v_j) + v_j x* (I_j u), whose only non-zero blocks
//! act on the angular part, `[[B11, 0], [-2 [p]x, 0]]` (p the linear momentum); and,
//! for external forces F at points p, E_i omega = (sum (p . F) omega - F (p . omega),
//! omega x sum F). Then, for k = i or an ancestor of i,
//!
//! ```text
//! d tau_i/dq_k  = S_i . (E_i omega_k - I^c_i w_k - B^c_i u_k)   (+ K_i if k = i)
//! d tau_i/dqd_k = S_i . (B^c_i S_k - 2 I^c_i u_k)
//! M_ik          = S_i . I^c_i S_k
//! ```
//!
//! and for k a strict descendant of i
//!
//! ```text
//! d tau_i/dq_k  = S_i . (S_k x* F_k + E_k omega_k - I^c_k w_k - B^c_k u_k)
//! d tau_i/dqd_k = S_i . (B^c_k S_k - 2 I^c_k u_k),      M_ik = S_i . I^c_k S_k.
//! ```
//!
//! One forward and one backward pass give the per-joint vectors; the matrices are
//! then one short dot product per (joint, ancestor) pair: O(n d) for depth d. The
//! weighted gradient replaces the pair loop by subtree sums of lambda_i I^c_i S_i
//! (and of the two other row coefficients) and ancestor sums of lambda_i S_i: O(n).
//!
//! # Method: the weighted Hessian
//!
//! [`inverse_dynamics_weighted_gradient_hessian`] uses second-order recursions
//! contracted with lambda (`derivatives/second_order.rs`, where the derivation is):
//! lambda^T tau = sum_j L_j . f_j with L_j the velocity body j would have at qd =
//! lambda; from the f64 passes below, one more forward and backward pass of O(n)
//! give per-joint vectors and the derivatives of each joint's subtree sums along its
//! own coordinate, and each entry of a (joint, ancestor) pair is a short dot product
//! of the two: O(n d) in all, without dual numbers.
//!
//! The former method, kept as the reference
//! [`inverse_dynamics_weighted_gradient_hessian_tangents`]: the passes are generic
//! over the scalar, so the q columns of the Hessian of
//! lambda^T tau are forward-mode derivatives of that O(n) gradient g = (g_q, g_qd,
//! g_qdd): one direction per pass in scalar [`Dual64`] for models of up to 4 joints,
//! two per pass in [`Lanes<2>`](crate::lanes::Lanes) (a plain array of tangents)
//! above that, which is where each was faster (`SCALAR_TANGENTS_MAX_DOF`);
//! num-dual's `DualSVec64`, with its derivative in an `Option` of a matrix, was
//! slower than either. The rest needs no dual numbers:
//!
//! ```text
//! H = [ H_qq    H_qqd    H_qqdd ]    H_qq, H_qdq, H_qddq:  d g / dq_k, one tangent pass each
//!     [ .       H_qdqd   0      ]    H_qdqd: column k = g_qd(q, qd = e_k)  (g_qd is linear in qd)
//!     [ .       0        0      ]    the rest by symmetry (tau is linear in qdd, M has no qd)
//! ```
//!
//! A tangent along q_k turns the subtree of k rigidly with the twist S_k =
//! (omega, nu): `dR = [omega]x R`, `dt = omega x t + nu` for its frames and
//! dI = S_k x* I - I S_k x for its bodies, taken from the f64 pass without
//! trigonometry. The strict ancestors of k keep their axes, motions and bodies (only
//! their subtree sums change), and every other joint keeps everything: each tangent
//! pass recomputes only the subtrees and the ancestors of its joints. Joint k's own
//! axis and motion depend only on the joints above it, so they, like the ancestors',
//! carry no tangent: there the pass multiplies its tangent-carrying subtree sums and
//! body by the f64 axis and motion (two products per dual product instead of three
//! and an addition). The qd columns need only the velocity terms (B, the momenta and
//! u at v = S_k on the subtree of k). In all, n (or n/2) tangent passes and n
//! velocity passes: O(n^2), the size of the result.
//!
//! The f64 pass itself is kept with the point it ran at ([`PointPasses`]): a Hessian
//! right after the first derivatives at the same point (as an interior-point
//! iteration asks for them) does not run it again.
//!
//! # Cost
//!
//! The analytic first derivatives cost a few RNEAs and the weighted gradient about as
//! much; dual numbers through the RNEA cost far more (num-dual's per-operation
//! overhead dominates), and the hyper-dual Hessian more again, which is why they are
//! only test references. Measured figures, and how they were measured, are in
//! `docs/performance.md` ("Dynamics kernels"); the bench is
//! `cargo bench -p motus-model --bench dynamics`.
//!
//! # Verification
//!
//! `tests/derivatives.rs`: the analytic derivatives against the AD reference (to
//! rounding) and against central finite differences (tolerance from the step), the
//! Hessian against finite differences of the exact gradient and against the
//! hyper-dual reference (also through the combined gradient and Hessian), the point
//! derivatives likewise, on every built-in model, the
//! 7-DOF reference chain and random trees of up to 40 joints. `tests/second_order.rs`:
//! the second-order Hessian against the hyper-dual and the tangent references (to
//! 1e-10 of its largest entry) and its gradient against central differences of
//! lambda^T tau, on the built-ins, their scaled subjects and random trees with
//! unactuated joints.

use crate::dynamics::{
    forward_kinematics, inverse_dynamics, joint_axis, mass_matrix, point_jacobian, point_position,
    Data, ExternalForce,
};
use crate::lanes::Lanes;
use crate::model::{JointKind, Model};
use crate::spatial::{c, congruence, Inertia, Real, SpatialVector, M3, V3};
use nalgebra::{Const, U1};
use num_dual::{Derivative, Dual64, DualSVec64, HyperDualSVec64};
use std::ops::Mul;

mod second_order;

/// Directions propagated per dual-number evaluation.
pub const CHUNK: usize = 8;
/// The dual number of the chunked forward-mode passes: `CHUNK` directions at a time.
pub type Dual = DualSVec64<CHUNK>;
/// The hyper-dual number of the reference Hessian: a `CHUNK x CHUNK` block at a time.
pub type HyperDual = HyperDualSVec64<CHUNK, CHUNK>;

/// Inverse dynamics and its first derivatives at one state. Matrices are n x n,
/// row-major: `dtau_dq[i * n + k] = d tau_i / d q_k`.
#[derive(Debug, Clone, PartialEq)]
pub struct InverseDynamicsDerivatives {
    /// tau(q, qd, qdd), eq. (7), including gravity, stiffness and external forces.
    pub tau: Vec<f64>,
    /// d tau / d q (includes the stiffness K on the diagonal and the external forces).
    pub dtau_dq: Vec<f64>,
    /// d tau / d qd.
    pub dtau_dqd: Vec<f64>,
    /// d tau / d qdd = M(q) (tau is linear in qdd).
    pub dtau_dqdd: Vec<f64>,
}

impl InverseDynamicsDerivatives {
    fn new(n: usize) -> Self {
        Self {
            tau: vec![0.0; n],
            dtau_dq: vec![0.0; n * n],
            dtau_dqd: vec![0.0; n * n],
            dtau_dqdd: vec![0.0; n * n],
        }
    }

    /// Number of degrees of freedom.
    pub fn dof(&self) -> usize {
        self.tau.len()
    }
}

/// A body's or a subtree's inertia about the world origin in world axes; its
/// rotational part a full matrix, each entry seeded with its own tangent in the
/// Hessian's passes.
type WorldInertia<S> = Inertia<S, M3<S>>;

/// The upper-left block of B = v x* I - I v x + (. x* I v) for the motion v, with
/// `hm` = I v: B11 = P + P^T - ([v]x [h]x + [h]x [v]x) - [n]x with P = [w]x I_O, n
/// the angular momentum, and [v]x [h]x + [h]x [v]x = h v^T + v h^T - 2 (v . h) 1.
/// The motion as in [`SpatialVector::force_crossed_by`].
#[inline(always)]
fn b11_of<S: Real + Mul<T, Output = S>, T: Copy>(
    inertia: &WorldInertia<S>,
    v: &SpatialVector<T>,
    hm: &SpatialVector<S>,
) -> M3<S> {
    let (io, h) = (&inertia.rotational, &inertia.first_moment);
    let (w, vl) = (&v.ang, &v.lin);
    // w x col = -(col x w), exactly.
    let cols = [
        -io.col(0).cross(w),
        -io.col(1).cross(w),
        -io.col(2).cross(w),
    ];
    let vh = h.dot(vl) * 2.0;
    let n_x = M3::skew(&hm.ang);
    let mut b11 = M3::zero();
    for r in 0..3 {
        for col in 0..3 {
            b11.0[r][col] = cols[col].0[r] + cols[r].0[col]
                - h.0[r] * vl.0[col]
                - h.0[col] * vl.0[r]
                - n_x.0[r][col];
        }
        b11.0[r][r] += vh;
    }
    b11
}

// ---------------------------------------------------------------------------------
// The analytic passes (generic over the scalar).
// ---------------------------------------------------------------------------------

/// The coefficients of one joint for the matrix assembly, packed so that every entry
/// is one fixed-length dot product (which the compiler vectorises).
#[derive(Debug, Clone, Copy)]
struct Packed<S> {
    /// Row k of d tau/dq, d tau/dqd: [gamma, -alpha, -beta] and [beta, -2 alpha].
    row_q: [S; 12],
    row_qd: [S; 9],
    /// Column i: [S_ang, w, u_ang] and [S_ang, u].
    col_q: [S; 12],
    col_qd: [S; 9],
    /// S, alpha, D, Dd.
    s: [S; 6],
    alpha: [S; 6],
    d: [S; 6],
    dd: [S; 6],
}

/// The most directions a [`Tangents`] number carries.
const MAX_LANES: usize = 2;

/// A forward-mode number with `LANES` directions, for the tangent passes of the
/// weighted Hessian.
trait Tangents: Real {
    const LANES: usize;
    /// `re` with directional derivative `eps(l)` along lane l.
    fn seeded_by(re: f64, eps: impl Fn(usize) -> f64) -> Self;
    fn tangent(&self, lane: usize) -> f64;
}

impl<const L: usize> Tangents for Lanes<L> {
    const LANES: usize = L;
    #[inline(always)]
    fn seeded_by(re: f64, eps: impl Fn(usize) -> f64) -> Self {
        Self::new(re, std::array::from_fn(eps))
    }
    #[inline(always)]
    fn tangent(&self, lane: usize) -> f64 {
        self.eps[lane]
    }
}

impl Tangents for Dual64 {
    const LANES: usize = 1;
    #[inline(always)]
    fn seeded_by(re: f64, eps: impl Fn(usize) -> f64) -> Self {
        Self::new(re, eps(0))
    }
    #[inline(always)]
    fn tangent(&self, _lane: usize) -> f64 {
        self.eps
    }
}

/// Models up to this many joints take their tangents one per pass in `Dual64`, larger
/// ones two per pass in `Lanes<2>`: the faster of the two on the 2-link arm and on the
/// 30-joint upper body respectively (`docs/performance.md`); sizes in between were not
/// measured.
const SCALAR_TANGENTS_MAX_DOF: usize = 4;

/// The rigid-motion tangent of one joint's frame and body along one q_k (see
/// [`q_columns`]).
#[derive(Clone, Copy)]
struct FrameTangent {
    rotation_cols: [V3<f64>; 3],
    translation: V3<f64>,
    first_moment: V3<f64>,
    rotational: [[f64; 3]; 3],
}

/// How a tangent along one q_k reaches joint j: not at all (j neither below nor
/// above k), through the subtree sums only (j a strict ancestor of k: its own axis,
/// motion and body do not move), through its body only (j = k: its axis and motion
/// depend on the joints above it alone, while its body turns with q_k), or fully
/// (j strictly below k).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Reach {
    None,
    Ancestor,
    Own,
    Below,
}

/// Dot product in four independent partial sums (so that it vectorises).
#[inline(always)]
fn dot<S: Real, const N: usize>(a: &[S; N], b: &[S; N]) -> S {
    let mut acc = [S::zero(); 4];
    for k in 0..N {
        acc[k % 4] += a[k] * b[k];
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

#[inline(always)]
fn pack6<S: Real>(v: &SpatialVector<S>, f: S) -> [S; 6] {
    [
        v.ang.0[0] * f,
        v.ang.0[1] * f,
        v.ang.0[2] * f,
        v.lin.0[0] * f,
        v.lin.0[1] * f,
        v.lin.0[2] * f,
    ]
}

#[inline(always)]
fn concat<S: Real, const N: usize>(parts: &[&[S]]) -> [S; N] {
    let mut r = [S::zero(); N];
    let mut k = 0;
    for p in parts {
        r[k..k + p.len()].copy_from_slice(p);
        k += p.len();
    }
    r
}

/// Per-joint quantities of the analytic derivative passes, for one scalar type. One
/// struct per joint: a pass indexes each joint once, and a copy allocates once.
#[derive(Debug, Clone, Copy)]
struct JointPass<S> {
    /// World motion subspace S_j of the joint.
    s: SpatialVector<S>,
    v: SpatialVector<S>,
    a: SpatialVector<S>,
    /// u_j = S_j x v_parent.
    u: SpatialVector<S>,
    /// w_j = S_j x a_parent - u_j x v_parent.
    w: SpatialVector<S>,
    /// Body, then (after the backward pass) composite inertia of the subtree.
    inertia: WorldInertia<S>,
    /// The body inertia, force, B11 and momentum alone (before the subtree sums),
    /// kept for the qd columns of the Hessian and the restricted tangent passes.
    body: WorldInertia<S>,
    body_force: SpatialVector<S>,
    body_b11: M3<S>,
    body_momentum: V3<S>,
    /// Body, then subtree net force (inertial minus external).
    force: SpatialVector<S>,
    /// Body, then subtree sums of the non-zero blocks of the velocity-derivative
    /// matrix B_j = v_j x* I_j - I_j v_j x + (. x* I_j v_j): upper-left block and the
    /// linear momentum (the lower-left block is -2 [momentum]x; the right blocks vanish).
    b11: M3<S>,
    momentum: V3<S>,
    /// Subtree sums over external forces F at world points p: (p . F) 1 - F p^T, and F.
    ext_p: M3<S>,
    ext_f: V3<S>,
    /// Whether the subtree of the joint carries an external force.
    has_ext: bool,
    /// alpha_j = I^c_j S_j, beta_j, gamma_j (row-i coefficients), D_j, Dd_j (column-j
    /// forces); see the module documentation.
    alpha: SpatialVector<S>,
    beta: V3<S>,
    gamma: V3<S>,
    d: SpatialVector<S>,
    dd: SpatialVector<S>,
    tau: S,
    packed: Packed<S>,
    /// Weighted subtree sums of alpha, beta, gamma and the strict-ancestor sum of
    /// lambda_i S_i (weighted gradient only).
    sum_alpha: SpatialVector<S>,
    sum_beta: V3<S>,
    sum_gamma: V3<S>,
    ancestors: SpatialVector<S>,
}

impl<S: Real> JointPass<S> {
    fn zero() -> Self {
        Self {
            s: SpatialVector::zero(),
            v: SpatialVector::zero(),
            a: SpatialVector::zero(),
            u: SpatialVector::zero(),
            w: SpatialVector::zero(),
            inertia: WorldInertia::zero(),
            body: WorldInertia::zero(),
            body_force: SpatialVector::zero(),
            body_b11: M3::zero(),
            body_momentum: V3::zero(),
            force: SpatialVector::zero(),
            b11: M3::zero(),
            momentum: V3::zero(),
            ext_p: M3::zero(),
            ext_f: V3::zero(),
            has_ext: false,
            alpha: SpatialVector::zero(),
            beta: V3::zero(),
            gamma: V3::zero(),
            d: SpatialVector::zero(),
            dd: SpatialVector::zero(),
            tau: S::zero(),
            packed: Packed {
                row_q: [S::zero(); 12],
                row_qd: [S::zero(); 9],
                col_q: [S::zero(); 12],
                col_qd: [S::zero(); 9],
                s: [S::zero(); 6],
                alpha: [S::zero(); 6],
                d: [S::zero(); 6],
                dd: [S::zero(); 6],
            },
            sum_alpha: SpatialVector::zero(),
            sum_beta: V3::zero(),
            sum_gamma: V3::zero(),
            ancestors: SpatialVector::zero(),
        }
    }

    /// The axis, motion and coefficients u, w from the f64 passes.
    #[inline(always)]
    fn lift_motion(&mut self, real: &JointPass<f64>) {
        self.s = real.s.lift();
        self.v = real.v.lift();
        self.a = real.a.lift();
        self.u = real.u.lift();
        self.w = real.w.lift();
    }
}

/// The analytic derivative passes for one scalar type: the world frames and the
/// per-joint quantities.
#[derive(Debug, Clone)]
struct Passes<S> {
    fk: Data<S>,
    joints: Vec<JointPass<S>>,
}

/// Momentum h = I v, force I a + v x* I v and B11 of one body, for a motion (v, a) of
/// the body's scalar type or `f64` (see [`SpatialVector::force_crossed_by`]).
#[inline(always)]
fn body_terms<S: Real + Mul<T, Output = S>, T: Copy>(
    inertia: &WorldInertia<S>,
    v: &SpatialVector<T>,
    a: &SpatialVector<T>,
) -> (SpatialVector<S>, SpatialVector<S>, M3<S>) {
    let hm = inertia.apply(v);
    let force = inertia.apply(a) + hm.force_crossed_by(v);
    let b11 = b11_of(inertia, v, &hm);
    (hm, force, b11)
}

/// The per-joint coefficients of the backward pass (see the module documentation).
struct JointCoefficients<S> {
    tau: S,
    alpha: SpatialVector<S>,
    beta: V3<S>,
    gamma: V3<S>,
    d: SpatialVector<S>,
    dd: SpatialVector<S>,
}

/// [`JointCoefficients`] of a joint with axis s and coefficients u, w (of the subtree
/// sums' scalar type or `f64`) from the subtree's composite inertia `ic`, B11, linear
/// momentum `hf`, net force `f` and external-force sums. The products are written
/// with the subtree sums first so that f64 operands are allowed; they round as the
/// textbook order does (`a x b = -(b x a)` exactly).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn joint_coefficients<S: Real + Mul<T, Output = S>, T: Copy>(
    ic: &WorldInertia<S>,
    b11: &M3<S>,
    hf: &V3<S>,
    f: &SpatialVector<S>,
    ext: Option<(&M3<S>, &V3<S>)>,
    s: &SpatialVector<T>,
    u: &SpatialVector<T>,
    w: &SpatialVector<T>,
) -> JointCoefficients<S> {
    // beta = B11^T s_ang - 2 s_lin x hf; B S = (B11 s_ang, 2 s_ang x hf), likewise B u.
    let beta = b11.tr_mul_vec(&s.ang) + hf.cross(&s.lin).scale_f64(2.0);
    let b_u = SpatialVector {
        ang: b11.mul_vec(&u.ang),
        lin: hf.cross(&u.ang).scale_f64(-2.0),
    };
    let b_s = SpatialVector {
        ang: b11.mul_vec(&s.ang),
        lin: hf.cross(&s.ang).scale_f64(-2.0),
    };
    let mut d = f.force_crossed_by(s) - ic.apply(w) - b_u;
    let gamma = match ext {
        Some((ep, ef)) => {
            d += SpatialVector {
                ang: ep.mul_vec(&s.ang),
                lin: -ef.cross(&s.ang),
            };
            ep.tr_mul_vec(&s.ang) + ef.cross(&s.lin)
        }
        None => V3::zero(),
    };
    JointCoefficients {
        tau: f.dot(s),
        alpha: ic.apply(s),
        beta,
        gamma,
        d,
        dd: b_s - ic.apply(u).scale_f64(2.0),
    }
}

impl<S: Real> Passes<S> {
    fn new(model: &Model) -> Self {
        Self {
            fk: Data::new(model),
            joints: vec![JointPass::zero(); model.dof()],
        }
    }

    /// Axis S_j, motion v_j, a_j and the coefficients u_j, w_j of joint j from its
    /// parent's (set before it) and the world frames in `self.fk`.
    #[inline(always)]
    fn motion(&mut self, model: &Model, j: usize, qd: f64, qdd: f64) {
        let joint = &model.joints[j];
        let (z, o, vp, ap) = match joint.parent {
            None => (
                V3::from_f64([0.0, 0.0, 1.0]),
                V3::zero(),
                SpatialVector::zero(),
                SpatialVector {
                    ang: V3::zero(),
                    lin: -V3::<S>::from_f64(model.gravity),
                },
            ),
            Some(p) => {
                let parent = &self.joints[p];
                (
                    self.fk.world_rotation[p].col(2),
                    self.fk.world_translation[p],
                    parent.v,
                    parent.a,
                )
            }
        };
        let s = match joint.kind {
            JointKind::Revolute => SpatialVector {
                ang: z,
                lin: o.cross(&z),
            },
            JointKind::Prismatic => SpatialVector {
                ang: V3::zero(),
                lin: z,
            },
        };
        let v = vp + s.scale_f64(qd);
        let a = ap + s.scale_f64(qdd) + v.cross_motion(&s).scale_f64(qd);
        let u = s.cross_motion(&vp);
        let jp = &mut self.joints[j];
        jp.w = s.cross_motion(&ap) - u.cross_motion(&vp);
        jp.s = s;
        jp.v = v;
        jp.a = a;
        jp.u = u;
    }

    /// Forward and backward passes: tau and the per-joint coefficients. With `only` =
    /// (reach, real), a tangent along q_k (see [`Reach`]) with the f64 passes `real`
    /// at the same point: unreached joints take all their values from `real`, the
    /// ancestors of k their per-body values (only their subtree sums change), and
    /// the caller has set the world placements of the reached joints in `self.fk` and
    /// the body inertias of the joints below k in `self.joints[j].body`.
    fn run(
        &mut self,
        model: &Model,
        q: &[S],
        qd: &[f64],
        qdd: &[f64],
        external: &[ExternalForce],
        only: Option<(&[Reach], &Passes<f64>)>,
    ) {
        let related = |j: usize| only.is_none_or(|(r, _)| r[j] != Reach::None);
        let n = model.dof();
        assert!(
            q.len() == n && qd.len() == n && qdd.len() == n,
            "state vectors must have length {n}"
        );
        if only.is_none() {
            forward_kinematics(model, &mut self.fk, q);
        }
        for j in 0..n {
            if let Some((reach, real)) = only {
                let rj = &real.joints[j];
                match reach[j] {
                    Reach::None => continue,
                    Reach::Ancestor => {
                        let jp = &mut self.joints[j];
                        jp.lift_motion(rj);
                        jp.ext_p = M3::zero();
                        jp.ext_f = V3::zero();
                        jp.has_ext = false;
                        jp.inertia = rj.body.lift();
                        jp.force = rj.body_force.lift();
                        jp.b11 = M3::from_f64(rj.body_b11.0);
                        jp.momentum = V3::from_f64(rj.body_momentum.0);
                        continue;
                    }
                    Reach::Own => self.joints[j].lift_motion(rj),
                    Reach::Below => {}
                }
            }
            let own = only.filter(|(r, _)| r[j] == Reach::Own);
            if own.is_none() {
                self.motion(model, j, qd[j], qdd[j]);
            }
            let link = &model.links[j];
            let Self { fk, joints } = &mut *self;
            let jp = &mut joints[j];
            jp.ext_p = M3::zero();
            jp.ext_f = V3::zero();
            jp.has_ext = false;
            if link.mass == 0.0 && link.inertia == [[0.0; 3]; 3] {
                jp.inertia = WorldInertia::zero();
                jp.body = WorldInertia::zero();
                jp.force = SpatialVector::zero();
                jp.body_force = SpatialVector::zero();
                jp.b11 = M3::zero();
                jp.body_b11 = M3::zero();
                jp.momentum = V3::zero();
                jp.body_momentum = V3::zero();
                continue;
            }
            let inertia = if only.is_some() {
                jp.body
            } else {
                let rot = &fk.world_rotation[j];
                let com = rot.mul_vec(&V3(link.com)) + fk.world_translation[j];
                let mass = c::<S>(link.mass);
                // I_O = R I_c R^T - m [c]x^2 with [c]x^2 = c c^T - |c|^2 1.
                let mut io = congruence(rot, &M3::from_f64(link.inertia));
                let cc = com.dot(&com);
                for r in 0..3 {
                    io.0[r][r] += mass * cc;
                    for col in 0..3 {
                        io.0[r][col] -= mass * com.0[r] * com.0[col];
                    }
                }
                let h = com.scale(mass);
                Inertia {
                    mass,
                    first_moment: h,
                    rotational: io,
                }
            };
            let (hm, force, b11) = match own {
                // The motion has no tangent: f64 operands save a third of the work.
                Some((_, real)) => body_terms(&inertia, &real.joints[j].v, &real.joints[j].a),
                None => body_terms(&inertia, &jp.v, &jp.a),
            };
            jp.force = force;
            jp.body_force = force;
            jp.b11 = b11;
            jp.body_b11 = b11;
            jp.momentum = hm.lin;
            jp.body_momentum = hm.lin;
            jp.inertia = inertia;
            jp.body = inertia;
        }
        for e in external {
            let k = e.link;
            if !related(k) {
                continue;
            }
            let p = point_position(&self.fk, k, &e.point);
            let f = V3::<S>::from_f64(e.force);
            let jp = &mut self.joints[k];
            jp.force -= SpatialVector {
                ang: p.cross(&f),
                lin: f,
            };
            let pf = p.dot(&f);
            let ep = &mut jp.ext_p;
            for r in 0..3 {
                ep.0[r][r] += pf;
                for col in 0..3 {
                    ep.0[r][col] -= p.0[col] * e.force[r];
                }
            }
            jp.ext_f += f;
            jp.has_ext = true;
        }
        let joints = &mut self.joints;
        for j in (0..n).rev() {
            let joint = &model.joints[j];
            let jp = &mut joints[j];
            if let Some((_, real)) = only.filter(|(r, _)| r[j] == Reach::None) {
                // The whole subtree of j is unrelated: its sums come from `real`.
                let rj = &real.joints[j];
                jp.s = rj.s.lift();
                jp.u = rj.u.lift();
                jp.w = rj.w.lift();
                jp.inertia = rj.inertia.lift();
                jp.force = rj.force.lift();
                jp.b11 = M3::from_f64(rj.b11.0);
                jp.momentum = V3::from_f64(rj.momentum.0);
                jp.ext_p = M3::from_f64(rj.ext_p.0);
                jp.ext_f = V3::from_f64(rj.ext_f.0);
                jp.has_ext = rj.has_ext;
                jp.alpha = rj.alpha.lift();
                jp.beta = V3::from_f64(rj.beta.0);
                jp.gamma = V3::from_f64(rj.gamma.0);
                jp.d = rj.d.lift();
                jp.dd = rj.dd.lift();
                jp.tau = c(rj.tau);
                match joint.parent {
                    Some(p) if related(p) => {}
                    _ => continue,
                }
            } else {
                let ext = jp.has_ext.then_some((&jp.ext_p, &jp.ext_f));
                let (ic, b11, hf, f) = (&jp.inertia, &jp.b11, &jp.momentum, &jp.force);
                let k = match only {
                    // Axis and motion without tangent, as in the forward pass.
                    Some((r, real)) if matches!(r[j], Reach::Own | Reach::Ancestor) => {
                        let rj = &real.joints[j];
                        joint_coefficients(ic, b11, hf, f, ext, &rj.s, &rj.u, &rj.w)
                    }
                    _ => joint_coefficients(ic, b11, hf, f, ext, &jp.s, &jp.u, &jp.w),
                };
                jp.tau = k.tau;
                if joint.stiffness != 0.0 {
                    jp.tau += (q[j] - joint.q_natural) * joint.stiffness;
                }
                jp.alpha = k.alpha;
                jp.beta = k.beta;
                jp.gamma = k.gamma;
                jp.d = k.d;
                jp.dd = k.dd;
            }
            if let Some(p) = joint.parent {
                // p < j: split the joints to add child j into parent p in place.
                let (lo, hi) = joints.split_at_mut(j);
                let (parent, child) = (&mut lo[p], &hi[0]);
                parent.inertia += child.inertia;
                parent.force += child.force;
                parent.b11 = parent.b11.add(&child.b11);
                parent.momentum += child.momentum;
                if child.has_ext {
                    parent.has_ext = true;
                    parent.ext_p = parent.ext_p.add(&child.ext_p);
                    parent.ext_f += child.ext_f;
                }
            }
        }
    }

    /// The full n x n matrices d tau/dq, d tau/dqd and M from the coefficients of [`run`].
    fn assemble(&mut self, model: &Model, dq: &mut [S], dqd: &mut [S], m: &mut [S]) {
        let n = model.dof();
        for x in [&mut *dq, &mut *dqd, &mut *m] {
            x[..n * n].iter_mut().for_each(|v| *v = S::zero());
        }
        let one = S::one();
        let m2 = c::<S>(-2.0);
        for jp in self.joints.iter_mut() {
            let alpha = pack6(&jp.alpha, one);
            let malpha = pack6(&jp.alpha, -one);
            let m2alpha = pack6(&jp.alpha, m2);
            let (beta, gamma) = (&jp.beta.0, &jp.gamma.0);
            let mbeta = jp.beta.scale(-one).0;
            let s = pack6(&jp.s, one);
            let w = pack6(&jp.w, one);
            let u = pack6(&jp.u, one);
            jp.packed = Packed {
                row_q: concat(&[gamma, &malpha, &mbeta]),
                row_qd: concat(&[beta, &m2alpha]),
                col_q: concat(&[&s[..3], &w, &u[..3]]),
                col_qd: concat(&[&s[..3], &u]),
                s,
                alpha,
                d: pack6(&jp.d, one),
                dd: pack6(&jp.dd, one),
            };
        }
        for k in 0..n {
            let pk = &self.joints[k].packed;
            let mut i = k;
            loop {
                let pi = &self.joints[i].packed;
                // Row k, column i (i an ancestor of k or k itself).
                dq[k * n + i] = dot(&pk.row_q, &pi.col_q);
                dqd[k * n + i] = dot(&pk.row_qd, &pi.col_qd);
                let mki = dot(&pk.alpha, &pi.s);
                m[k * n + i] = mki;
                if i != k {
                    // Row i, column k (k a descendant of i).
                    dq[i * n + k] = dot(&pi.s, &pk.d);
                    dqd[i * n + k] = dot(&pi.s, &pk.dd);
                    m[i * n + k] = mki;
                }
                match model.joints[i].parent {
                    Some(p) => i = p,
                    None => break,
                }
            }
            let stiffness = model.joints[k].stiffness;
            if stiffness != 0.0 {
                dq[k * n + k] += stiffness;
            }
        }
    }

    /// The gradient of lambda^T tau with respect to (q, qd, qdd), length 3n, in O(n).
    fn weighted_gradient(&mut self, model: &Model, lambda: &[f64], g: &mut [S]) {
        let n = model.dof();
        assert_eq!(lambda.len(), n, "lambda must have length {n}");
        let joints = &mut self.joints;
        for jp in joints.iter_mut() {
            jp.sum_alpha = SpatialVector::zero();
            jp.sum_beta = V3::zero();
            jp.sum_gamma = V3::zero();
        }
        for j in (0..n).rev() {
            let l = lambda[j];
            let jp = &mut joints[j];
            jp.sum_alpha += jp.alpha.scale_f64(l);
            jp.sum_beta += jp.beta.scale_f64(l);
            jp.sum_gamma += jp.gamma.scale_f64(l);
            if let Some(p) = model.joints[j].parent {
                let (sa, sb, sg) = (jp.sum_alpha, jp.sum_beta, jp.sum_gamma);
                let parent = &mut joints[p];
                parent.sum_alpha += sa;
                parent.sum_beta += sb;
                parent.sum_gamma += sg;
            }
        }
        for (k, joint) in model.joints.iter().enumerate() {
            let anc = match joint.parent {
                None => SpatialVector::zero(),
                Some(p) => joints[p].ancestors + joints[p].s.scale_f64(lambda[p]),
            };
            let jp = &mut joints[k];
            jp.ancestors = anc;
            let s = &jp.s;
            let (sa, sb, sg) = (&jp.sum_alpha, &jp.sum_beta, &jp.sum_gamma);
            let mut gq = sg.dot(&s.ang) - sa.dot(&jp.w) - sb.dot(&jp.u.ang) + anc.dot(&jp.d);
            if joint.stiffness != 0.0 {
                gq += joint.stiffness * lambda[k];
            }
            g[k] = gq;
            g[n + k] = sb.dot(&s.ang) - sa.dot(&jp.u) * 2.0 + anc.dot(&jp.dd);
            g[2 * n + k] = sa.dot(s) + anc.dot(&jp.alpha);
        }
    }
}

impl Passes<f64> {
    /// Column k of the qd-qd block of the Hessian of lambda^T tau, written into `col`
    /// (length n). lambda^T dtau/dqd is linear in qd (B, u and D' are linear in v, and
    /// I^c S does not depend on it), so its derivative along qd_k is its value at qd =
    /// e_k, where v_j = S_k on the subtree of k and 0 elsewhere: only the velocity
    /// terms of the passes, from the inertias and axes of [`Self::run`] and the sums
    /// of [`Self::weighted_gradient`] at the same q and lambda.
    fn qd_column(
        &self,
        model: &Model,
        k: usize,
        lambda: &[f64],
        lin: &mut Linear,
        col: &mut [f64],
    ) {
        let n = model.dof();
        let sk = self.joints[k].s;
        for (j, joint) in model.joints.iter().enumerate() {
            let below = j == k || (j > k && joint.parent.is_some_and(|p| lin.below[p]));
            lin.below[j] = below;
            if below {
                let jp = &self.joints[j];
                let hm = jp.body.apply(&sk);
                lin.b11[j] = b11_of(&jp.body, &sk, &hm);
                lin.momentum[j] = hm.lin;
                lin.u[j] = if j == k {
                    SpatialVector::zero()
                } else {
                    jp.s.cross_motion(&sk)
                };
            } else {
                lin.b11[j] = M3::zero();
                lin.momentum[j] = V3::zero();
                lin.u[j] = SpatialVector::zero();
            }
            lin.sum_beta[j] = V3::zero();
        }
        for j in (0..n).rev() {
            let jp = &self.joints[j];
            let (s, u) = (&jp.s, &lin.u[j]);
            let (b11, hf) = (lin.b11[j], lin.momentum[j]);
            let beta = b11.tr_mul_vec(&s.ang) - s.lin.cross(&hf).scale(2.0);
            let b_s = SpatialVector {
                ang: b11.mul_vec(&s.ang),
                lin: s.ang.cross(&hf).scale(2.0),
            };
            let dd = b_s - jp.inertia.apply(u).scale(2.0);
            let sb = lin.sum_beta[j] + beta.scale(lambda[j]);
            col[j] = sb.dot(&s.ang) - jp.sum_alpha.dot(u) * 2.0 + jp.ancestors.dot(&dd);
            if let Some(p) = model.joints[j].parent {
                lin.sum_beta[p] += sb;
                lin.b11[p] = lin.b11[p].add(&b11);
                lin.momentum[p] += hf;
            }
        }
    }
}

/// Scratch of [`Passes::qd_column`].
#[derive(Debug, Clone)]
struct Linear {
    below: Vec<bool>,
    b11: Vec<M3<f64>>,
    momentum: Vec<V3<f64>>,
    u: Vec<SpatialVector<f64>>,
    sum_beta: Vec<V3<f64>>,
}

// ---------------------------------------------------------------------------------
// Workspace and public API.
// ---------------------------------------------------------------------------------

/// Workspace of the hyper-dual reference Hessian, allocated on its first use.
#[derive(Debug, Clone)]
struct HyperWorkspace {
    data: Data<HyperDual>,
    q: Vec<HyperDual>,
    qd: Vec<HyperDual>,
    qdd: Vec<HyperDual>,
}

/// The tangent passes of the weighted Hessian in one scalar type.
#[derive(Debug, Clone)]
struct TangentPasses<T> {
    passes: Passes<T>,
    /// q with the tangents of the pass's lanes (qd and qdd carry none: f64).
    q: Vec<T>,
    out: Vec<T>,
    reach: Vec<Reach>,
    /// below[j][l]: joint j is below the joint of lane l.
    below: Vec<[bool; MAX_LANES]>,
}

impl<T: Real> TangentPasses<T> {
    fn new(model: &Model) -> Self {
        let n = model.dof();
        Self {
            passes: Passes::new(model),
            q: vec![T::from(0.0); n],
            out: vec![T::from(0.0); 3 * n],
            reach: vec![Reach::None; n],
            below: vec![[false; MAX_LANES]; n],
        }
    }
}

/// The tangent scalar chosen for the model's size ([`SCALAR_TANGENTS_MAX_DOF`]).
#[derive(Debug, Clone)]
enum TangentKind {
    One(Box<TangentPasses<Dual64>>),
    Two(Box<TangentPasses<Lanes<2>>>),
}

/// Workspace of the weighted Hessian.
#[derive(Debug, Clone)]
struct TangentWorkspace {
    kind: TangentKind,
    linear: Linear,
    column: Vec<f64>,
    grad: Vec<f64>,
}

/// The f64 passes of one evaluation point together with the point (q, qd, qdd and
/// the external forces) they were run at. A second-order evaluation that follows a
/// first-order one at the same point reuses them instead of running them again; a
/// transcription keeps one per evaluation point and swaps it into its workspace
/// ([`DerivativeWorkspace::swap_point`]), since it evaluates every point's first
/// derivatives before any point's Hessian.
#[derive(Debug, Clone)]
pub struct PointPasses {
    passes: Passes<f64>,
    /// q, qd and qdd of the last run (empty before the first).
    at: Vec<f64>,
    external: Vec<ExternalForce>,
}

impl PointPasses {
    pub fn new(model: &Model) -> Self {
        Self {
            passes: Passes::new(model),
            at: Vec::with_capacity(3 * model.dof()),
            // Room for one force per link (and at least 4), so that keeping the
            // point does not allocate.
            external: Vec::with_capacity(model.links.len().max(4)),
        }
    }

    /// Bytes these passes hold, themselves and their arrays.
    pub fn bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.passes.fk.bytes()
            + self.passes.joints.capacity() * std::mem::size_of::<JointPass<f64>>()
            + self.at.capacity() * std::mem::size_of::<f64>()
            + self.external.capacity() * std::mem::size_of::<ExternalForce>()
    }

    /// The passes at (q, qd, qdd, external), run only if the last run was elsewhere
    /// (inputs compared bit for bit).
    fn at(
        &mut self,
        model: &Model,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        external: &[ExternalForce],
    ) -> &mut Passes<f64> {
        let n = q.len();
        let same = self.at.len() == 3 * n
            && [q, qd, qdd]
                .iter()
                .enumerate()
                .all(|(b, x)| bits_equal(&self.at[b * n..(b + 1) * n], x))
            && self.external == external;
        if !same {
            self.passes.run(model, q, qd, qdd, external, None);
            self.at.clear();
            self.at.extend_from_slice(q);
            self.at.extend_from_slice(qd);
            self.at.extend_from_slice(qdd);
            self.external.clear();
            self.external.extend_from_slice(external);
        }
        &mut self.passes
    }
}

fn bits_equal(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Everything the derivative functions need, preallocated for one model: no function
/// of this module allocates after [`DerivativeWorkspace::new`] (except the reference
/// [`inverse_dynamics_weighted_hessian_hyperdual`], once, on its first call, and a call
/// with more external forces than the model has links (and more than 4), which grows
/// the key of [`PointPasses`] once).
/// One per thread.
#[derive(Debug, Clone)]
pub struct DerivativeWorkspace {
    n: usize,
    /// Boxed so that swapping it with a kept point moves a pointer.
    real: Box<PointPasses>,
    tangent: TangentWorkspace,
    result: InverseDynamicsDerivatives,
    data: Data<f64>,
    ad_data: Data<Dual>,
    ad_q: Vec<Dual>,
    ad_qd: Vec<Dual>,
    ad_qdd: Vec<Dual>,
    ad_out: Vec<Dual>,
    hyper: Option<Box<HyperWorkspace>>,
    second_order: Vec<second_order::SecondOrderJoint>,
}

impl DerivativeWorkspace {
    pub fn new(model: &Model) -> Self {
        let n = model.dof();
        let zero = Dual::from(0.0);
        Self {
            n,
            real: Box::new(PointPasses::new(model)),
            tangent: TangentWorkspace {
                kind: if n <= SCALAR_TANGENTS_MAX_DOF {
                    TangentKind::One(Box::new(TangentPasses::new(model)))
                } else {
                    TangentKind::Two(Box::new(TangentPasses::new(model)))
                },
                linear: Linear {
                    below: vec![false; n],
                    b11: vec![M3::zero(); n],
                    momentum: vec![V3::zero(); n],
                    u: vec![SpatialVector::zero(); n],
                    sum_beta: vec![V3::zero(); n],
                },
                column: vec![0.0; n],
                grad: vec![0.0; 3 * n],
            },
            result: InverseDynamicsDerivatives::new(n),
            data: Data::new(model),
            ad_data: Data::new(model),
            ad_q: vec![zero; n],
            ad_qd: vec![zero; n],
            ad_qdd: vec![zero; n],
            ad_out: vec![zero; 3 * n],
            hyper: None,
            second_order: vec![second_order::SecondOrderJoint::zero(); n],
        }
    }

    pub fn dof(&self) -> usize {
        self.n
    }

    /// Exchanges the workspace's f64 passes with `kept` (of the same model): the
    /// next evaluations reuse what `kept` last ran at the same point, and `kept`
    /// takes what this workspace ran last.
    pub fn swap_point(&mut self, kept: &mut Box<PointPasses>) {
        std::mem::swap(&mut self.real, kept);
    }

    /// The result of the last [`inverse_dynamics_derivatives`] (or `_ad`) call.
    pub fn result(&self) -> &InverseDynamicsDerivatives {
        &self.result
    }
}

/// `value` as a dual number whose derivative is the unit vector of direction
/// `index - start` if that lies in the current chunk, zero otherwise.
#[inline]
fn seed(value: f64, index: usize, start: usize) -> Dual {
    if (start..start + CHUNK).contains(&index) {
        Dual::new(
            value,
            Derivative::derivative_generic(Const::<CHUNK>, U1, index - start),
        )
    } else {
        Dual::from(value)
    }
}

/// Component `k` of the derivative part.
#[inline]
fn eps(x: &Dual, k: usize) -> f64 {
    x.eps.0.as_ref().map_or(0.0, |e| e[k])
}

/// Inverse dynamics and its exact first derivatives with respect to q, qd and qdd, by
/// the analytic algorithm of the module documentation (O(n d) for depth d).
///
/// Panics if a state vector does not have length `model.dof()`.
pub fn inverse_dynamics_derivatives<'a>(
    model: &Model,
    ws: &'a mut DerivativeWorkspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    external: &[ExternalForce],
) -> &'a InverseDynamicsDerivatives {
    inverse_dynamics_by_passes(model, ws, q, qd, qdd, external);
    let r = &mut ws.result;
    // The passes just run (or kept) at this point.
    ws.real
        .passes
        .assemble(model, &mut r.dtau_dq, &mut r.dtau_dqd, &mut r.dtau_dqdd);
    &ws.result
}

/// Inverse dynamics tau(q, qd, qdd) by the f64 passes of [`inverse_dynamics_derivatives`]
/// (run only if the workspace's passes are at another point), without assembling the
/// derivatives: where the passes are kept per point ([`DerivativeWorkspace::swap_point`]),
/// the first derivatives asked for next at the same point (an accepted trial point of
/// an interior-point method) reuse them. Slower than [`inverse_dynamics`] on its own.
///
/// Panics if a state vector does not have length `model.dof()`.
pub fn inverse_dynamics_by_passes<'a>(
    model: &Model,
    ws: &'a mut DerivativeWorkspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    external: &[ExternalForce],
) -> &'a [f64] {
    let real = ws.real.at(model, q, qd, qdd, external);
    for (t, jp) in ws.result.tau.iter_mut().zip(&real.joints) {
        *t = jp.tau;
    }
    &ws.result.tau
}

/// The same as [`inverse_dynamics_derivatives`], computed instead by forward-mode
/// automatic differentiation of the generic RNEA ([`inverse_dynamics`]) with
/// [`Dual`] numbers, `CHUNK` of the 2n directions (q, qd) per pass, and d tau/d qdd =
/// M(q) from the CRBA. An independent reference (and slower: see the module
/// documentation).
pub fn inverse_dynamics_derivatives_ad<'a>(
    model: &Model,
    ws: &'a mut DerivativeWorkspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    external: &[ExternalForce],
) -> &'a InverseDynamicsDerivatives {
    let n = ws.n;
    assert!(
        q.len() == n && qd.len() == n && qdd.len() == n,
        "state vectors must have length {n}"
    );
    let r = &mut ws.result;
    for start in (0..2 * n).step_by(CHUNK) {
        for i in 0..n {
            ws.ad_q[i] = seed(q[i], i, start);
            ws.ad_qd[i] = seed(qd[i], n + i, start);
            ws.ad_qdd[i] = Dual::from(qdd[i]);
        }
        let tau = inverse_dynamics(
            model,
            &mut ws.ad_data,
            &ws.ad_q,
            &ws.ad_qd,
            &ws.ad_qdd,
            external,
        );
        let end = (start + CHUNK).min(2 * n);
        for (i, t) in tau.iter().enumerate() {
            r.tau[i] = t.re;
            for col in start..end {
                let d = eps(t, col - start);
                if col < n {
                    r.dtau_dq[i * n + col] = d;
                } else {
                    r.dtau_dqd[i * n + col - n] = d;
                }
            }
        }
    }
    r.dtau_dqdd
        .copy_from_slice(mass_matrix(model, &mut ws.data, q));
    &ws.result
}

/// The gradient of lambda^T tau(q, qd, qdd) with respect to (q, qd, qdd): writes
/// `out[0..n] = lambda^T dtau/dq`, `out[n..2n] = lambda^T dtau/dqd`,
/// `out[2n..3n] = M(q) lambda`. O(n): it never forms the matrices.
#[allow(clippy::too_many_arguments)]
pub fn inverse_dynamics_weighted_gradient(
    model: &Model,
    ws: &mut DerivativeWorkspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    external: &[ExternalForce],
    lambda: &[f64],
    out: &mut [f64],
) {
    assert_eq!(out.len(), 3 * ws.n, "out must have length 3n");
    ws.real
        .at(model, q, qd, qdd, external)
        .weighted_gradient(model, lambda, out);
}

/// The exact Hessian of lambda^T tau(q, qd, qdd) with respect to x = (q, qd, qdd):
/// `out` is 3n x 3n, row-major, symmetric. The qdd-qdd and qd-qdd blocks are zero
/// (tau is linear in qdd and M does not depend on qd). See
/// [`inverse_dynamics_weighted_gradient_hessian`] for the method.
#[allow(clippy::too_many_arguments)]
pub fn inverse_dynamics_weighted_hessian(
    model: &Model,
    ws: &mut DerivativeWorkspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    external: &[ExternalForce],
    lambda: &[f64],
    out: &mut [f64],
) {
    let mut grad = std::mem::take(&mut ws.tangent.grad);
    inverse_dynamics_weighted_gradient_hessian(
        model, ws, q, qd, qdd, external, lambda, &mut grad, out,
    );
    ws.tangent.grad = grad;
}

/// The gradient (as [`inverse_dynamics_weighted_gradient`], length 3n, equal to
/// rounding) and the exact Hessian (as [`inverse_dynamics_weighted_hessian`], 3n x 3n)
/// of lambda^T tau(q, qd, qdd) together.
///
/// Method: analytic second-order recursions contracted with lambda (see
/// `derivatives/second_order.rs`): from the f64 passes at the point (kept, see
/// [`PointPasses`]), one forward and one backward pass of O(n) and a few dot products
/// per (joint, ancestor) pair. [`inverse_dynamics_weighted_gradient_hessian_tangents`]
/// is the former method by tangent passes, kept as a reference.
#[allow(clippy::too_many_arguments)]
pub fn inverse_dynamics_weighted_gradient_hessian(
    model: &Model,
    ws: &mut DerivativeWorkspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    external: &[ExternalForce],
    lambda: &[f64],
    grad: &mut [f64],
    out: &mut [f64],
) {
    check_lengths(ws.n, [q, qd, qdd, lambda], grad, out);
    let real = ws.real.at(model, q, qd, qdd, external);
    second_order::weighted_gradient_hessian(
        model,
        real,
        external,
        lambda,
        &mut ws.second_order,
        grad,
        out,
    );
}

/// Panics unless q, qd, qdd and lambda have length n, `grad` 3n and `out` (3n)^2.
fn check_lengths(n: usize, inputs: [&[f64]; 4], grad: &[f64], out: &[f64]) {
    assert!(
        inputs.iter().all(|x| x.len() == n),
        "q, qd, qdd and lambda must have length {n}"
    );
    assert_eq!(grad.len(), 3 * n, "grad must have length 3n");
    assert_eq!(out.len(), 9 * n * n, "out must have length (3n)^2");
}

/// The same as [`inverse_dynamics_weighted_gradient_hessian`] by the former method,
/// kept as a reference for tests and benchmarks: the columns of q_k are a forward-mode
/// derivative (`Dual64` or [`Lanes<2>`](Lanes) by the model's size, see the module
/// documentation) of the O(n) analytic weighted gradient; the qd-qd block follows from
/// the linearity of lambda^T dtau/dqd in qd (one velocity-only pass per column,
/// `Passes::qd_column`), and the remaining blocks by symmetry. The q-q and qd-qd
/// blocks are then symmetrised (the two mixed partials agree to rounding).
#[allow(clippy::too_many_arguments)]
pub fn inverse_dynamics_weighted_gradient_hessian_tangents(
    model: &Model,
    ws: &mut DerivativeWorkspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    external: &[ExternalForce],
    lambda: &[f64],
    grad: &mut [f64],
    out: &mut [f64],
) {
    let n = ws.n;
    let nv = 3 * n;
    check_lengths(n, [q, qd, qdd, lambda], grad, out);
    let real = ws.real.at(model, q, qd, qdd, external);
    let t = &mut ws.tangent;
    match &mut t.kind {
        TangentKind::One(passes) => {
            q_columns(model, passes, real, q, qd, qdd, external, lambda, out)
        }
        TangentKind::Two(passes) => {
            q_columns(model, passes, real, q, qd, qdd, external, lambda, out)
        }
    }
    real.weighted_gradient(model, lambda, grad);
    for k in 0..n {
        real.qd_column(model, k, lambda, &mut t.linear, &mut t.column);
        for (r, h) in t.column.iter().enumerate() {
            out[(n + r) * nv + n + k] = *h;
        }
    }
    for r in 0..n {
        for col in r + 1..n {
            for b in [0, n] {
                let (i, j) = (b + r, b + col);
                let v = 0.5 * (out[i * nv + j] + out[j * nv + i]);
                out[i * nv + j] = v;
                out[j * nv + i] = v;
            }
        }
        for l in n..nv {
            out[r * nv + l] = out[l * nv + r];
        }
    }
    for r in n..nv {
        let zero_from = if r < 2 * n { 2 * n } else { n };
        out[r * nv + zero_from..r * nv + nv]
            .iter_mut()
            .for_each(|v| *v = 0.0);
    }
}

/// The q columns of the weighted Hessian (rows 0..3n of columns 0..n of `out`):
/// forward-mode derivatives of the weighted gradient along q_k, `T::LANES` of the
/// q_k per pass, each pass restricted to the subtrees and ancestors of its joints.
#[allow(clippy::too_many_arguments)]
fn q_columns<T: Tangents>(
    model: &Model,
    t: &mut TangentPasses<T>,
    real: &Passes<f64>,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    external: &[ExternalForce],
    lambda: &[f64],
    out: &mut [f64],
) {
    let n = model.dof();
    let nv = 3 * n;
    for i in 0..n {
        t.q[i] = T::from(q[i]);
    }
    let lanes = T::LANES;
    for k0 in (0..n).step_by(lanes) {
        let used = lanes.min(n - k0);
        // below[j][l]: joint j is below k0 + l. Parents precede children: j > k
        // is below k if its parent is.
        for (j, joint) in model.joints.iter().enumerate() {
            let mut any = false;
            for l in 0..lanes {
                let k = k0 + l;
                let below = l < used
                    && (j == k || (j > k && joint.parent.is_some_and(|p| p >= k && t.below[p][l])));
                t.below[j][l] = below;
                any |= below;
            }
            // Only its own lane's joint: its axis and motion have no tangent.
            let own = any && (0..used).all(|l| !t.below[j][l] || j == k0 + l);
            t.reach[j] = match (any, own) {
                (false, _) => Reach::None,
                (true, true) => Reach::Own,
                (true, false) => Reach::Below,
            };
        }
        for k in k0..k0 + used {
            let mut a = model.joints[k].parent;
            while let Some(p) = a {
                if t.reach[p] == Reach::None {
                    t.reach[p] = Reach::Ancestor;
                }
                a = model.joints[p].parent;
            }
        }
        for (j, reach) in t.reach.iter().enumerate() {
            if *reach == Reach::None {
                continue;
            }
            let (r, tr) = (&real.fk.world_rotation[j], real.fk.world_translation[j]);
            let b = &real.joints[j].body;
            // Per lane l, the tangent along q_{k0+l}: frames below k turn rigidly
            // with the twist S_k = (omega, nu): dR = [omega]x R, dt = omega x t + nu
            // (no trigonometry, unlike forward kinematics), and
            // dI = S_k x* I - I S_k x: dh = omega x h + m nu and
            // d io = P + P^T - h nu^T - nu h^T + 2 (nu . h) 1 with P = [omega]x io.
            let mut lane: [Option<FrameTangent>; MAX_LANES] = [None; MAX_LANES];
            for (l, slot) in lane.iter_mut().enumerate().take(used) {
                if !t.below[j][l] {
                    continue;
                }
                let k = k0 + l;
                let (omega, nu) = (real.joints[k].s.ang, real.joints[k].s.lin);
                let (bh, bio) = (&b.first_moment, &b.rotational);
                let p = [0, 1, 2].map(|c| omega.cross(&bio.col(c)));
                let nh = 2.0 * nu.dot(bh);
                *slot = Some(FrameTangent {
                    rotation_cols: [0, 1, 2].map(|c| omega.cross(&r.col(c))),
                    translation: omega.cross(&tr) + nu,
                    first_moment: omega.cross(bh) + nu.scale(b.mass),
                    rotational: std::array::from_fn(|i| {
                        std::array::from_fn(|c| {
                            let d = p[c].0[i] + p[i].0[c] - bh.0[i] * nu.0[c] - nu.0[i] * bh.0[c];
                            if i == c {
                                d + nh
                            } else {
                                d
                            }
                        })
                    }),
                });
            }
            // By reference: a `move` closure would copy the lanes into every seed.
            let lane = &lane;
            let along = |f: fn(&FrameTangent, usize, usize) -> f64, i: usize, c: usize| {
                move |l: usize| lane[l].as_ref().map_or(0.0, |d| f(d, i, c))
            };
            if matches!(reach, Reach::Own | Reach::Below) {
                let bd = &mut t.passes.joints[j].body;
                bd.mass = T::from(b.mass);
                for i in 0..3 {
                    bd.first_moment.0[i] = T::seeded_by(
                        b.first_moment.0[i],
                        along(|d, i, _| d.first_moment.0[i], i, 0),
                    );
                    for c in 0..3 {
                        bd.rotational.0[i][c] = T::seeded_by(
                            b.rotational.0[i][c],
                            along(|d, i, c| d.rotational[i][c], i, c),
                        );
                    }
                }
            }
            let rd = &mut t.passes.fk.world_rotation[j];
            let td = &mut t.passes.fk.world_translation[j];
            for i in 0..3 {
                for c in 0..3 {
                    rd.0[i][c] =
                        T::seeded_by(r.0[i][c], along(|d, i, c| d.rotation_cols[c].0[i], i, c));
                }
                td.0[i] = T::seeded_by(tr.0[i], along(|d, i, _| d.translation.0[i], i, 0));
            }
        }
        for l in 0..used {
            t.q[k0 + l] = T::seeded_by(q[k0 + l], |m| if m == l { 1.0 } else { 0.0 });
        }
        t.passes
            .run(model, &t.q, qd, qdd, external, Some((&t.reach, real)));
        t.passes.weighted_gradient(model, lambda, &mut t.out);
        for l in 0..used {
            t.q[k0 + l] = T::from(q[k0 + l]);
        }
        for (r, g) in t.out.iter().enumerate() {
            for l in 0..used {
                out[r * nv + k0 + l] = g.tangent(l);
            }
        }
    }
}

/// Reference for [`inverse_dynamics_weighted_hessian`]: the same Hessian by hyper-dual
/// numbers ([`HyperDual`], one `CHUNK x CHUNK` block of second derivatives per pass)
/// through the generic RNEA, over all 3n variables and every block of the upper
/// triangle. Independent of the analytic derivatives but far slower (see the module
/// documentation); meant for tests and checks.
#[allow(clippy::too_many_arguments)]
pub fn inverse_dynamics_weighted_hessian_hyperdual(
    model: &Model,
    ws: &mut DerivativeWorkspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    external: &[ExternalForce],
    lambda: &[f64],
    out: &mut [f64],
) {
    let n = ws.n;
    let nv = 3 * n;
    assert!(
        q.len() == n && qd.len() == n && qdd.len() == n,
        "state vectors must have length {n}"
    );
    assert_eq!(lambda.len(), n, "lambda must have length {n}");
    assert_eq!(out.len(), nv * nv, "out must have length (3n)^2");
    let hw = ws.hyper.get_or_insert_with(|| {
        let zero = HyperDual::from(0.0);
        Box::new(HyperWorkspace {
            data: Data::new(model),
            q: vec![zero; n],
            qd: vec![zero; n],
            qdd: vec![zero; n],
        })
    });
    let x = |v: usize| match v / n {
        0 => q[v],
        1 => qd[v - n],
        _ => qdd[v - 2 * n],
    };
    for a in (0..nv).step_by(CHUNK) {
        let a_end = (a + CHUNK).min(nv);
        for b in (a..nv).step_by(CHUNK) {
            let b_end = (b + CHUNK).min(nv);
            for v in 0..nv {
                let mut d = HyperDual::from_re(x(v));
                if (a..a_end).contains(&v) {
                    d = d.derivative1(v - a);
                }
                if (b..b_end).contains(&v) {
                    d = d.derivative2(v - b);
                }
                match v / n {
                    0 => hw.q[v] = d,
                    1 => hw.qd[v - n] = d,
                    _ => hw.qdd[v - 2 * n] = d,
                }
            }
            let tau = inverse_dynamics(model, &mut hw.data, &hw.q, &hw.qd, &hw.qdd, external);
            let mut y = HyperDual::from(0.0);
            for (t, &l) in tau.iter().zip(lambda) {
                y += *t * l;
            }
            for r in a..a_end {
                for col in b..b_end {
                    let h = y.eps1eps2.0.as_ref().map_or(0.0, |e| e[(r - a, col - b)]);
                    out[r * nv + col] = h;
                    out[col * nv + r] = h;
                }
            }
        }
    }
}

/// Translational Jacobian (3 x n, row-major) of the world position of a point fixed on
/// `link`, by forward-mode differentiation of [`forward_kinematics`] and
/// [`point_position`]: an independent check of the analytic [`point_jacobian`].
pub fn point_jacobian_ad(
    model: &Model,
    ws: &mut DerivativeWorkspace,
    q: &[f64],
    link: usize,
    point: &[f64; 3],
    jacobian: &mut [f64],
) {
    let n = ws.n;
    assert_eq!(q.len(), n, "q must have length {n}");
    for start in (0..n).step_by(CHUNK) {
        for i in 0..n {
            ws.ad_q[i] = seed(q[i], i, start);
        }
        forward_kinematics(model, &mut ws.ad_data, &ws.ad_q);
        let x = point_position(&ws.ad_data, link, point);
        for (r, xr) in x.0.iter().enumerate() {
            for col in start..(start + CHUNK).min(n) {
                jacobian[r * n + col] = eps(xr, col - start);
            }
        }
    }
}

/// The Hessian (n x n, row-major, symmetric) of `weights . x(q)`, x the world position
/// of a point fixed on `link`: forward-mode differentiation of the analytic
/// [`point_jacobian`].
pub fn point_weighted_hessian(
    model: &Model,
    ws: &mut DerivativeWorkspace,
    q: &[f64],
    link: usize,
    point: &[f64; 3],
    weights: &[f64; 3],
    out: &mut [f64],
) {
    let n = ws.n;
    assert_eq!(q.len(), n, "q must have length {n}");
    assert_eq!(out.len(), n * n, "out must have length n^2");
    for start in (0..n).step_by(CHUNK) {
        for i in 0..n {
            ws.ad_q[i] = seed(q[i], i, start);
        }
        forward_kinematics(model, &mut ws.ad_data, &ws.ad_q);
        point_jacobian(model, &ws.ad_data, link, point, &mut ws.ad_out);
        for k in 0..n {
            let g = ws.ad_out[k] * weights[0]
                + ws.ad_out[n + k] * weights[1]
                + ws.ad_out[2 * n + k] * weights[2];
            for col in start..(start + CHUNK).min(n) {
                out[k * n + col] = eps(&g, col - start);
            }
        }
    }
    for r in 0..n {
        for col in r + 1..n {
            let v = 0.5 * (out[r * n + col] + out[col * n + r]);
            out[r * n + col] = v;
            out[col * n + r] = v;
        }
    }
}

/// Adds the Hessian of `g . x(q)` into `out` (n x n, row-major,
/// symmetric), x the world position of a point fixed on `link`, in closed form. With
/// J_j the point's Jacobian column of joint j (`z_j x (x - o_j)` revolute, `z_j`
/// prismatic), for i an ancestor of j or j itself on the point's chain:
///
/// ```text
/// d^2 x / dq_i dq_j = z_i x J_j   (i revolute),   0   (i prismatic)
/// ```
///
/// because q_i turns everything beyond it rigidly about z_i, and a translation changes
/// no direction. O(L^2) for a chain of L joints, no allocation; the dual-number
/// [`point_weighted_hessian`] is its reference. Needs [`forward_kinematics`].
pub fn point_weighted_hessian_add(
    model: &Model,
    data: &Data<f64>,
    link: usize,
    point: &[f64; 3],
    g: &[f64; 3],
    out: &mut [f64],
) {
    let n = model.dof();
    assert_eq!(out.len(), n * n, "out must have length n^2");
    let x = point_position(data, link, point);
    let g = V3(*g);
    let mut below = Some(link);
    while let Some(j) = below {
        let (zj, oj) = joint_axis(model, data, j);
        let column = match model.joints[j].kind {
            JointKind::Revolute => zj.cross(&(x - oj)),
            JointKind::Prismatic => zj,
        };
        let mut above = Some(j);
        while let Some(i) = above {
            if model.joints[i].kind == JointKind::Revolute {
                // g . (z_i x J_j) = J_j . (g x z_i)
                let (zi, _) = joint_axis(model, data, i);
                let h = column.dot(&g.cross(&zi));
                out[i * n + j] += h;
                if i != j {
                    out[j * n + i] += h;
                }
            }
            above = model.joints[i].parent;
        }
        below = model.joints[j].parent;
    }
}
