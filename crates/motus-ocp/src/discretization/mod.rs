//! Parameterizations of the joint profiles q(t) (eqs. 23-39 of Wang et al. 2005).
//!
//! Time is normalized, t = s T with s in [0, 1], so that every discretization gives
//! q(s), q'(s) = dq/ds and q''(s) as *linear* combinations of its state variables with
//! constant coefficients; the physical derivatives are qd = q'/T and qdd = q''/T^2.
//! State variables are stored node-major: variable (node m, joint j) at m * n + j.
//!
//! * Central differences (eqs. 28-29): q at nodes 0..N plus one ghost node at each end,
//!   q_{-1} and q_{N+1}; velocities and accelerations at the nodes by central
//!   differences. The ghost nodes make the end velocities expressible (the end
//!   conditions on qd become constraints on q_{+-1}). Trapezoid quadrature.
//! * Piecewise cubic Hermite (eqs. 30-32): q and the scaled velocity v = dq/ds at the
//!   nodes. Evaluation points are the nodes and the interval centres; at a node the
//!   acceleration is the one of the interval to its right (eq. 32; the left one at s = 1),
//!   and continuity of acceleration at the interior nodes is imposed as linear
//!   equalities, so that the equations of motion hold on a C2 curve. Simpson quadrature.
//! * Cubic B-spline (eqs. 33-36): K control points per joint on a clamped uniform knot
//!   vector, so q(0) = P_0 and q(1) = P_{K-1}; evaluation on N+1 uniform points.
//!   Trapezoid quadrature.
//! * Chebyshev pseudospectral (eqs. 37-39): q at the N+1 Chebyshev-Gauss-Lobatto
//!   points; derivatives by the barycentric differentiation matrix; Clenshaw-Curtis
//!   quadrature.

use std::f64::consts::PI;

/// Which discretization.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum DiscretizationKind {
    #[serde(rename = "cd")]
    #[cfg_attr(feature = "clap", value(name = "cd"))]
    CentralDifference,
    Hermite,
    #[serde(rename = "bspline")]
    #[cfg_attr(feature = "clap", value(name = "bspline"))]
    BSpline,
    Chebyshev,
}

impl DiscretizationKind {
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::CentralDifference => "cd",
            Self::Hermite => "hermite",
            Self::BSpline => "bspline",
            Self::Chebyshev => "chebyshev",
        }
    }
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "cd" => Some(Self::CentralDifference),
            "hermite" => Some(Self::Hermite),
            "bspline" => Some(Self::BSpline),
            "chebyshev" => Some(Self::Chebyshev),
            _ => None,
        }
    }
    pub const ALL: [Self; 4] = [
        Self::CentralDifference,
        Self::Hermite,
        Self::BSpline,
        Self::Chebyshev,
    ];
}

/// A linear combination `sum c_m x[var_m]` of state variables of one joint.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LinearForm {
    /// (state variable index, coefficient)
    pub terms: Vec<(usize, f64)>,
}

impl LinearForm {
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.terms.iter().map(|&(i, c)| c * x[i]).sum()
    }
    /// The variable this form reduces to, if it is exactly one variable with coefficient 1.
    pub fn single_variable(&self) -> Option<usize> {
        match self.terms.as_slice() {
            [(i, c)] if *c == 1.0 => Some(*i),
            _ => None,
        }
    }
    fn sub(&self, o: &LinearForm) -> LinearForm {
        let mut terms = self.terms.clone();
        for &(i, c) in &o.terms {
            match terms.iter_mut().find(|t| t.0 == i) {
                Some(t) => t.1 -= c,
                None => terms.push((i, -c)),
            }
        }
        terms.retain(|t| t.1 != 0.0);
        LinearForm { terms }
    }
}

/// A joint profile: `profile(s, q, dq)` writes q(s) and dq/ds for every joint.
pub type ProfileFn<'a> = dyn Fn(f64, &mut [f64], &mut [f64]) + 'a;

/// q, q', q'' of every joint at one normalized time.
#[derive(Debug, Clone, PartialEq)]
pub struct PointForms {
    pub s: f64,
    pub q: Vec<LinearForm>,
    pub dq: Vec<LinearForm>,
    pub ddq: Vec<LinearForm>,
}

impl PointForms {
    /// The state variables the forms use, sorted.
    pub fn variables(&self) -> Vec<usize> {
        let mut v: Vec<usize> = self
            .q
            .iter()
            .chain(&self.dq)
            .chain(&self.ddq)
            .flat_map(|f| f.terms.iter().map(|t| t.0))
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }
}

