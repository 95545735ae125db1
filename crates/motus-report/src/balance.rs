//! What holds a body up, per sample of a result: the ground reaction force of each
//! contact (a foot), the centres of pressure on the ground plane, the whole-body centre
//! of mass and its velocity, and the net moment at L5/S1 along the lumbar joints' axes;
//! the support polygon for plots.
//!
//! The centre of pressure of forces F_p at points r_p is the point P of the plane
//! z = h about which their moment has no horizontal part (as a force plate reports it):
//! with F = sum F_p and M = sum r_p x F_p about the world origin,
//! P_x = (h F_x - M_y) / F_z and P_y = (M_x + h F_y) / F_z. For points on the plane it is
//! the F_z-weighted mean of the points, so it lies in their convex hull when every
//! F_z >= 0. It is undefined (`None`) while F_z <= [`COP_MIN_FORCE`] x the body's weight.

use crate::ergonomics::spine_moment;
use crate::kinematics::{joint_columns, reorder};
use crate::result::Trajectory;
use motus_model::dynamics::{center_of_mass_motion, forward_kinematics, point_position};
use motus_model::{Data, ExternalForce, Model};

/// Below this fraction of the body's weight (m |g|) of vertical force a centre of
/// pressure is not defined (written `null`, an empty CSV field).
pub const COP_MIN_FORCE: f64 = 1e-3;

/// The prefix of the joints along whose axes the L5/S1 moment is given (OpenSim's
/// lumbar_extension, lumbar_bending, lumbar_rotation).
pub const LUMBAR_PREFIX: &str = "lumbar_";

/// Centre of pressure (x, y) on the plane z = `height` of `forces` at `points` (world,
/// m and N); `None` when the total vertical force is at most `min_force`.
pub fn center_of_pressure(
    points: &[[f64; 3]],
    forces: &[[f64; 3]],
    height: f64,
    min_force: f64,
) -> Option<[f64; 2]> {
    let (mut f, mut m) = ([0.0; 3], [0.0; 3]);
    for (r, p) in points.iter().zip(forces) {
        for a in 0..3 {
            f[a] += p[a];
        }
        m[0] += r[1] * p[2] - r[2] * p[1];
        m[1] += r[2] * p[0] - r[0] * p[2];
    }
    (f[2] > min_force.max(0.0))
        .then(|| [(height * f[0] - m[1]) / f[2], (m[0] + height * f[1]) / f[2]])
}

/// The convex hull of `points` (x, y), counter-clockwise, without collinear points
/// (Andrew's monotone chain); fewer than three points are returned as they are.
pub fn support_polygon(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = points.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &x in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], x) <= 0.0
            {
                hull.pop();
            }
            hull.push(x);
        }
        hull.pop();
    }
    hull
}

/// Whether contact `c` of `traj` touches the ground at sample `i` (its phases are in
/// normalized time of the trajectory's span).
pub fn in_touch(traj: &Trajectory, c: usize, i: usize) -> bool {
    let (t0, t1) = (traj.time[0], traj.time[traj.len() - 1]);
    let s = if t1 > t0 {
        (traj.time[i] - t0) / (t1 - t0)
    } else {
        0.0
    };
    (traj.contacts[c].phases.iter()).any(|p| s >= p[0] - 1e-12 && s <= p[1] + 1e-12)
}

/// World positions of the contact points at every sample, [sample][point].
pub fn contact_point_positions(
    traj: &Trajectory,
    model: &Model,
) -> Result<Vec<Vec<[f64; 3]>>, String> {
    let cols = joint_columns(traj, model)?;
    let points = (traj.contact_points.iter())
        .map(|name| {
            model.point_index(name).ok_or_else(|| {
                format!(
                    "contact point `{name}` is not a point of the model `{}`",
                    model.name
                )
            })
        })
        .collect::<Result<Vec<usize>, String>>()?;
    let mut data = Data::<f64>::new(model);
    Ok(traj
        .q
        .iter()
        .map(|q| {
            forward_kinematics(model, &mut data, &reorder(q, &cols));
            (points.iter())
                .map(|&p| point_position(&data, model.points[p].link, &model.points[p].position).0)
                .collect()
        })
        .collect())
}

