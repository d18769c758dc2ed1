//! The data rows, read at once in pieces: one reused field buffer per piece, numbers
//! parsed straight from the line's slices into each channel's values, in place.

use super::dialect::{parse_number, split_into};
use super::fastrow::{read_row, RowPlan};
use super::lines::RowLines;
use super::missing::{is_dropout, not_a_number, Dropout, Missing};
use super::rowmask::{self, read_row_masked};
use super::Quantity;
use crate::{Error, Result};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A column the table fills.
pub(crate) struct Column<'h> {
    /// 0-based field index in the row
    pub index: usize,
    /// what it measures; `Other` columns take NaN for cells that are not numbers
    pub quantity: Quantity,
    /// file unit -> SI
    pub factor: f64,
    /// the name as written, for messages
    pub name: &'h str,
}

/// How the rows are laid out.
pub(crate) struct Layout {
    /// field delimiter
    pub delim: u8,
    /// decimal mark
    pub decimal: u8,
    /// fields a row must have (the names row's, trailing empty ones not counted)
    pub width: usize,
    /// the names row's line, for messages
    pub names_line: usize,
}

/// The rows read: one value vector per column, each row's 1-based line, and the cells
/// of canonical channels that held a dropout (NaN in `values`).
#[derive(Debug)]
pub(crate) struct Table {
    pub values: Vec<Vec<f64>>,
    pub row_lines: RowLines,
    pub dropouts: Vec<Dropout>,
}

/// Texts shorter than this are read on one thread: below it, starting threads costs more
/// than it saves.
const PARALLEL_MIN_BYTES: usize = 1 << 20;

/// `text` (a log's rows) cut at line ends into one piece per core, for [`read_rows`].
pub(crate) fn pieces(text: &str) -> Vec<&str> {
    cut(text, threads_for(text.len()))
}

/// Read every row of `pieces`, the pieces of one text in order (which starts at 1-based
/// line `first_line`; [`pieces`] cuts a long text into one piece per core). Blank lines
/// are skipped; any other line must be a full row, or reading stops with an error naming
/// it. `parsed` hears every few thousand lines how many bytes of the text are done, and
/// at the end the text's length.
///
/// The pieces are read at once, each into its own part of the columns, its lines numbered
/// from the line counts of those before it. The error reported is the first in the file,
/// as a single pass would report it. The pieces' lines are counted first (at once), so
/// that every column can be allocated whole and each piece write its rows in place, at
/// the slot its first line gives it: nothing is copied afterwards unless blank lines left
/// gaps between the pieces.
pub(crate) fn read_rows(
    pieces: &[&str],
    first_line: usize,
    layout: &Layout,
    cols: &[Column<'_>],
    path: &Path,
    parsed: &dyn Fn(usize),
) -> Result<Table> {
    let lines: Vec<usize> = on_each(pieces, |p| lines_in(p));
    let total: usize = lines.iter().sum();
    let mut values: Vec<Vec<f64>> = cols.iter().map(|_| super::pages::zeroed(total)).collect();
    let line0: Vec<usize> = lines
        .iter()
        .scan(first_line, |at, n| Some(std::mem::replace(at, *at + n)))
        .collect();
    let done = AtomicUsize::new(0);
    let slots = slots(&mut values, &lines);
    let results: Vec<std::result::Result<(RowLines, Vec<Dropout>), BadRow>> =
        std::thread::scope(|scope| {
            let mut work = pieces.iter().zip(&line0).zip(slots);
            let first = work.next().expect("at least one piece");
            let workers: Vec<_> = work
                .map(|((&piece, &l0), mut slot)| {
                    let done = &done;
                    scope.spawn(move || {
                        let tick = |n| {
                            done.fetch_add(n, Ordering::Relaxed);
                        };
                        read_piece(piece, l0, layout, cols, &mut slot, &tick)
                    })
                })
                .collect();
            let ((&piece, &l0), mut slot) = first;
            let tick = |n| parsed(done.fetch_add(n, Ordering::Relaxed) + n);
            std::iter::once(read_piece(piece, l0, layout, cols, &mut slot, &tick))
                .chain(
                    workers
                        .into_iter()
                        .map(|w| w.join().expect("a reader thread panicked")),
                )
                .collect()
        });
    parsed(pieces.iter().map(|p| p.len()).sum());
    let mut rows = Vec::with_capacity(results.len());
    let mut row_lines = RowLines::new();
    let mut dropouts = Vec::new();
    for (result, l0) in results.into_iter().zip(&line0) {
        let (piece, missing) = result.map_err(|bad| Error::Parse {
            path: path.to_path_buf(),
            line: l0 + bad.line,
            column: bad.column,
            message: bad.message,
        })?;
        let before = row_lines.len();
        dropouts.extend(missing.into_iter().map(|d| Dropout {
            row: before + d.row,
            ..d
        }));
        rows.push(piece.len());
        row_lines.extend(&piece);
    }
    close_gaps(&mut values, &lines, &rows);
    Ok(Table {
        values,
        row_lines,
        dropouts,
    })
}

/// How many threads read a text of `len` bytes.
fn threads_for(len: usize) -> usize {
    if len < PARALLEL_MIN_BYTES {
        return 1;
    }
    std::thread::available_parallelism().map_or(1, |n| n.get().min(len / PARALLEL_MIN_BYTES))
}

/// `text` cut into `n` pieces (fewer if it is short), each ending just after a `\n` but the
/// last.
fn cut(text: &str, n: usize) -> Vec<&str> {
    let mut pieces = Vec::with_capacity(n);
    let mut rest = text;
    for k in (1..n).rev() {
        let want = rest.len() / (k + 1);
        match memchr::memchr(b'\n', &rest.as_bytes()[want..]) {
            Some(i) => {
                let (head, tail) = rest.split_at(want + i + 1);
                pieces.push(head);
                rest = tail;
            }
            None => break,
        }
    }
    pieces.push(rest);
    pieces
}

/// `f` of every item, at once, one thread each (the first on this thread).
fn on_each<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    std::thread::scope(|scope| {
        let f = &f;
        let workers: Vec<_> = items[1..]
            .iter()
            .map(|item| scope.spawn(move || f(item)))
            .collect();
        std::iter::once(f(&items[0]))
            .chain(
                workers
                    .into_iter()
                    .map(|w| w.join().expect("a thread panicked")),
            )
            .collect()
    })
}

