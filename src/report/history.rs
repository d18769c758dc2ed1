//! The error waterfall of `sysid history`: one bar per model version, its RMSE, with the
//! noise floor as a line, so a user sees the error fall as effects are added.

use super::figure::{color, draw_legend};
use crate::files::write_atomic;
use crate::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// One rung of the ladder.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Rung {
    /// "v0003"
    pub label: String,
    /// effects, comma-separated ("baseline" when none)
    pub effects: String,
    /// training force RMSE, N
    pub rmse: f64,
    /// force RMSE on another data set (`history --data`), N, when measured
    pub heldout: Option<f64>,
}

/// Draw the waterfall to an SVG string.
pub fn waterfall_svg(title: &str, rungs: &[Rung], noise_floor: f64) -> Result<String> {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (900, 520)).into_drawing_area();
        let e = |x: &dyn std::fmt::Display| Error::Data(format!("drawing the waterfall: {x}"));
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let top = rungs
            .iter()
            .flat_map(|r| [Some(r.rmse), r.heldout])
            .flatten()
            .fold(noise_floor, f64::max)
            * 1.15;
        let n = rungs.len().max(1);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(70)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..n as f64, 0.0..top.max(1e-9))
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .y_desc("force RMSE (N)")
            .x_desc("model version and its effects")
            .draw()
            .map_err(|x| e(&x))?;
        chart
            .draw_series(rungs.iter().enumerate().map(|(i, r)| {
                let y = r.rmse.max(r.heldout.unwrap_or(0.0));
                Text::new(
                    format!("{} {}", r.label, r.effects),
                    (i as f64 + 0.1, y + 0.03 * top),
                    ("sans-serif", 13),
                )
            }))
            .map_err(|x| e(&x))?;
        let train = color(1);
        chart
            .draw_series(rungs.iter().enumerate().map(|(i, r)| {
                Rectangle::new(
                    [(i as f64 + 0.15, 0.0), (i as f64 + 0.5, r.rmse)],
                    train.filled(),
                )
            }))
            .map_err(|x| e(&x))?
            .label("training RMSE")
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], train.filled()));
        let held = color(4);
        if rungs.iter().any(|r| r.heldout.is_some()) {
            chart
                .draw_series(rungs.iter().enumerate().filter_map(|(i, r)| {
                    r.heldout.map(|h| {
                        Rectangle::new([(i as f64 + 0.5, 0.0), (i as f64 + 0.85, h)], held.filled())
                    })
                }))
                .map_err(|x| e(&x))?
                .label("RMSE on the --data set")
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], held.filled()));
        }
        let nf = color(2);
        chart
            .draw_series(LineSeries::new(
                vec![(0.0, noise_floor), (n as f64, noise_floor)],
                nf.stroke_width(2),
            ))
            .map_err(|x| e(&x))?
            .label(format!("noise floor {noise_floor:.3} N"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], nf.stroke_width(2)));
        draw_legend(&mut chart).map_err(|x| e(&x))?;
        root.present().map_err(|x| e(&x))?;
    }
    Ok(out)
}

/// Draw the waterfall into `path`.
pub fn write_waterfall(path: &Path, title: &str, rungs: &[Rung], noise_floor: f64) -> Result<()> {
    write_atomic(path, waterfall_svg(title, rungs, noise_floor)?.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ladder_draws_with_its_labels() {
        let rungs = vec![
            Rung {
                label: "v0001".into(),
                effects: "baseline".into(),
                rmse: 1.2,
                heldout: Some(1.3),
            },
            Rung {
                label: "v0002".into(),
                effects: "seal-friction".into(),
                rmse: 0.06,
                heldout: Some(0.061),
            },
        ];
        let svg = waterfall_svg("pump", &rungs, 0.05).unwrap();
        assert!(svg.contains("v0002 seal-friction") && svg.contains("noise floor"));
    }
}
