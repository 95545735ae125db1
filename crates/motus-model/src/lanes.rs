//! `Lanes<L>`: a forward-mode dual number with `L` directional derivatives in a
//! plain array, x = re + sum_l eps_l e_l with e_l e_m = 0.
//!
//! num-dual's `DualSVec64<L>` keeps its derivative in an `Option` of a nalgebra
//! vector; a weighted-Hessian pass with `DualSVec64<2>` cost more than two passes of
//! the scalar `Dual64`. The plain array computes the real part once for all lanes:
//! the reference weighted Hessian of [`crate::derivatives`] (by tangent passes,
//! `inverse_dynamics_weighted_gradient_hessian_tangents`) takes two tangents per pass
//! with `Lanes<2>` on models of
//! more than 4 joints, where that is faster, while on the 2-link arm the scalar
//! `Dual64` stays faster despite more instructions (figures in
//! `docs/performance.md`, "Dynamics kernels"). Every function
//! follows the chain rule f(x) = f(re) + f'(re) eps; products and quotients follow
//! the product and quotient rules.

use num_dual::{DualNum, DualStruct, Mappable};
use num_traits::{FromPrimitive, Inv, Num, One, Signed, Zero};
use std::cmp::Ordering;
use std::fmt;
use std::iter::{Product, Sum};
use std::ops::{
    Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Rem, RemAssign, Sub, SubAssign,
};

/// A dual number with `L` directions.
#[derive(Debug, Clone, Copy)]
pub struct Lanes<const L: usize> {
    pub re: f64,
    pub eps: [f64; L],
}

impl<const L: usize> Lanes<L> {
    #[inline(always)]
    pub fn new(re: f64, eps: [f64; L]) -> Self {
        Self { re, eps }
    }

    /// f(self) from f(re) and f'(re).
    #[inline(always)]
    fn chain(&self, f0: f64, f1: f64) -> Self {
        Self::new(f0, Self::each(&self.eps, |e| e * f1))
    }

    #[inline(always)]
    fn zip(a: &[f64; L], b: &[f64; L], f: impl Fn(f64, f64) -> f64) -> [f64; L] {
        let mut out = [0.0; L];
        for l in 0..L {
            out[l] = f(a[l], b[l]);
        }
        out
    }

    #[inline(always)]
    fn each(a: &[f64; L], f: impl Fn(f64) -> f64) -> [f64; L] {
        let mut out = [0.0; L];
        for l in 0..L {
            out[l] = f(a[l]);
        }
        out
    }
}

impl<const L: usize> From<f64> for Lanes<L> {
    #[inline(always)]
    fn from(re: f64) -> Self {
        Self::new(re, [0.0; L])
    }
}

impl<const L: usize> Add for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self::new(self.re + o.re, Self::zip(&self.eps, &o.eps, |a, b| a + b))
    }
}

impl<const L: usize> Sub for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self::new(self.re - o.re, Self::zip(&self.eps, &o.eps, |a, b| a - b))
    }
}

impl<const L: usize> Mul for Lanes<L> {
    type Output = Self;
    /// The product rule.
    #[allow(clippy::suspicious_arithmetic_impl)]
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let (a, b) = (self.re, o.re);
        Self::new(a * b, Self::zip(&self.eps, &o.eps, |x, y| x * b + a * y))
    }
}

impl<const L: usize> Div for Lanes<L> {
    type Output = Self;
    /// The quotient rule.
    #[allow(clippy::suspicious_arithmetic_impl)]
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let inv = 1.0 / o.re;
        let q = self.re * inv;
        Self::new(q, Self::zip(&self.eps, &o.eps, |x, y| (x - q * y) * inv))
    }
}

impl<const L: usize> Rem for Lanes<L> {
    type Output = Self;
    /// x % y = x - trunc(x / y) y, differentiated where trunc is constant.
    #[allow(clippy::suspicious_arithmetic_impl)]
    #[inline(always)]
    fn rem(self, o: Self) -> Self {
        let k = (self.re / o.re).trunc();
        Self::new(
            self.re % o.re,
            Self::zip(&self.eps, &o.eps, |x, y| x - k * y),
        )
    }
}

