//! PNG plots of a sweep and of a scaling run (plotters' bitmap backend into a buffer, saved
//! with `image`; text in egui's bundled Hack font through ab_glyph, so no system fonts).
//!
//! | file | x | y | one line per |
//! | --- | --- | --- | --- |
//! | `error_vs_memory.png` | memory bytes (log) | pixel error, micro-triangle error (two panels) | format, mode, layout (raw, compact, lossy), over the fixed levels |
//! | `error_vs_frame_time.png` | frame ms | pixel error | method, mode, layout (raw, lossy), over the fixed levels |
//! | `memory_vs_level.png` | level | micromap bytes (log) | format and layout, exact bakes |
//! | `scale_*.png` | leaf cards (log) | bake ms, bytes, frame ms (log) | method |
//!
//! The `opaque`, `texture` and `bitmask` methods are single labelled points (or, against
//! level, flat lines). `auto` levels are in the CSV, not on the lines (they have no x order).
//!
//! ## One grouping for the PNGs and the app
//!
//! [`sweep_series`] is the only place that picks a sweep plot's series, points and axes: it
//! returns plain [`Panel`]s (title, axis labels, log flags, legend corner, series of
//! `(x, y)` points, and the PNG file the panel goes into). [`sweep_plots`] draws them with
//! plotters, panels of one file side by side; the app's Timings view
//! (`app::eval_view`) draws the same panels with egui_plot. Cost: one pass over the points
//! per panel and a `BTreeMap` of series names, O(points · log series).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::records::{Point, Report};
use super::{EvalError, scale::ScaleReport};

/// One line (or, with one point, one marker) of a plot.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// Points, drawn in their own order (levels or card counts ascending), not sorted by x.
    pub points: Vec<(f64, f64)>,
}

/// Where a panel's legend goes (the PNG's; egui_plot places its own).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Corner {
    /// Top left.
    UpperLeft,
    /// Top right.
    UpperRight,
    /// Bottom right.
    LowerRight,
}

impl Corner {
    fn position(self) -> SeriesLabelPosition {
        match self {
            Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
            Corner::UpperRight => SeriesLabelPosition::UpperRight,
            Corner::LowerRight => SeriesLabelPosition::LowerRight,
        }
    }
}

/// One plot: its axes and series, as plain data (no plotting library's types).
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// The PNG it is drawn into (`error_vs_memory.png`); panels of one file sit side by side.
    pub file: String,
    /// Caption.
    pub title: String,
    /// X axis label.
    pub x: String,
    /// Y axis label.
    pub y: String,
    /// Logarithmic x (points with x ≤ 0 are not drawn).
    pub x_log: bool,
    /// Logarithmic y (points with y ≤ 0 are not drawn).
    pub y_log: bool,
    /// Where the PNG's legend goes.
    pub legend: Corner,
    /// One line (or marker) per series.
    pub series: Vec<Series>,
}

fn plot_err<E: std::fmt::Display>(what: &str) -> impl Fn(E) -> EvalError + '_ {
    move |e| EvalError::Plot(format!("{what}: {e}"))
}

fn register_font() {
    static FONT: Once = Once::new();
    FONT.call_once(|| {
        // The font is valid (it is egui's default); an error would only lose the text.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            epaint_default_fonts::HACK_REGULAR,
        );
    });
}

