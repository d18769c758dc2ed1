//! The lumped pneumatic force on the leg (the paper's eq. 9): pump and actuator act in
//! parallel on one prismatic joint, so
//!
//! ```text
//! F_pneu = F_pump(d)              while compressing (d_dot < 0)
//!        = 0                      while extending with the valve shut
//!        = F_static(d) delta(t)   while extending with the valve open (eqs. 6-8)
//! ```
//!
//! Force pushing the leg apart is positive (the pump's compressive resistance and the
//! actuator's push). The joint coordinate `d` is the pump length (the paper's `d`, m);
//! the actuator's extension is `d - actuator_zero`, the pump length at which the actuator
//! sits fully retracted (where the valve opens at the bottom of a stance). At rest
//! (`d_dot = 0`) an open valve means the actuator pushes, a shut one the pump holds.

use crate::model::actuator::ActuatorModel;
use crate::model::band::{self, Band, Stencil, Uncertain};
use crate::model::pump::PumpModel;
use crate::model::transient::TransientModel;
use crate::modelfile::ModelFile;
use crate::units::MM;
use crate::Result;
use std::sync::Arc;

/// The default actuator zero, m: the pump length at which the actuator extension is 0
/// (4 mm, the bottom of a pump stroke in PHYSICS.md section 1).
pub const ACTUATOR_ZERO: f64 = 4.0 * MM;

/// The pump's part of eq. 9: what [`PumpModel`] provides, as a trait so another pump
/// model (or a test double) can stand in.
pub trait PumpForce {
    /// Pump force, compressive positive, N, at length `d` (m), rate `d_dot` (m/s) and
    /// tank pressure `p_tank_gauge` (Pa gauge).
    fn force(&self, d: f64, d_dot: f64, p_tank_gauge: f64) -> f64;
    /// Its derivative in `d`, N/m.
    fn dforce_dd(&self, d: f64, d_dot: f64, p_tank_gauge: f64) -> f64;
}

impl PumpForce for PumpModel {
    fn force(&self, d: f64, d_dot: f64, p_tank_gauge: f64) -> f64 {
        PumpModel::force(self, d, d_dot, p_tank_gauge)
    }
    fn dforce_dd(&self, d: f64, d_dot: f64, p_tank_gauge: f64) -> f64 {
        PumpModel::dforce_dd(self, d, d_dot, p_tank_gauge)
    }
}

/// The state eq. 9 needs at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PneuState {
    /// pump length d, m
    pub d: f64,
    /// dd/dt, m/s (negative while the leg compresses)
    pub d_dot: f64,
    /// tank pressure, Pa gauge: the pump pushes against it; when the valve opened, the
    /// tank pressure just before it did (the actuator's `P_t0`)
    pub p_tank_gauge: f64,
    /// whether the solenoid valve is open (`s_v = 1`)
    pub valve_open: bool,
    /// time since the valve command, s (ignored while it is shut)
    pub t_since_open: f64,
}

/// The lumped pneumatic force of eq. 9, loaded from the three model files.
#[derive(Debug, Clone)]
pub struct PneumaticModel<P: PumpForce = PumpModel> {
    /// the pump
    pub pump: P,
    /// the quasi-static actuator
    pub actuator: ActuatorModel,
    /// the valve transient
    pub transient: TransientModel,
    /// pump length at which the actuator extension is 0, m (default 4 mm, the bottom of
    /// a pump stroke in PHYSICS.md section 1)
    pub actuator_zero: f64,
    /// the three files' covariance and the models the band's differences evaluate
    /// (present when loaded from model files)
    sensitivity: Option<Arc<Sensitivity>>,
}

/// The parameters of the three model files, their covariance, and the parts rebuilt with
/// each parameter moved (what [`PneumaticModel::force_band`] differences).
#[derive(Debug)]
struct Sensitivity {
    params: Uncertain,
    stencils: Vec<Stencil<Parts>>,
}

/// The three parts of eq. 9 as one set of model files gives them.
#[derive(Debug, Clone)]
struct Parts {
    pump: PumpModel,
    actuator: ActuatorModel,
    transient: TransientModel,
}

impl Parts {
    fn of(files: &[ModelFile]) -> Result<Parts> {
        Ok(Parts {
            pump: PumpModel::from_model_file(&files[0])?,
            actuator: ActuatorModel::from_model_file(&files[1])?,
            transient: TransientModel::from_model_file(&files[2])?,
        })
    }
}

