//! The C99 export: per model a header and a source with no allocation and no state
//! outside the caller's structs (parameters are `static const`), in `double` or, with
//! `--float`, `float` (each file's own typedef, `sysid_<kind>_real`).
//!
//! The sources are the library's evaluators transcribed branch by branch:
//! - pump: [`PumpModel::force`] and [`PumpModel::dforce_dd`] (`boyle`: geometry of
//!   [`Geometry`](crate::model::pump::Geometry) and the valve-capped chamber pressure;
//!   `stagewise`: eq. 4 with the knee found by the same 2000-step scan and 60 bisections
//!   as [`Stagewise::knee`](crate::model::pump::Stagewise::knee));
//! - actuator: [`ActuatorModel::force_static_at`] and [`ActuatorModel::dforce_dd_at`];
//! - transient: [`StepEvaluator`](crate::model::transient::StepEvaluator), with the
//!   valve delay applied exactly (below).
//!
//! Transient: `init(p_t0_gauge, dt)` computes `Phi = e^{A dt}` (kept as `Phi - I`, so
//! that float keeps its digits at small `dt`) and `Gamma` in C with
//! the same scaling-and-squaring Taylor series as
//! [`Mat::expm`](crate::model::transient::Mat::expm) (so `pressure-dependence` works at
//! any tank pressure, no table). The delay `tau_d = (m + f) dt` (whole `m`, fraction
//! `f`) is a ring buffer of past inputs: over a sample interval the delayed input is
//! `u[k-m-1]` for the first `f dt` and `u[k-m]` for the rest, so
//! `x[k+1] = Phi x[k] + Gamma_prev u[k-m-1] + Gamma_now u[k-m]` with
//! `Gamma_now = Gamma((1-f) dt)`, `Gamma_prev = e^{A (1-f) dt} Gamma(f dt)`: exact for
//! inputs held over each sample, as [`TransientModel::response`] is for a step.
//!
//! [`PumpModel::force`]: crate::model::pump::PumpModel::force
//! [`PumpModel::dforce_dd`]: crate::model::pump::PumpModel::dforce_dd
//! [`ActuatorModel::force_static_at`]: crate::model::actuator::ActuatorModel::force_static_at
//! [`ActuatorModel::dforce_dd_at`]: crate::model::actuator::ActuatorModel::dforce_dd_at
//! [`TransientModel::response`]: crate::model::transient::TransientModel::response

use super::{num, provenance, Evaluator, Source};
use crate::model::actuator::ActuatorModel;
use crate::model::pump::{BoyleParams, PumpModel};
use crate::model::transient::TransientModel;
use crate::Result;

mod templates;

/// The smallest sample time the default delay buffer of the transient export holds, s
/// (`SYSID_TRANSIENT_DELAY_CAPACITY = ceil(tau_d / MIN_DT) + 2`; define it before
/// including the header for a faster loop).
pub const MIN_DT: f64 = 2e-5;

/// Names used while filling a template.
struct Names {
    stem: String,
    up: String,
    real: String,
    float: bool,
}

impl Names {
    fn of(stem: &str, float: bool) -> Names {
        let stem = stem.to_string();
        Names {
            up: stem.to_ascii_uppercase(),
            real: format!("{stem}_real"),
            stem,
            float,
        }
    }

    fn fill(&self, template: &str) -> String {
        template
            .replace("$REAL", &self.real)
            .replace("$STEM", &self.stem)
            .replace("$UP", &self.up)
    }

    /// The literal and math-function macros the sources use, in the chosen precision.
    fn prelude(&self) -> String {
        let (lit, f) = if self.float { ("x##f", "f") } else { ("x", "") };
        let mut s = format!("#include \"{}.h\"\n#include <math.h>\n\n/* literals and math in the precision of {} */\n", self.stem, self.real);
        s += &format!("#define L_(x) {lit}\n");
        for (m, c) in [("POW_", "pow"), ("FLOOR_", "floor"), ("FABS_", "fabs")] {
            s += &format!("#define {m} {c}{f}\n");
        }
        s + "\n"
    }
}

/// Render the header and source of one model: `[(file name, text); 2]`.
pub fn render(s: &Source, float: bool) -> Result<Vec<(String, String)>> {
    render_as(s, &s.stem(), float)
}

