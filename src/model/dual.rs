//! Forward-mode dual numbers: `x = x_0 + sum_j x_j eps_j` with `eps_i eps_j = 0`, so a
//! model written once over [`Real`] computes its value (on `f64`) or its value and its
//! derivatives with respect to `N` parameters in the same pass ([`Dual`]), through every
//! branch it takes: `d(a b) = a db + b da`, `d(a / b) = (da - (a / b) db) / b`,
//! `d exp(a) = exp(a) da`, `d a^n = n a^(n-1) da + a^n ln(a) dn`.
//!
//! Comparisons and branches look at the value alone ([`Real::re`]); where a model locates
//! an event in closed form (a valve opening at the volume where the pressures meet), the
//! event's dependence on the parameters comes with it.

use std::fmt::Debug;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A real number the models are written over: `f64`, or a [`Dual`] carrying derivatives.
/// The `f64` implementation is the plain arithmetic, so a model's value is the same
/// whichever it runs on.
pub trait Real:
    Copy
    + Debug
    + PartialEq
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// A constant (no derivatives).
    fn cst(v: f64) -> Self;
    /// The value.
    fn re(self) -> f64;
    /// `e^x`.
    fn exp(self) -> Self;
    /// `x^n`, exactly `x` where `n` is 1 (the isothermal gas).
    fn pow_n(self, n: Self) -> Self;
    /// `sqrt(x)`.
    fn sqrt(self) -> Self;
    /// Whether the value and every derivative are zero (a parameter switched off, not
    /// one that is merely zero at this point).
    fn is_zero(self) -> bool;
    /// The larger by value (`self` on a tie), as [`f64::max`].
    fn max_r(self, o: Self) -> Self {
        if o.re() > self.re() {
            o
        } else {
            self
        }
    }
    /// The smaller by value (`self` on a tie), as [`f64::min`].
    fn min_r(self, o: Self) -> Self {
        if o.re() < self.re() {
            o
        } else {
            self
        }
    }
    /// `self` held inside `[lo, hi]` by value, as [`f64::clamp`].
    fn clamp_r(self, lo: Self, hi: Self) -> Self {
        if self.re() < lo.re() {
            lo
        } else if self.re() > hi.re() {
            hi
        } else {
            self
        }
    }
}

impl Real for f64 {
    fn cst(v: f64) -> f64 {
        v
    }
    fn re(self) -> f64 {
        self
    }
    fn exp(self) -> f64 {
        f64::exp(self)
    }
    fn pow_n(self, n: f64) -> f64 {
        if n == 1.0 {
            self
        } else {
            self.powf(n)
        }
    }
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    fn is_zero(self) -> bool {
        self == 0.0
    }
}

/// A value and its derivatives with respect to `N` parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dual<const N: usize> {
    /// the value
    pub re: f64,
    /// `d value / d theta_j`
    pub du: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// Parameter `j` of the `N` at value `v`: derivative 1 with respect to itself.
    pub fn var(v: f64, j: usize) -> Dual<N> {
        let mut du = [0.0; N];
        du[j] = 1.0;
        Dual { re: v, du }
    }
    /// `a (this) + b o`, lane by lane on the derivatives, the value given.
    #[inline(always)]
    fn lin(re: f64, a: f64, x: &[f64; N], b: f64, y: &[f64; N]) -> Dual<N> {
        let mut du = [0.0; N];
        for j in 0..N {
            du[j] = a * x[j] + b * y[j];
        }
        Dual { re, du }
    }
    #[inline(always)]
    fn scaled(re: f64, a: f64, x: &[f64; N]) -> Dual<N> {
        let mut du = *x;
        du.iter_mut().for_each(|v| *v *= a);
        Dual { re, du }
    }
}

impl<const N: usize> Add for Dual<N> {
    type Output = Dual<N>;
    #[inline(always)]
    fn add(self, o: Dual<N>) -> Dual<N> {
        let mut du = self.du;
        du.iter_mut().zip(&o.du).for_each(|(a, b)| *a += b);
        Dual {
            re: self.re + o.re,
            du,
        }
    }
}

impl<const N: usize> Sub for Dual<N> {
    type Output = Dual<N>;
    #[inline(always)]
    fn sub(self, o: Dual<N>) -> Dual<N> {
        let mut du = self.du;
        du.iter_mut().zip(&o.du).for_each(|(a, b)| *a -= b);
        Dual {
            re: self.re - o.re,
            du,
        }
    }
}

