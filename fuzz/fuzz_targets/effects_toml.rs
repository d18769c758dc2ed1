//! Any text as an effect file (`effects.toml`): parsing and checking return an
//! [`EffectFile`] or an error naming the file, never panic. Each effect of a file that
//! checks compiles again from its model-file record to the same parameters and formulas,
//! and its terms and their gradients evaluate at any sample and any parameter values in
//! its declared bounds without a panic (NaN where a term is not defined).
//! Run with `scripts/fuzz.sh 60 effects_toml` (seed corpus: the README's and the tests'
//! effect files, scripts/fuzz.sh).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use sysid::effect_file::formula::Formula;
use sysid::effect_file::record::Record;
use sysid::effect_file::{vars, EffectFile};

/// Samples spread over the variables' ranges and their edges: at rest, compressing,
/// extending, zero and negative pressures, the first and a later stroke.
fn samples() -> Vec<[f64; 7]> {
    let mm = 1e-3;
    let kpa = 1e3;
    vec![
        vars::sample(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        vars::sample(40.0 * mm, -5.0 * mm, 120.0 * kpa, 80.0 * kpa, 3.5, 0.0, 3.0e-4),
        vars::sample(12.0 * mm, 12.0 * mm, -0.004 * kpa, 300.0 * kpa, 250.0, 7.0, 8.0e-4),
        vars::sample(-1e-9, 1e-12, 1e9, -1e9, 1e6, 1.0, 1e-12),
    ]
}

fn exercise(f: &Formula, params: &[f64], samples: &[[f64; 7]]) {
    for s in samples {
        let v = f.eval(s, params);
        if let Some(g) = f.gradient(s, params) {
            assert_eq!(g.len(), params.len(), "one partial per parameter");
        }
        let _ = v;
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz/effects.toml");
    let file = match EffectFile::parse(text, path) {
        Ok(file) => file,
        Err(e) => {
            assert!(e.to_string().starts_with("fuzz/effects.toml"), "{e}");
            return;
        }
    };
    let samples = samples();
    for e in &file.effects {
        assert!(e.force.is_some() || e.pressure.is_some());
        let again = Record::of(e, &file, "effects.toml")
            .compile(Path::new("fuzz/model.json"))
            .expect("a checked effect compiles again from its record");
        assert_eq!(again.params, e.params);
        let text = |f: &Option<Formula>| f.as_ref().map(|f| f.text().to_string());
        assert_eq!(text(&again.force), text(&e.force));
        assert_eq!(text(&again.pressure), text(&e.pressure));
        let sets = [
            e.params.iter().map(|p| p.start).collect::<Vec<_>>(),
            e.params.iter().map(|p| p.lower).collect(),
            e.params.iter().map(|p| p.upper).collect(),
        ];
        for params in &sets {
            for f in e.force.iter().chain(&e.pressure) {
                exercise(f, params, &samples);
            }
        }
    }
});
