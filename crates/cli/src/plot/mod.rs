//! Publication figures with plotters: the paper's flow curves (Figures 2, 4,
//! 5) from a sweep summary, a snapshot coloured by height (Figure 3), and
//! coarse-grained profiles, the tensor measures and `cg fit`'s data against
//! its model. Every figure is written as PNG and SVG with the
//! bundled DejaVu Sans, so no system font is needed.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::prelude::*;

use cg_analysis::fit::{Model, SHI_PAPER};

use crate::error::CliError;

mod fit;
pub use fit::fit_figure;

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        // the bundled font is valid OpenType; failure here is a build bug
        let ok = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        )
        .is_ok()
            && plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold())
                .is_ok();
        assert!(ok, "the bundled DejaVu Sans must load");
    });
}

/// Colours for up to eight series (Okabe-Ito, readable in colour-blind
/// vision and in grey).
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];

/// How a point is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mark {
    /// A homogeneous steady state: a filled circle.
    Filled,
    /// Layered or banded: an open circle, as in the paper.
    Open,
    /// No steady state reached: a cross, without error bar.
    Cross,
}

/// One point of a flow curve.
#[derive(Debug, Clone, Copy)]
struct Pt {
    x: f64,
    y: f64,
    err: f64,
    mark: Mark,
}

/// A labelled series of points (one volume fraction of one model).
struct Series {
    label: String,
    points: Vec<Pt>,
    /// A dashed model curve drawn in the series' colour.
    model: Vec<(f64, f64)>,
    /// Index of its colour in [`PALETTE`].
    colour: usize,
    /// Index of its line style in [`STYLES`] (one per simulation model).
    style: usize,
    /// Whether its points are joined by a line.
    joined: bool,
}

/// Line styles told apart in the legend: solid, then dotted, then dash-dot
/// like (long dashes); the dense-rheology curves are dashed (8 on, 6 off).
const STYLES: [(u32, u32); 3] = [(0, 0), (2, 5), (14, 5)];

/// What to draw.
struct Chart<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
    log_x: bool,
    log_y: bool,
    series: Vec<Series>,
    note: &'a str,
    /// Horizontal reference levels, drawn dashed grey (and kept in range).
    levels: &'a [f64],
    /// A grey band from the bottom of the chart up to this level (a noise
    /// floor).
    band: Option<f64>,
    /// The line styles' meanings, when there is more than one.
    styles: &'a [String],
    /// What an open circle means, a line each.
    open: &'a [&'a str],
}

fn plot_err(e: impl std::fmt::Display) -> CliError {
    CliError::Failed(format!("plotting failed: {e}"))
}

fn range_of(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let v: Vec<f64> = values
        .filter(|v| v.is_finite() && (!log || *v > 0.0))
        .collect();
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if !lo.is_finite() {
        return if log { (0.1, 10.0) } else { (0.0, 1.0) };
    }
    // the padded ends stay finite however extreme the values (an infinite
    // end would never stop the tick loop)
    if log {
        let (l, h) = (lo.log10(), hi.log10());
        let pad = ((h - l) * 0.08).max(0.15);
        (
            10f64.powf(l - pad).max(f64::MIN_POSITIVE),
            10f64.powf(h + pad).min(f64::MAX),
        )
    } else {
        let pad = (hi * 0.08 - lo * 0.08).max(1e-3 * hi.abs().max(1e-12));
        ((lo - pad).max(f64::MIN), (hi + pad).min(f64::MAX))
    }
}

fn draw_chart<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    c: &Chart<'_>,
) -> Result<(), CliError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(plot_err)?;
    let (w, _) = root.dim_in_pixel();
    // a figure's caption is its title: a title only where one is asked for
    let root = if c.title.is_empty() {
        root
    } else {
        root.titled(c.title, ("sans-serif", 26)).map_err(plot_err)?
    };
    let (plot_area, legend_area) = root.split_horizontally(w as i32 - legend_width(c));
    let ((x0, x1), (y0, y1)) = extent(c);
    let mut builder = ChartBuilder::on(&plot_area);
    builder
        .margin(18)
        .margin_top(8)
        .x_label_area_size(60)
        .y_label_area_size(90);
    // one coordinate type per choice of axes
    match (c.log_x, c.log_y) {
        (true, true) => draw_plot(
            &mut builder
                .build_cartesian_2d(log_axis(x0, x1), log_axis(y0, y1))
                .map_err(plot_err)?,
            c,
            (x0, x1),
        )?,
        (true, false) => draw_plot(
            &mut builder
                .build_cartesian_2d(log_axis(x0, x1), y0..y1)
                .map_err(plot_err)?,
            c,
            (x0, x1),
        )?,
        (false, true) => draw_plot(
            &mut builder
                .build_cartesian_2d(x0..x1, log_axis(y0, y1))
                .map_err(plot_err)?,
            c,
            (x0, x1),
        )?,
        (false, false) => draw_plot(
            &mut builder
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(plot_err)?,
            c,
            (x0, x1),
        )?,
    }
    draw_legend(&legend_area, c)?;
    Ok(())
}

/// Marker radius, pixels.
const R: i32 = 6;

/// The x and y ranges that show every point, error bar, model curve and
/// level of `c`.
fn extent(c: &Chart<'_>) -> ((f64, f64), (f64, f64)) {
    let xs = c.series.iter().flat_map(|s| {
        s.points
            .iter()
            .map(|p| p.x)
            .chain(s.model.iter().map(|m| m.0))
    });
    let ys = c
        .series
        .iter()
        .flat_map(|s| {
            s.points
                .iter()
                .flat_map(|p| [p.y - p.err, p.y + p.err, p.y])
                .chain(s.model.iter().map(|m| m.1))
        })
        .chain(c.levels.iter().copied());
    (range_of(xs, c.log_x), range_of(ys, c.log_y))
}

/// The axes, the levels (across `x0..x1`) and every series of `c` on
/// `chart`.
fn draw_plot<DB, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    c: &Chart<'_>,
    (x0, x1): (f64, f64),
) -> Result<(), CliError>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .x_desc(c.x_label)
        .y_desc(c.y_label)
        .label_style(("sans-serif", 17))
        .axis_desc_style(("sans-serif", 20))
        .light_line_style(RGBColor(235, 235, 235))
        .x_labels(8)
        .y_labels(8)
        .x_label_formatter(&|v| tick_label(*v, c.log_x))
        .y_label_formatter(&|v| tick_label(*v, c.log_y))
        .draw()
        .map_err(plot_err)?;
    if let Some(top) = c.band {
        let bottom = chart.y_range().start;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x0, bottom), (x1, top)],
                RGBColor(225, 225, 225).filled(),
            )))
            .map_err(plot_err)?;
    }
    for &level in c.levels {
        chart
            .draw_series(DashedLineSeries::new(
                [(x0, level), (x1, level)],
                6,
                6,
                RGBColor(120, 120, 120).stroke_width(2),
            ))
            .map_err(plot_err)?;
    }
    for s in &c.series {
        draw_series(chart, s)?;
    }
    Ok(())
}

