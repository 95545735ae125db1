//! What each variable and constraint row of a transcription stands for, so that the
//! multipliers of a solve on one mesh can start a solve on another.
//!
//! A path quantity (a torque at an evaluation point, the equations of motion there, a
//! state node) carries a multiplier that approximates a density times its share of the
//! time axis: the discrete Lagrangian sum_k lambda_k c_k(s_k) approximates the integral
//! of lambda(s) c(s) ds, so lambda_k ~ w_k lambda(s_k) with w_k the point's quadrature
//! weight. [`transfer`] divides each coarse multiplier by its weight, interpolates the
//! density linearly in s within its family (same kind, same joint or row), and
//! multiplies by the fine weight. Quantities without a time (the final time, boundary
//! conditions, end-effector targets) keep their value where both meshes have the same
//! number of them. The interior-point method takes the result as its warm start
//! (IPOPT's warm_start_init_point).

use std::collections::HashMap;

/// The kind of quantity and the index that tells quantities of one kind apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Family {
    /// The free final time T.
    Time,
    /// A state variable of joint j: q at a node, or a control point.
    State(usize),
    /// Hermite's node derivative dq/ds of joint j.
    StateRate(usize),
    /// A torque variable of joint j.
    Tau(usize),
    /// Differential inclusion: the torque limit of joint j at an evaluation point.
    TorqueLimit(usize),
    /// Direct collocation: the equation of motion of joint j at an evaluation point.
    Defect(usize),
    /// End-effector path bound r (`constraints.point_bounds`) at an evaluation point.
    PointBound(usize),
    /// Collision pair c at an evaluation point.
    Collision(usize),
    /// Final end-effector target row r.
    Target(usize),
    /// Boundary condition r, in the order they are built.
    Boundary(usize),
    /// A joint condition of `waypoints[w]` (in time order).
    Waypoint(usize),
    /// Hermite acceleration continuity of joint j.
    Continuity(usize),
    /// A linear path bound of joint j: what it bounds (see `PathBound`).
    PathBound(usize, PathBound),
    /// State variable elimination: final-state row r.
    ShootingFinal(usize),
    /// State variable elimination: the position bound of bounded joint r.
    ShootingBound(usize),
    /// Axis a of the ground reaction force of contact point c.
    ContactForce(usize, usize),
    /// Face f of the friction pyramid of contact point c.
    Friction(usize, usize),
    /// Axis a of contact point c held on the ground.
    ContactHold(usize, usize),
}

impl Family {
    /// Whether a bound of this family limits the state along the path (a joint,
    /// velocity, end-effector or collision bound at a point), as opposed to the
    /// controls (torques), the time or the boundary conditions. A state constraint's
    /// multiplier may concentrate at the junctions of its arcs, where no density
    /// describes it.
    pub fn is_state_constraint(self) -> bool {
        matches!(
            self,
            Family::State(_)
                | Family::StateRate(_)
                | Family::PointBound(_)
                | Family::PathBound(..)
                | Family::Collision(_)
                | Family::ShootingBound(_)
                | Family::ContactHold(..)
        )
    }
}

/// What a linear path bound limits: with a free final time a velocity or acceleration
/// limit is two rows (`Below`, `Above`: the limit scales with a power of T), with a
/// fixed one a single row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PathBound {
    Position,
    VelocityBelow,
    VelocityAbove,
    Velocity,
    Acceleration,
    AccelerationBelow,
    AccelerationAbove,
}

/// One variable or row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Site {
    pub family: Family,
    /// Normalized time s = t / T of a path quantity, with the share of [0, 1] it
    /// stands for (its quadrature weight, or its node spacing).
    pub at: Option<(f64, f64)>,
}

impl Site {
    /// A quantity without a time.
    pub fn fixed(family: Family) -> Self {
        Self { family, at: None }
    }
    /// A path quantity at normalized time `s` with weight `weight`.
    pub fn path(family: Family, s: f64, weight: f64) -> Self {
        Self {
            family,
            at: Some((s, weight)),
        }
    }
}

/// Trapezoid weights of sorted node times: (t_{m+1} - t_{m-1}) / 2, half the one gap
/// at the ends.
pub fn spacings(times: &[f64]) -> Vec<f64> {
    let k = times.len();
    (0..k)
        .map(|m| {
            let lo = times[m.saturating_sub(1)];
            let hi = times[(m + 1).min(k - 1)];
            (0.5 * (hi - lo)).max(f64::MIN_POSITIVE)
        })
        .collect()
}

