//! `sysid diagnose RIG_MODEL DATA`: a rig model diagnosed. The rig is refitted on the
//! data (each kind alone and jointly) and the kinds compared on what they share; each
//! kind's model is diagnosed as `sysid diagnose` diagnoses a kind's model (the effect
//! file's user effects among its candidates); the effects
//! that would explain a disagreement are refitted on the whole rig and scored
//! (`sysid::diagnose::rig`). `--json` has `recommended` as `KIND.NAME`.

use std::collections::BTreeMap;
use std::process::ExitCode;
use sysid::dataset::{Dataset, Kind};
use sysid::diagnose::rig::{disagreements, score, verdict};
use sysid::fit::rig::{fit_rig, start_from, RigOptions};
use sysid::fit::FitOptions;
use sysid::modelfile::rig::RigModelFile;

/// Run `sysid diagnose` on a rig model file.
pub fn run(args: super::diagnose::Args) -> anyhow::Result<ExitCode> {
    let _progress = super::progress::show(args.json);
    let file = RigModelFile::load(&args.model_file)?;
    let mut ds = Dataset::open(&args.dataset)?;
    args.flags.apply(&mut ds)?;
    // the logs of each kind the rig model holds
    let read = super::fit_rig::KindLogs::read(&ds, |kind| file.models.contains_key(kind.name()))?;
    let logs = read.rig();
    let solver = args.solver.solver(Kind::Pump)?;
    let options = |kind: Kind| -> anyhow::Result<FitOptions> {
        let m = file.models.get(kind.name());
        Ok(FitOptions {
            effects: m.map(|m| m.effects.clone()).unwrap_or_default(),
            start: m.map(|m| start_from(kind, m)),
            solver,
            intervals: sysid::fit::IntervalMethod::Covariance,
            // the user effects the kind's model holds, refitted as it was
            user: match m {
                Some(m) => sysid::fit::user_terms::UserTerms::of_model_file(m)?,
                None => Default::default(),
            },
            ..FitOptions::default()
        })
    };
    let opts = RigOptions {
        pump: options(Kind::Pump)?,
        actuator: options(Kind::Actuator)?,
        transient: options(Kind::Transient)?,
    };
    eprintln!(
        "diagnosing the rig model {} on {}: each kind alone and jointly ...",
        args.model_file.display(),
        args.dataset.display()
    );
    let base = fit_rig(logs, &ds.rig, &opts)?;
    let found = disagreements(&base.shared);
    let (candidates, skipped) = score(logs, &ds.rig, &opts, &base, &found);
    // each kind's own diagnosis, of its model fitted alone (the joint one is a compromise
    // between the kinds, not the optimum of its own logs)
    let mut kinds = BTreeMap::new();
    let mut reports = serde_json::Map::new();
    let mut text = String::new();
    // the effect file's user effects join each kind's candidates, as in `sysid diagnose`
    let registry = match base.alone.values().next() {
        Some(m) => super::diagnose::user_registry(m, &args, &ds)?,
        None => sysid::diagnose::custom::Registry::new(),
    };
    for (kind, m) in base.alone.iter() {
        eprintln!("diagnosing the rig's {} model ...", kind.name());
        let (subj, _) = super::diagnose::subject_with(*kind, &ds, solver)?;
        let d = sysid::diagnose::engine::diagnose_with(subj.as_ref(), m, &registry)?;
        let bic = d
            .recommended
            .as_ref()
            .and_then(|r| d.candidates.iter().find(|c| &c.effect == r))
            .map_or(f64::NAN, |c| c.delta_bic);
        kinds.insert(*kind, (d.recommended.clone(), bic));
        let path = args.model_file.join(kind.name());
        reports.insert(kind.name().into(), super::diagnose::to_json(&path, m, &d));
        text += &format!(
            "  {}: {}\n",
            kind.name(),
            d.verdict.lines().next().unwrap_or("")
        );
    }
    let (recommended, sentence) = verdict(&found, &candidates, &kinds);
    if args.json {
        super::print_json(&serde_json::json!({
            "model_file": args.model_file.display().to_string(),
            "recommended": recommended,
            "verdict": sentence,
            "shared": base.shared,
            "disagreements": found,
            "candidates": candidates,
            "skipped": skipped,
            "kinds": reports,
        }))?;
    } else {
        let mut s = format!(
            "{} (rig model v{:04})\n",
            args.model_file.display(),
            file.version
        );
        s += "the kinds compared on what they share:\n";
        for p in &base.shared {
            s += &format!("  {}\n", super::fit_rig::shared_line(p));
        }
        for d in &found {
            s += &format!("  {}\n", d.sentence);
        }
        if !candidates.is_empty() {
            s += "the effects that would explain it, refitted on the whole rig:\n";
        }
        for c in &candidates {
            s += &format!("  {}\n", candidate_line(c));
        }
        for w in &skipped {
            s += &format!("  skipped: {w}\n");
        }
        s += "each kind's own diagnosis:\n";
        s += &text;
        s += &format!("verdict: {sentence}\n");
        if let Some(r) = &recommended {
            s += &format!(
                "next: sysid fit-rig {} --from {} --add {r}\n",
                args.dataset.display(),
                args.model_file.display()
            );
        }
        super::print(&s)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// One rig candidate for people: the effect, whether the kinds agree on what it was to
/// explain once it is added (and how many standard errors apart they are then), and
/// its kind's BIC drop.
fn candidate_line(c: &sysid::diagnose::rig::RigCandidate) -> String {
    format!(
        "{:<28} the kinds {} on {} after ({:.1} standard errors), its kind's BIC drops by {:.1}{}",
        c.effect,
        if c.resolves {
            "agree"
        } else {
            "still disagree"
        },
        c.explains,
        c.sigmas,
        c.delta_bic,
        if c.earns {
            ""
        } else {
            "  (does not earn its place)"
        }
    )
}

#[cfg(test)]
mod tests {
    use sysid::diagnose::rig::RigCandidate;

    #[test]
    fn a_candidate_line_says_whether_the_kinds_agree_after_it() {
        let c = |resolves, sigmas| RigCandidate {
            effect: "actuator.dead-volume".into(),
            explains: "V_t".into(),
            resolves,
            sigmas,
            delta_bic: 12.5,
            force_ratio: Default::default(),
            earns: resolves,
            shared: vec![],
        };
        let yes = super::candidate_line(&c(true, 0.8));
        assert!(
            yes.contains("the kinds agree on V_t after (0.8 standard errors)"),
            "{yes}"
        );
        let no = super::candidate_line(&c(false, 99.0));
        assert!(
            no.contains("the kinds still disagree on V_t after (99.0 standard errors)")
                && no.ends_with("(does not earn its place)"),
            "{no}"
        );
    }
}