/// A discretization for one model size: its variables, evaluation points and
/// quadrature weights.
#[derive(Debug, Clone)]
pub struct Discretization {
    pub kind: DiscretizationKind,
    pub dof: usize,
    pub intervals: usize,
    /// B-spline control points per joint (0 otherwise).
    pub control_points: usize,
    /// Number of state variables (all joints).
    pub state_variables: usize,
    /// Points where the equations of motion and the point-wise constraints are imposed.
    pub points: Vec<PointForms>,
    /// Quadrature weight (in s) of each evaluation point: integral of h over [0, 1].
    pub weights: Vec<f64>,
    /// Forms at s = 0 and s = 1 for the boundary conditions.
    pub start: PointForms,
    pub end: PointForms,
    /// Linear equalities the state variables must satisfy (Hermite acceleration continuity).
    pub equalities: Vec<LinearForm>,
    /// Normalized time of each node whose value is a state variable (for guesses).
    pub node_times: Vec<f64>,
}

/// Why a discretization cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DiscretizationError {
    #[error("`intervals` must be at least {min} for the {kind} discretization, got {got}")]
    TooFewIntervals {
        kind: &'static str,
        min: usize,
        got: usize,
    },
    #[error("`control_points` must be at least 4 (a cubic B-spline needs 4) and at most intervals + 3 = {max}, got {got}")]
    BadControlPoints { got: usize, max: usize },
}

impl Discretization {
    pub fn new(
        kind: DiscretizationKind,
        dof: usize,
        intervals: usize,
        control_points: usize,
    ) -> Result<Self, DiscretizationError> {
        let min = Self::min_intervals(kind);
        if intervals < min {
            return Err(DiscretizationError::TooFewIntervals {
                kind: kind.as_str(),
                min,
                got: intervals,
            });
        }
        Ok(match kind {
            DiscretizationKind::CentralDifference => central_difference(dof, intervals),
            DiscretizationKind::Hermite => hermite(dof, intervals),
            DiscretizationKind::BSpline => {
                if control_points < 4 || control_points > intervals + 3 {
                    return Err(DiscretizationError::BadControlPoints {
                        got: control_points,
                        max: intervals + 3,
                    });
                }
                bspline(dof, intervals, control_points)
            }
            DiscretizationKind::Chebyshev => chebyshev(dof, intervals),
        })
    }

    /// The fewest intervals a scheme works on.
    pub fn min_intervals(kind: DiscretizationKind) -> usize {
        match kind {
            DiscretizationKind::CentralDifference => 2,
            DiscretizationKind::Hermite => 1,
            DiscretizationKind::BSpline => 1,
            DiscretizationKind::Chebyshev => 3,
        }
    }

    /// Number of state-variable nodes per joint.
    pub fn nodes(&self) -> usize {
        self.state_variables / self.dof
    }

    /// q, q', q'' (per joint) at normalized time s, for reconstructing the trajectory.
    pub fn sample(&self, x: &[f64], s: f64, q: &mut [f64], dq: &mut [f64], ddq: &mut [f64]) {
        let n = self.dof;
        let s = s.clamp(0.0, 1.0);
        match self.kind {
            DiscretizationKind::CentralDifference => {
                // Linear interpolation of the node values of q, q', q''.
                let h = 1.0 / self.intervals as f64;
                let i = ((s / h).floor() as usize).min(self.intervals - 1);
                let u = (s - i as f64 * h) / h;
                for j in 0..n {
                    let (a, b) = (&self.points[i], &self.points[i + 1]);
                    q[j] = (1.0 - u) * a.q[j].eval(x) + u * b.q[j].eval(x);
                    dq[j] = (1.0 - u) * a.dq[j].eval(x) + u * b.dq[j].eval(x);
                    ddq[j] = (1.0 - u) * a.ddq[j].eval(x) + u * b.ddq[j].eval(x);
                }
            }
            _ => {
                let p = self.forms_at(s);
                for j in 0..n {
                    q[j] = p.q[j].eval(x);
                    dq[j] = p.dq[j].eval(x);
                    ddq[j] = p.ddq[j].eval(x);
                }
            }
        }
    }

