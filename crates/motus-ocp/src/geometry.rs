//! Signed distances between collision shapes, generic over the scalar, for
//! collision-avoidance constraints `clearance(q(t_k)) >= margin`.
//!
//! Every shape is a convex core grown by a radius: a sphere is a point, a capsule a
//! segment, a box its own solid (radius 0). The signed distance of two shapes is the
//! distance between their cores minus both radii, so it is negative when they overlap.
//!
//! # Smoothing and approximations
//!
//! * Lengths `|v|` are evaluated as `|v|_eps = sqrt(|v|^2 + eps^2)` with
//!   [`SMOOTHING`] `eps = 1e-6` m, so that the gradient exists (is zero) at zero
//!   distance and no NaN appears. `|v| <= |v|_eps <= |v| + min(eps, eps^2 / (2 |v|))`:
//!   an overestimate of at most 1e-6 m, and below 1e-10 m at distances above 5 mm.
//! * Closest points on segments are found by clamping the segment parameters to [0, 1]
//!   (Ericson 2005, Real-Time Collision Detection, sec. 5.1.9): the distance is exact and
//!   continuous, its derivatives piecewise smooth (they jump where a clamp engages, and
//!   the distance of parallel segments has a kink in the rotation between them).
//!   Zero-length segments (squared length below [`ZERO_LENGTH_SQ`]) are treated as
//!   points. Segments with `sin^2` of their angle `theta` below [`PARALLEL`] are
//!   treated as parallel: the closest pair is the best of the four end points projected
//!   onto the other segment, exact for parallel segments and, for nearly parallel ones,
//!   too large by at most `min(theta L, (theta L)^2 / (2 D))` (`L` the longer segment,
//!   `D` the distance; `theta <= 1e-6`).
//! * Boxes use their exact signed distance field (negative inside), smoothed as
//!   `sdf_eps(p) = |max(|p_loc| - h, 0)|_eps + min(max_i(|p_loc,i| - h_i), 0)`,
//!   which is continuous and overestimates the exact field by at most `eps` (exactly
//!   `eps` inside). A segment's signed distance to a box (the minimum of the field
//!   over the segment) is computed exactly, without iterations:
//!   - inside (some point of the segment is in the box), the field along the segment is
//!     the maximum of six affine functions of the segment parameter, and its minimum is
//!     found among the end points and the pairwise crossings of those functions;
//!   - outside, the closest pair of a segment and a convex box is attained by an end
//!     point of the segment or on one of the 12 box edges, so the distance is the
//!     minimum of the two end-point distances and the 12 segment-edge distances.
//!
//!   Both branches carry the same `eps` bias, so the result is continuous at contact.
//! * Box-box distances (obstacles only; links carry spheres and capsules) take the
//!   minimum over the 24 edges of either box against the other box: exact when the boxes
//!   are apart, negative (but not the penetration depth) when they overlap.

use motus_model::dynamics::point_position;
use motus_model::spatial::{Real, M3, V3};
use motus_model::{Data, Model, Shape};
use serde::{Deserialize, Serialize};

/// `eps` of the smoothed length `sqrt(|v|^2 + eps^2)`, m.
pub const SMOOTHING: f64 = 1e-6;
/// Segments with a squared length below this (m^2) are points.
pub const ZERO_LENGTH_SQ: f64 = 1e-24;
/// Two segments are parallel when `|d1 x d2|^2 <= PARALLEL |d1|^2 |d2|^2`.
pub const PARALLEL: f64 = 1e-12;

/// A fixed obstacle in world coordinates (m), as written in a task file:
/// `{ type = "box", center = [0.5, 0, 0.2], half_extents = [0.1, 0.3, 0.2] }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum Obstacle {
    Sphere {
        center: [f64; 3],
        radius: f64,
    },
    /// The points within `radius` of the segment from `a` to `b`.
    Capsule {
        a: [f64; 3],
        b: [f64; 3],
        radius: f64,
    },
    /// A box with half side lengths `half_extents`, turned by `rotation_z` (rad) about
    /// the world z axis through its center.
    Box {
        center: [f64; 3],
        half_extents: [f64; 3],
        #[serde(default)]
        rotation_z: f64,
    },
}

