//! The run's sequence without the binary: a scenario from its validated model to its files
//! through `prepare_run` and `execute`, what the observer is told, and a stop request.

#![allow(clippy::unwrap_used, missing_docs)]

use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

use mvis_model::IsolatorScenario;
use mvis_pipeline::{Observer, RunError, RunOptions, Sinks};

/// The default scenario, shortened (0.5 s, linear transmissibility at 8 points).
fn scenario(extra_drop: &str) -> IsolatorScenario {
    let repo = std::env::var_os("CARGO_MANIFEST_DIR")
        .map_or_else(
            || std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")),
            std::path::PathBuf::from,
        )
        .join("../..");
    let path = repo.join("scenarios/default.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("duration_s = 4.0", "duration_s = 0.5")
        .replace("settle_s = 1.0", "settle_s = 0.2")
        .replace("points = 50", "points = 8")
        .replace(
            "methods = [\"linear\", \"time_domain\"]",
            "methods = [\"linear\"]",
        );
    let text = if extra_drop.is_empty() {
        text
    } else {
        // Drop a whole section.
        let start = text.find(extra_drop).unwrap();
        let end = text[start + 1..]
            .find("\n[")
            .map_or(text.len(), |i| start + 1 + i);
        format!("{}{}", &text[..start], &text[end..])
    };
    IsolatorScenario::from_toml(&path, &text).unwrap()
}

/// Records what it is told; asks to stop after `stop_after` units of progress.
#[derive(Default)]
struct Log {
    loops: Mutex<Vec<(String, u64)>>,
    units: AtomicU64,
    recorded: Mutex<Vec<(Vec<PathBuf>, Option<String>)>>,
    stop_after: Option<u64>,
}

impl Observer for Log {
    fn begin(&self, what: &str, total: u64) {
        self.loops.lock().unwrap().push((what.to_string(), total));
    }
    fn advance(&self, units: u64) {
        self.units.fetch_add(units, Ordering::SeqCst);
    }
    fn recorded(&self, files: &[PathBuf], incomplete: Option<&str>) {
        self.recorded
            .lock()
            .unwrap()
            .push((files.to_vec(), incomplete.map(str::to_string)));
    }
    fn keep_going(&self) -> bool {
        self.stop_after
            .is_none_or(|n| self.units.load(Ordering::SeqCst) < n)
    }
    fn stopped_by(&self) -> Option<String> {
        (!self.keep_going()).then(|| "SIGTEST".to_string())
    }
}

const MCAP_ONLY: RunOptions = RunOptions {
    sinks: Sinks {
        mcap: true,
        rerun: false,
        live: None,
        live_wait: false,
    },
    seed_in_title: None,
};

#[test]
fn the_pipeline_runs_a_scenario_to_its_files_without_the_binary() {
    let sc = scenario("");
    let dir = tempfile::tempdir().unwrap();
    let log = Log::default();
    let prepared = mvis_pipeline::prepare_run(&sc, MCAP_ONLY, &log).unwrap();
    let steps = prepared.plan().steps;
    assert!(
        std::fs::read_dir(dir.path()).unwrap().next().is_none(),
        "preparing writes nothing"
    );
    let outcome = prepared.execute(dir.path(), &log).unwrap();
    // summary.json on disk is the returned summary.
    let text = std::fs::read_to_string(dir.path().join("summary.json")).unwrap();
    assert_eq!(
        text,
        format!(
            "{}\n",
            serde_json::to_string_pretty(&outcome.summary).unwrap()
        )
    );
    let on_disk: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(on_disk["command"], "run");
    assert!(outcome.summary.cmg_run.is_some());
    assert!(outcome.summary.transmissibility.is_some());
    for f in ["run.mcap", "transmissibility.csv", "cmg_spectra.csv"] {
        assert!(dir.path().join(f).is_file(), "{f}");
    }
    assert!(!dir.path().join("run.rrd").exists());
    assert_eq!(outcome.summary.recording.files, ["run.mcap"]);
    // The observer saw the CMG loop with its step count and at least all but the last
    // `steps / 200` of its steps, then the transmissibility's loop, and one complete
    // recording.
    let loops = log.loops.lock().unwrap().clone();
    assert_eq!(loops[0], ("CMG time-domain run".to_string(), steps));
    assert_eq!(loops[1].0, "transmissibility (nonlinear sweeps)");
    let units = log.units.load(Ordering::SeqCst);
    assert!(
        units <= steps && units + steps / 200 + 1 >= steps,
        "{units} of {steps}"
    );
    let recorded = log.recorded.lock().unwrap().clone();
    assert_eq!(recorded.len(), 1);
    assert_eq!(recorded[0].1, None);
}

#[test]
fn a_stop_request_finalises_the_recordings_marked_incomplete() {
    let sc = scenario("");
    let dir = tempfile::tempdir().unwrap();
    let log = Log {
        stop_after: Some(500),
        ..Log::default()
    };
    let prepared = mvis_pipeline::prepare_run(&sc, MCAP_ONLY, &log).unwrap();
    let err = prepared.execute(dir.path(), &log).err().unwrap();
    assert!(matches!(err, RunError::Interrupted(_)), "{err}");
    let recorded = log.recorded.lock().unwrap().clone();
    assert_eq!(recorded.len(), 1);
    let reason = recorded[0].1.clone().unwrap();
    assert!(reason.starts_with("interrupted at t = "), "{reason}");
    assert!(dir.path().join("run.mcap").is_file());
    // No summary of a run that did not finish.
    assert!(!dir.path().join("summary.json").exists());
}

#[test]
fn transmissibility_alone_needs_its_section_and_writes_nothing_without_it() {
    let sc = scenario("[transmissibility]");
    assert!(sc.transmissibility.is_none());
    let err = mvis_pipeline::prepare_transmissibility(&sc, MCAP_ONLY.sinks)
        .err()
        .unwrap();
    assert!(matches!(err, RunError::BadInput(_)), "{err}");
    assert!(
        err.to_string()
            .ends_with("transmissibility: the scenario has no [transmissibility] section"),
        "{err}"
    );
}

/// Pins a review finding: an interrupt during the transmissibility sweep recorded its reason
/// without the signal that stopped it.
#[test]
fn a_stopped_sweep_records_what_stopped_it() {
    let mut sc = scenario("");
    let req = sc.transmissibility.as_mut().unwrap();
    req.methods = vec![mvis_model::transmissibility::Method::TimeDomain];
    let dir = tempfile::tempdir().unwrap();
    let log = Log {
        stop_after: Some(0),
        ..Log::default()
    };
    let sinks = Sinks {
        mcap: true,
        rerun: false,
        live: None,
        live_wait: false,
    };
    let prepared = mvis_pipeline::prepare_transmissibility(&sc, sinks).unwrap();
    let err = prepared.execute(dir.path(), &log).err().unwrap();
    assert!(matches!(err, RunError::Interrupted(_)), "{err}");
    let recorded = log.recorded.lock().unwrap().clone();
    assert_eq!(recorded.len(), 1);
    let reason = recorded[0].1.clone().unwrap();
    assert!(
        reason.starts_with("interrupted during the transmissibility sweep")
            && reason.ends_with("; stopped by SIGTEST"),
        "{reason}"
    );
}
