//! A KKT linear-solver backend for pounce that condenses the slack rows away
//! and factors what is left densely.
//!
//! pounce's augmented system (Wächter & Biegler 2006, eq. 13) is
//!
//! ```text
//! [ W + Sx + dw   0         Jc^T   Jd^T ]   x
//! [ 0             Ss + dw   0      -I   ]   s    (one slack per inequality row)
//! [ Jc            0         -dc    0    ]   y_c
//! [ Jd            -I        0      -dc  ]   y_d
//! ```
//!
//! Each slack s_i has a single neighbour, its row's multiplier y_i, so the two form
//! a 2x2 block B_i = [[a, b], [b, c]] (a = Ss_i + dw > 0, b = -1, c = -dc; det < 0)
//! coupled to the rest R = (x, y_c) only through y_i's Jacobian row u_i. Block
//! elimination (Schur complement) leaves
//!
//! ```text
//! S = K_RR - sum_i (a_i / det_i) u_i u_i^T,
//! ```
//!
//! factored with faer's Bunch-Kaufman LBL^T. By Sylvester's law of inertia the
//! inertia of K is that of the B_i plus that of S. On the torque rows of a
//! differential-inclusion B-spline transcription (a few dense rows per evaluation
//! point, over a few hundred variables) S is dense and small, and this is several
//! times faster than a multifrontal factor, whose every row becomes a front.
//!
//! The pattern is analysed once; when it has no such structure, or S would be
//! large and sparse, every call goes to FERAL's sparse factor instead. A request
//! for more accuracy (`increase_quality`) also hands the system to FERAL for the
//! rest of the solve.

use faer::diag::{DiagMut, DiagRef};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::lblt;
use faer::linalg::matmul::matmul;
use faer::perm::PermRef;
use faer::{Accum, Conj, MatMut, MatRef, Par};
use pounce_feral::FeralSolverInterface;
use pounce_linsol::{EMatrixFormat, ESymSolverStatus, SparseSymLinearSolverInterface};
use pounce_rs::{Index, Number};
use std::collections::HashMap;

/// Up to this many kept unknowns the Schur complement is always factored densely.
const DENSE_ALWAYS: usize = 160;
/// Above this many kept unknowns it never is (the dense factor costs |R|^3 / 3).
const DENSE_MAX: usize = 1500;
/// In between, only if at least this share of S's lower triangle is non-zero.
const DENSE_MIN_FILL: f64 = 0.3;

/// Where one entry of the input triplets goes.
#[derive(Debug, Clone, Copy)]
enum Slot {
    /// S (column-major lower triangle of |R| x |R|) at this offset.
    Schur(usize),
    /// Entry a, b or c (0, 1, 2) of pair p's block.
    Pair(usize, u8),
    /// The diagonal of an isolated unknown.
    Single(usize),
    /// The coupling u of a pair to R, at this offset of `coupling`.
    Coupling(usize),
}

/// One eliminated (slack, multiplier) pair.
#[derive(Debug, Clone)]
struct Pair {
    slack: usize,
    multiplier: usize,
    /// Range of this pair's coupling entries in `Condensed::coupling_at`.
    coupling: std::ops::Range<usize>,
}

/// The structure found by [`analyse`] and the numeric work space.
struct Condensed {
    /// Order of K.
    dim: usize,
    /// Kept unknowns, in the order of S's rows.
    kept: Vec<usize>,
    pairs: Vec<Pair>,
    singles: Vec<usize>,
    slots: Vec<Slot>,
    /// R index of every coupling entry, and its value.
    coupling_at: Vec<usize>,
    coupling: Vec<f64>,
    /// Pairs whose multipliers touch the same kept unknowns (the torque rows of one
    /// evaluation point): their updates are one dense product U^T diag(w) U.
    groups: Vec<Vec<usize>>,
    /// (a, b, c) of each pair, (B^-1)_yy, and each isolated unknown's diagonal.
    blocks: Vec<[f64; 3]>,
    weights: Vec<f64>,
    single_diag: Vec<f64>,
    /// S, then its LBL^T factor in place (column-major, lower triangle used).
    schur: Vec<f64>,
    /// Symmetric equilibration D of S (the factor is of D S D).
    scaling: Vec<f64>,
    diag: Vec<f64>,
    subdiag: Vec<f64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    buffer: MemBuffer,
    solve_buffer: MemBuffer,
    work: Vec<f64>,
    /// U, diag(w) U and their product, for the widest group.
    group_u: Vec<f64>,
    group_wu: Vec<f64>,
    group_product: Vec<f64>,
    /// The last factor: whether there is one, its negative eigenvalues, and whether it
    /// had a zero pivot.
    factored: bool,
    negative: Index,
    singular: bool,
}

