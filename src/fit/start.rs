//! Where a refit starts: a parent model file's values, and the parent's path that the new
//! model file records. The same for every kind's fitter.

use crate::modelfile::ModelFile;
use std::collections::BTreeMap;

/// Start values taken from a parent model file (file units, by PHYSICS.md name).
#[derive(Debug, Clone, Default)]
pub struct Start {
    /// values by name, file units (`V_t` mL, `l1` mm, `F_c` N, ...); a kind whose logs
    /// carry nuisance values has them too, by `file:name`
    pub parameters: BTreeMap<String, f64>,
    /// the parent model file's path, recorded as the new file's parent
    pub parent: Option<String>,
}

impl Start {
    /// The parameters of a parent model file, to start a refit (with more effects) from.
    /// The parent recorded is `path`, else `KIND/vNNNN.json` of a written file.
    pub fn from_model_file(m: &ModelFile, path: Option<&std::path::Path>) -> Start {
        Start {
            parameters: m
                .parameters
                .iter()
                .map(|(k, p)| (k.clone(), p.value))
                .collect(),
            parent: path.map(|p| p.display().to_string()).or_else(|| {
                (m.version > 0).then(|| format!("{}/v{:04}.json", m.kind.name(), m.version))
            }),
        }
    }

    /// The parameters and the per-log nuisance values of a parent model file
    /// ([`start_values`]), recording `path` (if any) as the parent.
    pub fn with_nuisance(m: &ModelFile, path: Option<&std::path::Path>) -> Start {
        Start {
            parameters: start_values(m),
            parent: path.map(|p| p.display().to_string()),
        }
    }
}

/// A model file's parameter values and per-log nuisance values (file units, by name and
/// by `file:name`): the start of a refit from a parent.
pub fn start_values(m: &ModelFile) -> BTreeMap<String, f64> {
    m.parameters
        .iter()
        .chain(&m.nuisance)
        .map(|(k, p)| (k.clone(), p.value))
        .collect()
}
