//! Levenberg-Marquardt on streamed normal equations: `min c(x) = r(x)^T r(x)`.
//!
//! Each iteration asks the problem for `A = J^T J`, `g = J^T r` and `c` at `x`
//! ([`Problem::normal_equations`], one pass over the data, never an m x k matrix) and
//! solves the damped k x k system
//!
//! `(A + mu D) delta = -g`,  `D = diag(max over iterations of A_jj)`
//!
//! (MINPACK's scaling; a parameter with no sensitivity yet gets `D_jj = 1`). The step is
//! taken when the gain ratio `rho = (c - c(x + delta)) / (delta^T (mu D delta - g))`
//! (actual over predicted reduction) is positive; then Nielsen's rule
//! `mu <- mu max(1/3, 1 - (2 rho - 1)^3)`, `nu <- 2`, else `mu <- mu nu`, `nu <- 2 nu`
//! (Nielsen 1999; Madsen, Nielsen and Tingleff, *Methods for non-linear least squares
//! problems*, 2004, section 3.2). Bounds stay with the problems, which map an unbounded
//! `x` into their domain (`|x|`, `sin`); a step outside the domain is rejected.
//!
//! A problem that yields its residuals and its equations in one pass
//! ([`Problem::fuses_residuals`]) has each trial after a step taken evaluated so: the
//! cost is the same sum of the same residuals, and a step taken (most are) needs no
//! second pass. After a step rejected the trial is the residuals alone.
//!
//! Stopping rules are MINPACK's (`lmder`):
//! - ftol: `|actred| <= ftol`, `prered <= ftol` and `rho <= 2`, reductions relative to `c`;
//! - xtol: `|D^1/2 delta| <= xtol |D^1/2 x|`;
//! - gtol: `max_j |g_j| / sqrt(A_jj c) <= gtol` (0 here, as `levenberg-marquardt`'s
//!   `with_tol`: only an exactly orthogonal residual stops it);
//! - at most `patience (k + 1)` residual evaluations;
//! - where [`SolveOptions::offset_tol`] asks, Bates and Watts' relative offset
//!   `sqrt((g^T A^-1 g / k) / (c / (m - k)))` at most that, checked at each new point.
//!
//! Where that loop loses patience, or ends with a parameter whose sensitivity has
//! collapsed (`A_jj <= eps^2 max_iterations A_jj`: the residuals no longer depend on it,
//! as after a run to an asymptote such as `exp(-b x)` with `b -> inf`), it starts again
//! from `x0` as MINPACK's `lmder` does, in a trust region on `|D^1/2 delta|` whose
//! radius follows the gain ratio and whose `mu` is solved to meet it ([`trust`]), and
//! keeps the lower of the two optima. A loop that converges with every sensitivity
//! alive, as every fit of the catalogue does, is never restarted.
//!
//! With [`SolveOptions::polish`] a converged optimum is then polished by Gauss-Newton
//! steps to rounding ([`polish`]): the ftol rule stops where the cost is within `tol` of
//! its minimum, which leaves a parameter `~ sqrt(tol (m - k))` standard errors away (more
//! than the statistics need, fewer digits than a reference suite asks).

use super::nonlinear::{Problem, SolveOptions};
use super::normal::NormalEquations;
use super::FitResult;
use crate::progress::FitMeter;
use crate::{Error, Result};

mod trust;

/// Why the loop stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Stop {
    Converged {
        ftol: bool,
        xtol: bool,
    },
    /// the relative offset (first) met its tolerance (second)
    Offset(f64, f64),
    Orthogonal,
    LostPatience,
    Stalled,
}

/// The loop's state at the current `x`.
struct State {
    x: Vec<f64>,
    ne: NormalEquations,
    /// MINPACK's scaling, `D_jj`
    d2: Vec<f64>,
    mu: f64,
    nu: f64,
    /// the largest `A_jj` met so far (0 while the residuals ignore parameter j)
    peak: Vec<f64>,
}