/// Groups of at least this many pairs over at least this many kept unknowns take the
/// dense product; smaller ones the scalar rank-1 updates.
const GROUP_MIN_PAIRS: usize = 4;
const GROUP_MIN_WIDTH: usize = 8;

enum Mode {
    /// Before `initialize_structure`.
    Empty,
    Condensed(Box<Condensed>),
    Sparse,
}

/// The backend: condensed dense factor where the structure allows, FERAL's serial
/// sparse factor otherwise.
pub struct CondensedKkt {
    mode: Mode,
    sparse: FeralSolverInterface,
    dim: usize,
    rows: Vec<Index>,
    cols: Vec<Index>,
    values: Vec<f64>,
    /// Set when the system moved to FERAL since the last factor: FERAL must factor
    /// before it can solve.
    refactor: bool,
}

impl Default for CondensedKkt {
    fn default() -> Self {
        Self::new()
    }
}

impl CondensedKkt {
    pub fn new() -> Self {
        Self {
            mode: Mode::Empty,
            sparse: FeralSolverInterface::serial(),
            dim: 0,
            rows: Vec::new(),
            cols: Vec::new(),
            values: Vec::new(),
            refactor: false,
        }
    }

    /// Whether the last structure is factored densely (for tests and reports).
    pub fn is_condensed(&self) -> bool {
        matches!(self.mode, Mode::Condensed(_))
    }

    /// Hands the system to FERAL, with the current values.
    fn move_to_sparse(&mut self) -> ESymSolverStatus {
        let status = self.sparse.initialize_structure(
            self.dim as Index,
            self.rows.len() as Index,
            &self.rows,
            &self.cols,
        );
        if status == ESymSolverStatus::Success {
            self.sparse.values_array_mut().copy_from_slice(&self.values);
        }
        self.mode = Mode::Sparse;
        self.refactor = true;
        status
    }
}

