//! Residual signatures in physical words (issue 9, part 1): the current model's force and
//! tank-pressure residuals regressed on the named terms of [`terms::library`], by sparse
//! forward selection.
//!
//! Selection is orthogonal least squares with the error-reduction ratio (FROLS, Billings
//! 2013, section 3.2): at each step the term whose part orthogonal to the terms already
//! chosen explains most of the residual, `ERR = (w'y)^2 / (w'w y'y)`. A term is kept only
//! while it pays for itself twice over, with the residual's noise floor `sigma` as the
//! scale (chi^2 = RSS / sigma^2):
//! - on the training strokes (or logs), its drop in chi^2 beats the BIC price
//!   `ln N + BIC_THRESHOLD`;
//! - refitted on those, it cuts the chi^2 of the held-out strokes by as much,
//!
//! then a backward pass drops any term that no longer pays on the training rows (one the
//! forward pass took early as a proxy of later ones). The terms left are fitted together
//! on all rows; each is claimed when its Shapley share of the explained energy carries at
//! least [`MIN_SHARE`] of the channel's excess `sum r^2 - N sigma^2`. A channel within
//! [`AT_FLOOR`] of its floor claims no term.

pub mod terms;
pub mod words;

use super::engine::AT_FLOOR;
use super::subject::Evaluation;
use crate::fit::linear;
use crate::stats;
use terms::Term;

/// A term must explain this share of its channel's excess error to be claimed.
pub const MIN_SHARE: f64 = 0.05;
/// At most this many terms per channel: a signature is a few words, not a model.
pub const MAX_TERMS: usize = 5;
/// BIC points a term must gain beyond `ln N`, as a catalogue effect must
/// (`engine::BIC_THRESHOLD`).
const BIC_MARGIN: f64 = super::engine::BIC_THRESHOLD;

/// Excess error over the noise floor, per channel: `sqrt(max(RMSE^2 - sigma^2, 0))`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ChannelExcess {
    /// force, N
    pub force_n: f64,
    /// tank pressure, kPa (none when the model predicts no pressure)
    pub pressure_kpa: Option<f64>,
}

/// One term a channel's residual holds.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SignatureTerm {
    /// the term's name (`P_c*sgn(v)`)
    pub term: String,
    /// `force` or `pressure`
    pub channel: String,
    /// least-squares coefficient of the residual (measured minus model) on the term
    pub coefficient: f64,
    /// its standard error, widened for the residual's autocorrelation
    pub stderr: f64,
    /// the coefficient's unit (`N/kPa`)
    pub unit: String,
    /// share of the channel's excess error (over the noise floor) it explains, 0..1
    pub share: f64,
    /// the sentence of physics
    pub meaning: String,
}

/// The signature of a residual: the channels' excess and the terms that explain it,
/// strongest first within each channel.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Signature {
    /// excess error per channel
    pub channel_excess: ChannelExcess,
    /// the claimed terms
    pub terms: Vec<SignatureTerm>,
    /// the stroke rate, Hz, when the logs hold strokes
    #[serde(skip)]
    pub stroke_hz: Option<f64>,
}

impl Signature {
    /// Share of `channel`'s excess that the claimed terms explain together.
    pub fn explained(&self, channel: &str) -> f64 {
        self.terms
            .iter()
            .filter(|t| t.channel == channel)
            .map(|t| t.share)
            .sum::<f64>()
            .min(1.0)
    }
}

fn excess(r: &[f64], sigma: f64) -> f64 {
    (stats::rmse(r).powi(2) - sigma * sigma).max(0.0).sqrt()
}

/// The signature of an evaluation's residuals.
pub fn signature(e: &Evaluation) -> Signature {
    let lib = terms::library(e);
    let held = held_out(e);
    let mut out = select_channel(&e.force_residual, e.force_noise, &lib, &held, "force", "N");
    let has_p = e.pressure_noise.is_finite() && e.pressure_residual.len() == e.force_residual.len();
    if has_p {
        out.extend(select_channel(
            &e.pressure_residual,
            e.pressure_noise,
            &lib,
            &held,
            "pressure",
            "kPa",
        ));
    }
    Signature {
        channel_excess: ChannelExcess {
            force_n: excess(&e.force_residual, e.force_noise),
            pressure_kpa: has_p.then(|| excess(&e.pressure_residual, e.pressure_noise)),
        },
        terms: out,
        stroke_hz: terms::stroke_rate(e),
    }
}

/// Which samples are held out: whole strokes, alternating within each log; logs without
/// strokes alternate as whole logs.
fn held_out(e: &Evaluation) -> Vec<bool> {
    let idx = terms::stroke_index(e);
    let (mut group, mut last) = (0usize, None);
    idx.iter()
        .enumerate()
        .map(|(i, &s)| {
            let key = (e.file.get(i).copied().unwrap_or(0), s as usize);
            if last != Some(key) {
                if last.is_some() {
                    group += 1;
                }
                last = Some(key);
            }
            group % 2 == 1
        })
        .collect()
}

