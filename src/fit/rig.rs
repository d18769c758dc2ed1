//! The joint fit of a whole rig ([`fit_rig`]): the pump and the actuator logs of one day
//! measure the same tank, the actuator and the valve-step logs the same actuator.
//!
//! 1. Each kind is fitted alone, as its own `fit-*` fits it (the pump reweighted for the
//!    noise in `d` until its weights settle).
//! 2. The pump and the actuator are then solved jointly over their summed normal
//!    equations ([`super::joint`]), their shared tank volume `V_t` one entry of the
//!    joint vector (in the pump's coordinates), from the alone optima, `V_t` started at
//!    the alone values' inverse-variance mean and then moved to the joint optimum of the
//!    kinds' quadratic models about their own optima (one Gauss-Newton step on the alone
//!    fits' normal equations, no pass over the data). The solve stops there, or later, once
//!    Bates and Watts' relative offset ([`super::NormalEquations::relative_offset`]) is at most
//!    [`JOINT_OFFSET`]: the step that remains moves the parameters by less than a
//!    twentieth of a standard error. The pump's cost is rough below that scale (its
//!    regimes switch at samples as `l1` and `l2` move: at 0.001 standard errors, central
//!    differences of its cost give 5-15x the Gauss-Newton curvature in them), so MINPACK's
//!    relative tolerance on the cost alone had the solve wander there for 50-300
//!    evaluations, as long as the pump's own fit, to move the result by less than 0.1
//!    standard error. Where `rig.toml` says one tank-pressure
//!    transducer served both (`[sensors] pressure = "shared"`) and both fit
//!    `load-cell-offset`, its offset `P_off` is one entry too. The pump's weights stay those its alone
//!    fit settled on.
//! 3. The transient is fitted with the joint actuator model as its `--static`
//!    normalisation: its reference force is `F_static(d_hold)` of the rig's actuator
//!    (`P_t0 A` and the seal), so it uses the rig's bore. The transient's own logs carry
//!    no information on the bore apart from `k3` (a scale of the response), so adding
//!    its equations to the joint block would move nothing but `k3`: it is solved after
//!    the block, given it.
//! 4. The shared parameters are compared: each kind's alone value against the others'
//!    ([`SharedParam::compare`]).
//!
//! The joint kinds' models get the joint covariance's blocks (`C_b = D_b C_z D_b^T`), so
//! their intervals are covariance intervals; a profile of a joint fit is not computed.

use super::actuator::Actuator;
use super::fitter::{finish, start_of, Fitter};
use super::joint::{Block, JointProblem, Link};
use super::pump::Boyle;
use super::transient::fit_transient;
use super::{FitOptions, FitResult, IntervalMethod, Problem};
use crate::dataset::{ActuatorLog, Kind, PumpLog, TransientLog};
use crate::model::Effect;
use crate::modelfile::rig::{Estimate, RigModelFile, SharedParam};
use crate::modelfile::ModelFile;
use crate::rig::Rig;
use crate::{Error, Result};
use std::collections::BTreeMap;
use std::path::Path;

/// A data set's logs of each kind (empty where it holds none).
#[derive(Debug, Clone, Copy, Default)]
pub struct RigLogs<'a> {
    /// pump logs
    pub pump: &'a [PumpLog],
    /// actuator logs
    pub actuator: &'a [ActuatorLog],
    /// transient logs
    pub transient: &'a [TransientLog],
}

/// What a rig fit takes: each kind's options (its effects, user effects and start).
/// The loss, the solver and the intervals are the pump's (`pump`) for every kind.
#[derive(Debug, Clone, Default)]
pub struct RigOptions {
    /// the pump's options
    pub pump: FitOptions,
    /// the actuator's options
    pub actuator: FitOptions,
    /// the transient's options (its `static_model` is the joint actuator's)
    pub transient: FitOptions,
}

/// A fitted rig: each kind's model from the joint fit, each kind's model fitted alone,
/// and the shared parameters compared.
#[derive(Debug, Clone)]
pub struct RigFit {
    /// the joint fit's model of each kind the logs hold
    pub models: BTreeMap<Kind, ModelFile>,
    /// each kind's model fitted alone
    pub alone: BTreeMap<Kind, ModelFile>,
    /// the parameters the kinds share, their alone values against the joint one
    pub shared: Vec<SharedParam>,
    /// the joint solver's result (pump and actuator), where both were fitted
    pub joint: Option<FitResult>,
}

