//! Ergonomic measures of a predicted motion: per joint the peak and RMS torque and the
//! peak as a percentage of the joint's torque limit (its strength), the net moment at
//! L5/S1, and for lifting tasks the revised NIOSH lifting equation.
//!
//! * Peak |tau| and RMS tau over the trajectory's samples (RMS by the trapezoidal rule
//!   in time); the peak percentage is max over samples of tau / upper limit (tau > 0) or
//!   tau / |lower limit| (tau < 0), times 100.
//! * Net L5/S1 moment: the moment the body below exerts on the body above L5/S1 (the
//!   subtree of the lowest spine joint, the first joint named `lumbar_*`), about the
//!   L5/S1 point (the point `l5s1`, else the origin of that joint's frame), in world
//!   axes, from Newton-Euler on the subtree:
//!   M = sum_i [I_i alpha_i + omega_i x I_i omega_i + (c_i - P) x m_i (a_i - g)]
//!   minus sum_loads (r_F - P) x F.
//!   The link velocities and accelerations are exact: q(t) = q + qd t + qdd t^2 / 2
//!   goes through the forward kinematics in hyper-dual numbers. Passive springs are
//!   internal to the joint and so part of the net moment.
//! * NIOSH (Waters, Putz-Anderson, Garg & Fine 1993; the Applications Manual for the
//!   Revised NIOSH Lifting Equation, DHHS (NIOSH) Publication 94-110, 1994):
//!   RWL = 23 kg x HM x VM x DM x AM x FM x CM with HM = 25/H (1 below 25 cm, 0 above
//!   63 cm), VM = 1 - 0.003 |V - 75| (0 above 175 cm), DM = 0.82 + 4.5/D (1 below
//!   25 cm, 0 above 175 cm), AM = 1 - 0.0032 A (0 above 135 deg), FM from the manual's
//!   Table 5 (linear between its frequencies; 1 lift/5 min = 0.2/min and below take
//!   the 0.2 row), CM from its Table 7; LI = load / RWL. H, V, A are read off the
//!   predicted motion at its first (origin) and last (destination) sample: H the
//!   horizontal distance of the hands' mid-point from the feet's mid-point, V the
//!   hands' height above the floor, A the angle between that horizontal line and the
//!   sagittal (world +x) direction; D = |V_destination - V_origin|. The task's RWL and
//!   LI are the origin's and the destination's lower and higher.

pub use crate::measures::{Ergonomics, JointLoad, NioshEnd, NioshResult, SpineMoment};
use crate::result::ResultFile;
use crate::ReportError;
use motus_model::dynamics::{forward_kinematics, point_position};
use motus_model::spatial::M3;
use motus_model::{Data, ExternalForce, Model};
use motus_ocp::task::{Coupling, LiftDuration, LiftingSpec};
use num_dual::HyperDual64;
use std::path::Path;

/// The task variables of one end of a lift, in the manual's units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiftEnd {
    /// Horizontal location, cm.
    pub h: f64,
    /// Vertical location, cm.
    pub v: f64,
    /// Asymmetry angle, deg.
    pub a: f64,
}

/// The load constant, kg.
pub const LOAD_CONSTANT: f64 = 23.0;

