//! The lumped pneumatic force (the paper's eq. 9) over one hop's stance phase.
//!
//! Loads the newest `fits/{pump,actuator,transient}/vNNNN.json` when all three exist;
//! otherwise simulates the nominal rig in memory (`sysid::synth`), fits the three models
//! and uses those. The leg lands with the pump at full length, compresses along a
//! half-cosine to the bottom of the stance, where the valve opens, and extends back.
//!
//! Run: `cargo run --release --example stance`

use std::path::Path;
use sysid::dataset::Kind;
use sysid::fit::actuator::fit_actuator;
use sysid::fit::pump::fit_pump;
use sysid::fit::transient::fit_transient;
use sysid::fit::FitOptions;
use sysid::model::lumped::{PneuState, PneumaticModel};
use sysid::modelfile::{versions, ModelFile};
use sysid::rig::Rig;
use sysid::synth::{simulate, SynthConfig};

fn newest(kind: &str) -> Option<ModelFile> {
    let (_, path) = versions(&Path::new("fits").join(kind)).ok()?.pop()?;
    ModelFile::load(&path).ok()
}

fn model_files() -> sysid::Result<(ModelFile, ModelFile, ModelFile, &'static str)> {
    if let (Some(p), Some(a), Some(t)) = (newest("pump"), newest("actuator"), newest("transient")) {
        return Ok((p, a, t, "fits/"));
    }
    let rig = Rig::default();
    let sim = simulate(&SynthConfig::default())?;
    let pump: Vec<_> = sim.of(Kind::Pump).map(|l| l.to_pump_log(&rig)).collect();
    let act: Vec<_> = sim
        .of(Kind::Actuator)
        .map(|l| l.to_actuator_log(&rig))
        .collect();
    let tr: Vec<_> = sim
        .of(Kind::Transient)
        .map(|l| l.to_transient_log(&rig))
        .collect();
    let p = fit_pump(&pump, &rig, &FitOptions::default())?.to_model_file_unhashed();
    let a = fit_actuator(&act, &rig, &FitOptions::default())?.model_file;
    let t = fit_transient(&tr, &rig, &FitOptions::default())?.model_file;
    Ok((p, a, t, "models fitted to a simulated nominal rig"))
}

fn main() -> sysid::Result<()> {
    let (p, a, t, from) = model_files()?;
    let (d_top, d_bottom, half) = (0.104, 0.030, 0.12); // m, m, s per half of the stance
    let p_tank = 200e3; // Pa gauge when the valve opens
    let model = PneumaticModel::from_model_files(&p, &a, &t)?.with_actuator_zero(d_bottom);
    println!("lumped pneumatic force over a stance phase ({from})");
    println!(
        "{:>8} {:>8} {:>9} {:>12} {:>10} {:>12}",
        "t (ms)", "d (mm)", "dd/dt", "phase", "F (N)", "dF/dd (N/mm)"
    );
    let w = std::f64::consts::PI / half;
    for k in 0..=48 {
        let time = k as f64 * 2.0 * half / 48.0;
        let (d, d_dot) = (
            (d_top + d_bottom) / 2.0 + (d_top - d_bottom) / 2.0 * (w * time).cos(),
            -(d_top - d_bottom) / 2.0 * w * (w * time).sin(),
        );
        let open = time >= half;
        let s = PneuState {
            d,
            d_dot,
            p_tank_gauge: p_tank,
            valve_open: open,
            t_since_open: time - half,
        };
        let phase = if d_dot < 0.0 {
            "compressing"
        } else if open {
            "pushing"
        } else {
            "shut"
        };
        println!(
            "{:>8.1} {:>8.2} {:>9.3} {:>12} {:>10.2} {:>12.3}",
            time * 1e3,
            d * 1e3,
            d_dot,
            phase,
            model.force(&s),
            model.dforce_dd(&s) * 1e-3
        );
    }
    Ok(())
}
