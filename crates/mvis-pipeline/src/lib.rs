//! A scenario's whole run, from the validated model to its files: `mvis run` (the plan, the
//! CMG run fed to the recordings, the transmissibility, `summary.json`) and
//! `mvis transmissibility` (the transmissibility alone).
//!
//! The front end only loads the scenario, takes the output folder, reports what an
//! [`Observer`] is told (warnings, progress, the recorded files) and maps a [`RunError`] to
//! its exit code; the sequence itself lives here, so that every front end (the CLI, scripts)
//! runs the same one.

use std::path::{Path, PathBuf};

mod out_dir;
mod records;
mod run;
mod transmissibility;

pub use out_dir::{
    OutLock, create_out_dir, make_out_dir, remove_dead_temporaries, remove_previous_outputs,
};
pub use run::{PreparedRun, RecordingJson, RunOptions, RunOutcome, RunSummary, prepare_run};
pub use transmissibility::{
    PreparedTransmissibility, TransmissibilityOnly, prepare_transmissibility,
};

/// Which recordings to write.
#[derive(Clone, Copy, Debug)]
pub struct Sinks {
    /// run.mcap.
    pub mcap: bool,
    /// run.rrd.
    pub rerun: bool,
    /// A Foxglove WebSocket during the run at this address (port 0: any free one), serving
    /// what run.mcap records (which it needs); the feature `live`.
    pub live: Option<std::net::SocketAddr>,
    /// With `live`: the run waits, once the recordings have begun, until a client subscribes
    /// (then half a second more, for the client's other panels to subscribe), so that the
    /// client sees it from its first step.
    pub live_wait: bool,
}

impl Sinks {
    /// Whether any recording is written.
    pub fn any(self) -> bool {
        self.mcap || self.rerun
    }

    /// The recordings written, for messages: "run.mcap and run.rrd", "run.mcap", "run.rrd"
    /// (the Python package writes run.mcap only).
    pub fn names(self) -> &'static str {
        match (self.mcap, self.rerun) {
            (true, true) => "run.mcap and run.rrd",
            (true, false) => "run.mcap",
            (false, true) => "run.rrd",
            (false, false) => "no recordings",
        }
    }
}

/// What a run tells its front end while it goes. Every method has a silent default.
///
/// Threads and frequency: `advance` and `keep_going` are called from the sweeps' worker
/// threads (rayon) as well as the caller's, `keep_going` once per time step of the CMG run
/// (about 10⁵ calls in the default run) and once per stepped-sine or harmonic-balance point:
/// keep both cheap (an atomic load).
pub trait Observer: Sync {
    /// A warning about the scenario or its response, once each: in a run as each is found (the
    /// scenario's and the plan's before anything runs); for the transmissibility alone, all
    /// of them after the sweep (the order `mvis transmissibility` prints them in).
    fn warning(&self, _message: &str) {}
    /// A note before a long computation (its expected work).
    fn note(&self, _message: &str) {}
    /// The live server is up at `url` (`ws://…`): to be shown even when notes are not (a
    /// port chosen by the system is known only from it).
    fn serving(&self, _url: &str) {}
    /// The run waits for a live client to subscribe (`Sinks::live_wait`); called once, when
    /// the wait begins.
    fn waiting_for_client(&self) {}
    /// A loop of `total` units named `what` starts.
    fn begin(&self, _what: &str, _total: u64) {}
    /// `units` more units of the current loop are done.
    fn advance(&self, _units: u64) {}
    /// The current loop is over.
    fn end(&self) {}
    /// The recordings are finalised: the files, and the reason when the run is incomplete.
    fn recorded(&self, _files: &[PathBuf], _incomplete: Option<&str>) {}
    /// An error met while ending a run that had already failed (reported, never returned,
    /// so that it cannot hide the first error).
    fn secondary_error(&self, _message: &str) {}
    /// Whether to go on (false stops the run at the next step or point: Ctrl-C, SIGTERM).
    fn keep_going(&self) -> bool {
        true
    }
    /// What stopped the run once `keep_going` said no (`SIGINT`), for the recordings'
    /// incomplete status.
    fn stopped_by(&self) -> Option<String> {
        None
    }
}

/// An observer that reports nothing and never stops.
pub struct Silent;
impl Observer for Silent {}

/// Why a run failed, by what the user must do about it.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scenario is wrong: fix the input.
    #[error("{0:#}")]
    BadInput(anyhow::Error),
    /// A valid scenario whose analysis failed (a diverged run; an output file or folder that
    /// cannot be listed or written).
    #[error("{0:#}")]
    Analysis(anyhow::Error),
    /// Stopped by the observer; what was done is kept.
    #[error("{0}")]
    Interrupted(String),
}

