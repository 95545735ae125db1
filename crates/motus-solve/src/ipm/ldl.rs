//! Sparse LDL^T of a symmetric quasi-definite matrix, without pivoting.
//!
//! ```text
//! P K P^T = L D L^T,   K = [ H + Sigma + dw I   J^T        ]
//!                          [ J                  -D_c       ]
//! ```
//!
//! A quasi-definite K (positive definite upper-left block, negative definite
//! lower-right block) has an LDL^T factor with diagonal D for every symmetric
//! permutation (Vanderbei, SIAM J. Optim. 5, 1995), so the fill-reducing
//! ordering is chosen once from the pattern and never changed by the values:
//! faer's AMD, then every constraint row moved after the last of its
//! (non-dense) variables. "Every permutation" holds in exact arithmetic; in
//! floating point a row pivoted before its variables would be the tiny
//! regularization alone, and its update of their Hessian entries (1 / delta_c
//! times larger) would wipe them out. The inertia is read off D: an
//! interior-point method asks for `n` positive and `m` negative pivots and
//! regularizes `H` until it has them.
//!
//! The numeric factor is the up-looking row algorithm of Davis ("Algorithm
//! 849: a concise sparse Cholesky factorization package", ACM TOMS 31, 2005),
//! in the form QDLDL uses for quasi-definite systems; the elimination tree and
//! each row's pattern (the reach of its entries in the tree) are found once.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::amd;
use faer::sparse::SymbolicSparseColMatRef;

const NONE: usize = usize::MAX;

/// Why a factorization could not be completed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LdlError {
    /// A pivot was exactly zero (or not finite): the matrix is singular
    /// in this ordering.
    ZeroPivot,
}

/// Pattern, ordering and factor storage, built once per sparsity pattern.
///
/// The hot loops index without bounds checks: every stored index is checked
/// against its array once, when the pattern is built (`new`, `symbolic`), and
/// the arrays are never resized afterwards (the values are reached through
/// slices only). Indices are `u32`, which halves the memory the loops read;
/// a factor with 2^32 entries would need over 80 GB (20 bytes an entry), far
/// beyond what the interior-point method accepts (`factor_flops`).
#[derive(Debug, Clone)]
pub struct QuasiDefiniteLdl {
    n: usize,
    /// Permuted upper triangle of K, compressed by column; each column's
    /// diagonal entry comes last.
    col_ptr: Vec<usize>,
    row_idx: Vec<u32>,
    /// Values of the permuted upper triangle, in `row_idx` order.
    values: Vec<f64>,
    /// `perm[new] = old`.
    perm: Vec<usize>,
    etree: Vec<usize>,
    l_ptr: Vec<usize>,
    l_idx: Vec<u32>,
    l_val: Vec<f64>,
    d: Vec<f64>,
    d_inv: Vec<f64>,
    /// Row patterns of L (see `symbolic`), compressed by row.
    row_ptr: Vec<usize>,
    row_cols: Vec<u32>,
    row_slots: Vec<u32>,
    // Workspace of the numeric factorization and the solves.
    y: Vec<f64>,
    permuted: Vec<f64>,
}

