//! Signed distances of `motus_ocp::collision` against closed forms and brute force, and
//! the exact derivatives of `CollisionBlock` against finite differences.

use motus_model::spatial::{M3, V3};
use motus_model::Model;
use motus_ocp::blocks::ad::{
    jacobian, weighted_hessian, AdBuffers, LocalFunction, Scratch, D1, D2,
};
use motus_ocp::blocks::collision::CollisionBlock;
use motus_ocp::blocks::kinematic::KinematicWork;
use motus_ocp::blocks::{Block, InputMap, LocalForm, Workspace};
use motus_ocp::geometry::*;
use motus_ocp::task::Task;
use num_dual::{Dual64, HyperDual64};
use std::path::Path;
use std::sync::Arc;

const TASK: &str = r#"
model = "upper_body"
time = { duration = 1.0 }
[[objective]]
term = "effort"
"#;

/// A box in front of the body at hand height, turned a little about z.
const FRONT_BOX: Obstacle = Obstacle::Box {
    center: [0.45, -0.05, 0.05],
    half_extents: [0.12, 0.35, 0.25],
    rotation_z: 0.3,
};

fn v(x: [f64; 3]) -> V3<f64> {
    V3::from_f64(x)
}

fn sphere(c: [f64; 3], r: f64) -> WorldShape<f64> {
    WorldShape::Sphere {
        center: v(c),
        radius: r,
    }
}

fn capsule(a: [f64; 3], b: [f64; 3], r: f64) -> WorldShape<f64> {
    WorldShape::Capsule {
        a: v(a),
        b: v(b),
        radius: r,
    }
}

fn unit_box(rotation_z: f64) -> WorldShape<f64> {
    Obstacle::Box {
        center: [0.0; 3],
        half_extents: [1.0, 0.5, 0.25],
        rotation_z,
    }
    .world()
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tol {tol})");
}

/// xorshift64*: deterministic uniform numbers in [0, 1) without a dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    fn point(&mut self, s: f64) -> [f64; 3] {
        [self.range(-s, s), self.range(-s, s), self.range(-s, s)]
    }
}

#[test]
fn sphere_and_point_segment_distances_match_closed_forms() {
    let d = shape_distance(&sphere([0.0; 3], 0.2), &sphere([1.0, 0.0, 0.0], 0.3));
    close(d, 0.5, 1e-12, "apart spheres");
    let d = shape_distance(&sphere([0.0; 3], 0.6), &sphere([0.0, 1.0, 0.0], 0.6));
    close(d, -0.2, 1e-12, "overlapping spheres");
    // Segment (0,0,0)-(1,0,0): before a, beside the interior, beyond b.
    let (a, b) = (v([0.0; 3]), v([1.0, 0.0, 0.0]));
    close(
        point_segment_distance(v([-1.0, 1.0, 0.0]), a, b),
        2f64.sqrt(),
        1e-12,
        "region t < 0",
    );
    close(
        point_segment_distance(v([0.3, 2.0, 0.0]), a, b),
        2.0,
        1e-12,
        "interior",
    );
    close(
        point_segment_distance(v([3.0, 0.0, 4.0]), a, b),
        20f64.sqrt(),
        1e-12,
        "region t > 1",
    );
    // Sphere against capsule uses the point-segment distance, both orders.
    let (s, c) = (
        sphere([0.3, 2.0, 0.0], 0.5),
        capsule([0.0; 3], [1.0, 0.0, 0.0], 0.25),
    );
    close(shape_distance(&s, &c), 1.25, 1e-12, "sphere-capsule");
    close(shape_distance(&c, &s), 1.25, 1e-12, "capsule-sphere");
    // A point on the segment: the smoothed length, eps.
    let d = point_segment_distance(v([0.5, 0.0, 0.0]), a, b);
    assert!(d > 0.0 && d <= 1.01 * SMOOTHING, "{d}");
}