impl Obstacle {
    /// Finite coordinates, positive radius and half extents.
    pub fn validate(&self) -> Result<(), String> {
        let finite = |name: &str, v: &[f64]| match v.iter().find(|x| !x.is_finite()) {
            Some(x) => Err(format!("`{name}` must be finite, got {x}")),
            None => Ok(()),
        };
        let positive = |name: &str, v: &[f64]| match v.iter().find(|x| **x <= 0.0) {
            Some(x) => Err(format!("`{name}` must be positive, got {x}")),
            None => Ok(()),
        };
        match self {
            Obstacle::Sphere { center, radius } => {
                finite("center", center)?;
                finite("radius", &[*radius])?;
                positive("radius", &[*radius])
            }
            Obstacle::Capsule { a, b, radius } => {
                finite("a", a)?;
                finite("b", b)?;
                finite("radius", &[*radius])?;
                positive("radius", &[*radius])
            }
            Obstacle::Box {
                center,
                half_extents,
                rotation_z,
            } => {
                finite("center", center)?;
                finite("half_extents", half_extents)?;
                finite("rotation_z", &[*rotation_z])?;
                positive("half_extents", half_extents)
            }
        }
    }

    /// The obstacle as a [`WorldShape`] of any scalar type.
    pub fn world<S: Real>(&self) -> WorldShape<S> {
        match *self {
            Obstacle::Sphere { center, radius } => WorldShape::Sphere {
                center: V3::from_f64(center),
                radius,
            },
            Obstacle::Capsule { a, b, radius } => WorldShape::Capsule {
                a: V3::from_f64(a),
                b: V3::from_f64(b),
                radius,
            },
            Obstacle::Box {
                center,
                half_extents,
                rotation_z,
            } => {
                let (s, co) = rotation_z.sin_cos();
                WorldShape::Box {
                    center: V3::from_f64(center),
                    rotation: M3::from_f64([[co, -s, 0.0], [s, co, 0.0], [0.0, 0.0, 1.0]]),
                    half_extents,
                }
            }
        }
    }
}

/// A shape placed in world coordinates; the points may carry derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WorldShape<S> {
    Sphere {
        center: V3<S>,
        radius: f64,
    },
    Capsule {
        a: V3<S>,
        b: V3<S>,
        radius: f64,
    },
    /// `p_world = center + rotation p_box` (the columns of `rotation` are the box axes);
    /// the box is `|p_box,i| <= half_extents[i]`.
    Box {
        center: V3<S>,
        rotation: M3<S>,
        half_extents: [f64; 3],
    },
}

/// A link's shape moved to world coordinates. Needs [`forward_kinematics`].
pub fn link_shape<S: Real>(data: &Data<S>, link: usize, shape: &Shape) -> WorldShape<S> {
    match shape {
        Shape::Sphere { center, radius } => WorldShape::Sphere {
            center: point_position(data, link, center),
            radius: *radius,
        },
        Shape::Capsule { a, b, radius } => WorldShape::Capsule {
            a: point_position(data, link, a),
            b: point_position(data, link, b),
            radius: *radius,
        },
    }
}

#[inline(always)]
fn min_s<S: Real>(x: S, y: S) -> S {
    if y.re() < x.re() {
        y
    } else {
        x
    }
}

#[inline(always)]
fn max_s<S: Real>(x: S, y: S) -> S {
    if y.re() > x.re() {
        y
    } else {
        x
    }
}

#[inline(always)]
fn clamp01<S: Real>(x: S) -> S {
    if x.re() < 0.0 {
        S::zero()
    } else if x.re() > 1.0 {
        S::one()
    } else {
        x
    }
}

/// `|v|_eps = sqrt(|v|^2 + eps^2)`, eps = [`SMOOTHING`].
#[inline(always)]
pub fn smooth_length<S: Real>(v: V3<S>) -> S {
    (v.norm_squared() + SMOOTHING * SMOOTHING).sqrt()
}

/// Distance from `p` to the segment `a b`: `|p - (a + t (b - a))|_eps` with
/// `t = clamp((p - a).(b - a) / |b - a|^2, 0, 1)` (`t = 0` for a zero-length segment).
pub fn point_segment_distance<S: Real>(p: V3<S>, a: V3<S>, b: V3<S>) -> S {
    let t = point_segment_closest(p, a, b);
    smooth_length(p - (a + (b - a).scale(t)))
}

