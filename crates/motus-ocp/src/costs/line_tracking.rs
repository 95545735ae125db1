//! Line tracking (the paper's case 3, eq. 43): the integral of (y_p - y_des(x_p))^2, with
//! y_des the straight line in the world x-y plane through the start and end positions of
//! a point.

use super::CostPoint;
use motus_model::dynamics::point_position;
use motus_model::spatial::Real;
use motus_model::Model;

#[derive(Debug, Clone, PartialEq)]
pub struct LineTracking {
    pub weight: f64,
    link: usize,
    position: [f64; 3],
    from: [f64; 2],
    to: [f64; 2],
}

impl LineTracking {
    pub fn new(weight: f64, model: &Model, point: usize, from: [f64; 2], to: [f64; 2]) -> Self {
        let p = &model.points[point];
        Self {
            weight,
            link: p.link,
            position: p.position,
            from,
            to,
        }
    }

    pub fn value<S: Real>(&self, at: &CostPoint<S>, weight: f64) -> S {
        let x = point_position(at.kinematics(), self.link, &self.position);
        let (from, to) = (self.from, self.to);
        let slope = (to[1] - from[1]) / (to[0] - from[0]);
        let e = x.0[1] - (x.0[0] - from[0]) * slope - from[1];
        e * e * weight
    }
}
