//! The condensed KKT backend against a dense reference (nalgebra's LU and symmetric
//! eigenvalues) on systems laid out as pounce lays out its augmented system.

mod common;

use common::Lcg;
use motus_solve::condensed::CondensedKkt;
use nalgebra::{DMatrix, DVector};
use pounce_linsol::{ESymSolverStatus, SparseSymLinearSolverInterface};

/// Lower-triangle triplets (1-based) and values of a KKT system with `n` primal
/// variables, `mc` equality rows and `md` inequality rows (each with its slack),
/// in pounce's order x, s, y_c, y_d. Each Jacobian row touches `row_width`
/// consecutive variables; W couples variables closer than `band`.
struct Kkt {
    dim: usize,
    rows: Vec<i32>,
    cols: Vec<i32>,
    values: Vec<f64>,
}

#[allow(clippy::too_many_arguments)]
fn kkt(
    n: usize,
    mc: usize,
    md: usize,
    row_width: usize,
    band: usize,
    delta_c: f64,
    rng: &mut Lcg,
) -> Kkt {
    let dim = n + md + mc + md;
    let mut k = Kkt {
        dim,
        rows: vec![],
        cols: vec![],
        values: vec![],
    };
    let push = |k: &mut Kkt, i: usize, j: usize, v: f64| {
        // Upper or lower: the backend must accept either orientation.
        let (i, j) = if (i + j).is_multiple_of(2) {
            (i, j)
        } else {
            (j, i)
        };
        k.rows.push(i as i32 + 1);
        k.cols.push(j as i32 + 1);
        k.values.push(v);
    };
    for i in 0..n {
        for j in i.saturating_sub(band - 1)..=i {
            let v = if i == j { 2.0 + rng.next() } else { rng.next() };
            push(&mut k, i, j, v);
        }
    }
    for i in 0..md {
        push(&mut k, n + i, n + i, 0.1 + 10.0 * (1.0 + rng.next()));
    }
    let (yc, yd) = (n + md, n + md + mc);
    let row = |r: usize| (r * 7) % n.saturating_sub(row_width).max(1);
    for r in 0..mc {
        let start = row(r);
        for j in start..start + row_width {
            push(&mut k, yc + r, j, rng.next());
        }
        push(&mut k, yc + r, yc + r, -delta_c);
    }
    for r in 0..md {
        let start = row(r + mc);
        for j in start..start + row_width {
            push(&mut k, yd + r, j, 3.0 * rng.next());
        }
        push(&mut k, yd + r, n + r, -1.0);
        push(&mut k, yd + r, yd + r, -delta_c);
    }
    k
}

fn dense(k: &Kkt) -> DMatrix<f64> {
    let mut a = DMatrix::zeros(k.dim, k.dim);
    for ((&i, &j), &v) in k.rows.iter().zip(&k.cols).zip(&k.values) {
        let (i, j) = (i as usize - 1, j as usize - 1);
        a[(i, j)] += v;
        if i != j {
            a[(j, i)] += v;
        }
    }
    a
}

fn negative_eigenvalues(a: &DMatrix<f64>) -> i32 {
    a.clone()
        .symmetric_eigenvalues()
        .iter()
        .filter(|&&e| e < 0.0)
        .count() as i32
}

fn load(solver: &mut CondensedKkt, k: &Kkt) {
    let status = solver.initialize_structure(k.dim as i32, k.rows.len() as i32, &k.rows, &k.cols);
    assert_eq!(status, ESymSolverStatus::Success);
    solver.values_array_mut().copy_from_slice(&k.values);
}

/// Solves for two right-hand sides and checks them against the dense LU solution.
fn check_solves(solver: &mut CondensedKkt, k: &Kkt, rng: &mut Lcg, new_matrix: bool) {
    let a = dense(k);
    let b: Vec<f64> = (0..2 * k.dim).map(|_| rng.next()).collect();
    let mut x = b.clone();
    let status = solver.multi_solve(new_matrix, &k.rows, &k.cols, 2, &mut x, false, 0);
    assert_eq!(status, ESymSolverStatus::Success);
    let lu = a.clone().lu();
    for c in 0..2 {
        let rhs = DVector::from_column_slice(&b[c * k.dim..(c + 1) * k.dim]);
        let reference = lu.solve(&rhs).expect("the test system is nonsingular");
        let got = DVector::from_column_slice(&x[c * k.dim..(c + 1) * k.dim]);
        let error = (&got - &reference).amax() / reference.amax();
        assert!(error < 1e-9, "column {c}: relative error {error:e}");
    }
}

#[test]
fn condensed_solves_and_inertia_match_the_dense_reference() {
    let mut rng = Lcg(7);
    // (n, mc, md, row width, band): dense-ish rows over few variables, as the torque
    // rows of differential inclusion with B-splines.
    for &(n, mc, md, width, band) in &[
        (12, 2, 30, 6, 12),
        (40, 5, 120, 20, 40),
        (60, 0, 200, 24, 8),
        (30, 3, 10, 4, 2),
    ] {
        for delta_c in [0.0, 1e-8] {
            let k = kkt(n, mc, md, width, band, delta_c, &mut rng);
            let mut solver = CondensedKkt::new();
            load(&mut solver, &k);
            assert!(solver.is_condensed(), "n = {n}, md = {md}");
            check_solves(&mut solver, &k, &mut rng, true);
            assert_eq!(
                solver.number_of_neg_evals(),
                negative_eigenvalues(&dense(&k)),
                "n = {n}, mc = {mc}, md = {md}"
            );
            // A second solve against the same factor.
            check_solves(&mut solver, &k, &mut rng, false);
        }
    }
}