/// Finds the (slack, multiplier) pairs and isolated unknowns of a lower-triangle
/// pattern (0-based, row >= col) and decides whether condensing pays.
fn analyse(dim: usize, rows: &[usize], cols: &[usize]) -> Option<Condensed> {
    let mut degree = vec![0usize; dim];
    let mut has_diagonal = vec![false; dim];
    let mut neighbour = vec![usize::MAX; dim]; // the last neighbour seen
    for (&i, &j) in rows.iter().zip(cols) {
        if i == j {
            has_diagonal[i] = true;
        } else {
            degree[i] += 1;
            degree[j] += 1;
            neighbour[i] = j;
            neighbour[j] = i;
        }
    }
    // Duplicated triplets inflate the degree; a node of true degree 1 whose entries
    // repeat is then kept, which is only slower, never wrong.
    const KEPT: usize = usize::MAX;
    let mut role = vec![KEPT; dim]; // pair index, for both members of a pair
    let mut single = vec![false; dim];
    let mut pairs = Vec::new();
    let mut slack_count = vec![0usize; dim];
    for s in 0..dim {
        if degree[s] == 1 && has_diagonal[s] {
            slack_count[neighbour[s]] += 1;
        }
    }
    for s in 0..dim {
        if degree[s] == 0 {
            if has_diagonal[s] {
                single[s] = true;
            }
            continue;
        }
        let y = neighbour[s];
        if degree[s] == 1
            && has_diagonal[s]
            && slack_count[y] == 1
            && role[s] == KEPT
            && role[y] == KEPT
        {
            // y's other neighbours must stay in R; a y that is itself a degree-1
            // slack of s (an isolated pair) is fine too.
            role[s] = pairs.len();
            role[y] = pairs.len();
            pairs.push(Pair {
                slack: s,
                multiplier: y,
                coupling: 0..0,
            });
        }
    }
    // Two pairs joined by an entry would not be separate blocks: keep the one
    // whose multiplier has fewer neighbours (a slack row's, rather than a
    // variable's that happened to have a single neighbour of its own).
    let mut dropped = vec![false; pairs.len()];
    for (&i, &j) in rows.iter().zip(cols) {
        let (pi, pj) = (role[i], role[j]);
        if i == j || pi == KEPT || pj == KEPT || pi == pj {
            continue;
        }
        let size = |p: usize| degree[pairs[p].multiplier];
        let drop = if size(pi) >= size(pj) { pi } else { pj };
        dropped[drop] = true;
        role[pairs[drop].slack] = KEPT;
        role[pairs[drop].multiplier] = KEPT;
    }
    let mut renumber = vec![KEPT; pairs.len()];
    let mut kept_pairs = Vec::with_capacity(pairs.len());
    for (p, pair) in pairs.into_iter().enumerate() {
        if !dropped[p] {
            renumber[p] = kept_pairs.len();
            kept_pairs.push(pair);
        }
    }
    let mut pairs = kept_pairs;
    for r in role.iter_mut() {
        if *r != KEPT {
            *r = renumber[*r];
        }
    }
    let mut r_index = vec![usize::MAX; dim];
    let mut kept = Vec::new();
    for v in 0..dim {
        if role[v] == KEPT && !single[v] {
            r_index[v] = kept.len();
            kept.push(v);
        }
    }
    let nr = kept.len();
    if pairs.is_empty() || nr > DENSE_MAX {
        return None;
    }
    // Couplings: for each pair, the R neighbours of its multiplier, deduplicated.
    let mut per_pair: Vec<Vec<usize>> = vec![Vec::new(); pairs.len()];
    for (&i, &j) in rows.iter().zip(cols) {
        for (a, b) in [(i, j), (j, i)] {
            if role[a] != KEPT && pairs[role[a]].multiplier == a && r_index[b] != usize::MAX {
                per_pair[role[a]].push(r_index[b]);
            }
        }
    }
    let mut coupling_at = Vec::new();
    let mut group_of: HashMap<Vec<usize>, usize> = HashMap::new();
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (p, list) in per_pair.iter_mut().enumerate() {
        list.sort_unstable();
        list.dedup();
        let start = coupling_at.len();
        coupling_at.extend_from_slice(list);
        pairs[p].coupling = start..coupling_at.len();
        let g = *group_of.entry(std::mem::take(list)).or_insert_with(|| {
            groups.push(Vec::new());
            groups.len() - 1
        });
        groups[g].push(p);
    }
    let (mut widest_u, mut widest_product) = (0, 0);
    for g in &groups {
        let width = pairs[g[0]].coupling.len();
        if g.len() >= GROUP_MIN_PAIRS && width >= GROUP_MIN_WIDTH {
            widest_u = widest_u.max(g.len() * width);
            widest_product = widest_product.max(width * width);
        }
    }
    if nr > DENSE_ALWAYS {
        let mut filled = vec![false; nr * nr];
        let mut count = 0usize;
        let mut mark = |a: usize, b: usize| {
            let (hi, lo) = if a >= b { (a, b) } else { (b, a) };
            if !filled[lo * nr + hi] {
                filled[lo * nr + hi] = true;
                count += 1;
            }
        };
        for (&i, &j) in rows.iter().zip(cols) {
            if r_index[i] != usize::MAX && r_index[j] != usize::MAX {
                mark(r_index[i], r_index[j]);
            }
        }
        for p in &pairs {
            let u = &coupling_at[p.coupling.clone()];
            for (k, &a) in u.iter().enumerate() {
                for &b in &u[..=k] {
                    mark(a, b);
                }
            }
        }
        if (count as f64) < DENSE_MIN_FILL * (nr * (nr + 1) / 2) as f64 {
            return None;
        }
    }
    let mut single_index = vec![usize::MAX; dim];
    let mut singles = Vec::new();
    for v in 0..dim {
        if single[v] {
            single_index[v] = singles.len();
            singles.push(v);
        }
    }
    let mut slots = Vec::with_capacity(rows.len());
    for (&i, &j) in rows.iter().zip(cols) {
        let slot = if r_index[i] != usize::MAX && r_index[j] != usize::MAX {
            let (hi, lo) = (r_index[i].max(r_index[j]), r_index[i].min(r_index[j]));
            Slot::Schur(lo * nr + hi)
        } else if single[i] {
            Slot::Single(single_index[i])
        } else if role[i] != KEPT && role[i] == role[j] {
            let p = &pairs[role[i]];
            let which = match (i == p.slack, j == p.slack) {
                (true, true) => 0,
                (false, false) => 2,
                _ => 1,
            };
            Slot::Pair(role[i], which)
        } else {
            let (m, r) = if role[i] != KEPT { (i, j) } else { (j, i) };
            let p = &pairs[role[m]];
            let at = coupling_at[p.coupling.clone()]
                .binary_search(&r_index[r])
                .ok()?;
            Slot::Coupling(p.coupling.start + at)
        };
        slots.push(slot);
    }
    let factor_req =
        lblt::factor::cholesky_in_place_scratch::<usize, f64>(nr, Par::Seq, Default::default());
    let solve_req = lblt::solve::solve_in_place_scratch::<usize, f64>(nr, 1, Par::Seq);
    Some(Condensed {
        dim,
        coupling: vec![0.0; coupling_at.len()],
        coupling_at,
        blocks: vec![[0.0; 3]; pairs.len()],
        weights: vec![0.0; pairs.len()],
        groups,
        group_u: vec![0.0; widest_u],
        group_wu: vec![0.0; widest_u],
        group_product: vec![0.0; widest_product],
        factored: false,
        negative: 0,
        singular: false,
        single_diag: vec![0.0; singles.len()],
        schur: vec![0.0; nr * nr],
        scaling: vec![1.0; nr],
        diag: vec![0.0; nr],
        subdiag: vec![0.0; nr],
        perm: vec![0; nr],
        perm_inv: vec![0; nr],
        buffer: MemBuffer::new(factor_req),
        solve_buffer: MemBuffer::new(solve_req),
        work: vec![0.0; nr],
        kept,
        pairs,
        singles,
        slots,
    })
}

