//! Where an actuator log's gas escapes (PHYSICS.md sections 4 and 6): the tank's `leak`
//! empties the closed tank before the valve opens, `dP_t/dt = -(P_t - P0) / tau`, the
//! actuator's `actuator-leak` loses gas only once the valve is open. Both leave the same
//! decay after the opening; the closed phase tells them apart.

use super::super::subject::Evaluation;
use super::{shown, var, Evidence};
use crate::fit::actuator::CLOSED;
use crate::model::Effect;

/// The tank-pressure residual's pooled trend in each phase while the actuator rests, as a
/// share of the log's gauge pressure per second (1/s): before the valve opens and after.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct PhaseTrends {
    /// `d(r_p / g)/dt` over the samples before the valve opens, 1/s
    pub closed: f64,
    /// the same over the samples with the valve open, 1/s
    pub open: f64,
}

/// Least-squares slope of `y` against `t` pooled over groups (each group its own
/// intercept): `sum_g sum (t - t_g)(y - y_g) / sum_g sum (t - t_g)^2`. Accumulated as
/// `(n, sum t, sum y, sum t^2, sum t y)` per group.
fn pooled_slope(groups: &[[f64; 5]]) -> Option<f64> {
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for &[n, st, sy, stt, sty] in groups.iter().filter(|g| g[0] >= 3.0) {
        sxx += stt - st * st / n;
        sxy += sty - st * sy / n;
    }
    (sxx > 0.0).then(|| sxy / sxx)
}

/// The tank-pressure residual `r_p` (kPa) of every log over its gauge pressure `g` (kPa,
/// [`var::P0_LOG`]) regressed on time within each rest of the actuator (the closed
/// phase at d = 0; with the valve open, the hold before the extension and the rest
/// after it), each rest its own level, pooled over the logs: the share of the gauge
/// pressure the logged tank loses per second beyond the model's (negative: it falls
/// behind the model). At rest the model's pressure is constant whatever its volumes,
/// so a fit without the leak cannot bend it into the decay (while the actuator extends
/// it can, through `V_t`). A leak of time constant `tau` the model lacks makes it about
/// `-1/tau`, less after the extension (the joined volume `V_t + A_pa d` drains through
/// `V_t / tau`). None without a tank-pressure residual, or without three samples in a
/// rest of each phase.
pub(super) fn phase_trends(base: &Evaluation) -> Option<PhaseTrends> {
    let pr = &base.pressure_residual;
    let g = base.variable(var::P0_LOG)?;
    let t = base.variable(var::TIME)?;
    let dir = base.variable(var::DIRECTION)?;
    let n = pr.len();
    if n != base.file.len() || g.len() != n || t.len() != n || dir.len() != n {
        return None;
    }
    // per rest, its phase (0 closed, 1 open) and n, sum t, sum y, sum t^2, sum t y
    let mut rests: Vec<(usize, [f64; 5])> = vec![];
    let mut last = None;
    for i in 0..n {
        let phase = usize::from(base.regime_of(i) != CLOSED);
        let at_rest = dir[i] == 0.0;
        let key = (base.file[i], phase, at_rest);
        if last != Some(key) {
            last = Some(key);
            if at_rest {
                rests.push((phase, [0.0; 5]));
            }
        }
        if !(at_rest && g[i] > 0.0 && pr[i].is_finite()) {
            continue;
        }
        let Some((_, s)) = rests.last_mut() else {
            continue;
        };
        let (x, y) = (t[i], pr[i] / g[i]);
        s[0] += 1.0;
        s[1] += x;
        s[2] += y;
        s[3] += x * x;
        s[4] += x * y;
    }
    let of = |phase: usize| {
        let groups: Vec<[f64; 5]> = rests.iter().filter(|r| r.0 == phase).map(|r| r.1).collect();
        pooled_slope(&groups)
    };
    Some(PhaseTrends {
        closed: of(0)?,
        open: of(1)?,
    })
}

/// The tank is said to hold its pressure before the valve opens when it loses less than
/// this share of what it loses once open.
pub(super) const HOLDS: f64 = 0.25;

