//! Where each parameter of the Boyle-law fit sits in the solver's vector, and the maps
//! between the solver's unbounded values and the physical parameters (the sigmoids of
//! the module docs of [`super`]).

use crate::dataset::Kind;
use crate::model::offset::SensorOffset;
use crate::model::pump::{BoyleParams, Geometry};
use crate::model::Effect;
use crate::rig::Rig;
use crate::units::{KPA, ML, MM};

/// Where each parameter sits in the solver's vector for a set of effects.
#[derive(Debug, Clone, PartialEq)]
pub struct BoyleLayout {
    /// effects, in catalogue order
    pub effects: Vec<Effect>,
    /// number of logs (one initial tank pressure each)
    pub logs: usize,
    /// ambient pressure, Pa
    pub p0: f64,
    /// the ranges of `V_t`, `bore1`, `bore2`, `l2` (file units), and whether each is
    /// mapped on a log scale; `l1` lies between `l2 + 0.05 mm` and `d_max`
    pub bounds: [(f64, f64, bool); BASE - 1],
    /// pump length at the top of a stroke, mm
    pub d_max: f64,
}

pub(super) const BASE: usize = 5;

pub(super) fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

impl BoyleLayout {
    /// The layout for these effects and logs, with ranges around the rig's nominal values.
    pub fn new(effects: Vec<Effect>, logs: usize, rig: &Rig) -> BoyleLayout {
        let (v, b1, b2) = (
            rig.tank_volume / ML,
            rig.pump_bore1 / MM,
            rig.pump_bore2 / MM,
        );
        let (l2, dmax) = (rig.pump_l2 / MM, rig.pump_initial_length / MM);
        BoyleLayout {
            effects,
            logs,
            p0: rig.p0,
            bounds: [
                (0.2 * v, 5.0 * v, true),
                (0.75 * b1, 1.33 * b1, true),
                (0.75 * b2, 1.33 * b2, true),
                (0.3 * l2, (dmax - 2.0).max(0.3 * l2 + 1.0), false),
            ],
            d_max: dmax,
        }
    }

    /// `l1` (mm) from `l2` (mm) and its solver value, and `d l1 / d x4`.
    pub(super) fn l1_of(&self, l2: f64, x: f64) -> (f64, f64) {
        let lo = l2 + 0.05;
        let s = sigmoid(x);
        (
            lo + (self.d_max - lo) * s,
            (self.d_max - lo) * s * (1.0 - s),
        )
    }

    /// Geometric parameter `i` (file units) at solver value `x`, and its derivative.
    pub(crate) fn geo(&self, i: usize, x: f64) -> (f64, f64) {
        let (lo, hi, log) = self.bounds[i];
        let s = sigmoid(x);
        if log {
            let (a, b) = (lo.ln(), hi.ln());
            let v = (a + (b - a) * s).exp();
            (v, v * (b - a) * s * (1.0 - s))
        } else {
            (lo + (hi - lo) * s, (hi - lo) * s * (1.0 - s))
        }
    }

    /// The solver value of geometric parameter `i` at file value `v` (clamped inside its range).
    pub(crate) fn geo_inv(&self, i: usize, v: f64) -> f64 {
        let (lo, hi, log) = self.bounds[i];
        let u = if log {
            (v.max(1e-300).ln() - lo.ln()) / (hi.ln() - lo.ln())
        } else {
            (v - lo) / (hi - lo)
        };
        Self::logit(u)
    }

    /// A start inside the sigmoid's live range: a parent at a bound must still be able to move.
    fn logit(u: f64) -> f64 {
        let u = u.clamp(0.02, 0.98);
        (u / (1.0 - u)).ln()
    }

