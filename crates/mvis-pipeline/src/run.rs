//! `mvis run`: the plan, the CMG (or sine) time-domain run fed to the recordings, the
//! transmissibility, and `summary.json`.

use std::path::{Path, PathBuf};

use mvis_analysis::run_plan::RunPlan;
use mvis_model::IsolatorScenario;
use mvis_record::Recorder as _;
use serde::Serialize;

use crate::records::{run_meta, spectra_record, transmissibility_record};
use crate::transmissibility::{TransmissibilityOutcome, transmissibility_part};
use crate::{MVIS_VERSION, Observer, RunError, Sinks, remove_stale_outputs, work_note, write_json};

/// How to run.
#[derive(Clone, Copy, Debug)]
pub struct RunOptions {
    /// Which recordings to write.
    pub sinks: Sinks,
    /// The seed given on the command line (`--seed`), named in the recordings' title so that
    /// two runs of one scenario with different seeds are told apart in the viewers. The seed
    /// itself is a load option (`mvis_model::LoadOptions`).
    pub seed_in_title: Option<u64>,
}

/// A run whose plan is made and checked, before anything is written.
pub struct PreparedRun<'a> {
    sc: &'a IsolatorScenario,
    plan: RunPlan,
    options: RunOptions,
    warnings: Vec<String>,
}

impl PreparedRun<'_> {
    /// The plan: modes, dt, lines, bands, accuracy, recording rate.
    pub fn plan(&self) -> &RunPlan {
        &self.plan
    }
}

/// Makes the run's plan and checks it (the recording size among others); the scenario's
/// and the plan's warnings go to the observer. Nothing is written.
pub fn prepare_run<'a>(
    sc: &'a IsolatorScenario,
    options: RunOptions,
    observer: &dyn Observer,
) -> Result<PreparedRun<'a>, RunError> {
    if sc.has_time_series() {
        crate::refuse_wheel_on_moving_gimbal(sc, "mvis run's time-domain CMG run")?;
    }
    let plan =
        mvis_analysis::run_plan::plan_run(sc).map_err(|e| RunError::from_analysis(&sc.path, e))?;
    // A time-domain sweep too long to run is refused here, before a recording is opened (it
    // left run.mcap and run.rrd behind when refused later).
    mvis_analysis::run_plan::transmissibility_work(sc)
        .map_err(|e| RunError::from_analysis(&sc.path, e))?;
    let mut warnings = sc.warnings.clone();
    warnings.extend(plan.warnings.iter().map(|w| w.message.clone()));
    let runs = sc.has_time_series();
    if options.sinks.any() && !runs && !sc.records_transmissibility() {
        warnings.push(format!(
            "the scenario has no [disturbance] (no time series) and no transmissibility results reach the recordings (no [transmissibility], or [recording] channels leaves it out): {} hold{} the static scene only; write no recordings (the CLI's --no-mcap --no-rerun, Python's run(mcap=False))",
            options.sinks.names(),
            if options.sinks.mcap && options.sinks.rerun { "" } else { "s" }
        ));
    }
    for w in &warnings {
        observer.warning(w);
    }
    if runs && let Some(n) = work_note("the CMG run", Some(plan.steps as f64), 1) {
        observer.note(&n);
    }
    if options.sinks.any()
        && let Some(problem) = mvis_analysis::run_plan::recording_size_problem(sc, &plan)
    {
        return Err(RunError::BadInput(anyhow::anyhow!(
            "{}: {problem}",
            sc.path.display()
        )));
    }
    Ok(PreparedRun {
        sc,
        plan,
        options,
        warnings,
    })
}

