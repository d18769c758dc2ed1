//! The diagnosis itself (issue 5): analyse the residual, fit every missing effect of the
//! catalogue as the model plus that effect, score each by the drop in BIC and by the error
//! on held-out data, rank them and recommend one or none (PHYSICS.md section 7).

use super::custom::{fit_custom, param_table, terms, CustomEffect, Registry};
use super::evidence::evidence;
use super::residuals::{self, Peak, Whiteness};
use super::subject::{Evaluation, Part, Subject};
use crate::model::Effect;
use crate::modelfile::{Channels, ModelFile, ParamOwned};
use crate::progress;
use crate::stats;
use crate::Result;
use std::collections::BTreeMap;

/// An effect earns its parameter only when it beats the model by this many BIC points...
pub const BIC_THRESHOLD: f64 = 10.0;
/// ... and cuts its channel's RMSE by at least this fraction (PHYSICS.md section 7: 10 %).
pub const MIN_RMSE_CUT: f64 = 0.10;
/// A residual within this factor of its noise floor is at the noise floor.
pub const AT_FLOOR: f64 = 1.10;
/// The progress task of the model's own fit on the training half, before the candidates.
pub const HELD_OUT_TASK: &str = "model, held-out half";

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

/// Correlation of the residual with one physical variable.
#[derive(Debug, Clone, serde::Serialize)]
pub struct VariableCorrelation {
    /// the variable
    pub variable: String,
    /// Pearson r of the force residual with it
    pub r: f64,
    /// the 95 % band of a white residual, allowing for its autocorrelation
    pub band: f64,
}

/// Step 1: what the residual looks like.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Analysis {
    /// is it white?
    pub whiteness: Whiteness,
    /// correlation with the variables effects act through
    pub correlations: Vec<VariableCorrelation>,
    /// the residual spectrum's strongest peaks
    pub peaks: Vec<Peak>,
    /// every channel within [`AT_FLOOR`] of its noise floor
    pub at_noise_floor: bool,
}

/// The whole diagnosis.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Diagnosis {
    /// the model's RMSE on this data
    pub rmse: Channels,
    /// noise floors from the data
    pub noise_floor: Channels,
    /// the model's BIC on this data
    pub bic: f64,
    /// normalised RMS residual on held-out data, without any new effect
    pub heldout: Option<f64>,
    /// residual analysis
    pub analysis: Analysis,
    /// candidates, best first
    pub candidates: Vec<Candidate>,
    /// the effect to add (its name), or none
    pub recommended: Option<String>,
    /// the verdict in a sentence or two
    pub verdict: String,
    /// isolated samples that stand out of the noise, with the share of the excess they carry
    pub outliers: super::outliers::Outliers,
    /// the residual's signature: the named terms that explain its excess error
    pub signature: super::signature::Signature,
}

fn channels(e: &Evaluation) -> Channels {
    Channels {
        force_n: stats::rmse(&e.force_residual),
        pressure_kpa: (!e.pressure_residual.is_empty()).then(|| stats::rmse(&e.pressure_residual)),
    }
}

fn floors(e: &Evaluation) -> Channels {
    Channels {
        force_n: e.force_noise,
        pressure_kpa: e.pressure_noise.is_finite().then_some(e.pressure_noise),
    }
}

fn normalised_rms(e: &Evaluation) -> f64 {
    (e.chi2() / e.n().max(1) as f64).sqrt()
}

/// The BIC of a model on its evaluation: chi^2 + k ln N, k counting every fitted parameter.
pub fn bic_of(m: &ModelFile, e: &Evaluation) -> f64 {
    stats::bic(e.chi2(), m.parameters.len() + m.nuisance.len(), e.n())
}