impl RunError {
    /// An analysis error about `path`: a located scenario error or a dt that cannot resolve
    /// the model is bad input; a solver that fails on valid input is an analysis failure.
    pub fn from_analysis(path: &Path, e: mvis_analysis::AnalysisError) -> Self {
        use mvis_analysis::AnalysisError as E;
        match e {
            E::Scenario(m) => Self::BadInput(m.into()),
            E::Modes(_) | E::IllConditioned(_) => {
                Self::Analysis(anyhow::Error::new(e).context(path.display().to_string()))
            }
            other => Self::BadInput(anyhow::Error::new(other).context(path.display().to_string())),
        }
    }

    /// Bad input about `path`.
    pub(crate) fn bad_input(
        path: &Path,
        e: impl std::error::Error + Send + Sync + 'static,
    ) -> Self {
        Self::BadInput(anyhow::Error::new(e).context(path.display().to_string()))
    }

    /// A failed analysis step, with what was being done.
    pub(crate) fn analysis(
        what: &'static str,
        e: impl std::error::Error + Send + Sync + 'static,
    ) -> Self {
        Self::Analysis(anyhow::Error::new(e).context(what))
    }
}

/// Refuses a flexible wheel on a turning gimbal where the time domain would run (its bearing
/// axes are fixed in the housing: mvis_sim::rotor), as bad input located at the gimbal's
/// rate, before anything is written.
pub fn refuse_wheel_on_moving_gimbal(
    sc: &mvis_model::IsolatorScenario,
    what: &str,
) -> Result<(), RunError> {
    match mvis_model::disturbance_scenario::wheel_on_moving_gimbal(
        &sc.path,
        &sc.disturbance,
        &sc.isolator.wheel,
        what,
    ) {
        None => Ok(()),
        Some(e) => Err(RunError::BadInput(
            e.located(&sc.path, &sc.source_text).into(),
        )),
    }
}

/// The files `mvis run` and `mvis transmissibility` write, by name (the `bode_*` and
/// `amplitude_family_*` plots by prefix): a new run into a folder removes the previous run's,
/// so that an interrupted run, a run without recordings or a scenario without
/// transmissibility never leaves stale results of another run beside its own. Only these
/// names are touched.
const RUN_OUTPUTS: [&str; 9] = [
    "summary.json",
    "sensors.csv",
    "sensors.svg",
    "waterfall.csv",
    "run.mcap",
    "run.rrd",
    "cmg_spectra.csv",
    "cmg_spectrum.svg",
    "transmissibility.csv",
];

/// Removes the previous run's outputs from `dir`: `summary.json`, `run.mcap`, `run.rrd`,
/// `cmg_spectra.csv`, `cmg_spectrum.svg`, `sensors.csv`, `sensors.svg`,
/// `transmissibility.csv`, `waterfall.csv` and the
/// `bode_*`, `amplitude_family_*` and `waterfall_*` plots.
pub(crate) fn remove_stale_outputs(dir: &Path) -> Result<(), RunError> {
    out_dir::remove_previous_outputs(dir, |name| {
        RUN_OUTPUTS.contains(&name)
            || ((name.starts_with("bode_")
                || name.starts_with("amplitude_family_")
                || name.starts_with("waterfall_"))
                && (name.ends_with(".svg") || name.ends_with(".png")))
    })
}

/// Writes `value` as pretty JSON to `path`, atomically, after checking that every number is
/// finite (serde_json would write NaN as `null`).
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), RunError> {
    let text = mvis_report::json_checked(path, value)
        .map_err(|e| RunError::Analysis(anyhow::Error::new(e)))?;
    mvis_report::write_atomic(path, format!("{text}\n").as_bytes()).map_err(|e| {
        RunError::Analysis(anyhow::Error::new(e).context(format!(
            "writing {}",
            path.file_name().map_or_else(
                || path.display().to_string(),
                |n| n.to_string_lossy().into_owned()
            )
        )))
    })
}

/// The note printed before a long computation (over
/// [`ANNOUNCE_WORK_S`](mvis_analysis::run_plan::ANNOUNCE_WORK_S) of estimated wall time).
pub(crate) fn work_note(what: &str, steps: Option<f64>, threads: usize) -> Option<String> {
    use mvis_analysis::run_plan::{ANNOUNCE_WORK_S, SECONDS_PER_STEP, describe_work};
    let steps = steps?;
    (steps * SECONDS_PER_STEP / threads.max(1) as f64 > ANNOUNCE_WORK_S).then(|| {
        format!(
            "{what} is about {} (Ctrl-C stops it and keeps what was simulated)",
            describe_work(steps, threads)
        )
    })
}

/// The version written into every summary and recording.
pub const MVIS_VERSION: &str = env!("CARGO_PKG_VERSION");