/// `summary.json` of `mvis run`.
#[derive(Serialize)]
pub struct RunSummary {
    /// `"run"`.
    pub command: &'static str,
    /// The scenario file.
    pub scenario: String,
    /// Its title.
    pub title: String,
    /// The mvis version.
    pub mvis_version: &'static str,
    /// The seed of the CMG disturbance's phases.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Rigid-body modes.
    pub modes: Vec<mvis_report::modes_report::ModeJson>,
    /// The struts' internal modes.
    pub strut_modes: Vec<mvis_report::modes_report::ModeJson>,
    /// 6×6 stiffness about the COM \[N/m, N/rad, N·m/rad\].
    pub stiffness_matrix_about_com: Vec<Vec<f64>>,
    /// The time step and its rule.
    pub dt: mvis_report::modes_report::DtJson,
    /// Each strut as resolved (law, springs, flexure joints, oil at its temperature).
    pub struts: Vec<mvis_report::modes_report::StrutJson>,
    /// The sensor points (`[[sensor]]`; their results are in `cmg_run.sensors`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sensors: Vec<mvis_report::modes_report::SensorPointJson>,
    /// The CMG run (absent without a disturbance).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cmg_run: Option<mvis_report::run_report::CmgRunJson>,
    /// The transmissibility (absent without `[transmissibility]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transmissibility: Option<mvis_report::transmissibility_report::TransmissibilitySummary>,
    /// How the recordings were made.
    pub recording: RecordingJson,
    /// Every warning of the run.
    pub warnings: Vec<String>,
}

/// `summary.json` `recording`: how the recordings were made.
#[derive(Serialize)]
pub struct RecordingJson {
    /// Whether the recordings hold time series (a run with a disturbance). Without, the
    /// rates, the magnification and the tension scale are null: nothing was recorded at them.
    pub time_series: bool,
    /// Record rate of the time series \[Hz\].
    pub rate_hz: Option<f64>,
    /// Why this rate.
    pub rate_rule: String,
    /// Magnification of the payload's motion relative to its base in the 3D scenes.
    pub magnification: Option<f64>,
    /// Whether it was automatic (else `[recording] exaggeration`); null without time series.
    pub magnification_auto: Option<bool>,
    /// 3D scene rate \[Hz\].
    pub scene_rate_hz: Option<f64>,
    /// The 3D scene shows the motion below this \[Hz\].
    pub scene_lowpass_hz: Option<f64>,
    /// Tension of full strut colour \[N\].
    pub tension_scale_n: Option<f64>,
    /// Channel groups recorded.
    pub channels: Vec<&'static str>,
    /// The files written.
    pub files: Vec<String>,
}

/// What a run did.
pub struct RunOutcome {
    /// `summary.json`, as written.
    pub summary: RunSummary,
}

/// Whether a live client has (connected, subscribed) yet (`Sinks::live_wait`).
pub(crate) type Subscribed = Box<dyn Fn() -> (bool, bool)>;

/// Opens the recorders on a worker thread (formatting and compression overlap the run), and
/// with `sinks.live_wait` says whether a live client has subscribed.
pub(crate) fn open_recorders(
    dir: &Path,
    sinks: Sinks,
    observer: &dyn Observer,
) -> Result<(mvis_record::BackgroundRecorders, Option<Subscribed>), RunError> {
    let mut v: Vec<Box<dyn mvis_record::Recorder>> = Vec::new();
    #[allow(unused_mut)]
    let mut subscribed: Option<Subscribed> = None;
    if sinks.live.is_some() && !sinks.mcap {
        return Err(RunError::BadInput(anyhow::anyhow!(
            "the live Foxglove server serves what run.mcap records: it needs run.mcap"
        )));
    }
    if sinks.mcap {
        #[allow(unused_mut)]
        let mut mcap = mvis_record::mcap_sink::McapRecorder::create(&dir.join("run.mcap"))
            .map_err(|e| RunError::analysis("creating run.mcap", e))?;
        if let Some(addr) = sinks.live {
            #[cfg(feature = "live")]
            match mcap.serve_live(addr) {
                Ok(port) => {
                    // SocketAddr's form brackets an IPv6 address (ws://[::1]:8765).
                    observer.serving(&format!(
                        "ws://{}",
                        std::net::SocketAddr::new(addr.ip(), port)
                    ));
                    if addr.ip().is_unspecified() {
                        observer.warning(&format!(
                            "the live server listens on every network interface ({addr}), with no authentication: anyone who can reach this machine can watch the run"
                        ));
                    }
                    if sinks.live_wait {
                        let clients = mcap.live_clients();
                        subscribed = Some(Box::new(move || {
                            (clients.connected(), clients.subscribed())
                        }));
                    }
                }
                Err(e) => {
                    // The address given cannot serve (taken, not this machine's): bad input.
                    mcap.discard();
                    return Err(RunError::BadInput(anyhow::anyhow!("{e}")));
                }
            }
            #[cfg(not(feature = "live"))]
            {
                let _ = (addr, observer);
                mcap.discard();
                return Err(RunError::BadInput(anyhow::anyhow!(
                    "this build has no live server (mvis-pipeline without its `live` feature)"
                )));
            }
        }
        v.push(Box::new(mcap));
    }
    if sinks.rerun {
        #[cfg(feature = "rerun")]
        v.push(Box::new(
            mvis_rerun::RerunRecorder::create(&dir.join("run.rrd"))
                .map_err(|e| RunError::analysis("creating run.rrd", e))?,
        ));
        #[cfg(not(feature = "rerun"))]
        return Err(RunError::BadInput(anyhow::anyhow!(
            "{}: this build has no Rerun recorder (mvis-pipeline without its `rerun` feature): run.rrd cannot be written; ask for run.mcap only",
            dir.display()
        )));
    }
    let rec = mvis_record::BackgroundRecorders::spawn(mvis_record::Recorders(v))
        .map_err(|e| RunError::analysis("starting the recordings", e))?;
    Ok((rec, subscribed))
}

