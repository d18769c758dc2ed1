//! Isolated samples whose residual stands out of the noise: single-sample glitches of a
//! load cell or a DAQ, named by file and line, with the share of the excess error they
//! carry, so that neither `compare` nor `diagnose` reads them as structure (issue 9).
//!
//! Each channel's residual is compared with the medians of its 3 neighbours before and of
//! its 3 after in the same file, and the closer of the two counts (a step matches one
//! side and slow structure both, a glitch neither). The spread of the one-sided
//! difference is estimated robustly, `1.4826 MAD`, and a sample is an outlier when it
//! lies more than `sqrt(2 ln N) + 1` of those from both sides, on the same side of both
//! (with Gaussian noise, under one sample in a thousand data sets). A glitch stands above
//! (or below) both of its neighbourhoods; a steep stretch of residual (the pump's force
//! near `d_min` at a low sample rate, a friction reversal spread over a few samples)
//! lies above one and below the other, and is structure, not a glitch.

use super::subject::Evaluation;
use crate::stats;

/// Samples on each side whose median a sample is compared with.
const HALF: usize = 3;

/// One outlying sample.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Outlier {
    /// the file
    pub path: String,
    /// its file line (0 where not known)
    pub line: usize,
    /// `force` or `pressure`
    pub channel: &'static str,
    /// the residual there, measured minus model (N or kPa)
    pub residual: f64,
}

/// The outliers of an evaluation and what they carry.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Outliers {
    /// the outlying samples, in file order
    pub samples: Vec<Outlier>,
    /// the share of the force channel's excess squared error (over the noise floor) that
    /// the force outliers carry, 0 to 1
    pub share_of_excess: f64,
    /// the force RMSE without the force outliers, N
    pub rmse_without_n: f64,
    /// the force channel's noise floor, N
    pub noise_floor_n: f64,
}

/// Each sample against the median of the `HALF` samples before it and of the `HALF`
/// after it (within one file): the one-sided difference (before, or after at a file's
/// start), whose spread is the noise's, and the closer of the two, which a sample on a
/// step (a friction reversal, a valve edge) keeps small on one side and a glitch does not;
/// 0 where the two differ in sign (a sample between its neighbourhoods, on a ramp).
fn differences(r: &[f64], file: &[usize]) -> (Vec<f64>, Vec<f64>) {
    let n = r.len();
    let side = |a: usize, b: usize, i: usize| -> Option<f64> {
        let v: Vec<f64> = (a..b)
            .filter(|&j| file[j] == file[i])
            .map(|j| r[j])
            .collect();
        (!v.is_empty()).then(|| r[i] - stats::median(&v))
    };
    (0..n)
        .map(|i| {
            let left = side(i.saturating_sub(HALF), i, i);
            let right = side(i + 1, (i + HALF + 1).min(n), i);
            match (left, right) {
                (Some(l), Some(r)) if l * r <= 0.0 => (l, 0.0),
                (Some(l), Some(r)) => (l, if l.abs() < r.abs() { l } else { r }),
                (Some(x), None) | (None, Some(x)) => (x, x),
                (None, None) => (0.0, 0.0),
            }
        })
        .unzip()
}

/// The indices of isolated outliers of one channel's residual: the closer difference
/// beyond `sqrt(2 ln N) + 1` robust spreads of the one-sided one.
fn isolated(r: &[f64], file: &[usize]) -> Vec<usize> {
    let n = r.len();
    if n < 2 * HALF + 2 {
        return vec![];
    }
    let (one_sided, closer) = differences(r, file);
    let spread: Vec<f64> = one_sided.iter().map(|x| x.abs()).collect();
    let sigma = 1.4826 * stats::median(&spread);
    if !(sigma > 0.0) {
        return vec![];
    }
    let k = (2.0 * (n as f64).ln()).sqrt() + 1.0;
    closer
        .iter()
        .enumerate()
        .filter(|(_, d)| d.abs() > k * sigma)
        .map(|(i, _)| i)
        .collect()
}

/// The isolated outliers of `e`'s force and pressure residuals.
pub fn find(e: &Evaluation) -> Outliers {
    let file = &e.file;
    let mut samples = Vec::new();
    let mut carried = 0.0;
    let mut is_out = vec![false; e.force_residual.len()];
    let floor2 = e.force_noise.powi(2);
    let mut push = |i: usize, channel: &'static str, residual: f64| {
        samples.push(Outlier {
            path: e.files.get(file[i]).cloned().unwrap_or_default(),
            line: e.line.get(i).copied().unwrap_or(0),
            channel,
            residual,
        });
    };
    if file.len() == e.force_residual.len() {
        for i in isolated(&e.force_residual, file) {
            let r = e.force_residual[i];
            carried += (r * r - floor2).max(0.0);
            is_out[i] = true;
            push(i, "force", r);
        }
    }
    if file.len() == e.pressure_residual.len() {
        for i in isolated(&e.pressure_residual, file) {
            push(i, "pressure", e.pressure_residual[i]);
        }
    }
    let excess: f64 = e.force_residual.iter().map(|r| r * r).sum::<f64>()
        - e.force_residual.len() as f64 * floor2;
    let share = if excess > 0.0 {
        (carried / excess).clamp(0.0, 1.0)
    } else {
        0.0
    };
    samples.sort_by(|a, b| (&a.path, a.line).cmp(&(&b.path, b.line)));
    let rest: Vec<f64> = e
        .force_residual
        .iter()
        .zip(&is_out)
        .filter(|(_, o)| !**o)
        .map(|(r, _)| *r)
        .collect();
    Outliers {
        samples,
        share_of_excess: share,
        rmse_without_n: stats::rmse(&rest),
        noise_floor_n: e.force_noise,
    }
}

