//! The effect catalogue is one list (issue 11): the model-file schema's effect names and
//! every `--help` that takes effect names come from `Effect::ALL`, so a new row cannot be
//! forgotten in either.

use crate::common::{assert_ok, run_in};
use std::path::Path;
use sysid::dataset::Kind;
use sysid::model::Effect;

fn schema() -> serde_json::Value {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("schema/model-file.v1.schema.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// The strings of the schema's `enum` at `pointer`.
fn names(schema: &serde_json::Value, pointer: &str) -> Vec<String> {
    schema
        .pointer(pointer)
        .and_then(|v| v.as_array())
        .unwrap_or_else(|| panic!("the schema has no enum at {pointer}"))
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect()
}

#[test]
fn the_schemas_effects_and_kinds_are_the_catalogues_in_its_order() {
    let s = schema();
    let effects: Vec<&str> = Effect::ALL.iter().map(|e| e.name()).collect();
    assert_eq!(names(&s, "/properties/effects/items/enum"), effects);
    let kinds: Vec<&str> = Kind::ALL.iter().map(|k| k.name()).collect();
    assert_eq!(names(&s, "/properties/kind/enum"), kinds);
}

/// `sysid ARGS --help`.
fn help(args: &[&str]) -> String {
    let mut args = args.to_vec();
    args.push("--help");
    let out = run_in(Path::new("."), &args);
    assert_ok(&out);
    String::from_utf8(out.stdout).unwrap()
}

/// Whether `help` has the effect's name followed by its one-line meaning (clap wraps
/// long lines, so runs of white space count as one space).
fn lists(help: &str, e: Effect) -> bool {
    let flat = |s: &str| s.split_whitespace().collect::<Vec<_>>().join(" ");
    flat(help).contains(&flat(&format!("{} {}", e.name(), e.meaning())))
}

#[test]
fn the_help_of_every_flag_that_takes_effects_lists_the_catalogue() {
    for (command, kind) in [
        ("fit-pump", Kind::Pump),
        ("fit-actuator", Kind::Actuator),
        ("fit-transient", Kind::Transient),
    ] {
        let h = help(&[command]);
        for e in Effect::ALL {
            if e.applies_to(kind) {
                assert!(lists(&h, e), "`sysid {command} --help` lacks {e:?}:\n{h}");
                for p in e.params(kind) {
                    assert!(h.contains(p.name), "{command}: {e:?} without {}", p.name);
                }
            } else {
                // another kind's effect is not offered
                assert!(
                    !h.contains(e.name()),
                    "`sysid {command} --help` offers {e:?}"
                );
            }
        }
    }
    let plan = help(&["plan"]);
    for e in Effect::ALL {
        assert!(lists(&plan, e), "`sysid plan --help` lacks {e:?}:\n{plan}");
    }
    let synth = help(&["synth"]);
    for e in Effect::ALL {
        assert!(synth.contains(e.name()), "`sysid synth --help` lacks {e:?}");
    }
}

/// PHYSICS.md section 6's table: its rows as (name, applies-to, parameter) cells.
fn physics_table() -> Vec<(String, String, String)> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/PHYSICS.md");
    let text = std::fs::read_to_string(p).unwrap();
    let start = text.find("## 6.").expect("PHYSICS.md has a section 6");
    let end = text[start..]
        .find("## 7.")
        .map_or(text.len(), |e| start + e);
    text[start..end]
        .lines()
        .filter_map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            let name = cells.get(1)?.strip_prefix('`')?.strip_suffix('`')?;
            Some((name.to_string(), cells[2].to_string(), cells[3].to_string()))
        })
        .collect()
}

#[test]
fn physics_md_section_6_has_a_row_for_every_effect_and_no_other() {
    let table = physics_table();
    let names: Vec<&str> = table.iter().map(|r| r.0.as_str()).collect();
    let all: Vec<&str> = Effect::ALL.iter().map(|e| e.name()).collect();
    assert_eq!(
        names, all,
        "PHYSICS.md section 6 and Effect::ALL list other effects"
    );
    for (e, (_, kinds, params)) in Effect::ALL.iter().zip(&table) {
        for k in [Kind::Pump, Kind::Actuator, Kind::Transient] {
            assert_eq!(
                kinds.contains(k.name()),
                e.applies_to(k),
                "{e}: PHYSICS.md says it applies to `{kinds}`, the catalogue disagrees for {}",
                k.name()
            );
            for s in e.params(k) {
                // the table names the parameter, or (dead volume) gives the unit beside
                // the kind's own name in the applies-to cell
                let named = params.contains(s.name) || kinds.contains(s.name);
                assert!(
                    named,
                    "{e}: PHYSICS.md does not name its {} parameter {}",
                    k.name(),
                    s.name
                );
            }
        }
    }
}