impl<const L: usize> Add<f64> for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: f64) -> Self {
        Self::new(self.re + o, self.eps)
    }
}

impl<const L: usize> Sub<f64> for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: f64) -> Self {
        Self::new(self.re - o, self.eps)
    }
}

impl<const L: usize> Mul<f64> for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: f64) -> Self {
        Self::new(self.re * o, Self::each(&self.eps, |e| e * o))
    }
}

impl<const L: usize> Div<f64> for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: f64) -> Self {
        Self::new(self.re / o, Self::each(&self.eps, |e| e / o))
    }
}

impl<const L: usize> Rem<f64> for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn rem(self, o: f64) -> Self {
        Self::new(self.re % o, self.eps)
    }
}

/// The by-reference and assigning forms of each operator, from the by-value one.
macro_rules! derived_ops {
    ($($op:ident $f:ident $assign:ident $af:ident),*) => {$(
        impl<'r, const L: usize> $op<&'r Lanes<L>> for Lanes<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: &'r Self) -> Self {
                $op::$f(self, *o)
            }
        }
        impl<const L: usize> $assign for Lanes<L> {
            #[inline(always)]
            fn $af(&mut self, o: Self) {
                *self = $op::$f(*self, o);
            }
        }
        impl<const L: usize> $assign<f64> for Lanes<L> {
            #[inline(always)]
            fn $af(&mut self, o: f64) {
                *self = $op::$f(*self, o);
            }
        }
    )*};
}
derived_ops!(
    Add add AddAssign add_assign,
    Sub sub SubAssign sub_assign,
    Mul mul MulAssign mul_assign,
    Div div DivAssign div_assign,
    Rem rem RemAssign rem_assign
);

impl<const L: usize> Neg for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self::new(-self.re, Self::each(&self.eps, |e| -e))
    }
}

impl<const L: usize> Zero for Lanes<L> {
    #[inline(always)]
    fn zero() -> Self {
        Self::from(0.0)
    }
    fn is_zero(&self) -> bool {
        self.re == 0.0
    }
}

impl<const L: usize> One for Lanes<L> {
    #[inline(always)]
    fn one() -> Self {
        Self::from(1.0)
    }
}

impl<const L: usize> Num for Lanes<L> {
    type FromStrRadixErr = <f64 as Num>::FromStrRadixErr;
    fn from_str_radix(s: &str, radix: u32) -> Result<Self, Self::FromStrRadixErr> {
        f64::from_str_radix(s, radix).map(Self::from)
    }
}

impl<const L: usize> Signed for Lanes<L> {
    fn abs(&self) -> Self {
        if self.re < 0.0 {
            -*self
        } else {
            *self
        }
    }
    fn abs_sub(&self, other: &Self) -> Self {
        if self.re > other.re {
            *self - *other
        } else {
            Self::zero()
        }
    }
    fn signum(&self) -> Self {
        Self::from(self.re.signum())
    }
    fn is_positive(&self) -> bool {
        self.re.is_sign_positive()
    }
    fn is_negative(&self) -> bool {
        self.re.is_sign_negative()
    }
}

impl<const L: usize> Inv for Lanes<L> {
    type Output = Self;
    fn inv(self) -> Self {
        self.recip()
    }
}

impl<const L: usize> Sum for Lanes<L> {
    fn sum<I: Iterator<Item = Self>>(iter: I) -> Self {
        iter.fold(Self::zero(), |a, b| a + b)
    }
}

impl<'a, const L: usize> Sum<&'a Lanes<L>> for Lanes<L> {
    fn sum<I: Iterator<Item = &'a Self>>(iter: I) -> Self {
        iter.fold(Self::zero(), |a, b| a + *b)
    }
}

impl<const L: usize> Product for Lanes<L> {
    fn product<I: Iterator<Item = Self>>(iter: I) -> Self {
        iter.fold(Self::one(), |a, b| a * b)
    }
}

impl<'a, const L: usize> Product<&'a Lanes<L>> for Lanes<L> {
    fn product<I: Iterator<Item = &'a Self>>(iter: I) -> Self {
        iter.fold(Self::one(), |a, b| a * *b)
    }
}