/// One series: its line, its model curve, its error bars and markers.
fn draw_series<DB, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    s: &Series,
) -> Result<(), CliError>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let col = PALETTE[s.colour % PALETTE.len()];
    let mut pts = s.points.clone();
    pts.sort_by(|a, b| a.x.total_cmp(&b.x));
    let line = pts.iter().map(|p| (p.x, p.y));
    if s.joined {
        match STYLES[s.style % STYLES.len()] {
            (0, _) => chart
                .draw_series(LineSeries::new(line, col.stroke_width(2)))
                .map_err(plot_err)?,
            (on, off) => chart
                .draw_series(DashedLineSeries::new(line, on, off, col.stroke_width(2)))
                .map_err(plot_err)?,
        };
    }
    if !s.model.is_empty() {
        chart
            .draw_series(DashedLineSeries::new(
                s.model.iter().copied(),
                8,
                6,
                col.stroke_width(2),
            ))
            .map_err(plot_err)?;
    }
    for p in &pts {
        // error bars only where they reach beyond the marker
        let (_, yp) = chart.backend_coord(&(p.x, p.y));
        let (_, yt) = chart.backend_coord(&(p.x, p.y + p.err));
        if p.err.is_finite() && (yp - yt).abs() > R {
            chart
                .draw_series(std::iter::once(ErrorBar::new_vertical(
                    p.x,
                    p.y - p.err,
                    p.y,
                    p.y + p.err,
                    col.stroke_width(2),
                    10,
                )))
                .map_err(plot_err)?;
        }
    }
    // open circles after the filled ones, so that a neighbour
    // drawn later does not cover them
    chart
        .draw_series(
            pts.iter()
                .filter(|p| p.mark == Mark::Filled)
                .map(|p| Circle::new((p.x, p.y), R, col.filled())),
        )
        .map_err(plot_err)?;
    chart
        .draw_series(
            pts.iter()
                .filter(|p| p.mark == Mark::Open)
                .map(|p| Circle::new((p.x, p.y), R, ShapeStyle::from(&WHITE).filled())),
        )
        .map_err(plot_err)?;
    chart
        .draw_series(
            pts.iter()
                .filter(|p| p.mark == Mark::Open)
                .map(|p| Circle::new((p.x, p.y), R, col.stroke_width(2))),
        )
        .map_err(plot_err)?;
    chart
        .draw_series(
            pts.iter()
                .filter(|p| p.mark == Mark::Cross)
                .map(|p| Cross::new((p.x, p.y), R, col.stroke_width(2))),
        )
        .map_err(plot_err)?;
    Ok(())
}

/// The legend beside the plot, where it hides no data: a marker per
/// colour, a line per style, the open and crossed markers, the note.
/// The legend column's width, pixels: its longest line (about 9 pixels a
/// character at its 16-pixel font) past the marker, so that a short legend
/// leaves the plot its room.
fn legend_width(c: &Chart<'_>) -> i32 {
    let lines = c
        .series
        .iter()
        .map(|s| s.label.as_str())
        .chain(c.styles.iter().flat_map(|m| m.split(", ")))
        .chain(c.open.iter().copied())
        .chain(c.note.split('\n'))
        .chain(["no steady"]);
    let longest = lines.map(|l| l.chars().count()).max().unwrap_or(0) as i32;
    (46 + 9 * longest).clamp(110, 230)
}

fn draw_legend<DB: DrawingBackend>(
    legend_area: &DrawingArea<DB, Shift>,
    c: &Chart<'_>,
) -> Result<(), CliError>
where
    DB::ErrorType: 'static,
{
    // the legend beside the plot, where it hides no data
    let text = |s: &str, at: (i32, i32), size: u32| {
        Text::new(s.to_string(), at, ("sans-serif", size).into_font())
    };
    let mut y = 40;
    let mut shown = Vec::new();
    for s in &c.series {
        if shown.contains(&s.colour) {
            continue;
        }
        shown.push(s.colour);
        let col = PALETTE[s.colour % PALETTE.len()];
        legend_area
            .draw(&Circle::new((14, y), R, col.filled()))
            .map_err(plot_err)?;
        legend_area
            .draw(&text(&s.label, (28, y - 9), 16))
            .map_err(plot_err)?;
        y += 30;
    }
    if c.styles.len() > 1 {
        for (k, name) in c.styles.iter().enumerate() {
            y += 12;
            let ends = [(4, y), (40, y)];
            match STYLES[k % STYLES.len()] {
                (0, _) => legend_area
                    .draw(&PathElement::new(ends, BLACK.stroke_width(2)))
                    .map_err(plot_err)?,
                (on, off) => {
                    for seg in (4..40).step_by((on + off) as usize) {
                        let end = (seg + on as i32).min(40);
                        legend_area
                            .draw(&PathElement::new(
                                [(seg, y), (end, y)],
                                BLACK.stroke_width(2),
                            ))
                            .map_err(plot_err)?;
                    }
                }
            }
            // the model's words, a clause a line
            for (j, part) in name.split(", ").enumerate() {
                legend_area
                    .draw(&text(part, (46, y - 8 + 18 * j as i32), 15))
                    .map_err(plot_err)?;
            }
            y += 18 * name.split(", ").count() as i32;
        }
    }
    let any = |m: Mark| {
        c.series
            .iter()
            .any(|s| s.points.iter().any(|p| p.mark == m))
    };
    if any(Mark::Open) {
        y += 10;
        legend_area
            .draw(&Circle::new((14, y), R, BLACK.stroke_width(2)))
            .map_err(plot_err)?;
        for (k, line) in c.open.iter().enumerate() {
            legend_area
                .draw(&text(line, (30, y - 10 + 18 * k as i32), 16))
                .map_err(plot_err)?;
        }
        y += 2 + 18 * c.open.len().saturating_sub(1) as i32;
    }
    if any(Mark::Cross) {
        y += 14;
        legend_area
            .draw(&Cross::new((14, y), R, BLACK.stroke_width(2)))
            .map_err(plot_err)?;
        legend_area
            .draw(&text("no steady", (30, y - 10), 16))
            .map_err(plot_err)?;
        legend_area
            .draw(&text("state", (30, y + 8), 16))
            .map_err(plot_err)?;
        y += 20;
    }
    if !c.note.is_empty() {
        y += 44;
        for line in c.note.split('\n') {
            legend_area
                .draw(&text(line, (6, y), 15))
                .map_err(plot_err)?;
            y += 20;
        }
    }
    Ok(())
}

