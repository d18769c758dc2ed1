//! The paper's stage-wise pump model fitted by linear least squares through faer.
//!
//! 1. Each stroke's starting tank pressure from the log, and its measured knee (where the
//!    force first reaches `P_t,gauge A(d)` with the rig's nominal areas).
//! 2. Closed-valve samples (compressing, above the measured knee): the breakpoints `l2 <
//!    l1` by a grid search over the summed squared error of the three pieces of eq. 4
//!    (normal equations from prefix sums), refined to 0.1 mm; then the seven coefficients
//!    by one linear least-squares fit at those breakpoints.
//! 3. Each stroke's knee `d_C` from `F_closed(d_C) = P_t,gauge A(d_C)`; the open-valve
//!    samples then fit `F = F_closed(d_C) (c4 d^2 + c5 d + c6)`, linear in c4..c6.
//! 4. Extension: the mean force, `F_ext`.
//!
//! Polynomials are fitted with d in mm (their file units) and converted to SI after.

use super::prepare::{noise_floors, stroke_infos, Prepared};
use super::{summarise, FittedParam, PumpFit, PumpModelKind, PumpPrediction};
use crate::fit::linear;
use crate::fit::FitOptions;
use crate::model::pump::{Geometry, Regime, Stagewise};
use crate::modelfile::{Channels, Metrics, ModelFile};
use crate::rig::Rig;
use crate::segment::strokes;
use crate::stats;
use crate::units::{KPA, MM};
use crate::{Error, Result};

/// Clearance from the measured knee for a sample to count as closed or open, mm.
const MARGIN_MM: f64 = 1.0;
/// Grid of the breakpoint search, mm.
const COARSE_MM: f64 = 0.5;
const FINE_MM: f64 = 0.1;

/// Prefix sums of `d^k` (k = 0..4) and `F d^k` (k = 0..2) and `F^2` over samples sorted by d.
struct Sums {
    d: Vec<f64>,
    s: Vec<[f64; 8]>,
}

impl Sums {
    fn new(mut pts: Vec<(f64, f64)>) -> Sums {
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut s = vec![[0.0; 8]; pts.len() + 1];
        for (i, &(d, f)) in pts.iter().enumerate() {
            let mut row = s[i];
            let p = [1.0, d, d * d, d * d * d, d * d * d * d];
            for k in 0..5 {
                row[k] += p[k];
            }
            row[5] += f;
            row[6] += f * d;
            row[7] += f * d * d;
            s[i + 1] = row;
            let _ = f * f;
        }
        Sums {
            d: pts.iter().map(|p| p.0).collect(),
            s,
        }
    }
    /// Index of the first sample with d > x.
    fn above(&self, x: f64) -> usize {
        self.d.partition_point(|&d| d <= x)
    }
    /// Minus the explained sum of squares of a polynomial fit of `deg` on samples [a, b):
    /// the SSE up to the constant sum of F^2, which is the same for every split.
    fn sse(&self, a: usize, b: usize, deg: usize) -> Option<f64> {
        let k = deg + 1;
        if b < a + k + 1 {
            return None;
        }
        let m = |i: usize| self.s[b][i] - self.s[a][i];
        let mut ata = nalgebra::DMatrix::zeros(k, k);
        let mut atb = nalgebra::DVector::zeros(k);
        for i in 0..k {
            for j in 0..k {
                ata[(i, j)] = m(i + j);
            }
            atb[i] = m(5 + i);
        }
        let x = ata.clone().lu().solve(&atb)?;
        Some(-(x.dot(&atb)))
    }
}

