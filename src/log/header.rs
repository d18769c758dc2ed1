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
pub(crate) fn find<'a>(lines: &[Line<'a>], delim: u8, decimal: u8) -> Result<Header, NoHeader> {
    let Some(last_nonblank) = lines.iter().rposition(|l| !is_blank(l.text)) else {
        return Err(NoHeader::Empty);
    };
    let data_like = |i: usize| {
        lines
            .get(i)
            .is_some_and(|l| is_data_like(l.text, delim, decimal))
    };
    let first_data = (0..lines.len()).find(|&i| data_like(i));
    // The metadata block ends at the first blank line, if that comes before any data.
    let start = match lines.iter().position(|l| is_blank(l.text)) {
        Some(b) if first_data.is_none_or(|d| b < d) => b + 1,
        _ => 0,
    };
    let next_nonblank = |from: usize| (from..lines.len()).find(|&i| !is_blank(lines[i].text));
    let mut buf: Vec<&'a str> = Vec::new();
    let count = |i: usize, buf: &mut Vec<&'a str>| cells(lines[i].text, delim, buf);

    // Primary: from `start`, titles, [specimen row], names row, [units row], data.
    let mut names_at = None;
    let mut i = next_nonblank(start);
    while let Some(k) = i {
        split_into(lines[k].text, delim, &mut buf);
        if buf.len() >= 2 || data_like(k) {
            break;
        }
        i = next_nonblank(k + 1);
    }
    if let Some(k) = i {
        if !data_like(k) {
            split_into(lines[k].text, delim, &mut buf);
            let width = buf.len();
            let has_gap = buf.iter().any(|c| c.is_empty());
            let nonempty = buf.iter().filter(|c| !c.is_empty()).count();
            let below = k + 1;
            let specimen_row = has_gap
                && nonempty * 2 <= width
                && below < lines.len()
                && !data_like(below)
                && !is_units_row(lines[below].text, delim, decimal)
                && {
                    split_into(lines[below].text, delim, &mut buf);
                    buf.len() == width && buf.iter().all(|c| !c.is_empty())
                };
            names_at = Some(if specimen_row {
                (Some(k), below)
            } else {
                (None, k)
            });
        }
    }
    let raw_count = |i: usize, buf: &mut Vec<&'a str>| {
        split_into(lines[i].text, delim, buf);
        buf.len()
    };
    // The primary reading holds when the row below the header is a row of numbers or at
    // least as wide as the names row (a broken first row is then reported, not skipped).
    let primary = names_at.and_then(|(sp, n)| {
        let u = n + 1;
        let has_units = u < lines.len() && is_units_row(lines[u].text, delim, decimal);
        let d = if has_units { u + 1 } else { u };
        match next_nonblank(d) {
            Some(d) if data_like(d) || raw_count(d, &mut buf) == raw_count(n, &mut buf) => {
                Some(Ok((sp, n, has_units.then_some(u), d)))
            }
            Some(_) => None,
            None => Some(Err(NoHeader::NoData(last_nonblank + 1))),
        }
    });
    let (specimen_at, names, units_at, data_index) = match primary {
        Some(found) => found?,
        None => {
            // Fallback: the first row of numbers followed by another; the rows above it are the header.
            let Some(d) = (start..lines.len())
                .find(|&i| data_like(i) && next_nonblank(i + 1).is_none_or(data_like))
            else {
                return Err(NoHeader::NoData(last_nonblank + 1));
            };
            let Some(above) = d
                .checked_sub(1)
                .filter(|&a| a >= start && !is_blank(lines[a].text))
            else {
                return Err(NoHeader::NoData(d + 1));
            };
            let two_up = above
                .checked_sub(1)
                .filter(|&a| a >= start && !is_blank(lines[a].text));
            match two_up {
                Some(n) if is_units_row(lines[above].text, delim, decimal) => {
                    (None, n, Some(above), d)
                }
                _ => (None, above, None, d),
            }
        }
    };

    let mut metadata = Vec::new();
    let first_header = specimen_at.unwrap_or(names);
    for l in &lines[..first_header] {
        if !is_blank(l.text) {
            metadata.push(meta_of(l.text, delim));
        }
    }
    count(names, &mut buf);
    let mut names_v: Vec<String> = buf.iter().map(|s| s.replace("\"\"", "\"")).collect();
    if names_v.len() == 1 && names_v[0].is_empty() {
        names_v.clear();
    }
    let mut units = vec![String::new(); names_v.len()];
    match units_at {
        Some(u) => {
            split_into(lines[u].text, delim, &mut buf);
            for (unit, cell) in units.iter_mut().zip(buf.iter()) {
                *unit = bare_unit(cell);
            }
        }
        None => {
            for (unit, name) in units.iter_mut().zip(names_v.iter()) {
                if let Some(g) = trailing_group(name).filter(|g| looks_like_unit(g)) {
                    *unit = g.trim().to_string();
                }
            }
        }
    }
    // Units written both ways: the row wins, the inline one fills its empty cells.
    if units_at.is_some() {
        for (unit, name) in units.iter_mut().zip(names_v.iter()) {
            if unit.is_empty() && strip_trailing_group(name).is_some() {
                if let Some(g) =
                    trailing_group(name).filter(|g| !g.trim().is_empty() && looks_like_unit(g))
                {
                    *unit = g.trim().to_string();
                }
            }
        }
    }
    let mut specimens = Vec::new();
    if let Some(s) = specimen_at {
        split_into(lines[s].text, delim, &mut buf);
        for (col, c) in buf.iter().enumerate() {
            if !c.is_empty() && col < names_v.len() {
                specimens.push((c.to_string(), col));
            }
        }
    }
    Ok(Header {
        metadata,
        names: names_v,
        units,
        names_line: names + 1,
        units_line: units_at.unwrap_or(names) + 1,
        specimens,
        specimen_line: specimen_at.map_or(0, |s| s + 1),
        data_index,
    })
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
