//! Test problems shared by the integration tests.
#![allow(dead_code)]

use motus_solve::{EvalError, Nlp, NlpDims};

const INF: f64 = f64::INFINITY;

/// A small deterministic generator (no test should depend on a seed it cannot print).
pub struct Lcg(pub u64);
impl Lcg {
    /// Uniform in [-1, 1).
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// Hock–Schittkowski problem 71, with switches for deliberately broken
/// derivatives.
///
/// ```text
/// min  x0*x3*(x0 + x1 + x2) + x2
/// s.t. x0*x1*x2*x3 >= 25,  x0^2 + x1^2 + x2^2 + x3^2 = 40,  1 <= x <= 5
/// ```
#[derive(Debug, Clone)]
pub struct Hs071 {
    /// Offer the exact Hessian.
    pub hessian: bool,
    /// Add this to Jacobian value `k`.
    pub jacobian_offset: Option<(usize, f64)>,
    /// Leave the structural non-zero (1, 3) out of the Jacobian.
    pub omit_jacobian_entry: bool,
    jac: Vec<(usize, usize)>,
    hess: Vec<(usize, usize)>,
}

pub const HS071_X: [f64; 4] = [1.0, 4.742_999_63, 3.821_149_98, 1.379_408_29];
pub const HS071_F: f64 = 17.014_017_3;

impl Hs071 {
    pub fn new() -> Self {
        Self::build(true, false)
    }

    pub fn without_hessian() -> Self {
        Self::build(false, false)
    }

    pub fn with_jacobian_offset(k: usize, delta: f64) -> Self {
        let mut p = Self::new();
        p.jacobian_offset = Some((k, delta));
        p
    }

    pub fn omitting_jacobian_entry() -> Self {
        Self::build(true, true)
    }

    fn build(hessian: bool, omit: bool) -> Self {
        let mut jac = vec![
            (0, 0),
            (0, 1),
            (0, 2),
            (0, 3),
            (1, 0),
            (1, 1),
            (1, 2),
            (1, 3),
        ];
        if omit {
            jac.pop();
        }
        let hess = (0..4).flat_map(|r| (0..=r).map(move |c| (r, c))).collect();
        Self {
            hessian,
            jacobian_offset: None,
            omit_jacobian_entry: omit,
            jac,
            hess,
        }
    }
}

impl Nlp for Hs071 {
    fn dims(&self) -> NlpDims {
        NlpDims {
            variables: 4,
            constraints: 2,
            jacobian_nonzeros: self.jac.len(),
            hessian_nonzeros: if self.hessian { self.hess.len() } else { 0 },
        }
    }

    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64], g_l: &mut [f64], g_u: &mut [f64]) {
        x_l.fill(1.0);
        x_u.fill(5.0);
        g_l.copy_from_slice(&[25.0, 40.0]);
        g_u.copy_from_slice(&[INF, 40.0]);
    }

    fn initial_point(&self, x: &mut [f64]) {
        x.copy_from_slice(&[1.0, 5.0, 5.0, 1.0]);
    }

    fn jacobian_structure(&self) -> &[(usize, usize)] {
        &self.jac
    }

    fn hessian_structure(&self) -> Option<&[(usize, usize)]> {
        self.hessian.then_some(self.hess.as_slice())
    }

    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        Ok(x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2])
    }

    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        g[0] = x[3] * (2.0 * x[0] + x[1] + x[2]);
        g[1] = x[0] * x[3];
        g[2] = x[0] * x[3] + 1.0;
        g[3] = x[0] * (x[0] + x[1] + x[2]);
        Ok(())
    }

    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        g[0] = x[0] * x[1] * x[2] * x[3];
        g[1] = x.iter().map(|v| v * v).sum();
        Ok(())
    }

    fn jacobian_values(&mut self, x: &[f64], v: &mut [f64]) -> Result<(), EvalError> {
        let all = [
            x[1] * x[2] * x[3],
            x[0] * x[2] * x[3],
            x[0] * x[1] * x[3],
            x[0] * x[1] * x[2],
            2.0 * x[0],
            2.0 * x[1],
            2.0 * x[2],
            2.0 * x[3],
        ];
        v.copy_from_slice(&all[..v.len()]);
        if let Some((k, d)) = self.jacobian_offset {
            v[k] += d;
        }
        Ok(())
    }

    fn hessian_values(
        &mut self,
        x: &[f64],
        of: f64,
        l: &[f64],
        v: &mut [f64],
    ) -> Result<(), EvalError> {
        // Lower triangle, row-major: (0,0) (1,0) (1,1) (2,0) (2,1) (2,2) (3,0) ... (3,3).
        v.copy_from_slice(&[
            of * 2.0 * x[3] + l[1] * 2.0,
            of * x[3] + l[0] * x[2] * x[3],
            l[1] * 2.0,
            of * x[3] + l[0] * x[1] * x[3],
            l[0] * x[0] * x[3],
            l[1] * 2.0,
            of * (2.0 * x[0] + x[1] + x[2]) + l[0] * x[1] * x[2],
            of * x[0] + l[0] * x[0] * x[2],
            of * x[0] + l[0] * x[0] * x[1],
            l[1] * 2.0,
        ]);
        Ok(())
    }
}