/// [`render`] under another stem (`<stem>.h`, `<stem>.c`, every name prefixed `<stem>_`),
/// so that several sets of one kind's parameters link into one program.
pub fn render_as(s: &Source, stem: &str, float: bool) -> Result<Vec<(String, String)>> {
    let n = Names::of(stem, float);
    let (consts, api_doc, header_body, source_body) = constants(&s.model);
    let (header_body, source_body, user_consts, api_doc) = if s.user.is_empty() {
        (
            header_body.to_string(),
            source_body.to_string(),
            vec![],
            api_doc.to_string(),
        )
    } else {
        with_user(s, header_body, source_body, api_doc, float)?
    };
    let (comment, table) = comment_and_table(s, &api_doc, &consts, &user_consts, float)?;
    let real_type = if float { "float" } else { "double" };
    let mut extra = String::new();
    if let Evaluator::Transient(t) = &s.model {
        let nx = if t.line.is_some() { 4 } else { 2 };
        let cap = ((t.tau_d / MIN_DT).ceil() as usize)
            .saturating_add(2)
            .max(2);
        extra += &format!("#define $UP_NX {nx}\n#ifndef $UP_DELAY_CAPACITY\n#define $UP_DELAY_CAPACITY {cap}\n#endif\n");
    }
    if let Evaluator::Actuator(a) = &s.model {
        extra += &format!("/** the tank pressure the model file's logs started at (mean), Pa gauge */\n#define $UP_P_T0_GAUGE {}\n", num(a.p_t0_gauge)?);
    }
    let header = n.fill(&format!(
        "{comment}#ifndef $UP_H\n#define $UP_H\n\n/** the precision of this model's evaluation */\ntypedef {real_type} $REAL;\n\n{extra}{header_body}\n#endif /* $UP_H */\n"
    ));
    let mut defines = String::new();
    if let Evaluator::Transient(t) = &s.model {
        defines += &format!(
            "#define HAS_LINE_ {}\n#define OUT_ {}\n\n",
            u8::from(t.line.is_some()),
            if t.line.is_some() { 2 } else { 0 }
        );
    }
    let source = n.fill(&format!(
        "/* generated by sysid from {}; see {}.h */\n{}{table}\n{defines}{source_body}",
        c_comment(&s.path),
        n.stem,
        n.prelude()
    ));
    Ok(vec![
        (format!("{}.h", n.stem), header),
        (format!("{}.c", n.stem), source),
    ])
}

/// A named constant of the generated code: name, value (SI), what it is.
type Constant = (&'static str, f64, &'static str);

