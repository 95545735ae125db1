//! Solve times (the NLP solve alone, as `solve_seconds`) of the paper's arm cases
//! (Tables 4 and 5) with the default solver
//! (`auto`: the compact interior-point method, pounce as its fallback) and with
//! pounce alone, and the cost of one NLP evaluation. `cargo bench -p motus-ocp --bench solve`; set MOTUS_BENCH_FULL=1 for
//! every pair at N = 20, 50, 200, 1000 (slow), otherwise DI-CD and DC-CD at N = 50 and
//! the per-evaluation costs. `staged` is case 1 at N = 1000 solved as the default
//! `continuation = "auto"` does (stages at N = 50 and 100 first): the whole `solve_task`
//! (all stages, their transcriptions and the trajectory reconstruction included),
//! against the cold solve of the same mesh.

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};
use motus_ocp::task::{build_task, load_task, Task};
use motus_ocp::{solve_task, transcribe, DiscretizationKind, Formulation};
use motus_solve::{AutoSolver, HessianMode, Nlp, NlpSolver, PounceSolver, SolverOptions};
use std::hint::black_box;
use std::path::PathBuf;

fn problem(case: &str, f: Formulation, d: DiscretizationKind, n: usize) -> Task {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../examples/arm/{case}.toml"));
    let t = load_task(&path, &Default::default()).expect("example");
    let mut spec = t.spec.clone();
    spec.method.formulation = f;
    spec.method.discretization = d;
    spec.method.intervals = n;
    spec.method.control_points = None;
    build_task(spec, &t.file, &t.base).expect("example")
}

fn evaluations(c: &mut Criterion) {
    let mut g = c.benchmark_group("evaluation_case1_N50");
    for (name, f) in [
        ("di_cd", Formulation::DifferentialInclusion),
        ("dc_cd", Formulation::DirectCollocation),
    ] {
        let p = problem("case1", f, DiscretizationKind::CentralDifference, 50);
        // Building the transcription is part of every `solve` sample below.
        g.bench_function(BenchmarkId::new("build", name), |b| {
            b.iter(|| transcribe(black_box(&p)).unwrap().0)
        });
        let mut nlp = transcribe(&p).unwrap().0;
        let dims = nlp.dims();
        let x: Vec<f64> = nlp
            .initial_guess()
            .iter()
            .enumerate()
            .map(|(i, v)| v + 1e-3 * (i as f64).sin())
            .collect();
        let lambda: Vec<f64> = (0..dims.constraints).map(|i| (i as f64).cos()).collect();
        let mut jac = vec![0.0; dims.jacobian_nonzeros];
        let mut hess = vec![0.0; dims.hessian_nonzeros];
        let mut g_values = vec![0.0; dims.constraints];
        g.bench_function(BenchmarkId::new("constraints", name), |b| {
            b.iter(|| nlp.constraints(black_box(&x), &mut g_values).unwrap())
        });
        g.bench_function(BenchmarkId::new("jacobian", name), |b| {
            b.iter(|| {
                // A fresh x each time defeats the first-order cache.
                let mut x2 = x.clone();
                x2[1] += 1e-12;
                nlp.jacobian_values(black_box(&x2), &mut jac).unwrap()
            })
        });
        g.bench_function(BenchmarkId::new("hessian", name), |b| {
            b.iter(|| {
                nlp.hessian_values(black_box(&x), 1.0, &lambda, &mut hess)
                    .unwrap()
            })
        });
    }
    g.finish();
}

fn solves(c: &mut Criterion) {
    let full = std::env::var("MOTUS_BENCH_FULL").is_ok();
    let mut g = c.benchmark_group("solve");
    g.sample_size(10);
    let pairs: Vec<(&str, Formulation, DiscretizationKind)> = if full {
        vec![
            (
                "sve",
                Formulation::StateElimination,
                DiscretizationKind::CentralDifference,
            ),
            (
                "dc_cd",
                Formulation::DirectCollocation,
                DiscretizationKind::CentralDifference,
            ),
            (
                "dc_hermite",
                Formulation::DirectCollocation,
                DiscretizationKind::Hermite,
            ),
            (
                "dc_bspline",
                Formulation::DirectCollocation,
                DiscretizationKind::BSpline,
            ),
            (
                "di_cd",
                Formulation::DifferentialInclusion,
                DiscretizationKind::CentralDifference,
            ),
            (
                "di_hermite",
                Formulation::DifferentialInclusion,
                DiscretizationKind::Hermite,
            ),
            (
                "di_bspline",
                Formulation::DifferentialInclusion,
                DiscretizationKind::BSpline,
            ),
        ]
    } else {
        vec![
            (
                "di_cd",
                Formulation::DifferentialInclusion,
                DiscretizationKind::CentralDifference,
            ),
            (
                "dc_cd",
                Formulation::DirectCollocation,
                DiscretizationKind::CentralDifference,
            ),
        ]
    };
    let meshes: &[usize] = if full { &[20, 50, 200, 1000] } else { &[50] };
    for case in ["case1", "case2"] {
        for &(name, f, d) in &pairs {
            for &n in meshes {
                if f == Formulation::StateElimination && n > 200 {
                    continue;
                }
                let p = problem(case, f, d, n);
                let mut options = SolverOptions::default();
                if !transcribe(&p).unwrap().0.has_exact_hessian() {
                    options.hessian = HessianMode::Lbfgs;
                }
                let solvers: [(&str, &dyn NlpSolver); 2] =
                    [("auto", &AutoSolver), ("pounce", &PounceSolver)];
                for (solver_name, solver) in solvers {
                    let id = BenchmarkId::new(format!("{solver_name}/{case}_{name}"), n);
                    // The solve alone, as `solve_seconds` in result.json: the
                    // transcription is built outside the timed part.
                    g.bench_function(id, |b| {
                        b.iter_batched(
                            || transcribe(&p).unwrap().0,
                            |mut nlp| {
                                let s = solver.solve(&mut nlp, &options, &mut |_| {});
                                assert!(s.status.is_success());
                                s.iterations
                            },
                            BatchSize::LargeInput,
                        )
                    });
                }
            }
        }
    }
    g.finish();
}

fn staged(c: &mut Criterion) {
    let mut g = c.benchmark_group("staged");
    g.sample_size(10);
    for (name, f) in [
        ("di_cd", Formulation::DifferentialInclusion),
        ("dc_cd", Formulation::DirectCollocation),
    ] {
        let p = problem("case1", f, DiscretizationKind::CentralDifference, 1000);
        let options = SolverOptions::default();
        g.bench_function(BenchmarkId::new(format!("cold/case1_{name}"), 1000), |b| {
            b.iter_batched(
                || transcribe(&p).unwrap().0,
                |mut nlp| AutoSolver.solve(&mut nlp, &options, &mut |_| {}).iterations,
                BatchSize::LargeInput,
            )
        });
        g.bench_function(BenchmarkId::new(format!("auto/case1_{name}"), 1000), |b| {
            b.iter(|| {
                let (o, _) = solve_task(&p, &AutoSolver, &options, None, &mut |_| {}).unwrap();
                assert!(o.solution.status.is_success());
                let meshes: Vec<usize> = o.stages.iter().map(|s| s.intervals).collect();
                assert_eq!(meshes, [50, 100, 1000], "the default's stages");
                o.total_iterations()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, evaluations, solves, staged);
criterion_main!(benches);
