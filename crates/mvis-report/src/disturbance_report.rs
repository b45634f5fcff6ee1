//! Outputs of `mvis disturbance`: `disturbance.csv` (wrench time history), `spectrum.csv`
//! (amplitude spectra), `summary.json` (the expected lines with their measured amplitudes),
//! and SVG plots (spectrum with the expected lines marked; time history).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use mvis_analysis::disturbance::DisturbanceRun;
use mvis_model::{Disturbance, DisturbanceScenario};
use serde::Serialize;

use crate::plot::{Chart, Series, render_svg};
use crate::{ReportError, write_atomic};

/// One line of `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct LineJson {
    /// Frequency \[Hz\].
    pub frequency_hz: f64,
    /// radial_force | axial_force | radial_torque.
    pub kind: &'static str,
    /// Expected vector amplitude [N or N·m]: a rotating vector's magnitude, an axial
    /// line's amplitude (the semi-major axis of the ellipse the line traces; the same
    /// convention as `mvis run`).
    pub amplitude: f64,
    /// The vector amplitude measured by least squares on the known frequencies over the
    /// whole record [N or N·m]: of every line of this kind at this frequency together (a
    /// fit cannot tell coincident lines apart).
    pub measured_amplitude: f64,
    /// Where other lines of this kind share the frequency (an h = 1 harmonic beside the
    /// static imbalance, a table's repeated row): the expected vector amplitude of them all
    /// together, the phasor sum with their phases [N or N·m], which `measured_amplitude`
    /// measures; absent for a line of its own.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub combined_amplitude: Option<f64>,
    /// How many lines share this one's frequency and kind, itself included (1 for a line
    /// of its own).
    pub coincident_lines: usize,
    /// h_i (1 for imbalance terms).
    pub harmonic: f64,
    /// static_imbalance | dynamic_imbalance | harmonic | sine_force | sine_torque.
    pub source: &'static str,
}

/// `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct DisturbanceSummary {
    /// `"disturbance"`.
    pub command: &'static str,
    /// Scenario file.
    pub scenario: String,
    /// Title.
    pub title: String,
    /// mvis version.
    pub mvis_version: &'static str,
    /// cmg | sine | none.
    pub kind: &'static str,
    /// Duration \[s\].
    pub duration_s: f64,
    /// Sample step \[s\].
    pub sample_dt_s: f64,
    /// Spin rate at t = 0 \[rpm\] (CMG only).
    pub spin_rate_rpm: Option<f64>,
    /// Rotor momentum at t = 0 [N·m·s] (CMG only).
    pub momentum_n_m_s: Option<[f64; 3]>,
    /// Spectrum bin width \[Hz\].
    pub frequency_resolution_hz: f64,
    /// Expected lines (empty for a run-up: see `line_table_note`).
    pub lines: Vec<LineJson>,
    /// Why there is no line table, if there is none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub line_table_note: Option<String>,
    /// How line amplitudes are given.
    pub amplitude_convention: &'static str,
    /// The spectrum plot's upper frequency: 1.3× the top line at the top speed \[Hz\].
    pub plot_max_frequency_hz: f64,
    /// RMS of |F| over the run \[N\].
    pub force_rms_n: f64,
    /// RMS of |T| over the run [N·m].
    pub torque_rms_n_m: f64,
    /// The waterfalls of a run-up (`force` and `torque`): window, overlap, amplitude
    /// correction and files. Absent at constant speed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub waterfall: Option<crate::waterfall_report::WaterfallJson>,
    /// Why a run-up has no waterfall, if it has none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub waterfall_note: Option<String>,
    /// With a flexible wheel: the samples are the housing's, through the bearings.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub housing_note: Option<String>,
}

/// 1.3× the top line at the top speed (a run-up's end speed, not its start) \[Hz\].
fn plot_max_hz(run: &DisturbanceRun) -> f64 {
    run.top_line_hz.max(10.0) * 1.3
}