/// The parameters the pump and the actuator share, with their units: the tank volume,
/// and where the rig says one tank-pressure transducer served both (`[sensors] pressure
/// = "shared"`, [`Rig::pressure_shared`]) and both fit `load-cell-offset`, its offset.
pub fn pump_actuator(rig: &Rig) -> Vec<(&'static str, &'static str)> {
    let mut out = vec![("V_t", "mL")];
    if rig.pressure_shared {
        out.push(("P_off", "kPa"));
    }
    out
}

/// Fit every kind `logs` holds on `rig`, jointly (module documentation).
///
/// Errors: those of the kinds' fits, and [`Error::Data`] when the logs hold no kind.
pub fn fit_rig(logs: RigLogs<'_>, rig: &Rig, opts: &RigOptions) -> Result<RigFit> {
    let shared_opts = |o: &FitOptions| FitOptions {
        loss: opts.pump.loss,
        solver: opts.pump.solver,
        intervals: opts.pump.intervals,
        ..o.clone()
    };
    let (po, ao) = (shared_opts(&opts.pump), shared_opts(&opts.actuator));
    let mut out = RigFit {
        models: BTreeMap::new(),
        alone: BTreeMap::new(),
        shared: vec![],
        joint: None,
    };
    match (logs.pump.is_empty(), logs.actuator.is_empty()) {
        (false, false) => {
            let pair = joint_pair::<Boyle, Actuator>(logs.pump, logs.actuator, rig, &po, &ao)?;
            let excluded = |m: &mut ModelFile| {
                m.excluded = logs.pump.iter().flat_map(|l| l.excluded.clone()).collect();
            };
            let (mut pj, mut pa) = (pair.models.0, pair.alone.0);
            excluded(&mut pj);
            excluded(&mut pa);
            out.models.insert(Kind::Pump, pj);
            out.models.insert(Kind::Actuator, pair.models.1);
            out.alone.insert(Kind::Pump, pa);
            out.alone.insert(Kind::Actuator, pair.alone.1);
            out.joint = Some(pair.joint);
        }
        (false, true) => {
            // the data files hashed where they exist, as in the joint path
            let m = Boyle::model_file(&super::pump::fit_pump(logs.pump, rig, &po)?)?;
            out.alone.insert(Kind::Pump, m.clone());
            out.models.insert(Kind::Pump, m);
        }
        (true, false) => {
            let m = super::actuator::fit_actuator(logs.actuator, rig, &ao)?.model_file;
            out.alone.insert(Kind::Actuator, m.clone());
            out.models.insert(Kind::Actuator, m);
        }
        (true, true) => {}
    }
    if !logs.transient.is_empty() {
        let mut to = shared_opts(&opts.transient);
        if let Some(a) = out.models.get(&Kind::Actuator) {
            // the rig's own actuator, recorded as `static` (its model sits beside it in
            // the rig file, not at a path of its own)
            to.static_model = Some(a.clone());
            to.static_path = None;
        }
        let m = transient_from_both(logs.transient, rig, &to)?;
        out.alone.insert(Kind::Transient, m.clone());
        out.models.insert(Kind::Transient, m);
    }
    if out.models.is_empty() {
        return Err(Error::Data(
            "no logs to fit: the data set needs instron/pump, instron/actuator or transient logs"
                .into(),
        ));
    }
    out.shared = shared(&out, rig);
    Ok(out)
}

/// The transient fitted from `to`'s start and, where it has one (a refit), from the rig's
/// nominal one too, the one whose `chi^2` ends lower by more than
/// [`super::parent::CLEARLY_LOWER`] kept, as a kind's refit keeps it
/// ([`crate::identify::fit`]; its solver line says so). A start from the parent's per-log
/// values can stall once the static model under it moved: with an actuator dead volume
/// added, the parent's start stopped 6.7 % above the optimum the nominal start reaches
/// (seed 2 of the hose test), after 5 evaluations.
fn transient_from_both(logs: &[TransientLog], rig: &Rig, to: &FitOptions) -> Result<ModelFile> {
    let m = fit_transient(logs, rig, to)?.model_file;
    if to.start.is_none() {
        return Ok(m);
    }
    // the alternative without intervals; refitted with them only when it wins
    let nominal = |intervals| FitOptions {
        start: None,
        intervals,
        ..to.clone()
    };
    let Ok(alt) = fit_transient(logs, rig, &nominal(IntervalMethod::None)) else {
        return Ok(m);
    };
    let (from_parent, from_rig) = (m.metrics.chi2, alt.model_file.metrics.chi2);
    if !(from_rig < from_parent * (1.0 - super::parent::CLEARLY_LOWER)) {
        return Ok(m);
    }
    let mut kept = match to.intervals {
        IntervalMethod::None => alt.model_file,
        i => fit_transient(logs, rig, &nominal(i))?.model_file,
    };
    kept.metrics.solver = format!(
        "{}; started from the rig's nominal values, which ended lower than the parent's (chi^2 {from_rig:.6e} against {from_parent:.6e})",
        kept.metrics.solver
    );
    Ok(kept)
}

