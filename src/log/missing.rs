//! Cells without a number: a DAQ's dropouts (an empty cell, `NaN`, `-`, `NA`, `#N/A`;
//! [`DROPOUT_SPELLINGS`]), which read as NaN and are flagged `missing`,
//! and the error for any other text where a canonical channel needs a number.

use super::flags::flag;
use super::table::{BadRow, Column};
use super::{Flag, FlagKind, Log};

/// The spellings DAQ software writes for a sample it did not record (a dropout): an
/// empty cell, `NaN` (any case), `-`, `NA`, `N/A` or `#N/A` (FORMATS.md "Dropouts").
pub(crate) const DROPOUT_SPELLINGS: [&str; 6] = ["", "NaN", "-", "NA", "N/A", "#N/A"];

/// Whether a cell (as [`split_into`] gives it: unquoted, trimmed) is one of
/// [`DROPOUT_SPELLINGS`]: a missing sample, not a malformed one. `nan` and `NAN` count
/// as `NaN`; `na` and `#n/a` as `NA` and `#N/A`.
pub(crate) fn is_dropout(cell: &str) -> bool {
    cell.len() <= 4
        && DROPOUT_SPELLINGS
            .iter()
            .any(|s| s.eq_ignore_ascii_case(cell))
}

/// A canonical channel's cell written as one of the dropout spellings
/// ([`DROPOUT_SPELLINGS`]); its value reads as NaN.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Dropout {
    /// the data row, 0-based
    pub row: usize,
    /// the column's place among the columns read
    pub slot: usize,
    /// the cell as written (unquoted, trimmed)
    pub cell: String,
}

/// Where the general row reader ([`super::table`]) notes the dropout cells of the row
/// it reads.
pub(crate) struct Missing<'a> {
    /// the row's index within the piece
    pub row: usize,
    /// the piece's dropout cells so far
    pub cells: &'a mut Vec<Dropout>,
}

/// The error for a cell of a canonical channel that is not a number.
pub(crate) fn not_a_number(line: usize, col: &Column<'_>, cell: &str) -> BadRow {
    let found = if cell.is_empty() {
        "an empty cell".to_string()
    } else {
        format!("\"{cell}\"")
    };
    BadRow {
        line,
        column: col.index + 1,
        message: format!(
            "expected a number for the {} channel \"{}\", found {found}",
            col.quantity.name(),
            col.name
        ),
    }
}

/// The `missing` flags of a log's dropout cells: one per run of consecutive rows of one
/// channel, naming the channel, its lines and the first cell as written.
pub(crate) fn missing_flags(log: &Log, dropouts: &[Dropout]) -> Vec<Flag> {
    let mut cells: Vec<&Dropout> = dropouts.iter().collect();
    cells.sort_by_key(|d| (d.slot, d.row));
    let mut flags = Vec::new();
    let mut k = 0;
    while k < cells.len() {
        let first = cells[k];
        let mut last = k;
        while cells
            .get(last + 1)
            .is_some_and(|d| d.slot == first.slot && d.row == cells[last].row + 1)
        {
            last += 1;
        }
        let n = last - k + 1;
        let Some(c) = log.channels.get(first.slot) else {
            k = last + 1;
            continue;
        };
        let spelled = if first.cell.is_empty() {
            "an empty cell".to_string()
        } else {
            format!("\"{}\"", first.cell)
        };
        let rows = (first.row, cells[last].row);
        let message = if n == 1 {
            format!(
                "\"{}\" has no {} value on this line ({spelled}): a dropout, left missing",
                c.name,
                c.quantity.name()
            )
        } else {
            format!(
                "\"{}\" has no {} values on {n} lines in a row (the first {spelled}): dropouts, left missing",
                c.name,
                c.quantity.name()
            )
        };
        let mut f = flag(log, FlagKind::Missing, &c.name, rows, message);
        f.cell = Some(first.cell.clone());
        flags.push(f);
        k = last + 1;
    }
    flags
}
