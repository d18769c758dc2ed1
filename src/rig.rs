//! `rig.toml` -> a checked [`Rig`] (FORMATS.md, "rig.toml").
//!
//! The raw file is read with every table `deny_unknown_fields`, so a typo in a key is an
//! error naming the key; [`RawRig::check`] turns it into a [`Rig`] in SI units, once,
//! and nothing downstream re-validates.

use crate::log::{ColumnMap, Quantity};
use crate::units::{KPA, ML, MM};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// `rig.toml` as written (units of the file: mm, kPa, mL).
#[derive(Debug, Clone, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RawRig {
    /// `[ambient]`
    pub ambient: RawAmbient,
    /// `[pressure]`
    pub pressure: RawPressure,
    /// `[pump]`
    pub pump: RawPump,
    /// `[tank]`
    pub tank: RawTank,
    /// `[actuator]`
    pub actuator: RawActuator,
    /// `[columns]`: canonical quantity name -> the name a log uses
    pub columns: std::collections::BTreeMap<String, String>,
    /// `[sensors]` (absent from files that do not set it)
    #[serde(skip_serializing_if = "RawSensors::is_default")]
    pub sensors: RawSensors,
}

/// `[sensors]`: whether one tank-pressure transducer served every kind's logs.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RawSensors {
    /// "separate" (each kind's logs their own transducer, the default) or "shared" (one
    /// transducer for every kind: a joint fit holds its offset `P_off` once)
    pub pressure: String,
}
impl Default for RawSensors {
    fn default() -> Self {
        RawSensors {
            pressure: "separate".into(),
        }
    }
}
impl RawSensors {
    fn is_default(&self) -> bool {
        *self == RawSensors::default()
    }
}

/// `[ambient]`
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RawAmbient {
    /// absolute ambient pressure, kPa
    pub pressure_kpa: f64,
}
impl Default for RawAmbient {
    fn default() -> Self {
        RawAmbient {
            pressure_kpa: 101.325,
        }
    }
}

/// `[pressure]`
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RawPressure {
    /// "gauge" or "absolute"
    pub reference: String,
}
impl Default for RawPressure {
    fn default() -> Self {
        RawPressure {
            reference: "gauge".into(),
        }
    }
}

/// `[pump]`
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RawPump {
    /// pump length d where a pump log's Extension is 0, mm
    pub initial_length_mm: f64,
    /// stage-1 bore (d > l1), mm
    pub stage1_bore_mm: f64,
    /// stage-2 bore (d <= l2), mm
    pub stage2_bore_mm: f64,
    /// [l2, l1], mm
    pub transition_mm: [f64; 2],
    /// chamber gauge pressure at the first sample of a pump log that begins in motion,
    /// kPa, where the rig says otherwise than the physics (absent: the gas an intake
    /// stroke drew in at ambient, compressed to the log's first length; PHYSICS.md
    /// section 3, "A log that starts in motion")
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start_chamber_kpa: Option<f64>,
}
impl Default for RawPump {
    fn default() -> Self {
        RawPump {
            initial_length_mm: 104.0,
            stage1_bore_mm: 14.0,
            stage2_bore_mm: 17.0,
            transition_mm: [50.0, 56.0],
            start_chamber_kpa: None,
        }
    }
}

/// `[tank]`
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RawTank {
    /// nominal tank volume, mL
    pub volume_ml: f64,
}
impl Default for RawTank {
    fn default() -> Self {
        RawTank { volume_ml: 200.0 }
    }
}

/// `[actuator]`
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RawActuator {
    /// actuator bore, mm
    pub bore_mm: f64,
    /// actuator extension d where an actuator log's Extension is 0, mm
    pub initial_length_mm: f64,
}
impl Default for RawActuator {
    fn default() -> Self {
        RawActuator {
            bore_mm: 32.5,
            initial_length_mm: 0.0,
        }
    }
}

/// Which reference the logs' pressure channel uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PressureReference {
    /// gauge: P - P0
    Gauge,
    /// absolute
    Absolute,
}

