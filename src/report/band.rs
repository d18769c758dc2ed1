//! The model's band on the report's force figures: the delta-method 95 % band of each
//! predicted value from the model file's covariance (see [`crate::model::band`]), drawn
//! as a shade beneath the model curve. The prediction is re-run with each parameter moved
//! (two runs a parameter), so the band is of exactly what the figure draws.

use super::figure::{thin, Shade};
use crate::model::band::{Band, Uncertain};
use crate::modelfile::ModelFile;
use crate::Result;

/// The two-sided probability of the drawn band.
pub const LEVEL: f64 = 0.95;

/// The band of every value `predict` gives for `model`, at [`LEVEL`].
pub fn bands(
    model: &ModelFile,
    predict: impl Fn(&ModelFile) -> Result<Vec<f64>>,
) -> Result<Vec<Band>> {
    Uncertain::of(&[model])?.bands(LEVEL, |files| predict(&files[0]))
}

/// The legend of a band: its level and its widest half-width, so that a band too thin
/// to see still says how thin it is; "unknown" when the covariance is not known.
pub fn legend(bands: &[Band], unit: &str) -> String {
    let widest = bands.iter().map(|b| b.hi - b.nominal).fold(0.0f64, |a, w| {
        if w.is_nan() || a.is_nan() {
            f64::NAN
        } else {
            a.max(w)
        }
    });
    if widest.is_nan() {
        format!("model {:.0} % band: covariance unknown", 100.0 * LEVEL)
    } else {
        let w = format!("±{widest:.2e} {unit}");
        format!(
            "model {:.0} % band (widest {})",
            100.0 * LEVEL,
            w.trim_end()
        )
    }
}

/// The bands of several logs' samples end to end (as [`bands`] gives them for the logs'
/// predictions, log after log), taken one log at a time.
pub struct PerLog<'b> {
    bands: &'b [Band],
    unit: &'b str,
    at: usize,
    logs: usize,
}

impl<'b> PerLog<'b> {
    /// Start at the first log; `unit` is the bands' unit for the legend.
    pub fn new(bands: &'b [Band], unit: &'b str) -> PerLog<'b> {
        PerLog {
            bands,
            unit,
            at: 0,
            logs: 0,
        }
    }

    /// The next log's `n` bands and their legend entry: the first log's stands for the
    /// band of every log ([`legend`] of them all), the others' are empty.
    pub fn next(&mut self, n: usize) -> (&'b [Band], String) {
        let mine = &self.bands[self.at..self.at + n];
        let name = if self.logs == 0 {
            legend(self.bands, self.unit)
        } else {
            String::new()
        };
        self.at += n;
        self.logs += 1;
        (mine, name)
    }
}

/// A shade of `(x, band)` pairs, thinned to at most `max` points.
pub fn shade(name: String, points: Vec<(f64, Band)>, max: usize, color: usize) -> Shade {
    Shade {
        name,
        points: thin(points, max)
            .into_iter()
            .map(|(x, b)| (x, b.lo, b.hi))
            .collect(),
        color,
    }
}
