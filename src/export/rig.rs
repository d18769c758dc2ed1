//! A rig model (`fits/rig/vNNNN.json`) exported whole: each kind's model as that kind's
//! export writes it ([`sources`]), and one file more that holds the rig together
//! ([`render`]): for C `sysid_rig.h`, which includes every kind's header and defines the
//! shared parameters once; for MATLAB `sysid_rig.m`, a function returning them; the
//! Python module holds every kind already. Only the parameters
//! this sysid shares (`V_t` in mL, `bore` in mm) are written, under fixed names: no
//! name or text of the file reaches the output except through [`super::c::c_comment`].

use super::{num, Format, Source};
use crate::modelfile::rig::RigModelFile;
use crate::{Error, Result};
use std::path::Path;

/// The shared parameters the exports write: the rig file's name, the exports' name.
const SHARED: &[(&str, &str)] = &[("V_t", "v_t_ml"), ("bore", "bore_mm")];

/// The rig file at `path` and each kind's model of it as an export [`Source`] (its path
/// `PATH#KIND`, the sha256 the rig file's bytes).
pub fn sources(path: &Path) -> Result<(RigModelFile, Vec<Source>)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let rig = RigModelFile::load(path)?;
    let sha = crate::modelfile::sha256_hex(&bytes);
    let mut out = vec![];
    for (kind, m) in &rig.models {
        let mut s = Source::new(format!("{}#{kind}", path.display()), m.clone())?;
        s.sha256 = sha.clone();
        out.push(s);
    }
    Ok((rig, out))
}

/// The shared values the exports write: `(export name, joint value)`, in [`SHARED`]'s order.
fn shared(rig: &RigModelFile) -> Result<Vec<(&'static str, String)>> {
    SHARED
        .iter()
        .filter_map(|(name, out)| rig.shared(name).map(|p| (*out, p.joint.value)))
        .map(|(out, v)| Ok((out, num(v)?)))
        .collect()
}

/// The one file more of a rig's export in `format` (module documentation), for the rig
/// read from `label` whose kinds' exports are `sources`. None for Python (its module is
/// already one).
pub fn render(
    label: &str,
    rig: &RigModelFile,
    sources: &[Source],
    format: Format,
) -> Result<Option<(String, String)>> {
    let values = shared(rig)?;
    let head = format!(
        "sysid rig model {} (v{:04}), written by sysid {}: the kinds' models and the parameters they share, once (the joint fit's values). Generated: do not edit.",
        label, rig.version, rig.tool_version
    );
    Ok(match format {
        Format::C => {
            let mut s = format!(
                "/* {} */\n#ifndef SYSID_RIG_H\n#define SYSID_RIG_H\n\n",
                super::c::c_comment(&head)
            );
            for src in sources {
                s += &format!("#include \"{}.h\"\n", src.stem());
            }
            s += "\n/* the shared parameters, in the units their names say */\n";
            for (name, v) in &values {
                s += &format!("#define SYSID_RIG_{} {v}\n", name.to_uppercase());
            }
            s += "\n#endif /* SYSID_RIG_H */\n";
            Some(("sysid_rig.h".into(), s))
        }
        Format::Matlab => {
            let mut s = format!(
                "function rig = sysid_rig()\n% SYSID_RIG  {}\n%   The kinds' functions: {}.\n",
                super::user::comment_safe(&head),
                sources
                    .iter()
                    .map(|s| s.stem())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            s += "rig = struct();\n";
            for (name, v) in &values {
                s += &format!("rig.{name} = {v};\n");
            }
            s += "end\n";
            Some(("sysid_rig.m".into(), s))
        }
        Format::Python => None,
    })
}
