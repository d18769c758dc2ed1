//! One candidate effect of a diagnosis: the model refitted with it (a catalogue effect by
//! the kind's own fitter, a custom one by the joint fit), on all data and on the training
//! half, and scored against the model without it (PHYSICS.md section 7): the drop in
//! `BIC = chi^2 + k ln N`, the cut in RMSE and the error on held-out data.

use super::custom::{CustomEffect, Registry};
use super::engine::{analyse, bic_of, Analysis, AT_FLOOR, BIC_THRESHOLD, MIN_RMSE_CUT};
use super::evidence::evidence;
use super::subject::{Evaluation, Part, Subject};
use crate::model::Effect;
use crate::modelfile::{Channels, ModelFile, ParamOwned};
use crate::progress;
use crate::stats;
use crate::Result;
use std::collections::BTreeMap;

/// One candidate effect, fitted.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Candidate {
    /// the effect's name (a catalogue name, or a registered custom effect's)
    pub effect: String,
    /// the catalogue effect, when it is one
    #[serde(skip)]
    pub builtin: Option<Effect>,
    /// RMSE the model with it reaches
    pub rmse: Channels,
    /// BIC of the model minus BIC with the effect (positive: the effect helps)
    pub delta_bic: f64,
    /// normalised RMS residual on held-out data, with the effect (`sqrt(chi^2/N)`)
    pub heldout: Option<f64>,
    /// the effect's parameters, fitted
    pub parameters: BTreeMap<String, ParamOwned>,
    /// one line of evidence in plain words
    pub evidence: String,
    /// whether it beats the BIC threshold, the RMSE margin and the held-out check
    pub earns: bool,
    /// when it does not, why
    pub why_not: Option<String>,
    /// the fitted model (not serialised)
    #[serde(skip)]
    pub model: Option<ModelFile>,
}

/// The model without any new effect, as every candidate is scored against it.
pub(crate) struct Baseline {
    /// its evaluation on all data
    pub eval: Evaluation,
    /// its RMSE per channel
    pub rmse: Channels,
    /// the noise floors of the data
    pub floor: Channels,
    /// its BIC
    pub bic: f64,
    /// the residual analysis
    pub analysis: Analysis,
    /// whether the data split into halves for a held-out check
    pub hold: bool,
    /// its normalised RMS residual on the held-out half, fitted on the other
    pub held: Option<f64>,
}

impl Baseline {
    /// Evaluate `model` and, where the data split, refit it on the training half and
    /// evaluate that on the held-out half (left out, not fatal, when the half does not fit).
    pub fn of<S: Subject + ?Sized>(subject: &S, model: &ModelFile) -> Result<Baseline> {
        let eval = subject.evaluate(model, Part::All)?;
        let hold = subject.can_hold_out();
        let held = hold
            .then(|| {
                progress::Context::current()
                    .with_task(super::engine::HELD_OUT_TASK)
                    .enter(|| {
                        sound_fit(subject, &model.effects, model, Part::Train)
                            .and_then(|m| subject.evaluate(&m, Part::Test))
                            .ok()
                            .map(|e| normalised_rms(&e))
                    })
            })
            .flatten();
        Ok(Baseline {
            rmse: channels(&eval),
            floor: floors(&eval),
            bic: bic_of(model, &eval),
            analysis: analyse(&eval),
            eval,
            hold,
            held,
        })
    }
}

pub(crate) fn channels(e: &Evaluation) -> Channels {
    Channels {
        force_n: stats::rmse(&e.force_residual),
        pressure_kpa: (!e.pressure_residual.is_empty()).then(|| stats::rmse(&e.pressure_residual)),
    }
}

pub(crate) fn floors(e: &Evaluation) -> Channels {
    Channels {
        force_n: e.force_noise,
        pressure_kpa: e.pressure_noise.is_finite().then_some(e.pressure_noise),
    }
}

fn normalised_rms(e: &Evaluation) -> f64 {
    (e.chi2() / e.n().max(1) as f64).sqrt()
}

