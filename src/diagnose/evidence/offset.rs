//! The evidence for `load-cell-offset`: the residual's mean at rest where the model's force
//! is zero (the top of a pump stroke, before a valve edge), where neither friction nor a
//! refitted geometry can take an offset up; else its level by regime and direction.

use super::{mean_where, shown, var, Evidence};
use crate::dataset::Kind;
use crate::diagnose::subject::Evaluation;

/// Mean of `r` over the samples whose group is `g`.
fn group_mean(r: &[f64], group: &[u16], g: u16) -> Option<f64> {
    let gf: Vec<f64> = group.iter().map(|&x| f64::from(x)).collect();
    mean_where(r, &gf, |x| x == f64::from(g))
}

/// The plain-words evidence for a load-cell offset in the residual of `base`. Every claim
/// is decided by the figures the sentence prints.
pub(super) fn offset(kind: Kind, base: &Evaluation) -> Evidence {
    let r = &base.force_residual;
    if r.is_empty() {
        return Evidence::none("no force residual in these logs");
    }
    let mut s = at_rest(base).unwrap_or_else(|| levels(kind, base));
    if !base.pressure_residual.is_empty() {
        let n = base.pressure_residual.len() as f64;
        let p = shown(base.pressure_residual.iter().sum::<f64>() / n, 2);
        let tank = format!("; the tank-pressure residual's mean is {p:+.2} kPa");
        s.text += &tank;
        s.figures += &tank;
    }
    s
}

/// The residual where nothing can take the offset up: at rest (friction is zero there)
/// and where the model's force is within a few noise floors of zero (before the valve
/// edge, at the top of a stroke). None when too few samples are such.
fn at_rest(base: &Evaluation) -> Option<Evidence> {
    let r = &base.force_residual;
    let dir = base.variable(var::DIRECTION);
    let zero = 5.0 * base.force_noise;
    let bare: Vec<bool> = (0..r.len())
        .map(|i| {
            let still = dir.is_none_or(|d| d.get(i).is_some_and(|v| *v == 0.0));
            still && base.force_model.get(i).is_some_and(|f| f.abs() <= zero)
        })
        .collect();
    let pick = |want: bool| -> Vec<f64> {
        r.iter()
            .zip(&bare)
            .filter(|(_, b)| **b == want)
            .map(|(x, _)| *x)
            .collect()
    };
    let (at, rest) = (pick(true), pick(false));
    if at.len() < 3 {
        return None;
    }
    let n = at.len() as f64;
    let m = at.iter().sum::<f64>() / n;
    let sd = (at.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let (m, se) = (shown(m, 2), shown(sd / n.sqrt(), 3));
    let for_it = m.abs() > 3.0 * se;
    let verdict = if for_it {
        "the load cell reads off with no force to read, as a load-cell offset leaves"
    } else {
        "the load cell reads zero there, within its error"
    };
    let elsewhere = if rest.is_empty() {
        String::new()
    } else {
        let e = shown(rest.iter().sum::<f64>() / rest.len() as f64, 2);
        format!("; elsewhere its mean is {e:+.2} N")
    };
    let figures = format!(
        "at rest where the model's force is zero, the residual's mean is {m:+.2} ± {se:.3} N over {} samples",
        at.len()
    );
    Some(Evidence {
        text: format!("{figures}: {verdict}{elsewhere}"),
        figures: format!("{figures}{elsewhere}"),
        for_it,
    })
}

/// Pump and actuator: the mean in every regime and both directions, one level or not.
fn levels(kind: Kind, base: &Evaluation) -> Evidence {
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
    let for_it = lo * hi > 0.0 && hi - lo <= 0.5 * lo.abs().max(hi.abs());
    let verdict = if for_it {
        "one constant offset everywhere, as a tare error of the load cell leaves"
    } else if lo * hi > 0.0 {
        "the same sign everywhere but not one level"
    } else {
        "not one offset: the levels do not share a sign"
    };
    let ways = if ways.is_empty() {
        String::new()
    } else {
        format!(" ({})", ways.join(", "))
    };
    let figures = format!(
        "the force residual's mean is {all:+.2} N, between {lo:+.2} and {hi:+.2} N over its regimes and directions{ways}"
    );
    Evidence::read(figures, ": ", verdict, for_it)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::subject::Variable;

    /// Two halves alternating: `levels[0]` at rest with no modelled force, `levels[1]`
    /// moving under a large modelled force; a ripple as noise.
    fn eval(levels: [f64; 2], rest: bool) -> Evaluation {
        let mut e = Evaluation {
            force_noise: 0.05,
            ..Default::default()
        };
        let mut dir = vec![];
        for i in 0..400 {
            let g = (i / 50) % 2;
            e.force_residual
                .push(levels[g] + 0.01 * ((i % 7) as f64 - 3.0));
            e.force_model.push(if g == 0 { 0.0 } else { 80.0 });
            e.push_regime(if g == 0 { "a" } else { "b" });
            dir.push(if g == 0 && rest {
                0.0
            } else if g == 0 {
                -1.0
            } else {
                1.0
            });
        }
        e.variables = vec![Variable::new(var::DIRECTION, dir)];
        e
    }

    #[test]
    fn an_offset_is_claimed_only_when_the_printed_figures_show_one() {
        let numbers = super::super::tests::numbers;
        for levels in [[0.7, 0.68], [-0.5, -0.1], [0.0, 0.3], [0.004, -0.4]] {
            for kind in [Kind::Pump, Kind::Actuator, Kind::Transient] {
                // at rest with no modelled force: mean ± stderr, the claim decided on them
                let s = offset(kind, &eval(levels, true)).text;
                let n = numbers(&s);
                assert!(s.starts_with("at rest"), "{s}");
                assert_eq!(
                    s.contains("a load-cell offset"),
                    n[0].abs() > 3.0 * n[1],
                    "{s}"
                );
                assert_eq!(s.contains("reads zero"), n[0].abs() <= 3.0 * n[1], "{s}");
                // never at rest: the levels by regime and direction
                let s = offset(kind, &eval(levels, false)).text;
                let n = numbers(&s);
                let (lo, hi) = (n[1], n[2]);
                assert!(n[3..].iter().all(|m| *m >= lo && *m <= hi), "{s}");
                assert_eq!(
                    s.contains("one constant offset"),
                    lo * hi > 0.0 && hi - lo <= 0.5 * lo.abs().max(hi.abs()),
                    "{s}"
                );
                assert_eq!(s.contains("do not share a sign"), lo * hi <= 0.0, "{s}");
            }
        }
    }
}