fn range(values: impl Iterator<Item = f64>, log: bool, zero: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return if log { (1.0, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        (lo / 1.5, hi * 1.5)
    } else {
        let pad = ((hi - lo) * 0.05).max(if hi.abs() > 0.0 {
            hi.abs() * 0.05
        } else {
            0.01
        });
        let lo = if zero && lo >= 0.0 { 0.0 } else { lo - pad };
        (lo, hi + pad)
    }
}

/// An axis tick: `1e8` for magnitudes from 10⁵ (a byte axis over 10³..10⁶ cards would print
/// `100000000.0`), whole numbers without a fraction, others with at most three decimals.
fn tick(v: &f64) -> String {
    let a = v.abs();
    if a >= 1e5 {
        let s = format!("{v:.1e}");
        s.replace(".0e", "e")
    } else if *v == v.round() {
        format!("{v:.0}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').to_owned()
    }
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    axes: &Panel,
) -> Result<(), EvalError>
where
    DB::ErrorType: 'static,
{
    let usable = |s: &Series| -> Vec<(f64, f64)> {
        // In the series' own order (levels or card counts ascending), not sorted by x.
        s.points
            .iter()
            .copied()
            .filter(|&(x, y)| {
                x.is_finite()
                    && y.is_finite()
                    && (!axes.x_log || x > 0.0)
                    && (!axes.y_log || y > 0.0)
            })
            .collect()
    };
    let series = &axes.series;
    let all: Vec<Vec<(f64, f64)>> = series.iter().map(usable).collect();
    let (x0, x1) = range(all.iter().flatten().map(|p| p.0), axes.x_log, false);
    let (y0, y1) = range(all.iter().flatten().map(|p| p.1), axes.y_log, true);
    let err = plot_err(&axes.title);
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(&axes.title, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(64);
    macro_rules! finish {
        ($chart:expr) => {{
            let mut chart = $chart.map_err(&err)?;
            chart
                .configure_mesh()
                .x_desc(axes.x.as_str())
                .y_desc(axes.y.as_str())
                .label_style(("sans-serif", 12))
                .x_label_formatter(&tick)
                .y_label_formatter(&tick)
                .draw()
                .map_err(&err)?;
            for (i, (s, pts)) in series.iter().zip(&all).enumerate() {
                if pts.is_empty() {
                    continue;
                }
                let color = Palette99::pick(i).to_rgba();
                if pts.len() > 1 {
                    chart
                        .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
                        .map_err(&err)?;
                }
                chart
                    .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                    .map_err(&err)?
                    .label(s.name.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(3))
                    });
            }
            chart
                .configure_series_labels()
                .label_font(("sans-serif", 11))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(axes.legend.position())
                .draw()
                .map_err(&err)?;
        }};
    }
    match (axes.x_log, axes.y_log) {
        (true, true) => {
            finish!(builder.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale()))
        }
        (true, false) => finish!(builder.build_cartesian_2d((x0..x1).log_scale(), y0..y1)),
        (false, true) => finish!(builder.build_cartesian_2d(x0..x1, (y0..y1).log_scale())),
        (false, false) => finish!(builder.build_cartesian_2d(x0..x1, y0..y1)),
    }
    Ok(())
}

/// Draws panels side by side into a `width × height` PNG at `path`.
pub fn draw(path: &Path, (width, height): (u32, u32), panels: &[Panel]) -> Result<(), EvalError> {
    register_font();
    let mut buf = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err("background"))?;
        let areas = root.split_evenly((1, panels.len().max(1)));
        for (area, panel) in areas.iter().zip(panels) {
            draw_panel(area, panel)?;
        }
        root.present().map_err(plot_err("present"))?;
    }
    let img = image::RgbImage::from_raw(width, height, buf)
        .ok_or_else(|| EvalError::Plot("buffer size".to_owned()))?;
    // Encoded in memory, then written atomically (`crate::output`).
    Ok(crate::output::write_image(
        path,
        &image::DynamicImage::ImageRgb8(img),
    )?)
}

/// Groups points into series by `key` (points without a key or an x/y are left out).
fn group<'a>(
    points: impl Iterator<Item = &'a Point>,
    key: impl Fn(&Point) -> Option<String>,
    xy: impl Fn(&Point) -> Option<(f64, f64)>,
) -> Vec<Series> {
    let mut by: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    for p in points {
        if let (Some(k), Some(xy)) = (key(p), xy(p)) {
            by.entry(k).or_default().push(xy);
        }
    }
    by.into_iter()
        .map(|(name, points)| Series { name, points })
        .collect()
}

fn fixed_level(p: &Point) -> Option<f64> {
    p.level.as_deref().and_then(|l| l.parse::<f64>().ok())
}

fn mode_name(p: &Point) -> &'static str {
    match p.mode {
        Some(crate::micromap::bake::Mode::Sampled) => "sampled",
        _ => "exact",
    }
}

