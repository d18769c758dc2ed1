//! `sysid synth`: simulate the rig and write a data set with noise and its truth.

use super::bad;
use anyhow::Context;
use std::process::ExitCode;
use sysid::dataset::Kind;
use sysid::model::effects::Effect;
use sysid::synth::{self, Delimiter, SynthConfig, TextEncoding, WriteOptions, WriterStyle};

/// Arguments of `sysid synth`.
#[derive(clap::Args)]
#[command(after_long_help = super::catalogue::synth_help_tail(), after_help = "Run with --help for the effect names, their units and the rig keys.")]
pub struct Args {
    /// the data-set folder to write (rig.toml, instron/pump, instron/actuator, transient, truth.json)
    pub out: std::path::PathBuf,
    /// effects to switch on: NAME=VALUE[:VALUE],... ; `KIND.NAME=...` for one kind only
    /// (`pump.seal-friction=1.2`); a name alone takes the nominal magnitude
    #[arg(long, value_name = "LIST")]
    pub effects: Option<String>,
    /// noise seed (the same seed gives the same bytes)
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// which tests to simulate
    #[arg(long, value_name = "LIST", default_value = "pump,actuator,transient")]
    pub kinds: String,
    /// the true rig, KEY=VALUE,... (see the keys below); rig.toml keeps the nominal values
    #[arg(long, value_name = "LIST")]
    pub rig: Option<String>,
    /// multiply every noise level by this (0: noise-free)
    #[arg(long, value_name = "X", default_value_t = 1.0)]
    pub noise_scale: f64,
    /// pump log speeds, mm/s, one log each
    #[arg(long, value_name = "LIST", default_value = "10,5")]
    pub pump_speeds: String,
    /// tank gauge pressure at the start of each pump log, kPa (one value, or one per speed)
    #[arg(long, value_name = "LIST", default_value = "0,100")]
    pub pump_start: String,
    /// pump logs that begin in motion, MM mm into the first compression (no MM: at its first
    /// moving sample), as a tester logging from when its crosshead moves; in truth.json
    #[arg(long, value_name = "MM", num_args = 0..=1, default_missing_value = "0")]
    pub pump_start_in_motion: Option<f64>,
    /// pump logs stop after the stroke that reaches this tank gauge pressure, kPa
    #[arg(long, value_name = "KPA", default_value_t = 225.0)]
    pub pump_target: f64,
    /// sampling rate of the tensile-tester logs (pump, actuator), Hz
    #[arg(long, value_name = "HZ", default_value_t = 50.0)]
    pub instron_hz: f64,
    /// initial tank gauge pressures of the actuator logs, kPa
    #[arg(long, value_name = "LIST", default_value = "100,150,200,250")]
    pub actuator_pressures: String,
    /// extension speeds of the actuator logs, mm/s (one value, or one per pressure)
    #[arg(long, value_name = "LIST", default_value = "5")]
    pub actuator_speeds: String,
    /// tank gauge pressures of the transient logs, kPa
    #[arg(long, value_name = "LIST", default_value = "100,150,200,250")]
    pub transient_pressures: String,
    /// the tank-pressure channel's reference: gauge, or absolute (rig.toml says which)
    #[arg(long, value_name = "REF", default_value = "gauge")]
    pub pressure_reference: String,
    /// the ambient absolute pressure P0, kPa: the true rig's and rig.toml's
    #[arg(long, value_name = "KPA")]
    pub ambient: Option<f64>,
    /// a load-cell offset, N, added to every force reading (pump compressive, actuator
    /// and transient pushing positive): sugar for `--effects load-cell-offset=N`
    #[arg(
        long,
        value_name = "N",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    pub offset: f64,
    /// isolated single-sample glitches on the force: COUNT per log of ±AMPLITUDE N
    #[arg(long, value_name = "COUNT:AMPLITUDE")]
    pub spikes: Option<String>,
    /// a misplaced decimal mark: LOG:LINE:ROWS[:CHANNEL] writes ROWS rows of CHANNEL
    /// (extension, load or pressure; default extension, load for transients) x10 from
    /// file line LINE of log LOG (`pump_01`); repeatable
    #[arg(long, value_name = "LOG:LINE:ROWS[:CHANNEL]")]
    pub decimal_slip: Vec<String>,
    /// a force term hidden in the pump, actuator and transient logs, N, in each kind's convention (pump
    /// compressive, actuator pushing positive): an expression of d (mm), v = dd/dt (mm/s),
    /// P_c and P_t (kPa gauge), t (s), stroke and A (mm^2), with abs, sqrt, exp, tanh, min,
    /// max, sgn, e.g. "-(0.8 + 0.01*P_c)*sgn(v)" (read as an effect file's: -x^2 is
    /// -(x^2), 1e-3 a number; a term NaN or infinite at a sample is refused); repeatable or
    /// `;`-separated
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true)]
    pub force_term: Vec<String>,
    /// a term hidden in the measured tank pressure of pump and actuator logs, kPa (a
    /// sensor's gain error "0.04*P_t", a drift "0.05*t"): the variables of --force-term;
    /// repeatable or `;`-separated
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true)]
    pub pressure_term: Vec<String>,
    /// write into a non-empty folder, replacing its data set
    #[arg(long)]
    pub force: bool,
    /// field delimiter of the logs: comma, semicolon or tab
    #[arg(long, value_name = "D", default_value = "comma")]
    pub delimiter: String,
    /// write a decimal comma (with --delimiter semicolon or tab)
    #[arg(long)]
    pub decimal_comma: bool,
    /// quote every cell
    #[arg(long)]
    pub quoted: bool,
    /// units inline in the names (`Time (s)`) instead of a units row
    #[arg(long)]
    pub inline_units: bool,
    /// text encoding: utf-8, utf-8-bom or windows-1252
    #[arg(long, value_name = "E", default_value = "utf-8")]
    pub encoding: String,
    /// units of time, length, force, pressure (s|ms, mm|m|in, N|kN|lbf, kPa|Pa|MPa|bar|psi)
    #[arg(long, value_name = "LIST", default_value = "s,mm,N,kPa")]
    pub units: String,
    /// compression-positive `Compressive load` / `Compressive extension` columns
    #[arg(long)]
    pub compressive: bool,
    /// CRLF line endings
    #[arg(long)]
    pub crlf: bool,
    /// leave out the metadata block
    #[arg(long)]
    pub no_metadata: bool,
    /// simulate only the test of this test plan (written by `sysid plan --plan-out`): its
    /// kind alone, with its speeds, pressures and sampling rate
    #[arg(long, value_name = "FILE")]
    pub plan: Option<std::path::PathBuf>,
}

