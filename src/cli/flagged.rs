//! `--keep-flagged` and `--exclude-flags`: which flagged rows the fits, `compare` and
//! `diagnose` leave out (one clap struct, flattened into each of them).

use sysid::dataset::{Dataset, Excluded, FlagPolicy};
use sysid::log::FlagKind;

/// The flag options every command that fits or evaluates a model over logs takes.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct FlagArgs {
    /// fit every row as written, flagged ones included (by default the rows of a
    /// `decimal-jump`, `time-backwards` or `missing` flag are left out, except that
    /// fit-pump keeps the force of a row missing only its tank pressure; a missing
    /// sample kept is refused)
    #[arg(long)]
    pub keep_flagged: bool,
    /// leave out the rows of these flag kinds too, KIND,... (time-repeat)
    #[arg(long, value_name = "LIST", conflicts_with = "keep_flagged")]
    pub exclude_flags: Option<String>,
}

impl FlagArgs {
    /// The policy these options ask for; an unknown or row-less kind is bad input.
    pub fn policy(&self) -> Result<FlagPolicy, sysid::Error> {
        if self.keep_flagged {
            return Ok(FlagPolicy::keep_all());
        }
        let mut more = Vec::new();
        for name in self
            .exclude_flags
            .iter()
            .flat_map(|l| l.split(','))
            .map(str::trim)
            .filter(|s| !s.is_empty())
        {
            let names = || {
                FlagKind::ALL
                    .into_iter()
                    .filter(|k| k.marks_rows())
                    .map(FlagKind::name)
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let kind = FlagKind::from_name(name).ok_or_else(|| {
                sysid::Error::Data(format!(
                    "--exclude-flags: unknown flag kind `{name}`; kinds that mark rows: {}",
                    names()
                ))
            })?;
            if !kind.marks_rows() {
                return Err(sysid::Error::Data(format!(
                    "--exclude-flags: `{name}` marks no rows to leave out; kinds that do: {}",
                    names()
                )));
            }
            more.push(kind);
        }
        Ok(FlagPolicy::with(&more))
    }

    /// Set the data set's policy from these options.
    pub fn apply(&self, ds: &mut Dataset) -> Result<(), sysid::Error> {
        ds.flagged = self.policy()?;
        Ok(())
    }
}

/// The rows left out, for people: one line per stretch, or nothing.
pub fn excluded_table(excluded: &[Excluded]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    if excluded.is_empty() {
        return s;
    }
    let _ = writeln!(
        s,
        "  left out (flagged rows; --keep-flagged fits them as written):"
    );
    for e in excluded {
        let lines = if e.lines[0] == e.lines[1] {
            format!("line {}", e.lines[0])
        } else {
            format!("lines {}-{}", e.lines[0], e.lines[1])
        };
        let _ = writeln!(s, "    {} {lines}: {}", e.path, e.reason);
    }
    s
}

/// `what` for an error's context; when the data set's policy kept flagged rows of logs
/// of `kind`, it names the first of them: the first line at fault.
pub fn fit_context(ds: &Dataset, kind: sysid::dataset::Kind, what: String) -> String {
    let opts = ds.read_options();
    let first = ds.files(kind).iter().find_map(|p| {
        let log = sysid::log::read_log(p, &opts).ok()?;
        log.flags
            .into_iter()
            .find(|f| f.kind.marks_rows() && !ds.flagged.leaves_out(f.kind))
            .map(|f| (p.clone(), f))
    });
    match first {
        None => what,
        Some((path, f)) => format!(
            "{what}; {}:{} is flagged {} and was kept as written, the first line at fault (without --keep-flagged such rows are left out)",
            path.display(),
            f.line,
            f.kind
        ),
    }
}
