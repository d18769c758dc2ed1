//! One test the rig can run, as the simulator's test plan of its kind: what `sysid plan`
//! proposes, what `--plan-out` writes and what `sysid synth --plan` reads back.

use crate::dataset::Kind;
use crate::synth::{ActuatorPlan, PumpPlan, SynthConfig, TransientPlan};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A test of one kind, in the synth's plan types (file units: mm, kPa, s, Hz).
///
/// As JSON it is the plan's fields with a `kind` tag:
/// `{"kind": "actuator", "p_t0_kpa": [150.0], "speed_mm_s": 2.0, ...}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum TestPlan {
    /// pump logs (PHYSICS.md section 3)
    Pump(PumpPlan),
    /// quasi-static actuator logs (section 4)
    Actuator(ActuatorPlan),
    /// valve-step transient logs (section 5)
    Transient(TransientPlan),
}

impl TestPlan {
    /// The kind of log the test gives.
    pub fn kind(&self) -> Kind {
        match self {
            TestPlan::Pump(_) => Kind::Pump,
            TestPlan::Actuator(_) => Kind::Actuator,
            TestPlan::Transient(_) => Kind::Transient,
        }
    }

    /// The test in words, for the lab: "an actuator log at 2 mm/s from 150 kPa".
    pub fn describe(&self) -> String {
        let list = |v: &[f64]| {
            v.iter()
                .map(|p| format!("{p:.0}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        match self {
            TestPlan::Pump(p) => {
                let runs: Vec<String> = p
                    .runs
                    .iter()
                    .map(|r| format!("at {} mm/s from {:.0} kPa", r.speed_mm_s, r.p_start_kpa))
                    .collect();
                format!(
                    "a pump log {}, up to {} strokes to {:.0} kPa, {} s dwell at the top",
                    runs.join(" and "),
                    p.max_strokes,
                    p.target_kpa,
                    p.dwell_top_s
                )
            }
            TestPlan::Actuator(a) => format!(
                "an actuator log at {} mm/s from {} kPa, held {} s at the end",
                a.speed_mm_s,
                list(&a.p_t0_kpa),
                a.tail_s
            ),
            TestPlan::Transient(t) => format!(
                "a valve step from {} kPa sampled at {:.0} Hz",
                list(&t.p_t0_kpa),
                t.sample_hz
            ),
        }
    }

    /// `cfg` simulating this test only: its kind alone, with this plan.
    pub fn apply(&self, cfg: &mut SynthConfig) {
        cfg.kinds = vec![self.kind()];
        match self {
            TestPlan::Pump(p) => cfg.pump = p.clone(),
            TestPlan::Actuator(a) => cfg.actuator = a.clone(),
            TestPlan::Transient(t) => cfg.transient = t.clone(),
        }
    }

    /// The test as pretty JSON (what `sysid plan --plan-out` writes).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a test plan serialises") + "\n"
    }

    /// Read a test plan written by [`TestPlan::to_json`]. Errors name the file, line and
    /// column.
    pub fn load(path: &Path) -> Result<TestPlan> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::File {
            path: path.to_path_buf(),
            message: format!("cannot read the test plan: {e}"),
        })?;
        serde_json::from_str(&text).map_err(|e| Error::File {
            path: path.to_path_buf(),
            message: format!(
                "line {} column {}: not a test plan ({e}); write one with `sysid plan --plan-out`",
                e.line(),
                e.column()
            ),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_round_trips_through_json() {
        for t in [
            TestPlan::Pump(PumpPlan::default()),
            TestPlan::Actuator(ActuatorPlan::default()),
            TestPlan::Transient(TransientPlan::default()),
        ] {
            let back: TestPlan = serde_json::from_str(&t.to_json()).unwrap();
            assert_eq!(back, t);
        }
    }

    #[test]
    fn an_unknown_field_is_refused() {
        let e = serde_json::from_str::<TestPlan>(r#"{"kind": "actuator", "speed": 2}"#);
        assert!(e.is_err());
    }
}
