//! The part of a file above the data: the metadata block (up to the first blank line),
//! an optional specimen-name row, the names row and an optional units row, which may
//! also be written inline (`Time (s)`, `Force [N]`, `C_1_Temps[s]`).

use super::dialect::{parse_number, split_into};
use super::names::{strip_trailing_group, trailing_group};
use super::Meta;
use crate::units::{to_si, Dimension};

/// How many lines from the top are searched for the header.
pub(crate) const WINDOW: usize = 5000;

/// One line of the file: its byte offset in the text and its content without the line end.
#[derive(Clone, Copy)]
pub(crate) struct Line<'a> {
    pub offset: usize,
    pub text: &'a str,
}

/// The first lines of a text (at most [`WINDOW`]); line `i` of the file is `lines[i - 1]`.
pub(crate) fn window(text: &str) -> Vec<Line<'_>> {
    let mut out = Vec::new();
    let mut offset = 0;
    for raw in text.split_inclusive('\n') {
        if out.len() >= WINDOW {
            break;
        }
        let t = raw.strip_suffix('\n').unwrap_or(raw);
        let t = t.strip_suffix('\r').unwrap_or(t);
        out.push(Line { offset, text: t });
        offset += raw.len();
    }
    out
}

/// What the header says.
#[derive(Debug)]
pub(crate) struct Header {
    /// the metadata block and any title lines
    pub metadata: Vec<Meta>,
    /// the names row's cells, trailing empty ones removed
    pub names: Vec<String>,
    /// each column's unit, brackets removed ("" when none)
    pub units: Vec<String>,
    /// 1-based line of the names row
    pub names_line: usize,
    /// 1-based line of the units row, or of the names row when units are inline
    pub units_line: usize,
    /// specimen names and the first column of each, from a specimen row above the names
    pub specimens: Vec<(String, usize)>,
    /// 1-based line of the specimen row (0 when none)
    pub specimen_line: usize,
    /// index into the window of the first line below the header
    pub data_index: usize,
}

/// Why no header was found.
pub(crate) enum NoHeader {
    /// the file has nothing but blanks
    Empty,
    /// no row of numbers anywhere: (line of the last non-blank line)
    NoData(usize),
}

fn is_blank(l: &str) -> bool {
    l.trim().is_empty()
}

/// Fields of a line, trailing empty ones removed.
fn cells<'a>(l: &'a str, delim: u8, buf: &mut Vec<&'a str>) -> usize {
    split_into(l, delim, buf);
    while buf.len() > 1 && buf.last().is_some_and(|c| c.is_empty()) {
        buf.pop();
    }
    buf.len()
}

/// Most non-empty fields are numbers (and there are at least two fields).
pub(crate) fn is_data_like(l: &str, delim: u8, decimal: u8) -> bool {
    let mut buf = Vec::new();
    split_into(l, delim, &mut buf);
    if buf.len() < 2 {
        return false;
    }
    let nonempty = buf.iter().filter(|c| !c.is_empty()).count();
    let numeric = buf
        .iter()
        .filter(|c| parse_number(c, decimal).is_some())
        .count();
    numeric >= 1 && numeric * 2 > nonempty
}

/// A spelling that is a unit: bracketed, or one `to_si` knows, or one of the usual extras.
pub(crate) fn looks_like_unit(cell: &str) -> bool {
    let c = cell.trim();
    if c.is_empty() {
        return true;
    }
    if (c.starts_with('(') && c.ends_with(')')) || (c.starts_with('[') && c.ends_with(']')) {
        return true;
    }
    if [
        Dimension::Time,
        Dimension::Length,
        Dimension::Force,
        Dimension::Pressure,
    ]
    .into_iter()
    .any(|d| to_si(d, c).is_some())
    {
        return true;
    }
    let l = c.to_lowercase();
    const EXTRA: &[&str] = &[
        "%", "mm/mm", "deg", "°", "v", "mv", "volts", "g", "-", "1", "n·m", "n.m", "nm", "hz", "°c",
    ];
    EXTRA.contains(&l.as_str())
        || (!l.contains(' ') && l.len() <= 12 && l.contains(['/', '^', '·', '%', '°']))
}

fn is_units_row(l: &str, delim: u8, decimal: u8) -> bool {
    let mut buf = Vec::new();
    split_into(l, delim, &mut buf);
    buf.len() >= 2
        && buf
            .iter()
            .all(|c| parse_number(c, decimal).is_none() && looks_like_unit(c))
}

/// A metadata line: `Group : Name,"value",unit`, `Name;value;unit` or a bare title.
fn meta_of(l: &str, delim: u8) -> Meta {
    let mut buf = Vec::new();
    split_into(l, delim, &mut buf);
    let get = |i: usize| {
        buf.get(i)
            .map(|s| s.replace("\"\"", "\""))
            .unwrap_or_default()
    };
    Meta {
        key: get(0),
        value: get(1),
        unit: get(2),
    }
}

