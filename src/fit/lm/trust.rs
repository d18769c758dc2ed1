//! The restart's descent: MINPACK's `lmder` (Moré 1978; Moré, Garbow and Hillstrom,
//! *User guide for MINPACK-1*, ANL-80-74, 1980) on the streamed normal equations.
//!
//! Each step solves `(A + par D) p = -g` (`D = diag(max over iterations of A_jj)`,
//! `mode = 1`) with the Levenberg-Marquardt parameter `par` chosen so that the step
//! meets the trust region, `| |D^1/2 p| - Delta | <= 0.1 Delta`, or is the Gauss-Newton
//! step where that lies inside ([`lmpar`]). The radius starts at
//! [`super::RESTART_RADIUS`] `|D^1/2 x0|` and is capped by the first step's length; with
//! the ratio `rho = actred / prered` of the actual reduction
//! `actred = 1 - c(x + p) / c` to the predicted one
//! `prered = (p^T A p + 2 par |D^1/2 p|^2) / c`:
//! - `rho <= 1/4`: `Delta <- t min(Delta, 10 |D^1/2 p|)`, `par <- par / t`, with
//!   `t = 1/2`, or where the cost rose `t = (dirder / 2) / (dirder + actred / 2)`,
//!   `dirder = -(p^T A p + par |D^1/2 p|^2) / c`, and at least 1/10;
//! - `rho >= 3/4` (or `par = 0`): `Delta <- 2 |D^1/2 p|`, `par <- par / 2`;
//! - the step is taken when `rho >= 1e-4`.
//!
//! It stops on `lmder`'s ftol (`|actred| <= ftol`, `prered <= ftol`, `rho <= 2`), its xtol
//! on the radius (`Delta <= xtol |D^1/2 x|`), or after `patience (k + 1)` evaluations.
//! Unlike the free steps' damping (Nielsen's rule), the parameter follows the region
//! both ways, so a step grows again as fast as the model allows: MGH10
//! (`b1 exp(b2 / (x + b3))`) from NIST's first start climbs out of the valley where
//! `b1 -> 0` and `b2, b3 -> inf` instead of sliding down it.

use super::{cost, finite, norm_scaled, Descent, State, Stop};
use crate::fit::nonlinear::{Problem, SolveOptions};
use crate::fit::normal::NormalEquations;
use crate::progress::FitMeter;

/// The Levenberg-Marquardt parameter for the trust region `delta` (MINPACK's `lmpar` on
/// the normal equations): with `phi(par) = |D^1/2 p(par)| - delta`, `par = 0` where the
/// Gauss-Newton step lies within `1.1 delta`, else Newton's iteration on `phi` from
/// `par0` in the bracket `[parl, paru]`,
/// `par <- max(parl, par + phi / (delta w^T (A + par D)^-1 w))`, `w = D p / |D^1/2 p|`,
/// until `|phi| <= 0.1 delta` (at most 10 solves). Returns `par` and its step.
fn lmpar(ne: &NormalEquations, d2: &[f64], delta: f64, par0: f64) -> (f64, Vec<f64>) {
    let dwarf = f64::MIN_POSITIVE;
    let slope = |p: &[f64], dxnorm: f64, par: f64| {
        let w: Vec<f64> = p.iter().zip(d2).map(|(p, d)| d * p / dxnorm).collect();
        let y = ne.damped_solve(par, d2, &w);
        w.iter().zip(&y).map(|(a, b)| a * b).sum::<f64>()
    };
    let gauss_newton = ne.damped_step(0.0, d2);
    let mut dxnorm = norm_scaled(&gauss_newton, d2);
    let mut fp = dxnorm - delta;
    if fp <= 0.1 * delta {
        return (0.0, gauss_newton);
    }
    // the lower bound: Newton's step on phi from 0 (phi is convex and falling)
    let s0 = slope(&gauss_newton, dxnorm, 0.0);
    let mut parl = if s0 > 0.0 && s0.is_finite() {
        fp / (delta * s0)
    } else {
        0.0
    };
    let gnorm = ne
        .jtr
        .iter()
        .zip(d2)
        .map(|(g, d)| g * g / d)
        .sum::<f64>()
        .sqrt();
    let mut paru = gnorm / delta;
    if paru == 0.0 {
        paru = dwarf / delta.min(0.1);
    }
    let mut par = par0.max(parl).min(paru);
    if par == 0.0 {
        par = gnorm / dxnorm;
    }
    let mut step = gauss_newton;
    for iter in 0..10 {
        if par == 0.0 {
            par = dwarf.max(1e-3 * paru);
        }
        step = ne.damped_step(par, d2);
        dxnorm = norm_scaled(&step, d2);
        let previous = fp;
        fp = dxnorm - delta;
        if fp.abs() <= 0.1 * delta || (parl == 0.0 && fp <= previous && previous < 0.0) || iter == 9
        {
            break;
        }
        let parc = fp / (delta * slope(&step, dxnorm, par));
        if fp > 0.0 {
            parl = parl.max(par);
        } else if fp < 0.0 {
            paru = paru.min(par);
        }
        par = parl.max(par + parc);
        if !par.is_finite() {
            break;
        }
    }
    (par, step)
}