/// A term chosen for a channel, before its final fit.
struct Chosen {
    term: usize,
    share: f64,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `p` made orthogonal to `basis` (modified Gram-Schmidt).
fn orthogonal(mut p: Vec<f64>, basis: &[Vec<f64>]) -> Vec<f64> {
    for w in basis {
        let c = dot(&p, w) / dot(w, w);
        p.iter_mut().zip(w).for_each(|(x, wi)| *x -= c * wi);
    }
    p
}

/// The rows of `lib`'s columns `cols` at `rows`.
fn design(lib: &[Term], cols: &[usize], rows: &[usize]) -> Vec<Vec<f64>> {
    rows.iter()
        .map(|&i| cols.iter().map(|&j| lib[j].values[i]).collect())
        .collect()
}

/// Residual sum of squares at `test` of `cols` fitted at `train`.
fn heldout_rss(y: &[f64], lib: &[Term], cols: &[usize], train: &[usize], test: &[usize]) -> f64 {
    if cols.is_empty() {
        return test.iter().map(|&i| y[i] * y[i]).sum();
    }
    let b: Vec<f64> = train.iter().map(|&i| y[i]).collect();
    match linear::lstsq(&design(lib, cols, train), &b) {
        Ok(fit) => test
            .iter()
            .map(|&i| {
                let m: f64 = cols
                    .iter()
                    .zip(&fit.coef)
                    .map(|(&j, c)| c * lib[j].values[i])
                    .sum();
                (y[i] - m).powi(2)
            })
            .sum(),
        Err(_) => f64::INFINITY,
    }
}

/// The greedy step of FROLS: among `lib`'s terms not in `cols`, the one whose part
/// orthogonal to `basis` (at `rows`) explains most of `y`, with that part and its gain
/// `(w'y)^2 / w'w`. Of terms that explain the same within 1 % (v and sgn(v) when every
/// stroke runs at one speed), the first in library order: the simpler physics.
fn greedy(
    y: &[f64],
    lib: &[Term],
    cols: &[usize],
    rows: &[usize],
    basis: &[Vec<f64>],
) -> Option<(usize, f64, Vec<f64>)> {
    let yr: Vec<f64> = rows.iter().map(|&i| y[i]).collect();
    let all: Vec<(usize, f64, Vec<f64>)> = (0..lib.len())
        .filter(|j| !cols.contains(j))
        .filter_map(|j| {
            let p: Vec<f64> = rows.iter().map(|&i| lib[j].values[i]).collect();
            let pp = dot(&p, &p);
            let w = orthogonal(p, basis);
            let ww = dot(&w, &w);
            // a term the chosen ones already span has nothing of its own
            (pp > 0.0 && ww > 1e-8 * pp).then(|| (j, dot(&w, &yr).powi(2) / ww, w))
        })
        .collect();
    let top = all.iter().map(|c| c.1).fold(0.0f64, f64::max);
    all.into_iter().find(|c| c.1 >= 0.99 * top && top > 0.0)
}

/// Residual sum of squares at `rows` of `cols` fitted there.
fn rss(y: &[f64], lib: &[Term], cols: &[usize], rows: &[usize]) -> f64 {
    heldout_rss(y, lib, cols, rows, rows)
}

/// FROLS on one channel: which terms, and the share of the excess each carries.
fn frols(y: &[f64], sigma: f64, lib: &[Term], rows: &[usize], held: &[bool]) -> Vec<Chosen> {
    let s2 = sigma * sigma;
    let train: Vec<usize> = rows.iter().copied().filter(|&i| !held[i]).collect();
    let test: Vec<usize> = rows.iter().copied().filter(|&i| held[i]).collect();
    let price = |n: usize| (n.max(2) as f64).ln() + BIC_MARGIN;
    // forward: add while a term pays its BIC price on the training rows and on the held-out ones
    let mut basis = vec![];
    let mut cols: Vec<usize> = vec![];
    let mut test_rss = heldout_rss(y, lib, &cols, &train, &test);
    while cols.len() < MAX_TERMS {
        let Some((j, gain, w)) = greedy(y, lib, &cols, &train, &basis) else {
            break;
        };
        if gain / s2 <= price(train.len()) {
            break;
        }
        cols.push(j);
        if !test.is_empty() {
            let r = heldout_rss(y, lib, &cols, &train, &test);
            if (test_rss - r) / s2 <= price(test.len()) {
                cols.pop();
                break;
            }
            test_rss = r;
        }
        basis.push(w);
    }
    // backward: a term chosen early as a proxy of later ones no longer pays for itself
    loop {
        let full = rss(y, lib, &cols, &train);
        let weakest = (0..cols.len())
            .map(|k| {
                let mut c = cols.clone();
                c.remove(k);
                (k, rss(y, lib, &c, &train) - full)
            })
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match weakest {
            Some((k, loss)) if loss / s2 <= price(train.len()) => {
                cols.remove(k);
            }
            _ => break,
        }
    }
    shares(y, sigma, lib, &cols, rows)
}

/// Each term's share of the excess `sum y^2 - N sigma^2`: its Shapley value in the
/// energy the terms explain together (Lindeman, Merenda and Gold's decomposition), the
/// average over every order of adding them of the drop it gives. Terms that share
/// their work (P_c and P_c*sgn(v) while the pump compresses) split it fairly, whatever
/// order the forward selection happened to take; the shares sum to what all explain.
/// Strongest first.
fn shares(y: &[f64], sigma: f64, lib: &[Term], cols: &[usize], rows: &[usize]) -> Vec<Chosen> {
    let k = cols.len();
    let yr: Vec<f64> = rows.iter().map(|&i| y[i]).collect();
    let total = dot(&yr, &yr);
    let excess_energy = total - rows.len() as f64 * sigma * sigma;
    // energy explained by every subset of the terms (bit j: cols[j] in it)
    let explained: Vec<f64> = (0..1usize << k)
        .map(|mask| {
            let sub: Vec<usize> = (0..k)
                .filter(|j| mask >> j & 1 == 1)
                .map(|j| cols[j])
                .collect();
            total - rss(y, lib, &sub, rows)
        })
        .collect();
    let fact = |n: usize| (1..=n).map(|x| x as f64).product::<f64>();
    let mut out: Vec<Chosen> = (0..k)
        .map(|j| {
            let value: f64 = (0..1usize << k)
                .filter(|m| m >> j & 1 == 0)
                .map(|m| {
                    let size = m.count_ones() as usize;
                    let weight = fact(size) * fact(k - size - 1) / fact(k);
                    weight * (explained[m | 1 << j] - explained[m])
                })
                .sum();
            Chosen {
                term: cols[j],
                share: (value / excess_energy).clamp(0.0, 1.0),
            }
        })
        .collect();
    out.sort_by(|a, b| b.share.total_cmp(&a.share));
    out
}

/// The coefficient's unit: the channel's over the term's.
fn unit_of(channel_unit: &str, term_unit: &str) -> String {
    match term_unit {
        "" => channel_unit.to_string(),
        u if u.contains(['/', '*']) => format!("{channel_unit}/({u})"),
        u => format!("{channel_unit}/{u}"),
    }
}

/// A number to three significant figures, as the sentences print it.
pub fn sig3(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let digits = (2 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.digits$}")
}

/// The sentence of a term: what the channel lacks, and what that means for the
/// coefficient's sign on that channel ([`words::What::physics`]).
fn meaning(channel: &str, t: &Term, coef: f64, unit: &str) -> String {
    let amount = format!("{} {unit}", sig3(coef));
    let physics = t.what.physics(channel, coef);
    let channel = if channel == "pressure" {
        "tank pressure"
    } else {
        channel
    };
    if t.words.is_empty() {
        format!("the {channel} lacks about {amount} everywhere: {physics}")
    } else if t.name.starts_with("1[") {
        format!("the {channel} lacks about {amount} {}: {physics}", t.words)
    } else {
        format!(
            "the {channel} lacks about {amount} x {}: {physics}",
            t.words
        )
    }
}

/// Select, fit and describe the terms of one channel.
fn select_channel(
    y: &[f64],
    sigma: f64,
    lib: &[Term],
    held: &[bool],
    channel: &str,
    unit: &str,
) -> Vec<SignatureTerm> {
    if !(sigma > 0.0) || y.is_empty() || stats::rmse(y) <= AT_FLOOR * sigma {
        return vec![];
    }
    let rows: Vec<usize> = (0..y.len())
        .filter(|&i| y[i].is_finite() && lib.iter().all(|t| t.values[i].is_finite()))
        .collect();
    let chosen = frols(y, sigma, lib, &rows, held);
    if chosen.is_empty() {
        return vec![];
    }
    let cols: Vec<usize> = chosen.iter().map(|c| c.term).collect();
    let b: Vec<f64> = rows.iter().map(|&i| y[i]).collect();
    let Ok(fit) = linear::lstsq(&design(lib, &cols, &rows), &b) else {
        return vec![];
    };
    // The residual left is autocorrelated; widen the standard errors by the effective
    // sample count of an AR(1) residual, sqrt((1 + rho) / (1 - rho)).
    let rho = super::residuals::autocorrelation(&fit.residuals, 1)
        .first()
        .copied()
        .unwrap_or(0.0)
        .clamp(0.0, 0.99);
    let widen = ((1.0 + rho) / (1.0 - rho)).sqrt();
    // Every selected term is fitted, so that the coefficients are not biased by the
    // small ones; only those that carry MIN_SHARE of the excess are claimed.
    chosen
        .iter()
        .enumerate()
        .filter(|(_, c)| c.share >= MIN_SHARE)
        .map(|(k, c)| {
            let t = &lib[c.term];
            let u = unit_of(unit, t.unit);
            let coef = fit.coef[k];
            SignatureTerm {
                term: t.name.clone(),
                channel: channel.to_string(),
                coefficient: coef,
                stderr: fit.covariance[k][k].max(0.0).sqrt() * widen,
                meaning: meaning(channel, t, coef, &u),
                unit: u,
                share: c.share,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests;