fn is_raw_method(p: &Point) -> bool {
    matches!(
        p.method,
        crate::trace::Method::RAW2 | crate::trace::Method::RAW4
    )
}

/// The sweep's plots as plain panels, in drawing order: pixel and micro-triangle error
/// against memory (`error_vs_memory.png`, two panels), pixel error against frame time
/// (`error_vs_frame_time.png`), micromap bytes against level (`memory_vs_level.png`).
/// The PNGs ([`sweep_plots`]) and the app's plots are both drawn from this.
pub fn sweep_series(report: &Report) -> Vec<Panel> {
    let plain: Vec<&Point> = report
        .points
        .iter()
        .filter(|p| p.layout.is_none())
        .collect();
    let micro = || {
        report
            .points
            .iter()
            .filter(|p| p.layout.is_some() && fixed_level(p).is_some())
    };
    let plain_series = |x: &dyn Fn(&Point) -> Option<f64>, y: &dyn Fn(&Point) -> Option<f64>| {
        plain
            .iter()
            .filter_map(|p| {
                Some(Series {
                    name: p.method.to_string(),
                    points: vec![(x(p)?, y(p)?)],
                })
            })
            .collect::<Vec<_>>()
    };
    let mem = |p: &Point| Some(p.memory_bytes as f64);

    // Error against memory: the raw methods stand for their format (tree methods read the
    // same states, so their errors are the same).
    let key = |p: &Point| -> Option<String> {
        let layout = p.layout.as_deref()?;
        // Sampled bakes only as raw: their lossless and lossy variants crowd the plot.
        let keep = layout == "raw"
            || (mode_name(p) == "exact" && (layout == "compact" || layout.contains(':')));
        (keep && is_raw_method(p))
            .then(|| format!("{}-state {} {layout}", p.format.unwrap_or(0), mode_name(p)))
    };
    let mut pixel = group(micro(), key, |p| Some((mem(p)?, p.pixel_error?)));
    pixel.extend(plain_series(&mem, &|p| p.pixel_error));
    let microtri = group(micro(), key, |p| Some((mem(p)?, p.microtri_error?)));

    // Error against frame time.
    let key = |p: &Point| -> Option<String> {
        let layout = p.layout.as_deref()?;
        // Exact bakes: every micromap method on the bake's own states, the raw methods on
        // the lossy ones (the tree methods read the same states).
        let keep = mode_name(p) == "exact"
            && (layout == "raw" || (layout.contains(':') && is_raw_method(p)));
        keep.then(|| {
            if layout == "raw" {
                p.method.to_string()
            } else {
                format!("{} {layout}", p.method)
            }
        })
    };
    let mut frame = group(micro(), key, |p| Some((p.frame_ms?, p.pixel_error?)));
    frame.extend(plain_series(&|p| p.frame_ms, &|p| p.pixel_error));

    // Memory against level, exact bakes; the plain methods' texels as flat lines.
    let key = |p: &Point| -> Option<String> {
        (mode_name(p) == "exact" && is_raw_method(p)).then(|| {
            format!(
                "{}-state {}",
                p.format.unwrap_or(0),
                p.layout.as_deref().unwrap_or("")
            )
        })
    };
    let mut level = group(micro(), key, |p| {
        Some((fixed_level(p)?, p.micromap_bytes? as f64))
    });
    let (lo, hi) = micro()
        .filter_map(fixed_level)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), l| {
            (a.min(l), b.max(l))
        });
    if lo.is_finite() {
        for p in plain.iter().filter(|p| p.memory_bytes > 0) {
            level.push(Series {
                name: format!("{} (texels)", p.method),
                points: vec![(lo, p.memory_bytes as f64), (hi, p.memory_bytes as f64)],
            });
        }
    }

    let scene = &report.scene;
    let memory = |title: &str, y: &str, series| Panel {
        file: "error_vs_memory.png".to_owned(),
        title: format!("{scene}: {title}"),
        x: "memory the method reads beyond geometry (bytes)".to_owned(),
        y: y.to_owned(),
        x_log: true,
        y_log: false,
        legend: Corner::UpperRight,
        series,
    };
    vec![
        memory(
            "pixel error vs memory",
            "pixels differing from texture",
            pixel,
        ),
        memory(
            "micro-triangle error vs memory",
            "micro-triangles contradicting exact",
            microtri,
        ),
        Panel {
            file: "error_vs_frame_time.png".to_owned(),
            title: format!(
                "{scene}: pixel error vs frame time ({})",
                report.options_size()
            ),
            x: "median frame time (ms); along a line, levels ascend".to_owned(),
            y: "pixels differing from texture".to_owned(),
            x_log: false,
            y_log: false,
            legend: Corner::UpperRight,
            series: frame,
        },
        Panel {
            file: "memory_vs_level.png".to_owned(),
            title: format!("{scene}: micromap bytes vs subdivision level"),
            x: "level".to_owned(),
            y: "bytes of the unique maps".to_owned(),
            x_log: false,
            y_log: true,
            legend: Corner::LowerRight,
            series: level,
        },
    ]
}

