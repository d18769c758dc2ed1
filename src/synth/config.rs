//! What to simulate: the effects and their parameters, with the true rig, the test plans,
//! the noise (`plan.rs`) and how the logs are written.
//!
//! Everything here is in file units (mm, mL, kPa, s, Hz), as flags and `truth.json` use
//! them; the simulators convert to SI once, through [`SynthConfig::physics`].

use super::plan::{ActuatorPlan, Noise, PumpPlan, RigTruth, TransientPlan};
use super::writer::WriterStyle;
use crate::dataset::Kind;
use crate::effect::param::{P_OFF, TAU_P};
use crate::model::effects::Effect;
use crate::rig::RawRig;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Everything `simulate` and `write` need.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynthConfig {
    /// noise seed: the same seed gives the same bytes
    pub seed: u64,
    /// which tests to simulate
    pub kinds: Vec<Kind>,
    /// effects switched on for every kind they apply to (`Effect::applies_to`), with their
    /// parameters in file units and `ParamSpec` order (a missing trailing value takes the
    /// nominal magnitude, e.g. `zeta_r` of `line-resonance`)
    pub effects: BTreeMap<Effect, Vec<f64>>,
    /// per-kind effects: these replace `effects` for that kind only
    pub kind_effects: BTreeMap<Kind, BTreeMap<Effect, Vec<f64>>>,
    /// the rig as it really is
    pub truth: RigTruth,
    /// pump logs
    pub pump: PumpPlan,
    /// actuator logs
    pub actuator: ActuatorPlan,
    /// transient logs
    pub transient: TransientPlan,
    /// measurement noise
    pub noise: Noise,
    /// how the logs are written
    pub style: WriterStyle,
    /// what `rig.toml` says (nominal values, FORMATS.md defaults)
    pub nominal: RawRig,
    /// measurement defects hidden in the logs (none by default)
    pub defects: super::defects::Defects,
    /// force terms hidden in pump, actuator and transient logs, as written (`synth --force-term`,
    /// [`super::force_terms`]); none by default
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub force_terms: Vec<String>,
    /// tank-pressure terms hidden in pump and actuator logs, kPa, added to the measured
    /// pressure (`synth --pressure-term`); none by default
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pressure_terms: Vec<String>,
}

impl Default for SynthConfig {
    /// The nominal PHYSICS.md rig, all three kinds, no effects.
    fn default() -> Self {
        SynthConfig {
            seed: 1,
            kinds: Kind::ALL.to_vec(),
            effects: BTreeMap::new(),
            kind_effects: BTreeMap::new(),
            truth: RigTruth::default(),
            pump: PumpPlan::default(),
            actuator: ActuatorPlan::default(),
            transient: TransientPlan::default(),
            noise: Noise::default(),
            style: WriterStyle::default(),
            nominal: RawRig::default(),
            defects: Default::default(),
            force_terms: vec![],
            pressure_terms: vec![],
        }
    }
}

/// The effect parameters of one kind, resolved and in SI. Every effect off is the baseline:
/// no friction, no dead volume, no cracking pressure, n = 1, no leak (tau = infinity),
/// no valve delay, no pressure dependence, no line resonance, no sensor offset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Physics {
    /// seal friction F_c, N
    pub f_c: f64,
    /// viscous friction c_v, N*s/m
    pub c_v: f64,
    /// dead volume (pump V_c or actuator V_d), m^3
    pub dead_volume: f64,
    /// check-valve cracking pressure dP_c, Pa
    pub dp_c: f64,
    /// polytropic index n
    pub n: f64,
    /// tank leak time constant tau, s (infinity: no leak)
    pub tau: f64,
    /// the actuator's seal leak time constant tau_a, s, while the valve is open
    /// (infinity: no leak)
    pub tau_a: f64,
    /// valve delay tau_d, s
    pub tau_d: f64,
    /// pressure-dependence exponent beta
    pub beta: f64,
    /// line resonance (f_r Hz, zeta_r), when present
    pub line: Option<(f64, f64)>,
    /// load-cell offset F_off, N, added to the force reading in the kind's convention
    pub f_off: f64,
    /// pressure-sensor offset P_off, Pa, added to the tank-pressure reading (pump, actuator)
    pub p_off: f64,
    /// the transducers' lags (tau_F, tau_P), s: each reading follows the true channel
    /// through a first-order lag ([`crate::model::lag`]); 0: none
    pub lag: (f64, f64),
}