    /// q, q', q'' (per joint) at s on the discretization's smooth curve: for central
    /// differences the C1 cubic Hermite of the node values and central slopes (the
    /// linear interpolation of [`Self::sample`] has kinks that a finer mesh's second
    /// differences would turn into spikes, and it hides what the motion does between
    /// the nodes); the other discretizations' curves are smooth already.
    pub fn smooth_sample(&self, x: &[f64], s: f64, q: &mut [f64], dq: &mut [f64], ddq: &mut [f64]) {
        if self.kind != DiscretizationKind::CentralDifference {
            return self.sample(x, s, q, dq, ddq);
        }
        // The evaluation points of central differences are its nodes.
        let h = 1.0 / self.intervals as f64;
        let s = s.clamp(0.0, 1.0);
        let i = ((s / h).floor() as usize).min(self.intervals - 1);
        let u = (s - i as f64 * h) / h;
        let [c, dc] = hermite_basis(u);
        let ddc = hermite_basis_second(u);
        let (a, b) = (&self.points[i], &self.points[i + 1]);
        for j in 0..self.dof {
            let (qa, qb) = (a.q[j].eval(x), b.q[j].eval(x));
            let (va, vb) = (a.dq[j].eval(x), b.dq[j].eval(x));
            q[j] = c[0] * qa + c[1] * h * va + c[2] * qb + c[3] * h * vb;
            dq[j] = (dc[0] * qa + dc[2] * qb) / h + dc[1] * va + dc[3] * vb;
            ddq[j] = (ddc[0] * qa + ddc[2] * qb) / (h * h) + (ddc[1] * va + ddc[3] * vb) / h;
        }
    }

    /// The form of q_j at any s: [`Self::forms_at`]'s, except that between two nodes of
    /// central differences (which define q at nodes only) it interpolates them linearly.
    pub fn position_form_at(&self, joint: usize, s: f64) -> LinearForm {
        if self.kind != DiscretizationKind::CentralDifference {
            return self.forms_at(s).q[joint].clone();
        }
        let x = (s * self.intervals as f64).clamp(0.0, self.intervals as f64);
        let i = (x.floor() as usize).min(self.intervals);
        let u = x - i as f64;
        if u < 1e-12 || i == self.intervals {
            return self.points[i].q[joint].clone();
        }
        let (a, b) = (&self.points[i].q[joint], &self.points[i + 1].q[joint]);
        let mut terms: Vec<(usize, f64)> = Vec::new();
        let scaled =
            |f: &LinearForm, c: f64| f.terms.iter().map(|&(v, k)| (v, k * c)).collect::<Vec<_>>();
        for (v, k) in scaled(a, 1.0 - u).into_iter().chain(scaled(b, u)) {
            match terms.iter_mut().find(|t| t.0 == v) {
                Some(t) => t.1 += k,
                None => terms.push((v, k)),
            }
        }
        LinearForm { terms }
    }

    /// Forms at any s (Hermite, B-spline, Chebyshev; CD only at nodes).
    pub fn forms_at(&self, s: f64) -> PointForms {
        let n = self.dof;
        match self.kind {
            DiscretizationKind::CentralDifference => {
                let i = ((s * self.intervals as f64).round() as usize).min(self.intervals);
                self.points[i].clone()
            }
            DiscretizationKind::Hermite => {
                let nint = self.intervals;
                let i = ((s * nint as f64).floor() as usize).min(nint - 1);
                let u = s * nint as f64 - i as f64;
                hermite_forms(n, nint, i, u, s)
            }
            DiscretizationKind::BSpline => bspline_forms(n, self.control_points, s),
            DiscretizationKind::Chebyshev => chebyshev_forms(n, self.intervals, s),
        }
    }

    /// State variables reproducing a given profile: `profile(s, q, dq)` fills q(s) and
    /// dq/ds (per joint). Exact for linear profiles.
    pub fn fit(&self, profile: &ProfileFn) -> Vec<f64> {
        let n = self.dof;
        let mut x = vec![0.0; self.state_variables];
        let mut q = vec![0.0; n];
        let mut dq = vec![0.0; n];
        match self.kind {
            DiscretizationKind::CentralDifference => {
                let h = 1.0 / self.intervals as f64;
                for m in 0..self.intervals + 3 {
                    let s = (m as f64 - 1.0) * h;
                    profile(s.clamp(0.0, 1.0), &mut q, &mut dq);
                    let ext = s - s.clamp(0.0, 1.0);
                    for j in 0..n {
                        x[m * n + j] = q[j] + ext * dq[j];
                    }
                }
            }
            DiscretizationKind::Hermite => {
                for (m, &s) in self.node_times.iter().enumerate() {
                    profile(s, &mut q, &mut dq);
                    for j in 0..n {
                        x[2 * m * n + j] = q[j];
                        x[(2 * m + 1) * n + j] = dq[j];
                    }
                }
            }
            DiscretizationKind::BSpline | DiscretizationKind::Chebyshev => {
                for (m, &s) in self.node_times.iter().enumerate() {
                    profile(s, &mut q, &mut dq);
                    x[m * n..(m + 1) * n].copy_from_slice(&q);
                }
            }
        }
        x
    }
}

