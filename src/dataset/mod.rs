//! A data set folder (FORMATS.md): `rig.toml`, `instron/pump/`, `instron/actuator/`,
//! `transient/`, and the typed views of its logs that the models use.
//!
//! The typed views apply the rig and the sign conventions once: pump force is
//! compression-positive (PHYSICS.md section 3: `Load = -F`), actuator force is
//! pushing-positive (section 4), pressure is gauge, lengths are the physical `d`.

use crate::log::{self, Log, Quantity, ReadOptions, Sign};

mod flagged;
mod reference;

use crate::rig::Rig;
use crate::{Error, Result};
use flagged::kept;
pub use flagged::{Excluded, FlagPolicy};
use std::path::{Path, PathBuf};

pub use crate::effect::Kind;

/// A data set: its rig and its log files by kind, each list in name order.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// the folder holding `rig.toml`
    pub root: PathBuf,
    /// the checked rig
    pub rig: Rig,
    /// pump logs
    pub pump: Vec<PathBuf>,
    /// actuator logs
    pub actuator: Vec<PathBuf>,
    /// transient logs
    pub transient: Vec<PathBuf>,
    /// which flagged rows the typed logs leave out
    pub flagged: FlagPolicy,
}

/// The log files (`.csv`, `.txt`, `.tsv`, `.lvm`, `.dat`) directly inside `dir`, in name order.
pub fn log_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let rd = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    for entry in rd {
        let p = entry.map_err(|e| Error::io(dir, e))?.path();
        let ext = p
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        if p.is_file() && matches!(ext.as_deref(), Some("csv" | "txt" | "tsv" | "lvm" | "dat")) {
            out.push(p);
        }
    }
    out.sort();
    Ok(out)
}

impl Dataset {
    /// Open a data set folder, or a folder of logs of one kind (`DATASET/instron/pump`)
    /// with a `rig.toml` in it or in a parent. A folder of logs of one kind fills only
    /// that kind's list.
    pub fn open(path: &Path) -> Result<Dataset> {
        if path.is_file() {
            return Err(Error::File {
                path: path.to_path_buf(),
                message:
                    "expected a data-set folder (with rig.toml) or a folder of logs, found a file"
                        .into(),
            });
        }
        if !path.is_dir() {
            return Err(Error::File {
                path: path.to_path_buf(),
                message: "no such folder".into(),
            });
        }
        // by the path's spelling first, so the logs keep it (`data/instron/...`); then
        // resolved, for a relative path that stops below the root (`instron/pump`
        // from inside the data set)
        let above = |start: &Path| {
            start
                .ancestors()
                .find(|dir| dir.join("rig.toml").is_file())
                .map(Path::to_path_buf)
        };
        let root = above(path).or_else(|| path.canonicalize().ok().and_then(|p| above(&p)));
        let root = root.ok_or_else(|| Error::File {
            path: path.to_path_buf(),
            message: "no rig.toml here or in a parent folder; a data set needs one (see FORMATS.md, or make one with `sysid synth`)".into(),
        })?;
        let rig = Rig::load(&root.join("rig.toml"))?;
        let mut ds = Dataset {
            root: root.clone(),
            rig,
            pump: vec![],
            actuator: vec![],
            transient: vec![],
            flagged: FlagPolicy::default(),
        };
        let sub_of = |k: Kind| root.join(k.subdir());
        let canon = |p: &Path| p.canonicalize().unwrap_or_else(|_| p.to_path_buf());
        let here = canon(path);
        let one_kind = Kind::ALL.into_iter().find(|k| canon(&sub_of(*k)) == here);
        for k in Kind::ALL {
            let dir = sub_of(k);
            let wanted = match one_kind {
                Some(only) => only == k,
                None => here == canon(&root),
            };
            if wanted && dir.is_dir() {
                *ds.files_mut(k) = log_files(&dir)?;
            }
        }
        if one_kind.is_none() && here != canon(&root) {
            // A folder of logs below the rig that is not one of the standard ones: its kind is
            // not known from the layout; callers that know the kind use `with_files`.
            let files = log_files(path)?;
            ds.pump = files;
        }
        Ok(ds)
    }