impl Physics {
    /// Every effect off.
    pub const BASELINE: Physics = Physics {
        f_c: 0.0,
        c_v: 0.0,
        dead_volume: 0.0,
        dp_c: 0.0,
        n: 1.0,
        tau: f64::INFINITY,
        tau_a: f64::INFINITY,
        tau_d: 0.0,
        beta: 0.0,
        line: None,
        f_off: 0.0,
        p_off: 0.0,
        lag: (0.0, 0.0),
    };
}

impl SynthConfig {
    /// The config with `effect` set for every kind it applies to (file units).
    pub fn with_effect(mut self, effect: Effect, values: &[f64]) -> Self {
        self.effects.insert(effect, values.to_vec());
        self
    }

    /// The config with `effect` set for `kind` only (file units).
    pub fn with_kind_effect(mut self, kind: Kind, effect: Effect, values: &[f64]) -> Self {
        self.kind_effects
            .entry(kind)
            .or_default()
            .insert(effect, values.to_vec());
        self
    }

    /// The parameters of `effect` for `kind` in file units, padded with nominal magnitudes,
    /// or None when it is off for that kind.
    pub fn effect_values(&self, kind: Kind, effect: Effect) -> Option<Vec<f64>> {
        if !effect.applies_to(kind) {
            return None;
        }
        let given = self
            .kind_effects
            .get(&kind)
            .and_then(|m| m.get(&effect))
            .or_else(|| self.effects.get(&effect))?;
        let specs = effect.params(kind);
        Some(
            specs
                .iter()
                .enumerate()
                .map(|(i, s)| given.get(i).copied().unwrap_or(s.nominal))
                .collect(),
        )
    }

    /// The effects switched on for `kind`, with their values in file units.
    pub fn effects_for(&self, kind: Kind) -> BTreeMap<Effect, Vec<f64>> {
        Effect::ALL
            .into_iter()
            .filter_map(|e| self.effect_values(kind, e).map(|v| (e, v)))
            .collect()
    }

    /// The resolved physics of `kind`, SI: the baseline, then each effect switched on
    /// for `kind` (every variant named, so a new effect is named here by the compiler).
    pub fn physics(&self, kind: Kind) -> Physics {
        let mut p = Physics::BASELINE;
        for (e, v) in self.effects_for(kind) {
            let si = |i: usize| v[i] * e.params(kind)[i].to_si;
            match e {
                Effect::SealFriction => p.f_c = si(0),
                Effect::ViscousFriction => p.c_v = si(0),
                Effect::DeadVolume => p.dead_volume = si(0),
                Effect::ValveCracking => p.dp_c = si(0),
                Effect::Polytropic => p.n = si(0),
                Effect::Leak => p.tau = si(0),
                Effect::ActuatorLeak => p.tau_a = si(0),
                Effect::ValveDelay => p.tau_d = si(0),
                Effect::PressureDependence => p.beta = si(0),
                Effect::LineResonance => p.line = Some((v[0], v[1])),
                // the transient scores force only: its row has `tau_F` alone
                Effect::SensorLag => {
                    p.lag = (
                        si(0),
                        if TAU_P.spec(kind).is_some() {
                            si(1)
                        } else {
                            0.0
                        },
                    );
                }
                Effect::LoadCellOffset => {
                    p.f_off = si(0);
                    // the pressure sensor's offset where the kind scores tank pressure
                    if P_OFF.spec(kind).is_some() {
                        p.p_off = si(1);
                    }
                }
            }
        }
        p
    }

    /// Check the whole config: every effect applies to a simulated kind, has the right
    /// number of values within its bounds; the rig and plans are physical.
    pub fn check(&self) -> Result<()> {
        super::force_terms::ForceTerms::compile(&self.force_terms)?;
        super::force_terms::ForceTerms::compile_as("--pressure-term", &self.pressure_terms)?;
        self.check_effects()?;
        self.truth.check()?;
        self.check_plans()
    }