fn form(terms: Vec<(usize, f64)>) -> LinearForm {
    LinearForm {
        terms: terms.into_iter().filter(|t| t.1 != 0.0).collect(),
    }
}

/// The paper's central-difference forms at node i (0..=N): node i is state node i + 1,
/// the ghosts are state nodes 0 and N + 2.
fn central_node_forms(n: usize, nint: usize, i: usize) -> PointForms {
    let h = 1.0 / nint as f64;
    let var = |m: usize, j: usize| m * n + j;
    let m = i + 1;
    PointForms {
        s: i as f64 * h,
        q: (0..n).map(|j| form(vec![(var(m, j), 1.0)])).collect(),
        dq: (0..n)
            .map(|j| form(vec![(var(m + 1, j), 0.5 / h), (var(m - 1, j), -0.5 / h)]))
            .collect(),
        ddq: (0..n)
            .map(|j| {
                form(vec![
                    (var(m + 1, j), 1.0 / (h * h)),
                    (var(m, j), -2.0 / (h * h)),
                    (var(m - 1, j), 1.0 / (h * h)),
                ])
            })
            .collect(),
    }
}

fn central_difference(n: usize, nint: usize) -> Discretization {
    let h = 1.0 / nint as f64;
    let points: Vec<PointForms> = (0..=nint).map(|i| central_node_forms(n, nint, i)).collect();
    let weights = (0..=nint)
        .map(|i| if i == 0 || i == nint { 0.5 * h } else { h })
        .collect();
    let node_times = (0..nint + 3).map(|m| (m as f64 - 1.0) * h).collect();
    Discretization {
        kind: DiscretizationKind::CentralDifference,
        dof: n,
        intervals: nint,
        control_points: 0,
        state_variables: n * (nint + 3),
        start: points[0].clone(),
        end: points[nint].clone(),
        points,
        weights,
        equalities: vec![],
        node_times,
    }
}

/// The cubic Hermite basis at u in [0, 1] and its derivatives: the weights of
/// (q_0, h v_0, q_1, h v_1) in q(u), and in dq/du.
pub fn hermite_basis(u: f64) -> [[f64; 4]; 2] {
    let (u2, u3) = (u * u, u * u * u);
    [
        [
            2.0 * u3 - 3.0 * u2 + 1.0,
            u3 - 2.0 * u2 + u,
            -2.0 * u3 + 3.0 * u2,
            u3 - u2,
        ],
        [
            6.0 * u2 - 6.0 * u,
            3.0 * u2 - 4.0 * u + 1.0,
            -6.0 * u2 + 6.0 * u,
            3.0 * u2 - 2.0 * u,
        ],
    ]
}

/// The second derivatives of [`hermite_basis`] in u.
pub fn hermite_basis_second(u: f64) -> [f64; 4] {
    [
        12.0 * u - 6.0,
        6.0 * u - 4.0,
        -12.0 * u + 6.0,
        6.0 * u - 2.0,
    ]
}

/// Cubic Hermite forms on interval i at local parameter u.
fn hermite_forms(n: usize, nint: usize, i: usize, u: f64, s: f64) -> PointForms {
    let h = 1.0 / nint as f64;
    let qv = |m: usize, j: usize| 2 * m * n + j;
    let vv = |m: usize, j: usize| (2 * m + 1) * n + j;
    let [b, db] = hermite_basis(u);
    let ddb = hermite_basis_second(u);
    // `vscale` = h * `scale`, given separately so that the velocity coefficient of dq at
    // a node is exactly 1 (then an end-velocity condition is recognized as a bound).
    let make = |c: [f64; 4], scale: f64, vscale: f64, j: usize| {
        form(vec![
            (qv(i, j), c[0] * scale),
            (vv(i, j), c[1] * vscale),
            (qv(i + 1, j), c[2] * scale),
            (vv(i + 1, j), c[3] * vscale),
        ])
    };
    PointForms {
        s,
        q: (0..n).map(|j| make(b, 1.0, h, j)).collect(),
        dq: (0..n).map(|j| make(db, 1.0 / h, 1.0, j)).collect(),
        ddq: (0..n)
            .map(|j| make(ddb, 1.0 / (h * h), 1.0 / h, j))
            .collect(),
    }
}

