//! One entry for every kind's fit: [`fit`] the logs of one kind in a data set as a
//! [`FitRequest`] says (the catalogue effects, the parent, the user effects, the loss,
//! the solver and the intervals), to a model file ready to write; and [`subject`], the
//! same kind's diagnosis subject. The three fitters (`fit::pump`, `fit::actuator`,
//! `fit::transient`) keep their own options; this is where the parent link, the start
//! from it and the user effects are the same for all three.

use crate::dataset::{ActuatorLog, Dataset, Excluded, Kind, PumpLog, TransientLog};
use crate::diagnose::Subject;
use crate::effect_file::{EffectFile, UserEffect};
use crate::fit::actuator::fit_actuator;
pub use crate::fit::parent::{worse_than_parent, Range, Worse, CLEARLY_LOWER};
use crate::fit::pump::{fit_pump, PumpModelKind};
use crate::fit::transient::fit_transient;
use crate::fit::user_terms::UserTerms;
use crate::fit::FitOptions;
use crate::fit::{IntervalMethod, Loss, Solver, Start};
use crate::model::Effect;
use crate::modelfile::ModelFile;
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// What one kind's fit takes beyond what every kind's does.
#[derive(Debug, Clone, Default)]
pub enum KindOptions {
    /// the pump: which model (Boyle's law or the paper's stage-wise polynomials)
    Pump(PumpModelKind),
    /// the actuator: nothing more
    #[default]
    Actuator,
    /// the transient: normalise each log by `F_static(d_hold)` of this actuator model
    /// file (its path, as the model file records it) instead of its plateau
    Transient(Option<(PathBuf, ModelFile)>),
}

/// The user effects of a fit and the effect file they come from.
#[derive(Debug, Clone, Copy)]
pub struct UserEffects<'a> {
    /// the effects, the parent's first and then the added ones
    pub effects: &'a [&'a UserEffect],
    /// the checked file that declares them
    pub file: &'a EffectFile,
    /// the file's path as model files record it
    pub label: &'a str,
}

/// A fit of one kind, as the `fit-*` commands and the refits of `validate` ask for it.
#[derive(Debug, Clone, Default)]
pub struct FitRequest<'a> {
    /// the catalogue effects of the new model ([`catalogue_effects`])
    pub effects: Vec<Effect>,
    /// the parent: its path and its model file; the fit starts from its values and
    /// records it
    pub parent: Option<(&'a Path, &'a ModelFile)>,
    /// user effects fitted beside the model, if any
    pub user: Option<UserEffects<'a>>,
    /// the loss minimised
    pub loss: Loss,
    /// the least-squares solver; None is the kind's default ([`Solver::default_for`])
    pub solver: Option<Solver>,
    /// how the 95 % intervals are computed
    pub intervals: IntervalMethod,
    /// what the kind's fitter takes beyond these
    pub options: KindOptions,
}

/// Fit the data set's logs of `kind` as `req` asks: the kind's fitter started from the
/// parent's values (the rig's nominal ones without a parent), the user effects as terms
/// of the same problem ([`crate::fit::user_terms`]). The model file records the parent,
/// the data it was fitted from and the flagged-rows policy; it is not yet written.
///
/// With a parent the fit also starts from the rig's nominal values (the user effects'
/// parameters from the same start as the first fit's) and keeps that optimum when its
/// `chi^2` ends lower by more than [`CLEARLY_LOWER`] (its model file's `solver` line says
/// so). A parent fitted without an effect the data hold has bent its
/// other parameters to stand in for it (a tank volume at its bound for a leak): from
/// there the solver can settle in another basin than the one the model with the effect
/// has its optimum in (a pump's geometry at its bounds, 11x the noise floor, where the
/// rig's start reaches the floor).
///
/// The parent's per-log values are matched to the data set's logs first
/// ([`crate::modelfile::per_log::for_dataset`]), and the new file records every path
/// under the data set's root ([`crate::modelfile::per_log::record_under_root`]).
pub fn fit(kind: Kind, ds: &Dataset, req: &FitRequest<'_>) -> Result<ModelFile> {
    let keyed = match req.parent {
        Some((_, m)) => Some(crate::modelfile::per_log::for_dataset(m, ds)?.0),
        None => None,
    };
    let req = &FitRequest {
        parent: req.parent.zip(keyed.as_ref()).map(|((p, _), m)| (p, m)),
        ..req.clone()
    };
    let mut file = fit_logs(kind, ds, req)?;
    crate::modelfile::per_log::record_under_root(&mut file, &ds.root)?;
    Ok(file)
}

