//! Which flagged rows the typed logs leave out, and the record of what was left out
//! (FORMATS.md "Flags and the rows fits leave out").

use crate::log::{FlagKind, Log, Quantity};
use crate::{Error, Result};

/// Which flagged rows the typed logs leave out (FORMATS.md "Flags"): the rows of every
/// flag of these kinds, and those of every `missing` flag (a DAQ's dropout cells) unless
/// the list is empty. A value the reader flags is never repaired; a fit either leaves
/// the row out or, with [`FlagPolicy::keep_all`], uses it as written (and a row whose
/// sample is missing is then refused, [`FlagPolicy::refuse_kept_missing`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FlagPolicy {
    /// the kinds whose rows are left out (only kinds that mark rows have any)
    pub exclude: Vec<FlagKind>,
}

impl Default for FlagPolicy {
    /// `decimal-jump` and `time-backwards`: the rows whose values or time stamps are wrong
    /// (and, as under every policy but [`FlagPolicy::keep_all`], `missing`).
    fn default() -> Self {
        FlagPolicy {
            exclude: vec![FlagKind::DecimalJump, FlagKind::TimeBackwards],
        }
    }
}

impl FlagPolicy {
    /// Keep every row as written (`--keep-flagged`).
    pub fn keep_all() -> FlagPolicy {
        FlagPolicy { exclude: vec![] }
    }

    /// Whether the rows of a flag of `kind` are left out: the kinds listed, and `missing`
    /// under any policy but [`FlagPolicy::keep_all`] (a row without its sample has
    /// nothing to fit; the list records only the kinds chosen, as model files keep it).
    pub fn leaves_out(&self, kind: FlagKind) -> bool {
        self.exclude.contains(&kind) || (kind == FlagKind::Missing && !self.exclude.is_empty())
    }

    /// The error for the first `missing` flag of `log` this policy keeps, as the reader
    /// gave it before dropouts were read (`--keep-flagged`: "expected a number for the
    /// force channel "Load", found an empty cell"), naming the file, line and column.
    pub fn refuse_kept_missing(&self, log: &Log) -> Result<()> {
        let Some(f) = log
            .flags
            .iter()
            .find(|f| f.kind == FlagKind::Missing && !self.leaves_out(f.kind))
        else {
            return Ok(());
        };
        let channel = f.channel.as_deref().unwrap_or("");
        let c = log.channels.iter().find(|c| c.name == channel);
        let found = match f.cell.as_deref() {
            None | Some("") => "an empty cell".to_string(),
            Some(cell) => format!("\"{cell}\""),
        };
        Err(Error::Parse {
            path: log.path.clone(),
            line: f.line,
            column: c.map_or(0, |c| c.column + 1),
            message: format!(
                "expected a number for the {} channel \"{channel}\", found {found} (a dropout: without --keep-flagged such rows are left out)",
                c.map_or("", |c| c.quantity.name())
            ),
        })
    }

    /// The default kinds plus `more` (`--exclude-flags`).
    pub fn with(more: &[FlagKind]) -> FlagPolicy {
        let mut p = FlagPolicy::default();
        for k in more {
            if !p.exclude.contains(k) {
                p.exclude.push(*k);
            }
        }
        p
    }

    /// The rows of `log` this policy leaves out, as a keep-mask, and what was left out.
    ///
    /// Each flag of an excluded kind drops its own rows (a decimal slip: the rows between
    /// its jump and its return). What remains is one log with a gap in time, which every
    /// model carries its state across: the pump's gas laws hold along any path within a
    /// stroke (`P V^n` closed, `P (n V_t + V)^n` open) and its reversals are found from the
    /// lines either side; the actuator's joined volume follows `d`; the transient's
    /// response is discretised exactly over any interval of its held input.
    pub fn apply(&self, log: &Log) -> (Vec<bool>, Vec<Excluded>) {
        self.apply_keeping(log, None)
    }

