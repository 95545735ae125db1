//! The exact Hessian of lambda^T tau(q, qd, qdd) by second-order spatial recursions,
//! contracted with lambda as they are formed: one forward and one backward pass of
//! O(n), then one set of short dot products per (joint, ancestor) pair.
//!
//! # Derivation
//!
//! Notation of the parent module (world Plücker coordinates, `x` and `x*` the motion
//! and force cross products, `.` the pairing, "j below k" for j in the subtree of k).
//! Since tau_i = S_i . F_i and F_i sums the body forces f_j of the subtree of i,
//!
//! ```text
//! phi = lambda^T tau = sum_j L_j . f_j (+ stiffness, linear in q),   L_j = sum_{i above j} lambda_i S_i
//! ```
//!
//! (L_j is the velocity body j would have at qd = lambda). Along q_k every quantity of
//! the subtree of k moves rigidly with S_k, which leaves pairings unchanged, plus a
//! non-rigid part: -U_k for L_j (U_k = S_k x L_parent(k)), -u_k for v_j and
//! -w_k - u_k x v_j for a_j (the parent module's u, w), and for an external force F at
//! p the force F x omega_k at p (F keeps its world direction). With the body terms
//!
//! ```text
//! G(I, x) = x x* I - I x x      (the rate of I along the twist x: an inertia of mass 0)
//! B(I, v) u = G(I, v) u + u x* (I v),   C(I, L) u = B(I, u)^T L = u x* (I L) - G(I, L) u
//! ```
//!
//! and the subtree sums F_k (net force), H_k = sum I_j v_j, P_k = sum I_j L_j,
//! Q_k = sum B(I_j, v_j)^T L_j = sum G(I_j, v_j) L_j - L_j x* (I_j v_j),
//! E_k = sum over external forces of V_e x F_e (V_e = L at the force's point), the
//! gradient is
//!
//! ```text
//! g_q,k   = -U_k . F_k - w_k . P_k - u_k . Q_k - omega_k . E_k (+ K_k lambda_k)
//! g_qd,k  = S_k . Q_k - 2 u_k . P_k
//! g_qdd,k = S_k . P_k
//! ```
//!
//! U_k, u_k, w_k, S_k depend only on joints strictly above k, so a derivative along
//! q_m, qd_m or qdd_m for m below k (or m = k) reaches only the subtree sums, and there
//! only through the partial sums over the subtree of m: their derivatives along m's
//! own coordinate, per joint m,
//!
//! ```text
//! DF_m = S_m x* F_m - I^c_m w_m - B^c_m u_m - sum_e (p_e x (F_e x omega_m), F_e x omega_m)
//! DP_m = S_m x* P_m - I^c_m U_m
//! DQ_m = S_m x* Q_m - C^c_m u_m - B^c_m^T U_m
//! DE_m = sum_e (omega_m x V_e - U_m(p_e)) x F_e
//! dF/dqd_m = B^c_m S_m - 2 I^c_m u_m,  dQ/dqd_m = C^c_m S_m,  dF/dqdd_m = I^c_m S_m
//! ```
//!
//! with B^c, C^c the subtree sums (G^c of v and of L, H and P). Then for m below k
//! (or m = k), every entry is a pairing of k's vectors with m's:
//!
//! ```text
//! H[q_k, q_m]    = -(U_k . DF_m + w_k . DP_m + u_k . DQ_m + omega_k . DE_m)
//! H[q_k, qd_m]   = -(U_k . dF/dqd_m + u_k . dQ/dqd_m)
//! H[q_k, qdd_m]  = -U_k . I^c_m S_m
//! H[qd_k, qd_m]  = S_k . dQ/dqd_m
//! H[qd_k, q_m]   = S_k . DQ_m - 2 u_k . DP_m      (m strictly below k; from g_qd,k)
//! H[qdd_k, q_m]  = S_k . DP_m                     (m strictly below k; from g_qdd,k)
//! ```
//!
//! and every other entry is zero (joints on different branches, qd-qdd, qdd-qdd) or
//! follows by symmetry. O(n) for the passes and O(n d) for depth d for the pairs,
//! without dual numbers.

use super::{Passes, WorldInertia};
use crate::dynamics::{point_position, ExternalForce};
use crate::model::Model;
use crate::spatial::{SpatialVector, M3, V3};