fn style(args: &Args) -> anyhow::Result<WriterStyle> {
    let delimiter = match args.delimiter.as_str() {
        "comma" | "," => Delimiter::Comma,
        "semicolon" | ";" => Delimiter::Semicolon,
        "tab" | "\\t" => Delimiter::Tab,
        other => {
            return Err(bad(format!(
                "--delimiter: `{other}`; use comma, semicolon or tab"
            )))
        }
    };
    let encoding = match args.encoding.to_ascii_lowercase().as_str() {
        "utf-8" | "utf8" => TextEncoding::Utf8,
        "utf-8-bom" | "utf8-bom" => TextEncoding::Utf8Bom,
        "windows-1252" | "cp1252" => TextEncoding::Windows1252,
        other => {
            return Err(bad(format!(
                "--encoding: `{other}`; use utf-8, utf-8-bom or windows-1252"
            )))
        }
    };
    if args.decimal_comma && delimiter == Delimiter::Comma {
        return Err(bad(
            "--decimal-comma needs --delimiter semicolon or tab".into()
        ));
    }
    let units: Vec<&str> = args.units.split(',').map(str::trim).collect();
    let [tu, lu, fu, pu] = units[..] else {
        return Err(bad(format!(
            "--units: expected four units (time, length, force, pressure), found `{}`",
            args.units
        )));
    };
    let style = WriterStyle {
        delimiter,
        decimal_comma: args.decimal_comma,
        quoted: args.quoted,
        inline_units: args.inline_units,
        encoding,
        time_unit: tu.into(),
        length_unit: lu.into(),
        force_unit: fu.into(),
        pressure_unit: pu.into(),
        compressive: args.compressive,
        metadata: !args.no_metadata,
        crlf: args.crlf,
    };
    style.check().map_err(|e| bad(format!("--units: {e}")))?;
    Ok(style)
}

fn numbers(list: &str, what: &str) -> anyhow::Result<Vec<f64>> {
    list.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|v| {
            v.parse::<f64>()
                .map_err(|_| bad(format!("{what}: `{v}` is not a number")))
        })
        .collect()
}