/// A rig refit checked against its parent `parent` (read from `path`) before it is
/// written, kind by kind (issue 25 item 4): each kind's model passes
/// [`super::parent::worse_than_parent`] against the parent's model of that kind (a kind
/// the parent lacks, against none), the ranges checked each parameter's physical bounds
/// ([`ModelFile::physical_bounds`]) where the parent's value is not on one. On a bound
/// is the model file's `at_bound`: within `near = 1e-3 se + 1e-9 max(1, |bounds|)` of
/// it, or beyond. Otherwise [`Error::NoConvergence`] (exit 1) naming the kind, what
/// happened and what to try.
pub fn no_worse_than_parent(fit: &RigFit, parent: &RigModelFile, path: &Path) -> Result<()> {
    use super::parent::{worse_than_parent, Range, Worse};
    let effects: Vec<String> = fit
        .models
        .iter()
        .flat_map(|(k, m)| {
            (m.effects.iter().map(|e| e.name().to_string()))
                .chain(crate::modelfile::user_effects::names(m))
                .map(move |e| format!("{}.{e}", k.name()))
        })
        .collect();
    let scratch = format!(
        "`sysid fit-rig DATA{}` (no --from) fits from the rig's nominal values",
        if effects.is_empty() {
            String::new()
        } else {
            format!(" --effects {}", effects.join(","))
        }
    );
    for (kind, m) in &fit.models {
        let before = parent.models.get(kind.name());
        let range = |name: &str, se: f64| {
            let (lower, upper) = m.physical_bounds(name)?;
            let scale = [lower, upper]
                .iter()
                .filter(|b| b.is_finite())
                .fold(1.0f64, |a, b| a.max(b.abs()));
            let se = if se.is_finite() { se } else { 0.0 };
            Some(Range {
                name: name.to_string(),
                lower,
                upper,
                near: 1e-3 * se + 1e-9 * scale,
            })
        };
        let ranges: Vec<Range> = (m.parameters.iter())
            .filter_map(|(name, p)| range(name, p.stderr))
            .filter(|r| {
                // a parameter the parent had on the same bound is no new failure
                let had = before.and_then(|b| b.parameters.get(&r.name));
                !had.is_some_and(|q| range(&r.name, q.stderr).is_some_and(|b| b.on_bound(q.value)))
            })
            .collect();
        let Some(worse) = worse_than_parent(m, before, &ranges) else {
            continue;
        };
        let k = kind.name();
        let p = path.display();
        return Err(Error::NoConvergence(match worse {
            Worse::NotConverged(solver) => format!(
                "the {k}'s fit of the rig refit stopped without meeting the solver's convergence test ({solver}), so no model file was written: try another --solver, or {scratch}"
            ),
            Worse::OnBound { name, value, range } => {
                let of = (m.effects.iter())
                    .find(|e| e.params(*kind).iter().any(|s| s.name == name))
                    .map_or(String::new(), |e| format!(" (of {k}.{})", e.name()));
                format!(
                    "the {k}'s parameter `{name}`{of} ended on a bound of its physical range ({value} {} in [{}, {}]), where the parent {p} did not have it, so no model file was written: an effect the {k}'s logs do not hold fits to its bound; `sysid diagnose {p} DATA` says which effects the data support",
                    m.parameters.get(&name).map_or("", |q| q.unit.as_str()),
                    range.lower,
                    range.upper
                )
            }
            Worse::Costlier { new, old } => format!(
                "the {k}'s fit of the rig refit ends worse than in its parent {p} (chi^2 {new:.6e} against {old:.6e}, force RMSE {:.4} against {:.4} N), so no model file was written: the solver settled away from the parent's optimum; {scratch}",
                m.metrics.rmse.force_n,
                before.map_or(f64::NAN, |b| b.metrics.rmse.force_n)
            ),
        }));
    }
    Ok(())
}

/// A rig model's `kind` model `m` as the start of a refit: its parameters, and for the
/// actuator and the transient each log's nuisance values too (as `fit-*` starts each kind
/// from its parent).
pub fn start_from(kind: Kind, m: &ModelFile) -> super::Start {
    match kind {
        Kind::Pump => super::Start::from_model_file(m, None),
        Kind::Actuator | Kind::Transient => super::Start::with_nuisance(m, None),
    }
}

