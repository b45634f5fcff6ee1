//! `mvis._mvis`: the native half of the `mvis` Python package (see `python/mvis/__init__.py`
//! for the API users call). It hands back what the CLI writes, serialised by the same code
//! (`summary.json` blocks as JSON text, `transmissibility.csv` as CSV text), so that the
//! Python results equal the CLI's files to the last digit. Every long call releases the GIL.
//!
//! Errors: bad input (a scenario that does not load, an unknown key, a bad override) raises
//! `mvis.ScenarioError` with the CLI's message (file:line:column, field, reason); a failed
//! analysis raises `mvis.AnalysisError`.

use std::path::PathBuf;

use mvis_analysis::transmissibility::{Method, TransmissibilityError};
use mvis_model::IsolatorScenario;
use mvis_model::transmissibility::AMPLITUDE_RANGE;
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

create_exception!(
    mvis,
    ScenarioError,
    PyException,
    "Bad input: the scenario, a key or an argument (the message names the file, line and column, the field and the reason)."
);
create_exception!(
    mvis,
    AnalysisError,
    PyException,
    "An analysis failed on valid input (a singular response, a diverged simulation)."
);

fn scenario_error(e: impl std::fmt::Display) -> PyErr {
    ScenarioError::new_err(e.to_string())
}

/// A model error with its causes ("… cannot read: No such file or directory").
fn model_error(e: mvis_model::ModelError) -> PyErr {
    ScenarioError::new_err(chained(&e))
}

fn analysis_error(e: impl std::fmt::Display) -> PyErr {
    AnalysisError::new_err(e.to_string())
}

/// A pipeline error as the exception it is: bad input is a `ScenarioError`, anything else an
/// `AnalysisError` (the CLI's exit 2 and 1).
fn run_error(e: mvis_pipeline::RunError) -> PyErr {
    match e {
        mvis_pipeline::RunError::BadInput(e) => scenario_error(format!("{e:#}")),
        e => analysis_error(e),
    }
}

/// A loaded, validated isolator scenario (immutable; `with_values` makes a new one).
#[pyclass(frozen, module = "mvis._mvis")]
struct Scenario {
    sc: IsolatorScenario,
}

#[pymethods]
impl Scenario {
    /// The scenario's title.
    #[getter]
    fn title(&self) -> String {
        self.sc.title.clone()
    }

    /// The scenario file.
    #[getter]
    fn path(&self) -> PathBuf {
        self.sc.path.clone()
    }

    /// The scenario's text (as loaded, or as `with_values` edited it).
    #[getter]
    fn text(&self) -> String {
        self.sc.source_text.clone()
    }