    /// [`FlagPolicy::apply`], except that a `missing` flag on the channel of quantity
    /// `alone` (the pump's tank pressure) leaves its rows in: their other samples are
    /// whole, the missing value stays NaN in the typed log, and each fit gives that
    /// reading no weight (its residual 0). Its entry in `"excluded"` says that only that
    /// channel was left out. A row missing its time or displacement (or, here, its force)
    /// is still left out whole, as is one another flag leaves out.
    pub fn apply_keeping(&self, log: &Log, alone: Option<Quantity>) -> (Vec<bool>, Vec<Excluded>) {
        let mut keep = vec![true; log.rows];
        let mut out = Vec::new();
        for f in &log.flags {
            if !f.kind.marks_rows() || !self.leaves_out(f.kind) {
                continue;
            }
            let (a, b) = (f.rows.0.min(log.rows), (f.rows.1 + 1).min(log.rows));
            if a >= b {
                continue;
            }
            let quantity = f
                .channel
                .as_deref()
                .and_then(|c| log.channels.iter().find(|ch| ch.name == c))
                .map(|c| c.quantity);
            let only_channel = f.kind == FlagKind::Missing && alone.is_some() && quantity == alone;
            if !only_channel {
                keep[a..b].iter_mut().for_each(|k| *k = false);
            }
            let channel = f
                .channel
                .as_deref()
                .map(|c| format!(" in \"{c}\""))
                .unwrap_or_default();
            let rows = format!("{} row{}", b - a, if b - a == 1 { "" } else { "s" });
            let what = match quantity {
                Some(q) if only_channel => format!("{ONLY}{} left out on {rows}{KEPT}", q.name()),
                _ => whole(&rows),
            };
            out.push(Excluded {
                path: log.path.display().to_string(),
                lines: [f.line, f.last_line.max(f.line)],
                reason: format!("{}{channel}: {what}", f.kind),
            });
        }
        (keep, out)
    }
}

/// How an [`Excluded`] reason of one channel's dropouts begins (after the flag and its
/// channel) and ends, the other samples of those rows kept.
const ONLY: &str = "only the ";
const KEPT: &str = ", the rest of each row kept";

/// The reason's tail for `rows` ("3 rows") left out whole.
fn whole(rows: &str) -> String {
    format!("{rows} left out, the model bridges the gap")
}

impl Excluded {
    /// This entry as a consumer that leaves the rows out whole states it: one channel's
    /// dropouts whose rows were kept ([`FlagPolicy::apply_keeping`]) read as the rows
    /// left out; any other entry is unchanged.
    pub fn as_whole_rows(&self) -> Excluded {
        let mut e = self.clone();
        if let Some((head, tail)) = self.reason.split_once(&format!(": {ONLY}")) {
            if let Some(rows) = tail
                .strip_suffix(KEPT)
                .and_then(|t| t.split_once(" left out on "))
                .map(|(_, rows)| rows)
            {
                e.reason = format!("{head}: {}", whole(rows));
            }
        }
        e
    }
}

/// Rows a fit left out of one file (`--json`: `"excluded"`).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Excluded {
    /// the file
    pub path: String,
    /// first and last file line left out (1-based, inclusive)
    pub lines: [usize; 2],
    /// the flag that caused it and what the model does about the gap
    pub reason: String,
}

/// The entries of `v` whose `keep` is true (all of `v` when `keep` is shorter, as for an
/// optional channel that is empty).
pub(crate) fn kept<T>(v: Vec<T>, keep: &[bool]) -> Vec<T> {
    if v.len() != keep.len() || keep.iter().all(|k| *k) {
        return v;
    }
    v.into_iter()
        .zip(keep)
        .filter(|(_, k)| **k)
        .map(|(x, _)| x)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(reason: &str) -> Excluded {
        Excluded {
            path: "x.csv".into(),
            lines: [10, 12],
            reason: reason.into(),
        }
    }

    #[test]
    fn a_kept_channel_reads_as_its_rows_left_out_whole_and_others_are_unchanged() {
        let only = entry(&format!(
            "missing in \"P\": {ONLY}pressure left out on 3 rows{KEPT}"
        ));
        assert_eq!(
            only.as_whole_rows().reason,
            "missing in \"P\": 3 rows left out, the model bridges the gap"
        );
        let whole = entry("missing in \"Load\": 1 row left out, the model bridges the gap");
        assert_eq!(whole.as_whole_rows(), whole);
        let jump = entry("decimal-jump in \"P\": 3 rows left out, the model bridges the gap");
        assert_eq!(jump.as_whole_rows(), jump);
    }
}
