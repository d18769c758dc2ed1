//! Errors in variables: the measured pump length `d` is noisy too (0.002 mm in the
//! simulator), and the fit takes it as the model's input. Near `d_min` the chamber is
//! small, so the noise in `d` moves the chamber volume by about 5e-4 and the predicted
//! force about as much as the load cell's own noise, just where the data say most about
//! `n` and `V_c`. Two parts, each by the physics:
//! - the state a dwell leaves: the model holds a dwell's length at its fitted level
//!   ([`crate::model::pump::boyle::RestLevel`]), so one sample's noise no longer sets
//!   the gas invariant of the whole re-expansion after it (the larger part);
//! - each sample's own `d`: effective-variance weighting (Orear 1982; the linearisation
//!   orthogonal distance regression makes). Each reading's residual is divided by
//!
//!   `s_i = sqrt(sigma_y^2 + (dy_i/dd)^2 sigma_d^2)`,
//!
//!   with `y` the force or the tank pressure, `sigma_y` its channel's noise floor,
//!   `dy_i/dd` the model's response to sample `i`'s length at the current parameters
//!   ([`crate::model::pump::BoyleParams::readings_dd`]; the sensor offsets shift the
//!   readings, not their response) and `sigma_d` the extension channel's noise floor,
//!   estimated from the data like the others (PHYSICS.md section 7).
//!
//! The force and pressure floors come from each channel's own second differences, which
//! the noise in `d` does not reach, so nothing is counted twice. The weights are held
//! fixed within a solve, so chi^2 stays a sum of squares in noise floors and the
//! profile's threshold `3.84 s^2` keeps its meaning; the fit refreshes them from its
//! optimum and solves again (iteratively reweighted). What is left is the error of a
//! dwell's fitted level, shared by the samples of one re-expansion (about
//! `1.25 sigma_d / sqrt(n)` for `n` dwell samples), which diagonal weights cannot carry.

use super::{BoyleLayout, BoyleProblem, Prepared};
use crate::fit::FitOptions;
use crate::fit::{self, SolveOptions};
use crate::model::pump::boyle::RestLevel;
use crate::stats;
use crate::Result;

/// Every reading's inverse noise floor, per log: the forces first, then the tank
/// pressures (the order of the residuals).
pub(super) type InvSigma = Vec<Vec<f64>>;

/// The same floor for every reading of a channel: force `sigma_f` (N), tank pressure
/// `sigma_p` (Pa).
pub(super) fn uniform(logs: &[Prepared], sigma_f: f64, sigma_p: f64) -> InvSigma {
    logs.iter()
        .map(|p| {
            let n = p.t.len();
            let mut w = vec![1.0 / sigma_f; 2 * n];
            w[n..].fill(1.0 / sigma_p);
            unweigh_missing(p, &mut w);
            w
        })
        .collect()
}

/// Weight 0 for every tank-pressure reading the log does not have (NaN: a dropout on a
/// row whose force is kept), so it adds nothing to chi^2 or the normal equations.
fn unweigh_missing(p: &Prepared, w: &mut [f64]) {
    let n = p.t.len();
    for (i, pt) in p.p_tank.iter().enumerate() {
        if pt.is_nan() {
            w[n + i] = 0.0;
        }
    }
}

/// A reading's weighed residual `(model - measured) w`: 0 where the weight is 0 (the
/// reading is missing and NaN, [`unweigh_missing`]).
pub(super) fn weighed(model: f64, measured: f64, w: f64) -> f64 {
    if w == 0.0 {
        0.0
    } else {
        (model - measured) * w
    }
}

/// The extension channel's noise floor over the logs (m), from the data alone: the
/// pooled robust spread of the second differences of `d` ([`stats::pooled_noise_floor`];
/// a constant-speed stroke has none, the few samples at a reversal are outliers to it).
/// 0 where it cannot be told (a quantised channel that never changes by a step).
pub(super) fn extension_noise_floor(logs: &[Prepared]) -> f64 {
    let s = stats::pooled_floors(logs.iter().map(|p| (p.floors.d, p.d.len())));
    if s.is_finite() {
        s
    } else {
        0.0
    }
}

