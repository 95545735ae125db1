//! The starting point of a transcription from the motion it is given ([`Start`]): the
//! default profile or a sampled trajectory, fitted by the discretization (any
//! formulation, mesh or final time); direct-collocation torques by inverse dynamics of
//! the fitted profile; shooting torques by inverse dynamics of the profile (at rest
//! accelerations) or interpolated from the samples. A free final time starts at the
//! task's guess, or at the trajectory's duration; a fixed one keeps the shape in
//! s = t / T. The point is projected into the bounds.

use super::build::t_value;
use super::{Layout, TranscriptionError};
use crate::discretization::Discretization;
use crate::task::{FinalTime, Problem};
use crate::trajectory::{Profile, Samples, Start};
use motus_model::dynamics::inverse_dynamics;
use motus_model::Data;

pub(super) fn initial_point(
    p: &Problem,
    layout: &Layout,
    discretization: Option<&Discretization>,
    intervals: usize,
    start: Start,
    bounds: (&[f64], &[f64]),
) -> Result<Vec<f64>, TranscriptionError> {
    let n = p.model.dof();
    let mut x = vec![0.0; bounds.0.len()];
    match start {
        Start::Profile(profile) => {
            let t = t_value(p);
            if let Some(tv) = layout.time {
                x[tv] = t;
            }
            let eval = |s: f64, q: &mut [f64], dq: &mut [f64]| profile.eval(s, q, dq);
            match discretization {
                Some(d) => fit(p, layout, d, t, &eval, &mut x),
                None => profile_torques(p, layout, profile, intervals, t, &mut x),
            }
        }
        Start::Trajectory(prev) => {
            prev.check(n).map_err(TranscriptionError::Start)?;
            let t0 = prev.time[0];
            let t_prev = prev.duration();
            let t = match p.time {
                FinalTime::Fixed(t) => t,
                FinalTime::Free { lower, upper, .. } => t_prev.clamp(lower, upper),
            };
            if let Some(tv) = layout.time {
                x[tv] = t;
            }
            // q(s) and dq/ds of the previous motion in normalized time.
            let eval = |s: f64, q: &mut [f64], dq: &mut [f64]| {
                prev.interpolate(t0 + s * t_prev, q, dq);
                dq.iter_mut().for_each(|v| *v *= t_prev);
            };
            match discretization {
                Some(d) => fit(p, layout, d, t, &eval, &mut x),
                None => sampled_torques(prev, layout, intervals, n, &mut x)?,
            }
        }
    }
    for ((v, lo), hi) in x.iter_mut().zip(bounds.0).zip(bounds.1) {
        *v = v.clamp(*lo, *hi);
    }
    Ok(x)
}

/// State variables fitted to `profile`; direct-collocation torques by inverse dynamics
/// of the fitted motion at final time `t`.
fn fit(
    p: &Problem,
    layout: &Layout,
    d: &Discretization,
    t: f64,
    profile: &crate::discretization::ProfileFn,
    x: &mut [f64],
) {
    let n = p.model.dof();
    let xs = d.fit(profile);
    let off = layout.state_offset;
    x[off..off + xs.len()].copy_from_slice(&xs);
    if layout.tau_count == 0 {
        return;
    }
    let mut data = Data::<f64>::new(&p.model);
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for (k, pf) in d.points.iter().enumerate() {
        for j in 0..n {
            q[j] = pf.q[j].eval(&xs);
            qd[j] = pf.dq[j].eval(&xs) / t;
            qdd[j] = pf.ddq[j].eval(&xs) / (t * t);
        }
        let tau = inverse_dynamics(&p.model, &mut data, &q, &qd, &qdd, &p.loads);
        let at = layout.tau_offset + k * n;
        x[at..at + n].copy_from_slice(tau);
    }
}

/// Shooting torques at the grid nodes: inverse dynamics of the profile with zero
/// accelerations, within the torque limits.
fn profile_torques(
    p: &Problem,
    layout: &Layout,
    profile: &Profile,
    intervals: usize,
    t: f64,
    x: &mut [f64],
) {
    let n = p.model.dof();
    let mut data = Data::<f64>::new(&p.model);
    let (mut q, mut dq) = (vec![0.0; n], vec![0.0; n]);
    let zeros = vec![0.0; n];
    for i in 0..=intervals {
        let s = i as f64 / intervals as f64;
        profile.eval(s, &mut q, &mut dq);
        let qd: Vec<f64> = dq.iter().map(|v| v / t).collect();
        let tau = inverse_dynamics(&p.model, &mut data, &q, &qd, &zeros, &p.loads);
        for j in 0..n {
            let (lo, hi) = p.torque_bounds[j];
            x[layout.tau_offset + i * n + j] = tau[j].clamp(lo, hi);
        }
    }
}

/// Shooting torques at the grid nodes, interpolated from the samples.
fn sampled_torques(
    prev: &Samples,
    layout: &Layout,
    intervals: usize,
    n: usize,
    x: &mut [f64],
) -> Result<(), TranscriptionError> {
    if !prev.has_finite_torques(n) {
        return Err(TranscriptionError::Start(
            "state variable elimination needs finite torques at every sample".into(),
        ));
    }
    let (t0, t_prev) = (prev.time[0], prev.duration());
    for i in 0..=intervals {
        let t = t0 + i as f64 / intervals as f64 * t_prev;
        let at = layout.tau_offset + i * n;
        prev.torque_at(t, &mut x[at..at + n]);
    }
    Ok(())
}