/// Replaces the lower triangle of S (column-major, n x n) by D S D with
/// D_i = 1 / sqrt(max_j |S_ij|) (one sweep of Ruiz's infinity-norm equilibration):
/// |S_ij| is at most the smaller of the two rows' maxima, so every entry of D S D is at
/// most 1. Congruence keeps the inertia, and pivots of the equilibrated matrix can be
/// judged against one absolute threshold.
fn equilibrate(s: &mut [f64], n: usize, d: &mut [f64]) {
    d.iter_mut().for_each(|v| *v = 0.0);
    for j in 0..n {
        for i in j..n {
            let v = s[j * n + i].abs();
            d[i] = d[i].max(v);
            d[j] = d[j].max(v);
        }
    }
    for v in d.iter_mut() {
        *v = if *v > 0.0 && v.is_finite() {
            1.0 / v.sqrt()
        } else {
            1.0
        };
    }
    for j in 0..n {
        let dj = d[j];
        for (entry, di) in s[j * n + j..(j + 1) * n].iter_mut().zip(&d[j..]) {
            *entry *= di * dj;
        }
    }
}

/// Inertia of a factor: (negative, zero) counts of its 1x1 and 2x2 pivots.
fn pivot_inertia(diag: &[f64], subdiag: &[f64], zero_below: f64) -> (usize, usize) {
    let (mut negative, mut zero) = (0, 0);
    let mut i = 0;
    while i < diag.len() {
        if subdiag[i] == 0.0 || i + 1 == diag.len() {
            let d = diag[i];
            if !d.is_finite() || d.abs() <= zero_below {
                zero += 1;
            } else if d < 0.0 {
                negative += 1;
            }
            i += 1;
        } else {
            let (a, b, c) = (diag[i], subdiag[i], diag[i + 1]);
            let det = a * c - b * b;
            if !det.is_finite() || det.abs() <= zero_below * (a.abs() + c.abs() + b.abs()) {
                zero += 1;
            } else if det < 0.0 {
                negative += 1;
            } else if a < 0.0 {
                negative += 2;
            }
            i += 2;
        }
    }
    (negative, zero)
}

