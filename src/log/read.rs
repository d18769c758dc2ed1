//! The reader: bytes -> [`Log`]. Decode, sniff the dialect, find the header, refuse what
//! is not raw data, name the channels, stream the rows, flag what looks wrong.

use super::header::{self, Header, NoHeader};
use super::table::{self, Column, Layout};
use super::{
    dialect, encoding, flags, lvm, names, Channel, Format, Log, Meta, Quantity, ReadOptions,
};
use crate::progress::{ReadMeter, ReadStage};
use crate::units::to_si;
use crate::{Error, Result};
use std::path::Path;

/// How many of the last lines are used to sniff the delimiter and the decimal mark.
const SAMPLE_LINES: usize = 64;

/// Read one log file. Errors name file, line and column and what was expected. A file
/// over [`crate::progress::READ_MIN_BYTES`] reports its loading and parsing as
/// [`crate::progress::Event::Read`].
pub fn read_log(path: &Path, opts: &ReadOptions) -> Result<Log> {
    let size = std::fs::metadata(path).map_or(0, |m| m.len());
    let meter = ReadMeter::start(path, size);
    let bytes = match &meter {
        Some(m) => load(path, size, m).map(Bytes::Read),
        None => map(path, size),
    }
    .map_err(|e| crate::Error::io(path, e))?;
    parse(&bytes, path, opts, meter.as_ref())
}

/// A file's bytes: mapped into memory, or read.
enum Bytes {
    Mapped(memmap2::Mmap),
    Read(Vec<u8>),
}

impl std::ops::Deref for Bytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            Bytes::Mapped(m) => m,
            Bytes::Read(v) => v,
        }
    }
}

/// Files at least this large are mapped rather than read: the kernel hands over the
/// pages it holds instead of copying them into freshly faulted memory.
const MAP_MIN_BYTES: u64 = 1 << 20;

/// The bytes of `path`, of about `size` bytes: a large file mapped (its pages faulted in
/// at once), a small one read.
fn map(path: &Path, size: u64) -> std::io::Result<Bytes> {
    if size < MAP_MIN_BYTES {
        return std::fs::read(path).map(Bytes::Read);
    }
    let file = std::fs::File::open(path)?;
    // SAFETY: the map is only read, and dropped before `read_log` returns. A log is an
    // export that no one writes while it is read; if another program did truncate it
    // meanwhile, reading the lost pages would stop the process (SIGBUS), which is why
    // the mapped bytes never outlive this call.
    let mapped = unsafe { memmap2::MmapOptions::new().populate().map(&file)? };
    Ok(Bytes::Mapped(mapped))
}

/// Read a log from bytes; `path` is used in messages and kept in the [`Log`].
pub fn read_bytes(bytes: &[u8], path: &Path, opts: &ReadOptions) -> Result<Log> {
    parse(bytes, path, opts, None)
}

