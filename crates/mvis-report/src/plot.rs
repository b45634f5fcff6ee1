//! Line charts rendered to SVG strings with plotters' SVG backend. SVG text needs no font
//! file, so plots render identically on a machine with no fonts installed.

use plotters::prelude::*;

use crate::ReportError;

/// Colours of successive series (colour-blind-friendly "Tableau 10").
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// A solid line.
    Solid,
    /// A dashed line (closed-form references drawn over simulated curves).
    Dashed,
    /// Circle markers, no line (expected spectral lines, sampled points).
    Markers,
    /// Square markers, no line (harmonic balance's periodic solutions, told apart from the
    /// linear curve they lie on).
    Squares,
    /// Black crosses, no line, outside the palette's rotation (points flagged on a curve,
    /// such as harmonic balance's unstable solutions: the other curves keep their colours).
    Crosses,
}

/// One curve.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Drawing style.
    pub style: Style,
    /// Its colour.
    pub colour: Colour,
}

/// A series' colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Colour {
    /// The palette's next free slot (crosses take none: they are black).
    Next,
    /// The palette's k-th slot, taking none (curves of one quantity by several methods share
    /// its colour and differ in style).
    Slot(usize),
    /// Grey, taking no slot (a legend key of a style).
    Grey,
}

impl Series {
    /// The series in the palette's slot `k` ([`Colour::Slot`]).
    pub fn in_slot(self, k: usize) -> Self {
        Self {
            colour: Colour::Slot(k),
            ..self
        }
    }
    /// The series in grey ([`Colour::Grey`]).
    pub fn grey(self) -> Self {
        Self {
            colour: Colour::Grey,
            ..self
        }
    }
    /// A solid series.
    pub fn solid(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: Style::Solid,
            colour: Colour::Next,
        }
    }
    /// A dashed series.
    pub fn dashed(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: Style::Dashed,
            colour: Colour::Next,
        }
    }
    /// A marker series.
    pub fn markers(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: Style::Markers,
            colour: Colour::Next,
        }
    }
    /// A series of square markers.
    pub fn squares(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: Style::Squares,
            colour: Colour::Next,
        }
    }
    /// A series of flagged points (black crosses).
    pub fn crosses(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: Style::Crosses,
            colour: Colour::Next,
        }
    }
}

/// One chart: title, axis labels with units, series.
#[derive(Clone, Debug)]
pub struct Chart {
    /// Title.
    pub title: String,
    /// X axis label, with unit.
    pub x_label: String,
    /// Y axis label, with unit.
    pub y_label: String,
    /// Curves.
    pub series: Vec<Series>,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// The legend in the lower left corner instead of the upper right (for curves that fall
    /// to the right).
    pub legend_lower_left: bool,
}

impl Chart {
    /// A chart with linear axes.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
        series: Vec<Series>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series,
            log_x: false,
            log_y: false,
            legend_lower_left: false,
        }
    }
}

fn bounds(series: &[Series], log_x: bool, log_y: bool) -> ((f64, f64), (f64, f64)) {
    let mut xr = (f64::INFINITY, f64::NEG_INFINITY);
    let mut yr = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for &(x, y) in &s.points {
            if x.is_finite() && y.is_finite() && (!log_x || x > 0.0) && (!log_y || y > 0.0) {
                xr = (xr.0.min(x), xr.1.max(x));
                yr = (yr.0.min(y), yr.1.max(y));
            }
        }
    }
    let pad = |r: (f64, f64), frac: f64| {
        if !r.0.is_finite() {
            return (0.0, 1.0);
        }
        let span = (r.1 - r.0).abs().max(1e-300);
        if r.1 - r.0 <= 0.0 {
            return (
                r.0 - 0.5 * span.max(r.0.abs() * 0.1 + 1e-30),
                r.1 + 0.5 * span.max(r.1.abs() * 0.1 + 1e-30),
            );
        }
        (r.0 - frac * span, r.1 + frac * span)
    };
    if log_y {
        // Pad by a factor, and keep at most 8 decades below the maximum.
        let hi = yr.1 * 1.5;
        let lo = (yr.0 / 1.5).max(hi * 1e-8);
        let x = if log_x { (xr.0, xr.1) } else { pad(xr, 0.0) };
        return (
            x,
            if lo.is_finite() && hi.is_finite() && lo < hi {
                (lo, hi)
            } else {
                (1e-12, 1.0)
            },
        );
    }
    if log_x {
        return ((xr.0, xr.1), pad(yr, 0.06));
    }
    (pad(xr, 0.0), pad(yr, 0.06))
}

