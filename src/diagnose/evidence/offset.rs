//! The evidence for `load-cell-offset`: the residual's mean level, by regime and direction
//! (pump, actuator) or before the valve edge, where the model is at rest (transient).

use super::{mean_where, shown, var};
use crate::dataset::Kind;
use crate::diagnose::subject::Evaluation;

/// Mean of `r` over the samples whose group is `g`.
fn group_mean(r: &[f64], group: &[u16], g: u16) -> Option<f64> {
    let gf: Vec<f64> = group.iter().map(|&x| f64::from(x)).collect();
    mean_where(r, &gf, |x| x == f64::from(g))
}

/// The plain-words evidence for a load-cell offset in the residual of `base`. Every claim
/// is decided by the figures the sentence prints.
pub(super) fn offset(kind: Kind, base: &Evaluation) -> String {
    let r = &base.force_residual;
    if r.is_empty() {
        return "no force residual in these logs".into();
    }
    let mut s = match kind {
        Kind::Transient => before_edge(base),
        Kind::Pump | Kind::Actuator => levels(kind, base),
    };
    if !base.pressure_residual.is_empty() {
        let n = base.pressure_residual.len() as f64;
        let p = shown(base.pressure_residual.iter().sum::<f64>() / n, 2);
        s += &format!("; the tank-pressure residual's mean is {p:+.2} kPa");
    }
    s
}

/// Pump and actuator: the mean in every regime and both directions, one level or not.
fn levels(kind: Kind, base: &Evaluation) -> String {
    let r = &base.force_residual;
    let all = shown(r.iter().sum::<f64>() / r.len() as f64, 2);
    let mut means: Vec<f64> = (0..base.regime_names.len() as u16)
        .filter_map(|g| group_mean(r, &base.regime, g))
        .collect();
    let (fwd, back) = match kind {
        Kind::Pump => ("compressing", "extending"),
        Kind::Actuator | Kind::Transient => ("extending", "retracting"),
    };
    let mut ways = vec![];
    if let Some(dir) = base.variable(var::DIRECTION) {
        for (name, want) in [(fwd, 1.0), (back, -1.0)] {
            if let Some(m) = mean_where(r, dir, |d| d * want > 0.5) {
                means.push(m);
                ways.push(format!("{} {:+.2} N", name, shown(m, 2)));
            }
        }
    }
    let means: Vec<f64> = means.into_iter().map(|m| shown(m, 2)).collect();
    let lo = means.iter().copied().fold(all, f64::min);
    let hi = means.iter().copied().fold(all, f64::max);
    let verdict = if lo * hi > 0.0 && hi - lo <= 0.5 * lo.abs().max(hi.abs()) {
        "one constant offset everywhere, as a tare error of the load cell leaves"
    } else if lo * hi > 0.0 {
        "the same sign everywhere but not one level"
    } else {
        "not one offset: the levels differ in sign"
    };
    let ways = if ways.is_empty() {
        String::new()
    } else {
        format!(" ({})", ways.join(", "))
    };
    format!(
        "the force residual's mean is {all:+.2} N, between {lo:+.2} and {hi:+.2} N over its regimes and directions{ways}: {verdict}"
    )
}

/// Transient: the reading before the valve edge, where the modelled force is zero.
fn before_edge(base: &Evaluation) -> String {
    let r = &base.force_residual;
    let Some(since) = base.variable(var::SINCE_EDGE) else {
        return "no valve edge in these logs".into();
    };
    let before: Vec<f64> = r
        .iter()
        .zip(since)
        .filter(|(_, t)| **t < 0.0)
        .map(|(x, _)| *x)
        .collect();
    if before.len() < 3 {
        return "too few samples before the valve edge to read the load cell at rest".into();
    }
    let n = before.len() as f64;
    let m = before.iter().sum::<f64>() / n;
    let sd = (before.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let (m, se) = (shown(m, 2), shown(sd / n.sqrt(), 3));
    let verdict = if m.abs() > 3.0 * se {
        ": the load cell reads off at rest, a load-cell offset"
    } else {
        ": the load cell reads zero at rest, within its error"
    };
    format!("before the valve edge, where the model's force is zero, the residual's mean is {m:+.2} ± {se:.3} N{verdict}")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two regimes alternating, the given mean levels per regime and direction.
    fn eval(levels: [f64; 2]) -> Evaluation {
        let mut e = Evaluation::default();
        let mut dir = vec![];
        let mut since = vec![];
        for i in 0..400 {
            let g = (i / 50) % 2;
            e.force_residual
                .push(levels[g] + 0.01 * ((i % 7) as f64 - 3.0));
            e.push_regime(if g == 0 { "a" } else { "b" });
            dir.push(if g == 0 { 1.0 } else { -1.0 });
            since.push(if g == 0 { -1.0 } else { 1.0 });
        }
        e.variables = vec![
            crate::diagnose::subject::Variable::new(var::DIRECTION, dir),
            crate::diagnose::subject::Variable::new(var::SINCE_EDGE, since),
        ];
        e
    }

    #[test]
    fn a_constant_offset_is_claimed_only_when_the_printed_levels_agree() {
        for levels in [[0.7, 0.68], [-0.5, -0.52], [0.7, 0.1], [0.4, -0.4], [0.0, 0.0]] {
            for kind in [Kind::Pump, Kind::Actuator] {
                let s = offset(kind, &eval(levels));
                let n = super::super::tests::numbers(&s);
                // all, lo, hi, then the two directions
                let (lo, hi) = (n[1], n[2]);
                assert!(n[3..].iter().all(|m| *m >= lo && *m <= hi), "{s}");
                assert_eq!(
                    s.contains("one constant offset"),
                    lo * hi > 0.0 && hi - lo <= 0.5 * lo.abs().max(hi.abs()),
                    "{s}"
                );
                assert_eq!(s.contains("differ in sign"), lo * hi <= 0.0, "{s}");
            }
            let s = offset(Kind::Transient, &eval(levels));
            let n = super::super::tests::numbers(&s);
            assert_eq!(s.contains("a load-cell offset"), n[0].abs() > 3.0 * n[1], "{s}");
        }
    }
}
