//! The kinds of test a data set holds: the pump and the actuator on the tensile tester,
//! and the valve-step transient (FORMATS.md). The ground floor: the catalogue's rows say
//! which kinds each effect applies to, and every floor above names logs and models by it.

/// Which test a log belongs to.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// pump on the tensile tester, `instron/pump/`
    Pump,
    /// actuator, quasi-static, `instron/actuator/`
    Actuator,
    /// valve-step force transients, `transient/`
    Transient,
}

impl Kind {
    /// "pump", "actuator" or "transient".
    pub fn name(self) -> &'static str {
        match self {
            Kind::Pump => "pump",
            Kind::Actuator => "actuator",
            Kind::Transient => "transient",
        }
    }
    /// The kind named `name` ([`Kind::name`]).
    pub fn from_name(name: &str) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.name() == name.trim())
    }
    /// Where this kind's logs sit inside a data set.
    pub fn subdir(self) -> &'static str {
        match self {
            Kind::Pump => "instron/pump",
            Kind::Actuator => "instron/actuator",
            Kind::Transient => "transient",
        }
    }
    /// Every kind, in data-flow order.
    pub const ALL: [Kind; 3] = [Kind::Pump, Kind::Actuator, Kind::Transient];
}
