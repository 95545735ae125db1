//! Small fixed-size 3-D algebra, generic over the scalar so that the same code runs
//! on `f64` and on forward-mode dual numbers (num-dual) for exact derivatives.
//!
//! Hand-written rather than nalgebra's generic matrices: the kinematics and dynamics
//! loops need only 3-vectors and rotations, and keeping them `Copy` arrays lets the
//! compiler keep everything in registers for every scalar type.

use num_dual::DualNum;
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// The scalar of model algorithms: `f64` or a num-dual number over `f64`.
pub trait Real: DualNum<Primitive = f64> + Copy + Send + Sync {}
impl<T: DualNum<Primitive = f64> + Copy + Send + Sync> Real for T {}

/// Converts a constant into any scalar type.
#[inline(always)]
pub fn c<S: Real>(x: f64) -> S {
    S::from(x)
}

/// A 3-vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct V3<S>(pub [S; 3]);

/// A 3x3 matrix, row-major: `self.0[row][col]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct M3<S>(pub [[S; 3]; 3]);

impl<S: Real> V3<S> {
    #[inline(always)]
    pub fn zero() -> Self {
        V3([S::zero(); 3])
    }
    #[inline(always)]
    pub fn new(x: S, y: S, z: S) -> Self {
        V3([x, y, z])
    }
    #[inline(always)]
    pub fn from_f64(v: [f64; 3]) -> Self {
        V3([c(v[0]), c(v[1]), c(v[2])])
    }
    /// `self . o`, for `o` of this scalar type or of one it multiplies (`f64`).
    #[inline(always)]
    pub fn dot<T: Copy>(&self, o: &V3<T>) -> S
    where
        S: Mul<T, Output = S>,
    {
        self.0[0] * o.0[0] + self.0[1] * o.0[1] + self.0[2] * o.0[2]
    }
    /// `self x o`, for `o` as in [`Self::dot`].
    #[inline(always)]
    pub fn cross<T: Copy>(&self, o: &V3<T>) -> Self
    where
        S: Mul<T, Output = S>,
    {
        let a = &self.0;
        let b = &o.0;
        V3([
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ])
    }
    #[inline(always)]
    pub fn scale(&self, s: S) -> Self {
        V3([self.0[0] * s, self.0[1] * s, self.0[2] * s])
    }
    /// `self s` for a constant: for dual numbers two products per entry where
    /// [`Self::scale`] by `c(s)` takes three and an addition.
    #[inline(always)]
    pub fn scale_f64(&self, s: f64) -> Self {
        V3([self.0[0] * s, self.0[1] * s, self.0[2] * s])
    }
    #[inline(always)]
    pub fn norm_squared(&self) -> S {
        self.dot(self)
    }
    /// `a x self` for `a` of another scalar type (a constant `f64` vector, typically).
    #[inline(always)]
    pub fn crossed_by<T: Copy>(&self, a: &V3<T>) -> Self
    where
        S: Mul<T, Output = S>,
    {
        let (a, b) = (&a.0, &self.0);
        V3([
            b[2] * a[1] - b[1] * a[2],
            b[0] * a[2] - b[2] * a[0],
            b[1] * a[0] - b[0] * a[1],
        ])
    }
    /// `Rz v` for the rotation about z with cosine `c` and sine `s`.
    #[inline(always)]
    pub fn rot_z(&self, c: S, s: S) -> Self {
        let [x, y, z] = self.0;
        V3([c * x - s * y, s * x + c * y, z])
    }
    /// `Rz^T v`.
    #[inline(always)]
    pub fn rot_z_tr(&self, c: S, s: S) -> Self {
        let [x, y, z] = self.0;
        V3([c * x + s * y, c * y - s * x, z])
    }
    /// `Rx v` for the rotation about x with cosine `c` and sine `s` (constants).
    #[inline(always)]
    pub fn rot_x(&self, c: f64, s: f64) -> Self {
        let [x, y, z] = self.0;
        V3([x, y * c - z * s, y * s + z * c])
    }
    /// `Rx^T v`.
    #[inline(always)]
    pub fn rot_x_tr(&self, c: f64, s: f64) -> Self {
        let [x, y, z] = self.0;
        V3([x, y * c + z * s, z * c - y * s])
    }
    /// The real (f64) part of each component.
    pub fn re(&self) -> [f64; 3] {
        [self.0[0].re(), self.0[1].re(), self.0[2].re()]
    }
}

impl<S: Real> Add for V3<S> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        V3([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
}
impl<S: Real> Sub for V3<S> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        V3([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
}
impl<S: Real> Neg for V3<S> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        V3([-self.0[0], -self.0[1], -self.0[2]])
    }
}
impl<S: Real> AddAssign for V3<S> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<S: Real> SubAssign for V3<S> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

