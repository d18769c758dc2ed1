//! Exit codes of the command line (issue 11): every bad-input path of every subcommand
//! exits 2 with a message that says what is wrong, and a check that failed exits 1
//! (a reader that closes stdout early: `closed_pipe.rs`).

use crate::common::{exited, ok_in as ok, run_in};
use std::path::Path;

fn edit(path: &Path, to: &Path, f: impl FnOnce(&mut serde_json::Value)) {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    f(&mut v);
    std::fs::write(to, serde_json::to_string_pretty(&v).unwrap()).unwrap();
}

/// A model file cut off in its middle.
const TRUNCATED_MODEL: &str = "{\"schema\": \"sysid-model\", \"kind\": ";

/// Not JSON at all, where a model file should be.
const NOT_JSON: &str = "{ not json";

/// Inside `dir`: `data/` (every kind), `pumponly/` (pump logs only), a model file of each
/// kind in `fits/`, and the broken inputs the table below names.
fn setup(dir: &Path) {
    synth_and_fit(dir);
    write_broken_inputs(dir);
    edit_model_files(dir);
}

/// `data/` (every kind), `pumponly/` (pump logs only), and a model file of each kind in
/// `fits/`.
fn synth_and_fit(dir: &Path) {
    ok(&["synth", "data", "--seed", "5", "--instron-hz", "20"], dir);
    ok(
        &[
            "synth",
            "pumponly",
            "--seed",
            "6",
            "--kinds",
            "pump",
            "--instron-hz",
            "20",
        ],
        dir,
    );
    for fit in ["fit-pump", "fit-actuator", "fit-transient"] {
        ok(&[fit, "data", "--out", "fits"], dir);
    }
    // a rig model beside them, out of fits/ (whose rows take kinds' folders)
    ok(&["fit-rig", "data", "--out", "rfits"], dir);
}

/// The inputs broken as written: a truncated model, an effect file naming an unknown
/// variable, JSON that is no model, a log of garbage, limits that do not parse, an empty
/// folder, a kind's folder whose only version is corrupt, a file where a folder belongs.
fn write_broken_inputs(dir: &Path) {
    let w = |rel: &str, text: &str| {
        let p = dir.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    };
    w("corrupt.json", TRUNCATED_MODEL);
    w("bad_effects.toml", "[effects.x]\nkinds = [\"pump\"]\nforce = \"F0 * sgn(q)\"\n[effects.x.params]\nF0 = { unit = \"N\", start = 0.5, min = 0.0, max = 5.0 }\n");
    w("notamodel.json", "{\"name\": \"a package.json\"}\n");
    w("garbage.csv", "\u{0}\u{1}\u{2} not a log\n");
    w("limits-bad.toml", "[pump\nV_t = ");
    std::fs::create_dir_all(dir.join("empty")).unwrap();
    // A kind's folder whose only version is corrupt.
    w("broken/pump/v0001.json", NOT_JSON);
    w("afile.txt", "not a folder\n");
}

/// The model files of `fits/` edited or copied into the broken inputs the table names.
fn edit_model_files(dir: &Path) {
    // A model whose recorded logs are nowhere: `report` cannot find its data set.
    edit(
        &dir.join("fits/pump/v0001.json"),
        &dir.join("orphan.json"),
        |v| {
            for d in v["data"].as_array_mut().unwrap() {
                d["path"] = "nowhere/instron/pump/log.csv".into();
            }
        },
    );
    // A pump folder holding an actuator model.
    std::fs::create_dir_all(dir.join("mixed/pump")).unwrap();
    std::fs::copy(
        dir.join("fits/pump/v0001.json"),
        dir.join("mixed/pump/v0001.json"),
    )
    .unwrap();
    std::fs::copy(
        dir.join("fits/actuator/v0001.json"),
        dir.join("mixed/pump/v0002.json"),
    )
    .unwrap();
    // A sound model file but for a value outside its physical bounds.
    std::fs::create_dir_all(dir.join("unphysical/pump")).unwrap();
    edit(
        &dir.join("fits/pump/v0001.json"),
        &dir.join("unphysical/pump/v0001.json"),
        |v| v["parameters"]["bore1"]["value"] = (-3.0).into(),
    );
    // A model file without a covariance: nothing for `export --variants sigma` to shift along.
    edit(
        &dir.join("fits/pump/v0001.json"),
        &dir.join("nocov.json"),
        |v| {
            v["covariance"] = serde_json::json!({"names": [], "matrix": []});
        },
    );
    // Model files that load but cannot be evaluated: a parameter gone, a kind changed by hand.
    edit(
        &dir.join("fits/pump/v0001.json"),
        &dir.join("noparam.json"),
        |v| {
            v["parameters"].as_object_mut().unwrap().remove("V_t");
        },
    );
    edit(
        &dir.join("fits/pump/v0001.json"),
        &dir.join("wrongkind.json"),
        |v| v["kind"] = "transient".into(),
    );
    std::fs::create_dir_all(dir.join("holey/pump")).unwrap();
    std::fs::copy(dir.join("noparam.json"), dir.join("holey/pump/v0001.json")).unwrap();
    // A transient model normalised by an actuator model file that is gone: its refit
    // cannot read what it needs.
    std::fs::create_dir_all(dir.join("nostatic/transient")).unwrap();
    edit(
        &dir.join("fits/transient/v0001.json"),
        &dir.join("nostatic/transient/v0001.json"),
        |v| v["extra"]["normalisation"] = "static:gone/v0001.json".into(),
    );
}