/// Waits until a live client has subscribed, then half a second more (the client's other
/// panels subscribe as the topics are advertised), or until one has been connected for two
/// seconds without subscribing (nothing it shows is advertised before the run: a run that
/// records only the transmissibility waited for ever), polling the observer for an
/// interrupt: an interrupted wait ends the recordings incomplete, before anything is
/// simulated.
fn wait_for_client(
    subscribed: &Subscribed,
    observer: &dyn Observer,
    rec: &mut mvis_record::BackgroundRecorders,
) -> Result<(), RunError> {
    observer.waiting_for_client();
    let poll = std::time::Duration::from_millis(20);
    let (mut grace, mut connected_at) = (None, None);
    loop {
        if !observer.keep_going() {
            return Err(abort(
                observer,
                rec,
                RunError::Interrupted(
                    "interrupted while waiting for a live client, before the run started".into(),
                ),
            ));
        }
        let (connected, subscribed) = subscribed();
        // The two seconds count while a client stays connected (one that came and went
        // started the run for nobody).
        if !connected {
            connected_at = None;
        } else if connected_at.is_none() {
            connected_at = Some(std::time::Instant::now());
        }
        if subscribed && grace.is_none() {
            grace = Some(std::time::Instant::now());
        }
        let after = |t: Option<std::time::Instant>, ms| {
            t.is_some_and(|t| t.elapsed() >= std::time::Duration::from_millis(ms))
        };
        if after(grace, 500) || (grace.is_none() && after(connected_at, 2000)) {
            return Ok(());
        }
        std::thread::sleep(poll);
    }
}

/// Finalises the recorders and tells the observer.
pub(crate) fn close_recorders(
    observer: &dyn Observer,
    rec: &mut mvis_record::BackgroundRecorders,
    status: &mvis_record::RunStatus,
) -> Result<Vec<PathBuf>, RunError> {
    let files = rec
        .finish(status)
        .map_err(|e| RunError::analysis("finalising the recordings", e))?;
    let reason = match status {
        mvis_record::RunStatus::Incomplete { reason } => Some(reason.as_str()),
        mvis_record::RunStatus::Complete => None,
    };
    observer.recorded(&files, reason);
    Ok(files)
}

