//! The Python export for trajectory optimisers: one module, [`MODULE`], holding every
//! model of the export, whose functions take `backend="math"` (floats), `"numpy"`
//! (arrays, elementwise) or `"casadi"` (SX/MX symbols) and evaluate the library's
//! formulas with the backend's `if_else`, so that CasADi can differentiate them:
//! - pump (`boyle`): `pump_force(d, d_dot, p_tank_gauge)` and `pump_dforce_dd`, as
//!   [`PumpModel::force`] and [`PumpModel::dforce_dd`];
//! - actuator: `actuator_force_static(d, p_t0_gauge)` and `actuator_dforce_dd`, as
//!   [`ActuatorModel::force_static_at`] and [`ActuatorModel::dforce_dd_at`], and the
//!   friction of PHYSICS.md section 4, `actuator_force(d, d_dot, p_t0_gauge)`;
//! - transient: the right-hand side `x' = A(p) x + B(p) u` of
//!   [`TransientModel::state_space`] (`transient_rhs`, with the delayed valve input
//!   `transient_valve`), and the exact step response `transient_delta` on numbers;
//!   with user effects `transient_force`, `F_scale delta + T` ([`super::user_transient`]);
//! - with all three: `pneumatic_force` and `pneumatic_dforce_dd`, eq. 9 as
//!   [`PneumaticModel`], with `delta` an argument (the optimiser's transient state).
//!
//! `sgn(v)` is `tanh(v / width)`, `width` a keyword ([`SPEED_WIDTH`] by default;
//! 0 is the exact sign). The switches of the models themselves (valve open, compressing
//! or extending, the pump's stages) stay switches (`if_else`): they are the physics.
//!
//! Refused: a `stagewise` pump, whose valve knee is found by a scan and bisection
//! with no closed form to differentiate.
//!
//! [`PumpModel::force`]: crate::model::pump::PumpModel::force
//! [`PumpModel::dforce_dd`]: crate::model::pump::PumpModel::dforce_dd
//! [`ActuatorModel::force_static_at`]: crate::model::actuator::ActuatorModel::force_static_at
//! [`ActuatorModel::dforce_dd_at`]: crate::model::actuator::ActuatorModel::dforce_dd_at
//! [`TransientModel::state_space`]: crate::model::transient::TransientModel::state_space
//! [`PneumaticModel`]: crate::model::lumped::PneumaticModel

use super::{num, provenance, Evaluator, Source};
use crate::dataset::Kind;
use crate::model::actuator::ActuatorModel;
use crate::model::pump::{BoyleParams, PumpModel};
use crate::model::transient::TransientModel;
use crate::units::MM;
use crate::{Error, Result};

/// The file the Python export writes.
pub const MODULE: &str = "sysid_model.py";

/// The default width of the smoothing `sgn(v) = tanh(v / width)`, m/s: 1e-3 of the
/// model files' speed unit (mm/s).
pub const SPEED_WIDTH: f64 = 1e-3 * MM;

const OPS: &str = include_str!("python/ops.py");
const PUMP: &str = include_str!("python/pump.py");
const ACTUATOR: &str = include_str!("python/actuator.py");
const TRANSIENT: &str = include_str!("python/transient.py");
const LUMPED: &str = include_str!("python/lumped.py");
const USER_OPS: &str = include_str!("python/user_ops.py");

/// A constant of the module: name, SI value, what it is.
type Const = (&'static str, f64, &'static str);