/// One bad input: the arguments, the exit code, a fragment the message must hold.
struct Row {
    args: &'static str,
    code: i32,
    says: &'static str,
}

const fn row(args: &'static str, code: i32, says: &'static str) -> Row {
    Row { args, code, says }
}

/// Every row is bad input (2) but the last ones, the checks of `validate` that fail (1).
const ROWS: &[Row] = &[
    // the command line itself
    row("frobnicate", 2, "unrecognized subcommand"),
    row("fit-pump", 2, "required"),
    row("synth out-seed --seed many", 2, "invalid value"),
    // inspect
    row("inspect missing", 2, "no such file or folder"),
    row("inspect garbage.csv", 2, "garbage.csv"),
    // synth
    row("synth out-e --effects pump.bogus=1", 2, "bogus"),
    row("synth out-k --kinds pumps", 2, "unknown kind `pumps`"),
    row(
        "synth out-d --delimiter pipe",
        2,
        "use comma, semicolon or tab",
    ),
    row("synth out-n --noise-scale=-1", 2, "--noise-scale"),
    row("synth out-u --units s,mm,N", 2, "expected four units"),
    row("synth out-r --rig V_t=big", 2, "not a number"),
    row(
        "synth out-p --pressure-reference sea",
        2,
        "use gauge or absolute",
    ),
    row("synth out-a --ambient=-3", 2, "--ambient"),
    row(
        "synth out-hz --instron-hz 0",
        2,
        "--instron-hz: expected a rate",
    ),
    row(
        "synth out-v --pump-speeds 0,5",
        2,
        "--pump-speeds: expected speeds",
    ),
    row(
        "synth out-tp --transient-pressures 0",
        2,
        "--transient-pressures: expected gauge pressures above 0 kPa",
    ),
    row("synth out-ft --force-term 2*q", 2, "--force-term"),
    row("synth out-fs --force-term (d", 2, "syntax error"),
    row(
        "fit-pump data --effect-file missing.toml",
        2,
        "missing.toml",
    ),
    row(
        "fit-pump data --effect-file bad_effects.toml --add x",
        2,
        "bad_effects.toml:3:",
    ),
    row(
        "fit-pump data --add no-such-effect --effect-file bad_effects.toml",
        2,
        "bad_effects.toml",
    ),
    row("fit-pump data --add no-such-effect", 2, "no-such-effect"),
    row(
        "diagnose fits/pump/v0001.json data --effect-file missing.toml",
        2,
        "missing.toml",
    ),
    row("synth data --seed 5", 2, "--force"),
    // fit-pump
    row("fit-pump missing", 2, "missing"),
    row("fit-pump empty", 2, "rig.toml"),
    row(
        "fit-pump data --model cubic",
        2,
        "expected `boyle` or `stagewise`",
    ),
    row("fit-pump data --effects bogus", 2, "bogus"),
    row(
        "fit-pump data --model stagewise --effects seal-friction",
        2,
        "--model stagewise takes no catalogue effects",
    ),
    row("fit-pump data --add valve-delay", 2, "--add"),
    row(
        "fit-pump data --from fits/actuator/v0001.json",
        2,
        "cannot be the parent",
    ),
    row("fit-pump data --from corrupt.json", 2, "corrupt.json"),
    row(
        "fit-pump data --from notamodel.json",
        2,
        "not a sysid model file",
    ),
    row("fit-pump data --from missing.json", 2, "missing.json"),
    row(
        "fit-pump data --from noparam.json",
        2,
        "noparam.json: a boyle pump model needs parameter `V_t`",
    ),
    row("fit-pump data --loss cubic", 2, "unknown loss `cubic`"),
    row(
        "fit-pump data --exclude-flags nonsense",
        2,
        "unknown flag kind `nonsense`",
    ),
    // fit-actuator
    row("fit-actuator missing", 2, "missing"),
    row("fit-actuator pumponly", 2, "no actuator logs"),
    row(
        "fit-actuator data --effects valve-cracking",
        2,
        "valve-cracking",
    ),
    row(
        "fit-actuator data --from fits/pump/v0001.json",
        2,
        "cannot be the parent",
    ),
    row("fit-actuator data --from corrupt.json", 2, "corrupt.json"),
    // fit-rig
    row("fit-rig missing", 2, "missing"),
    row("fit-rig data --effects seal-friction", 2, "KIND.NAME"),
    row("fit-rig data --effects pump.bogus", 2, "bogus"),
    row(
        "fit-rig data --from fits/pump/v0001.json",
        2,
        "not a sysid rig model file",
    ),
    // fit-transient
    row("fit-transient missing", 2, "missing"),
    row("fit-transient pumponly", 2, "no transient logs"),
    row(
        "fit-transient data --effects seal-friction",
        2,
        "seal-friction",
    ),
    row("fit-transient data --add bogus", 2, "bogus"),
    row(
        "fit-transient data --from fits/pump/v0001.json",
        2,
        "cannot be the parent",
    ),
    row(
        "fit-transient data --static fits/pump/v0001.json",
        2,
        "expected an actuator model file",
    ),
    row(
        "fit-transient data --static missing.json",
        2,
        "missing.json",
    ),
    row(
        "fit-transient data --static corrupt.json",
        2,
        "corrupt.json",
    ),
    row(
        "fit-transient data --from wrongkind.json",
        2,
        "wrongkind.json",
    ),
    row("fit-transient data --loss bogus", 2, "unknown loss `bogus`"),
    row("fit-transient data --intervals bogus", 2, "--intervals"),
    row("fit-transient data --out afile.txt", 2, "afile.txt"),
    // report
    row("report missing.json", 2, "missing.json"),
    row("report corrupt.json", 2, "corrupt.json"),
    row("report notamodel.json", 2, "not a sysid model file"),
    row("report orphan.json --out rep", 2, "pass --data DATASET"),
    row("report wrongkind.json --out rep", 2, "wrongkind.json"),
    row(
        "report fits/pump/v0001.json --data missing --out rep",
        2,
        "missing",
    ),
    // compare
    row("compare fits/pump/v0001.json missing", 2, "missing"),
    row("compare corrupt.json data", 2, "corrupt.json"),
    row("compare noparam.json data", 2, "noparam.json"),
    row(
        "compare fits/actuator/v0001.json pumponly",
        2,
        "no actuator logs",
    ),
    row(
        "compare fits/pump/v0001.json data --window 0",
        2,
        "--window",
    ),
    row(
        "compare fits/pump/v0001.json data --exclude-flags time-gap",
        2,
        "`time-gap` marks no rows to leave out",
    ),
    // diagnose
    row("diagnose missing.json data", 2, "missing.json"),
    row("diagnose notamodel.json data", 2, "not a sysid model file"),
    row("diagnose noparam.json data", 2, "noparam.json"),
    row(
        "diagnose fits/transient/v0001.json pumponly",
        2,
        "no transient logs",
    ),
    row("diagnose fits/pump/v0001.json missing", 2, "missing"),
    // history
    row("history missing", 2, "no model files"),
    row("history fits", 2, "give a kind's folder"),
    row(
        "history mixed/pump --out rep",
        2,
        "history takes one kind's folder",
    ),
    row("history broken/pump --out rep", 2, "v0001.json"),
    row(
        "history holey/pump --out rep",
        2,
        "holey/pump/v0001.json: a boyle pump model needs parameter `V_t`",
    ),
    row("history fits/pump --data missing --out rep", 2, "missing"),
    row("history rfits/rig --data missing --out rep", 2, "missing"),
    row("history rfits/rig --data empty --out rep", 2, "rig.toml"),
    // plan
    row("plan missing.json", 2, "missing.json"),
    row("plan corrupt.json", 2, "corrupt.json"),
    row("plan wrongkind.json", 2, "wrongkind.json"),
    row("plan fits/actuator/v0001.json missing", 2, "missing"),
    row(
        "plan fits/actuator/v0001.json pumponly",
        2,
        "no actuator logs",
    ),
    row(
        "plan fits/actuator/v0001.json --criterion best",
        2,
        "use d-optimal or confounded",
    ),
    row("plan fits/actuator/v0001.json --top 0", 2, "--top"),
    row(
        "plan fits/actuator/v0001.json --effects valve-cracking",
        2,
        "valve-cracking",
    ),
    row(
        "plan fits/actuator/v0001.json --plan-out corrupt.json",
        2,
        "exists",
    ),
    row(
        "plan rfits/rig/v0001.json --effects valve-cracking",
        2,
        "KIND.NAME",
    ),
    row("plan rfits/rig/v0001.json missing", 2, "missing"),
    row("synth out-pl --plan corrupt.json", 2, "not a test plan"),
    // validate
    row("validate missing", 2, "no model files"),
    row("validate empty", 2, "no model files"),
    row("validate fits --limits missing.toml", 2, "missing.toml"),
    row(
        "validate fits --limits limits-bad.toml",
        2,
        "limits-bad.toml",
    ),
    row("validate fits --data missing", 2, "missing"),
    row(
        "validate nostatic --data data",
        2,
        "gone/v0001.json: No such file",
    ),
    // export
    row(
        "export fits/pump/v0001.json --format fortran --out ex",
        2,
        "unknown --format `fortran`",
    ),
    row("export missing.json --out ex", 2, "missing.json"),
    row("export corrupt.json --out ex", 2, "corrupt.json"),
    row("export noparam.json --out ex", 2, "noparam.json"),
    row("export wrongkind.json --out ex", 2, "wrongkind.json"),
    row(
        "export fits/pump/v0001.json --out afile.txt",
        2,
        "afile.txt",
    ),
    row(
        "export notamodel.json --out ex",
        2,
        "not a sysid model file",
    ),
    row(
        "export fits/pump/v0001.json mixed/pump/v0001.json --out ex",
        2,
        "pump",
    ),
    row(
        "export fits/pump/v0001.json --variants pm --out ex",
        2,
        "unknown --variants `pm`; use none or sigma",
    ),
    row(
        "export fits/pump/v0001.json --format matlab --variants sigma --out ex",
        2,
        "--format c only",
    ),
    row(
        "export nocov.json --variants sigma --out ex",
        2,
        "nocov.json: no parameter covariance",
    ),
    // checks that fail, not bad input
    row("validate broken", 1, "FAIL"),
    row("validate unphysical", 1, "outside its physical bounds"),
    row("validate holey", 1, "needs parameter `V_t`"),
];

#[test]
fn every_bad_input_exits_2_with_a_message_that_says_what() {
    let dir = tempfile::tempdir().unwrap();
    setup(dir.path());
    let mut wrong = vec![];
    for r in ROWS {
        let args: Vec<&str> = r.args.split_whitespace().collect();
        if let Err(e) = exited(&run_in(dir.path(), &args), r.code, &[r.says]) {
            wrong.push(format!("sysid {}: {e}", r.args));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn every_subcommand_of_the_help_has_a_row() {
    let help = ok(&["--help"], Path::new("."));
    let commands: Vec<&str> = help
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter(|l| !l.starts_with("   ")) // a description's wrapped line
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .collect();
    assert!(commands.len() >= 11, "{help}");
    for c in commands {
        assert!(
            ROWS.iter()
                .any(|r| r.code == 2 && r.args.split_whitespace().next() == Some(c)),
            "no bad-input row for `sysid {c}`"
        );
    }
}