fn relative_cut(base: &Channels, cand: &Channels, floor: &Channels) -> f64 {
    // Only channels above their noise floor can show a real cut.
    let mut best = 0.0f64;
    if base.force_n > AT_FLOOR * floor.force_n {
        best = best.max((base.force_n - cand.force_n) / base.force_n);
    }
    if let (Some(b), Some(c), Some(n)) = (base.pressure_kpa, cand.pressure_kpa, floor.pressure_kpa)
    {
        if b > AT_FLOOR * n {
            best = best.max((b - c) / b);
        }
    }
    best
}

/// What a candidate fit produced, before it is scored.
struct Fitted {
    model: ModelFile,
    eval: Evaluation,
    extra_params: usize,
    parameters: BTreeMap<String, ParamOwned>,
    heldout: Option<f64>,
}

/// A fit whose parameters are all finite and inside their physical bounds, or an error
/// that says which are not (a solver can stop in a degenerate corner and call it converged).
fn sound_fit<S: Subject + ?Sized>(
    subject: &S,
    effects: &[Effect],
    start: &ModelFile,
    part: Part,
) -> Result<ModelFile> {
    let m = subject.fit(effects, start, part)?;
    let bad: Vec<String> = crate::validate::check_parameters(std::path::Path::new("candidate"), &m)
        .into_iter()
        .map(|f| f.what)
        .collect();
    if bad.is_empty() {
        Ok(m)
    } else {
        Err(crate::Error::NoConvergence(format!(
            "the fit ended outside the physical range: {}",
            bad.join("; ")
        )))
    }
}

/// [`sound_fit`] from the model's own parameters; when that does not reach the noise
/// floor and the parent sits against a bound of its parameters (a zero standard error: the
/// missing effect pushed it into a corner), also from the rig's nominal values, keeping
/// the fit with the lower chi^2.
fn best_fit<S: Subject + ?Sized>(
    subject: &S,
    effects: &[Effect],
    start: &ModelFile,
    part: Part,
) -> Result<ModelFile> {
    let first = sound_fit(subject, effects, start, part);
    let at_floor = |m: &ModelFile| {
        let (r, f) = (&m.metrics.rmse, &m.metrics.noise_floor);
        r.force_n <= 1.2 * f.force_n
            && r.pressure_kpa
                .zip(f.pressure_kpa)
                .is_none_or(|(r, f)| r <= 1.2 * f)
    };
    let cornered = start
        .parameters
        .values()
        .any(|p| !(p.stderr > 1e-9 * p.value.abs()));
    if !cornered || first.as_ref().is_ok_and(at_floor) {
        return first;
    }
    let mut nominal = ModelFile::new(start.kind, &start.model, vec![], start.rig.clone());
    // the user effects stay, from their declared starts
    crate::fit::user_terms::UserTerms::of_model_file(start)?.store(&mut nominal);
    match (first, sound_fit(subject, effects, &nominal, part)) {
        (Ok(a), Ok(b)) => Ok(if b.metrics.chi2 < a.metrics.chi2 {
            b
        } else {
            a
        }),
        (Ok(a), Err(_)) => Ok(a),
        (Err(_), Ok(b)) => Ok(b),
        (Err(e), Err(_)) => Err(e),
    }
}

/// Why a fitted candidate does not earn its parameters, or `None` when it does: it must
/// beat [`BIC_THRESHOLD`], cut a channel's RMSE by [`MIN_RMSE_CUT`] and not do worse on
/// held-out data, unless the model is at the noise floor already.
fn why_not(base: &Baseline, f: &Fitted, rmse: &Channels, delta_bic: f64) -> Option<String> {
    let cut = relative_cut(&base.rmse, rmse, &base.floor);
    if base.analysis.at_noise_floor {
        Some("the residual is already at the noise floor".to_string())
    } else if delta_bic <= BIC_THRESHOLD {
        Some(format!(
            "BIC drops by only {delta_bic:.1} (threshold {BIC_THRESHOLD})"
        ))
    } else if cut < MIN_RMSE_CUT {
        Some(format!(
            "cuts the RMSE by only {:.1} % (needs {:.0} %)",
            100.0 * cut,
            100.0 * MIN_RMSE_CUT
        ))
    } else if let (Some(h), Some(b)) = (f.heldout, base.held) {
        (h > b * 0.97).then(|| format!("does not help on held-out data ({h:.3} against {b:.3})"))
    } else {
        None
    }
}

