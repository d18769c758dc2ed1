//! Any text as `rig.toml`: parsing and checking return a [`Rig`] or an error naming the
//! file, never panic; a rig that checks writes back to TOML that parses to the same rig.
//! Run with `scripts/fuzz.sh 60 rig_toml` (seed corpus: the shipped and simulated `rig.toml`s).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use sysid::rig::Rig;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz/rig.toml");
    match Rig::parse(text, path) {
        Ok(rig) => {
            let again = Rig::parse(&rig.to_toml(), path).expect("a checked rig writes back");
            assert_eq!(rig, again);
            assert!(rig.p0 > 0.0 && rig.pump_l2 < rig.pump_l1);
        }
        Err(e) => assert!(e.to_string().starts_with("fuzz/rig.toml: "), "{e}"),
    }
});
