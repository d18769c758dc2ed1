//! The subcommands, one file each. Each has `Args` (clap) and `run`.

pub mod compare;
pub mod diagnose;
pub mod export;
pub mod fit_actuator;
pub mod fit_output;
pub mod fit_pump;
pub mod fit_transient;
pub mod flagged;
pub mod history;
pub mod inspect;
pub mod progress;
pub mod refit;
pub mod report;
pub mod synth;
pub mod validate;

use std::process::ExitCode;

/// A bad-input error (exit code 2): `msg` says what is wrong and what to do.
pub fn bad(msg: String) -> anyhow::Error {
    anyhow::Error::new(sysid::Error::Data(msg))
}

/// Print an error chain once and return the exit code: 2 for bad input, 1 otherwise.
pub fn report_error(e: &anyhow::Error) -> ExitCode {
    eprintln!("error: {e}");
    for cause in e.chain().skip(1) {
        eprintln!("  caused by: {cause}");
    }
    let bad_input = e.chain().any(|c| {
        c.downcast_ref::<sysid::Error>()
            .is_some_and(|s| s.is_bad_input())
    }) || e
        .chain()
        .any(|c| c.downcast_ref::<std::io::Error>().is_some());
    if bad_input {
        ExitCode::from(2)
    } else {
        ExitCode::from(1)
    }
}

/// Open the data set at `path` and check it holds logs of `kind`; a data set without them
/// is bad input (exit code 2) with a message naming the folder they belong in. Its typed
/// logs leave out the flagged rows `flags` asks for.
pub fn open_with(
    path: &std::path::Path,
    kind: sysid::dataset::Kind,
    flags: &flagged::FlagArgs,
) -> anyhow::Result<sysid::dataset::Dataset> {
    let mut ds = sysid::dataset::Dataset::open(path)?;
    flags.apply(&mut ds)?;
    if ds.files(kind).is_empty() {
        return Err(sysid::Error::Data(format!(
            "{}: no {} logs (expected log files in {}/{})",
            path.display(),
            kind.name(),
            ds.root.display(),
            kind.subdir()
        ))
        .into());
    }
    Ok(ds)
}

/// Print `value` as pretty JSON on stdout (a closed pipe is not an error).
pub fn print_json(value: &serde_json::Value) {
    use std::io::Write;
    let text = serde_json::to_string_pretty(value).expect("json serialises") + "\n";
    let _ = std::io::stdout().lock().write_all(text.as_bytes());
}