/// Score a candidate's fit (or its failure) against the baseline.
fn score(
    base: &Baseline,
    name: String,
    builtin: Option<Effect>,
    ev: String,
    fitted: Result<Fitted>,
) -> Candidate {
    let f = match fitted {
        Ok(f) => f,
        Err(e) => {
            return Candidate {
                effect: name,
                builtin,
                rmse: base.rmse.clone(),
                delta_bic: f64::NEG_INFINITY,
                heldout: None,
                parameters: BTreeMap::new(),
                evidence: ev,
                earns: false,
                why_not: Some(format!("the fit with it failed: {e}")),
                model: None,
            }
        }
    };
    let rmse = channels(&f.eval);
    let k = f.model.parameters.len() + f.model.nuisance.len() + f.extra_params;
    let delta_bic = base.bic - stats::bic(f.eval.chi2(), k, f.eval.n());
    let why_not = why_not(base, &f, &rmse, delta_bic);
    let fitted: Vec<String> = f
        .parameters
        .iter()
        .map(|(k, p)| {
            format!("{k} = {:.4} {}", p.value, p.unit)
                .trim_end()
                .to_string()
        })
        .collect();
    let ev = if fitted.is_empty() {
        ev
    } else {
        format!("{ev} (fitted {})", fitted.join(", "))
    };
    Candidate {
        effect: name,
        builtin,
        rmse,
        delta_bic,
        heldout: f.heldout,
        parameters: f.parameters,
        evidence: ev,
        earns: why_not.is_none(),
        why_not,
        model: Some(f.model),
    }
}

/// The model plus the catalogue effect `effect`, fitted on all data and on the training half.
fn fit_builtin<S: Subject + ?Sized>(
    subject: &S,
    model: &ModelFile,
    hold: bool,
    effect: Effect,
) -> Result<Fitted> {
    let mut effects = model.effects.clone();
    effects.push(effect);
    effects.sort();
    let m = best_fit(subject, &effects, model, Part::All)?;
    let eval = subject.evaluate(&m, Part::All)?;
    let heldout = if hold {
        best_fit(subject, &effects, model, Part::Train)
            .and_then(|mt| subject.evaluate(&mt, Part::Test))
            .ok()
            .map(|e| normalised_rms(&e))
    } else {
        None
    };
    let parameters = effect
        .params(subject.kind())
        .iter()
        .filter_map(|s| {
            m.parameters
                .get(s.name)
                .map(|p| (s.name.to_string(), p.clone()))
        })
        .collect();
    Ok(Fitted {
        model: m,
        eval,
        extra_params: 0,
        parameters,
        heldout,
    })
}

/// `model` with a data-driven start of `effect`'s parameters ([`crate::fit::user_start`])
/// among its parameters, from the residuals of `e` (the model's evaluation) and the start
/// `given`; its standard error the declared range (a start, known to that).
pub fn seed_user_start(
    model: &mut ModelFile,
    effect: &crate::effect_file::UserEffect,
    e: &Evaluation,
    given: &[f64],
) {
    let has_p = e.pressure_noise.is_finite() && e.pressure_noise > 0.0;
    let r = crate::fit::user_start::Residuals {
        vars: &e.physical,
        force: &e.force_residual,
        sigma_f: e.force_noise.max(1e-12),
        pressure: if has_p { &e.pressure_residual } else { &[] },
        sigma_p: e.pressure_noise,
    };
    let u = crate::fit::user_start::data_driven(effect, &r, given);
    for (p, v) in effect.params.iter().zip(u) {
        model.parameters.insert(
            p.name.clone(),
            ParamOwned {
                value: v,
                stderr: p.upper - p.lower,
                unit: p.unit.clone(),
            },
        );
    }
}