impl<const L: usize> FromPrimitive for Lanes<L> {
    fn from_i64(n: i64) -> Option<Self> {
        f64::from_i64(n).map(Self::from)
    }
    fn from_u64(n: u64) -> Option<Self> {
        f64::from_u64(n).map(Self::from)
    }
    fn from_f64(n: f64) -> Option<Self> {
        Some(Self::from(n))
    }
}

impl<const L: usize> DualStruct for Lanes<L> {
    type Real = f64;
    type Inner = f64;
    fn re(&self) -> f64 {
        self.re
    }
    fn from_inner(inner: &f64) -> Self {
        Self::from(*inner)
    }
}

impl<const L: usize> Mappable<Self> for Lanes<L> {
    type Output<O> = O;
    fn map_dual<M: Fn(Self) -> O, O>(self, f: M) -> O {
        f(self)
    }
}

impl<const L: usize> fmt::Display for Lanes<L> {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "{} + {:?}ε", self.re, self.eps)
    }
}

/// Comparisons look at the real part only, as num-dual's do, so that code branches
/// as it would on f64.
impl<const L: usize> PartialEq for Lanes<L> {
    fn eq(&self, o: &Self) -> bool {
        self.re == o.re
    }
}

impl<const L: usize> PartialOrd for Lanes<L> {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        self.re.partial_cmp(&o.re)
    }
}

impl<const L: usize> PartialEq<f64> for Lanes<L> {
    fn eq(&self, o: &f64) -> bool {
        self.re == *o
    }
}

impl<const L: usize> PartialOrd<f64> for Lanes<L> {
    fn partial_cmp(&self, o: &f64) -> Option<Ordering> {
        self.re.partial_cmp(o)
    }
}

impl<const L: usize> DualNum for Lanes<L> {
    type Primitive = f64;
    const NDERIV: usize = 1;
    type InnerDual = f64;

