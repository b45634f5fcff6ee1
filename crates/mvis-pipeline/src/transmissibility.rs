//! The transmissibility of a scenario: every method at every amplitude, its metrics, the
//! amplitude family's peaks, the CSV and plots; alone (`mvis transmissibility`) or as the last
//! part of a run.

use std::path::Path;

use mvis_analysis::transmissibility::{
    Kind, Method, Point, TransmissibilityError, metrics, refine_linear_metrics, run_request,
    spec_from_request,
};
use mvis_model::IsolatorScenario;
use mvis_record::Recorder as _;
use mvis_report::transmissibility_report::TransmissibilitySummary;
use serde::Serialize;

use crate::records::{run_meta, transmissibility_record};
use crate::run::{abort, close_recorders, open_recorders};
use crate::{MVIS_VERSION, Observer, RunError, Sinks, remove_stale_outputs, work_note, write_json};

/// The transmissibility part of a run.
pub(crate) struct TransmissibilityOutcome {
    /// Points.
    pub points: Vec<Point>,
    /// Kind.
    pub kind: Kind,
    /// The sensor outputs (outputs 6 and up).
    pub sensor_outputs: Vec<mvis_analysis::transmissibility::SensorOutput>,
    /// The summary block.
    pub summary: TransmissibilitySummary,
    /// The Bode overview as PNG.
    pub png: Vec<u8>,
}

/// Runs the scenario's `[transmissibility]` (`None` without one) and writes
/// `transmissibility.csv` and its plots into `dir`.
pub(crate) fn transmissibility_part(
    sc: &IsolatorScenario,
    dir: &Path,
    observer: &dyn Observer,
) -> Result<Option<TransmissibilityOutcome>, RunError> {
    let Some(req) = &sc.transmissibility else {
        return Ok(None);
    };
    let spec = spec_from_request(&sc.isolator, req);
    let work = mvis_analysis::run_plan::transmissibility_work(sc)
        .map_err(|e| RunError::from_analysis(&sc.path, e))?;
    if let Some(n) = work_note(
        "the time_domain sweep",
        work.map(|w| w.expected_steps),
        rayon::current_num_threads(),
    ) {
        observer.note(&n);
    }
    // The stepped sine and harmonic balance report each (input, frequency) point.
    let per_method =
        (req.inputs.len() * req.frequencies_hz.len() * req.excitation_amplitudes.len()) as u64;
    let n_points = req
        .methods
        .iter()
        .filter(|m| matches!(m, Method::TimeDomain | Method::HarmonicBalance))
        .count() as u64
        * per_method;
    observer.begin("transmissibility (nonlinear sweeps)", n_points.max(1));
    let points = run_request(&sc.isolator, req, || {
        observer.advance(1);
        observer.keep_going()
    })
    .map_err(|e| match e {
        TransmissibilityError::Interrupted => RunError::Interrupted(
            "interrupted during the transmissibility sweep: no transmissibility results (the recordings are finalised, marked incomplete)"
                .into(),
        ),
        // The sweep chooses its own stable dt, so a stepped sine that runs away was driven
        // beyond the model's small-motion range: the excitation level is the bad input.
        e @ TransmissibilityError::Sim(mvis_sim::SimError::Diverged { .. }) => {
            let key = if sc.source_text.contains("excitation_amplitudes") {
                "transmissibility.excitation_amplitudes"
            } else {
                "transmissibility.excitation_amplitude"
            };
            RunError::BadInput(
                mvis_model::ModelError::invalid(
                    &sc.path,
                    key,
                    format!(
                        "the time_domain sweep diverged ({e}): the excitation drives the struts beyond the model's small-motion range; lower it"
                    ),
                )
                .located(&sc.path, &sc.source_text)
                .into(),
            )
        }
        e => RunError::bad_input(&sc.path, e),
    });
    observer.end();
    let points = points?;
    // A method that produced no number at all has failed as an analysis.
    for m in &req.methods {
        let mine = points.iter().filter(|p| p.method == *m);
        let total = mine.clone().count();
        if total > 0 && mine.clone().all(|p| !p.value.is_finite()) {
            return Err(RunError::Analysis(anyhow::anyhow!(
                "{}: transmissibility: {} produced no finite value at any of its {total} points (harmonic balance: Newton did not converge anywhere; check the amplitudes)",
                sc.path.display(),
                m.as_str(),
            )));
        }
    }
    let mut m = metrics(&points, &req.attenuation_frequencies_hz);
    refine_linear_metrics(&sc.isolator, &spec, &mut m)
        .map_err(|e| RunError::bad_input(&sc.path, e))?;
    let peaks = mvis_analysis::transmissibility::amplitude_peaks(&sc.isolator, &spec, &points)
        .map_err(|e| RunError::bad_input(&sc.path, e))?;
    let summary = mvis_report::transmissibility_report::summary(
        spec.kind,
        spec.excitation,
        &points,
        &m,
        &peaks,
        &spec.sensor_outputs,
    );
    let png = mvis_report::transmissibility_report::write_transmissibility(
        dir,
        spec.kind,
        &points,
        &sc.title,
        &spec.sensor_outputs,
    )
    .map_err(|e| {
        RunError::Analysis(anyhow::Error::new(e).context(format!(
            "writing transmissibility outputs into {}",
            dir.display()
        )))
    })?;
    Ok(Some(TransmissibilityOutcome {
        points,
        kind: spec.kind,
        sensor_outputs: spec.sensor_outputs.clone(),
        summary,
        png,
    }))
}

