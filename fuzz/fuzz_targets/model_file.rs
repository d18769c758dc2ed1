//! Any text as a model file (`fits/<kind>/vNNNN.json`): loading returns a [`ModelFile`] or
//! an error naming the file, never panics; a loaded file goes through `validate`'s checks
//! (schema, bounds, limits) and, if its models build, the C and MATLAB renderers.
//! Run with `scripts/fuzz.sh 60 model_file` (seed corpus: `fits/**/*.json` and fits of
//! simulated data).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use sysid::export::{c, matlab, Source};
use sysid::modelfile::ModelFile;
use sysid::validate::{self, KindLimits, Limits};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz/v0001.json");
    let m = match ModelFile::parse(text, path) {
        Ok(m) => m,
        Err(e) => {
            assert!(e.to_string().starts_with("fuzz/v0001.json: "), "{e}");
            return;
        }
    };
    let _ = validate::check_model(path, &m);
    let limits = KindLimits {
        max_rmse_force_n: Some(1.0),
        max_rmse_pressure_kpa: Some(1.0),
        parameters: m
            .parameters
            .keys()
            .map(|k| (k.clone(), [0.0, 1.0]))
            .collect(),
    };
    let limits = Limits {
        pump: Some(limits.clone()),
        actuator: Some(limits.clone()),
        transient: Some(limits),
    };
    let _ = validate::check_limits(path, &m, &limits);
    // what the controller's and the optimiser's exports make of the file
    if let Ok(s) = Source::new(path.display().to_string(), m) {
        let _ = c::render(&s, false);
        let _ = c::render(&s, true);
        let _ = matlab::render(&s);
    }
});