impl QuasiDefiniteLdl {
    /// Builds the ordering and symbolic factor for the symmetric pattern
    /// `entries` ((row, column) pairs of an `n` x `n` matrix; either triangle,
    /// duplicates allowed; the diagonal is always included). Returns the
    /// factor and, for each entry, the index into [`Self::values`] where its
    /// value is to be added (entries that coincide share a slot).
    pub fn new(
        n: usize,
        entries: &[(usize, usize)],
        constraints_from: Option<usize>,
    ) -> (Self, Vec<usize>) {
        // Unpermuted upper pattern, sorted and without duplicates, for AMD.
        let upper = |&(r, c): &(usize, usize)| if r <= c { (r, c) } else { (c, r) };
        let diagonal = (0..n).map(|j| (j, j));
        assert!(
            u32::try_from(n).is_ok() && u32::try_from(entries.len() + n).is_ok(),
            "the matrix's indices must fit in 32 bits"
        );
        let (cols_ptr, cols_idx) = compressed_columns(n, diagonal.chain(entries.iter().map(upper)));
        let mut perm = approximate_minimum_degree(n, &cols_ptr, &cols_idx);
        if let Some(first) = constraints_from {
            perm = constraints_after_their_variables(&perm, &cols_ptr, &cols_idx, first);
        }
        let mut inverse = vec![0; n];
        for (new, &old) in perm.iter().enumerate() {
            inverse[old] = new;
        }

        // Permuted upper pattern.
        let permuted = (0..n).flat_map(|j| {
            let (cols_idx, inverse) = (&cols_idx, &inverse);
            cols_idx[cols_ptr[j]..cols_ptr[j + 1]]
                .iter()
                .map(move |&i| upper(&(inverse[i as usize], inverse[j])))
        });
        let (col_ptr, row_idx) = compressed_columns(n, permuted);
        // Freed before the factor's arrays are allocated, which can then reuse them
        // (fresh pages cost a fault each on a cold start).
        drop((cols_ptr, cols_idx));
        let slot = |r: usize, c: usize| -> usize {
            let (a, b) = (inverse[r], inverse[c]);
            let (r, c) = if a <= b { (a, b) } else { (b, a) };
            let rows = &row_idx[col_ptr[c]..col_ptr[c + 1]];
            col_ptr[c]
                + rows
                    .binary_search(&(r as u32))
                    .expect("entry is in the pattern")
        };
        let slots: Vec<usize> = entries.iter().map(|&(r, c)| slot(r, c)).collect();

        // Elimination tree and column counts of L.
        let mut etree = vec![NONE; n];
        let mut counts = vec![0usize; n];
        let mut visited = vec![NONE; n];
        for j in 0..n {
            visited[j] = j;
            for &start in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
                let mut i = start as usize;
                while visited[i] != j {
                    if etree[i] == NONE {
                        etree[i] = j;
                    }
                    counts[i] += 1;
                    visited[i] = j;
                    i = etree[i];
                }
            }
        }
        let mut l_ptr = Vec::with_capacity(n + 1);
        l_ptr.push(0);
        for &c in &counts {
            l_ptr.push(l_ptr.last().copied().unwrap_or(0) + c);
        }
        let l_nnz = l_ptr[n];
        assert!(
            u32::try_from(n.max(l_nnz)).is_ok(),
            "the factor's indices must fit in 32 bits"
        );
        let values = vec![0.0; row_idx.len()];
        let mut ldl = Self {
            n,
            col_ptr,
            row_idx,
            values,
            perm,
            etree,
            l_ptr,
            l_idx: vec![0; l_nnz],
            l_val: vec![0.0; l_nnz],
            d: vec![0.0; n],
            d_inv: vec![0.0; n],
            row_ptr: Vec::with_capacity(n + 1),
            row_cols: Vec::with_capacity(l_nnz),
            row_slots: Vec::with_capacity(l_nnz),
            y: vec![0.0; n],
            permuted: vec![0.0; n],
        };
        ldl.symbolic();
        (ldl, slots)
    }

    /// The values of the permuted upper triangle (see [`Self::new`] for where
    /// each entry goes); the matrix to factor.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    pub fn values_mut(&mut self) -> &mut [f64] {
        &mut self.values
    }

    /// Order of the matrix.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Non-zeros below the diagonal of L.
    pub fn factor_nonzeros(&self) -> usize {
        self.l_ptr[self.n]
    }

    /// Multiply-adds of one numeric factorization: the sum over columns of
    /// L of the squared column counts.
    pub fn factor_flops(&self) -> f64 {
        self.l_ptr
            .windows(2)
            .map(|w| {
                let c = (w[1] - w[0]) as f64;
                c * c
            })
            .sum()
    }

    /// Row patterns of L, found once from the elimination tree: for each row
    /// k, the columns it is eliminated against (in an order that respects the
    /// tree) and where its entry of each goes in L.
    fn symbolic(&mut self) {
        let n = self.n;
        let mut marked = vec![false; n];
        let mut stack = Vec::with_capacity(n);
        let mut pattern = Vec::with_capacity(n);
        let mut next_in_col: Vec<usize> = self.l_ptr[..n].to_vec();
        self.row_ptr.clear();
        self.row_ptr.push(0);
        for k in 0..n {
            pattern.clear();
            for p in self.col_ptr[k]..self.col_ptr[k + 1] {
                let i = self.row_idx[p] as usize;
                if i == k || marked[i] {
                    continue;
                }
                let mut next = i;
                while next != NONE && next < k && !marked[next] {
                    marked[next] = true;
                    stack.push(next);
                    next = self.etree[next];
                }
                while let Some(c) = stack.pop() {
                    pattern.push(c);
                }
            }
            // Reverse of the order the reaches were appended: descendants first.
            for &c in pattern.iter().rev() {
                let slot = next_in_col[c];
                // The column counts bound the slots: the unchecked loops rely on it.
                assert!(
                    slot < self.l_ptr[c + 1],
                    "row pattern exceeds its column count"
                );
                self.l_idx[slot] = k as u32;
                next_in_col[c] = slot + 1;
                self.row_cols.push(c as u32);
                self.row_slots.push(slot as u32);
                marked[c] = false;
            }
            self.row_ptr.push(self.row_cols.len());
        }
    }

    /// Factors the matrix held in [`Self::values`] and returns the number of
    /// positive pivots.
    pub fn factor(&mut self) -> Result<usize, LdlError> {
        let n = self.n;
        let (l_idx, l_val) = (&self.l_idx[..], &mut self.l_val[..]);
        let (y, d_inv) = (&mut self.y[..n], &mut self.d_inv[..n]);
        let mut positive = 0;
        for k in 0..n {
            // Scatter column k of the upper triangle (= row k of the lower);
            // its last entry is the diagonal.
            let (start, end) = (self.col_ptr[k], self.col_ptr[k + 1]);
            let mut d = self.values[end - 1];
            for (&i, &v) in self.row_idx[start..end - 1]
                .iter()
                .zip(&self.values[start..end - 1])
            {
                // SAFETY: row indices are < n (`new`).
                unsafe { *y.get_unchecked_mut(i as usize) = v };
            }
            let (start, end) = (self.row_ptr[k], self.row_ptr[k + 1]);
            for (&c, &slot) in self.row_cols[start..end]
                .iter()
                .zip(&self.row_slots[start..end])
            {
                let (c, slot) = (c as usize, slot as usize);
                // SAFETY: c < k <= n and l_ptr[c] <= slot < l_ptr[c + 1] <= l_nnz
                // (`symbolic`); the rows in l_idx are < n.
                unsafe {
                    let yc = *y.get_unchecked(c);
                    // Column c's entries so far are exactly the rows above k.
                    for p in *self.l_ptr.get_unchecked(c)..slot {
                        let i = *l_idx.get_unchecked(p) as usize;
                        *y.get_unchecked_mut(i) -= *l_val.get_unchecked(p) * yc;
                    }
                    let l = yc * *d_inv.get_unchecked(c);
                    *l_val.get_unchecked_mut(slot) = l;
                    d -= yc * l;
                    *y.get_unchecked_mut(c) = 0.0;
                }
            }
            self.d[k] = d;
            if d == 0.0 || !d.is_finite() {
                // Leave the workspace clean for the next attempt.
                y.iter_mut().for_each(|v| *v = 0.0);
                return Err(LdlError::ZeroPivot);
            }
            if d > 0.0 {
                positive += 1;
            }
            d_inv[k] = 1.0 / d;
        }
        Ok(positive)
    }

    /// y = K x for the matrix whose permuted upper triangle is `values`
    /// (laid out like [`Self::values`]); x and y in the original ordering.
    pub fn multiply(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        let n = self.n;
        assert!(
            values.len() == self.values.len() && x.len() == n && y.len() == n,
            "multiply: values, x and y must match the pattern"
        );
        y.iter_mut().for_each(|v| *v = 0.0);
        for c in 0..n {
            let oc = self.perm[c];
            let (start, end) = (self.col_ptr[c], self.col_ptr[c + 1]);
            let xc = x[oc];
            // Row oc gets nothing from the columns before c (the pattern is upper).
            let mut yc = 0.0;
            for p in start..end - 1 {
                // SAFETY: p < values.len() (asserted equal to the pattern's), row
                // indices are < n and perm is a permutation of 0..n (`new`).
                unsafe {
                    let or = *self
                        .perm
                        .get_unchecked(*self.row_idx.get_unchecked(p) as usize);
                    let v = *values.get_unchecked(p);
                    *y.get_unchecked_mut(or) += v * xc;
                    yc += v * *x.get_unchecked(or);
                }
            }
            y[oc] = yc + values[end - 1] * xc;
        }
    }

    /// Solves K x = b in place (b in the original ordering).
    pub fn solve_in_place(&mut self, b: &mut [f64]) {
        let n = self.n;
        assert_eq!(b.len(), n, "solve_in_place: b must have the matrix's order");
        let x = &mut self.permuted[..n];
        for (new, &old) in self.perm.iter().enumerate() {
            x[new] = b[old];
        }
        let (l_idx, l_val) = (&self.l_idx[..], &self.l_val[..]);
        for j in 0..n {
            let xj = x[j];
            // SAFETY: l_ptr is non-decreasing up to l_nnz and the rows are < n.
            unsafe {
                for p in *self.l_ptr.get_unchecked(j)..*self.l_ptr.get_unchecked(j + 1) {
                    let i = *l_idx.get_unchecked(p) as usize;
                    *x.get_unchecked_mut(i) -= *l_val.get_unchecked(p) * xj;
                }
            }
        }
        for (xj, d) in x.iter_mut().zip(&self.d_inv) {
            *xj *= d;
        }
        for j in (0..n).rev() {
            let mut s = 0.0;
            // SAFETY: as above.
            unsafe {
                for p in *self.l_ptr.get_unchecked(j)..*self.l_ptr.get_unchecked(j + 1) {
                    s += *l_val.get_unchecked(p)
                        * *x.get_unchecked(*l_idx.get_unchecked(p) as usize);
                }
            }
            x[j] -= s;
        }
        for (new, &old) in self.perm.iter().enumerate() {
            b[old] = x[new];
        }
    }
}