/// `summary.json` of `mvis transmissibility`.
#[derive(Serialize)]
pub struct TransmissibilityOnly {
    /// `"transmissibility"`.
    pub command: &'static str,
    /// The scenario file.
    pub scenario: String,
    /// Its title.
    pub title: String,
    /// The mvis version.
    pub mvis_version: &'static str,
    /// Each strut as resolved (law, springs, flexure joints, oil at its temperature).
    pub struts: Vec<mvis_report::modes_report::StrutJson>,
    /// The transmissibility block.
    pub transmissibility: TransmissibilitySummary,
    /// The scenario's and the response's warnings.
    pub warnings: Vec<String>,
}

/// A transmissibility-only run whose scenario is checked, before anything is written.
pub struct PreparedTransmissibility<'a> {
    sc: &'a IsolatorScenario,
    sinks: Sinks,
}

/// Checks a scenario for `mvis transmissibility`: it has a `[transmissibility]` section and
/// passes the same modal checks as `mvis modes` (`mvis run` makes them in its plan): a model
/// whose eigenvalues are round-off has no meaningful frequency response either. The stepped
/// sine chooses its own dt, so the scenario's is not checked here. Nothing is written.
pub fn prepare_transmissibility(
    sc: &IsolatorScenario,
    sinks: Sinks,
) -> Result<PreparedTransmissibility<'_>, RunError> {
    if sc.transmissibility.is_none() {
        return Err(RunError::BadInput(anyhow::anyhow!(
            "{}: transmissibility: the scenario has no [transmissibility] section",
            sc.path.display()
        )));
    }
    mvis_analysis::analyse_modes(&sc.isolator, None)
        .map_err(|e| RunError::from_analysis(&sc.path, e))?;
    Ok(PreparedTransmissibility { sc, sinks })
}

impl PreparedTransmissibility<'_> {
    /// `mvis transmissibility`: the scenario's transmissibility alone into `dir` (CSV,
    /// plots, recordings, `summary.json`; the caller has created `dir` and taken its lock).
    pub fn execute(
        self,
        dir: &Path,
        observer: &dyn Observer,
    ) -> Result<TransmissibilityOnly, RunError> {
        run_transmissibility(self.sc, dir, self.sinks, observer)
    }
}

fn run_transmissibility(
    sc: &IsolatorScenario,
    dir: &Path,
    sinks: Sinks,
    observer: &dyn Observer,
) -> Result<TransmissibilityOnly, RunError> {
    remove_stale_outputs(dir)?;
    let (mut rec, _) = open_recorders(dir, sinks, observer)?;
    rec.begin(&run_meta(sc, None, dir))
        .map_err(|e| RunError::analysis("starting the recordings", e))?;
    let t = match transmissibility_part(sc, dir, observer) {
        Ok(Some(t)) => t,
        Ok(None) => {
            return Err(abort(
                observer,
                &mut rec,
                RunError::Analysis(anyhow::anyhow!("no transmissibility requested")),
            ));
        }
        Err(e) => return Err(abort(observer, &mut rec, e)),
    };
    if let Err(e) = rec.transmissibility(&transmissibility_record(&t)) {
        return Err(abort(
            observer,
            &mut rec,
            RunError::analysis("recording transmissibility", e),
        ));
    }
    close_recorders(observer, &mut rec, &mvis_record::RunStatus::Complete)?;
    let mut warnings = sc.warnings.clone();
    if sinks.any() && !sc.records_transmissibility() {
        warnings.push(
            "recording.channels leaves out \"transmissibility\": this command's run.mcap and run.rrd hold none of its results; add it, or run with --no-mcap --no-rerun".to_string(),
        );
    }
    warnings.extend(t.summary.warnings.iter().cloned());
    for w in &warnings {
        observer.warning(w);
    }
    let doc = TransmissibilityOnly {
        command: "transmissibility",
        scenario: sc.path.display().to_string(),
        title: sc.title.clone(),
        mvis_version: MVIS_VERSION,
        struts: mvis_report::modes_report::struts_json(sc),
        transmissibility: t.summary,
        warnings,
    };
    write_json(&dir.join("summary.json"), &doc)?;
    Ok(doc)
}