/// A logarithmic axis over `lo..hi` labelled at [`log_ticks`].
fn log_axis(lo: f64, hi: f64) -> impl Ranged<ValueType = f64> + ValueFormatter<f64> {
    (lo..hi).log_scale().with_key_points(log_ticks(lo, hi))
}

/// Where a logarithmic axis over `lo..hi` carries labels: the decades, and
/// where those are fewer than three, the 2 and 5 of each decade as well,
/// then 1.5, 3 and 7 (an axis spanning less than a decade would otherwise
/// carry one label or none).
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let at = |mantissas: &[f64]| -> Vec<f64> {
        let mut out = Vec::new();
        let mut e = lo.log10().floor() as i32;
        // a decade past f64's range is infinite, and always <= an infinite hi
        while e <= f64::MAX_10_EXP && 10f64.powi(e) <= hi {
            for &m in mantissas {
                let v = m * 10f64.powi(e);
                if (lo..=hi).contains(&v) {
                    out.push(v);
                }
            }
            e += 1;
        }
        out
    };
    [
        &[1.0][..],
        &[1.0, 2.0, 5.0],
        &[1.0, 1.5, 2.0, 3.0, 5.0, 7.0],
    ]
    .iter()
    .map(|m| at(m))
    .find(|t| t.len() >= 3)
    .unwrap_or_else(|| at(&[1.0, 1.5, 2.0, 3.0, 5.0, 7.0]))
}

/// A tick's label: on a logarithmic axis a power of ten (`10⁻³`, `2×10⁻³`;
/// 1 and 10 as they are), so that every label of the axis reads alike; on a
/// linear one [`format_tick`].
fn tick_label(v: f64, log: bool) -> String {
    if !log || v <= 0.0 || !v.is_finite() {
        return format_tick(v);
    }
    let e = v.log10().floor() as i32;
    // a mantissa within rounding of 10 belongs to the next decade
    let (m, e) = match v / 10f64.powi(e) {
        m if m > 9.9995 => (1.0, e + 1),
        m => (m, e),
    };
    let m = format_tick((m * 1000.0).round() / 1000.0);
    match (m.as_str(), e) {
        ("1", 0) => "1".into(),
        ("1", 1) => "10".into(),
        ("1", _) => format!("10{}", superscript(e)),
        (_, 0) => m,
        _ => format!("{m}×10{}", superscript(e)),
    }
}

/// An integer in superscript digits.
fn superscript(e: i32) -> String {
    e.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            d => ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹']
                [d.to_digit(10).expect("a digit") as usize],
        })
        .collect()
}

fn format_tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-2..1e4).contains(&a) {
        // four significant digits, trailing zeros dropped
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let e = a.log10().floor() as i32;
        let m = v / 10f64.powi(e);
        if (m - m.round()).abs() < 1e-9 {
            format!("{}e{e}", m.round())
        } else {
            format!("{m:.1}e{e}")
        }
    }
}

/// `stem` with extension `ext`: a given `.png` or `.svg` is replaced, any
/// other dot (as in `snapshot_phi0.55`) is kept as part of the name.
fn with_ext(stem: &Path, ext: &str) -> PathBuf {
    match stem.extension().and_then(|e| e.to_str()) {
        Some("png" | "svg") => stem.with_extension(ext),
        _ => PathBuf::from(format!("{}.{ext}", stem.display())),
    }
}

/// The stem of a companion chart: `stem` (an extension `.png` or `.svg`
/// dropped) with `suffix` after its name.
pub fn companion(stem: &Path, suffix: &str) -> PathBuf {
    let bare = match stem.extension().and_then(|e| e.to_str()) {
        Some("png" | "svg") => stem.with_extension(""),
        _ => stem.to_path_buf(),
    };
    PathBuf::from(format!("{}{suffix}", bare.display()))
}

/// Write a chart as `stem.png` and `stem.svg`.
fn write_both(stem: &Path, c: &Chart<'_>) -> Result<Vec<PathBuf>, CliError> {
    write_panels(stem, std::slice::from_ref(c), 1)
}

/// What a figure draws into the drawing area of any backend, so that one
/// routine renders it as PNG and SVG.
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), CliError>
    where
        DB::ErrorType: 'static;
}

/// Render `fig` at `size` pixels in memory and write it as `stem.png` and
/// `stem.svg` through the safe writer (never through a link, whole or not
/// at all).
fn save(stem: &Path, size: (u32, u32), fig: &impl Figure) -> Result<Vec<PathBuf>, CliError> {
    use image::ImageEncoder;
    let (png, svg) = (with_ext(stem, "png"), with_ext(stem, "svg"));
    let mut rgb = vec![0u8; 3 * size.0 as usize * size.1 as usize];
    fig.draw(BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area())?;
    let mut encoded = Vec::new();
    image::codecs::png::PngEncoder::new(&mut encoded)
        .write_image(&rgb, size.0, size.1, image::ColorType::Rgb8)
        .map_err(|e| {
            CliError::Failed(format!("{}: cannot encode the figure: {e}", png.display()))
        })?;
    cg_sim::atomic::write(&png, &encoded)?;
    let mut text = String::new();
    fig.draw(SVGBackend::with_string(&mut text, size).into_drawing_area())?;
    cg_sim::atomic::write(&svg, text.as_bytes())?;
    Ok(vec![png, svg])
}

/// Charts side by side, `cols` a row.
struct Panels<'a, 'b> {
    charts: &'a [Chart<'b>],
    cols: usize,
}

impl Figure for Panels<'_, '_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), CliError>
    where
        DB::ErrorType: 'static,
    {
        let rows = self.charts.len().div_ceil(self.cols);
        for (area, c) in root
            .split_evenly((rows, self.cols))
            .into_iter()
            .zip(self.charts)
        {
            draw_chart(area, c)?;
        }
        root.present().map_err(plot_err)
    }
}

