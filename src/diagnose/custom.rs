//! Effects that are not in the catalogue: an effect file's user effects, registered in a
//! [`Registry`] with the records model files keep of them, are fitted and diagnosed
//! beside the catalogue's effects as terms of the kind's own least-squares problem
//! ([`crate::fit::user_terms`]), by the same solver. [`CustomEffect`] is a user effect's
//! view of an [`Evaluation`]: its terms and partials sample by sample, for the check
//! that a term is defined at every sample and for its evidence sentence.

use super::subject::Evaluation;
use crate::dataset::Kind;

pub use crate::effect_file::CustomParam;

/// A physical effect outside the catalogue: `measured force = model + term(sample, params)`
/// and `measured tank pressure = model + pressure_term(sample, params)`.
pub trait CustomEffect: Send + Sync {
    /// Its stable name, as `diagnose` prints it.
    fn name(&self) -> &str;
    /// Whether it applies to logs of this kind.
    fn applies_to(&self, kind: Kind) -> bool;
    /// Its parameters, with units, bounds and start values.
    fn params(&self) -> Vec<CustomParam>;
    /// The term it adds to the measured force at sample `i` of `e` (N); `e`'s variables
    /// (direction, speed, d, pressure, time, ...) are what it may act through.
    fn term(&self, e: &Evaluation, i: usize, params: &[f64]) -> f64;
    /// `d term / d params` at sample `i`; `None` (the default) uses central differences.
    fn jacobian(&self, _e: &Evaluation, _i: usize, _params: &[f64]) -> Option<Vec<f64>> {
        None
    }
    /// Whether it adds a term to the tank-pressure channel (the default: no).
    fn acts_on_pressure(&self) -> bool {
        false
    }
    /// The term it adds to the measured tank pressure at sample `i`, kPa (default 0).
    fn pressure_term(&self, _e: &Evaluation, _i: usize, _params: &[f64]) -> f64 {
        0.0
    }
    /// `d pressure_term / d params` at sample `i`; `None` (the default) uses central
    /// differences.
    fn pressure_jacobian(&self, _e: &Evaluation, _i: usize, _params: &[f64]) -> Option<Vec<f64>> {
        None
    }
    /// Why its term (`pressure`: its pressure term) is NaN or infinite at sample `i` of
    /// `e`: the values it fails on and a guard that keeps it defined; `None` (the
    /// default) has nothing to add to the sample's variables.
    fn why_undefined(
        &self,
        _e: &Evaluation,
        _i: usize,
        _params: &[f64],
        _pressure: bool,
    ) -> Option<String> {
        None
    }
    /// Its terms (`pressure`: its pressure terms) over every sample of `e` at once, where
    /// a term depends on the samples before it (an effect with states); `None` (the
    /// default): sample by sample through [`CustomEffect::term`].
    fn along(&self, _e: &Evaluation, _params: &[f64], _pressure: bool) -> Option<Vec<f64>> {
        None
    }
    /// One line of evidence for it in the residual of a model without it.
    fn evidence(&self, e: &Evaluation) -> String {
        let _ = e;
        format!("{}: a user-defined effect", self.name())
    }
}

/// The custom effects `diagnose` considers beside the catalogue.
#[derive(Default)]
pub struct Registry {
    /// an effect file's effects, fitted as terms of the kind's own problem
    /// ([`crate::fit::user_terms`]), each with its model-file record
    user: Vec<(
        crate::effect_file::UserEffect,
        crate::effect_file::record::Record,
    )>,
}

impl Registry {
    /// An empty registry.
    pub fn new() -> Registry {
        Registry::default()
    }
    /// Register a user effect of the effect file `file`, recorded in model files as
    /// `label`: it is fitted by the kind's own solver, beside the model's parameters.
    pub fn register_user(
        &mut self,
        e: crate::effect_file::UserEffect,
        file: &crate::effect_file::EffectFile,
        label: &str,
    ) -> &mut Registry {
        let r = crate::effect_file::record::Record::of(&e, file, label);
        self.user.push((e, r));
        self
    }
    /// The registered user effects that apply to `kind`, with their records.
    pub fn users_for(
        &self,
        kind: Kind,
    ) -> impl Iterator<
        Item = &(
            crate::effect_file::UserEffect,
            crate::effect_file::record::Record,
        ),
    > {
        self.user
            .iter()
            .filter(move |(e, _)| e.kinds.contains(&kind))
    }
}

/// The terms of `effect` at `params` over the samples of `e`.
pub fn terms(effect: &dyn CustomEffect, e: &Evaluation, params: &[f64]) -> Vec<f64> {
    if let Some(t) = effect.along(e, params, false) {
        return t;
    }
    (0..e.force_residual.len())
        .map(|i| effect.term(e, i, params))
        .collect()
}

/// The pressure terms of `effect` at `params` over the pressure samples of `e`, kPa
/// (empty when it acts on the force only or `e` scores no pressure).
pub fn pressure_terms(effect: &dyn CustomEffect, e: &Evaluation, params: &[f64]) -> Vec<f64> {
    if !effect.acts_on_pressure() {
        return vec![];
    }
    if let Some(t) = effect.along(e, params, true) {
        return t;
    }
    (0..e.pressure_residual.len())
        .map(|i| effect.pressure_term(e, i, params))
        .collect()
}
