//! The evidence for `sensor-lag`: a reading that trails its input by `tau` reads
//! `y(t - tau) ~ y - tau dy/dt`, so the residual (measured minus model) of a model without
//! the lag follows `-tau` times the model's own rate of change. The slope of each
//! channel's residual against that rate is the lag it reads, in seconds.

use super::{shown, var, Evidence};
use crate::dataset::Kind;
use crate::diagnose::subject::Evaluation;

/// The rate of change of `y` along each file's samples (central differences inside a
/// file, one-sided at its ends), per s; NaN where the time does not move.
fn rate(y: &[f64], time: &[f64], file: &[usize]) -> Vec<f64> {
    let n = y.len().min(time.len()).min(file.len());
    (0..n)
        .map(|i| {
            let a = if i > 0 && file[i - 1] == file[i] {
                i - 1
            } else {
                i
            };
            let b = if i + 1 < n && file[i + 1] == file[i] {
                i + 1
            } else {
                i
            };
            let dt = time[b] - time[a];
            if dt > 0.0 {
                (y[b] - y[a]) / dt
            } else {
                f64::NAN
            }
        })
        .collect()
}

/// The least-squares slope of `r` on `x` (with an intercept) and its standard error,
/// over the samples where both are finite; None with fewer than 10 such.
fn slope_se(r: &[f64], x: &[f64]) -> Option<(f64, f64)> {
    let pairs: Vec<(f64, f64)> = r
        .iter()
        .zip(x)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .collect();
    let n = pairs.len() as f64;
    if pairs.len() < 10 {
        return None;
    }
    let mx = pairs.iter().map(|p| p.1).sum::<f64>() / n;
    let mr = pairs.iter().map(|p| p.0).sum::<f64>() / n;
    let sxx: f64 = pairs.iter().map(|p| (p.1 - mx).powi(2)).sum();
    if !(sxx > 0.0) {
        return None;
    }
    let k = pairs.iter().map(|p| (p.1 - mx) * (p.0 - mr)).sum::<f64>() / sxx;
    let rss: f64 = pairs
        .iter()
        .map(|p| (p.0 - mr - k * (p.1 - mx)).powi(2))
        .sum();
    Some((k, (rss / (n - 2.0) / sxx).sqrt()))
}

/// One channel's reading: "the force residual follows -0.148 ± 0.002 s x the model's
/// force rate", and whether it trails (a positive lag beyond three standard errors).
fn channel(what: &str, r: &[f64], modelled: &[f64], base: &Evaluation) -> Option<(String, bool)> {
    let x = rate(modelled, &base.time, &base.file);
    let (k, se) = slope_se(r, &x)?;
    let (tau, se) = (shown(-k, 3), shown(se, 3).max(0.001));
    let trails = tau > 3.0 * se;
    Some((
        format!(
            "the {what} residual follows {:+.3} ± {se:.3} s x the model's {what} rate",
            -tau
        ),
        trails,
    ))
}

/// The plain-words evidence for a transducer lag in the residuals of `base`: each
/// channel's lag read from its residual's slope on the model's rate of change (the
/// transient scores force only: its force channel alone). Every claim is decided by the
/// figures the sentence prints.
pub(super) fn lag(kind: Kind, base: &Evaluation) -> Evidence {
    let mut parts = vec![];
    if let Some(p) = channel("force", &base.force_residual, &base.force_model, base) {
        parts.push(p);
    }
    let rp = &base.pressure_residual;
    let pressure = base
        .variable(var::PRESSURE)
        .filter(|_| kind != Kind::Transient);
    if let Some(p) = pressure.filter(|p| p.len() == rp.len()) {
        let modelled: Vec<f64> = p.iter().zip(rp).map(|(p, r)| p - r).collect();
        if let Some(c) = channel("tank-pressure", rp, &modelled, base) {
            parts.push(c);
        }
    }
    if parts.is_empty() {
        return Evidence::none("too few samples with a rate of change to read a lag from");
    }
    let for_it = parts.iter().any(|p| p.1);
    let figures = parts
        .iter()
        .map(|p| p.0.clone())
        .collect::<Vec<_>>()
        .join("; ");
    let verdict = if for_it {
        "a reading trails the model by that many seconds, as a lagging transducer does"
    } else {
        "no reading trails the model's rate of change"
    };
    Evidence::read(figures, ": ", verdict, for_it)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lagged_channel_reads_its_lag() {
        // a sine read 0.1 s late: the residual is about -0.1 x its rate
        let time: Vec<f64> = (0..400).map(|i| i as f64 * 0.02).collect();
        let model: Vec<f64> = time.iter().map(|t| 10.0 * (1.3 * t).sin()).collect();
        let measured: Vec<f64> = time
            .iter()
            .map(|t| 10.0 * (1.3 * (t - 0.1)).sin())
            .collect();
        let r: Vec<f64> = measured.iter().zip(&model).map(|(a, b)| a - b).collect();
        let base = Evaluation {
            force_residual: r,
            force_model: model,
            file: vec![0; time.len()],
            time,
            ..Evaluation::default()
        };
        let e = lag(Kind::Pump, &base);
        assert!(e.for_it, "{}", e.text);
        assert!(e.text.contains("-0.1"), "{}", e.text);
        // no lag: nothing trails
        let flat = Evaluation {
            force_residual: vec![0.01; base.time.len()],
            ..base.clone()
        };
        assert!(!lag(Kind::Pump, &flat).for_it);
    }
}