/// [`fit`] with the parent's values keyed by the logs' paths as given.
fn fit_logs(kind: Kind, ds: &Dataset, req: &FitRequest<'_>) -> Result<ModelFile> {
    let solver = req.solver.unwrap_or(Solver::default_for(kind));
    let seeded;
    // without a parent: the user effects' data-driven start, from the model without them
    let mut first = None;
    // the logs are read once: for the start's check and for the fits
    let mut read = None;
    let req = &match (req.parent, req.user) {
        (Some((path, parent)), Some(user)) => {
            let logs = read.insert(Logs::read(kind, ds)?);
            seeded = defined_at_start(logs, ds, solver, parent, user.effects)?;
            FitRequest {
                parent: Some((path, &seeded)),
                ..req.clone()
            }
        }
        (None, Some(user)) if !user.effects.is_empty() => {
            let logs = read.insert(Logs::read(kind, ds)?);
            first = start_without_parent(logs, ds, req, solver, user.effects)?;
            req.clone()
        }
        _ => req.clone(),
    };
    let terms = user_terms(kind, req)?;
    let logs = match read {
        Some(logs) => logs,
        None => Logs::read(kind, ds)?,
    };
    let fit_from = |from_parent, intervals| {
        let start = Starts {
            from_parent,
            without_parent: first.as_ref(),
        };
        fit_kind(&logs, ds, req, &terms, solver, start, intervals)
    };
    let mut file = fit_from(true, req.intervals)?;
    if req.parent.is_some() {
        // the alternative without intervals; refitted with them only when it wins
        if let Ok(alt) = fit_from(false, IntervalMethod::None) {
            let (from_parent, from_rig) = (file.metrics.chi2, alt.metrics.chi2);
            if from_rig < from_parent * (1.0 - CLEARLY_LOWER) {
                file = match req.intervals {
                    IntervalMethod::None => alt,
                    i => fit_from(false, i)?,
                };
                file.metrics.solver = format!(
                    "{}; started from the rig's nominal values, which ended lower than the parent's (chi^2 {from_rig:.6e} against {from_parent:.6e})",
                    file.metrics.solver
                );
            }
        }
    }
    file.exclude_flags = Some(ds.flagged.exclude.clone());
    terms.store(&mut file);
    if !terms.is_empty() {
        no_worse_than_parent(&file, req.parent, &terms)?;
    }
    Ok(file)
}

/// Every user effect's terms defined at every sample of the parent's evaluation at the
/// effect's start (the parent's values where it has them, else the declared starts), or
/// [`Error::Undefined`] (exit 2) naming the log, the line, the values and a guard; then
/// the parent with a data-driven start of each effect it does not hold
/// ([`crate::fit::user_start`]) among its parameters, where it has none of its own.
fn defined_at_start(
    logs: &Logs,
    ds: &Dataset,
    solver: Solver,
    parent: &ModelFile,
    effects: &[&UserEffect],
) -> Result<ModelFile> {
    let mut seeded = parent.clone();
    if effects.is_empty() {
        return Ok(seeded);
    }
    let (subject, _) = subject_of(logs.clone(), ds, solver);
    let e = subject.evaluate(parent, crate::diagnose::Part::All)?;
    for &effect in effects {
        let u: Vec<f64> = (effect.params.iter())
            .map(|p| parent.value(&p.name).unwrap_or(p.start))
            .collect();
        let force = crate::diagnose::custom::terms(effect, &e, &u);
        let pressure = crate::diagnose::custom::pressure_terms(effect, &e, &u);
        crate::diagnose::defined::check_terms(effect, &e, &u, &force, &pressure)?;
        if effect
            .params
            .iter()
            .all(|p| parent.value(&p.name).is_none())
        {
            crate::diagnose::seed_user_start(&mut seeded, effect, &e, &u);
        }
    }
    Ok(seeded)
}

