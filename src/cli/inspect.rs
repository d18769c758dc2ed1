//! `sysid inspect`: what the reader finds in a log, a data set or a folder of logs:
//! dialect, encoding, metadata, channels (quantity, name, unit, sign), rows, time span,
//! sample rate, flags. A file that cannot be read is reported and the others go on;
//! the exit code is then 2.

use serde_json::{json, Value};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use sysid::dataset::{self, Dataset};
use sysid::log::{self, Log, Quantity, ReadOptions, Sign};
use sysid::units::display_unit;

/// Arguments of `sysid inspect`.
#[derive(clap::Args)]
pub struct Args {
    /// a log file, a data-set folder (with rig.toml), or a folder of logs
    pub path: PathBuf,
    /// print one JSON object instead of text
    #[arg(long)]
    pub json: bool,
    /// which specimen of a side-by-side multi-specimen export to read (1-based)
    #[arg(long, value_name = "N")]
    pub specimen: Option<usize>,
}

/// A file to inspect, its kind when the data set's layout says it, and how to read it.
struct Item {
    path: PathBuf,
    kind: Option<dataset::Kind>,
}

fn rig_above(start: &Path) -> Option<PathBuf> {
    start
        .ancestors()
        .map(|d| d.join("rig.toml"))
        .find(|r| r.is_file())
}

/// The files under `path` and the options to read them with.
fn items(path: &Path) -> anyhow::Result<(Vec<Item>, ReadOptions)> {
    if path.is_file() {
        let dir = path.parent().unwrap_or(Path::new("."));
        let columns = match rig_above(dir) {
            Some(rig) => sysid::rig::Rig::load(&rig)?.columns,
            None => Default::default(),
        };
        return Ok((
            vec![Item {
                path: path.to_path_buf(),
                kind: None,
            }],
            ReadOptions {
                columns,
                specimen: None,
            },
        ));
    }
    if !path.is_dir() {
        anyhow::bail!(sysid::Error::File {
            path: path.to_path_buf(),
            message: "no such file or folder".into()
        });
    }
    if rig_above(path).is_none() {
        let files = dataset::log_files(path)?;
        return Ok((
            files
                .into_iter()
                .map(|p| Item {
                    path: p,
                    kind: None,
                })
                .collect(),
            ReadOptions::default(),
        ));
    }
    let ds = Dataset::open(path)?;
    let mut out = Vec::new();
    for k in dataset::Kind::ALL {
        out.extend(ds.files(k).iter().map(|p| Item {
            path: p.clone(),
            kind: Some(k),
        }));
    }
    Ok((out, ds.read_options()))
}

fn sign_name(s: Sign) -> &'static str {
    match s {
        Sign::TensionPositive => "tension-positive",
        Sign::CompressionPositive => "compression-positive",
    }
}

fn delimiter_name(c: char) -> String {
    match c {
        '\t' => "tab".into(),
        c => c.to_string(),
    }
}

/// Time span (s) and sample rate (Hz, from the median interval) of a log with a time channel.
/// How many flags of one kind the table shows per file.
const FLAGS_SHOWN: usize = 20;

fn timing(log: &Log) -> Option<(f64, f64, f64)> {
    let t = &log.channel(Quantity::Time)?.values;
    // a missing time stamp (a dropout, NaN) is no end of the span
    let first = t.iter().copied().find(|x| !x.is_nan())?;
    let last = t.iter().copied().rfind(|x| !x.is_nan())?;
    // the reader's usual interval (the upper median step), found once with the flags
    let rate = log.sample_interval.map_or(f64::NAN, |d| 1.0 / d);
    Some((first, last, rate))
}

/// The first row's value in the unit reports use (s, mm, N, kPa); `Other` as written.
fn first_value(c: &log::Channel) -> (f64, &'static str) {
    let (unit, per) = display_unit(c.quantity.dimension());
    (c.values.first().map_or(f64::NAN, |v| v / per), unit)
}

fn file_json(item: &Item, log: &Log) -> Value {
    let channels: Vec<Value> = log
        .channels
        .iter()
        .map(|c| {
            let (first, display) = first_value(c);
            json!({
                "quantity": c.quantity.name(), "name": c.name, "unit": c.unit, "sign": matches!(c.quantity, Quantity::Force | Quantity::Displacement).then(|| sign_name(c.sign)),
                "column": c.column + 1, "first": first, "first_unit": display,
            })
        })
        .collect();
    let flags: Vec<Value> = log
        .flags
        .iter()
        .map(
            |f| json!({"kind": f.kind, "channel": f.channel, "line": f.line, "last_line": f.last_line, "message": f.message}),
        )
        .collect();
    let timing = timing(log);
    json!({
        "path": item.path.display().to_string(),
        "kind": item.kind.map(|k| k.name()),
        "rows": log.rows,
        "first_data_line": log.first_data_line,
        "delimiter": log.format.delimiter.to_string(),
        "decimal": log.format.decimal.to_string(),
        "encoding": log.format.encoding,
        "metadata": log.metadata,
        "channels": channels,
        "flags": flags,
        "time_span_s": timing.map(|(a, b, _)| json!([a, b])),
        "sample_rate_hz": timing.map(|(_, _, r)| r),
    })
}

