//! Where a simulated pump log's chamber gas starts (PHYSICS.md section 3, "A log that
//! starts in motion"): at rest at the top, from the intake stroke before a log that
//! begins while compressing, from the compression before one that begins while
//! extending, or where the rig says. Never from the force reading.

use super::boyle::BoyleParams;
use crate::model::dual::Real;

/// Where a simulated log's chamber gas starts (PHYSICS.md section 3, "A log that starts
/// in motion"). Never the force reading: with friction in it, the first force over the
/// area put the chamber `F_c / A1` above its state (7.5 kPa at 1.2 N), and a cracking
/// valve kept that gas through the whole first compression.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ChamberStart {
    /// at this gauge pressure at the first sample, Pa: 0 for a log that starts at rest
    /// at the top of a stroke, where the intake holds `P0` ([`ChamberStart::AT_REST`]);
    /// the rig's `[pump] start_chamber_kpa` where it says otherwise
    Gauge(f64),
    /// drawn in at `P0` at the top of the stroke, pump length `d_top` (m), by the intake
    /// stroke before the log, and compressed closed from there to the first sample:
    /// `K = P0 V(d_top)^n` (a log that begins while compressing)
    Intake {
        /// the length at the top of the stroke, m
        d_top: f64,
    },
    /// left at the bottom of the stroke, pump length `d_bottom` (m), by the compression
    /// before the log, and re-expanding: that compression's closed gas `P0 V(d_top)^n`,
    /// capped where the valve opened at the tank plus cracking, `(P_t + dP_c)
    /// V(d_bottom)^n` (a log that begins while extending)
    Reexpansion {
        /// the length at the top of the stroke, m
        d_top: f64,
        /// the length at the bottom of the stroke, m
        d_bottom: f64,
    },
}

impl ChamberStart {
    /// A log that starts at rest at the top of a stroke: the chamber at `P0`.
    pub const AT_REST: ChamberStart = ChamberStart::Gauge(0.0);
}

impl<T: Real> BoyleParams<T> {
    /// The chamber invariant `K = P V(d_0)^n` and the valve's state at the first sample
    /// (length `d0`, chamber volume `v0`, tank `pt` absolute), as `chamber` gives them
    /// (PHYSICS.md section 3, "A log that starts in motion"):
    /// - [`ChamberStart::Gauge`]: `P = P0 + p`, capped at the tank plus cracking, where the
    ///   valve is open (a positive `p` reaching it);
    /// - [`ChamberStart::Intake`]: the gas drawn in at `P0` at `d_top` and compressed closed
    ///   to `d0`, `P = P0 (V(d_top) / V(d0))^n`, the valve open where that reaches
    ///   `P_t + dP_c` (the same test as the simulation's when the valve opens), the chamber then at
    ///   `P_t + dP_c`; from `d_top` itself or above, as `Gauge(0)` (the intake holds `P0`);
    /// - [`ChamberStart::Reexpansion`]: `K = min(P0 V(d_top)^n, (P_t + dP_c) V(d_bottom)^n)`,
    ///   the valve closed, and never below `P0` at `d0` (the intake opens there).
    #[inline(always)]
    pub(super) fn start_chamber(&self, chamber: ChamberStart, d0: f64, v0: T, pt: T) -> (T, bool) {
        let vn = |v: T| v.pow_n(self.n);
        let thr = pt + self.dp_c;
        let chamber = match chamber {
            // at the top itself, as a log at rest there
            ChamberStart::Intake { d_top } if d_top <= d0 => ChamberStart::AT_REST,
            c => c,
        };
        match chamber {
            ChamberStart::Gauge(p) => {
                let p_ch = (self.p0 + p.max(0.0)).min_r(thr).max_r(self.p0);
                let open = p > 0.0 && p_ch.re() >= thr.re();
                (p_ch * vn(v0), open)
            }
            ChamberStart::Intake { d_top } => {
                let k = self.p0 * vn(self.geometry.volume(d_top));
                if (k / vn(v0)).re() >= thr.re() {
                    (thr * vn(v0), true)
                } else {
                    (k, false)
                }
            }
            ChamberStart::Reexpansion { d_top, d_bottom } => {
                let closed = self.p0 * vn(self.geometry.volume(d_top.max(d0)));
                let valve = thr * vn(self.geometry.volume(d_bottom.min(d0)));
                let k = closed.min_r(valve).max_r(self.p0 * vn(v0));
                (k, false)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::pump::{Geometry, Simulation};
    use crate::segment::strokes;

    fn params() -> BoyleParams {
        BoyleParams {
            p0: 101_325.0,
            v_t: 200e-6,
            geometry: Geometry::new(0.014, 0.017, 0.050, 0.056, 1.5e-6),
            f_c: 1.2,
            c_v: 0.0,
            dp_c: 12e3,
            n: 1.2,
            leak_rate: 0.0,
        }
    }

    /// One stroke 104 -> 4 -> 104 mm at 10 mm/s, sampled at 25 Hz.
    fn stroke() -> (Vec<f64>, Vec<f64>) {
        (0..=500)
            .map(|i| {
                let t = i as f64 * 0.04;
                let d = if t < 10.0 {
                    0.104 - 0.01 * t
                } else {
                    0.004 + 0.01 * (t - 10.0)
                };
                (t, d)
            })
            .unzip()
    }

    /// A log cut from inside a stroke, its chamber started from the physics, continues
    /// the whole log's simulation: from inside the closed compression and after the
    /// valve opened (`Intake` from the top of the stroke), and inside the re-expansion
    /// (`Reexpansion` from the bottom), the tank started at the whole log's pressure
    /// there. `Gauge(0)` instead, the chamber at ambient, is off by the gas's force.
    #[test]
    fn a_log_cut_inside_a_stroke_continues_the_whole_logs_simulation() {
        let p = params();
        let (t, d) = stroke();
        let m = strokes::motion(&t, &d);
        let whole = p.simulate(&t, &d, &m, 150e3);
        let knee = whole.knees[0].0;
        // the samples at 80 and 30 mm compressing, and 8 mm extending
        let at = |k: usize| (k, strokes::motion(&t[k..], &d[k..]));
        let cases = [
            (at(60), ChamberStart::Intake { d_top: 0.104 }),
            (at(185), ChamberStart::Intake { d_top: 0.104 }),
            (
                at(260),
                ChamberStart::Reexpansion {
                    d_top: 0.104,
                    d_bottom: 0.004,
                },
            ),
        ];
        assert!(cases[0].0 .0 < knee && cases[1].0 .0 > knee);
        for ((k, mk), start) in cases {
            let mut tail = Simulation::default();
            let run = |start, tail: &mut Simulation| {
                p.simulate_into(&t[k..], &d[k..], &mk, whole.p_tank[k], start, tail);
            };
            run(start, &mut tail);
            for (i, f) in tail.force.iter().enumerate() {
                let want = whole.force[k + i];
                assert!(
                    (f - want).abs() < 1e-6,
                    "{start:?} sample {i}: {f} N against {want} N"
                );
            }
            run(ChamberStart::AT_REST, &mut tail);
            // the gas's force: 4 N at 80 mm, 37 N at 30 mm, 19 N at 8 mm
            assert!((tail.force[0] - whole.force[k]).abs() > 2.0, "{start:?}");
        }
    }
}
