//! Motions as data: a trajectory sampled in time ([`Samples`], what a solve returns and
//! what a warm start reads) and the default joint profile a cold solve starts from
//! ([`Profile`]).
//!
//! * The default profile: q(s) = q0 + b(s) (q1 - q0) with q1 the final posture (the
//!   inverse-kinematics posture at the targets, `final.q`, or q0) and
//!   b(s) = 10 s^3 - 15 s^4 + 6 s^5, the minimum-jerk rest-to-rest blend (Flash & Hogan
//!   1985), when the task starts at rest and ends at rest or free; b(s) = s otherwise.
//! * A sampled trajectory is read at any time by cubic Hermite interpolation of q with
//!   qd as slopes, and linear interpolation of qd ([`Samples::interpolate`]).

use crate::discretization::hermite_basis;

/// A trajectory sampled at increasing times, arrays indexed [sample][joint].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Samples {
    pub time: Vec<f64>,
    pub q: Vec<Vec<f64>>,
    pub qd: Vec<Vec<f64>>,
    pub qdd: Vec<Vec<f64>>,
    pub tau: Vec<Vec<f64>>,
    /// Ground reaction forces of the task's contact points, [sample][3 per point]
    /// (world x, y, z, N); empty without contacts.
    pub forces: Vec<Vec<f64>>,
}

impl Samples {
    /// Checks that the trajectory can start a solve of a model with `dof` joints: at
    /// least two samples over a positive, non-decreasing time, finite q and qd of
    /// `dof` joints each.
    pub fn check(&self, dof: usize) -> Result<(), String> {
        let m = self.time.len();
        if m < 2 || self.time[m - 1] <= self.time[0] {
            return Err(format!(
                "a guess needs a trajectory of at least two samples over a positive time, this one has {m} sample(s)"
            ));
        }
        if self.q.len() != m || self.qd.len() != m {
            return Err(format!(
                "{m} times but {} q and {} qd samples",
                self.q.len(),
                self.qd.len()
            ));
        }
        if self.time.windows(2).any(|w| w[1] < w[0]) {
            return Err("the sample times do not increase".into());
        }
        for (i, (q, qd)) in self.q.iter().zip(&self.qd).enumerate() {
            if q.len() != dof || qd.len() != dof {
                return Err(format!(
                    "sample {i} has {} joints but the task's model has {dof}",
                    q.len()
                ));
            }
            if q.iter()
                .chain(qd)
                .chain(&[self.time[i]])
                .any(|v| !v.is_finite())
            {
                return Err(format!("sample {i} has a non-finite time, q or qd"));
            }
        }
        Ok(())
    }

    /// Whether every sample has finite torques for every joint.
    pub fn has_finite_torques(&self, dof: usize) -> bool {
        self.tau.len() == self.time.len()
            && self
                .tau
                .iter()
                .all(|t| t.len() == dof && t.iter().all(|v| v.is_finite()))
    }

    /// Duration of the trajectory.
    pub fn duration(&self) -> f64 {
        self.time[self.time.len() - 1] - self.time[0]
    }

    /// Cubic Hermite interpolation of q (with qd as slopes) and linear interpolation of
    /// qd at time t, clamped to the sampled interval.
    pub fn interpolate(&self, t: f64, q: &mut [f64], qd: &mut [f64]) {
        let m = self.time.len();
        let k = self.time.partition_point(|&s| s <= t).clamp(1, m - 1);
        let (i, j) = (k - 1, k);
        let h = self.time[j] - self.time[i];
        let u = if h > 0.0 {
            ((t - self.time[i]) / h).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let [w, _] = hermite_basis(u);
        for c in 0..q.len() {
            q[c] = w[0] * self.q[i][c]
                + w[1] * h * self.qd[i][c]
                + w[2] * self.q[j][c]
                + w[3] * h * self.qd[j][c];
            qd[c] = (1.0 - u) * self.qd[i][c] + u * self.qd[j][c];
        }
    }

    /// The torques at time t, linear between samples, clamped to the sampled interval.
    pub fn torque_at(&self, t: f64, tau: &mut [f64]) {
        self.linear_at(&self.tau, t, tau)
    }

    /// The ground reaction forces at time t, linear between samples.
    pub fn force_at(&self, t: f64, forces: &mut [f64]) {
        self.linear_at(&self.forces, t, forces)
    }

    /// Linear interpolation of per-sample rows at time t, clamped to the samples.
    fn linear_at(&self, rows: &[Vec<f64>], t: f64, out: &mut [f64]) {
        let m = self.time.len();
        let k = self.time.partition_point(|&s| s <= t).clamp(1, m - 1);
        let (a, b) = (self.time[k - 1], self.time[k]);
        let u = if b > a {
            ((t - a) / (b - a)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        for (j, v) in out.iter_mut().enumerate() {
            *v = (1.0 - u) * rows[k - 1][j] + u * rows[k][j];
        }
    }
}

/// The default joint profile from q0 to a final posture (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    pub start: Vec<f64>,
    pub end: Vec<f64>,
    /// Postures (s, q) passed through on the way, in increasing s inside (0, 1): the
    /// profile runs piece by piece between them.
    pub via: Vec<(f64, Vec<f64>)>,
    /// Minimum-jerk blend on every piece (else linear).
    pub rest_to_rest: bool,
}

impl Profile {
    /// q(s) and dq/ds.
    pub fn eval(&self, s: f64, q: &mut [f64], dq: &mut [f64]) {
        // The piece [s0, s1] holding s, from posture a to posture b.
        let mut s0 = 0.0;
        let mut a = &self.start;
        let mut piece = (1.0, &self.end);
        for (sv, qv) in &self.via {
            if s <= *sv {
                piece = (*sv, qv);
                break;
            }
            s0 = *sv;
            a = qv;
        }
        let (s1, b) = piece;
        let width = s1 - s0;
        let u = (s - s0) / width;
        let (blend, rate) = if self.rest_to_rest {
            let u2 = u * u;
            (
                u2 * u * (10.0 - 15.0 * u + 6.0 * u2),
                30.0 * u2 * (1.0 - 2.0 * u + u2),
            )
        } else {
            (u, 1.0)
        };
        for j in 0..q.len() {
            let d = b[j] - a[j];
            q[j] = a[j] + blend * d;
            dq[j] = rate * d / width;
        }
    }
}

/// Where a transcription's starting point comes from.
#[derive(Debug, Clone, Copy)]
pub enum Start<'a> {
    /// The default profile (see [`Profile`]).
    Profile(&'a Profile),
    /// A sampled trajectory (a previous result or continuation stage), checked with
    /// [`Samples::check`].
    Trajectory(&'a Samples),
}