impl Condensed {
    /// Assembles S and factors it; returns (negative, zero) eigenvalue counts of K, or
    /// None when a pair's block is singular (the elimination does not apply).
    fn factor(&mut self, values: &[f64]) -> Option<(usize, usize)> {
        let nr = self.kept.len();
        self.schur.iter_mut().for_each(|v| *v = 0.0);
        self.coupling.iter_mut().for_each(|v| *v = 0.0);
        self.blocks.iter_mut().for_each(|v| *v = [0.0; 3]);
        self.single_diag.iter_mut().for_each(|v| *v = 0.0);
        for (slot, &v) in self.slots.iter().zip(values) {
            match *slot {
                Slot::Schur(at) => self.schur[at] += v,
                Slot::Pair(p, k) => self.blocks[p][k as usize] += v,
                Slot::Single(t) => self.single_diag[t] += v,
                Slot::Coupling(at) => self.coupling[at] += v,
            }
        }
        let (mut negative, mut zero) = (0, 0);
        for d in &self.single_diag {
            if *d == 0.0 || !d.is_finite() {
                zero += 1;
            } else if *d < 0.0 {
                negative += 1;
            }
        }
        for p in 0..self.pairs.len() {
            let [a, b, c] = self.blocks[p];
            let det = a * c - b * b;
            if !det.is_finite() || det.abs() <= 4.0 * f64::EPSILON * (a.abs() * c.abs() + b * b) {
                return None;
            }
            if det < 0.0 {
                negative += 1;
            } else if a < 0.0 {
                negative += 2;
            }
            self.weights[p] = a / det;
        }
        self.update_schur();
        if nr == 0 {
            return Some((negative, zero));
        }
        equilibrate(&mut self.schur, nr, &mut self.scaling);
        let stack = MemStack::new(&mut self.buffer);
        lblt::factor::cholesky_in_place(
            MatMut::from_column_major_slice_mut(&mut self.schur, nr, nr),
            DiagMut::from_slice_mut(&mut self.subdiag),
            &mut self.perm,
            &mut self.perm_inv,
            Par::Seq,
            stack,
            Default::default(),
        );
        for (i, d) in self.diag.iter_mut().enumerate() {
            *d = self.schur[i * nr + i];
        }
        // On the equilibrated matrix (entries at most 1) a pivot at rounding level is a
        // zero one: pounce answers a singular report with a small dual regularization,
        // while a rounding-sized pivot of either sign would give a meaningless inertia.
        let zero_below = f64::EPSILON * nr as f64;
        let (n, z) = pivot_inertia(&self.diag, &self.subdiag, zero_below);
        Some((negative + n, zero + z))
    }

    /// S -= sum_p (B_p^-1)_yy u_p u_p^T over the lower triangle (coupling indices
    /// ascend, so (k, l) with l <= k is (row at[k], column at[l])).
    fn update_schur(&mut self) {
        let nr = self.kept.len();
        for group in &self.groups {
            let range = self.pairs[group[0]].coupling.clone();
            let (m, p) = (group.len(), range.len());
            let at = &self.coupling_at[range];
            if m < GROUP_MIN_PAIRS || p < GROUP_MIN_WIDTH {
                for &q in group {
                    let range = self.pairs[q].coupling.clone();
                    let u = &self.coupling[range];
                    let w = self.weights[q];
                    for (k, (&rk, &uk)) in at.iter().zip(u).enumerate() {
                        let f = w * uk;
                        for (&rl, &ul) in at[..=k].iter().zip(&u[..=k]) {
                            self.schur[rl * nr + rk] -= f * ul;
                        }
                    }
                }
                continue;
            }
            // U (m x p, column-major) and diag(w) U, then the p x p product U^T diag(w) U.
            let (u, wu) = (&mut self.group_u[..m * p], &mut self.group_wu[..m * p]);
            for (row, &q) in group.iter().enumerate() {
                let values = &self.coupling[self.pairs[q].coupling.clone()];
                let w = self.weights[q];
                for (col, &v) in values.iter().enumerate() {
                    u[col * m + row] = v;
                    wu[col * m + row] = w * v;
                }
            }
            let product = &mut self.group_product[..p * p];
            matmul(
                MatMut::from_column_major_slice_mut(product, p, p),
                Accum::Replace,
                MatRef::from_column_major_slice(u, m, p).transpose(),
                MatRef::from_column_major_slice(wu, m, p),
                1.0,
                Par::Seq,
            );
            for (l, &rl) in at.iter().enumerate() {
                for (k, &rk) in at.iter().enumerate().skip(l) {
                    self.schur[rl * nr + rk] -= product[l * p + k];
                }
            }
        }
    }

