//! Checks that a model file can be trusted (issue 6): its schema, finite parameters inside
//! physical bounds, the data it names unchanged since the fit, and the lab's limits.

use crate::dataset::Kind;
use crate::modelfile::matching::{Matching, Side};
use crate::modelfile::{sha256_hex, ModelFile};
use crate::{Error, Result};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One failed check.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Failure {
    /// the model file
    pub file: PathBuf,
    /// what failed, in a sentence
    pub what: String,
}

/// `fits/limits.toml`: per kind, the largest RMSE and the parameter ranges the lab accepts.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// `[pump]`
    #[serde(default)]
    pub pump: Option<KindLimits>,
    /// `[actuator]`
    #[serde(default)]
    pub actuator: Option<KindLimits>,
    /// `[transient]`
    #[serde(default)]
    pub transient: Option<KindLimits>,
}

/// The limits of one kind.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KindLimits {
    /// largest accepted force RMSE, N
    pub max_rmse_force_n: Option<f64>,
    /// largest accepted tank-pressure RMSE, kPa
    pub max_rmse_pressure_kpa: Option<f64>,
    /// accepted `[low, high]` per parameter, in the file's units
    #[serde(default)]
    pub parameters: BTreeMap<String, [f64; 2]>,
}

impl Limits {
    /// Read a limits file; unknown keys are errors naming the key.
    pub fn load(path: &Path) -> Result<Limits> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        toml::from_str(&text).map_err(|e| Error::File {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }

    fn of(&self, k: Kind) -> Option<&KindLimits> {
        match k {
            Kind::Pump => self.pump.as_ref(),
            Kind::Actuator => self.actuator.as_ref(),
            Kind::Transient => self.transient.as_ref(),
        }
    }
}

/// Schema, finiteness and physical bounds of one loaded model file: its parameters
/// ([`check_parameters`]) and its metrics.
pub fn check_model(path: &Path, m: &ModelFile) -> Vec<Failure> {
    let mut out = check_parameters(path, m);
    if out.is_empty() {
        if let Err(what) = build(m) {
            out.push(Failure {
                file: path.to_path_buf(),
                what,
            });
        }
    }
    // fits/<kind>/vNNNN.json: a file in another kind's folder is found by the wrong consumer
    let folder = path
        .parent()
        .and_then(|p| p.file_name())
        .and_then(|n| n.to_str());
    if let Some(folder) = folder.filter(|f| Kind::ALL.iter().any(|k| k.name() == *f)) {
        if folder != m.kind.name() {
            out.push(Failure {
                file: path.to_path_buf(),
                what: format!(
                    "a model file of kind {} in a {folder}/ folder: fits/<kind>/ holds that kind's models only",
                    m.kind.name()
                ),
            });
        }
    }
    for (name, v) in [
        ("rmse.force_n", m.metrics.rmse.force_n),
        ("noise_floor.force_n", m.metrics.noise_floor.force_n),
    ] {
        if !v.is_finite() || v < 0.0 {
            out.push(Failure {
                file: path.to_path_buf(),
                what: format!("metric {name} is not a finite non-negative number ({v})"),
            });
        }
    }
    out
}

/// Build the model of `m`'s kind from its parameters (as `compare`, `report` and `export`
/// do): the reason it cannot be built (a parameter its model or effects need is missing, a
/// model name this sysid does not evaluate), in a sentence.
fn build(m: &ModelFile) -> std::result::Result<(), String> {
    let built = match m.kind {
        Kind::Pump => crate::model::pump::PumpModel::from_model_file(m).map(drop),
        Kind::Actuator => crate::model::actuator::ActuatorModel::from_model_file(m).map(drop),
        Kind::Transient => crate::model::transient::TransientModel::from_model_file(m).map(drop),
    };
    built.map_err(|e| match e {
        // the model's own errors name a made-up path (`pump/v0001.json`): the file is the caller's
        Error::ModelFile { message, .. } => message,
        e => e.to_string(),
    })
}

/// A model file that loads but whose model cannot be built (see [`check_model`]) is bad
/// input: the error names `path`, what is wrong, and what to do.
pub fn buildable(path: &Path, m: &ModelFile) -> Result<()> {
    build(m).map_err(|what| Error::ModelFile {
        path: path.to_path_buf(),
        message: format!(
            "{what}: the file is damaged or edited by hand; restore it, or fit the {} model again (sysid fit-{})",
            m.kind.name(),
            m.kind.name()
        ),
    })
}

/// Every parameter finite and inside its physical bounds, `all_effects` (where the file
/// has it) what `effects` and `extra.user_effects` hold, `l2 < l1`, a stable transient.
pub fn check_parameters(path: &Path, m: &ModelFile) -> Vec<Failure> {
    let mut out = vec![];
    let fail = |what: String| Failure {
        file: path.to_path_buf(),
        what,
    };
    if m.parameters.is_empty() {
        out.push(fail("has no parameters".into()));
    }
    for (name, p) in &m.parameters {
        if !p.value.is_finite() {
            out.push(fail(format!(
                "parameter {name} is not finite ({})",
                p.value
            )));
            continue;
        }
        if !(p.stderr.is_finite() || p.stderr.is_nan()) || p.stderr < 0.0 {
            out.push(fail(format!(
                "parameter {name} has an invalid standard error ({})",
                p.stderr
            )));
        }
        let bounds = m.physical_bounds(name);
        if let Some((lo, hi)) = bounds {
            if p.value < lo || p.value > hi {
                out.push(fail(format!(
                    "parameter {name} = {} {} is outside its physical bounds [{lo}, {hi}]",
                    p.value, p.unit
                )));
            }
        }
    }
    if !m.all_effects_agree() {
        let names = |v: &[crate::modelfile::effects::EffectEntry]| -> String {
            let n: Vec<String> = v
                .iter()
                .map(|e| format!("{} ({})", e.name, e.source.name()))
                .collect();
            n.join(", ")
        };
        out.push(fail(format!(
            "all_effects lists {}, but effects and extra.user_effects hold {}",
            names(&m.all_effects),
            names(&m.effect_entries())
        )));
    }
    if let (Some(l1), Some(l2)) = (m.value("l1"), m.value("l2")) {
        if l2 >= l1 {
            out.push(fail(format!("l2 = {l2} mm is not below l1 = {l1} mm")));
        }
    }
    if m.kind == Kind::Transient {
        if let (Some(k1), Some(k2), Some(k3)) = (m.value("k1"), m.value("k2"), m.value("k3")) {
            let wn = (k3 / k1).sqrt();
            let zeta = k2 / (2.0 * (k1 * k3).sqrt());
            if !(wn.is_finite() && wn > 0.0 && zeta.is_finite() && zeta > 0.0) {
                out.push(fail(format!(
                    "the transient is not stable: omega_n = {wn}, zeta = {zeta}"
                )));
            }
        }
    }
    out
}

/// Whether each data file the model names still has its recorded sha256, without a data
/// set to look in: a path is tried under the data set's root the file records
/// ([`ModelFile::data_root`]), then as recorded, then relative to `base` (the folder
/// validation runs from).
pub fn check_data(path: &Path, m: &ModelFile, base: &Path) -> Vec<Failure> {
    let mut out = vec![];
    for d in &m.data {
        let tries: Vec<PathBuf> = m
            .data_root
            .iter()
            .map(|r| Path::new(r).join(&d.path))
            .chain([PathBuf::from(&d.path), base.join(&d.path)])
            .collect();
        let p = tries
            .iter()
            .find(|p| p.exists())
            .unwrap_or(&tries[tries.len() - 1]);
        match std::fs::read(p) {
            Ok(bytes) => {
                if sha256_hex(&bytes) != d.sha256 {
                    out.push(Failure {
                        file: path.to_path_buf(),
                        what: format!("stale: data file {} has changed since the fit (sha256 differs); refit on purpose", d.path),
                    });
                }
            }
            Err(e) => out.push(Failure {
                file: path.to_path_buf(),
                what: format!("data file {} cannot be read: {e}", d.path),
            }),
        }
    }
    out
}

/// Whether each data file the model names is a log of the data set `dataset` (as given)
/// with its recorded sha256, as `found` matched them ([`crate::modelfile::matching`]: by its path
/// under the data set, or by its bytes): the check of `validate --data`, which does not
/// depend on the folder it runs from.
pub fn check_data_in(path: &Path, m: &ModelFile, found: &Matching, dataset: &Path) -> Vec<Failure> {
    let fail = |what: String| Failure {
        file: path.to_path_buf(),
        what,
    };
    let recorded = |p: &str| m.data.iter().any(|d| d.path == p);
    found
        .unmatched
        .iter()
        .filter(|u| u.side == Side::Record && recorded(&u.path))
        .map(|u| match &u.changed {
            Some(log) => fail(format!(
                "stale: data file {} has changed since the fit (sha256 differs: {log}); refit on purpose",
                u.path
            )),
            None => fail(format!(
                "data file {} is not in the data set {}: no log there has its path under it or its sha256",
                u.path,
                dataset.display()
            )),
        })
        .collect()
}

/// The lab's limits for this model's kind.
pub fn check_limits(path: &Path, m: &ModelFile, limits: &Limits) -> Vec<Failure> {
    let mut out = vec![];
    let Some(l) = limits.of(m.kind) else {
        return out;
    };
    let fail = |what: String| Failure {
        file: path.to_path_buf(),
        what,
    };
    if let Some(max) = l.max_rmse_force_n {
        if m.metrics.rmse.force_n > max {
            out.push(fail(format!(
                "force RMSE {:.4} N exceeds the limit {max} N",
                m.metrics.rmse.force_n
            )));
        }
    }
    if let (Some(max), Some(r)) = (l.max_rmse_pressure_kpa, m.metrics.rmse.pressure_kpa) {
        if r > max {
            out.push(fail(format!(
                "tank-pressure RMSE {r:.4} kPa exceeds the limit {max} kPa"
            )));
        }
    }
    for (name, [lo, hi]) in &l.parameters {
        match m.parameters.get(name) {
            Some(p) if p.value < *lo || p.value > *hi => out.push(fail(format!(
                "parameter {name} = {} {} is outside the lab's range [{lo}, {hi}]",
                p.value, p.unit
            ))),
            _ => {}
        }
    }
    out
}

/// Every model file below `fits_dir` (`<kind>/vNNNN.json`), in kind and version order.
pub fn model_files(fits_dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = vec![];
    for k in Kind::ALL {
        for (_, p) in crate::modelfile::versions(&fits_dir.join(k.name()))? {
            out.push(p);
        }
    }
    Ok(out)
}

/// Every rig model file below `fits_dir` (`rig/vNNNN.json`), in version order.
pub fn rig_model_files(fits_dir: &Path) -> Result<Vec<PathBuf>> {
    Ok(crate::modelfile::versions(&fits_dir.join("rig"))?
        .into_iter()
        .map(|(_, p)| p)
        .collect())
}

/// The checks of a rig model file: each kind's model as [`check_model`] checks a kind's
/// file (named `PATH#KIND`), and the shared parameters: each kind's value fitted alone
/// must agree with the others' within [`crate::modelfile::rig::AGREE_SIGMAS`] standard
/// errors of their difference (a disagreement is the mark of an effect only one kind's
/// logs see: `sysid diagnose` of the file names it).
pub fn check_rig(path: &Path, m: &crate::modelfile::rig::RigModelFile) -> Vec<Failure> {
    let mut out = vec![];
    for (kind, model) in &m.models {
        let at = PathBuf::from(format!("{}#{kind}", path.display()));
        out.extend(check_model(&at, model));
    }
    for p in &m.shared {
        let (agree, sigmas) = crate::modelfile::rig::SharedParam::compare(&p.alone);
        if !agree {
            let alone: Vec<String> = p
                .alone
                .iter()
                .map(|(k, e)| format!("{k} {:.4} ± {:.4}", e.value, e.stderr))
                .collect();
            out.push(Failure {
                file: path.to_path_buf(),
                what: format!(
                    "the kinds disagree on {} ({}: {} {}, {sigmas:.0} standard errors apart): an effect only one kind sees is missing; `sysid diagnose {}` names it",
                    p.name,
                    p.unit,
                    alone.join(" against "),
                    p.unit,
                    path.display()
                ),
            });
        }
    }
    out
}

/// Each kind's model of a rig fit checked as `fit-*` checks a kind's before it writes it
/// (issue 27): every parameter finite and within its physical bounds `lower <= value <=
/// upper` ([`ModelFile::physical_bounds`]), and the rest of
/// [`check_parameters`], the very checks `sysid validate` makes of a
/// rig file's kinds. A first fit and a refit alike; otherwise [`Error::NoConvergence`]
/// (exit 1) naming the kind, the parameter (and the effect it belongs to) and what to
/// try, and no file is written.
pub fn within_physical_range(fit: &crate::fit::rig::RigFit) -> Result<()> {
    for (kind, m) in &fit.models {
        let failures = check_parameters(Path::new("the fit"), m);
        if failures.is_empty() {
            continue;
        }
        let k = kind.name();
        // the effects whose parameters are named in the failures
        let of: Vec<String> = (m.effects.iter())
            .filter(|e| {
                e.params(*kind).iter().any(|s| {
                    let named = format!("parameter {} ", s.name);
                    failures.iter().any(|f| f.what.starts_with(&named))
                })
            })
            .map(|e| format!("{k}.{}", e.name()))
            .collect();
        let what: Vec<String> = failures.iter().map(|f| f.what.clone()).collect();
        let try_ = if of.is_empty() {
            format!("`sysid fit-{k} DATA` and `sysid diagnose` of its model say which effects the {k}'s logs support")
        } else {
            format!(
                "fit the rig without {} (`sysid fit-{k} DATA` and `sysid diagnose` of its model say which effects the {k}'s logs support)",
                of.join(", ")
            )
        };
        return Err(Error::NoConvergence(format!(
            "the {k}'s model of the rig fit ended outside the physical range, so no model file was written: {}{}; an effect the {k}'s logs do not hold fits to an unphysical value: {try_}",
            what.join("; "),
            if of.is_empty() {
                String::new()
            } else {
                format!(" (of {})", of.join(", "))
            }
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effect::Effect;
    use crate::modelfile::{Param, ParamOwned};
    use crate::rig::RawRig;

    fn pump() -> ModelFile {
        let mut m = ModelFile::new(
            Kind::Pump,
            "boyle",
            vec![Effect::SealFriction],
            RawRig::default(),
        );
        for (n, v, u) in [
            ("V_t", 200.0, "mL"),
            ("l1", 56.0, "mm"),
            ("l2", 50.0, "mm"),
            ("bore1", 14.0, "mm"),
            ("bore2", 17.0, "mm"),
            ("F_c", 1.5, "N"),
        ] {
            m.parameters.insert(
                n.into(),
                ParamOwned::from(Param {
                    value: v,
                    stderr: 0.01,
                    unit: u,
                }),
            );
        }
        m.metrics.rmse.force_n = 0.05;
        m.metrics.noise_floor.force_n = 0.05;
        m
    }

    #[test]
    fn a_sound_model_passes_and_each_fault_has_its_own_message() {
        let p = Path::new("v0001.json");
        assert!(check_model(p, &pump()).is_empty());
        let mut m = pump();
        m.parameters.get_mut("l2").unwrap().value = 60.0;
        let f = check_model(p, &m);
        assert!(f.iter().any(|f| f.what.contains("l2 = 60")), "{f:?}");
        let mut m = pump();
        m.parameters.get_mut("F_c").unwrap().value = -3.0;
        assert!(check_model(p, &m)
            .iter()
            .any(|f| f.what.contains("F_c") && f.what.contains("bounds")));
        let mut m = pump();
        m.parameters.get_mut("V_t").unwrap().value = f64::NAN;
        assert!(check_model(p, &m)
            .iter()
            .any(|f| f.what.contains("not finite")));
    }

    #[test]
    fn limits_catch_a_large_rmse() {
        let limits: Limits = toml::from_str(
            "[pump]\nmax_rmse_force_n = 0.01\n[pump.parameters]\nV_t = [150.0, 250.0]\n",
        )
        .unwrap();
        let f = check_limits(Path::new("v"), &pump(), &limits);
        assert_eq!(f.len(), 1, "{f:?}");
        assert!(toml::from_str::<Limits>("[pmup]\n").is_err());
    }
}
