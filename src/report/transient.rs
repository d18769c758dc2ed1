//! The transient report's figures: the step responses per tank pressure, raw and
//! normalised, model (over its 95 % band from the parameters' covariance) over data with the residual below, and the residual's spectrum
//! (a plain periodogram, where a line resonance shows as a peak).

use crate::dataset::Dataset;
use crate::fit::transient::{predict_transient, spectrum, TransientPrediction};
use crate::model::band::Band;
use crate::modelfile::ModelFile;
use crate::report::actuator::with_index;
use crate::report::band;
use crate::report::figure::{residual, thin, write_all};
use crate::report::{Figure, Series};
use crate::units::{KPA, MS};
use crate::Result;
use std::path::{Path, PathBuf};

const MAX_POINTS: usize = 1500;

/// The four figures of the report.
struct Figures {
    raw: Figure,
    norm: Figure,
    resid: Figure,
    spec: Figure,
}

/// Draw the transient figures for `model` against `data` into `out_dir`; returns the
/// files written (`raw.svg`, `normalised.svg`, `residual.svg`, `spectrum.svg`, `index.html`).
pub fn write(model: &ModelFile, data: &Dataset, out_dir: &Path) -> Result<Vec<PathBuf>> {
    let logs = data.transient_logs()?;
    let preds = predict_transient(model, &logs)?;
    let effects = model.effects_label();
    let title = |what: &str| format!("transient v{:04} ({effects}): {what}", model.version);
    let mut f = Figures {
        raw: Figure::new(
            title("step responses"),
            "t - t_c (ms)",
            "force, pushing (N)",
        ),
        norm: Figure::new(
            title("normalised step responses"),
            "t - t_c (ms)",
            "delta = F / F_ref",
        ),
        resid: Figure::new(
            title("residual (measured - model)"),
            "t - t_c (ms)",
            "residual (N)",
        ),
        spec: Figure::new(
            title("residual spectrum after the edge"),
            "frequency (Hz)",
            "periodogram (N^2)",
        ),
    };
    // the band of each predicted response, log after log (left off when the model
    // cannot be re-run with its parameters moved: the figures do not depend on it)
    let flat = |ps: Vec<TransientPrediction>| ps.into_iter().flat_map(|p| p.force).collect();
    let bands = band::bands(model, |m| predict_transient(m, &logs).map(flat)).ok();
    let mut per_log = bands.as_deref().map(|b| band::PerLog::new(b, "N"));
    let mut norm_all = vec![];
    for (i, p) in preds.iter().enumerate() {
        if let Some((mine, name)) = per_log.as_mut().map(|b| b.next(p.t.len())) {
            norm_all.extend(shade(&mut f, p, mine, name, i + 1));
        }
        draw(&mut f, p, i + 1);
    }
    if let Some(first) = f.norm.shades.first_mut() {
        first.name = band::legend(&norm_all, "");
    }
    let nf = model.metrics.noise_floor.force_n;
    f.resid
        .hlines
        .push((nf, format!("+ noise floor {nf:.3} N")));
    f.resid.hlines.push((-nf, "- noise floor".into()));
    let figures = [
        (&f.raw, "raw.svg"),
        (&f.norm, "normalised.svg"),
        (&f.resid, "residual.svg"),
        (&f.spec, "spectrum.svg"),
    ];
    with_index(
        out_dir,
        &title("report"),
        model,
        write_all(out_dir, figures)?,
    )
}

/// Shade one log's band (`mine`, its samples') on the raw and the normalised figures, in
/// colour `c`; returns the normalised band (`delta = F / F_ref`).
fn shade(
    f: &mut Figures,
    p: &TransientPrediction,
    mine: &[Band],
    name: String,
    c: usize,
) -> Vec<Band> {
    let x = |j: usize| (p.t[j] - p.t_c) / MS;
    let raw_pts = (0..p.t.len()).map(|j| (x(j), mine[j])).collect();
    f.raw.shades.push(band::shade(name, raw_pts, MAX_POINTS, c));
    let scaled = |v: &Band| Band {
        nominal: v.nominal / p.f_ref,
        lo: v.lo / p.f_ref,
        hi: v.hi / p.f_ref,
        sigma: v.sigma / p.f_ref.abs(),
    };
    let norm: Vec<Band> = mine.iter().map(scaled).collect();
    let norm_pts = (0..p.t.len()).map(|j| (x(j), norm[j])).collect();
    f.norm
        .shades
        .push(band::shade(String::new(), norm_pts, MAX_POINTS, c));
    norm
}

/// One log's measured and modelled responses (raw, normalised), its residual and the
/// residual's spectrum after the edge, in colour `c`.
fn draw(f: &mut Figures, p: &TransientPrediction, c: usize) {
    let name = if p.p_t0_gauge.is_finite() {
        format!("{:.0} kPa", p.p_t0_gauge / KPA)
    } else {
        p.path.display().to_string()
    };
    let pts = |y: &[f64], scale: f64| {
        thin(
            p.t.iter()
                .zip(y)
                .map(|(t, y)| ((t - p.t_c) / MS, y / scale))
                .collect(),
            MAX_POINTS,
        )
    };
    for (fig, scale) in [(&mut f.raw, 1.0), (&mut f.norm, p.f_ref)] {
        fig.measured_and_model(
            &name,
            pts(&p.force_measured, scale),
            pts(&p.force, scale),
            c,
        );
    }
    let r = residual(&p.force_measured, &p.force);
    f.resid
        .series
        .push(Series::line(name.clone(), pts(&r, 1.0), c));
    if let Some(s) = residual_spectrum(p, &r) {
        f.spec.series.push(Series::line(name, s, c));
    }
}

/// The periodogram of the residual `r` after the valve edge, up to 500 Hz or Nyquist, at
/// half the frequency resolution `1 / T` (0.125 Hz at the finest); none for 16 samples
/// or fewer.
fn residual_spectrum(p: &TransientPrediction, r: &[f64]) -> Option<Vec<(f64, f64)>> {
    let from = p.t.iter().position(|&t| t >= p.t_c).unwrap_or(0);
    let n = p.t.len() - from;
    if n <= 16 {
        return None;
    }
    let dt = (p.t[p.t.len() - 1] - p.t[from]) / (n - 1) as f64;
    let f_max = (0.5 / dt).min(500.0);
    let df = (1.0 / (n as f64 * dt)).max(0.25) / 2.0;
    let freqs: Vec<f64> = (1..)
        .map(|k| k as f64 * df)
        .take_while(|f| *f <= f_max)
        .collect();
    let s = spectrum(&p.t[from..], &r[from..], &freqs);
    Some(freqs.into_iter().zip(s).collect())
}
