//! Speed of the Boyle-law pump fit (issue 3): one 25-stroke pump log at 5 mm/s sampled at
//! 100 Hz (about 100k rows), and the same strokes at 1 kHz (10x the rows).
//!
//! `cargo bench --bench fit_pump`; for one core: `taskset -c 0 cargo bench --bench fit_pump`.

use sysid::dataset::{Kind, PumpLog};
use sysid::fit::pump::{fit_pump, PumpFitOptions};
use sysid::rig::Rig;
use sysid::synth::{self, SynthConfig};

fn main() {
    divan::main();
}

fn log_at(hz: f64) -> Vec<PumpLog> {
    let mut cfg = SynthConfig {
        seed: 1,
        kinds: vec![Kind::Pump],
        ..Default::default()
    };
    cfg.pump.sample_hz = hz;
    cfg.pump.runs.truncate(1);
    cfg.pump.runs[0].speed_mm_s = 5.0;
    cfg.pump.max_strokes = 25;
    cfg.pump.target_kpa = 1e4;
    let data = synth::simulate(&cfg).expect("synth");
    let rig = Rig::default();
    data.of(Kind::Pump).map(|l| l.to_pump_log(&rig)).collect()
}

#[divan::bench(args = [100.0, 1000.0], sample_count = 5)]
fn boyle(bencher: divan::Bencher, hz: f64) {
    let logs = log_at(hz);
    let rig = Rig::default();
    bencher
        .counter(divan::counter::ItemsCount::new(
            logs.iter().map(|l| l.t.len()).sum::<usize>(),
        ))
        .bench(|| {
            fit_pump(divan::black_box(&logs), &rig, &PumpFitOptions::default()).expect("fit")
        });
}
