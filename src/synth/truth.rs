//! What the simulator knows and the fitters must find: `truth.json`.
//!
//! File units throughout (mm, kPa gauge, mL, s, N), as `rig.toml` and reports use them.

use super::plan::{Noise, RigTruth};
use crate::dataset::Kind;
use crate::model::effects::Effect;
use crate::rig::RawRig;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The whole truth of a simulated data set (`truth.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Truth {
    /// the noise seed
    pub seed: u64,
    /// per kind simulated, the effects switched on with their parameters (empty: baseline)
    pub effects: BTreeMap<Kind, BTreeMap<Effect, Vec<ParamValue>>>,
    /// the rig as it really is
    pub rig: RigTruth,
    /// what `rig.toml` says
    pub nominal_rig: RawRig,
    /// the noise standard deviations used
    pub noise: Noise,
    /// the measurement defects hidden in the logs, when any
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub defects: Option<super::defects::Defects>,
    /// the force terms hidden in pump, actuator and transient logs (`synth --force-term`), as written
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub force_terms: Vec<String>,
    /// the tank-pressure terms hidden in them (`synth --pressure-term`), kPa, as written
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pressure_terms: Vec<String>,
    /// one entry per log, in the order written
    pub logs: Vec<LogTruth>,
}

/// One effect parameter with its name and unit (file units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamValue {
    /// `F_c`, `V_d`, `f_r`, ...
    pub name: String,
    /// `N`, `mL`, `Hz`, ... ("" when unitless)
    pub unit: String,
    /// the value
    pub value: f64,
}

/// The truth of one log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogTruth {
    /// which test
    pub kind: Kind,
    /// path inside the data set, `/`-separated (`instron/pump/pump_01.csv`)
    pub path: String,
    /// number of data rows
    pub rows: usize,
    /// sampling rate, Hz
    pub sample_hz: f64,
    /// tank gauge pressure when the log starts, kPa (the per-log nuisance parameter)
    pub p_t0_kpa: f64,
    /// crosshead speed, mm/s (0 for transients)
    pub speed_mm_s: f64,
    /// pump logs
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pump: Option<PumpTruth>,
    /// actuator logs
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actuator: Option<ActuatorTruth>,
    /// transient logs
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transient: Option<TransientTruth>,
}

/// A pump log's strokes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PumpTruth {
    /// every stroke, in order
    pub strokes: Vec<StrokeTruth>,
    /// tank gauge pressure at the end of the log, kPa
    pub p_end_kpa: f64,
    /// whether the tank reached the plan's target pressure
    pub reached_target: bool,
    /// how far into its first compression the log begins, mm, when it begins in motion
    /// (`synth --pump-start-in-motion`; the first stroke's `t_start_s` is then before the
    /// log's first sample, negative); None: it begins at rest at the top
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_in_motion_mm: Option<f64>,
}

/// One compression-extension stroke of the pump.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StrokeTruth {
    /// when the compression starts, s
    pub t_start_s: f64,
    /// when the compression ends (bottom of the stroke), s
    pub t_bottom_s: f64,
    /// when the extension ends (top again), s
    pub t_end_s: f64,
    /// tank gauge pressure when the compression starts, kPa
    pub p_tank_start_kpa: f64,
    /// tank gauge pressure at the end of the stroke, kPa
    pub p_tank_end_kpa: f64,
    /// pump length d where the check valve opens (the knee d_C), mm; None if it stays shut
    pub knee_d_mm: Option<f64>,
    /// when the check valve opens, s
    pub knee_t_s: Option<f64>,
}

/// An actuator log's events.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorTruth {
    /// when the valve opens (Valve 0 -> 1), s
    pub t_open_s: f64,
    /// tank gauge pressure just before the valve opens, kPa
    pub p_open_kpa: f64,
    /// gauge pressure right after the isothermal equalisation, kPa
    pub p_eq_kpa: f64,
    /// when the extension starts, s
    pub t_extend_s: f64,
    /// when the extension stops at d_max, s
    pub t_stop_s: f64,
}

/// A transient log's dynamics (PHYSICS.md section 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransientTruth {
    /// valve command edge t_c, s
    pub t_c_s: f64,
    /// valve delay tau_d, ms (0 without the effect)
    pub tau_d_ms: f64,
    /// natural frequency omega_n of this log, rad/s
    pub omega_n_rad_s: f64,
    /// damping ratio zeta
    pub zeta: f64,
    /// k1 = 1 / omega_n^2, s^2
    pub k1: f64,
    /// k2 = 2 zeta / omega_n, s
    pub k2: f64,
    /// k3 = 1
    pub k3: f64,
    /// F_static(d_hold), N (pushing positive; Load = -F)
    pub f_static_n: f64,
    /// actuator extension held, mm
    pub d_hold_mm: f64,
    /// line resonance f_r, Hz (None without the effect)
    pub f_r_hz: Option<f64>,
    /// line resonance damping zeta_r
    pub zeta_r: Option<f64>,
}

impl Truth {
    /// The truth as pretty JSON (what `truth.json` holds).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("truth serialises") + "\n"
    }
}
