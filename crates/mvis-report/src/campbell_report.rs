//! Outputs of `mvis campbell`: `campbell.csv` (`speed_rpm,mode,frequency_hz,damping_ratio,whirl`,
//! one row per mode per speed), `campbell.svg` (the modes against speed with the lines h·f_s
//! drawn over them and the crossings marked; `campbell.png` the same as a bitmap),
//! `campbell_lines.csv` (each disturbance line's steady base force and moment at each speed)
//! and `summary.json` (with `points`, `crossings` and each line's peak, which `--json`
//! prints).

use std::fmt::Write as _;

use mvis_analysis::campbell::{Campbell, LineResponse};
use serde::Serialize;

use crate::ReportError;
use crate::plot::{Chart, Series, render_png, render_svg};

/// One row of `campbell.csv` and of `points`.
#[derive(Clone, Debug, Serialize)]
pub struct PointJson {
    /// Rotor speed \[rpm\].
    pub speed_rpm: f64,
    /// Track number of the mode (1-based; frequency order at the first speed).
    pub mode: usize,
    /// Undamped natural frequency \[Hz\].
    pub frequency_hz: f64,
    /// Damping ratio \[-\].
    pub damping_ratio: f64,
    /// forward | backward | none.
    pub whirl: &'static str,
}

/// One crossing of a line with a mode.
#[derive(Clone, Debug, Serialize)]
pub struct CrossingJson {
    /// Rotor speed at the crossing \[rpm\].
    pub speed_rpm: f64,
    /// The line's harmonic number h.
    pub line: f64,
    /// The mode's track number.
    pub mode: usize,
    /// Frequency at the crossing \[Hz\].
    pub frequency_hz: f64,
    /// forward | backward | none.
    pub whirl: &'static str,
}

/// `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct CampbellSummary {
    /// `"campbell"`.
    pub command: &'static str,
    /// Scenario file.
    pub scenario: String,
    /// Title.
    pub title: String,
    /// mvis version.
    pub mvis_version: &'static str,
    /// flexible (the `[disturbance.wheel]` rotor on its bearings) | rigid (the rotor's
    /// momentum on the payload).
    pub rotor: &'static str,
    /// Lowest speed \[rpm\].
    pub from_rpm: f64,
    /// Highest speed \[rpm\].
    pub to_rpm: f64,
    /// Number of speeds.
    pub speeds: usize,
    /// The harmonic numbers h of the lines h·f_s.
    pub lines: Vec<f64>,
    /// How modes are followed and crossings found.
    pub method: &'static str,
    /// Every mode at every speed.
    pub points: Vec<PointJson>,
    /// Where the lines cross the modes.
    pub crossings: Vec<CrossingJson>,
    /// The base's steady response to each line against speed (`campbell_lines.csv`): per
    /// line, where it peaks.
    pub line_peaks: Vec<LinePeakJson>,
}

/// Where one line's transmitted wrench peaks over the speed range.
#[derive(Clone, Debug, Serialize)]
pub struct LinePeakJson {
    /// The line's harmonic number h.
    pub line: f64,
    /// static_imbalance | dynamic_imbalance | harmonic.
    pub source: &'static str,
    /// radial_force | axial_force | radial_torque.
    pub kind: &'static str,
    /// Speed of the peak \[rpm\].
    pub speed_rpm: f64,
    /// h·f_s there \[Hz\].
    pub frequency_hz: f64,
    /// The base force there \[N\] (force lines) or the base moment [N·m] (torque lines).
    pub transmitted: f64,
    /// `transmitted` over the line's own amplitude at that speed (1 when the rotor follows a
    /// rigid housing; 1/(2ζ) at a bearing mode on a stiff isolator).
    pub transmitted_per_disturbance: f64,
}

/// The peak of each line of `responses` (by harmonic number and source).
pub fn line_peaks(responses: &[LineResponse]) -> Vec<LinePeakJson> {
    let mut peaks: Vec<LinePeakJson> = Vec::new();
    for r in responses {
        let transmitted = match r.kind {
            mvis_cmg::HarmonicKind::RadialTorque => r.base_moment_n_m,
            _ => r.base_force_n,
        };
        let entry = LinePeakJson {
            line: r.line,
            source: r.source,
            kind: r.kind.as_str(),
            speed_rpm: r.speed_rpm,
            frequency_hz: r.frequency_hz,
            transmitted,
            transmitted_per_disturbance: if r.disturbance_amplitude > 0.0 {
                transmitted / r.disturbance_amplitude
            } else {
                0.0
            },
        };
        match peaks
            .iter_mut()
            .find(|p| p.line == r.line && p.source == r.source && p.kind == entry.kind)
        {
            Some(p) if p.transmitted < transmitted => *p = entry,
            Some(_) => {}
            None => peaks.push(entry),
        }
    }
    peaks
}

/// `campbell_lines.csv`: each line's steady base response at each speed.
pub fn lines_csv(responses: &[LineResponse]) -> String {
    let mut s = String::from(
        "speed_rpm,line,source,kind,frequency_hz,disturbance_amplitude,base_force_n,base_moment_n_m\n",
    );
    for r in responses {
        // Writing to a String cannot fail.
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{}",
            r.speed_rpm,
            r.line,
            r.source,
            r.kind.as_str(),
            r.frequency_hz,
            r.disturbance_amplitude,
            r.base_force_n,
            r.base_moment_n_m
        );
    }
    s
}