/// The parameter `t` of the point of segment `a b` closest to `p` (see
/// [`point_segment_distance`]).
pub fn point_segment_closest<S: Real>(p: V3<S>, a: V3<S>, b: V3<S>) -> S {
    let d = b - a;
    let dd = d.norm_squared();
    if dd.re() <= ZERO_LENGTH_SQ {
        S::zero()
    } else {
        clamp01((p - a).dot(&d) / dd)
    }
}

/// Parameters `(s, t)` of a closest pair `p1 + s (q1 - p1)`, `p2 + t (q2 - p2)` of two
/// segments, both in [0, 1]: the unconstrained minimizer
/// `s = (b f - c e) / (a e - b^2)` clamped, then `t = (b s + f) / e` clamped and `s`
/// recomputed for a clamped `t` (for parallel segments the best end-point projection),
/// with `a = |d1|^2, e = |d2|^2, b = d1.d2, c = d1.r,
/// f = d2.r, r = p1 - p2` (Ericson 2005, sec. 5.1.9; see the module notes for the
/// degenerate cases).
pub fn segment_segment_closest<S: Real>(p1: V3<S>, q1: V3<S>, p2: V3<S>, q2: V3<S>) -> (S, S) {
    let (d1, d2, r) = (q1 - p1, q2 - p2, p1 - p2);
    let (a, e, f) = (d1.norm_squared(), d2.norm_squared(), d2.dot(&r));
    let (zero1, zero2) = (a.re() <= ZERO_LENGTH_SQ, e.re() <= ZERO_LENGTH_SQ);
    if zero1 && zero2 {
        return (S::zero(), S::zero());
    }
    if zero1 {
        return (S::zero(), clamp01(f / e));
    }
    let cc = d1.dot(&r);
    if zero2 {
        return (clamp01(-cc / a), S::zero());
    }
    let b = d1.dot(&d2);
    let denom = a * e - b * b;
    if denom.re() <= PARALLEL * a.re() * e.re() {
        // (Nearly) parallel: the best of the four end points against the other segment.
        let gap = |s: S, t: S| (r + d1.scale(s) - d2.scale(t)).norm_squared().re();
        let candidates = [
            (S::zero(), clamp01(f / e)),
            (S::one(), clamp01((b + f) / e)),
            (clamp01(-cc / a), S::zero()),
            (clamp01((b - cc) / a), S::one()),
        ];
        return candidates.into_iter().fold(candidates[0], |m, p| {
            if gap(p.0, p.1) < gap(m.0, m.1) {
                p
            } else {
                m
            }
        });
    }
    let mut s = clamp01((b * f - cc * e) / denom);
    let mut t = (b * s + f) / e;
    if t.re() < 0.0 {
        t = S::zero();
        s = clamp01(-cc / a);
    } else if t.re() > 1.0 {
        t = S::one();
        s = clamp01((b - cc) / a);
    }
    (s, t)
}

/// Distance between the segments `p1 q1` and `p2 q2` (at their closest pair, smoothed).
pub fn segment_segment_distance<S: Real>(p1: V3<S>, q1: V3<S>, p2: V3<S>, q2: V3<S>) -> S {
    let (s, t) = segment_segment_closest(p1, q1, p2, q2);
    smooth_length((p1 + (q1 - p1).scale(s)) - (p2 + (q2 - p2).scale(t)))
}

/// Smoothed signed distance field of the box `|p_i| <= h_i` at a point in box coordinates.
fn point_box_local<S: Real>(p: V3<S>, h: [f64; 3]) -> S {
    let mut outside = V3::zero();
    let mut inside = S::from(f64::NEG_INFINITY);
    for i in 0..3 {
        let a = p.0[i];
        let qi = if a.re() < 0.0 { -a } else { a } - h[i];
        outside.0[i] = max_s(qi, S::zero());
        inside = max_s(inside, qi);
    }
    smooth_length(outside) + min_s(inside, S::zero())
}