/// Fit the stage-wise model.
pub fn fit(prepared: &[Prepared], rig: &Rig, opts: &FitOptions) -> Result<PumpFit> {
    let (sigma_f, sigma_p) = noise_floors(prepared);
    let closed = closed_samples(prepared, rig)?;
    let (l2, l1) = breakpoints(&closed)?;
    let fc = fit_closed(&closed, l2, l1)?;
    let d_min = prepared
        .iter()
        .flat_map(|p| p.d.iter().copied())
        .fold(f64::INFINITY, f64::min);
    let mut model = Stagewise {
        l2: l2 * MM,
        l1: l1 * MM,
        closed: [
            fc.coef[0] / MM,
            fc.coef[1],
            fc.coef[2] / MM,
            fc.coef[3],
            fc.coef[4] / (MM * MM),
            fc.coef[5] / MM,
            fc.coef[6],
        ],
        open: [0.0, 0.0, 1.0],
        f_ext: 0.0,
        geometry: Geometry::new(rig.pump_bore1, rig.pump_bore2, l2 * MM, l1 * MM, 0.0),
        d_max: rig.pump_initial_length,
        d_min,
    };
    let (fo, var_ext) = fit_open(prepared, &mut model)?;
    let (parameters, cov) = parameter_table(&fc, &fo, (model.f_ext, var_ext), (l1, l2));
    let preds = predictions(&model, prepared);
    let metrics = metrics(prepared, &preds, (sigma_f, sigma_p), cov.len());
    let mut fit = PumpFit {
        model: PumpModelKind::Stagewise,
        effects: vec![],
        parameters,
        nuisance: vec![],
        covariance: cov,
        metrics,
        strokes: preds.into_iter().flat_map(|p| p.strokes).collect(),
        solver: None,
        files: prepared
            .iter()
            .map(|p| (p.path.clone(), p.t.len()))
            .collect(),
        rig: rig.clone(),
        parent: opts.start.as_ref().and_then(|s| s.parent.clone()),
        d_min,
        excluded: vec![],
        uncertainty: None,
    };
    let mut mf = fit.to_model_file_unhashed();
    crate::fit::uncertainty::attach_linear(&mut mf, opts.intervals);
    fit.uncertainty = mf.uncertainty;
    Ok(fit)
}

/// Steps 1-2's data: `(d mm, F N)` of every compressing sample above its stroke's knee
/// by [`MARGIN_MM`] (the knee found with the rig's nominal geometry): the valve closed.
fn closed_samples(prepared: &[Prepared], rig: &Rig) -> Result<Vec<(f64, f64)>> {
    let nominal = Geometry::nominal(rig);
    let mut closed: Vec<(f64, f64)> = Vec::new();
    for p in prepared {
        let sigma = p.floors.force;
        for s in &p.strokes {
            let ps = strokes::start_pressure(&p.p_tank, s);
            let knee = strokes::knee(&p.d, &p.force, s, ps, sigma, |d| nominal.area(d))
                .unwrap_or(f64::NEG_INFINITY);
            for i in s.start..s.turn {
                if p.motion.dir[i] == 1 && p.d[i] > knee + MARGIN_MM * MM {
                    closed.push((p.d[i] / MM, p.force[i]));
                }
            }
        }
    }
    if closed.len() < 20 {
        return Err(Error::Data(format!("stagewise: only {} closed-valve samples (compressing before the check valve opens); the fit needs strokes that start below the tank pressure", closed.len())));
    }
    Ok(closed)
}

/// Step 2: the breakpoints `(l2, l1)`, mm, that minimise the squared error of the three
/// stages' polynomials (quadratic below l2, linear between, linear above l1): a coarse
/// grid of [`COARSE_MM`] over 30 mm wide pairs, then [`FINE_MM`] around the best.
fn breakpoints(closed: &[(f64, f64)]) -> Result<(f64, f64)> {
    let sums = Sums::new(closed.to_vec());
    let total = |l2: f64, l1: f64| -> Option<f64> {
        let (i2, i1) = (sums.above(l2), sums.above(l1));
        Some(sums.sse(0, i2, 2)? + sums.sse(i2, i1, 1)? + sums.sse(i1, sums.d.len(), 1)?)
    };
    let (lo, hi) = (sums.d[0], sums.d[sums.d.len() - 1]);
    let mut best: Option<(f64, f64, f64)> = None;
    let search = |l2s: Vec<f64>, width: f64, step: f64, best: &mut Option<(f64, f64, f64)>| {
        for l2 in l2s {
            let mut l1 = l2 + step;
            while l1 <= l2 + width {
                if let Some(c) = total(l2, l1) {
                    if best.is_none_or(|b| c < b.0) {
                        *best = Some((c, l2, l1));
                    }
                }
                l1 += step;
            }
        }
    };
    let coarse: Vec<f64> = (0..)
        .map(|k| lo + COARSE_MM * k as f64)
        .take_while(|&x| x < hi)
        .collect();
    search(coarse, 30.0, COARSE_MM, &mut best);
    let (_, l2c, l1c) = best.ok_or_else(|| {
        Error::Data("stagewise: the closed-valve samples do not span three stages".into())
    })?;
    let mut fine_best = None;
    for k in -5..=5 {
        let l2 = l2c + FINE_MM * k as f64;
        for j in -5..=5 {
            let l1 = l1c + FINE_MM * j as f64;
            if l1 > l2 {
                if let Some(c) = total(l2, l1) {
                    if fine_best.is_none_or(|b: (f64, f64, f64)| c < b.0) {
                        fine_best = Some((c, l2, l1));
                    }
                }
            }
        }
    }
    let (_, l2, l1) = fine_best.unwrap_or((0.0, l2c, l1c));
    Ok((l2, l1))
}

