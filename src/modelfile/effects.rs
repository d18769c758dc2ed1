//! `all_effects`: every effect of a model, the catalogue's and the user's alike, each
//! marked with where it comes from. The older fields stay as they were (`effects`, the
//! catalogue's names; `extra.user_effects`, the user effects' records), so readers of
//! either keep working; a file written before `all_effects` reads it as empty, and
//! [`ModelFile::effect_entries`] gives the list of any file from the older fields.

use super::{user_effects, ModelFile};
use serde::{Deserialize, Serialize};

/// Where an effect of a model comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EffectSource {
    /// the catalogue's ([`crate::effect::Effect`]); its parameters are PHYSICS.md's
    Catalogue,
    /// an effect file's user effect; its record is in `extra.user_effects`
    User,
}

impl EffectSource {
    /// `catalogue` or `user`, as files write it.
    pub fn name(self) -> &'static str {
        match self {
            EffectSource::Catalogue => "catalogue",
            EffectSource::User => "user",
        }
    }
}

/// One effect of a model as `all_effects` lists it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EffectEntry {
    /// its stable name (`seal-friction`, or the user effect's `pressure-friction`)
    pub name: String,
    /// `catalogue` or `user`
    pub source: EffectSource,
    /// a user effect's effect file, as its record gives it (none for the catalogue's)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
}

impl ModelFile {
    /// Every effect of the model: the catalogue's (`effects`, in that order), then the
    /// user effects (`extra.user_effects`, in that order), each marked with its source.
    pub fn effect_entries(&self) -> Vec<EffectEntry> {
        let catalogue = self.effects.iter().map(|e| EffectEntry {
            name: e.name().to_string(),
            source: EffectSource::Catalogue,
            file: None,
        });
        let user =
            (user_effects::records(self).unwrap_or_default().into_iter()).map(|r| EffectEntry {
                name: r.name,
                source: EffectSource::User,
                file: Some(r.file),
            });
        catalogue.chain(user).collect()
    }

    /// Whether `all_effects`, where a file has it, lists what `effects` and
    /// `extra.user_effects` hold (`validate`'s check; a file without it agrees).
    pub fn all_effects_agree(&self) -> bool {
        self.all_effects.is_empty() || self.all_effects == self.effect_entries()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::Kind;
    use crate::effect::Effect;
    use crate::rig::RawRig;

    #[test]
    fn catalogue_and_user_effects_are_listed_each_marked_and_old_files_read_as_before() {
        let mut m = ModelFile::new(
            Kind::Actuator,
            "quasi-static",
            vec![Effect::SealFriction],
            RawRig::default(),
        );
        m.extra = serde_json::json!({user_effects::KEY: [{
            "name": "drift", "kinds": ["actuator"], "force": "c * t",
            "params": {"c": {"unit": "N/s", "start": 0.0, "min": -1.0, "max": 1.0}},
            "file": "effects.toml", "sha256": "00"
        }]});
        let dir = tempfile::tempdir().unwrap();
        let p = m.write_new(dir.path()).unwrap();
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        assert_eq!(
            v["all_effects"],
            serde_json::json!([
                {"name": "seal-friction", "source": "catalogue"},
                {"name": "drift", "source": "user", "file": "effects.toml"}
            ])
        );
        // the older fields stay: `effects` the catalogue's names only
        assert_eq!(v["effects"], serde_json::json!(["seal-friction"]));
        let back = ModelFile::load(&p).unwrap();
        assert!(back.all_effects_agree());
        // a file written before the field reads it as empty, and still agrees
        let mut old = v.clone();
        old.as_object_mut().unwrap().remove("all_effects");
        let back = ModelFile::parse(&old.to_string(), std::path::Path::new("old.json")).unwrap();
        assert!(back.all_effects.is_empty() && back.all_effects_agree());
        assert_eq!(back.effect_entries().len(), 2);
        // a list that says otherwise does not
        let mut wrong = back.clone();
        wrong.all_effects = vec![EffectEntry {
            name: "drift".into(),
            source: EffectSource::Catalogue,
            file: None,
        }];
        assert!(!wrong.all_effects_agree());
    }
}
