//! The log writer: channels in SI -> the bytes of a tensile-tester export (FORMATS.md).
//!
//! Bluehill layout by default: a metadata block, a blank line, a names row, a units row,
//! data rows. [`WriterStyle`] varies what real exports vary: delimiter, decimal comma,
//! quoting, inline units, encoding, units, compression-positive naming, line endings.

use crate::log::Quantity;
use crate::units::{to_si, Dimension};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// Field delimiter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Delimiter {
    /// `,`
    Comma,
    /// `;`
    Semicolon,
    /// tab
    Tab,
}

impl Delimiter {
    /// The character.
    pub fn char(self) -> char {
        match self {
            Delimiter::Comma => ',',
            Delimiter::Semicolon => ';',
            Delimiter::Tab => '\t',
        }
    }
}

/// Text encoding of the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TextEncoding {
    /// UTF-8 without BOM
    Utf8,
    /// UTF-8 with a byte-order mark
    Utf8Bom,
    /// Windows-1252 (western European Windows exports)
    Windows1252,
}

/// How a log is written. `Default` is the Bluehill layout: `,`, `.`, bare values,
/// a units row, UTF-8, s / mm / N / kPa, tension-positive `Load` and `Extension`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WriterStyle {
    /// field delimiter
    pub delimiter: Delimiter,
    /// decimal comma (`1,25`); with `,` as delimiter every cell is then quoted
    pub decimal_comma: bool,
    /// quote every cell
    pub quoted: bool,
    /// units inline in the names (`Time (s)`) instead of a units row
    pub inline_units: bool,
    /// text encoding
    pub encoding: TextEncoding,
    /// time unit: `s` or `ms`
    pub time_unit: String,
    /// length unit: `mm`, `m` or `in`
    pub length_unit: String,
    /// force unit: `N`, `kN` or `lbf`
    pub force_unit: String,
    /// pressure unit: `kPa`, `Pa`, `MPa`, `bar` or `psi`
    pub pressure_unit: String,
    /// compression-positive `Compressive load` / `Compressive extension`
    pub compressive: bool,
    /// write the metadata block
    pub metadata: bool,
    /// CRLF line endings (as Windows software writes them)
    pub crlf: bool,
}

impl Default for WriterStyle {
    fn default() -> Self {
        WriterStyle {
            delimiter: Delimiter::Comma,
            decimal_comma: false,
            quoted: false,
            inline_units: false,
            encoding: TextEncoding::Utf8,
            time_unit: "s".into(),
            length_unit: "mm".into(),
            force_unit: "N".into(),
            pressure_unit: "kPa".into(),
            compressive: false,
            metadata: true,
            crlf: false,
        }
    }
}

/// Units the writer accepts, per dimension.
pub const UNITS: [(Dimension, &[&str]); 4] = [
    (Dimension::Time, &["s", "ms"]),
    (Dimension::Length, &["mm", "m", "in"]),
    (Dimension::Force, &["N", "kN", "lbf"]),
    (Dimension::Pressure, &["kPa", "Pa", "MPa", "bar", "psi"]),
];

impl WriterStyle {
    /// Check that every unit is one the writer knows.
    pub fn check(&self) -> crate::Result<()> {
        for (dim, unit) in [
            (Dimension::Time, &self.time_unit),
            (Dimension::Length, &self.length_unit),
            (Dimension::Force, &self.force_unit),
            (Dimension::Pressure, &self.pressure_unit),
        ] {
            let ok = UNITS
                .iter()
                .find(|u| u.0 == dim)
                .is_some_and(|u| u.1.contains(&unit.as_str()));
            if !ok || to_si(dim, unit).is_none() {
                let list = UNITS
                    .iter()
                    .find(|u| u.0 == dim)
                    .map(|u| u.1.join(", "))
                    .unwrap_or_default();
                return Err(crate::Error::Data(format!(
                    "writer: unit `{unit}` not supported for {dim:?}; use one of {list}"
                )));
            }
        }
        Ok(())
    }

    /// The unit symbol and its SI factor for a quantity ("" and 1 for unitless).
    pub fn unit(&self, q: Quantity) -> (&str, f64) {
        let (dim, u) = match q {
            Quantity::Time => (Dimension::Time, self.time_unit.as_str()),
            Quantity::Displacement => (Dimension::Length, self.length_unit.as_str()),
            Quantity::Force => (Dimension::Force, self.force_unit.as_str()),
            Quantity::Pressure => (Dimension::Pressure, self.pressure_unit.as_str()),
            Quantity::Valve | Quantity::Other => return ("", 1.0),
        };
        (u, to_si(dim, u).unwrap_or(1.0))
    }

    /// The column name for a quantity in this style.
    pub fn name(&self, q: Quantity) -> &'static str {
        match (q, self.compressive) {
            (Quantity::Time, _) => "Time",
            (Quantity::Displacement, false) => "Extension",
            (Quantity::Displacement, true) => "Compressive extension",
            (Quantity::Force, false) => "Load",
            (Quantity::Force, true) => "Compressive load",
            (Quantity::Pressure, _) => "Tank pressure",
            (Quantity::Valve, _) => "Valve",
            (Quantity::Other, _) => "Other",
        }
    }

    /// The number of decimals written for a channel of `quantity` whose resolution in SI
    /// must be `quantum` or finer.
    pub fn decimals(&self, q: Quantity, quantum: f64) -> usize {
        let (_, factor) = self.unit(q);
        let x = -(quantum / factor).log10() - 1e-9;
        x.ceil().clamp(0.0, 15.0) as usize
    }
}