/// Write charts side by side, `cols` a row, as `stem.png` and `stem.svg`
/// (1000 by 750 pixels a panel).
fn write_panels(stem: &Path, charts: &[Chart<'_>], cols: usize) -> Result<Vec<PathBuf>, CliError> {
    register_font();
    let cols = cols.clamp(1, charts.len().max(1));
    let size = (
        1000 * cols as u32,
        750 * charts.len().div_ceil(cols).max(1) as u32,
    );
    save(stem, size, &Panels { charts, cols })
}

/// The dense-rheology curve across one volume fraction's runs: 60 points
/// evenly spaced in log I, with p* interpolated (log-log) between the runs.
fn model_curve(rows: &[usize], x: &[f64], p_star: &[f64]) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = rows
        .iter()
        .map(|&k| (x[k].ln(), p_star[k].max(1e-300).ln()))
        .filter(|p| p.0.is_finite())
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    if pts.is_empty() {
        return Vec::new();
    }
    let (lo, hi) = (pts[0].0, pts[pts.len() - 1].0);
    (0..60)
        .map(|k| {
            let li = if hi > lo {
                lo + (hi - lo) * k as f64 / 59.0
            } else {
                lo
            };
            let j = pts
                .partition_point(|p| p.0 < li)
                .clamp(1, pts.len().max(2) - 1);
            let lps = if pts.len() < 2 {
                pts[0].1
            } else {
                let (a, b) = (pts[j - 1], pts[j.min(pts.len() - 1)]);
                if b.0 > a.0 {
                    a.1 + (b.1 - a.1) * (li - a.0) / (b.0 - a.0)
                } else {
                    a.1
                }
            };
            (
                li.exp(),
                Model::Shi.value(&SHI_PAPER, [li.exp(), lps.exp()]),
            )
        })
        .filter(|m| m.1 > 0.0)
        .collect()
}

/// Figures 2, 4 and 5 of the paper from one or more sweeps'
/// `summary.parquet` (their rows drawn together), into `out` (created).
/// Colour is the volume fraction, line style the model (drive, dashpot,
/// drag); layered or banded runs are open circles. Where several runs of
/// one model share a volume fraction and shear rate (seeds, or a run
/// repeated longer), the longest is drawn (of equals, the first listed).
pub fn flow_curves(summaries: &[PathBuf], out: &Path) -> Result<Vec<PathBuf>, CliError> {
    if summaries.is_empty() {
        return Err(CliError::Usage("no summary to plot".into()));
    }
    // a run given twice is drawn once
    let (rows, _) = cg_analysis::table::read_all(summaries)?;
    std::fs::create_dir_all(out).map_err(|e| CliError::io(out, e))?;
    let t = FlowTable::of(&rows);
    let dense_note = if t.models.len() > 1 {
        "dashed: μ(I, p*),\nShi et al. 2020,\nat the p* of the\nsolid-line runs"
    } else {
        "dashed: μ(I, p*),\nShi et al. 2020,\nat the runs' p*"
    };
    let no_error = vec![f64::NAN; rows.len()];
    let charts = [
        (
            "viscosity",
            "",
            "shear rate γ̇  (1/tᵤ)",
            "viscosity η = τ / γ̇  (mᵤ / (xᵤ tᵤ))",
            true,
            t.series(&t.eta, &t.eta_err, &t.rate, false, true),
            "",
        ),
        (
            "friction",
            "",
            "inertial number I = γ̇ d / √(p/ρ)",
            "bulk friction μ = τ / p",
            false,
            t.series(&t.mu, &t.mu_err, &t.inertial, true, false),
            dense_note,
        ),
        (
            "temperature",
            "",
            "inertial number I",
            "T* = T ρ d / k",
            true,
            t.series(&t.t_star, &t.t_err, &t.inertial, false, true),
            "",
        ),
        (
            "softness",
            "",
            "shear rate γ̇  (1/tᵤ)",
            "p* = p d / k",
            true,
            t.series(&t.p_star, &no_error, &t.rate, false, true),
            "",
        ),
    ];
    let mut files = Vec::new();
    for (name, title, x_label, y_label, log_y, series, note) in charts {
        files.extend(write_both(
            &out.join(name),
            &Chart {
                title,
                x_label,
                y_label,
                log_x: true,
                log_y,
                series,
                note,
                levels: &[],
                band: None,
                styles: &t.models,
                open: &["layered or", "banded"],
            },
        )?);
    }
    files.extend(tensor_charts(&t, out)?);
    Ok(files)
}

/// The tensor measures of the summaries (`cg_structure::tensor`), each
/// against the shear rate and the inertial number side by side: the fabric
/// anisotropy, the principal angles of stress and fabric (45 degrees for a
/// Newtonian fluid), and the normal-stress differences over the pressure.
/// Summaries without them (written before them, or runs without contact
/// snapshots for the fabric) give empty panels.
fn tensor_charts(t: &FlowTable, out: &Path) -> Result<Vec<PathBuf>, CliError> {
    let no_error = vec![f64::NAN; t.phi.len()];
    let measures = [
        (
            "fabric_anisotropy",
            "Contact-fabric anisotropy",
            "anisotropy |R′| of the fabric R = ⟨n n⟩",
            true,
            &t.anisotropy,
            &t.anisotropy_err,
            &[][..],
        ),
        (
            "stress_angle",
            "Major principal stress direction",
            "angle from +x toward −y  (degrees)",
            false,
            &t.stress_angle,
            &no_error,
            &[45.0][..],
        ),
        (
            "fabric_angle",
            "Major principal fabric direction",
            "angle from +x toward −y  (degrees)",
            false,
            &t.fabric_angle,
            &no_error,
            &[45.0][..],
        ),
        (
            "n1",
            "First normal-stress difference",
            "N1 / p = (σxx − σyy) / p,  compression positive",
            false,
            &t.n1_p,
            &t.n1_p_err,
            &[0.0][..],
        ),
        (
            "n2",
            "Second normal-stress difference",
            "N2 / p = (σyy − σzz) / p,  compression positive",
            false,
            &t.n2_p,
            &t.n2_p_err,
            &[0.0][..],
        ),
    ];
    let mut files = Vec::new();
    for (name, what, y_label, log_y, y, e, levels) in measures {
        let (by_rate, by_i) = (
            format!("{what} against shear rate"),
            format!("{what} against inertial number"),
        );
        let panel = |title, x_label, x: &[f64]| Chart {
            title,
            x_label,
            y_label,
            log_x: true,
            log_y,
            series: t.series(y, e, x, false, log_y),
            note: if levels == [45.0] {
                "dashed: 45°,\na Newtonian\nfluid's"
            } else {
                ""
            },
            levels,
            band: None,
            styles: &t.models,
            open: &["layered or", "banded"],
        };
        files.extend(write_panels(
            &out.join(name),
            &[
                panel(&by_rate, "shear rate γ̇  (1/tᵤ)", &t.rate),
                panel(&by_i, "inertial number I", &t.inertial),
            ],
            2,
        )?);
    }
    Ok(files)
}