/// Builds the summary.
pub fn summary(sc: &DisturbanceScenario, run: &DisturbanceRun) -> DisturbanceSummary {
    let spectral_lines =
        mvis_analysis::cmg_run::merge_lines(&run.lines.iter().map(|(l, _)| *l).collect::<Vec<_>>());
    let n = run.samples.len().max(1) as f64;
    let f_rms = (run
        .samples
        .iter()
        .map(|s| s.force_n.norm_squared())
        .sum::<f64>()
        / n)
        .sqrt();
    let t_rms = (run
        .samples
        .iter()
        .map(|s| s.torque_n_m.norm_squared())
        .sum::<f64>()
        / n)
        .sqrt();
    let first = run.samples.first().copied().unwrap_or_default();
    let cmg = matches!(sc.disturbance, Disturbance::Cmg(_));
    DisturbanceSummary {
        command: "disturbance",
        scenario: sc.path.display().to_string(),
        title: sc.title.clone(),
        mvis_version: env!("CARGO_PKG_VERSION"),
        kind: match sc.disturbance {
            Disturbance::None => "none",
            Disturbance::Sine { .. } => "sine",
            Disturbance::Cmg(_) => "cmg",
        },
        duration_s: sc.duration_s,
        sample_dt_s: run.dt_s,
        spin_rate_rpm: cmg.then(|| first.spin_rate_rad_s * 60.0 / std::f64::consts::TAU),
        momentum_n_m_s: cmg.then(|| {
            [
                first.momentum_n_m_s.x,
                first.momentum_n_m_s.y,
                first.momentum_n_m_s.z,
            ]
        }),
        frequency_resolution_hz: run.frequencies_hz.get(1).copied().unwrap_or(0.0),
        lines: run
            .lines
            .iter()
            .map(|(l, m)| {
                // The lines the fit measures together: those of its spectral line
                // (`merge_lines`, the fit's own grouping) of the same kind, a sine's apart.
                let sine = |s: &str| s.starts_with("sine_");
                let same: Vec<&mvis_cmg::Line> = spectral_lines
                    .iter()
                    .find(|g| g.contains(l))
                    .into_iter()
                    .flatten()
                    .filter(|o| o.kind == l.kind && sine(o.source) == sine(l.source))
                    .collect();
                let combined = (same.len() > 1).then(|| {
                    let (re, im) = same.iter().fold((0.0, 0.0), |(re, im), o| {
                        (
                            re + o.amplitude * o.phase_rad.cos(),
                            im + o.amplitude * o.phase_rad.sin(),
                        )
                    });
                    re.hypot(im)
                });
                LineJson {
                    frequency_hz: l.frequency_hz,
                    kind: l.kind.as_str(),
                    amplitude: l.amplitude,
                    measured_amplitude: *m,
                    combined_amplitude: combined,
                    coincident_lines: same.len(),
                    harmonic: l.harmonic,
                    source: l.source,
                }
            })
            .collect(),
        line_table_note: run.line_table_note.clone(),
        plot_max_frequency_hz: plot_max_hz(run),
        amplitude_convention: "vector amplitude: the semi-major axis of the ellipse the line's vector traces (a rotating vector's magnitude)",
        force_rms_n: f_rms,
        torque_rms_n_m: t_rms,
        waterfall: crate::waterfall_report::summary(&run.waterfalls),
        waterfall_note: run.waterfall_note.clone(),
        housing_note: run.housing_note.clone(),
    }
}

/// Time-history CSV columns.
pub const DISTURBANCE_COLUMNS: [&str; 12] = [
    "t_s",
    "fx_n",
    "fy_n",
    "fz_n",
    "mx_n_m",
    "my_n_m",
    "mz_n_m",
    "hx_n_m_s",
    "hy_n_m_s",
    "hz_n_m_s",
    "spin_rate_rpm",
    "gimbal_angle_deg",
];

/// Whether `name` is one of the files [`write_disturbance_outputs`] writes (the caller
/// removes a previous run's first, so that none stays beside a run that writes fewer: a
/// waterfall beside a run without one).
pub fn is_output(name: &str) -> bool {
    matches!(
        name,
        "disturbance.csv"
            | "spectrum.csv"
            | "disturbance_spectrum.svg"
            | "disturbance_time.svg"
            | "summary.json"
    ) || crate::waterfall_report::is_output(name)
}

