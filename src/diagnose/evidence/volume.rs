//! The evidence for `dead-volume`: the pump's error toward small d; the actuator's tank
//! pressure dropping further than the model's as the valve opens, in proportion to the
//! gauge pressure, or without a tank pressure its force near d = 0 against pressure.

use super::{mean_where, shown, slope, var, Evidence};
use crate::dataset::Kind;
use crate::diagnose::subject::Evaluation;
use crate::fit::actuator::CLOSED;

/// Dead volume: the pump's error toward small d; the actuator's tank-pressure drop as
/// the valve opens, or without a tank pressure its force near d = 0 against pressure.
pub(super) fn dead_volume(kind: Kind, r: &[f64], base: &Evaluation) -> Evidence {
    if kind == Kind::Actuator {
        if let Some(drops) = opening_drops(base) {
            return equalisation(&drops);
        }
    }
    match (kind, base.variable(var::D), base.variable(var::PRESSURE)) {
        (Kind::Pump, Some(d), _) => {
            let small = shown(mean_where(r, d, |x| x < 20.0).unwrap_or(f64::NAN), 2);
            let large = shown(mean_where(r, d, |x| x > 60.0).unwrap_or(f64::NAN), 2);
            let figures = format!("{small:+.2} N below 20 mm against {large:+.2} N above 60 mm");
            if small.abs() > large.abs() {
                Evidence {
                    text: format!(
                        "error grows toward small d: {figures}: a dead volume moves the knee"
                    ),
                    figures: format!("error below 20 mm and above 60 mm: {figures}"),
                    for_it: true,
                }
            } else {
                Evidence {
                    text: format!("error does not grow toward small d: {figures}"),
                    figures: format!("error below 20 mm and above 60 mm: {figures}"),
                    for_it: false,
                }
            }
        }
        (_, Some(d), Some(p)) => {
            let near: Vec<(f64, f64)> = r
                .iter()
                .zip(d)
                .zip(p)
                .filter(|((_, d), _)| **d < 5.0)
                .map(|((r, _), p)| (*r, *p))
                .collect();
            let (rr, pp): (Vec<f64>, Vec<f64>) = near.into_iter().unzip();
            let k = shown(slope(&rr, &pp), 3);
            let figures = format!("force near d = 0 is off by {k:+.3} N per kPa of tank pressure");
            if k < 0.0 {
                Evidence::read(
                    figures,
                    ", ",
                    "lower at higher pressure: a dead volume lowers the equalised pressure",
                    true,
                )
            } else {
                Evidence::read(
                    figures,
                    ", ",
                    "not lower at higher pressure as a dead volume would leave it",
                    false,
                )
            }
        }
        _ => Evidence::none("no displacement in these logs"),
    }
}

/// Per actuator log with samples both before and after the valve opens: its initial tank
/// gauge pressure `g` (kPa, [`var::P0_LOG`]) and how much further the logged tank
/// pressure falls than the model's as the valve opens,
///
/// `drop = mean(r_p | closed) - mean(r_p | open)`
///
/// (kPa, `r_p` the tank-pressure residual). A dead volume `V_d` the gas fills on opening
/// makes it `g V_d / (V_t + V_d)` (PHYSICS.md section 4: `P_eq`), in proportion to
/// pressure. None without a tank-pressure residual or with no such log.
fn opening_drops(base: &Evaluation) -> Option<Vec<(f64, f64)>> {
    let pr = &base.pressure_residual;
    let g = base.variable(var::P0_LOG)?;
    if pr.len() != base.file.len() || g.len() != pr.len() {
        return None;
    }
    // per file: (sum, count) closed, (sum, count) open, its gauge pressure
    let mut acc = vec![((0.0, 0usize), (0.0, 0usize), f64::NAN); base.files.len()];
    for (i, &f) in base.file.iter().enumerate() {
        let Some(a) = acc.get_mut(f) else { continue };
        let part = if base.regime_of(i) == CLOSED {
            &mut a.0
        } else {
            &mut a.1
        };
        part.0 += pr[i];
        part.1 += 1;
        a.2 = g[i];
    }
    let drops: Vec<(f64, f64)> = acc
        .into_iter()
        .filter(|(c, o, g)| c.1 > 0 && o.1 > 0 && g.is_finite())
        .map(|(c, o, g)| (g, c.0 / c.1 as f64 - o.0 / o.1 as f64))
        .collect();
    (!drops.is_empty()).then_some(drops)
}

/// The sentence of [`opening_drops`]: the drop as a share of the gauge pressure (least
/// squares through the origin, `sum g drop / sum g^2`) and at the lowest and highest
/// pressure.
fn equalisation(drops: &[(f64, f64)]) -> Evidence {
    let gg: f64 = drops.iter().map(|(g, _)| g * g).sum();
    let share = if gg > 0.0 {
        shown(
            100.0 * drops.iter().map(|(g, s)| g * s).sum::<f64>() / gg,
            1,
        )
    } else {
        0.0
    };
    let at = |(g, s): (f64, f64)| format!("{:+.2} kPa at {g:.0} kPa", shown(s, 2));
    let lo = drops.iter().copied().min_by(|a, b| a.0.total_cmp(&b.0));
    let hi = drops.iter().copied().max_by(|a, b| a.0.total_cmp(&b.0));
    let range = match (lo, hi) {
        (Some(lo), Some(hi)) if lo.0 != hi.0 => format!("{} to {}", at(lo), at(hi)),
        (Some(one), _) => at(one),
        _ => String::new(),
    };
    let figures = format!("tank pressure's drop against the model as the valve opens: {share:+.1} % of the tank's gauge pressure ({range})");
    if share > 0.0 {
        Evidence {
            text: format!("tank pressure falls further than the model as the valve opens, by {share:.1} % of the tank's gauge pressure ({range}): the gas fills a dead volume"),
            figures,
            for_it: true,
        }
    } else {
        Evidence {
            text: format!("tank pressure falls no further than the model as the valve opens ({share:+.1} % of the tank's gauge pressure; {range}): not the drop a dead volume leaves"),
            figures,
            for_it: false,
        }
    }
}
