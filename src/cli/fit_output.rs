//! What every `fit-*` command prints: the `--json` object of the issues, or a table.

use sysid::modelfile::ModelFile;

/// The `--json` object: `{"model_file", "kind", "model", "effects", "all_effects", "rmse",
/// "noise_floor", "parameters", ...}`; `all_effects` is the model file's list, every effect
/// as `{"name", "source": "catalogue" | "user"}` (a user effect with its `"file"` too).
pub fn fit_json(path: &std::path::Path, m: &ModelFile) -> serde_json::Value {
    let mut params = serde_json::Map::new();
    let u = m.uncertainty.as_ref();
    for (k, p) in &m.parameters {
        let iv = u.and_then(|u| u.intervals.get(k));
        params.insert(
            k.clone(),
            serde_json::json!({
                "value": p.value, "stderr": p.stderr, "unit": p.unit,
                "interval": [iv.and_then(|i| i.lo), iv.and_then(|i| i.hi)],
                "at_bound": iv.is_some_and(|i| i.at_bound),
            }),
        );
    }
    serde_json::json!({
        "model_file": path.display().to_string(),
        "kind": m.kind.name(),
        "model": m.model,
        "effects": effect_names(m),
        "all_effects": m.effect_entries(),
        "rmse": m.metrics.rmse,
        "noise_floor": m.metrics.noise_floor,
        "bic": m.metrics.bic,
        "n_samples": m.metrics.n_samples,
        "n_params": m.metrics.n_params,
        "parameters": params,
        "derived": derived_json(m),
        "parent": m.parent,
        "version": m.version,
        "excluded": m.excluded,
        "correlation": u.map(|u| &u.correlation),
        "confounded": u.map(|u| u.confounded.as_slice()).unwrap_or_default(),
        "interval_method": u.map(|u| u.method.as_str()),
        "interval_note": u.and_then(|u| u.note.as_deref()),
    })
}

/// The parameters derived from the fitted ones (a transient's omega_n and zeta), by name.
pub fn derived(
    m: &ModelFile,
) -> std::collections::BTreeMap<String, sysid::modelfile::extra::Derived> {
    m.transient_extra().map(|e| e.derived).unwrap_or_default()
}

/// [`derived`] as `--json` gives it: null when there are none.
fn derived_json(m: &ModelFile) -> serde_json::Value {
    let d = derived(m);
    if d.is_empty() {
        serde_json::Value::Null
    } else {
        serde_json::to_value(d).expect("derived serialises")
    }
}

/// A value with four decimals, or five significant digits below 1 (0.0029625).
fn digits(v: f64) -> String {
    let places = if v != 0.0 && v.abs() < 1.0 {
        (4 - v.abs().log10().floor() as i32).clamp(4, 12) as usize
    } else {
        4
    };
    format!("{v:.places$}")
}

/// A 95 % interval for people: `[lo, hi]`, an open end said as `unbounded`.
fn interval_text(m: &ModelFile, name: &str) -> String {
    let Some(iv) = m.uncertainty.as_ref().and_then(|u| u.intervals.get(name)) else {
        return String::new();
    };
    let (lo, hi) = m.physical_bounds(name).unwrap_or((f64::NAN, f64::NAN));
    // an end on the physical bound says so: the data alone would go further
    let end = |e: Option<f64>, b: f64| match e {
        None => "unbounded".to_string(),
        Some(v) if v == b => format!("{} (bound)", digits(v)),
        Some(v) => digits(v),
    };
    let at = if iv.at_bound { "  at bound" } else { "" };
    format!("[{}, {}]{at}", end(iv.lo, lo), end(iv.hi, hi))
}

/// The method of the intervals and the confounded parameters, in words.
fn uncertainty_text(m: &ModelFile) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let Some(u) = &m.uncertainty else {
        return s;
    };
    let _ = writeln!(s);
    let _ = write!(s, "  95 % intervals: {}", u.method);
    if let Some(n) = &u.note {
        let _ = write!(s, " ({n})");
    }
    let _ = writeln!(s);
    s.push_str(&confounded_text(&u.confounded));
    s
}

/// One line per confounded pair or flat direction (`fit-*`, `compare`, `diagnose`).
pub fn confounded_text(c: &[sysid::fit::uncertainty::Confounding]) -> String {
    c.iter()
        .map(|c| format!("  confounded: {}\n", c.meaning))
        .collect()
}