    /// Warnings on doubtful but accepted input, as `mvis check` prints them.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.sc.warnings.clone()
    }

    /// `mvis modes`' summary.json as JSON text (modes, strut modes, stiffness matrix, dt).
    fn modes_json(&self, py: Python<'_>) -> PyResult<String> {
        let sc = &self.sc;
        py.detach(|| {
            let analysis = mvis_analysis::run_plan::analyse_scenario_modes(sc)
                .map_err(|e| format!("{}: {e}", sc.path.display()))?;
            let summary = mvis_report::modes_report::modes_summary(sc, &analysis);
            serde_json::to_string(&summary).map_err(|e| e.to_string())
        })
        .map_err(analysis_error)
    }

    /// `transmissibility.csv` as CSV text for the scenario's `[transmissibility]`, with the
    /// methods, the frequencies \[Hz\] and the (single) excitation amplitude optionally
    /// replaced.
    #[pyo3(signature = (methods=None, frequencies_hz=None, amplitude=None))]
    fn transmissibility_csv(
        &self,
        py: Python<'_>,
        methods: Option<Vec<String>>,
        frequencies_hz: Option<Vec<f64>>,
        amplitude: Option<f64>,
    ) -> PyResult<String> {
        let sc = &self.sc;
        let path = sc.path.display().to_string();
        let Some(base) = &sc.transmissibility else {
            return Err(scenario_error(format!(
                "{path}: the scenario has no [transmissibility] section"
            )));
        };
        let mut req = base.clone();
        if let Some(names) = methods {
            let mut parsed = Vec::new();
            for n in &names {
                let m: Method = serde_json::from_value(serde_json::Value::String(n.clone()))
                    .map_err(|_| {
                        scenario_error(format!(
                            "methods: unknown method {n:?}; expected linear, equivalent_linear, time_domain or harmonic_balance"
                        ))
                    })?;
                if !req.sensor_outputs.is_empty()
                    && matches!(m, Method::EquivalentLinear | Method::HarmonicBalance)
                {
                    return Err(scenario_error(format!(
                        "methods: {n:?} does not compute the scenario's sensor outputs (linear and time_domain do)"
                    )));
                }
                parsed.push(m);
            }
            parsed.sort();
            parsed.dedup();
            if parsed.is_empty() {
                return Err(scenario_error("methods: needs at least one method"));
            }
            req.methods = parsed;
        }
        if let Some(f) = frequencies_hz {
            if f.is_empty() || f.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                return Err(scenario_error(
                    "frequencies_hz: frequencies must be finite and strictly positive (at least one)",
                ));
            }
            let mut sorted = f.clone();
            sorted.sort_by(f64::total_cmp);
            if sorted.windows(2).any(|w| w[1] - w[0] <= 1e-9 * w[1]) {
                return Err(scenario_error("frequencies_hz: each frequency once"));
            }
            let (lo, hi) = (sorted[0], sorted[sorted.len() - 1]);
            req.attenuation_frequencies_hz
                .retain(|a| *a >= lo && *a <= hi);
            req.frequencies_hz = f;
            req.frequencies_given = true;
        }
        if let Some(a) = amplitude {
            if !(a.is_finite() && (AMPLITUDE_RANGE.0..=AMPLITUDE_RANGE.1).contains(&a)) {
                return Err(scenario_error(format!(
                    "amplitude: {a:e} must be finite and within {:e} to {:e}",
                    AMPLITUDE_RANGE.0, AMPLITUDE_RANGE.1
                )));
            }
            req.excitation_amplitude = a;
            req.excitation_amplitudes = vec![a];
        }
        // The same work limit as the CLI's (a sweep of days is refused before it starts).
        let mut checked = sc.clone();
        checked.transmissibility = Some(req.clone());
        mvis_analysis::run_plan::transmissibility_work(&checked)
            .map_err(|e| run_error(mvis_pipeline::RunError::from_analysis(&sc.path, e)))?;
        let interrupt = std::sync::Mutex::new(None);
        let result = py.detach(|| {
            mvis_analysis::transmissibility::run_request(&sc.isolator, &req, || {
                keep_going(&interrupt)
            })
            .map(|points| mvis_report::transmissibility_report::csv(&points, &req.sensor_outputs))
        });
        if let Some(e) = take(interrupt) {
            return Err(e);
        }
        result.map_err(|e| match e {
            TransmissibilityError::Invalid(_) | TransmissibilityError::Model(_) => {
                scenario_error(format!("{path}: {e}"))
            }
            e => analysis_error(format!("{path}: {e}")),
        })
    }

    /// `mvis run` into `out` (default: a temporary folder, removed after): the modes, the
    /// CMG run against a rigid mount (lines, bands, sensors), the transmissibility and
    /// `summary.json`, returned as JSON text; `mcap` writes run.mcap there too (this build
    /// has no Rerun recorder). The GIL is released while it runs.
    #[pyo3(signature = (out=None, mcap=false))]
    fn run_json(&self, py: Python<'_>, out: Option<PathBuf>, mcap: bool) -> PyResult<String> {
        let sc = &self.sc;
        if mcap && out.is_none() {
            return Err(scenario_error(
                "mcap=True needs out=: without a folder the recording would be deleted with the temporary one",
            ));
        }
        let temporary = out.is_none();
        let dir = out.unwrap_or_else(temporary_dir);
        let observer = Quiet::default();
        let result = py.detach(|| -> Result<String, mvis_pipeline::RunError> {
            let options = mvis_pipeline::RunOptions {
                sinks: mvis_pipeline::Sinks {
                    mcap,
                    rerun: false,
                    live: None,
                    live_wait: false,
                },
                seed_in_title: None,
            };
            let prepared = mvis_pipeline::prepare_run(sc, options, &observer)?;
            let _lock = mvis_pipeline::create_out_dir(&dir)?;
            let outcome = prepared.execute(&dir, &observer)?;
            serde_json::to_string(&outcome.summary)
                .map_err(|e| mvis_pipeline::RunError::Analysis(e.into()))
        });
        if temporary {
            std::fs::remove_dir_all(&dir).ok();
        }
        if let Some(e) = take(observer.interrupt) {
            return Err(e);
        }
        result.map_err(run_error)
    }

    /// A new scenario with dotted keys set (`{"strut.damper.orifice_diameter_m": 9e-4}`,
    /// `{"strut.law": "dashpot"}`), validated by the same schema as the file: a value is a
    /// number, a string or a bool.
    fn with_values(
        &self,
        py: Python<'_>,
        values: Vec<(String, Bound<'_, PyAny>)>,
    ) -> PyResult<Scenario> {
        let sc = &self.sc;
        // A bool first (Python's bool is an int), then a number, then a string.
        let values: Vec<(String, toml::Value)> = values
            .into_iter()
            .map(|(k, v)| {
                let value = if let Ok(b) = v.cast::<pyo3::types::PyBool>() {
                    toml::Value::Boolean(b.is_true())
                } else if v.cast::<pyo3::types::PyString>().is_ok() {
                    toml::Value::String(v.extract::<String>()?)
                } else if v.cast::<pyo3::types::PyInt>().is_ok() {
                    // An int beyond 2^53 (a seed) would be rounded as a float: it stays an
                    // integer; a smaller one goes as a float, which a float key takes and an
                    // integer key gets back as an integer.
                    match v.extract::<i64>() {
                        Ok(i) if i.unsigned_abs() > 1 << 53 => toml::Value::Integer(i),
                        Ok(i) => toml::Value::Float(i as f64),
                        Err(_) => {
                            return Err(ScenarioError::new_err(format!(
                                "with_values: {k}: {} does not fit a 64-bit integer",
                                v.str()?
                            )));
                        }
                    }
                } else if let Ok(x) = v.extract::<f64>() {
                    toml::Value::Float(x)
                } else {
                    return Err(ScenarioError::new_err(format!(
                        "with_values: {k}: {} is not a number, a string or a bool",
                        v.get_type().name()?
                    )));
                };
                Ok((k, value))
            })
            .collect::<PyResult<_>>()?;
        py.detach(|| {
            let v: Vec<(&str, toml::Value)> = values
                .iter()
                .map(|(k, x)| (k.as_str(), x.clone()))
                .collect();
            mvis_model::edit::with_values(&sc.path, &sc.source_text, &v)
        })
        .map(|(_, sc)| Scenario { sc })
        .map_err(|e| {
            // The edit's errors carry no location (`edit::with_values`: it would be the
            // rewritten text's): name the edit.
            let edits: Vec<String> = values.iter().map(|(k, x)| format!("{k} = {x}")).collect();
            ScenarioError::new_err(format!(
                "{} (with_values {})",
                chained(&e),
                edits.join(", ")
            ))
        })
    }
}

