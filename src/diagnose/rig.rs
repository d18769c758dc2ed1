//! Diagnosis of a rig model: the kinds compared. Each kind fitted alone measures the
//! parameters it shares with the others (the pump and the actuator the tank volume
//! `V_t`); a disagreement beyond their standard errors is the mark of an effect that
//! only one kind's logs see ([`disagreements`]). The effects that would explain it are
//! refitted on the whole rig and scored ([`score`]): one earns when it brings the kinds
//! into agreement and lowers its kind's BIC by more than [`BIC_THRESHOLD`].

use super::engine::BIC_THRESHOLD;
use crate::dataset::Kind;
use crate::fit::rig::{fit_rig, RigFit, RigLogs, RigOptions};
use crate::model::Effect;
use crate::modelfile::rig::SharedParam;
use crate::rig::Rig;
use std::collections::BTreeMap;

/// Shared parameter `name` on which the kinds' alone values disagree.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Disagreement {
    /// the parameter (`V_t`)
    pub name: String,
    /// the kind whose logs give the larger value, and the other
    pub larger: String,
    /// the kind whose logs give the smaller value
    pub smaller: String,
    /// the sentence: what each kind sees, and the effects that would explain it
    pub sentence: String,
    /// those effects, `KIND.NAME`
    pub explained_by: Vec<String>,
}

/// What would make kind `larger`'s value of `name` exceed kind `smaller`'s, in words and
/// as effects: a tank volume is over-read by the kind that sees gas the other does not.
fn explanations(name: &str, larger: Kind, smaller: Kind) -> (&'static str, Vec<(Kind, Effect)>) {
    match (name, larger, smaller) {
        ("V_t", Kind::Actuator, Kind::Pump) => (
            "a volume only the actuator sees (a hose between the valve and the piston)",
            vec![(Kind::Actuator, Effect::DeadVolume)],
        ),
        ("V_t", Kind::Pump, Kind::Actuator) => (
            "gas the actuator's logs lose while the valve is open, or a volume only the pump sees",
            vec![
                (Kind::Actuator, Effect::ActuatorLeak),
                (Kind::Actuator, Effect::Leak),
                (Kind::Pump, Effect::DeadVolume),
            ],
        ),
        _ => ("an effect only one kind's logs see", vec![]),
    }
}

/// The shared parameters the kinds disagree on, each in words with its explanations:
/// "the actuator's logs see 7.3 mL more than the pump's (212.3 ± 0.02 against 205.0 ±
/// 0.003 mL, 310 standard errors): a volume only the actuator sees, actuator.dead-volume".
pub fn disagreements(shared: &[SharedParam]) -> Vec<Disagreement> {
    let mut out = vec![];
    for p in shared.iter().filter(|p| !p.agree) {
        let mut v: Vec<(&String, &crate::modelfile::rig::Estimate)> = p.alone.iter().collect();
        v.sort_by(|a, b| b.1.value.total_cmp(&a.1.value));
        let (Some(hi), Some(lo)) = (v.first(), v.last()) else {
            continue;
        };
        let (Some(kh), Some(kl)) = (Kind::from_name(hi.0), Kind::from_name(lo.0)) else {
            continue;
        };
        let (words, effects) = explanations(&p.name, kh, kl);
        let names: Vec<String> = effects
            .iter()
            .map(|(k, e)| format!("{}.{}", k.name(), e.name()))
            .collect();
        let what = if p.name == "V_t" { "more gas" } else { "more" };
        let sentence = format!(
            "the {}'s logs see {:.3} {} {what} than the {}'s ({} {:.4} ± {:.4} against {:.4} ± {:.4} {}, {:.0} standard errors): {words}{}",
            hi.0,
            hi.1.value - lo.1.value,
            p.unit,
            lo.0,
            p.name,
            hi.1.value,
            hi.1.stderr,
            lo.1.value,
            lo.1.stderr,
            p.unit,
            p.sigmas,
            if names.is_empty() { String::new() } else { format!(", {}", names.join(" or ")) }
        );
        out.push(Disagreement {
            name: p.name.clone(),
            larger: hi.0.clone(),
            smaller: lo.0.clone(),
            sentence,
            explained_by: names,
        });
    }
    out
}

/// An effect refitted on the whole rig to explain a disagreement, and how it scored.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RigCandidate {
    /// `KIND.NAME`
    pub effect: String,
    /// the shared parameter it was to explain
    pub explains: String,
    /// whether the kinds agree on it after the refit
    pub resolves: bool,
    /// their difference after, in standard errors
    pub sigmas: f64,
    /// its kind's BIC before minus after (positive: the effect helps)
    pub delta_bic: f64,
    /// each kind's force RMSE after over before
    pub force_ratio: BTreeMap<String, f64>,
    /// whether it resolves the disagreement and beats the BIC threshold
    pub earns: bool,
    /// the refitted rig's shared parameters
    #[serde(skip)]
    pub shared: Vec<SharedParam>,
}

