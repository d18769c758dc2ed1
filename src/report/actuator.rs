//! The actuator report's figures: measured and modelled force against d for each initial
//! tank pressure (the model over its 95 % band from the parameters' covariance), the force residuals against d, and the tank pressure against d (it pins
//! each log's `P_t0` and shows the equalisation drop a dead volume causes).

use crate::dataset::Dataset;
use crate::files::write_atomic;
use crate::fit::actuator::predict_actuator;
use crate::modelfile::ModelFile;
use crate::report::band;
use crate::report::figure::{residual, thin, write_all};
use crate::report::{Figure, Series};
use crate::units::{KPA, MM};
use crate::Result;
use std::path::{Path, PathBuf};

/// At most this many points per series.
const MAX_POINTS: usize = 1500;

/// Draw the actuator figures for `model` against `data` into `out_dir`; returns the files
/// written (`force.svg`, `residual.svg`, `pressure.svg`, `index.html`).
pub fn write(model: &ModelFile, data: &Dataset, out_dir: &Path) -> Result<Vec<PathBuf>> {
    let logs = data.actuator_logs()?;
    let preds = predict_actuator(model, &logs)?;
    let effects = model.effects_label();
    let title = |what: &str| format!("actuator v{:04} ({effects}): {what}", model.version);
    let mut force = Figure::new(
        title("force against extension"),
        "d (mm)",
        "force, pushing (N)",
    );
    let mut resid = Figure::new(
        title("force residual (measured - model)"),
        "d (mm)",
        "residual (N)",
    );
    let mut press = Figure::new(
        title("tank pressure against extension"),
        "d (mm)",
        "tank pressure, gauge (kPa)",
    );
    // the band of each predicted force, log after log (left off when the model cannot
    // be re-run with its parameters moved: the figures do not depend on it)
    let flat = |ps: Vec<crate::fit::actuator::ActuatorPrediction>| {
        ps.into_iter().flat_map(|p| p.force).collect()
    };
    let bands = band::bands(model, |m| predict_actuator(m, &logs).map(flat)).ok();
    let mut per_log = bands.as_deref().map(|b| band::PerLog::new(b, "N"));
    for (i, p) in preds.iter().enumerate() {
        let c = i + 1;
        if let Some((mine, name)) = per_log.as_mut().map(|b| b.next(p.t.len())) {
            let pts = (p.edge..p.t.len())
                .map(|j| (p.d[j] / MM, mine[j]))
                .collect();
            force.shades.push(band::shade(name, pts, MAX_POINTS, c));
        }
        let name = p.regime[p.edge].clone();
        let open = p.edge..p.t.len();
        let pts = |y: &[f64], scale: f64| {
            thin(
                open.clone().map(|j| (p.d[j] / MM, y[j] / scale)).collect(),
                MAX_POINTS,
            )
        };
        force.measured_and_model(&name, pts(&p.force_measured, 1.0), pts(&p.force, 1.0), c);
        let r = residual(&p.force_measured, &p.force);
        resid
            .series
            .push(Series::dots(name.clone(), pts(&r, 1.0), c));
        press.measured_and_model(
            &name,
            pts(&p.pressure_measured, KPA),
            pts(&p.pressure, KPA),
            c,
        );
    }
    let nf = model.metrics.noise_floor.force_n;
    resid.hlines.push((nf, format!("+ noise floor {nf:.3} N")));
    resid.hlines.push((-nf, "- noise floor".into()));
    let figures = [
        (&force, "force.svg"),
        (&resid, "residual.svg"),
        (&press, "pressure.svg"),
    ];
    with_index(
        out_dir,
        &title("report"),
        model,
        write_all(out_dir, figures)?,
    )
}

/// `figures` (the files written) and after them `index.html` in `out_dir`, the page
/// that shows them ([`index_html`]); returns all the files written.
pub(crate) fn with_index(
    out_dir: &Path,
    title: &str,
    m: &ModelFile,
    mut figures: Vec<PathBuf>,
) -> Result<Vec<PathBuf>> {
    let html = index_html(title, &figures, m);
    let index = out_dir.join("index.html");
    write_atomic(&index, html.as_bytes())?;
    figures.push(index);
    Ok(figures)
}

/// A page that shows the figures with the fit's headline figures.
pub(crate) fn index_html(title: &str, figures: &[PathBuf], m: &ModelFile) -> String {
    let mut s = format!("<!doctype html>\n<meta charset=\"utf-8\">\n<title>{title}</title>\n<h1>{title}</h1>\n<table>\n");
    for (k, p) in &m.parameters {
        s += &format!(
            "<tr><td>{k}</td><td>{:.6}</td><td>&plusmn; {:.2e}</td><td>{}</td></tr>\n",
            p.value, p.stderr, p.unit
        );
    }
    for (k, d) in m.transient_extra().map(|e| e.derived).unwrap_or_default() {
        let (value, stderr, u) = (d.value, d.stderr, d.unit);
        s += &format!("<tr><td>{k} (derived)</td><td>{value:.6}</td><td>&plusmn; {stderr:.2e}</td><td>{u}</td></tr>\n");
    }
    s += &format!(
        "</table>\n<p>RMSE force {:.4} N, noise floor {:.4} N; BIC {:.1} over {} samples, {} parameters.</p>\n",
        m.metrics.rmse.force_n, m.metrics.noise_floor.force_n, m.metrics.bic, m.metrics.n_samples, m.metrics.n_params
    );
    for f in figures {
        let name = f.file_name().and_then(|n| n.to_str()).unwrap_or("");
        s += &format!("<p><img src=\"{name}\" alt=\"{name}\"></p>\n");
    }
    s
}
