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

/// The tail of `sysid synth --help`: every catalogue effect with its parameters, units,
/// kinds and nominal magnitudes (what `--effects NAME=VALUE` takes), then the rig keys.
pub fn synth_help_tail() -> String {
    let mut s =
        String::from("Effects (PHYSICS.md section 6): NAME=VALUE, units and nominal magnitudes:\n");
    for e in Effect::ALL {
        let kinds: Vec<Kind> = Kind::ALL.into_iter().filter(|k| e.applies_to(*k)).collect();
        let specs = e.params(kinds[0]);
        let params: Vec<String> = (0..specs.len())
            .map(|i| {
                // a kind may take fewer values (load-cell-offset: no P_off on transients)
                let mut names: Vec<&str> = kinds
                    .iter()
                    .filter_map(|k| e.params(*k).get(i))
                    .map(|p| p.name)
                    .collect();
                names.dedup();
                let unit = if specs[i].unit.is_empty() {
                    String::new()
                } else {
                    format!(" [{}]", specs[i].unit)
                };
                format!("{}{unit}", names.join("|"))
            })
            .collect();
        let mut nominal: Vec<String> = kinds
            .iter()
            .map(|k| {
                e.params(*k)
                    .iter()
                    .map(|p| p.nominal.to_string())
                    .collect::<Vec<_>>()
                    .join(":")
            })
            .collect();
        nominal.dedup();
        let kinds: Vec<&str> = kinds.iter().map(|k| k.name()).collect();
        s += &format!(
            "  {:<20} {:<22} {:<16} {}\n",
            e.name(),
            params.join(", "),
            kinds.join(","),
            nominal.join(" | ")
        );
    }
    s += "  Values are separated by ':' (line-resonance=40:0.06; line-resonance=40 takes\n  zeta_r = 0.06). A bare name takes the nominal magnitude; KIND.NAME=VALUE\n  (pump.seal-friction=1.2) sets an effect for one kind only. load-cell-offset takes\n  P_off only where a kind scores tank pressure (pump, actuator); --offset N is\n  load-cell-offset=N.\n\nRig keys (--rig KEY=VALUE,...):\n";
    for (k, what, unit) in sysid::synth::RIG_KEYS {
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" [{unit}]")
        };
        s += &format!("  {k:<9} {what}{unit}\n");
    }
    s += "\nExample: sysid synth data --seed 7 --effects pump.seal-friction=1.2,valve-delay=9\n";
    s
}