/// The columns of the sweep summaries that the flow curves draw, with
/// which rows are points of a curve.
struct FlowTable {
    phi: Vec<f64>,
    rate: Vec<f64>,
    eta: Vec<f64>,
    eta_err: Vec<f64>,
    mu: Vec<f64>,
    mu_err: Vec<f64>,
    inertial: Vec<f64>,
    t_star: Vec<f64>,
    t_err: Vec<f64>,
    p_star: Vec<f64>,
    /// `N1 / p`, `N2 / p` and their errors (the error of p left out: it is
    /// the smaller by far).
    n1_p: Vec<f64>,
    n1_p_err: Vec<f64>,
    n2_p: Vec<f64>,
    n2_p_err: Vec<f64>,
    anisotropy: Vec<f64>,
    anisotropy_err: Vec<f64>,
    stress_angle: Vec<f64>,
    fabric_angle: Vec<f64>,
    /// Layered or banded: drawn open.
    structured: Vec<bool>,
    steady: Vec<bool>,
    model: Vec<String>,
    /// Whether the row is a point of a flow curve (see [`Self::of`]).
    finished: Vec<bool>,
    /// The models, in order of first appearance: one line style each.
    models: Vec<String>,
    /// The volume fractions, sorted: one colour each.
    phis: Vec<f64>,
}

impl FlowTable {
    fn of(rows: &[cg_analysis::Summary]) -> Self {
        let col =
            |get: fn(&cg_analysis::Summary) -> f64| -> Vec<f64> { rows.iter().map(get).collect() };
        // null in summaries written before the tensor measures
        let opt = |get: fn(&cg_analysis::Summary) -> Option<f64>| -> Vec<f64> {
            rows.iter().map(|r| get(r).unwrap_or(f64::NAN)).collect()
        };
        let (phi, rate) = (col(|r| r.phi), col(|r| r.shear_rate));
        let model: Vec<String> = rows.iter().map(|r| r.model.clone()).collect();
        // only finished runs are points of a flow curve, and of several runs
        // of one point (a run repeated longer in another sweep) the longest,
        // of equals the first
        let strain_total = col(|r| r.strain_total);
        let status: Vec<&str> = rows.iter().map(|r| r.status.as_str()).collect();
        let finished: Vec<bool> = (0..phi.len())
            .map(|k| {
                status[k] == "finished"
                    && !(0..phi.len()).any(|j| {
                        j != k
                            && status[j] == "finished"
                            && model[j] == model[k]
                            && phi[j] == phi[k]
                            && rate[j] == rate[k]
                            && (strain_total[j] > strain_total[k]
                                || (strain_total[j] == strain_total[k] && j < k))
                    })
            })
            .collect();
        let mut models: Vec<String> = Vec::new();
        for m in &model {
            if !models.contains(m) {
                models.push(m.clone());
            }
        }
        let mut phis: Vec<f64> = phi.clone();
        phis.sort_by(f64::total_cmp);
        phis.dedup();
        Self {
            eta: col(|r| r.eta),
            eta_err: col(|r| r.eta_err),
            mu: col(|r| r.mu),
            mu_err: col(|r| r.mu_err),
            inertial: col(|r| r.I),
            t_star: col(|r| r.T_star),
            t_err: col(|r| r.T_star_err),
            p_star: col(|r| r.p_star),
            n1_p: opt(|r| r.n1.map(|n| n / r.p)),
            n1_p_err: opt(|r| r.n1_err.map(|n| n / r.p)),
            n2_p: opt(|r| r.n2.map(|n| n / r.p)),
            n2_p_err: opt(|r| r.n2_err.map(|n| n / r.p)),
            anisotropy: opt(|r| r.fabric_anisotropy),
            anisotropy_err: opt(|r| r.fabric_anisotropy_err),
            stress_angle: opt(|r| r.stress_angle),
            fabric_angle: opt(|r| r.fabric_angle),
            structured: rows
                .iter()
                .map(|r| r.layered.unwrap_or(false) || r.shear_band.unwrap_or(false))
                .collect(),
            steady: rows.iter().map(|r| r.steady).collect(),
            phi,
            rate,
            model,
            finished,
            models,
            phis,
        }
    }

    /// One series per model and volume fraction of `y` (error `e`)
    /// against `x`, over the rows that are points of a curve with `x`
    /// positive, and `y` too for a logarithmic axis (`log_y`). With `dense`, the first model's series carry the
    /// dense-rheology curve at their p*.
    fn series(&self, y: &[f64], e: &[f64], x: &[f64], dense: bool, log_y: bool) -> Vec<Series> {
        let mut out = Vec::new();
        for (style, m) in self.models.iter().enumerate() {
            for (colour, &f) in self.phis.iter().enumerate() {
                let rows: Vec<usize> = (0..self.phi.len())
                    .filter(|&k| {
                        self.finished[k]
                            && self.model[k] == *m
                            && self.phi[k] == f
                            && y[k].is_finite()
                            && (!log_y || y[k] > 0.0)
                            && x[k] > 0.0
                    })
                    .collect();
                if rows.is_empty() {
                    continue;
                }
                out.push(Series {
                    label: format!("φ = {f:.2}"),
                    points: rows.iter().map(|&k| self.point(k, x, y, e)).collect(),
                    model: if dense && style == 0 {
                        model_curve(&rows, x, &self.p_star)
                    } else {
                        Vec::new()
                    },
                    colour,
                    style,
                    joined: true,
                });
            }
        }
        out
    }

    /// Row `k` as a point, marked by its state.
    fn point(&self, k: usize, x: &[f64], y: &[f64], e: &[f64]) -> Pt {
        Pt {
            x: x[k],
            y: y[k],
            // the error of a mean that drifts means nothing
            err: if self.steady[k] { e[k] } else { f64::NAN },
            mark: if !self.steady[k] {
                Mark::Cross
            } else if self.structured[k] {
                Mark::Open
            } else {
                Mark::Filled
            },
        }
    }
}

