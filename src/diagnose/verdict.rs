//! The verdict of a diagnosis: which effect to add, or why none, in a sentence or two
//! (PHYSICS.md section 7), with the residual's signature where the catalogue falls short.

use super::engine::{Analysis, Candidate};
use super::signature::Signature;
use super::subject::Evaluation;
use crate::dataset::Kind;
use crate::model::Effect;
use crate::modelfile::Channels;

/// The best catalogue effect must explain at least this share of the excess error...
pub const CATALOGUE_ENOUGH: f64 = 0.5;
/// ... or the signature may explain no more than this much more, for the verdict to
/// recommend the effect outright.
pub const SIGNATURE_MARGIN: f64 = 0.3;

/// Excess chi^2 per sample over the noise floor, summed over the channels:
/// `sum_c max(RMSE_c^2 / sigma_c^2 - 1, 0)`.
fn excess(rmse: &Channels, floor: &Channels) -> f64 {
    let f = ((rmse.force_n / floor.force_n).powi(2) - 1.0).max(0.0);
    let p = match (rmse.pressure_kpa, floor.pressure_kpa) {
        (Some(r), Some(n)) if n > 0.0 => ((r / n).powi(2) - 1.0).max(0.0),
        _ => 0.0,
    };
    f + p
}

/// Share of the model's excess error that `with` (a candidate's RMSE) removes.
pub fn share_removed(base: &Channels, with: &Channels, floor: &Channels) -> f64 {
    let b = excess(base, floor);
    if b > 0.0 {
        ((b - excess(with, floor)) / b).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// Share of the model's excess error the signature's terms explain, over both channels.
pub fn share_signed(sig: &Signature, base: &Channels, floor: &Channels) -> f64 {
    let f = ((base.force_n / floor.force_n).powi(2) - 1.0).max(0.0);
    let p = match (base.pressure_kpa, floor.pressure_kpa) {
        (Some(r), Some(n)) if n > 0.0 => ((r / n).powi(2) - 1.0).max(0.0),
        _ => 0.0,
    };
    if f + p > 0.0 {
        (f * sig.explained("force") + p * sig.explained("pressure")) / (f + p)
    } else {
        0.0
    }
}

/// The signature's strongest term in words, with its share.
fn top_words(sig: &Signature) -> Option<String> {
    let t = sig
        .terms
        .iter()
        .max_by(|a, b| a.share.total_cmp(&b.share))?;
    Some(format!(
        "{} ({} = {:.0} % of the {} excess)",
        t.meaning,
        t.term,
        100.0 * t.share,
        t.channel
    ))
}

/// A spectral peak in words: periodic with the stroke when it sits on the stroke rate or
/// one of its first harmonics (within the periodogram's resolution `res_hz`, or 5 %).
pub fn peak_words(freq_hz: f64, stroke_hz: Option<f64>, res_hz: f64) -> String {
    if let Some(fs) = stroke_hz.filter(|f| *f > 0.0) {
        let k = (freq_hz / fs).round();
        if (1.0..=10.0).contains(&k) && (freq_hz - k * fs).abs() <= res_hz.max(0.05 * k * fs) {
            let at = if k == 1.0 {
                "the stroke rate".to_string()
            } else {
                format!("{k:.0}x the stroke rate")
            };
            return format!(
                "it is periodic with the stroke (its spectrum peaks at {at}, {fs:.2} strokes/s)"
            );
        }
    }
    format!("its spectrum peaks near {freq_hz:.1} Hz")
}

/// The recommendation and the verdict: the catalogue's best earning effect, unless it
/// would leave most of the excess unexplained while the signature explains much more.
pub fn verdict(
    kind: Kind,
    a: &Analysis,
    cands: &[Candidate],
    e: &Evaluation,
    sig: &Signature,
    base: &Channels,
    floor: &Channels,
) -> (Option<String>, String) {
    if a.at_noise_floor {
        return (
            None,
            "none: the residual is at the noise floor; no effect earns its parameter".into(),
        );
    }
    let earning: Vec<&Candidate> = cands.iter().filter(|c| c.earns).collect();
    if let Some(best) = earning.first() {
        // Seal and viscous friction are one constant offset when every log runs at one speed.
        let pair = [Effect::SealFriction, Effect::ViscousFriction];
        let in_pair = |c: &Candidate| c.builtin.is_some_and(|b| pair.contains(&b));
        if e.single_speed && in_pair(best) {
            if let Some(other) = earning
                .iter()
                .find(|c| c.effect != best.effect && in_pair(c))
            {
                if other.delta_bic >= 0.9 * best.delta_bic {
                    return (
                        None,
                        format!(
                            "seal friction and viscous friction explain the residual equally well ({} and {}): every log runs at one speed, so they are the same offset; log a second speed to separate them",
                            best.evidence, other.evidence
                        ),
                    );
                }
            }
        }
        let by_best = share_removed(base, &best.rmse, floor);
        let by_sig = share_signed(sig, base, floor);
        if by_best < CATALOGUE_ENOUGH && by_sig >= by_best + SIGNATURE_MARGIN {
            let words = top_words(sig).unwrap_or_default();
            return (
                None,
                format!(
                    "no catalogue effect outright: the best, {}, would explain only {:.0} % of the excess over the noise floor, while the residual's signature explains {:.0} %: {words}; this is an effect the catalogue lacks (add it as a user effect), or {} with something more",
                    best.effect,
                    100.0 * by_best,
                    100.0 * by_sig,
                    best.effect
                ),
            );
        }
        let verdict = match look_alike(kind, best, floor) {
            Some(alike) => format!("add {}: {}; {alike}", best.effect, best.evidence),
            None => format!("add {}: {}", best.effect, best.evidence),
        };
        return (Some(best.effect.clone()), verdict);
    }
    (None, unexplained(a, e, sig))
}

/// The catalogue effect that leaves nearly the same logs as `best`, in words, where no
/// log of the kind can tell them apart. Pump logs (each log's `P_t0` free): the check
/// valve opens `dP_c` above the logged tank pressure with a cracking pressure, and
/// `-P_off` above it when the tank-pressure sensor reads `P_off` off (PHYSICS.md section
/// 6: the physics runs on the true pressure, the reading holds the offset), so a
/// negative `P_off` is a cracking pressure of `-P_off`; they differ only by the
/// chamber's share of the delivered volume, `V_ch / (V_t + V_ch)`, and a leak's rate.
/// An offset within 3 standard errors or the tank-pressure noise floor is not named.
fn look_alike(kind: Kind, best: &Candidate, floor: &Channels) -> Option<String> {
    if kind != Kind::Pump {
        return None;
    }
    let tare = "tare the pressure sensor with the tank vented to tell them apart";
    match best.builtin? {
        Effect::ValveCracking => {
            let v = best.parameters.get("dP_c")?.value;
            Some(format!(
                "a tank-pressure sensor reading {v:.1} kPa low (load-cell-offset, P_off = {:.1} kPa) leaves nearly the same pump logs: the check valve opens {v:.1} kPa above the logged pressure either way; {tare}",
                -v
            ))
        }
        Effect::LoadCellOffset => {
            let p = best.parameters.get("P_off")?;
            let least = (3.0 * p.stderr).max(floor.pressure_kpa.unwrap_or(0.0));
            (p.value < 0.0 && -p.value > least).then(|| {
                format!(
                    "its P_off of {:.1} kPa leaves nearly the same pump logs as a check-valve cracking pressure of {:.1} kPa (valve-cracking): the valve opens {:.1} kPa above the logged pressure either way; {tare}",
                    p.value, -p.value, -p.value
                )
            })
        }
        _ => None,
    }
}

/// Why no effect of the catalogue earns: the residual's structure in words.
fn unexplained(a: &Analysis, e: &Evaluation, sig: &Signature) -> String {
    let strong: Vec<String> = a
        .correlations
        .iter()
        .filter(|c| c.r.abs() > 2.0 * c.band && c.r.abs() > 0.1)
        .map(|c| format!("{} (r = {:.2})", c.variable, c.r))
        .collect();
    let mut parts = vec![];
    if !a.whiteness.white {
        parts.push(format!(
            "the residual is not white ({:.0} % of its lags outside the white band ±{:.3}, largest {:.3})",
            100.0 * a.whiteness.outside_fraction,
            a.whiteness.band,
            a.whiteness.max_abs
        ));
    }
    if !strong.is_empty() {
        parts.push(format!("it correlates with {}", strong.join(", ")));
    }
    if let Some(p) = a.peaks.first() {
        // the periodogram's grid: 400 frequencies from 1 Hz to Nyquist
        let res = (0.5 / e.dt - 1.0) / 399.0;
        parts.push(peak_words(p.freq_hz, sig.stroke_hz, res));
    }
    if let Some(w) = top_words(sig) {
        parts.push(format!("its signature: {w}"));
    }
    if parts.is_empty() {
        "none: no effect of the catalogue earns its parameter and the residual shows no structure"
            .into()
    } else {
        format!(
            "none of the catalogue explains the residual: {}",
            parts.join("; ")
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_peak_on_a_harmonic_of_the_stroke_is_named_so() {
        let w = peak_words(1.9, Some(1.92), 0.1);
        assert!(
            w.contains("periodic with the stroke") && w.contains("the stroke rate"),
            "{w}"
        );
        let w = peak_words(3.85, Some(1.92), 0.05);
        assert!(w.contains("2x the stroke rate"), "{w}");
        let w = peak_words(40.0, Some(1.92), 0.05);
        assert_eq!(w, "its spectrum peaks near 40.0 Hz");
        assert_eq!(peak_words(2.4, None, 0.1), "its spectrum peaks near 2.4 Hz");
    }

    #[test]
    fn share_removed_counts_excess_over_the_floor() {
        let floor = Channels {
            force_n: 1.0,
            pressure_kpa: None,
        };
        let base = Channels {
            force_n: 3.0,
            pressure_kpa: None,
        }; // excess 8
        let half = Channels {
            force_n: 5f64.sqrt(),
            pressure_kpa: None,
        }; // excess 4
        assert!((share_removed(&base, &half, &floor) - 0.5).abs() < 1e-12);
        assert_eq!(share_removed(&base, &floor, &floor), 1.0);
    }
}
