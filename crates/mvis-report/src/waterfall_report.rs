//! Waterfall outputs, shared by `mvis disturbance` and `mvis run`: `waterfall.csv`
//! (`channel,speed_rpm,frequency_hz,amplitude`, then `time_s`), one `waterfall_<channel>.png`
//! per channel (frequency across, the run's segments down with their speed, log10 amplitude
//! as colour with a colour bar; the lines h·f_s faint on top), and the summary's `waterfall`
//! object stating window, overlap and amplitude correction.

use std::fmt::Write as _;
use std::path::Path;

use mvis_analysis::waterfall::Waterfall;
use plotters::prelude::*;

use crate::plot::ramp;
use serde::Serialize;

use crate::{ReportError, write_atomic};

/// One channel in the summary.
#[derive(Clone, Debug, Serialize)]
pub struct WaterfallChannelJson {
    /// Channel name.
    pub channel: String,
    /// Amplitude unit.
    pub unit: &'static str,
    /// The plot file.
    pub plot: String,
    /// The largest amplitude anywhere \[unit\].
    pub max_amplitude: f64,
}

/// The summary's `waterfall` object.
#[derive(Clone, Debug, Serialize)]
pub struct WaterfallJson {
    /// `waterfall.csv`.
    pub csv: &'static str,
    /// `flat_top`.
    pub window: &'static str,
    /// Segment length \[s\].
    pub segment_s: f64,
    /// Overlap of successive segments (0.75 = 75 %).
    pub overlap: f64,
    /// Bin width \[Hz\].
    pub bin_hz: f64,
    /// Segments (spectra) per channel.
    pub segments: usize,
    /// How amplitudes are corrected and combined.
    pub amplitude_correction: &'static str,
    /// The whole method in one sentence.
    pub method: String,
    /// The channels.
    pub channels: Vec<WaterfallChannelJson>,
}

/// How the amplitudes are corrected.
pub const AMPLITUDE_CORRECTION: &str = "2·|X_k|/Σw per axis (the flat-top window's coherent gain), then the vector amplitude of the three axes (a rotating vector of magnitude A reads A)";

/// The summary object, or `None` without waterfalls.
pub fn summary(waterfalls: &[Waterfall]) -> Option<WaterfallJson> {
    let first = waterfalls.first()?;
    Some(WaterfallJson {
        csv: "waterfall.csv",
        window: "flat_top",
        segment_s: first.settings.segment_s,
        overlap: first.settings.overlap,
        bin_hz: first.bin_hz,
        segments: first.times_s.len(),
        amplitude_correction: AMPLITUDE_CORRECTION,
        method: first.method(),
        channels: waterfalls
            .iter()
            .map(|w| WaterfallChannelJson {
                channel: w.channel.clone(),
                unit: w.unit,
                plot: format!("waterfall_{}.png", w.channel),
                max_amplitude: w.amplitude.iter().flatten().copied().fold(0.0, f64::max),
            })
            .collect(),
    })
}

/// `waterfall.csv`.
pub fn csv(waterfalls: &[Waterfall]) -> String {
    let mut s = String::from("channel,speed_rpm,frequency_hz,amplitude,time_s\n");
    for w in waterfalls {
        for ((row, speed), t) in w.amplitude.iter().zip(&w.speeds_rpm).zip(&w.times_s) {
            for (f, a) in w.frequencies_hz.iter().zip(row) {
                // Writing to a String cannot fail.
                let _ = writeln!(s, "{},{speed},{f},{a},{t}", w.channel);
            }
        }
    }
    s
}

/// Whether `name` is one of the files [`write_waterfalls`] writes: `waterfall.csv` and
/// `waterfall_<channel>.png`.
pub fn is_output(name: &str) -> bool {
    name == "waterfall.csv" || (name.starts_with("waterfall_") && name.ends_with(".png"))
}

/// What [`write_waterfalls`] wrote.
#[derive(Clone, Debug, Default)]
pub struct WrittenWaterfalls {
    /// `waterfall.csv` and the plots.
    pub files: Vec<std::path::PathBuf>,
    /// The PNG bytes of each waterfall's plot, in the waterfalls' order.
    pub pngs: Vec<Vec<u8>>,
}