/// The frequency multiplier table (Applications Manual, Table 5): lifts/min, then for
/// work of <= 1 h, <= 2 h, <= 8 h the values for V < 75 cm and V >= 75 cm.
const FM_TABLE: [(f64, [[f64; 2]; 3]); 17] = [
    (0.2, [[1.00, 1.00], [0.95, 0.95], [0.85, 0.85]]),
    (0.5, [[0.97, 0.97], [0.92, 0.92], [0.81, 0.81]]),
    (1.0, [[0.94, 0.94], [0.88, 0.88], [0.75, 0.75]]),
    (2.0, [[0.91, 0.91], [0.84, 0.84], [0.65, 0.65]]),
    (3.0, [[0.88, 0.88], [0.79, 0.79], [0.55, 0.55]]),
    (4.0, [[0.84, 0.84], [0.72, 0.72], [0.45, 0.45]]),
    (5.0, [[0.80, 0.80], [0.60, 0.60], [0.35, 0.35]]),
    (6.0, [[0.75, 0.75], [0.50, 0.50], [0.27, 0.27]]),
    (7.0, [[0.70, 0.70], [0.42, 0.42], [0.22, 0.22]]),
    (8.0, [[0.60, 0.60], [0.35, 0.35], [0.18, 0.18]]),
    (9.0, [[0.52, 0.52], [0.30, 0.30], [0.00, 0.15]]),
    (10.0, [[0.45, 0.45], [0.26, 0.26], [0.00, 0.13]]),
    (11.0, [[0.41, 0.41], [0.00, 0.23], [0.00, 0.00]]),
    (12.0, [[0.37, 0.37], [0.00, 0.21], [0.00, 0.00]]),
    (13.0, [[0.00, 0.34], [0.00, 0.00], [0.00, 0.00]]),
    (14.0, [[0.00, 0.31], [0.00, 0.00], [0.00, 0.00]]),
    (15.0, [[0.00, 0.28], [0.00, 0.00], [0.00, 0.00]]),
];

pub fn horizontal_multiplier(h: f64) -> f64 {
    if h <= 25.0 {
        1.0
    } else if h > 63.0 {
        0.0
    } else {
        25.0 / h
    }
}

pub fn vertical_multiplier(v: f64) -> f64 {
    if !(0.0..=175.0).contains(&v) {
        0.0
    } else {
        1.0 - 0.003 * (v - 75.0).abs()
    }
}

pub fn distance_multiplier(d: f64) -> f64 {
    if d <= 25.0 {
        1.0
    } else if d > 175.0 {
        0.0
    } else {
        0.82 + 4.5 / d
    }
}

pub fn asymmetric_multiplier(a: f64) -> f64 {
    if a > 135.0 {
        0.0
    } else {
        1.0 - 0.0032 * a
    }
}

pub fn frequency_multiplier(frequency: f64, duration: LiftDuration, v: f64) -> f64 {
    let col = match duration {
        LiftDuration::Short => 0,
        LiftDuration::Moderate => 1,
        LiftDuration::Long => 2,
    };
    let high = usize::from(v >= 75.0);
    let value = |i: usize| FM_TABLE[i].1[col][high];
    if frequency <= FM_TABLE[0].0 {
        return value(0);
    }
    if frequency > FM_TABLE[FM_TABLE.len() - 1].0 {
        return 0.0;
    }
    let i = FM_TABLE
        .iter()
        .position(|r| r.0 >= frequency)
        .expect("within the table");
    let (f0, f1) = (FM_TABLE[i - 1].0, FM_TABLE[i].0);
    let w = (frequency - f0) / (f1 - f0);
    value(i - 1) + w * (value(i) - value(i - 1))
}

pub fn coupling_multiplier(coupling: Coupling, v: f64) -> f64 {
    match (coupling, v < 75.0) {
        (Coupling::Good, _) => 1.0,
        (Coupling::Fair, true) => 0.95,
        (Coupling::Fair, false) => 1.0,
        (Coupling::Poor, _) => 0.90,
    }
}

/// The equation at origin and destination of a lift of `load_kg`.
pub fn niosh(
    load_kg: f64,
    origin: LiftEnd,
    destination: LiftEnd,
    frequency: f64,
    duration: LiftDuration,
    coupling: Coupling,
) -> NioshResult {
    let d = (destination.v - origin.v).abs();
    let end = |e: LiftEnd| {
        let (hm, vm, dm, am) = (
            horizontal_multiplier(e.h),
            vertical_multiplier(e.v),
            distance_multiplier(d),
            asymmetric_multiplier(e.a),
        );
        let (fm, cm) = (
            frequency_multiplier(frequency, duration, e.v),
            coupling_multiplier(coupling, e.v),
        );
        let rwl = LOAD_CONSTANT * hm * vm * dm * am * fm * cm;
        NioshEnd {
            h_cm: e.h,
            v_cm: e.v,
            a_deg: e.a,
            hm,
            vm,
            dm,
            am,
            fm,
            cm,
            rwl,
            lifting_index: if rwl > 0.0 {
                load_kg / rwl
            } else {
                f64::INFINITY
            },
        }
    };
    let (o, t) = (end(origin), end(destination));
    NioshResult {
        load_kg,
        frequency,
        duration,
        coupling,
        d_cm: d,
        rwl: o.rwl.min(t.rwl),
        lifting_index: o.lifting_index.max(t.lifting_index),
        origin: o,
        destination: t,
    }
}