    /// Model parameters (without nuisance).
    pub fn n_model(&self) -> usize {
        BASE + self
            .effects
            .iter()
            .map(|e| e.params(Kind::Pump).len())
            .sum::<usize>()
    }
    /// All parameters.
    pub fn n_params(&self) -> usize {
        self.n_model() + self.logs
    }
    /// Where the first parameter of `e` sits in the solver vector.
    pub(super) fn slot(&self, e: Effect) -> Option<usize> {
        let k = self.effects.iter().position(|x| *x == e)?;
        Some(
            BASE + self.effects[..k]
                .iter()
                .map(|x| x.params(Kind::Pump).len())
                .sum::<usize>(),
        )
    }
    /// The sensor offsets at solver vector `x` (`load-cell-offset`: `F_off` N, `P_off` kPa).
    pub fn offset(&self, x: &[f64]) -> SensorOffset {
        self.slot(Effect::LoadCellOffset)
            .map(|k| SensorOffset {
                force: x[k],
                pressure: x[k + 1] * KPA,
            })
            .unwrap_or(SensorOffset::NONE)
    }
    /// The readings' lags at solver vector `x` (`sensor-lag`: `tau_F = |x|`, `tau_P = |x|`, s).
    pub fn lag(&self, x: &[f64]) -> crate::model::lag::SensorLag {
        self.slot(Effect::SensorLag)
            .map(|k| crate::model::lag::SensorLag {
                force: x[k].abs(),
                pressure: x[k + 1].abs(),
            })
            .unwrap_or_default()
    }
    /// The physical parameters at solver vector `x`, or None outside the domain.
    pub fn params(&self, x: &[f64]) -> Option<BoyleParams> {
        let v_t = self.geo(0, x[0]).0 * ML;
        let (b1, b2) = (self.geo(1, x[1]).0 * MM, self.geo(2, x[2]).0 * MM);
        let l2 = self.geo(3, x[3]).0;
        let l1 = self.l1_of(l2, x[4]).0 * MM;
        let l2 = l2 * MM;
        let mut params = BoyleParams {
            p0: self.p0,
            v_t,
            geometry: Geometry::new(b1, b2, l2, l1, 0.0),
            f_c: 0.0,
            c_v: 0.0,
            dp_c: 0.0,
            n: 1.0,
            leak_rate: 0.0,
        };
        // the baseline (no effect), then each effect's parameters in SI through its
        // row's transform (the leak's rate `x` as `tau = 1 / x`)
        for &e in &self.effects {
            let k = self.slot(e)?;
            let specs = e.params(Kind::Pump);
            let si = |i: usize| Ok::<f64, ()>(specs[i].si(x[k + i]));
            if !params.set_effect(e, si).ok()? {
                return None;
            }
        }
        if !(l2 > 0.0) || !(0.5..=2.0).contains(&params.n) || !v_t.is_finite() {
            return None;
        }
        Some(params)
    }
    /// File-unit values and names of the model parameters, and the Jacobian of the map
    /// from solver vector to them (for the covariance).
    pub(super) fn file_values(
        &self,
        x: &[f64],
    ) -> (Vec<(&'static str, &'static str, f64)>, Vec<Vec<f64>>) {
        let k = self.n_model();
        let mut g = vec![vec![0.0; k]; k];
        let gv: Vec<(f64, f64)> = (0..BASE - 1).map(|i| self.geo(i, x[i])).collect();
        let (l1, dl1) = self.l1_of(gv[3].0, x[4]);
        let s4 = sigmoid(x[4]);
        let mut v = vec![
            ("V_t", "mL", gv[0].0),
            ("bore1", "mm", gv[1].0),
            ("bore2", "mm", gv[2].0),
            ("l2", "mm", gv[3].0),
            ("l1", "mm", l1),
        ];
        g[0][0] = gv[0].1;
        g[1][1] = gv[1].1;
        g[2][2] = gv[2].1;
        g[3][3] = gv[3].1;
        g[4][3] = gv[3].1 * (1.0 - s4);
        g[4][4] = dl1;
        // each effect's parameter through its row's transform (the leak: tau = 1 / x)
        for (i, spec) in (BASE..).zip(self.specs()) {
            let (value, dv) = spec.file_value(x[i]);
            v.push((spec.name, spec.unit, value));
            g[i][i] = dv;
        }
        (v, g)
    }
    /// The solver start: from `start` (file units by name) where given, else the rig's
    /// nominal values and the effects' nominal magnitudes; tank pressures from the readings.
    pub fn start(
        &self,
        rig: &Rig,
        start: Option<&std::collections::BTreeMap<String, f64>>,
        p_t0: &[f64],
    ) -> Vec<f64> {
        let get = |name: &str, nominal: f64| {
            start
                .and_then(|s| s.get(name).copied())
                .filter(|v| v.is_finite())
                .unwrap_or(nominal)
        };
        let l2 = get("l2", rig.pump_l2 / MM);
        let l1 = get("l1", rig.pump_l1 / MM).max(l2 + 0.1);
        let mut x = vec![
            self.geo_inv(0, get("V_t", rig.tank_volume / ML)),
            self.geo_inv(1, get("bore1", rig.pump_bore1 / MM)),
            self.geo_inv(2, get("bore2", rig.pump_bore2 / MM)),
            self.geo_inv(3, l2),
            {
                let lo = self.geo(3, self.geo_inv(3, l2)).0 + 0.05;
                Self::logit((l1 - lo) / (self.d_max - lo))
            },
        ];
        // each effect's parameter by its row: the parent's value, else its start rule
        // (the nominal magnitude; the offsets' baseline of zero, as they enter linearly),
        // through its transform (the leak as the rate 1 / max(tau, 1 s))
        for spec in self.specs() {
            let given = start
                .and_then(|s| s.get(spec.name).copied())
                .filter(|v| v.is_finite());
            x.push(
                spec.solver_start(given)
                    .expect("pump parameters start at a rule of their row"),
            );
        }
        x.extend(p_t0.iter().map(|p| p / KPA));
        x
    }
    /// The solver's scale of each variable: 1 for the geometry, each effect's row's
    /// scale, 100 kPa for the tank pressures.
    pub(super) fn scales(&self) -> Vec<f64> {
        let mut s = vec![1.0; BASE];
        s.extend(self.specs().map(|p| p.scale));
        s.extend(std::iter::repeat_n(100.0, self.logs));
        s
    }

    /// The effects' parameters of the pump's rows, in solver order.
    fn specs(&self) -> impl Iterator<Item = &'static crate::model::ParamSpec> + '_ {
        self.effects
            .iter()
            .flat_map(|e| e.params(Kind::Pump).iter())
    }
}