/// The per-joint quantities of the passes: L and U, the subtree sums, and (after the
/// backward pass) the joint's vectors of the pair loop ([`Rows`], [`Cols`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct SecondOrderJoint {
    lam: SpatialVector<f64>,
    big_u: SpatialVector<f64>,
    inertia: WorldInertia<f64>,
    force: SpatialVector<f64>,
    momentum: SpatialVector<f64>,
    lam_momentum: SpatialVector<f64>,
    q_sum: SpatialVector<f64>,
    rate_v: WorldInertia<f64>,
    rate_lam: WorldInertia<f64>,
    external: ExternalSums,
    rows: Rows,
    cols: Cols,
}

/// The vectors of joint k when it is the ancestor of a pair (k, m): each entry of
/// the pair is one of them dotted with one of m's [`Cols`].
#[derive(Debug, Clone, Copy)]
struct Rows {
    /// [U, w, u, omega], for H[q_k, q_m].
    q: [f64; 21],
    /// [U, u], for H[q_k, qd_m].
    q_qd: [f64; 12],
    /// U, for H[q_k, qdd_m].
    u: [f64; 6],
    /// S, for H[qd_k, qd_m] and H[qdd_k, q_m].
    s: [f64; 6],
    /// [S, -2 u], for H[qd_k, q_m].
    qd: [f64; 12],
}

/// The vectors of joint m, the descendant of a pair (or k itself).
#[derive(Debug, Clone, Copy)]
struct Cols {
    /// -[DF, DP, DQ, DE].
    q: [f64; 21],
    /// -[dF/dqd, dQ/dqd].
    qd: [f64; 12],
    /// -I^c S.
    qdd: [f64; 6],
    /// dQ/dqd.
    q_qd: [f64; 6],
    /// [DQ, DP].
    dq_dp: [f64; 12],
    /// DP.
    dp: [f64; 6],
}

/// Subtree sums over external forces F at world points p with V the velocity of the
/// point along L: sum F, sum p F^T, sum p . F, sum V F^T, sum V . F, sum V x F.
#[derive(Debug, Clone, Copy)]
struct ExternalSums {
    any: bool,
    f: V3<f64>,
    pf: M3<f64>,
    p_dot_f: f64,
    vf: M3<f64>,
    v_dot_f: f64,
    v_cross_f: V3<f64>,
}

impl ExternalSums {
    fn zero() -> Self {
        Self {
            any: false,
            f: V3::zero(),
            pf: M3::zero(),
            p_dot_f: 0.0,
            vf: M3::zero(),
            v_dot_f: 0.0,
            v_cross_f: V3::zero(),
        }
    }

    fn add(&mut self, o: &Self) {
        if o.any {
            self.any = true;
            self.f += o.f;
            self.pf = self.pf.add(&o.pf);
            self.p_dot_f += o.p_dot_f;
            self.vf = self.vf.add(&o.vf);
            self.v_dot_f += o.v_dot_f;
            self.v_cross_f += o.v_cross_f;
        }
    }
}

impl SecondOrderJoint {
    pub(super) fn zero() -> Self {
        Self {
            lam: SpatialVector::zero(),
            big_u: SpatialVector::zero(),
            inertia: WorldInertia::zero(),
            force: SpatialVector::zero(),
            momentum: SpatialVector::zero(),
            lam_momentum: SpatialVector::zero(),
            q_sum: SpatialVector::zero(),
            rate_v: WorldInertia::zero(),
            rate_lam: WorldInertia::zero(),
            external: ExternalSums::zero(),
            rows: Rows {
                q: [0.0; 21],
                q_qd: [0.0; 12],
                u: [0.0; 6],
                s: [0.0; 6],
                qd: [0.0; 12],
            },
            cols: Cols {
                q: [0.0; 21],
                qd: [0.0; 12],
                qdd: [0.0; 6],
                q_qd: [0.0; 6],
                dq_dp: [0.0; 12],
                dp: [0.0; 6],
            },
        }
    }
}

/// G(I, x) = x x* I - I x x: with x = (omega, nu), first moment omega x h + m nu and
/// rotational [omega]x I_O - I_O [omega]x - h nu^T - nu h^T + 2 (nu . h) 1, mass 0.
#[inline(always)]
fn inertia_rate(i: &WorldInertia<f64>, x: &SpatialVector<f64>) -> WorldInertia<f64> {
    let (omega, nu) = (&x.ang, &x.lin);
    let (h, io) = (&i.first_moment, &i.rotational);
    let p = [0, 1, 2].map(|c| omega.cross(&io.col(c)));
    let nh = 2.0 * nu.dot(h);
    let mut rot = M3::zero();
    for r in 0..3 {
        for c in 0..3 {
            rot.0[r][c] = p[c].0[r] + p[r].0[c] - h.0[r] * nu.0[c] - nu.0[r] * h.0[c];
        }
        rot.0[r][r] += nh;
    }
    WorldInertia {
        mass: 0.0,
        first_moment: omega.cross(h) + nu.scale(i.mass),
        rotational: rot,
    }
}

