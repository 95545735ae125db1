//! The start posture on the ground: the posture nearest a given one in which the
//! contact points that touch the ground at t = 0 lie on the plane.

use motus_model::dynamics::{center_of_mass, forward_kinematics, point_jacobian, point_position};
use motus_model::{Data, Model};
use nalgebra::{DMatrix, DVector};

/// Gauss-Newton steps before giving up.
const MAX_STEPS: usize = 400;
/// Longest step of any joint, rad or m.
const MAX_STEP: f64 = 0.1;
/// Heights within this of the ground count as on it, m.
const TOLERANCE: f64 = 1e-10;

/// Moves `q` to put every point of `points` at height `ground` by minimum-norm
/// Gauss-Newton steps (each the least change of q that zeroes the linearized heights),
/// so the result is the nearest such posture to first order. Fails when the heights
/// cannot be reached or the posture leaves the joint limits.
pub(super) fn settle(
    model: &Model,
    q: &mut [f64],
    points: &[usize],
    ground: f64,
) -> Result<(), String> {
    if points.is_empty() {
        return Err("no contact touches the ground at t = 0".into());
    }
    let rows: Vec<(Placed, usize, f64)> = points
        .iter()
        .map(|&p| (Placed::Point(p), 2, ground))
        .collect();
    let worst = place_points(model, q, &rows, &[], false);
    // NaN heights fail too.
    if worst.is_nan() || worst > TOLERANCE {
        return Err(format!(
            "could not put the contact points on the ground: {worst:.3e} m off after \
             {MAX_STEPS} steps"
        ));
    }
    check_limits(model, q).map_err(|m| format!("the posture on the ground {m}"))
}

/// What a row of [`place_points`] places.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Placed {
    /// A model point.
    Point(usize),
    /// The whole-body centre of mass.
    CenterOfMass,
}

/// Moves `q` by minimum-norm Gauss-Newton steps of the joints not in `fixed` until every
/// `(what, axis, value)` of `rows` holds (world coordinates, m); returns the largest miss
/// left (NaN if a position is not a number). With `within_limits`, every step ends
/// with the joints put back inside their limits (projected Gauss-Newton).
pub(crate) fn place_points(
    model: &Model,
    q: &mut [f64],
    rows: &[(Placed, usize, f64)],
    fixed: &[usize],
    within_limits: bool,
) -> f64 {
    let n = model.dof();
    let mut data = Data::<f64>::new(model);
    let mut jac = vec![0.0; 3 * n];
    let mut worst = f64::INFINITY;
    for _ in 0..MAX_STEPS {
        forward_kinematics(model, &mut data, q);
        let mut rates = DMatrix::<f64>::zeros(rows.len(), n);
        let mut gaps = DVector::<f64>::zeros(rows.len());
        for (r, &(what, axis, value)) in rows.iter().enumerate() {
            match what {
                Placed::Point(p) => {
                    let pt = &model.points[p];
                    gaps[r] = point_position(&data, pt.link, &pt.position).0[axis] - value;
                    point_jacobian(model, &data, pt.link, &pt.position, &mut jac);
                    rates
                        .row_mut(r)
                        .copy_from_slice(&jac[axis * n..(axis + 1) * n]);
                }
                Placed::CenterOfMass => {
                    gaps[r] = center_of_mass(model, &data).0[axis] - value;
                    let total = model.total_mass();
                    for (j, link) in model.links.iter().enumerate() {
                        point_jacobian(model, &data, j, &link.com, &mut jac);
                        for k in 0..n {
                            rates[(r, k)] += link.mass / total * jac[axis * n + k];
                        }
                    }
                }
            }
        }
        for &j in fixed {
            rates.column_mut(j).fill(0.0);
        }
        worst = gaps.amax();
        if worst.is_nan() || worst <= TOLERANCE {
            break;
        }
        // Points of one rigid foot give dependent rows: the pseudo-inverse takes the
        // least-squares step in their span.
        let gram = &rates * rates.transpose();
        let cutoff = 1e-12 * gram.amax().max(1.0);
        let Ok(inverse) = gram.pseudo_inverse(cutoff) else {
            return f64::NAN;
        };
        let step = rates.transpose() * (inverse * &gaps);
        // Near a straight knee the linearized step is far too long (the leg's length
        // changes with the square of the knee angle): cap it and take more steps.
        let shrink = (MAX_STEP / step.amax()).min(1.0);
        for (qi, s) in q.iter_mut().zip(step.iter()) {
            *qi -= shrink * s;
        }
        if within_limits {
            for (j, joint) in model.joints.iter().enumerate() {
                q[j] = q[j].clamp(joint.q_lower, joint.q_upper);
            }
        }
    }
    worst
}

/// An error naming the first joint of `q` outside its limits ("puts joint ...").
pub(crate) fn check_limits(model: &Model, q: &[f64]) -> Result<(), String> {
    for (j, (joint, &v)) in model.joints.iter().zip(q.iter()).enumerate() {
        if v < joint.q_lower || v > joint.q_upper {
            return Err(format!(
                "puts joint `{}` (index {j}) at {v:.6}, outside its limits [{}, {}]; \
                 start from a posture nearer the ground",
                joint.name, joint.q_lower, joint.q_upper
            ));
        }
    }
    Ok(())
}
