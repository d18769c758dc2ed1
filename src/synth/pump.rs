//! The pump on the tensile tester (PHYSICS.md section 3), simulated stroke by stroke.
//!
//! Closed phases use their exact closed forms (closed chamber `P V^n = const`, isothermal
//! tank leak `P_t - P0 ~ exp(-t/tau)`); the valve-open phase integrates the chamber and
//! tank equations with RK4, stepping onto the area kinks at l1 and l2.

use super::config::{Physics, SynthConfig};
use super::force_terms::Simulated;
use super::integrate::{decay, on_corner, rk4, Recorder};
use super::plan::PumpRun;
use super::truth::{PumpTruth, StrokeTruth};
use super::Channels;
use crate::dataset::Kind;
use crate::effect::sgn;
use crate::units::{KPA, ML, MM};

/// The two-stage pump's geometry in SI: area A(d) and chamber volume V(d).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PumpGeometry {
    /// stage-1 area (d > l1), m^2
    pub a1: f64,
    /// stage-2 area (d <= l2), m^2
    pub a2: f64,
    /// end of stage 2, m
    pub l2: f64,
    /// start of stage 1, m
    pub l1: f64,
    /// dead volume V_c, m^3
    pub v_c: f64,
}

impl PumpGeometry {
    /// A(d): A2 for d <= l2, A1 for d > l1, linear in between, m^2.
    pub fn area(&self, d: f64) -> f64 {
        if d <= self.l2 {
            self.a2
        } else if d > self.l1 {
            self.a1
        } else {
            self.a2 + (self.a1 - self.a2) * (d - self.l2) / (self.l1 - self.l2)
        }
    }

    /// V(d) = V_c + integral_0^d A(s) ds, m^3.
    pub fn volume(&self, d: f64) -> f64 {
        let (a1, a2, l1, l2) = (self.a1, self.a2, self.l1, self.l2);
        let d = d.max(0.0);
        let v = if d <= l2 {
            a2 * d
        } else if d <= l1 {
            a2 * d + (a1 - a2) * (d - l2).powi(2) / (2.0 * (l1 - l2))
        } else {
            a2 * l2 + 0.5 * (a1 + a2) * (l1 - l2) + a1 * (d - l1)
        };
        self.v_c + v
    }
}

/// The pump's resolved parameters, SI.
struct Pump {
    g: PumpGeometry,
    p0: f64,
    v_t: f64,
    d_max: f64,
    d_min: f64,
    ph: Physics,
}

impl Pump {
    /// F = (P - P0) A(d) + F_c sgn(v) + c_v v, v = -dd/dt (compression positive).
    fn force(&self, p: f64, d: f64, v: f64) -> f64 {
        let sgn = sgn(v);
        (p - self.p0) * self.g.area(d) + self.ph.f_c * sgn + self.ph.c_v * v
    }

    /// dP_t/dt with the check valve open (P = P_t + dP_c), the pump at d moving at dd/dt.
    fn open_rate(&self, p_t: f64, d: f64, dd: f64) -> f64 {
        let n = self.ph.n;
        let p = p_t + self.ph.dp_c;
        let v = self.g.volume(d);
        let dv = self.g.area(d) * dd;
        let leak = (p_t - self.p0) / self.ph.tau;
        let q = (-n * p * dv / v + leak) / (n / v + 1.0 / self.v_t);
        q / self.v_t - leak
    }

    /// Closed-chamber pressure during compression from P0 at d_max.
    fn closed_compression(&self, d: f64) -> f64 {
        self.p0 * (self.g.volume(self.d_max) / self.g.volume(d)).powf(self.ph.n)
    }
}

/// The pump geometry of the true rig of `cfg`.
pub(crate) fn geometry(cfg: &SynthConfig) -> PumpGeometry {
    let r = &cfg.truth;
    let area = |bore_mm: f64| std::f64::consts::PI * (0.5 * bore_mm * MM).powi(2);
    PumpGeometry {
        a1: area(r.pump_bore1_mm),
        a2: area(r.pump_bore2_mm),
        l2: r.pump_l2_mm * MM,
        l1: r.pump_l1_mm * MM,
        v_c: cfg.physics(Kind::Pump).dead_volume,
    }
}