impl<S: Real> M3<S> {
    #[inline(always)]
    pub fn identity() -> Self {
        let (o, z) = (S::one(), S::zero());
        M3([[o, z, z], [z, o, z], [z, z, o]])
    }
    #[inline(always)]
    pub fn zero() -> Self {
        M3([[S::zero(); 3]; 3])
    }
    pub fn from_f64(m: [[f64; 3]; 3]) -> Self {
        let mut r = Self::zero();
        for i in 0..3 {
            for j in 0..3 {
                r.0[i][j] = c(m[i][j]);
            }
        }
        r
    }
    /// `self v`, for `v` as in [`V3::dot`].
    #[inline(always)]
    pub fn mul_vec<T: Copy>(&self, v: &V3<T>) -> V3<S>
    where
        S: Mul<T, Output = S>,
    {
        let m = &self.0;
        let v = &v.0;
        V3([
            m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
            m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
            m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
        ])
    }
    /// `self^T v`.
    #[inline(always)]
    pub fn tr_mul_vec<T: Copy>(&self, v: &V3<T>) -> V3<S>
    where
        S: Mul<T, Output = S>,
    {
        let m = &self.0;
        let v = &v.0;
        V3([
            m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
            m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
            m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
        ])
    }
    #[inline(always)]
    pub fn mul(&self, o: &Self) -> Self {
        let mut r = Self::zero();
        for i in 0..3 {
            for j in 0..3 {
                r.0[i][j] =
                    self.0[i][0] * o.0[0][j] + self.0[i][1] * o.0[1][j] + self.0[i][2] * o.0[2][j];
            }
        }
        r
    }
    #[inline(always)]
    pub fn transpose(&self) -> Self {
        let m = &self.0;
        M3([
            [m[0][0], m[1][0], m[2][0]],
            [m[0][1], m[1][1], m[2][1]],
            [m[0][2], m[1][2], m[2][2]],
        ])
    }
    /// Column `j`.
    #[inline(always)]
    pub fn col(&self, j: usize) -> V3<S> {
        V3([self.0[0][j], self.0[1][j], self.0[2][j]])
    }
    #[inline(always)]
    pub fn add(&self, o: &Self) -> Self {
        let mut r = *self;
        for i in 0..3 {
            for j in 0..3 {
                r.0[i][j] += o.0[i][j];
            }
        }
        r
    }
    /// The cross-product matrix `[v]x` with `[v]x w = v x w`.
    #[inline(always)]
    pub fn skew(v: &V3<S>) -> Self {
        let z = S::zero();
        let v = &v.0;
        M3([[z, -v[2], v[1]], [v[2], z, -v[0]], [-v[1], v[0], z]])
    }
    pub fn re(&self) -> [[f64; 3]; 3] {
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                r[i][j] = self.0[i][j].re();
            }
        }
        r
    }
}

/// `R^T A R` for a symmetric `A`, i.e. a rotational inertia re-expressed in rotated axes.
#[inline(always)]
pub fn congruence_tr<S: Real>(r: &M3<S>, a: &M3<S>) -> M3<S> {
    r.transpose().mul(&a.mul(r))
}

/// `R A R^T`.
#[inline(always)]
pub fn congruence<S: Real>(r: &M3<S>, a: &M3<S>) -> M3<S> {
    r.mul(&a.mul(&r.transpose()))
}

/// A symmetric 3x3 matrix (a rotational inertia) by its entries xx, yy, zz, xy, xz, yz.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sym3<S>(pub [S; 6]);

impl<T: Copy> Sym3<T> {
    /// `self v` for `v` of a scalar type that `T` (the same, or `f64`) multiplies.
    #[inline(always)]
    pub fn mul_vec<S: Real + Mul<T, Output = S>>(&self, v: &V3<S>) -> V3<S> {
        let [xx, yy, zz, xy, xz, yz] = self.0;
        let [x, y, z] = v.0;
        V3([
            x * xx + y * xy + z * xz,
            x * xy + y * yy + z * yz,
            x * xz + y * yz + z * zz,
        ])
    }
}

