//! `mvis run`, `mvis transmissibility` and `mvis compare`.

use std::path::{Path, PathBuf};

use anyhow::Context;
use mvis_analysis::transmissibility::{
    Kind, Point, TransmissibilityError, metrics, refine_linear_metrics, run_request,
    spec_from_request,
};
use mvis_model::{Disturbance, IsolatorScenario};
use mvis_record::Recorder as _;
use serde::Serialize;

use crate::{Cli, Failure, out_dir_for, progress, write_json};

/// Which recordings to write.
#[derive(Clone, Copy, Debug)]
pub struct Sinks {
    /// run.mcap.
    pub mcap: bool,
    /// run.rrd.
    pub rerun: bool,
}

impl Sinks {
    /// Whether any recording is written.
    pub fn any(self) -> bool {
        self.mcap || self.rerun
    }
}

/// The signal that asked the run to stop (SIGINT from Ctrl-C, SIGTERM from a batch
/// scheduler at its time limit), 0 while none has: long loops stop, the recordings are
/// finalised and marked incomplete, and the exit code is 128 + the signal (130, 143).
static STOP_SIGNAL: std::sync::LazyLock<std::sync::Arc<std::sync::atomic::AtomicUsize>> =
    std::sync::LazyLock::new(|| std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0)));

/// Installs the SIGINT and SIGTERM handlers once; a handler that cannot be installed is
/// reported (the run goes on, but that signal then kills it without finalising).
pub(crate) fn install_signal_handlers() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        for (name, signal) in [
            ("SIGINT", signal_hook::consts::SIGINT),
            ("SIGTERM", signal_hook::consts::SIGTERM),
        ] {
            let flag = std::sync::Arc::clone(&STOP_SIGNAL);
            if let Err(e) = signal_hook::flag::register_usize(signal, flag, signal as usize) {
                eprintln!(
                    "warning: cannot install the {name} handler ({e}): that signal will stop mvis without finalising the recordings"
                );
            }
        }
    });
}

/// Prints the expected work of a long computation before it starts (over
/// [`ANNOUNCE_WORK_S`](mvis_analysis::run_plan::ANNOUNCE_WORK_S) of estimated wall time).
pub(crate) fn announce_work(cli: &Cli, what: &str, steps: Option<f64>, threads: usize) {
    use mvis_analysis::run_plan::{ANNOUNCE_WORK_S, SECONDS_PER_STEP, describe_work};
    if let Some(steps) = steps
        && steps * SECONDS_PER_STEP / threads.max(1) as f64 > ANNOUNCE_WORK_S
        && !cli.quiet
    {
        eprintln!(
            "note: {what} is about {} (Ctrl-C stops it and keeps what was simulated)",
            describe_work(steps, threads)
        );
    }
}

fn interrupted() -> bool {
    stop_signal() != 0
}

/// The signal that stopped the run (0: none).
pub(crate) fn stop_signal() -> usize {
    STOP_SIGNAL.load(std::sync::atomic::Ordering::SeqCst)
}

/// What the recorders are told about a scenario: the rates and the 3D scene's
/// magnification come from the plan (`[recording] exaggeration` overrides the automatic
/// magnification), the recording id from the run's identity.
/// The files `mvis run` and `mvis transmissibility` write, by name (the `bode_*` plots by
/// prefix): a new run into a folder removes the previous run's, so that an interrupted run,
/// a run without recordings or a scenario without transmissibility never leaves stale results
/// of another run beside its own. Only these names are touched.
const RUN_OUTPUTS: [&str; 6] = [
    "summary.json",
    "run.mcap",
    "run.rrd",
    "cmg_spectra.csv",
    "cmg_spectrum.svg",
    "transmissibility.csv",
];

pub(crate) fn remove_stale_outputs(dir: &Path) -> Result<(), Failure> {
    let entries = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot list the output folder", dir.display()))?;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let ours = RUN_OUTPUTS.contains(&name.as_str())
            || ((name.starts_with("bode_") || name.starts_with("amplitude_family_"))
                && (name.ends_with(".svg") || name.ends_with(".png")));
        if ours && e.file_type().is_ok_and(|t| t.is_file()) {
            std::fs::remove_file(e.path()).with_context(|| {
                format!(
                    "{}: cannot remove the previous run's file",
                    e.path().display()
                )
            })?;
        }
    }
    Ok(())
}

/// The recorder's channel group of a scenario's `[recording] channels` entry.
fn recorded_channel(c: mvis_model::isolator_scenario::RecordingChannel) -> mvis_record::Channels {
    use mvis_model::isolator_scenario::RecordingChannel as C;
    use mvis_record::Channels;
    match c {
        C::Poses => Channels::POSES,
        C::Scene => Channels::SCENE,
        C::Struts => Channels::STRUTS,
        C::Twist => Channels::TWIST,
        C::Disturbance => Channels::DISTURBANCE,
        C::BaseWrench => Channels::BASE_WRENCH,
        C::Transmissibility => Channels::TRANSMISSIBILITY,
        C::Spectra => Channels::SPECTRA,
    }
}

