//! The pump (PHYSICS.md section 3; the paper's eqs. 1-5): geometry, the Boyle-law
//! check-valve model simulated over a log, the paper's stage-wise polynomials, and the
//! evaluator of a loaded model file for the controller and optimiser.

pub mod boyle;
pub mod chamber;
pub mod evaluate;
pub mod geometry;
pub mod stagewise;

pub use boyle::{BoyleParams, Simulation};
pub use chamber::ChamberStart;
pub use evaluate::PumpModel;
pub use geometry::Geometry;
pub use stagewise::Stagewise;

/// The regime a pump sample is in (the per-regime residual summaries use these).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum Regime {
    /// compressing with the valve closed, `d > l1`
    Stage1,
    /// compressing with the valve closed, `l2 < d <= l1`
    Transition,
    /// compressing with the valve closed, `d <= l2`
    Stage2,
    /// compressing with the check valve open
    ValveOpen,
    /// extending (or at rest after an extension)
    Extension,
}

impl Regime {
    /// Every regime, in stroke order.
    pub const ALL: [Regime; 5] = [
        Regime::Stage1,
        Regime::Transition,
        Regime::Stage2,
        Regime::ValveOpen,
        Regime::Extension,
    ];

    /// The closed-valve regime at length `d` (m).
    pub fn of_closed(d: f64, g: &Geometry) -> Regime {
        if d > g.l1 {
            Regime::Stage1
        } else if d > g.l2 {
            Regime::Transition
        } else {
            Regime::Stage2
        }
    }

    /// Its place in [`Regime::ALL`] (the declaration order), for tables by regime.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The name reports and model files use.
    pub fn name(self) -> &'static str {
        match self {
            Regime::Stage1 => "stage 1",
            Regime::Transition => "transition",
            Regime::Stage2 => "stage 2",
            Regime::ValveOpen => "valve open",
            Regime::Extension => "extension",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Regime;

    #[test]
    fn each_regime_indexes_its_place_in_all() {
        for (i, r) in Regime::ALL.iter().enumerate() {
            assert_eq!(r.index(), i, "{r:?}");
        }
    }
}