    /// The files of one kind.
    pub fn files(&self, k: Kind) -> &[PathBuf] {
        match k {
            Kind::Pump => &self.pump,
            Kind::Actuator => &self.actuator,
            Kind::Transient => &self.transient,
        }
    }

    fn files_mut(&mut self, k: Kind) -> &mut Vec<PathBuf> {
        match k {
            Kind::Pump => &mut self.pump,
            Kind::Actuator => &mut self.actuator,
            Kind::Transient => &mut self.transient,
        }
    }

    /// Reading options from the rig (`[columns]`).
    pub fn read_options(&self) -> ReadOptions {
        ReadOptions {
            columns: self.rig.columns.clone(),
            specimen: None,
        }
    }

    /// Read every pump log, typed; each is checked against the rig's pressure reference.
    pub fn pump_logs(&self) -> Result<Vec<PumpLog>> {
        self.typed(&self.pump, PumpLog::from_log_with, reference::check_pump)
    }

    /// Read every actuator log, typed and checked as [`Dataset::pump_logs`].
    pub fn actuator_logs(&self) -> Result<Vec<ActuatorLog>> {
        self.typed(
            &self.actuator,
            ActuatorLog::from_log_with,
            reference::check_actuator,
        )
    }

    /// Read every transient log, typed and checked as [`Dataset::pump_logs`].
    pub fn transient_logs(&self) -> Result<Vec<TransientLog>> {
        self.typed(
            &self.transient,
            TransientLog::from_log_with,
            reference::check_transient,
        )
    }

    /// Read `files`, type each under this data set's flag policy, and check it: as many
    /// files at once as there are cores ([`crate::par::map`], with the caller's progress
    /// context). The error reported is the first file's, in `files` order.
    fn typed<T: Send>(
        &self,
        files: &[PathBuf],
        from: impl Fn(&Log, &Rig, &FlagPolicy) -> Result<T> + Sync,
        check: impl Fn(&Path, &Rig, &T) -> Result<()> + Sync,
    ) -> Result<Vec<T>> {
        let o = self.read_options();
        let rig_path = self.root.join("rig.toml");
        let one = |p: &PathBuf| -> Result<T> {
            let typed = from(&log::read_log(p, &o)?, &self.rig, &self.flagged)?;
            check(&rig_path, &self.rig, &typed)?;
            Ok(typed)
        };
        let ctx = crate::progress::Context::current();
        crate::par::map(files, |p| ctx.enter(|| one(p)))
            .into_iter()
            .collect()
    }
}

fn need<'a>(log: &'a Log, q: Quantity, what: &str) -> Result<&'a log::Channel> {
    log.channel(q).ok_or_else(|| Error::File {
        path: log.path.clone(),
        message: format!(
            "no {} channel: {what} needs one (found: {}); name it in rig.toml [columns] if the file calls it something else",
            q.name(),
            log.channels.iter().map(|c| format!("\"{}\"", c.name)).collect::<Vec<_>>().join(", ")
        ),
    })
}

/// Values with compression (pump) or push (actuator) positive: `Load = -F` for a
/// tension-positive channel.
fn compression_positive(c: &log::Channel) -> Vec<f64> {
    match c.sign {
        Sign::TensionPositive => c.values.iter().map(|v| -v).collect(),
        Sign::CompressionPositive => c.values.clone(),
    }
}

/// Extension with tension (lengthening) positive.
fn extension_positive(c: &log::Channel) -> Vec<f64> {
    match c.sign {
        Sign::TensionPositive => c.values.clone(),
        Sign::CompressionPositive => c.values.iter().map(|v| -v).collect(),
    }
}

