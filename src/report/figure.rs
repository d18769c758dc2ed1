//! One chart: labelled axes, a legend, series drawn as lines or dots, and shaded bands
//! beneath them (a model's uncertainty band).

use crate::{Error, Result};
use plotters::coord::CoordTranslate;
use plotters::drawing::DrawingAreaErrorKind;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// a polyline through the points in order (NaN breaks the line)
    Line,
    /// a small dot per point
    Dots,
}

/// One named series.
#[derive(Debug, Clone)]
pub struct Series {
    /// legend text
    pub name: String,
    /// (x, y) points
    pub points: Vec<(f64, f64)>,
    /// line or dots
    pub style: Style,
    /// palette index (0: dark grey for data, 1..: distinct colours)
    pub color: usize,
}

impl Series {
    /// A line series.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>, color: usize) -> Series {
        Series {
            name: name.into(),
            points,
            style: Style::Line,
            color,
        }
    }
    /// A dot series.
    pub fn dots(name: impl Into<String>, points: Vec<(f64, f64)>, color: usize) -> Series {
        Series {
            name: name.into(),
            points,
            style: Style::Dots,
            color,
        }
    }
}

/// A shaded band around a curve, drawn beneath the series: for each x, the band's lower
/// and upper ends.
#[derive(Debug, Clone)]
pub struct Shade {
    /// legend text; empty for none (one entry can stand for several shades)
    pub name: String,
    /// (x, lo, hi) in order; a NaN or a turn in the direction of x (the next stroke)
    /// starts a new piece
    pub points: Vec<(f64, f64, f64)>,
    /// palette index, as [`Series::color`]
    pub color: usize,
}

impl Shade {
    /// The polygons of the band, one a piece: the upper ends forward, the lower back.
    fn pieces(&self) -> Vec<Vec<(f64, f64)>> {
        let mut out = vec![];
        let mut run: Vec<(f64, f64, f64)> = vec![];
        let mut dir = 0.0f64;
        let mut close = |run: &mut Vec<(f64, f64, f64)>| {
            if run.len() >= 2 {
                let mut poly: Vec<(f64, f64)> = run.iter().map(|p| (p.0, p.2)).collect();
                poly.extend(run.iter().rev().map(|p| (p.0, p.1)));
                out.push(poly);
            }
            run.clear();
        };
        for &p in &self.points {
            if !(p.0.is_finite() && p.1.is_finite() && p.2.is_finite()) {
                close(&mut run);
                dir = 0.0;
                continue;
            }
            if let Some(last) = run.last().copied() {
                let step = p.0 - last.0;
                if step * dir < 0.0 {
                    close(&mut run);
                    run.push(last);
                    dir = 0.0;
                }
                if step != 0.0 {
                    dir = step.signum();
                }
            }
            run.push(p);
        }
        close(&mut run);
        out
    }
}

/// A chart.
#[derive(Debug, Clone, Default)]
pub struct Figure {
    /// title above the plot
    pub title: String,
    /// x axis label, with unit
    pub x_label: String,
    /// y axis label, with unit
    pub y_label: String,
    /// the series, drawn in order (later on top)
    pub series: Vec<Series>,
    /// horizontal reference lines (y, legend text), e.g. a noise floor
    pub hlines: Vec<(f64, String)>,
    /// shaded bands, drawn beneath the series
    pub shades: Vec<Shade>,
}

/// The palette: data in dark grey, models and regimes in distinct colours.
pub fn color(i: usize) -> RGBColor {
    const P: [RGBColor; 8] = [
        RGBColor(60, 60, 60),
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(23, 190, 207),
    ];
    P[i % P.len()]
}

/// Keep at most `max` points, evenly strided (SVGs of 100k points are slow to open).
pub fn thin<T>(points: Vec<T>, max: usize) -> Vec<T> {
    if points.len() <= max || max == 0 {
        return points;
    }
    let step = points.len().div_ceil(max);
    points.into_iter().step_by(step).collect()
}