/// A compact tick label: `0`, `250`, `0.015`, `1e-6`.
pub fn tick_label(v: f64) -> String {
    tick_label_on(v, 0.0)
}

/// A tick label on an axis spanning `span` (0: unknown): a tick within 1e-9 of the span of
/// zero is round-off of a zero tick and reads `0` (not `-1.1e-16`).
pub fn tick_label_on(v: f64, span: f64) -> String {
    if v == 0.0 || !v.is_finite() || v.abs() <= 1e-9 * span.abs() {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.1e}");
        return s.replace(".0e", "e");
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

macro_rules! draw_into {
    ($area:expr, $chart:expr, $xspec:expr, $yspec:expr, $xspan:expr, $yspan:expr) => {{
        let chart = $chart;
        let (xspan, yspan): (f64, f64) = ($xspan, $yspan);
        let mut ctx = ChartBuilder::on($area)
            .caption(&chart.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d($xspec, $yspec)
            .map_err(|e| e.to_string())?;
        ctx.configure_mesh()
            .x_desc(&chart.x_label)
            .y_desc(&chart.y_label)
            .x_label_formatter(&|v: &f64| tick_label_on(*v, xspan))
            .y_label_formatter(&|v: &f64| tick_label_on(*v, yspan))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|e| e.to_string())?;
        // Crosses take no palette slot: flagging a point does not recolour the next curves.
        let mut slot = 0;
        for s in &chart.series {
            let color = match s.colour {
                _ if s.style == Style::Crosses => BLACK,
                Colour::Slot(k) => PALETTE[k % PALETTE.len()],
                Colour::Grey => RGBColor(90, 90, 90),
                Colour::Next => {
                    let c = PALETTE[slot % PALETTE.len()];
                    slot += 1;
                    c
                }
            };
            let style = color.stroke_width(2);
            let pts = s.points.iter().copied().filter(|(x, y)| {
                x.is_finite()
                    && y.is_finite()
                    && (!chart.log_x || *x > 0.0)
                    && (!chart.log_y || *y > 0.0)
            });
            let legend = move |(x, y): (i32, i32)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            };
            // A series without a label has no legend entry (curves a key explains).
            let labelled = !s.label.is_empty();
            match s.style {
                Style::Solid => {
                    let anno = ctx
                        .draw_series(LineSeries::new(pts, style))
                        .map_err(|e| e.to_string())?;
                    if labelled {
                        anno.label(s.label.clone()).legend(legend);
                    }
                }
                Style::Dashed => {
                    // Its legend entry dashed too (it was a solid swatch, like a solid curve's).
                    let anno = ctx
                        .draw_series(DashedLineSeries::new(pts, 6, 4, style))
                        .map_err(|e| e.to_string())?;
                    if labelled {
                        anno.label(s.label.clone()).legend(move |(x, y)| {
                            EmptyElement::at((x, y))
                                + PathElement::new(vec![(0, 0), (6, 0)], color.stroke_width(2))
                                + PathElement::new(vec![(11, 0), (18, 0)], color.stroke_width(2))
                        });
                    }
                }
                Style::Squares => {
                    let anno = ctx
                        .draw_series(pts.map(|p| {
                            EmptyElement::at(p)
                                + Rectangle::new([(-4, -4), (4, 4)], color.stroke_width(2))
                        }))
                        .map_err(|e| e.to_string())?;
                    if labelled {
                        anno.label(s.label.clone()).legend(move |(x, y)| {
                            Rectangle::new([(x + 5, y - 4), (x + 13, y + 4)], color.stroke_width(2))
                        });
                    }
                }
                Style::Markers => {
                    let anno = ctx
                        .draw_series(pts.map(|p| Circle::new(p, 4, color.stroke_width(2))))
                        .map_err(|e| e.to_string())?;
                    if labelled {
                        anno.label(s.label.clone()).legend(move |(x, y)| {
                            Circle::new((x + 9, y), 4, color.stroke_width(2))
                        });
                    }
                }
                Style::Crosses => {
                    let anno = ctx
                        .draw_series(pts.map(|p| Cross::new(p, 5, color.stroke_width(2))))
                        .map_err(|e| e.to_string())?;
                    if labelled {
                        anno.label(s.label.clone())
                            .legend(move |(x, y)| Cross::new((x + 9, y), 5, color.stroke_width(2)));
                    }
                }
            }
        }
        ctx.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .position(if chart.legend_lower_left {
                SeriesLabelPosition::LowerLeft
            } else {
                SeriesLabelPosition::UpperRight
            })
            .draw()
            .map_err(|e| e.to_string())?;
        Ok(())
    }};
}