/// The model plus the user effect `effect` (with its record), fitted as a term of the
/// kind's own problem ([`crate::fit::user_terms`]) on all data and on the training half,
/// after a check that its term is defined at every sample at its start.
fn fit_user_effect<S: Subject + ?Sized>(
    subject: &S,
    model: &ModelFile,
    base: &Baseline,
    effect: &crate::effect_file::UserEffect,
    record: &crate::effect_file::record::Record,
) -> Result<Fitted> {
    let u: Vec<f64> = effect.params.iter().map(|p| p.start).collect();
    let (force, pressure) = (
        super::custom::terms(effect, &base.eval, &u),
        super::custom::pressure_terms(effect, &base.eval, &u),
    );
    super::defined::check_terms(effect, &base.eval, &u, &force, &pressure)?;
    let mut start = model.clone();
    crate::fit::user_terms::UserTerms::of_model_file(model)?
        .and(effect, record)
        .store(&mut start);
    seed_user_start(&mut start, effect, &base.eval, &u);
    let m = best_fit(subject, &model.effects, &start, Part::All)?;
    let eval = subject.evaluate(&m, Part::All)?;
    let heldout = if base.hold {
        best_fit(subject, &model.effects, &start, Part::Train)
            .and_then(|mt| subject.evaluate(&mt, Part::Test))
            .ok()
            .map(|e| normalised_rms(&e))
    } else {
        None
    };
    let parameters = (effect.params.iter())
        .filter_map(|p| {
            m.parameters
                .get(&p.name)
                .map(|v| (p.name.clone(), v.clone()))
        })
        .collect();
    Ok(Fitted {
        extra_params: effect.params.len(),
        model: m,
        eval,
        parameters,
        heldout,
    })
}

/// Every catalogue effect the model lacks and every registered custom effect of its kind,
/// fitted and scored, concurrently (one thread per candidate), in catalogue order. A
/// custom effect whose term is undefined at a sample ([`crate::Error::Undefined`]) is the
/// user's input to mend, not a candidate that failed: that error is returned.
pub(crate) fn candidates<S: Subject + ?Sized>(
    subject: &S,
    model: &ModelFile,
    registry: &Registry,
    base: &Baseline,
) -> Result<Vec<Candidate>> {
    let undefined = std::sync::Mutex::new(None);
    let kind = subject.kind();
    let ctx = progress::Context::current();
    let missing: Vec<Effect> = Effect::ALL
        .into_iter()
        .filter(|e| e.applies_to(kind) && !model.effects.contains(e))
        .collect();
    let held = crate::effect_file::record::names(model);
    let users: Vec<_> = (registry.users_for(kind))
        .filter(|(e, _)| !held.contains(&e.name))
        .collect();
    let all = std::thread::scope(|s| {
        let mut hs = vec![];
        for &e in &missing {
            let ctx = &ctx;
            hs.push(s.spawn(move || {
                reported(ctx, e.name(), || {
                    let ev = evidence(e, kind, &base.eval);
                    let fitted = fit_builtin(subject, model, base.hold, e);
                    score(base, e.name().to_string(), Some(e), ev, fitted)
                })
            }));
        }
        for &(e, r) in &users {
            let (ctx, undefined) = (&ctx, &undefined);
            hs.push(s.spawn(move || {
                reported(ctx, &e.name, || {
                    let fitted = match fit_user_effect(subject, model, base, e, r) {
                        Err(err @ crate::Error::Undefined { .. }) => {
                            let said = crate::Error::Data(err.to_string());
                            let mut first = undefined.lock().expect("no thread panicked");
                            first.get_or_insert(err);
                            Err(said)
                        }
                        other => other,
                    };
                    score(base, e.name.clone(), None, e.evidence(&base.eval), fitted)
                })
            }));
        }
        hs.into_iter()
            .map(|h| h.join().expect("candidate fit thread"))
            .collect::<Vec<_>>()
    });
    match undefined.into_inner().expect("no thread panicked") {
        Some(e) => Err(e),
        None => Ok(all),
    }
}

/// Fit and score one candidate under the caller's progress context, as task `effect`,
/// reporting its start and its result.
fn reported(
    ctx: &progress::Context,
    effect: &str,
    fit_and_score: impl FnOnce() -> Candidate,
) -> Candidate {
    ctx.with_task(effect).enter(|| {
        progress::emit(&progress::Event::CandidateStarted { effect });
        let started = std::time::Instant::now();
        let c = fit_and_score();
        progress::emit(&progress::Event::CandidateFinished {
            effect,
            elapsed: started.elapsed(),
            earns: c.earns,
            delta_bic: c.delta_bic,
            rmse_force_n: c.rmse.force_n,
            why_not: c.why_not.as_deref(),
        });
        c
    })
}
