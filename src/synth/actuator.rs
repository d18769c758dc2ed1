//! The actuator on the tensile tester, quasi-static (PHYSICS.md section 4).
//!
//! Valve shut at d = 0 (the tank alone, isothermal, leaking), the valve opens and the tank
//! equalises isothermally with the dead volume, a short hold, then a constant-speed
//! extension to d_max with tank and actuator as one volume of index n, and a rest. The
//! actuator's seal leaks (`actuator-leak`) only once the valve is open.

use super::config::SynthConfig;
use super::force_terms::Simulated;
use super::integrate::{decay, on_corner, rk4, Recorder};
use super::truth::ActuatorTruth;
use super::Channels;
use crate::dataset::Kind;
use crate::effect::sgn;
use crate::units::{KPA, ML, MM};

/// One actuator log, noise-free, starting from tank gauge pressure `p_t0_kpa` and
/// extending at `speed_mm_s`: sample times, channels (Extension, Load, Tank pressure,
/// Valve) and its events.
pub(crate) fn simulate(
    cfg: &SynthConfig,
    p_t0_kpa: f64,
    speed_mm_s: f64,
) -> Simulated<ActuatorTruth> {
    simulate_stepped(cfg, p_t0_kpa, speed_mm_s, 1.0)
}

/// [`simulate`] with the integration step multiplied by `step` (the step-halving check).
pub(crate) fn simulate_stepped(
    cfg: &SynthConfig,
    p_t0_kpa: f64,
    speed_mm_s: f64,
    step: f64,
) -> Simulated<ActuatorTruth> {
    let r = &cfg.truth;
    let plan = &cfg.actuator;
    let ph = cfg.physics(Kind::Actuator);
    let p0 = r.p0_kpa * KPA;
    let v_t = r.tank_volume_ml * ML;
    let v_d = ph.dead_volume;
    let a_pa = std::f64::consts::PI * (0.5 * r.actuator_bore_mm * MM).powi(2);
    let d0 = r.actuator_d0_mm * MM;
    let d_max = r.actuator_d_max_mm * MM;
    let speed = speed_mm_s * MM;
    let (n, tau, tau_a) = (ph.n, ph.tau, ph.tau_a);
    // F = (P - P0) A_pa - F_c sgn(dd/dt) - c_v dd/dt, pushing positive; logged Load = -F
    let force = |p: f64, dd: f64| (p - p0) * a_pa - ph.f_c * sgn(dd) - ph.c_v * dd;
    // chamber equation of the joined volume V = V_t + V_d + A_pa d (the valve open), the
    // tank's leak qdot = -(P - P0) V_t / tau and the seal's -(P - P0) V_t / tau_a
    let rate = |d: f64, dd: f64, p: f64| {
        let v = v_t + v_d + a_pa * d;
        n / v * (-(p - p0) * v_t / tau - (p - p0) * v_t / tau_a - p * a_pa * dd)
    };
    let h = step * (1e-3f64).min(1e-5 / speed);
    let mut rec = Recorder::new(plan.sample_hz, 4);
    // the hidden force and pressure terms, from the true state; the actuator's chamber and
    // tank are one volume once the valve is open (P_c = P_t), the chamber at P0 before
    let compile = super::force_terms::ForceTerms::compile_as;
    let terms = compile("--force-term", &cfg.force_terms).unwrap_or_default();
    let p_terms = compile("--pressure-term", &cfg.pressure_terms).unwrap_or_default();
    let row = |ts: f64, d: f64, dd: f64, f: f64, p: f64, valve: f64| {
        let (f, p_meas) = if terms.is_empty() && p_terms.is_empty() {
            (f, p)
        } else {
            let p_c = if valve > 0.0 { p } else { p0 };
            let x = crate::effect_file::vars::sample(d, dd, p_c - p0, p - p0, ts, 0.0, a_pa);
            (f + terms.at(&x), p + p_terms.at(&x) * KPA)
        };
        vec![d - d0, -f, p_meas - p0, valve]
    };

    // valve shut: the tank alone
    let p_start = p0 + p_t0_kpa * KPA;
    let t_open = plan.shut_s;
    rec.fill_until(t_open, |ts| {
        row(ts, 0.0, 0.0, 0.0, decay(p_start, p0, ts, tau), 0.0)
    });
    let p_open = decay(p_start, p0, t_open, tau);
    let p_eq = (p_open * v_t + p0 * v_d) / (v_t + v_d);

    // hold at d = 0, valve open
    let t_extend = t_open + plan.hold_s;
    let hold_rate = |_t: f64, y: &[f64; 1]| [rate(0.0, 0.0, y[0])];
    let mut cur = (t_open, [p_eq]);
    rec.fill_until(t_extend, |ts| {
        cur = (ts, rk4(&hold_rate, cur.0, cur.1, ts, h, &[]));
        row(ts, 0.0, 0.0, force(cur.1[0], 0.0), cur.1[0], 1.0)
    });
    let p_ext = rk4(&hold_rate, cur.0, cur.1, t_extend, h, &[]);

    // constant-speed extension to d_max
    let t_stop = t_extend + d_max / speed;
    let d_of = |ts: f64| speed * (ts - t_extend);
    let ext_rate = |ts: f64, y: &[f64; 1]| [rate(d_of(ts), speed, y[0])];
    let mut cur = (t_extend, p_ext);
    rec.fill_until(t_stop, |ts| {
        cur = (ts, rk4(&ext_rate, cur.0, cur.1, ts, h, &[]));
        // a sample on the corner where the extension starts is still at rest
        let v = if on_corner(ts, t_extend, plan.sample_hz) {
            0.0
        } else {
            speed
        };
        row(ts, d_of(ts), v, force(cur.1[0], v), cur.1[0], 1.0)
    });
    let p_stop = rk4(&ext_rate, cur.0, cur.1, t_stop, h, &[]);

    // rest at d_max, its final sample included
    let tail_rate = |_t: f64, y: &[f64; 1]| [rate(d_max, 0.0, y[0])];
    let mut cur = (t_stop, p_stop);
    let t_end = t_stop + plan.tail_s.max(1.0 / plan.sample_hz);
    rec.fill_until(t_end + 0.5 / plan.sample_hz, |ts| {
        cur = (ts, rk4(&tail_rate, cur.0, cur.1, ts, h, &[]));
        row(ts, d_max, 0.0, force(cur.1[0], 0.0), cur.1[0], 1.0)
    });

    terms.defined()?;
    p_terms.defined()?;
    let truth = ActuatorTruth {
        t_open_s: t_open,
        p_open_kpa: (p_open - p0) / KPA,
        p_eq_kpa: (p_eq - p0) / KPA,
        t_extend_s: t_extend,
        t_stop_s: t_stop,
    };
    Ok((rec.t, channels(rec.ch), truth))
}

/// The recorded columns as the actuator log's channels: extension, load, tank pressure,
/// valve.
fn channels(columns: Vec<Vec<f64>>) -> Channels {
    let mut ch = columns.into_iter();
    let mut next = || ch.next().unwrap_or_default();
    Channels {
        extension: next(),
        load: next(),
        p_tank: next(),
        valve: next(),
    }
}