impl<const N: usize> Mul for Dual<N> {
    type Output = Dual<N>;
    #[inline(always)]
    fn mul(self, o: Dual<N>) -> Dual<N> {
        Dual::lin(self.re * o.re, o.re, &self.du, self.re, &o.du)
    }
}

impl<const N: usize> Div for Dual<N> {
    type Output = Dual<N>;
    #[inline(always)]
    fn div(self, o: Dual<N>) -> Dual<N> {
        let q = self.re / o.re;
        let inv = 1.0 / o.re;
        Dual::lin(q, inv, &self.du, -q * inv, &o.du)
    }
}

impl<const N: usize> Neg for Dual<N> {
    type Output = Dual<N>;
    #[inline(always)]
    fn neg(self) -> Dual<N> {
        Dual::scaled(-self.re, -1.0, &self.du)
    }
}

impl<const N: usize> Add<f64> for Dual<N> {
    type Output = Dual<N>;
    #[inline(always)]
    fn add(self, o: f64) -> Dual<N> {
        Dual {
            re: self.re + o,
            du: self.du,
        }
    }
}

impl<const N: usize> Sub<f64> for Dual<N> {
    type Output = Dual<N>;
    #[inline(always)]
    fn sub(self, o: f64) -> Dual<N> {
        Dual {
            re: self.re - o,
            du: self.du,
        }
    }
}

impl<const N: usize> Mul<f64> for Dual<N> {
    type Output = Dual<N>;
    #[inline(always)]
    fn mul(self, o: f64) -> Dual<N> {
        Dual::scaled(self.re * o, o, &self.du)
    }
}

impl<const N: usize> Div<f64> for Dual<N> {
    type Output = Dual<N>;
    #[inline(always)]
    fn div(self, o: f64) -> Dual<N> {
        Dual::scaled(self.re / o, 1.0 / o, &self.du)
    }
}

impl<const N: usize> Real for Dual<N> {
    fn cst(v: f64) -> Dual<N> {
        Dual {
            re: v,
            du: [0.0; N],
        }
    }
    fn re(self) -> f64 {
        self.re
    }
    #[inline(always)]
    fn exp(self) -> Dual<N> {
        let e = self.re.exp();
        Dual::scaled(e, e, &self.du)
    }
    #[inline(always)]
    fn pow_n(self, n: Dual<N>) -> Dual<N> {
        let v = self.re.pow_n(n.re);
        let dx = if n.re == 1.0 { 1.0 } else { n.re * v / self.re };
        if n.du.iter().all(|d| *d == 0.0) {
            return Dual::scaled(v, dx, &self.du);
        }
        Dual::lin(v, dx, &self.du, v * self.re.ln(), &n.du)
    }
    #[inline(always)]
    fn sqrt(self) -> Dual<N> {
        let s = self.re.sqrt();
        Dual::scaled(s, 0.5 / s, &self.du)
    }
    fn is_zero(self) -> bool {
        self.re == 0.0 && self.du.iter().all(|d| *d == 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `f(a, b) = exp(a / b) a^b - sqrt(a b) + (a - 2) * 3 / 4` against central differences.
    #[test]
    fn derivatives_match_central_differences() {
        fn f<T: Real>(a: T, b: T) -> T {
            (a / b).exp() * a.pow_n(b) - (a * b).sqrt() + (a - 2.0) * 3.0 / 4.0
        }
        let (a, b) = (1.7, 1.3);
        let d = f(Dual::<2>::var(a, 0), Dual::<2>::var(b, 1));
        assert_eq!(d.re, f(a, b));
        let h = 1e-6;
        let da = (f(a + h, b) - f(a - h, b)) / (2.0 * h);
        let db = (f(a, b + h) - f(a, b - h)) / (2.0 * h);
        assert!((d.du[0] - da).abs() < 1e-8 * da.abs(), "{d:?} {da}");
        assert!((d.du[1] - db).abs() < 1e-8 * db.abs(), "{d:?} {db}");
        // at n = 1 the value is the base itself, the derivative in n still v ln v
        let p = Dual::<2>::var(2.5, 0).pow_n(Dual::var(1.0, 1));
        assert_eq!(p.re, 2.5);
        assert!((p.du[0] - 1.0).abs() < 1e-15 && (p.du[1] - 2.5 * 2.5f64.ln()).abs() < 1e-14);
    }
}
