//! Fitting the pump models to pump logs: the Boyle-law model (PHYSICS.md section 3) by
//! nonlinear least squares on force and tank pressure together, and the paper's
//! stage-wise polynomials (eq. 4) by linear least squares. [`fit_pump`] is the entry
//! point; [`predict`] evaluates a model file over logs.

mod boyle;
mod prepare;
mod stagewise;

pub use crate::fit::options::PumpModelKind;
pub use crate::fit::start::Start;
pub use boyle::{Boyle, BoyleLayout};
pub use prepare::{LogFloors, Prepared, StrokeInfo};

use crate::dataset::{Kind, PumpLog};
use crate::fit::FitOptions;
use crate::fit::FitResult;
use crate::model::pump::Regime;
use crate::model::Effect;
use crate::modelfile::extra::{Extra, PumpExtra};
use crate::modelfile::{Covariance, DataRef, Metrics, ModelFile, ParamOwned, RegimeSummary};
use crate::rig::Rig;
use crate::{Error, Result};
use std::collections::BTreeMap;

/// One fitted parameter, file units.
#[derive(Debug, Clone, PartialEq)]
pub struct FittedParam {
    /// PHYSICS.md name
    pub name: String,
    /// unit in files
    pub unit: String,
    /// value
    pub value: f64,
    /// standard error
    pub stderr: f64,
}

/// A pump fit: parameters, covariance, metrics and per-stroke figures.
#[derive(Debug, Clone)]
pub struct PumpFit {
    /// the model fitted
    pub model: PumpModelKind,
    /// effects included
    pub effects: Vec<Effect>,
    /// parameters (file units), the order of the covariance
    pub parameters: Vec<FittedParam>,
    /// per-log nuisance parameters (`file:P_t0`, kPa)
    pub nuisance: Vec<FittedParam>,
    /// covariance of `parameters`, file units
    pub covariance: Vec<Vec<f64>>,
    /// metrics (RMSE, noise floors, BIC, per regime and per file)
    pub metrics: Metrics,
    /// per stroke: file, start pressure, measured and predicted knee, RMSE
    pub strokes: Vec<StrokeInfo>,
    /// the solver's result in its own parameterisation (None for linear fits)
    pub solver: Option<FitResult>,
    /// the files fitted, with their row counts
    pub files: Vec<(std::path::PathBuf, usize)>,
    /// the rig
    pub rig: Rig,
    /// the parent model file
    pub parent: Option<String>,
    /// the shortest pump length in the data, m (the stage-wise knee search stops there)
    pub d_min: f64,
    /// the flagged rows the logs left out
    pub excluded: Vec<crate::dataset::Excluded>,
    /// intervals, correlation and confounding of `parameters`
    pub uncertainty: Option<crate::fit::Uncertainty>,
}

impl PumpFit {
    /// The model file of this fit (not yet written; `write_new` gives it a version).
    /// Hashes the data files it was fitted from.
    pub fn to_model_file(&self) -> Result<ModelFile> {
        let mut m = self.to_model_file_unhashed();
        m.data = DataRef::of_all(&self.files, false)?;
        Ok(m)
    }

    /// [`PumpFit::to_model_file`] without reading the data files: data references carry
    /// paths and rows but no hash (for logs that exist only in memory).
    pub fn to_model_file_unhashed(&self) -> ModelFile {
        let mut m = ModelFile::new(
            Kind::Pump,
            self.model.name(),
            self.effects.clone(),
            self.rig.raw.clone(),
        );
        let owned = |ps: &[FittedParam]| -> BTreeMap<String, ParamOwned> {
            ps.iter()
                .map(|p| {
                    let v = ParamOwned {
                        value: p.value,
                        stderr: p.stderr,
                        unit: p.unit.clone(),
                    };
                    (p.name.clone(), v)
                })
                .collect()
        };
        m.parameters.extend(owned(&self.parameters));
        m.nuisance.extend(owned(&self.nuisance));
        m.covariance = Covariance {
            names: self.parameters.iter().map(|p| p.name.clone()).collect(),
            matrix: self.covariance.clone(),
        };
        m.metrics = self.metrics.clone();
        m.excluded = self.excluded.clone();
        m.data = self
            .files
            .iter()
            .map(|(p, rows)| DataRef {
                path: p.display().to_string(),
                sha256: String::new(),
                rows: *rows,
            })
            .collect();
        m.parent = self.parent.clone();
        m.uncertainty = self.uncertainty.clone();
        let names: Vec<&str> = self.parameters.iter().map(|p| p.name.as_str()).collect();
        let finite = |v: f64| v.is_finite().then_some(v);
        let correlation = crate::stats::correlation(&self.covariance)
            .into_iter()
            .map(|row| row.into_iter().map(finite).collect())
            .collect();
        m.set_extra(&Extra::Pump(PumpExtra {
            strokes: Some(serde_json::to_value(&self.strokes).expect("strokes serialise")),
            correlation: Some(correlation),
            correlation_names: Some(names.iter().map(|n| n.to_string()).collect()),
            d_min_mm: finite(self.d_min / crate::units::MM),
        }));
        m
    }
}

