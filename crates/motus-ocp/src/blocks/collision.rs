//! Clearances between collision shapes at one posture (obstacles and self-collision
//! pairs), with closed-form derivatives over q: the distance's derivatives over the
//! few point coordinates it depends on (closed form between spheres and capsules, AD
//! against boxes), chained through the point Jacobians and the closed-form point
//! Hessian (see [`super::kinematic`]).

use super::ad::{jacobian, weighted_hessian, LocalFunction, Scratch, D1, D2};
use super::kinematic::{add_packed, packed, KinematicScratch, KinematicWork, MAX_POINTS};
use super::{Block, Derivatives, InputMap, Workspace};
use crate::geometry::{
    point_segment_closest, segment_segment_closest, shape_distance, smooth_length, CollisionCheck,
    WorldShape, ZERO_LENGTH_SQ,
};
use motus_model::derivatives::point_weighted_hessian_add;
use motus_model::dynamics::{forward_kinematics, point_jacobian, point_position};
use motus_model::spatial::{Real, V3};
use motus_model::{Model, Shape};
use std::sync::Arc;

/// The clearances at one posture: one output per check, the signed distance
/// [`shape_distance`] (m) between its two shapes (the transcription bounds it below by
/// a margin). The function is of q; `map` gives q over the block's variables.
#[derive(Debug, Clone)]
pub struct CollisionBlock {
    pub model: Arc<Model>,
    pub checks: Vec<CollisionCheck>,
    pub map: Option<InputMap>,
}

impl LocalFunction for CollisionBlock {
    fn inputs(&self) -> usize {
        self.model.dof()
    }
    fn outputs(&self) -> usize {
        self.checks.len()
    }
    fn eval<S: Real>(&self, q: &[S], out: &mut [S], sc: &mut Scratch<S>) {
        let model = &*self.model;
        forward_kinematics(model, &mut sc.data, q);
        for (o, check) in out.iter_mut().zip(&self.checks) {
            *o = check.distance(model, &sc.data);
        }
    }
}

impl Block for CollisionBlock {
    fn variables(&self) -> usize {
        self.map.as_ref().map_or(self.model.dof(), |m| m.variables)
    }
    fn outputs(&self) -> usize {
        self.checks.len()
    }

    fn derivatives(&self) -> Derivatives {
        Derivatives::ClosedForm
    }

    fn values(&self, x: &[f64], values: &mut [f64], work: &mut Workspace) {
        let sc = work.get::<KinematicScratch>();
        let q = q_of(self.map.as_ref(), x, &mut sc.q);
        self.eval(q, values, &mut sc.s0);
    }

    fn jacobian(&self, x: &[f64], values: &mut [f64], jac: &mut [f64], work: &mut Workspace) {
        let sc = work.get::<KinematicScratch>();
        match &self.map {
            Some(map) => {
                sc.jacobian_through(map, x, self.checks.len(), values, jac, |q, v, j, kw, s1| {
                    self.jacobian_closed_form(q, v, j, kw, s1)
                })
            }
            None => self.jacobian_closed_form(x, values, jac, &mut sc.kw, &mut sc.s1),
        }
    }

    fn hessian(&self, x: &[f64], weights: &[f64], hess: &mut [f64], work: &mut Workspace) {
        let sc = work.get::<KinematicScratch>();
        match &self.map {
            Some(map) => sc.hessian_through(map, x, hess, |q, h, kw, s1, s2| {
                self.hessian_closed_form(q, weights, h, kw, s1, s2)
            }),
            None => self.hessian_closed_form(x, weights, hess, &mut sc.kw, &mut sc.s1, &mut sc.s2),
        }
    }
}

/// The joint positions of a kinematic block: x itself, or A x through its map.
pub(super) fn q_of<'a>(map: Option<&InputMap>, x: &'a [f64], q: &'a mut Vec<f64>) -> &'a [f64] {
    match map {
        Some(map) => {
            map.apply(x, q);
            q
        }
        None => x,
    }
}

/// The core points of a shape in its link's frame: a sphere's centre, a capsule's ends.
fn shape_points(shape: &Shape) -> ([f64; 3], Option<[f64; 3]>) {
    match shape {
        Shape::Sphere { center, .. } => (*center, None),
        Shape::Capsule { a, b, .. } => (*a, Some(*b)),
    }
}