/// The measures of a result. `loads` are the task's external forces (for the L5/S1
/// moment) and `lifting` its `[lifting]` table, if any (checked with the task by
/// `motus_ocp::task::check_lifting`).
pub fn ergonomics(
    result: &ResultFile,
    model: &Model,
    loads: &[ExternalForce],
    lifting: Option<&LiftingSpec>,
    file: &Path,
) -> Result<Ergonomics, ReportError> {
    let tr = &result.trajectory;
    let n = model.dof();
    let m = tr.time.len();
    if m == 0
        || tr.tau.len() != m
        || tr.q.len() != m
        || tr.tau.iter().chain(&tr.q).any(|r| r.len() != n)
    {
        return Err(ReportError::invalid(
            file,
            "the trajectory does not match the model",
        ));
    }
    let weights = trapezoid_weights(&tr.time);
    let span: f64 = weights.iter().sum();
    let rms = |values: &mut dyn Iterator<Item = f64>| -> f64 {
        let s: f64 = values.zip(&weights).map(|(v, w)| v * v * w).sum();
        if span > 0.0 {
            (s / span).sqrt()
        } else {
            0.0
        }
    };
    let mut joints = Vec::with_capacity(n);
    for (j, joint) in model.joints.iter().enumerate() {
        if !joint.actuated {
            continue;
        }
        let peak = tr.tau.iter().map(|t| t[j].abs()).fold(0.0, f64::max);
        let (lo, hi) = (joint.tau_lower, joint.tau_upper);
        let percent = (lo.is_finite() && hi.is_finite()).then(|| {
            tr.tau
                .iter()
                .map(|t| {
                    let v = t[j];
                    if v >= 0.0 {
                        if hi > 0.0 {
                            v / hi
                        } else {
                            0.0
                        }
                    } else if lo < 0.0 {
                        v / lo
                    } else {
                        0.0
                    }
                })
                .fold(0.0, f64::max)
                * 100.0
        });
        joints.push(JointLoad {
            joint: joint.name.clone(),
            peak,
            rms: rms(&mut tr.tau.iter().map(|t| t[j])),
            peak_percent_of_limit: percent,
        });
    }
    let l5s1 = match model
        .joints
        .iter()
        .position(|j| j.name.starts_with("lumbar"))
    {
        None => None,
        Some(root) => {
            let moments: Vec<[f64; 3]> = (0..m)
                .map(|k| spine_moment(model, root, &tr.q[k], &tr.qd[k], &tr.qdd[k], loads))
                .collect();
            let norm = |v: &[f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let mut comp = [0.0f64; 3];
            for v in &moments {
                for i in 0..3 {
                    comp[i] = comp[i].max(v[i].abs());
                }
            }
            Some(SpineMoment {
                joint: model.joints[root].name.clone(),
                peak: moments.iter().map(norm).fold(0.0, f64::max),
                rms: rms(&mut moments.iter().map(norm)),
                peak_components: comp,
            })
        }
    };
    let niosh = match lifting {
        None => None,
        Some(l) => Some(lift_measures(model, tr, loads, l, file)?),
    };
    Ok(Ergonomics {
        joints,
        l5s1,
        niosh,
    })
}

fn trapezoid_weights(t: &[f64]) -> Vec<f64> {
    let m = t.len();
    let mut w = vec![0.0; m];
    for k in 1..m {
        let h = 0.5 * (t[k] - t[k - 1]);
        w[k - 1] += h;
        w[k] += h;
    }
    w
}

fn lift_measures(
    model: &Model,
    tr: &crate::result::Trajectory,
    loads: &[ExternalForce],
    l: &LiftingSpec,
    file: &Path,
) -> Result<NioshResult, ReportError> {
    let default_hands = ["r_hand".to_string(), "l_hand".to_string()];
    let hands: &[String] = l.hands.as_deref().unwrap_or(&default_hands);
    let default_feet: Vec<String> = ["r_ankle", "l_ankle"]
        .iter()
        .filter(|p| model.point_index(p).is_some())
        .map(|p| p.to_string())
        .collect();
    let feet: &[String] = l.feet.as_deref().unwrap_or(&default_feet);
    let load = match l.load_mass {
        Some(m) => m,
        None => loads.iter().map(|f| (-f.force[2]).max(0.0)).sum::<f64>() / 9.81,
    };
    if load.is_nan() || load <= 0.0 {
        return Err(ReportError::invalid(
            file,
            "`lifting.load_mass`: the task has no downward loads to take the object's mass from; give load_mass",
        ));
    }
    let mut data = Data::<f64>::new(model);
    let mut mid = |q: &[f64], names: &[String]| -> Result<[f64; 3], ReportError> {
        forward_kinematics(model, &mut data, q);
        let mut s = [0.0; 3];
        if names.is_empty() {
            return Ok(s);
        }
        for name in names {
            let i = model.point_index(name).ok_or_else(|| {
                ReportError::invalid(file, format!("`lifting`: unknown point `{name}`"))
            })?;
            let p = &model.points[i];
            let x = point_position(&data, p.link, &p.position).0;
            for k in 0..3 {
                s[k] += x[k] / names.len() as f64;
            }
        }
        Ok(s)
    };
    let mut end = |q: &[f64]| -> Result<LiftEnd, ReportError> {
        let h = mid(q, hands)?;
        let f = mid(q, feet)?;
        let (dx, dy) = (h[0] - f[0], h[1] - f[1]);
        Ok(LiftEnd {
            h: 100.0 * dx.hypot(dy),
            v: 100.0 * (h[2] - l.floor_z),
            a: dy.atan2(dx).abs().to_degrees(),
        })
    };
    let origin = end(&tr.q[0])?;
    let destination = end(&tr.q[tr.q.len() - 1])?;
    Ok(niosh(
        load,
        origin,
        destination,
        l.frequency,
        l.duration,
        l.coupling,
    ))
}

/// The net moment (N m, world axes) that the rest of the body exerts on the subtree of
/// joint `root` about the L5/S1 point, at one state.
pub fn spine_moment(
    model: &Model,
    root: usize,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    loads: &[ExternalForce],
) -> [f64; 3] {
    let n = model.dof();
    let qt: Vec<HyperDual64> = (0..n)
        .map(|i| HyperDual64::new(q[i], qd[i], qd[i], qdd[i]))
        .collect();
    let mut data = Data::<HyperDual64>::new(model);
    forward_kinematics(model, &mut data, &qt);
    let in_subtree = |mut j: usize| loop {
        if j == root {
            return true;
        }
        match model.joints[j].parent {
            Some(p) => j = p,
            None => return false,
        }
    };
    let p = match model.point_index("l5s1") {
        Some(i) => {
            let pt = &model.points[i];
            point_position(&data, pt.link, &pt.position).re()
        }
        None => data.world_translation[root].re(),
    };
    let g = model.gravity;
    let mut total = [0.0; 3];
    let add = |t: &mut [f64; 3], v: [f64; 3]| (0..3).for_each(|i| t[i] += v[i]);
    for (j, link) in model.links.iter().enumerate() {
        if link.mass == 0.0 || !in_subtree(j) {
            continue;
        }
        let r: &M3<HyperDual64> = &data.world_rotation[j];
        let c = point_position(&data, j, &link.com);
        let pos = c.re();
        let acc = c.0.map(|x| x.eps1eps2);
        let (omega, alpha) = angular_rates(r);
        let rot = r.re();
        // World inertia about the COM: R I R^T.
        let mut iw = [[0.0; 3]; 3];
        for a in 0..3 {
            for b in 0..3 {
                let mut s = 0.0;
                for k in 0..3 {
                    for l in 0..3 {
                        s += rot[a][k] * link.inertia[k][l] * rot[b][l];
                    }
                }
                iw[a][b] = s;
            }
        }
        let mv = |m: &[[f64; 3]; 3], v: &[f64; 3]| {
            [0, 1, 2].map(|a| m[a][0] * v[0] + m[a][1] * v[1] + m[a][2] * v[2])
        };
        let iw_alpha = mv(&iw, &alpha);
        let gyro = cross(&omega, &mv(&iw, &omega));
        let f = [0, 1, 2].map(|k| link.mass * (acc[k] - g[k]));
        let arm = [0, 1, 2].map(|k| pos[k] - p[k]);
        add(&mut total, iw_alpha);
        add(&mut total, gyro);
        add(&mut total, cross(&arm, &f));
    }
    for l in loads {
        if !in_subtree(l.link) {
            continue;
        }
        let x = point_position(&data, l.link, &l.point).re();
        let arm = [0, 1, 2].map(|k| x[k] - p[k]);
        let m = cross(&arm, &l.force);
        add(&mut total, m.map(|v| -v));
    }
    total
}

fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// omega and alpha (world) from R(t) in hyper-dual numbers: omega^ = R' R^T,
/// alpha^ = R'' R^T + R' R'^T.
fn angular_rates(r: &M3<HyperDual64>) -> ([f64; 3], [f64; 3]) {
    let part = |f: fn(&HyperDual64) -> f64| -> [[f64; 3]; 3] { r.0.map(|row| row.map(|x| f(&x))) };
    let (r0, r1, r2) = (part(|x| x.re), part(|x| x.eps1), part(|x| x.eps1eps2));
    let prod_t = |a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]| {
        let mut o = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                o[i][j] = (0..3).map(|k| a[i][k] * b[j][k]).sum();
            }
        }
        o
    };
    let w = prod_t(&r1, &r0);
    let a1 = prod_t(&r2, &r0);
    let a2 = prod_t(&r1, &r1);
    let vee = |m: [[f64; 3]; 3]| [m[2][1], m[0][2], m[1][0]];
    let mut al = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            al[i][j] = a1[i][j] + a2[i][j];
        }
    }
    (vee(w), vee(al))
}

