//! The chart engine the figures share, on plotters: axes (linear and
//! logarithmic, with power-of-ten ticks), series of points with error bars
//! and marks, model curves, reference levels and bands, legends, panels,
//! and rendering to PNG and SVG in memory, written through the safe writer.
//! Every figure uses the bundled DejaVu Sans, so no system font is needed.

use std::cell::Cell;
use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::prelude::*;

use crate::error::CliError;

pub(crate) static FONT: Once = Once::new();

pub(crate) fn register_font() {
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

thread_local! {
    /// Pixels a layout pixel while a figure renders ([`save_scaled`]): the
    /// layout (fonts, markers, margins) is drawn in layout pixels, so that
    /// one layout renders at screen size and at 300 dpi alike.
    static SCALE: Cell<f64> = const { Cell::new(1.0) };
    /// Markers' size relative to the layout's (smaller in a journal
    /// column, where points crowd).
    static MARKS: Cell<f64> = const { Cell::new(1.0) };
}

/// The marker radius at the current scale, pixels.
pub(crate) fn marker() -> i32 {
    (f64::from(R) * SCALE.with(Cell::get) * MARKS.with(Cell::get)).round() as i32
}

/// `v` layout pixels in pixels at the current scale.
pub(crate) fn px(v: i32) -> i32 {
    (f64::from(v) * SCALE.with(Cell::get)).round() as i32
}

/// A font or stroke size of `v` layout pixels at the current scale.
pub(crate) fn pz(v: u32) -> u32 {
    px(v as i32).max(1) as u32
}

/// Colours for up to eight series (Okabe-Ito, readable in colour-blind
/// vision and in grey).
pub(crate) const PALETTE: [RGBColor; 8] = [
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
pub(crate) enum Mark {
    /// A homogeneous steady state: a filled circle.
    Filled,
    /// Layered or banded: an open circle, as in the paper.
    Open,
    /// No steady state reached: a cross, without error bar.
    Cross,
    /// Layered or banded, and no steady state reached: a cross in an open
    /// circle.
    OpenCross,
}

/// One point of a flow curve.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Pt {
    pub(crate) x: f64,
    pub(crate) y: f64,
    pub(crate) err: f64,
    pub(crate) mark: Mark,
}

/// A labelled series of points (one volume fraction of one model).
pub(crate) struct Series {
    pub(crate) label: String,
    pub(crate) points: Vec<Pt>,
    /// A dashed model curve drawn in the series' colour.
    pub(crate) model: Vec<(f64, f64)>,
    /// Index of its colour in [`PALETTE`].
    pub(crate) colour: usize,
    /// Index of its line style in [`STYLES`] (one per simulation model).
    pub(crate) style: usize,
    /// Whether its points are joined by a line.
    pub(crate) joined: bool,
    /// Drawn pale and thin: a model shown for comparison behind another.
    pub(crate) faded: bool,
}

/// `c` mixed with white, 60 % white: the faded series' colour.
pub(crate) fn fade(c: RGBColor) -> RGBColor {
    let m = |v: u8| (255.0 - 0.4 * (255.0 - f64::from(v))).round() as u8;
    RGBColor(m(c.0), m(c.1), m(c.2))
}

/// Line styles told apart in the legend: solid, then dotted, then dash-dot
/// like (long dashes); the dense-rheology curves are dashed (8 on, 6 off).
pub(crate) const STYLES: [(u32, u32); 3] = [(0, 0), (2, 5), (14, 5)];

/// What to draw.
pub(crate) struct Chart<'a> {
    pub(crate) title: &'a str,
    pub(crate) x_label: &'a str,
    pub(crate) y_label: &'a str,
    pub(crate) log_x: bool,
    pub(crate) log_y: bool,
    pub(crate) series: Vec<Series>,
    pub(crate) note: &'a str,
    /// Horizontal reference levels, drawn dashed grey (and kept in range).
    pub(crate) levels: &'a [f64],
    /// A grey band from the bottom of the chart up to this level (a noise
    /// floor).
    pub(crate) band: Option<f64>,
    /// The line styles' meanings, when there is more than one.
    pub(crate) styles: &'a [String],
    /// What an open circle means, a line each.
    pub(crate) open: &'a [&'a str],
    /// An inset over this range of x (the paper's zoom on the high rates),
    /// drawn in the plot's lower right corner.
    pub(crate) inset: Option<(f64, f64)>,
}