/// Render the module for `sources` (at most one of each kind): `(file name, text)`.
pub fn render(sources: &[Source]) -> Result<(String, String)> {
    let mut consts = vec![(
        "SPEED_WIDTH",
        SPEED_WIDTH,
        "default width of sgn(v) = tanh(v / width), m/s",
    )];
    let mut code = vec![OPS.to_string()];
    let mut user_consts = vec![];
    for s in sources {
        let (c, body) = constants(s)?;
        consts.extend(c);
        if s.user.is_empty() {
            code.push(body.to_string());
        } else {
            let (c, body) = with_user(s, body)?;
            user_consts.extend(c);
            code.push(body);
        }
    }
    if sources.iter().any(|s| !s.user.is_empty()) {
        code.insert(1, USER_OPS.to_string());
    }
    let has = |k: Kind| sources.iter().any(|s| s.file.kind == k);
    let lumped = has(Kind::Pump) && has(Kind::Actuator) && has(Kind::Transient);
    if lumped {
        consts.push((
            "ACTUATOR_ZERO",
            crate::model::lumped::ACTUATOR_ZERO,
            "pump length where the actuator extension is 0, m",
        ));
        code.push(LUMPED.to_string());
    }
    let mut text = docstring(sources, lumped);
    text += "\nimport math\n\n";
    text += &format!("SYSID_VERSION = {}\n", py_str(env!("CARGO_PKG_VERSION")));
    text += "# the model files this module was generated from\nPROVENANCE = {\n";
    for s in sources {
        let user = if s.user.is_empty() {
            String::new()
        } else {
            let list: Vec<String> = s
                .user
                .terms
                .iter()
                .map(|t| {
                    let states = if t.states.is_empty() {
                        String::new()
                    } else {
                        let names: Vec<String> = t.states.iter().map(|s| py_str(&s.name)).collect();
                        format!(", \"states\": [{}]", names.join(", "))
                    };
                    format!(
                        "{{\"name\": {}, \"file\": {}, \"sha256\": {}{states}}}",
                        py_str(&t.ident),
                        py_str(&t.file),
                        t.sha256.as_deref().map_or("None".into(), py_str)
                    )
                })
                .collect();
            format!(", \"user_effects\": [{}]", list.join(", "))
        };
        text += &format!(
            "    {}: {{\"path\": {}, \"sha256\": {}, \"version\": {}, \"model\": {}, \"effects\": [{}]{user}}},\n",
            py_str(s.file.kind.name()),
            py_str(&s.path),
            py_str(&s.sha256),
            s.file.version,
            py_str(&s.file.model),
            s.file.effects.iter().map(|e| py_str(e.name())).collect::<Vec<_>>().join(", ")
        );
    }
    text += "}\n\n# coefficients, SI (m, m^2, m^3, Pa, N, s)\n";
    for (name, v, what) in &consts {
        text += &format!("{name} = {}  # {what}\n", num(*v)?);
    }
    if !user_consts.is_empty() {
        text += "# the user effects' parameters, in their formulas' units\n";
    }
    for (name, v, what) in &user_consts {
        text += &format!("{name} = {}  # {what}\n", num(*v)?);
    }
    for s in sources {
        if let Evaluator::Transient(t) = &s.model {
            let (nx, out) = if t.line.is_some() { (4, 2) } else { (2, 0) };
            text += &format!("TRANSIENT_NX = {nx}  # states of the transient\nTRANSIENT_OUTPUT = {out}  # the state that is delta\n");
        }
    }
    for c in code {
        text += "\n\n";
        text += &c;
    }
    Ok((MODULE.into(), text))
}

/// The coefficients of one model and the code that uses them; refuses what cannot be
/// written smoothly.
fn constants(s: &Source) -> Result<(Vec<Const>, &'static str)> {
    Ok(match &s.model {
        Evaluator::Pump(PumpModel::Boyle { params: p, d_max }) => {
            // every field named: a new parameter of the model is exported here or left out
            // on purpose (the tank pressure is the code's input: its volume and leak are not)
            let BoyleParams { p0, v_t: _, geometry: g, f_c, c_v, dp_c, n, leak_rate: _ } = p;
            let c = vec![
                ("PUMP_P0", *p0, "ambient pressure, Pa absolute"),
                ("PUMP_A1", g.a1, "stage-1 area (d > l1), m^2"),
                ("PUMP_A2", g.a2, "stage-2 area (d <= l2), m^2"),
                ("PUMP_L2", g.l2, "end of stage 2, m"),
                ("PUMP_L1", g.l1, "start of stage 1, m"),
                ("PUMP_V_C", g.v_c, "dead volume V_c, m^3"),
                ("PUMP_F_C", *f_c, "seal friction F_c, N"),
                ("PUMP_C_V", *c_v, "viscous friction c_v, N s/m"),
                ("PUMP_DP_C", *dp_c, "check-valve cracking pressure dP_c, Pa"),
                ("PUMP_N", *n, "polytropic index n"),
                (
                    "PUMP_V_MAX",
                    g.volume(*d_max),
                    "chamber volume at the top of the stroke V(d_max), m^3",
                ),
            ];
            (c, PUMP)
        }
        Evaluator::Pump(PumpModel::Stagewise(_)) => {
            return Err(Error::ModelFile {
                path: s.path.clone().into(),
                message: "the Python export cannot write the stage-wise pump model smoothly: its valve knee d_C (F_closed(d_C) = p A(d_C)) is found by a scan and bisection, with no closed form an optimiser can differentiate; export a boyle pump model, or this one with --format c or matlab".into(),
            })
        }
        Evaluator::Actuator(a) => {
            // every field named: a new parameter is exported here or left out on purpose
            // (the leaks act over time, which the static force leaves out)
            let ActuatorModel { v_t, area, v_d, n, p0, f_c, c_v, tau: _, tau_a: _, p_t0_gauge, effects: _ } = a;
            let c = vec![
                ("ACTUATOR_V_T", *v_t, "tank volume V_t, m^3"),
                ("ACTUATOR_V_D", *v_d, "dead volume V_d, m^3"),
                ("ACTUATOR_AREA", *area, "piston area A_pa, m^2"),
                ("ACTUATOR_N", *n, "polytropic index n"),
                ("ACTUATOR_P0", *p0, "ambient pressure, Pa absolute"),
                ("ACTUATOR_F_C", *f_c, "seal friction F_c, N"),
                ("ACTUATOR_C_V", *c_v, "viscous friction c_v, N s/m"),
                (
                    "ACTUATOR_P_T0_GAUGE",
                    *p_t0_gauge,
                    "the tank pressure the model file's logs started at (mean), Pa gauge",
                ),
            ];
            (c, ACTUATOR)
        }
        Evaluator::Transient(t) => {
            // every field named: a new parameter is exported here or left out on purpose
            let TransientModel { omega_n, zeta, k3, tau_d, beta, line, effects: _ } = t;
            let mut c = vec![
                (
                    "TRANSIENT_OMEGA_N",
                    *omega_n,
                    "natural frequency omega_n at P_REF, rad/s",
                ),
                ("TRANSIENT_ZETA", *zeta, "damping ratio zeta"),
                ("TRANSIENT_K3", *k3, "k3 (steady state delta = 1 / k3)"),
                ("TRANSIENT_K1", t.k1(), "k1 = k3 / omega_n^2 at P_REF, s^2"),
                ("TRANSIENT_K2", t.k2(), "k2 = 2 zeta k3 / omega_n at P_REF, s"),
                ("TRANSIENT_TAU_D", *tau_d, "valve delay tau_d, s"),
                ("TRANSIENT_BETA", *beta, "pressure exponent beta of omega_n"),
                (
                    "TRANSIENT_P_REF",
                    crate::model::transient::P_REF,
                    "reference gauge pressure of beta, Pa",
                ),
            ];
            if let Some((f_r, zeta_r)) = *line {
                c.push(("TRANSIENT_F_R", f_r, "line resonance frequency f_r, Hz"));
                c.push((
                    "TRANSIENT_ZETA_R",
                    zeta_r,
                    "line resonance damping ratio zeta_r",
                ));
            }
            (c, TRANSIENT)
        }
    })
}