/// Load a large file in chunks, reporting the bytes loaded.
fn load(path: &Path, size: u64, meter: &ReadMeter<'_>) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    const CHUNK: usize = 1 << 20;
    let mut file = std::fs::File::open(path)?;
    let mut bytes = Vec::with_capacity(usize::try_from(size).unwrap_or(0));
    let mut chunk = vec![0u8; CHUNK];
    loop {
        match file.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => {
                bytes.extend_from_slice(&chunk[..n]);
                let done = bytes.len() as u64;
                meter.tick(ReadStage::Loading, done, size.max(done + 1));
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    let done = bytes.len() as u64;
    meter.tick(ReadStage::Loading, done, done);
    Ok(bytes)
}

/// An error at a line and column of `path`.
fn at(path: &Path, line: usize, column: usize, message: String) -> Error {
    Error::Parse {
        path: path.to_path_buf(),
        line,
        column,
        message,
    }
}

/// [`read_bytes`], reporting the parsing to `meter` when there is one.
fn parse(bytes: &[u8], path: &Path, opts: &ReadOptions, meter: Option<&ReadMeter>) -> Result<Log> {
    let decoded = encoding::decode(bytes);
    let text: &str = &decoded.text;
    let lines = header::window(text);
    let is_lvm = lvm::is_lvm(&lines);
    let (delim, decimal, mut head) = dialect_and_header(text, &lines, is_lvm, path)?;
    let columns = specimen_columns(&mut head, opts, path)?;
    let (quantities, axis) = quantities(&mut head, columns.clone(), opts, is_lvm, decimal);
    let first_data = lines.get(head.data_index).map_or(text.len(), |l| l.offset);
    if !quantities.contains(&Quantity::Time) {
        refuse_results_table(&head, text.get(first_data..).unwrap_or(""), delim, path)?;
    }
    let mut cols = unit_columns(&head, columns, &quantities, path)?;
    let layout = Layout {
        delim,
        decimal,
        width: head.names.len(),
        names_line: head.names_line,
    };
    let first_line = head.data_index + 1;
    if let Some(c) = cols
        .first_mut()
        .filter(|c| axis.is_some() && c.quantity == Quantity::Time)
    {
        c.quantity = Quantity::Other; // filled below: the file's cells are empty
    }
    let text_len = text.len() as u64;
    let parsed = |done: usize| {
        if let Some(m) = meter {
            m.tick(ReadStage::Parsing, (first_data + done) as u64, text_len);
        }
    };
    let t = table::read_rows(
        &table::pieces(text.get(first_data..).unwrap_or("")),
        first_line,
        &layout,
        &cols,
        path,
        &parsed,
    )?;
    if t.row_lines.is_empty() {
        return Err(at(
            path,
            first_line,
            0,
            format!(
                "no data rows below the names row on line {}",
                head.names_line
            ),
        ));
    }
    let mut channels: Vec<Channel> = cols
        .iter()
        .zip(t.values)
        .map(|(c, values)| Channel {
            quantity: c.quantity,
            name: c.name.to_string(),
            unit: head.units[c.index].clone(),
            sign: names::sign_of(c.name),
            column: c.index,
            values,
        })
        .collect();
    let first_is_time = quantities.first() == Some(&Quantity::Time);
    if let (Some((x0, dx)), Some(c), true) = (axis, channels.first_mut(), first_is_time) {
        c.quantity = Quantity::Time;
        c.unit = "s".into();
        c.values
            .iter_mut()
            .enumerate()
            .for_each(|(i, v)| *v = x0 + i as f64 * dx);
    }
    let mut log = Log {
        path: path.to_path_buf(),
        format: Format {
            delimiter: delim as char,
            decimal: decimal as char,
            encoding: decoded.encoding.clone(),
        },
        metadata: head.metadata,
        channels,
        rows: t.row_lines.len(),
        first_data_line: t.row_lines.get(0).unwrap_or(first_line),
        row_lines: t.row_lines,
        flags: Vec::new(),
        sample_interval: None,
    };
    flags::check(&mut log, &t.dropouts)?;
    Ok(log)
}

/// The delimiter, the decimal mark and the header: a LabVIEW file's from its own header,
/// any other's sniffed from its last [`SAMPLE_LINES`] lines and found above the data. A
/// header without names is refused.
fn dialect_and_header(
    text: &str,
    lines: &[header::Line<'_>],
    is_lvm: bool,
    path: &Path,
) -> Result<(u8, u8, Header)> {
    let (delim, decimal, head) = if is_lvm {
        lvm::header(lines).ok_or_else(|| {
            at(
                path,
                lines.len().max(1),
                0,
                "a LabVIEW file without a names row after its `***End_of_Header***`".into(),
            )
        })?
    } else {
        let sample: Vec<&str> = text
            .rsplit('\n')
            .map(|l| l.trim_end_matches('\r'))
            .filter(|l| !l.trim().is_empty())
            .take(SAMPLE_LINES)
            .collect();
        let delim = dialect::sniff_delimiter(&sample);
        let decimal = dialect::sniff_decimal(&sample, delim);
        let head = header::find(lines, delim, decimal).map_err(|e| match e {
            NoHeader::Empty => at(path, 1, 0, "the file is empty; expected a names row (e.g. Time,Extension,Load), an optional units row and rows of numbers".into()),
            NoHeader::NoData(line) => at(path, line, 0, "no data rows: expected rows of numbers below a names row (e.g. Time,Extension,Load)".into()),
        })?;
        (delim, decimal, head)
    };
    if head.names.is_empty() || head.names.iter().all(|n| n.is_empty()) {
        return Err(at(
            path,
            head.names_line,
            0,
            "expected a names row (e.g. Time,Extension,Load) above the data, found an empty one"
                .into(),
        ));
    }
    Ok((delim, decimal, head))
}

/// What each of `columns` measures, by its name (and `opts.columns`), and a LabVIEW
/// file's time axis `(X0, Delta_X)` when it has no X values: its first column is then
/// the time, in s (`head`'s unit filled in when empty).
fn quantities(
    head: &mut Header,
    columns: std::ops::Range<usize>,
    opts: &ReadOptions,
    is_lvm: bool,
    decimal: u8,
) -> (Vec<Quantity>, Option<(f64, f64)>) {
    let name_refs: Vec<&str> = columns.map(|j| head.names[j].as_str()).collect();
    let mut quantities = names::assign(&name_refs, &opts.columns);
    // An LVM file without X values: its time is the header's X0 + i Delta_X.
    let axis = if is_lvm {
        lvm::time_axis(head, decimal)
    } else {
        None
    };
    let time_elsewhere = quantities.iter().skip(1).any(|q| *q == Quantity::Time);
    if axis.is_some() || (is_lvm && lvm::x_is_time(head)) {
        if let (Some(q), Some(unit)) = (quantities.first_mut(), head.units.first_mut()) {
            *q = if time_elsewhere {
                Quantity::Other
            } else {
                Quantity::Time
            };
            if unit.is_empty() {
                *unit = "s".into();
            }
        }
    }
    (quantities, axis)
}

/// The columns to read, each with its quantity and its unit's factor to SI; an unknown
/// unit is refused at the units row, in the column's field.
fn unit_columns<'h>(
    head: &'h Header,
    columns: std::ops::Range<usize>,
    quantities: &[Quantity],
    path: &Path,
) -> Result<Vec<Column<'h>>> {
    let mut cols = Vec::with_capacity(quantities.len());
    for (j, q) in columns.zip(quantities.iter().copied()) {
        let unit = head.units[j].as_str();
        let factor = to_si(q.dimension(), unit).ok_or_else(|| {
            at(
                path,
                head.units_line,
                j + 1,
                format!(
                    "unknown unit \"{unit}\" for the {} channel \"{}\"; expected {}",
                    q.name(),
                    head.names[j],
                    expected_units(q)
                ),
            )
        })?;
        cols.push(Column {
            index: j,
            quantity: q,
            factor,
            name: head.names[j].as_str(),
        });
    }
    Ok(cols)
}

fn expected_units(q: Quantity) -> &'static str {
    match q {
        Quantity::Time => "s, sec, ms or min",
        Quantity::Displacement => "mm, m, cm, µm or in",
        Quantity::Force => "N, kN, mN, lbf or kgf",
        Quantity::Pressure => "kPa, Pa, MPa, bar, mbar or psi",
        Quantity::Valve | Quantity::Other => "no unit",
    }
}