/// Moves every constraint row (index >= `first`) to just after the last of
/// its variables in `perm`, so that its pivot is formed from their Schur
/// complement rather than from the tiny regularization alone (which would
/// swamp the Hessian block of its variables by 1 / delta_c).
fn constraints_after_their_variables(
    perm: &[usize],
    col_ptr: &[usize],
    row_idx: &[u32],
    first: usize,
) -> Vec<usize> {
    let n = perm.len();
    let mut position = vec![0usize; n];
    for (p, &old) in perm.iter().enumerate() {
        position[old] = p;
    }
    let column = |j: usize| &row_idx[col_ptr[j]..col_ptr[j + 1]];
    // Dense variables (the final time of a free-time problem touches every
    // row) are left out: waiting for them would gather all rows in one block.
    let mut degree = vec![0usize; n];
    for j in 0..n {
        for &i in column(j) {
            let i = i as usize;
            if i != j {
                degree[i] += 1;
                degree[j] += 1;
            }
        }
    }
    let dense = 32.max((4.0 * (n as f64).sqrt()) as usize);
    let mut key: Vec<(usize, usize, usize)> =
        (0..n).map(|i| (position[i], 0, position[i])).collect();
    // Last variable of each constraint row; the upper pattern holds a row's
    // variables (smaller indices) in its own column.
    for (j, k) in key.iter_mut().enumerate().skip(first) {
        let last = column(j)
            .iter()
            .map(|&i| i as usize)
            .filter(|&i| i < first && degree[i] <= dense)
            .map(|i| position[i])
            .max();
        if let Some(last) = last {
            *k = (last, 1, position[j]);
        }
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&i| key[i]);
    order
}