/// Per-sample prediction of a pump model over one log.
#[derive(Debug, Clone, Default)]
pub struct PumpPrediction {
    /// the log
    pub path: std::path::PathBuf,
    /// predicted force, compressive positive, N
    pub force: Vec<f64>,
    /// predicted tank pressure, gauge, Pa
    pub p_tank: Vec<f64>,
    /// regime of each sample
    pub regime: Vec<Regime>,
    /// per stroke: start pressure, measured and predicted knees
    pub strokes: Vec<StrokeInfo>,
    /// per sample, the variables user effects act through
    /// ([`crate::effect_file::formula::VARIABLES`]), the chamber pressure the model's
    pub physical: Vec<[f64; 7]>,
}

/// Fit a pump model to pump logs.
///
/// User effects (`opts.user`) start from `opts.start`'s values where it has them, else
/// from their declared starts; [`crate::identify::fit`], the path of every command, puts a
/// data-driven start there first ([`crate::fit::user_start`]), with or without a parent.
///
/// Errors: [`Error::Data`] when the logs hold no strokes, no tank pressure, or a pressure
/// that never rises; [`Error::NoConvergence`] when the solver fails.
pub fn fit_pump(logs: &[PumpLog], rig: &Rig, opts: &FitOptions) -> Result<PumpFit> {
    Effect::for_fit(Kind::Pump, &opts.effects).map_err(Error::Data)?;
    if opts.pump_model == PumpModelKind::Stagewise && !opts.user.is_empty() {
        return Err(Error::Data(
            "user effects are fitted with the Boyle-law pump model, not the stage-wise polynomials: refit with --model boyle".into(),
        ));
    }
    let mut fit = match opts.pump_model {
        PumpModelKind::Boyle => super::fitter::run::<boyle::Boyle>(logs, rig, opts),
        PumpModelKind::Stagewise => stagewise::fit(&prepare::prepare(logs, rig)?, rig, opts),
    }?;
    fit.excluded = logs.iter().flat_map(|l| l.excluded.clone()).collect();
    Ok(fit)
}

/// Evaluate a model file (boyle or stagewise) over logs: predicted force, tank pressure
/// and regime per sample. A boyle model takes each log's initial tank pressure from the
/// model file when it was fitted to that file, else from the log's first readings.
pub fn predict(model: &ModelFile, logs: &[PumpLog]) -> Result<Vec<PumpPrediction>> {
    Ok(predict_segmented(model, logs)?.1)
}

/// [`predict`], and the logs as it segmented them (motion, strokes), for a caller that
/// needs those too: a diagnosis evaluates dozens of models, each over the same logs.
pub fn predict_segmented<'l>(
    model: &ModelFile,
    logs: &'l [PumpLog],
) -> Result<(Vec<Prepared<'l>>, Vec<PumpPrediction>)> {
    let rig = model
        .rig
        .check(std::path::Path::new("rig.toml (in the model file)"))?;
    let prepared = prepare::prepare(logs, &rig)?;
    let preds = predict_prepared(model, &prepared, &rig)?;
    Ok((prepared, preds))
}

/// Segment pump logs into strokes once, for [`predict_prepared`] (what [`predict`] does
/// on each call).
pub fn prepare_logs<'l>(logs: &'l [PumpLog], rig: &Rig) -> Result<Vec<Prepared<'l>>> {
    prepare::prepare(logs, rig)
}