/// The constants, the API documentation and the header and source templates of a model.
fn constants(model: &Evaluator) -> (Vec<Constant>, &'static str, &'static str, &'static str) {
    match model {
        Evaluator::Pump(PumpModel::Boyle { params: p, d_max }) => {
            // every field named: a new parameter of the model is exported here or left out
            // on purpose (the tank pressure is the code's input: its volume and leak are not)
            let BoyleParams {
                p0,
                v_t: _,
                geometry: g,
                f_c,
                c_v,
                dp_c,
                n,
                leak_rate: _,
            } = p;
            let c = vec![
                ("P0", *p0, "ambient pressure, Pa absolute"),
                ("A1", g.a1, "stage-1 area (d > l1), m^2"),
                ("A2", g.a2, "stage-2 area (d <= l2), m^2"),
                ("L2", g.l2, "end of stage 2, m"),
                ("L1", g.l1, "start of stage 1, m"),
                ("V_C", g.v_c, "dead volume V_c, m^3"),
                ("F_C", *f_c, "seal friction F_c, N"),
                ("C_V", *c_v, "viscous friction c_v, N s/m"),
                ("DP_C", *dp_c, "check-valve cracking pressure, Pa"),
                ("N_POLY", *n, "polytropic index n"),
                (
                    "V_MAX",
                    g.volume(*d_max),
                    "chamber volume at the top of the stroke, V(d_max), m^3",
                ),
            ];
            (
                c,
                templates::PUMP_DOC,
                templates::PUMP_H,
                templates::PUMP_BOYLE_C,
            )
        }
        Evaluator::Pump(PumpModel::Stagewise(w)) => {
            let c = vec![
                ("L2", w.l2, "end of stage 2, m"),
                ("L1", w.l1, "start of stage 1, m"),
                ("M1", w.closed[0], "m1, N/m"),
                ("B1", w.closed[1], "b1, N"),
                ("M2", w.closed[2], "m2, N/m"),
                ("B2", w.closed[3], "b2, N"),
                ("C1", w.closed[4], "c1, N/m^2"),
                ("C2", w.closed[5], "c2, N/m"),
                ("C3", w.closed[6], "c3, N"),
                ("C4", w.open[0], "c4, 1/m^2"),
                ("C5", w.open[1], "c5, 1/m"),
                ("C6", w.open[2], "c6"),
                ("F_EXT", w.f_ext, "force while extending, N"),
                ("A1", w.geometry.a1, "stage-1 area, m^2 (knee condition)"),
                ("A2", w.geometry.a2, "stage-2 area, m^2 (knee condition)"),
                ("D_MAX", w.d_max, "top of the stroke, m"),
                ("D_MIN", w.d_min, "lowest knee searched, m"),
            ];
            (
                c,
                templates::PUMP_STAGEWISE_DOC,
                templates::PUMP_STAGEWISE_H,
                templates::PUMP_STAGEWISE_C,
            )
        }
        Evaluator::Actuator(a) => {
            // every field named: a new parameter is exported here or left out on purpose
            // (the static force: friction acts in motion and the leaks over time; the file's
            // starting pressure is its own constant)
            let ActuatorModel {
                v_t,
                area,
                v_d,
                n,
                p0,
                f_c: _,
                c_v: _,
                tau: _,
                tau_a: _,
                p_t0_gauge: _,
                effects: _,
            } = a;
            let c = vec![
                ("V_T", *v_t, "tank volume V_t, m^3"),
                ("V_D", *v_d, "dead volume V_d, m^3"),
                ("AREA", *area, "piston area A_pa, m^2"),
                ("N_POLY", *n, "polytropic index n"),
                ("P0", *p0, "ambient pressure, Pa absolute"),
            ];
            (
                c,
                templates::ACTUATOR_DOC,
                templates::ACTUATOR_H,
                templates::ACTUATOR_C,
            )
        }
        Evaluator::Transient(t) => {
            // every field named: a new parameter is exported here or left out on purpose
            let TransientModel {
                omega_n,
                zeta,
                k3,
                tau_d,
                beta,
                line,
                effects: _,
            } = t;
            let mut c = vec![
                ("OMEGA_N", *omega_n, "natural frequency at P_REF, rad/s"),
                ("ZETA", *zeta, "damping ratio"),
                ("K3", *k3, "k3 (steady state delta = 1 / k3)"),
                ("TAU_D", *tau_d, "valve delay, s"),
                ("BETA", *beta, "pressure exponent of omega_n"),
                (
                    "P_REF",
                    crate::model::transient::P_REF,
                    "reference gauge pressure of beta, Pa",
                ),
            ];
            if let Some((f_r, zeta_r)) = *line {
                c.push(("F_R", f_r, "line resonance frequency, Hz"));
                c.push(("ZETA_R", zeta_r, "line resonance damping ratio"));
            }
            (
                c,
                templates::TRANSIENT_DOC,
                templates::TRANSIENT_H,
                templates::TRANSIENT_C,
            )
        }
    }
}

/// The header's comment (provenance, API, the values used) and the source's table of
/// constants.
fn comment_and_table(
    s: &Source,
    api_doc: &str,
    consts: &[Constant],
    user: &[(String, f64, String)],
    float: bool,
) -> Result<(String, String)> {
    let mut comment = String::from("/*\n");
    for line in provenance(s)
        .iter()
        .chain(std::iter::once(&String::new()))
        .map(String::as_str)
        .chain(api_doc.lines())
    {
        comment += format!(" * {}", c_comment(line)).trim_end();
        comment += "\n";
    }
    comment += &format!(
        " *\n * values used (SI, evaluated in {}):\n",
        if float { "float" } else { "double" }
    );
    let mut table = String::new();
    let user = user.iter().map(|(n, v, w)| (n.as_str(), *v, w.as_str()));
    for (name, v, what) in consts.iter().copied().chain(user) {
        comment += &format!(" *   {name} = {} ({what})\n", num(v)?);
        table += &format!("static const $REAL {name} = {};\n", num(v)?);
    }
    comment += " */\n";
    Ok((comment, table))
}

/// `text` safe inside a C block comment: on one line ([`super::user::comment_safe`]),
/// with no `*/` that would end it and no `/*` that would start one inside it.
pub(crate) fn c_comment(text: &str) -> String {
    super::user::comment_safe(text)
        .replace("*/", "* /")
        .replace("/*", "/ *")
}