impl Figure {
    /// A figure with a title and axis labels.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Figure {
        Figure {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Default::default()
        }
    }

    /// Add the measured points (dots) and the model's curve (a line) of one log,
    /// `"{name} measured"` and `"{name} model"`, in colour `color`.
    pub fn measured_and_model(
        &mut self,
        name: &str,
        measured: Vec<(f64, f64)>,
        model: Vec<(f64, f64)>,
        color: usize,
    ) {
        self.series
            .push(Series::dots(format!("{name} measured"), measured, color));
        self.series
            .push(Series::line(format!("{name} model"), model, color));
    }

    /// Add a series.
    pub fn with(mut self, s: Series) -> Figure {
        self.series.push(s);
        self
    }

    fn bounds(&self) -> ((f64, f64), (f64, f64)) {
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for s in &self.series {
            for &(x, y) in &s.points {
                if x.is_finite() && y.is_finite() {
                    x0 = x0.min(x);
                    x1 = x1.max(x);
                    y0 = y0.min(y);
                    y1 = y1.max(y);
                }
            }
        }
        for (y, _) in &self.hlines {
            y0 = y0.min(*y);
            y1 = y1.max(*y);
        }
        for &(x, lo, hi) in self.shades.iter().flat_map(|s| &s.points) {
            if x.is_finite() && lo.is_finite() && hi.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(lo);
                y1 = y1.max(hi);
            }
        }
        if !x0.is_finite() {
            return ((0.0, 1.0), (0.0, 1.0));
        }
        let pad = |a: f64, b: f64| {
            let w = (b - a).abs().max(1e-9 * a.abs().max(1.0));
            (a - 0.04 * w, b + 0.04 * w)
        };
        (pad(x0, x1), pad(y0, y1))
    }

    /// Render to an SVG string of `w` x `h` pixels.
    pub fn to_svg(&self, w: u32, h: u32) -> Result<String> {
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, (w, h)).into_drawing_area();
            let e =
                |e: &dyn std::fmt::Display| Error::Data(format!("drawing \"{}\": {e}", self.title));
            root.fill(&WHITE).map_err(|x| e(&x))?;
            let ((x0, x1), (y0, y1)) = self.bounds();
            let mut chart = ChartBuilder::on(&root)
                .caption(&self.title, ("sans-serif", 18))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(64)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(|x| e(&x))?;
            chart
                .configure_mesh()
                .x_desc(&self.x_label)
                .y_desc(&self.y_label)
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(|x| e(&x))?;
            for shade in &self.shades {
                let c = color(shade.color);
                let fill = c.mix(0.25).filled();
                let ann = chart
                    .draw_series(shade.pieces().into_iter().map(|p| Polygon::new(p, fill)))
                    .map_err(|x| e(&x))?;
                if !shade.name.is_empty() {
                    ann.label(&shade.name).legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 18, y + 5)], c.mix(0.25).filled())
                    });
                }
            }
            for s in &self.series {
                let c = color(s.color);
                match s.style {
                    Style::Line => {
                        let mut first = true;
                        for run in s.points.split(|p| !p.0.is_finite() || !p.1.is_finite()) {
                            if run.is_empty() {
                                continue;
                            }
                            let ann = chart
                                .draw_series(LineSeries::new(
                                    run.iter().copied(),
                                    c.stroke_width(2),
                                ))
                                .map_err(|x| e(&x))?;
                            if first {
                                ann.label(&s.name).legend(move |(x, y)| {
                                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                                });
                                first = false;
                            }
                        }
                    }
                    Style::Dots => {
                        chart
                            .draw_series(
                                s.points
                                    .iter()
                                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                                    .map(|&p| Circle::new(p, 2, c.filled())),
                            )
                            .map_err(|x| e(&x))?
                            .label(&s.name)
                            .legend(move |(x, y)| Circle::new((x + 9, y), 3, c.filled()));
                    }
                }
            }
            for (i, (y, name)) in self.hlines.iter().enumerate() {
                let c = color(6 + i);
                chart
                    .draw_series(LineSeries::new(vec![(x0, *y), (x1, *y)], c.stroke_width(1)))
                    .map_err(|x| e(&x))?
                    .label(name)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(1))
                    });
            }
            if !self.series.is_empty() || !self.shades.is_empty() {
                draw_legend(&mut chart).map_err(|x| e(&x))?;
            }
            root.present().map_err(|x| e(&x))?;
        }
        Ok(out)
    }

    /// Render and write to `path` (whole or not at all).
    pub fn write(&self, path: &Path) -> Result<()> {
        let svg = self.to_svg(900, 560)?;
        crate::files::write_atomic(path, svg.as_bytes())
    }
}

/// The residual, measured minus modelled, sample by sample.
pub fn residual(measured: &[f64], modelled: &[f64]) -> Vec<f64> {
    measured.iter().zip(modelled).map(|(y, m)| y - m).collect()
}

/// Write each figure into `out_dir` under its file name, in order; returns the files
/// written.
pub fn write_all<'f>(
    out_dir: &Path,
    figures: impl IntoIterator<Item = (&'f Figure, &'f str)>,
) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for (fig, name) in figures {
        let path = out_dir.join(name);
        fig.write(&path)?;
        out.push(path);
    }
    Ok(out)
}

/// Draw the legend of `chart`'s labelled series: a box in the upper right, white at 85 %
/// over the plot, with a light grey border.
pub(super) fn draw_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_an_svg_with_labels_and_legend() {
        let f = Figure::new("force against d", "d (mm)", "force (N)")
            .with(Series::dots(
                "measured",
                (0..50).map(|i| (i as f64, (i as f64).sqrt())).collect(),
                0,
            ))
            .with(Series::line(
                "model",
                (0..50).map(|i| (i as f64, (i as f64).sqrt())).collect(),
                1,
            ));
        let svg = f.to_svg(600, 400).unwrap();
        assert!(svg.starts_with("<svg"));
        for s in [
            "force against d",
            "d (mm)",
            "force (N)",
            "measured",
            "model",
        ] {
            assert!(svg.contains(s), "missing {s}");
        }
    }

    #[test]
    fn a_band_splits_where_x_turns_and_draws_beneath_with_its_legend() {
        let out = (0..5).map(|i| (i as f64, -1.0, 1.0));
        let back = (0..5).rev().map(|i| (i as f64 + 0.5, 0.0, 2.0));
        let shade = Shade {
            name: "model 95 % band".into(),
            points: out.chain(back).collect(),
            color: 1,
        };
        let pieces = shade.pieces();
        // out to 4.5, then back from 4.5: each piece its upper ends forward, lower back
        assert_eq!(pieces.iter().map(Vec::len).collect::<Vec<_>>(), [12, 10]);
        assert_eq!((pieces[0][0], pieces[0][11]), ((0.0, 1.0), (0.0, -1.0)));
        assert_eq!(pieces[1][0], (4.5, 2.0));
        let mut f = Figure::new("t", "x", "y");
        f.shades.push(shade);
        let svg = f.to_svg(600, 400).unwrap();
        assert!(
            svg.contains("model 95 % band") && svg.contains("<polygon"),
            "{svg}"
        );
    }
}
