//! One parameter of the catalogue as data: its name and unit, its physical bounds, its
//! baseline, and how a fit holds it (scale, start rule, transform), so that the fitters
//! read a row instead of keeping their own per-name code.

use super::{Effect, Kind};

/// Where a fit starts a parameter when no parent model gives its value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// at its nominal magnitude ([`ParamSpec::nominal`]): the pump fit, whose effects
    /// start where PHYSICS.md section 6 expects them
    Nominal,
    /// at its baseline ([`ParamSpec::baseline`]), the effect absent: the actuator fit,
    /// and the sensor offsets everywhere but the transient (they enter linearly)
    Baseline,
    /// from the data, by a rule of the fitter (`fit/transient/start.rs`: the onset for
    /// `tau_d`, the rise times' trend for `beta`, the residual spectrum for `f_r`, ...)
    Data,
}

/// How the solver holds a parameter `v` (file units) as its variable `x`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transform {
    /// `x = v`: free, of either sign
    Linear,
    /// `v = |x|`: the solver may step through zero, the model takes the magnitude
    Magnitude,
    /// `x = 1 / v`, a rate (the leak's `1/tau` in 1/s), started at `1 / max(v, lower)`;
    /// the file value is `1 / x` (the pump fit)
    Rate,
    /// `x = 1 / v`, a rate of either sign (0: no leak, `v` infinite) started at `1 / v`;
    /// the file value is `1 / max(x, 1 / upper)`, never above the upper bound (the
    /// actuator fit)
    SignedRate,
}

/// One parameter of a model or effect, in the units files and reports use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamSpec {
    /// the name PHYSICS.md and `--json` use (`F_c`, `V_t`, ...)
    pub name: &'static str,
    /// the unit of the value in files (`N`, `mL`, ...)
    pub unit: &'static str,
    /// multiply a file value by this to get SI
    pub to_si: f64,
    /// smallest physical value, file units
    pub lower: f64,
    /// largest physical value, file units
    pub upper: f64,
    /// a nominal magnitude (PHYSICS.md), file units: a scale, never a starting guess of the truth
    pub nominal: f64,
    /// the value at which the effect is absent, file units (`F_c = 0`, `n = 1`, `tau =
    /// inf`): what a model without the effect takes; NaN where no value of this
    /// parameter alone switches the effect off (`zeta_r`: `f_r = inf` does)
    pub baseline: f64,
    /// the solver's scale of its variable `x` (solver units: 1/s for a rate)
    pub scale: f64,
    /// where a fit starts it without a parent
    pub start: Start,
    /// how the solver holds it
    pub transform: Transform,
}

impl ParamSpec {
    /// A parameter free in file units (`Transform::Linear`), absent at 0, started at its
    /// nominal magnitude, on the scale 1; the builders below change each of these.
    pub const fn new(
        name: &'static str,
        unit: &'static str,
        to_si: f64,
        (lower, upper): (f64, f64),
        nominal: f64,
    ) -> ParamSpec {
        ParamSpec {
            name,
            unit,
            to_si,
            lower,
            upper,
            nominal,
            baseline: 0.0,
            scale: 1.0,
            start: Start::Nominal,
            transform: Transform::Linear,
        }
    }
    /// The same with the solver scale `scale`.
    pub const fn scale(mut self, scale: f64) -> ParamSpec {
        self.scale = scale;
        self
    }
    /// The same with the baseline `baseline`.
    pub const fn baseline(mut self, baseline: f64) -> ParamSpec {
        self.baseline = baseline;
        self
    }
    /// The same with the start rule `start`.
    pub const fn start(mut self, start: Start) -> ParamSpec {
        self.start = start;
        self
    }
    /// The same with the transform `transform`.
    pub const fn transform(mut self, transform: Transform) -> ParamSpec {
        self.transform = transform;
        self
    }

    /// The solver variable of file value `v` ([`Transform`]).
    pub fn solver_of(&self, v: f64) -> f64 {
        match self.transform {
            Transform::Linear | Transform::Magnitude => v,
            Transform::Rate => 1.0 / v.max(self.lower),
            Transform::SignedRate => 1.0 / v,
        }
    }

    /// The solver start: `given` (a parent's value, file units) where there is one, else
    /// the start rule's value; None for a [`Start::Data`] parameter without `given`.
    pub fn solver_start(&self, given: Option<f64>) -> Option<f64> {
        let rule = match self.start {
            Start::Nominal => Some(self.nominal),
            Start::Baseline => Some(self.baseline),
            Start::Data => None,
        };
        given.or(rule).map(|v| self.solver_of(v))
    }