    /// Factors (when `new_matrix` or there is no factor yet) and solves the packed
    /// right-hand sides in place; `expected` is the inertia pounce asks for. None when a
    /// pair's block is singular and the whole system must go to the sparse factor.
    fn multi_solve(
        &mut self,
        values: &[f64],
        new_matrix: bool,
        nrhs: Index,
        rhs: &mut [f64],
        expected: Option<Index>,
    ) -> Option<ESymSolverStatus> {
        if new_matrix || !self.factored {
            let (negative, zero) = self.factor(values)?;
            self.negative = Index::try_from(negative).unwrap_or(Index::MAX);
            self.singular = zero > 0;
            self.factored = true;
            if self.singular {
                return Some(ESymSolverStatus::Singular);
            }
            if expected.is_some_and(|e| e != self.negative) {
                return Some(ESymSolverStatus::WrongInertia);
            }
        } else if self.singular {
            return Some(ESymSolverStatus::Singular);
        }
        let dim = self.dim;
        let nrhs = usize::try_from(nrhs).unwrap_or(0);
        if rhs.len() < nrhs * dim {
            return Some(ESymSolverStatus::FatalError);
        }
        for column in rhs.chunks_exact_mut(dim).take(nrhs) {
            self.solve(column);
        }
        Some(ESymSolverStatus::Success)
    }

    /// Solves K x = r in place for one right-hand side.
    fn solve(&mut self, r: &mut [f64]) {
        let nr = self.kept.len();
        for (w, &v) in self.work.iter_mut().zip(&self.kept) {
            *w = r[v];
        }
        for (p, pair) in self.pairs.iter().enumerate() {
            let [a, b, c] = self.blocks[p];
            let det = a * c - b * b;
            let z_y = (-b * r[pair.slack] + a * r[pair.multiplier]) / det;
            let range = pair.coupling.clone();
            for (&k, &u) in self.coupling_at[range.clone()]
                .iter()
                .zip(&self.coupling[range])
            {
                self.work[k] -= u * z_y;
            }
        }
        if nr > 0 {
            // S = D^-1 (D S D) D^-1: solve with the equilibrated factor.
            for (w, d) in self.work.iter_mut().zip(&self.scaling) {
                *w *= d;
            }
            let stack = MemStack::new(&mut self.solve_buffer);
            let l = MatRef::from_column_major_slice(&self.schur, nr, nr);
            let perm = PermRef::new_checked(&self.perm, &self.perm_inv, nr);
            let rhs = MatMut::from_column_major_slice_mut(&mut self.work, nr, 1);
            lblt::solve::solve_in_place_with_conj(
                l,
                DiagRef::from_slice(&self.diag),
                DiagRef::from_slice(&self.subdiag),
                Conj::No,
                perm,
                rhs,
                Par::Seq,
                stack,
            );
            for (w, d) in self.work.iter_mut().zip(&self.scaling) {
                *w *= d;
            }
        }
        for (&w, &v) in self.work.iter().zip(&self.kept) {
            r[v] = w;
        }
        for (p, pair) in self.pairs.iter().enumerate() {
            let [a, b, c] = self.blocks[p];
            let det = a * c - b * b;
            let range = pair.coupling.clone();
            let coupled: f64 = self.coupling_at[range.clone()]
                .iter()
                .zip(&self.coupling[range])
                .map(|(&k, &u)| u * self.work[k])
                .sum();
            let rs = r[pair.slack];
            let t = r[pair.multiplier] - coupled;
            r[pair.slack] = (c * rs - b * t) / det;
            r[pair.multiplier] = (-b * rs + a * t) / det;
        }
        for (&v, &d) in self.singles.iter().zip(&self.single_diag) {
            r[v] /= d;
        }
    }
}