/// Fills the balance arrays of `traj` (which has its motion, its contact points,
/// forces, `contacts` and `ground_height`; `loads` are the task's external forces):
/// per-contact forces and centres of pressure and the combined one (with contacts), the
/// centre of mass and its velocity (when the model has mass), the L5/S1 moment (when the
/// model has lumbar joints: the net moment on the body above L5/S1 about the L5/S1
/// point, [`spine_moment`], along each lumbar joint's axis).
pub fn add_balance(
    traj: &mut Trajectory,
    model: &Model,
    loads: &[ExternalForce],
) -> Result<(), String> {
    let cols = joint_columns(traj, model)?;
    let mass = model.total_mass();
    if mass > 0.0 {
        let mut data = Data::new(model);
        let (com, velocity): (Vec<Vec<f64>>, Vec<Vec<f64>>) = (traj.q.iter().zip(&traj.qd))
            .map(|(q, qd)| {
                let (x, v) = center_of_mass_motion(
                    model,
                    &mut data,
                    &reorder(q, &cols),
                    &reorder(qd, &cols),
                );
                (x.to_vec(), v.to_vec())
            })
            .unzip();
        traj.center_of_mass = com;
        traj.center_of_mass_velocity = velocity;
    }
    let lumbar: Vec<usize> = (0..model.dof())
        .filter(|&j| model.joints[j].name.starts_with(LUMBAR_PREFIX))
        .collect();
    if let Some(&root) = lumbar.first() {
        traj.l5_s1_joints = lumbar
            .iter()
            .map(|&j| model.joints[j].name.clone())
            .collect();
        let mut data = Data::<f64>::new(model);
        traj.l5_s1_moment = (0..traj.len())
            .map(|k| {
                let (q, qd, qdd) = (
                    reorder(&traj.q[k], &cols),
                    reorder(&traj.qd[k], &cols),
                    reorder(&traj.qdd[k], &cols),
                );
                let moment = spine_moment(model, root, &q, &qd, &qdd, loads);
                forward_kinematics(model, &mut data, &q);
                (lumbar.iter())
                    .map(|&j| {
                        let axis = model.joints[j]
                            .parent
                            .map_or([0.0, 0.0, 1.0], |p| data.world_rotation[p].col(2).0);
                        (0..3).map(|a| axis[a] * moment[a]).sum()
                    })
                    .collect()
            })
            .collect();
    }
    if traj.contacts.is_empty() || traj.forces.is_empty() {
        return Ok(());
    }
    let height = traj.ground_height.unwrap_or(0.0);
    let g = model.gravity;
    let min_force = COP_MIN_FORCE * mass * (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    let positions = contact_point_positions(traj, model)?;
    let ranges: Vec<std::ops::Range<usize>> = (traj.contacts.iter())
        .scan(0, |start, c| {
            let r = *start..*start + c.points.len();
            *start = r.end;
            Some(r)
        })
        .collect();
    let (mut forces, mut cops, mut combined) = (Vec::new(), Vec::new(), Vec::new());
    for (f, r) in traj.forces.iter().zip(&positions) {
        let point_forces: Vec<[f64; 3]> = f.chunks(3).map(|p| [p[0], p[1], p[2]]).collect();
        let (mut sums, mut centers) = (Vec::new(), Vec::new());
        for range in &ranges {
            for a in 0..3 {
                sums.push(point_forces[range.clone()].iter().map(|p| p[a]).sum());
            }
            let cop = center_of_pressure(
                &r[range.clone()],
                &point_forces[range.clone()],
                height,
                min_force,
            );
            centers.extend(cop.map_or([None; 2], |c| c.map(Some)));
        }
        let all = center_of_pressure(r, &point_forces, height, min_force);
        forces.push(sums);
        cops.push(centers);
        combined.push(all.map_or(vec![None; 2], |c| c.map(Some).to_vec()));
    }
    traj.contact_forces = forces;
    traj.contact_centers_of_pressure = cops;
    traj.center_of_pressure = combined;
    Ok(())
}