/// The checked rig, SI units throughout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rig {
    /// ambient absolute pressure P0, Pa
    pub p0: f64,
    /// the logs' pressure reference
    pub pressure_reference: PressureReference,
    /// pump length where a pump log's Extension is 0, m
    pub pump_initial_length: f64,
    /// nominal stage-1 bore, m
    pub pump_bore1: f64,
    /// nominal stage-2 bore, m
    pub pump_bore2: f64,
    /// nominal l2 (end of stage 2), m
    pub pump_l2: f64,
    /// nominal l1 (start of stage 1), m
    pub pump_l1: f64,
    /// chamber gauge pressure at the first sample of a pump log that begins in motion,
    /// Pa, when `rig.toml` gives it (`[pump] start_chamber_kpa`); None: the physics
    /// gives it ([`crate::model::pump::chamber::ChamberStart::Intake`])
    #[serde(default)]
    pub pump_start_chamber: Option<f64>,
    /// nominal tank volume V_t, m^3
    pub tank_volume: f64,
    /// nominal actuator bore, m
    pub actuator_bore: f64,
    /// actuator extension where an actuator log's Extension is 0, m
    pub actuator_initial_length: f64,
    /// one tank-pressure transducer served every kind (`[sensors] pressure = "shared"`):
    /// a rig fit holds the pressure offset `P_off` once
    #[serde(default)]
    pub pressure_shared: bool,
    /// extra channel names
    #[serde(skip)]
    pub columns: ColumnMap,
    /// the raw file, kept for model files
    #[serde(skip)]
    pub raw: RawRig,
}

impl Default for Rig {
    fn default() -> Self {
        RawRig::default()
            .check(Path::new("rig.toml"))
            .expect("defaults are valid")
    }
}

impl RawRig {
    /// Check every value and convert to SI. `path` is used in messages.
    pub fn check(&self, path: &Path) -> Result<Rig> {
        let err = |key: &str, what: &str| Error::Rig {
            path: path.to_path_buf(),
            message: format!("`{key}`: {what}"),
        };
        let positive = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(err(key, &format!("must be a positive number, found {v}")))
            }
        };
        let p0 = positive("ambient.pressure_kpa", self.ambient.pressure_kpa)? * KPA;
        let pressure_reference = match self.pressure.reference.as_str() {
            "gauge" => PressureReference::Gauge,
            "absolute" => PressureReference::Absolute,
            other => {
                return Err(err(
                    "pressure.reference",
                    &format!("expected \"gauge\" or \"absolute\", found \"{other}\""),
                ))
            }
        };
        let pump_initial_length =
            positive("pump.initial_length_mm", self.pump.initial_length_mm)? * MM;
        let pump_bore1 = positive("pump.stage1_bore_mm", self.pump.stage1_bore_mm)? * MM;
        let pump_bore2 = positive("pump.stage2_bore_mm", self.pump.stage2_bore_mm)? * MM;
        let [l2, l1] = self.pump.transition_mm;
        let pump_l2 = positive("pump.transition_mm", l2)? * MM;
        let pump_l1 = positive("pump.transition_mm", l1)? * MM;
        if pump_l2 >= pump_l1 {
            return Err(err(
                "pump.transition_mm",
                &format!("expected [l2, l1] with l2 < l1, found [{l2}, {l1}]"),
            ));
        }
        let pump_start_chamber = match self.pump.start_chamber_kpa {
            Some(p) if !(p.is_finite() && p >= 0.0) => {
                return Err(err(
                    "pump.start_chamber_kpa",
                    &format!("must be a gauge pressure of 0 or more, kPa, found {p}"),
                ))
            }
            p => p.map(|p| p * KPA),
        };
        let tank_volume = positive("tank.volume_ml", self.tank.volume_ml)? * ML;
        let actuator_bore = positive("actuator.bore_mm", self.actuator.bore_mm)? * MM;
        if !self.actuator.initial_length_mm.is_finite() {
            return Err(err("actuator.initial_length_mm", "must be a finite number"));
        }
        let pressure_shared = match self.sensors.pressure.as_str() {
            "separate" => false,
            "shared" => true,
            other => {
                return Err(err(
                    "sensors.pressure",
                    &format!("expected \"separate\" or \"shared\", found \"{other}\""),
                ))
            }
        };
        let mut columns = ColumnMap::new();
        for (k, v) in &self.columns {
            let q = match k.as_str() {
                "time" => Quantity::Time,
                "displacement" => Quantity::Displacement,
                "force" => Quantity::Force,
                "pressure" => Quantity::Pressure,
                "valve" => Quantity::Valve,
                other => return Err(err(
                    &format!("columns.{other}"),
                    "unknown quantity; expected one of time, displacement, force, pressure, valve",
                )),
            };
            columns.insert(q, v.clone());
        }
        Ok(Rig {
            p0,
            pressure_reference,
            pump_initial_length,
            pump_bore1,
            pump_bore2,
            pump_l2,
            pump_l1,
            pump_start_chamber,
            tank_volume,
            actuator_bore,
            actuator_initial_length: self.actuator.initial_length_mm * MM,
            pressure_shared,
            columns,
            raw: self.clone(),
        })
    }
}