/// What a speed-accuracy chart shows: the measures of its points' `errors`.
pub struct CostChart {
    /// The panels' titles: one panel for all the measures, or one a
    /// measure (as many as `names`).
    pub titles: &'static [&'static str],
    /// The measures' names, in the order of [`CostPoint::errors`].
    pub names: &'static [&'static str],
    /// The panels' y labels, one a panel.
    pub y_labels: &'static [&'static str],
    /// The note in the corner.
    pub note: &'static str,
    /// Values below this are drawn at it (a log axis needs a floor).
    pub floor: f64,
}

impl CostChart {
    /// The stresses and the granular temperature against the reference.
    pub const STRESSES: Self = Self {
        titles: &["Speed against accuracy"],
        names: &["p", "τ", "T_g"],
        y_labels: &["relative error against the finest time step"],
        note: "left to right:\ncoarse to fine dt;\ngrey: noise floor\n(median 2 s.e.)",
        floor: 1e-5,
    };
    /// The measures without sampling noise.
    pub const EXACT: Self = Self {
        titles: &[
            "Energy balance of the steady window",
            "Trajectory against the finest step's",
        ],
        names: &["energy", "trajectory"],
        y_labels: &[
            "|energy residual| (dE - W + D) / W",
            "RMS distance (mean diameters)",
        ],
        note: "left to right:\ncoarse to fine dt",
        // f64 rounding: a skin moves a trajectory by about this much
        floor: 1e-16,
    };
}

/// A speed-accuracy chart of `cg study timestep`: for each setting, its
/// cost (seconds per strain) against each of the chart's measures.
pub fn cost_accuracy(
    rows: &[CostPoint],
    chart: &CostChart,
    stem: &Path,
) -> Result<Vec<PathBuf>, CliError> {
    let names = chart.names;
    let mut kinds: Vec<(f64, bool)> = rows.iter().map(|r| (r.skin, r.mixed)).collect();
    kinds.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    kinds.dedup();
    let mut skins: Vec<f64> = kinds.iter().map(|k| k.0).collect();
    skins.dedup();
    let panels = chart.titles.len();
    let mut series: Vec<Vec<Series>> = (0..panels).map(|_| Vec::new()).collect();
    for (q, name) in names.iter().enumerate() {
        for &(skin, mixed) in &kinds {
            let precision = if mixed { ", mixed" } else { "" };
            series[q.min(panels - 1)].push(Series {
                label: format!("{name}, skin {skin}{precision}"),
                points: rows
                    .iter()
                    .filter(|r| (r.skin, r.mixed) == (skin, mixed) && r.errors[q].is_finite())
                    .map(|r| Pt {
                        x: r.seconds_per_strain,
                        y: r.errors[q].max(chart.floor),
                        err: 0.0,
                        // within its own noise: not resolved
                        mark: if r.errors[q] < r.noise[q] {
                            Mark::Open
                        } else {
                            Mark::Filled
                        },
                    })
                    .collect(),
                model: Vec::new(),
                // a mixed-precision series in its f64 twin's colour, dotted
                colour: q * skins.len() + skins.iter().position(|&s| s == skin).unwrap_or(0),
                style: usize::from(mixed),
                joined: true,
            });
        }
    }
    // the band: the median of the points' noise floors
    let mut floors: Vec<f64> = rows
        .iter()
        .flat_map(|r| r.noise.iter().copied())
        .filter(|v| v.is_finite())
        .collect();
    floors.sort_by(f64::total_cmp);
    let band = floors.get(floors.len() / 2).copied();
    let styles = if kinds.iter().any(|k| k.1) {
        vec!["f64".to_string(), "mixed precision".to_string()]
    } else {
        Vec::new()
    };
    let charts: Vec<Chart<'_>> = series
        .into_iter()
        .enumerate()
        .map(|(k, series)| Chart {
            title: chart.titles[k],
            x_label: "cost: seconds per unit strain (one thread)",
            y_label: chart.y_labels[k],
            log_x: true,
            log_y: true,
            series,
            note: chart.note,
            levels: &[],
            band,
            styles: &styles,
            open: &["within its own", "noise (2 s.e.)"],
        })
        .collect();
    write_panels(stem, &charts, panels)
}

/// One setting of the time-step study, for [`cost_accuracy`].
#[derive(Debug, Clone)]
pub struct CostPoint {
    /// Verlet skin.
    pub skin: f64,
    /// Whether the pair forces ran in mixed precision.
    pub mixed: bool,
    /// Wall seconds per unit strain.
    pub seconds_per_strain: f64,
    /// The chart's measures, in the order of [`CostChart::names`] (NaN:
    /// not measured, left out).
    pub errors: Vec<f64>,
    /// Twice the combined standard error of each (NaN: unknown or none):
    /// values below it are not resolved.
    pub noise: Vec<f64>,
}

/// One kernel width of `cg study width`: `(width, cutoff, mean p, spread
/// of p(y), mean tau, spread of tau(y))`, lengths and stresses in the
/// project's units.
pub type WidthRow = (f64, f64, f64, f64, f64, f64);

/// The width plateau chart: y-means of p and tau (flat) and their spread
/// over y (falling) against the kernel width.
pub fn width_plateau(rows: &[WidthRow], stem: &Path) -> Result<Vec<PathBuf>, CliError> {
    let pt = |x: f64, y: f64| Pt {
        x,
        y,
        err: 0.0,
        mark: Mark::Filled,
    };
    let column = |colour: usize, label: &str, y: fn(&WidthRow) -> f64| Series {
        label: label.into(),
        points: rows.iter().map(|r| pt(r.0, y(r))).collect(),
        model: Vec::new(),
        colour,
        style: 0,
        joined: true,
    };
    let series = vec![
        column(0, "mean p", |r| r.2),
        column(1, "mean τ", |r| r.4),
        column(2, "spread p(y)", |r| r.3),
        column(3, "spread τ(y)", |r| r.5),
    ];
    write_both(
        stem,
        &Chart {
            title: "Coarse-graining width plateau",
            x_label: "kernel width w (xᵤ)",
            y_label: "stress (mᵤ / (xᵤ tᵤ²))",
            log_x: true,
            log_y: true,
            series,
            note: "means over y: flat;\nspread over y:\nnoise, falls with w",
            levels: &[],
            band: None,
            styles: &[],
            open: &["layered or", "banded"],
        },
    )
}

/// One run's layer order against strain: its label, the (strain, order)
/// points, and the strain of the onset of layering, if it layered.
pub type OrderCurve = (String, Vec<(f64, f64)>, Option<f64>);

