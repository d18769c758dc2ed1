//! What a transient fit holds fixed while it profiles, added back to the intervals: the
//! command instants (with a valve delay) and the plateaus `k3` is relative to.

use super::Prepared;
use crate::dataset::Kind;
use crate::effect::param::TAU_D;
use crate::fit::Problem;
use crate::model::Effect;
use crate::modelfile::ModelFile;
use crate::units::MS;

/// With a valve delay the command instants are held (the mid-points of their sample
/// intervals), so the profile of `tau_d` is conditional on them; the `dt^2 / 12` of
/// where in its interval each command fell (as in `conditional_covariance`) is added
/// to each half-width in quadrature: `h' = sqrt(h^2 + 1.96^2 dt^2 / 12)`.
pub(super) fn widen_for_held_instants(mf: &mut ModelFile, prepared: &[Prepared<'_>], held: bool) {
    let spec = TAU_D
        .spec(Kind::Transient)
        .expect("valve-delay applies to transients");
    let Some(u) = mf
        .uncertainty
        .as_mut()
        .filter(|u| held && u.method == "profile")
    else {
        return;
    };
    let (Some(iv), Some(v)) = (
        u.intervals.get_mut(spec.name),
        mf.parameters.get(spec.name).map(|p| p.value),
    ) else {
        return;
    };
    let dt_ms = prepared
        .iter()
        .map(|p| (p.edge.t_after - p.edge.t_before) / MS)
        .sum::<f64>()
        / prepared.len() as f64;
    let q = crate::fit::profile::Z95 * dt_ms / 12f64.sqrt();
    iv.lo = iv.lo.map(|lo| (v - (v - lo).hypot(q)).max(spec.lower));
    iv.hi = iv.hi.map(|hi| (v + (hi - v).hypot(q)).min(spec.upper));
}

/// `k3` is relative to the plateaus `f_ref`, estimated from each log's last 15 % (`w_i`
/// rows) and then held, so its profile is conditional on them. A plateau's relative error
/// moves `k3` by the same amount; pooled over the logs its variance is
/// `v_p = sigma^2 / sum_i w_i f_i^2`. Those rows also pull the fitted level the same way,
/// which takes `2 se^2` back, so each half-width grows in quadrature by
/// `1.96 sqrt(k3^2 v_p - 2 se^2)` (nothing when that is negative).
pub(super) fn widen_for_the_plateau(mf: &mut ModelFile, prepared: &[Prepared<'_>], sigma: f64) {
    let (Some(u), Some(p)) = (mf.uncertainty.as_mut(), mf.parameters.get("k3")) else {
        return;
    };
    let Some(iv) = u.intervals.get_mut("k3").filter(|_| u.method == "profile") else {
        return;
    };
    let info: f64 = prepared
        .iter()
        .map(|p| ((p.log.force.len() - p.edge.index) * 15 / 100) as f64 * p.f_ref * p.f_ref)
        .sum();
    let extra = p.value * p.value * sigma * sigma / info - 2.0 * p.stderr * p.stderr;
    if !(extra > 0.0 && extra.is_finite()) {
        return;
    }
    let q = crate::fit::profile::Z95 * extra.sqrt();
    let v = p.value;
    iv.lo = iv.lo.map(|lo| (v - (v - lo).hypot(q)).max(0.0));
    iv.hi = iv.hi.map(|hi| v + (hi - v).hypot(q));
}

/// The model parameters' (and the user effects') covariance given the fitted command
/// instants, the inverse of their block of `J^T J` times `chi^2 / (N - p)`, plus, for the
/// valve delay, the variance `dt^2 / 12` of where in its sample interval a command fell:
/// the delay and the instants are identifiable only as sums, and the instants' bounds
/// (their sample intervals) are what separates them, so the full covariance is singular
/// where an instant sits on a bound.
pub(super) fn conditional_covariance(
    problem: &super::TransientProblem<'_>,
    r: &mut crate::fit::FitResult,
    prepared: &[Prepared<'_>],
) {
    let k = problem.layout.n_model();
    let Some(ne) = problem.normal_equations(&r.params, 1e-6) else {
        return;
    };
    // the model's parameters and the user effects' (after the command instants)
    let kept: Vec<usize> = (0..k)
        .chain(problem.user_at()..problem.n_params())
        .collect();
    let mut sub = crate::fit::NormalEquations::new(kept.len());
    for (a, &i) in kept.iter().enumerate() {
        for (b, &j) in kept.iter().enumerate() {
            sub.jtj[a * kept.len() + b] = ne.at(i, j);
        }
        sub.jtr[a] = ne.jtr[i];
    }
    (sub.rtr, sub.m, sub.evaluations) = (ne.rtr, ne.m, ne.evaluations);
    let cm = sub.covariance(r.chi2);
    for (a, &i) in kept.iter().enumerate() {
        for (b, &j) in kept.iter().enumerate() {
            r.covariance[i][j] = cm[a][b];
        }
    }
    if let Some(jd) = problem
        .layout
        .effects
        .iter()
        .position(|e| *e == Effect::ValveDelay)
    {
        // tau_d is the first effect parameter when present (effects are sorted)
        let jd = 3 + problem.layout.effects[..jd]
            .iter()
            .map(|e| e.params(Kind::Transient).len())
            .sum::<usize>();
        let dt_ms = prepared
            .iter()
            .map(|p| (p.edge.t_after - p.edge.t_before) / MS)
            .sum::<f64>()
            / prepared.len() as f64;
        r.covariance[jd][jd] += dt_ms * dt_ms / 12.0;
    }
    for &a in &kept {
        r.stderr[a] = r.covariance[a][a].max(0.0).sqrt();
    }
}
