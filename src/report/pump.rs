//! The pump report's figures: force against d (measured, and the model coloured by
//! regime over its 95 % band from the parameters' covariance), residuals against d and against time, tank pressure logged against
//! predicted, and the knee d_C per stroke against the tank pressure.

use super::band;
use super::figure::{thin, write_all};
use super::{Figure, Series};
use crate::dataset::Dataset;
use crate::dataset::PumpLog;
use crate::fit::pump::{predict, PumpPrediction};
use crate::model::pump::Regime;
use crate::modelfile::ModelFile;
use crate::units::{KPA, MM};
use crate::{Error, Result};
use std::path::{Path, PathBuf};

const MAX_POINTS: usize = 4000;
/// The band's palette index: apart from the regimes' (1 to 5).
const BAND_COLOR: usize = 7;

/// Draw the pump figures for `model` against `data` into `out_dir`; returns the files written.
pub fn write(model: &ModelFile, data: &Dataset, out_dir: &Path) -> Result<Vec<PathBuf>> {
    // the figures draw every row's pressure: a row missing it is left out whole
    let logs: Vec<PumpLog> = data
        .pump_logs()?
        .into_iter()
        .map(PumpLog::whole_rows)
        .collect();
    if logs.is_empty() {
        return Err(Error::Data(format!(
            "{}: no pump logs to draw the model against",
            data.root.display()
        )));
    }
    let preds = predict(model, &logs)?;
    let title = |what: &str| format!("pump {} v{:04}: {what}", model.model, model.version);
    let (force, res_d) = force_and_residual(model, &logs, &preds, &title);
    let (res_t, tank) = over_time(&logs, &preds, &title, res_d.hlines.clone());
    let knees = knees(&preds, &title);
    let figures = [
        (&force, "force-vs-d.svg"),
        (&res_d, "residual-vs-d.svg"),
        (&res_t, "residual-vs-time.svg"),
        (&tank, "tank-pressure.svg"),
        (&knees, "knees.svg"),
    ];
    write_all(out_dir, figures)
}

/// The band of the predicted force over every sample, from the parameters' covariance;
/// none when the model cannot be re-run with its parameters moved (the figures do not
/// depend on it).
fn force_band(model: &ModelFile, logs: &[PumpLog]) -> Option<Vec<crate::model::band::Band>> {
    let flat = |ps: Vec<PumpPrediction>| ps.into_iter().flat_map(|p| p.force).collect();
    let rig = model
        .rig
        .check(Path::new("rig.toml (in the model file)"))
        .ok()?;
    let prepared = crate::fit::pump::prepare_logs(logs, &rig).ok()?;
    band::bands(model, |m| {
        crate::fit::pump::predict_prepared(m, &prepared, &rig).map(flat)
    })
    .ok()
}

/// Force against d (measured; the model by regime over its band) and the residual
/// against d by regime, with the noise floor.
fn force_and_residual(
    model: &ModelFile,
    logs: &[PumpLog],
    preds: &[PumpPrediction],
    title: &dyn Fn(&str) -> String,
) -> (Figure, Figure) {
    let regime_color = |g: Regime| Regime::ALL.iter().position(|x| *x == g).unwrap_or(0) + 1;
    let mut force = Figure::new(
        title("force against length"),
        "pump length d (mm)",
        "force, compressive (N)",
    );
    let measured: Vec<(f64, f64)> = logs
        .iter()
        .flat_map(|l| l.d.iter().zip(&l.force).map(|(d, f)| (d / MM, *f)))
        .collect();
    force
        .series
        .push(Series::dots("measured", thin(measured, MAX_POINTS), 0));
    if let Some(bands) = force_band(model, logs) {
        let d = logs.iter().flat_map(|l| l.d.iter().map(|d| d / MM));
        force.shades.push(band::shade(
            band::legend(&bands, "N"),
            d.zip(bands.iter().copied()).collect(),
            MAX_POINTS,
            BAND_COLOR,
        ));
    }
    let mut res_d = Figure::new(
        title("residual against length"),
        "pump length d (mm)",
        "measured - model force (N)",
    );
    for g in Regime::ALL {
        let mut pts = vec![];
        let mut res = vec![];
        for (l, p) in logs.iter().zip(preds) {
            for i in 0..l.t.len() {
                if p.regime[i] == g {
                    pts.push((l.d[i] / MM, p.force[i]));
                    res.push((l.d[i] / MM, l.force[i] - p.force[i]));
                }
            }
        }
        if !pts.is_empty() {
            force.series.push(Series::dots(
                format!("model, {}", g.name()),
                thin(pts, MAX_POINTS / 2),
                regime_color(g),
            ));
            res_d.series.push(Series::dots(
                g.name(),
                thin(res, MAX_POINTS / 2),
                regime_color(g),
            ));
        }
    }
    let nf = model.metrics.noise_floor.force_n;
    if nf.is_finite() {
        res_d.hlines = vec![
            (nf, format!("+noise floor {nf:.3} N")),
            (-nf, format!("-noise floor {nf:.3} N")),
        ];
    }
    (force, res_d)
}

/// Per log, the residual against time (with `hlines`) and the tank pressure logged
/// against predicted.
fn over_time(
    logs: &[PumpLog],
    preds: &[PumpPrediction],
    title: &dyn Fn(&str) -> String,
    hlines: Vec<(f64, String)>,
) -> (Figure, Figure) {
    let mut res_t = Figure::new(
        title("residual against time"),
        "time (s)",
        "measured - model force (N)",
    );
    let mut tank = Figure::new(
        title("tank pressure"),
        "time (s)",
        "tank pressure, gauge (kPa)",
    );
    let per_log = MAX_POINTS / logs.len().max(1);
    for (k, (l, p)) in logs.iter().zip(preds).enumerate() {
        let name = l
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let r: Vec<(f64, f64)> =
            l.t.iter()
                .zip(l.force.iter().zip(&p.force))
                .map(|(t, (measured, model))| (*t, measured - model))
                .collect();
        res_t
            .series
            .push(Series::dots(name.clone(), thin(r, per_log), k % 7 + 1));
        let kpa = |p: &[f64]| -> Vec<(f64, f64)> {
            l.t.iter().zip(p).map(|(t, p)| (*t, p / KPA)).collect()
        };
        tank.series.push(Series::dots(
            format!("{name} logged"),
            thin(kpa(&l.p_tank), per_log),
            0,
        ));
        tank.series.push(Series::line(
            format!("{name} predicted"),
            thin(kpa(&p.p_tank), MAX_POINTS),
            k % 7 + 1,
        ));
    }
    res_t.hlines = hlines;
    (res_t, tank)
}

/// The knee d_C of each stroke against the tank pressure at its start, measured and
/// predicted.
fn knees(preds: &[PumpPrediction], title: &dyn Fn(&str) -> String) -> Figure {
    let mut knees = Figure::new(
        title("knee d_C per stroke"),
        "tank pressure at the stroke's start, gauge (kPa)",
        "knee d_C (mm)",
    );
    let strokes: Vec<_> = preds.iter().flat_map(|p| p.strokes.iter()).collect();
    knees.series.push(Series::dots(
        "measured (F reaches P_t A(d))",
        strokes
            .iter()
            .filter_map(|s| s.knee_measured_mm.map(|k| (s.p_start_kpa, k)))
            .collect(),
        0,
    ));
    knees.series.push(Series::dots(
        "predicted",
        strokes
            .iter()
            .filter_map(|s| s.knee_predicted_mm.map(|k| (s.p_start_kpa, k)))
            .collect(),
        2,
    ));
    knees
}
