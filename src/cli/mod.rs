//! The subcommands, one file each. Each has `Args` (clap) and `run`.

pub mod catalogue;
pub mod compare;
pub mod diagnose;
pub mod diagnose_rig;
pub mod effect_file;
pub mod export;
pub mod fit_actuator;
pub mod fit_args;
pub mod fit_output;
pub mod fit_pump;
pub mod fit_rig;
pub mod fit_transient;
pub mod flagged;
pub mod history;
pub mod inspect;
pub mod intervals;
pub mod loss;
pub mod plan;
pub mod plan_rig;
pub mod progress;
pub mod refit;
pub mod report;
pub mod solver;
pub mod synth;
pub mod validate;

use std::io::Write as _;
use std::process::ExitCode;

/// A bad-input error (exit code 2): `msg` says what is wrong and what to do.
pub fn bad(msg: String) -> anyhow::Error {
    anyhow::Error::new(sysid::Error::Data(msg))
}

/// The reader of stdout went away (`sysid inspect data/ | head -1`): not a failure. The
/// command stops writing and ends quietly with exit code 0, as ripgrep does.
#[derive(Debug, thiserror::Error)]
#[error("stdout was closed")]
pub struct StdoutClosed;

/// Write `text` to stdout: the one way the CLI prints its results, tables and JSON alike.
/// A closed pipe is [`StdoutClosed`]; any other write error is an I/O error.
pub fn print(text: &str) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(StdoutClosed.into()),
        Err(e) => Err(anyhow::Error::new(e).context("writing to stdout")),
    }
}

/// Whether `e` is stdout closed by its reader (see [`StdoutClosed`]).
pub fn is_stdout_closed(e: &anyhow::Error) -> bool {
    e.downcast_ref::<StdoutClosed>().is_some()
}

/// Print an error chain once and return the exit code: 2 for bad input, 1 otherwise, and
/// 0 without a word when stdout was closed by its reader.
pub fn report_error(e: &anyhow::Error) -> ExitCode {
    if is_stdout_closed(e) {
        return ExitCode::SUCCESS;
    }
    eprintln!("error: {e}");
    let mut said = e.to_string();
    for cause in e.chain().skip(1).map(|c| c.to_string()) {
        // `Error::Io` shows its source already: `x.json: No such file or directory`
        if !said.ends_with(&cause) {
            eprintln!("  caused by: {cause}");
        }
        said = cause;
    }
    if is_bad_input(e) {
        ExitCode::from(2)
    } else {
        ExitCode::from(1)
    }
}

/// Whether `e` is the user's input (exit code 2): a library error that says so, or an I/O
/// error (a missing file, a folder that cannot be written).
pub fn is_bad_input(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<sysid::Error>()
            .is_some_and(|s| s.is_bad_input())
    }) || e
        .chain()
        .any(|c| c.downcast_ref::<std::io::Error>().is_some())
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

/// Load the model file at `path` and check its model can be built from it: a file that
/// does not load, or lacks a parameter its model needs, is bad input naming `path`.
/// `RIG#KIND` names one kind's model of a rig model file (`fits/rig/v0001.json#actuator`);
/// a rig file named bare is bad input that says so.
pub fn load_model(path: &std::path::Path) -> anyhow::Result<sysid::modelfile::ModelFile> {
    use sysid::modelfile::rig::RigModelFile;
    if let Some((file, kind)) = rig_kind(path) {
        let rig = RigModelFile::load(&file)?;
        let m = rig.models.get(kind.name()).cloned().ok_or_else(|| {
            bad(format!(
                "{}: the rig model holds no {} model (it holds {})",
                file.display(),
                kind.name(),
                rig.models.keys().cloned().collect::<Vec<_>>().join(", ")
            ))
        })?;
        sysid::validate::buildable(path, &m)?;
        return Ok(m);
    }
    if rig_kinds(path).is_some() {
        return Err(bad(format!(
            "{}: a rig model holds one model per kind: name one as {}#pump, #actuator or #transient",
            path.display(),
            path.display()
        )));
    }
    let m = sysid::modelfile::ModelFile::load(path)?;
    sysid::validate::buildable(path, &m)?;
    Ok(m)
}

/// `RIG#KIND` split into the rig model file and the kind, when `path` reads so and the
/// file exists.
pub fn rig_kind(path: &std::path::Path) -> Option<(std::path::PathBuf, sysid::dataset::Kind)> {
    let (file, kind) = path.to_str()?.rsplit_once('#')?;
    let kind = sysid::dataset::Kind::from_name(kind)?;
    let file = std::path::PathBuf::from(file);
    file.is_file().then_some((file, kind))
}

/// Each kind's `RIG#KIND` of the rig model file `path`, when it is one (None otherwise).
pub fn rig_kinds(path: &std::path::Path) -> Option<Vec<std::path::PathBuf>> {
    let text = std::fs::read_to_string(path).ok()?;
    if !sysid::modelfile::rig::RigModelFile::is_rig(&text) {
        return None;
    }
    let rig = sysid::modelfile::rig::RigModelFile::load(path).ok()?;
    Some(
        rig.models
            .keys()
            .map(|k| std::path::PathBuf::from(format!("{}#{k}", path.display())))
            .collect(),
    )
}

/// `model` (read from `path`) ready for lookups by the logs of its kind in `ds`: its
/// per-log values keyed by them (`sysid::modelfile::per_log::for_dataset`). What matched
/// nothing is returned for `--json` (`"unmatched"`) and warned about on stderr, a line
/// each, naming the model file.
pub fn matched(
    path: &std::path::Path,
    model: &sysid::modelfile::ModelFile,
    ds: &sysid::dataset::Dataset,
) -> anyhow::Result<(
    sysid::modelfile::ModelFile,
    Vec<sysid::modelfile::matching::Unmatched>,
)> {
    use sysid::modelfile::matching::Side;
    let (keyed, unmatched) = sysid::modelfile::per_log::for_dataset(model, ds)?;
    for u in &unmatched {
        let side = match u.side {
            Side::Record => "record",
            Side::Log => "log",
        };
        eprintln!(
            "warning: {}: {side} {}: {}",
            path.display(),
            u.path,
            u.meaning
        );
    }
    Ok((keyed, unmatched))
}

/// Print `value` as pretty JSON on stdout, through [`print`].
pub fn print_json(value: &serde_json::Value) -> anyhow::Result<()> {
    print(&(serde_json::to_string_pretty(value).expect("json serialises") + "\n"))
}