fn draw_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    chart: &Chart,
) -> Result<(), String> {
    let ((mut x0, x1), (y0, y1)) = bounds(&chart.series, chart.log_x, chart.log_y);
    // A log axis starts at a decade: plotters labels from the first decade inside the range,
    // so a sweep from 2 Hz had no frequency labels below 10 Hz.
    if chart.log_x && x0 > 0.0 && x0.is_finite() {
        x0 = 10f64.powf((x0.log10() + 1e-9).floor());
    }
    // Log axes have no zero tick: no span rule there.
    let (xs, ys) = (
        if chart.log_x { 0.0 } else { x1 - x0 },
        if chart.log_y { 0.0 } else { y1 - y0 },
    );
    match (chart.log_x, chart.log_y) {
        (false, false) => draw_into!(area, chart, x0..x1, y0..y1, xs, ys),
        (true, false) => draw_into!(area, chart, (x0..x1).log_scale(), y0..y1, xs, ys),
        (false, true) => draw_into!(area, chart, x0..x1, (y0..y1).log_scale(), xs, ys),
        (true, true) => draw_into!(
            area,
            chart,
            (x0..x1).log_scale(),
            (y0..y1).log_scale(),
            xs,
            ys
        ),
    }
}

/// Renders charts stacked vertically into one SVG document.
pub fn render_svg(charts: &[Chart], width: u32, height_each: u32) -> Result<String, ReportError> {
    // Text layout needs font metrics even for SVG.
    register_font_once()?;
    let mut svg = String::new();
    draw_stacked(
        SVGBackend::with_string(&mut svg, stacked_size(charts, width, height_each)),
        charts,
    )?;
    Ok(svg)
}

/// The size of `charts` stacked vertically \[px\].
fn stacked_size(charts: &[Chart], width: u32, height_each: u32) -> (u32, u32) {
    (width, height_each * charts.len().max(1) as u32)
}

/// Draws `charts` stacked vertically on a white `backend` (SVG or bitmap) and presents it.
fn draw_stacked<DB: DrawingBackend>(backend: DB, charts: &[Chart]) -> Result<(), ReportError> {
    let root = backend.into_drawing_area();
    root.fill(&WHITE)
        .map_err(|e| ReportError::Plot(e.to_string()))?;
    let areas = root.split_evenly((charts.len().max(1), 1));
    for (area, chart) in areas.iter().zip(charts) {
        draw_chart(area, chart).map_err(ReportError::Plot)?;
    }
    root.present().map_err(|e| ReportError::Plot(e.to_string()))
}

/// The font shipped with mvis for bitmap plots (DejaVu Sans; see `fonts/DejaVu-LICENSE.txt`).
/// Bitmap text needs a font file and a fresh machine may have none, so mvis never relies on
/// the system's fonts.
const FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

fn register_font_once() -> Result<(), ReportError> {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *ONCE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(ReportError::Plot(
            "the embedded font could not be loaded".into(),
        ))
    }
}

/// Renders charts stacked vertically into a PNG file at `path` and returns its bytes.
pub fn render_png(
    charts: &[Chart],
    width: u32,
    height_each: u32,
    path: &std::path::Path,
) -> Result<Vec<u8>, ReportError> {
    write_png(path, stacked_size(charts, width, height_each), |b| {
        draw_stacked(b, charts)
    })
}