fn error_json(item: &Item, e: &sysid::Error) -> Value {
    let (line, column) = match e {
        sysid::Error::Parse { line, column, .. } => (Some(*line), Some(*column)),
        _ => (None, None),
    };
    json!({
        "path": item.path.display().to_string(),
        "kind": item.kind.map(|k| k.name()),
        "error": e.to_string(),
        "line": line,
        "column": column,
    })
}

fn text(item: &Item, log: &Log) -> String {
    let mut o = String::new();
    let kind = item
        .kind
        .map(|k| format!(" ({} log)", k.name()))
        .unwrap_or_default();
    let _ = writeln!(o, "{}{kind}", item.path.display());
    let _ = writeln!(
        o,
        "  format: delimiter '{}', decimal mark '{}', encoding {}",
        delimiter_name(log.format.delimiter),
        log.format.decimal,
        log.format.encoding
    );
    if log.metadata.is_empty() {
        let _ = writeln!(o, "  metadata: none");
    } else {
        let _ = writeln!(o, "  metadata: {} lines", log.metadata.len());
        for m in &log.metadata {
            let unit = if m.unit.is_empty() {
                String::new()
            } else {
                format!(" {}", m.unit)
            };
            let _ = writeln!(o, "    {} = {}{unit}", m.key, m.value);
        }
    }
    let span = match timing(log) {
        Some((a, b, r)) => format!(", {a} s to {b} s, {r:.4} Hz"),
        None => ", no time channel".into(),
    };
    let _ = writeln!(
        o,
        "  rows: {} from line {}{span}",
        log.rows, log.first_data_line
    );
    let _ = writeln!(o, "  channels:");
    for c in &log.channels {
        let (first, unit) = first_value(c);
        let sign = if matches!(c.quantity, Quantity::Force | Quantity::Displacement) {
            format!(", {}", sign_name(c.sign))
        } else {
            String::new()
        };
        let written = if c.unit.is_empty() {
            "no unit".to_string()
        } else {
            format!("unit \"{}\"", c.unit)
        };
        let _ = writeln!(
            o,
            "    {:<12} \"{}\" (column {}, {written}{sign}), first {first} {unit}",
            c.quantity.name(),
            c.name,
            c.column + 1
        );
    }
    if log.flags.is_empty() {
        let _ = writeln!(o, "  flags: none");
    } else {
        let _ = writeln!(o, "  flags:");
        let mut shown = std::collections::BTreeMap::new();
        for f in &log.flags {
            let n = shown.entry(f.kind).or_insert(0usize);
            *n += 1;
            if *n > FLAGS_SHOWN {
                continue;
            }
            let ch = f
                .channel
                .as_deref()
                .map(|c| format!(" \"{c}\""))
                .unwrap_or_default();
            let _ = writeln!(o, "    {} line {}{ch}: {}", f.kind, f.line, f.message);
        }
        for (kind, n) in shown.into_iter().filter(|(_, n)| *n > FLAGS_SHOWN) {
            let _ = writeln!(
                o,
                "    {kind}: {} more (--json lists them all)",
                n - FLAGS_SHOWN
            );
        }
    }
    o
}

/// Run `sysid inspect`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let _progress = super::progress::show(args.json);
    let (items, mut opts) = items(&args.path)?;
    opts.specimen = args.specimen;
    let mut failed = 0usize;
    let mut files = Vec::new();
    for item in &items {
        match log::read_log(&item.path, &opts) {
            Ok(log) => {
                if args.json {
                    files.push(file_json(item, &log));
                } else {
                    super::print(&text(item, &log))?;
                }
            }
            Err(e) => {
                failed += 1;
                eprintln!("error: {e}");
                if args.json {
                    files.push(error_json(item, &e));
                }
            }
        }
    }
    if args.json {
        super::print_json(&json!({ "files": files }))?;
    } else if items.is_empty() {
        super::print(&format!(
            "{}: no log files (.csv, .txt, .tsv, .lvm, .dat) found\n",
            args.path.display()
        ))?;
    }
    Ok(if failed > 0 {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    })
}
