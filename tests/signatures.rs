//! Each effect of PHYSICS.md section 6, switched on alone in the simulator, leaves the
//! signature PHYSICS.md says against the baseline, and the baseline follows the page
//! (the simulator's noise, determinism and written data: `simulator.rs`).
//!
//! The geometry here is written again from PHYSICS.md section 3 (not taken from the
//! simulator), so the invariants check the simulator against the page.

use std::f64::consts::PI;
use sysid::dataset::Kind;
use sysid::model::effects::Effect;
use sysid::synth::{self, Noise, PumpRun, SimData, SimLog, SynthConfig};

const P0: f64 = 101_325.0;
const V_T: f64 = 200e-6;

fn area(d: f64) -> f64 {
    let (a1, a2) = (PI * 0.007f64.powi(2), PI * 0.0085f64.powi(2));
    if d <= 0.050 {
        a2
    } else if d > 0.056 {
        a1
    } else {
        a2 + (a1 - a2) * (d - 0.050) / 0.006
    }
}

/// V(d) without dead volume, by the midpoint rule (independent of the simulator's closed form).
fn volume(d: f64) -> f64 {
    let n = 20_000;
    let h = d / n as f64;
    (0..n).map(|i| area((i as f64 + 0.5) * h) * h).sum()
}

fn quiet(kinds: &[Kind]) -> SynthConfig {
    let mut cfg = SynthConfig {
        kinds: kinds.to_vec(),
        noise: Noise::default().scaled(0.0),
        ..SynthConfig::default()
    };
    cfg.pump.runs = vec![PumpRun {
        speed_mm_s: 10.0,
        p_start_kpa: 0.0,
    }];
    cfg.pump.target_kpa = 120.0;
    cfg
}

pub(crate) fn run(cfg: &SynthConfig) -> SimData {
    synth::simulate(cfg).expect("simulates")
}

pub(crate) fn first(data: &SimData, kind: Kind) -> &SimLog {
    data.of(kind).next().expect("a log of this kind")
}

/// Compression-positive (pump) / pushing-positive (actuator) force, noise-free.
fn force(log: &SimLog) -> Vec<f64> {
    log.clean.load.iter().map(|l| -l).collect()
}

/// Samples of a pump log strictly inside (compression, extension) of every stroke.
fn phases(log: &SimLog, dwell_bottom: f64) -> (Vec<usize>, Vec<usize>) {
    let strokes = &log.truth.pump.as_ref().unwrap().strokes;
    let (mut comp, mut ext) = (vec![], vec![]);
    for (i, t) in log.t.iter().enumerate() {
        for s in strokes {
            if *t > s.t_start_s + 1e-6 && *t < s.t_bottom_s - 1e-6 {
                comp.push(i);
            }
            if *t > s.t_bottom_s + dwell_bottom + 1e-6 && *t < s.t_end_s - 1e-6 {
                ext.push(i);
            }
        }
    }
    (comp, ext)
}

#[test]
fn baseline_pump_follows_boyle() {
    let cfg = quiet(&[Kind::Pump]);
    let data = run(&cfg);
    let log = first(&data, Kind::Pump);
    let tr = log.truth.pump.as_ref().unwrap();
    let (v_max, v_min) = (volume(0.104), volume(0.004));
    for s in &tr.strokes {
        let ps = P0 + s.p_tank_start_kpa * 1e3;
        let pe = P0 + s.p_tank_end_kpa * 1e3;
        // the tank's gain per stroke: the combined-volume Boyle law for n = 1
        let want = (ps * V_T + P0 * v_max) / (V_T + v_min);
        assert!(
            (pe - want).abs() < 0.5,
            "stroke end {pe} Pa vs Boyle {want} Pa"
        );
    }
    // closed valve: F = (P0 V(d_max)/V(d) - P0) A(d)
    let f = force(log);
    let s = &tr.strokes[4];
    let mut n = 0;
    for (i, t) in log.t.iter().enumerate() {
        if *t > s.t_start_s && *t < s.knee_t_s.unwrap() {
            let d = 0.104 + log.clean.extension[i];
            let want = (P0 * v_max / volume(d) - P0) * area(d);
            assert!(
                (f[i] - want).abs() < 1e-4 * want.max(1.0),
                "d {d}: {} vs {want}",
                f[i]
            );
            n += 1;
        }
    }
    assert!(n > 20);
}