impl State {
    /// The state at the start `x0` with its equations `ne`: `mu = tau max_j A_jj / D_jj`.
    fn start(x0: &[f64], ne: NormalEquations, tau: f64) -> State {
        let k = x0.len();
        let d2: Vec<f64> = (0..k)
            .map(|a| if ne.at(a, a) > 0.0 { ne.at(a, a) } else { 1.0 })
            .collect();
        let mu = tau
            * (0..k)
                .map(|a| ne.at(a, a) / d2[a])
                .fold(0.0, f64::max)
                .max(1e-300);
        State {
            x: x0.to_vec(),
            peak: (0..k).map(|a| ne.at(a, a).max(0.0)).collect(),
            ne,
            d2,
            mu,
            nu: 2.0,
        }
    }

    fn rescale(&mut self) {
        for (a, d) in self.d2.iter_mut().enumerate() {
            let v = self.ne.at(a, a);
            *d = d.max(v);
            self.peak[a] = self.peak[a].max(v);
        }
    }

    /// Whether a parameter the residuals once depended on no longer moves them:
    /// `A_jj <= eps^2 max A_jj` (its Jacobian column below rounding of its largest).
    fn collapsed(&self) -> bool {
        (0..self.x.len())
            .any(|a| self.peak[a] > 0.0 && self.ne.at(a, a) <= f64::EPSILON.powi(2) * self.peak[a])
    }
}

/// The trust region of a restart, at first this fraction of `|D^1/2 x0|` (MINPACK's
/// `factor`, at 1 rather than its 100: the restart is there because the free steps ran
/// away; `lmder` caps it by the first step's length either way).
pub const RESTART_RADIUS: f64 = 1.0;

/// What one descent from `x0` ended with.
struct Descent {
    s: State,
    stop: Stop,
    /// the cost at `s.x`
    c: f64,
    evaluations: usize,
    /// the residuals at `s.x` where the last trial was taken, else empty
    r: Vec<f64>,
}

/// The cost `r^T r` at `x`, None outside the model's domain or off the residual count.
fn cost<P: Problem + ?Sized>(p: &P, x: &[f64], m: usize, buf: &mut Vec<f64>) -> Option<f64> {
    (p.residuals(x, buf) && buf.len() == m && buf.iter().all(|v| v.is_finite()))
        .then(|| buf.iter().map(|v| v * v).sum())
}

fn finite(ne: &NormalEquations) -> bool {
    ne.rtr.is_finite() && ne.jtj.iter().chain(&ne.jtr).all(|v| v.is_finite())
}

/// Minimise `sum r_i(x)^2` from `x0` by Levenberg-Marquardt on the normal equations.
/// Fails with [`Error::NoConvergence`] when the model is undefined at the start or the
/// optimum, or the normal equations cannot be built.
pub fn solve_lm<P: Problem + ?Sized>(
    problem: &P,
    x0: &[f64],
    opts: &SolveOptions,
) -> Result<FitResult> {
    let k = problem.n_params();
    let mut buf = Vec::new();
    let fused = problem.fuses_residuals();
    let mut start_ne = None;
    let (m, c0) = if fused {
        super::nonlinear::check_start_by(k, x0, &mut buf, |r| {
            start_ne = problem.residuals_and_normal_equations(x0, opts.fd_step, r);
            start_ne.is_some()
        })?
    } else {
        super::nonlinear::check_start(problem, x0, &mut buf)?
    };
    let meter = FitMeter::start(k, m, c0);
    let ne = start_ne
        .or_else(|| problem.normal_equations(x0, opts.fd_step))
        .filter(finite)
        .ok_or_else(|| Error::NoConvergence("no Jacobian at the starting point".into()))?;
    let start_evaluations = ne.evaluations;
    let (r0, ne0) = (buf.clone(), ne.clone());
    let start = State::start(x0, ne, 1e-3);
    let mut d = descend(problem, opts, start, c0, m, start_evaluations, buf, &meter);
    let mut restarted = false;
    if d.stop == Stop::LostPatience || d.s.collapsed() {
        let start = State::start(x0, ne0, 1e-3);
        let again = trust::descend(problem, opts, start, c0, m, r0, &meter);
        let evaluations = d.evaluations + again.evaluations;
        if again.c < d.c {
            d = again;
            restarted = true;
        }
        d.evaluations = evaluations;
    }
    if opts.polish && matches!(d.stop, Stop::Converged { .. }) {
        polish(problem, &mut d, m, opts.fd_step, fused);
    }
    finish(problem, d, c0, meter, restarted)
}