/// One pump log, noise-free: sample times, channels (Extension, Load, Tank pressure) and
/// the stroke truth.
pub(crate) fn simulate(cfg: &SynthConfig, run: &PumpRun) -> Simulated<PumpTruth> {
    simulate_stepped(cfg, run, 1.0)
}

/// One run of the pump: what every phase of a stroke needs beside the recorder.
struct Stroker<'a> {
    pump: Pump,
    plan: &'a super::plan::PumpPlan,
    /// compression speed, m/s
    speed: f64,
    /// time of one compression or extension, s
    stroke_time: f64,
    /// RK4 step, s
    h: f64,
    /// the hidden force terms, N
    terms: super::force_terms::ForceTerms,
    /// the hidden tank-pressure terms, kPa
    p_terms: super::force_terms::ForceTerms,
}

/// What a compression leaves: the knee (when the valve opened), the tank and the chamber
/// pressures at the bottom, Pa absolute.
struct Bottom {
    knee: Option<f64>,
    p_t: f64,
    p_chamber: f64,
}

impl Stroker<'_> {
    /// One sample at time `ts` of stroke `s`: extension, load (the tester's sign: tension
    /// +) and the measured tank pressure, from the pump's force at chamber pressure `p`,
    /// length `d`, compression speed `v` and tank pressure `pt` (Pa absolute), with the
    /// hidden terms evaluated on that true state.
    #[allow(clippy::too_many_arguments)]
    fn sample(&self, f: f64, ts: f64, s: usize, d: f64, p: f64, v: f64, pt: f64) -> Vec<f64> {
        let (p0, d_max) = (self.pump.p0, self.pump.d_max);
        let (f, pt) = if self.terms.is_empty() && self.p_terms.is_empty() {
            (f, pt)
        } else {
            let x = crate::effect_file::vars::sample(
                d,
                -v,
                p - p0,
                pt - p0,
                ts,
                s as f64,
                self.pump.g.area(d),
            );
            (f + self.terms.at(&x), pt + self.p_terms.at(&x) * KPA)
        };
        vec![d - d_max, -f, pt - p0]
    }

    /// At rest at `d` from `t0` to `t_end`, the chamber at P0 (no force), the tank leaking
    /// from `pt0`; samples are labelled stroke `s`.
    fn rest(&self, rec: &mut Recorder, (t0, t_end): (f64, f64), pt0: f64, d: f64, s: usize) {
        let (p0, tau) = (self.pump.p0, self.pump.ph.tau);
        rec.fill_until(t_end, |ts| {
            let pt = decay(pt0, p0, ts - t0, tau);
            self.sample(0.0, ts, s, d, p0, 0.0, pt)
        });
    }

    /// The compression of stroke `s` from `tc`, the tank at `ptc`: closed until the check
    /// valve opens at the knee (the closed chamber reaches the leaking tank plus the
    /// cracking pressure), then chamber and tank together by RK4, stepping onto the area
    /// kinks.
    fn compress(&self, rec: &mut Recorder, s: usize, tc: f64, ptc: f64) -> Bottom {
        let pump = &self.pump;
        let (p0, d_max, speed, tau) = (pump.p0, pump.d_max, self.speed, pump.ph.tau);
        let t_bottom = tc + self.stroke_time;
        let d_of = |ts: f64| d_max - speed * (ts - tc);
        let gap = |ts: f64| {
            pump.closed_compression(d_of(ts)) - decay(ptc, p0, ts - tc, tau) - pump.ph.dp_c
        };
        let knee = if gap(t_bottom) < 0.0 {
            None
        } else if gap(tc) >= 0.0 {
            Some(tc)
        } else {
            let (mut lo, mut hi) = (tc, t_bottom);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if gap(mid) >= 0.0 {
                    hi = mid
                } else {
                    lo = mid
                }
                if hi - lo < 1e-13 {
                    break;
                }
            }
            Some(hi)
        };
        // the speed a sample sees: none on the corner where the compression starts
        let v_at = |ts: f64| {
            if on_corner(ts, tc, self.plan.sample_hz) {
                0.0
            } else {
                speed
            }
        };
        rec.fill_until(knee.unwrap_or(t_bottom), |ts| {
            let (d, v) = (d_of(ts), v_at(ts));
            let (p, pt) = (pump.closed_compression(d), decay(ptc, p0, ts - tc, tau));
            self.sample(pump.force(p, d, v), ts, s, d, p, v, pt)
        });
        let Some(tk) = knee else {
            return Bottom {
                knee,
                p_t: decay(ptc, p0, self.stroke_time, tau),
                p_chamber: pump.closed_compression(pump.d_min),
            };
        };
        let kinks = [
            tc + (d_max - pump.g.l1) / speed,
            tc + (d_max - pump.g.l2) / speed,
        ];
        let rate = |ts: f64, y: &[f64; 1]| [pump.open_rate(y[0], d_of(ts), -speed)];
        let mut cur = (tk, [decay(ptc, p0, tk - tc, tau)]);
        rec.fill_until(t_bottom, |ts| {
            cur = (ts, rk4(&rate, cur.0, cur.1, ts, self.h, &kinks));
            let (d, v) = (d_of(ts), v_at(ts));
            let p = cur.1[0] + pump.ph.dp_c;
            self.sample(pump.force(p, d, v), ts, s, d, p, v, cur.1[0])
        });
        let p_t = rk4(&rate, cur.0, cur.1, t_bottom, self.h, &kinks)[0];
        Bottom {
            knee,
            p_t,
            p_chamber: p_t + pump.ph.dp_c,
        }
    }

    /// The rest at the bottom from `tb`: with the valve open the chamber follows the
    /// leaking tank (RK4), else it holds its pressure while the tank leaks. Returns the
    /// tank and the chamber pressures at its end.
    fn rest_bottom(&self, rec: &mut Recorder, s: usize, tb: f64, bottom: &Bottom) -> (f64, f64) {
        let pump = &self.pump;
        let (p0, d_min, tau) = (pump.p0, pump.d_min, pump.ph.tau);
        let t_end = tb + self.plan.dwell_bottom_s;
        if bottom.knee.is_some() {
            let rate = |_ts: f64, y: &[f64; 1]| [pump.open_rate(y[0], d_min, 0.0)];
            let mut cur = (tb, [bottom.p_t]);
            rec.fill_until(t_end, |ts| {
                cur = (ts, rk4(&rate, cur.0, cur.1, ts, self.h, &[]));
                let p = cur.1[0] + pump.ph.dp_c;
                self.sample(pump.force(p, d_min, 0.0), ts, s, d_min, p, 0.0, cur.1[0])
            });
            let p_t = rk4(&rate, cur.0, cur.1, t_end, self.h, &[])[0];
            (p_t, p_t + pump.ph.dp_c)
        } else {
            let p = bottom.p_chamber;
            rec.fill_until(t_end, |ts| {
                let pt = decay(bottom.p_t, p0, ts - tb, tau);
                self.sample(pump.force(p, d_min, 0.0), ts, s, d_min, p, 0.0, pt)
            });
            (decay(bottom.p_t, p0, self.plan.dwell_bottom_s, tau), p)
        }
    }

    /// The extension from `te`: the check valve closes, the chamber gas re-expands from
    /// `p_ch_end` down to P0 while the tank leaks from `pte`. Returns the tank pressure at
    /// its end.
    fn extend(&self, rec: &mut Recorder, s: usize, te: f64, pte: f64, p_ch_end: f64) -> f64 {
        let pump = &self.pump;
        let (p0, d_min, tau) = (pump.p0, pump.d_min, pump.ph.tau);
        let v_bottom = pump.g.volume(d_min);
        let expand = |d: f64| (p_ch_end * (v_bottom / pump.g.volume(d)).powf(pump.ph.n)).max(p0);
        rec.fill_until(te + self.stroke_time, |ts| {
            let d = d_min + self.speed * (ts - te);
            let v = if on_corner(ts, te, self.plan.sample_hz) {
                0.0
            } else {
                -self.speed
            };
            let (p, pt) = (expand(d), decay(pte, p0, ts - te, tau));
            self.sample(pump.force(p, d, v), ts, s, d, p, v, pt)
        });
        decay(pte, p0, self.stroke_time, tau)
    }
}