/// The PNG size of `panels` side by side: 900×600 for one, 700×560 each for more.
fn png_size(panels: usize) -> (u32, u32) {
    if panels <= 1 {
        (900, 600)
    } else {
        (700 * panels as u32, 560)
    }
}

/// The three sweep plots into `dir` (the panels of [`sweep_series`], grouped by file);
/// returns their paths.
pub fn sweep_plots(report: &Report, dir: &Path) -> Result<Vec<PathBuf>, EvalError> {
    let panels = sweep_series(report);
    let mut written = Vec::new();
    for chunk in panels.chunk_by(|a, b| a.file == b.file) {
        let path = dir.join(&chunk[0].file);
        draw(&path, png_size(chunk.len()), chunk)?;
        written.push(path);
    }
    Ok(written)
}

impl Report {
    fn options_size(&self) -> String {
        let device = self.device.split(" (").next().unwrap_or(&self.device);
        format!("{}×{}, {device}", self.options.size.0, self.options.size.1)
    }
}

/// The three scaling plots into `dir`; returns their paths.
pub fn scale_plots(report: &ScaleReport, dir: &Path) -> Result<Vec<PathBuf>, EvalError> {
    let mut written = Vec::new();
    let per_method = |y: &dyn Fn(&super::scale::ScalePoint) -> Option<f64>| -> Vec<Series> {
        let mut by: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
        for p in &report.points {
            if let Some(y) = y(p) {
                by.entry(p.method.to_string())
                    .or_default()
                    .push((p.cards as f64, y));
            }
        }
        by.into_iter()
            .map(|(name, points)| Series { name, points })
            .collect()
    };
    let panel = |file: &str, title: &str, y: &str, series| Panel {
        file: file.to_owned(),
        title: format!("forests: {title}"),
        x: "leaf cards".to_owned(),
        y: y.to_owned(),
        x_log: true,
        y_log: true,
        legend: Corner::UpperLeft,
        series,
    };
    for (file, title, y, f) in [
        (
            "scale_bake.png",
            "bake time vs cards",
            "bake ms (auto level, exact)",
            (&|p: &super::scale::ScalePoint| p.bake_ms)
                as &dyn Fn(&super::scale::ScalePoint) -> Option<f64>,
        ),
        (
            "scale_memory.png",
            "memory vs cards",
            "bytes beyond geometry",
            &|p| (p.memory_bytes > 0).then_some(p.memory_bytes as f64),
        ),
        (
            "scale_frame.png",
            "frame time vs cards",
            "median frame ms",
            &|p| Some(p.frame_ms),
        ),
    ] {
        let path = dir.join(file);
        draw(&path, png_size(1), &[panel(file, title, y, per_method(f))])?;
        written.push(path);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::tick;

    #[test]
    fn ticks_are_short_at_every_magnitude() {
        assert_eq!(tick(&1e8), "1e8");
        assert_eq!(tick(&2.5e9), "2.5e9");
        assert_eq!(tick(&100000.0), "1e5");
        assert_eq!(tick(&1000.0), "1000");
        assert_eq!(tick(&0.0), "0");
        assert_eq!(tick(&0.25), "0.25");
        assert_eq!(tick(&-3.0), "-3");
    }
}
