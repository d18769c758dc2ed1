//! Adding an effect that is not in the catalogue, and diagnosing it.
//!
//! A load cell whose zero drifts as its strain gauges warm up reads `F + r t` (`t` the
//! time since the log began), at rest too. The catalogue (PHYSICS.md section 6) holds a
//! constant `load-cell-offset` but no drift, so a library user adds one: a type that
//! implements [`CustomEffect`] (its parameter with unit and bounds, its term, its
//! Jacobian), registered in a [`Registry`]. `diagnose` then fits it beside the catalogue's
//! effects, without any change to the fitting code.
//!
//! Run with `cargo run --release --example load_cell_drift`.

use sysid::dataset::Kind;
use sysid::diagnose::custom::{CustomEffect, CustomParam, Registry};
use sysid::diagnose::engine::{diagnose_with, Diagnosis};
use sysid::diagnose::pump::PumpSubject;
use sysid::diagnose::Evaluation;
use sysid::fit::pump::{fit_pump, PumpFitOptions};
use sysid::rig::Rig;
use sysid::synth::{simulate, PumpPlan, PumpRun, SynthConfig};

/// A drifting load-cell zero: `measured = model + r t`, `r` in N/s.
pub struct LoadCellDrift;

impl CustomEffect for LoadCellDrift {
    fn name(&self) -> &str {
        "load-cell-drift"
    }
    fn applies_to(&self, _kind: Kind) -> bool {
        true
    }
    fn params(&self) -> Vec<CustomParam> {
        vec![CustomParam {
            name: "r".into(),
            unit: "N/s".into(),
            lower: -1.0,
            upper: 1.0,
            start: 0.0,
        }]
    }
    fn term(&self, e: &Evaluation, i: usize, p: &[f64]) -> f64 {
        p[0] * e.time[i]
    }
    fn jacobian(&self, e: &Evaluation, i: usize, _p: &[f64]) -> Option<Vec<f64>> {
        Some(vec![e.time[i]])
    }
    fn evidence(&self, e: &Evaluation) -> String {
        // the least-squares slope of the residual against time, with an intercept
        let (r, t) = (&e.force_residual, &e.time);
        let n = r.len().max(1) as f64;
        let (mt, mr) = (t.iter().sum::<f64>() / n, r.iter().sum::<f64>() / n);
        let stt: f64 = t.iter().map(|x| (x - mt).powi(2)).sum();
        let str_: f64 = t.iter().zip(r).map(|(x, y)| (x - mt) * (y - mr)).sum();
        let k = if stt > 0.0 { str_ / stt } else { 0.0 };
        format!("the residual drifts by {k:+.5} N/s through each log, whatever the motion: a drifting load-cell zero")
    }
}

/// Simulate a pump test (seed `seed`), add `rate * t` N to every force reading, fit the
/// baseline Boyle model and diagnose it with the load-cell drift registered.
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
    let baseline = fit_pump(&logs, &rig, &PumpFitOptions::default())?.to_model_file_unhashed();
    let mut registry = Registry::new();
    registry.register(LoadCellDrift);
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
