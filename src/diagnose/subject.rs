//! What diagnosis needs from a kind of model: fit it with a set of effects (from a parent's
//! parameters, on all data or on one half), and evaluate it sample by sample.

use super::evidence::var;
use crate::dataset::Kind;
use crate::model::Effect;
use crate::modelfile::ModelFile;
use crate::Result;

/// Which part of the data a fit or an evaluation uses. The halves are whole files or whole
/// strokes, alternating, never neighbouring samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// everything
    All,
    /// the half a held-out check trains on
    Train,
    /// the other half, held out of that fit
    Test,
}

/// A physical variable an effect acts through, sample by sample.
#[derive(Debug, Clone)]
pub struct Variable {
    /// name for people ("direction of motion", "speed (mm/s)", ...)
    pub name: &'static str,
    /// values aligned with the residuals
    pub values: Vec<f64>,
}

impl Variable {
    /// A named variable.
    pub fn new(name: &'static str, values: Vec<f64>) -> Variable {
        Variable { name, values }
    }
}

/// A model evaluated on data, sample by sample.
#[derive(Debug, Clone, Default)]
pub struct Evaluation {
    /// measured minus modelled force, N
    pub force_residual: Vec<f64>,
    /// measured minus modelled tank pressure, kPa (empty when the model predicts none)
    pub pressure_residual: Vec<f64>,
    /// measured force, N (for NRMSE fit %)
    pub force: Vec<f64>,
    /// modelled force, N
    pub force_model: Vec<f64>,
    /// time within its file, s
    pub time: Vec<f64>,
    /// index of the file each sample came from
    pub file: Vec<usize>,
    /// the file line of each sample (1-based; 0 where not known)
    pub line: Vec<usize>,
    /// the files, by index
    pub files: Vec<String>,
    /// regime of each sample, an index into `regime_names`
    pub regime: Vec<u16>,
    /// the regimes' names
    pub regime_names: Vec<String>,
    /// physical variables effects act through
    pub variables: Vec<Variable>,
    /// noise floor of the force channel estimated from the data, N
    pub force_noise: f64,
    /// noise floor of the pressure channel, kPa (NaN when none)
    pub pressure_noise: f64,
    /// median sample interval, s
    pub dt: f64,
    /// whether every log ran at (about) one speed, so that seal and viscous friction are the same offset
    pub single_speed: bool,
    /// per sample, the variables user effects act through, in the order of
    /// [`crate::effect_file::formula::VARIABLES`] (d mm, v = dd/dt mm/s, P_c and P_t kPa
    /// gauge, t s, stroke, A mm^2); empty where the subject gives none
    pub physical: Vec<[f64; 7]>,
}

impl Evaluation {
    /// Append a sample's measured and modelled force, N, and their difference, the residual.
    pub fn push_force(&mut self, measured: f64, modelled: f64) {
        self.force.push(measured);
        self.force_model.push(modelled);
        self.force_residual.push(measured - modelled);
    }

    /// Append where a sample stands: its time within its file (s), the file's index, the
    /// file line (1-based; 0 where not known) and its regime.
    pub fn push_place(&mut self, time: f64, file: usize, line: usize, regime: &str) {
        self.time.push(time);
        self.file.push(file);
        self.line.push(line);
        self.push_regime(regime);
    }

    /// Append the regime `name` for the next sample.
    pub fn push_regime(&mut self, name: &str) {
        let i = match self.regime_names.iter().position(|n| n == name) {
            Some(i) => i,
            None => {
                self.regime_names.push(name.to_string());
                self.regime_names.len() - 1
            }
        };
        self.regime.push(i as u16);
    }

    /// The regime name of sample `i`.
    pub fn regime_of(&self, i: usize) -> &str {
        &self.regime_names[self.regime[i] as usize]
    }

    /// A variable by name.
    pub fn variable(&self, name: &str) -> Option<&[f64]> {
        self.variables
            .iter()
            .find(|v| v.name == name)
            .map(|v| v.values.as_slice())
    }

    /// chi^2 of PHYSICS.md section 7: each channel's residuals over its noise floor, squared, summed.
    pub fn chi2(&self) -> f64 {
        let f: f64 = self
            .force_residual
            .iter()
            .map(|r| (r / self.force_noise).powi(2))
            .sum();
        let p: f64 = if self.pressure_noise.is_finite() && self.pressure_noise > 0.0 {
            self.pressure_residual
                .iter()
                .map(|r| (r / self.pressure_noise).powi(2))
                .sum()
        } else {
            0.0
        };
        f + p
    }

    /// Scored samples N.
    pub fn n(&self) -> usize {
        self.force_residual.len()
            + if self.pressure_noise.is_finite() {
                self.pressure_residual.len()
            } else {
                0
            }
    }
}

/// The physical variables of quasi-static logs (pump and actuator), sample by sample: the
/// direction of motion (-1, 0, 1), the speed (mm/s), the length (mm), the tank pressure
/// (kPa gauge) and the time (s).
#[derive(Debug, Clone, Default)]
pub struct QuasiStatic {
    dir: Vec<f64>,
    speed: Vec<f64>,
    d: Vec<f64>,
    p: Vec<f64>,
    time: Vec<f64>,
}

impl QuasiStatic {
    /// Append one sample: direction, speed mm/s, length mm, tank pressure kPa, time s.
    pub fn push(&mut self, dir: f64, speed: f64, d: f64, p: f64, time: f64) {
        self.dir.push(dir);
        self.speed.push(speed);
        self.d.push(d);
        self.p.push(p);
        self.time.push(time);
    }

    /// The variables: these five, in that order, then `more`.
    pub fn variables(self, more: impl IntoIterator<Item = Variable>) -> Vec<Variable> {
        let mut v = vec![
            Variable::new(var::DIRECTION, self.dir),
            Variable::new(var::SPEED, self.speed),
            Variable::new(var::D, self.d),
            Variable::new(var::PRESSURE, self.p),
            Variable::new(var::TIME, self.time),
        ];
        v.extend(more);
        v
    }
}

/// A kind of model that diagnosis can refit and evaluate.
pub trait Subject: Sync {
    /// pump, actuator or transient
    fn kind(&self) -> Kind;
    /// Fit the model with exactly `effects`, starting from `start`'s parameters where it has them,
    /// on `part` of the data. Returns the model file (not written).
    fn fit(&self, effects: &[Effect], start: &ModelFile, part: Part) -> Result<ModelFile>;
    /// Evaluate a model on `part` of the data.
    fn evaluate(&self, model: &ModelFile, part: Part) -> Result<Evaluation>;
    /// Whether the data can be split into halves for a held-out check.
    fn can_hold_out(&self) -> bool;
}