/// One linear least-squares fit of the seven closed coefficients (file units, d in mm):
/// `F = m1 d + b1` above l1, `m2 d + b2` between, `c1 d^2 + c2 d + c3` below l2.
fn fit_closed(closed: &[(f64, f64)], l2: f64, l1: f64) -> Result<linear::LinearFit> {
    let rows: Vec<Vec<f64>> = closed
        .iter()
        .map(|&(d, _)| {
            if d > l1 {
                vec![d, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
            } else if d > l2 {
                vec![0.0, 0.0, d, 1.0, 0.0, 0.0, 0.0]
            } else {
                vec![0.0, 0.0, 0.0, 0.0, d * d, d, 1.0]
            }
        })
        .collect();
    linear::lstsq(&rows, &closed.iter().map(|p| p.1).collect::<Vec<_>>())
}

/// Step 3: with the valve open (below each stroke's predicted knee d_C, by
/// [`MARGIN_MM`]), `F = F_closed(d_C) (c4 d^2 + c5 d + c6)` by linear least squares, and
/// the force while extending as its mean. Sets `model.open` and `model.f_ext`; returns
/// the open fit and the variance of the mean.
fn fit_open(prepared: &[Prepared], model: &mut Stagewise) -> Result<(linear::LinearFit, f64)> {
    let (mut orows, mut ob, mut ext) = (Vec::new(), Vec::new(), Vec::new());
    for p in prepared {
        for s in &p.strokes {
            let ps = strokes::start_pressure(&p.p_tank, s);
            let Some(dc) = model.knee(ps) else { continue };
            let fdc = model.f_closed(dc);
            for i in s.start..s.turn {
                if p.motion.dir[i] == 1 && p.d[i] < dc - MARGIN_MM * MM {
                    let d = p.d[i] / MM;
                    orows.push(vec![fdc * d * d, fdc * d, fdc]);
                    ob.push(p.force[i]);
                }
            }
        }
        ext.extend(
            (0..p.t.len())
                .filter(|&i| p.motion.dir[i] == -1)
                .map(|i| p.force[i]),
        );
    }
    if orows.len() < 10 {
        return Err(Error::Data(format!("stagewise: only {} samples with the check valve open; the tank pressure must be reached within the strokes", orows.len())));
    }
    let fo = linear::lstsq(&orows, &ob)?;
    model.open = [fo.coef[0] / (MM * MM), fo.coef[1] / MM, fo.coef[2]];
    let n_ext = ext.len().max(1) as f64;
    model.f_ext = ext.iter().sum::<f64>() / n_ext;
    let var_ext =
        ext.iter().map(|f| (f - model.f_ext).powi(2)).sum::<f64>() / (n_ext - 1.0).max(1.0) / n_ext;
    Ok((fo, var_ext))
}

/// The parameters in file units (d in mm) with their covariance: the closed and the open
/// fits' blocks, the extension force's variance, and the breakpoints known to the grid's
/// resolution ([`FINE_MM`]).
fn parameter_table(
    fc: &linear::LinearFit,
    fo: &linear::LinearFit,
    (f_ext, var_ext): (f64, f64),
    (l1, l2): (f64, f64),
) -> (Vec<FittedParam>, Vec<Vec<f64>>) {
    let names = [
        ("m1", "N/mm"),
        ("b1", "N"),
        ("m2", "N/mm"),
        ("b2", "N"),
        ("c1", "N/mm^2"),
        ("c2", "N/mm"),
        ("c3", "N"),
        ("c4", "1/mm^2"),
        ("c5", "1/mm"),
        ("c6", ""),
        ("F_ext", "N"),
        ("l1", "mm"),
        ("l2", "mm"),
    ];
    let values: Vec<f64> = fc
        .coef
        .iter()
        .chain(&fo.coef)
        .copied()
        .chain([f_ext, l1, l2])
        .collect();
    let k = names.len();
    let mut cov = vec![vec![0.0; k]; k];
    for i in 0..7 {
        for j in 0..7 {
            cov[i][j] = fc.covariance[i][j];
        }
    }
    for i in 0..3 {
        for j in 0..3 {
            cov[7 + i][7 + j] = fo.covariance[i][j];
        }
    }
    cov[10][10] = var_ext;
    cov[11][11] = FINE_MM * FINE_MM;
    cov[12][12] = FINE_MM * FINE_MM;
    let parameters = names
        .iter()
        .zip(&values)
        .enumerate()
        .map(|(i, ((n, u), v))| FittedParam {
            name: (*n).into(),
            unit: (*u).into(),
            value: *v,
            stderr: cov[i][i].max(0.0).sqrt(),
        })
        .collect();
    (parameters, cov)
}

/// The fit's metrics with `k` parameters: chi^2 of the force over its noise floor, BIC,
/// RMSE and the summaries per regime and per file (PHYSICS.md section 7).
fn metrics(
    prepared: &[Prepared],
    preds: &[PumpPrediction],
    (sigma_f, sigma_p): (f64, f64),
    k: usize,
) -> Metrics {
    let (regimes, files, rmse_f, _) = summarise(prepared, preds);
    let n_samples: usize = prepared.iter().map(|p| p.t.len()).sum();
    let chi2: f64 = prepared
        .iter()
        .zip(preds)
        .map(|(p, pr)| {
            p.force
                .iter()
                .zip(&pr.force)
                .map(|(a, b)| ((a - b) / sigma_f).powi(2))
                .sum::<f64>()
        })
        .sum();
    Metrics {
        rmse: Channels {
            force_n: rmse_f,
            pressure_kpa: None,
        },
        noise_floor: Channels {
            force_n: sigma_f,
            pressure_kpa: Some(sigma_p / KPA),
        },
        bic: stats::bic(chi2, k, n_samples),
        chi2,
        n_samples,
        n_params: k,
        regimes,
        files,
        solver: format!(
            "linear least squares (faer QR); breakpoints by grid search to {FINE_MM} mm"
        ),
    }
}

/// Evaluate the stage-wise model over prepared logs. The predicted tank pressure is each
/// stroke's logged starting pressure, held (the model takes it as an input).
fn predictions(model: &Stagewise, prepared: &[Prepared]) -> Vec<PumpPrediction> {
    prepared
        .iter()
        .map(|p| {
            let n = p.t.len();
            let mut force = vec![0.0; n];
            let mut p_tank = vec![p.p_t0; n];
            let mut regime = vec![Regime::Extension; n];
            let mut knees = Vec::with_capacity(p.strokes.len());
            for (k, s) in p.strokes.iter().enumerate() {
                let ps = strokes::start_pressure(&p.p_tank, s);
                let dc = model.knee(ps);
                knees.push(dc);
                let end = p.strokes.get(k + 1).map(|x| x.start).unwrap_or(n);
                p_tank[s.start..end].fill(ps);
                let mut compressing = false;
                for i in s.start..end {
                    let dir = p.motion.dir[i];
                    if dir != 0 {
                        compressing = dir == 1;
                    }
                    let d = p.d[i];
                    if compressing {
                        force[i] = model.compression(d, dc);
                        regime[i] = match dc {
                            Some(x) if d < x => Regime::ValveOpen,
                            _ => Regime::of_closed(d, &model.geometry),
                        };
                    } else {
                        force[i] = if dir == -1 { model.f_ext } else { 0.0 };
                        regime[i] = Regime::Extension;
                    }
                }
            }
            let strokes = stroke_infos(p, &force, &knees, |d| model.geometry.area(d));
            // no chamber in the paper's fit: its compression force over the area
            let g = model.geometry;
            let physical = super::physical(
                p,
                |i| match regime[i] {
                    Regime::Extension => 0.0,
                    _ => force[i] / g.area(p.d[i]),
                },
                |i| p_tank[i],
                |d| g.area(d),
            );
            PumpPrediction {
                physical,
                path: p.path.clone(),
                force,
                p_tank,
                regime,
                strokes,
            }
        })
        .collect()
}

/// Evaluate a stagewise model file over prepared logs.
pub fn predict(
    model: &ModelFile,
    prepared: &[Prepared],
    _rig: &Rig,
) -> Result<Vec<PumpPrediction>> {
    let s = crate::model::pump::evaluate::stagewise_params(model)?;
    Ok(predictions(&s, prepared))
}