/// How the summary says modes are tracked.
pub const METHOD: &str = "linearised modes at each speed (the oscillatory modes of the bodies; strut internal poles left out); a mode keeps its number by the MAC of its shape against the previous speed; crossings where h·f_s − f_mode changes sign, linearly interpolated between speeds";

/// Builds the summary.
pub fn summary(
    scenario: &std::path::Path,
    title: &str,
    rotor: &'static str,
    c: &Campbell,
    responses: &[LineResponse],
) -> CampbellSummary {
    CampbellSummary {
        command: "campbell",
        scenario: scenario.display().to_string(),
        title: title.to_string(),
        mvis_version: env!("CARGO_PKG_VERSION"),
        rotor,
        from_rpm: c.speeds_rpm.first().copied().unwrap_or(0.0),
        to_rpm: c.speeds_rpm.last().copied().unwrap_or(0.0),
        speeds: c.speeds_rpm.len(),
        lines: c.lines.clone(),
        method: METHOD,
        points: c
            .points
            .iter()
            .map(|p| PointJson {
                speed_rpm: p.speed_rpm,
                mode: p.mode,
                frequency_hz: p.frequency_hz,
                damping_ratio: p.damping_ratio,
                whirl: p.whirl.as_str(),
            })
            .collect(),
        crossings: c
            .crossings
            .iter()
            .map(|x| CrossingJson {
                speed_rpm: x.speed_rpm,
                line: x.line,
                mode: x.mode,
                frequency_hz: x.frequency_hz,
                whirl: x.whirl.as_str(),
            })
            .collect(),
        line_peaks: line_peaks(responses),
    }
}

/// `campbell.csv`.
pub fn csv(c: &Campbell) -> String {
    let mut s = String::from("speed_rpm,mode,frequency_hz,damping_ratio,whirl\n");
    for p in &c.points {
        // Writing to a String cannot fail.
        let _ = writeln!(
            s,
            "{},{},{},{},{}",
            p.speed_rpm,
            p.mode,
            p.frequency_hz,
            p.damping_ratio,
            p.whirl.as_str()
        );
    }
    s
}

/// `campbell.svg`: each mode's frequency against speed (its label says its whirl), the lines
/// h·f_s dashed, the crossings as markers. The frequency axis ends at 1.2× the highest mode
/// or line that the speed range reaches, whichever is lower, so that a steep high harmonic
/// does not flatten the modes.
pub fn svg(title: &str, c: &Campbell) -> Result<String, ReportError> {
    render_svg(&[chart(title, c)], 1000, 700)
}

/// `campbell.png`: the same chart as [`svg`], as a bitmap, written to `path`.
pub fn png(title: &str, c: &Campbell, path: &std::path::Path) -> Result<(), ReportError> {
    render_png(&[chart(title, c)], 1000, 700, path).map(|_| ())
}

fn chart(title: &str, c: &Campbell) -> Chart {
    let mut ids: Vec<usize> = c.points.iter().map(|p| p.mode).collect();
    ids.sort_unstable();
    ids.dedup();
    let top_mode = c.points.iter().map(|p| p.frequency_hz).fold(0.0, f64::max);
    let to_rpm = c.speeds_rpm.last().copied().unwrap_or(0.0);
    let from_rpm = c.speeds_rpm.first().copied().unwrap_or(0.0);
    let f_cap = 1.2 * top_mode.max(1.0);
    let mut series = Vec::new();
    for id in ids {
        let pts: Vec<(f64, f64)> = c
            .points
            .iter()
            .filter(|p| p.mode == id)
            .map(|p| (p.speed_rpm, p.frequency_hz))
            .collect();
        let whirls: Vec<&str> = {
            let mut w: Vec<&str> = c
                .points
                .iter()
                .filter(|p| p.mode == id && p.whirl != mvis_hexapod::Whirl::None)
                .map(|p| p.whirl.as_str())
                .collect();
            w.dedup();
            w
        };
        let label = match whirls.as_slice() {
            [] => format!("mode {id}"),
            [w] => format!("mode {id} ({w})"),
            _ => format!("mode {id} ({})", whirls.join("/")),
        };
        series.push(Series::solid(label, pts));
    }
    for &h in &c.lines {
        // The line from the first speed to where it leaves the chart.
        let f_at = |rpm: f64| h * rpm / 60.0;
        let end_rpm = if f_at(to_rpm) > f_cap {
            60.0 * f_cap / h
        } else {
            to_rpm
        };
        if end_rpm > from_rpm {
            series.push(Series::dashed(
                format!("{h}×f_s"),
                vec![(from_rpm, f_at(from_rpm)), (end_rpm, f_at(end_rpm))],
            ));
        }
    }
    if !c.crossings.is_empty() {
        series.push(Series::markers(
            "crossings",
            c.crossings
                .iter()
                .filter(|x| x.frequency_hz <= f_cap)
                .map(|x| (x.speed_rpm, x.frequency_hz))
                .collect(),
        ));
    }
    Chart::new(
        format!("{title}: Campbell diagram"),
        "rotor speed [rpm]",
        "natural frequency [Hz]",
        series,
    )
}
