//! Adding an effect that is not in the catalogue, and diagnosing it.
//!
//! A load cell whose zero drifts as its strain gauges warm up reads `F + r t` (`t` the
//! time since the log began), at rest too. The catalogue (PHYSICS.md section 6) holds a
//! constant `load-cell-offset` but no drift, so a library user adds one: the formula of an
//! effect file (its parameter with unit and bounds, its term), registered in a
//! [`Registry`]. `diagnose` then fits it beside the catalogue's effects as a term of the
//! pump's own problem, by the same solver, without any change to the fitting code.
//!
//! Run with `cargo run --release --example load_cell_drift`.

use sysid::dataset::Kind;
use sysid::diagnose::custom::Registry;
use sysid::diagnose::engine::{diagnose_with, Diagnosis};
use sysid::diagnose::pump::PumpSubject;
use sysid::effect_file::EffectFile;
use sysid::fit::pump::fit_pump;
use sysid::fit::FitOptions;
use sysid::rig::Rig;
use sysid::synth::{simulate, PumpPlan, PumpRun, SynthConfig};

/// The drifting zero as an effect file declares it: `r t` newtons, `t` the time within
/// each log, `r` in N/s.
pub const DRIFT: &str = r#"
[effects.load-cell-drift]
kinds = ["pump", "actuator"]
force = "r * t"
[effects.load-cell-drift.params]
r = { unit = "N/s", start = 0.0, min = -1.0, max = 1.0 }
"#;

pub fn demo(rate: f64, seed: u64) -> sysid::Result<Diagnosis> {
    let cfg = SynthConfig {
        seed,
        kinds: vec![Kind::Pump],
        pump: PumpPlan {
            runs: vec![PumpRun {
                speed_mm_s: 10.0,
                p_start_kpa: 0.0,
            }],
            sample_hz: 20.0,
            ..PumpPlan::default()
        },
        ..SynthConfig::default()
    };
    let sim = simulate(&cfg)?;
    let rig = Rig::default();
    let logs: Vec<_> = sim
        .of(Kind::Pump)
        .map(|l| {
            let mut log = l.to_pump_log(&rig);
            let t0 = log.t[0];
            log.force
                .iter_mut()
                .zip(&log.t)
                .for_each(|(f, t)| *f += rate * (t - t0));
            log
        })
        .collect();
    let baseline = fit_pump(&logs, &rig, &FitOptions::default())?.to_model_file_unhashed();
    let file = EffectFile::parse(DRIFT, std::path::Path::new("effects.toml"))?;
    let mut registry = Registry::new();
    for e in &file.effects {
        registry.register_user(e.clone(), &file, "effects.toml");
    }
    diagnose_with(&PumpSubject::new(logs, rig), &baseline, &registry)
}

#[allow(dead_code)]
fn main() -> sysid::Result<()> {
    let d = demo(0.004, 7)?;
    println!(
        "baseline RMSE {:.4} N (noise floor {:.4} N)",
        d.rmse.force_n, d.noise_floor.force_n
    );
    for c in &d.candidates {
        let p: Vec<String> = c
            .parameters
            .iter()
            .map(|(k, p)| format!("{k} = {:.4} ± {:.1e} {}", p.value, p.stderr, p.unit))
            .collect();
        println!(
            "  {:<18} RMSE {:.4} N  dBIC {:>12.1}  {}  {}",
            c.effect,
            c.rmse.force_n,
            c.delta_bic,
            p.join(", "),
            c.evidence
        );
    }
    println!(
        "recommended: {}",
        d.recommended.as_deref().unwrap_or("none")
    );
    Ok(())
}