/// [`predict`] over logs already segmented ([`prepare_logs`]): a report's band predicts
/// a dozen parameter sets over the same logs. User effects' terms are added to the force.
pub fn predict_prepared(
    model: &ModelFile,
    prepared: &[Prepared],
    rig: &Rig,
) -> Result<Vec<PumpPrediction>> {
    let mut preds = match PumpModelKind::from_name(&model.model) {
        Some(PumpModelKind::Boyle) => boyle::predict(model, prepared, rig),
        Some(PumpModelKind::Stagewise) => stagewise::predict(model, prepared, rig),
        None => Err(Error::Data(format!(
            "pump model `{}` is not one this sysid evaluates (boyle, stagewise)",
            model.model
        ))),
    }?;
    // the readings' lags act on everything the model predicts, the user terms too
    let lag = crate::model::lag::SensorLag::of_model_file(model);
    for (pr, p) in preds.iter_mut().zip(prepared) {
        crate::effect_file::record::add_terms(model, &pr.physical, &mut pr.force, &mut pr.p_tank)?;
        lag.apply(&p.t, &mut pr.force, &mut pr.p_tank);
    }
    Ok(preds)
}

/// The variables user effects act through, per sample of a prepared log, with the
/// model's chamber gauge pressure `p_c(i)` (Pa) and active area `area(d)` (m^2). `P_t`
/// is the model's tank pressure `p_t(i)` (Pa gauge), before the readings' offsets.
pub(crate) fn physical(
    p: &Prepared,
    p_c: impl Fn(usize) -> f64,
    p_t: impl Fn(usize) -> f64,
    area: impl Fn(f64) -> f64,
) -> Vec<[f64; 7]> {
    use crate::effect_file::vars;
    let stroke = vars::stroke_index(&p.strokes, p.t.len());
    (0..p.t.len())
        .map(|i| {
            // the motion's speed is the compression speed, -dd/dt
            let v = -p.motion.speed.get(i).copied().unwrap_or(0.0);
            vars::sample(p.d[i], v, p_c(i), p_t(i), p.t[i], stroke[i], area(p.d[i]))
        })
        .collect()
}

/// Residual summaries: per regime, per file and the RMSEs, from predictions.
pub(crate) fn summarise(
    prepared: &[Prepared],
    preds: &[PumpPrediction],
) -> (Vec<RegimeSummary>, Vec<RegimeSummary>, f64, f64) {
    // per regime, by its place in Regime::ALL: count, sum r^2, sum r
    let mut by = [(0usize, 0.0, 0.0); Regime::ALL.len()];
    let mut files = Vec::new();
    let (mut sf, mut sp, mut nn, mut np) = (0.0, 0.0, 0usize, 0usize);
    for (p, pr) in prepared.iter().zip(preds) {
        let (mut fs, mut fm) = (0.0, 0.0);
        for i in 0..p.t.len() {
            // measured minus model, as every residual in sysid
            let r = p.force[i] - pr.force[i];
            let e = &mut by[pr.regime[i].index()];
            e.0 += 1;
            e.1 += r * r;
            e.2 += r;
            fs += r * r;
            fm += r;
            sf += r * r;
            // a missing tank pressure (NaN, its force kept) has no residual
            if !p.p_tank[i].is_nan() {
                let rp = pr.p_tank[i] - p.p_tank[i];
                sp += rp * rp;
                np += 1;
            }
        }
        nn += p.t.len();
        let n = p.t.len().max(1) as f64;
        files.push(RegimeSummary {
            name: p.path.display().to_string(),
            n: p.t.len(),
            rmse_force_n: (fs / n).sqrt(),
            mean_force_n: fm / n,
        });
    }
    let regimes = Regime::ALL
        .iter()
        .zip(by)
        .filter(|(_, (n, _, _))| *n > 0)
        .map(|(g, (n, s, m))| RegimeSummary {
            name: g.name().into(),
            n,
            rmse_force_n: (s / n as f64).sqrt(),
            mean_force_n: m / n as f64,
        })
        .collect();
    let (nn, np) = (nn.max(1) as f64, np.max(1) as f64);
    (regimes, files, (sf / nn).sqrt(), (sp / np).sqrt())
}
