//! The catalogue's rows (PHYSICS.md section 6): per effect its stable name, its meaning,
//! and the kinds it applies to with its parameters for each. The scales, start rules and
//! transforms are the ones each fitter has always used: the pump fit
//! (`fit/pump/boyle.rs`) starts every effect at its nominal magnitude and holds the
//! leak as a rate; the actuator fit (`fit/actuator`) starts from the baseline, holds `n`
//! by its magnitude and the leak as a rate of either sign; the transient fit
//! (`fit/transient`) starts from the data and holds the line by its magnitudes.

use super::{Effect, Kind, ParamSpec, Start, Transform};
use crate::units::{KPA, ML, MS, NS_PER_MM};

/// One row of the catalogue.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// the stable name (command line, model files, `diagnose` output)
    pub name: &'static str,
    /// what the effect is, in one line: what `--help` lists beside the name
    pub meaning: &'static str,
    /// the kinds of test it applies to, each with its parameters for that kind (file
    /// units); an effect applies to a kind exactly when the kind is listed here
    pub kinds: &'static [(Kind, &'static [ParamSpec])],
}

const fn p(
    name: &'static str,
    unit: &'static str,
    to_si: f64,
    lower: f64,
    upper: f64,
    nominal: f64,
) -> ParamSpec {
    ParamSpec::new(name, unit, to_si, (lower, upper), nominal)
}

/// Actuator parameters start absent.
const fn act(s: ParamSpec) -> ParamSpec {
    s.start(Start::Baseline)
}

/// Transient parameters start from the data.
const fn tr(s: ParamSpec) -> ParamSpec {
    s.start(Start::Data)
}

const INF: f64 = f64::INFINITY;
const F_C: ParamSpec = p("F_c", "N", 1.0, 0.0, 100.0, 1.5);
const F_C_ACT: ParamSpec = act(p("F_c", "N", 1.0, 0.0, 200.0, 2.0));
const C_V: ParamSpec = p("c_v", "N*s/mm", NS_PER_MM, 0.0, 10.0, 0.05);
const V_C: ParamSpec = p("V_c", "mL", ML, 0.0, 20.0, 1.5);
const V_D: ParamSpec = act(p("V_d", "mL", ML, 0.0, 200.0, 8.0)).scale(10.0);
const DP_C: ParamSpec = p("dP_c", "kPa", KPA, 0.0, 200.0, 12.0).scale(10.0);
const N: ParamSpec = p("n", "", 1.0, 1.0, 1.4, 1.15).baseline(1.0);
const TAU: ParamSpec = p("tau", "s", 1.0, 1.0, 1e6, 400.0)
    .baseline(INF)
    .scale(1e-3)
    .transform(Transform::Rate);
const TAU_ACT: ParamSpec = act(p("tau", "s", 1.0, 1.0, 1e6, 120.0))
    .baseline(INF)
    .scale(0.01)
    .transform(Transform::SignedRate);
// the actuator's seal leak, held as the tank leak is (a rate of either sign)
const TAU_A: ParamSpec = act(p("tau_a", "s", 1.0, 1.0, 1e6, 120.0))
    .baseline(INF)
    .scale(0.01)
    .transform(Transform::SignedRate);
const TAU_D: ParamSpec = tr(p("tau_d", "ms", MS, 0.0, 200.0, 12.0)).scale(10.0);
const BETA: ParamSpec = tr(p("beta", "", 1.0, -3.0, 3.0, 0.4)).scale(0.3);
const F_R: ParamSpec = tr(p("f_r", "Hz", 1.0, 1.0, 2000.0, 40.0))
    .baseline(INF)
    .scale(40.0)
    .transform(Transform::Magnitude);
const ZETA_R: ParamSpec = tr(p("zeta_r", "", 1.0, 0.0, 2.0, 0.06))
    .baseline(f64::NAN)
    .scale(0.1)
    .transform(Transform::Magnitude);
// offsets of either sign; the pressure sensor's nominal offset is 0, so that
// `load-cell-offset=0.7` alone is a tare error of the load cell only
const F_OFF: ParamSpec = p("F_off", "N", 1.0, -100.0, 100.0, 0.5).start(Start::Baseline);
const P_OFF: ParamSpec = p("P_off", "kPa", KPA, -100.0, 100.0, 0.0).start(Start::Baseline);

