//! `sysid fit-rig`: fit every kind a data set holds jointly, the tank volume shared by the
//! pump and the actuator and the bore by the actuator and the transient
//! (`sysid::fit::rig`), and write `fits/rig/vNNNN.json`.

use anyhow::Context;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;
use sysid::dataset::{Dataset, Kind};
use sysid::fit::rig::{
    fit_rig, no_worse_than_parent, parse_effects, start_from, RigEffects, RigLogs, RigOptions,
};
use sysid::fit::FitOptions;
use sysid::identify::UserEffects;
use sysid::modelfile::rig::{RigModelFile, SharedParam};

/// Arguments of `sysid fit-rig`.
#[derive(clap::Args)]
pub struct Args {
    /// the data set: a folder with rig.toml and any of instron/pump, instron/actuator, transient
    pub path: PathBuf,
    /// effects of the kinds, KIND.NAME,... (`pump.seal-friction,actuator.seal-friction`): a
    /// catalogue effect, or a user effect of the effect file whose kinds hold KIND
    #[arg(long, value_name = "LIST", default_value = "")]
    pub effects: String,
    /// start from this rig model file (fits/rig/vNNNN.json): keep its kinds' effects, start
    /// from their values, and record it as the parent
    #[arg(long, value_name = "RIG_MODEL_FILE")]
    pub from: Option<PathBuf>,
    /// add this effect, KIND.NAME (`actuator.dead-volume`), to the parent's or to
    /// `--effects` (repeatable)
    #[arg(long, value_name = "KIND.NAME")]
    pub add: Vec<String>,
    /// where rig model files go (`OUT/rig/vNNNN.json`)
    #[arg(long, default_value = "fits")]
    pub out: PathBuf,
    /// print the result as one JSON object
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub effect_file: super::effect_file::EffectFileArg,
    #[command(flatten)]
    pub loss: super::loss::LossArg,
    #[command(flatten)]
    pub solver: super::solver::SolverArg,
    #[command(flatten)]
    pub intervals: super::intervals::IntervalsArg,
}

