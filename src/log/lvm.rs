//! LabVIEW measurement files (`.lvm`): a file header and one or more channel headers,
//! each closed by `***End_of_Header***`, then a names row and tab-separated data.
//! The channels keep LabVIEW's names; `rig.toml` `[columns]` says which is which.

use super::dialect::{parse_number, split_into};
use super::header::{Header, Line};
use super::Meta;

/// Whether these first lines are a LabVIEW measurement file.
pub(crate) fn is_lvm(lines: &[Line<'_>]) -> bool {
    lines
        .first()
        .is_some_and(|l| l.text.trim_start().starts_with("LabVIEW Measurement"))
}

/// The dialect and header of an LVM file, or None when it has no names row after its headers.
pub(crate) fn header(lines: &[Line<'_>]) -> Option<(u8, u8, Header)> {
    let end = lines
        .iter()
        .rposition(|l| l.text.trim_start().starts_with("***End_of_Header***"))?;
    let mut buf = Vec::new();
    let mut metadata = Vec::new();
    let (mut delim, mut decimal) = (b'\t', b'.');
    let mut unit_cells: Vec<String> = Vec::new();
    for l in &lines[..end] {
        split_into(l.text, b'\t', &mut buf);
        let key = buf.first().copied().unwrap_or("");
        if key.is_empty() || key.starts_with("***") {
            continue;
        }
        let value = buf.get(1).copied().unwrap_or("");
        match key {
            "Separator" if value.eq_ignore_ascii_case("comma") => delim = b',',
            "Decimal_Separator" if value == "," => decimal = b',',
            "Y_Unit_Label" => unit_cells = buf.iter().map(|s| s.to_string()).collect(),
            _ => {}
        }
        let rest: Vec<&str> = buf[1..].iter().copied().filter(|s| !s.is_empty()).collect();
        metadata.push(Meta {
            key: key.to_string(),
            value: rest.join(" "),
            unit: String::new(),
        });
    }
    let names_at = (end + 1..lines.len()).find(|&i| !lines[i].text.trim().is_empty())?;
    split_into(lines[names_at].text, delim, &mut buf);
    let mut names: Vec<String> = buf.iter().map(|s| s.to_string()).collect();
    if names.last().is_some_and(|n| n == "Comment") {
        names.pop();
    }
    while names.len() > 1 && names.last().is_some_and(|n| n.is_empty()) {
        names.pop();
    }
    let units = (0..names.len())
        .map(|j| {
            if j == 0 {
                String::new()
            } else {
                unit_cells.get(j).cloned().unwrap_or_default()
            }
        })
        .collect();
    let header = Header {
        metadata,
        names,
        units,
        names_line: names_at + 1,
        units_line: names_at + 1,
        specimens: Vec::new(),
        specimen_line: 0,
        data_index: names_at + 1,
    };
    Some((delim, decimal, header))
}

/// The time axis of an LVM file that writes no X values (`X_Columns No`): `X0 + i Delta_X`,
/// from the last channel header, as (X0, Delta_X) in seconds.
pub(crate) fn time_axis(head: &Header, decimal: u8) -> Option<(f64, f64)> {
    let last = |key: &str| {
        head.metadata
            .iter()
            .rev()
            .find(|m| m.key == key)
            .map(|m| m.value.as_str())
    };
    if last("X_Columns")? != "No" || head.names.first().map(String::as_str) != Some("X_Value") {
        return None;
    }
    let first_number = |key: &str| {
        last(key)?
            .split_whitespace()
            .next()
            .and_then(|v| parse_number(v, decimal))
    };
    let (x0, dx) = (first_number("X0")?, first_number("Delta_X")?);
    (dx > 0.0).then_some((x0, dx))
}

/// Whether the first column is LabVIEW's X axis and that axis is time (seconds).
pub(crate) fn x_is_time(head: &Header) -> bool {
    let dim = head
        .metadata
        .iter()
        .rev()
        .find(|m| m.key == "X_Dimension")
        .map(|m| m.value.as_str());
    head.names.first().map(String::as_str) == Some("X_Value")
        && dim.and_then(|d| d.split_whitespace().next()) == Some("Time")
}
