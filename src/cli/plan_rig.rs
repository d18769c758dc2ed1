//! `sysid plan RIG_MODEL`: a rig model planned whole. Each kind's model is planned as
//! `sysid plan RIG#KIND` plans it (its candidate tests simulated and scored by the Fisher
//! information they add to that kind's covariance, which the joint fit gave it), and for
//! each shared parameter (`V_t`, `bore`) the kind whose next test tightens it most is
//! named: over every candidate of every kind whose model holds it, the smallest ratio
//! `se_after / se_before`. The kinds' models carry the joint fit's standard error of a
//! shared parameter, so one kind's `se_before` is the other's and the ratios compare;
//! each is the kind's test alone added to what the rig knows (the other kind's logs are
//! in that covariance already).

use super::bad;
use super::compare::kind_path;
use super::plan::{new_file, options_with, Args};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;
use sysid::dataset::{Dataset, Kind};
use sysid::modelfile::rig::RigModelFile;
use sysid::plan::{plan, Candidate, Plan};

/// A shared parameter's best next test in one kind: the candidate of that kind's plan
/// with the smallest `se_after / se_before` of it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Tightening {
    /// the kind whose test it is
    pub kind: String,
    /// the test in words (`sysid plan`'s `describe`)
    pub test: String,
    /// its standard error now, in the parameter's unit
    pub stderr_before: f64,
    /// after the test
    pub stderr_after: f64,
}

/// What the rig's next tests do for one shared parameter.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SharedPlan {
    /// the parameter (`V_t`, `bore`)
    pub name: String,
    /// its unit
    pub unit: String,
    /// the kinds that share it
    pub kinds: Vec<String>,
    /// the kind whose test tightens it most (None when no kind's model holds it)
    pub tightened_by: Option<String>,
    /// each kind's best test for it, where the kind's model holds it
    pub by_kind: BTreeMap<String, Tightening>,
}

/// `p`'s best test for `name` in kind `kind`, if its model holds `name`.
fn tightening(kind: &str, name: &str, p: &Plan) -> Option<Tightening> {
    let ratio = |c: &Candidate| Some(c.stderr_after.get(name)? / c.stderr_before.get(name)?);
    let best = p
        .candidates
        .iter()
        .filter(|c| ratio(c).is_some_and(f64::is_finite))
        .min_by(|a, b| ratio(a).unwrap().total_cmp(&ratio(b).unwrap()))?;
    Some(Tightening {
        kind: kind.to_string(),
        test: best.test.describe(),
        stderr_before: best.stderr_before[name],
        stderr_after: best.stderr_after[name],
    })
}

/// The shared parameters of `file`, each with the kind whose test tightens it most.
fn shared(file: &RigModelFile, plans: &BTreeMap<String, (PathBuf, Plan)>) -> Vec<SharedPlan> {
    file.shared
        .iter()
        .map(|s| {
            let by_kind: BTreeMap<String, Tightening> = (s.kinds.iter())
                .filter_map(|k| Some((k.clone(), tightening(k, &s.name, &plans.get(k)?.1)?)))
                .collect();
            let ratio = |t: &Tightening| t.stderr_after / t.stderr_before;
            let tightened_by = by_kind
                .values()
                .min_by(|a, b| ratio(a).total_cmp(&ratio(b)))
                .map(|t| t.kind.clone());
            SharedPlan {
                name: s.name.clone(),
                unit: s.unit.clone(),
                kinds: s.kinds.clone(),
                tightened_by,
                by_kind,
            }
        })
        .collect()
}