/// [`simulate`] with the integration step multiplied by `step` (the step-halving check).
pub(crate) fn simulate_stepped(
    cfg: &SynthConfig,
    run: &PumpRun,
    step: f64,
) -> Simulated<PumpTruth> {
    let r = &cfg.truth;
    let pump = Pump {
        g: geometry(cfg),
        p0: r.p0_kpa * KPA,
        v_t: r.tank_volume_ml * ML,
        d_max: r.pump_d_max_mm * MM,
        d_min: r.pump_d_min_mm * MM,
        ph: cfg.physics(Kind::Pump),
    };
    let plan = &cfg.pump;
    let (p0, d_max, d_min, tau) = (pump.p0, pump.d_max, pump.d_min, pump.ph.tau);
    let speed = run.speed_mm_s * MM;
    let compile = super::force_terms::ForceTerms::compile_as;
    let sim = Stroker {
        stroke_time: (d_max - d_min) / speed,
        // Steps of at most 1 ms and 0.01 mm of travel: far finer than the dynamics (see
        // the step-halving test).
        h: step * (1e-3f64).min(1e-5 / speed),
        speed,
        plan,
        terms: compile("--force-term", &cfg.force_terms).unwrap_or_default(),
        p_terms: compile("--pressure-term", &cfg.pressure_terms).unwrap_or_default(),
        pump,
    };
    let mut rec = Recorder::new(plan.sample_hz, 3);
    let mut t = 0.0;
    let mut p_t = p0 + run.p_start_kpa * KPA;
    let mut strokes = Vec::new();
    let mut reached = false;
    for s in 0..plan.max_strokes {
        // rest at the top, chamber at P0, tank leaking
        let dwell = if s == 0 {
            plan.lead_s
        } else {
            plan.dwell_top_s
        };
        // the fitters count a stroke from its compression: the rest before it is the last one's
        sim.rest(&mut rec, (t, t + dwell), p_t, d_max, s.saturating_sub(1));
        t += dwell;
        p_t = decay(p_t, p0, dwell, tau);
        let (tc, ptc) = (t, p_t);
        let bottom = sim.compress(&mut rec, s, tc, ptc);
        t = tc + sim.stroke_time;
        let (pte, p_ch_end) = sim.rest_bottom(&mut rec, s, t, &bottom);
        t += plan.dwell_bottom_s;
        p_t = sim.extend(&mut rec, s, t, pte, p_ch_end);
        t += sim.stroke_time;
        let d_of = |ts: f64| d_max - speed * (ts - tc);
        strokes.push(StrokeTruth {
            t_start_s: tc,
            t_bottom_s: tc + sim.stroke_time,
            t_end_s: t,
            p_tank_start_kpa: (ptc - p0) / KPA,
            p_tank_end_kpa: (p_t - p0) / KPA,
            knee_d_mm: bottom.knee.map(|tk| d_of(tk) / MM),
            knee_t_s: bottom.knee,
        });
        if p_t - p0 >= plan.target_kpa * KPA {
            reached = true;
            break;
        }
    }
    // a last rest at the top, its final sample included
    let t_end = t + plan.dwell_top_s.max(1.0 / plan.sample_hz);
    let last = strokes.len().saturating_sub(1);
    sim.rest(
        &mut rec,
        (t, t_end + 0.5 / plan.sample_hz),
        p_t,
        d_max,
        last,
    );
    let p_end = decay(p_t, p0, rec.t.last().copied().unwrap_or(t) - t, tau);
    sim.terms.defined()?;
    sim.p_terms.defined()?;
    let mut ch = rec.ch.into_iter();
    let channels = Channels {
        extension: ch.next().unwrap_or_default(),
        load: ch.next().unwrap_or_default(),
        p_tank: ch.next().unwrap_or_default(),
        valve: Vec::new(),
    };
    Ok((
        rec.t,
        channels,
        PumpTruth {
            strokes,
            p_end_kpa: (p_end - p0) / KPA,
            reached_target: reached,
            start_in_motion_mm: None,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn volume_integrates_area() {
        let g = PumpGeometry {
            a1: 1.5e-4,
            a2: 2.3e-4,
            l2: 0.05,
            l1: 0.056,
            v_c: 1e-6,
        };
        let mut v = g.v_c;
        let n = 200_000;
        let dx = 0.104 / n as f64;
        for i in 0..n {
            v += g.area((i as f64 + 0.5) * dx) * dx;
        }
        assert!(
            (v - g.volume(0.104)).abs() < 1e-12,
            "{v} {}",
            g.volume(0.104)
        );
    }

    #[test]
    fn halving_the_step_changes_nothing_that_matters() {
        // h scales with the sampling rate only through the grid; compare the open-phase
        // integration at the default step with one at a quarter of it.
        let cfg = SynthConfig::default().with_effect(crate::model::effects::Effect::Leak, &[50.0]);
        let run = PumpRun {
            speed_mm_s: 10.0,
            p_start_kpa: 0.0,
        };
        let pump = Pump {
            g: geometry(&cfg),
            p0: 101_325.0,
            v_t: 200e-6,
            d_max: 0.104,
            d_min: 0.004,
            ph: cfg.physics(Kind::Pump),
        };
        let speed = run.speed_mm_s * MM;
        let rate = |ts: f64, y: &[f64; 1]| [pump.open_rate(y[0], 0.06 - speed * ts, -speed)];
        let t1 = 0.056 / speed;
        let kinks = [(0.06 - 0.056) / speed, (0.06 - 0.05) / speed];
        let coarse = rk4(&rate, 0.0, [250e3], t1, 1e-3, &kinks)[0];
        let fine = rk4(&rate, 0.0, [250e3], t1, 0.25e-3, &kinks)[0];
        // pressure noise is 150 Pa; the step error must be far below 1e-3 of it
        assert!((coarse - fine).abs() < 0.15, "{coarse} {fine}");
    }

    #[test]
    fn baseline_obeys_boyle() {
        let cfg = SynthConfig::default();
        let run = PumpRun {
            speed_mm_s: 10.0,
            p_start_kpa: 0.0,
        };
        let (t, ch, tr) = simulate(&cfg, &run).unwrap();
        let g = geometry(&cfg);
        let (p0, v_t, d_max, d_min) = (101_325.0, 200e-6, 0.104, 0.004);
        // about 25 strokes to 225 kPa, as in the paper
        assert!(
            tr.reached_target && (20..=30).contains(&tr.strokes.len()),
            "{} strokes",
            tr.strokes.len()
        );
        // per stroke, P_end (V_t + V(d_min)) = P_start V_t + P0 V(d_max), isothermal, no leak
        for s in &tr.strokes {
            let (ps, pe) = (s.p_tank_start_kpa * KPA + p0, s.p_tank_end_kpa * KPA + p0);
            let want = (ps * v_t + p0 * g.volume(d_max)) / (v_t + g.volume(d_min));
            assert!((pe - want).abs() < 1e-3, "{pe} vs {want}");
            let knee = s.knee_d_mm.unwrap() * MM;
            assert!((p0 * g.volume(d_max) / g.volume(knee) - ps).abs() < 1e-3);
        }
        // closed valve: F = (P0 V(d_max)/V(d) - P0) A(d), Load = -F
        let s1 = &tr.strokes[3];
        for (i, ti) in t.iter().enumerate() {
            if *ti > s1.t_start_s && *ti < s1.knee_t_s.unwrap() {
                let d = d_max + ch.extension[i];
                let f = (p0 * g.volume(d_max) / g.volume(d) - p0) * g.area(d);
                assert!(
                    (-ch.load[i] - f).abs() < 1e-9,
                    "t {ti}: {} vs {f}",
                    -ch.load[i]
                );
            }
        }
    }
}