/// The module's docstring: what it holds, how to call it, where it came from.
fn docstring(sources: &[Source], lumped: bool) -> String {
    let mut d = String::from(
        "sysid models for the trajectory optimiser (generated by sysid; do not edit).\n\n",
    );
    d += "Every function takes backend=\"math\" (floats), \"numpy\" (arrays, elementwise) or\n\
          \"casadi\" (SX/MX symbols: differentiate with casadi.jacobian). SI throughout:\n\
          m, m/s, Pa (gauge unless called absolute), N, s. sgn(v) is tanh(v / width) with\n\
          width a keyword (SPEED_WIDTH m/s by default; width=0 is the exact sign).\n\
          The models' own switches (valve open, compressing or extending, the pump's\n\
          stages) are the backend's if_else.\n\nFunctions:\n";
    for s in sources {
        d += match s.file.kind {
            Kind::Pump => "  pump_force(d, d_dot, p_tank_gauge)      F_pump, compressive positive, N\n\
                           \x20 pump_dforce_dd(d, d_dot, p_tank_gauge)  dF_pump/dd, N/m\n\
                           \x20 pump_area(d), pump_darea_dd(d), pump_volume(d)\n",
            Kind::Actuator => "  actuator_force_static(d, p_t0_gauge)    F_static (eq. 6), N\n\
                               \x20 actuator_dforce_dd(d, p_t0_gauge)       dF_static/dd, N/m\n\
                               \x20 actuator_force(d, d_dot, p_t0_gauge)    F_static - F_c sgn(d_dot) - c_v d_dot, N\n\
                               \x20 actuator_friction(d_dot), actuator_volume(d)\n",
            Kind::Transient => "  transient_rhs(x, u, p_t0_gauge)         x' of k1 delta'' + k2 delta' + k3 delta = u\n\
                                \x20 transient_valve(t, t_open)              u = s_v(t - tau_d)\n\
                                \x20 transient_rhs_t(t, x, t_open, p_t0_gauge)\n\
                                \x20 transient_output(x)                     delta from the state\n\
                                \x20 transient_delta(t_since_open, p_t0_gauge)  exact step response (numbers)\n\
                                \x20 transient_omega(p_t0_gauge)\n",
        };
    }
    for s in sources.iter().filter(|s| !s.user.is_empty()) {
        if s.file.kind == Kind::Transient {
            d += super::user_transient::python_doc();
        }
        d += &super::user_script::python_doc(&s.user, s.file.kind.name());
    }
    if lumped {
        d += "  pneumatic_force(d, d_dot, p_tank_gauge, valve_open, delta)  eq. 9, N\n\
              \x20 pneumatic_dforce_dd(d, d_dot, p_tank_gauge, valve_open, delta)  N/m\n";
    }
    d += "\nNot in these functions: the tank leak (tau), a dynamic effect of the tank\n\
          pressure the caller integrates (dP_t/dt = -(P_t - P0) / tau), nor the actuator's\n\
          seal leak (tau_a), which adds -(P - P0) V_t / tau_a to the joined volume's\n\
          inflow while the valve is open (PHYSICS.md section 4); the actuator's\n\
          friction is in actuator_force only (eq. 9 uses F_static, as sysid does).\n";
    for s in sources {
        d += &format!(
            "\n{} model (sha256 of the model file {}):\n",
            s.file.kind.name(),
            s.sha256
        );
        for line in provenance(s) {
            d += &format!("    {}\n", line.trim_end());
        }
    }
    // a raw path may hold a backslash or a quote
    let body = d.replace('\\', "\\\\").replace("\"\"\"", "\\\"\"\"");
    format!("\"\"\"{body}\"\"\"\n")
}