pub(crate) fn plot_err(e: impl std::fmt::Display) -> CliError {
    CliError::Failed(format!("plotting failed: {e}"))
}

pub(crate) fn range_of(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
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

pub(crate) fn draw_chart<DB: DrawingBackend>(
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
        root.titled(c.title, ("sans-serif", pz(26)))
            .map_err(plot_err)?
    };
    let (plot_area, legend_area) = root.split_horizontally(w as i32 - legend_width(c));
    let (xr, yr) = draw_axes_and_series(&plot_area, c, [18, 8, 60, 90])?;
    if let Some((lo, hi)) = c.inset {
        let inset = Chart {
            title: "",
            x_label: "",
            y_label: "",
            series: c
                .series
                .iter()
                .map(|s| Series {
                    label: s.label.clone(),
                    points: s
                        .points
                        .iter()
                        .filter(|p| (lo..=hi).contains(&p.x))
                        .copied()
                        .collect(),
                    model: Vec::new(),
                    ..*s
                })
                .filter(|s| !s.points.is_empty())
                .collect(),
            note: "",
            levels: &[],
            band: None,
            inset: None,
            ..*c
        };
        // the lower right 40 % of the plot, inside its axes
        let base = plot_area.get_base_pixel();
        let (w, h) = (xr.end - xr.start, yr.end - yr.start);
        let area = plot_area.shrink(
            (
                xr.start - base.0 + (w as f64 * 0.58) as i32,
                yr.start - base.1 + (h as f64 * 0.56) as i32,
            ),
            ((w as f64 * 0.41) as u32, (h as f64 * 0.43) as u32),
        );
        area.fill(&WHITE).map_err(plot_err)?;
        draw_axes_and_series(&area, &inset, [4, 4, 30, 52])?;
    }
    draw_legend(&legend_area, c)?;
    Ok(())
}

/// The axes and series of `c` on `area` with margins `[margin, top,
/// x-label area, y-label area]` in layout pixels; returns the pixel
/// ranges of the plotting area.
fn draw_axes_and_series<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    c: &Chart<'_>,
    [margin, top, x_area, y_area]: [i32; 4],
) -> Result<(std::ops::Range<i32>, std::ops::Range<i32>), CliError>
where
    DB::ErrorType: 'static,
{
    let ((x0, x1), (y0, y1)) = extent(c);
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(px(margin))
        .margin_top(px(top))
        .x_label_area_size(px(x_area))
        .y_label_area_size(px(y_area));
    // one coordinate type per choice of axes
    Ok(match (c.log_x, c.log_y) {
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
    })
}

/// Marker radius, pixels.
pub(crate) const R: i32 = 6;

/// The x and y ranges that show every point, error bar, model curve and
/// level of `c`.
pub(crate) fn extent(c: &Chart<'_>) -> ((f64, f64), (f64, f64)) {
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
pub(crate) fn draw_plot<DB, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    c: &Chart<'_>,
    (x0, x1): (f64, f64),
) -> Result<(std::ops::Range<i32>, std::ops::Range<i32>), CliError>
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
        .label_style(("sans-serif", pz(17)))
        .axis_desc_style(("sans-serif", pz(20)))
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
                pz(6),
                pz(6),
                RGBColor(120, 120, 120).stroke_width(pz(2)),
            ))
            .map_err(plot_err)?;
    }
    // the faded series behind the others
    for s in c.series.iter().filter(|s| s.faded) {
        draw_series(chart, s)?;
    }
    for s in c.series.iter().filter(|s| !s.faded) {
        draw_series(chart, s)?;
    }
    Ok(chart.plotting_area().get_pixel_range())
}