fn hermite(n: usize, nint: usize) -> Discretization {
    let h = 1.0 / nint as f64;
    let mut points = Vec::with_capacity(2 * nint + 1);
    let mut weights = Vec::with_capacity(2 * nint + 1);
    for i in 0..nint {
        let s = i as f64 * h;
        points.push(hermite_forms(n, nint, i, 0.0, s));
        weights.push(if i == 0 { h / 6.0 } else { h / 3.0 });
        points.push(hermite_forms(n, nint, i, 0.5, s + 0.5 * h));
        weights.push(4.0 * h / 6.0);
    }
    points.push(hermite_forms(n, nint, nint - 1, 1.0, 1.0));
    weights.push(h / 6.0);
    let mut equalities = Vec::new();
    for i in 1..nint {
        let left = hermite_forms(n, nint, i - 1, 1.0, i as f64 * h);
        let right = hermite_forms(n, nint, i, 0.0, i as f64 * h);
        for j in 0..n {
            equalities.push(left.ddq[j].sub(&right.ddq[j]));
        }
    }
    Discretization {
        kind: DiscretizationKind::Hermite,
        dof: n,
        intervals: nint,
        control_points: 0,
        state_variables: 2 * n * (nint + 1),
        start: points[0].clone(),
        end: points[2 * nint].clone(),
        points,
        weights,
        equalities,
        node_times: (0..=nint).map(|i| i as f64 * h).collect(),
    }
}

/// Clamped uniform cubic knot vector for k control points on [0, 1].
fn bspline_knots(k: usize) -> Vec<f64> {
    let spans = k - 3;
    let mut t = vec![0.0; 4];
    t.extend((1..spans).map(|i| i as f64 / spans as f64));
    t.extend([1.0; 4]);
    t
}

/// Values and first two derivatives of the k cubic basis functions at s (Cox-de Boor).
fn bspline_basis(k: usize, s: f64) -> [Vec<f64>; 3] {
    let t = bspline_knots(k);
    let p = 3;
    let s = s.clamp(0.0, 1.0);
    // Knot span index `span` with t[span] <= s < t[span + 1] (last span at s = 1).
    let mut span = p;
    while span < k - 1 && s >= t[span + 1] {
        span += 1;
    }
    // Basis functions of degree d over the span, by the triangular recurrence; then
    // derivatives via the standard formula on lower-degree functions.
    let basis_of_degree = |d: usize| -> Vec<f64> {
        let mut nb = vec![0.0; d + 1];
        nb[0] = 1.0;
        let mut left = vec![0.0; d + 1];
        let mut right = vec![0.0; d + 1];
        for jj in 1..=d {
            left[jj] = s - t[span + 1 - jj];
            right[jj] = t[span + jj] - s;
            let mut saved = 0.0;
            for r in 0..jj {
                let denom = right[r + 1] + left[jj - r];
                let temp = if denom != 0.0 { nb[r] / denom } else { 0.0 };
                nb[r] = saved + right[r + 1] * temp;
                saved = left[jj - r] * temp;
            }
            nb[jj] = saved;
        }
        nb
    };
    // Derivative of a B-spline curve: coefficients of the degree-(p-1) basis.
    let mut out = [vec![0.0; k], vec![0.0; k], vec![0.0; k]];
    let n3 = basis_of_degree(3);
    for (r, v) in n3.iter().enumerate() {
        out[0][span - 3 + r] = *v;
    }
    // First derivative: N'_{i,3} = 3 (N_{i,2}/(t_{i+3}-t_i) - N_{i+1,2}/(t_{i+4}-t_{i+1})).
    let n2 = basis_of_degree(2); // N_{span-2..=span, 2}
    let n1 = basis_of_degree(1); // N_{span-1..=span, 1}
    let n2_at = |i: isize| -> f64 {
        let r = i - (span as isize - 2);
        if (0..3).contains(&r) {
            n2[r as usize]
        } else {
            0.0
        }
    };
    let n1_at = |i: isize| -> f64 {
        let r = i - (span as isize - 1);
        if (0..2).contains(&r) {
            n1[r as usize]
        } else {
            0.0
        }
    };
    let ratio = |num: f64, a: usize, b: usize| {
        let d = t[b] - t[a];
        if d != 0.0 {
            num / d
        } else {
            0.0
        }
    };
    for i in 0..k {
        let ii = i as isize;
        out[1][i] = 3.0 * (ratio(n2_at(ii), i, i + 3) - ratio(n2_at(ii + 1), i + 1, i + 4));
        // N''_{i,3} = 3 (N'_{i,2}/(t_{i+3}-t_i) - N'_{i+1,2}/(t_{i+4}-t_{i+1})),
        // N'_{i,2} = 2 (N_{i,1}/(t_{i+2}-t_i) - N_{i+1,1}/(t_{i+3}-t_{i+1})).
        let d2 = |m: usize| {
            2.0 * (ratio(n1_at(m as isize), m, m + 2) - ratio(n1_at(m as isize + 1), m + 1, m + 3))
        };
        out[2][i] = 3.0 * (ratio(d2(i), i, i + 3) - ratio(d2(i + 1), i + 1, i + 4));
    }
    out
}