impl Outliers {
    /// "N isolated outliers (lines ...) carry X % of the excess", when they carry at
    /// least 5 % of it.
    pub fn sentence(&self) -> Option<String> {
        let force: Vec<&Outlier> = self
            .samples
            .iter()
            .filter(|o| o.channel == "force")
            .collect();
        if force.is_empty() || self.share_of_excess < 0.05 {
            return None;
        }
        let mut lines: Vec<String> = force
            .iter()
            .take(8)
            .map(|o| format!("{}:{}", short(&o.path), o.line))
            .collect();
        if force.len() > 8 {
            lines.push(format!("... {} more", force.len() - 8));
        }
        Some(format!(
            "{} isolated outliers (lines {}) carry {:.0} % of the excess",
            force.len(),
            lines.join(", "),
            100.0 * self.share_of_excess
        ))
    }

    /// `verdict` with [`Outliers::sentence`]: first, when no effect is recommended and
    /// the outliers carry most of the excess (with what is left against the floor), else
    /// after it.
    pub fn amend(&self, verdict: String, recommended: bool) -> String {
        let Some(s) = self.sentence() else {
            return verdict;
        };
        if recommended || self.share_of_excess < 0.5 {
            return format!("{verdict}; {s}");
        }
        let ratio = self.rmse_without_n / self.noise_floor_n;
        let rest = if ratio <= 1.2 {
            format!(
                "without them the force RMSE is {:.4} N, {ratio:.2} x the noise floor: no effect is missing",
                self.rmse_without_n
            )
        } else {
            format!(
                "without them the force RMSE is {:.4} N, still {ratio:.2} x the noise floor: {verdict}",
                self.rmse_without_n
            )
        };
        format!("none: {s}; {rest}")
    }
}

/// A file's name without its folders, for sentences.
fn short(path: &str) -> &str {
    path.rsplit(['/', '\\']).next().unwrap_or(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eval(r: Vec<f64>) -> Evaluation {
        let n = r.len();
        Evaluation {
            force_residual: r,
            file: vec![0; n],
            line: (0..n).map(|i| i + 2).collect(),
            files: vec!["a.csv".into()],
            force_noise: 0.05,
            ..Default::default()
        }
    }

    /// Gaussian noise of 0.05 N, seeded.
    fn noise(n: usize) -> Vec<f64> {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let d = Normal::new(0.0, 0.05).unwrap();
        (0..n).map(|_| d.sample(&mut rng)).collect()
    }

    #[test]
    fn glitches_are_named_and_steps_are_not() {
        let mut r = noise(2000);
        // a friction-like step: structure, not outliers
        r[1000..].iter_mut().for_each(|x| *x += 1.5);
        for i in [200, 700, 1500] {
            r[i] += 3.0;
        }
        let o = find(&eval(r));
        let lines: Vec<usize> = o.samples.iter().map(|s| s.line).collect();
        assert_eq!(lines, vec![202, 702, 1502], "{o:?}");
        assert!(o.share_of_excess > 0.0 && o.share_of_excess < 1.0);
    }

    /// A residual that climbs steeply (8 noise spreads a sample, as the pump's force near
    /// `d_min` at 20 Hz), holds, and falls again has no outliers; a glitch on the climb,
    /// above both of its neighbourhoods, is one.
    #[test]
    fn a_steep_climb_is_not_a_run_of_outliers_but_a_glitch_on_it_is() {
        let mut r = noise(2000);
        for (i, x) in r.iter_mut().enumerate() {
            let ramp = |a: usize| 0.4 * (i as f64 - a as f64).clamp(0.0, 40.0);
            *x += ramp(500) - ramp(1200);
        }
        assert!(find(&eval(r.clone())).samples.is_empty());
        r[520] += 4.0;
        let o = find(&eval(r));
        let lines: Vec<usize> = o.samples.iter().map(|s| s.line).collect();
        assert_eq!(lines, vec![522], "{o:?}");
    }

    #[test]
    fn clean_noise_has_none() {
        assert!(find(&eval(noise(5000))).samples.is_empty());
    }
}