/// The shared parameters of a rig fit on `rig`: `V_t` (pump, actuator), `bore`
/// (actuator, transient) and, with a shared transducer, `P_off` (pump, actuator); each
/// kind's alone value where its model holds one, and the joint value (the first kind's
/// model that holds it).
pub fn shared(fit: &RigFit, rig: &Rig) -> Vec<SharedParam> {
    let mut out = vec![];
    let mut table = vec![
        ("V_t", "mL", [Kind::Pump, Kind::Actuator]),
        ("bore", "mm", [Kind::Actuator, Kind::Transient]),
    ];
    if rig.pressure_shared {
        table.push(("P_off", "kPa", [Kind::Pump, Kind::Actuator]));
    }
    for (name, unit, kinds) in table {
        let present: Vec<Kind> = kinds
            .into_iter()
            .filter(|k| fit.models.contains_key(k))
            .collect();
        if present.len() < 2 {
            continue;
        }
        let estimate = |m: &ModelFile| {
            m.parameters.get(name).map(|p| Estimate {
                value: p.value,
                stderr: p.stderr,
            })
        };
        let alone: BTreeMap<String, Estimate> = present
            .iter()
            .filter_map(|k| Some((k.name().to_string(), estimate(fit.alone.get(k)?)?)))
            .collect();
        let Some(joint) = present.iter().find_map(|k| estimate(fit.models.get(k)?)) else {
            continue;
        };
        let (agree, sigmas) = SharedParam::compare(&alone);
        out.push(SharedParam {
            name: name.into(),
            unit: unit.into(),
            kinds: present.iter().map(|k| k.name().to_string()).collect(),
            alone,
            joint,
            agree,
            sigmas,
        });
    }
    out
}

/// The joint solve stops once Bates and Watts' relative offset is at most this: the
/// Gauss-Newton step that remains moves the parameters by a twentieth of a standard
/// error, root-mean-square (module documentation, step 2).
pub const JOINT_OFFSET: f64 = 0.05;

/// Two kinds' model files from a joint fit and from their alone fits, and the joint result.
struct Pair {
    models: (ModelFile, ModelFile),
    alone: (ModelFile, ModelFile),
    joint: FitResult,
}

/// Kinds `A` and `B` fitted alone, then jointly over [`pump_actuator`]'s shared
/// parameters (module documentation, steps 1 and 2).
fn joint_pair<A: Fitter, B: Fitter>(
    logs_a: &[A::Log],
    logs_b: &[B::Log],
    rig: &Rig,
    oa: &FitOptions,
    ob: &FitOptions,
) -> Result<Pair> {
    let ea = Effect::for_fit(A::KIND, &oa.effects).map_err(Error::Data)?;
    let eb = Effect::for_fit(B::KIND, &ob.effects).map_err(Error::Data)?;
    let pa = A::prepare(logs_a, rig, oa, &ea)?;
    let pb = B::prepare(logs_b, rig, ob, &eb)?;
    let mut qa = A::problem(&pa, rig, &ea);
    let mut qb = B::problem(&pb, rig, &eb);
    let xa = start_of::<A>(&qa, &pa, rig, oa)?;
    let xb = start_of::<B>(&qb, &pb, rig, ob)?;
    let ra = A::solve(&pa, &mut qa, xa, oa)?;
    let rb = B::solve(&pb, &mut qb, xb, ob)?;
    // alone: covariance intervals are what the comparison reads
    let cov = |o: &FitOptions| FitOptions {
        intervals: IntervalMethod::Covariance,
        ..o.clone()
    };
    let alone_a = A::model_file(&finish::<A>(&pa, &qa, ra.clone(), rig, &cov(oa))?)?;
    let alone_b = B::model_file(&finish::<B>(&pb, &qb, rb.clone(), rig, &cov(ob))?)?;

    // the joint vector: A's parameters, then B's own; each shared one in A's coordinates
    let (na, nb) = (qa.n_params(), qb.n_params());
    let mut links_b: Vec<Option<Link>> = (0..nb).map(|_| None).collect();
    let mut z0 = ra.params.clone();
    for (name, _) in pump_actuator(rig) {
        let (Some(sa), Some(sb)) = (A::slot(&qa, name), B::slot(&qb, name)) else {
            continue;
        };
        // the start: the alone values' inverse-variance mean (file units)
        let (va, vb) = (
            (sa.to_file)(ra.params[sa.index]),
            (sb.to_file)(rb.params[sb.index]),
        );
        let (sea, seb) = (
            ra.stderr[sa.index] * va.1.abs(),
            rb.stderr[sb.index] * vb.1.abs(),
        );
        let (wa, wb) = (1.0 / (sea * sea), 1.0 / (seb * seb));
        let mean = if wa.is_finite() && wb.is_finite() && wa + wb > 0.0 {
            (wa * va.0 + wb * vb.0) / (wa + wb)
        } else {
            va.0
        };
        z0[sa.index] = (sa.from_file)(mean);
        let at = sb.index;
        links_b[at] = Some(Link::Shared {
            z: sa.index,
            owner: sa,
            own: sb,
        });
    }
    let mut scales = qa.scales();
    let sb_scales = qb.scales();
    let mut n = na;
    let links_b: Vec<Link> = links_b
        .into_iter()
        .enumerate()
        .map(|(i, l)| {
            l.unwrap_or_else(|| {
                z0.push(rb.params[i]);
                scales.push(sb_scales[i]);
                n += 1;
                Link::Own(n - 1)
            })
        })
        .collect();
    let joint = JointProblem {
        blocks: vec![
            Block {
                problem: &qa,
                links: (0..na).map(Link::Own).collect(),
            },
            Block {
                problem: &qb,
                links: links_b,
            },
        ],
        n,
        scales,
    };
    // from the joint optimum of the kinds' quadratic models about their own optima, where
    // both solvers left their equations there (and the model is defined)
    let z0 = match (&ra.normal_equations, &rb.normal_equations) {
        (Some(na), Some(nb)) => joint
            .quadratic_start(&z0, &[(&ra.params, na), (&rb.params, nb)])
            .filter(|z1| joint.residuals(z1, &mut vec![]))
            .unwrap_or(z0),
        _ => z0,
    };
    // stopped once within a twentieth of a standard error of its optimum (module
    // documentation, step 2)
    let solve_opts = super::SolveOptions {
        offset_tol: JOINT_OFFSET,
        ..oa.solve_options()
    };
    let res = super::solve(&joint, &z0, &solve_opts)?;
    let (part_a, part_b) = (joint.part(0, &res), joint.part(1, &res));
    let model_a = A::model_file(&finish::<A>(&pa, &qa, part_a, rig, &cov(oa))?)?;
    let model_b = B::model_file(&finish::<B>(&pb, &qb, part_b, rig, &cov(ob))?)?;
    Ok(Pair {
        models: (model_a, model_b),
        alone: (alone_a, alone_b),
        joint: res,
    })
}