#[test]
fn segment_segment_distances_match_closed_forms() {
    let (p1, q1) = (v([0.0; 3]), v([1.0, 0.0, 0.0]));
    let cases = [
        // parallel, overlapping
        ([0.5, 1.0, 0.0], [2.0, 1.0, 0.0], 1.0),
        // parallel, apart along the axis
        ([2.0, 1.0, 0.0], [3.0, 1.0, 0.0], 2f64.sqrt()),
        // anti-parallel, overlapping
        ([0.8, 0.0, 2.0], [-0.4, 0.0, 2.0], 2.0),
        // collinear, apart
        ([2.5, 0.0, 0.0], [4.0, 0.0, 0.0], 1.5),
        // crossing above the interior
        ([0.5, -1.0, 2.0], [0.5, 1.0, 2.0], 2.0),
        // skew, closest pair at an end point of the first segment
        ([2.0, -1.0, 1.0], [2.0, 1.0, 1.0], 2f64.sqrt()),
        // skew, both clamped: end point to end point
        ([2.0, 1.0, 0.0], [3.0, 2.0, 0.0], 2f64.sqrt()),
    ];
    for (p2, q2, want) in cases {
        let d = segment_segment_distance(p1, q1, v(p2), v(q2));
        close(d, want, 1e-12, &format!("{p2:?}-{q2:?}"));
        let d = segment_segment_distance(v(q2), v(p2), q1, p1);
        close(d, want, 1e-12, &format!("swapped {p2:?}-{q2:?}"));
    }
    // Intersecting segments: eps apart after smoothing, and capsules overlap.
    let d = segment_segment_distance(p1, q1, v([0.5, -1.0, 0.0]), v([0.5, 1.0, 0.0]));
    assert!(d > 0.0 && d <= 1.01 * SMOOTHING, "{d}");
    let d = shape_distance(
        &capsule([0.0; 3], [1.0, 0.0, 0.0], 0.1),
        &capsule([0.5, -1.0, 0.05], [0.5, 1.0, 0.05], 0.1),
    );
    close(d, -0.15, 1e-9, "crossing capsules");
}

#[test]
fn segment_segment_distance_is_the_minimum_over_the_segments() {
    let mut rng = Rng(7);
    for case in 0..300 {
        let (p1, q1, p2, mut q2) = (
            rng.point(1.0),
            rng.point(1.0),
            rng.point(1.0),
            rng.point(1.0),
        );
        if case % 5 == 0 {
            // parallel and nearly parallel pairs
            let k = rng.range(-2.0, 2.0);
            for i in 0..3 {
                q2[i] = p2[i] + k * (q1[i] - p1[i]) + if case % 10 == 0 { 0.0 } else { 1e-7 };
            }
        }
        let d = segment_segment_distance(v(p1), v(q1), v(p2), v(q2));
        let mut brute = f64::INFINITY;
        let n = 400;
        for i in 0..=n {
            let s = i as f64 / n as f64;
            let p = v(p1) + (v(q1) - v(p1)).scale(s);
            brute = brute.min(point_segment_distance(p, v(p2), v(q2)));
        }
        // The closest pair is attained: d <= brute, and brute exceeds it at most by the
        // sampling error (|d1| / n, with |d1| < 3.5).
        assert!(
            d <= brute + 1e-9 && brute - d < 1e-2,
            "case {case}: {d} vs {brute}"
        );
    }
}

