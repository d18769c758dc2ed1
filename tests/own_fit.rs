//! The recommended candidate's evidence never argues against the verdict that adds it
//! (issue 25, item 9): the parent's geometry, fitted without the effect, takes up part of
//! it, so the parent's residual can read against the effect; the line then reads the
//! candidate's own fit. On `sysid::synth` pump logs at 20 Hz, several seeds. (The
//! offset's reading of spread levels, which these logs' rests never reach, is a unit test
//! of `diagnose::evidence::own_fit`.)

use sysid::dataset::Kind;
use sysid::diagnose::pump::PumpSubject;
use sysid::diagnose::{diagnose, Diagnosis, Part, Subject};
use sysid::model::Effect;
use sysid::modelfile::ModelFile;
use sysid::rig::Rig;
use sysid::synth::{simulate, PumpPlan, SynthConfig};

/// Pump logs with `hidden` effects, diagnosed after `seal-friction`; `rest`: the tester
/// rests at the top before and between strokes (the default), else only at its turns.
fn after_seal(seed: u64, hidden: &[(Effect, f64)], rest: bool) -> Diagnosis {
    let mut cfg = SynthConfig {
        seed,
        kinds: vec![Kind::Pump],
        ..SynthConfig::default()
    };
    for &(e, v) in hidden {
        cfg = cfg.with_effect(e, &[v]);
    }
    cfg.pump = PumpPlan {
        sample_hz: 20.0,
        ..cfg.pump
    };
    if !rest {
        cfg.pump.lead_s = 0.0;
        cfg.pump.dwell_top_s = 0.0;
        cfg.pump.start_in_motion_mm = Some(0.0);
    }
    let rig = Rig::default();
    let logs = simulate(&cfg).unwrap();
    let s = PumpSubject::new(
        logs.of(Kind::Pump).map(|l| l.to_pump_log(&rig)).collect(),
        rig,
    );
    let start = ModelFile::new(Kind::Pump, "boyle", vec![], Rig::default().raw);
    let parent = s.fit(&[Effect::SealFriction], &start, Part::All).unwrap();
    diagnose(&s, &parent).unwrap()
}

/// The number printed after `name = ` in `s`.
fn figure(s: &str, name: &str) -> Option<f64> {
    let at = s.find(&format!("{name} = "))? + name.len() + 3;
    let end = s[at..]
        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
        .map_or(s.len(), |k| at + k);
    s[at..end].parse().ok()
}

/// The recommended candidate's evidence: quoted whole by the verdict, none of `against`
/// in it, and its own fitted `param` printed as the candidate holds it (4 decimals),
/// within `tol` of `truth`.
fn own_line(
    d: &Diagnosis,
    ctx: &str,
    against: &[&str],
    (param, truth, tol): (&str, f64, f64),
) -> String {
    let name = d.recommended.as_deref().unwrap_or_else(|| panic!("{ctx}"));
    let c = d.candidates.iter().find(|c| c.effect == name).unwrap();
    let ev = c.evidence.clone();
    assert!(d.verdict.contains(ev.as_str()), "{ctx}");
    for a in against {
        assert!(!ev.contains(a), "{ctx}: says {a:?}");
    }
    let got = figure(&ev, param).unwrap_or_else(|| panic!("{ctx}: no {param}"));
    assert!((got - c.parameters[param].value).abs() < 5e-5, "{ctx}");
    assert!((got - truth).abs() < tol, "{ctx}: {param} {got}");
    ev
}

#[test]
fn the_offsets_evidence_never_argues_against_adding_it() {
    // seal friction 1.5 N and a +0.6 N load-cell offset; F_off within the 5 % that
    // load_cell_offset.rs's recovery allows
    let hidden = [(Effect::SealFriction, 1.5), (Effect::LoadCellOffset, 0.6)];
    for (seed, rest) in [(41, true), (141, true), (42, false), (142, false)] {
        let d = after_seal(seed, &hidden, rest);
        let ctx = format!("seed {seed} rest {rest}: {}", d.verdict);
        assert_eq!(d.recommended.as_deref(), Some("load-cell-offset"), "{ctx}");
        own_line(
            &d,
            &ctx,
            &["do not share a sign", "not one level", "reads zero there"],
            ("F_off", 0.6, 0.05 * 0.6),
        );
    }
}

#[test]
fn cracking_after_seal_friction_reads_the_geometry_that_took_it_up() {
    // seal friction 1.2 N and a 10 kPa cracking pressure: the parent's tank volume and
    // bores take up the tank's shortfall, so its residual gains more per stroke than Boyle
    // predicts; the line says so from the candidate's own fit. dP_c within 5 %.
    let hidden = [(Effect::SealFriction, 1.2), (Effect::ValveCracking, 10.0)];
    let mut reread = 0;
    for seed in [51, 151, 251] {
        let d = after_seal(seed, &hidden, true);
        let ctx = format!("seed {seed}: {}", d.verdict);
        assert_eq!(d.recommended.as_deref(), Some("valve-cracking"), "{ctx}");
        let ev = own_line(
            &d,
            &ctx,
            &["not the shortfall cracking leaves"],
            ("dP_c", 10.0, 0.5),
        );
        if !ev.contains(": check-valve cracking pressure") {
            assert!(
                ev.contains("the parent's geometry took up part of it")
                    && ev.contains("refitted with valve-cracking, the geometry moves (")
                    && ev.contains("its floor)"),
                "{ctx}"
            );
            reread += 1;
        }
    }
    // the case the issue met: the parent's residual argued against cracking
    assert!(
        reread > 0,
        "no seed read the line with the candidate's own fit"
    );
}