/// Refit the rig with each effect that explains one of `found` added to its kind
/// (`opts` the rig model's own options, `base` its fit) and score it (module
/// documentation). A refit that fails is skipped with its reason in `skipped`.
pub fn score(
    logs: RigLogs<'_>,
    rig: &Rig,
    opts: &RigOptions,
    base: &RigFit,
    found: &[Disagreement],
) -> (Vec<RigCandidate>, Vec<String>) {
    let (mut out, mut skipped) = (vec![], vec![]);
    for d in found {
        for name in &d.explained_by {
            let Some((kind, effect)) = name
                .split_once('.')
                .and_then(|(k, e)| Some((Kind::from_name(k)?, Effect::from_name(e)?)))
            else {
                continue;
            };
            let mut o = opts.clone();
            let target = match kind {
                Kind::Pump => &mut o.pump,
                Kind::Actuator => &mut o.actuator,
                Kind::Transient => &mut o.transient,
            };
            if target.effects.contains(&effect) {
                continue;
            }
            target.effects.push(effect);
            target.start = None;
            let fit = match fit_rig(logs, rig, &o) {
                Ok(f) => f,
                Err(e) => {
                    skipped.push(format!("{name}: {e}"));
                    continue;
                }
            };
            out.push(scored(name, d, kind, base, fit));
        }
    }
    (out, skipped)
}

fn scored(name: &str, d: &Disagreement, kind: Kind, base: &RigFit, fit: RigFit) -> RigCandidate {
    let after = fit.shared.iter().find(|s| s.name == d.name);
    let bic = |f: &RigFit| f.models.get(&kind).map_or(f64::NAN, |m| m.metrics.bic);
    let delta_bic = bic(base) - bic(&fit);
    let force_ratio = base
        .models
        .iter()
        .filter_map(|(k, m)| {
            let a = fit.models.get(k)?;
            Some((
                k.name().to_string(),
                a.metrics.rmse.force_n / m.metrics.rmse.force_n,
            ))
        })
        .collect();
    let resolves = after.is_some_and(|s| s.agree);
    RigCandidate {
        effect: name.to_string(),
        explains: d.name.clone(),
        resolves,
        sigmas: after.map_or(f64::NAN, |s| s.sigmas),
        delta_bic,
        force_ratio,
        earns: resolves && delta_bic > BIC_THRESHOLD,
        shared: fit.shared,
    }
}

/// The rig's verdict: the first candidate that earns, as `KIND.NAME`, with a sentence;
/// else the kinds' own recommendations (`kinds`: each kind's recommended effect, a
/// catalogue or a user effect, and its BIC drop), the largest drop first, as
/// `KIND.NAME`. With a disagreement no candidate explains, the kind's pick still leads:
/// an effect a kind's logs hold and its model lacks bends what that kind shares (a
/// load-cell drift fitted away moves the pump's `V_t`), so it is added first and the rig
/// diagnosed again; only where no kind recommends anything is the disagreement left to
/// an effect outside the catalogue.
pub fn verdict(
    found: &[Disagreement],
    candidates: &[RigCandidate],
    kinds: &BTreeMap<Kind, (Option<String>, f64)>,
) -> (Option<String>, String) {
    if let Some(c) = candidates.iter().find(|c| c.earns) {
        return (
            Some(c.effect.clone()),
            format!(
                "add {}: the kinds then agree on {} ({:.1} standard errors apart) and its kind's BIC drops by {:.1}",
                c.effect, c.explains, c.sigmas, c.delta_bic
            ),
        );
    }
    let best = kinds
        .iter()
        .filter_map(|(k, (r, bic))| Some((k, r.as_ref()?, bic)))
        .max_by(|a, b| a.2.total_cmp(b.2));
    let names: Vec<&str> = found.iter().map(|d| d.name.as_str()).collect();
    match (best, found.is_empty()) {
        (Some((k, r, bic)), true) => (
            Some(format!("{}.{r}", k.name())),
            format!(
                "the kinds agree on what they share; the {}'s diagnosis recommends {r} (BIC drops by {bic:.1})",
                k.name()
            ),
        ),
        (Some((k, r, bic)), false) => (
            Some(format!("{}.{r}", k.name())),
            format!(
                "the kinds disagree on {}{}; the {}'s own diagnosis recommends {r} (BIC drops by {bic:.1}): an effect a kind's logs hold and its model lacks bends what it shares, so add {}.{r} and diagnose the rig again",
                names.join(", "),
                if candidates.is_empty() {
                    String::new()
                } else {
                    ", and no catalogue effect tried brings them together".to_string()
                },
                k.name(),
                k.name()
            ),
        ),
        (None, false) => (
            None,
            format!(
                "the kinds disagree on {} and no catalogue effect tried brings them together: an effect only one kind sees is missing (write it in the effect file)",
                names.join(", ")
            ),
        ),
        (None, true) => (
            None,
            "the kinds agree on what they share, and no kind's diagnosis recommends an effect".into(),
        ),
    }
}