/// One series: its line, its model curve, its error bars and markers.
pub(crate) fn draw_series<DB, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    s: &Series,
) -> Result<(), CliError>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let col = if s.faded {
        fade(PALETTE[s.colour % PALETTE.len()])
    } else {
        PALETTE[s.colour % PALETTE.len()]
    };
    let (r, width) = if s.faded {
        (marker() - px(1), pz(1))
    } else {
        (marker(), pz(2))
    };
    let mut pts = s.points.clone();
    pts.sort_by(|a, b| a.x.total_cmp(&b.x));
    let line = pts.iter().map(|p| (p.x, p.y));
    if s.joined {
        match STYLES[s.style % STYLES.len()] {
            (0, _) => chart
                .draw_series(LineSeries::new(line, col.stroke_width(width)))
                .map_err(plot_err)?,
            (on, off) => chart
                .draw_series(DashedLineSeries::new(
                    line,
                    pz(on),
                    pz(off),
                    col.stroke_width(width),
                ))
                .map_err(plot_err)?,
        };
    }
    if !s.model.is_empty() {
        chart
            .draw_series(DashedLineSeries::new(
                s.model.iter().copied(),
                pz(8),
                pz(6),
                col.stroke_width(width),
            ))
            .map_err(plot_err)?;
    }
    for p in &pts {
        // error bars only where they reach beyond the marker
        let (_, yp) = chart.backend_coord(&(p.x, p.y));
        let (_, yt) = chart.backend_coord(&(p.x, p.y + p.err));
        if p.err.is_finite() && (yp - yt).abs() > r {
            chart
                .draw_series(std::iter::once(ErrorBar::new_vertical(
                    p.x,
                    p.y - p.err,
                    p.y,
                    p.y + p.err,
                    col.stroke_width(width),
                    pz(10),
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
                .map(|p| Circle::new((p.x, p.y), r, col.filled())),
        )
        .map_err(plot_err)?;
    chart
        .draw_series(
            pts.iter()
                .filter(|p| matches!(p.mark, Mark::Open | Mark::OpenCross))
                .map(|p| Circle::new((p.x, p.y), r, ShapeStyle::from(&WHITE).filled())),
        )
        .map_err(plot_err)?;
    chart
        .draw_series(
            pts.iter()
                .filter(|p| matches!(p.mark, Mark::Open | Mark::OpenCross))
                .map(|p| Circle::new((p.x, p.y), r, col.stroke_width(width))),
        )
        .map_err(plot_err)?;
    chart
        .draw_series(
            pts.iter()
                .filter(|p| p.mark == Mark::Cross)
                .map(|p| Cross::new((p.x, p.y), r, col.stroke_width(width))),
        )
        .map_err(plot_err)?;
    chart
        .draw_series(
            pts.iter()
                .filter(|p| p.mark == Mark::OpenCross)
                .map(|p| Cross::new((p.x, p.y), r * 3 / 5, col.stroke_width(width))),
        )
        .map_err(plot_err)?;
    Ok(())
}

/// The legend beside the plot, where it hides no data: a marker per
/// colour, a line per style, the open and crossed markers, the note.
/// The legend column's width, pixels: its longest line (about 9 pixels a
/// character at its 16-pixel font) past the marker, so that a short legend
/// leaves the plot its room.
pub(crate) fn legend_width(c: &Chart<'_>) -> i32 {
    let lines = c
        .series
        .iter()
        .map(|s| s.label.as_str())
        .chain(c.styles.iter().flat_map(|m| m.split(", ")))
        .chain(c.open.iter().copied())
        .chain(c.note.split('\n'))
        .chain(["no steady"]);
    let longest = lines.map(|l| l.chars().count()).max().unwrap_or(0) as i32;
    px((46 + 9 * longest).clamp(110, 230))
}

pub(crate) fn draw_legend<DB: DrawingBackend>(
    legend_area: &DrawingArea<DB, Shift>,
    c: &Chart<'_>,
) -> Result<(), CliError>
where
    DB::ErrorType: 'static,
{
    // the legend beside the plot, where it hides no data
    let text = |s: &str, at: (i32, i32), size: u32| {
        Text::new(
            s.to_string(),
            (px(at.0), px(at.1)),
            ("sans-serif", pz(size)).into_font(),
        )
    };
    let mut y = 40;
    let mut shown = Vec::new();
    for s in &c.series {
        if shown.contains(&s.colour) {
            continue;
        }
        shown.push(s.colour);
        let col = PALETTE[s.colour % PALETTE.len()];
        // a series drawn open throughout (the layering diagram's layered
        // verdicts) shows open in the legend too
        let open = !s.points.is_empty()
            && s.points
                .iter()
                .all(|p| matches!(p.mark, Mark::Open | Mark::OpenCross));
        let style = if open {
            col.stroke_width(pz(2))
        } else {
            col.filled()
        };
        legend_area
            .draw(&Circle::new((px(14), px(y)), marker(), style))
            .map_err(plot_err)?;
        legend_area
            .draw(&text(&s.label, (28, y - 9), 16))
            .map_err(plot_err)?;
        y += 26;
    }
    if c.styles.len() > 1 {
        for (k, name) in c.styles.iter().enumerate() {
            y += 12;
            let ends = [(px(4), px(y)), (px(40), px(y))];
            match STYLES[k % STYLES.len()] {
                (0, _) => legend_area
                    .draw(&PathElement::new(ends, BLACK.stroke_width(pz(2))))
                    .map_err(plot_err)?,
                (on, off) => {
                    for seg in (4..40).step_by((on + off) as usize) {
                        let end = (seg + on as i32).min(40);
                        legend_area
                            .draw(&PathElement::new(
                                [(px(seg), px(y)), (px(end), px(y))],
                                BLACK.stroke_width(pz(2)),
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
    if any(Mark::Open) || any(Mark::OpenCross) {
        y += 10;
        legend_area
            .draw(&Circle::new(
                (px(14), px(y)),
                marker(),
                BLACK.stroke_width(pz(2)),
            ))
            .map_err(plot_err)?;
        for (k, line) in c.open.iter().enumerate() {
            legend_area
                .draw(&text(line, (30, y - 10 + 18 * k as i32), 16))
                .map_err(plot_err)?;
        }
        y += 2 + 18 * c.open.len().saturating_sub(1) as i32;
    }
    if any(Mark::Cross) || any(Mark::OpenCross) {
        y += 14;
        legend_area
            .draw(&Cross::new(
                (px(14), px(y)),
                marker(),
                BLACK.stroke_width(pz(2)),
            ))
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
pub(crate) fn log_axis(lo: f64, hi: f64) -> impl Ranged<ValueType = f64> + ValueFormatter<f64> {
    (lo..hi).log_scale().with_key_points(log_ticks(lo, hi))
}

/// Where a logarithmic axis over `lo..hi` carries labels: the decades, and
/// where those are fewer than three, the 2 and 5 of each decade as well,
/// then 1.5, 3 and 7 (an axis spanning less than a decade would otherwise
/// carry one label or none).
pub(crate) fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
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
pub(crate) fn tick_label(v: f64, log: bool) -> String {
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
pub(crate) fn superscript(e: i32) -> String {
    e.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            d => ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹']
                [d.to_digit(10).expect("a digit") as usize],
        })
        .collect()
}

pub(crate) fn format_tick(v: f64) -> String {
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
pub(crate) fn with_ext(stem: &Path, ext: &str) -> PathBuf {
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
pub(crate) fn write_both(stem: &Path, c: &Chart<'_>) -> Result<Vec<PathBuf>, CliError> {
    write_panels(stem, std::slice::from_ref(c), 1)
}

/// What a figure draws into the drawing area of any backend, so that one
/// routine renders it as PNG and SVG.
pub(crate) trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), CliError>
    where
        DB::ErrorType: 'static;
}

/// Render `fig` laid out on `layout` layout pixels at `scale` pixels each
/// (markers `marks` times their layout size),
/// and write it as `stem.png` and `stem.svg`; the SVG declares its width as
/// `width_mm` millimetres where given (a journal's column).
pub(crate) fn save_scaled(
    stem: &Path,
    layout: (u32, u32),
    (scale, marks): (f64, f64),
    width_mm: Option<f64>,
    fig: &impl Figure,
) -> Result<Vec<PathBuf>, CliError> {
    let size = (
        (f64::from(layout.0) * scale).round() as u32,
        (f64::from(layout.1) * scale).round() as u32,
    );
    SCALE.with(|s| s.set(scale));
    MARKS.with(|s| s.set(marks));
    let written = save_at(stem, size, width_mm, fig);
    SCALE.with(|s| s.set(1.0));
    MARKS.with(|s| s.set(1.0));
    written
}

/// Render `fig` at `size` pixels in memory and write it as `stem.png` and
/// `stem.svg` through the safe writer (never through a link, whole or not
/// at all, never among a run's or a sweep's own files).
pub(crate) fn save(
    stem: &Path,
    size: (u32, u32),
    fig: &impl Figure,
) -> Result<Vec<PathBuf>, CliError> {
    save_at(stem, size, None, fig)
}

fn save_at(
    stem: &Path,
    size: (u32, u32),
    width_mm: Option<f64>,
    fig: &impl Figure,
) -> Result<Vec<PathBuf>, CliError> {
    use image::ImageEncoder;
    // `out/`, `.` or `..` would name hidden files `.png` beside or inside it
    if stem.file_name().is_none()
        || stem.as_os_str().to_string_lossy().ends_with('/')
        || stem.is_dir()
    {
        return Err(CliError::Usage(format!(
            "--out {}: is a folder; give the figure's name without extension (FOLDER/NAME writes \
             FOLDER/NAME.png and FOLDER/NAME.svg)",
            stem.display()
        )));
    }
    let (png, svg) = (with_ext(stem, "png"), with_ext(stem, "svg"));
    // both refused before either is written
    for file in [&png, &svg] {
        cg_format::folder::refuse_run_file(file)?;
        cg_format::atomic::check_target(file)?;
    }
    let mut rgb = vec![0u8; 3 * size.0 as usize * size.1 as usize];
    fig.draw(BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area())?;
    let mut encoded = Vec::new();
    image::codecs::png::PngEncoder::new(&mut encoded)
        .write_image(&rgb, size.0, size.1, image::ColorType::Rgb8)
        .map_err(|e| {
            CliError::Failed(format!("{}: cannot encode the figure: {e}", png.display()))
        })?;
    cg_format::atomic::write(&png, &encoded)?;
    let mut text = String::new();
    fig.draw(SVGBackend::with_string(&mut text, size).into_drawing_area())?;
    if let Some(mm) = width_mm {
        // the same drawing, declared at its physical size
        let (from, to) = (
            format!("<svg width=\"{}\" height=\"{}\"", size.0, size.1),
            format!(
                "<svg width=\"{mm:.1}mm\" height=\"{:.1}mm\"",
                mm * f64::from(size.1) / f64::from(size.0)
            ),
        );
        text = text.replacen(&from, &to, 1);
    }
    cg_format::atomic::write(&svg, text.as_bytes())?;
    Ok(vec![png, svg])
}

/// Charts side by side, `cols` a row.
pub(crate) struct Panels<'a, 'b> {
    pub(crate) charts: &'a [Chart<'b>],
    pub(crate) cols: usize,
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
pub(crate) fn write_panels(
    stem: &Path,
    charts: &[Chart<'_>],
    cols: usize,
) -> Result<Vec<PathBuf>, CliError> {
    register_font();
    let cols = cols.clamp(1, charts.len().max(1));
    let size = (
        1000 * cols as u32,
        750 * charts.len().div_ceil(cols).max(1) as u32,
    );
    save(stem, size, &Panels { charts, cols })
}

#[cfg(test)]
mod tests {
    use super::*;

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
