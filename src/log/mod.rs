//! Reading tensile-tester and DAQ exports (`FORMATS.md`): sniffing the dialect and
//! encoding, the metadata block, channel names and units, and the flags for what looks wrong.
//!
//! [`read_log`] turns a file into a [`Log`]: every channel's values in SI units
//! (s, m, N, Pa; unitless channels as written), each with its canonical [`Quantity`],
//! its original name and unit, and its sign convention, plus [`Flag`]s for time gaps,
//! time going backwards, x10 decimal jumps, coarse quantisation and missing samples (a
//! DAQ's dropout cells: empty, `NaN`, `-`, `NA`, `#N/A`, read as NaN).
//!
//! What it reads: delimiter `,` `;` or tab (sniffed from the data rows); decimal point, or
//! decimal comma with `;`/tab, or with `,` when every cell is quoted; bare or quoted cells,
//! exponents, trailing delimiters, CRLF; UTF-8 (BOM or not), UTF-16 with a BOM, Windows
//! 1250/1251/1252; a metadata block up to the first blank line; an optional specimen-name
//! row; a names row with units in a row below (`(s)`, `[mm]`, bare `sec`, empty cells) or
//! inline (`Time (s)`, `Force [kN]`, `C_1_Temps[s]`); side-by-side multi-specimen exports
//! through [`ReadOptions::specimen`]; LabVIEW `.lvm` files. A results table (one row per
//! specimen) is refused. Errors name file, line and column.

use std::collections::BTreeMap;
use std::path::PathBuf;

/// The canonical quantity a channel measures.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Quantity {
    /// time, s
    Time,
    /// crosshead displacement / extension, m
    Displacement,
    /// load cell force, N
    Force,
    /// tank pressure, Pa (gauge or absolute as `rig.toml` says)
    Pressure,
    /// solenoid valve command, 0 or 1
    Valve,
    /// anything else (strain, stress, cycle counts, ...), kept as written
    Other,
}

impl Quantity {
    /// The physical dimension of the quantity (valve commands and other columns have none).
    pub fn dimension(self) -> crate::units::Dimension {
        use crate::units::Dimension;
        match self {
            Quantity::Time => Dimension::Time,
            Quantity::Displacement => Dimension::Length,
            Quantity::Force => Dimension::Force,
            Quantity::Pressure => Dimension::Pressure,
            Quantity::Valve | Quantity::Other => Dimension::None,
        }
    }

    /// The lowercase name used in `--json` output and `[columns]` keys.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Time => "time",
            Quantity::Displacement => "displacement",
            Quantity::Force => "force",
            Quantity::Pressure => "pressure",
            Quantity::Valve => "valve",
            Quantity::Other => "other",
        }
    }
}

/// The sign convention of a force or displacement channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Sign {
    /// tension positive, compression negative (Bluehill's `Load`, `Extension`)
    TensionPositive,
    /// compression positive (`Compressive load`, `Compressive extension`)
    CompressionPositive,
}

/// One column of a log.
#[derive(Debug, Clone)]
pub struct Channel {
    /// canonical quantity
    pub quantity: Quantity,
    /// the name as the file writes it
    pub name: String,
    /// the unit as the file writes it ("" when none)
    pub unit: String,
    /// sign convention (meaningful for force and displacement)
    pub sign: Sign,
    /// 0-based column index in the file
    pub column: usize,
    /// values in SI (s, m, N, Pa), with the file's own sign; `Other` channels as written
    /// (NaN where a cell was not a number); NaN for a dropout cell of any channel (a
    /// [`FlagKind::Missing`] flag names it)
    pub values: Vec<f64>,
}

/// One `key, value, unit` line of the metadata block.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Meta {
    /// the key, with any `Group : ` prefix kept
    pub key: String,
    /// the value, unquoted
    pub value: String,
    /// the unit, "" when none
    pub unit: String,
}

/// What kind of thing looks wrong in a log.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum FlagKind {
    /// a value jumps by about x10 and back, as a misplaced decimal mark does
    DecimalJump,
    /// a gap in time much longer than the usual sample interval
    TimeGap,
    /// time decreases from one row to the next
    TimeBackwards,
    /// a channel has few distinct levels for its span (rounded export)
    CoarseQuantisation,
    /// the same time stamp on consecutive rows
    TimeRepeat,
    /// cells a DAQ left without a sample (an empty cell, `NaN`, `-`, `NA`, `#N/A`)
    Missing,
}

