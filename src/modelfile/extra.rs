//! What a model file keeps beside its parameters, typed per kind. On disk it is the
//! file's `extra` object, unchanged in shape (schema v1); [`Extra`] is how the code
//! reads and writes it, so that no reader looks a key up by a string of its own.
//! User effects' records (`extra.user_effects`) belong to `effect_file::record`, which
//! reads and writes them beside these.

use super::ModelFile;
use crate::dataset::Kind;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The `extra` of a model file, by its kind.
#[derive(Debug, Clone, PartialEq)]
pub enum Extra {
    /// a pump model's figures
    Pump(PumpExtra),
    /// the actuator keeps nothing there of its own
    Actuator,
    /// a transient model's figures
    Transient(TransientExtra),
}

/// A pump model's `extra`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PumpExtra {
    /// per stroke: its file, start, knee measured and predicted, RMSE
    /// (`fit::pump::StrokeInfo`, kept as written for reports)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub strokes: Option<serde_json::Value>,
    /// the parameters' correlation matrix, `C_ij / sqrt(C_ii C_jj)` (null where undefined)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub correlation: Option<Vec<Vec<Option<f64>>>>,
    /// the names of the correlation matrix's rows
    #[serde(skip_serializing_if = "Option::is_none")]
    pub correlation_names: Option<Vec<String>>,
    /// the shortest pump length the logs reached, mm (the stage-wise model's domain)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub d_min_mm: Option<f64>,
}

/// One parameter derived from the fitted ones (`omega_n = sqrt(k3 / k1)`, ...).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Derived {
    /// its value, in `unit` (null on disk where undefined)
    #[serde(deserialize_with = "nan_if_null")]
    pub value: f64,
    /// its standard error (null on disk where undefined)
    #[serde(deserialize_with = "nan_if_null")]
    pub stderr: f64,
    /// its unit
    pub unit: String,
}

/// A number that JSON wrote as null because it was not finite.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// How a transient fit scaled each log's force to the step `s_v(t)`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Normalisation {
    /// by the log's own plateau (`plateau`)
    Plateau,
    /// by `F_static(d_hold)` of an actuator model file, at this path when known
    /// (`static:PATH`, or `static` for one that exists only in memory)
    Static(Option<String>),
}

impl TryFrom<String> for Normalisation {
    type Error = String;
    fn try_from(s: String) -> std::result::Result<Self, String> {
        match s.as_str() {
            "plateau" => Ok(Normalisation::Plateau),
            "static" => Ok(Normalisation::Static(None)),
            _ => match s.strip_prefix("static:") {
                Some(p) => Ok(Normalisation::Static(Some(p.to_string()))),
                None => Err(format!(
                    "normalisation `{s}`: expected `plateau`, `static` or `static:PATH`"
                )),
            },
        }
    }
}

impl From<Normalisation> for String {
    fn from(n: Normalisation) -> String {
        match n {
            Normalisation::Plateau => "plateau".into(),
            Normalisation::Static(None) => "static".into(),
            Normalisation::Static(Some(p)) => format!("static:{p}"),
        }
    }
}

/// A transient model's `extra`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TransientExtra {
    /// `omega_n` (rad/s) and `zeta`, from k1, k2, k3
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub derived: BTreeMap<String, Derived>,
    /// how each log's force was scaled to the step
    #[serde(skip_serializing_if = "Option::is_none")]
    pub normalisation: Option<Normalisation>,
    /// each log's reference force `F_ref`, N, by path
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub f_ref_n: BTreeMap<String, Option<f64>>,
    /// each log's tank pressure at the step, kPa gauge, by path (None where unknown)
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub p_t0_kpa: BTreeMap<String, Option<f64>>,
    /// each log's plateau force, N, by path
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub plateau_n: BTreeMap<String, Option<f64>>,
}

impl TransientExtra {
    /// The actuator model file a static normalisation names, if any.
    pub fn static_path(&self) -> Option<&str> {
        match &self.normalisation {
            Some(Normalisation::Static(p)) => p.as_deref(),
            _ => None,
        }
    }
}

