//! The ground floor's vocabulary: the kinds of test ([`Kind`]), the catalogue of physical
//! effects that simple models miss ([`Effect`], PHYSICS.md section 6), and their
//! parameters as data ([`ParamSpec`]).
//!
//! Each effect is one row ([`Row`], in `rows.rs`): a stable name (command line, model
//! files, `diagnose` output), its meaning, and the kinds it applies to with its
//! parameters for each: units, bounds, nominal magnitude, baseline, and how a fit holds
//! it (scale, start rule, transform). Every `match` on an `Effect` names every variant,
//! so that a new row makes the compiler name each place that must learn it.

mod kind;
pub mod param;
mod rows;

pub use kind::Kind;
pub use param::{Param, ParamSpec, Start, Transform};
pub use rows::Row;

/// The catalogue's variants, each with its doc, and [`Effect::ALL`] made from the same
/// list, so that a new variant is in `ALL` as soon as it is written.
macro_rules! catalogue {
    ($($(#[doc = $doc:literal])* $variant:ident,)*) => {
        /// A physical effect of PHYSICS.md section 6.
        #[derive(
            Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
        )]
        #[serde(rename_all = "kebab-case")]
        pub enum Effect {
            $($(#[doc = $doc])* $variant,)*
        }

        impl Effect {
            /// Every effect, in catalogue order.
            pub const ALL: [Effect; [$(Effect::$variant),*].len()] = [$(Effect::$variant),*];
        }
    };
}

catalogue! {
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
    /// tank leak, time constant `tau` (pump, actuator): the tank loses gas whether or not
    /// the valve is open
    Leak,
    /// leak at the actuator's piston seal, time constant `tau_a` (actuator): the joined
    /// tank and actuator lose gas only while the valve is open,
    /// `qdot = -(P - P0) V_t / tau_a`
    ActuatorLeak,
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
    /// transducer lag (pump, actuator): each logged reading follows the true one through a
    /// first-order lag, `tau_F dF_meas/dt = F - F_meas`, `tau_P dP_meas/dt = P_t - P_meas`
    /// ([`crate::model::lag`]). A measurement defect: exports leave it out.
    SensorLag,
}

/// `sgn(x)` of PHYSICS.md's friction terms (`F_c sgn(v)`): -1, 0 or +1, with `sgn(0) = 0`
/// (friction is zero at rest; `f64::signum` gives +1 at 0) and 0 for NaN.
pub fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

impl Effect {
    /// The stable name (`seal-friction`, ...).
    pub fn name(self) -> &'static str {
        self.row().name
    }

    /// What the effect is, in one line (PHYSICS.md section 6): what `--help` lists beside
    /// the name.
    pub fn meaning(self) -> &'static str {
        self.row().meaning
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
            if !out.contains(&e) {
                out.push(e);
            }
        }
        Effect::for_fit(kind, &out)
    }

    /// The effects of a fit of `kind`: sorted, each once. An effect whose row does not
    /// list `kind` is an error that names it and lists the kind's effects.
    pub fn for_fit(kind: Kind, effects: &[Effect]) -> Result<Vec<Effect>, String> {
        if let Some(e) = effects.iter().find(|e| !e.applies_to(kind)) {
            return Err(e.not_for(kind));
        }
        let mut out = effects.to_vec();
        out.sort();
        out.dedup();
        Ok(out)
    }

    /// "effect `leak` does not apply to transient logs; transient effects are: ...".
    pub fn not_for(self, kind: Kind) -> String {
        format!(
            "effect `{self}` does not apply to {} logs; {} effects are: {}",
            kind.name(),
            kind.name(),
            Effect::names_for(kind).join(", ")
        )
    }

    /// The names of the effects that apply to `kind`.
    pub fn names_for(kind: Kind) -> Vec<&'static str> {
        Effect::ALL
            .into_iter()
            .filter(|e| e.applies_to(kind))
            .map(Effect::name)
            .collect()
    }

    /// Whether the effect applies to a kind of test: whether its row lists the kind.
    pub fn applies_to(self, kind: Kind) -> bool {
        self.row().kinds.iter().any(|(k, _)| *k == kind)
    }

    /// The effect's parameters for `kind`, in file units (PHYSICS.md section 6); none
    /// for a kind it does not apply to.
    pub fn params(self, kind: Kind) -> &'static [ParamSpec] {
        self.row()
            .kinds
            .iter()
            .find(|(k, _)| *k == kind)
            .map_or(&[], |(_, p)| p)
    }
}

impl std::fmt::Display for Effect {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests;