/// Whether a detached call goes on: it takes the GIL for a moment to run Python's signal
/// handlers (Ctrl-C raises KeyboardInterrupt there), and keeps the exception to raise when
/// the call returns.
fn keep_going(interrupt: &std::sync::Mutex<Option<PyErr>>) -> bool {
    let Ok(mut slot) = interrupt.lock() else {
        return false;
    };
    if slot.is_some() {
        return false;
    }
    match Python::attach(|py| py.check_signals()) {
        Ok(()) => true,
        Err(e) => {
            *slot = Some(e);
            false
        }
    }
}

fn take(interrupt: std::sync::Mutex<Option<PyErr>>) -> Option<PyErr> {
    interrupt.into_inner().ok().flatten()
}

/// A run's observer that reports nothing (the summary's `warnings` hold the warnings) and
/// stops on Ctrl-C: Python's signals are checked at most every 20 ms (the CMG run asks at
/// every step, the sweeps at every point).
struct Quiet {
    interrupt: std::sync::Mutex<Option<PyErr>>,
    start: std::time::Instant,
    last_check_ms: std::sync::atomic::AtomicU64,
}

impl Default for Quiet {
    fn default() -> Self {
        Self {
            interrupt: std::sync::Mutex::new(None),
            start: std::time::Instant::now(),
            last_check_ms: std::sync::atomic::AtomicU64::new(0),
        }
    }
}

