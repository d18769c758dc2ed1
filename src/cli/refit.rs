//! Refit a model file from a data set with its recorded model and effects, from the
//! rig's nominal start as `fit-*` would, and compare (for `validate --data`).

use std::path::{Path, PathBuf};
use sysid::dataset::{Dataset, Kind};
use sysid::fit::pump::PumpModelKind;
use sysid::identify::{FitRequest, KindOptions, UserEffects};
use sysid::modelfile::matching::{Matching, Side};
use sysid::modelfile::ModelFile;
use sysid::validate::Failure;

/// Refit `m` from scratch on `data` (the same kind's logs) with the model, effects, user
/// effects, loss and flag policy it records.
pub fn refit(m: &ModelFile, data: &Path) -> anyhow::Result<ModelFile> {
    let mut ds = Dataset::open(data)?;
    ds.flagged = m.flag_policy();
    let found = super::effect_file::for_refit(m, data)?;
    let user = super::effect_file::lineage(Some(m), &[], found.as_ref())?;
    let request = FitRequest {
        effects: m.effects.clone(),
        user: found.as_ref().map(|f| UserEffects {
            effects: &user,
            file: &f.file,
            label: &f.label,
        }),
        loss: m.fit_loss(),
        options: recorded_options(m)?,
        ..Default::default()
    };
    Ok(sysid::identify::fit(m.kind, &ds, &request)?)
}

/// What the kind's fitter took, as the model file records it: the pump's model, the
/// transient's static normalisation.
fn recorded_options(m: &ModelFile) -> anyhow::Result<KindOptions> {
    Ok(match m.kind {
        Kind::Pump => KindOptions::Pump(PumpModelKind::from_name(&m.model).ok_or_else(|| {
            sysid::Error::Data(format!(
                "the model file's pump model `{}` is unknown; the pump models are boyle and stagewise",
                m.model
            ))
        })?),
        Kind::Actuator => KindOptions::Actuator,
        Kind::Transient => {
            let extra = m.transient_extra()?;
            let p = extra.static_path();
            let stat = p.map(|p| super::load_model(Path::new(p))).transpose()?;
            KindOptions::Transient(p.map(PathBuf::from).zip(stat))
        }
    })
}

/// Whether the refit stopped on a file it could not read (a log, `rig.toml`, an effect
/// file or a model file the recorded one names: missing, garbled, or not what it should
/// be): bad input (exit 2), where data that no longer support the fit are a failed check.
fn unreadable(e: &anyhow::Error) -> bool {
    use sysid::Error as E;
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>().is_some()
            || matches!(
                c.downcast_ref::<E>(),
                Some(
                    E::Io { .. }
                        | E::Parse { .. }
                        | E::Row { .. }
                        | E::File { .. }
                        | E::Rig { .. }
                        | E::ModelFile { .. }
                )
            )
    })
}

/// Refit `m` on `data` and compare: one failure per parameter that moved by more than its
/// standard error, and one if the RMSE grew by more than 2 %. `found` is `m`'s records
/// matched to the data set's logs: a log the model was not fitted to, or one it was fitted
/// to that is not there, fails without a refit (a log that changed since the fit is
/// `stale`, a failure of its own, and still refitted).
pub fn check_refit(
    path: &Path,
    m: &ModelFile,
    data: &Path,
    found: &Matching,
) -> anyhow::Result<Vec<Failure>> {
    let fail = |what: String| Failure {
        file: path.to_path_buf(),
        what,
    };
    let changed: Vec<&str> = found
        .unmatched
        .iter()
        .filter_map(|u| u.changed.as_deref())
        .collect();
    let apart: Vec<String> = found
        .unmatched
        .iter()
        .filter(|u| match u.side {
            Side::Record => u.changed.is_none(),
            Side::Log => !changed.contains(&u.path.as_str()),
        })
        .map(|u| match u.side {
            Side::Record => format!("{} (fitted to, not in the data set)", u.path),
            Side::Log => format!("{} (in the data set, not fitted to)", u.path),
        })
        .collect();
    if !apart.is_empty() {
        return Ok(vec![fail(format!(
            "the data set's {} logs are not the ones the model was fitted to (by path under the data set or by sha256): {}",
            m.kind.name(),
            apart.join(", ")
        ))]);
    }
    let new = match refit(m, data) {
        Ok(n) => n,
        Err(e) if unreadable(&e) => {
            return Err(e.context(format!(
                "{}: refitting on {}",
                path.display(),
                data.display()
            )))
        }
        Err(e) => return Ok(vec![fail(format!("the refit failed: {e}"))]),
    };
    let mut out = vec![];
    for (name, p) in &m.parameters {
        let Some(q) = new.parameters.get(name) else {
            out.push(fail(format!("the refit has no parameter {name}")));
            continue;
        };
        let tol = p.stderr.max(1e-9 * p.value.abs()).max(1e-12);
        if !((q.value - p.value).abs() <= tol) {
            out.push(fail(format!(
                "refit moved {name} from {} to {} {} ({:.1} standard errors): refresh the fits on purpose if the change is meant",
                p.value,
                q.value,
                p.unit,
                (q.value - p.value).abs() / p.stderr
            )));
        }
    }
    let (old, now) = (m.metrics.rmse.force_n, new.metrics.rmse.force_n);
    if now > old * 1.02 + 1e-12 {
        out.push(fail(format!(
            "the recorded force RMSE {old:.4} N does not hold: the refit reaches {now:.4} N"
        )));
    }
    Ok(out)
}