impl Rig {
    /// Read and check `rig.toml`. Unknown keys are errors naming the key, line and column.
    pub fn load(path: &Path) -> Result<Rig> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parse and check the text of a `rig.toml`; `path` is used in messages.
    pub fn parse(text: &str, path: &Path) -> Result<Rig> {
        let raw: RawRig = toml::from_str(text).map_err(|e| {
            let (line, col) = e
                .span()
                .map(|s| {
                    let before = &text[..s.start.min(text.len())];
                    let line = before.matches('\n').count() + 1;
                    let col = before
                        .rsplit('\n')
                        .next()
                        .map(|l| l.chars().count() + 1)
                        .unwrap_or(1);
                    (line, col)
                })
                .unwrap_or((0, 0));
            Error::Rig {
                path: path.to_path_buf(),
                message: format!("line {line}, column {col}: {}", e.message()),
            }
        })?;
        raw.check(path)
    }

    /// Convert a logged pressure (Pa, in the logs' reference) to gauge, Pa.
    pub fn to_gauge(&self, p: f64) -> f64 {
        match self.pressure_reference {
            PressureReference::Gauge => p,
            PressureReference::Absolute => p - self.p0,
        }
    }

    /// The rig written back as TOML (for model files and `synth`).
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.raw).expect("rig serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_match_formats_md() {
        let rig = Rig::parse("", Path::new("rig.toml")).unwrap();
        assert!((rig.p0 - 101_325.0).abs() < 1e-6);
        assert!((rig.pump_l1 - 0.056).abs() < 1e-12);
        assert!((rig.tank_volume - 200e-6).abs() < 1e-15);
    }

    #[test]
    fn a_typo_names_the_key() {
        let e = Rig::parse("[tank]\nvolum_ml = 3\n", Path::new("r/rig.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("volum_ml"), "{e}");
        assert!(e.contains("line 2"), "{e}");
    }

    #[test]
    fn columns_map_to_quantities() {
        let rig = Rig::parse(
            "[columns]\nforce = \"Response (Trigger)\"\n",
            Path::new("rig.toml"),
        )
        .unwrap();
        assert_eq!(
            rig.columns.get(&Quantity::Force).map(String::as_str),
            Some("Response (Trigger)")
        );
        assert!(Rig::parse("[columns]\nfroce = \"x\"\n", Path::new("rig.toml")).is_err());
    }

    #[test]
    fn the_start_chamber_pressure_is_optional_checked_and_written_only_when_given() {
        let rig = Rig::parse("[pump]\nstart_chamber_kpa = 12.5\n", Path::new("rig.toml")).unwrap();
        assert_eq!(rig.pump_start_chamber, Some(12.5 * KPA));
        assert!(rig.to_toml().contains("start_chamber_kpa = 12.5"));
        assert_eq!(Rig::default().pump_start_chamber, None);
        assert!(!Rig::default().to_toml().contains("start_chamber"));
        let e = Rig::parse("[pump]\nstart_chamber_kpa = -3\n", Path::new("r/rig.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("pump.start_chamber_kpa") && e.contains("r/rig.toml"),
            "{e}"
        );
    }

    #[test]
    fn round_trips_through_toml() {
        let rig = Rig::default();
        let again = Rig::parse(&rig.to_toml(), Path::new("rig.toml")).unwrap();
        assert_eq!(rig, again);
    }
}