/// The points (link, link-frame position) a check depends on, written into `out`.
fn check_points(
    model: &Model,
    check: &CollisionCheck,
    out: &mut [(usize, [f64; 3]); MAX_POINTS],
) -> usize {
    let mut count = 0;
    let mut push = |link: usize, k: usize| {
        let (a, b) = shape_points(&model.links[link].shapes[k]);
        out[count] = (link, a);
        count += 1;
        if let Some(b) = b {
            out[count] = (link, b);
            count += 1;
        }
    };
    match *check {
        CollisionCheck::LinkObstacle { link, shape, .. } => push(link, shape),
        CollisionCheck::SelfPair {
            link_a,
            shape_a,
            link_b,
            shape_b,
        } => {
            push(link_a, shape_a);
            push(link_b, shape_b);
        }
    }
    count
}

/// The clearance of one check as a function of the world coordinates of its points
/// (3 per point, in [`check_points`] order).
struct CheckDistance<'a> {
    model: &'a Model,
    check: &'a CollisionCheck,
    inputs: usize,
}

impl CheckDistance<'_> {
    fn shape<S: Real>(&self, link: usize, k: usize, x: &[S]) -> (WorldShape<S>, usize) {
        let at = |i: usize| V3([x[i], x[i + 1], x[i + 2]]);
        match self.model.links[link].shapes[k] {
            Shape::Sphere { radius, .. } => (
                WorldShape::Sphere {
                    center: at(0),
                    radius,
                },
                3,
            ),
            Shape::Capsule { radius, .. } => (
                WorldShape::Capsule {
                    a: at(0),
                    b: at(3),
                    radius,
                },
                6,
            ),
        }
    }
}

impl LocalFunction for CheckDistance<'_> {
    fn inputs(&self) -> usize {
        self.inputs
    }
    fn outputs(&self) -> usize {
        1
    }
    fn eval<S: Real>(&self, x: &[S], out: &mut [S], _: &mut Scratch<S>) {
        out[0] = match self.check {
            CollisionCheck::LinkObstacle {
                link,
                shape,
                obstacle,
            } => shape_distance(&self.shape(*link, *shape, x).0, &obstacle.world()),
            CollisionCheck::SelfPair {
                link_a,
                shape_a,
                link_b,
                shape_b,
            } => {
                let (a, used) = self.shape(*link_a, *shape_a, x);
                let (b, _) = self.shape(*link_b, *shape_b, &x[used..]);
                shape_distance(&a, &b)
            }
        };
    }
}

/// One end of a shape's core: a point among the check's coordinates (its offset) or a
/// fixed world point (an obstacle's).
#[derive(Debug, Clone, Copy)]
enum End {
    Input(usize),
    Fixed(V3<f64>),
}

/// A sphere's core (a point, `b` None) or a capsule's (a segment).
#[derive(Debug, Clone, Copy)]
struct Core {
    a: End,
    b: Option<End>,
}

impl CheckDistance<'_> {
    /// The cores of the check's two shapes; None when a box takes part.
    fn cores(&self) -> Option<[Core; 2]> {
        let link_core = |link: usize, k: usize, base: usize| match self.model.links[link].shapes[k]
        {
            Shape::Sphere { .. } => (
                Core {
                    a: End::Input(base),
                    b: None,
                },
                3,
            ),
            Shape::Capsule { .. } => (
                Core {
                    a: End::Input(base),
                    b: Some(End::Input(base + 3)),
                },
                6,
            ),
        };
        match self.check {
            CollisionCheck::LinkObstacle {
                link,
                shape,
                obstacle,
            } => {
                let other = match obstacle.world::<f64>() {
                    WorldShape::Sphere { center, .. } => Core {
                        a: End::Fixed(center),
                        b: None,
                    },
                    WorldShape::Capsule { a, b, .. } => Core {
                        a: End::Fixed(a),
                        b: Some(End::Fixed(b)),
                    },
                    WorldShape::Box { .. } => return None,
                };
                Some([link_core(*link, *shape, 0).0, other])
            }
            CollisionCheck::SelfPair {
                link_a,
                shape_a,
                link_b,
                shape_b,
            } => {
                let (a, used) = link_core(*link_a, *shape_a, 0);
                Some([a, link_core(*link_b, *shape_b, used).0])
            }
        }
    }
}