/// The lines of a piece, as [`read_piece`] numbers them: a piece ends just after a `\n`
/// (the empty string after it is no line of its own), or at the end of the text.
fn lines_in(piece: &str) -> usize {
    let body = piece.strip_suffix('\n').unwrap_or(piece);
    // in runs of 255 bytes, whose count fits a byte: the compiler counts 16 or 32 at once
    body.as_bytes()
        .chunks(255)
        .map(|c| usize::from(c.iter().map(|&b| u8::from(b == b'\n')).sum::<u8>()))
        .sum::<usize>()
        + 1
}

/// Where one piece writes: a slice of every column, one place per line of the piece.
struct Slot<'a> {
    values: Vec<&'a mut [f64]>,
}

/// `values` cut into one [`Slot`] per piece of `lines` lines each.
fn slots<'a>(values: &'a mut [Vec<f64>], lines: &[usize]) -> Vec<Slot<'a>> {
    let mut columns: Vec<&'a mut [f64]> = values.iter_mut().map(|v| v.as_mut_slice()).collect();
    let mut out = Vec::with_capacity(lines.len());
    for &n in lines {
        let mut slot_values = Vec::with_capacity(columns.len());
        for column in &mut columns {
            let (head, tail) = std::mem::take(column).split_at_mut(n);
            slot_values.push(head);
            *column = tail;
        }
        out.push(Slot {
            values: slot_values,
        });
    }
    out
}

/// Each vector of `all` holds one place per line of every piece (`lines`), of which the
/// piece filled the first `rows`: the filled places are moved together, the rest cut off.
fn close_gaps<T: Copy>(all: &mut [Vec<T>], lines: &[usize], rows: &[usize]) {
    for v in all {
        let (mut from, mut to) = (0, 0);
        for (&n, &r) in lines.iter().zip(rows) {
            if from != to {
                v.copy_within(from..from + r, to);
            }
            from += n;
            to += r;
        }
        v.truncate(to);
    }
}

/// A row that cannot be read: its 0-based line within the piece, column and message.
pub(crate) struct BadRow {
    pub line: usize,
    pub column: usize,
    pub message: String,
}