#[inline(always)]
fn put6(dst: &mut [f64], v: &SpatialVector<f64>, f: f64) {
    for r in 0..3 {
        dst[r] = v.ang.0[r] * f;
        dst[3 + r] = v.lin.0[r] * f;
    }
}

/// Dot product in four independent partial sums (so that it vectorises).
#[inline(always)]
fn dot<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
    let mut acc = [0.0; 4];
    for k in 0..N {
        acc[k % 4] += a[k] * b[k];
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// The gradient (length 3n) and Hessian (3n x 3n, row-major) of lambda^T tau from the
/// f64 passes `real` at the point (run with the same external forces), by the
/// recursions of the module documentation.
#[allow(clippy::too_many_arguments)]
pub(super) fn weighted_gradient_hessian(
    model: &Model,
    real: &Passes<f64>,
    external: &[ExternalForce],
    lambda: &[f64],
    joints: &mut [SecondOrderJoint],
    grad: &mut [f64],
    out: &mut [f64],
) {
    let n = model.dof();
    let nv = 3 * n;
    // Forward: L, U and the body terms.
    for j in 0..n {
        let rj = &real.joints[j];
        let lam_parent = match model.joints[j].parent {
            None => SpatialVector::zero(),
            Some(p) => joints[p].lam,
        };
        let jp = &mut joints[j];
        jp.lam = lam_parent + rj.s.scale(lambda[j]);
        jp.big_u = rj.s.cross_motion(&lam_parent);
        jp.external = ExternalSums::zero();
        let body = &rj.body;
        jp.inertia = *body;
        jp.force = rj.body_force;
        if body.mass == 0.0 && body.rotational == M3::zero() {
            jp.momentum = SpatialVector::zero();
            jp.lam_momentum = SpatialVector::zero();
            jp.q_sum = SpatialVector::zero();
            jp.rate_v = WorldInertia::zero();
            jp.rate_lam = WorldInertia::zero();
            continue;
        }
        let hv = body.apply(&rj.v);
        jp.momentum = hv;
        jp.lam_momentum = body.apply(&jp.lam);
        jp.rate_v = inertia_rate(body, &rj.v);
        jp.rate_lam = inertia_rate(body, &jp.lam);
        jp.q_sum = jp.rate_v.apply(&jp.lam) - hv.force_crossed_by(&jp.lam);
    }
    for e in external {
        let k = e.link;
        let p = point_position(&real.fk, k, &e.point);
        let f = V3(e.force);
        let jp = &mut joints[k];
        jp.force -= SpatialVector::new(p.cross(&f), f);
        let v = jp.lam.lin + jp.lam.ang.cross(&p);
        let x = &mut jp.external;
        x.any = true;
        x.f += f;
        x.p_dot_f += p.dot(&f);
        x.v_dot_f += v.dot(&f);
        x.v_cross_f += v.cross(&f);
        for r in 0..3 {
            for c in 0..3 {
                x.pf.0[r][c] += p.0[r] * f.0[c];
                x.vf.0[r][c] += v.0[r] * f.0[c];
            }
        }
    }
    // Backward: subtree sums, then each joint's vectors once its subtree is complete.
    for j in (0..n).rev() {
        let rj = &real.joints[j];
        let joint = &model.joints[j];
        let jp = &mut joints[j];
        let (s, u, w, big_u) = (&rj.s, &rj.u, &rj.w, &jp.big_u);
        let omega = &s.ang;
        let ic = &jp.inertia;
        let (fs, hs, ps, qs) = (&jp.force, &jp.momentum, &jp.lam_momentum, &jp.q_sum);
        let b_c = |x: &SpatialVector<f64>| jp.rate_v.apply(x) + hs.force_crossed_by(x);
        let c_c = |x: &SpatialVector<f64>| ps.force_crossed_by(x) - jp.rate_lam.apply(x);
        // B^c^T U = G^v U - U x* H.
        let bt_u = jp.rate_v.apply(big_u) - hs.force_crossed_by(big_u);
        let mut d_f = fs.force_crossed_by(s) - ic.apply(w) - b_c(u);
        let mut d_e = V3::zero();
        let mut e_sum = V3::zero();
        let x = &jp.external;
        if x.any {
            // -(sum F p^T omega - omega (p . F), sum F x omega)
            d_f -= SpatialVector::new(
                x.pf.tr_mul_vec(omega) - omega.scale(x.p_dot_f),
                x.f.cross(omega),
            );
            d_e = x.vf.mul_vec(omega)
                - omega.scale(x.v_dot_f)
                - (big_u.lin.cross(&x.f) + x.pf.mul_vec(&big_u.ang) - big_u.ang.scale(x.p_dot_f));
            e_sum = x.v_cross_f;
        }
        let d_p = ps.force_crossed_by(s) - ic.apply(big_u);
        let d_q = qs.force_crossed_by(s) - c_c(u) - bt_u;
        let f_qd = b_c(s) - ic.apply(u).scale(2.0);
        let q_qd = c_c(s);
        let i_s = ic.apply(s);

        let mut gq = -(big_u.dot(fs) + w.dot(ps) + u.dot(qs) + omega.dot(&e_sum));
        if joint.stiffness != 0.0 {
            gq += joint.stiffness * lambda[j];
        }
        grad[j] = gq;
        grad[n + j] = s.dot(qs) - 2.0 * u.dot(ps);
        grad[2 * n + j] = s.dot(ps);

        let r = &mut jp.rows;
        put6(&mut r.q[0..6], big_u, 1.0);
        put6(&mut r.q[6..12], w, 1.0);
        put6(&mut r.q[12..18], u, 1.0);
        r.q[18..21].copy_from_slice(&omega.0);
        put6(&mut r.q_qd[0..6], big_u, 1.0);
        put6(&mut r.q_qd[6..12], u, 1.0);
        put6(&mut r.u, big_u, 1.0);
        put6(&mut r.s, s, 1.0);
        put6(&mut r.qd[0..6], s, 1.0);
        put6(&mut r.qd[6..12], u, -2.0);
        let c = &mut jp.cols;
        put6(&mut c.q[0..6], &d_f, -1.0);
        put6(&mut c.q[6..12], &d_p, -1.0);
        put6(&mut c.q[12..18], &d_q, -1.0);
        for r in 0..3 {
            c.q[18 + r] = -d_e.0[r];
        }
        put6(&mut c.qd[0..6], &f_qd, -1.0);
        put6(&mut c.qd[6..12], &q_qd, -1.0);
        put6(&mut c.qdd, &i_s, -1.0);
        put6(&mut c.q_qd, &q_qd, 1.0);
        put6(&mut c.dq_dp[0..6], &d_q, 1.0);
        put6(&mut c.dq_dp[6..12], &d_p, 1.0);
        put6(&mut c.dp, &d_p, 1.0);
        if let Some(p) = joint.parent {
            let (lo, hi) = joints.split_at_mut(j);
            let (parent, child) = (&mut lo[p], &hi[0]);
            parent.inertia += child.inertia;
            parent.force += child.force;
            parent.momentum += child.momentum;
            parent.lam_momentum += child.lam_momentum;
            parent.q_sum += child.q_sum;
            parent.rate_v += child.rate_v;
            parent.rate_lam += child.rate_lam;
            parent.external.add(&child.external);
        }
    }
    // Pairs: m and each k on the way up from m.
    out.iter_mut().for_each(|v| *v = 0.0);
    for m in 0..n {
        let cm = &joints[m].cols;
        let mut k = m;
        loop {
            let rk = &joints[k].rows;
            let mut pair = |r: usize, c: usize, h: f64| {
                out[r * nv + c] = h;
                out[c * nv + r] = h;
            };
            pair(k, m, dot(&rk.q, &cm.q));
            pair(k, n + m, dot(&rk.q_qd, &cm.qd));
            pair(k, 2 * n + m, dot(&rk.u, &cm.qdd));
            pair(n + k, n + m, dot(&rk.s, &cm.q_qd));
            if k != m {
                pair(m, n + k, dot(&rk.qd, &cm.dq_dp));
                pair(m, 2 * n + k, dot(&rk.s, &cm.dp));
            }
            match model.joints[k].parent {
                Some(p) => k = p,
                None => break,
            }
        }
    }
}