impl mvis_pipeline::Observer for Quiet {
    fn keep_going(&self) -> bool {
        use std::sync::atomic::Ordering::Relaxed;
        let now_ms = self.start.elapsed().as_millis() as u64;
        let last = self.last_check_ms.load(Relaxed);
        if now_ms < last + 20
            || self
                .last_check_ms
                .compare_exchange(last, now_ms, Relaxed, Relaxed)
                .is_err()
        {
            return self.interrupt.lock().map(|s| s.is_none()).unwrap_or(false);
        }
        keep_going(&self.interrupt)
    }

    fn stopped_by(&self) -> Option<String> {
        Some("KeyboardInterrupt".into())
    }
}

/// A fresh temporary folder name for a call's outputs.
fn temporary_dir() -> PathBuf {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    std::env::temp_dir().join(format!(
        "mvis-python-{}-{}",
        std::process::id(),
        NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ))
}

/// Loads and validates an isolator scenario (TOML), as `mvis check` does.
#[pyfunction]
fn load(py: Python<'_>, path: PathBuf) -> PyResult<Scenario> {
    // Absolute, so that the scenario's relative URDF paths resolve after an os.chdir.
    let path = std::path::absolute(&path).unwrap_or(path);
    py.detach(|| IsolatorScenario::load(&path))
        .map(|sc| Scenario { sc })
        .map_err(model_error)
}

/// Validates scenario text as if it were the file `path` (its URDF paths resolve from
/// `path`'s folder): how a pickled `Scenario` comes back in another process.
#[pyfunction]
fn from_text(py: Python<'_>, path: PathBuf, text: String) -> PyResult<Scenario> {
    py.detach(|| IsolatorScenario::from_toml(&path, &text))
        .map(|sc| Scenario { sc })
        .map_err(model_error)
}

/// The errors' chain in one line ("… cannot read: No such file or directory").
fn chained(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}

/// Runs a study file (`mvis study`): its `study.csv` as CSV text. `shard` is `"I/N"`, `out` the
/// folder for study.csv and its plots (default: a temporary folder, removed after), `threads`
/// the worker threads (the results do not depend on them).
#[pyfunction]
#[pyo3(signature = (path, shard=None, out=None, threads=None))]
fn study_csv(
    py: Python<'_>,
    path: PathBuf,
    shard: Option<String>,
    out: Option<PathBuf>,
    threads: Option<usize>,
) -> PyResult<(String, Vec<String>)> {
    use mvis_study::{RunOptions, Shard, Study, StudyError};
    let study = py.detach(|| Study::load(&path)).map_err(model_error)?;
    // What the scenario warns about at the ends of the parameters' ranges (the CLI prints
    // these and keeps them in study.json).
    let warnings = py.detach(|| mvis_study::evaluate::range_warnings(&study));
    let shard = shard
        .as_deref()
        .map(Shard::parse)
        .transpose()
        .map_err(|e| scenario_error(format!("shard: {e}")))?;
    if let Some(t) = threads
        && !(1..=256).contains(&t)
    {
        return Err(scenario_error(format!("threads: {t} must be in 1..=256")));
    }
    let temporary = out.is_none();
    let dir = out.unwrap_or_else(temporary_dir);
    // The folder's lock, as the CLI's study takes it (a shard's own name for a shard): a
    // second study into the folder overwrote this one's study.csv as it ran.
    enum Failed {
        Study(StudyError),
        Lock(mvis_pipeline::RunError),
    }
    let result = py.detach(|| -> Result<String, Failed> {
        std::fs::create_dir_all(&dir).map_err(|source| {
            Failed::Study(StudyError::Io {
                path: dir.clone(),
                source,
            })
        })?;
        let _lock = mvis_pipeline::OutLock::take_named(&dir, &Shard::lock_name(shard.as_ref()))
            .map_err(Failed::Lock)?;
        let options = RunOptions {
            out_dir: dir.clone(),
            shard,
            resume: false,
            threads,
        };
        let outcome = mvis_study::run::run(&study, &options, &mvis_study::run::Silent)
            .map_err(Failed::Study)?;
        std::fs::read_to_string(&outcome.csv).map_err(|source| {
            Failed::Study(StudyError::Io {
                path: outcome.csv.clone(),
                source,
            })
        })
    });
    if temporary {
        std::fs::remove_dir_all(&dir).ok();
    }
    result.map(|text| (text, warnings)).map_err(|e| match e {
        Failed::Study(e @ (StudyError::Input(_) | StudyError::Request(_))) => {
            scenario_error(chained(&e))
        }
        Failed::Study(e) => analysis_error(chained(&e)),
        Failed::Lock(e) => run_error(e),
    })
}