/// The loop of Levenberg-Marquardt steps from `s` (cost `c0`, `m` residuals, `buf` those
/// at `s.x`, `evaluations` spent so far) until a stopping rule holds.
#[allow(clippy::too_many_arguments)]
fn descend<P: Problem + ?Sized>(
    problem: &P,
    opts: &SolveOptions,
    mut s: State,
    c0: f64,
    m: usize,
    mut evaluations: usize,
    mut buf: Vec<f64>,
    meter: &Option<FitMeter>,
) -> Descent {
    let k = s.x.len();
    let fused = problem.fuses_residuals();
    let max_fev = opts.patience * (k + 1);
    let (ftol, xtol, gtol) = (opts.tol, opts.tol, 0.0);
    let mut fev = 1;
    // the cost as the residuals give it (the normal equations' r^T r agrees to rounding)
    let mut c = c0;
    // whether `buf` holds the residuals at `s.x` (the last trial was taken), so the
    // result need not evaluate them again
    let mut buf_at_x = true;
    // whether the next trial is evaluated with its equations in one pass: after a step
    // taken, as most are (the equations are then ready); after one rejected, the
    // residuals alone, since the damping grows until a step is taken
    let mut fuse_next = fused;
    // whether `s.ne` was built at a point the offset rule has not yet looked at
    let mut fresh = true;
    let stop = loop {
        if c == 0.0 {
            break Stop::Converged {
                ftol: true,
                xtol: false,
            };
        }
        let gnorm = (0..k)
            .filter(|&a| s.ne.at(a, a) > 0.0)
            .map(|a| s.ne.jtr[a].abs() / (s.ne.at(a, a) * c).sqrt())
            .fold(0.0, f64::max);
        if gnorm <= gtol {
            break Stop::Orthogonal;
        }
        if fev >= max_fev {
            break Stop::LostPatience;
        }
        if fresh && opts.offset_tol > 0.0 {
            if let Some(o) = s.ne.relative_offset().filter(|o| *o <= opts.offset_tol) {
                break Stop::Offset(o, opts.offset_tol);
            }
        }
        fresh = false;
        let delta = s.ne.damped_step(s.mu, &s.d2);
        let trial: Vec<f64> = s.x.iter().zip(&delta).map(|(a, b)| a + b).collect();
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
        fev += 1;
        evaluations += 1;
        if let Some(mt) = meter {
            mt.tick(evaluations, c_new.min(c));
        }
        let pred: f64 = (0..k)
            .map(|a| delta[a] * (s.mu * s.d2[a] * delta[a] - s.ne.jtr[a]))
            .sum();
        let rho = (c - c_new) / pred;
        let (actred, prered) = ((c - c_new) / c, pred / c);
        let ftol_met = actred.abs() <= ftol && prered <= ftol && rho <= 2.0;
        let dnorm = norm_scaled(&delta, &s.d2);
        let xtol_met = dnorm <= xtol * norm_scaled(&s.x, &s.d2);
        fuse_next = false;
        if rho > 0.0 && c_new.is_finite() {
            let ne = trial_ne.or_else(|| {
                let ne = problem.normal_equations(&trial, opts.fd_step);
                evaluations += ne.as_ref().map_or(0, |ne| ne.evaluations);
                ne
            });
            let Some(ne) = ne.filter(finite) else {
                break Stop::Stalled;
            };
            fuse_next = fused;
            if let Some(mt) = meter {
                mt.iteration();
            }
            s.x = trial;
            s.ne = ne;
            fresh = true;
            c = c_new;
            buf_at_x = true;
            s.rescale();
            s.mu *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
            s.nu = 2.0;
        } else {
            s.mu *= s.nu;
            s.nu *= 2.0;
        }
        if ftol_met || xtol_met {
            break Stop::Converged {
                ftol: ftol_met,
                xtol: xtol_met,
            };
        }
        if !s.mu.is_finite() || s.mu > 1e300 {
            break Stop::Stalled;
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

/// At most this many Gauss-Newton steps polish a converged optimum ([`polish`]).
const POLISH_STEPS: usize = 8;

/// Polish the optimum of a descent that converged: Gauss-Newton steps (`mu = 0`), each
/// taken only where it lowers the cost, until one does not, the cost falls by less than
/// `4 eps` relative, or [`POLISH_STEPS`].
fn polish<P: Problem + ?Sized>(problem: &P, d: &mut Descent, m: usize, fd_step: f64, fused: bool) {
    let mut buf = std::mem::take(&mut d.r);
    let mut at_x = !buf.is_empty();
    for _ in 0..POLISH_STEPS {
        if d.c == 0.0 {
            break;
        }
        let delta = d.s.ne.damped_step(0.0, &d.s.d2);
        let trial: Vec<f64> = d.s.x.iter().zip(&delta).map(|(a, b)| a + b).collect();
        let (c_new, ne) = if fused {
            let ne = problem.residuals_and_normal_equations(&trial, fd_step, &mut buf);
            let defined = buf.len() == m && buf.iter().all(|v| v.is_finite());
            d.evaluations += ne.as_ref().map_or(1, |ne| ne.evaluations);
            match ne {
                Some(ne) if defined => (buf.iter().map(|v| v * v).sum(), Some(ne)),
                _ => (f64::INFINITY, None),
            }
        } else {
            d.evaluations += 1;
            (
                cost(problem, &trial, m, &mut buf).unwrap_or(f64::INFINITY),
                None,
            )
        };
        at_x = false;
        if c_new >= d.c || !c_new.is_finite() {
            break;
        }
        let ne = ne.or_else(|| {
            let ne = problem.normal_equations(&trial, fd_step);
            d.evaluations += ne.as_ref().map_or(0, |ne| ne.evaluations);
            ne
        });
        let Some(ne) = ne.filter(finite) else {
            break;
        };
        let gain = (d.c - c_new) / d.c;
        d.s.x = trial;
        d.s.ne = ne;
        d.c = c_new;
        at_x = true;
        if gain <= 4.0 * f64::EPSILON {
            break;
        }
    }
    if !at_x {
        buf.clear();
    }
    d.r = buf;
}

/// `|D^1/2 v|`.
fn norm_scaled(v: &[f64], d2: &[f64]) -> f64 {
    v.iter().zip(d2).map(|(a, d)| a * a * d).sum::<f64>().sqrt()
}

/// The result at the descent's last point: residuals (those it kept, from its last
/// trial taken; else evaluated again), and the covariance from its `J^T J`.
fn finish<P: Problem + ?Sized>(
    problem: &P,
    d: Descent,
    c0: f64,
    meter: Option<FitMeter>,
    restarted: bool,
) -> Result<FitResult> {
    let Descent {
        s,
        stop,
        evaluations,
        mut r,
        ..
    } = d;
    let k = s.x.len();
    let have = !r.is_empty() || problem.residuals(&s.x, &mut r);
    if !have || r.iter().any(|v| !v.is_finite()) {
        return Err(Error::NoConvergence(format!(
            "the solver ended where the model is undefined ({stop:?})"
        )));
    }
    let chi2: f64 = r.iter().map(|v| v * v).sum();
    if stop == Stop::Stalled && chi2 > c0 {
        return Err(Error::NoConvergence(format!("{stop:?}")));
    }
    let covariance = s.ne.covariance(chi2);
    let stderr = (0..k).map(|i| covariance[i][i].max(0.0).sqrt()).collect();
    if let Some(m) = &meter {
        m.finish(evaluations, chi2, true);
    }
    let again = if restarted {
        ", restarted in a trust region"
    } else {
        ""
    };
    Ok(FitResult {
        params: s.x,
        covariance,
        stderr,
        residuals: r,
        chi2,
        evaluations,
        termination: match stop {
            Stop::Offset(o, tol) => {
                format!("Converged {{ relative offset {o:.3e} <= {tol:.3e} }}{again}")
            }
            _ => format!("{stop:?}{again}"),
        },
        normal_equations: Some(s.ne),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock as residuals `(10 (x1 - x0^2), 1 - x0)` plus a flat third parameter the
    /// residuals ignore: the optimum (1, 1) and a third that never moves.
    struct Rosenbrock;
    impl Problem for Rosenbrock {
        fn n_params(&self) -> usize {
            3
        }
        fn residuals(&self, x: &[f64], out: &mut Vec<f64>) -> bool {
            out.clear();
            out.extend([10.0 * (x[1] - x[0] * x[0]), 1.0 - x[0], 0.0, 0.0]);
            true
        }
    }

    #[test]
    fn finds_the_rosenbrock_valley_floor_and_leaves_a_flat_parameter_alone() {
        let f = solve_lm(&Rosenbrock, &[-1.2, 1.0, 0.3], &SolveOptions::default()).unwrap();
        assert!(
            (f.params[0] - 1.0).abs() < 1e-8 && (f.params[1] - 1.0).abs() < 1e-8,
            "{f:?}"
        );
        assert_eq!(f.params[2], 0.3);
        assert!(f.covariance[2][2].is_infinite());
    }

    /// NIST StRD's BoxBOD, `y = b1 (1 - exp(-b2 x))` on its six points.
    struct BoxBod;
    impl Problem for BoxBod {
        fn n_params(&self) -> usize {
            2
        }
        fn residuals(&self, b: &[f64], out: &mut Vec<f64>) -> bool {
            let (x, y) = (
                [1., 2., 3., 5., 7., 10.],
                [109., 149., 149., 191., 213., 224.],
            );
            out.clear();
            out.extend(
                x.iter()
                    .zip(y)
                    .map(|(x, y)| y - b[0] * (1.0 - (-b[1] * x).exp())),
            );
            true
        }
    }

    /// From NIST's first start (1, 1) the free steps run to `b2 ~ 115`, where the model is
    /// the constant `b1` and no longer depends on `b2`; the restart in a trust region
    /// reaches NIST's certified optimum (213.80940889, 0.54723748542) to the tolerance's
    /// digits, and a start near it converges without one.
    #[test]
    fn a_descent_run_to_an_asymptote_is_restarted_in_a_trust_region() {
        let opts = SolveOptions::default();
        let f = solve_lm(&BoxBod, &[1.0, 1.0], &opts).unwrap();
        assert!(f.termination.contains("restarted"), "{}", f.termination);
        let certified = [213.80940889, 0.54723748542];
        for (b, c) in f.params.iter().zip(certified) {
            assert!(((b - c) / c).abs() < 1e-5, "{:?}", f.params);
        }
        let near = solve_lm(&BoxBod, &[200.0, 0.5], &opts).unwrap();
        assert!(
            !near.termination.contains("restarted"),
            "{}",
            near.termination
        );
    }

    /// `sqrt(x0)` to 0.01 beside `x1` to `x0`: undefined below `x0 = 0`, where the first
    /// Gauss-Newton steps from `x0 = 1` land, so the loop rejects steps.
    struct Root;
    impl Problem for Root {
        fn n_params(&self) -> usize {
            2
        }
        fn residuals(&self, x: &[f64], out: &mut Vec<f64>) -> bool {
            out.clear();
            out.extend([x[0].sqrt() - 0.01, 0.1 * (x[1] - x[0]), 0.0]);
            x[0] >= 0.0
        }
    }

    /// The result's residuals are those at its parameters, whether the loop ended on a
    /// step it took (the trial's residuals kept) or after one it rejected (evaluated
    /// again): bit for bit, with chi^2 their sum of squares. Short patience ends the loop
    /// at many different points; the loop ends after a rejected step in some of them.
    #[test]
    fn the_residuals_returned_are_those_at_the_optimum_returned() {
        let problems: [(&dyn Problem, Vec<f64>); 3] = [
            (&Rosenbrock, vec![-1.2, 1.0, 0.3]),
            (&Rosenbrock, vec![2.0, -1.0, 0.0]),
            (&Root, vec![1.0, 0.0]),
        ];
        let mut stopped_early = 0;
        for (problem, start) in problems {
            for patience in 1..12 {
                let opts = SolveOptions {
                    patience,
                    ..SolveOptions::default()
                };
                let f = solve_lm(problem, &start, &opts).unwrap();
                let mut fresh = Vec::new();
                assert!(problem.residuals(&f.params, &mut fresh));
                assert_eq!(f.residuals, fresh, "start {start:?}, patience {patience}");
                let chi2: f64 = fresh.iter().map(|v| v * v).sum();
                assert_eq!(f.chi2, chi2);
                stopped_early += usize::from(f.termination.contains("LostPatience"));
            }
        }
        assert!(stopped_early > 0);
    }
}