impl<S: Real> Sym3<S> {
    pub fn from_m3(m: &M3<S>) -> Self {
        let m = &m.0;
        Sym3([m[0][0], m[1][1], m[2][2], m[0][1], m[0][2], m[1][2]])
    }
    pub fn to_m3(&self) -> M3<S> {
        let [xx, yy, zz, xy, xz, yz] = self.0;
        M3([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    }
    #[inline(always)]
    pub fn add(&self, o: &Self) -> Self {
        let mut r = *self;
        for (a, b) in r.0.iter_mut().zip(&o.0) {
            *a += *b;
        }
        r
    }
    /// `Rz A Rz^T` for the rotation about z with cosine `c` and sine `s`: the xy block
    /// through the double angle, (xz, yz) as a vector.
    #[inline(always)]
    pub fn rot_z(&self, c: S, s: S) -> Self {
        let [xx, yy, zz, xy, xz, yz] = self.0;
        let (c2, s2) = (c * c - s * s, (c * s) * 2.0);
        let (mean, half) = ((xx + yy) * 0.5, (xx - yy) * 0.5);
        let (p, r) = (half * c2 - xy * s2, half * s2 + xy * c2);
        Sym3([mean + p, mean - p, zz, r, c * xz - s * yz, s * xz + c * yz])
    }
    /// `Rx A Rx^T` for the constant rotation about x with cosine `c`, sine `s` and
    /// `c2`, `s2` those of the double angle.
    #[inline(always)]
    pub fn rot_x(&self, c: f64, s: f64, c2: f64, s2: f64) -> Self {
        let [xx, yy, zz, xy, xz, yz] = self.0;
        let (mean, half) = ((yy + zz) * 0.5, (yy - zz) * 0.5);
        let (p, r) = (half * c2 - yz * s2, half * s2 + yz * c2);
        Sym3([xx, mean + p, mean - p, xy * c - xz * s, xy * s + xz * c, r])
    }
}

/// A constant rotation Rx(alpha) about x, by kind: DH models mostly use alpha in
/// {0, +-pi/2}, where the rotation is a signed permutation and costs no arithmetic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Twist {
    Zero,
    /// alpha = s pi/2 with s = +-1 (`true`: +1); cos alpha within rounding of zero is
    /// taken as exactly zero.
    Quarter(bool),
    /// cos, sin of alpha and of 2 alpha.
    General {
        c: f64,
        s: f64,
        c2: f64,
        s2: f64,
    },
}

impl Twist {
    pub(crate) fn new(alpha: f64) -> Self {
        let (s, c) = alpha.sin_cos();
        if s == 0.0 && c == 1.0 {
            Twist::Zero
        } else if c.abs() <= f64::EPSILON && s.abs() == 1.0 {
            Twist::Quarter(s > 0.0)
        } else {
            let (s2, c2) = (2.0 * alpha).sin_cos();
            Twist::General { c, s, c2, s2 }
        }
    }

    /// (sin alpha, cos alpha) as used by the other methods.
    pub(crate) fn sin_cos(self) -> (f64, f64) {
        match self {
            Twist::Zero => (0.0, 1.0),
            Twist::Quarter(p) => (if p { 1.0 } else { -1.0 }, 0.0),
            Twist::General { c, s, .. } => (s, c),
        }
    }

    /// `Rx v`.
    #[inline(always)]
    pub(crate) fn rot<S: Real>(self, v: V3<S>) -> V3<S> {
        let [x, y, z] = v.0;
        match self {
            Twist::Zero => v,
            Twist::Quarter(true) => V3([x, -z, y]),
            Twist::Quarter(false) => V3([x, z, -y]),
            Twist::General { c, s, .. } => v.rot_x(c, s),
        }
    }

    /// `Rx^T v`.
    #[inline(always)]
    pub(crate) fn rot_tr<S: Real>(self, v: V3<S>) -> V3<S> {
        let [x, y, z] = v.0;
        match self {
            Twist::Zero => v,
            Twist::Quarter(true) => V3([x, z, -y]),
            Twist::Quarter(false) => V3([x, -z, y]),
            Twist::General { c, s, .. } => v.rot_x_tr(c, s),
        }
    }

    /// `Rx A Rx^T`.
    #[inline(always)]
    pub(crate) fn congruence<S: Real>(self, a: Sym3<S>) -> Sym3<S> {
        let [xx, yy, zz, xy, xz, yz] = a.0;
        match self {
            Twist::Zero => a,
            Twist::Quarter(true) => Sym3([xx, zz, yy, -xz, xy, -yz]),
            Twist::Quarter(false) => Sym3([xx, zz, yy, xz, -xy, -yz]),
            Twist::General { c, s, c2, s2 } => a.rot_x(c, s, c2, s2),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The permutation forms of Rx(+-pi/2) agree with the general formulas.
    #[test]
    fn quarter_twists_match_the_general_rotation() {
        let v = V3::<f64>([0.3, -1.7, 2.9]);
        let a = Sym3::<f64>([2.0, 3.0, 5.0, 0.7, -1.1, 0.4]);
        for sign in [true, false] {
            let s = if sign { 1.0 } else { -1.0 };
            let q = Twist::Quarter(sign);
            let g = Twist::General {
                c: 0.0,
                s,
                c2: -1.0,
                s2: 0.0,
            };
            assert_eq!(Twist::new(s * std::f64::consts::FRAC_PI_2), q);
            assert_eq!(q.rot(v), g.rot(v));
            assert_eq!(q.rot_tr(v), g.rot_tr(v));
            let (qa, ga) = (q.congruence(a).0, g.congruence(a).0);
            for (x, y) in qa.iter().zip(&ga) {
                assert!((x - y).abs() < 1e-15, "{qa:?} vs {ga:?}");
            }
        }
    }
}