/// Eq. 9 from its parts (see [`PneumaticModel::force`]).
fn force_of(
    pump: &impl PumpForce,
    actuator: &ActuatorModel,
    transient: &TransientModel,
    actuator_zero: f64,
    s: &PneuState,
) -> f64 {
    if s.valve_open && s.d_dot >= 0.0 {
        actuator.force_static_at(s.d - actuator_zero, s.p_tank_gauge)
            * transient.response(&[s.t_since_open], 0.0, s.p_tank_gauge)[0]
    } else if s.d_dot > 0.0 {
        0.0
    } else {
        pump.force(s.d, s.d_dot, s.p_tank_gauge)
    }
}

impl PneumaticModel<PumpModel> {
    /// Load the newest model of each kind from a fits folder (`DIR/pump/vNNNN.json`,
    /// `DIR/actuator/...`, `DIR/transient/...`), what a trajectory optimiser starts from.
    ///
    /// ```
    /// use sysid::model::lumped::{PneumaticModel, PneuState};
    /// // the models fitted from the shipped demo data
    /// let m = PneumaticModel::from_fits_dir(std::path::Path::new("fits")).unwrap();
    /// // compressing the leg at 0.2 m/s against a tank at 150 kPa gauge: the pump resists
    /// let s = PneuState { d: 0.03, d_dot: -0.2, p_tank_gauge: 150e3, valve_open: false, t_since_open: 0.0 };
    /// let (f, dfdd) = (m.force(&s), m.dforce_dd(&s));
    /// assert!(f > 0.0 && dfdd.is_finite());
    /// // extending with the valve open, 50 ms after the command: the actuator pushes
    /// let s = PneuState { d: 0.02, d_dot: 0.5, p_tank_gauge: 200e3, valve_open: true, t_since_open: 0.05 };
    /// assert!(m.force(&s) > 0.0);
    /// ```
    pub fn from_fits_dir(dir: &std::path::Path) -> Result<PneumaticModel<PumpModel>> {
        let newest = |kind: crate::dataset::Kind| -> Result<ModelFile> {
            let sub = dir.join(kind.name());
            let (_, path) =
                crate::modelfile::versions(&sub)?
                    .pop()
                    .ok_or_else(|| crate::Error::File {
                        path: sub.clone(),
                        message: format!(
                            "no {} model file (vNNNN.json); fit one with `sysid fit-{}`",
                            kind.name(),
                            kind.name()
                        ),
                    })?;
            ModelFile::load(&path)
        };
        use crate::dataset::Kind;
        Self::from_model_files(
            &newest(Kind::Pump)?,
            &newest(Kind::Actuator)?,
            &newest(Kind::Transient)?,
        )
    }

    /// Load from a pump, an actuator and a transient model file.
    pub fn from_model_files(
        pump: &ModelFile,
        actuator: &ModelFile,
        transient: &ModelFile,
    ) -> Result<PneumaticModel<PumpModel>> {
        let params = Uncertain::of(&[pump, actuator, transient])?;
        let stencils = params.stencils(Parts::of)?;
        let Parts {
            pump,
            actuator,
            transient,
        } = Parts::of(&params.files)?;
        let mut m = PneumaticModel::new(pump, actuator, transient);
        m.sensitivity = Some(Arc::new(Sensitivity { params, stencils }));
        Ok(m)
    }
}

impl<P: PumpForce> PneumaticModel<P> {
    /// Assemble from loaded parts, with the actuator zero at a pump length of 4 mm.
    pub fn new(pump: P, actuator: ActuatorModel, transient: TransientModel) -> PneumaticModel<P> {
        PneumaticModel {
            pump,
            actuator,
            transient,
            actuator_zero: ACTUATOR_ZERO,
            sensitivity: None,
        }
    }

    /// The same model with another actuator zero (pump length, m).
    pub fn with_actuator_zero(mut self, d: f64) -> Self {
        self.actuator_zero = d;
        self
    }

    /// `delta(t)` of the transient at a tank pressure (Pa gauge), `t` after the command.
    pub fn delta(&self, t_since_open: f64, p_t0_gauge: f64) -> f64 {
        self.transient.response(&[t_since_open], 0.0, p_t0_gauge)[0]
    }

    fn actuator_pushes(s: &PneuState) -> bool {
        s.valve_open && s.d_dot >= 0.0
    }

