//! The physical bounds of a model file's parameters, in file units: an effect's
//! parameter has its `ParamSpec` bounds (`lower <= value <= upper`), the base model's
//! parameters the rig's geometry (`0 <= l <= stroke`, `0 < bore <= 500 mm`, `k_i >= 0`),
//! a user effect's parameter its declared `[min, max]` (its record, `extra.user_effects`).

use super::ModelFile;
use crate::dataset::Kind;
use crate::effect::Effect;

impl ModelFile {
    /// The physical bounds of parameter `name`: its effect's `ParamSpec` (`lower`,
    /// `upper`), else the base model's, else a user effect's declared range; `None` for a
    /// parameter without bounds.
    pub fn physical_bounds(&self, name: &str) -> Option<(f64, f64)> {
        self.effects
            .iter()
            .flat_map(|e: &Effect| e.params(self.kind).iter())
            .find(|s| s.name == name)
            .map(|s| (s.lower, s.upper))
            .or_else(|| self.base_bounds(name))
            .or_else(|| {
                (super::user_effects::records(self).ok()?.iter())
                    .find_map(|r| r.params.get(name).map(|d| (d.min, d.max)))
            })
    }

    fn base_bounds(&self, name: &str) -> Option<(f64, f64)> {
        let stroke = self.rig.pump.initial_length_mm;
        match (self.kind, name) {
            (_, "V_t") => Some((1e-3, 1e5)),
            (Kind::Pump, "bore1" | "bore2") => Some((1e-3, 500.0)),
            (Kind::Pump, "l1" | "l2") => Some((0.0, stroke)),
            (Kind::Actuator, "bore") => Some((1e-3, 500.0)),
            (Kind::Transient, "k1" | "k2" | "k3") => Some((0.0, f64::INFINITY)),
            _ => None,
        }
    }
}