/// Gradient (into `grad`, m) and `w`-weighted Hessian (into `hess`, packed, m (m + 1) / 2)
/// over the check's point coordinates x of the distance between two cores,
/// `d(x) = min_u f(x, u)`, `f = |A(s) - B(t)|_eps`, `u` the free ones of the segment
/// parameters s, t (a clamped or absent one is fixed). By the envelope theorem
///
/// ```text
/// grad d = f_x,   Hess d = f_xx - f_xu f_uu^-1 f_ux,
/// ```
///
/// with r = A - B linear in x for fixed u and stationary in the free u (r . r_u = 0):
/// f_x = R^T r / f, f_xx = R^T (I / f - r r^T / f^3) R, f_xu = (R^T r_u + R_u^T r) / f,
/// f_uu = r_u . r_u' / f. The parameters are those of [`segment_segment_closest`] and
/// [`point_segment_closest`], so this is the derivative of the same branch the value took.
fn core_distance_derivatives(
    cores: &[Core; 2],
    x: &[f64],
    w: f64,
    grad: &mut [f64],
    hess: &mut [f64],
) {
    let at = |e: End| match e {
        End::Input(o) => V3([x[o], x[o + 1], x[o + 2]]),
        End::Fixed(p) => p,
    };
    let (p1, q1) = (at(cores[0].a), cores[0].b.map(at));
    let (p2, q2) = (at(cores[1].a), cores[1].b.map(at));
    let (s, t) = match (q1, q2) {
        (Some(q1), Some(q2)) => segment_segment_closest(p1, q1, p2, q2),
        (Some(q1), None) => (point_segment_closest(p2, p1, q1), 0.0),
        (None, Some(q2)) => (0.0, point_segment_closest(p1, p2, q2)),
        (None, None) => (0.0, 0.0),
    };
    let d1 = q1.map_or(V3::zero(), |q| q - p1);
    let d2 = q2.map_or(V3::zero(), |q| q - p2);
    let r = (p1 + d1.scale(s)) - (p2 + d2.scale(t));
    let f = smooth_length(r);
    // Each input end: (offset, coefficient c in r = sum c x_end + fixed, dc/ds, dc/dt).
    let mut ends = [(0usize, 0.0f64, 0.0f64, 0.0f64); MAX_POINTS];
    let mut count = 0;
    let mut push = |e: End, c: f64, dcs: f64, dct: f64| {
        if let End::Input(o) = e {
            ends[count] = (o, c, dcs, dct);
            count += 1;
        }
    };
    match cores[0].b {
        Some(b) => {
            push(cores[0].a, 1.0 - s, -1.0, 0.0);
            push(b, s, 1.0, 0.0);
        }
        None => push(cores[0].a, 1.0, 0.0, 0.0),
    }
    match cores[1].b {
        Some(b) => {
            push(cores[1].a, -(1.0 - t), 0.0, 1.0);
            push(b, -t, 0.0, -1.0);
        }
        None => push(cores[1].a, -1.0, 0.0, 0.0),
    }
    let ends = &ends[..count];
    let m = grad.len();
    grad.iter_mut().for_each(|g| *g = 0.0);
    for &(o, c, _, _) in ends {
        for i in 0..3 {
            grad[o + i] = c * r.0[i] / f;
        }
    }
    // f_xu columns of the free parameters, and f_uu.
    let free = |u: f64, len: Option<V3<f64>>| {
        len.is_some_and(|d| d.norm_squared() > ZERO_LENGTH_SQ) && u > 0.0 && u < 1.0
    };
    let (free_s, free_t) = (free(s, q1.map(|_| d1)), free(t, q2.map(|_| d2)));
    let (rs, rt) = (d1, -d2);
    let mut columns = [[0.0; 3 * MAX_POINTS]; 2];
    let mut k = 0;
    let mut uu = [[0.0; 2]; 2];
    let mut directions = [V3::zero(); 2];
    for (is_free, ru, which) in [(free_s, rs, 0), (free_t, rt, 1)] {
        if !is_free {
            continue;
        }
        for &(o, c, dcs, dct) in ends {
            let dc = if which == 0 { dcs } else { dct };
            for i in 0..3 {
                columns[k][o + i] = (c * ru.0[i] + dc * r.0[i]) / f;
            }
        }
        directions[k] = ru;
        k += 1;
    }
    for a in 0..k {
        for b in 0..k {
            uu[a][b] = directions[a].dot(&directions[b]) / f;
        }
    }
    // f_uu^-1 for one or two free parameters.
    let inv = match k {
        1 => [[1.0 / uu[0][0], 0.0], [0.0, 0.0]],
        2 => {
            let det = uu[0][0] * uu[1][1] - uu[0][1] * uu[1][0];
            [
                [uu[1][1] / det, -uu[0][1] / det],
                [-uu[1][0] / det, uu[0][0] / det],
            ]
        }
        _ => [[0.0; 2]; 2],
    };
    hess[..m * (m + 1) / 2].iter_mut().for_each(|h| *h = 0.0);
    for &(oa, ca, _, _) in ends {
        for &(ob, cb, _, _) in ends {
            for i in 0..3 {
                for j in 0..3 {
                    let (row, col) = (oa + i, ob + j);
                    if col > row {
                        continue;
                    }
                    let delta = if i == j { 1.0 / f } else { 0.0 };
                    hess[packed(row, col)] += w * ca * cb * (delta - r.0[i] * r.0[j] / (f * f * f));
                }
            }
        }
    }
    for row in 0..m {
        for col in 0..=row {
            let mut v = 0.0;
            for a in 0..k {
                for b in 0..k {
                    v += columns[a][row] * inv[a][b] * columns[b][col];
                }
            }
            if v != 0.0 {
                hess[packed(row, col)] -= w * v;
            }
        }
    }
}