/// The 12 edges of the box `|p_i| <= h_i`, in box coordinates.
fn box_edges<S: Real>(h: [f64; 3]) -> [(V3<S>, V3<S>); 12] {
    let mut edges = [(V3::zero(), V3::zero()); 12];
    let mut k = 0;
    for i in 0..3 {
        let (j, l) = ((i + 1) % 3, (i + 2) % 3);
        for (sj, sl) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
            let mut p = [0.0; 3];
            p[j] = sj * h[j];
            p[l] = sl * h[l];
            let mut q = p;
            p[i] = -h[i];
            q[i] = h[i];
            edges[k] = (V3::from_f64(p), V3::from_f64(q));
            k += 1;
        }
    }
    edges
}

/// Signed distance of the segment `a b` (box coordinates) to the box `|p_i| <= h_i`:
/// `min_t sdf_eps(a + t (b - a))`, exact up to the `eps` bias (see the module notes).
fn segment_box_local<S: Real>(a: V3<S>, b: V3<S>, h: [f64; 3]) -> S {
    let d = b - a;
    // The six affine functions l_k(t) = +-(a_i + t d_i) - h_i: (value at 0, slope).
    let mut lines = [(S::zero(), S::zero()); 6];
    for i in 0..3 {
        lines[2 * i] = (a.0[i] - h[i], d.0[i]);
        lines[2 * i + 1] = (-a.0[i] - h[i], -d.0[i]);
    }
    let upper = |t: S| {
        lines
            .iter()
            .fold(S::from(f64::NEG_INFINITY), |m, &(v, s)| max_s(m, v + s * t))
    };
    // min over t in [0, 1] of the maximum: at an end point or where two lines of
    // opposite slopes cross.
    let mut inner = min_s(upper(S::zero()), upper(S::one()));
    for k in 0..6 {
        for l in k + 1..6 {
            let (vk, sk) = lines[k];
            let (vl, sl) = lines[l];
            if sk.re() * sl.re() > 0.0 || sk.re() == sl.re() {
                continue;
            }
            let t = (vl - vk) / (sk - sl);
            if t.re() > 0.0 && t.re() < 1.0 {
                inner = min_s(inner, upper(t));
            }
        }
    }
    if inner.re() <= 0.0 {
        return inner + SMOOTHING;
    }
    let mut m = min_s(point_box_local(a, h), point_box_local(b, h));
    for (p, q) in box_edges(h) {
        m = min_s(m, segment_segment_distance(a, b, p, q));
    }
    m
}

#[inline(always)]
fn to_box<S: Real>(p: V3<S>, center: V3<S>, rotation: &M3<S>) -> V3<S> {
    rotation.tr_mul_vec(&(p - center))
}

/// Signed distance (smoothed, see the module notes) from a point to a box placed at
/// `center` with axes `rotation` and half side lengths `h`.
pub fn point_box_distance<S: Real>(p: V3<S>, center: V3<S>, rotation: &M3<S>, h: [f64; 3]) -> S {
    point_box_local(to_box(p, center, rotation), h)
}

/// Signed distance (exact up to the `eps` bias) from the segment `a b` to a box:
/// the minimum of [`point_box_distance`] over the segment.
pub fn segment_box_distance<S: Real>(
    a: V3<S>,
    b: V3<S>,
    center: V3<S>,
    rotation: &M3<S>,
    h: [f64; 3],
) -> S {
    segment_box_local(to_box(a, center, rotation), to_box(b, center, rotation), h)
}