fn bspline_forms(n: usize, k: usize, s: f64) -> PointForms {
    let [b, db, ddb] = bspline_basis(k, s);
    let make = |c: &Vec<f64>, j: usize| form((0..k).map(|m| (m * n + j, c[m])).collect());
    PointForms {
        s,
        q: (0..n).map(|j| make(&b, j)).collect(),
        dq: (0..n).map(|j| make(&db, j)).collect(),
        ddq: (0..n).map(|j| make(&ddb, j)).collect(),
    }
}

fn bspline(n: usize, nint: usize, k: usize) -> Discretization {
    let h = 1.0 / nint as f64;
    let points: Vec<PointForms> = (0..=nint)
        .map(|i| bspline_forms(n, k, i as f64 * h))
        .collect();
    let weights = (0..=nint)
        .map(|i| if i == 0 || i == nint { 0.5 * h } else { h })
        .collect();
    let t = bspline_knots(k);
    // Greville abscissae: control points there reproduce linear profiles exactly.
    let node_times = (0..k)
        .map(|i| (t[i + 1] + t[i + 2] + t[i + 3]) / 3.0)
        .collect();
    Discretization {
        kind: DiscretizationKind::BSpline,
        dof: n,
        intervals: nint,
        control_points: k,
        state_variables: n * k,
        start: bspline_forms(n, k, 0.0),
        end: bspline_forms(n, k, 1.0),
        points,
        weights,
        equalities: vec![],
        node_times,
    }
}

/// Chebyshev-Gauss-Lobatto points mapped to [0, 1], ascending.
pub fn cgl_points(nint: usize) -> Vec<f64> {
    (0..=nint)
        .map(|k| 0.5 * (1.0 - (PI * k as f64 / nint as f64).cos()))
        .collect()
}

fn barycentric_weights(nint: usize) -> Vec<f64> {
    (0..=nint)
        .map(|k| {
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            if k == 0 || k == nint {
                0.5 * sign
            } else {
                sign
            }
        })
        .collect()
}

/// Differentiation matrix d/ds on the CGL points (row-major).
fn differentiation_matrix(nint: usize) -> Vec<f64> {
    let s = cgl_points(nint);
    let w = barycentric_weights(nint);
    let m = nint + 1;
    let mut d = vec![0.0; m * m];
    for i in 0..m {
        let mut diag = 0.0;
        for j in 0..m {
            if i != j {
                let v = (w[j] / w[i]) / (s[i] - s[j]);
                d[i * m + j] = v;
                diag -= v;
            }
        }
        d[i * m + i] = diag;
    }
    d
}

/// Lagrange basis values on the CGL points at s (barycentric formula).
fn lagrange_basis(nint: usize, s: f64) -> Vec<f64> {
    let nodes = cgl_points(nint);
    let w = barycentric_weights(nint);
    if let Some(k) = nodes.iter().position(|&x| (x - s).abs() < 1e-14) {
        let mut l = vec![0.0; nint + 1];
        l[k] = 1.0;
        return l;
    }
    let terms: Vec<f64> = nodes.iter().zip(&w).map(|(x, wk)| wk / (s - x)).collect();
    let sum: f64 = terms.iter().sum();
    terms.iter().map(|t| t / sum).collect()
}