/// Without a parent, the user effects' start: the model with the request's catalogue
/// effects alone fitted first (from the rig's nominal values, no intervals), each user
/// effect's terms checked to be defined at its declared start on that model's
/// evaluation, and a data-driven start of its parameters from that model's residuals
/// ([`crate::fit::user_start`]), kept where it costs less than the declared start there.
/// None when that first fit fails: the user effects then start where they are declared.
///
/// The same start a refit from a parent gets ([`defined_at_start`]): a declared start far
/// from the data (a Stribeck `v_s` of 1 against 4 mm/s) leaves the solver in a valley
/// where the friction's parameters barely change the model, and it pays 4-5 catalogue
/// fits' time to leave it (docs/PERFORMANCE.md).
fn start_without_parent(
    logs: &Logs,
    ds: &Dataset,
    req: &FitRequest<'_>,
    solver: Solver,
    effects: &[&UserEffect],
) -> Result<Option<ModelFile>> {
    let without = FitRequest {
        user: None,
        ..req.clone()
    };
    let none = Starts {
        from_parent: false,
        without_parent: None,
    };
    let nothing = UserTerms::default();
    match fit_kind(
        logs,
        ds,
        &without,
        &nothing,
        solver,
        none,
        IntervalMethod::None,
    ) {
        Ok(model) => defined_at_start(logs, ds, solver, &model, effects).map(Some),
        Err(_) => Ok(None),
    }
}

/// A fit with user effects is written only when it is no worse than its parent: it met
/// the solver's convergence test, its `chi^2` is not above the parent's on the same
/// samples (by more than [`CLEARLY_LOWER`], the pump's weights move with the model), and
/// none of the user effects' parameters ends on a bound of its declared range
/// ([`worse_than_parent`]). Otherwise [`Error::NoConvergence`] (exit 1) says which, and
/// what to try.
fn no_worse_than_parent(
    file: &ModelFile,
    parent: Option<(&Path, &ModelFile)>,
    terms: &UserTerms,
) -> Result<()> {
    let ranges: Vec<Range> = terms
        .params()
        .iter()
        .map(|p| Range {
            name: p.name.clone(),
            lower: p.lower,
            upper: p.upper,
            near: 1e-4 * (p.upper - p.lower),
        })
        .collect();
    let Some(worse) = worse_than_parent(file, parent.map(|(_, m)| m), &ranges) else {
        return Ok(());
    };
    Err(Error::NoConvergence(match worse {
        Worse::NotConverged(solver) => format!(
            "the solver stopped without meeting its convergence test ({solver}), so no model file was written: try other starts (start, min, max) in the effect file, or fewer parameters"
        ),
        Worse::OnBound { name, value, range } => format!(
            "the user parameter `{name}` ended on a bound of its declared range ({value} {} in [{}, {}]), so no model file was written: the formula cannot fit these data inside that range; widen it in the effect file if the physics allows, or reconsider the formula",
            (terms.params().iter())
                .find(|p| p.name == name)
                .map_or("", |p| p.unit.as_str()),
            range.lower,
            range.upper
        ),
        Worse::Costlier { new, old } => format!(
            "the fit with the user effects ends worse than its parent {} (chi^2 {new:.6e} against {old:.6e}, force RMSE {:.4} against {:.4} N), so no model file was written: the solver settled away from the parent's optimum; try the effect's declared starts near the values that switch it off, or another formula",
            parent.map_or(String::new(), |(p, _)| p.display().to_string()),
            file.metrics.rmse.force_n,
            parent.map_or(f64::NAN, |(_, m)| m.metrics.rmse.force_n)
        ),
    }))
}

/// `user` as terms of `kind`'s problem beside the catalogue's `effects`, each checked to
/// apply to `kind` and to name no parameter of the model's own: what a rig fit gives each
/// kind ([`crate::fit::rig`]).
pub fn user_terms_of(kind: Kind, effects: &[Effect], user: UserEffects<'_>) -> Result<UserTerms> {
    let req = FitRequest {
        effects: effects.to_vec(),
        user: Some(user),
        ..FitRequest::default()
    };
    user_terms(kind, &req)
}

