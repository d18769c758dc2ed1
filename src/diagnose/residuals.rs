//! Residual analysis: is the residual white, what does it move with, where are its
//! spectral peaks (issue 5, step 1).

/// Autocorrelation of `r` at lags `1..=max_lag`, normalised by lag 0.
pub fn autocorrelation(r: &[f64], max_lag: usize) -> Vec<f64> {
    let n = r.len();
    if n < 2 {
        return vec![];
    }
    let mean = r.iter().sum::<f64>() / n as f64;
    let c0: f64 = r.iter().map(|x| (x - mean).powi(2)).sum();
    if c0 <= 0.0 {
        return vec![0.0; max_lag.min(n - 1)];
    }
    (1..=max_lag.min(n - 1))
        .map(|k| {
            (0..n - k)
                .map(|i| (r[i] - mean) * (r[i + k] - mean))
                .sum::<f64>()
                / c0
        })
        .collect()
}

/// The 95 % band of a white residual's autocorrelation: `1.96 / sqrt(N)`.
pub fn white_band(n: usize) -> f64 {
    1.96 / (n.max(1) as f64).sqrt()
}

/// The summary of whiteness: fraction of lags outside the white band and the largest |ACF|.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Whiteness {
    /// lags examined
    pub lags: usize,
    /// fraction of them outside `±1.96/sqrt(N)` (about 0.05 when white)
    pub outside_fraction: f64,
    /// the largest |autocorrelation| over those lags
    pub max_abs: f64,
    /// the 95 % band
    pub band: f64,
    /// whether the residual passes as white (at most 10 % of lags outside, none beyond 4 bands)
    pub white: bool,
}

/// Test a residual for whiteness over `max_lag` lags.
pub fn whiteness(r: &[f64], max_lag: usize) -> Whiteness {
    let acf = autocorrelation(r, max_lag);
    let band = white_band(r.len());
    let outside = acf.iter().filter(|a| a.abs() > band).count();
    let max_abs = acf.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    let frac = if acf.is_empty() {
        0.0
    } else {
        outside as f64 / acf.len() as f64
    };
    Whiteness {
        lags: acf.len(),
        outside_fraction: frac,
        max_abs,
        band,
        white: frac <= 0.10 && max_abs <= 4.0 * band,
    }
}

/// Pearson correlation of `a` and `b` (NaN pairs skipped); 0 when either is constant.
pub fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let pairs: Vec<(f64, f64)> = a
        .iter()
        .zip(b)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(x, y)| (*x, *y))
        .collect();
    let n = pairs.len() as f64;
    if n < 3.0 {
        return 0.0;
    }
    let (ma, mb) = (
        pairs.iter().map(|p| p.0).sum::<f64>() / n,
        pairs.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in &pairs {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    if saa <= 0.0 || sbb <= 0.0 {
        0.0
    } else {
        sab / (saa * sbb).sqrt()
    }
}

/// The band within which |correlation| of a white residual with any fixed regressor
/// falls 95 % of the time, allowing for `n_eff` effective samples: `1.96 / sqrt(n_eff)`.
pub fn correlation_band(n_eff: usize) -> f64 {
    white_band(n_eff)
}

/// One peak of a periodogram.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Peak {
    /// frequency, Hz
    pub freq_hz: f64,
    /// power relative to the median power of the spectrum
    pub prominence: f64,
}

/// Periodogram `|sum_k r_k e^{-2 pi i f k dt}|^2 / N` at `n_freq` frequencies from
/// `f_min` to the Nyquist frequency of sample interval `dt`.
pub fn periodogram(r: &[f64], dt: f64, f_min: f64, n_freq: usize) -> Vec<(f64, f64)> {
    let n = r.len();
    if n < 4 || dt <= 0.0 || n_freq == 0 {
        return vec![];
    }
    let nyq = 0.5 / dt;
    let freqs: Vec<f64> = (0..n_freq)
        .map(|j| f_min + (nyq - f_min) * j as f64 / (n_freq.max(2) - 1) as f64)
        .collect();
    powers(r, dt, &freqs)
}

