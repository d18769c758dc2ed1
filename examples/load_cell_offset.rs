//! Adding an effect that is not in the catalogue, and diagnosing it.
//!
//! A load cell that was not zeroed reads `F + F_off` at every sample, at rest too. No
//! effect of PHYSICS.md section 6 is a constant offset, so a library user adds one: a type
//! that implements [`CustomEffect`] (its parameter with unit and bounds, its term, its
//! Jacobian), registered in a [`Registry`]. `diagnose` then fits it beside the catalogue's
//! effects, without any change to the fitting code.
//!
//! Run with `cargo run --release --example load_cell_offset`.

use sysid::dataset::Kind;
use sysid::diagnose::custom::{CustomEffect, CustomParam, Registry};
use sysid::diagnose::engine::{diagnose_with, Diagnosis};
use sysid::diagnose::pump::PumpSubject;
use sysid::diagnose::Evaluation;
use sysid::fit::pump::{fit_pump, PumpFitOptions};
use sysid::rig::Rig;
use sysid::synth::{simulate, PumpPlan, PumpRun, SynthConfig};

/// A load-cell offset: `measured = model + F_off`.
pub struct LoadCellOffset;

impl CustomEffect for LoadCellOffset {
    fn name(&self) -> &str {
        "load-cell-offset"
    }
    fn applies_to(&self, _kind: Kind) -> bool {
        true
    }
    fn params(&self) -> Vec<CustomParam> {
        vec![CustomParam {
            name: "F_off".into(),
            unit: "N".into(),
            lower: -100.0,
            upper: 100.0,
            start: 0.0,
        }]
    }
    fn term(&self, _e: &Evaluation, _i: usize, p: &[f64]) -> f64 {
        p[0]
    }
    fn jacobian(&self, _e: &Evaluation, _i: usize, _p: &[f64]) -> Option<Vec<f64>> {
        Some(vec![1.0])
    }
    fn evidence(&self, e: &Evaluation) -> String {
        let mean = e.force_residual.iter().sum::<f64>() / e.force_residual.len().max(1) as f64;
        format!("the residual has a mean of {mean:+.3} N whatever the motion: a load-cell offset")
    }
}

/// Simulate a pump test (seed `seed`), add `offset` N to every force reading, fit the
/// baseline Boyle model and diagnose it with the load-cell offset registered.
pub fn demo(offset: f64, seed: u64) -> sysid::Result<Diagnosis> {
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
            log.force.iter_mut().for_each(|f| *f += offset);
            log
        })
        .collect();
    let baseline = fit_pump(&logs, &rig, &PumpFitOptions::default())?.to_model_file_unhashed();
    let mut registry = Registry::new();
    registry.register(LoadCellOffset);
    diagnose_with(&PumpSubject::new(logs, rig), &baseline, &registry)
}

#[allow(dead_code)]
fn main() -> sysid::Result<()> {
    let d = demo(0.8, 7)?;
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