/// A rig's effects by kind: the catalogue's, and the user effects' names.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RigEffects {
    /// each kind's catalogue effects, sorted, each once
    pub catalogue: BTreeMap<Kind, Vec<Effect>>,
    /// each kind's user effects, by name, in the order given, each once
    pub user: BTreeMap<Kind, Vec<String>>,
}

impl RigEffects {
    /// Add `other`'s effects to these.
    pub fn extend(&mut self, other: RigEffects) {
        for (k, e) in other.catalogue {
            let v = self.catalogue.entry(k).or_default();
            v.extend(e);
            v.sort();
            v.dedup();
        }
        for (k, names) in other.user {
            let v = self.user.entry(k).or_default();
            for n in names {
                if !v.contains(&n) {
                    v.push(n);
                }
            }
        }
    }
}

/// Parse `KIND.NAME,...` (`pump.seal-friction,actuator.dead-volume`): a catalogue
/// effect of that kind, or a user effect `is_user(kind, name)` knows. The error names the
/// bad entry and what a name may be (`user` lists the user effects there are).
pub fn parse_effects(
    list: &str,
    is_user: &dyn Fn(Kind, &str) -> bool,
    user: &[String],
) -> std::result::Result<RigEffects, String> {
    let mut out = RigEffects::default();
    for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (kind, name) = item.split_once('.').ok_or_else(|| {
            format!("`{item}`: a rig's effects are named KIND.NAME (`pump.seal-friction`, `actuator.dead-volume`)")
        })?;
        let kind = Kind::from_name(kind).ok_or_else(|| {
            format!("`{item}`: unknown kind `{kind}`; the kinds are pump, actuator, transient")
        })?;
        let one = if Effect::from_name(name).is_none() && is_user(kind, name) {
            RigEffects {
                user: [(kind, vec![name.to_string()])].into(),
                ..RigEffects::default()
            }
        } else {
            let e = Effect::parse_list(name, kind).map_err(|e| {
                if user.is_empty() {
                    format!("`{item}`: {e}")
                } else {
                    format!(
                        "`{item}`: {e}; the effect file's user effects are: {}",
                        user.join(", ")
                    )
                }
            })?;
            RigEffects {
                catalogue: [(kind, e)].into(),
                ..RigEffects::default()
            }
        };
        out.extend(one);
    }
    Ok(out)
}