fn chebyshev_forms(n: usize, nint: usize, s: f64) -> PointForms {
    let m = nint + 1;
    let d = differentiation_matrix(nint);
    let l = lagrange_basis(nint, s);
    // Row vectors: l^T, l^T D, l^T D^2.
    let mut ld = vec![0.0; m];
    for i in 0..m {
        for k in 0..m {
            ld[k] += l[i] * d[i * m + k];
        }
    }
    let mut ldd = vec![0.0; m];
    for i in 0..m {
        for k in 0..m {
            ldd[k] += ld[i] * d[i * m + k];
        }
    }
    let make = |c: &Vec<f64>, j: usize| form((0..m).map(|k| (k * n + j, c[k])).collect());
    PointForms {
        s,
        q: (0..n).map(|j| make(&l, j)).collect(),
        dq: (0..n).map(|j| make(&ld, j)).collect(),
        ddq: (0..n).map(|j| make(&ldd, j)).collect(),
    }
}

/// Clenshaw-Curtis weights on the CGL points of [0, 1].
fn clenshaw_curtis(nint: usize) -> Vec<f64> {
    let nn = nint as f64;
    (0..=nint)
        .map(|k| {
            let ck = if k == 0 || k == nint { 1.0 } else { 2.0 };
            let mut sum = 0.0;
            for j in 1..=nint / 2 {
                let bj = if 2 * j == nint { 1.0 } else { 2.0 };
                sum +=
                    bj / (4.0 * (j * j) as f64 - 1.0) * (2.0 * j as f64 * k as f64 * PI / nn).cos();
            }
            0.5 * ck / nn * (1.0 - sum)
        })
        .collect()
}

