//! The pump's geometry (PHYSICS.md section 3): active area `A(d)` and chamber volume
//! `V(d) = V_c + integral_0^d A(s) ds`, SI units (m, m^2, m^3), over any [`Real`]
//! (`f64`, or dual numbers carrying the derivatives with respect to the parameters).

use crate::model::dual::Real;
use std::f64::consts::PI;

/// Two-stage telescoping piston: stage-2 bore for `d <= l2`, stage-1 bore for `d > l1`,
/// area linear in `d` between them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry<T = f64> {
    /// stage-1 area A1 (d > l1), m^2
    pub a1: T,
    /// stage-2 area A2 (d <= l2), m^2
    pub a2: T,
    /// end of stage 2, m
    pub l2: T,
    /// start of stage 1, m
    pub l1: T,
    /// dead volume V_c, m^3
    pub v_c: T,
}

impl Geometry {
    /// The rig's nominal geometry (`rig.toml`), with no dead volume.
    pub fn nominal(rig: &crate::rig::Rig) -> Geometry {
        Geometry::new(
            rig.pump_bore1,
            rig.pump_bore2,
            rig.pump_l2,
            rig.pump_l1,
            0.0,
        )
    }

    /// From bores (m), transition points (m, `l2 < l1`) and dead volume (m^3).
    pub fn new(bore1: f64, bore2: f64, l2: f64, l1: f64, v_c: f64) -> Geometry {
        Geometry {
            a1: PI * bore1 * bore1 / 4.0,
            a2: PI * bore2 * bore2 / 4.0,
            l2,
            l1,
            v_c,
        }
    }

    /// `dA/dd`, m (zero outside the transition).
    pub fn darea_dd(&self, d: f64) -> f64 {
        if d <= self.l2 || d > self.l1 {
            0.0
        } else {
            (self.a1 - self.a2) / (self.l1 - self.l2)
        }
    }

    fn swept(&self, d: f64) -> f64 {
        self.swept_r(d)
    }

    /// The length `d` at which the chamber volume is `v` (inverse of [`Geometry::volume`]).
    pub fn d_of_volume(&self, v: f64) -> f64 {
        let s = v - self.v_c;
        let s2 = self.a2 * self.l2;
        let s1 = self.swept(self.l1);
        if s <= s2 {
            s / self.a2
        } else if s <= s1 {
            // a2 (l2 + x) + k x^2 / 2 = s, k = (a1 - a2) / (l1 - l2)
            let k = (self.a1 - self.a2) / (self.l1 - self.l2);
            let c = s - s2;
            let x = if k.abs() < 1e-300 {
                c / self.a2
            } else {
                // stable root of k/2 x^2 + a2 x - c = 0
                2.0 * c / (self.a2 + (self.a2 * self.a2 + 2.0 * k * c).max(0.0).sqrt())
            };
            self.l2 + x
        } else {
            self.l1 + (s - s1) / self.a1
        }
    }
}

impl<T: Real> Geometry<T> {
    /// Active area `A(d)`, m^2.
    #[inline(always)]
    pub fn area(&self, d: f64) -> T {
        if d <= self.l2.re() {
            self.a2
        } else if d > self.l1.re() {
            self.a1
        } else {
            self.a2 + (self.a1 - self.a2) * -(self.l2 - d) / (self.l1 - self.l2)
        }
    }

    /// Chamber volume `V(d) = V_c + integral_0^d A`, m^3. Below `d = 0` the stage-2 area continues.
    #[inline(always)]
    pub fn volume(&self, d: f64) -> T {
        self.v_c + self.swept_r(d)
    }

    #[inline(always)]
    fn swept_r(&self, d: f64) -> T {
        if d <= self.l2.re() {
            self.a2 * d
        } else if d <= self.l1.re() {
            let x = -(self.l2 - d);
            self.a2 * d + (self.a1 - self.a2) * 0.5 * x * x / (self.l1 - self.l2)
        } else {
            let v1 = self.a2 * self.l1 + (self.a1 - self.a2) * 0.5 * (self.l1 - self.l2);
            v1 + self.a1 * -(self.l1 - d)
        }
    }

    /// The value of every field (the derivatives dropped).
    pub fn re(&self) -> Geometry {
        Geometry {
            a1: self.a1.re(),
            a2: self.a2.re(),
            l2: self.l2.re(),
            l1: self.l1.re(),
            v_c: self.v_c.re(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g() -> Geometry {
        Geometry::new(0.014, 0.017, 0.050, 0.056, 1.5e-6)
    }

    #[test]
    fn volume_is_the_integral_of_the_area() {
        let g = g();
        let n = 20_000;
        let mut v = g.v_c;
        for i in 0..n {
            let d = 0.104 * (i as f64 + 0.5) / n as f64;
            v += g.area(d) * 0.104 / n as f64;
        }
        assert!(
            (v - g.volume(0.104)).abs() < 1e-12,
            "{v} {}",
            g.volume(0.104)
        );
    }

    #[test]
    fn d_of_volume_inverts_volume() {
        let g = g();
        for i in 0..=104 {
            let d = i as f64 * 1e-3;
            assert!((g.d_of_volume(g.volume(d)) - d).abs() < 1e-12, "{d}");
        }
    }

    #[test]
    fn darea_matches_central_differences() {
        let g = g();
        for d in [0.03, 0.052, 0.0555, 0.08] {
            let h = 1e-7;
            let fd = (g.area(d + h) - g.area(d - h)) / (2.0 * h);
            assert!(
                (fd - g.darea_dd(d)).abs() < 1e-9 * g.a2 / h.max(1e-3),
                "{d}"
            );
        }
    }
}
