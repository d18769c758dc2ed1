//! The paper's data-driven pump model (its eq. 4 and the lumped pump force, PHYSICS.md
//! section 3), SI units (d in m, force in N).
//!
//! Closed valve, piecewise in d:
//! `m1 d + b1` for `d > l1`, `m2 d + b2` for `l2 < d <= l1`, `c1 d^2 + c2 d + c3` for `d <= l2`.
//! Once the valve opens at `d_C`, `F = F_closed(d_C) (c4 d^2 + c5 d + c6)`, where `d_C`
//! solves `F_closed(d_C) = P_t,gauge A(d_C)` for the stroke's tank pressure.
//! While extending the pump only rubs: a constant `F_ext`.

use super::geometry::Geometry;

/// Coefficients of the stage-wise model, SI (`m1` N/m, `c1` N/m^2, `c4` 1/m^2, ...).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stagewise {
    /// end of stage 2, m
    pub l2: f64,
    /// start of stage 1, m
    pub l1: f64,
    /// `[m1, b1, m2, b2, c1, c2, c3]`
    pub closed: [f64; 7],
    /// `[c4, c5, c6]`
    pub open: [f64; 3],
    /// force while extending, N
    pub f_ext: f64,
    /// the active area `A(d)` used in the knee condition (rig bores, these l1 and l2)
    pub geometry: Geometry,
    /// the longest pump length, where strokes start, m
    pub d_max: f64,
    /// the shortest length a knee is searched down to, m
    pub d_min: f64,
}

impl Stagewise {
    /// Closed-valve force `F_closed(d)`, N (eq. 4).
    pub fn f_closed(&self, d: f64) -> f64 {
        let c = &self.closed;
        if d > self.l1 {
            c[0] * d + c[1]
        } else if d > self.l2 {
            c[2] * d + c[3]
        } else {
            (c[4] * d + c[5]) * d + c[6]
        }
    }

    /// `dF_closed/dd`, N/m.
    pub fn df_closed(&self, d: f64) -> f64 {
        let c = &self.closed;
        if d > self.l1 {
            c[0]
        } else if d > self.l2 {
            c[2]
        } else {
            2.0 * c[4] * d + c[5]
        }
    }

    /// The open-valve shape `c4 d^2 + c5 d + c6`.
    pub fn shape(&self, d: f64) -> f64 {
        (self.open[0] * d + self.open[1]) * d + self.open[2]
    }

    /// The knee `d_C` for a tank gauge pressure `p` (Pa): the first length, coming down
    /// from `d_max`, where `F_closed(d) >= p A(d)`; None when the valve stays closed.
    pub fn knee(&self, p: f64) -> Option<f64> {
        let g = |d: f64| self.f_closed(d) - p * self.geometry.area(d);
        let steps = 2000;
        let h = (self.d_max - self.d_min) / steps as f64;
        if g(self.d_max) >= 0.0 {
            return Some(self.d_max);
        }
        let mut hi = self.d_max;
        for k in 1..=steps {
            let lo = self.d_max - h * k as f64;
            if g(lo) >= 0.0 {
                // bisect on [lo, hi]: g(lo) >= 0 > g(hi)
                let (mut a, mut b) = (lo, hi);
                for _ in 0..60 {
                    let m = 0.5 * (a + b);
                    if g(m) >= 0.0 {
                        a = m
                    } else {
                        b = m
                    }
                }
                return Some(0.5 * (a + b));
            }
            hi = lo;
        }
        None
    }

    /// Compression force at `d` with the valve opening at `knee`.
    pub fn compression(&self, d: f64, knee: Option<f64>) -> f64 {
        match knee {
            Some(dc) if d < dc => self.f_closed(dc) * self.shape(d),
            _ => self.f_closed(d),
        }
    }

    /// `dF/dd` of [`Stagewise::compression`].
    pub fn dcompression_dd(&self, d: f64, knee: Option<f64>) -> f64 {
        match knee {
            Some(dc) if d < dc => self.f_closed(dc) * (2.0 * self.open[0] * d + self.open[1]),
            _ => self.df_closed(d),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_knee_solves_the_valve_condition() {
        let s = Stagewise {
            l2: 0.05,
            l1: 0.056,
            closed: [-300.0, 31.0, -1500.0, 98.0, 20_000.0, -3500.0, 150.0],
            open: [0.0, 0.0, 1.0],
            f_ext: 0.0,
            geometry: Geometry::new(0.014, 0.017, 0.05, 0.056, 0.0),
            d_max: 0.104,
            d_min: 0.004,
        };
        let p = 150e3;
        let dc = s.knee(p).unwrap();
        assert!(
            (s.f_closed(dc) - p * s.geometry.area(dc)).abs() < 1e-6,
            "{dc}"
        );
        assert!(s.knee(1e9).is_none());
        let h = 1e-7;
        for d in [0.03, 0.053, 0.07] {
            let fd = (s.compression(d + h, Some(dc)) - s.compression(d - h, Some(dc))) / (2.0 * h);
            assert!(
                (fd - s.dcompression_dd(d, Some(dc))).abs() < 1e-4 * fd.abs().max(1.0),
                "{d}"
            );
        }
    }
}