impl SparseSymLinearSolverInterface for CondensedKkt {
    fn initialize_structure(
        &mut self,
        dim: Index,
        nonzeros: Index,
        ia: &[Index],
        ja: &[Index],
    ) -> ESymSolverStatus {
        let (Ok(dim), Ok(nnz)) = (usize::try_from(dim), usize::try_from(nonzeros)) else {
            return ESymSolverStatus::FatalError;
        };
        if ia.len() != nnz || ja.len() != nnz {
            return ESymSolverStatus::FatalError;
        }
        let mut rows = Vec::with_capacity(nnz);
        let mut cols = Vec::with_capacity(nnz);
        for (&i, &j) in ia.iter().zip(ja) {
            let (i, j) = (i as usize, j as usize);
            if i == 0 || j == 0 || i > dim || j > dim {
                return ESymSolverStatus::FatalError;
            }
            rows.push(i.max(j) - 1);
            cols.push(i.min(j) - 1);
        }
        self.dim = dim;
        self.rows = ia.to_vec();
        self.cols = ja.to_vec();
        self.values = vec![0.0; nnz];
        self.refactor = false;
        match analyse(dim, &rows, &cols) {
            Some(c) => {
                self.mode = Mode::Condensed(Box::new(c));
                ESymSolverStatus::Success
            }
            None => {
                self.mode = Mode::Sparse;
                self.sparse
                    .initialize_structure(dim as Index, nonzeros, ia, ja)
            }
        }
    }

    fn values_array_mut(&mut self) -> &mut [Number] {
        match self.mode {
            Mode::Sparse => self.sparse.values_array_mut(),
            _ => &mut self.values,
        }
    }

    fn multi_solve(
        &mut self,
        new_matrix: bool,
        ia: &[Index],
        ja: &[Index],
        nrhs: Index,
        rhs_vals: &mut [Number],
        check_neg_evals: bool,
        number_of_neg_evals: Index,
    ) -> ESymSolverStatus {
        if let Mode::Condensed(c) = &mut self.mode {
            let expected = check_neg_evals.then_some(number_of_neg_evals);
            if let Some(status) = c.multi_solve(&self.values, new_matrix, nrhs, rhs_vals, expected)
            {
                return status;
            }
            // A pair block is singular at these values: factor the whole system.
            if self.move_to_sparse() != ESymSolverStatus::Success {
                return ESymSolverStatus::FatalError;
            }
        }
        match self.mode {
            Mode::Sparse => {
                let refactor = std::mem::take(&mut self.refactor);
                self.sparse.multi_solve(
                    new_matrix || refactor,
                    ia,
                    ja,
                    nrhs,
                    rhs_vals,
                    check_neg_evals,
                    number_of_neg_evals,
                )
            }
            _ => ESymSolverStatus::FatalError,
        }
    }

    fn number_of_neg_evals(&self) -> Index {
        match self.mode {
            Mode::Sparse => self.sparse.number_of_neg_evals(),
            Mode::Condensed(ref c) => c.negative,
            Mode::Empty => 0,
        }
    }

    fn increase_quality(&mut self) -> bool {
        match self.mode {
            Mode::Condensed(_) => {
                // Pivoted sparse factoring of the whole system is the more accurate rung.
                self.move_to_sparse() == ESymSolverStatus::Success
            }
            Mode::Sparse => self.sparse.increase_quality(),
            Mode::Empty => false,
        }
    }

    fn provides_inertia(&self) -> bool {
        true
    }

    fn singularity_certified(&self) -> bool {
        match self.mode {
            Mode::Sparse => self.sparse.singularity_certified(),
            Mode::Condensed(ref c) => c.singular,
            Mode::Empty => false,
        }
    }

    fn multi_solve_matches_single_solve(&self, nrhs: usize) -> bool {
        match self.mode {
            Mode::Sparse => self.sparse.multi_solve_matches_single_solve(nrhs),
            // Columns are solved one at a time.
            _ => true,
        }
    }

    fn matrix_format(&self) -> EMatrixFormat {
        EMatrixFormat::TripletFormat
    }

    fn provides_degeneracy_detection(&self) -> bool {
        self.sparse.provides_degeneracy_detection()
    }

    fn determine_dependent_rows(
        &mut self,
        n_rows: Index,
        n_cols: Index,
        irn: &[Index],
        jcn: &[Index],
        vals: &[Number],
        c_deps: &mut Vec<Index>,
    ) -> ESymSolverStatus {
        self.sparse
            .determine_dependent_rows(n_rows, n_cols, irn, jcn, vals, c_deps)
    }
}