/// Build the config from the flags.
fn config(args: &Args) -> anyhow::Result<SynthConfig> {
    let mut cfg = SynthConfig {
        seed: args.seed,
        kinds: kinds(&args.kinds)?,
        ..SynthConfig::default()
    };
    synth::parse_effects(args.effects.as_deref().unwrap_or(""), &mut cfg)
        .map_err(|e| bad(format!("--effects: {e}")))?;
    rig(args.rig.as_deref().unwrap_or(""), &mut cfg)?;
    if !(args.noise_scale.is_finite() && args.noise_scale >= 0.0) {
        return Err(bad(format!(
            "--noise-scale must be >= 0, found {}",
            args.noise_scale
        )));
    }
    cfg.noise = cfg.noise.scaled(args.noise_scale);
    runs(args, &mut cfg)?;
    cfg.style = style(args)?;
    match args.pressure_reference.as_str() {
        "gauge" | "absolute" => cfg.nominal.pressure.reference = args.pressure_reference.clone(),
        other => {
            return Err(bad(format!(
                "--pressure-reference: `{other}`; use gauge or absolute"
            )))
        }
    }
    defects(args, &mut cfg)?;
    let split = |v: &[String]| -> Vec<String> {
        v.iter()
            .flat_map(|t| t.split(';'))
            .map(str::trim)
            .filter(|t| !t.is_empty())
            .map(String::from)
            .collect()
    };
    cfg.force_terms = split(&args.force_term);
    cfg.pressure_terms = split(&args.pressure_term);
    sysid::synth::force_terms::ForceTerms::compile(&cfg.force_terms)?;
    sysid::synth::force_terms::ForceTerms::compile_as("--pressure-term", &cfg.pressure_terms)?;
    if let Some(p0) = args.ambient {
        if !(p0.is_finite() && p0 > 0.0) {
            return Err(bad(format!(
                "--ambient: expected a positive pressure in kPa, found {p0}"
            )));
        }
        cfg.truth.p0_kpa = p0;
        cfg.nominal.ambient.pressure_kpa = p0;
    }
    if let Some(path) = &args.plan {
        sysid::plan::TestPlan::load(path)?.apply(&mut cfg);
    }
    Ok(cfg)
}

/// `--kinds pump,actuator,...`: each kind once, in the order given.
fn kinds(list: &str) -> anyhow::Result<Vec<Kind>> {
    let mut out = Vec::new();
    for k in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let kind = Kind::ALL
            .into_iter()
            .find(|x| x.name() == k)
            .ok_or_else(|| {
                bad(format!(
                    "--kinds: unknown kind `{k}`; the kinds are pump, actuator, transient"
                ))
            })?;
        if !out.contains(&kind) {
            out.push(kind);
        }
    }
    Ok(out)
}

/// `--rig KEY=VALUE,...`: the true rig's values.
fn rig(list: &str, cfg: &mut SynthConfig) -> anyhow::Result<()> {
    for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (k, v) = item
            .split_once('=')
            .ok_or_else(|| bad(format!("--rig: expected KEY=VALUE, found `{item}`")))?;
        let v: f64 = v
            .trim()
            .parse()
            .map_err(|_| bad(format!("--rig: `{item}`: not a number")))?;
        cfg.truth
            .set(k, v)
            .map_err(|e| bad(format!("--rig: {e}")))?;
    }
    Ok(())
}