/// Run `sysid plan` on a rig model file: each kind in turn, then the shared parameters.
/// `--effects` names effects `KIND.NAME`; a data set joins the candidates of the kinds it
/// holds logs of; `--plan-out FILE` writes each kind's best test to `FILE_KIND.EXT`.
pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let file = RigModelFile::load(&args.model_file)?;
    let held = || file.models.keys().cloned().collect::<Vec<_>>().join(", ");
    let effects = match &args.effects {
        Some(list) => {
            sysid::fit::rig::parse_effects(list, &|_, _| false, &[])
                .map_err(|e| bad(format!("--effects: {e}")))?
                .catalogue
        }
        None => BTreeMap::new(),
    };
    if let Some(k) = effects.keys().find(|k| !file.models.contains_key(k.name())) {
        return Err(bad(format!(
            "--effects: the rig model holds no {} model (it holds {})",
            k.name(),
            held()
        )));
    }
    let outs: BTreeMap<&String, PathBuf> = match &args.plan_out {
        Some(p) => file.models.keys().map(|k| (k, kind_path(p, k))).collect(),
        None => BTreeMap::new(),
    };
    for p in outs.values() {
        new_file(p)?;
    }
    let ds = match &args.dataset {
        Some(d) => {
            let ds = Dataset::open(d)?;
            let any = (file.models.keys())
                .filter_map(|k| Kind::from_name(k))
                .any(|k| !ds.files(k).is_empty());
            if !any {
                return Err(bad(format!(
                    "{}: no logs of the rig model's kinds ({}); give the data set the model was fitted to, or none",
                    d.display(),
                    held()
                )));
            }
            Some(ds)
        }
        None => None,
    };
    // every candidate of each kind (a shared parameter's best test need not be a kind's
    // best), shown to --top
    let mut plans: BTreeMap<String, (PathBuf, Plan)> = BTreeMap::new();
    for kind in file.models.keys() {
        let path = PathBuf::from(format!("{}#{kind}", args.model_file.display()));
        let model = super::load_model(&path)?;
        let mut opts = options_with(args, effects.get(&model.kind).cloned().unwrap_or_default())?;
        opts.top = 0;
        let data = ds.as_ref().filter(|d| !d.files(model.kind).is_empty());
        plans.insert(kind.clone(), (path, plan(&model, data, &opts)?));
    }
    let shared = shared(&file, &plans);
    for (kind, (_, p)) in plans.iter_mut() {
        p.candidates.truncate(args.top);
        if let (Some(out), Some(best)) = (outs.get(kind), p.candidates.first()) {
            std::fs::write(out, best.test.to_json())
                .map_err(|e| bad(format!("--plan-out: cannot write {}: {e}", out.display())))?;
        }
    }
    if args.json {
        let kinds: serde_json::Map<String, serde_json::Value> = plans
            .iter()
            .map(|(k, (path, p))| (k.clone(), super::plan::json(path, p)))
            .collect();
        super::print_json(&serde_json::json!({
            "model_file": args.model_file.display().to_string(),
            "kinds": kinds,
            "shared": shared,
        }))?;
    } else {
        let mut s = String::new();
        for (kind, (path, p)) in &plans {
            s += &super::plan::text(path, outs.get(kind).map(PathBuf::as_path), p);
            s += "\n";
        }
        if !shared.is_empty() {
            s += "the shared parameters: the kind whose next test tightens each most\n";
        }
        for p in &shared {
            let _ = writeln!(s, "  {}", shared_line(p));
        }
        super::print(&s)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// One shared parameter's plan for people: "V_t (mL): the pump's next test tightens it
/// most, run ... (0.0044 -> 0.0031); the actuator's best: run ... (0.0044 -> 0.0042)".
fn shared_line(p: &SharedPlan) -> String {
    let said = |t: &Tightening| {
        format!(
            "run {} ({:.4e} -> {:.4e} {})",
            t.test, t.stderr_before, t.stderr_after, p.unit
        )
    };
    let Some(best) = p.tightened_by.as_ref().and_then(|k| p.by_kind.get(k)) else {
        return format!(
            "{} ({}): no kind's model holds it to plan for",
            p.name, p.unit
        );
    };
    let mut s = format!(
        "{} ({}): the {}'s next test tightens it most, {}",
        p.name,
        p.unit,
        best.kind,
        said(best)
    );
    for k in &p.kinds {
        match p.by_kind.get(k) {
            Some(t) if t.kind == best.kind => {}
            Some(t) => s += &format!("; the {k}'s best: {}", said(t)),
            None => s += &format!("; the {k}'s model does not hold it"),
        }
    }
    s
}