#[test]
fn capsule_box_distances_match_closed_forms() {
    let bx = unit_box(0.0); // |x| <= 1, |y| <= 0.5, |z| <= 0.25
    let r = 0.1;
    let cases = [
        // above the top face, parallel to it
        ([-0.5, 0.0, 1.0], [0.5, 0.0, 1.0], 0.75),
        // above the top face, tilted: the lower end point
        ([-0.5, 0.2, 1.0], [0.5, 0.0, 2.0], 0.75),
        // parallel to the edge x = 1, z = 0.25, offset by (1, 1)
        ([2.0, -2.0, 1.25], [2.0, 2.0, 1.25], 2f64.sqrt()),
        // across the same edge region, in the plane y = 0: x + z = 2.25
        ([0.0, 0.0, 2.25], [3.0, 0.0, -0.75], 0.5f64.sqrt()),
        // pointing away from the corner (1, 0.5, 0.25)
        ([2.0, 1.5, 1.25], [3.0, 2.5, 2.25], 3f64.sqrt()),
        // beside the +y face, segment along z through the face region
        ([0.3, 1.5, -3.0], [0.3, 1.5, 3.0], 1.0),
    ];
    for (a, b, want) in cases {
        let c = capsule(a, b, r);
        close(
            shape_distance(&c, &bx),
            want - r,
            1e-9,
            &format!("{a:?}-{b:?}"),
        );
        close(
            shape_distance(&bx, &c),
            want - r,
            1e-9,
            &format!("box first {a:?}"),
        );
    }
    // Spheres: face, edge, corner.
    for (cen, want) in [
        ([0.0, 0.0, 0.75], 0.5),
        ([2.0, 0.0, 1.25], 2f64.sqrt()),
        ([2.0, 1.5, 1.25], 3f64.sqrt()),
    ] {
        close(
            shape_distance(&sphere(cen, r), &bx),
            want - r,
            1e-9,
            &format!("{cen:?}"),
        );
    }
    // Penetration is negative: a capsule through the box 0.15 below the top face, a
    // sphere inside 0.2 from the nearest (+y) face, a capsule fully inside.
    let d = shape_distance(&capsule([-2.0, 0.0, 0.1], [2.0, 0.0, 0.1], r), &bx);
    close(d, -0.15 - r, 1e-5, "capsule through the box");
    let d = shape_distance(&sphere([0.5, 0.3, 0.0], r), &bx);
    close(d, -0.2 - r, 1e-5, "sphere inside");
    let d = shape_distance(&capsule([-0.5, 0.0, 0.0], [0.5, 0.1, 0.0], r), &bx);
    close(d, -0.25 - r, 1e-5, "capsule inside");
    // A capsule piercing the box through two faces, away from any edge.
    let d = shape_distance(&capsule([0.2, 0.1, -2.0], [0.2, 0.1, 2.0], r), &bx);
    close(d, -0.25 - r, 1e-5, "capsule piercing");
    // Rotation about z: the long side turned onto y.
    let turned = unit_box(std::f64::consts::FRAC_PI_2);
    close(
        shape_distance(&sphere([0.0, 2.0, 0.0], r), &turned),
        0.9,
        1e-9,
        "turned",
    );
    close(
        shape_distance(&sphere([0.0, 2.0, 0.0], r), &bx),
        1.4,
        1e-9,
        "unturned",
    );
    // Two boxes: face to face, and overlapping.
    let other = Obstacle::Box {
        center: [3.0, 0.0, 0.0],
        half_extents: [0.5, 0.2, 0.2],
        rotation_z: 0.4,
    }
    .world();
    let corner_x = 3.0 - 0.5 * 0.4f64.cos() - 0.2 * 0.4f64.sin();
    close(shape_distance(&bx, &other), corner_x - 1.0, 1e-9, "box-box");
    let overlapping = Obstacle::Box {
        center: [1.2, 0.0, 0.0],
        half_extents: [0.5, 0.2, 0.2],
        rotation_z: 0.0,
    }
    .world();
    assert!(shape_distance(&bx, &overlapping) < 0.0);
}

#[test]
fn segment_box_distance_is_the_minimum_of_the_field_over_the_segment() {
    let mut rng = Rng(11);
    for case in 0..400 {
        let h = [
            rng.range(0.05, 0.6),
            rng.range(0.05, 0.6),
            rng.range(0.05, 0.6),
        ];
        let center = v(rng.point(0.3));
        let (s, co) = rng.range(-3.0, 3.0).sin_cos();
        let rot = M3::from_f64([[co, -s, 0.0], [s, co, 0.0], [0.0, 0.0, 1.0]]);
        let (a, b) = (v(rng.point(1.2)), v(rng.point(1.2)));
        let d = segment_box_distance(a, b, center, &rot, h);
        let n = 2000;
        let mut brute = f64::INFINITY;
        for i in 0..=n {
            let p = a + (b - a).scale(i as f64 / n as f64);
            brute = brute.min(point_box_distance(p, center, &rot, h));
        }
        // Exact minimum (to the smoothing) vs. sampled minimum (sampling error < 2.1e-3).
        assert!(
            d <= brute + 1e-9 && brute - d < 3e-3,
            "case {case}: {d} vs sampled {brute}"
        );
    }
}