/// A pump log (PHYSICS.md section 3), SI units.
#[derive(Debug, Clone)]
pub struct PumpLog {
    /// the file
    pub path: PathBuf,
    /// time, s
    pub t: Vec<f64>,
    /// pump length d = initial length + Extension, m
    pub d: Vec<f64>,
    /// force on the tester, compression positive (F = -Load), N
    pub force: Vec<f64>,
    /// tank pressure, gauge, Pa; NaN on a row whose pressure is missing (a dropout) while
    /// its time, displacement and force are kept ([`FlagPolicy::apply_keeping`]): the
    /// fits give that reading no weight
    pub p_tank: Vec<f64>,
    /// 1-based file line of each row
    pub lines: Vec<usize>,
    /// the flagged rows left out (see [`FlagPolicy`])
    pub excluded: Vec<Excluded>,
}

impl PumpLog {
    /// This log less the rows whose tank pressure is missing (NaN): for a consumer that
    /// needs every row's pressure (`diagnose`'s signatures and held-out blocks, the
    /// report's figures, the test planner), which leaves those rows out whole as it did
    /// before a pressure dropout kept its force. Clean logs come back unchanged.
    pub fn whole_rows(self) -> PumpLog {
        if !self.p_tank.iter().any(|p| p.is_nan()) {
            return self;
        }
        let keep: Vec<bool> = self.p_tank.iter().map(|p| !p.is_nan()).collect();
        PumpLog {
            path: self.path,
            t: kept(self.t, &keep),
            d: kept(self.d, &keep),
            force: kept(self.force, &keep),
            p_tank: kept(self.p_tank, &keep),
            lines: kept(self.lines, &keep),
            excluded: self.excluded,
        }
    }

    /// [`PumpLog::from_log_with`] under the default [`FlagPolicy`].
    pub fn from_log(log: &Log, rig: &Rig) -> Result<PumpLog> {
        Self::from_log_with(log, rig, &FlagPolicy::default())
    }

    /// Type a parsed log as a pump log: needs time, displacement, force and pressure.
    pub fn from_log_with(log: &Log, rig: &Rig, policy: &FlagPolicy) -> Result<PumpLog> {
        let what = "a pump log";
        policy.refuse_kept_missing(log)?;
        let t = need(log, Quantity::Time, what)?.values.clone();
        let ext = extension_positive(need(log, Quantity::Displacement, what)?);
        let force = compression_positive(need(log, Quantity::Force, what)?);
        let p_tank = gauge(need(log, Quantity::Pressure, what)?, rig);
        let d: Vec<f64> = ext.iter().map(|e| rig.pump_initial_length + e).collect();
        // a row missing only its tank pressure keeps its force (issue 26 section 2)
        let (keep, excluded) = policy.apply_keeping(log, Some(Quantity::Pressure));
        Ok(PumpLog {
            path: log.path.clone(),
            t: kept(t, &keep),
            d: kept(d, &keep),
            force: kept(force, &keep),
            p_tank: kept(p_tank, &keep),
            lines: kept(log.row_lines.iter().collect(), &keep),
            excluded,
        })
    }
}

/// A pressure channel as gauge pressure, Pa, whatever reference the rig says it logs.
fn gauge(c: &log::Channel, rig: &Rig) -> Vec<f64> {
    c.values.iter().map(|&p| rig.to_gauge(p)).collect()
}

/// An actuator log (PHYSICS.md section 4), SI units.
#[derive(Debug, Clone)]
pub struct ActuatorLog {
    /// the file
    pub path: PathBuf,
    /// time, s
    pub t: Vec<f64>,
    /// actuator extension d = initial length + Extension, m
    pub d: Vec<f64>,
    /// actuator force, pushing positive (F = -Load), N
    pub force: Vec<f64>,
    /// tank pressure, gauge, Pa
    pub p_tank: Vec<f64>,
    /// valve command, 0 or 1
    pub valve: Vec<f64>,
    /// 1-based file line of each row
    pub lines: Vec<usize>,
    /// the flagged rows left out (see [`FlagPolicy`])
    pub excluded: Vec<Excluded>,
}

