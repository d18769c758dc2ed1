//! The diagnosis itself (issue 5): analyse the residual, fit every missing effect of the
//! catalogue as the model plus that effect, score each by the drop in BIC and by the error
//! on held-out data, rank them and recommend one or none (PHYSICS.md section 7).

pub use super::candidate::Candidate;
use super::candidate::{candidates, channels, floors, Baseline};
use super::custom::Registry;
use super::residuals::{self, Peak, Whiteness};
use super::subject::{Evaluation, Subject};
use crate::modelfile::{Channels, ModelFile};
use crate::stats;
use crate::Result;

/// An effect earns its parameter only when it beats the model by this many BIC points...
pub const BIC_THRESHOLD: f64 = 10.0;
/// ... and cuts its channel's RMSE by at least this fraction (PHYSICS.md section 7: 10 %).
pub const MIN_RMSE_CUT: f64 = 0.10;
/// A residual within this factor of its noise floor is at the noise floor.
pub const AT_FLOOR: f64 = 1.10;
/// The progress task of the model's own fit on the training half, before the candidates.
pub const HELD_OUT_TASK: &str = "model, held-out half";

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
    let peaks = residuals::refined_peaks(r, e.dt, (1.0, 400), 8.0, 3);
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

/// Diagnose `model` on the subject's data against the catalogue: steps 1-4 of issue 5.
pub fn diagnose<S: Subject + ?Sized>(subject: &S, model: &ModelFile) -> Result<Diagnosis> {
    diagnose_with(subject, model, &Registry::new())
}

/// [`diagnose`], with the custom effects of `registry` as candidates beside the catalogue's.
pub fn diagnose_with<S: Subject + ?Sized>(
    subject: &S,
    model: &ModelFile,
    registry: &Registry,
) -> Result<Diagnosis> {
    let base = Baseline::of(subject, model)?;
    let mut candidates = candidates(subject, model, registry, &base)?;
    candidates.sort_by(|a, b| {
        b.earns
            .cmp(&a.earns)
            .then(b.delta_bic.total_cmp(&a.delta_bic))
    });
    let signature = super::signature::signature(&base.eval);
    let (recommended, verdict) = super::verdict::verdict(
        subject.kind(),
        &base.analysis,
        &candidates,
        &base.eval,
        &signature,
        &base.rmse,
        &base.floor,
    );
    let (recommended, verdict) = match not_at_its_optimum(subject.kind(), &base, model, &candidates)
    {
        Some(refit) => (None, refit),
        None => (recommended, verdict),
    };
    // the recommended candidate's evidence, read with its own fit where the parent's
    // residual alone would argue against it
    let verdict = super::evidence::own_fit::square(
        subject.kind(),
        recommended.as_deref(),
        &mut candidates,
        &base.eval,
        model,
        verdict,
    );
    let outliers = super::outliers::find(&base.eval);
    let verdict = outliers.amend(verdict, recommended.is_some());
    Ok(Diagnosis {
        rmse: base.rmse,
        noise_floor: base.floor,
        bic: base.bic,
        heldout: base.held,
        analysis: base.analysis,
        candidates,
        recommended,
        verdict,
        outliers,
        signature,
    })
}

/// A candidate that reaches below this share of the model's own force RMSE with its
/// effect switched off marks the model as not at its optimum ([`not_at_its_optimum`]).
const STUCK_SHARE: f64 = 0.5;

/// "refit first", when the model file is not at the optimum of its own effects: a
/// candidate fitted from the file's values ends with its effect's every parameter at the
/// value that switches it off (within 3 standard errors, or 1e-3 of its nominal
/// magnitude), so the model plus an effect that does nothing, yet its force RMSE is
/// below [`STUCK_SHARE`] of the file's: the extra dimension led the solver out of the
/// file's basin. Candidates fitted from such a file measure its basin, not their effect,
/// so a refit comes before any effect is added.
fn not_at_its_optimum(
    kind: crate::dataset::Kind,
    base: &Baseline,
    model: &ModelFile,
    cands: &[Candidate],
) -> Option<String> {
    let off = |c: &Candidate| {
        let specs = c.builtin.map_or(&[][..], |e| e.params(kind));
        !specs.is_empty()
            && specs.iter().all(|sp| {
                c.parameters.get(sp.name).is_some_and(|p| {
                    (p.value - sp.baseline).abs() <= (3.0 * p.stderr).max(1e-3 * sp.nominal.abs())
                })
            })
    };
    let c = cands.iter().find(|c| {
        c.model.is_some() && c.rmse.force_n < STUCK_SHARE * base.rmse.force_n && off(c)
    })?;
    let shown: Vec<String> = c
        .parameters
        .iter()
        .map(|(n, p)| format!("{n} = {:.4} ± {:.1e}", p.value, p.stderr))
        .collect();
    let effects: Vec<&str> = model.effects.iter().map(|e| e.name()).collect();
    let mut with = if effects.is_empty() {
        String::new()
    } else {
        format!(" --effects {}", effects.join(","))
    };
    if kind == crate::dataset::Kind::Pump && model.model != "boyle" {
        with = format!(" --model {}{with}", model.model);
    }
    Some(format!(
        "refit first: this model file is not at the optimum of its own effects; with {} added and fitted to nothing ({}) it reaches a force RMSE of {:.4} N against the file's {:.4} N; refit from the rig's values (`sysid fit-{} DATASET{with}`), then diagnose that",
        c.effect,
        shown.join(", "),
        c.rmse.force_n,
        base.rmse.force_n,
        kind.name()
    ))
}