/// The periodogram of [`periodogram`] at the frequencies `freqs` (Hz).
fn powers(r: &[f64], dt: f64, freqs: &[f64]) -> Vec<(f64, f64)> {
    let n = r.len();
    let mean = r.iter().sum::<f64>() / n as f64;
    let mut out = Vec::with_capacity(freqs.len());
    // Goertzel-like recurrences of the DFT, `LANES` frequencies side by side over one
    // walk of `r`: each frequency's sums are the same operations in the same order as
    // alone, so its power is the same to the last bit, while the independent chains
    // overlap instead of each waiting on its own rotation
    const LANES: usize = 8;
    for fs in freqs.chunks(LANES) {
        let (mut c, mut s) = ([0.0; LANES], [0.0; LANES]);
        for (l, f) in fs.iter().enumerate() {
            let w = 2.0 * std::f64::consts::PI * f * dt;
            (c[l], s[l]) = (w.cos(), w.sin());
        }
        let (mut re, mut im) = ([0.0f64; LANES], [0.0f64; LANES]);
        let (mut cr, mut ci) = ([1.0f64; LANES], [0.0f64; LANES]);
        for x in r {
            let v = x - mean;
            for l in 0..LANES {
                re[l] += v * cr[l];
                im[l] -= v * ci[l];
                let nr = cr[l] * c[l] - ci[l] * s[l];
                ci[l] = cr[l] * s[l] + ci[l] * c[l];
                cr[l] = nr;
            }
        }
        for (l, f) in fs.iter().enumerate() {
            out.push((*f, (re[l] * re[l] + im[l] * im[l]) / n as f64));
        }
    }
    out
}

/// Frequencies a refined peak is looked for at, each side of the coarse one.
const REFINE_SIDE: usize = 16;

/// `peak`, found on a periodogram grid of spacing `step` Hz, moved to the strongest of
/// `2 REFINE_SIDE + 1` frequencies evenly over one step either side (the coarse grid
/// samples a damped oscillation's lobe, so its top can sit up to half a step off; here
/// it is found to `step / REFINE_SIDE`), its prominence scaled by the power there over
/// the power at the coarse frequency. Frequencies stay within `(0, 1 / (2 dt)]`.
pub fn refined(r: &[f64], dt: f64, peak: Peak, step: f64) -> Peak {
    if r.len() < 4 || dt <= 0.0 || !(step > 0.0) {
        return peak;
    }
    let nyq = 0.5 / dt;
    let side = REFINE_SIDE as f64;
    let freqs: Vec<f64> = (0..=2 * REFINE_SIDE)
        .map(|j| peak.freq_hz + step * (j as f64 - side) / side)
        .filter(|f| *f > 0.0 && *f <= nyq)
        .collect();
    let spec = powers(r, dt, &freqs);
    let at = spec.iter().find(|(f, _)| *f == peak.freq_hz).map(|p| p.1);
    let top = spec.iter().copied().max_by(|a, b| a.1.total_cmp(&b.1));
    match (at, top) {
        (Some(p0), Some((f, p))) if p0 > 0.0 => Peak {
            freq_hz: f,
            prominence: peak.prominence * p / p0,
        },
        _ => peak,
    }
}

/// The strongest `count` peaks of the periodogram of `r` on the grid of [`periodogram`]
/// (`f_min` to Nyquist, `n_freq` frequencies) that stand `min_prominence` times above
/// its median power, each [`refined`] between its grid neighbours, strongest first. A
/// refined peak within one grid step of a stronger one is the same lobe (a lesser grid
/// maximum on its flank, refined up it) and is left out; twice `count` grid maxima are
/// refined so that `count` remain after.
pub fn refined_peaks(
    r: &[f64],
    dt: f64,
    (f_min, n_freq): (f64, usize),
    min_prominence: f64,
    count: usize,
) -> Vec<Peak> {
    let spec = periodogram(r, dt, f_min, n_freq);
    let step = (0.5 / dt - f_min) / (n_freq.max(2) - 1) as f64;
    let mut out: Vec<Peak> = peaks(&spec, min_prominence)
        .into_iter()
        .take(2 * count)
        .map(|p| refined(r, dt, p, step))
        .collect();
    out.sort_by(|a, b| b.prominence.total_cmp(&a.prominence));
    let mut kept: Vec<Peak> = Vec::with_capacity(count);
    for p in out {
        if kept.len() < count && kept.iter().all(|k| (k.freq_hz - p.freq_hz).abs() > step) {
            kept.push(p);
        }
    }
    kept
}