impl ActuatorLog {
    /// [`ActuatorLog::from_log_with`] under the default [`FlagPolicy`].
    pub fn from_log(log: &Log, rig: &Rig) -> Result<ActuatorLog> {
        Self::from_log_with(log, rig, &FlagPolicy::default())
    }

    /// Type a parsed log as an actuator log: needs time, displacement, force, pressure, valve.
    pub fn from_log_with(log: &Log, rig: &Rig, policy: &FlagPolicy) -> Result<ActuatorLog> {
        let what = "an actuator log";
        policy.refuse_kept_missing(log)?;
        let t = need(log, Quantity::Time, what)?.values.clone();
        let ext = extension_positive(need(log, Quantity::Displacement, what)?);
        let force = compression_positive(need(log, Quantity::Force, what)?);
        let p_tank = gauge(need(log, Quantity::Pressure, what)?, rig);
        let valve = need(log, Quantity::Valve, what)?.values.clone();
        let d = ext
            .iter()
            .map(|e| rig.actuator_initial_length + e)
            .collect();
        let (keep, excluded) = policy.apply(log);
        Ok(ActuatorLog {
            path: log.path.clone(),
            t: kept(t, &keep),
            d: kept(d, &keep),
            force: kept(force, &keep),
            p_tank: kept(p_tank, &keep),
            valve: kept(valve, &keep),
            lines: kept(log.row_lines.iter().collect(), &keep),
            excluded,
        })
    }
}

/// A valve-step transient log (PHYSICS.md section 5), SI units.
#[derive(Debug, Clone)]
pub struct TransientLog {
    /// the file
    pub path: PathBuf,
    /// time, s
    pub t: Vec<f64>,
    /// actuator force, pushing positive (F = -Load), N
    pub force: Vec<f64>,
    /// valve command, 0 or 1
    pub valve: Vec<f64>,
    /// tank pressure, gauge, Pa (empty when the log has none)
    pub p_tank: Vec<f64>,
    /// actuator extension held by the tester, m (empty when the log has none)
    pub d: Vec<f64>,
    /// 1-based file line of each row
    pub lines: Vec<usize>,
    /// the flagged rows left out (see [`FlagPolicy`])
    pub excluded: Vec<Excluded>,
}

impl TransientLog {
    /// [`TransientLog::from_log_with`] under the default [`FlagPolicy`].
    pub fn from_log(log: &Log, rig: &Rig) -> Result<TransientLog> {
        Self::from_log_with(log, rig, &FlagPolicy::default())
    }

    /// Type a parsed log as a transient log: needs time, force and valve; pressure and
    /// displacement are optional.
    pub fn from_log_with(log: &Log, rig: &Rig, policy: &FlagPolicy) -> Result<TransientLog> {
        let what = "a transient log";
        policy.refuse_kept_missing(log)?;
        let t = need(log, Quantity::Time, what)?.values.clone();
        let force = compression_positive(need(log, Quantity::Force, what)?);
        let valve = need(log, Quantity::Valve, what)?.values.clone();
        let p_tank = log
            .channel(Quantity::Pressure)
            .map(|c| gauge(c, rig))
            .unwrap_or_default();
        let d = log
            .channel(Quantity::Displacement)
            .map(|c| {
                extension_positive(c)
                    .iter()
                    .map(|e| rig.actuator_initial_length + e)
                    .collect()
            })
            .unwrap_or_default();
        let (keep, excluded) = policy.apply(log);
        Ok(TransientLog {
            path: log.path.clone(),
            t: kept(t, &keep),
            force: kept(force, &keep),
            valve: kept(valve, &keep),
            p_tank: kept(p_tank, &keep),
            d: kept(d, &keep),
            lines: kept(log.row_lines.iter().collect(), &keep),
            excluded,
        })
    }
}