#[test]
fn seal_friction_flips_with_direction_and_is_there_while_extending() {
    let base = run(&quiet(&[Kind::Pump, Kind::Actuator]));
    let on = run(&quiet(&[Kind::Pump, Kind::Actuator]).with_effect(Effect::SealFriction, &[1.2]));
    let (fb, fo) = (
        force(first(&base, Kind::Pump)),
        force(first(&on, Kind::Pump)),
    );
    let (comp, ext) = phases(first(&on, Kind::Pump), 0.2);
    for &i in &comp {
        assert!(
            (fo[i] - fb[i] - 1.2).abs() < 1e-9,
            "compressing: diff {}",
            fo[i] - fb[i]
        );
    }
    for &i in &ext {
        assert!(
            (fo[i] - fb[i] + 1.2).abs() < 1e-9,
            "extending: diff {}",
            fo[i] - fb[i]
        );
    }
    // late in the extension the chamber is back at P0: the baseline force is zero there,
    // the friction alone is what the tester feels
    let late: Vec<usize> = ext
        .iter()
        .copied()
        .filter(|&i| fb[i].abs() < 1e-9)
        .collect();
    assert!(late.len() > 100 && late.iter().all(|&i| (fo[i] + 1.2).abs() < 1e-9));
    // the actuator: -F_c while extending, nothing at rest
    let (ab, ao) = (first(&base, Kind::Actuator), first(&on, Kind::Actuator));
    let at = ao.truth.actuator.as_ref().unwrap();
    let (fb, fo) = (force(ab), force(ao));
    for (i, t) in ao.t.iter().enumerate() {
        let want = if *t > at.t_extend_s + 1e-6 && *t < at.t_stop_s - 1e-6 {
            -1.2
        } else {
            0.0
        };
        if (*t - at.t_extend_s).abs() > 1e-6 && (*t - at.t_stop_s).abs() > 1e-6 {
            assert!(
                (fo[i] - fb[i] - want).abs() < 1e-9,
                "t {t}: diff {}",
                fo[i] - fb[i]
            );
        }
    }
}

#[test]
fn viscous_friction_scales_with_speed() {
    let mut cfg = quiet(&[Kind::Pump]);
    cfg.pump.runs = vec![
        PumpRun {
            speed_mm_s: 10.0,
            p_start_kpa: 50.0,
        },
        PumpRun {
            speed_mm_s: 5.0,
            p_start_kpa: 50.0,
        },
    ];
    let base = run(&cfg);
    let on = run(&cfg.with_effect(Effect::ViscousFriction, &[0.05]));
    for (k, speed) in [(0, 10.0), (1, 5.0)] {
        let (lb, lo) = (&base.logs[k], &on.logs[k]);
        let (fb, fo) = (force(lb), force(lo));
        let (comp, ext) = phases(lo, 0.2);
        // c_v in N*s/mm times the speed in mm/s
        for &i in &comp {
            assert!((fo[i] - fb[i] - 0.05 * speed).abs() < 1e-9);
        }
        for &i in &ext {
            assert!((fo[i] - fb[i] + 0.05 * speed).abs() < 1e-9);
        }
    }
}

#[test]
fn pump_dead_volume_moves_the_knee_later_and_more_so_at_small_d() {
    let on = run(&quiet(&[Kind::Pump]).with_effect(Effect::DeadVolume, &[1.5]));
    let tr = first(&on, Kind::Pump).truth.pump.clone().unwrap();
    let v_max = volume(0.104);
    let mut offsets = vec![];
    for s in tr.strokes.iter().filter(|s| s.p_tank_start_kpa > 5.0) {
        let pt = P0 + s.p_tank_start_kpa * 1e3;
        // Boyle without V_c for the logged P_t: V(d_C) = P0 V(d_max) / P_t
        let v_boyle = P0 * v_max / pt;
        let d_boyle = bisect(|d| volume(d) - v_boyle, 0.0, 0.104);
        let knee = s.knee_d_mm.unwrap() * 1e-3;
        assert!(
            knee < d_boyle - 1e-4,
            "knee {knee} not below Boyle's {d_boyle}"
        );
        offsets.push(d_boyle - knee);
    }
    assert!(
        offsets.len() > 5 && offsets.last() > offsets.first(),
        "{offsets:?}"
    );
}