/// Order parameters against strain for several runs (the transient into
/// layers): the layer order at each run's dominant count, and q6.
pub fn order_evolution(
    runs: &[OrderCurve],
    n: usize,
    stem: &Path,
) -> Result<Vec<PathBuf>, CliError> {
    let series = runs
        .iter()
        .enumerate()
        .map(|(colour, (label, pts, onset))| Series {
            label: label.clone(),
            points: pts
                .iter()
                .map(|&(x, y)| Pt {
                    x,
                    y,
                    err: 0.0,
                    // the snapshot where the layers set in, open
                    mark: if onset.is_some_and(|o| (x - o).abs() < 1e-9) {
                        Mark::Open
                    } else {
                        Mark::Filled
                    },
                })
                .collect(),
            model: Vec::new(),
            colour,
            style: 0,
            joined: true,
        })
        .collect();
    let random = 1.0 / (n.max(1) as f64).sqrt();
    write_both(
        stem,
        &Chart {
            title: "Layer order against strain",
            x_label: "strain",
            y_label: "layer order |<exp(2πi n y / L)>|",
            log_x: false,
            log_y: true,
            series,
            note: "dashed: 1/√N\n(random packing)\nand 0.2 (layered)",
            levels: &[random, cg_structure::report::LAYER_THRESHOLD],
            band: None,
            styles: &[],
            open: &["onset of", "layering"],
        },
    )
}

/// A snapshot figure: x-y projections of two snapshots (the first, the
/// transient; and the one nearest `strain`, default the last) coloured by
/// height y, the way the paper's Figure 3 shows layering.
pub fn snapshot(run: &Path, strain: Option<f64>, out: &Path) -> Result<Vec<PathBuf>, CliError> {
    register_font();
    let paths = cg_sim::read::RunPaths::open(run)?;
    let (snaps, table) = cg_sim::read::read_snapshots(&paths.particles)?;
    let first = &snaps[0];
    let last = match strain {
        Some(s) => cg_sim::read::nearest_snapshot(&snaps, s, "--strain")?,
        None => snaps.last().expect("non-empty"),
    };
    let title = table.params().map_or_else(String::new, |p| {
        format!("φ = {}, γ̇ = {:e}", p.system.phi, p.shear.rate)
    });
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| CliError::io(parent, e))?;
    }
    save(
        out,
        (1400, 760),
        &Snapshots {
            snaps: [first, last],
            title,
        },
    )
}

/// Two snapshots side by side, coloured by height.
struct Snapshots<'a> {
    snaps: [&'a cg_sim::read::Snapshot; 2],
    title: String,
}

impl Figure for Snapshots<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), CliError>
    where
        DB::ErrorType: 'static,
    {
        draw_snapshots(root, &self.snaps, &self.title)
    }
}

/// Colour of height `t` in [0, 1] (a blue-green-yellow ramp).
fn ramp(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let stops = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let x = t * (stops.len() - 1) as f64;
    let k = (x.floor() as usize).min(stops.len() - 2);
    let f = x - k as f64;
    let (a, b) = (stops[k], stops[k + 1]);
    RGBColor(
        (a.0 + f * (b.0 - a.0)) as u8,
        (a.1 + f * (b.1 - a.1)) as u8,
        (a.2 + f * (b.2 - a.2)) as u8,
    )
}

fn draw_snapshots<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    snaps: &[&cg_sim::read::Snapshot],
    title: &str,
) -> Result<(), CliError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(plot_err)?;
    let root = root.titled(title, ("sans-serif", 26)).map_err(plot_err)?;
    let panels = root.split_evenly((1, snaps.len()));
    for (area, s) in panels.iter().zip(snaps) {
        let b = s.sim_box;
        // room for the particles whose centres lie at the box edge, so no
        // circle reaches into the tick labels
        let pad = s.radius.iter().copied().fold(0.0, f64::max);
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!("strain {:.2} (slab one diameter thick in z)", s.strain),
                ("sans-serif", 20),
            )
            .margin(30)
            .margin_top(12)
            .x_label_area_size(44)
            .y_label_area_size(56)
            .build_cartesian_2d(-pad..b.lx + pad, -pad..b.ly + pad)
            .map_err(plot_err)?;
        let px_per_unit = {
            let (a, _) = chart.backend_coord(&(0.0, 0.0));
            let (c, _) = chart.backend_coord(&(1.0, 0.0));
            (c - a).abs() as f64
        };
        // a slab one diameter thick through the middle of the box in z,
        // back to front, so that layers show as rows rather than being
        // averaged away by the whole depth
        let mean_r = s.radius.iter().sum::<f64>() / s.radius.len().max(1) as f64;
        let mid = 0.5 * b.lz;
        let mut order: Vec<usize> = (0..s.pos.len())
            .filter(|&i| (s.pos[i].z - mid).abs() < mean_r)
            .collect();
        order.sort_by(|&i, &j| s.pos[i].z.total_cmp(&s.pos[j].z));
        chart
            .draw_series(order.iter().map(|&i| {
                let p = s.pos[i];
                let r = ((s.radius[i] * px_per_unit) as i32).max(1);
                Circle::new((p.x, p.y), r, ramp(p.y / b.ly).filled())
            }))
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("x (flow)")
            .y_desc("y (gradient)")
            .x_labels(5)
            .y_labels(6)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .disable_mesh()
            .draw()
            .map_err(plot_err)?;
    }
    root.present().map_err(plot_err)?;
    Ok(())
}

/// Profiles of a `cg profile` file (its first window): volume fraction,
/// velocity, stresses and temperature against height.
pub fn profiles(file: &Path, out: &Path) -> Result<Vec<PathBuf>, CliError> {
    register_font();
    let table = cg_sim::read::read_table(file)?;
    let window = table.numbers("window")?;
    let keep: Vec<usize> = (0..window.len()).filter(|&k| window[k] == 0.0).collect();
    let get = |n: &str| -> Result<Vec<f64>, CliError> {
        let c = table.numbers(n)?;
        Ok(keep.iter().map(|&k| c[k]).collect())
    };
    let y = get("y")?;
    let panels: Vec<Panel<'_>> = vec![
        ("volume fraction", vec![("φ", get("volume_fraction")?)]),
        ("velocity vₓ (xᵤ/tᵤ)", vec![("v_x", get("vx")?)]),
        (
            "stress (mᵤ/(xᵤ tᵤ²))",
            vec![("p", get("p")?), ("τ", get("tau")?)],
        ),
        (
            "granular temperature ((xᵤ/tᵤ)²)",
            vec![("T", get("temperature")?)],
        ),
    ];
    save(out, (1400, 900), &Profiles { y, panels })
}