/// Start in [`KinematicWork::jac`] of the Jacobian row of point coordinate `c`
/// (point c / 3, axis c % 3).
fn row_of(c: usize, n: usize) -> usize {
    (c / 3) * 3 * n + (c % 3) * n
}

impl CollisionBlock {
    /// The points of one check (into `points`), their world coordinates (into
    /// `kw.coords`) and Jacobians (into `kw.jac`); returns how many. Needs forward
    /// kinematics in `kw.data`.
    fn prepare(
        &self,
        check: &CollisionCheck,
        kw: &mut KinematicWork,
        points: &mut [(usize, [f64; 3]); MAX_POINTS],
    ) -> usize {
        let model = &*self.model;
        let n = model.dof();
        let count = check_points(model, check, points);
        kw.coords.clear();
        for (k, (link, p)) in points[..count].iter().enumerate() {
            let x = point_position(&kw.data, *link, p);
            kw.coords.extend_from_slice(&x.0);
            point_jacobian(
                model,
                &kw.data,
                *link,
                p,
                &mut kw.jac[3 * n * k..3 * n * (k + 1)],
            );
        }
        count
    }

    /// Values and Jacobian (outputs x n, row-major) at q, in closed form.
    pub fn jacobian_closed_form(
        &self,
        q: &[f64],
        values: &mut [f64],
        jac: &mut [f64],
        kw: &mut KinematicWork,
        scratch: &mut Scratch<D1>,
    ) {
        let model = &*self.model;
        let n = model.dof();
        forward_kinematics(model, &mut kw.data, q);
        let mut points = [(0, [0.0; 3]); MAX_POINTS];
        for (r, check) in self.checks.iter().enumerate() {
            let count = self.prepare(check, kw, &mut points);
            let f = CheckDistance {
                model,
                check,
                inputs: 3 * count,
            };
            kw.grad.resize(3 * count, 0.0);
            let mut value = [0.0];
            jacobian(
                &f,
                &kw.coords,
                &mut value,
                &mut kw.grad,
                scratch,
                &mut kw.ad,
            );
            values[r] = value[0];
            let row = &mut jac[r * n..(r + 1) * n];
            row.iter_mut().for_each(|v| *v = 0.0);
            for (c, &g) in kw.grad.iter().enumerate() {
                if g != 0.0 {
                    let jr = &kw.jac[row_of(c, n)..][..n];
                    row.iter_mut().zip(jr).for_each(|(v, j)| *v += g * j);
                }
            }
        }
    }