/// The test plan of the flags: the pump's runs (speeds and start pressures), its target,
/// the sampling rate, and the actuator's and transient's pressures, each checked with
/// the flag named (the simulator checks its plan too, but cannot name the flag).
fn runs(args: &Args, cfg: &mut SynthConfig) -> anyhow::Result<()> {
    let speeds = numbers(&args.pump_speeds, "--pump-speeds")?;
    let starts = numbers(&args.pump_start, "--pump-start")?;
    if starts.len() != 1 && starts.len() != speeds.len() {
        return Err(bad(format!(
            "--pump-start: give one pressure or one per speed ({} speeds, {} pressures)",
            speeds.len(),
            starts.len()
        )));
    }
    cfg.pump.runs = speeds
        .iter()
        .enumerate()
        .map(|(i, s)| synth::PumpRun {
            speed_mm_s: *s,
            p_start_kpa: starts[i.min(starts.len() - 1)],
        })
        .collect();
    cfg.pump.target_kpa = args.pump_target;
    cfg.pump.sample_hz = args.instron_hz;
    cfg.pump.start_in_motion_mm = args.pump_start_in_motion;
    cfg.actuator.sample_hz = args.instron_hz;
    cfg.actuator.p_t0_kpa = numbers(&args.actuator_pressures, "--actuator-pressures")?;
    let actuator_speeds = numbers(&args.actuator_speeds, "--actuator-speeds")?;
    let n_actuator = cfg.actuator.p_t0_kpa.len();
    match actuator_speeds.as_slice() {
        [one] => cfg.actuator.speed_mm_s = *one,
        many if many.len() == n_actuator => {
            cfg.actuator.speed_mm_s = many[0];
            cfg.actuator.speeds_mm_s = many.to_vec();
        }
        many => {
            return Err(bad(format!(
                "--actuator-speeds: give one speed or one per pressure ({n_actuator} pressures, {} speeds)",
                many.len()
            )))
        }
    }
    cfg.transient.p_t0_kpa = numbers(&args.transient_pressures, "--transient-pressures")?;
    let check = |v: &[f64], what: &str, ok: fn(f64) -> bool, want: &str| match v
        .iter()
        .find(|x| !ok(**x))
    {
        Some(x) => Err(bad(format!("{what}: expected {want}, found {x}"))),
        None => Ok(()),
    };
    check(&speeds, "--pump-speeds", |x| x > 0.0, "speeds above 0 mm/s")?;
    let above_0_mm_s = "speeds above 0 mm/s";
    check(
        &actuator_speeds,
        "--actuator-speeds",
        |x| x > 0.0,
        above_0_mm_s,
    )?;
    check(
        &[args.instron_hz],
        "--instron-hz",
        |x| x > 0.0,
        "a rate above 0 Hz",
    )?;
    let (at_least_0, above_0) = ("gauge pressures >= 0 kPa", "gauge pressures above 0 kPa");
    check(&starts, "--pump-start", |x| x >= 0.0, at_least_0)?;
    let actuator = &cfg.actuator.p_t0_kpa;
    check(actuator, "--actuator-pressures", |x| x >= 0.0, at_least_0)?;
    let transient = &cfg.transient.p_t0_kpa;
    check(transient, "--transient-pressures", |x| x > 0.0, above_0)
}

/// `--offset N`: the catalogue's `load-cell-offset` on the force of every kind, as
/// `--effects load-cell-offset=N` sets it (one code path for the physics).
fn offset(args: &Args, cfg: &mut SynthConfig) -> anyhow::Result<()> {
    if !args.offset.is_finite() {
        return Err(bad(format!(
            "--offset: expected newtons, found {}",
            args.offset
        )));
    }
    if args.offset == 0.0 {
        return Ok(());
    }
    let set = cfg.effects.contains_key(&Effect::LoadCellOffset)
        || cfg
            .kind_effects
            .values()
            .any(|m| m.contains_key(&Effect::LoadCellOffset));
    if set {
        return Err(bad("--offset and --effects load-cell-offset both set the load-cell offset; give one (--effects load-cell-offset=F_off:P_off also sets the pressure offset)".into()));
    }
    cfg.effects
        .insert(Effect::LoadCellOffset, vec![args.offset]);
    Ok(())
}