/// Writes all outputs (the caller has removed the previous run's: [`is_output`]); returns
/// the files written.
pub fn write_disturbance_outputs(
    out_dir: &Path,
    sc: &DisturbanceScenario,
    run: &DisturbanceRun,
) -> Result<Vec<PathBuf>, ReportError> {
    std::fs::create_dir_all(out_dir).map_err(|source| ReportError::Io {
        path: out_dir.to_path_buf(),
        source,
    })?;
    let mut written = Vec::new();
    let mut put = |name: &str, bytes: &[u8]| -> Result<(), ReportError> {
        let p = out_dir.join(name);
        write_atomic(&p, bytes)?;
        written.push(p);
        Ok(())
    };
    let mut csv = DISTURBANCE_COLUMNS.join(",");
    csv.push('\n');
    for (k, s) in run.samples.iter().enumerate() {
        let row = [
            k as f64 * run.dt_s,
            s.force_n.x,
            s.force_n.y,
            s.force_n.z,
            s.torque_n_m.x,
            s.torque_n_m.y,
            s.torque_n_m.z,
            s.momentum_n_m_s.x,
            s.momentum_n_m_s.y,
            s.momentum_n_m_s.z,
            s.spin_rate_rad_s * 60.0 / std::f64::consts::TAU,
            s.gimbal_angle_rad.to_degrees(),
        ];
        let cells: Vec<String> = row.iter().map(|v| v.to_string()).collect();
        let _ = writeln!(csv, "{}", cells.join(","));
    }
    put("disturbance.csv", csv.as_bytes())?;
    let mut spec = String::from("frequency_hz,fx_n,fy_n,fz_n,mx_n_m,my_n_m,mz_n_m\n");
    for (k, f) in run.frequencies_hz.iter().enumerate() {
        let _ = write!(spec, "{f}");
        for s in &run.spectra {
            let _ = write!(spec, ",{}", s[k]);
        }
        spec.push('\n');
    }
    put("spectrum.csv", spec.as_bytes())?;
    // Plots.
    let names = ["fx", "fy", "fz", "mx", "my", "mz"];
    let f_max = plot_max_hz(run);
    let band: Vec<usize> = (1..run.frequencies_hz.len())
        .filter(|&k| run.frequencies_hz[k] <= f_max)
        .collect();
    let spectrum_series = |range: std::ops::Range<usize>| -> Vec<Series> {
        range
            .map(|i| {
                Series::solid(
                    names[i],
                    band.iter()
                        .map(|&k| (run.frequencies_hz[k], run.spectra[i][k]))
                        .collect(),
                )
            })
            .collect()
    };
    let marks = |torque: bool| {
        Series::markers(
            "expected lines",
            run.lines
                .iter()
                .filter(|(l, _)| (l.kind == mvis_cmg::HarmonicKind::RadialTorque) == torque)
                .map(|(l, _)| (l.frequency_hz, l.amplitude))
                .collect(),
        )
    };
    let mut fchart = Chart::new(
        format!("{}: force amplitude spectrum (payload axes)", sc.title),
        "frequency [Hz]",
        "amplitude [N]",
        spectrum_series(0..3),
    );
    fchart.series.push(marks(false));
    fchart.log_y = true;
    let mut tchart = Chart::new(
        format!("{}: torque amplitude spectrum (payload axes)", sc.title),
        "frequency [Hz]",
        "amplitude [N·m]",
        spectrum_series(3..6),
    );
    tchart.series.push(marks(true));
    tchart.log_y = true;
    put(
        "disturbance_spectrum.svg",
        render_svg(&[fchart, tchart], 1000, 450)?.as_bytes(),
    )?;
    // Time history: the first 0.1 s (or the whole run), decimated to ≤ 4000 points.
    let n_show = ((0.1 / run.dt_s) as usize)
        .clamp(2, run.samples.len().max(2))
        .min(run.samples.len());
    let stride = (n_show / 4000).max(1);
    let pts = |f: fn(&mvis_cmg::DisturbanceSample) -> f64| -> Vec<(f64, f64)> {
        run.samples[..n_show]
            .iter()
            .enumerate()
            .step_by(stride)
            .map(|(k, s)| (k as f64 * run.dt_s, f(s)))
            .collect()
    };
    let force_t = Chart::new(
        format!("{}: force (payload axes)", sc.title),
        "time [s]",
        "force [N]",
        vec![
            Series::solid("fx", pts(|s| s.force_n.x)),
            Series::solid("fy", pts(|s| s.force_n.y)),
            Series::solid("fz", pts(|s| s.force_n.z)),
        ],
    );
    let torque_t = Chart::new(
        format!("{}: torque (payload axes)", sc.title),
        "time [s]",
        "torque [N·m]",
        vec![
            Series::solid("mx", pts(|s| s.torque_n_m.x)),
            Series::solid("my", pts(|s| s.torque_n_m.y)),
            Series::solid("mz", pts(|s| s.torque_n_m.z)),
        ],
    );
    put(
        "disturbance_time.svg",
        render_svg(&[force_t, torque_t], 1000, 380)?.as_bytes(),
    )?;
    let waterfalls = match &sc.disturbance {
        Disturbance::Cmg(model) => crate::waterfall_report::write_waterfalls(
            out_dir,
            &sc.title,
            &run.waterfalls,
            &mvis_analysis::campbell::cmg_lines(&model.spec),
        )?,
        _ => Default::default(),
    };
    let json = crate::json_checked(&out_dir.join("summary.json"), &summary(sc, run))?;
    put("summary.json", format!("{json}\n").as_bytes())?;
    written.extend(waterfalls.files);
    Ok(written)
}
