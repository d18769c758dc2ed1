//! The rig as it really is and the test plans: what the tester does in each log, and
//! the measurement noise. File units throughout (mm, mL, kPa, s, Hz).

use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// The rig as it really is (file units). It may differ from the nominal `rig.toml`
/// ([`crate::synth::SynthConfig::nominal`]): the fitters start from `rig.toml` and must find this.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigTruth {
    /// ambient absolute pressure P0, kPa
    pub p0_kpa: f64,
    /// tank volume V_t, mL
    pub tank_volume_ml: f64,
    /// pump stage-1 bore (d > l1), mm
    pub pump_bore1_mm: f64,
    /// pump stage-2 bore (d <= l2), mm
    pub pump_bore2_mm: f64,
    /// end of stage 2, l2, mm
    pub pump_l2_mm: f64,
    /// start of stage 1, l1, mm
    pub pump_l1_mm: f64,
    /// pump length at the top of a stroke (where a pump log's Extension is 0), mm
    pub pump_d_max_mm: f64,
    /// pump length at the bottom of a stroke, mm
    pub pump_d_min_mm: f64,
    /// actuator bore, mm
    pub actuator_bore_mm: f64,
    /// actuator extension where an actuator log's Extension is 0, mm
    pub actuator_d0_mm: f64,
    /// actuator extension at the end of a quasi-static test, mm
    pub actuator_d_max_mm: f64,
    /// transient natural frequency omega_n / (2 pi) at the reference pressure, Hz
    pub transient_f_n_hz: f64,
    /// transient damping ratio zeta
    pub transient_zeta: f64,
}

impl Default for RigTruth {
    fn default() -> Self {
        RigTruth {
            p0_kpa: 101.325,
            tank_volume_ml: 200.0,
            pump_bore1_mm: 14.0,
            pump_bore2_mm: 17.0,
            pump_l2_mm: 50.0,
            pump_l1_mm: 56.0,
            pump_d_max_mm: 104.0,
            pump_d_min_mm: 4.0,
            actuator_bore_mm: 32.5,
            actuator_d0_mm: 0.0,
            actuator_d_max_mm: 100.0,
            transient_f_n_hz: 10.0,
            transient_zeta: 0.7,
        }
    }
}

/// The `--rig KEY=VALUE` keys: (key, what it sets, unit).
pub const RIG_KEYS: [(&str, &str, &str); 13] = [
    ("P0", "ambient absolute pressure", "kPa"),
    ("V_t", "tank volume", "mL"),
    ("bore1", "pump stage-1 bore (d > l1)", "mm"),
    ("bore2", "pump stage-2 bore (d <= l2)", "mm"),
    ("l2", "pump end of stage 2", "mm"),
    ("l1", "pump start of stage 1", "mm"),
    ("d_max", "pump length at the top of a stroke", "mm"),
    ("d_min", "pump length at the bottom of a stroke", "mm"),
    ("bore_pa", "actuator bore", "mm"),
    ("d0_pa", "actuator extension where Extension is 0", "mm"),
    ("d_max_pa", "actuator extension at the end of a test", "mm"),
    ("f_n", "transient natural frequency omega_n/(2 pi)", "Hz"),
    ("zeta", "transient damping ratio", ""),
];

impl RigTruth {
    /// Set one value by its `--rig` key (see [`RIG_KEYS`]).
    pub fn set(&mut self, key: &str, value: f64) -> std::result::Result<(), String> {
        let slot = match key.trim() {
            "P0" => &mut self.p0_kpa,
            "V_t" => &mut self.tank_volume_ml,
            "bore1" => &mut self.pump_bore1_mm,
            "bore2" => &mut self.pump_bore2_mm,
            "l2" => &mut self.pump_l2_mm,
            "l1" => &mut self.pump_l1_mm,
            "d_max" => &mut self.pump_d_max_mm,
            "d_min" => &mut self.pump_d_min_mm,
            "bore_pa" => &mut self.actuator_bore_mm,
            "d0_pa" => &mut self.actuator_d0_mm,
            "d_max_pa" => &mut self.actuator_d_max_mm,
            "f_n" => &mut self.transient_f_n_hz,
            "zeta" => &mut self.transient_zeta,
            other => {
                let keys: Vec<&str> = RIG_KEYS.iter().map(|k| k.0).collect();
                return Err(format!(
                    "unknown rig key `{other}`; the keys are: {}",
                    keys.join(", ")
                ));
            }
        };
        *slot = value;
        Ok(())
    }

    pub(crate) fn check(&self) -> Result<()> {
        let bad = |what: &str| Err(Error::Data(format!("synth: the true rig {what}")));
        let all = [
            self.p0_kpa,
            self.tank_volume_ml,
            self.pump_bore1_mm,
            self.pump_bore2_mm,
            self.pump_l2_mm,
            self.pump_l1_mm,
            self.pump_d_max_mm,
            self.pump_d_min_mm,
            self.actuator_bore_mm,
            self.actuator_d_max_mm,
            self.transient_f_n_hz,
            self.transient_zeta,
        ];
        if all.iter().any(|v| !(v.is_finite() && *v > 0.0)) || !self.actuator_d0_mm.is_finite() {
            return bad("needs positive, finite values (every key but d0_pa)");
        }
        if self.pump_l2_mm >= self.pump_l1_mm {
            return bad("needs l2 < l1");
        }
        if self.pump_d_min_mm >= self.pump_d_max_mm {
            return bad("needs d_min < d_max");
        }
        Ok(())
    }
}

