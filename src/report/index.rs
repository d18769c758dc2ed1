//! `reports/index.html`: one self-contained page (no external assets; opens straight from
//! disk) with every model file under `fits/<kind>/vNNNN.json`: its effects, parent,
//! parameters with standard errors and units, metrics, the SVG figures `sysid report`
//! drew for it (`reports/<kind>-vNNNN/*.svg`) and each kind's history ladder
//! (`reports/<kind>-history.svg`). Figures are linked by relative paths, so the folder
//! can be moved or zipped whole.

use crate::dataset::Kind;
use crate::files::write_atomic;
use crate::modelfile::{versions, ModelFile};
use crate::{Error, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const CSS: &str = "body{font-family:system-ui,sans-serif;margin:2em auto;max-width:70em;padding:0 1em;color:#222;line-height:1.4}
h1{font-size:1.6em}h2{border-bottom:2px solid #ccc;padding-bottom:.2em;margin-top:2em}h3{margin-bottom:.3em}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ddd;padding:.2em .6em;text-align:left}
th{background:#f4f4f4}td.num{text-align:right;font-variant-numeric:tabular-nums}
.model{border:1px solid #ddd;border-radius:6px;padding:.5em 1em;margin:1em 0}
.muted{color:#666;font-size:.9em}.bad{color:#a00}.figs img{max-width:100%;border:1px solid #eee;margin:.3em 0}
code{background:#f4f4f4;padding:0 .2em}";

/// Escape text for HTML content and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// A relative path as a URL: `/`-separated, every byte outside the unreserved set percent-encoded.
fn url(parts: &[&str]) -> String {
    parts
        .iter()
        .map(|p| {
            p.bytes()
                .map(|b| {
                    if b.is_ascii_alphanumeric() || b"-._~".contains(&b) {
                        (b as char).to_string()
                    } else {
                        format!("%{b:02X}")
                    }
                })
                .collect::<String>()
        })
        .collect::<Vec<_>>()
        .join("/")
}

/// A number with `digits` significant digits; a dash when not finite.
fn sig(v: f64, digits: usize) -> String {
    if !v.is_finite() {
        return "&mdash;".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let mag = v.abs().log10().floor() as i32;
    if (-3..6).contains(&mag) {
        let decimals = (digits as i32 - 1 - mag).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.prec$e}", prec = digits.saturating_sub(1))
    }
}

/// The SVG files in a folder, sorted by name (none when it does not exist).
fn svgs(dir: &Path) -> Result<Vec<String>> {
    if !dir.is_dir() {
        return Ok(vec![]);
    }
    let mut out = vec![];
    for e in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let name = e
            .map_err(|e| Error::io(dir, e))?
            .file_name()
            .to_string_lossy()
            .into_owned();
        if name.ends_with(".svg") {
            out.push(name);
        }
    }
    out.sort();
    Ok(out)
}

fn model_section(html: &mut String, m: &ModelFile, path: &Path, reports_dir: &Path) -> Result<()> {
    let stem = format!("{}-v{:04}", m.kind.name(), m.version);
    let effects = m.effects_label();
    let _ = write!(
        html,
        "<div class=\"model\" id=\"{id}\"><h3>{kind} v{v:04} &middot; {model}</h3>\n<p>effects: <b>{effects}</b><br>parent: {parent}<br><span class=\"muted\">{path} &middot; written {created} by sysid {tool}</span></p>\n",
        id = escape(&stem),
        kind = escape(m.kind.name()),
        v = m.version,
        model = escape(&m.model),
        effects = escape(&effects),
        parent = m.parent.as_deref().map(escape).unwrap_or_else(|| "none".into()),
        path = escape(&path.display().to_string()),
        created = escape(&m.created),
        tool = escape(&m.tool_version),
    );
    html.push_str(
        "<table><tr><th>parameter</th><th>value</th><th>std. error</th><th>unit</th></tr>\n",
    );
    for (name, p) in &m.parameters {
        let _ = writeln!(
            html,
            "<tr><td><code>{}</code></td><td class=\"num\">{}</td><td class=\"num\">{}</td><td>{}</td></tr>",
            escape(name),
            sig(p.value, 6),
            sig(p.stderr, 2),
            escape(&p.unit)
        );
    }
    html.push_str("</table>\n");
    if !m.nuisance.is_empty() {
        let _ = writeln!(html, "<p class=\"muted\">{} per-log parameters (initial pressures, ...) are in the model file.</p>", m.nuisance.len());
    }
    let mt = &m.metrics;
    let opt = |v: Option<f64>| v.map(|v| sig(v, 4)).unwrap_or_else(|| "&mdash;".into());
    let _ = writeln!(
        html,
        "<table><tr><th></th><th>force (N)</th><th>pressure (kPa)</th></tr>\n<tr><td>RMSE</td><td class=\"num\">{}</td><td class=\"num\">{}</td></tr>\n<tr><td>noise floor</td><td class=\"num\">{}</td><td class=\"num\">{}</td></tr></table>\n<p>BIC {} &middot; &chi;&sup2; {} &middot; {} samples &middot; {} parameters{}</p>",
        sig(mt.rmse.force_n, 4),
        opt(mt.rmse.pressure_kpa),
        sig(mt.noise_floor.force_n, 4),
        opt(mt.noise_floor.pressure_kpa),
        sig(mt.bic, 6),
        sig(mt.chi2, 6),
        mt.n_samples,
        mt.n_params,
        if mt.solver.is_empty() { String::new() } else { format!(" &middot; <span class=\"muted\">{}</span>", escape(&mt.solver)) },
    );
    if !mt.regimes.is_empty() {
        html.push_str("<table><tr><th>regime</th><th>samples</th><th>RMSE force (N)</th><th>mean residual (N)</th></tr>\n");
        for r in &mt.regimes {
            let _ = writeln!(html, "<tr><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td></tr>", escape(&r.name), r.n, sig(r.rmse_force_n, 4), sig(r.mean_force_n, 3));
        }
        html.push_str("</table>\n");
    }
    if !m.data.is_empty() {
        html.push_str("<p class=\"muted\">data: ");
        let list: Vec<String> = m
            .data
            .iter()
            .map(|d| {
                format!(
                    "{} ({} rows, sha256 {})",
                    escape(&d.path),
                    d.rows,
                    escape(d.sha256.get(..12).unwrap_or(&d.sha256))
                )
            })
            .collect();
        html.push_str(&list.join("; "));
        html.push_str("</p>\n");
    }
    if reports_dir.join(&stem).join("index.html").is_file() {
        let _ = writeln!(
            html,
            "<p><a href=\"{}\">the model's own report page</a></p>",
            escape(&url(&[&stem, "index.html"]))
        );
    }
    let figs = svgs(&reports_dir.join(&stem))?;
    if figs.is_empty() {
        let _ = writeln!(
            html,
            "<p class=\"muted\">no figures yet: <code>sysid report {}</code></p>",
            escape(&path.display().to_string())
        );
    } else {
        html.push_str("<div class=\"figs\">\n");
        for f in figs {
            let _ = writeln!(html, "<figure><img src=\"{}\" alt=\"{}\"><figcaption class=\"muted\">{}</figcaption></figure>", escape(&url(&[&stem, &f])), escape(&f), escape(&f));
        }
        html.push_str("</div>\n");
    }
    html.push_str("</div>\n");
    Ok(())
}

/// Write `reports_dir/index.html` for every model file under `fits_dir/<kind>/`; returns
/// its path. A model file that cannot be read is listed with the reason, not fatal.
pub fn write_index(reports_dir: &Path, fits_dir: &Path) -> Result<PathBuf> {
    let mut body = String::new();
    let mut toc = String::new();
    let mut count = 0;
    for kind in [Kind::Pump, Kind::Actuator, Kind::Transient] {
        let files = versions(&fits_dir.join(kind.name()))?;
        let history = format!("{}-history.svg", kind.name());
        let has_history = reports_dir.join(&history).is_file();
        if files.is_empty() && !has_history {
            continue;
        }
        let _ = writeln!(
            body,
            "<h2 id=\"{k}\">{k} <span class=\"muted\">({} model file{})</span></h2>",
            files.len(),
            if files.len() == 1 { "" } else { "s" },
            k = kind.name()
        );
        let _ = write!(toc, "<li><a href=\"#{k}\">{k}</a>:", k = kind.name());
        if has_history {
            let _ = writeln!(body, "<h3>history</h3><div class=\"figs\"><img src=\"{}\" alt=\"{} history ladder\"></div>", escape(&url(&[&history])), kind.name());
        }
        // newest first: the one the controller loads is on top
        for (v, path) in files.into_iter().rev() {
            count += 1;
            match ModelFile::load(&path) {
                Ok(m) => {
                    let _ = write!(
                        toc,
                        " <a href=\"#{k}-v{v:04}\">v{v:04}</a>",
                        k = kind.name()
                    );
                    model_section(&mut body, &m, &path, reports_dir)?;
                }
                Err(e) => {
                    let _ = write!(toc, " <span class=\"bad\">v{v:04}</span>");
                    let _ = writeln!(body, "<div class=\"model bad\" id=\"{}-v{v:04}\"><h3>{} v{v:04}</h3><p>could not be read: {}</p></div>", kind.name(), kind.name(), escape(&e.to_string()));
                }
            }
        }
        toc.push_str("</li>\n");
    }
    let mut html = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>sysid models</title>\n<style>{CSS}</style></head><body>\n<h1>sysid models</h1>\n<p class=\"muted\">{count} model files under {} &middot; page written {}</p>\n",
        escape(&fits_dir.display().to_string()),
        crate::modelfile::now_rfc3339()
    );
    if count == 0 {
        html.push_str(
            "<p>No model files yet: fit one, e.g. <code>sysid fit-pump data/</code>.</p>\n",
        );
    } else {
        let _ = writeln!(html, "<ul>{toc}</ul>");
    }
    html.push_str(&body);
    html.push_str("</body></html>\n");
    let path = reports_dir.join("index.html");
    write_atomic(&path, html.as_bytes())?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Effect;
    use crate::modelfile::Param;
    use crate::rig::RawRig;

    #[test]
    fn the_page_shows_every_model_its_figures_and_escapes_text() {
        let dir = tempfile::tempdir().unwrap();
        let (fits, reports) = (dir.path().join("fits"), dir.path().join("reports"));
        let mut a = ModelFile::new(Kind::Pump, "boyle", vec![], RawRig::default());
        a.parameters.insert(
            "V_t".into(),
            Param {
                value: 201.25,
                stderr: 0.75,
                unit: "mL",
            }
            .into(),
        );
        a.metrics.rmse.force_n = 1.234;
        a.metrics.bic = 5678.0;
        let p1 = a.write_new(&fits).unwrap();
        let mut b = ModelFile::new(
            Kind::Pump,
            "<script>",
            vec![Effect::SealFriction],
            RawRig::default(),
        );
        b.parameters.insert(
            "F_c".into(),
            Param {
                value: 1.5,
                stderr: f64::NAN,
                unit: "N",
            }
            .into(),
        );
        b.parent = Some(p1.display().to_string());
        b.write_new(&fits).unwrap();
        std::fs::create_dir_all(reports.join("pump-v0001")).unwrap();
        std::fs::write(reports.join("pump-v0001/force vs d.svg"), "<svg/>").unwrap();
        std::fs::write(reports.join("pump-history.svg"), "<svg/>").unwrap();
        let page = write_index(&reports, &fits).unwrap();
        assert_eq!(page, reports.join("index.html"));
        let html = std::fs::read_to_string(&page).unwrap();
        for want in [
            "pump v0001",
            "pump v0002",
            "201.250",
            "0.75",
            "mL",
            "1.234",
            "5678.00",
            "seal-friction",
            "&lt;script&gt;",
            "src=\"pump-v0001/force%20vs%20d.svg\"",
            "src=\"pump-history.svg\"",
            "&mdash;",
        ] {
            assert!(html.contains(want), "missing {want}");
        }
        assert!(!html.contains("<script>"), "unescaped model name");
        // self-contained: nothing fetched from elsewhere
        assert!(!html.contains("http://") && !html.contains("https://") && !html.contains("<link"));
        // every image it names exists beside it
        for src in html
            .split("src=\"")
            .skip(1)
            .map(|s| &s[..s.find('"').unwrap()])
        {
            let p = reports.join(src.replace("%20", " "));
            assert!(p.is_file(), "{src}");
        }
        // the newest version first
        assert!(html.find("id=\"pump-v0002\"").unwrap() < html.find("id=\"pump-v0001\"").unwrap());
    }

    #[test]
    fn an_unreadable_file_is_listed_not_fatal_and_no_models_says_so() {
        let dir = tempfile::tempdir().unwrap();
        let (fits, reports) = (dir.path().join("fits"), dir.path().join("reports"));
        let html = std::fs::read_to_string(write_index(&reports, &fits).unwrap()).unwrap();
        assert!(html.contains("No model files yet"));
        std::fs::create_dir_all(fits.join("actuator")).unwrap();
        std::fs::write(fits.join("actuator/v0001.json"), "{ not json").unwrap();
        let html = std::fs::read_to_string(write_index(&reports, &fits).unwrap()).unwrap();
        assert!(
            html.contains("could not be read") && html.contains("actuator v0001"),
            "{html}"
        );
    }

    #[test]
    fn numbers_read_well() {
        assert_eq!(sig(201.25, 6), "201.250");
        assert_eq!(sig(0.000123456, 3), "1.23e-4");
        assert_eq!(sig(-1.5, 2), "-1.5");
        assert_eq!(sig(f64::NAN, 3), "&mdash;");
        assert_eq!(url(&["a b", "c&d.svg"]), "a%20b/c%26d.svg");
    }
}