/// Step 1: analyse the residual of an evaluation.
pub fn analyse(e: &Evaluation) -> Analysis {
    let r = &e.force_residual;
    let whiteness = residuals::whiteness(r, 50.min(r.len() / 4).max(1));
    // Effective sample count of an autocorrelated residual, for honest correlation bands.
    let acf1 = residuals::autocorrelation(r, 1)
        .first()
        .copied()
        .unwrap_or(0.0)
        .clamp(-0.99, 0.99);
    let n_eff = ((r.len() as f64) * (1.0 - acf1) / (1.0 + acf1)).max(3.0) as usize;
    let band = residuals::correlation_band(n_eff);
    let correlations = e
        .variables
        .iter()
        .map(|v| VariableCorrelation {
            variable: v.name.to_string(),
            r: residuals::correlation(r, &v.values),
            band,
        })
        .collect();
    let spec = residuals::periodogram(r, e.dt, 1.0, 400);
    let peaks = residuals::peaks(&spec, 8.0).into_iter().take(3).collect();
    let ch = channels(e);
    let f = floors(e);
    let at_force = ch.force_n <= AT_FLOOR * f.force_n;
    let at_pressure = match (ch.pressure_kpa, f.pressure_kpa) {
        (Some(r), Some(n)) => r <= AT_FLOOR * n,
        _ => true,
    };
    Analysis {
        whiteness,
        correlations,
        peaks,
        at_noise_floor: at_force && at_pressure,
    }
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

/// Diagnose `model` on the subject's data against the catalogue: steps 1-4 of issue 5.
pub fn diagnose<S: Subject + ?Sized>(subject: &S, model: &ModelFile) -> Result<Diagnosis> {
    diagnose_with(subject, model, &Registry::new())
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
    let nominal = ModelFile::new(start.kind, &start.model, vec![], start.rig.clone());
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

/// [`diagnose`], with the custom effects of `registry` as candidates beside the catalogue's.
pub fn diagnose_with<S: Subject + ?Sized>(
    subject: &S,
    model: &ModelFile,
    registry: &Registry,
) -> Result<Diagnosis> {
    let kind = subject.kind();
    let base_eval = subject.evaluate(model, Part::All)?;
    let base = channels(&base_eval);
    let floor = floors(&base_eval);
    let bic = bic_of(model, &base_eval);
    let analysis = analyse(&base_eval);
    let hold = subject.can_hold_out();
    let ctx = progress::Context::current();
    // A held-out check that cannot be made (the half does not fit) is left out, not fatal.
    let base_held = if hold {
        ctx.with_task(HELD_OUT_TASK).enter(|| {
            sound_fit(subject, &model.effects, model, Part::Train)
                .and_then(|m| subject.evaluate(&m, Part::Test))
                .ok()
                .map(|e| normalised_rms(&e))
        })
    } else {
        None
    };
    let score =
        |name: String, builtin: Option<Effect>, ev: String, fitted: Result<Fitted>| -> Candidate {
            let f = match fitted {
                Ok(f) => f,
                Err(e) => {
                    return Candidate {
                        effect: name,
                        builtin,
                        rmse: base,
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
            let delta_bic = bic - stats::bic(f.eval.chi2(), k, f.eval.n());
            let cut = relative_cut(&base, &rmse, &floor);
            let why_not = if analysis.at_noise_floor {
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
            } else if let (Some(h), Some(b)) = (f.heldout, base_held) {
                (h > b * 0.97)
                    .then(|| format!("does not help on held-out data ({h:.3} against {b:.3})"))
            } else {
                None
            };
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
        };
    let fit_builtin = |effect: Effect| -> Result<Fitted> {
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
            .params(kind)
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
    };
    let fit_user = |effect: &dyn CustomEffect| -> Result<Fitted> {
        let all = fit_custom(subject, effect, model, Part::All)?;
        let heldout = if hold {
            fit_custom(subject, effect, model, Part::Train)
                .ok()
                .and_then(|tr| {
                    let mut test = subject.evaluate(&tr.model, Part::Test).ok()?;
                    let t = terms(effect, &test, &tr.params);
                    for (r, t) in test.force_residual.iter_mut().zip(&t) {
                        *r -= t;
                    }
                    Some(normalised_rms(&test))
                })
        } else {
            None
        };
        let parameters = param_table(effect, &all.params, &all.stderr);
        Ok(Fitted {
            extra_params: all.params.len(),
            model: all.model,
            eval: all.evaluation,
            parameters,
            heldout,
        })
    };
    let missing: Vec<Effect> = Effect::ALL
        .into_iter()
        .filter(|e| e.applies_to(kind) && !model.effects.contains(e))
        .collect();
    let custom: Vec<&dyn CustomEffect> = registry.for_kind(kind).collect();
    let mut candidates: Vec<Candidate> = std::thread::scope(|s| {
        let mut hs = vec![];
        for &e in &missing {
            let (score, fit_builtin, base_eval, ctx) = (&score, &fit_builtin, &base_eval, &ctx);
            hs.push(s.spawn(move || {
                reported(ctx, e.name(), || {
                    score(
                        e.name().to_string(),
                        Some(e),
                        evidence(e, kind, base_eval),
                        fit_builtin(e),
                    )
                })
            }));
        }
        for &c in &custom {
            let (score, fit_user, base_eval, ctx) = (&score, &fit_user, &base_eval, &ctx);
            hs.push(s.spawn(move || {
                reported(ctx, c.name(), || {
                    score(
                        c.name().to_string(),
                        None,
                        c.evidence(base_eval),
                        fit_user(c),
                    )
                })
            }));
        }
        hs.into_iter()
            .map(|h| h.join().expect("candidate fit thread"))
            .collect()
    });
    candidates.sort_by(|a, b| {
        b.earns
            .cmp(&a.earns)
            .then(b.delta_bic.total_cmp(&a.delta_bic))
    });
    let signature = super::signature::signature(&base_eval);
    let (recommended, verdict) = super::verdict::verdict(
        &analysis,
        &candidates,
        &base_eval,
        &signature,
        &base,
        &floor,
    );
    let outliers = super::outliers::find(&base_eval);
    let verdict = outliers.amend(verdict, recommended.is_some());
    Ok(Diagnosis {
        rmse: base,
        noise_floor: floor,
        bic,
        heldout: base_held,
        analysis,
        candidates,
        recommended,
        verdict,
        outliers,
        signature,
    })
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
