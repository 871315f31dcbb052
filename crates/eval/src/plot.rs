//! Figures: line plots with confidence bands (the paper's Fig. 4, learning curves) and heat maps
//! with a border and a hull (Fig. 5). PNG and SVG, written atomically, with an embedded font so
//! that no system font library is needed.

use std::path::Path;

use plotters::prelude::*;
use within_reach_sim::image::atomic_write;

/// Errors of figure writing.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("cannot draw {path}: {message}")]
    Draw { path: String, message: String },
    #[error("cannot write {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

static FONT: std::sync::Once = std::sync::Once::new();

fn register_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
        // registering a font that parses cannot fail; a failure would only lose the labels
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, bytes);
    });
}

/// One curve, optionally with a band (e.g. a 95% interval).
#[derive(Debug, Clone, Default)]
pub struct Series {
    pub label: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// Lower and upper edges of the band, same length as `y`.
    pub band: Option<(Vec<f64>, Vec<f64>)>,
}

/// Mean and 95% half-width `1.96 sigma / sqrt(n)` (the paper's Section III) of `values`; the
/// half-width is 0 for a single value. `sigma` is the sample standard deviation.
pub fn mean_ci95(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = values.iter().sum::<f64>() / n;
    if values.len() < 2 {
        return (mean, 0.0);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, 1.96 * var.sqrt() / n.sqrt())
}

/// A tick label: whole numbers without decimals, others with as few as they need (up to 3).
fn tick(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{v:.0}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// A line plot.
#[derive(Debug, Clone)]
pub struct LinePlot<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub series: Vec<Series>,
    /// Fixed y range (default: fitted to the data).
    pub y_range: Option<(f64, f64)>,
}

/// A horizontal reference line of a line plot ([`write_line_plot_with`]): its value on the y
/// axis and its label (e.g. a figure the paper reports).
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    pub y: f64,
    pub label: String,
}