/// The measurement defects of `--spikes` and `--decimal-slip`.
fn defects(args: &Args, cfg: &mut SynthConfig) -> anyhow::Result<()> {
    use sysid::synth::defects::DecimalSlip;
    offset(args, cfg)?;
    let d = &mut cfg.defects;
    if let Some(spec) = &args.spikes {
        let parsed = spec.split_once(':').and_then(|(n, a)| {
            Some((
                n.trim().parse::<usize>().ok()?,
                a.trim().parse::<f64>().ok()?,
            ))
        });
        let Some((n, a)) = parsed.filter(|(_, a)| a.is_finite()) else {
            return Err(bad(format!(
                "--spikes: expected COUNT:AMPLITUDE (40:3.0), found `{spec}`"
            )));
        };
        (d.spikes, d.spike_n) = (n, a);
    }
    let counts = [
        (Kind::Pump, cfg.pump.runs.len()),
        (Kind::Actuator, cfg.actuator.p_t0_kpa.len()),
        (Kind::Transient, cfg.transient.p_t0_kpa.len()),
    ];
    let names: Vec<(String, Kind)> = counts
        .iter()
        .filter(|(k, _)| cfg.kinds.contains(k))
        .flat_map(|(k, n)| (1..=*n).map(move |i| (format!("{}_{i:02}", k.name()), *k)))
        .collect();
    for spec in &args.decimal_slip {
        let parts: Vec<&str> = spec.split(':').map(str::trim).collect();
        let usage = || {
            bad(format!(
                "--decimal-slip: expected LOG:LINE:ROWS[:CHANNEL] (pump_01:400:3), found `{spec}`"
            ))
        };
        let (log, line, rows) = match parts[..] {
            [log, line, rows, ..] if parts.len() <= 4 => (
                log,
                line.parse::<usize>().map_err(|_| usage())?,
                rows.parse::<usize>().map_err(|_| usage())?,
            ),
            _ => return Err(usage()),
        };
        let Some((_, kind)) = names.iter().find(|(n, _)| n == log) else {
            let known: Vec<&str> = names.iter().map(|(n, _)| n.as_str()).collect();
            return Err(bad(format!(
                "--decimal-slip: no log `{log}` in this data set; its logs are {}",
                known.join(", ")
            )));
        };
        let channel = match parts.get(3).copied() {
            None if *kind == Kind::Transient => "load",
            None => "extension",
            Some(c @ ("extension" | "load" | "pressure")) => c,
            Some(other) => {
                return Err(bad(format!(
                    "--decimal-slip: channel `{other}`; use extension, load or pressure"
                )))
            }
        };
        if *kind == Kind::Transient && channel == "extension" {
            return Err(bad(
                "--decimal-slip: transient logs have no extension channel".into(),
            ));
        }
        d.decimal_slips.push(DecimalSlip {
            log: log.to_string(),
            line,
            rows,
            channel: channel.to_string(),
        });
    }
    Ok(())
}

/// Run `sysid synth`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let cfg = config(&args)?;
    let started = std::time::Instant::now();
    let truth = synth::write_with(&cfg, &args.out, WriteOptions { force: args.force })
        .with_context(|| format!("writing {}", args.out.display()))?;
    let secs = started.elapsed().as_secs_f64();
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "wrote {} logs to {} in {secs:.2} s",
        truth.logs.len(),
        args.out.display()
    );
    for kind in Kind::ALL {
        let logs: Vec<_> = truth.logs.iter().filter(|l| l.kind == kind).collect();
        if logs.is_empty() {
            continue;
        }
        let rows: usize = logs.iter().map(|l| l.rows).sum();
        let on = truth
            .effects
            .get(&kind)
            .map(|m| m.keys().map(|e| e.name()).collect::<Vec<_>>().join(", "))
            .unwrap_or_default();
        let on = Some(on).filter(|on| !on.is_empty());
        let on = on.unwrap_or_else(|| "none (baseline)".into());
        let _ = writeln!(
            s,
            "  {:<9} {} logs, {rows} rows, in {}/; effects: {on}",
            kind.name(),
            logs.len(),
            kind.subdir()
        );
    }
    if let Some(d) = &truth.defects {
        let mut parts = Vec::new();
        if d.spikes > 0 {
            parts.push(format!("{} glitches of ±{} N per log", d.spikes, d.spike_n));
        }
        for x in &d.decimal_slips {
            parts.push(format!(
                "{} lines {}-{} {} x10",
                x.log,
                x.line,
                x.line + x.rows.saturating_sub(1),
                x.channel
            ));
        }
        let _ = writeln!(s, "  measurement defects: {}", parts.join("; "));
    }
    if !truth.force_terms.is_empty() {
        let _ = writeln!(
            s,
            "  hidden force terms (pump, actuator, transient): {}",
            truth.force_terms.join("; ")
        );
    }
    if !truth.pressure_terms.is_empty() {
        let _ = writeln!(
            s,
            "  hidden tank-pressure terms (pump, actuator): {}",
            truth.pressure_terms.join("; ")
        );
    }
    let _ = writeln!(
        s,
        "  rig.toml (nominal rig) and truth.json (the true rig, effects, per-log truth)"
    );
    super::print(&s)?;
    Ok(ExitCode::SUCCESS)
}
