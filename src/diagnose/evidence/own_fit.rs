//! The recommended candidate's evidence read with its own fit, so that a verdict never
//! quotes a line that argues against it.
//!
//! A line of evidence reads the residual of the parent, the model without the effect. The
//! parent's own parameters were fitted to data that hold the effect, so they have taken up
//! part of it where they can: a pump's geometry bends the chamber force toward a load-cell
//! offset, and what is left over is no longer one level in every regime; its tank volume
//! takes up part of a check valve's cracking pressure, and the tank no longer gains less
//! than Boyle predicts. When such a line's reading argues against the effect that the
//! verdict adds, its figures stay and the reading is replaced by what the candidate's own
//! fit says: the parent's parameters that moved by more than [`MOVED`] of its standard
//! errors, and the error the fit leaves against the parent's and the noise floor. The
//! candidate's fitted parameters follow, as on every line.

use super::{judge, Evidence};
use crate::dataset::Kind;
use crate::diagnose::candidate::Candidate;
use crate::diagnose::signature::sig3;
use crate::diagnose::subject::Evaluation;
use crate::model::Effect;
use crate::modelfile::ModelFile;
use crate::stats;

/// A parent's parameter moved, refitted with the effect, when it moved by more than this
/// many of the refit's standard errors (the 99.7 % band of a normal estimate).
pub const MOVED: f64 = 3.0;
/// At most this many moved parameters are named, the largest moves first.
const NAMED: usize = 3;

/// A parameter of the parent as the candidate's fit moved it.
#[derive(Debug, Clone, PartialEq)]
pub struct Moved {
    /// its name (`V_t`)
    pub name: String,
    /// its unit (`mL`)
    pub unit: String,
    /// the parent's value
    pub from: f64,
    /// the candidate's value
    pub to: f64,
    /// the move in the candidate's standard errors of it
    pub z: f64,
    /// whether it is the kind's own (geometry, gas, dynamics), not an effect's
    pub own: bool,
}

/// The parent's parameters that `fitted` (the parent refitted with one more effect) moved
/// by more than [`MOVED`] standard errors, the largest move first. The standard error is
/// the refit's, else the parent's where the refit has none.
pub fn moved(parent: &ModelFile, fitted: &ModelFile) -> Vec<Moved> {
    let effects: Vec<&str> = parent
        .effects
        .iter()
        .flat_map(|e| e.params(parent.kind).iter().map(|s| s.name))
        .collect();
    let mut out: Vec<Moved> = parent
        .parameters
        .iter()
        .filter_map(|(name, p)| {
            let q = fitted.parameters.get(name)?;
            let se = [q.stderr, p.stderr]
                .into_iter()
                .find(|s| s.is_finite() && *s > 0.0)?;
            let z = (q.value - p.value).abs() / se;
            (z > MOVED).then(|| Moved {
                name: name.clone(),
                unit: p.unit.clone(),
                from: p.value,
                to: q.value,
                z,
                own: !effects.contains(&name.as_str()),
            })
        })
        .collect();
    out.sort_by(|a, b| b.z.total_cmp(&a.z));
    out
}

/// `x` to four significant figures.
fn fig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.digits$}")
}

/// The moves in words, the largest first: `V_t 207.6 -> 200.0 mL, 817 standard errors;
/// bore2 ...` (at most [`NAMED`], then how many more).
fn listed(moves: &[Moved]) -> String {
    let each: Vec<String> = moves
        .iter()
        .take(NAMED)
        .map(|m| {
            format!(
                "{} {} -> {} {}, {:.0} standard errors",
                m.name,
                fig(m.from),
                fig(m.to),
                m.unit,
                m.z
            )
            .replace(" ,", ",")
        })
        .collect();
    match moves.len().saturating_sub(NAMED) {
        0 => each.join("; "),
        n => format!("{}; and {n} more", each.join("; ")),
    }
}