/// Quadratic with an analytic optimum on two bounds and one constraint:
///
/// ```text
/// min (x0-3)^2 + (x1+1)^2 + (x2-1)^2
/// s.t. x0 + x2 <= 2.5,  0 <= x0 <= 2,  0 <= x1 <= 10,  -5 <= x2 <= 5
/// ```
///
/// Optimum x = (2, 0, 0.5), f = 2.25; multipliers (IPOPT convention
/// ∇f + Jᵀλ − z_L + z_U = 0): λ = 1, z_U[0] = 1, z_L[1] = 2.
pub struct BoxQuadratic;

impl Nlp for BoxQuadratic {
    fn dims(&self) -> NlpDims {
        NlpDims {
            variables: 3,
            constraints: 1,
            jacobian_nonzeros: 2,
            hessian_nonzeros: 3,
        }
    }

    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64], g_l: &mut [f64], g_u: &mut [f64]) {
        x_l.copy_from_slice(&[0.0, 0.0, -5.0]);
        x_u.copy_from_slice(&[2.0, 10.0, 5.0]);
        g_l[0] = f64::NEG_INFINITY;
        g_u[0] = 2.5;
    }

    fn initial_point(&self, x: &mut [f64]) {
        x.copy_from_slice(&[1.0, 1.0, 0.0]);
    }

    fn jacobian_structure(&self) -> &[(usize, usize)] {
        &[(0, 0), (0, 2)]
    }

    fn hessian_structure(&self) -> Option<&[(usize, usize)]> {
        Some(&[(0, 0), (1, 1), (2, 2)])
    }

    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        Ok((x[0] - 3.0).powi(2) + (x[1] + 1.0).powi(2) + (x[2] - 1.0).powi(2))
    }

    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        g.copy_from_slice(&[2.0 * (x[0] - 3.0), 2.0 * (x[1] + 1.0), 2.0 * (x[2] - 1.0)]);
        Ok(())
    }

    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        g[0] = x[0] + x[2];
        Ok(())
    }

    fn jacobian_values(&mut self, _x: &[f64], v: &mut [f64]) -> Result<(), EvalError> {
        v.copy_from_slice(&[1.0, 1.0]);
        Ok(())
    }

    fn hessian_values(
        &mut self,
        _x: &[f64],
        of: f64,
        _l: &[f64],
        v: &mut [f64],
    ) -> Result<(), EvalError> {
        v.fill(2.0 * of);
        Ok(())
    }
}