/// The effective-variance weights at solver vector `x` (module docs), or None where
/// `x` is outside the model's domain.
pub(super) fn effective(
    logs: &[Prepared],
    layout: &BoyleLayout,
    x: &[f64],
    floors: (f64, f64, f64),
) -> Option<InvSigma> {
    let params = layout.params(x)?;
    let (sigma_f, sigma_p, sigma_d) = floors;
    let p_t0 = |j: usize| x[layout.n_model() + j] * crate::units::KPA;
    // one log per thread, into buffers allocated here: with glibc's arena per thread, a
    // thread's allocations cannot reuse memory freed on this one (on threads that
    // allocated them, the memory set's peak RSS rose from 155 to 167 MB; the CLI keeps
    // one arena besides, src/main.rs)
    let mut out: InvSigma = logs.iter().map(|p| vec![0.0; 2 * p.t.len()]).collect();
    let parts: Vec<std::sync::Mutex<&mut Vec<f64>>> =
        out.iter_mut().map(std::sync::Mutex::new).collect();
    super::per_log(logs.len(), |j| {
        let p = &logs[j];
        let n = p.t.len();
        let mut w = parts[j].lock().expect("one thread per log");
        let g = params.geometry;
        let mut rest = RestLevel::default();
        params.run_from(
            &p.t,
            &p.d,
            &p.motion,
            p_t0(j),
            p.chamber,
            |i, f, _, open, _, _| {
                let dir = p.motion.dir.get(i).copied().unwrap_or(0);
                let speed = p.motion.speed.get(i).copied().unwrap_or(0.0);
                let gauge = (f - params.f_c * f64::from(dir) - params.c_v * speed) / g.area(p.d[i]);
                let (df, dpt) = match rest.at(&p.motion, i) {
                    Some(_) => (0.0, 0.0),
                    None => params.readings_dd(p.d[i], gauge, dir, open),
                };
                w[i] = 1.0 / sigma_f.hypot(df * sigma_d);
                w[n + i] = 1.0 / sigma_p.hypot(dpt * sigma_d);
            },
        );
        unweigh_missing(p, &mut w);
    });
    drop(parts);
    Some(out)
}

/// The largest relative change between two sets of weights.
pub(super) fn change(a: &InvSigma, b: &InvSigma) -> f64 {
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(x, y)| ((x - y) / x.abs().max(1e-300)).abs())
        .fold(0.0, f64::max)
}

/// At most this many solves after the first, each with the weights of the last optimum.
const REWEIGHTS: usize = 2;

/// Solve with every reading over its channel's noise floor, then refresh the
/// effective-variance weights (module docs; `floors` = force N, pressure Pa, extension m)
/// from the optimum and solve again from it, until the weights move by less than 1 %
/// (where the noise in `d` is negligible, at once) or after [`REWEIGHTS`] more solves.
/// `problem` is left with the last weights (fixed, for the intervals); the fit counts
/// the evaluations of every solve.
pub(super) fn solve_reweighted(
    problem: &mut BoyleProblem<'_>,
    x0: Vec<f64>,
    floors: (f64, f64, f64),
    opts: &FitOptions,
) -> Result<fit::FitResult> {
    let solve_opts = SolveOptions {
        tol: 1e-8,
        patience: 100,
        fd_step: 1e-6,
        loss: opts.loss,
        solver: opts.solver,
        polish: false,
        offset_tol: 0.0,
    };
    let (prepared, layout) = (problem.logs, problem.layout.clone());
    problem.inv_sigma = uniform(prepared, floors.0, floors.1);
    let mut res = fit::solve(&*problem, &x0, &solve_opts)?;
    let mut evaluations = res.evaluations;
    for _ in 0..REWEIGHTS {
        let Some(w) = effective(prepared, &layout, &res.params, floors) else {
            break;
        };
        if change(&problem.inv_sigma, &w) < 0.01 {
            break;
        }
        problem.inv_sigma = w;
        // the last solve's residuals go before the next solve makes its own
        res.residuals = Vec::new();
        res = fit::solve(&*problem, &res.params, &solve_opts)?;
        evaluations += res.evaluations;
    }
    res.evaluations = evaluations;
    Ok(res)
}
