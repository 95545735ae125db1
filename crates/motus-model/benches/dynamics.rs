//! Cost of the model algorithms on the built-in models (the ~30-DOF upper body, the
//! two-link arm and the 49-DOF whole body) at a fixed pseudo-random state:
//!
//! ```text
//! cargo bench -p motus-model --bench dynamics -- --warm-up-time 1 --measurement-time 3
//! ```

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use motus_model::derivatives::{
    inverse_dynamics_derivatives, inverse_dynamics_derivatives_ad,
    inverse_dynamics_weighted_gradient, inverse_dynamics_weighted_gradient_hessian,
    inverse_dynamics_weighted_gradient_hessian_tangents, inverse_dynamics_weighted_hessian,
    inverse_dynamics_weighted_hessian_hyperdual, DerivativeWorkspace,
};
use motus_model::dynamics::{forward_dynamics, forward_kinematics, inverse_dynamics, mass_matrix};
use motus_model::{builtin, Data, Model};
use std::hint::black_box;

/// A deterministic state: q inside the limits, moderate velocities and accelerations.
fn state(model: &Model) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = model.dof();
    let wave = |k: usize, f: f64| (f * (k as f64 + 1.0)).sin();
    let q = model
        .joints
        .iter()
        .enumerate()
        .map(|(k, j)| {
            let (lo, hi) = (j.q_lower.max(-1.5), j.q_upper.min(1.5));
            0.5 * (lo + hi) + 0.4 * (hi - lo) * wave(k, 1.3)
        })
        .collect();
    let qd = (0..n).map(|k| wave(k, 2.1)).collect();
    let qdd = (0..n).map(|k| 2.0 * wave(k, 0.7)).collect();
    let lambda = (0..n).map(|k| wave(k, 3.7)).collect();
    (q, qd, qdd, lambda)
}

fn bench_model(c: &mut Criterion, name: &str) {
    let model = builtin(name).expect("built-in model");
    let n = model.dof();
    let (q, qd, qdd, lambda) = state(&model);
    let mut data = Data::<f64>::new(&model);
    let mut ws = DerivativeWorkspace::new(&model);
    let tau = inverse_dynamics(&model, &mut data, &q, &qd, &qdd, &[]).to_vec();
    // The derivative functions reuse their f64 passes when called again at the same
    // point (`PointPasses`), so their benchmarks alternate between two points.
    let q2: Vec<f64> = q.iter().map(|v| v + 1e-3).collect();
    let points = [q.clone(), q2];
    let mut turn = 0usize;
    let mut next = move || {
        turn ^= 1;
        turn
    };
    let mut group = c.benchmark_group(format!("{name} ({n} dof)"));
    group.bench_function("forward kinematics", |b| {
        b.iter(|| forward_kinematics(&model, &mut data, black_box(&q)))
    });
    group.bench_function("RNEA", |b| {
        b.iter(|| {
            black_box(inverse_dynamics(&model, &mut data, black_box(&q), &qd, &qdd, &[])[0]);
        })
    });
    group.bench_function("CRBA", |b| {
        b.iter(|| {
            black_box(mass_matrix(&model, &mut data, black_box(&q))[0]);
        })
    });
    group.bench_function("forward dynamics", |b| {
        b.iter(|| {
            black_box(
                forward_dynamics(&model, &mut data, black_box(&q), &qd, &tau, &[]).unwrap()[0],
            );
        })
    });
    group.bench_function("RNEA + first derivatives (analytic)", |b| {
        b.iter(|| {
            black_box(
                inverse_dynamics_derivatives(
                    &model,
                    &mut ws,
                    black_box(&points[next()]),
                    &qd,
                    &qdd,
                    &[],
                )
                .tau[0],
            );
        })
    });
    group.bench_function("RNEA + first derivatives (dual AD)", |b| {
        b.iter(|| {
            black_box(
                inverse_dynamics_derivatives_ad(&model, &mut ws, black_box(&q), &qd, &qdd, &[]).tau
                    [0],
            );
        })
    });
    let mut g = vec![0.0; 3 * n];
    group.bench_function("weighted gradient", |b| {
        b.iter(|| {
            inverse_dynamics_weighted_gradient(
                &model,
                &mut ws,
                black_box(&points[next()]),
                &qd,
                &qdd,
                &[],
                &lambda,
                &mut g,
            )
        })
    });
    let mut h = vec![0.0; 9 * n * n];
    group.bench_function("weighted Hessian", |b| {
        b.iter(|| {
            inverse_dynamics_weighted_hessian(
                &model,
                &mut ws,
                black_box(&points[next()]),
                &qd,
                &qdd,
                &[],
                &lambda,
                &mut h,
            )
        })
    });
    // With the f64 passes kept, the point stays: as when an interior-point iteration
    // asks for the Hessian at the point of its Jacobian.
    type Kernel = fn(
        &Model,
        &mut DerivativeWorkspace,
        &[f64],
        &[f64],
        &[f64],
        &[motus_model::ExternalForce],
        &[f64],
        &mut [f64],
        &mut [f64],
    );
    let second_order: Kernel = inverse_dynamics_weighted_gradient_hessian;
    let tangents: Kernel = inverse_dynamics_weighted_gradient_hessian_tangents;
    for (label, alternate, kernel) in [
        ("weighted gradient and Hessian", true, second_order),
        (
            "weighted gradient and Hessian, f64 passes kept",
            false,
            second_order,
        ),
        (
            "weighted gradient and Hessian (tangent passes, reference)",
            true,
            tangents,
        ),
    ] {
        group.bench_function(label, |b| {
            b.iter(|| {
                let q = if alternate { &points[next()] } else { &q };
                kernel(
                    &model,
                    &mut ws,
                    black_box(q),
                    &qd,
                    &qdd,
                    &[],
                    &lambda,
                    &mut g,
                    &mut h,
                )
            })
        });
    }
    group.bench_function(
        "first derivatives, then the Hessian at the same point",
        |b| {
            b.iter(|| {
                let q = black_box(&points[next()]);
                inverse_dynamics_derivatives(&model, &mut ws, q, &qd, &qdd, &[]);
                inverse_dynamics_weighted_hessian(
                    &model,
                    &mut ws,
                    q,
                    &qd,
                    &qdd,
                    &[],
                    &lambda,
                    &mut h,
                )
            })
        },
    );
    if n > 30 {
        // The hyper-dual reference takes minutes to sample at this size.
        group.finish();
        return;
    }
    group.bench_with_input(
        BenchmarkId::new("weighted Hessian (hyper-dual reference)", n),
        &n,
        |b, _| {
            b.iter(|| {
                inverse_dynamics_weighted_hessian_hyperdual(
                    &model,
                    &mut ws,
                    black_box(&q),
                    &qd,
                    &qdd,
                    &[],
                    &lambda,
                    &mut h,
                )
            })
        },
    );
    group.finish();
}

fn benches(c: &mut Criterion) {
    bench_model(c, "upper_body");
    bench_model(c, "two_link_arm");
    bench_model(c, "whole_body");
}

criterion_group!(dynamics, benches);
criterion_main!(dynamics);