/// Local maxima of a spectrum that stand `min_prominence` times above its median power,
/// strongest first.
pub fn peaks(spectrum: &[(f64, f64)], min_prominence: f64) -> Vec<Peak> {
    let powers: Vec<f64> = spectrum.iter().map(|p| p.1).collect();
    let med = crate::stats::median(&powers);
    if !(med > 0.0) {
        return vec![];
    }
    let mut out: Vec<Peak> = (1..spectrum.len().saturating_sub(1))
        .filter(|&i| spectrum[i].1 >= spectrum[i - 1].1 && spectrum[i].1 >= spectrum[i + 1].1)
        .map(|i| Peak {
            freq_hz: spectrum[i].0,
            prominence: spectrum[i].1 / med,
        })
        .filter(|p| p.prominence >= min_prominence)
        .collect();
    out.sort_by(|a, b| b.prominence.total_cmp(&a.prominence));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    fn white(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let d = Normal::new(0.0, 1.0).unwrap();
        (0..n).map(|_| d.sample(&mut rng)).collect()
    }

    #[test]
    fn white_noise_is_white_and_a_sine_is_not() {
        let w = white(4000, 1);
        assert!(whiteness(&w, 50).white);
        let s: Vec<f64> = (0..4000)
            .map(|i| (i as f64 * 0.05).sin() + 0.1 * w[i])
            .collect();
        assert!(!whiteness(&s, 50).white);
    }

    /// The frequencies computed side by side give each frequency's power bit for bit as
    /// its recurrence alone does (frequency counts that fill the lanes and that do not).
    #[test]
    fn side_by_side_frequencies_keep_each_ones_power_to_the_bit() {
        let r = white(3001, 3);
        let dt = 2e-3;
        for n_freq in [1, 7, 8, 9, 400, 403] {
            let spec = periodogram(&r, dt, 1.0, n_freq);
            assert_eq!(spec.len(), n_freq);
            let nyq = 0.5 / dt;
            let mean = r.iter().sum::<f64>() / r.len() as f64;
            for (j, (f, p)) in spec.iter().enumerate() {
                let want_f = 1.0 + (nyq - 1.0) * j as f64 / (n_freq.max(2) - 1) as f64;
                let w = 2.0 * std::f64::consts::PI * want_f * dt;
                let (c, s) = (w.cos(), w.sin());
                let (mut re, mut im, mut cr, mut ci) = (0.0, 0.0, 1.0f64, 0.0f64);
                for x in &r {
                    re += (x - mean) * cr;
                    im -= (x - mean) * ci;
                    let nr = cr * c - ci * s;
                    ci = cr * s + ci * c;
                    cr = nr;
                }
                let want = (re * re + im * im) / r.len() as f64;
                assert_eq!(
                    (f.to_bits(), p.to_bits()),
                    (want_f.to_bits(), want.to_bits())
                );
            }
        }
    }

    #[test]
    fn a_buried_oscillation_shows_as_the_top_peak() {
        let dt = 1e-3;
        let w = white(2000, 2);
        let r: Vec<f64> = (0..2000)
            .map(|i| 0.5 * (2.0 * std::f64::consts::PI * 40.0 * i as f64 * dt).sin() + w[i])
            .collect();
        let spec = periodogram(&r, dt, 1.0, 500);
        let p = peaks(&spec, 5.0);
        assert!(!p.is_empty());
        assert!((p[0].freq_hz - 40.0).abs() < 2.0, "{:?}", p[0]);
    }

    /// On a grid 12.5 Hz apart (a 10 kHz log's 400 frequencies to Nyquist) a damped
    /// oscillation's coarse peak can sit up to 6 Hz off; refined, it is within the fine
    /// grid's spacing (12.5 / 16 Hz) of the damped frequency `f0 sqrt(1 - zeta^2)`, and
    /// never weaker than the coarse one.
    #[test]
    fn a_refined_peak_finds_the_oscillation_between_grid_frequencies() {
        let (dt, n, zeta) = (1e-4, 20_000, 0.08);
        let w = white(n, 5);
        let step = (0.5 / dt - 2.0) / 399.0;
        for f0 in [41.7, 48.6, 56.3] {
            let r: Vec<f64> = (0..n)
                .map(|i| {
                    let t = (i as f64 * dt - 0.1).max(0.0);
                    let wn = 2.0 * std::f64::consts::PI * f0;
                    (-zeta * wn * t).exp() * (wn * t).sin() + 0.01 * w[i]
                })
                .collect();
            let coarse = peaks(&periodogram(&r, dt, 2.0, 400), 8.0)[0];
            let fine = refined_peaks(&r, dt, (2.0, 400), 8.0, 3)[0];
            let fd = f0 * (1.0 - zeta * zeta).sqrt();
            assert!(
                (fine.freq_hz - fd).abs() <= step / 16.0,
                "{f0}: {coarse:?} -> {fine:?}"
            );
            assert!(
                fine.prominence >= coarse.prominence,
                "{coarse:?} -> {fine:?}"
            );
        }
    }

    #[test]
    fn correlation_of_a_line_with_itself_is_one() {
        let a: Vec<f64> = (0..10).map(|i| i as f64).collect();
        assert!((correlation(&a, &a) - 1.0).abs() < 1e-12);
        let b: Vec<f64> = a.iter().map(|x| -2.0 * x).collect();
        assert!((correlation(&a, &b) + 1.0).abs() < 1e-12);
    }
}
