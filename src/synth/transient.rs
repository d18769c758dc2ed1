//! The valve-step force transient (PHYSICS.md section 5, the paper's eqs. 7 and 8).
//!
//! `k1 delta'' + k2 delta' + k3 delta = s_v(t)` with `k3 = 1`, `s_v` the valve command
//! delayed by `tau_d`; the load cell sees `F = F_static(d_hold) * m(t)` where `m = delta`,
//! or `m = H(s) delta` with the line resonance `H = w_r^2 / (s^2 + 2 zeta_r w_r s + w_r^2)`.
//! The tank pressure stays at P_t0 (the actuator is held, the dead volume and leak do not
//! apply to this test). A hidden force term (`synth --force-term`) adds to `F` in the
//! simulation's own state: `d = d_hold`, `v = 0`, `P_t = P_t0`, `P_c` 0 gauge before the
//! command and `P_t0` after (one volume with the tank), `t`, `stroke = 0`, `A = A_pa`.

use super::config::SynthConfig;
use super::force_terms::{ForceTerms, Simulated};
use super::integrate::{rk4, Recorder};
use super::truth::TransientTruth;
use super::Channels;
use crate::dataset::Kind;
use crate::units::{KPA, ML, MM};
use std::f64::consts::PI;

/// One transient log, noise-free, at tank gauge pressure `p_t0_kpa`: sample times,
/// channels (Load, Valve, Tank pressure; no Extension) and its dynamics, or the first
/// sample where a hidden force term is not finite.
pub(crate) fn simulate(cfg: &SynthConfig, p_t0_kpa: f64) -> Simulated<TransientTruth> {
    let terms = ForceTerms::compile(&cfg.force_terms).unwrap_or_default();
    let (t, ch, truth) = simulate_stepped(cfg, p_t0_kpa, 1.0, &terms);
    terms.defined()?;
    Ok((t, ch, truth))
}

/// [`simulate`] with the integration step multiplied by `step` (the step-halving check).
pub(crate) fn simulate_stepped(
    cfg: &SynthConfig,
    p_t0_kpa: f64,
    step: f64,
    terms: &ForceTerms,
) -> (Vec<f64>, Channels, TransientTruth) {
    let r = &cfg.truth;
    let plan = &cfg.transient;
    let ph = cfg.physics(Kind::Transient);
    let p0 = r.p0_kpa * KPA;
    let p_t0 = p0 + p_t0_kpa * KPA;
    let v_t = r.tank_volume_ml * ML;
    let a_pa = PI * (0.5 * r.actuator_bore_mm * MM).powi(2);
    let d_hold = plan.d_hold_mm * MM;
    // F_static(d) = A_pa (P_t0 V_t / (V_t + A_pa d) - P0), gauge form (PHYSICS.md section 4)
    let f_static = a_pa * (p_t0 * v_t / (v_t + a_pa * d_hold) - p0);
    let omega_ref = 2.0 * PI * r.transient_f_n_hz;
    let omega_n = omega_ref * (p_t0_kpa / 200.0).powf(ph.beta);
    let zeta = r.transient_zeta;
    let (k1, k2, k3) = (1.0 / (omega_n * omega_n), 2.0 * zeta / omega_n, 1.0);
    let t_c = plan.t_c_s;
    let t_on = t_c + ph.tau_d;
    let line = ph.line.map(|(f_r, z_r)| (2.0 * PI * f_r, z_r));
    // state: delta, delta', m, m'
    let rhs = |s_v: f64, y: &[f64; 4]| {
        let dd = (s_v - k2 * y[1] - k3 * y[0]) / k1;
        let (dm, ddm) = match line {
            Some((w, z)) => (y[3], w * w * (y[0] - y[2]) - 2.0 * z * w * y[3]),
            None => (y[1], dd),
        };
        [y[1], dd, dm, ddm]
    };
    // steps of 1/200 of the fastest period: RK4's error is then ~1e-9 of the plateau
    let w_max = line.map_or(omega_n, |(w, _)| w.max(omega_n));
    let h = step * (2.0 * PI / w_max / 200.0).min(0.1 / plan.sample_hz);
    let mut rec = Recorder::new(plan.sample_hz, 3);
    let before = |_t: f64, y: &[f64; 4]| rhs(0.0, y);
    let after = |_t: f64, y: &[f64; 4]| rhs(1.0, y);
    // the input steps at t_on: integrate each side with its own input, never across
    let advance = |t0: f64, y: [f64; 4], t1: f64| {
        if t1 <= t_on {
            rk4(&before, t0, y, t1, h, &[])
        } else if t0 >= t_on {
            rk4(&after, t0, y, t1, h, &[])
        } else {
            rk4(&after, t_on, rk4(&before, t0, y, t_on, h, &[]), t1, h, &[])
        }
    };
    let mut cur = (0.0, [0.0; 4]);
    let t_end = plan.duration_s;
    rec.fill_until(t_end + 0.5 / plan.sample_hz, |ts| {
        cur = (ts, advance(cur.0, cur.1, ts));
        let valve = if ts >= t_c { 1.0 } else { 0.0 };
        let mut f = f_static * cur.1[2];
        if !terms.is_empty() {
            let p_c = if valve > 0.0 { p_t0 - p0 } else { 0.0 };
            f += terms.at(&crate::effect_file::vars::sample(
                d_hold,
                0.0,
                p_c,
                p_t0 - p0,
                ts,
                0.0,
                a_pa,
            ));
        }
        vec![-f, valve, p_t0 - p0]
    });
    let mut ch = rec.ch.into_iter();
    let mut next = || ch.next().unwrap_or_default();
    let (load, valve, p_tank) = (next(), next(), next());
    let channels = Channels {
        extension: Vec::new(),
        load,
        p_tank,
        valve,
    };
    let truth = TransientTruth {
        t_c_s: t_c,
        tau_d_ms: ph.tau_d * 1e3,
        omega_n_rad_s: omega_n,
        zeta,
        k1,
        k2,
        k3,
        f_static_n: f_static,
        d_hold_mm: plan.d_hold_mm,
        f_r_hz: ph.line.map(|l| l.0),
        zeta_r: ph.line.map(|l| l.1),
    };
    (rec.t, channels, truth)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn baseline_matches_the_analytic_step_response() {
        let cfg = SynthConfig::default();
        let (t, ch, tr) = simulate(&cfg, 200.0).unwrap();
        let (w, z) = (tr.omega_n_rad_s, tr.zeta);
        let wd = w * (1.0 - z * z).sqrt();
        for (ti, load) in t.iter().zip(&ch.load) {
            let s = ti - tr.t_c_s;
            let delta = if s < 0.0 {
                0.0
            } else {
                1.0 - (-z * w * s).exp() * ((wd * s).cos() + z * w / wd * (wd * s).sin())
            };
            assert!(
                (-load - tr.f_static_n * delta).abs() < 1e-6,
                "t {ti}: {load} vs {}",
                -tr.f_static_n * delta
            );
        }
    }
}
