//! The catalogue of physical effects that simple models miss (PHYSICS.md section 6).
//!
//! Each effect has a stable name (command line, model files, `diagnose` output), the kinds
//! of test it applies to, and its parameters with units, bounds and nominal magnitudes.

use crate::dataset::Kind;
use crate::units::{KPA, ML, MS, NS_PER_MM};

/// A physical effect of PHYSICS.md section 6.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum Effect {
    /// Coulomb seal friction `F_c * sgn(v)` (pump, actuator)
    SealFriction,
    /// viscous friction `c_v * v` (pump, actuator)
    ViscousFriction,
    /// dead volume: pump `V_c`, actuator `V_d`
    DeadVolume,
    /// check-valve cracking pressure `dP_c` (pump)
    ValveCracking,
    /// polytropic index `n` of the chamber gas (pump, actuator)
    Polytropic,
    /// tank leak, time constant `tau` (pump, actuator)
    Leak,
    /// valve delay `tau_d` (transient)
    ValveDelay,
    /// pressure-dependent natural frequency, `omega_n = omega_n,ref (P_t0,gauge / 200 kPa)^beta` (transient)
    PressureDependence,
    /// pneumatic line resonance `H(s) = w_r^2 / (s^2 + 2 zeta_r w_r s + w_r^2)` (transient)
    LineResonance,
    /// sensor offsets (a tare error): measured force = model force + `F_off` (every kind),
    /// and where the kind scores tank pressure (pump, actuator) measured tank pressure =
    /// model + `P_off`. A measurement defect, not physics of the robot: exports leave it out.
    LoadCellOffset,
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
}

const fn p(
    name: &'static str,
    unit: &'static str,
    to_si: f64,
    lower: f64,
    upper: f64,
    nominal: f64,
) -> ParamSpec {
    ParamSpec {
        name,
        unit,
        to_si,
        lower,
        upper,
        nominal,
    }
}

impl Effect {
    /// Every effect, in catalogue order.
    pub const ALL: [Effect; 10] = [
        Effect::SealFriction,
        Effect::ViscousFriction,
        Effect::DeadVolume,
        Effect::ValveCracking,
        Effect::Polytropic,
        Effect::Leak,
        Effect::ValveDelay,
        Effect::PressureDependence,
        Effect::LineResonance,
        Effect::LoadCellOffset,
    ];