/// The descent from `s` (its equations at `x0`, cost `c0`, `m` residuals, `buf` those at
/// `x0`) in MINPACK's trust region, as the module says.
pub(super) fn descend<P: Problem + ?Sized>(
    problem: &P,
    opts: &SolveOptions,
    mut s: State,
    c0: f64,
    m: usize,
    mut buf: Vec<f64>,
    meter: &Option<FitMeter>,
) -> Descent {
    let k = s.x.len();
    let fused = problem.fuses_residuals();
    let max_fev = opts.patience * (k + 1);
    let (ftol, xtol) = (opts.tol, opts.tol);
    let (mut fev, mut evaluations) = (1, 0);
    let mut xnorm = norm_scaled(&s.x, &s.d2);
    let mut delta = super::RESTART_RADIUS * if xnorm > 0.0 { xnorm } else { 1.0 };
    s.mu = 0.0;
    let mut c = c0;
    let (mut first, mut buf_at_x, mut fuse_next) = (true, true, fused);
    let stop = 'outer: loop {
        if c == 0.0 {
            break Stop::Converged {
                ftol: true,
                xtol: false,
            };
        }
        if (0..k).all(|a| s.ne.jtr[a] == 0.0 || s.ne.at(a, a) <= 0.0) {
            break Stop::Orthogonal;
        }
        loop {
            let (par, p) = lmpar(&s.ne, &s.d2, delta, s.mu);
            s.mu = par;
            let trial: Vec<f64> = s.x.iter().zip(&p).map(|(a, b)| a + b).collect();
            let pnorm = norm_scaled(&p, &s.d2);
            if first {
                delta = delta.min(pnorm);
            }
            let (c_new, trial_ne) = if fuse_next {
                let ne = problem.residuals_and_normal_equations(&trial, opts.fd_step, &mut buf);
                let defined = buf.len() == m && buf.iter().all(|v| v.is_finite());
                match ne {
                    Some(ne) if defined => {
                        evaluations += ne.evaluations;
                        (buf.iter().map(|v| v * v).sum(), Some(ne))
                    }
                    _ => (f64::INFINITY, None),
                }
            } else {
                let c = cost(problem, &trial, m, &mut buf).unwrap_or(f64::INFINITY);
                (c, None)
            };
            buf_at_x = false;
            fuse_next = false;
            fev += 1;
            evaluations += 1;
            if let Some(mt) = meter {
                mt.tick(evaluations, c_new.min(c));
            }
            // MINPACK's reductions, relative to c; no reduction where |r| grew tenfold
            let actred = if c_new < 100.0 * c {
                1.0 - c_new / c
            } else {
                -1.0
            };
            let jp2: f64 = (0..k)
                .map(|a| p[a] * (0..k).map(|b| s.ne.at(a, b) * p[b]).sum::<f64>())
                .sum::<f64>()
                .max(0.0)
                / c;
            let damp2 = par * pnorm * pnorm / c;
            let prered = jp2 + 2.0 * damp2;
            let dirder = -(jp2 + damp2);
            let rho = if prered != 0.0 && (actred / prered).is_finite() {
                actred / prered
            } else {
                0.0
            };
            if rho <= 0.25 {
                let mut t = if actred >= 0.0 {
                    0.5
                } else {
                    0.5 * dirder / (dirder + 0.5 * actred)
                };
                if c_new >= 100.0 * c || t.is_nan() || t < 0.1 {
                    t = 0.1;
                }
                delta = t * delta.min(pnorm / 0.1);
                s.mu = par / t;
            } else if par == 0.0 || rho >= 0.75 {
                delta = pnorm / 0.5;
                s.mu = 0.5 * par;
            }
            let taken = rho >= 1e-4 && c_new.is_finite();
            if taken {
                let ne = trial_ne.or_else(|| {
                    let ne = problem.normal_equations(&trial, opts.fd_step);
                    evaluations += ne.as_ref().map_or(0, |ne| ne.evaluations);
                    ne
                });
                let Some(ne) = ne.filter(finite) else {
                    break 'outer Stop::Stalled;
                };
                if let Some(mt) = meter {
                    mt.iteration();
                }
                s.x = trial;
                s.ne = ne;
                c = c_new;
                buf_at_x = true;
                fuse_next = fused;
                first = false;
                xnorm = norm_scaled(&s.x, &s.d2);
                s.rescale();
            }
            let ftol_met = actred.abs() <= ftol && prered <= ftol && 0.5 * rho <= 1.0;
            let xtol_met = delta <= xtol * xnorm;
            if ftol_met || xtol_met {
                break 'outer Stop::Converged {
                    ftol: ftol_met,
                    xtol: xtol_met,
                };
            }
            if fev >= max_fev {
                break 'outer Stop::LostPatience;
            }
            if delta.is_nan() || delta <= 0.0 || !s.mu.is_finite() {
                break 'outer Stop::Stalled;
            }
            if taken {
                continue 'outer;
            }
        }
    };
    if !buf_at_x {
        buf.clear();
    }
    Descent {
        s,
        stop,
        c,
        evaluations,
        r: buf,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Normal equations of a 4 x 3 Jacobian with columns of very different scales, as
    /// MGH10's are.
    fn equations() -> NormalEquations {
        let j = nalgebra::DMatrix::from_row_slice(
            4,
            3,
            &[
                1.0, 200.0, -0.01, 2.0, 150.0, -0.03, 0.5, 400.0, 0.02, 1.5, 90.0, -0.05,
            ],
        );
        NormalEquations::from_jacobian(&[0.3, -1.2, 0.8, 0.1], &j)
    }

    /// Inside the region the step is Gauss-Newton's (`par = 0`); a region a third of its
    /// length gets a step on the boundary within MINPACK's 10 %, which solves the damped
    /// system `(A + par D) p = -g` with that `par`.
    #[test]
    fn the_parameter_puts_the_step_on_the_trust_region() {
        let ne = equations();
        let d2: Vec<f64> = (0..3).map(|a| ne.at(a, a)).collect();
        let gn = ne.damped_step(0.0, &d2);
        let len = norm_scaled(&gn, &d2);
        let (par, p) = lmpar(&ne, &d2, 2.0 * len, 0.0);
        assert_eq!((par, &p), (0.0, &gn));
        for (delta, par0) in [(len / 3.0, 0.0), (len / 30.0, 0.0), (len / 3.0, 1e3)] {
            let (par, p) = lmpar(&ne, &d2, delta, par0);
            assert!(par > 0.0, "{par}");
            let dp = norm_scaled(&p, &d2);
            assert!((dp - delta).abs() <= 0.1 * delta, "|D p| {dp} for {delta}");
            for a in 0..3 {
                let lhs: f64 = (0..3).map(|b| ne.at(a, b) * p[b]).sum::<f64>() + par * d2[a] * p[a];
                let scale = ne.jtr[a].abs().max(ne.at(a, a) * p[a].abs());
                assert!((lhs + ne.jtr[a]).abs() <= 1e-9 * scale, "row {a}");
            }
        }
    }
}