    /// F_pneu, N, pushing the leg apart positive.
    pub fn force(&self, s: &PneuState) -> f64 {
        force_of(
            &self.pump,
            &self.actuator,
            &self.transient,
            self.actuator_zero,
            s,
        )
    }

    /// The delta-method band of F_pneu at a state (N): `var F = g^T C g`, `g = dF/dtheta`
    /// by central differences in the parameters of the three model files (file units),
    /// `C` their covariance (block diagonal: the fits are independent), and the band
    /// `F +- z sigma` holding probability `level` two-sided (0.95: `z` = 1.96; see
    /// [`band`]). It describes the parameters as the files
    /// hold them: a model changed after loading keeps the files' band.
    ///
    /// Fails for a `level` outside (0, 1), or a model assembled with [`Self::new`]
    /// (no covariance: load it with `from_model_files` or `from_fits_dir`).
    pub fn force_band(&self, s: &PneuState, level: f64) -> Result<Band> {
        let z = band::z_of_level(level)?;
        let sens = self.sensitivity.as_ref().ok_or_else(|| {
            crate::Error::Data(
                "this pneumatic model was assembled from parts, without the model files' covariance; load it with PneumaticModel::from_model_files or from_fits_dir for a band".into(),
            )
        })?;
        let zero = self.actuator_zero;
        Ok(sens.params.band(&sens.stencils, self.force(s), z, |p| {
            force_of(&p.pump, &p.actuator, &p.transient, zero, s)
        }))
    }

    /// dF_pneu/dd at fixed `d_dot`, valve state and time, N/m.
    pub fn dforce_dd(&self, s: &PneuState) -> f64 {
        if Self::actuator_pushes(s) {
            self.actuator
                .dforce_dd_at(s.d - self.actuator_zero, s.p_tank_gauge)
                * self.delta(s.t_since_open, s.p_tank_gauge)
        } else if s.d_dot > 0.0 {
            0.0
        } else {
            self.pump.dforce_dd(s.d, s.d_dot, s.p_tank_gauge)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::{KPA, ML};

    /// A linear spring standing in for the pump.
    struct Spring;
    impl PumpForce for Spring {
        fn force(&self, d: f64, _: f64, _: f64) -> f64 {
            1000.0 * (0.104 - d)
        }
        fn dforce_dd(&self, _: f64, _: f64, _: f64) -> f64 {
            -1000.0
        }
    }

    fn model() -> PneumaticModel<Spring> {
        let a = ActuatorModel::baseline(200.0 * ML, 32.5 * MM, 101_325.0, 200.0 * KPA);
        PneumaticModel::new(Spring, a, TransientModel::baseline(63.0, 0.7, 1.0))
    }

    #[test]
    fn the_three_cases_of_eq_9() {
        let m = model();
        let s = PneuState {
            d: 0.05,
            d_dot: -0.1,
            p_tank_gauge: 200.0 * KPA,
            valve_open: false,
            t_since_open: 0.0,
        };
        assert!((m.force(&s) - 1000.0 * 0.054).abs() < 1e-12);
        assert_eq!(m.force(&PneuState { d_dot: 0.1, ..s }), 0.0);
        let open = PneuState {
            d_dot: 0.1,
            valve_open: true,
            t_since_open: 1.0,
            ..s
        };
        let f_static = m.actuator.force_static_at(0.05 - 0.004, 200.0 * KPA);
        assert!(
            (m.force(&open) / f_static - 1.0).abs() < 1e-6,
            "settled delta is 1/k3"
        );
        assert!(
            m.force(&PneuState {
                t_since_open: 0.01,
                ..open
            }) < 0.5 * f_static,
            "rising"
        );
    }

    #[test]
    fn the_slope_matches_a_central_difference() {
        let m = model();
        for s in [
            PneuState {
                d: 0.05,
                d_dot: 0.2,
                p_tank_gauge: 150.0 * KPA,
                valve_open: true,
                t_since_open: 0.03,
            },
            PneuState {
                d: 0.05,
                d_dot: -0.2,
                p_tank_gauge: 150.0 * KPA,
                valve_open: false,
                t_since_open: 0.0,
            },
        ] {
            let h = 1e-6;
            let fd = (m.force(&PneuState { d: s.d + h, ..s })
                - m.force(&PneuState { d: s.d - h, ..s }))
                / (2.0 * h);
            assert!(
                (m.dforce_dd(&s) - fd).abs() < 1e-5 * fd.abs(),
                "{} vs {fd}",
                m.dforce_dd(&s)
            );
        }
    }
}