/// Run `sysid fit-rig`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let _progress = super::progress::show(args.json);
    let ds = Dataset::open(&args.path)?;
    let parent = match &args.from {
        Some(p) => Some(RigModelFile::load(p)?),
        None => None,
    };
    // the effect file's user effects, by name and kind
    let found = args.effect_file.find(&ds)?;
    let user_names: Vec<String> = found
        .iter()
        .flat_map(|f| f.file.effects.iter().map(|e| e.name.clone()))
        .collect();
    let is_user = |kind: Kind, name: &str| {
        found.as_ref().is_some_and(|f| {
            f.file
                .effects
                .iter()
                .any(|e| e.name == name && e.kinds.contains(&kind))
        })
    };
    let mut effects = parse_effects(&args.effects, &is_user, &user_names).map_err(super::bad)?;
    if let Some(parent) = &parent {
        for (kind, m) in &parent.models {
            let Some(kind) = Kind::from_name(kind) else {
                continue;
            };
            effects.extend(RigEffects {
                catalogue: [(kind, m.effects.clone())].into(),
                user: [(kind, sysid::modelfile::user_effects::names(m))].into(),
            });
        }
    }
    for a in &args.add {
        effects.extend(parse_effects(a, &is_user, &user_names).map_err(super::bad)?);
    }
    let (loss, intervals) = (args.loss.loss()?, args.intervals.method()?);
    let solver = args.solver.solver(Kind::Pump)?;
    let options = |kind: Kind| -> anyhow::Result<FitOptions> {
        let start = parent
            .as_ref()
            .and_then(|p| p.models.get(kind.name()))
            .map(|m| start_from(kind, m));
        let catalogue = effects.catalogue.get(&kind).cloned().unwrap_or_default();
        let names = effects.user.get(&kind).cloned().unwrap_or_default();
        let user = match (&found, names.is_empty()) {
            (_, true) => Default::default(),
            (None, false) => {
                return Err(super::bad(format!(
                    "the {} model has user effects ({}), and the data set has no effect file: give it with --effect-file",
                    kind.name(),
                    names.join(", ")
                )))
            }
            (Some(f), false) => {
                let chosen: Vec<&sysid::effect_file::UserEffect> = names
                    .iter()
                    .map(|n| {
                        f.file.effects.iter().find(|e| &e.name == n).ok_or_else(|| {
                            super::bad(format!(
                                "the user effect `{n}` of the {} model is not in {}",
                                kind.name(),
                                f.label
                            ))
                        })
                    })
                    .collect::<anyhow::Result<_>>()?;
                let u = UserEffects {
                    effects: &chosen,
                    file: &f.file,
                    label: &f.label,
                };
                sysid::identify::user_terms_of(kind, &catalogue, u)?
            }
        };
        Ok(FitOptions {
            effects: catalogue,
            start,
            loss,
            solver,
            intervals,
            user,
            ..FitOptions::default()
        })
    };
    let opts = RigOptions {
        pump: options(Kind::Pump)?,
        actuator: options(Kind::Actuator)?,
        transient: options(Kind::Transient)?,
    };
    // each kind's logs, where the data set holds some
    let read = KindLogs::read(&ds, |_| true)?;
    let logs = read.rig();
    let fit = fit_rig(logs, &ds.rig, &opts)
        .with_context(|| format!("fitting the rig to {}", args.path.display()))?;
    // a refit no worse than its parent (whose diagnosis it names), and every kind within
    // its physical range, as `fit-*` writes a kind's model, kind by kind, or nothing is
    // written
    if let (Some(p), Some(path)) = (&parent, &args.from) {
        no_worse_than_parent(&fit, p, path)?;
    }
    sysid::validate::within_physical_range(&fit)?;
    let mut models = BTreeMap::new();
    for (kind, mut m) in fit.models {
        args.loss.record(&mut m)?;
        models.insert(kind.name().to_string(), m);
    }
    let mut file = RigModelFile::new(models, fit.shared);
    file.parent = args.from.as_ref().map(|p| p.display().to_string());
    let path = file.write_new(&args.out)?;
    if args.json {
        super::print_json(&rig_json(&path, &file))?;
    } else {
        super::print(&rig_table(&path, &file))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The `--json` object of issue 27: `model_file`, `parameters` (shared ones plain, the
/// rest `KIND.NAME`), `rmse` and `noise_floor` (`{KIND: {"force_n", "pressure_kpa"}}`),
/// `shared`, `effects` (`KIND.NAME`), and each kind's own `fit-*` object under `kinds`.
pub fn rig_json(path: &std::path::Path, file: &RigModelFile) -> serde_json::Value {
    let shared: Vec<&str> = file.shared.iter().map(|s| s.name.as_str()).collect();
    let mut parameters = serde_json::Map::new();
    let (mut rmse, mut floor, mut kinds) = (
        serde_json::Map::new(),
        serde_json::Map::new(),
        serde_json::Map::new(),
    );
    let mut effects = vec![];
    for (kind, m) in &file.models {
        for (name, p) in &m.parameters {
            let key = if shared.contains(&name.as_str()) {
                name.clone()
            } else {
                format!("{kind}.{name}")
            };
            parameters.entry(key).or_insert(
                serde_json::json!({"value": p.value, "stderr": p.stderr, "unit": p.unit}),
            );
        }
        rmse.insert(kind.clone(), serde_json::json!(m.metrics.rmse));
        floor.insert(kind.clone(), serde_json::json!(m.metrics.noise_floor));
        effects.extend(
            super::fit_output::effect_names(m)
                .into_iter()
                .map(|e| format!("{kind}.{e}")),
        );
        kinds.insert(kind.clone(), super::fit_output::fit_json(path, m));
    }
    serde_json::json!({
        "model_file": path.display().to_string(),
        "version": file.version,
        "parent": file.parent,
        "parameters": parameters,
        "rmse": rmse,
        "noise_floor": floor,
        "shared": file.shared,
        "effects": effects,
        "kinds": kinds,
    })
}

/// The table: each kind's effects and errors against its floors, then the shared
/// parameters, alone and joint, and any disagreement in words.
fn rig_table(path: &std::path::Path, file: &RigModelFile) -> String {
    let mut s = format!("rig model {} (v{:04})\n", path.display(), file.version);
    s += &format!(
        "{:<10} {:<32} {:>22} {:>24}\n",
        "kind", "effects", "force RMSE (floor), N", "pressure RMSE (floor), kPa"
    );
    for (kind, m) in &file.models {
        let (r, f) = (m.metrics.rmse, m.metrics.noise_floor);
        let p = match (r.pressure_kpa, f.pressure_kpa) {
            (Some(a), Some(b)) => format!("{a:.4} ({b:.4})"),
            _ => "-".into(),
        };
        s += &format!(
            "{kind:<10} {:<32} {:>22} {:>24}\n",
            m.effects_label(),
            format!("{:.4} ({:.4})", r.force_n, f.force_n),
            p
        );
    }
    if !file.shared.is_empty() {
        s += "\nshared parameters (each kind alone, and jointly):\n";
    }
    for p in &file.shared {
        s += &format!("  {}\n", shared_line(p));
    }
    if file.shared.iter().any(|p| !p.agree) {
        s += &format!(
            "\nthe kinds disagree: `sysid diagnose {}` names the effect that would explain it\n",
            path.display()
        );
    }
    s
}

/// One shared parameter for people: each kind's value alone, the joint one, and whether
/// they agree: "V_t (mL): actuator 209.1641 ± 0.1192, pump 204.9960 ± 0.0047; joint
/// 205.4441 ± 0.0118; the kinds DISAGREE by 4.168 mL, 35 standard errors".
pub fn shared_line(p: &SharedParam) -> String {
    let alone: Vec<String> = p
        .alone
        .iter()
        .map(|(k, e)| format!("{k} {:.4} ± {:.4}", e.value, e.stderr))
        .collect();
    let verdict = match p.alone.len() {
        0 | 1 => format!(
            "only the {} measures it alone",
            p.alone.keys().next().map_or("one kind", |k| k.as_str())
        ),
        _ if p.agree => format!("the kinds agree ({:.1} standard errors apart)", p.sigmas),
        _ => {
            let v: Vec<f64> = p.alone.values().map(|e| e.value).collect();
            let spread = v.iter().copied().fold(f64::MIN, f64::max)
                - v.iter().copied().fold(f64::MAX, f64::min);
            format!(
                "the kinds DISAGREE by {spread:.3} {}, {:.0} standard errors",
                p.unit, p.sigmas
            )
        }
    };
    format!(
        "{} ({}): {}; joint {:.4} ± {:.4}; {verdict}",
        p.name,
        p.unit,
        if alone.is_empty() {
            "-".into()
        } else {
            alone.join(", ")
        },
        p.joint.value,
        p.joint.stderr
    )
}

/// Each kind's logs of a data set, read where `wanted(kind)` and the data set holds some
/// (else none): what `fit-rig` and the diagnosis of a rig model fit.
pub struct KindLogs {
    pump: Vec<sysid::dataset::PumpLog>,
    actuator: Vec<sysid::dataset::ActuatorLog>,
    transient: Vec<sysid::dataset::TransientLog>,
}

impl KindLogs {
    /// Read them from `ds`.
    pub fn read(ds: &Dataset, wanted: impl Fn(Kind) -> bool) -> anyhow::Result<KindLogs> {
        let has = |kind: Kind| wanted(kind) && !ds.files(kind).is_empty();
        Ok(KindLogs {
            pump: if has(Kind::Pump) {
                ds.pump_logs()?
            } else {
                vec![]
            },
            actuator: if has(Kind::Actuator) {
                ds.actuator_logs()?
            } else {
                vec![]
            },
            transient: if has(Kind::Transient) {
                ds.transient_logs()?
            } else {
                vec![]
            },
        })
    }

    /// As the rig fit takes them.
    pub fn rig(&self) -> RigLogs<'_> {
        RigLogs {
            pump: &self.pump,
            actuator: &self.actuator,
            transient: &self.transient,
        }
    }
}