const SEAL: Row = Row {
    name: "seal-friction",
    meaning: "Coulomb seal friction, F_c sgn(v)",
    kinds: &[(Kind::Pump, &[F_C]), (Kind::Actuator, &[F_C_ACT])],
};
const VISCOUS: Row = Row {
    name: "viscous-friction",
    meaning: "viscous friction, c_v v",
    kinds: &[
        (Kind::Pump, &[C_V.scale(0.05)]),
        (Kind::Actuator, &[act(C_V).scale(0.01)]),
    ],
};
const DEAD: Row = Row {
    name: "dead-volume",
    meaning: "gas volume the piston never sweeps",
    kinds: &[(Kind::Pump, &[V_C]), (Kind::Actuator, &[V_D])],
};
const CRACK: Row = Row {
    name: "valve-cracking",
    meaning: "check valve opens at P_t + dP_c, not at P_t",
    kinds: &[(Kind::Pump, &[DP_C])],
};
const POLY: Row = Row {
    name: "polytropic",
    meaning: "polytropic gas, P V^n = const (n = 1 is Boyle's law)",
    kinds: &[
        (Kind::Pump, &[N]),
        (
            Kind::Actuator,
            &[act(N).scale(0.1).transform(Transform::Magnitude)],
        ),
    ],
};
const LEAK: Row = Row {
    name: "leak",
    meaning: "tank leak to ambient, time constant tau",
    kinds: &[(Kind::Pump, &[TAU]), (Kind::Actuator, &[TAU_ACT])],
};
const ACTUATOR_LEAK: Row = Row {
    name: "actuator-leak",
    meaning:
        "leak at the actuator's piston seal, only while the valve is open, time constant tau_a",
    kinds: &[(Kind::Actuator, &[TAU_A])],
};
const DELAY: Row = Row {
    name: "valve-delay",
    meaning: "delay tau_d from the valve command to the force",
    kinds: &[(Kind::Transient, &[TAU_D])],
};
const PRESSURE: Row = Row {
    name: "pressure-dependence",
    meaning: "natural frequency ~ (P_t0,gauge / 200 kPa)^beta",
    kinds: &[(Kind::Transient, &[BETA])],
};
const LINE: Row = Row {
    name: "line-resonance",
    meaning: "pneumatic line resonance, 2nd-order at f_r, zeta_r",
    kinds: &[(Kind::Transient, &[F_R, ZETA_R])],
};
const OFFSET: Row = Row {
    name: "load-cell-offset",
    meaning: "sensor offsets, a tare error of the readings",
    kinds: &[
        (Kind::Pump, &[F_OFF, P_OFF]),
        (Kind::Actuator, &[F_OFF, P_OFF]),
        (Kind::Transient, &[tr(F_OFF)]),
    ],
};

// lags of either reading, held by their magnitude and started at the nominal 50 ms by
// the pump and the actuator (at 0 a magnitude has no derivative a central difference can
// see); the transient scores force only, so it takes `tau_F` alone, started from the
// data (a tenth of the rise: 50 ms is longer than a valve step's whole rise)
const TAU_F: ParamSpec = p("tau_F", "s", 1.0, 0.0, 10.0, 0.05)
    .scale(0.05)
    .transform(Transform::Magnitude);
const TAU_P: ParamSpec = p("tau_P", "s", 1.0, 0.0, 10.0, 0.05)
    .scale(0.05)
    .transform(Transform::Magnitude);
const LAG: Row = Row {
    name: "sensor-lag",
    meaning: "first-order lag of the force and tank-pressure transducers, tau_F, tau_P",
    kinds: &[
        (Kind::Pump, &[TAU_F, TAU_P]),
        (Kind::Actuator, &[TAU_F, TAU_P]),
        (Kind::Transient, &[tr(TAU_F)]),
    ],
};

impl Effect {
    /// The effect's row of the catalogue.
    pub fn row(self) -> &'static Row {
        match self {
            Effect::SealFriction => &SEAL,
            Effect::ViscousFriction => &VISCOUS,
            Effect::DeadVolume => &DEAD,
            Effect::ValveCracking => &CRACK,
            Effect::Polytropic => &POLY,
            Effect::Leak => &LEAK,
            Effect::ActuatorLeak => &ACTUATOR_LEAK,
            Effect::ValveDelay => &DELAY,
            Effect::PressureDependence => &PRESSURE,
            Effect::LineResonance => &LINE,
            Effect::LoadCellOffset => &OFFSET,
            Effect::SensorLag => &LAG,
        }
    }
}
