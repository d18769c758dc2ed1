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
    let mut candidates = candidates(subject, model, registry, &base);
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
