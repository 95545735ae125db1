//! The compact method's sparse LDL^T against a dense reference (nalgebra's LU
//! and symmetric eigenvalues), on KKT-shaped matrices [H J^T; J -D].

mod common;

use common::Lcg;
use motus_solve::ipm::ldl::{LdlError, QuasiDefiniteLdl};
use nalgebra::{DMatrix, DVector};

/// A KKT matrix with `n` variables and `m` rows: H banded with diagonal
/// `shift` + noise, each row of J over `width` consecutive variables, and
/// -D on the row block. Entries as (row, column, value), either triangle,
/// with some split into two duplicates.
fn kkt(
    n: usize,
    m: usize,
    width: usize,
    shift: f64,
    d: f64,
    rng: &mut Lcg,
) -> Vec<(usize, usize, f64)> {
    let mut e = Vec::new();
    for i in 0..n {
        e.push((i, i, shift + 0.5 * rng.next()));
        if i + 1 < n {
            let v = 0.3 * rng.next();
            // Upper or lower, and sometimes as two halves.
            if i % 3 == 0 {
                e.push((i, i + 1, 0.5 * v));
                e.push((i + 1, i, 0.5 * v));
            } else {
                e.push((i + 1, i, v));
            }
        }
    }
    for r in 0..m {
        let start = (r * (n - width)) / m.max(1);
        for c in start..start + width {
            e.push((n + r, c, rng.next()));
        }
        e.push((n + r, n + r, -d * (1.0 + 0.5 * rng.next().abs())));
    }
    e
}

fn dense(dim: usize, entries: &[(usize, usize, f64)]) -> DMatrix<f64> {
    let mut k = DMatrix::zeros(dim, dim);
    for &(r, c, v) in entries {
        k[(r, c)] += v;
        if r != c {
            k[(c, r)] += v;
        }
    }
    k
}

fn factor(
    dim: usize,
    entries: &[(usize, usize, f64)],
    from: Option<usize>,
) -> (QuasiDefiniteLdl, Result<usize, LdlError>) {
    let pattern: Vec<(usize, usize)> = entries.iter().map(|&(r, c, _)| (r, c)).collect();
    let (mut ldl, slots) = QuasiDefiniteLdl::new(dim, &pattern, from);
    ldl.values_mut().iter_mut().for_each(|v| *v = 0.0);
    for (&slot, &(_, _, v)) in slots.iter().zip(entries) {
        ldl.values_mut()[slot] += v;
    }
    let result = ldl.factor();
    (ldl, result)
}

fn positive_eigenvalues(k: &DMatrix<f64>) -> usize {
    k.clone()
        .symmetric_eigen()
        .eigenvalues
        .iter()
        .filter(|&&l| l > 0.0)
        .count()
}

#[test]
fn solves_and_counts_inertia_like_the_dense_reference() {
    let mut rng = Lcg(7);
    for &(n, m, width) in &[(6, 2, 3), (20, 8, 4), (40, 15, 6), (30, 0, 1)] {
        for &shift in &[3.0, 0.2, -1.0] {
            let entries = kkt(n, m, width, shift, 1e-3, &mut rng);
            let k = dense(n + m, &entries);
            for from in [None, Some(n)] {
                let (mut ldl, result) = factor(n + m, &entries, from);
                let positive = result.expect("no zero pivot on these");
                assert_eq!(
                    positive,
                    positive_eigenvalues(&k),
                    "n {n} m {m} shift {shift} {from:?}"
                );
                let b: Vec<f64> = (0..n + m).map(|_| rng.next()).collect();
                let mut x = b.clone();
                ldl.solve_in_place(&mut x);
                let want = k
                    .clone()
                    .lu()
                    .solve(&DVector::from_vec(b.clone()))
                    .expect("regular");
                let scale = want.amax().max(1.0);
                for (a, w) in x.iter().zip(want.iter()) {
                    assert!(
                        (a - w).abs() <= 1e-8 * scale,
                        "n {n} shift {shift}: {a} vs {w}"
                    );
                }
                // The product with the stored values is K x.
                let mut y = vec![0.0; n + m];
                ldl.multiply(ldl.values(), &x, &mut y);
                for (yi, bi) in y.iter().zip(&b) {
                    assert!((yi - bi).abs() <= 1e-8 * scale, "{yi} vs {bi}");
                }
            }
        }
    }
}

#[test]
fn an_indefinite_hessian_shows_in_the_pivots() {
    // A positive definite H gives n positive pivots; a negative direction of
    // H outside the rows' reach takes one away, whatever the ordering.
    let mut rng = Lcg(11);
    let (n, m) = (12, 4);
    let mut entries = kkt(n, m, 3, 2.0, 1e-6, &mut rng);
    let (_, result) = factor(n + m, &entries, Some(n));
    assert_eq!(result, Ok(n));
    // The last variable is touched by no row (rows end before it).
    entries.push((n - 1, n - 1, -10.0));
    let k = dense(n + m, &entries);
    for from in [None, Some(n)] {
        let (_, result) = factor(n + m, &entries, from);
        assert_eq!(result, Ok(positive_eigenvalues(&k)));
        assert_eq!(result, Ok(n - 1));
    }
}

#[test]
fn a_zero_pivot_is_reported() {
    // An empty row and column: singular, and no ordering can hide it.
    let entries = vec![(0, 0, 1.0), (1, 0, 0.5), (1, 1, 2.0), (2, 2, 0.0)];
    let (_, result) = factor(3, &entries, None);
    assert_eq!(result, Err(LdlError::ZeroPivot));
}

#[test]
fn factor_nonzeros_and_flops_count_the_fill() {
    // A tridiagonal pattern has no fill: n - 1 entries below the diagonal.
    let n = 10;
    let entries: Vec<(usize, usize, f64)> = (0..n)
        .flat_map(|i| {
            let mut v = vec![(i, i, 4.0)];
            if i + 1 < n {
                v.push((i + 1, i, 1.0));
            }
            v
        })
        .collect();
    let (ldl, result) = factor(n, &entries, None);
    assert_eq!(result, Ok(n));
    assert_eq!(ldl.dim(), n);
    assert_eq!(ldl.factor_nonzeros(), n - 1);
    assert_eq!(ldl.factor_flops(), (n - 1) as f64);
}