/// Strip `(...)`/`[...]` and quotes around a unit as written.
fn bare_unit(u: &str) -> String {
    u.trim()
        .trim_matches(|c| matches!(c, '(' | ')' | '[' | ']'))
        .trim()
        .to_string()
}

/// Find the header in the first lines of a file.
pub(crate) fn find(lines: &[Line<'_>], delim: u8, decimal: u8) -> Result<Header, NoHeader> {
    let Some(last_nonblank) = lines.iter().rposition(|l| !is_blank(l.text)) else {
        return Err(NoHeader::Empty);
    };
    let mut scan = Scan {
        lines,
        delim,
        decimal,
        start: 0,
        last_nonblank,
    };
    let first_data = (0..lines.len()).find(|&i| scan.data_like(i));
    // The metadata block ends at the first blank line, if that comes before any data.
    scan.start = match lines.iter().position(|l| is_blank(l.text)) {
        Some(b) if first_data.is_none_or(|d| b < d) => b + 1,
        _ => 0,
    };
    let at = match scan.primary() {
        Some(found) => found?,
        None => scan.fallback()?,
    };
    Ok(scan.header(at))
}

/// Where the header's rows are (indices into the window): the specimen row, the names
/// row, the units row and the first line below the header.
struct Rows {
    specimen: Option<usize>,
    names: usize,
    units: Option<usize>,
    data: usize,
}

/// The lines of a file read for its header, in one dialect.
struct Scan<'l, 'a> {
    lines: &'l [Line<'a>],
    delim: u8,
    decimal: u8,
    /// the first line after the metadata block
    start: usize,
    last_nonblank: usize,
}