/// A warning about a log; reading went on.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Flag {
    /// what looks wrong
    pub kind: FlagKind,
    /// the channel's name as the file writes it, when one channel is meant
    pub channel: Option<String>,
    /// 1-based line number in the file where it starts
    pub line: usize,
    /// 1-based line number of the last line it covers (`line` for one row)
    pub last_line: usize,
    /// the data rows it covers, 0-based, first and last inclusive
    #[serde(skip)]
    pub rows: (usize, usize),
    /// a sentence for people
    pub message: String,
    /// a `missing` flag's first cell as written ("" for an empty cell), for the error
    /// that refuses the row when it is kept
    #[serde(skip)]
    pub cell: Option<String>,
}

impl FlagKind {
    /// Every kind, in declaration order.
    pub const ALL: [FlagKind; 6] = [
        FlagKind::DecimalJump,
        FlagKind::TimeGap,
        FlagKind::TimeBackwards,
        FlagKind::CoarseQuantisation,
        FlagKind::TimeRepeat,
        FlagKind::Missing,
    ];

    /// The stable name (`decimal-jump`, ...), as `inspect --json` writes it.
    pub fn name(self) -> &'static str {
        match self {
            FlagKind::DecimalJump => "decimal-jump",
            FlagKind::TimeGap => "time-gap",
            FlagKind::TimeBackwards => "time-backwards",
            FlagKind::CoarseQuantisation => "coarse-quantisation",
            FlagKind::TimeRepeat => "time-repeat",
            FlagKind::Missing => "missing",
        }
    }

    /// Look a kind up by its stable name.
    pub fn from_name(name: &str) -> Option<FlagKind> {
        FlagKind::ALL.into_iter().find(|k| k.name() == name.trim())
    }

    /// Whether the flag marks rows whose values are wrong (so a fit should leave them
    /// out), rather than a property of the whole channel or of the rows between.
    pub fn marks_rows(self) -> bool {
        match self {
            FlagKind::DecimalJump
            | FlagKind::TimeBackwards
            | FlagKind::TimeRepeat
            | FlagKind::Missing => true,
            FlagKind::TimeGap | FlagKind::CoarseQuantisation => false,
        }
    }
}

impl std::fmt::Display for FlagKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The file's dialect as sniffed.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Format {
    /// field delimiter: ',', ';' or '\t'
    pub delimiter: char,
    /// decimal mark: '.' or ','
    pub decimal: char,
    /// "UTF-8", "UTF-8 (BOM)", "UTF-16LE", "UTF-16BE", "windows-1250", "windows-1251", "windows-1252"
    pub encoding: String,
}

/// A parsed log.
#[derive(Debug, Clone)]
pub struct Log {
    /// where it came from
    pub path: PathBuf,
    /// delimiter, decimal mark, encoding
    pub format: Format,
    /// the metadata block (provenance), in file order
    pub metadata: Vec<Meta>,
    /// the channels in column order
    pub channels: Vec<Channel>,
    /// number of data rows
    pub rows: usize,
    /// 1-based line number of the first data row (row i is on line `first_data_line + i`
    /// when the file has no blank lines inside its data)
    pub first_data_line: usize,
    /// line number of each data row (1-based), same length as `rows`
    pub row_lines: RowLines,
    /// what looks wrong
    pub flags: Vec<Flag>,
    /// the usual sample interval, s: the upper median of the positive time steps
    /// (`dt_(ceil(n/2))` of the sorted steps); None without a time channel or steps
    pub sample_interval: Option<f64>,
}

impl Log {
    /// The first channel of this quantity (the reader puts the best match first).
    pub fn channel(&self, q: Quantity) -> Option<&Channel> {
        self.channels.iter().find(|c| c.quantity == q)
    }
}

/// User-given channel names (`rig.toml` `[columns]`): canonical quantity -> the name a log uses.
pub type ColumnMap = BTreeMap<Quantity, String>;

/// How to read a file beyond what the file itself says.
#[derive(Debug, Clone, Default)]
pub struct ReadOptions {
    /// extra names from `rig.toml` `[columns]`
    pub columns: ColumnMap,
    /// which specimen of a side-by-side multi-specimen export to read (1-based)
    pub specimen: Option<usize>,
}

mod dialect;
mod encoding;
mod fastrow;
mod flags;
mod header;
mod lines;
mod lvm;
mod missing;
mod names;
mod pages;
mod read;
mod rowmask;
mod table;
pub use lines::RowLines;
pub use read::{read_bytes, read_log};
