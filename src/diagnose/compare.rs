//! `compare`: a model against measurements it may never have seen, per file and per
//! regime: RMSE, NRMSE fit % (as MATLAB's `compare`), the worst stretch, and the residual
//! against the noise floor.

use super::subject::Evaluation;
use crate::stats;

/// Figures of one group of samples (a file, or a regime within all files).
#[derive(Debug, Clone, serde::Serialize)]
pub struct GroupFit {
    /// the file path or the regime name
    pub name: String,
    /// samples
    pub n: usize,
    /// force RMSE, N
    pub rmse_force_n: f64,
    /// NRMSE fit %: `100 (1 - |y - yhat| / |y - mean(y)|)`
    pub fit_percent: f64,
    /// mean force residual, N (a bias shows here)
    pub mean_residual_n: f64,
    /// RMSE over the force noise floor (1 is as good as the data allow)
    pub rmse_over_noise: f64,
    /// tank-pressure RMSE, kPa, when the model predicts it
    pub rmse_pressure_kpa: Option<f64>,
}

/// The stretch of samples where the model fails worst.
#[derive(Debug, Clone, serde::Serialize)]
pub struct WorstStretch {
    /// the file
    pub file: String,
    /// start and end time within the file, s
    pub t_start: f64,
    /// end time, s
    pub t_end: f64,
    /// RMS force residual over the stretch, N
    pub rmse_force_n: f64,
    /// the regime most of it lies in
    pub regime: String,
    /// what the model did there, in words
    pub what: String,
}

/// The whole comparison.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Comparison {
    /// all samples
    pub overall: GroupFit,
    /// per file
    pub files: Vec<GroupFit>,
    /// per regime
    pub regimes: Vec<GroupFit>,
    /// the worst stretch
    pub worst: Option<WorstStretch>,
    /// force noise floor, N
    pub noise_floor_force_n: f64,
    /// tank-pressure noise floor, kPa
    pub noise_floor_pressure_kpa: Option<f64>,
}

fn group(name: String, e: &Evaluation, idx: &[usize]) -> GroupFit {
    let r: Vec<f64> = idx.iter().map(|&i| e.force_residual[i]).collect();
    let y: Vec<f64> = idx.iter().map(|&i| e.force[i]).collect();
    let yh: Vec<f64> = idx.iter().map(|&i| e.force_model[i]).collect();
    let rmse = stats::rmse(&r);
    let pr: Vec<f64> = if e.pressure_residual.len() == e.force_residual.len() {
        idx.iter().map(|&i| e.pressure_residual[i]).collect()
    } else {
        vec![]
    };
    GroupFit {
        name,
        n: idx.len(),
        rmse_force_n: rmse,
        fit_percent: stats::nrmse_fit(&y, &yh),
        mean_residual_n: if r.is_empty() {
            0.0
        } else {
            r.iter().sum::<f64>() / r.len() as f64
        },
        rmse_over_noise: rmse / e.force_noise,
        rmse_pressure_kpa: (!pr.is_empty()).then(|| stats::rmse(&pr)),
    }
}

/// Compare: `window` is the length of the stretch searched for the worst fit, in samples.
pub fn compare(e: &Evaluation, window: usize) -> Comparison {
    let all: Vec<usize> = (0..e.force_residual.len()).collect();
    let overall = group("all".into(), e, &all);
    let files = (0..e.files.len())
        .map(|f| {
            let idx: Vec<usize> = all.iter().copied().filter(|&i| e.file[i] == f).collect();
            group(e.files[f].clone(), e, &idx)
        })
        .filter(|g| g.n > 0)
        .collect();
    let regimes = (0..e.regime_names.len())
        .map(|k| {
            let idx: Vec<usize> = all
                .iter()
                .copied()
                .filter(|&i| e.regime[i] as usize == k)
                .collect();
            group(e.regime_names[k].clone(), e, &idx)
        })
        .filter(|g| g.n > 0)
        .collect();
    Comparison {
        overall,
        files,
        regimes,
        worst: worst_stretch(e, window.max(2)),
        noise_floor_force_n: e.force_noise,
        noise_floor_pressure_kpa: e.pressure_noise.is_finite().then_some(e.pressure_noise),
    }
}

/// The window of `w` consecutive samples within one file with the largest RMS residual.
fn worst_stretch(e: &Evaluation, w: usize) -> Option<WorstStretch> {
    let r = &e.force_residual;
    let n = r.len();
    if n < w {
        return None;
    }
    let mut best: Option<(f64, usize)> = None;
    let mut s2: f64 = r[..w].iter().map(|x| x * x).sum();
    for start in 0..=n - w {
        if start > 0 {
            s2 += r[start + w - 1].powi(2) - r[start - 1].powi(2);
        }
        if e.file[start] != e.file[start + w - 1] {
            continue;
        }
        if best.is_none_or(|(b, _)| s2 > b) {
            best = Some((s2, start));
        }
    }
    let (s2, start) = best?;
    let idx = start..start + w;
    let mean_r = r[idx.clone()].iter().sum::<f64>() / w as f64;
    let mut counts: Vec<(&str, usize)> = vec![];
    for i in idx.clone() {
        let name = e.regime_of(i);
        match counts.iter_mut().find(|c| c.0 == name) {
            Some(c) => c.1 += 1,
            None => counts.push((name, 1)),
        }
    }
    let regime = counts
        .iter()
        .max_by_key(|c| c.1)
        .map(|c| c.0.to_string())
        .unwrap_or_default();
    let what = if mean_r > 0.0 {
        format!(
            "the model under-predicts the force by {:.3} N on average ({regime})",
            mean_r
        )
    } else {
        format!(
            "the model over-predicts the force by {:.3} N on average ({regime})",
            -mean_r
        )
    };
    Some(WorstStretch {
        file: e.files.get(e.file[start]).cloned().unwrap_or_default(),
        t_start: e.time[start],
        t_end: e.time[start + w - 1],
        rmse_force_n: (s2.max(0.0) / w as f64).sqrt(),
        regime,
        what,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_worst_stretch_is_where_the_residual_is_large() {
        let n = 1000;
        let mut e = Evaluation {
            force: vec![1.0; n],
            force_model: vec![1.0; n],
            force_residual: vec![0.01; n],
            time: (0..n).map(|i| i as f64 * 0.01).collect(),
            file: vec![0; n],
            files: vec!["a.csv".into()],
            regime: vec![0; n],
            regime_names: vec!["stage 1".into(), "valve open".into()],
            force_noise: 0.01,
            pressure_noise: f64::NAN,
            dt: 0.01,
            ..Default::default()
        };
        for i in 600..650 {
            e.force_residual[i] = -0.5;
            e.regime[i] = 1;
        }
        let c = compare(&e, 50);
        let w = c.worst.unwrap();
        assert!((w.t_start - 6.0).abs() < 0.011, "{w:?}");
        assert_eq!(w.regime, "valve open");
        assert!(w.what.contains("over-predicts"));
        assert_eq!(c.regimes.len(), 2);
    }
}
