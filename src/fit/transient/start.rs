//! Starting values for the transient fit, from the data alone (never the truth):
//! damping from the overshoot, natural frequency from the 10-90 % rise time, the valve
//! delay from the onset, beta from how the rise time orders with pressure, the line
//! resonance from the spectral peak of a fit without it, and the load cell's lag at a
//! tenth of the rise time (from the parent's instants the fit converged from any start
//! of 0.5-10 ms on 34 ms rises with 5-10 ms lags; from 50 ms it did not).

use super::{fit_transient, Layout, Prepared};
use crate::fit::FitOptions;
use crate::model::transient::{TransientModel, P_REF};
use crate::model::Effect;
use crate::{Error, Result};

/// The periodogram `|sum_k r_k e^{-i 2 pi f t_k}|^2 / N` of `r(t)` (mean removed) at each
/// frequency (Hz): a plain DFT, fine for a few thousand samples. On a uniform grid the
/// phasor is advanced by one complex multiplication per sample.
pub fn spectrum(t: &[f64], r: &[f64], freqs: &[f64]) -> Vec<f64> {
    let n = t.len().min(r.len());
    if n == 0 {
        return vec![0.0; freqs.len()];
    }
    let mean = r[..n].iter().sum::<f64>() / n as f64;
    let dt = if n > 1 {
        (t[n - 1] - t[0]) / (n - 1) as f64
    } else {
        0.0
    };
    let uniform = (1..n).all(|k| ((t[k] - t[k - 1]) - dt).abs() <= 1e-6 * dt.abs());
    freqs
        .iter()
        .map(|f| {
            let w = 2.0 * std::f64::consts::PI * f;
            let (mut re, mut im) = (0.0, 0.0);
            if uniform {
                let (s0, c0) = (w * t[0]).sin_cos();
                let (sd, cd) = (w * dt).sin_cos();
                let (mut c, mut s) = (c0, s0);
                for rk in &r[..n] {
                    re += (rk - mean) * c;
                    im -= (rk - mean) * s;
                    (c, s) = (c * cd - s * sd, s * cd + c * sd);
                }
            } else {
                for (tk, rk) in t.iter().zip(r) {
                    let (s, c) = (w * tk).sin_cos();
                    re += (rk - mean) * c;
                    im -= (rk - mean) * s;
                }
            }
            (re * re + im * im) / n as f64
        })
        .collect()
}