#[test]
fn point_box_distance_is_the_exact_field_up_to_eps() {
    let h = [1.0, 0.5, 0.25];
    let rot = M3::identity();
    let cases = [
        ([0.0, 0.0, 0.0], -0.25),
        ([0.9, 0.0, 0.0], -0.1),
        ([1.0, 0.5, 0.25], 0.0),
        ([3.0, 0.0, 0.0], 2.0),
        ([-2.0, -1.5, 0.0], 2f64.sqrt()),
        ([-2.0, -1.5, -1.25], 3f64.sqrt()),
    ];
    for (p, want) in cases {
        let d = point_box_distance(v(p), v([0.0; 3]), &rot, h);
        assert!(
            d >= want - 1e-12 && d <= want + SMOOTHING + 1e-12,
            "{p:?}: {d} vs {want}"
        );
    }
}

/// Value and first derivatives with respect to every coordinate of a few points.
fn gradient<const N: usize>(f: impl Fn([V3<Dual64>; N]) -> Dual64, pts: [[f64; 3]; N]) -> Vec<f64> {
    let mut out = vec![];
    for k in 0..N {
        for i in 0..3 {
            let p: [V3<Dual64>; N] = std::array::from_fn(|m| {
                let mut q = V3::from_f64(pts[m]);
                if m == k {
                    q.0[i] = Dual64::new(pts[m][i], 1.0);
                }
                q
            });
            let y = f(p);
            out.push(y.re);
            out.push(y.eps);
        }
    }
    out
}

/// A second derivative of each of the coordinates with itself.
fn curvature<const N: usize>(
    f: impl Fn([V3<HyperDual64>; N]) -> HyperDual64,
    pts: [[f64; 3]; N],
) -> Vec<f64> {
    let mut out = vec![];
    for k in 0..N {
        for i in 0..3 {
            let p: [V3<HyperDual64>; N] = std::array::from_fn(|m| {
                let mut q = V3::from_f64(pts[m]);
                if m == k {
                    q.0[i] = HyperDual64::new(pts[m][i], 1.0, 1.0, 0.0);
                }
                q
            });
            out.push(f(p).eps1eps2);
        }
    }
    out
}