/// The header body, source body, user constants and API text of a model with user
/// effects: each effect's terms ([`super::user`]) and the model's force with them added
/// where it is computed (the pump's `force`, the actuator's `force_with_user`, the
/// transient's `force`, [`super::user_transient::c_force`]).
fn with_user(
    s: &Source,
    header: &str,
    source: &str,
    api_doc: &str,
    float: bool,
) -> Result<(String, String, Vec<(String, f64, String)>, String)> {
    use super::user::{c_header, c_source, extra_args};
    let u = &s.user;
    let (consts, terms) = c_source(u, float)?;
    let pump = matches!(s.model, Evaluator::Pump(_));
    let mut extra: Vec<String> = extra_args(u, pump).iter().map(|a| a.to_string()).collect();
    // the states a force term reads, after t and stroke; the others' force terms are 0
    let force_states = u.force_states();
    extra.extend(force_states.iter().cloned());
    let sig_extra: String = extra.iter().map(|a| format!(", $REAL {a}")).collect();
    let states: String = (u.state_args().into_iter())
        .map(|(a, read)| {
            if read {
                format!(", {a}")
            } else {
                ", L_(0.0)".into()
            }
        })
        .collect();
    let arg = |a: &str| {
        if extra.iter().any(|e| e == a) {
            a.to_string()
        } else {
            "L_(0.0)".into()
        }
    };
    let (header, source) = match &s.model {
        Evaluator::Pump(PumpModel::Boyle { .. }) => {
            let old = "/** F_pump(d, d_dot, p_tank_gauge), N */\n$REAL $STEM_force($REAL d, $REAL d_dot, $REAL p_tank_gauge);\n";
            let new = format!("/** F_pump(d, d_dot, p_tank_gauge{}) with the user effects' force terms, N */\n$REAL $STEM_force($REAL d, $REAL d_dot, $REAL p_tank_gauge{sig_extra});\n", extra.iter().map(|a| format!(", {a}")).collect::<String>());
            let head = "$REAL $STEM_force($REAL d, $REAL d_dot, $REAL p_tank_gauge)\n";
            let source = source.replacen(head, "static $REAL catalogue_force($REAL d, $REAL d_dot, $REAL p_tank_gauge)\n", 1);
            let force = format!(
                "/* the catalogue model's force and the user effects' force terms, with P_c the\n   chamber's gauge pressure compressing or at rest and 0 extending */\n$REAL $STEM_force($REAL d, $REAL d_dot, $REAL p_tank_gauge{sig_extra})\n{{\n    int open;\n    const $REAL p_c = d_dot > L_(0.0) ? L_(0.0) : chamber(d, p_tank_gauge, &open) - P0;\n    return catalogue_force(d, d_dot, p_tank_gauge)\n        + $STEM_user_force(d, d_dot, p_c, p_tank_gauge, {}, {}, area(d){states});\n}}\n",
                arg("t"),
                arg("stroke")
            );
            (header.replacen(old, &new, 1), format!("{source}\n{terms}{force}"))
        }
        Evaluator::Actuator(_) => {
            let new = format!("/** F_static(d, p_t0_gauge) with the user effects' force terms at d_dot{}, N */\n$REAL $STEM_force_with_user($REAL d, $REAL d_dot, $REAL p_t0_gauge{sig_extra});\n", extra.iter().map(|a| format!(", {a}")).collect::<String>());
            let force = format!(
                "/* F_static and the user effects' force terms, with P_c = P_t the actuator's gauge\n   pressure (one volume with the tank, valve open) */\n$REAL $STEM_force_with_user($REAL d, $REAL d_dot, $REAL p_t0_gauge{sig_extra})\n{{\n    const $REAL p = pressure_static(d, P0 + p_t0_gauge) - P0;\n    return $STEM_force_static(d, p_t0_gauge)\n        + $STEM_user_force(d, d_dot, p, p, {}, L_(0.0), AREA{states});\n}}\n",
                arg("t")
            );
            (format!("{header}{new}"), format!("{source}\n{terms}{force}"))
        }
        Evaluator::Transient(_) => {
            let (decl, def) = super::user_transient::c_force(u);
            (format!("{header}{decl}"), format!("{source}\n{terms}{def}"))
        }
        Evaluator::Pump(PumpModel::Stagewise(_)) => {
            return Err(crate::Error::ModelFile {
                path: s.path.clone().into(),
                message: "the export writes user effects into boyle pump, actuator and transient models; this model has user effects but is a stagewise pump (export a boyle pump model)".into(),
            })
        }
    };
    let doc = match &s.model {
        Evaluator::Transient(_) => format!("{api_doc}\n{}", super::user_transient::DOC),
        _ => format!("{api_doc}\n{}", USER_DOC),
    };
    Ok((format!("{header}{}", c_header(u)), source, consts, doc))
}

/// The API text of the user effects.
const USER_DOC: &str = "User effects: each effect's force and pressure terms are functions of
(d, d_dot, p_chamber_gauge, p_tank_gauge, t, stroke, area) in SI (m, m/s, Pa gauge, Pa gauge,
s, the stroke's index, m^2), written from the parsed formula (which reads mm, mm/s, kPa, s,
mm^2); the force term is in N in the kind's convention, the pressure term in Pa, added to
the tank-pressure reading. The model's force adds the force terms where it is computed;
dforce_dd is the catalogue model's slope without them.";