/// Ends a failed run: finalises the recorders marked incomplete with the failure as the
/// reason, and hands the failure back (a failure to finalise is reported, not returned, so
/// that it cannot hide the original error).
pub(crate) fn abort(
    observer: &dyn Observer,
    rec: &mut mvis_record::BackgroundRecorders,
    failure: RunError,
) -> RunError {
    let reason = match (&failure, observer.stopped_by()) {
        (RunError::Interrupted(m), Some(by)) => format!("{m}; stopped by {by}"),
        _ => failure.to_string(),
    };
    let status = mvis_record::RunStatus::Incomplete { reason };
    if let Err(e) = close_recorders(observer, rec, &status) {
        observer.secondary_error(&e.to_string());
    }
    failure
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

impl PreparedRun<'_> {
    /// Runs into `dir` (the caller has created it and taken its lock): the previous run's
    /// outputs are removed, then the CMG run is recorded, the transmissibility computed and
    /// `summary.json` written. An interrupt (the observer's `keep_going`) finalises the
    /// recordings marked incomplete and returns [`RunError::Interrupted`].
    pub fn execute(self, dir: &Path, observer: &dyn Observer) -> Result<RunOutcome, RunError> {
        let Self {
            sc,
            plan,
            options,
            mut warnings,
        } = self;
        remove_stale_outputs(dir)?;
        let modes_summary = mvis_report::modes_report::modes_summary(sc, &plan.modes);
        let mut meta = run_meta(sc, Some(&plan), dir);
        // Named only where it acts (a sine's or no disturbance's run is the same whatever
        // the seed: the title said "(--seed 7)" beside `seed none`).
        if let Some(seed) = options.seed_in_title
            && mvis_model::disturbance::uses_seed(&sc.disturbance)
        {
            meta.title = format!("{} (--seed {seed})", meta.title);
        }
        let dt = plan.dt_s;
        let (mut rec, subscribed) = open_recorders(dir, options.sinks, observer)?;
        rec.begin(&meta)
            .map_err(|e| RunError::analysis("starting the recordings", e))?;
        if let Some(subscribed) = &subscribed {
            wait_for_client(subscribed, observer, &mut rec)?;
        }
        let mut status = mvis_record::RunStatus::Complete;
        let cmg = if !sc.has_time_series() {
            None
        } else {
            let (r, incomplete) = match cmg_part(sc, &plan, dir, &mut rec, observer, &mut warnings)
            {
                Ok(r) => r,
                Err(e) => return Err(abort(observer, &mut rec, e)),
            };
            if let Some(reason) = incomplete {
                status = mvis_record::RunStatus::Incomplete { reason };
            }
            Some(r)
        };
        if !observer.keep_going() {
            // Interrupted after the CMG run's last step (or without one): the
            // transmissibility part is missing, so the recordings are incomplete all the
            // same.
            if matches!(status, mvis_record::RunStatus::Complete) {
                status = mvis_record::RunStatus::Incomplete {
                    reason: "interrupted after the CMG run, before the transmissibility"
                        .to_string(),
                };
            }
            close_recorders(observer, &mut rec, &status)?;
            return Err(RunError::Interrupted(
                if options.sinks.any() {
                    "interrupted; the recordings hold what was simulated"
                } else {
                    "interrupted"
                }
                .into(),
            ));
        }
        // The transmissibility.
        let t: Option<TransmissibilityOutcome> = match transmissibility_part(sc, dir, observer) {
            Ok(t) => t,
            Err(e) => return Err(abort(observer, &mut rec, e)),
        };
        if let Some(t) = &t {
            for w in &t.summary.warnings {
                observer.warning(w);
                warnings.push(w.clone());
            }
            if let Err(e) = rec.transmissibility(&transmissibility_record(t)) {
                return Err(abort(
                    observer,
                    &mut rec,
                    RunError::analysis("recording transmissibility", e),
                ));
            }
        }
        let files = close_recorders(observer, &mut rec, &status)?;
        let o = meta.options;
        let series = meta.time_series;
        let recording = RecordingJson {
            time_series: series,
            rate_hz: series.then_some(o.rate_hz),
            rate_rule: if series {
                plan.record_rule.clone()
            } else {
                "no time series: the scenario has no disturbance".to_string()
            },
            magnification: series.then_some(o.magnification),
            magnification_auto: series.then_some(sc.recording.exaggeration.is_none()),
            scene_rate_hz: series.then_some(o.scene_rate_hz),
            scene_lowpass_hz: series.then_some(o.scene_rate_hz / 5.0),
            tension_scale_n: series.then_some(meta.tension_scale_n),
            // Without time series only the static scene and the transmissibility are recorded.
            channels: mvis_record::Channels::NAMES
                .iter()
                .filter(|(_, c)| o.channels.contains(*c))
                .filter(|(_, c)| {
                    series
                        || *c == mvis_record::Channels::SCENE
                        || (*c == mvis_record::Channels::TRANSMISSIBILITY && meta.transmissibility)
                })
                .map(|(n, _)| *n)
                .collect(),
            files: files
                .iter()
                .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
                .collect(),
        };
        let summary = RunSummary {
            command: "run",
            scenario: sc.path.display().to_string(),
            title: sc.title.clone(),
            mvis_version: MVIS_VERSION,
            seed: plan.seed,
            modes: modes_summary.modes,
            strut_modes: modes_summary.strut_modes,
            stiffness_matrix_about_com: modes_summary.stiffness_matrix_about_com,
            struts: modes_summary.struts,
            sensors: modes_summary.sensors,
            // The run's step, and what it gives (the block had the modal check's 200 steps
            // per period of the recommended dt beside the run's own dt).
            dt: mvis_report::modes_report::DtJson {
                dt_s: dt,
                requested: sc.dt_s.is_some(),
                steps_per_period: if modes_summary.dt.highest_frequency_hz > 0.0 {
                    1.0 / (dt * modes_summary.dt.highest_frequency_hz)
                } else {
                    modes_summary.dt.steps_per_period
                },
                ..modes_summary.dt
            },
            cmg_run: cmg
                .as_ref()
                .map(|r| mvis_report::run_report::cmg_json(r, &plan)),
            transmissibility: t.map(|t| t.summary),
            recording,
            warnings,
        };
        write_json(&dir.join("summary.json"), &summary)?;
        Ok(RunOutcome { summary })
    }
}

