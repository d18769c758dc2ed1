//! Writing a simulated data set to a folder: `rig.toml`, the logs, `truth.json`.

use super::writer::{write_table, Column, WriterStyle};
use super::{simulate, SimLog, SynthConfig, Truth};
use crate::dataset::Kind;
use crate::log::Quantity;
use crate::{Error, Result};
use std::path::Path;

/// How [`write_with`] treats an existing folder.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WriteOptions {
    /// write into a non-empty folder: replaces `rig.toml`, `truth.json` and removes the
    /// `.csv` logs already in its `instron/pump`, `instron/actuator` and `transient` folders
    pub force: bool,
}

/// Written resolutions, SI: far below the noise (0.002 mm, 0.05 N, 0.15 kPa).
const EXTENSION_QUANTUM: f64 = 1e-8;
const LOAD_QUANTUM: f64 = 1e-4;
const PRESSURE_QUANTUM: f64 = 0.1;

/// The time resolution that writes `i / rate` exactly when it has few decimals
/// (50 Hz -> 0.01 s, 5 kHz -> 1e-4 s), else a thousandth of the period.
fn time_quantum(rate: f64) -> f64 {
    let period = 1.0 / rate;
    for k in 0..=9 {
        let scaled = period * 10f64.powi(k);
        if (scaled - scaled.round()).abs() < 1e-9 * scaled.max(1.0) {
            return 10f64.powi(-k);
        }
    }
    period * 1e-3
}

fn metadata(log: &SimLog) -> Vec<(String, String)> {
    let test = match log.kind {
        Kind::Pump => "pump on the tensile tester",
        Kind::Actuator => "actuator, quasi-static",
        Kind::Transient => "actuator force transient after a valve step",
    };
    vec![
        ("General : Start Date".into(), "15/12/2026 9:00 AM".into()),
        ("General : Test".into(), format!("{} ({test})", log.name)),
        (
            "General : Rig".into(),
            "pneumatic augmentation of a hopping robot, simulated by sysid synth".into(),
        ),
    ]
}

/// The number of lines before the first data row that `style` writes.
pub(crate) fn header_lines(style: &WriterStyle) -> usize {
    let meta = if style.metadata { 3 + 1 } else { 0 };
    meta + 1 + usize::from(!style.inline_units)
}

/// The bytes of one simulated log in `style` (the measured, noisy channels).
pub fn log_bytes(style: &WriterStyle, log: &SimLog) -> Vec<u8> {
    let m = &log.measured;
    let time = Column::new(Quantity::Time, &log.t, time_quantum(log.truth.sample_hz));
    let ext = Column::new(Quantity::Displacement, &m.extension, EXTENSION_QUANTUM);
    let load = Column::new(Quantity::Force, &m.load, LOAD_QUANTUM);
    let p = Column::new(Quantity::Pressure, &m.p_tank, PRESSURE_QUANTUM);
    let valve = Column::new(Quantity::Valve, &m.valve, 1.0);
    let cols = match log.kind {
        Kind::Pump => vec![time, ext, load, p],
        Kind::Actuator => vec![time, ext, load, p, valve],
        Kind::Transient => vec![time, load, valve, p],
    };
    write_table(style, &metadata(log), &cols)
}

/// Whether `dir` holds a file anywhere below it (empty folders do not count).
fn has_files(dir: &Path) -> Result<bool> {
    for entry in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let p = entry.map_err(|e| Error::io(dir, e))?.path();
        if !p.is_dir() || has_files(&p)? {
            return Ok(true);
        }
    }
    Ok(false)
}

/// Simulate `cfg` and write the data set into `out` (created if missing): `rig.toml` (the
/// nominal rig), `instron/pump/*.csv`, `instron/actuator/*.csv`, `transient/*.csv`,
/// `truth.json`. Refuses a folder that holds any file.
pub fn write(cfg: &SynthConfig, out: &Path) -> Result<Truth> {
    write_with(cfg, out, WriteOptions::default())
}

/// [`write()`] with options (`force` to write into a non-empty folder).
pub fn write_with(cfg: &SynthConfig, out: &Path, opts: WriteOptions) -> Result<Truth> {
    let data = simulate(cfg)?;
    if out.exists() {
        if !out.is_dir() {
            return Err(Error::File {
                path: out.to_path_buf(),
                message: "exists and is not a folder".into(),
            });
        }
        if has_files(out)? && !opts.force {
            return Err(Error::File {
                path: out.to_path_buf(),
                message:
                    "folder is not empty; pick another, or pass --force to replace its data set"
                        .into(),
            });
        }
        if opts.force {
            for k in Kind::ALL {
                let dir = out.join(k.subdir());
                if dir.is_dir() {
                    for f in crate::dataset::log_files(&dir)? {
                        if f.extension().is_some_and(|e| e == "csv") {
                            std::fs::remove_file(&f).map_err(|e| Error::io(&f, e))?;
                        }
                    }
                }
            }
        }
    }
    let put = |rel: &str, bytes: &[u8]| -> Result<()> {
        let p = out.join(rel);
        if let Some(dir) = p.parent() {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
        std::fs::write(&p, bytes).map_err(|e| Error::io(&p, e))
    };
    let rig = toml::to_string(&cfg.nominal).map_err(|e| Error::Data(format!("rig.toml: {e}")))?;
    put("rig.toml", rig.as_bytes())?;
    // Logs in the reference rig.toml declares: gauge as simulated, or absolute with the
    // true ambient added (the lab's own barometer reading is what rig.toml records).
    let absolute = cfg.nominal.pressure.reference == "absolute";
    for log in &data.logs {
        if absolute && !log.measured.p_tank.is_empty() {
            let mut abs = log.clone();
            let p0 = cfg.truth.p0_kpa * crate::units::KPA;
            abs.measured.p_tank.iter_mut().for_each(|p| *p += p0);
            put(&log.path, &log_bytes(&cfg.style, &abs))?;
        } else {
            put(&log.path, &log_bytes(&cfg.style, log))?;
        }
    }
    put("truth.json", data.truth.to_json().as_bytes())?;
    Ok(data.truth)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_quanta_are_exact_for_round_rates() {
        assert_eq!(time_quantum(50.0), 0.01);
        assert_eq!(time_quantum(5000.0), 1e-4);
        assert!((time_quantum(3000.0) - 1.0 / 3e6).abs() < 1e-15);
    }
}