/// How many rows one after another [`read_row_masked`] may decline before a piece stops
/// asking it.
const MASKS_DECLINED_MAX: u32 = 64;

/// Read the rows of one piece whose first line is `line0` into `slot`, and give their
/// lines and the piece's dropout cells (rows counted within the piece); `tick` hears
/// every few thousand lines how many more bytes are done. A plain row is read by
/// [`read_row_masked`] or [`read_row`] in one pass; any other line (a dropout among
/// them) by [`general_row`].
fn read_piece(
    text: &str,
    line0: usize,
    layout: &Layout,
    cols: &[Column<'_>],
    slot: &mut Slot<'_>,
    tick: &dyn Fn(usize),
) -> std::result::Result<(RowLines, Vec<Dropout>), BadRow> {
    let plan = row_plan(layout, cols);
    // a plain row read from its masks where that can be done, else field by field; a
    // piece whose rows the masks keep declining (lines longer than they look at) stops
    // asking them
    let mut declined = if plan.as_ref().is_some_and(rowmask::suits) {
        0
    } else {
        MASKS_DECLINED_MAX
    };
    let mut plain = |rest: &[u8], row: &mut [f64]| {
        let plan = plan.as_ref()?;
        if declined < MASKS_DECLINED_MAX {
            match read_row_masked(rest, plan, row) {
                Some(end) => {
                    declined = 0;
                    return Some(end);
                }
                None => declined += 1,
            }
        }
        read_row(rest, plan, row)
    };
    let mut lines = RowLines::new();
    let mut dropouts = Vec::new();
    let mut row = vec![0.0; cols.len()];
    let mut buf: Vec<&str> = Vec::with_capacity(layout.width + 2);
    let (mut reported, mut rows, mut at) = (0, 0, 0);
    // a piece ends just after a `\n`; the empty string after it is no line of its own
    let body = text.strip_suffix('\n').unwrap_or(text);
    let bytes = body.as_bytes();
    for k in 0.. {
        if k % 4096 == 0 {
            tick(at - reported);
            reported = at;
        }
        let rest = &bytes[at..];
        let end = match plain(rest, &mut row) {
            Some(end) => {
                for ((col, out), v) in cols.iter().zip(slot.values.iter_mut()).zip(&row) {
                    out[rows] = if col.quantity == Quantity::Other {
                        *v
                    } else {
                        v * col.factor
                    };
                }
                lines.push(line0 + k);
                rows += 1;
                end
            }
            None => {
                let end = memchr::memchr(b'\n', rest).unwrap_or(rest.len());
                let raw = &body[at..at + end];
                let mut missing = Missing {
                    row: rows,
                    cells: &mut dropouts,
                };
                if general_row(raw, k, layout, cols, &mut buf, &mut row, &mut missing)? {
                    for (out, v) in slot.values.iter_mut().zip(&row) {
                        out[rows] = *v;
                    }
                    lines.push(line0 + k);
                    rows += 1;
                }
                end
            }
        };
        at += end + 1;
        if at > bytes.len() {
            break;
        }
    }
    tick(text.len() - reported);
    Ok((lines, dropouts))
}

/// The fields of a row as [`read_row`] fills them, or None when the columns read are not
/// distinct fields of the row (then every row takes [`general_row`]).
fn row_plan(layout: &Layout, cols: &[Column<'_>]) -> Option<RowPlan> {
    let mut slot_of = vec![usize::MAX; layout.width];
    for (slot, col) in cols.iter().enumerate() {
        let field = slot_of.get_mut(col.index)?;
        if *field != usize::MAX {
            return None;
        }
        *field = slot;
    }
    Some(RowPlan {
        delim: layout.delim,
        decimal: layout.decimal,
        slot_of,
    })
}

/// Any line `k` of a piece (`\r\n` or `\n` removed) read into `row`, in SI: false for a
/// blank line, an error for a row with the wrong number of fields or a canonical
/// channel's cell that is neither a number nor a dropout. A dropout (an empty cell,
/// `NaN`, `-`, `NA`, `#N/A`, ...) reads as NaN and is noted in `missing`.
fn general_row<'a>(
    raw: &'a str,
    k: usize,
    layout: &Layout,
    cols: &[Column<'_>],
    buf: &mut Vec<&'a str>,
    row: &mut [f64],
    missing: &mut Missing<'_>,
) -> std::result::Result<bool, BadRow> {
    let line = raw.strip_suffix('\r').unwrap_or(raw);
    if line.trim().is_empty() {
        return Ok(false);
    }
    split_into(line, layout.delim, buf);
    let mut n = buf.len();
    while n > layout.width && buf[n - 1].is_empty() {
        n -= 1;
    }
    if n != layout.width {
        return Err(BadRow {
            line: k,
            column: 0,
            message: format!(
                "expected {} fields, as the names row on line {} has, found {n}",
                layout.width, layout.names_line
            ),
        });
    }
    let noted = missing.cells.len();
    for (slot, (col, out)) in cols.iter().zip(row.iter_mut()).enumerate() {
        let cell = buf.get(col.index).copied().unwrap_or("");
        *out = match parse_number(cell, layout.decimal) {
            Some(v) if col.quantity == Quantity::Other => v,
            Some(v) => v * col.factor,
            None if col.quantity == Quantity::Other => f64::NAN,
            None if is_dropout(cell) => {
                missing.cells.push(Dropout {
                    row: missing.row,
                    slot,
                    cell: cell.to_string(),
                });
                f64::NAN
            }
            None => {
                missing.cells.truncate(noted);
                return Err(not_a_number(k, col, cell));
            }
        };
    }
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cols() -> Vec<Column<'static>> {
        vec![
            Column {
                index: 0,
                quantity: Quantity::Time,
                factor: 1.0,
                name: "Time",
            },
            Column {
                index: 1,
                quantity: Quantity::Other,
                factor: 1.0,
                name: "Note",
            },
        ]
    }

    /// Two comma-separated fields, a decimal point, the names on line 1.
    fn layout() -> Layout {
        Layout {
            delim: b',',
            decimal: b'.',
            width: 2,
            names_line: 1,
        }
    }

    /// [`read_rows`] of `pieces` from line `first` in [`layout`] with [`cols`], as file `x`.
    fn read(pieces: &[&str], first: usize) -> Result<Table> {
        read_rows(pieces, first, &layout(), &cols(), Path::new("x"), &|_| {})
    }

    #[test]
    fn reads_rows_and_their_lines() {
        let t = read(&pieces("0,a\r\n\n1,2,\n"), 2).unwrap();
        assert_eq!(t.row_lines.iter().collect::<Vec<_>>(), vec![2, 4]);
        assert_eq!(t.values[0], vec![0.0, 1.0]);
        assert!(t.values[1][0].is_nan());
    }

    /// A text cut into pieces reads exactly as in one pass: values, lines and the first error.
    #[test]
    fn pieces_read_as_one_pass() {
        let mut text = String::new();
        for i in 0..5000 {
            text.push_str(&format!("{i},{}\r\n", i % 7));
            if i % 97 == 0 {
                text.push('\n');
            }
        }
        let one = read(&[&text], 3).unwrap();
        for n in 2..6 {
            let pieces = cut(&text, n);
            assert_eq!(pieces.len(), n);
            assert_eq!(pieces.concat(), text);
            let t = read(&pieces, 3).unwrap();
            assert_eq!(t.row_lines, one.row_lines);
            assert_eq!(t.values, one.values);
        }
        // two bad rows: the first in the file is the one named, whichever piece holds it
        let bad = text
            .replacen("4000,", "4000x,", 1)
            .replacen("100,", "1y0,", 1);
        let want = read(&[&bad], 3).unwrap_err().to_string();
        assert!(want.contains("1y0"), "{want}");
        for n in 2..6 {
            let e = read(&cut(&bad, n), 3).unwrap_err().to_string();
            assert_eq!(e, want);
        }
        let late = text.replacen("4000,", "4000x,", 1);
        let want = read(&[&late], 3).unwrap_err().to_string();
        let got = read(&cut(&late, 4), 3).unwrap_err().to_string();
        assert_eq!(got, want);
    }

    #[test]
    fn errors_name_line_and_column() {
        let e = read(&pieces("0,1\nx,1\n"), 2).unwrap_err().to_string();
        assert!(e.starts_with("x:3:1:"), "{e}");
        let e = read(&pieces("0,1,2\n"), 2).unwrap_err().to_string();
        assert!(e.contains("x:2:0") && e.contains("found 3"), "{e}");
    }
}
