//! Statistics of residuals and fits (PHYSICS.md section 7).

mod loss;
mod select;
pub use loss::Loss;
pub use select::upper_median;

/// Root mean square of `r`: `sqrt(sum r_i^2 / N)`; 0 for an empty slice.
pub fn rmse(r: &[f64]) -> f64 {
    if r.is_empty() {
        return 0.0;
    }
    (r.iter().map(|x| x * x).sum::<f64>() / r.len() as f64).sqrt()
}

/// Median of a slice (NaNs ignored); NaN when empty.
pub fn median(v: &[f64]) -> f64 {
    median_in_place(&mut v.to_vec())
}

/// [`median`] of `s`, which it reorders and clears of non-finite values: for a caller
/// that owns the values and needs no copy of them.
fn median_in_place(s: &mut Vec<f64>) -> f64 {
    s.retain(|x| x.is_finite());
    if s.is_empty() {
        return f64::NAN;
    }
    let m = s.len() / 2;
    let (_, mid, _) = s.select_nth_unstable_by(m, |a, b| a.total_cmp(b));
    let mid = *mid;
    if s.len() % 2 == 1 {
        mid
    } else {
        let lo = s[..m].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lo + mid)
    }
}

/// Robust standard deviation: `1.4826 * median(|x - median(x)|)`.
pub fn robust_sigma(v: &[f64]) -> f64 {
    robust_sigma_owned(v.to_vec())
}

/// [`robust_sigma`] of values the caller gives away: the deviations overwrite them, so
/// one buffer serves both medians. A non-finite value has a non-finite deviation, which
/// the median leaves out as it leaves out the value, so the result is the same.
fn robust_sigma_owned(mut s: Vec<f64>) -> f64 {
    let m = median_in_place(&mut s);
    s.iter_mut().for_each(|x| *x = (*x - m).abs());
    1.4826 * median_in_place(&mut s)
}

/// Noise floor of a sampled signal, estimated from the data alone: the robust spread of
/// its second differences divided by `sqrt(6)` (for white noise of variance s^2,
/// `x[i+1] - 2 x[i] + x[i-1]` has variance `6 s^2`; a smooth signal adds little).
pub fn noise_floor(x: &[f64]) -> f64 {
    if x.len() < 3 {
        return f64::NAN;
    }
    let d2: Vec<f64> = x.windows(3).map(|w| w[2] - 2.0 * w[1] + w[0]).collect();
    robust_sigma_owned(d2) / 6f64.sqrt()
}

/// The noise floor over several logs: the sample-weighted RMS of each log's [`noise_floor`].
pub fn pooled_noise_floor<'a>(signals: impl IntoIterator<Item = &'a [f64]>) -> f64 {
    pooled_floors(signals.into_iter().map(|x| (noise_floor(x), x.len())))
}

/// [`pooled_noise_floor`] of floors already found: `(floor, samples)` per log,
/// `sqrt(sum f_j^2 n_j / sum n_j)` over the finite ones (NaN where none is).
pub fn pooled_floors(floors: impl IntoIterator<Item = (f64, usize)>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for (f, len) in floors {
        if f.is_finite() {
            s += f * f * len as f64;
            n += len;
        }
    }
    if n == 0 {
        f64::NAN
    } else {
        (s / n as f64).sqrt()
    }
}

/// Bayesian information criterion as PHYSICS.md section 7 writes it: `chi^2 + k ln N`,
/// with chi^2 the sum of squared residuals each divided by its channel's noise floor.
pub fn bic(chi2: f64, k: usize, n: usize) -> f64 {
    chi2 + k as f64 * (n.max(1) as f64).ln()
}

/// NRMSE fit percentage as MATLAB's `compare`: `100 (1 - |y - yhat| / |y - mean(y)|)`.
pub fn nrmse_fit(y: &[f64], yhat: &[f64]) -> f64 {
    let n = y.len().min(yhat.len());
    if n == 0 {
        return f64::NAN;
    }
    let mean = y[..n].iter().sum::<f64>() / n as f64;
    let num: f64 = (0..n).map(|i| (y[i] - yhat[i]).powi(2)).sum::<f64>().sqrt();
    let den: f64 = (0..n).map(|i| (y[i] - mean).powi(2)).sum::<f64>().sqrt();
    100.0 * (1.0 - num / den)
}

/// Correlation matrix of a covariance matrix.
pub fn correlation(cov: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let n = cov.len();
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    let d = (cov[i][i] * cov[j][j]).sqrt();
                    if d > 0.0 {
                        cov[i][j] / d
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect()
}

/// Covariance `s^2 (J^T J)^-1` from a Jacobian of weighted residuals (rows N, columns k),
/// with `s^2 = chi2 / (N - k)`. Singular directions get infinite variance.
pub fn covariance_from_jacobian(jac: &nalgebra::DMatrix<f64>, chi2: f64) -> Vec<Vec<f64>> {
    let (n, k) = jac.shape();
    let s2 = if n > k {
        chi2 / (n - k) as f64
    } else {
        f64::NAN
    };
    let jtj = jac.transpose() * jac;
    // Scale to unit diagonal before inverting: parameters differ by many orders of magnitude.
    let d: Vec<f64> = (0..k).map(|i| jtj[(i, i)].sqrt().max(1e-300)).collect();
    let scaled = nalgebra::DMatrix::from_fn(k, k, |i, j| jtj[(i, j)] / (d[i] * d[j]));
    let inv = scaled.clone().try_inverse().unwrap_or_else(|| {
        scaled
            .pseudo_inverse(1e-12)
            .unwrap_or_else(|_| nalgebra::DMatrix::from_element(k, k, f64::INFINITY))
    });
    (0..k)
        .map(|i| (0..k).map(|j| s2 * inv[(i, j)] / (d[i] * d[j])).collect())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn noise_floor_finds_white_noise_on_a_smooth_signal() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let noise = Normal::new(0.0, 0.05).unwrap();
        let x: Vec<f64> = (0..20_000)
            .map(|i| (i as f64 * 1e-3).sin() * 100.0 + noise.sample(&mut rng))
            .collect();
        let f = noise_floor(&x);
        // 20k samples: the robust estimate's relative spread is about 1 %.
        assert!((f - 0.05).abs() < 0.05 * 0.05, "{f}");
    }

    #[test]
    fn median_and_fit() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!((nrmse_fit(&[1.0, 2.0, 3.0], &[1.0, 2.0, 3.0]) - 100.0).abs() < 1e-12);
        assert!(nrmse_fit(&[1.0, 2.0, 3.0], &[2.0, 2.0, 2.0]).abs() < 1e-12);
    }
}