/// One channel to write: SI values with the tension-positive sign of Bluehill's `Load` and
/// `Extension` (the writer flips them for compressive naming), and the resolution wanted.
#[derive(Debug, Clone, Copy)]
pub struct Column<'a> {
    /// what it measures (names the column)
    pub quantity: Quantity,
    /// values, SI, tension-positive
    pub values: &'a [f64],
    /// the written resolution, SI (rounding error at most half of it)
    pub quantum: f64,
}

impl<'a> Column<'a> {
    /// The channel `quantity` with these SI values, written to `quantum`.
    pub fn new(quantity: Quantity, values: &'a [f64], quantum: f64) -> Column<'a> {
        Column {
            quantity,
            values,
            quantum,
        }
    }
}

/// Write a table: `meta` is the metadata block (`Group : Name`, value), then names, units and
/// rows. Columns shorter than the first are padded with empty cells.
pub fn write_table(style: &WriterStyle, meta: &[(String, String)], columns: &[Column]) -> Vec<u8> {
    let delim = style.delimiter.char();
    let quote_all = style.quoted || (style.decimal_comma && delim == ',');
    let eol = if style.crlf { "\r\n" } else { "\n" };
    let cell = |s: &str, out: &mut String| {
        if quote_all {
            out.push('"');
            out.push_str(&s.replace('"', "\"\""));
            out.push('"');
        } else {
            out.push_str(s);
        }
    };
    let rows = columns.first().map_or(0, |c| c.values.len());
    let mut out = String::with_capacity(64 + rows * columns.len() * 12);
    if style.metadata && !meta.is_empty() {
        for (k, v) in meta {
            out.push_str(k);
            out.push(delim);
            out.push('"');
            out.push_str(&v.replace('"', "\"\""));
            out.push('"');
            out.push_str(eol);
        }
        out.push_str(eol);
    }
    for (i, c) in columns.iter().enumerate() {
        if i > 0 {
            out.push(delim);
        }
        let (unit, _) = style.unit(c.quantity);
        let name = style.name(c.quantity);
        if style.inline_units && !unit.is_empty() {
            cell(&format!("{name} ({unit})"), &mut out);
        } else {
            cell(name, &mut out);
        }
    }
    out.push_str(eol);
    if !style.inline_units {
        for (i, c) in columns.iter().enumerate() {
            if i > 0 {
                out.push(delim);
            }
            cell(&format!("({})", style.unit(c.quantity).0), &mut out);
        }
        out.push_str(eol);
    }
    let plan: Vec<(f64, usize)> = columns
        .iter()
        .map(|c| {
            let (_, factor) = style.unit(c.quantity);
            let flip =
                style.compressive && matches!(c.quantity, Quantity::Force | Quantity::Displacement);
            let scale = if flip { -1.0 / factor } else { 1.0 / factor };
            (scale, style.decimals(c.quantity, c.quantum))
        })
        .collect();
    let mut num = String::with_capacity(32);
    for r in 0..rows {
        for (i, (c, (scale, dec))) in columns.iter().zip(&plan).enumerate() {
            if i > 0 {
                out.push(delim);
            }
            let Some(v) = c.values.get(r) else { continue };
            num.clear();
            let _ = write!(num, "{:.*}", dec, v * scale);
            if num.starts_with('-') && num[1..].bytes().all(|b| b == b'0' || b == b'.') {
                num.remove(0);
            }
            if style.decimal_comma {
                num = num.replace('.', ",");
            }
            cell(&num, &mut out);
        }
        out.push_str(eol);
    }
    match style.encoding {
        TextEncoding::Utf8 => out.into_bytes(),
        TextEncoding::Utf8Bom => {
            let mut b = vec![0xEF, 0xBB, 0xBF];
            b.extend_from_slice(out.as_bytes());
            b
        }
        TextEncoding::Windows1252 => encoding_rs::WINDOWS_1252.encode(&out).0.into_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bluehill_layout_by_default() {
        let t = [0.0, 0.02];
        let f = [-1.23456, 0.0];
        let cols = [
            Column {
                quantity: Quantity::Time,
                values: &t,
                quantum: 0.01,
            },
            Column {
                quantity: Quantity::Force,
                values: &f,
                quantum: 1e-3,
            },
        ];
        let meta = [("General : Start Date".to_string(), "x".to_string())];
        let s = String::from_utf8(write_table(&WriterStyle::default(), &meta, &cols)).unwrap();
        assert_eq!(
            s,
            "General : Start Date,\"x\"\n\nTime,Load\n(s),(N)\n0.00,-1.235\n0.02,0.000\n"
        );
    }

    #[test]
    fn compressive_decimal_comma_inline_units() {
        let t = [1.5];
        let f = [-2.5];
        let cols = [
            Column {
                quantity: Quantity::Time,
                values: &t,
                quantum: 1e-3,
            },
            Column {
                quantity: Quantity::Force,
                values: &f,
                quantum: 1e-2,
            },
        ];
        let style = WriterStyle {
            delimiter: Delimiter::Semicolon,
            decimal_comma: true,
            inline_units: true,
            compressive: true,
            time_unit: "ms".into(),
            force_unit: "kN".into(),
            metadata: false,
            ..WriterStyle::default()
        };
        let s = String::from_utf8(write_table(&style, &[], &cols)).unwrap();
        assert_eq!(s, "Time (ms);Compressive load (kN)\n1500;0,00250\n");
    }
}