/// First time after index `from` where `y` reaches `level`.
fn crossing(t: &[f64], y: &[f64], from: usize, level: f64) -> Option<f64> {
    (from.max(1)..y.len()).find(|&i| y[i] >= level).map(|i| {
        let (y0, y1) = (y[i - 1], y[i]);
        let a = if y1 > y0 {
            ((level - y0) / (y1 - y0)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        t[i - 1] + a * (t[i] - t[i - 1])
    })
}

struct Shape {
    zeta: f64,
    omega: f64,
    t10: f64,
    /// the 10-90 % rise time, s
    rise: f64,
    p: f64,
}

fn shape(p: &Prepared<'_>) -> Option<Shape> {
    let y: Vec<f64> = p.log.force.iter().map(|f| f / p.plateau).collect();
    let e = p.edge.index;
    let t10 = crossing(&p.log.t, &y, e, 0.1)?;
    let t90 = crossing(&p.log.t, &y, e, 0.9)?;
    let over = y[e..].iter().copied().fold(f64::NEG_INFINITY, f64::max) - 1.0;
    let zeta = if over > 0.01 && over < 1.0 {
        let l = over.ln();
        (-l / (std::f64::consts::PI.powi(2) + l * l).sqrt()).clamp(0.1, 1.5)
    } else {
        0.9
    };
    let tr = (t90 - t10).max(1e-6);
    let omega = (1.0 - 0.4167 * zeta + 2.917 * zeta * zeta) / tr;
    Some(Shape {
        zeta,
        omega,
        t10,
        rise: tr,
        p: p.p_t0,
    })
}

fn median(v: &mut [f64]) -> f64 {
    crate::stats::median(v)
}

/// The start vector in the fit's internal layout.
pub(super) fn start(
    prepared: &[Prepared<'_>],
    effects: &[Effect],
    opts: &FitOptions,
    sigma: f64,
) -> Result<Vec<f64>> {
    let shapes: Vec<Shape> = prepared.iter().filter_map(shape).collect();
    if shapes.is_empty() {
        return Err(Error::Data(
            "no transient log rises through 10 % and 90 % of its plateau after the valve edge"
                .into(),
        ));
    }
    let from_parent = |name: &str| {
        opts.start
            .as_ref()
            .map(|s| &s.parameters)
            .and_then(|s| s.get(name).copied())
    };
    let zeta = median(&mut shapes.iter().map(|s| s.zeta).collect::<Vec<_>>());
    let mut omega = median(&mut shapes.iter().map(|s| s.omega).collect::<Vec<_>>());
    let mut k3 = median(
        &mut prepared
            .iter()
            .map(|p| p.f_ref / p.plateau)
            .collect::<Vec<_>>(),
    );
    let mut beta = 0.0;
    if effects.contains(&Effect::PressureDependence) {
        if let Some((b, w)) = pressure_exponent(&shapes) {
            (beta, omega) = (b, w);
        }
    }
    let mut zeta = zeta;
    if let (Some(k1), Some(k2), Some(k3p)) =
        (from_parent("k1"), from_parent("k2"), from_parent("k3"))
    {
        let m = TransientModel::from_k(k1, k2, k3p);
        (omega, zeta, k3) = (m.omega_n, m.zeta, k3p);
    }
    let mut x = vec![omega, zeta, k3];
    for e in effects {
        match e {
            Effect::ValveDelay => x.push(
                from_parent("tau_d").unwrap_or_else(|| delay(prepared, &shapes, omega, zeta)),
            ),
            Effect::PressureDependence => x.push(from_parent("beta").unwrap_or(beta)),
            // before the valve edge the log reads the offset alone
            Effect::LoadCellOffset => x.push(from_parent("F_off").unwrap_or_else(|| {
                median(
                    &mut prepared
                        .iter()
                        .flat_map(|p| p.log.force[..p.edge.index].iter().copied())
                        .collect::<Vec<_>>(),
                )
            })),
            Effect::LineResonance => {
                let (f_r, zeta_r) = match (from_parent("f_r"), from_parent("zeta_r")) {
                    (Some(f), Some(z)) => (f, z),
                    _ => (resonance_peak(prepared, effects, opts, sigma)?, 0.1),
                };
                x.extend([f_r, zeta_r]);
            }
            // the load cell's lag: the parent's, else a tenth of the median 10-90 % rise
            Effect::SensorLag => x.push(from_parent("tau_F").unwrap_or_else(|| {
                0.1 * median(&mut shapes.iter().map(|s| s.rise).collect::<Vec<_>>())
            })),
            Effect::SealFriction
            | Effect::ViscousFriction
            | Effect::DeadVolume
            | Effect::ValveCracking
            | Effect::Polytropic
            | Effect::Leak
            | Effect::ActuatorLeak => {
                return Err(Error::Data(format!(
                    "effect `{e}` does not apply to transient logs"
                )))
            }
        }
    }
    // each command instant from the parent's when it lists the log, else mid-interval;
    // mid-interval too where the lag is new: a parent without it pushed its instants to
    // the ends of their intervals to trail the data, where `dt_c/ds = 0` and the solver's
    // first step in `s` is unbounded
    let new_lag = effects.contains(&Effect::SensorLag) && from_parent("tau_F").is_none();
    x.extend(prepared.iter().map(|p| {
        let parent = opts
            .start
            .as_ref()
            .map(|s| &s.parameters)
            .filter(|_| !new_lag);
        let t_c = parent.and_then(|s| crate::modelfile::per_log::per_log(s, &p.log.path, "t_c"));
        t_c.copied().map_or(0.0, |ms| {
            let frac = (ms * 1e-3 - p.edge.t_before) / (p.edge.t_after - p.edge.t_before);
            (2.0 * frac.clamp(0.0, 1.0) - 1.0).asin()
        })
    }));
    assert_eq!(
        x.len(),
        Layout {
            effects: effects.to_vec()
        }
        .n_model()
            + prepared.len()
    );
    Ok(x)
}

/// `omega_n,ref (P / P_ref)^beta` by least squares of `ln omega_i` on `ln(P_i / P_ref)`
/// over the logs' shapes: `(beta, omega_n,ref)`, or None without a spread of pressures.
fn pressure_exponent(shapes: &[Shape]) -> Option<(f64, f64)> {
    let pts: Vec<(f64, f64)> = shapes
        .iter()
        .filter(|s| s.p > 0.0)
        .map(|s| ((s.p / P_REF).ln(), s.omega.ln()))
        .collect();
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx.is_nan() || sxx <= 1e-6 {
        return None;
    }
    let beta = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / sxx;
    Some((beta, (my - beta * mx).exp()))
}

/// The valve delay `tau_d` (ms): the median lag of the data's 10 % crossing behind that of
/// a delay-free model with `omega`, `zeta` (never below 0).
fn delay(prepared: &[Prepared<'_>], shapes: &[Shape], omega: f64, zeta: f64) -> f64 {
    let m = TransientModel::baseline(omega, zeta, 1.0);
    let tt: Vec<f64> = (0..4000).map(|i| i as f64 * 2.5e-3 / omega).collect();
    let y = m.response(&tt, 0.0, P_REF);
    let t10m = crossing(&tt, &y, 0, 0.1).unwrap_or(0.0);
    let mut lags: Vec<f64> = prepared
        .iter()
        .zip(shapes)
        .map(|(p, s)| s.t10 - p.edge.t_mid() - t10m)
        .collect();
    median(&mut lags).max(0.0) * 1e3
}

/// A second start for a fit with line resonance from a parent (None otherwise). The cost
/// has local minima a period of the ringing apart, and a parent's omega_n and zeta
/// (fitted without the ringing) may start in the wrong one: this start takes the data's
/// own omega_n, zeta, k3 and mid-interval commands, the parent's other effects, and the
/// ringing `x0` has (no second search of the residual spectrum). The fit keeps the lower
/// cost of the two.
pub(super) fn second_start(
    prepared: &[Prepared<'_>],
    effects: &[Effect],
    opts: &FitOptions,
    sigma: f64,
    x0: &[f64],
    hold_edges: bool,
) -> Result<Option<Vec<f64>>> {
    let Some(parent) = opts.start.as_ref().map(|s| &s.parameters) else {
        return Ok(None);
    };
    let layout = Layout {
        effects: effects.to_vec(),
    };
    let mut j = 3;
    for e in effects {
        if *e == Effect::LineResonance {
            break;
        }
        j += e.params(crate::dataset::Kind::Transient).len();
    }
    if !effects.contains(&Effect::LineResonance) {
        return Ok(None);
    }
    let mut from = parent.clone();
    from.retain(|k, _| ["tau_d", "beta", "F_off", "tau_F"].contains(&k.as_str()));
    from.insert("f_r".into(), x0[j]);
    from.insert("zeta_r".into(), x0[j + 1]);
    let fresh = FitOptions {
        start: Some(crate::fit::Start {
            parameters: from,
            parent: None,
        }),
        ..opts.clone()
    };
    let mut x1 = start(prepared, effects, &fresh, sigma)?;
    if hold_edges {
        x1[layout.n_model()..].iter_mut().for_each(|s| *s = 0.0);
    }
    Ok(Some(x1))
}

/// The frequency of the largest peak in the residual spectrum of a fit without line
/// resonance, over the rise and after it, searched from 2 omega_n up to a quarter of the
/// sampling rate.
fn resonance_peak(
    prepared: &[Prepared<'_>],
    effects: &[Effect],
    opts: &FitOptions,
    _sigma: f64,
) -> Result<f64> {
    let logs: Vec<_> = prepared.iter().map(|p| p.log.clone()).collect();
    let mut o = opts.clone();
    o.effects = effects
        .iter()
        .copied()
        .filter(|e| *e != Effect::LineResonance)
        .collect();
    o.start = None;
    let fit = fit_transient(&logs, &crate::rig::Rig::default(), &o)?;
    let f_n = fit.model.omega_n / (2.0 * std::f64::consts::PI);
    let dt = prepared
        .iter()
        .map(|p| (p.log.t[p.log.t.len() - 1] - p.log.t[0]) / (p.log.t.len() - 1) as f64)
        .fold(f64::INFINITY, f64::min);
    let (f_min, f_max) = (2.0 * f_n, (0.25 / dt).min(1000.0));
    // the ringing rides on the rise: look at the first 0.2 s after the command
    let windows: Vec<(Vec<f64>, Vec<f64>)> = fit
        .predictions
        .iter()
        .map(|p| {
            let idx: Vec<usize> = (0..p.t.len())
                .filter(|&i| p.t[i] >= p.t_c && p.t[i] <= p.t_c + 0.2)
                .collect();
            (
                idx.iter().map(|&i| p.t[i]).collect(),
                idx.iter()
                    .map(|&i| p.force_measured[i] - p.force[i])
                    .collect(),
            )
        })
        .collect();
    let power = |freqs: &[f64]| {
        let mut total = vec![0.0; freqs.len()];
        for (t, r) in &windows {
            total
                .iter_mut()
                .zip(spectrum(t, r, freqs))
                .for_each(|(a, s)| *a += s);
        }
        total
    };
    let peak = |freqs: &[f64]| {
        let p = power(freqs);
        p.iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, _)| freqs[i])
    };
    // a 1 Hz grid, then 0.1 Hz around its peak
    let coarse: Vec<f64> = (0..)
        .map(|i| f_min + i as f64)
        .take_while(|f| *f <= f_max)
        .collect();
    let best = peak(&coarse).and_then(|c| {
        peak(
            &(0..=20)
                .map(|i| c - 1.0 + 0.1 * i as f64)
                .collect::<Vec<_>>(),
        )
    });
    best.ok_or_else(|| {
        Error::Data(
            "the logs are sampled too slowly to look for a line resonance above the rise".into(),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::spectrum;

    #[test]
    fn a_sine_peaks_at_its_frequency_on_uniform_and_jittered_grids() {
        let t: Vec<f64> = (0..2000).map(|i| i as f64 * 2e-4).collect();
        let r: Vec<f64> = t
            .iter()
            .map(|t| (2.0 * std::f64::consts::PI * 40.0 * t).sin())
            .collect();
        let freqs: Vec<f64> = (10..100).map(|f| f as f64).collect();
        let s = spectrum(&t, &r, &freqs);
        let best = freqs[s
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap()
            .0];
        assert_eq!(best, 40.0);
        let tj: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(i, t)| t + if i % 2 == 0 { 1e-6 } else { 0.0 })
            .collect();
        let sj = spectrum(&tj, &r, &freqs);
        assert!(s
            .iter()
            .zip(&sj)
            .all(|(a, b)| (a - b).abs() < 0.05 * s[30].max(1.0)));
    }
}