/// The user effects of `req` as terms of the kind's problem, each checked to apply to
/// `kind` and to name no parameter of the model's own.
fn user_terms(kind: Kind, req: &FitRequest<'_>) -> Result<UserTerms> {
    let Some(user) = req.user.filter(|u| !u.effects.is_empty()) else {
        return Ok(UserTerms::default());
    };
    let own: Vec<&str> = req
        .effects
        .iter()
        .flat_map(|e| e.params(kind).iter().map(|p| p.name))
        .chain(
            match kind {
                Kind::Pump => ["V_t", "bore1", "bore2", "l2", "l1"].as_slice(),
                Kind::Actuator => ["V_t", "bore"].as_slice(),
                Kind::Transient => ["k1", "k2", "k3", "F_ref"].as_slice(),
            }
            .iter()
            .copied(),
        )
        .collect();
    for e in user.effects {
        if !e.kinds.contains(&kind) {
            return Err(Error::Data(format!(
                "user effect `{}` does not apply to {} logs (its kinds: {})",
                e.name,
                kind.name(),
                e.kinds
                    .iter()
                    .map(|k| k.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        if let Some(p) = e.params.iter().find(|p| own.contains(&p.name.as_str())) {
            return Err(Error::Data(format!(
                "user effect `{}`: its parameter `{}` has the name of one of the model's own ({}); rename it in {}",
                e.name,
                p.name,
                own.join(", "),
                user.file.path.display()
            )));
        }
    }
    Ok(UserTerms::of_file(
        user.effects.iter().copied(),
        user.file,
        user.label,
    ))
}

/// One kind's logs of a data set, read once for the check of the user effects' start
/// and both starts of [`fit`].
#[derive(Clone)]
enum Logs {
    Pump(Vec<PumpLog>),
    Actuator(Vec<ActuatorLog>),
    Transient(Vec<TransientLog>),
}

impl Logs {
    fn read(kind: Kind, ds: &Dataset) -> Result<Logs> {
        Ok(match kind {
            Kind::Pump => Logs::Pump(ds.pump_logs()?),
            Kind::Actuator => Logs::Actuator(ds.actuator_logs()?),
            Kind::Transient => Logs::Transient(ds.transient_logs()?),
        })
    }

    fn kind(&self) -> Kind {
        match self {
            Logs::Pump(_) => Kind::Pump,
            Logs::Actuator(_) => Kind::Actuator,
            Logs::Transient(_) => Kind::Transient,
        }
    }
}

/// Where [`fit_kind`] starts.
#[derive(Clone, Copy)]
struct Starts<'a> {
    /// from the parent's values (when the request has a parent), else the rig's nominal
    from_parent: bool,
    /// without a parent: a model whose user effects' values the user effects start from
    /// ([`start_without_parent`]), recorded as no parent
    without_parent: Option<&'a ModelFile>,
}

/// The kind's fitter on its logs, started from the parent's values (`from_parent`, when
/// `req` has one) or from the rig's nominal ones, the parent recorded either way;
/// `intervals` as given. The user effects' parameters start from the parent's values
/// either way (the data-driven start [`fit`] puts there, [`crate::fit::user_start`]),
/// or without a parent from `without_parent`'s: the rig's start is for the model's own
/// parameters, and a user effect's declared start can lie far from the data (a Stribeck
/// `v_s` of 1 against 4 mm/s took the solver 86 evaluations, its data-driven start 31).
fn fit_kind(
    logs: &Logs,
    ds: &Dataset,
    req: &FitRequest<'_>,
    user: &UserTerms,
    solver: Solver,
    starts: Starts<'_>,
    intervals: IntervalMethod,
) -> Result<ModelFile> {
    let own = |name: &String| user.params().iter().any(|u| u.name == *name);
    // the parent recorded, its values only when started from them
    let start = |values: fn(&ModelFile, Option<&Path>) -> Start| match req.parent {
        Some((p, m)) => {
            let s = values(m, Some(p));
            Some(if starts.from_parent {
                s
            } else {
                Start {
                    parameters: s.parameters.into_iter().filter(|(k, _)| own(k)).collect(),
                    parent: s.parent,
                }
            })
        }
        None => starts.without_parent.map(|m| Start {
            parameters: (values(m, None).parameters.into_iter())
                .filter(|(k, _)| own(k))
                .collect(),
            parent: None,
        }),
    };
    // one set of options for every kind; each kind reads its own fields beside the common ones
    let mut opts = FitOptions {
        effects: req.effects.clone(),
        loss: req.loss,
        solver,
        intervals,
        user: user.clone(),
        ..FitOptions::default()
    };
    Ok(match (logs, &req.options) {
        (Logs::Pump(logs), KindOptions::Pump(model)) => {
            opts.pump_model = *model;
            opts.start = start(Start::from_model_file);
            fit_pump(logs, &ds.rig, &opts)?.to_model_file()?
        }
        (Logs::Actuator(logs), KindOptions::Actuator) => {
            opts.start = start(Start::with_nuisance);
            fit_actuator(logs, &ds.rig, &opts)?.model_file
        }
        (Logs::Transient(logs), KindOptions::Transient(static_model)) => {
            opts.static_model = static_model.as_ref().map(|(_, m)| m.clone());
            opts.static_path = static_model.as_ref().map(|(p, _)| p.clone());
            opts.start = start(Start::with_nuisance);
            fit_transient(logs, &ds.rig, &opts)?.model_file
        }
        (logs, options) => {
            return Err(Error::Data(format!(
                "a {} fit cannot take the options of another kind ({options:?})",
                logs.kind().name()
            )))
        }
    })
}

/// The diagnosis subject of `kind` over the data set's logs, its candidates fitted with
/// `solver`, and the flagged rows its logs left out.
pub fn subject(
    kind: Kind,
    ds: &Dataset,
    solver: Solver,
) -> Result<(Box<dyn Subject>, Vec<Excluded>)> {
    Ok(subject_of(Logs::read(kind, ds)?, ds, solver))
}

/// [`subject`] of logs already read.
fn subject_of(logs: Logs, ds: &Dataset, solver: Solver) -> (Box<dyn Subject>, Vec<Excluded>) {
    fn left_out<T>(logs: &[T], f: impl Fn(&T) -> &[Excluded]) -> Vec<Excluded> {
        logs.iter().flat_map(|l| f(l).to_vec()).collect()
    }
    match logs {
        Logs::Pump(logs) => {
            // the subject leaves a row missing only its pressure out whole
            let ex = left_out(&logs, |l| &l.excluded)
                .iter()
                .map(Excluded::as_whole_rows)
                .collect();
            let s = crate::diagnose::pump::PumpSubject::new(logs, ds.rig.clone());
            (Box::new(s.with_solver(solver)), ex)
        }
        Logs::Actuator(logs) => {
            let ex = left_out(&logs, |l| &l.excluded);
            let s = crate::diagnose::actuator::ActuatorSubject::new(logs, ds.rig.clone());
            (Box::new(s.with_solver(solver)), ex)
        }
        Logs::Transient(logs) => {
            let ex = left_out(&logs, |l| &l.excluded);
            let s = crate::diagnose::transient::TransientSubject::new(logs, ds.rig.clone());
            (Box::new(s.with_solver(solver)), ex)
        }
    }
}

/// The catalogue effects of a refit: `effects` (a list of names) when given, else the
/// parent's, plus every name in `add`. A parent of another kind, an unknown name, an
/// effect of another kind, or an `add` the model already has is an error that says so.
pub fn catalogue_effects(
    kind: Kind,
    effects: &str,
    parent: Option<&ModelFile>,
    add: &[String],
) -> Result<Vec<Effect>> {
    let bad = Error::Data;
    let mut out = if !effects.trim().is_empty() {
        Effect::parse_list(effects, kind).map_err(|e| bad(format!("--effects: {e}")))?
    } else {
        parent.map(|m| m.effects.clone()).unwrap_or_default()
    };
    if let Some(p) = parent.filter(|p| p.kind != kind) {
        return Err(bad(format!(
            "--from: a {} model file cannot be the parent of a {} fit",
            p.kind.name(),
            kind.name()
        )));
    }
    for a in add
        .iter()
        .flat_map(|a| a.split(','))
        .map(str::trim)
        .filter(|a| !a.is_empty())
    {
        for e in Effect::parse_list(a, kind).map_err(|e| bad(format!("--add: {e}")))? {
            if out.contains(&e) {
                let has = out.iter().map(|e| e.name()).collect::<Vec<_>>().join(", ");
                return Err(bad(format!(
                    "--add {e}: the model already has it (effects: {has})"
                )));
            }
            out.push(e);
        }
    }
    out.sort();
    Ok(out)
}