impl Reference {
    pub fn new(y: f64, label: impl Into<String>) -> Self {
        Reference { y, label: label.into() }
    }
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// The corner of the plotting area with the least data under the legend box (about the outer
/// 45% of the width and 25% of the height), so the legend hides as little as it can: a curve's
/// points weigh 4, a band edge's 1; ties go to the first of upper right, upper left, lower
/// right, lower left.
fn legend_corner(p: &LinePlot<'_>, (x0, x1): (f64, f64), (y0, y1): (f64, f64)) -> SeriesLabelPosition {
    let (w, h) = ((x1 - x0).max(f64::MIN_POSITIVE), (y1 - y0).max(f64::MIN_POSITIVE));
    let points = p.series.iter().flat_map(|s| {
        let bands = s
            .band
            .iter()
            .flat_map(|(lo, hi)| s.x.iter().zip(lo).chain(s.x.iter().zip(hi)));
        let curve = s.x.iter().zip(&s.y).map(|p| (p, 4));
        curve.chain(bands.map(|p| (p, 1)))
    });
    let mut counts = [0usize; 4];
    for ((x, y), weight) in points {
        let (u, v) = ((x - x0) / w, (y - y0) / h);
        if !(u.is_finite() && v.is_finite()) {
            continue;
        }
        let (right, left, top, bottom) = (u > 0.55, u < 0.45, v > 0.75, v < 0.25);
        for (k, inside) in [right && top, left && top, right && bottom, left && bottom]
            .into_iter()
            .enumerate()
        {
            counts[k] += weight * inside as usize;
        }
    }
    let best = (0..4).min_by_key(|&k| counts[k]).unwrap_or(0);
    [
        SeriesLabelPosition::UpperRight,
        SeriesLabelPosition::UpperLeft,
        SeriesLabelPosition::LowerRight,
        SeriesLabelPosition::LowerLeft,
    ][best]
        .clone()
}

fn draw_err(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

fn draw_lines<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    p: &LinePlot<'_>,
    references: &[Reference],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let xs = p.series.iter().flat_map(|s| s.x.iter().copied());
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let (x0, x1) = if x0.is_finite() && x1 > x0 {
        (x0, x1)
    } else {
        (0.0, 1.0)
    };
    let (y0, y1) = p.y_range.unwrap_or_else(|| {
        let ys = p.series.iter().flat_map(|s| {
            s.y.iter()
                .copied()
                .chain(s.band.iter().flat_map(|(l, h)| l.iter().chain(h).copied()))
        });
        let (a, b) = ys
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        if a.is_finite() && b > a {
            let pad = 0.05 * (b - a);
            (a - pad, b + pad)
        } else if a.is_finite() {
            (a - 1.0, a + 1.0)
        } else {
            (0.0, 1.0)
        }
    });
    let mut chart = ChartBuilder::on(&root)
        .caption(p.title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(p.x_label)
        .y_desc(p.y_label)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| e.to_string())?;
    // the reference lines under the curves; their labels over them (below)
    let grey = RGBColor(90, 90, 90);
    let shown: Vec<&Reference> = references
        .iter()
        .filter(|r| r.y.is_finite() && (y0..=y1).contains(&r.y))
        .collect();
    for r in &shown {
        chart
            .draw_series(DashedLineSeries::new(
                [(x0, r.y), (x1, r.y)],
                8,
                5,
                grey.stroke_width(1),
            ))
            .map_err(|e| e.to_string())?;
    }
    for (k, s) in p.series.iter().enumerate() {
        let c = COLOURS[k % COLOURS.len()];
        if let Some((lo, hi)) = &s.band {
            let mut poly: Vec<(f64, f64)> = s.x.iter().copied().zip(hi.iter().copied()).collect();
            poly.extend(s.x.iter().copied().zip(lo.iter().copied()).rev());
            chart
                .draw_series(std::iter::once(Polygon::new(poly, c.mix(0.2).filled())))
                .map_err(|e| e.to_string())?;
        }
        chart
            .draw_series(LineSeries::new(
                s.x.iter().copied().zip(s.y.iter().copied()),
                c.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(s.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    // each reference's label at the right end just above its line, on a light box so that a curve
    // passing there does not hide it
    for r in &shown {
        let style = TextStyle::from(("sans-serif", 13).into_font()).color(&grey);
        let (w, h) = root.estimate_text_size(&r.label, &style).map_err(|e| e.to_string())?;
        let (w, h) = (w as i32, h as i32);
        let (px, py) = chart.backend_coord(&(x1, r.y));
        root.draw(&Rectangle::new(
            [(px - w - 8, py - h - 5), (px - 2, py - 2)],
            WHITE.mix(0.85).filled(),
        ))
        .map_err(|e| e.to_string())?;
        root.draw(&Text::new(r.label.clone(), (px - w - 5, py - h - 4), style))
            .map_err(|e| e.to_string())?;
    }
    if p.series.iter().any(|s| !s.label.is_empty()) {
        chart
            .configure_series_labels()
            .position(legend_corner(p, (x0, x1), (y0, y1)))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())
}

/// Writes `p` as `stem.png` and `stem.svg` (atomically).
pub fn write_line_plot(stem: &Path, p: &LinePlot<'_>) -> Result<(), PlotError> {
    write_line_plot_with(stem, p, &[])
}

/// [`write_line_plot`] with horizontal reference lines, dashed grey under the curves, each
/// labelled at its right end; a line outside the y range is not drawn.
pub fn write_line_plot_with(stem: &Path, p: &LinePlot<'_>, references: &[Reference]) -> Result<(), PlotError> {
    register_font();
    let (w, h) = (900u32, 560u32);
    let png_path = stem.with_extension("png");
    let mut buf = vec![0u8; (w * h * 3) as usize];
    draw_lines(
        BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area(),
        p,
        references,
    )
    .map_err(|e| draw_err(&png_path, e))?;
    write_png(&png_path, w, h, &buf)?;
    let svg_path = stem.with_extension("svg");
    let mut svg = String::new();
    draw_lines(
        SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area(),
        p,
        references,
    )
    .map_err(|e| draw_err(&svg_path, e))?;
    atomic_write(&svg_path, svg.as_bytes()).map_err(|source| PlotError::Io {
        path: svg_path.display().to_string(),
        source,
    })
}

fn write_png(path: &Path, w: u32, h: u32, rgb: &[u8]) -> Result<(), PlotError> {
    let bytes = within_reach_sim::image::encode_png(w as usize, h as usize, png::ColorType::Rgb, rgb)
        .map_err(|e| draw_err(path, e))?;
    atomic_write(path, &bytes).map_err(|source| PlotError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// A heat map over a rectangle of the plane, with borders (each the edge of a boolean region,
/// drawn between cells that differ) and an optional polygon (a convex hull).
#[derive(Debug, Clone)]
pub struct HeatMap<'a> {
    pub title: &'a str,
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
    pub nx: usize,
    pub ny: usize,
    /// `values[iy * nx + ix]` in [0, 1].
    pub values: Vec<f64>,
    /// Regions on the same grid whose borders are drawn, in order (e.g. the ground-truth
    /// reachable cells).
    pub regions: Vec<Region<'a>>,
    /// A closed polygon drawn on top (e.g. the convex hull of the hand positions seen).
    pub polygon: Option<Vec<(f64, f64)>>,
    pub value_label: &'a str,
}

/// A region of a [`HeatMap`]'s grid whose border is drawn, labelled in the legend.
#[derive(Debug, Clone)]
pub struct Region<'a> {
    /// `cells[iy * nx + ix]`: inside the region.
    pub cells: Vec<bool>,
    pub label: &'a str,
    pub colour: RGBColor,
    pub width: u32,
}

impl<'a> Region<'a> {
    /// The ground truth's border: red, 3 px wide.
    pub fn truth(cells: Vec<bool>, label: &'a str) -> Self {
        Region {
            cells,
            label,
            colour: RED,
            width: 3,
        }
    }

    /// A second truth's border, beside [`Region::truth`]'s: orange, 2 px wide.
    pub fn other_truth(cells: Vec<bool>, label: &'a str) -> Self {
        Region {
            cells,
            label,
            colour: RGBColor(255, 150, 0),
            width: 2,
        }
    }
}

fn draw_heat<DB: DrawingBackend>(root: DrawingArea<DB, plotters::coord::Shift>, m: &HeatMap<'_>) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    // the map on the left, its colour scale in a narrow strip on the right
    let (width, _) = root.dim_in_pixel();
    let (root, scale) = root.split_horizontally(width.saturating_sub(120));
    draw_colour_scale(&scale, m.value_label)?;
    let (x0, x1) = m.x_range;
    let (y0, y1) = m.y_range;
    let mut chart = ChartBuilder::on(&root)
        .caption(m.title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| e.to_string())?;
    let (dx, dy) = ((x1 - x0) / m.nx as f64, (y1 - y0) / m.ny as f64);
    let cells = (0..m.nx * m.ny).map(|k| {
        let (ix, iy) = (k % m.nx, k / m.nx);
        let v = m.values[k].clamp(0.0, 1.0);
        let c = ViridisRGB::get_color(v);
        let (cx, cy) = (x0 + ix as f64 * dx, y0 + iy as f64 * dy);
        Rectangle::new([(cx, cy), (cx + dx, cy + dy)], c.filled())
    });
    chart.draw_series(cells).map_err(|e| e.to_string())?;
    // in order: a thinner later border stays visible on an earlier one where they coincide
    for r in &m.regions {
        let mut segs = Vec::new();
        for iy in 0..m.ny {
            for ix in 0..m.nx {
                let here = r.cells[iy * m.nx + ix];
                let (cx, cy) = (x0 + ix as f64 * dx, y0 + iy as f64 * dy);
                if ix + 1 < m.nx && r.cells[iy * m.nx + ix + 1] != here {
                    segs.push(vec![(cx + dx, cy), (cx + dx, cy + dy)]);
                }
                if iy + 1 < m.ny && r.cells[(iy + 1) * m.nx + ix] != here {
                    segs.push(vec![(cx, cy + dy), (cx + dx, cy + dy)]);
                }
            }
        }
        let style = r.colour.stroke_width(r.width);
        chart
            .draw_series(segs.into_iter().map(|s| PathElement::new(s, style)))
            .map_err(|e| e.to_string())?
            .label(r.label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    }
    if let Some(poly) = &m.polygon
        && !poly.is_empty()
    {
        let mut closed = poly.clone();
        closed.push(poly[0]);
        // white on a black casing: visible on the heat map's dark and bright cells alike, and
        // drawn the same in the legend's white box
        chart
            .draw_series(std::iter::once(PathElement::new(closed.clone(), BLACK.stroke_width(4))))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(std::iter::once(PathElement::new(closed, WHITE.stroke_width(2))))
            .map_err(|e| e.to_string())?
            .label("hull of hand positions (stage 2)")
            .legend(|(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (20, 0)], BLACK.stroke_width(4))
                    + PathElement::new(vec![(0, 0), (20, 0)], WHITE.stroke_width(2))
            });
    }
    if !m.regions.is_empty() || m.polygon.is_some() {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())
}

/// The viridis scale of a heat map's values in [0, 1], labelled `label`.
fn draw_colour_scale<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    label: &str,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    // the bar in [0, 1] x [0, 1], its tick labels to its right (x up to 2.6); top and bottom
    // margins roughly those of the map's plotting area (caption, x labels)
    let mut bar = ChartBuilder::on(area)
        .caption(label, ("sans-serif", 14))
        .margin_top(14)
        .margin_bottom(52)
        .margin_right(5)
        .build_cartesian_2d(0.0..2.6f64, 0.0..1.0f64)
        .map_err(|e| e.to_string())?;
    let steps = 100;
    bar.draw_series((0..steps).map(|i| {
        let (v0, v1) = (i as f64 / steps as f64, (i + 1) as f64 / steps as f64);
        Rectangle::new([(0.0, v0), (1.0, v1)], ViridisRGB::get_color((v0 + v1) / 2.0).filled())
    }))
    .map_err(|e| e.to_string())?;
    let style = TextStyle::from(("sans-serif", 13).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    bar.draw_series((0..=5).map(|k| {
        let v = k as f64 / 5.0;
        Text::new(format!("{v:.1}"), (1.25, v), style.clone())
    }))
    .map_err(|e| e.to_string())?;
    Ok(())
}

/// Writes `m` as `stem.png` and `stem.svg` (atomically).
pub fn write_heat_map(stem: &Path, m: &HeatMap<'_>) -> Result<(), PlotError> {
    register_font();
    let (w, h) = (900u32, 520u32);
    let png_path = stem.with_extension("png");
    let mut buf = vec![0u8; (w * h * 3) as usize];
    draw_heat(BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area(), m)
        .map_err(|e| draw_err(&png_path, e))?;
    write_png(&png_path, w, h, &buf)?;
    let svg_path = stem.with_extension("svg");
    let mut svg = String::new();
    draw_heat(SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area(), m).map_err(|e| draw_err(&svg_path, e))?;
    atomic_write(&svg_path, svg.as_bytes()).map_err(|source| PlotError::Io {
        path: svg_path.display().to_string(),
        source,
    })
}

/// The convex hull of `points` (counter-clockwise, no repeated first point), by the monotone chain.
pub fn convex_hull(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut p: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    // Andrew's monotone chain: the lower hull left to right, then the upper hull right to left
    let mut hull: Vec<(f64, f64)> = Vec::with_capacity(2 * p.len());
    for &pt in &p {
        while hull.len() >= 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], pt) <= 0.0 {
            hull.pop();
        }
        hull.push(pt);
    }
    let lower_len = hull.len() + 1;
    for &pt in p.iter().rev().skip(1) {
        while hull.len() >= lower_len && cross(hull[hull.len() - 2], hull[hull.len() - 1], pt) <= 0.0 {
            hull.pop();
        }
        hull.push(pt);
    }
    // the last point is the first again
    hull.pop();
    hull
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plot(series: Vec<Series>) -> LinePlot<'static> {
        LinePlot {
            title: "t",
            x_label: "x",
            y_label: "y",
            series,
            y_range: Some((0.0, 100.0)),
        }
    }

    fn line(x: Vec<f64>, y: Vec<f64>) -> Series {
        Series {
            label: "s".into(),
            x,
            y,
            band: None,
        }
    }

    /// Reference lines are drawn dashed with their labels; one outside the y range is left out.
    #[test]
    fn reference_lines_are_drawn_with_their_labels() {
        let tmp = tempfile::tempdir().unwrap();
        let x: Vec<f64> = (0..100).map(|i| i as f64).collect();
        let p = plot(vec![line(x.clone(), x.iter().map(|v| 0.9 * v).collect())]);
        let stem = tmp.path().join("plain");
        write_line_plot(&stem, &p).unwrap();
        let plain = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
        let references = [
            Reference::new(95.0, "paper ~95%"),
            Reference::new(10.0, "paper <10%"),
            Reference::new(150.0, "off the chart"),
        ];
        let stem = tmp.path().join("refs");
        write_line_plot_with(&stem, &p, &references).unwrap();
        let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
        assert!(
            svg.contains("paper ~95%") && svg.contains("paper &lt;10%"),
            "the labels"
        );
        assert!(!svg.contains("off the chart"), "a reference outside the y range");
        assert!(!plain.contains("paper"));
        // dashes: many short segments more than without the references
        let lines = |s: &str| s.matches("<line").count() + s.matches("<polyline").count();
        assert!(
            lines(&svg) >= lines(&plain) + 20,
            "{} against {}",
            lines(&svg),
            lines(&plain)
        );
        assert!(stem.with_extension("png").exists());
    }

    #[test]
    fn the_legend_goes_where_the_curves_are_not() {
        let x: Vec<f64> = (0..100).map(|i| i as f64).collect();
        // a learning curve rising from 0 to 90: the upper left is empty
        let rising = line(x.clone(), x.iter().map(|v| 0.9 * v).collect());
        let at = |p: &LinePlot<'_>| format!("{:?}", legend_corner(p, (0.0, 99.0), (0.0, 100.0)));
        assert_eq!(at(&plot(vec![rising.clone()])), "UpperLeft");
        // a curve along the top: a lower corner
        let high = line(x.clone(), vec![95.0; 100]);
        assert!(at(&plot(vec![high])).starts_with("Lower"));
        // Fig. 4's shape: reaching rising to 90%, the prediction error falling from 50% to 5%;
        // only the upper left is free of both
        let falling = line(x.clone(), x.iter().map(|v| 50.0 - 0.45 * v).collect());
        let c = at(&plot(vec![rising, falling]));
        assert_eq!(c, "UpperLeft", "{c}");
    }
}