/// The sentence for `leak` or `actuator-leak` on actuator logs: the trends of
/// [`phase_trends`] in % of the gauge pressure per second, and which place of the leak
/// they point to: the tank holds its pressure when it loses less than [`HOLDS`] of what
/// it loses once open, and keeps more than the model (a model that already has a tank
/// leak) when it gains on the model by more than that. Every claim is decided on the
/// printed figures.
pub(super) fn where_it_leaks(effect: Effect, trends: PhaseTrends) -> Evidence {
    let closed = shown(100.0 * trends.closed, 2);
    let open = shown(100.0 * trends.open, 2);
    let figures = format!(
        "{closed:+.2} %/s of its gauge pressure at rest before the valve opens, {open:+.2} %/s at rest once open"
    );
    let (lost_closed, lost_open) = (-closed, -open);
    let tank = effect == Effect::Leak;
    let read = |text: String, for_it: bool| Evidence {
        text,
        figures: format!("the tank pressure against the model: {figures}"),
        for_it,
    };
    if lost_closed < 0.0 && -lost_closed > HOLDS * lost_open.abs() {
        // the model already empties the closed tank, faster than the logged one falls
        let verdict = if tank {
            "the model's tank leak is too fast there, not one it lacks"
        } else {
            "a model whose tank leaks where the logged tank holds: the loss belongs to the open valve"
        };
        read(format!("the logged tank keeps more of its pressure than the model before the valve opens ({figures}): {verdict}"), !tank)
    } else if lost_open > 0.0 && lost_closed <= HOLDS * lost_open {
        let verdict = if tank {
            "not a tank leak, which would empty the closed tank too"
        } else {
            "gas escapes at the actuator, only while the valve is open"
        };
        read(format!("the tank holds its pressure before the valve opens, then loses it against the model ({figures}): {verdict}"), !tank)
    } else if lost_closed > 0.0 {
        let verdict = if tank {
            "a tank leak, active whether or not the valve is open"
        } else {
            "not the actuator's seal alone, which loses gas only while the valve is open"
        };
        read(format!("the tank loses pressure against the model before the valve opens as well as after ({figures}): {verdict}"), tank)
    } else {
        read(format!("the tank pressure does not fall behind the model before or after the valve opens ({figures}): not the decay a leak leaves"), false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pooled_slope_ignores_each_groups_level() {
        // two groups of y = 2 t + c_g, with different c_g and t ranges
        let mut gs = [[0.0; 5]; 2];
        for (g, (c, t0)) in [(5.0, 0.0), (-3.0, 10.0)].into_iter().enumerate() {
            for k in 0..10 {
                let t = t0 + k as f64;
                let y = 2.0 * t + c;
                gs[g] = [
                    gs[g][0] + 1.0,
                    gs[g][1] + t,
                    gs[g][2] + y,
                    gs[g][3] + t * t,
                    gs[g][4] + t * y,
                ];
            }
        }
        assert!((pooled_slope(&gs).unwrap() - 2.0).abs() < 1e-12);
        assert_eq!(pooled_slope(&[[2.0, 1.0, 1.0, 1.0, 1.0]]), None);
    }

    #[test]
    fn the_words_follow_the_printed_trends() {
        let at = |closed: f64, open: f64| PhaseTrends { closed, open };
        let seal = where_it_leaks(Effect::ActuatorLeak, at(-0.0001, -0.02)).text;
        assert!(
            seal.contains("holds its pressure") && seal.contains("-2.00 %/s at rest once open"),
            "{seal}"
        );
        assert!(seal.contains("at the actuator"), "{seal}");
        let tank = where_it_leaks(Effect::Leak, at(-0.0001, -0.02)).text;
        assert!(tank.contains("not a tank leak"), "{tank}");
        let tank = where_it_leaks(Effect::Leak, at(-0.025, -0.02)).text;
        assert!(
            tank.contains("before the valve opens as well") && tank.contains(": a tank leak"),
            "{tank}"
        );
        let seal = where_it_leaks(Effect::ActuatorLeak, at(-0.025, -0.02)).text;
        assert!(seal.contains("not the actuator's seal alone"), "{seal}");
        // a model with a tank leak on logs whose tank holds: the closed tank gains on it
        let over = where_it_leaks(Effect::ActuatorLeak, at(0.025, -0.0008)).text;
        assert!(
            over.contains("keeps more of its pressure than the model"),
            "{over}"
        );
        let none = where_it_leaks(Effect::Leak, at(0.00004, 0.00001)).text;
        assert!(none.contains("does not fall behind"), "{none}");
    }
}
