//! `load-cell-offset` (PHYSICS.md section 6): the sensors read a constant too high or too
//! low, a tare error.
//!
//! `F_meas = F + F_off` on every kind's force (in the kind's convention: pump compression
//! positive, actuator and transient pushing positive), and `P_meas = P_t + P_off` on the
//! tank pressure where a kind scores it (pump, actuator). The offset belongs to the
//! measurement, not to the robot: models predict the readings with it, and the exports,
//! which give the controller the robot's force, leave it out.

use crate::dataset::Kind;
use crate::effect::param::{Param, F_OFF, P_OFF};
use crate::model::Effect;
use crate::modelfile::ModelFile;

/// The offsets of the force and tank-pressure readings, SI.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorOffset {
    /// `F_off`, N, added to the force reading
    pub force: f64,
    /// `P_off`, Pa, added to the tank-pressure reading (0 where the kind does not score it)
    pub pressure: f64,
}

impl SensorOffset {
    /// No offset: the baseline.
    pub const NONE: SensorOffset = SensorOffset {
        force: 0.0,
        pressure: 0.0,
    };

    /// The offsets of a model file (`F_off` N, `P_off` kPa), zero when it has no
    /// `load-cell-offset`.
    pub fn of_model_file(m: &ModelFile) -> SensorOffset {
        if !m.effects.contains(&Effect::LoadCellOffset) {
            return SensorOffset::NONE;
        }
        let get =
            |p: Param| p.si_or_baseline(m.kind, |name| m.value(name).filter(|v| v.is_finite()));
        SensorOffset {
            force: get(F_OFF),
            pressure: get(P_OFF),
        }
    }

    /// Whether `kind` has a pressure offset parameter (`P_off`): the kinds that score
    /// tank pressure.
    pub fn has_pressure(kind: Kind) -> bool {
        P_OFF.spec(kind).is_some()
    }

    /// The force reading of a model force `f`, N: `f + F_off`.
    pub fn force_reading(&self, f: f64) -> f64 {
        f + self.force
    }

    /// The tank-pressure reading of a model pressure `p`, Pa: `p + P_off`.
    pub fn pressure_reading(&self, p: f64) -> f64 {
        p + self.pressure
    }
}