/// Draws a `size` bitmap with `draw` and writes it as a PNG file at `path` (atomically:
/// a temporary sibling, renamed once complete, removed on failure); returns its bytes.
///
/// The PNG is deflated at the `png` crate's `Balanced` level (zlib's default, adaptive
/// filters): the Bode overview shrinks from 166 kB (plotters' own encoder, at its fast level)
/// to about 84 kB, pixel for pixel the same, and it is written three times (the file,
/// `run.mcap`, `run.rrd`). zlib's best level saves another 4 % for seven times the time
/// (0.14 s against 0.02 s on that image).
pub(crate) fn write_png(
    path: &std::path::Path,
    size: (u32, u32),
    draw: impl FnOnce(BitMapBackend<'_>) -> Result<(), ReportError>,
) -> Result<Vec<u8>, ReportError> {
    register_font_once()?;
    let (w, h) = size;
    let mut rgb = vec![0u8; 3 * w as usize * h as usize];
    draw(BitMapBackend::with_buffer(&mut rgb, size))?;
    let bytes = encode_png(&rgb, w, h)?;
    crate::atomic::write_atomic(path, &bytes)?;
    Ok(bytes)
}

/// An 8-bit RGB image (`rgb`, `w` × `h`, rows top to bottom) as PNG bytes.
fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, ReportError> {
    let mut bytes = Vec::new();
    let mut enc = png::Encoder::new(&mut bytes, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Balanced);
    let e = |e: png::EncodingError| ReportError::Plot(format!("PNG encoding: {e}"));
    let mut writer = enc.write_header().map_err(e)?;
    writer.write_image_data(rgb).map_err(e)?;
    writer.finish().map_err(e)?;
    Ok(bytes)
}

#[cfg(test)]
mod tick_tests {
    use super::*;

    /// Pins a bug: a tick at round-off distance from zero read `-1.1e-16`.
    #[test]
    fn a_round_off_tick_at_zero_reads_zero() {
        assert_eq!(tick_label_on(-1.1e-16, 0.02), "0");
        assert_eq!(tick_label_on(0.005, 0.02), "0.005");
        assert_eq!(tick_label_on(1e-6, 0.0), "1e-6");
    }
}

/// A heat map: z over a grid of x × y cells (`z[iy][ix]`, None for a missing cell, drawn
/// grey), with a colour bar labelled `z_label`. The axes are the cell indices labelled with
/// the grid's values (so log- and linearly spaced grids both read directly).
#[derive(Clone, Debug)]
pub struct HeatMap {
    /// Title.
    pub title: String,
    /// X axis label, with unit.
    pub x_label: String,
    /// Y axis label, with unit.
    pub y_label: String,
    /// Colour bar label, with unit.
    pub z_label: String,
    /// The x values of the columns.
    pub x: Vec<f64>,
    /// The y values of the rows.
    pub y: Vec<f64>,
    /// Values, `z[iy][ix]`.
    pub z: Vec<Vec<Option<f64>>>,
}

/// The viridis-like colour of t ∈ [0, 1] (a five-stop ramp, dark blue to yellow).
pub(crate) fn ramp(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = t * 4.0;
    let k = (s.floor() as usize).min(3);
    let u = s - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |p: f64, q: f64| (p + u * (q - p)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Renders a heat map as SVG.
pub fn render_heatmap_svg(map: &HeatMap, width: u32, height: u32) -> Result<String, ReportError> {
    register_font_once()?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        let e = |e: &dyn std::fmt::Display| ReportError::Plot(e.to_string());
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let (main, bar) = root.split_horizontally(width.saturating_sub(110));
        let values: Vec<f64> = map
            .z
            .iter()
            .flatten()
            .flatten()
            .copied()
            .filter(|v| v.is_finite())
            .collect();
        let (lo, hi) = values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let (lo, hi) = if lo.is_finite() && hi > lo {
            (lo, hi)
        } else if lo.is_finite() {
            (lo - 0.5, lo + 0.5)
        } else {
            (0.0, 1.0)
        };
        let (nx, ny) = (map.x.len().max(1), map.y.len().max(1));
        let mut chart = ChartBuilder::on(&main)
            .caption(&map.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(72)
            .build_cartesian_2d(0f64..nx as f64, 0f64..ny as f64)
            .map_err(|x| e(&x))?;
        let label_of = |v: &[f64], t: f64| -> String {
            let i = t.floor() as usize;
            v.get(i).map(|x| tick_label(*x)).unwrap_or_default()
        };
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(&map.x_label)
            .y_desc(&map.y_label)
            .x_labels(nx.min(10) * 2 + 1)
            .y_labels(ny.min(10) * 2 + 1)
            .x_label_formatter(&|t| {
                if (t.fract() - 0.5).abs() < 1e-9 {
                    label_of(&map.x, *t)
                } else {
                    String::new()
                }
            })
            .y_label_formatter(&|t| {
                if (t.fract() - 0.5).abs() < 1e-9 {
                    label_of(&map.y, *t)
                } else {
                    String::new()
                }
            })
            .draw()
            .map_err(|x| e(&x))?;
        let cells = map.z.iter().enumerate().flat_map(|(iy, row)| {
            row.iter().enumerate().map(move |(ix, v)| {
                let colour = match v {
                    Some(v) if v.is_finite() => ramp((v - lo) / (hi - lo)),
                    _ => RGBColor(190, 190, 190),
                };
                Rectangle::new(
                    [(ix as f64, iy as f64), (ix as f64 + 1.0, iy as f64 + 1.0)],
                    colour.filled(),
                )
            })
        });
        chart.draw_series(cells).map_err(|x| e(&x))?;
        draw_colour_bar(&bar, lo, hi, &map.z_label, &|v| tick_label_on(v, hi - lo))?;
        root.present().map_err(|x| e(&x))?;
    }
    Ok(svg)
}

/// A vertical colour bar from `lo` to `hi` (the [`ramp`] colours) labelled `label`, on `area`.
pub(crate) fn draw_colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    lo: f64,
    hi: f64,
    label: &str,
    tick: &dyn Fn(f64) -> String,
) -> Result<(), ReportError> {
    let e = |x: &dyn std::fmt::Display| ReportError::Plot(x.to_string());
    let mut cb = ChartBuilder::on(area)
        .margin_top(40)
        .margin_bottom(60)
        .margin_right(8)
        .y_label_area_size(60)
        .build_cartesian_2d(0f64..1.0, lo..hi)
        .map_err(|x| e(&x))?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 13))
        .y_desc(label)
        .y_label_formatter(&|v| tick(*v))
        .draw()
        .map_err(|x| e(&x))?;
    let steps = 64;
    cb.draw_series((0..steps).map(|k| {
        let (a, b) = (k as f64 / steps as f64, (k + 1) as f64 / steps as f64);
        Rectangle::new(
            [(0.0, lo + a * (hi - lo)), (1.0, lo + b * (hi - lo))],
            ramp(0.5 * (a + b)).filled(),
        )
    }))
    .map_err(|x| e(&x))?;
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// The tick labels of a chart's SVG (the text elements' contents).
    fn labels(svg: &str) -> Vec<String> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| t.split_once('>').and_then(|(_, r)| r.split_once("</text>")))
            .map(|(l, _)| l.trim().to_string())
            .collect()
    }

    /// Pins a review finding: a log frequency axis from 2 Hz had no label below 10 Hz
    /// (plotters labels from the first decade inside the range); it now starts at a decade.
    #[test]
    fn a_log_axis_starts_at_a_labelled_decade() {
        let mut c = Chart::new(
            "t",
            "frequency [Hz]",
            "y",
            vec![Series::solid(
                "s",
                vec![(2.0, 20.0), (50.0, 25.0), (100.0, 30.0)],
            )],
        );
        c.log_x = true;
        let svg = render_svg(&[c], 600, 300).unwrap();
        let l = labels(&svg);
        assert!(l.iter().any(|x| x == "1"), "{l:?}");
        assert!(
            l.iter().any(|x| x == "10") && l.iter().any(|x| x == "100"),
            "{l:?}"
        );
    }
}