/// Writes `waterfall.csv` and the plots into `dir` (nothing without waterfalls); `lines` are
/// the harmonic numbers h of the lines h·f_s drawn over the plots.
pub fn write_waterfalls(
    dir: &Path,
    title: &str,
    waterfalls: &[Waterfall],
    lines: &[f64],
) -> Result<WrittenWaterfalls, ReportError> {
    let mut written = WrittenWaterfalls::default();
    if waterfalls.is_empty() {
        return Ok(written);
    }
    let csv_path = dir.join("waterfall.csv");
    write_atomic(&csv_path, csv(waterfalls).as_bytes())?;
    written.files.push(csv_path);
    for w in waterfalls {
        let path = dir.join(format!("waterfall_{}.png", w.channel));
        written.pngs.push(render_png(title, w, lines, &path)?);
        written.files.push(path);
    }
    Ok(written)
}

/// Decades of amplitude shown below the peak.
const DECADES: f64 = 5.0;

/// Renders one waterfall as a PNG at `path` and returns its bytes.
pub fn render_png(
    title: &str,
    w: &Waterfall,
    lines: &[f64],
    path: &Path,
) -> Result<Vec<u8>, ReportError> {
    crate::plot::write_png(path, (1000, 760), |b| {
        draw(b, title, w, lines).map_err(ReportError::Plot)
    })
}

fn draw<DB: DrawingBackend>(
    backend: DB,
    title: &str,
    w: &Waterfall,
    lines: &[f64],
) -> Result<(), String> {
    let e = |x: &dyn std::fmt::Display| x.to_string();
    let root = backend.into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let (width, _) = root.dim_in_pixel();
    let (main, bar) = root.split_horizontally(width.saturating_sub(120));
    let peak = w.amplitude.iter().flatten().copied().fold(0.0, f64::max);
    let hi = if peak > 0.0 { peak.log10() } else { 0.0 };
    let lo = hi - DECADES;
    let rows = w.times_s.len().max(1);
    let f_max = w.frequencies_hz.last().copied().unwrap_or(1.0) + 0.5 * w.bin_hz;
    let mut chart = ChartBuilder::on(&main)
        .caption(
            format!("{title}: waterfall of {} [{}]", w.channel, w.unit),
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(96)
        .build_cartesian_2d(0f64..f_max, 0f64..rows as f64)
        .map_err(|x| e(&x))?;
    let speeds = w.speeds_rpm.clone();
    let times = w.times_s.clone();
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("frequency [Hz]")
        .y_desc("rotor speed [rpm] (time [s])")
        .y_labels(12)
        .y_label_formatter(&|r| {
            let i = (r.floor() as usize).min(speeds.len().saturating_sub(1));
            match (speeds.get(i), times.get(i)) {
                (Some(s), Some(t)) => format!("{s:.0} ({t:.1})"),
                _ => String::new(),
            }
        })
        .draw()
        .map_err(|x| e(&x))?;
    let half = 0.5 * w.bin_hz;
    let cells = w.amplitude.iter().enumerate().flat_map(|(r, row)| {
        w.frequencies_hz.iter().zip(row).map(move |(f, a)| {
            let v = if *a > 0.0 { a.log10() } else { lo };
            Rectangle::new(
                [(f - half, r as f64), (f + half, r as f64 + 1.0)],
                ramp((v - lo) / (hi - lo)).filled(),
            )
        })
    });
    chart.draw_series(cells).map_err(|x| e(&x))?;
    // The lines h·f_s, faint, through each segment's centre.
    for &h in lines {
        let pts: Vec<(f64, f64)> = w
            .speeds_rpm
            .iter()
            .enumerate()
            .map(|(r, s)| (h * s / 60.0, r as f64 + 0.5))
            .filter(|(f, _)| *f <= f_max)
            .collect();
        if pts.len() >= 2 {
            chart
                .draw_series(LineSeries::new(pts, WHITE.mix(0.35).stroke_width(1)))
                .map_err(|x| e(&x))?;
        }
    }
    crate::plot::draw_colour_bar(
        &bar,
        lo,
        hi,
        &format!("log10 amplitude [{}]", w.unit),
        &|v| format!("{v:.1}"),
    )
    .map_err(|x| x.to_string())?;
    root.present().map_err(|x| e(&x))
}