    /// Every effect applies to a simulated kind and has its number of values, each
    /// within its physical bounds.
    fn check_effects(&self) -> Result<()> {
        let err = |m: String| Err(Error::Data(format!("synth: {m}")));
        if self.kinds.is_empty() {
            return err("no kinds to simulate; pick some of pump, actuator, transient".into());
        }
        let valid: Vec<&str> = Effect::ALL
            .into_iter()
            .filter(|e| self.kinds.iter().any(|k| e.applies_to(*k)))
            .map(Effect::name)
            .collect();
        let check_values = |e: Effect, kind: Kind, v: &[f64]| -> Result<()> {
            let specs = e.params(kind);
            if v.is_empty() || v.len() > specs.len() {
                return err(format!(
                    "effect `{e}` takes {} value(s) ({}), found {}",
                    specs.len(),
                    spec_list(e, kind),
                    v.len()
                ));
            }
            for (x, s) in v.iter().zip(specs) {
                if !(x.is_finite() && *x >= s.lower && *x <= s.upper) {
                    return err(format!(
                        "effect `{e}`: {} = {x} {} is outside [{}, {}]",
                        s.name, s.unit, s.lower, s.upper
                    ));
                }
            }
            Ok(())
        };
        for (e, v) in &self.effects {
            let Some(kind) = self.kinds.iter().copied().find(|k| e.applies_to(*k)) else {
                return err(format!("effect `{e}` applies to none of the simulated kinds; the valid effects are: {}", valid.join(", ")));
            };
            check_values(*e, kind, v)?;
        }
        for (kind, m) in &self.kind_effects {
            for (e, v) in m {
                if !e.applies_to(*kind) {
                    return err(e.not_for(*kind));
                }
                check_values(*e, *kind, v)?;
            }
        }
        Ok(())
    }

    /// The plans of the simulated kinds and the noise levels are physical.
    fn check_plans(&self) -> Result<()> {
        let err = |m: String| Err(Error::Data(format!("synth: {m}")));
        let pos = |v: f64| v.is_finite() && v > 0.0;
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        let p = &self.pump;
        if self.kinds.contains(&Kind::Pump) {
            if p.runs.is_empty()
                || !p
                    .runs
                    .iter()
                    .all(|r| pos(r.speed_mm_s) && nonneg(r.p_start_kpa))
            {
                return err("the pump plan needs at least one run, each with a positive speed and a start pressure >= 0".into());
            }
            if !(pos(p.sample_hz)
                && nonneg(p.lead_s)
                && nonneg(p.dwell_top_s)
                && nonneg(p.dwell_bottom_s)
                && p.max_strokes > 0)
            {
                return err("the pump plan needs a positive sampling rate, dwell times >= 0 and max_strokes > 0".into());
            }
            let stroke = self.truth.pump_d_max_mm - self.truth.pump_d_min_mm;
            if let Some(x) = p
                .start_in_motion_mm
                .filter(|x| !(nonneg(*x) && *x < stroke))
            {
                return err(format!("--pump-start-in-motion: the logs' start ({x} mm into the first compression) must be 0 or more and shorter than the stroke ({stroke} mm)"));
            }
        }
        let a = &self.actuator;
        if self.kinds.contains(&Kind::Actuator)
            && (a.p_t0_kpa.is_empty()
                || !a.p_t0_kpa.iter().all(|v| nonneg(*v))
                || !(a.speeds_mm_s.is_empty() || a.speeds_mm_s.len() == a.p_t0_kpa.len())
                || !a.speeds_mm_s.iter().all(|v| pos(*v))
                || !(pos(a.speed_mm_s)
                    && pos(a.sample_hz)
                    && pos(a.shut_s)
                    && nonneg(a.hold_s)
                    && nonneg(a.tail_s)))
        {
            return err("the actuator plan needs pressures >= 0, positive speeds (none or one per pressure), a positive rate and shut time, hold and tail >= 0".into());
        }
        let t = &self.transient;
        if self.kinds.contains(&Kind::Transient)
            && (t.p_t0_kpa.is_empty()
                || !t.p_t0_kpa.iter().all(|v| pos(*v))
                || !(pos(t.sample_hz)
                    && pos(t.duration_s)
                    && nonneg(t.t_c_s)
                    && t.t_c_s < t.duration_s
                    && nonneg(t.d_hold_mm)))
        {
            return err("the transient plan needs positive pressures, rate and duration, 0 <= t_c < duration, d_hold >= 0".into());
        }
        let n = &self.noise;
        if ![n.load_n, n.transient_load_n, n.pressure_kpa, n.extension_mm]
            .iter()
            .all(|v| nonneg(*v))
        {
            return err("noise levels must be >= 0".into());
        }
        Ok(())
    }
}