/// One pump log: the tester's speed and the tank's gauge pressure when the log starts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PumpRun {
    /// crosshead speed, mm/s (compression and extension)
    pub speed_mm_s: f64,
    /// tank gauge pressure at the start of the log, kPa
    pub p_start_kpa: f64,
}

/// The pump test plan (PHYSICS.md section 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PumpPlan {
    /// one log per run
    pub runs: Vec<PumpRun>,
    /// stop after the stroke that brings the tank to this gauge pressure, kPa
    pub target_kpa: f64,
    /// never more strokes than this per log
    pub max_strokes: usize,
    /// sampling rate, Hz
    pub sample_hz: f64,
    /// rest at the top before the first stroke, s
    pub lead_s: f64,
    /// rest at the top between strokes, s
    pub dwell_top_s: f64,
    /// rest at the bottom of each stroke, s
    pub dwell_bottom_s: f64,
    /// each log begins in motion, this far into its first compression, mm (`synth
    /// --pump-start-in-motion`): the rest before it and the compression up to there are
    /// not logged, as a tensile tester that logs from when its crosshead moves leaves
    /// them out (0: from the first sample that moves); None: a rest first
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_in_motion_mm: Option<f64>,
}

impl Default for PumpPlan {
    fn default() -> Self {
        PumpPlan {
            runs: vec![
                PumpRun {
                    speed_mm_s: 10.0,
                    p_start_kpa: 0.0,
                },
                PumpRun {
                    speed_mm_s: 5.0,
                    p_start_kpa: 100.0,
                },
            ],
            target_kpa: 225.0,
            max_strokes: 60,
            sample_hz: 50.0,
            lead_s: 1.0,
            dwell_top_s: 0.5,
            dwell_bottom_s: 0.2,
            start_in_motion_mm: None,
        }
    }
}

/// The quasi-static actuator test plan (PHYSICS.md section 4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorPlan {
    /// one log per initial tank gauge pressure, kPa
    pub p_t0_kpa: Vec<f64>,
    /// extension speed, mm/s
    pub speed_mm_s: f64,
    /// per log, its extension speed, mm/s (one per pressure of `p_t0_kpa`); empty: every
    /// log at `speed_mm_s`
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub speeds_mm_s: Vec<f64>,
    /// sampling rate, Hz
    pub sample_hz: f64,
    /// valve shut at d = 0 before it opens, s
    pub shut_s: f64,
    /// valve open at d = 0 before the tester extends, s
    pub hold_s: f64,
    /// at rest at d_max after the extension, s
    pub tail_s: f64,
}

impl Default for ActuatorPlan {
    fn default() -> Self {
        ActuatorPlan {
            p_t0_kpa: vec![100.0, 150.0, 200.0, 250.0],
            speed_mm_s: 5.0,
            speeds_mm_s: vec![],
            sample_hz: 50.0,
            shut_s: 2.0,
            hold_s: 1.0,
            tail_s: 0.5,
        }
    }
}

impl ActuatorPlan {
    /// The extension speed of log `i`, mm/s: its own of `speeds_mm_s`, else `speed_mm_s`.
    pub fn speed_of(&self, i: usize) -> f64 {
        self.speeds_mm_s.get(i).copied().unwrap_or(self.speed_mm_s)
    }
}

/// The valve-step transient plan (PHYSICS.md section 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransientPlan {
    /// one log per tank gauge pressure, kPa
    pub p_t0_kpa: Vec<f64>,
    /// sampling rate, Hz
    pub sample_hz: f64,
    /// log length, s
    pub duration_s: f64,
    /// valve command edge t_c, s
    pub t_c_s: f64,
    /// actuator extension held by the tester, mm
    pub d_hold_mm: f64,
}

impl Default for TransientPlan {
    fn default() -> Self {
        TransientPlan {
            p_t0_kpa: vec![100.0, 150.0, 200.0, 250.0],
            sample_hz: 5000.0,
            duration_s: 0.4,
            t_c_s: 0.05,
            d_hold_mm: 0.0,
        }
    }
}

/// Gaussian noise standard deviations (PHYSICS.md section 6), file units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Noise {
    /// Instron load cell (pump, actuator), N
    pub load_n: f64,
    /// fast DAQ load cell (transient), N
    pub transient_load_n: f64,
    /// tank pressure sensor, kPa
    pub pressure_kpa: f64,
    /// crosshead displacement, mm
    pub extension_mm: f64,
}

impl Default for Noise {
    fn default() -> Self {
        Noise {
            load_n: 0.05,
            transient_load_n: 0.2,
            pressure_kpa: 0.15,
            extension_mm: 0.002,
        }
    }
}

impl Noise {
    /// Every level multiplied by `k` (`--noise-scale`).
    pub fn scaled(&self, k: f64) -> Noise {
        Noise {
            load_n: self.load_n * k,
            transient_load_n: self.transient_load_n * k,
            pressure_kpa: self.pressure_kpa * k,
            extension_mm: self.extension_mm * k,
        }
    }
}
