//! The data rows, streamed: one reused field buffer, numbers parsed straight from the
//! line's slices into each channel's values, nothing allocated per cell.

use super::dialect::{parse_number, split_into};
use super::Quantity;
use crate::{Error, Result};
use std::path::Path;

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

/// Read every row of `text` (which starts at 1-based line `first_line`). Blank lines are
/// skipped; any other line must be a full row, or reading stops with an error naming it.
/// `parsed` hears every few thousand lines how many bytes of `text` are done, and at the
/// end `text.len()`.
pub(crate) fn read_rows(
    text: &str,
    first_line: usize,
    layout: &Layout,
    cols: &[Column<'_>],
    path: &Path,
    parsed: &dyn Fn(usize),
) -> Result<Table> {
    let guess = text.find('\n').map_or(1, |n| text.len() / (n + 1) + 1);
    let mut values: Vec<Vec<f64>> = cols.iter().map(|_| Vec::with_capacity(guess)).collect();
    let mut row_lines = Vec::with_capacity(guess);
    let mut buf: Vec<&str> = Vec::with_capacity(layout.width + 2);
    let err = |line: usize, column: usize, message: String| Error::Parse {
        path: path.to_path_buf(),
        line,
        column,
        message,
    };
    for (k, raw) in text.split('\n').enumerate() {
        let line_no = first_line + k;
        if k % 4096 == 0 {
            parsed(raw.as_ptr() as usize - text.as_ptr() as usize);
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
            return Err(err(
                line_no,
                0,
                format!(
                    "expected {} fields, as the names row on line {} has, found {n}",
                    layout.width, layout.names_line
                ),
            ));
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
                    return Err(err(
                        line_no,
                        col.index + 1,
                        format!(
                            "expected a number for the {} channel \"{}\", found {found}",
                            col.quantity.name(),
                            col.name
                        ),
                    ));
                }
            }
        }
        row_lines.push(line_no);
    }
    parsed(text.len());
    Ok(Table { values, row_lines })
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