/// One harmonic case of the damper paper's fluid damper (`mvis damper` on a one-case file):
/// the case's block of `mvis damper`'s summary.json as JSON text (closed-form linear,
/// equivalent-linear and time-domain forces, the regime). `damper` holds the `[damper]`
/// table's keys (piston_diameter_m, …, kinematic_viscosity_cst, temperature_c, …), the case
/// its amplitude \[m\] and frequency \[Hz\]. Errors name the key (file `damper_case`).
#[pyfunction]
fn damper_case_json(
    py: Python<'_>,
    damper: Vec<(String, f64)>,
    amplitude_m: f64,
    frequency_hz: f64,
) -> PyResult<String> {
    use std::fmt::Write as _;
    let mut text = String::from("title = \"damper_case\"\n[damper]\n");
    for (k, v) in &damper {
        if !k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') || k.is_empty() {
            return Err(scenario_error(format!(
                "damper: {k:?} is not a [damper] key"
            )));
        }
        if !v.is_finite() {
            return Err(scenario_error(format!(
                "damper.{k}: {v} is not a finite number"
            )));
        }
        let _ = writeln!(text, "{k} = {v:?}");
    }
    if !(amplitude_m.is_finite() && frequency_hz.is_finite()) {
        return Err(scenario_error(
            "amplitude_m and frequency_hz must be finite numbers",
        ));
    }
    let _ = write!(
        text,
        "[[case]]\nname = \"case\"\namplitude_m = {amplitude_m:?}\nfrequency_hz = {frequency_hz:?}\n"
    );
    let path = PathBuf::from("damper_case");
    let scenario = mvis_model::DamperScenario::from_toml(&path, &text).map_err(model_error)?;
    py.detach(|| {
        let results = mvis_analysis::damper_cases::evaluate_cases(
            &scenario.cases,
            &scenario.time_domain,
            |_| {},
        )
        .map_err(|e| analysis_error(format!("damper_case: {e}")))?;
        let summary = mvis_report::damper_report::summary(&scenario, &results);
        if let Some(field) = mvis_report::finite::first_non_finite(&summary) {
            return Err(analysis_error(format!(
                "damper_case: {field} is not finite: the case is outside the model's numbers (amplitude {amplitude_m} m, {frequency_hz} Hz)"
            )));
        }
        let v = serde_json::to_value(&summary).map_err(analysis_error)?;
        Ok(v["cases"][0].to_string())
    })
}

#[pymodule]
fn _mvis(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add("AnalysisError", m.py().get_type::<AnalysisError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Scenario>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(from_text, m)?)?;
    m.add_function(wrap_pyfunction!(study_csv, m)?)?;
    m.add_function(wrap_pyfunction!(damper_case_json, m)?)?;
    Ok(())
}