/// The catalogue's effects and then the user effects of a model file, by name.
pub fn effect_names(m: &ModelFile) -> Vec<String> {
    let mut v: Vec<String> = m.effects.iter().map(|e| e.name().to_string()).collect();
    v.extend(sysid::effect_file::record::names(m));
    v
}

/// The same as a table for people.
pub fn fit_table(path: &std::path::Path, m: &ModelFile) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let names = effect_names(m);
    let effects = if names.is_empty() {
        "none".to_string()
    } else {
        names.join(", ")
    };
    let _ = writeln!(
        s,
        "{} model `{}`, effects: {effects}",
        m.kind.name(),
        m.model
    );
    let _ = writeln!(s, "written to {}", path.display());
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "  {:<10} {:>14} {:>12}  {:<8} {}",
        "parameter", "value", "stderr", "unit", "95 % interval"
    );
    for (k, p) in &m.parameters {
        let _ = writeln!(
            s,
            "  {:<10} {:>14.6} {:>12.3e}  {:<8} {}",
            k,
            p.value,
            p.stderr,
            p.unit,
            interval_text(m, k)
        );
    }
    for (k, d) in derived(m) {
        let (x, se, u) = (d.value, d.stderr, &d.unit);
        let _ = writeln!(s, "  {:<10} {:>14.6} {:>12.3e}  {} (derived)", k, x, se, u);
    }
    let _ = writeln!(s);
    let r = &m.metrics;
    let _ = write!(
        s,
        "  RMSE force {:.4} N (noise floor {:.4} N)",
        r.rmse.force_n, r.noise_floor.force_n
    );
    if let (Some(p), Some(f)) = (r.rmse.pressure_kpa, r.noise_floor.pressure_kpa) {
        let _ = write!(s, ", tank pressure {p:.4} kPa (noise floor {f:.4} kPa)");
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "  BIC {:.1} over {} samples, {} free parameters",
        r.bic, r.n_samples, r.n_params
    );
    if !r.regimes.is_empty() {
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "  {:<22} {:>8} {:>12} {:>12}",
            "regime", "samples", "RMSE (N)", "mean (N)"
        );
        for g in &r.regimes {
            let _ = writeln!(
                s,
                "  {:<22} {:>8} {:>12.4} {:>12.4}",
                g.name, g.n, g.rmse_force_n, g.mean_force_n
            );
        }
    }
    s.push_str(&uncertainty_text(m));
    let left_out = super::flagged::excluded_table(&m.excluded);
    if !left_out.is_empty() {
        let _ = writeln!(s);
        s.push_str(&left_out);
    }
    s
}

/// Write a fitted model as the next version in `out`, unless a parameter ended outside
/// its physical bounds (an effect the data do not hold often fits a little below zero):
/// such a file would fail `validate`, so it is refused with what went wrong (exit 1).
pub fn write_model(
    file: &mut ModelFile,
    out: &std::path::Path,
) -> anyhow::Result<std::path::PathBuf> {
    let failures = sysid::validate::check_parameters(std::path::Path::new("the fit"), file);
    if !failures.is_empty() {
        let what: Vec<String> = failures.iter().map(|f| f.what.clone()).collect();
        return Err(sysid::Error::NoConvergence(format!(
            "the fit ended outside the physical range, so no model file was written: {}; an effect the data do not hold fits to an unphysical value (`sysid diagnose` on the parent says which effects the data support)",
            what.join("; ")
        ))
        .into());
    }
    Ok(file.write_new(out)?)
}

/// The end of every `fit-*` command: record the loss in the model file, write it as the
/// next version in `out` (refused outside the physical range), and print it.
pub fn finish(
    mut file: ModelFile,
    loss: &super::loss::LossArg,
    out: &std::path::Path,
    json: bool,
) -> anyhow::Result<std::process::ExitCode> {
    loss.record(&mut file)?;
    let path = write_model(&mut file, out)?;
    print_fit(&path, &file, json)?;
    Ok(std::process::ExitCode::SUCCESS)
}

/// Print a fit result as `--json` or a table.
pub fn print_fit(path: &std::path::Path, m: &ModelFile, json: bool) -> anyhow::Result<()> {
    if json {
        super::print_json(&fit_json(path, m))
    } else {
        super::print(&fit_table(path, m))
    }
}
