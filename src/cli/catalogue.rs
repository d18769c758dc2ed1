//! The effect catalogue in `--help`, generated from [`Effect::ALL`]: a new row of the
//! catalogue shows in every flag that takes effect names, with nothing to edit here.

use sysid::dataset::Kind;
use sysid::model::Effect;

/// One line of the catalogue for `kind`: the name, what it is, its parameters and units.
fn line(e: Effect, kind: Kind) -> String {
    let params: Vec<String> = e
        .params(kind)
        .iter()
        .map(|p| match p.unit {
            "" | "-" => p.name.to_string(),
            u => format!("{} {u}", p.name),
        })
        .collect();
    format!("  {:<20} {} [{}]", e.name(), e.meaning(), params.join(", "))
}

/// The long help (`--help`) of a flag that takes effect names for `kind`: `lead`, then
/// the catalogue's effects of that kind, one a line.
pub fn effects_help(lead: &str, kind: Kind) -> String {
    let mut s = format!(
        "{lead}\n\nThe catalogue's {} effects (PHYSICS.md section 6):",
        kind.name()
    );
    for e in Effect::ALL.into_iter().filter(|e| e.applies_to(kind)) {
        s += "\n";
        s += &line(e, kind);
    }
    s
}

/// The long help of a flag that takes effect names of the model file's kind: `lead`, then
/// the whole catalogue, each kind's effects under it.
pub fn all_effects_help(lead: &str) -> String {
    let mut s = format!("{lead}\n\nThe catalogue (PHYSICS.md section 6):");
    for kind in Kind::ALL {
        s += &format!("\n {}:", kind.name());
        for e in Effect::ALL.into_iter().filter(|e| e.applies_to(kind)) {
            s += "\n";
            s += &line(e, kind);
        }
    }
    s
}