/// The moves split into the kind's own parameters and the parent's effects', in words:
/// `the geometry moves (V_t ...) and so does F_c (1.336 -> 1.199 N, 317 standard errors)`.
fn moves_in_words(noun: &str, moves: &[Moved]) -> String {
    let (own, theirs): (Vec<Moved>, Vec<Moved>) = moves.iter().cloned().partition(|m| m.own);
    let theirs_words = theirs
        .iter()
        .take(NAMED)
        .map(|m| {
            let rest = listed(std::slice::from_ref(m));
            let (_, moved) = rest.split_once(' ').unwrap_or(("", &rest));
            format!("{} ({moved})", m.name)
        })
        .collect::<Vec<_>>()
        .join(", ");
    let many = theirs.len().min(NAMED) > 1;
    match (own.is_empty(), theirs.is_empty()) {
        (false, true) => format!("the {noun} moves ({})", listed(&own)),
        (false, false) => format!(
            "the {noun} moves ({}) and so {} {theirs_words}",
            listed(&own),
            if many { "do" } else { "does" }
        ),
        (true, _) => format!("{theirs_words} {}", if many { "move" } else { "moves" }),
    }
}

/// What the candidate's fit leaves: the force RMSE against the parent's and the floor,
/// and the tank pressure's where both have one.
fn errors(base: &Evaluation, cand: &Candidate) -> String {
    let (b, c, floor) = (
        stats::rmse(&base.force_residual),
        cand.rmse.force_n,
        base.force_noise,
    );
    let mut s = format!(
        "the force RMSE falls from {} to {} N ({:.2}x its floor)",
        sig3(b),
        sig3(c),
        c / floor
    );
    if let (false, Some(cp)) = (base.pressure_residual.is_empty(), cand.rmse.pressure_kpa) {
        let bp = stats::rmse(&base.pressure_residual);
        s += &format!(
            ", the tank pressure's from {} to {} kPa",
            sig3(bp),
            sig3(cp)
        );
    }
    s
}

/// The line for `effect`'s candidate `cand` read with its own fit, or None when the line
/// of the parent's residual (`base`) argues for the effect already, or the candidate has
/// no fitted model. `parent` is the model diagnosed.
pub fn read_with_fit(
    effect: Effect,
    kind: Kind,
    base: &Evaluation,
    parent: &ModelFile,
    cand: &Candidate,
) -> Option<String> {
    let Evidence {
        text,
        figures,
        for_it,
    } = judge(effect, kind, base);
    let fitted = cand.model.as_ref()?;
    if for_it {
        return None;
    }
    // the candidate's fitted parameters, as score() appended them
    let own = cand.evidence.strip_prefix(&text)?;
    let moves = moved(parent, fitted);
    let errors = errors(base, cand);
    let name = effect.name();
    if effect == Effect::LoadCellOffset && figures.starts_with("at rest") {
        if let Some(reading) = at_rest(base, cand, &errors) {
            return Some(format!("{figures}: {reading}{own}"));
        }
    }
    let reading = if moves.is_empty() {
        format!("the parent's residual alone does not show it, yet refitted with {name}, {errors}")
    } else {
        let noun = match (moves.iter().any(|m| m.own), kind) {
            (false, _) => "parameters",
            (true, Kind::Transient) => "dynamics",
            (true, _) => "geometry",
        };
        let took = format!("the parent's {noun} took up part of");
        let shows = match effect {
            Effect::LoadCellOffset if figures.starts_with("the force residual's mean") => {
                format!("its levels spread because {took} the offset")
            }
            _ => format!("{took} it and left these figures"),
        };
        format!(
            "{shows}: refitted with {name}, {}; {errors}",
            moves_in_words(noun, &moves)
        )
    };
    Some(format!("{figures}: {reading}{own}"))
}

/// Whether the fitted parameter `name` stands out of zero: beyond 3 of its standard errors
/// and the channel's noise floor `floor` (an offset below the floor is not one to name).
fn stands_out(cand: &Candidate, name: &str, floor: f64) -> bool {
    cand.parameters.get(name).is_some_and(|p| {
        let least = (3.0 * p.stderr).max(if floor.is_finite() { floor } else { 0.0 });
        p.value.abs() > least
    })
}

/// The offset's line at rest, where the model's force is zero and no parameter of the
/// parent can take an offset up, read with the candidate's fit: the load cell reads zero
/// there and the fit's `F_off` agrees, so the offset is the tank-pressure sensor's
/// `P_off`; or the fit over every sample finds the `F_off` the rest alone cannot tell
/// from zero. None when neither stands out of its error and noise floor.
fn at_rest(base: &Evaluation, cand: &Candidate, errors: &str) -> Option<String> {
    let force = stands_out(cand, "F_off", base.force_noise);
    let pressure = stands_out(cand, "P_off", base.pressure_noise);
    if force {
        Some(format!(
            "the samples at rest alone cannot tell it from zero, the fit over every sample does: {errors}"
        ))
    } else if pressure {
        Some(format!("the load cell reads zero there, and its fitted F_off is within its error and noise floor of zero: the offset is the tank-pressure sensor's, P_off; {errors}"))
    } else {
        None
    }
}

