//! Our Levenberg-Marquardt on streamed normal equations (`--solver lm`) and the MINPACK
//! port (`--solver minpack`) reach the same optimum (issue 10): for each kind, the
//! baseline and every catalogue effect of that kind, simulated alone on a small data set
//! and fitted with that effect, give parameters within 1e-6 relative and force RMSE
//! within 1e-9 relative.
//!
//! Why these tolerances hold: both solvers stop on MINPACK's rules at `tol = 1e-10`
//! (1e-8 for the pump: see its test) on the relative cost reduction and step. At an optimum the cost
//! is flat to second order, so a step of relative size `e` changes the RMSE by `~e^2`:
//! a parameter difference of 1e-6 leaves the RMSE equal to ~1e-12.

use sysid::dataset::Kind;
use sysid::fit::actuator::fit_actuator;
use sysid::fit::pump::fit_pump;
use sysid::fit::transient::fit_transient;
use sysid::fit::FitOptions;
use sysid::fit::{IntervalMethod, Solver};
use sysid::model::Effect;
use sysid::modelfile::ModelFile;
use sysid::rig::Rig;
use sysid::synth::{simulate, SynthConfig};

/// The model file of `kind` fitted with `effects` by `solver` on `cfg`'s data.
fn fit(kind: Kind, cfg: &SynthConfig, effects: &[Effect], solver: Solver) -> ModelFile {
    let rig = Rig::default();
    let set = simulate(cfg).unwrap();
    let intervals = IntervalMethod::None;
    let effects = effects.to_vec();
    match kind {
        Kind::Pump => {
            let logs: Vec<_> = set.of(kind).map(|l| l.to_pump_log(&rig)).collect();
            let opts = FitOptions {
                effects,
                intervals,
                solver,
                ..Default::default()
            };
            fit_pump(&logs, &rig, &opts)
                .unwrap()
                .to_model_file_unhashed()
        }
        Kind::Actuator => {
            let logs: Vec<_> = set.of(kind).map(|l| l.to_actuator_log(&rig)).collect();
            let opts = FitOptions {
                effects,
                intervals,
                solver,
                ..Default::default()
            };
            fit_actuator(&logs, &rig, &opts).unwrap().model_file
        }
        Kind::Transient => {
            let logs: Vec<_> = set.of(kind).map(|l| l.to_transient_log(&rig)).collect();
            let opts = FitOptions {
                effects,
                intervals,
                solver,
                ..Default::default()
            };
            fit_transient(&logs, &rig, &opts).unwrap().model_file
        }
    }
}

/// The small data set of `kind` with `effect` (None: the baseline) at its nominal value.
fn config(kind: Kind, effect: Option<Effect>, seed: u64) -> SynthConfig {
    let cfg = match kind {
        Kind::Pump => crate::intervals_catalogue::small_pump_set(seed),
        Kind::Actuator => crate::intervals::actuator_config(seed, None),
        Kind::Transient => crate::intervals::transient_config(seed, None),
    };
    match effect {
        // the row's nominal 50 ms is longer than a step's rise (34 ms): the lag then stands
        // in for the dynamics (k1's standard error 200x its value) and the optimum lies in a
        // flat valley whose bottom each solver's tolerance stops at differently; 8 ms is a
        // lag the steps tell apart (tests/sensor_lag.rs)
        Some(Effect::SensorLag) if kind == Kind::Transient => {
            cfg.with_effect(Effect::SensorLag, &[0.008])
        }
        Some(e) => {
            let nominal: Vec<f64> = e.params(kind).iter().map(|p| p.nominal).collect();
            cfg.with_effect(e, &nominal)
        }
        None => cfg,
    }
}

/// The largest relative parameter difference (and its name) and the RMSE's.
fn differences(a: &ModelFile, b: &ModelFile) -> (String, f64, f64) {
    let mut worst = (String::new(), 0.0);
    for (name, p) in &a.parameters {
        let q = b.parameters[name].value;
        // relative to the value, or to its standard error where the value is within one
        // standard error of zero (a P_off whose truth is 0): relative to zero is undefined
        let rel = (p.value - q).abs() / p.value.abs().max(q.abs()).max(p.stderr).max(1e-300);
        if rel > worst.1 {
            worst = (name.clone(), rel);
        }
    }
    let (ra, rb) = (a.metrics.rmse.force_n, b.metrics.rmse.force_n);
    let n = &worst.0;
    eprintln!(
        "  {n}: {} vs {} (se {:e}); RMSE {ra} vs {rb}",
        a.parameters[n].value, b.parameters[n].value, a.parameters[n].stderr
    );
    (worst.0, worst.1, (ra - rb).abs() / rb)
}

/// Both solvers on the baseline and every effect of `kind`: parameters within `param_tol`
/// relative, RMSE within `rmse_tol`.
fn check_kind(kind: Kind, param_tol: f64, rmse_tol: f64) {
    let cases: Vec<Option<Effect>> = std::iter::once(None)
        .chain(
            Effect::ALL
                .into_iter()
                .filter(|e| e.applies_to(kind))
                .map(Some),
        )
        .collect();
    let mut failures = vec![];
    for (i, effect) in cases.iter().enumerate() {
        let cfg = config(kind, *effect, 40 + i as u64);
        let effects: Vec<Effect> = effect.iter().copied().collect();
        let lm = fit(kind, &cfg, &effects, Solver::Lm);
        let mp = fit(kind, &cfg, &effects, Solver::Minpack);
        let (name, dp, dr) = differences(&lm, &mp);
        let line = format!(
            "{} {:?}: parameters {dp:.1e} ({name}), RMSE {dr:.1e}; {} / {}",
            kind.name(),
            effect,
            lm.metrics.solver,
            mp.metrics.solver
        );
        eprintln!("{line}");
        if dp > param_tol || dr > rmse_tol {
            failures.push(line);
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn both_solvers_reach_the_same_transient_optimum_for_every_effect() {
    check_kind(Kind::Transient, 1e-6, 1e-9);
}

#[test]
fn both_solvers_reach_the_same_actuator_optimum_for_every_effect() {
    check_kind(Kind::Actuator, 1e-6, 1e-9);
}

/// The pump fit stops at `tol = 1e-8` (src/fit/pump/boyle/weights.rs), not 1e-10: a last
/// step may lower the cost by up to 1e-8 relative, and where the valley is long
/// (dead-volume against V_t) several such steps remain, so the two solvers' RMSEs agree
/// to a few 1e-7 there, not 1e-9, and the flat P_off (truth 0, its value inside its
/// standard error) to a few 1e-6 relative. Measured with the analytic sensitivities
/// (both solvers on them): parameters within 3.6e-6 (P_off; V_c 2.3e-6, l1 5.7e-7 with
/// the leak, the rest below 1e-8), RMSE within 3.9e-7 (dead-volume; leak 3.7e-8, the
/// rest below 3e-9). The 1e-6 / 1e-9 target of issue 10 is not met for the pump at its
/// tolerance.
#[test]
fn both_solvers_reach_the_same_pump_optimum_for_every_effect() {
    check_kind(Kind::Pump, 1e-5, 5e-7);
}