/// Signed distance between two shapes, m: negative when they overlap.
///
/// * sphere/capsule pairs: the point-point, point-segment or segment-segment distance
///   of the cores (smoothed) minus both radii;
/// * sphere/capsule and box: [`point_box_distance`] / [`segment_box_distance`] minus
///   the radius;
/// * box and box: the minimum over the 24 box edges of one box against the other.
pub fn shape_distance<S: Real>(a: &WorldShape<S>, b: &WorldShape<S>) -> S {
    use WorldShape::{Box, Capsule, Sphere};
    match (*a, *b) {
        (
            Sphere {
                center: p,
                radius: r1,
            },
            Sphere {
                center: q,
                radius: r2,
            },
        ) => smooth_length(p - q) - (r1 + r2),
        (Sphere { center, radius: r1 }, Capsule { a, b, radius: r2 })
        | (Capsule { a, b, radius: r2 }, Sphere { center, radius: r1 }) => {
            point_segment_distance(center, a, b) - (r1 + r2)
        }
        (
            Capsule {
                a: p1,
                b: q1,
                radius: r1,
            },
            Capsule {
                a: p2,
                b: q2,
                radius: r2,
            },
        ) => segment_segment_distance(p1, q1, p2, q2) - (r1 + r2),
        (
            Sphere { center: p, radius },
            Box {
                center,
                rotation,
                half_extents,
            },
        )
        | (
            Box {
                center,
                rotation,
                half_extents,
            },
            Sphere { center: p, radius },
        ) => point_box_distance(p, center, &rotation, half_extents) - radius,
        (
            Capsule { a: p, b: q, radius },
            Box {
                center,
                rotation,
                half_extents,
            },
        )
        | (
            Box {
                center,
                rotation,
                half_extents,
            },
            Capsule { a: p, b: q, radius },
        ) => segment_box_distance(p, q, center, &rotation, half_extents) - radius,
        (
            Box {
                center: ca,
                rotation: ra,
                half_extents: ha,
            },
            Box {
                center: cb,
                rotation: rb,
                half_extents: hb,
            },
        ) => {
            let edges_against = |c: V3<S>, r: M3<S>, h, co: V3<S>, ro: M3<S>, ho| {
                box_edges::<S>(h)
                    .into_iter()
                    .fold(S::from(f64::INFINITY), |m, (p, q)| {
                        let (p, q) = (c + r.mul_vec(&p), c + r.mul_vec(&q));
                        min_s(m, segment_box_distance(p, q, co, &ro, ho))
                    })
            };
            min_s(
                edges_against(ca, ra, ha, cb, rb, hb),
                edges_against(cb, rb, hb, ca, ra, ha),
            )
        }
    }
}

/// One clearance row of a [`CollisionBlock`].
#[derive(Debug, Clone, PartialEq)]
pub enum CollisionCheck {
    /// Shape `shape` of link `link` against a fixed obstacle.
    LinkObstacle {
        link: usize,
        shape: usize,
        obstacle: Obstacle,
    },
    /// Shape `shape_a` of link `link_a` against shape `shape_b` of link `link_b`.
    SelfPair {
        link_a: usize,
        shape_a: usize,
        link_b: usize,
        shape_b: usize,
    },
}

impl CollisionCheck {
    /// The smooth signed distance of the check's two shapes, with the forward
    /// kinematics of the posture in `data`.
    pub fn distance<S: Real>(&self, model: &Model, data: &Data<S>) -> S {
        let shape = |link: usize, k: usize| link_shape(data, link, &model.links[link].shapes[k]);
        match self {
            CollisionCheck::LinkObstacle {
                link,
                shape: k,
                obstacle,
            } => shape_distance(&shape(*link, *k), &obstacle.world()),
            CollisionCheck::SelfPair {
                link_a,
                shape_a,
                link_b,
                shape_b,
            } => shape_distance(&shape(*link_a, *shape_a), &shape(*link_b, *shape_b)),
        }
    }
}

/// Every check of a model among obstacles: for each obstacle, every shape of every link
/// (links in order), then for each pair of `model.self_collision`, every combination of
/// the two links' shapes.
pub fn collision_checks(model: &Model, obstacles: &[Obstacle]) -> Vec<CollisionCheck> {
    let mut checks = Vec::new();
    for obstacle in obstacles {
        for (link, l) in model.links.iter().enumerate() {
            for shape in 0..l.shapes.len() {
                checks.push(CollisionCheck::LinkObstacle {
                    link,
                    shape,
                    obstacle: obstacle.clone(),
                });
            }
        }
    }
    for pair in &model.self_collision {
        let (link_a, link_b) = (pair.0, pair.1);
        for shape_a in 0..model.links[link_a].shapes.len() {
            for shape_b in 0..model.links[link_b].shapes.len() {
                checks.push(CollisionCheck::SelfPair {
                    link_a,
                    shape_a,
                    link_b,
                    shape_b,
                });
            }
        }
    }
    checks
}