/// `F_c [N]`, `f_r [Hz], zeta_r []`: an effect's parameters for messages and `--help`.
pub fn spec_list(e: Effect, kind: Kind) -> String {
    e.params(kind)
        .iter()
        .map(|s| {
            if s.unit.is_empty() {
                s.name.to_string()
            } else {
                format!("{} [{}]", s.name, s.unit)
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Parse `NAME=VALUE[:VALUE],KIND.NAME=VALUE,...` (the `--effects` flag) into `cfg`.
/// `KIND.` limits an effect to one kind (`pump.seal-friction=1.2`); a bare name sets it for
/// every kind it applies to. A name alone takes the nominal magnitudes.
pub fn parse_effects(list: &str, cfg: &mut SynthConfig) -> std::result::Result<(), String> {
    let all_names: Vec<&str> = Effect::ALL.iter().map(|e| e.name()).collect();
    for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (lhs, rhs) = match item.split_once('=') {
            Some((l, r)) => (l.trim(), Some(r.trim())),
            None => (item, None),
        };
        let (kind, name) = match lhs.split_once('.') {
            Some((k, n)) => {
                let kind = Kind::ALL
                    .into_iter()
                    .find(|x| x.name() == k.trim())
                    .ok_or_else(|| format!("unknown kind `{k}` in `{item}`; the kinds are pump, actuator, transient"))?;
                (Some(kind), n.trim())
            }
            None => (None, lhs),
        };
        let effect = match kind {
            Some(k) => Effect::parse_list(name, k)?
                .into_iter()
                .next()
                .ok_or_else(|| format!("no effect name in `{item}`"))?,
            None => Effect::from_name(name).ok_or_else(|| {
                format!(
                    "unknown effect `{name}`; the effects are: {}",
                    all_names.join(", ")
                )
            })?,
        };
        let spec_kind = kind.unwrap_or_else(|| {
            Kind::ALL
                .into_iter()
                .find(|k| effect.applies_to(*k))
                .expect("every effect applies somewhere")
        });
        let values: Vec<f64> = match rhs {
            None => effect.params(spec_kind).iter().map(|s| s.nominal).collect(),
            Some(r) => r
                .split(':')
                .map(|v| {
                    v.trim().parse::<f64>().map_err(|_| {
                        format!(
                            "`{item}`: `{v}` is not a number; {effect} takes {}",
                            spec_list(effect, spec_kind)
                        )
                    })
                })
                .collect::<std::result::Result<_, _>>()?,
        };
        match kind {
            Some(k) => {
                cfg.kind_effects
                    .entry(k)
                    .or_default()
                    .insert(effect, values);
            }
            None => {
                cfg.effects.insert(effect, values);
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn effects_parse_with_kinds_and_defaults() {
        let mut cfg = SynthConfig::default();
        parse_effects(
            "pump.seal-friction=1.2, valve-delay=9, line-resonance=40",
            &mut cfg,
        )
        .unwrap();
        assert_eq!(
            cfg.effect_values(Kind::Pump, Effect::SealFriction),
            Some(vec![1.2])
        );
        assert_eq!(
            cfg.effect_values(Kind::Actuator, Effect::SealFriction),
            None
        );
        assert_eq!(
            cfg.effect_values(Kind::Transient, Effect::LineResonance),
            Some(vec![40.0, 0.06])
        );
        assert!((cfg.physics(Kind::Transient).tau_d - 0.009).abs() < 1e-15);
        cfg.check().unwrap();
        let e = parse_effects("seal-fiction=1", &mut cfg).unwrap_err();
        assert!(e.contains("seal-friction"), "{e}");
        assert!(parse_effects("transient.leak=3", &mut cfg).is_err());
    }

    #[test]
    fn bad_values_are_refused() {
        let cfg = SynthConfig::default().with_effect(Effect::Polytropic, &[2.0]);
        assert!(cfg.check().is_err());
        let cfg = SynthConfig {
            kinds: vec![Kind::Pump],
            ..SynthConfig::default()
        }
        .with_effect(Effect::ValveDelay, &[5.0]);
        assert!(cfg
            .check()
            .unwrap_err()
            .to_string()
            .contains("seal-friction"));
    }
}