/// The measures as a plain-text table.
pub fn ergonomics_table(e: &Ergonomics) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "{:<32} {:>10} {:>10} {:>12}\n",
        "joint", "peak N m", "RMS N m", "peak % limit"
    ));
    for j in &e.joints {
        let pct = j
            .peak_percent_of_limit
            .map_or("-".to_string(), |p| format!("{p:.1}"));
        s.push_str(&format!(
            "{:<32} {:>10.3} {:>10.3} {:>12}\n",
            j.joint, j.peak, j.rms, pct
        ));
    }
    if let Some(l) = &e.l5s1 {
        s.push_str(&format!(
            "\nnet L5/S1 moment (body above {}): peak {:.2} N m, RMS {:.2} N m; peak |Mx| {:.2}, |My| {:.2}, |Mz| {:.2} N m\n",
            l.joint, l.peak, l.rms, l.peak_components[0], l.peak_components[1], l.peak_components[2]
        ));
    }
    if let Some(n) = &e.niosh {
        s.push_str(&format!(
            "\nrevised NIOSH lifting equation: load {:.2} kg, {} lifts/min, {:?} duration, {:?} coupling, D = {:.1} cm\n",
            n.load_kg, n.frequency, n.duration, n.coupling, n.d_cm
        ));
        s.push_str(&format!(
            "{:<12} {:>7} {:>7} {:>7} {:>5} {:>5} {:>5} {:>5} {:>5} {:>5} {:>8} {:>6}\n",
            "", "H cm", "V cm", "A deg", "HM", "VM", "DM", "AM", "FM", "CM", "RWL kg", "LI"
        ));
        for (name, x) in [("origin", &n.origin), ("destination", &n.destination)] {
            s.push_str(&format!(
                "{:<12} {:>7.1} {:>7.1} {:>7.1} {:>5.2} {:>5.2} {:>5.2} {:>5.2} {:>5.2} {:>5.2} {:>8.2} {:>6.2}\n",
                name, x.h_cm, x.v_cm, x.a_deg, x.hm, x.vm, x.dm, x.am, x.fm, x.cm, x.rwl, x.lifting_index
            ));
        }
        s.push_str(&format!(
            "RWL {:.2} kg, lifting index {:.2}\n",
            n.rwl, n.lifting_index
        ));
    }
    s
}