impl<'a> Scan<'_, 'a> {
    fn data_like(&self, i: usize) -> bool {
        self.lines
            .get(i)
            .is_some_and(|l| is_data_like(l.text, self.delim, self.decimal))
    }

    fn next_nonblank(&self, from: usize) -> Option<usize> {
        (from..self.lines.len()).find(|&i| !is_blank(self.lines[i].text))
    }

    fn is_units(&self, i: usize) -> bool {
        is_units_row(self.lines[i].text, self.delim, self.decimal)
    }

    /// Split line `i` into `buf`, every cell kept: the count.
    fn split(&self, i: usize, buf: &mut Vec<&'a str>) -> usize {
        split_into(self.lines[i].text, self.delim, buf);
        buf.len()
    }

    /// The primary reading: from `start`, titles, [specimen row], names row: the first
    /// row of two or more cells that is not data, with the specimen row when it is a
    /// sparse row above a full one. `(specimen, names)`.
    fn names_row(&self) -> Option<(Option<usize>, usize)> {
        let mut buf = Vec::new();
        let mut i = self.next_nonblank(self.start);
        while let Some(k) = i {
            if self.split(k, &mut buf) >= 2 || self.data_like(k) {
                break;
            }
            i = self.next_nonblank(k + 1);
        }
        let k = i.filter(|&k| !self.data_like(k))?;
        let width = self.split(k, &mut buf);
        let has_gap = buf.iter().any(|c| c.is_empty());
        let nonempty = buf.iter().filter(|c| !c.is_empty()).count();
        let below = k + 1;
        let specimen_row = has_gap
            && nonempty * 2 <= width
            && below < self.lines.len()
            && !self.data_like(below)
            && !self.is_units(below)
            && self.split(below, &mut buf) == width
            && buf.iter().all(|c| !c.is_empty());
        Some(if specimen_row {
            (Some(k), below)
        } else {
            (None, k)
        })
    }

    /// The primary reading holds when the row below the header is a row of numbers or
    /// at least as wide as the names row (a broken first row is then reported, not
    /// skipped).
    fn primary(&self) -> Option<Result<Rows, NoHeader>> {
        let (specimen, n) = self.names_row()?;
        let mut buf = Vec::new();
        let u = n + 1;
        let has_units = u < self.lines.len() && self.is_units(u);
        let d = if has_units { u + 1 } else { u };
        match self.next_nonblank(d) {
            Some(d) if self.data_like(d) || self.split(d, &mut buf) == self.split(n, &mut buf) => {
                Some(Ok(Rows {
                    specimen,
                    names: n,
                    units: has_units.then_some(u),
                    data: d,
                }))
            }
            Some(_) => None,
            None => Some(Err(NoHeader::NoData(self.last_nonblank + 1))),
        }
    }

    /// The fallback: the first row of numbers followed by another; the rows above it are
    /// the header (names, or names and units).
    fn fallback(&self) -> Result<Rows, NoHeader> {
        let lines = self.lines;
        let Some(d) = (self.start..lines.len()).find(|&i| {
            self.data_like(i) && self.next_nonblank(i + 1).is_none_or(|j| self.data_like(j))
        }) else {
            return Err(NoHeader::NoData(self.last_nonblank + 1));
        };
        let row = |a: usize| a >= self.start && !is_blank(lines[a].text);
        let Some(above) = d.checked_sub(1).filter(|&a| row(a)) else {
            return Err(NoHeader::NoData(d + 1));
        };
        let two_up = above.checked_sub(1).filter(|&a| row(a));
        Ok(match two_up {
            Some(n) if self.is_units(above) => Rows {
                specimen: None,
                names: n,
                units: Some(above),
                data: d,
            },
            _ => Rows {
                specimen: None,
                names: above,
                units: None,
                data: d,
            },
        })
    }

    /// The header at `rows`: the metadata above it, the names, each column's unit (the
    /// units row's, else a trailing bracket of the name) and the specimens.
    fn header(&self, rows: Rows) -> Header {
        let lines = self.lines;
        let mut buf: Vec<&'a str> = Vec::new();
        let first_header = rows.specimen.unwrap_or(rows.names);
        let metadata = lines[..first_header]
            .iter()
            .filter(|l| !is_blank(l.text))
            .map(|l| meta_of(l.text, self.delim))
            .collect();
        cells(lines[rows.names].text, self.delim, &mut buf);
        let mut names: Vec<String> = buf.iter().map(|s| s.replace("\"\"", "\"")).collect();
        if names.len() == 1 && names[0].is_empty() {
            names.clear();
        }
        let units = self.units(rows.units, &names);
        let mut specimens = Vec::new();
        if let Some(s) = rows.specimen {
            self.split(s, &mut buf);
            for (col, c) in buf.iter().enumerate() {
                if !c.is_empty() && col < names.len() {
                    specimens.push((c.to_string(), col));
                }
            }
        }
        Header {
            metadata,
            names,
            units,
            names_line: rows.names + 1,
            units_line: rows.units.unwrap_or(rows.names) + 1,
            specimens,
            specimen_line: rows.specimen.map_or(0, |s| s + 1),
            data_index: rows.data,
        }
    }

    /// Each column's unit: the units row's cells when there is one (a name's inline unit
    /// fills an empty cell: the row wins), else the names' trailing brackets.
    fn units(&self, units_at: Option<usize>, names: &[String]) -> Vec<String> {
        let mut units = vec![String::new(); names.len()];
        let Some(u) = units_at else {
            for (unit, name) in units.iter_mut().zip(names) {
                if let Some(g) = trailing_group(name).filter(|g| looks_like_unit(g)) {
                    *unit = g.trim().to_string();
                }
            }
            return units;
        };
        let mut buf = Vec::new();
        self.split(u, &mut buf);
        for (unit, cell) in units.iter_mut().zip(buf.iter()) {
            *unit = bare_unit(cell);
        }
        for (unit, name) in units.iter_mut().zip(names) {
            if unit.is_empty() && strip_trailing_group(name).is_some() {
                if let Some(g) =
                    trailing_group(name).filter(|g| !g.trim().is_empty() && looks_like_unit(g))
                {
                    *unit = g.trim().to_string();
                }
            }
        }
        units
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(text: &str, delim: u8, decimal: u8) -> Header {
        let w = window(text);
        find(&w, delim, decimal).ok().expect("header")
    }

    #[test]
    fn metadata_names_units_data() {
        let h = header(
            "A : b,\"1\",mm\nc,2\n\nTime,Extension,Load,Segment ID\n(sec),(mm),(N),\n0,1,2,3\n",
            b',',
            b'.',
        );
        assert_eq!(h.metadata.len(), 2);
        assert_eq!(
            h.metadata[0],
            Meta {
                key: "A : b".into(),
                value: "1".into(),
                unit: "mm".into()
            }
        );
        assert_eq!(h.names, vec!["Time", "Extension", "Load", "Segment ID"]);
        assert_eq!(h.units, vec!["sec", "mm", "N", ""]);
        assert_eq!((h.names_line, h.units_line, h.data_index), (4, 5, 5));
    }

    #[test]
    fn specimen_row_and_bare_units() {
        let h = header(
            "\"C35\",,\n\"Temps\",\"Force\",\"Stroke\"\n\"sec\",\"N\",\"mm\"\n\"0\",\"1\",\"2\"\n",
            b',',
            b'.',
        );
        assert_eq!(h.specimens, vec![("C35".to_string(), 0)]);
        assert_eq!(h.units, vec!["sec", "N", "mm"]);
        assert_eq!(h.names_line, 2);
    }

    #[test]
    fn inline_units() {
        let h = header(
            "Time (s),Force [kN],Total Cycle Count(Linear Waveform)\n0,1,2\n",
            b',',
            b'.',
        );
        assert_eq!(h.units, vec!["s", "kN", ""]);
        assert_eq!(h.units_line, 1);
    }
}