#[test]
fn degenerate_inputs_give_finite_values_and_derivatives() {
    let p = [0.3, -0.2, 0.1];
    let q = [1.3, -0.2, 0.1];
    let finite = |what: &str, vals: Vec<f64>| {
        assert!(vals.iter().all(|x| x.is_finite()), "{what}: {vals:?}");
    };
    // Coincident points: point-point, point on a zero-length segment, both segments
    // zero-length and coincident, identical segments, parallel overlapping segments.
    finite(
        "coincident spheres",
        gradient(|[a, b]| smooth_length(a - b), [p, p]),
    );
    finite(
        "point on zero-length segment",
        gradient(|[a, b]| point_segment_distance(a, b, b), [p, p]),
    );
    finite(
        "point on a segment",
        gradient(
            |[a, b, c]| point_segment_distance(a, b, c),
            [[0.8, -0.2, 0.1], p, q],
        ),
    );
    finite(
        "two coincident zero-length segments",
        gradient(|[a, b]| segment_segment_distance(a, a, b, b), [p, p]),
    );
    finite(
        "identical segments",
        gradient(
            |[a, b, c, d]| segment_segment_distance(a, b, c, d),
            [p, q, p, q],
        ),
    );
    finite(
        "parallel segments",
        gradient(
            |[a, b, c, d]| segment_segment_distance(a, b, c, d),
            [p, q, [0.5, 0.0, 0.1], [2.0, 0.0, 0.1]],
        ),
    );
    finite(
        "zero-length against a segment through it",
        gradient(
            |[a, b, c]| segment_segment_distance(a, a, b, c),
            [[0.8, -0.2, 0.1], p, q],
        ),
    );
    // Boxes: a zero-length capsule at the center, on a face, on an edge, on a corner; a
    // capsule along an edge; a segment through the center.
    let h = [0.2, 0.3, 0.4];
    let id = M3::identity();
    let seg_box = |[a, b]: [V3<Dual64>; 2]| segment_box_distance(a, b, V3::zero(), &id, h);
    for (a, b) in [
        ([0.0; 3], [0.0; 3]),
        ([0.2, 0.0, 0.0], [0.2, 0.0, 0.0]),
        ([0.2, 0.3, 0.0], [0.2, 0.3, 0.0]),
        ([0.2, 0.3, 0.4], [0.2, 0.3, 0.4]),
        ([0.2, 0.3, -0.4], [0.2, 0.3, 0.4]),
        ([0.2, 0.3, -1.0], [0.2, 0.3, 1.0]),
        ([-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
        ([0.5, 0.5, 0.5], [0.5, 0.5, 0.5]),
    ] {
        finite(
            &format!("segment-box {a:?}-{b:?}"),
            gradient(seg_box, [a, b]),
        );
        let seg_box2 = |[a, b]: [V3<HyperDual64>; 2]| {
            segment_box_distance(a, b, V3::zero(), &M3::identity(), h)
        };
        finite(
            &format!("segment-box curvature {a:?}-{b:?}"),
            curvature(seg_box2, [a, b]),
        );
    }
    finite(
        "segment-segment curvature",
        curvature(
            |[a, b, c, d]| segment_segment_distance(a, b, c, d),
            [p, q, p, q],
        ),
    );
    finite(
        "coincident curvature",
        curvature(|[a, b]| segment_segment_distance(a, a, b, b), [p, p]),
    );
    // Through the generic shape API, with a zero-length capsule.
    let zero_capsule = capsule(p, p, 0.1);
    let d = shape_distance(&zero_capsule, &sphere(p, 0.1));
    close(d, -0.2, 2e-6, "zero-length capsule on a sphere");
    let d = shape_distance(
        &zero_capsule,
        &capsule([0.3, -0.2, 1.1], [0.3, -0.2, 2.1], 0.1),
    );
    close(d, 0.8, 1e-9, "zero-length capsule against a capsule");
}

#[test]
fn obstacles_deserialize_strictly_and_validate() {
    #[derive(serde::Deserialize)]
    struct File {
        obstacle: Vec<Obstacle>,
    }
    let f: File = toml::from_str(
        r#"
[[obstacle]]
type = "box"
center = [0.5, 0.0, 0.2]
half_extents = [0.1, 0.3, 0.2]
[[obstacle]]
type = "box"
center = [0.5, 0.0, 0.2]
half_extents = [0.1, 0.3, 0.2]
rotation_z = 0.5
[[obstacle]]
type = "sphere"
center = [0.4, 0.3, 0.5]
radius = 0.1
[[obstacle]]
type = "capsule"
a = [0.4, 0.3, 0.5]
b = [0.4, -0.3, 0.5]
radius = 0.05
"#,
    )
    .unwrap();
    assert_eq!(f.obstacle.len(), 4);
    assert!(matches!(f.obstacle[0], Obstacle::Box { rotation_z, .. } if rotation_z == 0.0));
    assert!(matches!(f.obstacle[1], Obstacle::Box { rotation_z, .. } if rotation_z == 0.5));
    assert!(f.obstacle.iter().all(|o| o.validate().is_ok()));
    for bad in [
        "type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 0.1\ncolor = 1",
        "type = \"cylinder\"\ncenter = [0, 0, 0]\nradius = 0.1",
        "center = [0.0, 0.0, 0.0]\nradius = 0.1",
        "type = \"sphere\"\ncenter = [0.0, 0.0]\nradius = 0.1",
    ] {
        assert!(toml::from_str::<Obstacle>(bad).is_err(), "{bad}");
    }
    let invalid = [
        Obstacle::Sphere {
            center: [0.0; 3],
            radius: 0.0,
        },
        Obstacle::Sphere {
            center: [f64::NAN, 0.0, 0.0],
            radius: 0.1,
        },
        Obstacle::Capsule {
            a: [0.0; 3],
            b: [1.0, 0.0, 0.0],
            radius: -0.1,
        },
        Obstacle::Box {
            center: [0.0; 3],
            half_extents: [0.1, 0.0, 0.1],
            rotation_z: 0.0,
        },
        Obstacle::Box {
            center: [0.0; 3],
            half_extents: [0.1, 0.1, 0.1],
            rotation_z: f64::INFINITY,
        },
    ];
    for o in invalid {
        assert!(o.validate().is_err(), "{o:?}");
    }
}

fn upper_body_block(obstacles: &[Obstacle], mixed: bool) -> CollisionBlock {
    let task = Task::from_toml(TASK, "test", Path::new("."), &Default::default()).unwrap();
    let problem = task.problem;
    let model = &problem.model;
    let n = model.dof();
    // Identity, or q_j = 0.75 x_j + 0.25 x_{n+j} (two variables per joint).
    let q: Vec<LocalForm> = (0..n)
        .map(|j| {
            if mixed {
                vec![(j, 0.75), (n + j, 0.25)]
            } else {
                vec![(j, 1.0)]
            }
        })
        .collect();
    let checks = collision_checks(model, obstacles);
    CollisionBlock {
        model: Arc::clone(&problem.model),
        checks,
        map: mixed.then(|| InputMap::new(q, 2 * n)),
    }
}

/// The block's values through its map.
fn eval(block: &CollisionBlock, x: &[f64], work: &mut Workspace) -> Vec<f64> {
    let mut out = vec![0.0; Block::outputs(block)];
    block.values(x, &mut out, work);
    out
}

fn random_posture(model: &Model, rng: &mut Rng) -> Vec<f64> {
    model
        .joints
        .iter()
        .map(|j| rng.range(j.q_lower, j.q_upper))
        .collect()
}

#[test]
fn collision_checks_cover_obstacles_and_self_pairs() {
    let block = upper_body_block(&[FRONT_BOX], false);
    let model = &block.model;
    let shapes: usize = model.links.iter().map(|l| l.shapes.len()).sum();
    let self_pairs: usize = model
        .self_collision
        .iter()
        .map(|p| model.links[p.0].shapes.len() * model.links[p.1].shapes.len())
        .sum();
    assert!(shapes >= 10 && model.self_collision.len() == 12);
    assert_eq!(block.checks.len(), shapes + self_pairs);
    let checks = collision_checks(model, &[]);
    assert_eq!(checks.len(), self_pairs);
    assert!(checks
        .iter()
        .all(|c| matches!(c, CollisionCheck::SelfPair { .. })));
}

#[test]
fn natural_posture_clears_itself_and_the_box_and_a_folded_arm_does_not() {
    let block = upper_body_block(&[FRONT_BOX], false);
    let model = block.model.clone();
    let mut sc = Workspace::new(Arc::clone(&model));
    let qn = model.q_natural();
    let out = eval(&block, &qn, &mut sc);
    for (check, d) in block.checks.iter().zip(&out) {
        assert!(*d > 0.0, "{check:?}: {d}");
    }
    // The right forearm folded across the belly hits the trunk (as in the model tests).
    let mut across = qn.clone();
    for (name, val) in [
        ("r_shoulder_abduction", -0.1),
        ("r_shoulder_rotation", 1.2),
        ("r_elbow_flexion", 1.6),
    ] {
        across[model.joint_index(name).unwrap()] = val;
    }
    let out = eval(&block, &across, &mut sc);
    let forearm = model.joint_index("r_forearm_pronation").unwrap();
    assert!(block.checks.iter().zip(&out).any(|(c, d)| matches!(
        c,
        CollisionCheck::SelfPair { link_a, .. } if *link_a == forearm
    ) && *d < 0.0));
    // Reaching straight forward puts the right hand into the box.
    let mut reach = qn.clone();
    reach[model.joint_index("r_shoulder_flexion").unwrap()] = 1.2;
    let out = eval(&block, &reach, &mut sc);
    let hand = model.joint_index("r_wrist_deviation").unwrap();
    assert!(block.checks.iter().zip(&out).any(|(c, d)| matches!(
        c,
        CollisionCheck::LinkObstacle { link, .. } if *link == hand
    ) && *d < 0.0));
}

/// The front box, a sphere and a capsule around the upper body.
fn one_of_each_obstacle() -> [Obstacle; 3] {
    [
        FRONT_BOX,
        Obstacle::Sphere {
            center: [0.35, 0.35, 0.3],
            radius: 0.08,
        },
        Obstacle::Capsule {
            a: [0.3, -0.6, -0.1],
            b: [0.4, 0.6, 0.0],
            radius: 0.03,
        },
    ]
}

#[test]
fn block_derivatives_match_central_differences() {
    let obstacles = one_of_each_obstacle();
    let mut rng = Rng(2024);
    // Negative clearances seen: [others, with the box].
    let mut contacts = [0; 2];
    for (trial, mixed) in [false, false, false, true, true].into_iter().enumerate() {
        let block = upper_body_block(&obstacles, mixed);
        let model = block.model.clone();
        let (ni, no) = (block.variables(), Block::outputs(&block));
        let mut x: Vec<f64> = random_posture(&model, &mut rng);
        if mixed {
            x.extend(random_posture(&model, &mut rng));
        }
        let mut work = Workspace::new(Arc::clone(&model));
        let mut values = vec![0.0; no];
        let mut jac = vec![0.0; no * ni];
        block.jacobian(&x, &mut values, &mut jac, &mut work);
        let y0 = eval(&block, &x, &mut work);
        for r in 0..no {
            close(values[r], y0[r], 1e-14, "values");
        }
        for (check, d) in block.checks.iter().zip(&values) {
            let in_box = matches!(
                check,
                CollisionCheck::LinkObstacle {
                    obstacle: Obstacle::Box { .. },
                    ..
                }
            );
            contacts[usize::from(in_box)] += usize::from(*d < 0.0);
        }

        // Jacobian against central differences of the values.
        let h = 1e-6;
        let mut worst = 0.0f64;
        for i in 0..ni {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[i] += h;
            xm[i] -= h;
            let (yp, ym) = (eval(&block, &xp, &mut work), eval(&block, &xm, &mut work));
            for r in 0..no {
                let fd = (yp[r] - ym[r]) / (2.0 * h);
                let err = (fd - jac[r * ni + i]).abs() / (1.0 + fd.abs());
                worst = worst.max(err);
                assert!(
                    err < 1e-6,
                    "trial {trial}: d y{r} ({:?}) / d x{i}: exact {} vs FD {fd}",
                    block.checks[r],
                    jac[r * ni + i]
                );
            }
        }
        assert!(jac.iter().any(|v: &f64| v.abs() > 1e-3));

        // Hessian of sum w_r y_r against central differences of the exact gradient.
        let w: Vec<f64> = (0..no).map(|_| rng.range(-1.0, 1.0)).collect();
        let mut hess = vec![0.0; ni * (ni + 1) / 2];
        block.hessian(&x, &w, &mut hess, &mut work);
        let mut grad = |x: &[f64]| {
            let (mut val, mut j) = (vec![0.0; no], vec![0.0; no * ni]);
            block.jacobian(x, &mut val, &mut j, &mut work);
            (0..ni)
                .map(|i| (0..no).map(|r| w[r] * j[r * ni + i]).sum::<f64>())
                .collect::<Vec<f64>>()
        };
        let h = 1e-5;
        for i in 0..ni {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[i] += h;
            xm[i] -= h;
            let (gp, gm) = (grad(&xp), grad(&xm));
            for k in 0..=i {
                let fd = (gp[k] - gm[k]) / (2.0 * h);
                let exact = hess[i * (i + 1) / 2 + k];
                let err = (fd - exact).abs() / (1.0 + fd.abs());
                assert!(
                    err < 1e-5,
                    "trial {trial}: d2/dx{i}dx{k}: exact {exact} vs FD {fd}"
                );
            }
        }
        assert!(hess.iter().any(|v: &f64| v.abs() > 1e-3));
        eprintln!("trial {trial}: {no} checks, {ni} inputs, worst Jacobian error {worst:.1e}");
    }
    // Random postures within the limits hit the box and the body: the checks saw both
    // signs of the clearance, box checks included (both branches of the box distance).
    assert!(
        contacts[0] >= 2 && contacts[1] >= 2,
        "negative clearances: {contacts:?}"
    );
}

#[test]
fn closed_form_block_derivatives_equal_the_generic_ad() {
    let obstacles = one_of_each_obstacle();
    let block = upper_body_block(&obstacles, false);
    let model = block.model.clone();
    let (n, no) = (model.dof(), LocalFunction::outputs(&block));
    let mut s1 = Scratch::<D1>::new(&model);
    let mut s2 = Scratch::<D2>::new(&model);
    let mut buf = AdBuffers::default();
    let mut kw = KinematicWork::new(&model);
    let mut rng = Rng(77);
    for _ in 0..4 {
        let q = random_posture(&model, &mut rng);
        let (mut v_ad, mut j_ad) = (vec![0.0; no], vec![0.0; no * n]);
        jacobian(&block, &q, &mut v_ad, &mut j_ad, &mut s1, &mut buf);
        let (mut v_cf, mut j_cf) = (vec![0.0; no], vec![0.0; no * n]);
        block.jacobian_closed_form(&q, &mut v_cf, &mut j_cf, &mut kw, &mut s1);
        for (a, b) in v_ad.iter().zip(&v_cf).chain(j_ad.iter().zip(&j_cf)) {
            close(*b, *a, 1e-12, "closed-form value or Jacobian");
        }
        let w: Vec<f64> = (0..no).map(|_| rng.range(-1.0, 1.0)).collect();
        let mut h_ad = vec![0.0; n * (n + 1) / 2];
        weighted_hessian(&block, &q, &w, &mut h_ad, &mut s2, &mut buf);
        // The closed form adds into its output.
        let mut h_cf = vec![0.5; n * (n + 1) / 2];
        block.hessian_closed_form(&q, &w, &mut h_cf, &mut kw, &mut s1, &mut s2);
        for (a, b) in h_ad.iter().zip(&h_cf) {
            close(*b - 0.5, *a, 1e-10, "closed-form Hessian");
        }
        assert!(h_ad.iter().any(|v| v.abs() > 1e-3));
    }
}

#[test]
fn closed_form_target_derivatives_equal_the_generic_ad() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/upper-body/reach.toml");
    let problem = motus_ocp::load_task(&path, &Default::default())
        .unwrap()
        .problem;
    let model = problem.model.clone();
    let n = model.dof();
    let block = motus_ocp::blocks::target::TargetBlock {
        model: Arc::clone(&model),
        targets: problem.final_points.clone(),
        map: InputMap::new((0..n).map(|j| vec![(j, 1.0)]).collect(), n),
    };
    let no = LocalFunction::outputs(&block);
    assert_eq!(no, 3);
    let mut s1 = Scratch::<D1>::new(&model);
    let mut s2 = Scratch::<D2>::new(&model);
    let mut buf = AdBuffers::default();
    let mut kw = KinematicWork::new(&model);
    let mut rng = Rng(78);
    for _ in 0..3 {
        let q = random_posture(&model, &mut rng);
        let (mut v_ad, mut j_ad) = (vec![0.0; no], vec![0.0; no * n]);
        jacobian(&block, &q, &mut v_ad, &mut j_ad, &mut s1, &mut buf);
        let (mut v_cf, mut j_cf) = (vec![0.0; no], vec![0.0; no * n]);
        block.jacobian_closed_form(&q, &mut v_cf, &mut j_cf, &mut kw);
        for (a, b) in v_ad.iter().zip(&v_cf).chain(j_ad.iter().zip(&j_cf)) {
            close(*b, *a, 1e-12, "closed-form value or Jacobian");
        }
        let w = [
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        ];
        let mut h_ad = vec![0.0; n * (n + 1) / 2];
        weighted_hessian(&block, &q, &w, &mut h_ad, &mut s2, &mut buf);
        let mut h_cf = vec![0.0; n * (n + 1) / 2];
        block.hessian_closed_form(&q, &w, &mut h_cf, &mut kw);
        for (a, b) in h_ad.iter().zip(&h_cf) {
            close(*b, *a, 1e-12, "closed-form Hessian");
        }
        assert!(h_ad.iter().any(|v| v.abs() > 1e-3));
    }
}