#[derive(Default)]
struct Known {
    /// (s, density), sorted by s.
    path: Vec<(f64, f64)>,
    /// Values of the timeless quantities, in order.
    fixed: Vec<f64>,
}

/// Multipliers on `to`'s sites from `values` on `from`'s (see the module doc); a
/// family that `from` lacks starts at zero.
pub fn transfer(from: &[Site], values: &[f64], to: &[Site]) -> Vec<f64> {
    let mut known: HashMap<Family, Known> = HashMap::new();
    for (site, &v) in from.iter().zip(values) {
        let k = known.entry(site.family).or_default();
        match site.at {
            Some((s, w)) => k.path.push((s, v / w)),
            None => k.fixed.push(v),
        }
    }
    for k in known.values_mut() {
        k.path.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    let mut fixed_count: HashMap<Family, usize> = HashMap::new();
    for site in to.iter().filter(|s| s.at.is_none()) {
        *fixed_count.entry(site.family).or_default() += 1;
    }
    let mut ordinal: HashMap<Family, usize> = HashMap::new();
    to.iter()
        .map(|site| {
            let Some(k) = known.get(&site.family) else {
                return 0.0;
            };
            match site.at {
                Some((s, w)) => interpolate(&k.path, s) * w,
                None => {
                    let i = ordinal.entry(site.family).or_default();
                    *i += 1;
                    if k.fixed.len() == fixed_count[&site.family] {
                        k.fixed[*i - 1]
                    } else {
                        0.0
                    }
                }
            }
        })
        .collect()
}

/// Piecewise-linear interpolation of sorted (s, value) pairs, constant beyond the ends.
fn interpolate(points: &[(f64, f64)], s: f64) -> f64 {
    let (Some(first), Some(last)) = (points.first(), points.last()) else {
        return 0.0;
    };
    if s <= first.0 {
        return first.1;
    }
    if s >= last.0 {
        return last.1;
    }
    let k = points.partition_point(|p| p.0 <= s);
    let (a, b) = (points[k - 1], points[k]);
    if b.0 > a.0 {
        a.1 + (b.1 - a.1) * (s - a.0) / (b.0 - a.0)
    } else {
        a.1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_density_moves_between_meshes_and_timeless_values_keep_their_order() {
        // A multiplier density lambda(s) = 1 + s on a 4-interval mesh (trapezoid
        // weights), moved to an 8-interval one; two boundary rows; a family only the
        // coarse mesh has.
        let mesh = |n: usize| -> Vec<Site> {
            let h = 1.0 / n as f64;
            let mut v: Vec<Site> = (0..=n)
                .map(|i| {
                    let w = if i == 0 || i == n { 0.5 * h } else { h };
                    Site::path(Family::TorqueLimit(0), i as f64 * h, w)
                })
                .collect();
            v.push(Site::fixed(Family::Boundary(0)));
            v.push(Site::fixed(Family::Boundary(1)));
            v
        };
        let coarse = mesh(4);
        let mut values: Vec<f64> = coarse
            .iter()
            .map(|s| s.at.map_or(0.0, |(s, w)| (1.0 + s) * w))
            .collect();
        let nb = values.len();
        values[nb - 2] = 3.0;
        values[nb - 1] = -4.0;
        let mut from = coarse.clone();
        from.push(Site::fixed(Family::Target(0)));
        values.push(7.0);
        let fine = mesh(8);
        let moved = transfer(&from, &values, &fine);
        for (site, v) in fine.iter().zip(&moved) {
            if let Some((s, w)) = site.at {
                approx::assert_relative_eq!(*v, (1.0 + s) * w, epsilon = 1e-12);
            }
        }
        assert_eq!(&moved[moved.len() - 2..], &[3.0, -4.0]);
        // A family the source lacks starts at zero; one whose count differs too.
        let mut to = fine.clone();
        to.push(Site::fixed(Family::Time));
        to.push(Site::fixed(Family::Boundary(0)));
        let moved = transfer(&from, &values, &to);
        assert_eq!(moved[moved.len() - 4..], [0.0, -4.0, 0.0, 0.0]);
    }

    #[test]
    fn spacings_are_half_the_neighbour_gap() {
        let s = spacings(&[0.0, 0.1, 0.3, 0.6]);
        let want = [0.05, 0.15, 0.25, 0.15];
        for (a, b) in s.iter().zip(want) {
            approx::assert_relative_eq!(*a, b, epsilon = 1e-15);
        }
    }
}
