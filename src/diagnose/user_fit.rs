//! Fit user effects beside a model ([`crate::diagnose::joint`]) on the model's own data, and the
//! model file that records them ([`crate::effect_file::record`]) with metrics of model + terms.

use super::user_effect::Sum;
use crate::diagnose::custom::{fit_custom, param_table, CustomEffect};
use crate::diagnose::{Evaluation, Part, Subject};
use crate::effect_file::{record, EffectFile, UserEffect};
use crate::modelfile::{Channels, Metrics, ModelFile, RegimeSummary};
use crate::stats;
use crate::{Error, Result};

/// Fit `effects` (from `file`, recorded as `label`) beside `base`, a model fitted with
/// its catalogue effects on the subject's data, jointly ([`fit_custom`], as `diagnose` scores them). Returns `base`'s file (data, rig,
/// parent) with the refitted parameters, the user effects' parameters under their declared names, the records and the
/// metrics of model + terms.
pub fn fit_user_effects<S: Subject + ?Sized>(
    subject: &S,
    base: &ModelFile,
    effects: &[&UserEffect],
    file: &EffectFile,
    label: &str,
) -> Result<ModelFile> {
    for e in effects {
        if !e.applies_to(subject.kind()) {
            return Err(Error::Data(format!(
                "user effect `{}` does not apply to {} logs (its kinds: {})",
                e.name,
                subject.kind().name(),
                e.kinds
                    .iter()
                    .map(|k| k.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        if let Some(p) = e
            .params
            .iter()
            .find(|p| base.parameters.contains_key(&p.name))
        {
            return Err(Error::Data(format!(
                "user effect `{}`: its parameter `{}` has the name of one of the model's own ({}); rename it in {}",
                e.name,
                p.name,
                base.parameters.keys().cloned().collect::<Vec<_>>().join(", "),
                file.path.display()
            )));
        }
    }
    let sum = Sum::new(effects.to_vec());
    let cf = fit_custom(subject, &sum, base, Part::All)?;
    let mut out = base.clone();
    out.parameters = cf.model.parameters.clone();
    out.nuisance = cf.model.nuisance.clone();
    out.covariance = cf.model.covariance.clone();
    let table = param_table(&sum, &cf.params, &cf.stderr);
    for (name, p) in &table {
        out.covariance.names.push(name.clone());
        for row in out.covariance.matrix.iter_mut() {
            row.push(f64::NAN);
        }
        let n = out.covariance.names.len();
        let mut row = vec![f64::NAN; n];
        row[n - 1] = p.stderr * p.stderr;
        out.covariance.matrix.push(row);
    }
    out.parameters.extend(table);
    // the parent's intervals no longer hold: the model was refitted beside the terms
    crate::fit::uncertainty::attach_covariance(
        &mut out,
        "user effects are fitted jointly by Gauss-Newton: covariance intervals, not profiles",
    );
    record::store(&mut out, effects, file, label);
    let k = out.parameters.len() + out.nuisance.len();
    out.metrics = metrics(&cf.evaluation, k, &base.metrics.solver);
    Ok(out)
}

fn summary(name: String, r: &[f64]) -> RegimeSummary {
    RegimeSummary {
        name,
        n: r.len(),
        rmse_force_n: stats::rmse(r),
        mean_force_n: r.iter().sum::<f64>() / r.len().max(1) as f64,
    }
}

/// The metrics of an evaluation with `k` free parameters (PHYSICS.md section 7).
pub fn metrics(e: &Evaluation, k: usize, solver: &str) -> Metrics {
    let has_p = !e.pressure_residual.is_empty() && e.pressure_noise.is_finite();
    let group = |of: &dyn Fn(usize) -> usize, names: &[String]| -> Vec<RegimeSummary> {
        names
            .iter()
            .enumerate()
            .map(|(g, name)| {
                let r: Vec<f64> = (0..e.force_residual.len())
                    .filter(|&i| of(i) == g)
                    .map(|i| e.force_residual[i])
                    .collect();
                summary(name.clone(), &r)
            })
            .filter(|s| s.n > 0)
            .collect()
    };
    Metrics {
        rmse: Channels {
            force_n: stats::rmse(&e.force_residual),
            pressure_kpa: has_p.then(|| stats::rmse(&e.pressure_residual)),
        },
        noise_floor: Channels {
            force_n: e.force_noise,
            pressure_kpa: has_p.then_some(e.pressure_noise),
        },
        bic: stats::bic(e.chi2(), k, e.n()),
        chi2: e.chi2(),
        n_samples: e.n(),
        n_params: k,
        regimes: group(&|i| e.regime[i] as usize, &e.regime_names),
        files: group(&|i| e.file[i], &e.files),
        solver: format!("{solver}; user effects jointly by Gauss-Newton"),
    }
}