#[test]
fn actuator_dead_volume_lowers_the_force_at_zero_in_proportion_to_pressure() {
    let on = run(&quiet(&[Kind::Actuator]).with_effect(Effect::DeadVolume, &[8.0]));
    let a_pa = PI * 0.01625f64.powi(2);
    let mut ratios = vec![];
    for log in on.of(Kind::Actuator) {
        let at = log.truth.actuator.as_ref().unwrap();
        let f = force(log);
        let i = log.t.iter().position(|t| *t > at.t_open_s + 0.1).unwrap();
        let deficit = a_pa * log.truth.p_t0_kpa * 1e3 - f[i];
        assert!(deficit > 0.0);
        ratios.push(deficit / log.truth.p_t0_kpa);
        // the tank pressure channel shows the equalisation drop
        let j = log.t.iter().position(|t| *t > at.t_open_s - 0.1).unwrap();
        assert!(log.clean.p_tank[j] - log.clean.p_tank[i] > 0.03 * log.truth.p_t0_kpa * 1e3);
    }
    let want = a_pa * 1e3 * 8.0 / 208.0;
    for r in &ratios {
        assert!(
            (r / want - 1.0).abs() < 1e-6,
            "deficit per kPa {r} vs {want}"
        );
    }
}

#[test]
fn valve_cracking_holds_the_chamber_above_the_tank_and_cuts_the_gain() {
    let on = run(&quiet(&[Kind::Pump]).with_effect(Effect::ValveCracking, &[12.0]));
    let tr = first(&on, Kind::Pump).truth.pump.clone().unwrap();
    let (v_max, v_min) = (volume(0.104), volume(0.004));
    let mut offsets = vec![];
    for s in &tr.strokes {
        let ps = P0 + s.p_tank_start_kpa * 1e3;
        let knee = s.knee_d_mm.unwrap() * 1e-3;
        // the valve opens when the chamber reaches P_t + dP_c: a pressure-independent offset
        offsets.push(P0 * v_max / volume(knee) - ps);
        let boyle = bisect(|d| P0 * v_max / volume(d) - ps, 0.001, 0.104);
        assert!(knee < boyle);
        let pe = P0 + s.p_tank_end_kpa * 1e3;
        let lossless = (ps * V_T + P0 * v_max) / (V_T + v_min);
        let with_crack = (ps * V_T + P0 * v_max - 12e3 * v_min) / (V_T + v_min);
        assert!(
            pe < lossless && (pe - with_crack).abs() < 0.5,
            "{pe} vs {with_crack}"
        );
    }
    for o in &offsets {
        assert!((o - 12e3).abs() < 1.0, "{offsets:?}");
    }
}

#[test]
fn polytropic_raises_the_closed_chamber_force_more_toward_the_end() {
    let mut cfg = quiet(&[Kind::Pump, Kind::Actuator]);
    cfg.pump.runs = vec![PumpRun {
        speed_mm_s: 10.0,
        p_start_kpa: 150.0,
    }];
    let base = run(&cfg);
    let on = run(&cfg.with_effect(Effect::Polytropic, &[1.15]));
    let (lb, lo) = (first(&base, Kind::Pump), first(&on, Kind::Pump));
    let (fb, fo) = (force(lb), force(lo));
    let s0 = &lb.truth.pump.as_ref().unwrap().strokes[0];
    let knee = lo.truth.pump.as_ref().unwrap().strokes[0].knee_t_s.unwrap();
    let idx: Vec<usize> = (0..lb.t.len())
        .filter(|&i| lb.t[i] > s0.t_start_s + 0.5 && lb.t[i] < knee)
        .collect();
    assert!(idx.len() > 50);
    let excess: Vec<f64> = idx.iter().map(|&i| fo[i] / fb[i]).collect();
    assert!(excess.iter().all(|r| *r > 1.0) && excess.windows(2).all(|w| w[1] >= w[0] - 1e-12));
    // the actuator: expansion at n > 1 drops the force more, the further it extends
    let (ab, ao) = (first(&base, Kind::Actuator), first(&on, Kind::Actuator));
    let at = ab.truth.actuator.as_ref().unwrap();
    let (fb, fo) = (force(ab), force(ao));
    let at_frac = |x: f64| {
        ab.t.iter()
            .position(|t| *t >= at.t_extend_s + x * (at.t_stop_s - at.t_extend_s))
            .unwrap()
    };
    let (mid, end) = (at_frac(0.5), at_frac(0.99));
    assert!(fb[mid] - fo[mid] > 0.1 && fb[end] - fo[end] > 1.25 * (fb[mid] - fo[mid]));
}

