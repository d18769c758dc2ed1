//! How fast the simulator writes a pump log of about 100k rows (simulate, then format).

use sysid::dataset::Kind;
use sysid::synth::{log_bytes, simulate, PumpRun, SynthConfig};

fn main() {
    divan::main();
}

/// One pump log from 0 to 225 kPa at 10 mm/s sampled at 200 Hz: 103 700 rows.
fn config() -> SynthConfig {
    let mut cfg = SynthConfig {
        kinds: vec![Kind::Pump],
        ..SynthConfig::default()
    };
    cfg.pump.runs = vec![PumpRun {
        speed_mm_s: 10.0,
        p_start_kpa: 0.0,
    }];
    cfg.pump.sample_hz = 200.0;
    cfg
}

#[divan::bench(sample_count = 10)]
fn pump_100k_rows_simulate() -> usize {
    simulate(&config()).unwrap().logs[0].t.len()
}

#[divan::bench(sample_count = 10)]
fn pump_100k_rows_simulate_and_format() -> usize {
    let cfg = config();
    let data = simulate(&cfg).unwrap();
    log_bytes(&cfg.style, &data.logs[0]).len()
}