fn chebyshev(n: usize, nint: usize) -> Discretization {
    let nodes = cgl_points(nint);
    let points: Vec<PointForms> = nodes.iter().map(|&s| chebyshev_forms(n, nint, s)).collect();
    Discretization {
        kind: DiscretizationKind::Chebyshev,
        dof: n,
        intervals: nint,
        control_points: 0,
        state_variables: n * (nint + 1),
        start: points[0].clone(),
        end: points[nint].clone(),
        points,
        weights: clenshaw_curtis(nint),
        equalities: vec![],
        node_times: nodes,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// q(s) = s^3 - 2 s^2 + 0.5 s + 1 on one joint, fitted exactly where the scheme can.
    fn cubic(s: f64) -> (f64, f64, f64) {
        (
            s * s * s - 2.0 * s * s + 0.5 * s + 1.0,
            3.0 * s * s - 4.0 * s + 0.5,
            6.0 * s - 4.0,
        )
    }

    fn check_cubic_exact(kind: DiscretizationKind, nint: usize, k: usize) {
        let d = Discretization::new(kind, 1, nint, k).unwrap();
        // Least squares is not needed: set variables by solving through node values.
        let x = match kind {
            DiscretizationKind::Hermite => d.fit(&|s, q, dq| {
                let (a, b, _) = cubic(s);
                q[0] = a;
                dq[0] = b;
            }),
            DiscretizationKind::Chebyshev => d.fit(&|s, q, _| q[0] = cubic(s).0),
            _ => unreachable!(),
        };
        for p in &d.points {
            let (a, b, c) = cubic(p.s);
            assert!((p.q[0].eval(&x) - a).abs() < 1e-10, "{kind:?} q at {}", p.s);
            assert!(
                (p.dq[0].eval(&x) - b).abs() < 1e-9,
                "{kind:?} dq at {}",
                p.s
            );
            assert!(
                (p.ddq[0].eval(&x) - c).abs() < 1e-7,
                "{kind:?} ddq at {}",
                p.s
            );
        }
        for e in &d.equalities {
            assert!(e.eval(&x).abs() < 1e-9);
        }
    }

    #[test]
    fn hermite_and_chebyshev_are_exact_for_cubics() {
        check_cubic_exact(DiscretizationKind::Hermite, 5, 0);
        check_cubic_exact(DiscretizationKind::Chebyshev, 6, 0);
    }

    #[test]
    fn central_differences_are_exact_for_quadratics() {
        let d = Discretization::new(DiscretizationKind::CentralDifference, 2, 10, 0).unwrap();
        let x = d.fit(&|s, q, dq| {
            q[0] = 2.0 * s * s - s;
            dq[0] = 4.0 * s - 1.0;
            q[1] = 3.0 - s;
            dq[1] = -1.0;
        });
        for p in &d.points {
            // Ghost nodes are linear extrapolations, so the quadratic is exact inside.
            if p.s > 0.0 && p.s < 1.0 {
                assert!((p.dq[0].eval(&x) - (4.0 * p.s - 1.0)).abs() < 1e-12);
                assert!((p.ddq[0].eval(&x) - 4.0).abs() < 1e-9);
            }
            assert!((p.q[1].eval(&x) - (3.0 - p.s)).abs() < 1e-12);
            assert!((p.dq[1].eval(&x) + 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn bspline_basis_is_a_partition_of_unity_with_consistent_derivatives() {
        for k in [4, 5, 9, 20] {
            for i in 0..=50 {
                let s = i as f64 / 50.0;
                let [b, db, ddb] = bspline_basis(k, s);
                assert!((b.iter().sum::<f64>() - 1.0).abs() < 1e-12);
                assert!(db.iter().sum::<f64>().abs() < 1e-9);
                assert!(ddb.iter().sum::<f64>().abs() < 1e-7);
                // Derivatives against central differences inside the domain.
                if s > 0.01 && s < 0.99 {
                    let e = 1e-6;
                    let [bp, dbp, _] = bspline_basis(k, s + e);
                    let [bm, dbm, _] = bspline_basis(k, s - e);
                    for m in 0..k {
                        assert!(
                            ((bp[m] - bm[m]) / (2.0 * e) - db[m]).abs() < 1e-5,
                            "k={k} s={s} m={m}"
                        );
                        assert!(
                            ((dbp[m] - dbm[m]) / (2.0 * e) - ddb[m]).abs()
                                < 1e-3 * (1.0 + ddb[m].abs()),
                            "k={k} s={s} m={m}"
                        );
                    }
                }
            }
            let [b0, _, _] = bspline_basis(k, 0.0);
            let [b1, _, _] = bspline_basis(k, 1.0);
            assert_eq!(b0[0], 1.0);
            assert_eq!(b1[k - 1], 1.0);
        }
    }

    #[test]
    fn bspline_reproduces_linear_profiles_from_greville_points() {
        let d = Discretization::new(DiscretizationKind::BSpline, 1, 20, 9).unwrap();
        let x = d.fit(&|s, q, dq| {
            q[0] = 1.0 - 3.0 * s;
            dq[0] = -3.0;
        });
        for p in &d.points {
            assert!((p.q[0].eval(&x) - (1.0 - 3.0 * p.s)).abs() < 1e-12);
            assert!((p.dq[0].eval(&x) + 3.0).abs() < 1e-10);
        }
    }

    #[test]
    fn quadratures_integrate_polynomials() {
        // integral of s^2 over [0,1] = 1/3: exact for Simpson and Clenshaw-Curtis.
        for (kind, nint, tol) in [
            (DiscretizationKind::Hermite, 4, 1e-14),
            (DiscretizationKind::Chebyshev, 8, 1e-14),
            (DiscretizationKind::CentralDifference, 1000, 1e-6),
        ] {
            let d = Discretization::new(kind, 1, nint, 0).unwrap();
            let i: f64 = d
                .points
                .iter()
                .zip(&d.weights)
                .map(|(p, w)| w * p.s * p.s)
                .sum();
            assert!((i - 1.0 / 3.0).abs() < tol, "{kind:?}: {i}");
        }
    }

    #[test]
    fn too_small_meshes_are_rejected() {
        assert!(Discretization::new(DiscretizationKind::Chebyshev, 2, 2, 0).is_err());
        assert!(Discretization::new(DiscretizationKind::BSpline, 2, 10, 3).is_err());
        assert!(Discretization::new(DiscretizationKind::BSpline, 2, 10, 14).is_err());
    }
}

#[cfg(test)]
mod hermite_bounds {
    use super::*;

    /// Regression: for N = 93 the coefficient h * (1/h) was not exactly 1, so the end
    /// velocity conditions became rows instead of bounds and the counts changed with N.
    #[test]
    fn end_velocities_are_single_variables_for_every_mesh() {
        for nint in 1..=250 {
            let d = Discretization::new(DiscretizationKind::Hermite, 2, nint, 0).unwrap();
            for j in 0..2 {
                assert!(d.start.dq[j].single_variable().is_some(), "N = {nint}");
                assert!(d.end.dq[j].single_variable().is_some(), "N = {nint}");
            }
        }
    }
}
