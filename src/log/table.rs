//! The data rows, streamed: one reused field buffer, numbers parsed straight from the
//! line's slices into each channel's values, nothing allocated per cell.

use super::dialect::{parse_number, split_into};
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

/// The rows read: one value vector per column, and each row's 1-based line.
#[derive(Debug)]
pub(crate) struct Table {
    pub values: Vec<Vec<f64>>,
    pub row_lines: Vec<usize>,
}

/// Texts shorter than this are read on one thread: below it, starting threads costs more
/// than it saves.
const PARALLEL_MIN_BYTES: usize = 1 << 20;

/// Read every row of `text` (which starts at 1-based line `first_line`). Blank lines are
/// skipped; any other line must be a full row, or reading stops with an error naming it.
/// `parsed` hears every few thousand lines how many bytes of `text` are done, and at the
/// end `text.len()`.
///
/// A long text is cut at line ends into one piece per core; the pieces are read at once
/// and stitched in order, each piece's lines numbered from the line counts of those before
/// it. The error reported is the first in the file, as a single pass would report it.
pub(crate) fn read_rows(
    text: &str,
    first_line: usize,
    layout: &Layout,
    cols: &[Column<'_>],
    path: &Path,
    parsed: &dyn Fn(usize),
) -> Result<Table> {
    read_pieces(
        &cut(text, threads_for(text.len())),
        first_line,
        layout,
        cols,
        path,
        parsed,
    )
}

/// [`read_rows`] over `pieces` of one text, read at once.
fn read_pieces(
    pieces: &[&str],
    first_line: usize,
    layout: &Layout,
    cols: &[Column<'_>],
    path: &Path,
    parsed: &dyn Fn(usize),
) -> Result<Table> {
    let done = AtomicUsize::new(0);
    let results: Vec<std::result::Result<Piece, BadRow>> = std::thread::scope(|scope| {
        let workers: Vec<_> = pieces[1..]
            .iter()
            .map(|&piece| {
                let done = &done;
                scope.spawn(move || {
                    read_piece(piece, layout, cols, &|n| {
                        done.fetch_add(n, Ordering::Relaxed);
                    })
                })
            })
            .collect();
        let first = read_piece(pieces[0], layout, cols, &|n| {
            parsed(done.fetch_add(n, Ordering::Relaxed) + n);
        });
        std::iter::once(first)
            .chain(
                workers
                    .into_iter()
                    .map(|w| w.join().expect("a reader thread panicked")),
            )
            .collect()
    });
    parsed(pieces.iter().map(|p| p.len()).sum());
    stitch(results, first_line, cols.len(), path)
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

/// One piece read: its values, the 0-based line (within the piece) of each row, and how
/// many lines the piece holds.
struct Piece {
    values: Vec<Vec<f64>>,
    rows: Vec<usize>,
    lines: usize,
}

/// A row that cannot be read: its 0-based line within the piece, column and message.
struct BadRow {
    line: usize,
    column: usize,
    message: String,
}

/// The pieces joined in order, line numbers made whole; the first bad row is the error.
fn stitch(
    results: Vec<std::result::Result<Piece, BadRow>>,
    first_line: usize,
    n_cols: usize,
    path: &Path,
) -> Result<Table> {
    let total: usize = results.iter().flatten().map(|p| p.rows.len()).sum();
    let mut values: Vec<Vec<f64>> = (0..n_cols).map(|_| Vec::with_capacity(total)).collect();
    let mut row_lines = Vec::with_capacity(total);
    let mut line0 = first_line;
    for result in results {
        let piece = result.map_err(|bad| Error::Parse {
            path: path.to_path_buf(),
            line: line0 + bad.line,
            column: bad.column,
            message: bad.message,
        })?;
        for (all, part) in values.iter_mut().zip(&piece.values) {
            all.extend_from_slice(part);
        }
        row_lines.extend(piece.rows.iter().map(|r| line0 + r));
        line0 += piece.lines;
    }
    Ok(Table { values, row_lines })
}

/// Read the rows of one piece; `tick` hears every few thousand lines how many more bytes
/// are done.
fn read_piece(
    text: &str,
    layout: &Layout,
    cols: &[Column<'_>],
    tick: &dyn Fn(usize),
) -> std::result::Result<Piece, BadRow> {
    let guess = text.find('\n').map_or(1, |n| text.len() / (n + 1) + 1);
    let mut values: Vec<Vec<f64>> = cols.iter().map(|_| Vec::with_capacity(guess)).collect();
    let mut rows = Vec::with_capacity(guess);
    let mut buf: Vec<&str> = Vec::with_capacity(layout.width + 2);
    let mut reported = 0;
    let mut lines = 0;
    // a piece ends just after a `\n`; the empty string after it is no line of its own
    let body = text.strip_suffix('\n').unwrap_or(text);
    for (k, raw) in body.split('\n').enumerate() {
        lines = k + 1;
        if k % 4096 == 0 {
            let at = raw.as_ptr() as usize - text.as_ptr() as usize;
            tick(at - reported);
            reported = at;
        }
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        if line.trim().is_empty() {
            continue;
        }
        split_into(line, layout.delim, &mut buf);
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
        for (col, out) in cols.iter().zip(values.iter_mut()) {
            let cell = buf.get(col.index).copied().unwrap_or("");
            match parse_number(cell, layout.decimal) {
                Some(v) if col.quantity == Quantity::Other => out.push(v),
                Some(v) => out.push(v * col.factor),
                None if col.quantity == Quantity::Other => out.push(f64::NAN),
                None => {
                    let found = if cell.is_empty() {
                        "an empty cell".to_string()
                    } else {
                        format!("\"{cell}\"")
                    };
                    return Err(BadRow {
                        line: k,
                        column: col.index + 1,
                        message: format!(
                            "expected a number for the {} channel \"{}\", found {found}",
                            col.quantity.name(),
                            col.name
                        ),
                    });
                }
            }
        }
        rows.push(k);
    }
    tick(text.len() - reported);
    Ok(Piece {
        values,
        rows,
        lines,
    })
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

    #[test]
    fn reads_rows_and_their_lines() {
        let l = Layout {
            delim: b',',
            decimal: b'.',
            width: 2,
            names_line: 1,
        };
        let t = read_rows("0,a\r\n\n1,2,\n", 2, &l, &cols(), Path::new("x"), &|_| {}).unwrap();
        assert_eq!(t.row_lines, vec![2, 4]);
        assert_eq!(t.values[0], vec![0.0, 1.0]);
        assert!(t.values[1][0].is_nan());
    }

    /// A text cut into pieces reads exactly as in one pass: values, lines and the first error.
    #[test]
    fn pieces_read_as_one_pass() {
        let l = Layout {
            delim: b',',
            decimal: b'.',
            width: 2,
            names_line: 1,
        };
        let mut text = String::new();
        for i in 0..5000 {
            text.push_str(&format!("{i},{}\r\n", i % 7));
            if i % 97 == 0 {
                text.push('\n');
            }
        }
        let one = read_pieces(&[&text], 3, &l, &cols(), Path::new("x"), &|_| {}).unwrap();
        for n in 2..6 {
            let pieces = cut(&text, n);
            assert_eq!(pieces.len(), n);
            assert_eq!(pieces.concat(), text);
            let t = read_pieces(&pieces, 3, &l, &cols(), Path::new("x"), &|_| {}).unwrap();
            assert_eq!(t.row_lines, one.row_lines);
            assert_eq!(t.values, one.values);
        }
        // two bad rows: the first in the file is the one named, whichever piece holds it
        let bad = text
            .replacen("4000,", "4000x,", 1)
            .replacen("100,", "1y0,", 1);
        let want = read_pieces(&[&bad], 3, &l, &cols(), Path::new("x"), &|_| {})
            .unwrap_err()
            .to_string();
        assert!(want.contains("1y0"), "{want}");
        for n in 2..6 {
            let e = read_pieces(&cut(&bad, n), 3, &l, &cols(), Path::new("x"), &|_| {})
                .unwrap_err()
                .to_string();
            assert_eq!(e, want);
        }
        let late = text.replacen("4000,", "4000x,", 1);
        let want = read_pieces(&[&late], 3, &l, &cols(), Path::new("x"), &|_| {})
            .unwrap_err()
            .to_string();
        let got = read_pieces(&cut(&late, 4), 3, &l, &cols(), Path::new("x"), &|_| {})
            .unwrap_err()
            .to_string();
        assert_eq!(got, want);
    }

    #[test]
    fn errors_name_line_and_column() {
        let l = Layout {
            delim: b',',
            decimal: b'.',
            width: 2,
            names_line: 1,
        };
        let e = read_rows("0,1\nx,1\n", 2, &l, &cols(), Path::new("x"), &|_| {})
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("x:3:1:"), "{e}");
        let e = read_rows("0,1,2\n", 2, &l, &cols(), Path::new("x"), &|_| {})
            .unwrap_err()
            .to_string();
        assert!(e.contains("x:2:0") && e.contains("found 3"), "{e}");
    }
}