    /// Adds the Hessian of `sum_r weights[r] y_r` over q into `hess` (packed lower
    /// triangle, n (n + 1) / 2), in closed form.
    pub fn hessian_closed_form(
        &self,
        q: &[f64],
        weights: &[f64],
        hess: &mut [f64],
        kw: &mut KinematicWork,
        s1: &mut Scratch<D1>,
        s2: &mut Scratch<D2>,
    ) {
        let model = &*self.model;
        let n = model.dof();
        forward_kinematics(model, &mut kw.data, q);
        kw.hq.iter_mut().for_each(|v| *v = 0.0);
        let mut points = [(0, [0.0; 3]); MAX_POINTS];
        for (check, &w) in self.checks.iter().zip(weights) {
            if w == 0.0 {
                continue;
            }
            let count = self.prepare(check, kw, &mut points);
            let m = 3 * count;
            let f = CheckDistance {
                model,
                check,
                inputs: m,
            };
            kw.grad.resize(m, 0.0);
            kw.hess.clear();
            kw.hess.resize(m * (m + 1) / 2, 0.0);
            match f.cores() {
                Some(cores) => {
                    core_distance_derivatives(&cores, &kw.coords, w, &mut kw.grad, &mut kw.hess)
                }
                // Boxes: AD over the point coordinates.
                None => {
                    let mut value = [0.0];
                    jacobian(&f, &kw.coords, &mut value, &mut kw.grad, s1, &mut kw.ad);
                    weighted_hessian(&f, &kw.coords, &[w], &mut kw.hess, s2, &mut kw.ad);
                }
            }
            // sum_a J_a^T (D J)_a over the point coordinates a: D J first, m x n.
            kw.dj.clear();
            kw.dj.resize(m * n, 0.0);
            for a in 0..m {
                for b in 0..m {
                    let d = kw.hess[packed(a.max(b), a.min(b))];
                    if d != 0.0 {
                        let jb = &kw.jac[row_of(b, n)..][..n];
                        let out = &mut kw.dj[a * n..(a + 1) * n];
                        out.iter_mut().zip(jb).for_each(|(o, &j)| *o += d * j);
                    }
                }
            }
            for a in 0..m {
                let ja = &kw.jac[row_of(a, n)..][..n];
                let dja = &kw.dj[a * n..(a + 1) * n];
                for (i, &ji) in ja.iter().enumerate() {
                    if ji != 0.0 {
                        let row = &mut kw.hq[i * n..(i + 1) * n];
                        row.iter_mut().zip(dja).for_each(|(h, &v)| *h += ji * v);
                    }
                }
            }
            for (k, (link, p)) in points[..count].iter().enumerate() {
                let g = [
                    w * kw.grad[3 * k],
                    w * kw.grad[3 * k + 1],
                    w * kw.grad[3 * k + 2],
                ];
                point_weighted_hessian_add(model, &kw.data, *link, p, &g, &mut kw.hq);
            }
        }
        add_packed(&kw.hq, n, hess);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blocks::ad::AdBuffers;

    /// The distance of two cores with zero radii, for the AD reference.
    struct CoreFunction {
        cores: [Core; 2],
        inputs: usize,
    }

    impl LocalFunction for CoreFunction {
        fn inputs(&self) -> usize {
            self.inputs
        }
        fn outputs(&self) -> usize {
            1
        }
        fn eval<S: Real>(&self, x: &[S], out: &mut [S], _: &mut Scratch<S>) {
            let at = |e: End| match e {
                End::Input(o) => V3([x[o], x[o + 1], x[o + 2]]),
                End::Fixed(p) => V3::from_f64(p.0),
            };
            let shape = |c: &Core| match c.b {
                None => WorldShape::Sphere {
                    center: at(c.a),
                    radius: 0.0,
                },
                Some(b) => WorldShape::Capsule {
                    a: at(c.a),
                    b: at(b),
                    radius: 0.0,
                },
            };
            out[0] = shape_distance(&shape(&self.cores[0]), &shape(&self.cores[1]));
        }
    }

    /// The envelope-theorem derivatives equal hyper-dual AD through the clamped closest
    /// parameters, for every pairing of points and segments, fixed ends included, with
    /// interior and clamped parameters, nearly parallel and zero-length segments.
    #[test]
    fn core_distance_derivatives_equal_the_generic_ad() {
        let model = motus_model::builtin::resolve_model("two_link_arm", None).unwrap();
        let (mut s1, mut s2) = (Scratch::<D1>::new(&model), Scratch::<D2>::new(&model));
        let mut buffers = AdBuffers::default();
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let input = |o: usize| End::Input(o);
        let capsule = |a: usize| Core {
            a: input(a),
            b: Some(input(a + 3)),
        };
        let sphere = |a: usize| Core {
            a: input(a),
            b: None,
        };
        let fixed_capsule = Core {
            a: End::Fixed(V3([0.1, -0.2, 0.3])),
            b: Some(End::Fixed(V3([0.4, 0.2, -0.1]))),
        };
        let layouts = [
            ([capsule(0), capsule(6)], 12),
            ([capsule(0), sphere(6)], 9),
            ([sphere(0), capsule(3)], 9),
            ([sphere(0), sphere(3)], 6),
            ([capsule(0), fixed_capsule], 6),
            ([sphere(0), fixed_capsule], 3),
        ];
        let (mut interior_pairs, mut clamped) = (0, 0);
        for (cores, m) in layouts {
            let f = CoreFunction { cores, inputs: m };
            for trial in 0..200 {
                let mut x: Vec<f64> = (0..m).map(|_| 0.5 * next()).collect();
                if m == 12 && trial % 10 == 0 {
                    // Nearly parallel segments.
                    for i in 0..3 {
                        x[6 + i] = x[i] + 0.3;
                        x[9 + i] = x[3 + i] + 0.3 + 1e-9 * next();
                    }
                }
                if m == 12 && trial % 10 == 1 {
                    // A zero-length segment.
                    x.copy_within(0..3, 3);
                }
                let w = next();
                let (mut grad, mut hess) = (vec![0.0; m], vec![0.0; m * (m + 1) / 2]);
                core_distance_derivatives(&f.cores, &x, w, &mut grad, &mut hess);
                let (mut value, mut grad_ad) = ([0.0], vec![0.0; m]);
                jacobian(&f, &x, &mut value, &mut grad_ad, &mut s1, &mut buffers);
                let mut hess_ad = vec![0.0; m * (m + 1) / 2];
                weighted_hessian(&f, &x, &[w], &mut hess_ad, &mut s2, &mut buffers);
                // Near contact the closest pair is stationary only to rounding, and the
                // two differ by about eps / d^2; clearances are imposed with margins of
                // centimetres, so compare away from contact.
                if value[0] < 1e-3 {
                    continue;
                }
                let scale = hess_ad.iter().fold(1.0f64, |a, v| a.max(v.abs()));
                for (a, b) in grad.iter().zip(&grad_ad) {
                    assert!(
                        (a - b).abs() < 1e-10,
                        "{m} inputs, trial {trial}: gradient {a} vs {b}"
                    );
                }
                for (a, b) in hess.iter().zip(&hess_ad) {
                    assert!(
                        (a - b).abs() < 1e-9 * scale,
                        "{m} inputs, trial {trial}: Hessian {a} vs {b}"
                    );
                }
                if m == 12 {
                    let (p1, q1) = (V3([x[0], x[1], x[2]]), V3([x[3], x[4], x[5]]));
                    let (p2, q2) = (V3([x[6], x[7], x[8]]), V3([x[9], x[10], x[11]]));
                    let (s, t) = segment_segment_closest(p1, q1, p2, q2);
                    let inside = |u: f64| u > 0.0 && u < 1.0;
                    if inside(s) && inside(t) {
                        interior_pairs += 1;
                    } else {
                        clamped += 1;
                    }
                }
            }
        }
        assert!(
            interior_pairs > 10 && clamped > 10,
            "{interior_pairs} interior, {clamped} clamped"
        );
    }
}
