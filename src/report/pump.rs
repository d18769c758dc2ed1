//! The pump report's figures: force against d (measured, and the model coloured by
//! regime over its 95 % band from the parameters' covariance), residuals against d and against time, tank pressure logged against
//! predicted, and the knee d_C per stroke against the tank pressure.

use super::band;
use super::figure::thin;
use super::{Figure, Series};
use crate::dataset::Dataset;
use crate::fit::pump::predict;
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
    let logs = data.pump_logs()?;
    if logs.is_empty() {
        return Err(Error::Data(format!(
            "{}: no pump logs to draw the model against",
            data.root.display()
        )));
    }
    let preds = predict(model, &logs)?;
    let title = |what: &str| format!("pump {} v{:04}: {what}", model.model, model.version);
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
    // the band of the predicted force (left off when the model cannot be re-run with
    // its parameters moved: the figures do not depend on it)
    let flat =
        |ps: Vec<crate::fit::pump::PumpPrediction>| ps.into_iter().flat_map(|p| p.force).collect();
    let banded = |rig: &crate::rig::Rig| {
        let prepared = crate::fit::pump::prepare_logs(&logs, rig)?;
        band::bands(model, |m| {
            crate::fit::pump::predict_prepared(m, &prepared, rig).map(flat)
        })
    };
    let rig = model.rig.check(Path::new("rig.toml (in the model file)"));
    if let Ok(bands) = rig.and_then(|r| banded(&r)) {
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
        for (l, p) in logs.iter().zip(&preds) {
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
    for (k, (l, p)) in logs.iter().zip(&preds).enumerate() {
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
        res_t.series.push(Series::dots(
            name.clone(),
            thin(r, MAX_POINTS / logs.len().max(1)),
            k % 7 + 1,
        ));
        let logged: Vec<(f64, f64)> =
            l.t.iter()
                .zip(&l.p_tank)
                .map(|(t, p)| (*t, p / KPA))
                .collect();
        tank.series.push(Series::dots(
            format!("{name} logged"),
            thin(logged, MAX_POINTS / logs.len().max(1)),
            0,
        ));
        let pr: Vec<(f64, f64)> =
            l.t.iter()
                .zip(&p.p_tank)
                .map(|(t, p)| (*t, p / KPA))
                .collect();
        tank.series.push(Series::line(
            format!("{name} predicted"),
            thin(pr, MAX_POINTS),
            k % 7 + 1,
        ));
    }
    res_t.hlines = res_d.hlines.clone();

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

    let mut out = Vec::new();
    for (name, fig) in [
        ("force-vs-d", &force),
        ("residual-vs-d", &res_d),
        ("residual-vs-time", &res_t),
        ("tank-pressure", &tank),
        ("knees", &knees),
    ] {
        let path = out_dir.join(format!("{name}.svg"));
        fig.write(&path)?;
        out.push(path);
    }
    Ok(out)
}