    fn from_re(re: f64) -> Self {
        Self::from(re)
    }
    fn scale(self, factor: &f64) -> Self {
        self * *factor
    }
    fn recip(&self) -> Self {
        let r = 1.0 / self.re;
        self.chain(r, -r * r)
    }
    fn powi(&self, n: i32) -> Self {
        match n {
            0 => Self::one(),
            1 => *self,
            _ => self.chain(self.re.powi(n), f64::from(n) * self.re.powi(n - 1)),
        }
    }
    fn powf(&self, n: f64) -> Self {
        if n == 0.0 {
            return Self::one();
        }
        self.chain(self.re.powf(n), n * self.re.powf(n - 1.0))
    }
    fn sqrt(&self) -> Self {
        let s = self.re.sqrt();
        self.chain(s, 0.5 / s)
    }
    fn cbrt(&self) -> Self {
        let c = self.re.cbrt();
        self.chain(c, c / (3.0 * self.re))
    }
    fn exp(&self) -> Self {
        let e = self.re.exp();
        self.chain(e, e)
    }
    fn exp2(&self) -> Self {
        let e = self.re.exp2();
        self.chain(e, e * std::f64::consts::LN_2)
    }
    fn exp_m1(&self) -> Self {
        self.chain(self.re.exp_m1(), self.re.exp())
    }
    fn ln(&self) -> Self {
        self.chain(self.re.ln(), 1.0 / self.re)
    }
    fn log(&self, base: f64) -> Self {
        self.chain(self.re.log(base), 1.0 / (self.re * base.ln()))
    }
    fn log2(&self) -> Self {
        self.chain(self.re.log2(), 1.0 / (self.re * std::f64::consts::LN_2))
    }
    fn log10(&self) -> Self {
        self.chain(self.re.log10(), 1.0 / (self.re * std::f64::consts::LN_10))
    }
    fn ln_1p(&self) -> Self {
        self.chain(self.re.ln_1p(), 1.0 / (1.0 + self.re))
    }
    fn sin(&self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(s, c)
    }
    fn cos(&self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(c, -s)
    }
    fn tan(&self) -> Self {
        let t = self.re.tan();
        self.chain(t, 1.0 + t * t)
    }
    fn sin_cos(&self) -> (Self, Self) {
        let (s, c) = self.re.sin_cos();
        (self.chain(s, c), self.chain(c, -s))
    }
    fn asin(&self) -> Self {
        self.chain(self.re.asin(), 1.0 / (1.0 - self.re * self.re).sqrt())
    }
    fn acos(&self) -> Self {
        self.chain(self.re.acos(), -1.0 / (1.0 - self.re * self.re).sqrt())
    }
    fn atan(&self) -> Self {
        self.chain(self.re.atan(), 1.0 / (1.0 + self.re * self.re))
    }
    fn atan2(&self, other: Self) -> Self {
        // d atan2(y, x) = (x dy - y dx) / (x^2 + y^2).
        let (y, x) = (self.re, other.re);
        let r2 = x * x + y * y;
        Self::new(
            y.atan2(x),
            Self::zip(&self.eps, &other.eps, |dy, dx| (x * dy - y * dx) / r2),
        )
    }
    fn sinh(&self) -> Self {
        self.chain(self.re.sinh(), self.re.cosh())
    }
    fn cosh(&self) -> Self {
        self.chain(self.re.cosh(), self.re.sinh())
    }
    fn tanh(&self) -> Self {
        let t = self.re.tanh();
        self.chain(t, 1.0 - t * t)
    }
    fn asinh(&self) -> Self {
        self.chain(self.re.asinh(), 1.0 / (self.re * self.re + 1.0).sqrt())
    }
    fn acosh(&self) -> Self {
        self.chain(self.re.acosh(), 1.0 / (self.re * self.re - 1.0).sqrt())
    }
    fn atanh(&self) -> Self {
        self.chain(self.re.atanh(), 1.0 / (1.0 - self.re * self.re))
    }
    fn sph_j0(&self) -> Self {
        // j0 = sin x / x, j0' = -j1.
        let x = num_dual::Dual64::from_re(self.re).derivative().sph_j0();
        self.chain(x.re, x.eps)
    }
    fn sph_j1(&self) -> Self {
        let x = num_dual::Dual64::from_re(self.re).derivative().sph_j1();
        self.chain(x.re, x.eps)
    }
    fn sph_j2(&self) -> Self {
        let x = num_dual::Dual64::from_re(self.re).derivative().sph_j2();
        self.chain(x.re, x.eps)
    }
    fn mul_add(&self, a: Self, b: Self) -> Self {
        *self * a + b
    }
    fn powd(&self, exp: Self) -> Self {
        (self.ln() * exp).exp()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    /// Every lane of a composite expression equals the scalar dual along that lane.
    #[test]
    fn each_lane_matches_the_scalar_dual() {
        fn f<S: DualNum<Primitive = f64> + Copy>(x: S, y: S) -> S {
            let (s, c) = x.sin_cos();
            (x * y - s / (y + 2.0)) * c.sqrt().recip() + x.powi(3) * 0.5 - y / 3.0 - y.exp().ln_1p()
                + y.atan2(x)
                + x.tanh() * y.powf(1.5)
        }
        let (x0, y0) = (0.3, 0.8);
        let dx = [1.0, 0.0, 0.5];
        let dy = [0.0, 1.0, -2.0];
        let v = f(Lanes::new(x0, dx), Lanes::new(y0, dy));
        for l in 0..3 {
            let d = f(Dual64::new(x0, dx[l]), Dual64::new(y0, dy[l]));
            assert!((v.re - d.re).abs() < 1e-15);
            assert!(
                (v.eps[l] - d.eps).abs() < 1e-13,
                "lane {l}: {} {}",
                v.eps[l],
                d.eps
            );
        }
        // The remainder, which num-dual leaves out: x - trunc(x / y) y.
        let r = Lanes::new(2.5, [1.0, 0.0]) % Lanes::new(0.7, [0.0, 1.0]);
        assert!((r.re - 2.5 % 0.7).abs() < 1e-15);
        assert_eq!(r.eps, [1.0, -3.0]);
    }
}