#[test]
fn leak_decays_the_tank_while_no_gas_enters() {
    let on = run(&quiet(&[Kind::Pump, Kind::Actuator]).with_effect(Effect::Leak, &[60.0]));
    let log = first(&on, Kind::Pump);
    let tr = log.truth.pump.as_ref().unwrap();
    // between strokes (extension and rest at the top) the tank only loses gas
    let s = &tr.strokes[5];
    let next = &tr.strokes[6];
    let between: Vec<f64> = log
        .t
        .iter()
        .zip(&log.clean.p_tank)
        .filter(|(t, _)| **t > s.t_bottom_s + 0.3 && **t < next.t_start_s)
        .map(|(_, p)| *p)
        .collect();
    assert!(between.len() > 100 && between.windows(2).all(|w| w[1] < w[0]));
    let ratio = between.last().unwrap() / between[0];
    let dt = (between.len() - 1) as f64 / 50.0;
    assert!(
        (ratio - (-dt / 60.0f64).exp()).abs() < 1e-9,
        "decay {ratio}"
    );
    // the actuator's force sags with time at rest, not only with d
    let a = first(&on, Kind::Actuator);
    let at = a.truth.actuator.as_ref().unwrap();
    let f = force(a);
    let i0 = a.t.iter().position(|t| *t > at.t_open_s).unwrap();
    let i1 = a.t.iter().position(|t| *t >= at.t_extend_s).unwrap() - 1;
    assert!(f[i1] < f[i0] - 0.05, "{} -> {}", f[i0], f[i1]);
}

/// When the force first reaches half of its final value, interpolated.
fn t_half(log: &SimLog) -> f64 {
    let f = force(log);
    let target = 0.5 * f.last().unwrap();
    let i = f.iter().position(|v| *v >= target).unwrap();
    log.t[i - 1] + (target - f[i - 1]) / (f[i] - f[i - 1]) * (log.t[i] - log.t[i - 1])
}

#[test]
fn valve_delay_shifts_the_rise_by_tau_d() {
    let base = run(&quiet(&[Kind::Transient]));
    let on = run(&quiet(&[Kind::Transient]).with_effect(Effect::ValveDelay, &[9.0]));
    for (b, o) in base.of(Kind::Transient).zip(on.of(Kind::Transient)) {
        let shift = t_half(o) - t_half(b);
        assert!((shift - 0.009).abs() < 2e-5, "shift {shift}");
        // the valve command itself is not delayed
        assert_eq!(b.clean.valve, o.clean.valve);
    }
}

#[test]
fn pressure_dependence_makes_the_rise_faster_at_higher_pressure() {
    let base = run(&quiet(&[Kind::Transient]));
    let on = run(&quiet(&[Kind::Transient]).with_effect(Effect::PressureDependence, &[0.4]));
    let rise = |d: &SimData| {
        d.of(Kind::Transient)
            .map(|l| (l.truth.p_t0_kpa, t_half(l) - 0.05))
            .collect::<Vec<_>>()
    };
    let (rb, ro) = (rise(&base), rise(&on));
    assert!(
        rb.windows(2).all(|w| (w[0].1 - w[1].1).abs() < 1e-6),
        "baseline rises alike: {rb:?}"
    );
    assert!(ro.windows(2).all(|w| w[1].1 < w[0].1), "{ro:?}");
    // at fixed zeta the rise time scales as 1/omega_n = (P/200 kPa)^-beta
    for ((p, r), (_, r0)) in ro.iter().zip(&rb) {
        assert!(
            (r / r0 - (p / 200.0f64).powf(-0.4)).abs() < 2e-3,
            "{p} kPa: {r} vs {r0}"
        );
    }
}

#[test]
fn line_resonance_leaves_a_spectral_peak_at_f_r() {
    let base = run(&quiet(&[Kind::Transient]));
    let on = run(&quiet(&[Kind::Transient]).with_effect(Effect::LineResonance, &[40.0, 0.06]));
    let (b, o) = (first(&base, Kind::Transient), first(&on, Kind::Transient));
    let res: Vec<(f64, f64)> =
        b.t.iter()
            .zip(force(o).iter().zip(force(b)))
            .filter(|(t, _)| **t >= 0.05)
            .map(|(t, (x, y))| (*t, x - y))
            .collect();
    let power = |f: f64| {
        let (c, s) = res.iter().fold((0.0, 0.0), |(c, s), (t, r)| {
            (
                c + r * (2.0 * PI * f * t).cos(),
                s + r * (2.0 * PI * f * t).sin(),
            )
        });
        c * c + s * s
    };
    let (peak, _) = (15..=150)
        .map(|f| (f as f64, power(f as f64)))
        .fold((0.0, 0.0), |m, x| if x.1 > m.1 { x } else { m });
    assert!((peak - 40.0).abs() <= 3.0, "peak at {peak} Hz");
}

fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let flo = f(lo);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if (f(mid) > 0.0) == (flo > 0.0) {
            lo = mid
        } else {
            hi = mid
        }
    }
    0.5 * (lo + hi)
}