/// Compresses (row, column) pairs of an `n` x `n` pattern by column: rows
/// sorted within each column, duplicates removed.
fn compressed_columns(
    n: usize,
    pairs: impl Iterator<Item = (usize, usize)> + Clone,
) -> (Vec<usize>, Vec<u32>) {
    let mut col_ptr = vec![0usize; n + 1];
    for (_, c) in pairs.clone() {
        col_ptr[c + 1] += 1;
    }
    for j in 0..n {
        col_ptr[j + 1] += col_ptr[j];
    }
    let mut next = col_ptr.clone();
    let mut row_idx = vec![0u32; col_ptr[n]];
    for (r, c) in pairs {
        row_idx[next[c]] = r as u32;
        next[c] += 1;
    }
    // Sort each column and squeeze out its duplicates, in place.
    let mut kept = 0;
    let mut start = 0;
    for j in 0..n {
        let end = col_ptr[j + 1];
        row_idx[start..end].sort_unstable();
        col_ptr[j] = kept;
        let mut last = None;
        for p in start..end {
            let r = row_idx[p];
            if last != Some(r) {
                row_idx[kept] = r;
                kept += 1;
                last = Some(r);
            }
        }
        start = end;
    }
    col_ptr[n] = kept;
    row_idx.truncate(kept);
    (col_ptr, row_idx)
}

/// faer's approximate minimum degree ordering of an upper pattern compressed
/// by column (rows sorted); `perm[new] = old`. Falls back to the natural order if
/// faer fails (it only can on allocation failure).
fn approximate_minimum_degree(n: usize, col_ptr: &[usize], row_idx: &[u32]) -> Vec<usize> {
    let col_ptr: Vec<u32> = col_ptr.iter().map(|&p| p as u32).collect();
    let pattern = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, row_idx);
    let mut perm = vec![0u32; n];
    let mut perm_inv = vec![0u32; n];
    let mut buffer = MemBuffer::new(amd::order_scratch::<u32>(n, row_idx.len()));
    match amd::order(
        &mut perm,
        &mut perm_inv,
        pattern,
        amd::Control::default(),
        MemStack::new(&mut buffer),
    ) {
        Ok(_) => perm.iter().map(|&p| p as usize).collect(),
        Err(_) => (0..n).collect(),
    }
}