impl ModelFile {
    /// The file's `extra`, typed by its kind; a key of the wrong shape is an error that
    /// names it.
    pub fn typed_extra(&self) -> Result<Extra> {
        fn typed<T: Default + for<'de> Deserialize<'de>>(m: &ModelFile) -> Result<T> {
            if m.extra.is_null() {
                return Ok(T::default());
            }
            serde_json::from_value(m.extra.clone()).map_err(|e| Error::ModelFile {
                path: std::path::PathBuf::from(format!("the {} model file", m.kind.name())),
                message: format!("extra: {e}"),
            })
        }
        Ok(match self.kind {
            Kind::Pump => Extra::Pump(typed(self)?),
            Kind::Actuator => Extra::Actuator,
            Kind::Transient => Extra::Transient(typed(self)?),
        })
    }

    /// A pump file's `extra` (the default for another kind's file).
    pub fn pump_extra(&self) -> Result<PumpExtra> {
        Ok(match self.typed_extra()? {
            Extra::Pump(e) => e,
            Extra::Actuator | Extra::Transient(_) => PumpExtra::default(),
        })
    }

    /// A transient file's `extra` (the default for another kind's file).
    pub fn transient_extra(&self) -> Result<TransientExtra> {
        Ok(match self.typed_extra()? {
            Extra::Transient(e) => e,
            Extra::Actuator | Extra::Pump(_) => TransientExtra::default(),
        })
    }

    /// Set the kind's `extra` figures in place of the ones it held (a figure left empty is
    /// gone), keeping what else the object holds (the user effects' records).
    pub fn set_extra(&mut self, extra: &Extra) {
        let value = match extra {
            Extra::Pump(e) => serde_json::to_value(e),
            Extra::Transient(e) => serde_json::to_value(e),
            Extra::Actuator => return,
        }
        .expect("extra serialises");
        let held = match self.typed_extra() {
            Ok(Extra::Pump(e)) => serde_json::to_value(e).ok(),
            Ok(Extra::Transient(e)) => serde_json::to_value(e).ok(),
            _ => None,
        };
        if !self.extra.is_object() {
            self.extra = serde_json::json!({});
        }
        if let (Some(out), Some(serde_json::Value::Object(held))) =
            (self.extra.as_object_mut(), held)
        {
            for k in held.keys() {
                out.remove(k);
            }
        }
        if let (Some(out), serde_json::Value::Object(new)) = (self.extra.as_object_mut(), value) {
            out.extend(new);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::RawRig;

    #[test]
    fn a_transient_extra_round_trips_through_the_files_json_and_keeps_other_keys() {
        let mut m = ModelFile::new(Kind::Transient, "ode2", vec![], RawRig::default());
        m.extra = serde_json::json!({"user_effects": [1]});
        let mut e = TransientExtra {
            normalisation: Some(Normalisation::Static(Some(
                "fits/actuator/v0001.json".into(),
            ))),
            ..Default::default()
        };
        e.f_ref_n.insert("a.csv".into(), Some(12.5));
        e.plateau_n.insert("a.csv".into(), None);
        let nan = Derived {
            value: f64::NAN,
            stderr: 0.5,
            unit: "".into(),
        };
        e.derived.insert("zeta".into(), nan);
        m.set_extra(&Extra::Transient(e));
        assert_eq!(m.extra["normalisation"], "static:fits/actuator/v0001.json");
        assert_eq!(m.extra["user_effects"], serde_json::json!([1]));
        assert!(m.extra["derived"]["zeta"]["value"].is_null());
        let back = m.transient_extra().unwrap();
        assert_eq!(back.static_path(), Some("fits/actuator/v0001.json"));
        assert_eq!(back.f_ref_n["a.csv"], Some(12.5));
        assert!(back.derived["zeta"].value.is_nan());
        assert_eq!(m.pump_extra().unwrap(), PumpExtra::default());
    }

    #[test]
    fn a_normalisation_of_another_shape_is_refused_by_name() {
        let mut m = ModelFile::new(Kind::Transient, "ode2", vec![], RawRig::default());
        m.extra = serde_json::json!({"normalisation": "by-hand"});
        let e = m.transient_extra().unwrap_err().to_string();
        assert!(e.contains("by-hand") && e.contains("static:PATH"), "{e}");
        for s in ["plateau", "static", "static:x.json"] {
            let n = Normalisation::try_from(s.to_string()).unwrap();
            assert_eq!(String::from(n), s);
        }
    }
}