#[test]
fn wrong_inertia_is_reported_and_right_inertia_accepted() {
    let mut rng = Lcg(11);
    let k = kkt(20, 2, 40, 8, 20, 0.0, &mut rng);
    let negative = negative_eigenvalues(&dense(&k));
    let mut solver = CondensedKkt::new();
    load(&mut solver, &k);
    let mut x = vec![1.0; k.dim];
    let wrong = solver.multi_solve(true, &k.rows, &k.cols, 1, &mut x, true, negative + 1);
    assert_eq!(wrong, ESymSolverStatus::WrongInertia);
    let mut x = vec![1.0; k.dim];
    let right = solver.multi_solve(true, &k.rows, &k.cols, 1, &mut x, true, negative);
    assert_eq!(right, ESymSolverStatus::Success);
}

#[test]
fn dependent_equality_rows_are_singular() {
    let mut rng = Lcg(3);
    let mut k = kkt(10, 2, 20, 5, 10, 0.0, &mut rng);
    // Make equality row 1 a copy of row 0 (both start at the same variable).
    let (yc0, yc1) = (10 + 20 + 1, 10 + 20 + 2);
    let row0: Vec<(i32, f64)> = (0..k.rows.len())
        .filter_map(|e| {
            let (i, j) = (k.rows[e], k.cols[e]);
            let other = if i == yc0 {
                j
            } else if j == yc0 {
                i
            } else {
                return None;
            };
            (other != yc0).then_some((other, k.values[e]))
        })
        .collect();
    for e in 0..k.rows.len() {
        let (i, j) = (k.rows[e], k.cols[e]);
        let other = if i == yc1 {
            j
        } else if j == yc1 {
            i
        } else {
            continue;
        };
        if other != yc1 {
            k.values[e] = 0.0;
        }
    }
    for (other, v) in row0 {
        k.rows.push(yc1);
        k.cols.push(other);
        k.values.push(v);
    }
    let mut solver = CondensedKkt::new();
    load(&mut solver, &k);
    assert!(solver.is_condensed());
    let mut x = vec![1.0; k.dim];
    let status = solver.multi_solve(true, &k.rows, &k.cols, 1, &mut x, true, 22);
    assert_eq!(status, ESymSolverStatus::Singular);
    assert!(solver.singularity_certified());
}

#[test]
fn systems_without_slacks_or_with_a_large_sparse_rest_go_to_the_sparse_factor() {
    let mut rng = Lcg(5);
    // Equalities only (direct collocation): nothing to condense.
    let k = kkt(30, 12, 0, 4, 3, 0.0, &mut rng);
    let mut solver = CondensedKkt::new();
    load(&mut solver, &k);
    assert!(!solver.is_condensed());
    check_solves(&mut solver, &k, &mut rng, true);
    assert_eq!(
        solver.number_of_neg_evals(),
        negative_eigenvalues(&dense(&k))
    );
    // Many variables with narrow rows: S would be large and sparse.
    let k = kkt(400, 0, 400, 3, 2, 0.0, &mut rng);
    let mut solver = CondensedKkt::new();
    load(&mut solver, &k);
    assert!(!solver.is_condensed());
    check_solves(&mut solver, &k, &mut rng, true);
}

#[test]
fn increase_quality_hands_the_system_to_the_sparse_factor() {
    let mut rng = Lcg(13);
    let k = kkt(16, 1, 40, 8, 16, 0.0, &mut rng);
    let mut solver = CondensedKkt::new();
    load(&mut solver, &k);
    check_solves(&mut solver, &k, &mut rng, true);
    assert!(solver.increase_quality());
    assert!(!solver.is_condensed());
    // The values moved with it: a back-solve without refilling still answers.
    check_solves(&mut solver, &k, &mut rng, false);
    assert_eq!(
        solver.number_of_neg_evals(),
        negative_eigenvalues(&dense(&k))
    );
}

#[test]
fn a_singular_pair_block_hands_the_system_to_the_sparse_factor() {
    let mut rng = Lcg(17);
    let (n, md) = (12, 30);
    let mut k = kkt(n, 0, md, 6, 12, 0.0, &mut rng);
    // Zero the slack coupling of the first inequality row: its block [[a, 0], [0, 0]]
    // is singular although the whole system is not.
    let (slack, multiplier) = (n as i32 + 1, (n + md) as i32 + 1);
    let coupling = (0..k.rows.len())
        .find(|&e| {
            let (i, j) = (k.rows[e], k.cols[e]);
            (i, j) == (slack, multiplier) || (j, i) == (slack, multiplier)
        })
        .expect("the slack coupling entry");
    k.values[coupling] = 0.0;
    let mut solver = CondensedKkt::new();
    load(&mut solver, &k);
    assert!(solver.is_condensed());
    check_solves(&mut solver, &k, &mut rng, true);
    assert!(!solver.is_condensed());
    assert_eq!(
        solver.number_of_neg_evals(),
        negative_eigenvalues(&dense(&k))
    );
}