    /// The physical value (file units) of solver variable `x`: `x`, `|x|`, or `1 / x`
    /// (infinite at 0) for the rates.
    pub fn value(&self, x: f64) -> f64 {
        match self.transform {
            Transform::Linear => x,
            Transform::Magnitude => x.abs(),
            Transform::Rate | Transform::SignedRate => {
                if x != 0.0 {
                    1.0 / x
                } else {
                    f64::INFINITY
                }
            }
        }
    }

    /// [`ParamSpec::value`] in SI: `value(x) * to_si`.
    pub fn si(&self, x: f64) -> f64 {
        self.value(x) * self.to_si
    }

    /// The value a model file records for solver variable `x` (file units), and its
    /// derivative `d value / d x` (for the covariance).
    pub fn file_value(&self, x: f64) -> (f64, f64) {
        match self.transform {
            Transform::Linear => (x, 1.0),
            Transform::Magnitude => (x.abs(), x.signum()),
            Transform::Rate => (1.0 / x, -1.0 / (x * x)),
            Transform::SignedRate => {
                let r = x.max(1.0 / self.upper);
                (1.0 / r, -1.0 / (r * r))
            }
        }
    }
}

/// A parameter of the catalogue named in code: the effect and its place among the
/// effect's parameters. Code that reads a parameter by its role (a model file's `F_c`,
/// the synthesiser's dead volume) goes through one of these constants, so a renamed or
/// reordered parameter is one edit in the catalogue (the unit tests check each constant
/// against every kind its effect applies to).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Param(pub Effect, pub usize);

impl Param {
    /// Its spec for `kind`, None where the effect does not apply or has no such parameter
    /// (`P_OFF` on a transient).
    pub fn spec(self, kind: Kind) -> Option<&'static ParamSpec> {
        self.0.params(kind).get(self.1)
    }
    /// Its value in SI read by name through `get` (file units), its baseline in SI where
    /// `get` has none, and 0 where the kind has no such parameter.
    pub fn si_or_baseline(self, kind: Kind, get: impl Fn(&str) -> Option<f64>) -> f64 {
        match self.spec(kind) {
            Some(s) => get(s.name).unwrap_or(s.baseline) * s.to_si,
            None => 0.0,
        }
    }
}

/// Coulomb seal friction `F_c`, N
pub const F_C: Param = Param(Effect::SealFriction, 0);
/// viscous friction `c_v`, N*s/mm
pub const C_V: Param = Param(Effect::ViscousFriction, 0);
/// dead volume, mL: the pump's `V_c`, the actuator's `V_d`
pub const DEAD_VOLUME: Param = Param(Effect::DeadVolume, 0);
/// check-valve cracking pressure `dP_c`, kPa
pub const DP_C: Param = Param(Effect::ValveCracking, 0);
/// polytropic index `n`
pub const N: Param = Param(Effect::Polytropic, 0);
/// tank leak time constant `tau`, s
pub const TAU: Param = Param(Effect::Leak, 0);
/// actuator (piston-seal) leak time constant `tau_a`, s
pub const TAU_A: Param = Param(Effect::ActuatorLeak, 0);
/// valve delay `tau_d`, ms
pub const TAU_D: Param = Param(Effect::ValveDelay, 0);
/// pressure exponent `beta` of `omega_n`
pub const BETA: Param = Param(Effect::PressureDependence, 0);
/// line resonance frequency `f_r`, Hz
pub const F_R: Param = Param(Effect::LineResonance, 0);
/// line resonance damping `zeta_r`
pub const ZETA_R: Param = Param(Effect::LineResonance, 1);
/// the load cell's offset `F_off`, N
pub const F_OFF: Param = Param(Effect::LoadCellOffset, 0);
/// the tank pressure sensor's offset `P_off`, kPa (where the kind scores tank pressure)
pub const P_OFF: Param = Param(Effect::LoadCellOffset, 1);
/// the force transducer's lag `tau_F`, s
pub const TAU_F: Param = Param(Effect::SensorLag, 0);
/// the tank pressure transducer's lag `tau_P`, s
pub const TAU_P: Param = Param(Effect::SensorLag, 1);

/// Every [`Param`] constant, in catalogue order.
pub const ALL_PARAMS: [Param; 15] = [
    F_C,
    C_V,
    DEAD_VOLUME,
    DP_C,
    N,
    TAU,
    TAU_A,
    TAU_D,
    BETA,
    F_R,
    ZETA_R,
    F_OFF,
    P_OFF,
    TAU_F,
    TAU_P,
];