/// `min x^2 + y^2` subject to contradictory rows `x >= 1` and `x <= 0`
/// (with `circle`: `x^2 + y^2 <= -1` instead).
pub struct Infeasible {
    pub circle: bool,
}

impl Nlp for Infeasible {
    fn dims(&self) -> NlpDims {
        NlpDims {
            variables: 2,
            constraints: if self.circle { 1 } else { 2 },
            jacobian_nonzeros: 2,
            hessian_nonzeros: 2,
        }
    }

    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64], g_l: &mut [f64], g_u: &mut [f64]) {
        x_l.fill(f64::NEG_INFINITY);
        x_u.fill(INF);
        if self.circle {
            g_l[0] = f64::NEG_INFINITY;
            g_u[0] = -1.0;
        } else {
            g_l.copy_from_slice(&[1.0, f64::NEG_INFINITY]);
            g_u.copy_from_slice(&[INF, 0.0]);
        }
    }

    fn initial_point(&self, x: &mut [f64]) {
        x.copy_from_slice(&[3.0, 0.5]);
    }

    fn jacobian_structure(&self) -> &[(usize, usize)] {
        if self.circle {
            &[(0, 0), (0, 1)]
        } else {
            &[(0, 0), (1, 0)]
        }
    }

    fn hessian_structure(&self) -> Option<&[(usize, usize)]> {
        Some(&[(0, 0), (1, 1)])
    }

    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        Ok(x[0] * x[0] + x[1] * x[1])
    }

    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        g.copy_from_slice(&[2.0 * x[0], 2.0 * x[1]]);
        Ok(())
    }

    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        if self.circle {
            g[0] = x[0] * x[0] + x[1] * x[1];
        } else {
            g.copy_from_slice(&[x[0], x[0]]);
        }
        Ok(())
    }

    fn jacobian_values(&mut self, x: &[f64], v: &mut [f64]) -> Result<(), EvalError> {
        if self.circle {
            v.copy_from_slice(&[2.0 * x[0], 2.0 * x[1]]);
        } else {
            v.copy_from_slice(&[1.0, 1.0]);
        }
        Ok(())
    }

    fn hessian_values(
        &mut self,
        _x: &[f64],
        of: f64,
        l: &[f64],
        v: &mut [f64],
    ) -> Result<(), EvalError> {
        let c = if self.circle { 2.0 * l[0] } else { 0.0 };
        v.fill(2.0 * of + c);
        Ok(())
    }
}

/// `min sqrt(1 + (x-1)^2)` whose evaluations fail for `x > limit`. Newton
/// steps on it overshoot far, into the failing region, from a distant start.
pub struct Failing {
    pub limit: f64,
    /// Start point.
    pub start: f64,
    /// Evaluations that returned `Err`.
    pub errors: std::cell::Cell<usize>,
}

impl Failing {
    pub fn new(limit: f64, start: f64) -> Self {
        Self {
            limit,
            start,
            errors: std::cell::Cell::new(0),
        }
    }

    fn check(&self, x: &[f64]) -> Result<(), EvalError> {
        if x[0] > self.limit {
            self.errors.set(self.errors.get() + 1);
            Err(EvalError(format!("x = {} beyond {}", x[0], self.limit)))
        } else {
            Ok(())
        }
    }
}