/// The columns of the specimen to read. A side-by-side multi-specimen export needs
/// `ReadOptions::specimen`; the specimen's name goes into the metadata.
fn specimen_columns(
    head: &mut Header,
    opts: &ReadOptions,
    path: &Path,
) -> Result<std::ops::Range<usize>> {
    let all = 0..head.names.len();
    let list = || {
        head.specimens
            .iter()
            .enumerate()
            .map(|(i, (n, _))| format!("{} \"{n}\"", i + 1))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let refuse = |why: String| Error::File {
        path: path.to_path_buf(),
        message: why,
    };
    let n = head.specimens.len();
    let pick = match (n, opts.specimen) {
        (0, None | Some(1)) => return Ok(all),
        (1, None | Some(1)) => 0,
        (0 | 1, Some(k)) => return Err(refuse(format!("there is no specimen {k}: this file holds one specimen"))),
        (_, None) => {
            return Err(refuse(format!(
                "line {}: this export holds {n} specimens side by side: {}; pick one with --specimen N (1 to {n})",
                head.specimen_line,
                list()
            )))
        }
        (_, Some(k)) if k == 0 || k > n => {
            return Err(refuse(format!("line {}: there is no specimen {k}; this export holds {n}: {}", head.specimen_line, list())))
        }
        (_, Some(k)) => k - 1,
    };
    let (name, start) = head.specimens[pick].clone();
    let end = head
        .specimens
        .get(pick + 1)
        .map_or(head.names.len(), |s| s.1)
        .min(head.names.len());
    head.metadata.push(Meta {
        key: "Specimen".into(),
        value: name,
        unit: String::new(),
    });
    Ok(start.min(end)..end)
}

/// Words meaning "results" in the languages Bluehill exports come in.
const RESULTS_WORDS: &[&str] = &[
    "result",
    "résultat",
    "ergebnis",
    "результат",
    "wynik",
    "结果",
    "risultat",
    "výsled",
];

/// Refuse a results table (one row per specimen, an unnamed index column, a title that
/// says "results"): it is a summary, not raw data.
fn refuse_results_table(head: &Header, data: &str, delim: u8, path: &Path) -> Result<()> {
    let says_results = head.metadata.iter().any(|m| {
        let t = format!("{} {}", m.key, m.value).to_lowercase();
        RESULTS_WORDS.iter().any(|w| t.contains(w))
    });
    let mut buf = Vec::new();
    let mut index_column = head.names.first().is_some_and(|n| n.is_empty());
    if index_column {
        let rows: Vec<&str> = data
            .lines()
            .filter(|l| !l.trim().is_empty())
            .take(3)
            .collect();
        for (i, row) in rows.iter().enumerate() {
            dialect::split_into(row, delim, &mut buf);
            index_column &= buf
                .first()
                .is_some_and(|c| c.parse::<usize>().ok() == Some(i + 1));
        }
    }
    if says_results || index_column {
        let named: Vec<&str> = head
            .names
            .iter()
            .map(String::as_str)
            .filter(|n| !n.is_empty())
            .collect();
        return Err(Error::File {
            path: path.to_path_buf(),
            message: format!(
                "line {}: this is a results table (one row per specimen: {}), not raw data; export the test's raw data instead (in Bluehill the specimen's RawData file, Specimen_RawData_N.csv, with time, extension and load)",
                head.names_line,
                named.join(", ")
            ),
        });
    }
    Ok(())
}