/// Without a plan (`mvis transmissibility` records no time series) the defaults apply.
pub(crate) fn run_meta(
    sc: &IsolatorScenario,
    plan: Option<&mvis_analysis::run_plan::RunPlan>,
    dir: &Path,
) -> mvis_record::RunMeta {
    let r = &sc.recording;
    let options = mvis_record::RecordingOptions {
        rate_hz: plan.map_or(mvis_analysis::run_plan::DEFAULT_RECORD_RATE_HZ, |p| {
            p.record_rate_hz
        }),
        channels: r
            .channels
            .as_ref()
            .map(|c| mvis_record::Channels::union(c.iter().map(|&c| recorded_channel(c))))
            .unwrap_or(mvis_record::Channels::ALL),
        magnification: r
            .exaggeration
            .unwrap_or_else(|| plan.map_or(1.0, |p| p.motion.magnification())),
        scene_rate_hz: mvis_record::scene::SCENE_RATE_HZ,
    };
    let boxes = |v: &[mvis_model::VisualBox]| {
        v.iter()
            .map(|b| mvis_record::SceneBox {
                size_m: b.size_m,
                pose: b.root_from_box,
            })
            .collect()
    };
    let iso = &sc.isolator;
    let model = serde_json::json!({
        "payload": {"mass_kg": iso.payload.mass_kg, "com_m": [iso.payload.com_m.x, iso.payload.com_m.y, iso.payload.com_m.z],
                    "inertia_kg_m2": (0..3).map(|i| (0..3).map(|j| iso.payload.inertia_kg_m2[(i, j)]).collect::<Vec<_>>()).collect::<Vec<_>>()},
        "base_anchors_m": iso.hexapod.base_anchors_m.iter().map(|a| [a.x, a.y, a.z]).collect::<Vec<_>>(),
        "payload_anchors_m": iso.hexapod.payload_anchors_m.iter().map(|a| [a.x, a.y, a.z]).collect::<Vec<_>>(),
        "strut_laws": iso.struts.iter().map(|s| s.law.name()).collect::<Vec<_>>(),
        "strut_parallel_stiffness_n_per_m": iso.struts.iter().map(|s| s.parallel_stiffness_n_per_m).collect::<Vec<_>>(),
        "base": match iso.base { mvis_hexapod::BaseKind::Fixed => "fixed", mvis_hexapod::BaseKind::Prescribed => "prescribed", mvis_hexapod::BaseKind::Free(_) => "free" },
        "internal_momentum_n_m_s": [iso.internal_momentum_n_m_s.x, iso.internal_momentum_n_m_s.y, iso.internal_momentum_n_m_s.z],
    });
    let version = env!("CARGO_PKG_VERSION");
    // The same scenario, seed and output folder give the same id (the outputs are
    // deterministic); any difference gives another.
    let dir_abs = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
    let id_source = format!(
        "{}\n{}\n{:?}\n{}\n{}",
        dir_abs.display(),
        sc.path.display(),
        plan.and_then(|p| p.seed),
        version,
        sc.source_text
    );
    mvis_record::RunMeta {
        title: sc.title.clone(),
        recording_id: mvis_record::recording_id(&id_source),
        scenario_path: sc.path.display().to_string(),
        scenario_text: sc.source_text.clone(),
        urdf_files: sc
            .urdf_files
            .iter()
            .map(|(p, t)| (p.display().to_string(), t.clone()))
            .collect(),
        model_json: model.to_string(),
        mvis_version: version.to_string(),
        base_anchors_m: iso.hexapod.base_anchors_m,
        payload_anchors_m: iso.hexapod.payload_anchors_m,
        payload_com_m: iso.payload.com_m,
        payload_boxes: boxes(&sc.payload_visuals),
        base_boxes: boxes(&sc.base_visuals),
        base_moves: !matches!(iso.base, mvis_hexapod::BaseKind::Fixed),
        rotor_center_m: match &sc.disturbance {
            Disturbance::Cmg(m) => Some(m.spec.rotor_center_m),
            _ => None,
        },
        seed: match &sc.disturbance {
            Disturbance::Cmg(m) => Some(m.spec.seed),
            _ => None,
        },
        tension_scale_n: plan.map_or(1.0, |p| p.tension_scale_n),
        settle_s: sc.settle_s,
        duration_s: sc.duration_s,
        options,
    }
}