impl Nlp for Failing {
    fn dims(&self) -> NlpDims {
        NlpDims {
            variables: 1,
            constraints: 0,
            jacobian_nonzeros: 0,
            hessian_nonzeros: 1,
        }
    }

    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64], _g_l: &mut [f64], _g_u: &mut [f64]) {
        x_l[0] = -10.0;
        x_u[0] = 10.0;
    }

    fn initial_point(&self, x: &mut [f64]) {
        x[0] = self.start;
    }

    fn jacobian_structure(&self) -> &[(usize, usize)] {
        &[]
    }

    fn hessian_structure(&self) -> Option<&[(usize, usize)]> {
        Some(&[(0, 0)])
    }

    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        self.check(x)?;
        Ok((1.0 + (x[0] - 1.0).powi(2)).sqrt())
    }

    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        self.check(x)?;
        let u = x[0] - 1.0;
        g[0] = u / (1.0 + u * u).sqrt();
        Ok(())
    }

    fn constraints(&mut self, x: &[f64], _g: &mut [f64]) -> Result<(), EvalError> {
        self.check(x)
    }

    fn jacobian_values(&mut self, x: &[f64], _v: &mut [f64]) -> Result<(), EvalError> {
        self.check(x)
    }

    fn hessian_values(
        &mut self,
        x: &[f64],
        of: f64,
        _l: &[f64],
        v: &mut [f64],
    ) -> Result<(), EvalError> {
        self.check(x)?;
        let u = x[0] - 1.0;
        v[0] = of / (1.0 + u * u).powf(1.5);
        Ok(())
    }
}

/// A long chain, shaped like a transcribed optimal-control problem:
///
/// ```text
/// min  sum 0.5 (x_i - 1)^2 + 0.1 x_i^4
/// s.t. -0.05 <= x_{i+1} - x_i - 0.1 sin(x_i) <= 0.05,   x_0 = 0
/// ```
pub struct Chain {
    pub n: usize,
    jac: Vec<(usize, usize)>,
    hess: Vec<(usize, usize)>,
}

impl Chain {
    pub fn new(n: usize) -> Self {
        let jac = (0..n.saturating_sub(1))
            .flat_map(|i| [(i, i), (i, i + 1)])
            .collect();
        let hess = (0..n).map(|i| (i, i)).collect();
        Self { n, jac, hess }
    }
}

impl Nlp for Chain {
    fn dims(&self) -> NlpDims {
        NlpDims {
            variables: self.n,
            constraints: self.n.saturating_sub(1),
            jacobian_nonzeros: self.jac.len(),
            hessian_nonzeros: self.hess.len(),
        }
    }

    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64], g_l: &mut [f64], g_u: &mut [f64]) {
        x_l.fill(f64::NEG_INFINITY);
        x_u.fill(INF);
        x_l[0] = 0.0;
        x_u[0] = 0.0;
        g_l.fill(-0.05);
        g_u.fill(0.05);
    }

    fn initial_point(&self, x: &mut [f64]) {
        x.fill(0.0);
    }

    fn jacobian_structure(&self) -> &[(usize, usize)] {
        &self.jac
    }

    fn hessian_structure(&self) -> Option<&[(usize, usize)]> {
        Some(&self.hess)
    }

    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        Ok(x.iter()
            .map(|v| 0.5 * (v - 1.0).powi(2) + 0.1 * v.powi(4))
            .sum())
    }

    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        for (g, v) in g.iter_mut().zip(x) {
            *g = (v - 1.0) + 0.4 * v.powi(3);
        }
        Ok(())
    }

    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        for (i, g) in g.iter_mut().enumerate() {
            *g = x[i + 1] - x[i] - 0.1 * x[i].sin();
        }
        Ok(())
    }

    fn jacobian_values(&mut self, x: &[f64], v: &mut [f64]) -> Result<(), EvalError> {
        for (i, pair) in v.chunks_exact_mut(2).enumerate() {
            pair[0] = -1.0 - 0.1 * x[i].cos();
            pair[1] = 1.0;
        }
        Ok(())
    }

    fn hessian_values(
        &mut self,
        x: &[f64],
        of: f64,
        l: &[f64],
        v: &mut [f64],
    ) -> Result<(), EvalError> {
        for (i, h) in v.iter_mut().enumerate() {
            let c = l.get(i).map_or(0.0, |l| l * 0.1 * x[i].sin());
            *h = of * (1.0 + 1.2 * x[i] * x[i]) + c;
        }
        Ok(())
    }
}