/// The CMG (or sine) time-domain run, every `record_stride`-th step recorded, and its
/// outputs (spectra, `cmg_spectra.csv`): the result, and the reason when it was interrupted.
/// The response's warnings are reported (and added to `warnings`) before its outputs are
/// written.
fn cmg_part(
    sc: &IsolatorScenario,
    plan: &RunPlan,
    dir: &Path,
    rec: &mut mvis_record::BackgroundRecorders,
    observer: &dyn Observer,
    warnings: &mut Vec<String>,
) -> Result<(mvis_analysis::cmg_run::CmgRunResult, Option<String>), RunError> {
    let dt = plan.dt_s;
    let model = mvis_sim::SimModel::new(sc.isolator.clone(), dt)
        .map_err(|e| RunError::bad_input(&sc.path, e))?;
    let steps = plan.steps;
    observer.begin("CMG time-domain run", steps);
    let every = (steps / 200).max(1);
    let stride = plan.record_stride;
    let mut k = 0u64;
    let mut rec_err: Option<mvis_record::RecordError> = None;
    let mut stopped = false;
    let settings = mvis_analysis::cmg_run::CmgRunSettings {
        steps,
        settle_s: sc.settle_s,
        bands_hz: plan.bands_hz.clone(),
        sample_dt_s: plan.sample_dt_s,
        transient_modes: plan.transient_modes.clone(),
        sensors: sc.sensors.clone(),
    };
    let result = mvis_analysis::cmg_run::cmg_analysis(
        &model,
        &sc.disturbance,
        &plan.line_table_lines,
        &settings,
        |out, d| {
            k += 1;
            if k.is_multiple_of(every) {
                observer.advance(every);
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
            if observer.keep_going() {
                std::ops::ControlFlow::Continue(())
            } else {
                stopped = true;
                std::ops::ControlFlow::Break(())
            }
        },
    );
    observer.end();
    let r = result.map_err(|e| RunError::analysis("CMG run", e))?;
    if let Some(e) = rec_err {
        return Err(RunError::analysis("recording", e));
    }
    if stopped || !observer.keep_going() {
        let reason = format!(
            "interrupted at t = {:.4} s of {} s",
            r.steps as f64 * dt,
            sc.duration_s
        );
        return Ok((r, Some(reason)));
    }
    for w in response_warnings(&r) {
        observer.warning(&w);
        warnings.push(w);
    }
    if let Some(note) = &r.waterfall_note {
        let w = format!("no waterfall: {note}");
        observer.warning(&w);
        warnings.push(w);
    }
    let lines = match &sc.disturbance {
        mvis_model::Disturbance::Cmg(m) => mvis_analysis::campbell::cmg_lines(&m.spec),
        _ => Vec::new(),
    };
    let written =
        mvis_report::waterfall_report::write_waterfalls(dir, &sc.title, &r.waterfalls, &lines)
            .map_err(|e| RunError::analysis("writing the waterfalls", e))?;
    let mut spectra = spectra_record(&r, plan);
    spectra.waterfalls = r
        .waterfalls
        .iter()
        .zip(written.pngs)
        .map(|(w, png)| mvis_record::WaterfallImage {
            channel: w.channel.clone(),
            png,
        })
        .collect();
    rec.spectra(&spectra)
        .map_err(|e| RunError::analysis("recording the spectra", e))?;
    mvis_report::run_report::write_cmg(dir, &r, plan, &sc.title)
        .map_err(|e| RunError::analysis("writing CMG run outputs", e))?;
    Ok((r, None))
}