/// A Python string literal (JSON's escapes are Python's; the line and paragraph
/// separators, which JSON leaves raw, escaped too).
fn py_str(s: &str) -> String {
    serde_json::to_string(s)
        .expect("a string serialises")
        .replace('\u{2028}', "\\u2028")
        .replace('\u{2029}', "\\u2029")
}

/// The code of a boyle pump or actuator model with user effects, and the effects'
/// constants: the kind's code with its force renamed `_<kind>_force_catalogue`, the
/// effects' terms ([`super::user_script`]), and `<kind>_force` again as the catalogue
/// force plus the force terms; a transient's code, the terms and `transient_force`
/// ([`super::user_transient::python_force`]). `t` and `stroke` are keywords it passes on (`None`: a
/// term that uses one raises).
fn with_user(s: &Source, body: &str) -> Result<(Vec<(String, f64, String)>, String)> {
    use super::user_script::{python_consts, python_functions};
    let kind = s.file.kind.name();
    let consts = python_consts(&s.user, &kind.to_ascii_uppercase());
    let terms = python_functions(&s.user, kind)?;
    let wrapper = match &s.model {
        Evaluator::Pump(_) => PUMP_WITH_USER,
        Evaluator::Actuator(_) => ACTUATOR_WITH_USER,
        Evaluator::Transient(_) => {
            // no catalogue force to rename: the step's delta, and its force with the terms
            let force = super::user_transient::python_force(&s.user);
            return Ok((consts, format!("{body}\n\n{terms}\n\n{force}")));
        }
    };
    let old = format!("def {kind}_force(");
    let renamed = body.replacen(&old, &format!("def _{kind}_force_catalogue("), 1);
    let wrapper = super::user_states::python_wrapper(&s.user, wrapper);
    Ok((consts, format!("{renamed}\n\n{terms}\n\n{wrapper}")))
}

const PUMP_WITH_USER: &str = r#"def pump_force(d, d_dot, p_tank_gauge, *, t=None, stroke=None, width=SPEED_WIDTH,
               backend="math"):
    """Pump force on the leg, compressive positive, N: the catalogue model's force
    (_pump_force_catalogue) plus the user effects' force terms (pump_user_force), with
    P_c the chamber's gauge pressure compressing or at rest and 0 extending, A = pump_area(d).
    t (s) and stroke (0, 1, ...) are needed when a term uses them."""
    o = _ops(backend)
    pc, _ = _pump_chamber(o, d, p_tank_gauge, backend)
    p_c = o.if_else(d_dot > 0.0, 0.0, pc - PUMP_P0)
    return (_pump_force_catalogue(d, d_dot, p_tank_gauge, width=width, backend=backend)
            + pump_user_force(d, d_dot, p_c, p_tank_gauge, t, stroke,
                              pump_area(d, backend=backend), width=width, backend=backend))
"#;

const ACTUATOR_WITH_USER: &str = r#"def actuator_force(d, d_dot, p_t0_gauge, *, t=None, width=SPEED_WIDTH, backend="math"):
    """The actuator force while moving quasi-statically, N: the catalogue's
    (_actuator_force_catalogue) plus the user effects' force terms (actuator_user_force),
    with P_c = P_t the actuator's gauge pressure, stroke 0 and A the piston area.
    t (s) is needed when a term uses it."""
    o = _ops(backend)
    p = _actuator_pressure(o, d, p_t0_gauge, backend) - ACTUATOR_P0
    return (_actuator_force_catalogue(d, d_dot, p_t0_gauge, width=width, backend=backend)
            + actuator_user_force(d, d_dot, p, p, t, 0.0, ACTUATOR_AREA,
                                  width=width, backend=backend))
"#;