/// The verdict with the recommended candidate's evidence read with its own fit where the
/// parent's residual alone argues against it ([`read_with_fit`]): the candidate's line
/// and the verdict's quote of it both change, nothing else does.
pub fn square(
    kind: Kind,
    recommended: Option<&str>,
    cands: &mut [Candidate],
    base: &Evaluation,
    parent: &ModelFile,
    verdict: String,
) -> String {
    let Some(c) = recommended.and_then(|r| cands.iter_mut().find(|c| c.effect == r)) else {
        return verdict;
    };
    let Some(effect) = c.builtin else {
        return verdict;
    };
    match read_with_fit(effect, kind, base, parent, c) {
        Some(line) => {
            let verdict = verdict.replacen(&c.evidence, &line, 1);
            c.evidence = line;
            verdict
        }
        None => verdict,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::modelfile::ParamOwned;

    fn model(effects: Vec<Effect>, values: &[(&str, f64, f64)]) -> ModelFile {
        let mut m = ModelFile::new(Kind::Pump, "boyle", effects, crate::rig::Rig::default().raw);
        m.parameters = values
            .iter()
            .map(|&(n, value, stderr)| {
                let unit = if n == "F_c" { "N" } else { "mL" };
                (
                    n.to_string(),
                    ParamOwned {
                        value,
                        stderr,
                        unit: unit.into(),
                    },
                )
            })
            .collect();
        m
    }

    /// Pump-like residual that never rests: regime `a` (compressing) at `lo`, `b`
    /// (extending) at `hi`, under a large modelled force, so the offset's line reads the
    /// levels by regime and direction.
    fn levels(lo: f64, hi: f64) -> Evaluation {
        let mut e = Evaluation {
            force_noise: 0.05,
            pressure_noise: f64::NAN,
            ..Default::default()
        };
        let mut dir = vec![];
        for i in 0..400 {
            let g = (i / 50) % 2;
            let r = if g == 0 { lo } else { hi } + 0.01 * ((i % 7) as f64 - 3.0);
            e.push_force(80.0 + r, 80.0);
            e.push_regime(if g == 0 { "a" } else { "b" });
            dir.push(if g == 0 { 1.0 } else { -1.0 });
        }
        e.variables = vec![crate::diagnose::subject::Variable::new(
            super::super::var::DIRECTION,
            dir,
        )];
        e
    }

    #[test]
    fn spread_levels_read_with_the_offsets_own_fit() {
        let base = levels(-0.3, 0.7);
        let line = judge(Effect::LoadCellOffset, Kind::Pump, &base);
        assert!(
            !line.for_it && line.text.contains("do not share a sign"),
            "{line:?}"
        );
        let parent = model(vec![Effect::SealFriction], &[("V_t", 200.0, 0.05)]);
        let fitted = model(
            vec![Effect::LoadCellOffset, Effect::SealFriction],
            &[("V_t", 203.0, 0.05)],
        );
        let mut cands = vec![Candidate {
            effect: "load-cell-offset".into(),
            builtin: Some(Effect::LoadCellOffset),
            rmse: crate::modelfile::Channels {
                force_n: 0.05,
                pressure_kpa: None,
            },
            delta_bic: 1e4,
            heldout: None,
            parameters: Default::default(),
            evidence: format!("{} (fitted F_off = -0.5999 N)", line.text),
            earns: true,
            why_not: None,
            model: Some(fitted),
        }];
        let verdict = format!("add load-cell-offset: {}", cands[0].evidence);
        let verdict = square(
            Kind::Pump,
            Some("load-cell-offset"),
            &mut cands,
            &base,
            &parent,
            verdict,
        );
        let ev = &cands[0].evidence;
        assert!(ev.starts_with(&line.figures), "{ev}");
        assert!(!ev.contains("do not share a sign"), "{ev}");
        assert!(
            ev.contains(
                "its levels spread because the parent's geometry took up part of the offset"
            ) && ev.contains("V_t 200.0 -> 203.0 mL, 60 standard errors")
                && ev.contains("(1.00x its floor)")
                && ev.ends_with("(fitted F_off = -0.5999 N)"),
            "{ev}"
        );
        assert_eq!(verdict, format!("add load-cell-offset: {ev}"));
        // a line that argues for the effect stays as it is
        let one = levels(0.6, 0.62);
        assert!(judge(Effect::LoadCellOffset, Kind::Pump, &one).for_it);
        let kept = read_with_fit(Effect::LoadCellOffset, Kind::Pump, &one, &parent, &cands[0]);
        assert_eq!(kept, None);
    }

    #[test]
    fn a_load_cell_reading_zero_at_rest_points_to_the_pressure_offset() {
        // at rest with no modelled force the residual is zero; the candidate's F_off is
        // within its noise floor, its P_off far outside it
        let mut base = levels(0.0, 0.3);
        base.force_model = (0..400)
            .map(|i| if (i / 50) % 2 == 0 { 0.0 } else { 80.0 })
            .collect();
        base.variables[0].values = (0..400)
            .map(|i| if (i / 50) % 2 == 0 { 0.0 } else { 1.0 })
            .collect();
        base.pressure_residual = vec![-0.14; 400];
        base.pressure_noise = 0.15;
        let line = judge(Effect::LoadCellOffset, Kind::Actuator, &base);
        assert!(
            line.text.starts_with("at rest") && line.text.contains("reads zero there"),
            "{line:?}"
        );
        let p = |value: f64, stderr: f64, unit: &str| ParamOwned {
            value,
            stderr,
            unit: unit.into(),
        };
        let parent = model(vec![], &[("V_t", 200.0, 0.05)]);
        let cand = Candidate {
            effect: "load-cell-offset".into(),
            builtin: Some(Effect::LoadCellOffset),
            rmse: crate::modelfile::Channels {
                force_n: 0.05,
                pressure_kpa: Some(0.15),
            },
            delta_bic: 1e4,
            heldout: None,
            parameters: [
                ("F_off".to_string(), p(0.016, 0.004, "N")),
                ("P_off".to_string(), p(-1.69, 0.01, "kPa")),
            ]
            .into_iter()
            .collect(),
            evidence: format!(
                "{} (fitted F_off = 0.0160 N, P_off = -1.6900 kPa)",
                line.text
            ),
            earns: true,
            why_not: None,
            model: Some(model(vec![Effect::LoadCellOffset], &[("V_t", 201.0, 0.05)])),
        };
        let ev = read_with_fit(
            Effect::LoadCellOffset,
            Kind::Actuator,
            &base,
            &parent,
            &cand,
        )
        .unwrap();
        assert!(
            ev.contains("the offset is the tank-pressure sensor's, P_off")
                && !ev.contains("took up")
                && ev.ends_with("P_off = -1.6900 kPa)"),
            "{ev}"
        );
        // an F_off that stands out: the fit over every sample finds it
        let mut big = cand.clone();
        big.parameters.insert("F_off".into(), p(0.6, 0.004, "N"));
        let ev =
            read_with_fit(Effect::LoadCellOffset, Kind::Actuator, &base, &parent, &big).unwrap();
        assert!(ev.contains("the fit over every sample does"), "{ev}");
    }

    #[test]
    fn a_parameter_moved_only_beyond_three_standard_errors() {
        let parent = model(
            vec![Effect::SealFriction],
            &[("V_t", 207.6, 0.05), ("F_c", 1.336, 0.003)],
        );
        let fitted = model(
            vec![Effect::SealFriction, Effect::ValveCracking],
            &[("V_t", 200.1, 0.04), ("F_c", 1.3369, 0.003)],
        );
        let m = moved(&parent, &fitted);
        assert_eq!(m.len(), 1, "{m:?}");
        assert!(m[0].name == "V_t" && m[0].own && (m[0].z - 187.5).abs() < 1e-6);
        assert_eq!(listed(&m), "V_t 207.6 -> 200.1 mL, 188 standard errors");
        assert_eq!(
            moves_in_words("geometry", &m),
            "the geometry moves (V_t 207.6 -> 200.1 mL, 188 standard errors)"
        );
        // F_c is seal friction's: moved, it is not the kind's own
        let fitted = model(vec![], &[("V_t", 207.6, 0.04), ("F_c", 1.2, 0.003)]);
        let m = moved(&parent, &fitted);
        assert!(m.len() == 1 && m[0].name == "F_c" && !m[0].own, "{m:?}");
        assert_eq!(
            moves_in_words("parameters", &m),
            "F_c (1.336 -> 1.200 N, 45 standard errors) moves"
        );
    }
}
