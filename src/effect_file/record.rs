//! User effects as a model file records them, in `extra.user_effects`: the formula, its
//! parameters' units, bounds and starts, the effect file it came from and that file's
//! sha256. The fitted values sit in the model file's `parameters` under their declared
//! names, so `report`, `compare` and `history` read them like any other; model files
//! without user effects load as before.

use super::formula::{Formula, Vars};
use super::CustomParam;
use super::{EffectFile, UserEffect};
use crate::modelfile::ModelFile;
use crate::{Error, Result};
use std::path::{Path, PathBuf};

pub use crate::modelfile::user_effects::{names, records, ParamDecl, Record, StateDecl, KEY};

impl Record {
    /// The record of `effect` from `file`, recorded as `label`.
    pub fn of(effect: &UserEffect, file: &EffectFile, label: &str) -> Record {
        Record {
            name: effect.name.clone(),
            kinds: effect.kinds.clone(),
            force: effect.force.as_ref().map(|f| f.text().to_string()),
            pressure: effect.pressure.as_ref().map(|f| f.text().to_string()),
            params: effect
                .params
                .iter()
                .map(|p| {
                    let d = ParamDecl {
                        unit: p.unit.clone(),
                        start: p.start,
                        min: p.lower,
                        max: p.upper,
                    };
                    (p.name.clone(), d)
                })
                .collect(),
            states: effect
                .states
                .iter()
                .map(|s| {
                    let d = StateDecl {
                        rate: s.rate.text().to_string(),
                        start: s.start.text().to_string(),
                    };
                    (s.name.clone(), d)
                })
                .collect(),
            file: label.to_string(),
            sha256: file.sha256.clone(),
        }
    }

    /// The effect compiled again from the record (`path`, the model file, for messages).
    pub fn compile(&self, path: &Path) -> Result<UserEffect> {
        let params: Vec<String> = self.params.keys().cloned().collect();
        let names: Vec<String> = (params.iter().cloned())
            .chain(self.states.keys().cloned())
            .collect();
        let compile_over =
            |names: &[String], key: &str, text: &Option<String>| -> Result<Option<Formula>> {
                let Some(text) = text else { return Ok(None) };
                Formula::compile(text, names)
                    .map(Some)
                    .map_err(|e| Error::ModelFile {
                        path: path.to_path_buf(),
                        message: format!(
                            "user effect `{}`, {key} = \"{text}\": {}",
                            self.name, e.message
                        ),
                    })
            };
        let compile = |key: &str, text: &Option<String>| compile_over(&names, key, text);
        let force = compile("force", &self.force)?;
        let pressure = compile("pressure", &self.pressure)?;
        let mut states = vec![];
        for (s, d) in &self.states {
            let rate = compile(&format!("states.{s}.rate"), &Some(d.rate.clone()))?;
            let start = compile_over(
                &params,
                &format!("states.{s}.start"),
                &Some(d.start.clone()),
            )?;
            states.push(super::UserState {
                name: s.clone(),
                rate: rate.expect("given"),
                start: start.expect("given"),
            });
        }
        let params = self
            .params
            .iter()
            .map(|(n, d)| CustomParam {
                name: n.clone(),
                unit: d.unit.clone(),
                lower: d.min,
                upper: d.max,
                start: d.start,
            })
            .collect();
        Ok(UserEffect {
            name: self.name.clone(),
            kinds: self.kinds.clone(),
            force,
            pressure,
            params,
            states,
        })
    }
}

/// Record `effects` (from `file`, recorded as `label`) in `m`, beside any already there.
pub fn store(m: &mut ModelFile, effects: &[&UserEffect], file: &EffectFile, label: &str) {
    let mut all = records(m).unwrap_or_default();
    all.extend(effects.iter().map(|e| Record::of(e, file, label)));
    if !m.extra.is_object() {
        m.extra = serde_json::json!({});
    }
    m.extra[KEY] = serde_json::to_value(all).expect("records serialise");
}

/// The user effects a model file records, compiled, each with its fitted parameters.
pub fn fitted(m: &ModelFile) -> Result<Vec<(UserEffect, Vec<f64>)>> {
    let here = PathBuf::from(format!("model file v{:04}", m.version));
    records(m)?
        .iter()
        .map(|r| {
            let e = r.compile(&here)?;
            let p = e
                .params
                .iter()
                .map(|p| {
                    m.value(&p.name).ok_or_else(|| Error::ModelFile {
                        path: here.clone(),
                        message: format!(
                            "user effect `{}` has no fitted value of its parameter `{}`",
                            r.name, p.name
                        ),
                    })
                })
                .collect::<Result<Vec<f64>>>()?;
            Ok((e, p))
        })
        .collect()
}

/// Add the terms of the user effects `m` records to a predicted force (N) and tank
/// pressure (Pa), sample by sample: `F += force(x_i, u)`, `P_t += 1000 pressure(x_i, u)`.
pub fn add_terms(
    m: &ModelFile,
    physical: &[Vars],
    force: &mut [f64],
    pressure_pa: &mut [f64],
) -> Result<()> {
    for (e, p) in fitted(m)? {
        if !e.states.is_empty() {
            // the states run along the log's samples, from its first
            let (f, q) = super::states::along(&e, physical, |_| false, &p);
            force.iter_mut().zip(&f).for_each(|(a, b)| *a += b);
            (pressure_pa.iter_mut().zip(&q)).for_each(|(a, b)| *a += b * crate::units::KPA);
            continue;
        }
        if let Some(t) = &e.force {
            for (f, x) in force.iter_mut().zip(physical) {
                *f += t.eval(x, &p);
            }
        }
        if let Some(t) = &e.pressure {
            for (q, x) in pressure_pa.iter_mut().zip(physical) {
                *q += t.eval(x, &p) * crate::units::KPA;
            }
        }
    }
    Ok(())
}

/// Find the effect file a model file's user effects came from again, for a refit on
/// `data`: the recorded path relative to the data set, else as recorded; its sha256 must
/// be the recorded one.
pub fn find_file(m: &ModelFile, data: &Path) -> Result<Option<EffectFile>> {
    let recs = records(m)?;
    let Some(r) = recs.first() else {
        return Ok(None);
    };
    let candidates = [data.join(&r.file), PathBuf::from(&r.file)];
    let Some(path) = candidates.iter().find(|p| p.is_file()) else {
        return Err(Error::Data(format!(
            "the model's user effect `{}` came from the effect file {}, which is neither in {} nor at that path: put it back (or refit with --effect-file)",
            r.name,
            r.file,
            data.display()
        )));
    };
    let file = EffectFile::load(path)?;
    for r in &recs {
        if r.sha256 != file.sha256 {
            return Err(Error::Data(format!(
                "{}: the effect file has changed since the fit (sha256 {}, the model recorded {}); user effect `{}` may no longer be the one fitted: refit on purpose",
                path.display(),
                &file.sha256[..12],
                &r.sha256[..12.min(r.sha256.len())],
                r.name
            )));
        }
    }
    Ok(Some(file))
}