/// The CMG run's spectra for the recordings: vector amplitude spectra of the transmitted
/// force and moment against the rigid mount's, and of the payload acceleration, with the
/// expected lines marked.
fn spectra_record(
    r: &mvis_analysis::cmg_run::CmgRunResult,
    plan: &mvis_analysis::run_plan::RunPlan,
) -> mvis_record::SpectraRecord {
    let s = &r.spectrum;
    let vector = |c: std::ops::Range<usize>| -> Vec<f64> {
        (0..s.frequencies_hz.len())
            .map(|k| {
                c.clone()
                    .map(|ch| s.amplitude[ch].get(k).copied().unwrap_or(0.0).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .collect()
    };
    let group =
        |name: &str, unit: &str, rigid: Vec<f64>, isolated: Vec<f64>| mvis_record::SpectrumGroup {
            name: name.into(),
            unit: unit.into(),
            rigid,
            isolated,
        };
    let lines = if r.lines.is_empty() {
        plan.lines_at_top_speed
            .iter()
            .map(|l| mvis_record::LineMark {
                frequency_hz: l.frequency_hz,
                label: format!("{} (at top speed)", l.kind.as_str()),
                amplitudes: Vec::new(),
            })
            .collect()
    } else {
        r.lines
            .iter()
            .map(|l| mvis_record::LineMark {
                frequency_hz: l.frequency_hz,
                label: l.kind(),
                amplitudes: vec![
                    Some((l.rigid_force_n, l.transmitted_force_n)),
                    Some((l.rigid_moment_n_m, l.transmitted_moment_n_m)),
                    None,
                ],
            })
            .collect()
    };
    mvis_record::SpectraRecord {
        frequencies_hz: s.frequencies_hz.clone(),
        groups: vec![
            group("force", "N", vector(6..9), vector(0..3)),
            group("moment", "N·m", vector(9..12), vector(3..6)),
            group("acceleration", "m/s²", Vec::new(), vector(12..15)),
        ],
        lines,
    }
}

/// The transmissibility curves for the recordings, one per method, amplitude and pair.
pub(crate) fn transmissibility_record(
    t: &TransmissibilityOutcome,
) -> mvis_record::TransmissibilityRecord {
    let axes = t.kind.axes();
    let mut keys: Vec<(u8, u64, usize, usize)> = t
        .points
        .iter()
        .map(|p| {
            (
                p.method as u8,
                p.excitation_amplitude.to_bits(),
                p.input,
                p.output,
            )
        })
        .collect();
    keys.sort_unstable();
    keys.dedup();
    let curves = keys
        .into_iter()
        .filter_map(|(m, a, i, o)| {
            let mut c: Vec<&Point> = t
                .points
                .iter()
                .filter(|p| {
                    p.method as u8 == m
                        && p.excitation_amplitude.to_bits() == a
                        && p.input == i
                        && p.output == o
                })
                // A failed harmonic-balance point has no value: it is left out of the
                // recorded curve (summary.json and the CSV list it).
                .filter(|p| p.value.is_finite())
                .collect();
            c.sort_by(|x, y| x.frequency_hz.total_cmp(&y.frequency_hz));
            let first = c.first()?;
            Some(mvis_record::Curve {
                method: first.method.as_str().to_string(),
                excitation_amplitude: first.excitation_amplitude,
                input: axes[i].to_string(),
                output: axes[o].to_string(),
                frequency_hz: c.iter().map(|p| p.frequency_hz).collect(),
                magnitude: c.iter().map(|p| p.value.norm()).collect(),
                phase_deg: c.iter().map(|p| p.value.arg().to_degrees()).collect(),
                thd: c.iter().map(|p| p.thd).collect(),
            })
        })
        .collect();
    mvis_record::TransmissibilityRecord {
        kind: t.kind.as_str().to_string(),
        curves,
        bode_png: Some(t.png.clone()),
    }
}

/// Opens the recorders on a worker thread (formatting and compression overlap the run).
pub(crate) fn open_recorders(
    dir: &Path,
    sinks: Sinks,
) -> Result<mvis_record::BackgroundRecorders, Failure> {
    let mut v: Vec<Box<dyn mvis_record::Recorder>> = Vec::new();
    if sinks.mcap {
        v.push(Box::new(
            mvis_record::mcap_sink::McapRecorder::create(&dir.join("run.mcap"))
                .context("creating run.mcap")?,
        ));
    }
    if sinks.rerun {
        v.push(Box::new(
            mvis_rerun::RerunRecorder::create(&dir.join("run.rrd")).context("creating run.rrd")?,
        ));
    }
    Ok(
        mvis_record::BackgroundRecorders::spawn(mvis_record::Recorders(v))
            .context("starting the recordings")?,
    )
}

/// Warnings for a simulated response that left the model's range: an orifice Reynolds
/// number above the laminar limit (R_h and the Langhaar law assume laminar flow) or a stroke
/// above 20 % of the chamber length (the model takes V1 = V2 = V0), in the steady regime
/// after settle_s (the start-up transient is reported separately).
fn response_warnings(r: &mvis_analysis::cmg_run::CmgRunResult) -> Vec<String> {
    let limit = mvis_damper::entrance::LAMINAR_REYNOLDS_LIMIT;
    let mut w = r.warnings.clone();
    if r.regime.steady_peak_reynolds > limit {
        w.push(format!(
            "the orifice Reynolds number reached {:.0} in the run, above the laminar limit {limit}; R_h and the Langhaar law assume laminar flow",
            r.regime.steady_peak_reynolds
        ));
    }
    if r.regime.steady_peak_stroke_fraction > 0.2 {
        w.push(format!(
            "a fluid strut's stroke reached {:.0} % of its chamber length; the model assumes a small stroke (V1 = V2 = V0)",
            100.0 * r.regime.steady_peak_stroke_fraction
        ));
    }
    w
}

/// Finalises the recorders; on an incomplete run says so on stderr.
pub(crate) fn close_recorders(
    cli: &Cli,
    rec: &mut mvis_record::BackgroundRecorders,
    status: &mvis_record::RunStatus,
) -> Result<Vec<PathBuf>, Failure> {
    let files = rec.finish(status).context("finalising the recordings")?;
    if let mvis_record::RunStatus::Incomplete { reason } = status {
        for f in &files {
            eprintln!(
                "note: {} is finalised and marked incomplete ({reason})",
                f.display()
            );
        }
    } else if !cli.quiet && !files.is_empty() {
        let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
        eprintln!("recorded {}", names.join(", "));
    }
    Ok(files)
}

/// Ends a failed run: finalises the recorders marked incomplete with the failure as the
/// reason, and hands the failure back (a failure to finalise is reported, not returned, so
/// that it cannot hide the original error).
pub(crate) fn abort(
    cli: &Cli,
    rec: &mut mvis_record::BackgroundRecorders,
    failure: Failure,
) -> Failure {
    let status = mvis_record::RunStatus::Incomplete {
        reason: format!("{:#}", failure.error),
    };
    if let Err(e) = close_recorders(cli, rec, &status) {
        eprintln!("error: {:#}", e.error);
    }
    failure
}

/// The scenario `mvis run` runs when none is given.
pub const DEFAULT_RUN_SCENARIO: &str = "scenarios/default.toml";

fn bad_input(path: &Path, e: impl std::error::Error + Send + Sync + 'static) -> Failure {
    Failure::bad_input(anyhow::Error::new(e).context(path.display().to_string()))
}

/// The transmissibility part of a run.
pub struct TransmissibilityOutcome {
    /// Points.
    pub points: Vec<Point>,
    /// Kind.
    pub kind: Kind,
    /// The summary block.
    pub summary: mvis_report::transmissibility_report::TransmissibilitySummary,
    /// The Bode overview as PNG.
    pub png: Vec<u8>,
}

pub fn transmissibility_part(
    cli: &Cli,
    sc: &IsolatorScenario,
    dir: &Path,
) -> Result<Option<TransmissibilityOutcome>, Failure> {
    let Some(req) = &sc.transmissibility else {
        return Ok(None);
    };
    let spec = spec_from_request(&sc.isolator, req);
    let work = mvis_analysis::run_plan::transmissibility_work(sc)
        .map_err(|e| Failure::from_analysis(&sc.path, e))?;
    announce_work(
        cli,
        "the time_domain sweep",
        work.map(|w| w.expected_steps),
        rayon::current_num_threads(),
    );
    // The stepped sine and harmonic balance report each (input, frequency) point.
    let per_method =
        (req.inputs.len() * req.frequencies_hz.len() * req.excitation_amplitudes.len()) as u64;
    let n_points = req
        .methods
        .iter()
        .filter(|m| {
            matches!(
                m,
                mvis_analysis::transmissibility::Method::TimeDomain
                    | mvis_analysis::transmissibility::Method::HarmonicBalance
            )
        })
        .count() as u64
        * per_method;
    let bar = progress(cli, n_points.max(1), "transmissibility (nonlinear sweeps)");
    let points = run_request(&sc.isolator, req, || {
        bar.inc(1);
        !interrupted()
    })
    .map_err(|e| match e {
        TransmissibilityError::Interrupted => Failure::interrupted(
            "interrupted during the transmissibility sweep; the recordings hold what was simulated",
        ),
        e => bad_input(&sc.path, e),
    });
    bar.finish_and_clear();
    let points = points?;
    // A method that produced no number at all has failed as an analysis.
    for m in &req.methods {
        let mine = points.iter().filter(|p| p.method == *m);
        let total = mine.clone().count();
        if total > 0 && mine.clone().all(|p| !p.value.is_finite()) {
            return Err(Failure::analysis(anyhow::anyhow!(
                "{}: transmissibility: {} produced no finite value at any of its {total} points (harmonic balance: Newton did not converge anywhere; check the amplitudes)",
                sc.path.display(),
                m.as_str(),
            )));
        }
    }
    let mut m = metrics(&points, &req.attenuation_frequencies_hz);
    refine_linear_metrics(&sc.isolator, &spec, &mut m).map_err(|e| bad_input(&sc.path, e))?;
    let peaks = mvis_analysis::transmissibility::amplitude_peaks(&sc.isolator, &spec, &points)
        .map_err(|e| bad_input(&sc.path, e))?;
    let summary = mvis_report::transmissibility_report::summary(
        spec.kind,
        spec.excitation,
        &points,
        &m,
        &peaks,
    );
    let png = mvis_report::transmissibility_report::write_transmissibility(
        dir, spec.kind, &points, &sc.title,
    )
    .with_context(|| format!("writing transmissibility outputs into {}", dir.display()))?;
    Ok(Some(TransmissibilityOutcome {
        points,
        kind: spec.kind,
        summary,
        png,
    }))
}

pub(crate) fn print_transmissibility(
    s: &mvis_report::transmissibility_report::TransmissibilitySummary,
) {
    outln!(
        "\n{} transmissibility ({}), diagonal pairs",
        s.kind,
        s.methods.join(", ")
    );
    // An amplitude family gets an amplitude column (in the unit the levels are given in).
    let family = s.excitation_amplitudes.len() > 1;
    let unit = match (s.kind, s.excitation) {
        ("force", _) => "N",
        (_, "acceleration") => "m/s²",
        _ => "m",
    };
    let amplitude = |a: f64| {
        if family {
            format!("{:>12}", format!("{a}"))
        } else {
            String::new()
        }
    };
    outln!(
        "{}{:>18} {:>7} {:>10} {:>11} {:>11} {:>18} {:>12}",
        if family {
            format!("{:>12}", format!("amp. [{unit}]"))
        } else {
            String::new()
        },
        "method",
        "pair",
        "peak [dB]",
        "at [Hz]",
        "corner [Hz]",
        "|T| at f [dB]",
        "slope dB/dec"
    );
    for p in s.pairs.iter().filter(|p| p.input == p.output) {
        let att = p
            .attenuation_db
            .iter()
            .map(|a| {
                format!(
                    "{:.1}@{}",
                    a.magnitude_db.unwrap_or(f64::NAN),
                    a.frequency_hz
                )
            })
            .collect::<Vec<_>>()
            .join(" ");
        outln!(
            "{}{:>18} {:>7} {:>10.2} {:>11.2} {:>11} {:>18} {:>12}",
            amplitude(p.excitation_amplitude),
            p.method,
            format!("{}>{}", p.input, p.output),
            p.peak_db,
            p.peak_frequency_hz,
            p.corner_frequency_hz
                .map(|c| format!("{c:.2}"))
                .unwrap_or_else(|| "-".into()),
            att,
            p.high_frequency_slope_db_per_decade
                .map(|c| format!("{c:.1}"))
                .unwrap_or_else(|| "-".into()),
        );
    }
    for r in &s.regime {
        outln!(
            "regime ({} at amplitude {} {unit}): peak orifice Re {:.3}, peak c − 1 = {:.2e} at {:.2} Hz: {}",
            r.method,
            r.excitation_amplitude,
            r.peak_orifice_reynolds,
            r.peak_resistance_factor_minus_one,
            r.at_frequency_hz,
            r.regime
        );
    }
    if family {
        outln!(
            "\namplitude family (peak of the diagonal pairs; struts at the peak, by harmonic balance)"
        );
        outln!(
            "{:>12} {:>17} {:>6} {:>10} {:>9} {:>11} {:>17} {:>17}",
            format!("amp. [{unit}]"),
            "method",
            "input",
            "peak [dB]",
            "at [Hz]",
            "stroke [%]",
            "k_eq [N/m]",
            "c_eq [N·s/m]"
        );
        for a in &s.amplitudes {
            for i in &a.peaks {
                let range = |v: Vec<f64>| match (
                    v.iter().copied().reduce(f64::min),
                    v.iter().copied().reduce(f64::max),
                ) {
                    (Some(lo), Some(hi)) if (hi - lo) <= 5e-4 * hi.abs() => format!("{lo:.4e}"),
                    (Some(lo), Some(hi)) => format!("{lo:.3e}–{hi:.3e}"),
                    _ => "-".into(),
                };
                outln!(
                    "{:>12} {:>17} {:>6} {:>10.2} {:>9.2} {:>11} {:>17} {:>17}",
                    format!("{}", a.excitation_amplitude),
                    a.method,
                    i.input,
                    i.peak_db,
                    i.peak_frequency_hz,
                    i.peak_stroke_fraction
                        .map(|f| format!("{:.2}", 100.0 * f))
                        .unwrap_or_else(|| "-".into()),
                    range(
                        i.struts
                            .iter()
                            .map(|s| s.equivalent_stiffness_n_per_m)
                            .collect()
                    ),
                    range(
                        i.struts
                            .iter()
                            .map(|s| s.equivalent_damping_n_s_per_m)
                            .collect()
                    ),
                );
            }
        }
    }
}

#[derive(Serialize)]
struct RunSummary<'a> {
    command: &'static str,
    scenario: String,
    title: &'a str,
    mvis_version: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    seed: Option<u64>,
    modes: Vec<mvis_report::modes_report::ModeJson>,
    strut_modes: Vec<mvis_report::modes_report::ModeJson>,
    stiffness_matrix_about_com: Vec<Vec<f64>>,
    dt: mvis_report::modes_report::DtJson,
    #[serde(skip_serializing_if = "Option::is_none")]
    cmg_run: Option<mvis_report::run_report::CmgRunJson>,
    #[serde(skip_serializing_if = "Option::is_none")]
    transmissibility: Option<&'a mvis_report::transmissibility_report::TransmissibilitySummary>,
    recording: RecordingJson,
    warnings: &'a [String],
}

/// `summary.json` `recording`: how the recordings were made.
#[derive(Serialize)]
struct RecordingJson {
    /// Record rate of the time series \[Hz\].
    rate_hz: f64,
    /// Why this rate.
    rate_rule: String,
    /// Magnification of the payload's motion relative to its base in the 3D scenes.
    magnification: f64,
    /// Whether it was automatic (else `[recording] exaggeration`).
    magnification_auto: bool,
    /// 3D scene rate \[Hz\].
    scene_rate_hz: f64,
    /// The 3D scene shows the motion below this \[Hz\].
    scene_lowpass_hz: f64,
    /// Tension of full strut colour \[N\].
    tension_scale_n: f64,
    /// Channel groups recorded.
    channels: Vec<&'static str>,
    /// The files written.
    files: Vec<String>,
}

pub fn run(
    cli: &Cli,
    scenario: Option<&Path>,
    out: Option<&Path>,
    json: bool,
    sinks: Sinks,
) -> Result<(), Failure> {
    install_signal_handlers();
    let path: PathBuf = scenario
        .map(Path::to_path_buf)
        .unwrap_or_else(|| crate::default_scenario(DEFAULT_RUN_SCENARIO));
    let sc = IsolatorScenario::load_with(&path, &crate::load_options(cli))?;
    // 1. The plan: modes, dt, lines, bands, accuracy, warnings.
    let plan =
        mvis_analysis::run_plan::plan_run(&sc).map_err(|e| Failure::from_analysis(&path, e))?;
    let mut warnings = sc.warnings.clone();
    warnings.extend(plan.warnings.iter().map(|w| w.message.clone()));
    if !cli.quiet {
        for w in &warnings {
            eprintln!("warning: {}: {w}", path.display());
        }
    }
    announce_work(cli, "the CMG run", Some(plan.steps as f64), 1);
    if sinks.any()
        && let Some(problem) = mvis_analysis::run_plan::recording_size_problem(&sc, &plan)
    {
        return Err(Failure::bad_input(anyhow::anyhow!(
            "{}: {problem}",
            path.display()
        )));
    }
    let dir = out_dir_for("run", &path, out);
    let _out_lock = crate::create_out_dir(&dir)?;
    remove_stale_outputs(&dir)?;
    let modes_summary = mvis_report::modes_report::modes_summary(&sc, &plan.modes);
    // 2. CMG (or sine) time-domain run, recorded.
    let mut meta = run_meta(&sc, Some(&plan), &dir);
    if let Some(seed) = cli.seed {
        // Two runs of one scenario with different seeds must be told apart in the viewers.
        meta.title = format!("{} (--seed {seed})", meta.title);
    }
    let dt = plan.dt_s;
    let mut rec = open_recorders(&dir, sinks)?;
    rec.begin(&meta).context("starting the recordings")?;
    let mut status = mvis_record::RunStatus::Complete;
    let cmg = if matches!(sc.disturbance, Disturbance::None) {
        None
    } else {
        let model = match mvis_sim::SimModel::new(sc.isolator.clone(), dt) {
            Ok(m) => m,
            Err(e) => {
                return Err(abort(cli, &mut rec, bad_input(&path, e)));
            }
        };
        let steps = plan.steps;
        let bar = progress(cli, steps, "CMG time-domain run");
        let every = (steps / 200).max(1);
        let stride = plan.record_stride;
        let mut k = 0u64;
        let mut rec_err: Option<mvis_record::RecordError> = None;
        let settings = mvis_analysis::cmg_run::CmgRunSettings {
            steps,
            settle_s: sc.settle_s,
            bands_hz: plan.bands_hz.clone(),
            sample_dt_s: plan.sample_dt_s,
            transient_modes: plan.transient_modes.clone(),
        };
        let result = mvis_analysis::cmg_run::cmg_analysis(
            &model,
            &sc.disturbance,
            &plan.line_table_lines,
            &settings,
            |out, d| {
                k += 1;
                if k.is_multiple_of(every) {
                    bar.inc(every);
                }
                if k.is_multiple_of(stride)
                    && let Err(e) = rec.record(&mvis_record::Frame {
                        out: *out,
                        disturbance: *d,
                    })
                {
                    rec_err = Some(e);
                    return std::ops::ControlFlow::Break(());
                }
                if interrupted() {
                    std::ops::ControlFlow::Break(())
                } else {
                    std::ops::ControlFlow::Continue(())
                }
            },
        );
        bar.finish_and_clear();
        let r = match result {
            Ok(r) => r,
            Err(e) => {
                return Err(abort(
                    cli,
                    &mut rec,
                    Failure::analysis(anyhow::Error::new(e).context("CMG run")),
                ));
            }
        };
        if let Some(e) = rec_err {
            return Err(abort(
                cli,
                &mut rec,
                Failure::analysis(anyhow::Error::new(e).context("recording")),
            ));
        }
        if interrupted() {
            status = mvis_record::RunStatus::Incomplete {
                reason: format!(
                    "interrupted at t = {:.4} s of {} s",
                    r.steps as f64 * dt,
                    sc.duration_s
                ),
            };
        } else {
            for w in response_warnings(&r) {
                if !cli.quiet {
                    eprintln!("warning: {}: {w}", path.display());
                }
                warnings.push(w);
            }
            if let Err(e) = rec.spectra(&spectra_record(&r, &plan)) {
                return Err(abort(
                    cli,
                    &mut rec,
                    Failure::analysis(anyhow::Error::new(e).context("recording the spectra")),
                ));
            }
            if let Err(e) = mvis_report::run_report::write_cmg(&dir, &r, &plan, &sc.title) {
                return Err(abort(
                    cli,
                    &mut rec,
                    Failure::analysis(anyhow::Error::new(e).context("writing CMG run outputs")),
                ));
            }
        }
        Some(r)
    };
    if interrupted() {
        // Interrupted after the CMG run's last step (or without one): the transmissibility
        // part is missing, so the recordings are incomplete all the same.
        if matches!(status, mvis_record::RunStatus::Complete) {
            status = mvis_record::RunStatus::Incomplete {
                reason: "interrupted after the CMG run, before the transmissibility".to_string(),
            };
        }
        close_recorders(cli, &mut rec, &status)?;
        return Err(Failure::interrupted(if sinks.any() {
            "interrupted; the recordings hold what was simulated"
        } else {
            "interrupted"
        }));
    }
    // 3. Transmissibility.
    let t = match transmissibility_part(cli, &sc, &dir) {
        Ok(t) => t,
        Err(e) => return Err(abort(cli, &mut rec, e)),
    };
    if let Some(t) = &t {
        for w in &t.summary.warnings {
            if !cli.quiet {
                eprintln!("warning: {}: {w}", path.display());
            }
            warnings.push(w.clone());
        }
        if let Err(e) = rec.transmissibility(&transmissibility_record(t)) {
            return Err(abort(
                cli,
                &mut rec,
                Failure::analysis(anyhow::Error::new(e).context("recording transmissibility")),
            ));
        }
    }
    let files = close_recorders(cli, &mut rec, &status)?;
    let o = meta.options;
    let recording = RecordingJson {
        rate_hz: o.rate_hz,
        rate_rule: plan.record_rule.clone(),
        magnification: o.magnification,
        magnification_auto: sc.recording.exaggeration.is_none(),
        scene_rate_hz: o.scene_rate_hz,
        scene_lowpass_hz: o.scene_rate_hz / 5.0,
        tension_scale_n: meta.tension_scale_n,
        channels: mvis_record::Channels::NAMES
            .iter()
            .filter(|(_, c)| o.channels.contains(*c))
            .map(|(n, _)| *n)
            .collect(),
        files: files
            .iter()
            .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
            .collect(),
    };
    let summary = RunSummary {
        command: "run",
        scenario: path.display().to_string(),
        title: &sc.title,
        mvis_version: env!("CARGO_PKG_VERSION"),
        seed: plan.seed,
        modes: modes_summary.modes.clone(),
        strut_modes: modes_summary.strut_modes.clone(),
        stiffness_matrix_about_com: modes_summary.stiffness_matrix_about_com.clone(),
        dt: mvis_report::modes_report::DtJson {
            dt_s: dt,
            requested: sc.dt_s.is_some(),
            ..modes_summary.dt.clone()
        },
        cmg_run: cmg
            .as_ref()
            .map(|r| mvis_report::run_report::cmg_json(r, &plan)),
        transmissibility: t.as_ref().map(|t| &t.summary),
        recording,
        warnings: &warnings,
    };
    write_json(&dir.join("summary.json"), &summary)?;
    if json {
        crate::print_json(&summary)?;
    } else if !cli.quiet {
        print_run(&summary, t.as_ref());
        outln!("\nwrote {}", dir.display());
    }
    Ok(())
}

/// A number with four significant digits (scientific outside 1e-3…1e5), or `-`.
pub(crate) fn sig(v: Option<f64>) -> String {
    match v {
        Some(0.0) => "0".into(),
        Some(x) if x.is_finite() && (1e-3..1e5).contains(&x.abs()) => {
            // Four significant digits in fixed notation.
            let decimals = (3 - x.abs().log10().floor() as i32).clamp(0, 6) as usize;
            format!("{x:.decimals$}")
        }
        Some(x) if x.is_finite() => format!("{x:.3e}"),
        _ => "-".into(),
    }
}

fn print_run(summary: &RunSummary, t: Option<&TransmissibilityOutcome>) {
    outln!("{}", summary.title);
    outln!("\nrigid-body modes");
    outln!("{:>3} {:>10} {:>8}", "#", "f_n [Hz]", "zeta");
    for (i, m) in summary.modes.iter().enumerate() {
        outln!(
            "{:>3} {:>10.3} {:>8.4}",
            i + 1,
            m.frequency_hz,
            m.damping_ratio
        );
    }
    if let Some(c) = &summary.cmg_run {
        outln!(
            "\nCMG run: {} steps at dt = {:.3e} s ({}); seed {}; regime: {} (steady peak orifice Re {:.3}, c − 1 = {:.2e}; start-up transient Re {:.3} at {:.3} s)",
            c.steps,
            c.dt_s,
            c.dt_rule,
            c.seed.map(|s| s.to_string()).unwrap_or_else(|| "-".into()),
            c.regime,
            c.peak_orifice_reynolds,
            c.peak_resistance_factor_minus_one,
            c.transient_peak_orifice_reynolds,
            c.transient_peak_time_s
        );
        match (&c.line_table_note, c.line_resolution_hz) {
            (Some(note), _) => outln!("no line table: {note}"),
            (None, res) => {
                outln!(
                    "lines by least squares over {:.2} s after settle (resolution {} Hz); amplitudes are vector amplitudes; predicted integrator error ≤ {} dB",
                    c.line_record_s.unwrap_or(0.0),
                    sig(res),
                    sig(c.predicted_max_line_error_db)
                );
                outln!(
                    "{:>10} {:>28} {:>12} {:>12} {:>8} {:>12} {:>12} {:>8}",
                    "f [Hz]",
                    "kind",
                    "F rigid [N]",
                    "F isol [N]",
                    "F [dB]",
                    "M rigid",
                    "M isol",
                    "M [dB]"
                );
                for l in &c.lines {
                    let db =
                        |v: Option<f64>| v.map(|x| format!("{x:.1}")).unwrap_or_else(|| "-".into());
                    outln!(
                        "{:>10.2} {:>28} {:>12} {:>12} {:>8} {:>12} {:>12} {:>8}",
                        l.frequency_hz,
                        l.kind,
                        sig(l.rigid_force_n),
                        sig(Some(l.transmitted_force_n)),
                        db(l.force_attenuation_db),
                        sig(l.rigid_moment_n_m),
                        sig(Some(l.transmitted_moment_n_m)),
                        db(l.moment_attenuation_db)
                    );
                }
            }
        }
        let q = &c.quasi_static;
        outln!(
            "quasi-static moment at the base: isolated [{}, {}, {}] N·m, rigid [{}, {}, {}] N·m",
            sig(Some(q.moment_n_m[0])),
            sig(Some(q.moment_n_m[1])),
            sig(Some(q.moment_n_m[2])),
            sig(Some(q.rigid_moment_n_m[0])),
            sig(Some(q.rigid_moment_n_m[1])),
            sig(Some(q.rigid_moment_n_m[2]))
        );
        for b in &c.bands {
            outln!(
                "band {:>6.1}–{:<7.1} Hz: force RMS {} N (rigid {}), moment RMS {} N·m (rigid {}), acceleration RMS {} m/s²",
                b.band_hz[0],
                b.band_hz[1],
                sig(Some(b.force_rms_n)),
                sig(Some(b.rigid_force_rms_n)),
                sig(Some(b.moment_rms_n_m)),
                sig(Some(b.rigid_moment_rms_n_m)),
                sig(Some(b.acceleration_rms_m_s2))
            );
        }
    }
    if let Some(t) = t {
        print_transmissibility(&t.summary);
    }
}

#[cfg(test)]
mod tests {
    /// The scenario's channel names and the recorder's (used in outputs) are one table.
    #[test]
    fn scenario_channels_map_to_the_recorder_channels_of_the_same_name() {
        use mvis_model::isolator_scenario::RecordingChannel;
        assert_eq!(
            RecordingChannel::ALL.len(),
            mvis_record::Channels::NAMES.len()
        );
        for c in RecordingChannel::ALL {
            let bits = mvis_record::Channels::NAMES
                .iter()
                .find(|(n, _)| *n == c.as_str())
                .map(|(_, b)| *b);
            assert_eq!(Some(super::recorded_channel(c)), bits, "{c:?}");
        }
        assert_eq!(
            mvis_record::Channels::union(RecordingChannel::ALL.map(super::recorded_channel)),
            mvis_record::Channels::ALL
        );
    }
}