type Panel<'a> = (&'a str, Vec<(&'a str, Vec<f64>)>);

/// Profiles against height, one panel a quantity.
struct Profiles<'a> {
    y: Vec<f64>,
    panels: Vec<Panel<'a>>,
}

impl Figure for Profiles<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), CliError>
    where
        DB::ErrorType: 'static,
    {
        draw_profiles(root, &self.y, &self.panels)
    }
}

fn draw_profiles<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    y: &[f64],
    panels: &[Panel<'_>],
) -> Result<(), CliError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(plot_err)?;
    let areas = root.split_evenly((2, 2));
    for (area, (label, curves)) in areas.iter().zip(panels) {
        let (x0, x1) = range_of(curves.iter().flat_map(|c| c.1.iter().copied()), false);
        let (y0, y1) = (
            0.0,
            y.last().copied().unwrap_or(1.0) + y.first().copied().unwrap_or(0.0),
        );
        let mut chart = ChartBuilder::on(area)
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc(*label)
            .y_desc("height y (xᵤ)")
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 18))
            .x_label_formatter(&|v| format_tick(*v))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(plot_err)?;
        for (k, (name, v)) in curves.iter().enumerate() {
            let col = PALETTE[k];
            chart
                .draw_series(LineSeries::new(
                    v.iter().zip(y).map(|(a, b)| (*a, *b)),
                    col.stroke_width(2),
                ))
                .map_err(plot_err)?
                .label(*name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.9))
            .label_font(("sans-serif", 15))
            .draw()
            .map_err(plot_err)?;
    }
    root.present().map_err(plot_err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_measures_keep_their_negative_points_on_a_linear_axis() {
        // N1 changes sign across a flow curve: a linear axis shows every
        // point, a logarithmic one only the positive
        let rows: Vec<cg_analysis::Summary> = [-0.02, 0.0, 0.03]
            .iter()
            .enumerate()
            .map(|(k, &n1)| cg_analysis::Summary {
                phi: 0.6,
                shear_rate: 10f64.powi(-(k as i32)),
                p: 2.0,
                n1: Some(n1),
                status: "finished".into(),
                steady: true,
                ..Default::default()
            })
            .collect();
        let t = FlowTable::of(&rows);
        let ys = |log_y| -> Vec<f64> {
            t.series(&t.n1_p, &t.n1_p_err, &t.rate, false, log_y)
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.y))
                .collect()
        };
        assert_eq!(ys(false), vec![-0.01, 0.0, 0.015]);
        assert_eq!(ys(true), vec![0.015]);
    }

    #[test]
    fn output_names_keep_their_dots() {
        assert_eq!(
            with_ext(Path::new("a/snap_phi0.55"), "png"),
            PathBuf::from("a/snap_phi0.55.png")
        );
        assert_eq!(
            with_ext(Path::new("a/fig.svg"), "png"),
            PathBuf::from("a/fig.png")
        );
        assert_eq!(with_ext(Path::new("fig"), "svg"), PathBuf::from("fig.svg"));
    }

    #[test]
    fn log_ticks_read_as_powers_of_ten() {
        for (v, label) in [
            (1e-3, "10⁻³"),
            (2e-3, "2×10⁻³"),
            (0.5, "5×10⁻¹"),
            (1.0, "1"),
            (2.0, "2"),
            (10.0, "10"),
            (100.0, "10²"),
            (1.5e4, "1.5×10⁴"),
            // a decade computed with rounding error is still the decade
            (0.1 * 3.0 / 3.0000000001, "10⁻¹"),
            (9.99999e-4, "10⁻³"),
            (1e-300, "10⁻³⁰⁰"),
        ] {
            assert_eq!(tick_label(v, true), label, "{v:e}");
        }
        // linear axes keep plain numbers
        assert_eq!(tick_label(0.25, false), "0.25");
    }

    #[test]
    fn extreme_values_give_finite_axes_and_few_ticks() {
        for log in [false, true] {
            for v in [
                vec![1e308, 1.0],
                vec![f64::MAX, f64::MIN_POSITIVE],
                vec![-f64::MAX, f64::MAX],
                vec![5e-324, 1e-300],
            ] {
                let (lo, hi) = range_of(v.iter().copied(), log);
                assert!(
                    lo.is_finite() && hi.is_finite() && lo < hi,
                    "{v:?}, log {log}: {lo} {hi}"
                );
                if log {
                    assert!(log_ticks(lo, hi).len() <= 700, "{v:?}");
                }
            }
        }
        assert!(log_ticks(1e-300, f64::INFINITY).len() <= 700);
    }

    #[test]
    fn log_axes_are_labelled_inside_a_decade() {
        // many decades: the decades alone
        assert_eq!(log_ticks(2e-5, 3.0), vec![1e-4, 1e-3, 1e-2, 1e-1, 1.0]);
        // under a decade (the speed-accuracy chart's cost axis): 2 and 5
        assert_eq!(log_ticks(0.15, 1.1), vec![0.2, 0.5, 1.0]);
        // a narrow range falls back to the finer mantissas
        let t = log_ticks(1.2, 2.5);
        assert_eq!(t, vec![1.5, 2.0]);
        for (lo, hi) in [(3e-7, 4e4), (0.9, 1.3), (5.0, 4000.0)] {
            assert!(log_ticks(lo, hi).iter().all(|v| (lo..=hi).contains(v)));
        }
    }

    #[test]
    fn a_companion_chart_sits_beside_its_stem() {
        for (stem, expect) in [
            ("out/timestep", "out/timestep-exact"),
            ("out/again.png", "out/again-exact"),
            ("again.svg", "again-exact"),
            // another extension is part of the name, as `with_ext` reads it
            ("run.v2", "run.v2-exact"),
        ] {
            assert_eq!(
                companion(Path::new(stem), "-exact"),
                PathBuf::from(expect),
                "{stem}"
            );
        }
    }

    #[test]
    fn ticks_read_well() {
        assert_eq!(format_tick(0.5), "0.5");
        assert_eq!(format_tick(1e-5), "1e-5");
        assert_eq!(format_tick(-1e-5), "-1e-5");
        assert_eq!(format_tick(5e-3), "5e-3");
        assert_eq!(format_tick(2.5e6), "2.5e6");
        assert_eq!(format_tick(100.0), "100");
        assert_eq!(format_tick(0.0345), "0.0345");
        assert_eq!(format_tick(1100.0), "1100");
    }
}