    /// The stable name (`seal-friction`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Effect::SealFriction => "seal-friction",
            Effect::ViscousFriction => "viscous-friction",
            Effect::DeadVolume => "dead-volume",
            Effect::ValveCracking => "valve-cracking",
            Effect::Polytropic => "polytropic",
            Effect::Leak => "leak",
            Effect::ValveDelay => "valve-delay",
            Effect::PressureDependence => "pressure-dependence",
            Effect::LineResonance => "line-resonance",
            Effect::LoadCellOffset => "load-cell-offset",
        }
    }

    /// What the effect is, in one line (PHYSICS.md section 6): what `--help` lists beside
    /// the name.
    pub fn meaning(self) -> &'static str {
        match self {
            Effect::SealFriction => "Coulomb seal friction, F_c sgn(v)",
            Effect::ViscousFriction => "viscous friction, c_v v",
            Effect::DeadVolume => "gas volume the piston never sweeps",
            Effect::ValveCracking => "check valve opens at P_t + dP_c, not at P_t",
            Effect::Polytropic => "polytropic gas, P V^n = const (n = 1 is Boyle's law)",
            Effect::Leak => "tank leak to ambient, time constant tau",
            Effect::ValveDelay => "delay tau_d from the valve command to the force",
            Effect::PressureDependence => "natural frequency ~ (P_t0,gauge / 200 kPa)^beta",
            Effect::LineResonance => "pneumatic line resonance, 2nd-order at f_r, zeta_r",
            Effect::LoadCellOffset => "sensor offsets, a tare error of the readings",
        }
    }

    /// Look an effect up by its stable name.
    pub fn from_name(name: &str) -> Option<Effect> {
        Effect::ALL.into_iter().find(|e| e.name() == name.trim())
    }

    /// Parse a comma-separated list of names for `kind`; the error names the bad one and lists the valid ones.
    pub fn parse_list(list: &str, kind: Kind) -> Result<Vec<Effect>, String> {
        let mut out = Vec::new();
        for name in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let e = Effect::from_name(name).ok_or_else(|| {
                format!(
                    "unknown effect `{name}`; {} effects are: {}",
                    kind.name(),
                    Effect::names_for(kind).join(", ")
                )
            })?;
            if !e.applies_to(kind) {
                return Err(format!(
                    "effect `{name}` does not apply to {} logs; {} effects are: {}",
                    kind.name(),
                    kind.name(),
                    Effect::names_for(kind).join(", ")
                ));
            }
            if !out.contains(&e) {
                out.push(e);
            }
        }
        out.sort();
        Ok(out)
    }

    /// The names of the effects that apply to `kind`.
    pub fn names_for(kind: Kind) -> Vec<&'static str> {
        Effect::ALL
            .into_iter()
            .filter(|e| e.applies_to(kind))
            .map(Effect::name)
            .collect()
    }

    /// Whether the effect applies to a kind of test.
    pub fn applies_to(self, kind: Kind) -> bool {
        use Effect::*;
        match kind {
            Kind::Pump => matches!(
                self,
                SealFriction
                    | ViscousFriction
                    | DeadVolume
                    | ValveCracking
                    | Polytropic
                    | Leak
                    | LoadCellOffset
            ),
            Kind::Actuator => matches!(
                self,
                SealFriction | ViscousFriction | DeadVolume | Polytropic | Leak | LoadCellOffset
            ),
            Kind::Transient => matches!(
                self,
                ValveDelay | PressureDependence | LineResonance | LoadCellOffset
            ),
        }
    }

    /// The effect's parameters for `kind`, in file units (PHYSICS.md section 6).
    pub fn params(self, kind: Kind) -> &'static [ParamSpec] {
        use Effect::*;
        const SEAL_PUMP: [ParamSpec; 1] = [p("F_c", "N", 1.0, 0.0, 100.0, 1.5)];
        const SEAL_ACT: [ParamSpec; 1] = [p("F_c", "N", 1.0, 0.0, 200.0, 2.0)];
        const VISC: [ParamSpec; 1] = [p("c_v", "N*s/mm", NS_PER_MM, 0.0, 10.0, 0.05)];
        const DEAD_PUMP: [ParamSpec; 1] = [p("V_c", "mL", ML, 0.0, 20.0, 1.5)];
        const DEAD_ACT: [ParamSpec; 1] = [p("V_d", "mL", ML, 0.0, 200.0, 8.0)];
        const CRACK: [ParamSpec; 1] = [p("dP_c", "kPa", KPA, 0.0, 200.0, 12.0)];
        const POLY: [ParamSpec; 1] = [p("n", "", 1.0, 1.0, 1.4, 1.15)];
        const LEAK_PUMP: [ParamSpec; 1] = [p("tau", "s", 1.0, 1.0, 1e6, 400.0)];
        const LEAK_ACT: [ParamSpec; 1] = [p("tau", "s", 1.0, 1.0, 1e6, 120.0)];
        const DELAY: [ParamSpec; 1] = [p("tau_d", "ms", MS, 0.0, 200.0, 12.0)];
        const BETA: [ParamSpec; 1] = [p("beta", "", 1.0, -3.0, 3.0, 0.4)];
        const LINE: [ParamSpec; 2] = [
            p("f_r", "Hz", 1.0, 1.0, 2000.0, 40.0),
            p("zeta_r", "", 1.0, 0.0, 2.0, 0.06),
        ];
        // offsets of either sign; the pressure sensor's nominal offset is 0, so that
        // `load-cell-offset=0.7` alone is a tare error of the load cell only
        const F_OFF: ParamSpec = p("F_off", "N", 1.0, -100.0, 100.0, 0.5);
        const OFFSET_SCORED_P: [ParamSpec; 2] = [F_OFF, p("P_off", "kPa", KPA, -100.0, 100.0, 0.0)];
        const OFFSET_FORCE: [ParamSpec; 1] = [F_OFF];
        match (self, kind) {
            (SealFriction, Kind::Pump) => &SEAL_PUMP,
            (SealFriction, _) => &SEAL_ACT,
            (ViscousFriction, _) => &VISC,
            (DeadVolume, Kind::Pump) => &DEAD_PUMP,
            (DeadVolume, _) => &DEAD_ACT,
            (ValveCracking, _) => &CRACK,
            (Polytropic, _) => &POLY,
            (Leak, Kind::Pump) => &LEAK_PUMP,
            (Leak, _) => &LEAK_ACT,
            (ValveDelay, _) => &DELAY,
            (PressureDependence, _) => &BETA,
            (LineResonance, _) => &LINE,
            (LoadCellOffset, Kind::Pump | Kind::Actuator) => &OFFSET_SCORED_P,
            (LoadCellOffset, Kind::Transient) => &OFFSET_FORCE,
        }
    }
}

impl std::fmt::Display for Effect {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for e in Effect::ALL {
            assert_eq!(Effect::from_name(e.name()), Some(e));
        }
    }

    #[test]
    fn lists_refuse_effects_of_other_kinds() {
        assert!(Effect::parse_list("valve-delay", Kind::Pump).is_err());
        assert_eq!(
            Effect::parse_list("leak, seal-friction", Kind::Pump).unwrap(),
            vec![Effect::SealFriction, Effect::Leak]
        );
        let e = Effect::parse_list("seal-fiction", Kind::Pump).unwrap_err();
        assert!(
            e.contains("seal-fiction") && e.contains("seal-friction"),
            "{e}"
        );
    }
}
