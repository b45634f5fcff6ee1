//! Recordings: run.mcap read back with the Rust `mcap` reader and with the independent Python
//! `mcap` 1.6.0 (CRC validation on); run.rrd read with `rerun-sdk` 0.36.3's RrdReader and
//! `rerun rrd verify`; interrupted runs; determinism.

#![allow(clippy::unwrap_used, missing_docs)]

use std::collections::BTreeMap;
use std::path::Path;

use mvis_test_support::{python_with_readers, repo_path, run_python, run_quiet};

#[path = "support/mcap_read.rs"]
mod mcap_read;

const EXE: &str = env!("CARGO_BIN_EXE_mvis");

/// A short recorded run: the default design, 0.5 s (recorded at 1600 Hz, 2.5× the 610 Hz
/// top line rounded up), a small transmissibility sweep.
fn short_scenario(dir: &Path, extra: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(repo_path("scenarios/default.toml"))
        .unwrap()
        .replace(
            "\"../models/",
            &format!("\"{}/", repo_path("models").display()),
        )
        .replace("duration_s = 4.0", "duration_s = 0.5")
        .replace("settle_s = 1.0", "settle_s = 0.1")
        .replace("points = 50", "points = 6")
        .replace(
            "methods = [\"linear\", \"time_domain\"]",
            "methods = [\"linear\"]",
        )
        + extra;
    let p = dir.join("short.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn run(dir: &Path, scenario: &Path) {
    run_quiet(EXE, scenario, dir);
}

#[test]
fn mcap_round_trip_with_the_rust_reader() {
    let dir = tempfile::tempdir().unwrap();
    let sc = short_scenario(dir.path(), "");
    run(dir.path(), &sc);
    let bytes = std::fs::read(dir.path().join("run.mcap")).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    let topics: BTreeMap<u16, String> = summary
        .channels
        .iter()
        .map(|(id, c)| (*id, c.topic.clone()))
        .collect();
    for t in [
        "/tf",
        "/scene/static",
        "/scene",
        "/struts",
        "/payload/motion",
        "/payload/twist",
        "/disturbance",
        "/base/wrench",
        "/transmissibility",
    ] {
        assert!(topics.values().any(|x| x == t), "{t} in {topics:?}");
    }
    for c in summary.channels.values() {
        assert_eq!(c.message_encoding, "protobuf");
        let s = c.schema.as_ref().expect("every channel has a schema");
        assert_eq!(s.encoding, "protobuf");
        match c.topic.as_str() {
            "/tf" => assert_eq!(s.name, "foxglove.FrameTransform"),
            "/scene" | "/scene/static" => assert_eq!(s.name, "foxglove.SceneUpdate"),
            "/transmissibility/bode" => assert_eq!(s.name, "foxglove.CompressedImage"),
            _ => assert!(s.name.starts_with("mvis.")),
        }
    }
    assert!(
        summary
            .chunk_indexes
            .iter()
            .all(|c| c.compression == "zstd")
    );
    let stats = summary.stats.as_ref().unwrap();
    // 0.5 s at 1600 Hz = 800 recorded frames; the fixed base's transform once, the true
    // payload pose every frame, the magnified one with each scene frame.
    let count = |t: &str| {
        let id = topics.iter().find(|(_, x)| *x == t).unwrap().0;
        stats.channel_message_counts[id]
    };
    assert_eq!(count("/struts"), 800);
    assert_eq!(count("/scene/static"), 1);
    assert_eq!(count("/tf"), 1 + 800 + count("/scene"));
    // 120 Hz scene frames (every 14th recorded frame).
    assert_eq!(count("/scene"), 800_u64.div_ceil(14));
    assert_eq!(count("/transmissibility"), 6);
    // log_time is simulation time, monotonic per channel; each message decodes under its
    // schema (prost-reflect) and its timestamp is its log time.
    let mut last: BTreeMap<String, u64> = BTreeMap::new();
    let mut n = 0;
    for m in mcap_read::decode_all(&bytes) {
        let prev = last.insert(m.topic.clone(), m.log_time).unwrap_or(0);
        assert!(m.log_time >= prev, "{} not monotonic", m.topic);
        if m.topic == "/struts" {
            assert_eq!(m.stamp_ns, Some(m.log_time));
            assert_eq!(m.value["tension_n"].as_array().unwrap().len(), 6);
        }
        n += 1;
    }
    assert_eq!(n as u64, stats.message_count);
    // Metadata: scenario text, resolved model, version, status.
    let names: Vec<String> = summary
        .metadata_indexes
        .iter()
        .map(|m| m.name.clone())
        .collect();
    for want in ["mvis", "scenario", "model", "run_status"] {
        assert!(names.iter().any(|n| n == want), "{want} in {names:?}");
    }
    assert_eq!(run_status(&bytes)["complete"], "true");
    // The simulated time is the last frame's, not the transmissibility points' after it.
    assert_eq!(run_status(&bytes)["simulated_s"], "0.5");
}

/// Harmonic balance's Floquet verdict reaches `/transmissibility` (the replay showed an
/// unstable periodic solution like any other point): `stable` is `true` on the default
/// design's harmonic-balance pairs (its struts are passive, every solution stable) and
/// empty on the linear method's, as in transmissibility.csv.
#[test]
fn the_transmissibility_topic_carries_harmonic_balances_stability() {
    let dir = tempfile::tempdir().unwrap();
    let sc = short_scenario(dir.path(), "");
    let text = std::fs::read_to_string(&sc).unwrap().replace(
        "methods = [\"linear\"]",
        "methods = [\"linear\", \"harmonic_balance\"]",
    );
    assert!(text.contains("harmonic_balance"));
    std::fs::write(&sc, text).unwrap();
    run(dir.path(), &sc);
    let bytes = std::fs::read(dir.path().join("run.mcap")).unwrap();
    let mut stable: BTreeMap<(String, String), usize> = BTreeMap::new();
    for m in mcap_read::decode_all(&bytes) {
        if m.topic != "/transmissibility" {
            continue;
        }
        let method = m.value["method"].as_str().unwrap().to_string();
        for p in m.value["pairs"].as_array().unwrap() {
            let s = p["stable"].as_str().unwrap().to_string();
            *stable.entry((method.clone(), s)).or_default() += 1;
        }
    }
    let key = |m: &str, s: &str| (m.to_string(), s.to_string());
    assert_eq!(
        stable,
        BTreeMap::from([
            (key("harmonic_balance", "true"), 6 * 6 * 6),
            (key("linear", ""), 6 * 6 * 6),
        ]),
        "six frequencies × six inputs × six outputs per method"
    );
}

/// Pins a mismatch: `/transmissibility` held the raw values where transmissibility.csv
/// writes structural zeros (entries below 1e-12 of their column's peak: cross-coupling the
/// launch hexapod's symmetry cancels) as exactly 0, so half the launch scenario's pairs
/// differed from the CSV (|T| 4e-13 at phase 113°, THD 0.08 on 1e-20, −400 dB). Every pair
/// now equals its CSV row: magnitude, phase, THD and `stable` bit for bit, −∞ dB at a zero.
#[test]
fn the_transmissibility_topic_holds_the_csv_numbers_structural_zeros_included() {
    let dir = tempfile::tempdir().unwrap();
    let o = mvis_test_support::run_mvis(
        EXE,
        &[
            "transmissibility",
            "scenarios/launch/force_sine.toml",
            "--out",
            dir.path().to_str().unwrap(),
            "--no-rerun",
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", mvis_test_support::stderr(&o));
    let csv = std::fs::read_to_string(dir.path().join("transmissibility.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    type Key = (String, String, String, u64, u64);
    let mut rows: BTreeMap<Key, Vec<String>> = BTreeMap::new();
    for line in lines {
        let c: Vec<String> = line.split(',').map(str::to_string).collect();
        let num = |name: &str| c[col(name)].parse::<f64>().unwrap().to_bits();
        let key = (
            c[col("method")].clone(),
            c[col("input")].clone(),
            c[col("output")].clone(),
            num("frequency_hz"),
            num("excitation_amplitude"),
        );
        assert!(rows.insert(key, c).is_none());
    }
    let bytes = std::fs::read(dir.path().join("run.mcap")).unwrap();
    let (mut pairs, mut zeros) = (0, 0);
    for m in mcap_read::decode_all(&bytes) {
        if m.topic != "/transmissibility" {
            continue;
        }
        let v = &m.value;
        let f = v["frequency_hz"].as_f64().unwrap().to_bits();
        let a = v["excitation_amplitude"].as_f64().unwrap().to_bits();
        // What the amplitudes are (N and N·m here): nothing in the file said so.
        assert_eq!(v["excitation"], "force");
        for p in v["pairs"].as_array().unwrap() {
            let s = |k: &str| p[k].as_str().unwrap().to_string();
            let key = (
                v["method"].as_str().unwrap().to_string(),
                s("input"),
                s("output"),
                f,
                a,
            );
            let row = rows
                .remove(&key)
                .unwrap_or_else(|| panic!("{key:?} not in the CSV"));
            for name in ["magnitude", "phase_deg", "thd"] {
                let want: f64 = row[col(name)].parse().unwrap();
                assert_eq!(
                    p[name].as_f64().unwrap().to_bits(),
                    want.to_bits(),
                    "{key:?} {name}"
                );
            }
            assert_eq!(s("stable"), row[col("stable")], "{key:?}");
            if p["magnitude"].as_f64() == Some(0.0) {
                zeros += 1;
                assert_eq!(p["magnitude_db"], "-Infinity", "{key:?}");
            }
            pairs += 1;
        }
    }
    assert!(rows.is_empty(), "{} CSV rows not recorded", rows.len());
    assert_eq!(
        pairs,
        3 * 3 * 3 * 6 * 50,
        "methods × levels × inputs × outputs × points"
    );
    assert!(
        zeros > 1000,
        "the launch hexapod's structural zeros: {zeros}"
    );
}

/// run.mcap stays compact (issue 20): protobuf, `float` where no steady value can build up
/// (docs/recording.md). The short run's 800 frames (each with /tf, /struts, /payload/motion,
/// /payload/twist, /disturbance and /base/wrench, a scene every 14th) measured 638 383 bytes,
/// 625 199 since the Bode image is deflated by the png crate (zlib's default level); with
/// doubles everywhere 727 704 (+14 %). The hand-written JSON writer's default run was 1.62×
/// the SDK's (6.77 MB against 4.18 MB). The bound has a 10 % margin, so that doubles
/// everywhere or JSON fail it.
#[test]
fn the_recording_stays_compact() {
    let dir = tempfile::tempdir().unwrap();
    let sc = short_scenario(dir.path(), "");
    run(dir.path(), &sc);
    let bytes = std::fs::metadata(dir.path().join("run.mcap"))
        .unwrap()
        .len();
    assert!(bytes < 702_000, "run.mcap is {bytes} bytes");
}

#[test]
fn independent_python_readers_accept_both_files() {
    let dir = tempfile::tempdir().unwrap();
    let sc = short_scenario(dir.path(), "");
    run(dir.path(), &sc);
    let python = python_with_readers(Path::new(env!("CARGO_TARGET_TMPDIR")));
    let mcap_check = r#"
import json, sys
from mcap.reader import make_reader, NonSeekingReader
from mcap_protobuf.decoder import DecoderFactory
path = sys.argv[1]
with open(path, "rb") as f:
    counts = {}
    reader = NonSeekingReader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
    for schema, channel, message, doc in reader.iter_decoded_messages(log_time_order=False):
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        assert schema.encoding == "protobuf" and channel.message_encoding == "protobuf"
        assert type(doc).DESCRIPTOR.full_name == schema.name, (schema.name, channel.topic)
        if channel.topic == "/tf":
            assert schema.name == "foxglove.FrameTransform"
            assert doc.timestamp.seconds * 10**9 + doc.timestamp.nanos == message.log_time
            assert doc.parent_frame_id == "world" and doc.child_frame_id in ("base", "payload", "payload_magnified")
            q = doc.rotation
            assert abs(q.x**2 + q.y**2 + q.z**2 + q.w**2 - 1) < 1e-12
        if channel.topic == "/scene":
            assert schema.name == "foxglove.SceneUpdate"
            assert [e.id for e in doc.entities][:2] == ["payload", "struts"]
        if channel.topic == "/struts":
            assert schema.name == "mvis.StrutStates" and len(doc.tension_n) == 6
            assert doc.timestamp.seconds * 10**9 + doc.timestamp.nanos == message.log_time
        if channel.topic == "/transmissibility":
            assert schema.name == "mvis.TransmissibilityPoint"
            assert doc.method == "linear" and len(doc.pairs) == 36, doc
with open(path, "rb") as f:
    r = make_reader(f, validate_crcs=True)
    s = r.get_summary()
    md = {m.name: m.metadata for m in r.iter_metadata()}
assert md["run_status"]["complete"] == "true", md["run_status"]
assert "scenario" in md and "text" in md["scenario"]
print(json.dumps(counts, sort_keys=True))
"#;
    let (ok, out, err) = run_python(
        &python,
        mcap_check,
        &[dir.path().join("run.mcap").to_str().unwrap()],
    );
    assert!(ok, "python mcap reader: {err}");
    let counts: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(counts["/struts"], 800);
    let rrd_check = r#"
import sys, rerun as rr
reader = rr.experimental.RrdReader(sys.argv[1])
store = reader.store()
schema = store.schema()
paths = set(str(p) for p in schema.entity_paths())
for want in ["/world/struts", "/world/payload", "/plots/struts/tension_n", "/plots/base_wrench/force_n"]:
    assert want in paths, (want, sorted(paths))
rows = 0
timelines = set()
for chunk in reader.stream().filter(content="/plots/struts/tension_n").to_chunks():
    names = set(chunk.timeline_names)
    timelines |= names
    if "sim_time" in names:  # the static SeriesLines style row has no timeline
        rows += chunk.num_rows
assert "sim_time" in timelines and "log_time" not in timelines, timelines
print(rows)
"#;
    let (ok, out, err) = run_python(
        &python,
        rrd_check,
        &[dir.path().join("run.rrd").to_str().unwrap()],
    );
    assert!(ok, "rerun RrdReader: {err}");
    assert_eq!(out.trim(), "800", "one row per recorded frame");
    let rerun = python.parent().unwrap().join("rerun");
    let o = std::process::Command::new(&rerun)
        .args(["rrd", "verify"])
        .arg(dir.path().join("run.rrd"))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "rerun rrd verify: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn two_identical_runs_give_identical_recordings() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let sc = short_scenario(a.path(), "");
    run(a.path(), &sc);
    run(b.path(), &sc);
    // MCAP: byte-identical.
    assert_eq!(
        std::fs::read(a.path().join("run.mcap")).unwrap(),
        std::fs::read(b.path().join("run.mcap")).unwrap()
    );
    // Rerun stamps internal row ids with the wall clock: identical decoded content.
    let python = python_with_readers(Path::new(env!("CARGO_TARGET_TMPDIR")));
    let rerun = python.parent().unwrap().join("rerun");
    let o = std::process::Command::new(&rerun)
        .args(["rrd", "compare"])
        .arg(a.path().join("run.rrd"))
        .arg(b.path().join("run.rrd"))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "rerun rrd compare: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Runs `mvis ARGS`, sends it SIGINT (Ctrl-C) after `ms` milliseconds, and returns its
/// output and stderr.
fn interrupted_after(ms: u64, args: &[&str]) -> (std::process::Output, String) {
    signalled_after("-INT", ms, args)
}

/// Runs `mvis ARGS`, sends it `signal` (a `kill` flag) after `ms` milliseconds, and returns
/// its output and stderr.
fn signalled_after(signal: &str, ms: u64, args: &[&str]) -> (std::process::Output, String) {
    let child = std::process::Command::new(EXE)
        .args(args)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(ms));
    let _ = std::process::Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status();
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    (o, err)
}

/// The `run_status` metadata record of a finalised MCAP file (it must have a summary).
fn run_status(bytes: &[u8]) -> std::collections::BTreeMap<String, String> {
    let summary = mcap::Summary::read(bytes)
        .unwrap()
        .expect("finalised with a summary");
    let index = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == "run_status")
        .unwrap();
    mcap::read::metadata(bytes, index).unwrap().metadata
}

#[test]
fn an_interrupted_run_leaves_finalised_files_marked_incomplete() {
    interrupted_run_is_finalised("-INT", 130);
}

/// Pins a bug: SIGTERM (what Slurm sends at a time limit, before SIGKILL) left an
/// unreadable `run.mcap.partial` and no summary. It is treated like SIGINT, with exit 143.
#[test]
fn sigterm_finalises_the_recordings_like_sigint_and_exits_143() {
    interrupted_run_is_finalised("-TERM", 143);
}

fn interrupted_run_is_finalised(signal: &str, code: i32) {
    let dir = tempfile::tempdir().unwrap();
    let sc = short_scenario(dir.path(), "")
        .to_string_lossy()
        .into_owned();
    // A long run, interrupted with SIGINT (Ctrl-C) after it has started recording.
    let text = std::fs::read_to_string(&sc)
        .unwrap()
        .replace("duration_s = 0.5", "duration_s = 60.0")
        .replace("settle_s = 0.1", "settle_s = 0.0");
    std::fs::write(&sc, text).unwrap();
    let (o, err) = signalled_after(
        signal,
        2500,
        &["run", &sc, "--out", dir.path().to_str().unwrap(), "--quiet"],
    );
    assert_eq!(o.status.code(), Some(code), "{err}");
    let leftovers: Vec<String> = mvis_test_support::list_dir(dir.path())
        .into_iter()
        .filter(|n| n.contains("partial") || n.contains("lock"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    assert!(
        err.contains("marked incomplete") && err.contains("interrupted"),
        "{err}"
    );
    assert!(
        !dir.path().join("summary.json").exists(),
        "no summary for an interrupted run"
    );
    let bytes = std::fs::read(dir.path().join("run.mcap")).unwrap();
    let status = run_status(&bytes);
    assert_eq!(status["complete"], "false");
    assert!(status["reason"].contains("interrupted"));
    assert!(mcap::MessageStream::new(&bytes).unwrap().count() > 100);
    let python = python_with_readers(Path::new(env!("CARGO_TARGET_TMPDIR")));
    let rerun = python.parent().unwrap().join("rerun");
    let o = std::process::Command::new(&rerun)
        .args(["rrd", "verify"])
        .arg(dir.path().join("run.rrd"))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "interrupted run.rrd verifies: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Pins a bug: Ctrl-C during the transmissibility sweep of `mvis run` was ignored (the flag
/// was only read in the CMG loop), so the run finished with exit 0 and complete files.
#[test]
fn an_interrupt_during_the_transmissibility_sweep_stops_it_and_finalises_the_files() {
    let dir = tempfile::tempdir().unwrap();
    let sc = short_scenario(dir.path(), "");
    // A 0.2 s CMG run, then a long stepped-sine sweep (400 runs).
    let text = std::fs::read_to_string(&sc)
        .unwrap()
        .replace("duration_s = 0.5", "duration_s = 0.2")
        .replace("points = 6", "points = 200")
        .replace(
            "methods = [\"linear\"]",
            "methods = [\"linear\", \"time_domain\"]",
        );
    std::fs::write(&sc, text).unwrap();
    let (o, err) = interrupted_after(
        3000,
        &[
            "run",
            sc.to_str().unwrap(),
            "--out",
            dir.path().to_str().unwrap(),
            "--quiet",
            "--no-rerun",
        ],
    );
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("transmissibility sweep"), "{err}");
    assert!(!dir.path().join("transmissibility.csv").exists());
    assert!(!dir.path().join("summary.json").exists());
    let status = run_status(&std::fs::read(dir.path().join("run.mcap")).unwrap());
    assert_eq!(status["complete"], "false");
    assert!(status["reason"].contains("interrupted"));
}

/// Waits until `path` exists; fails if process `pid` ends first or after 120 s.
fn wait_for(path: &Path, pid: u32) {
    let start = std::time::Instant::now();
    while !path.exists() {
        assert!(
            Path::new(&format!("/proc/{pid}")).exists(),
            "mvis ended before {} appeared",
            path.display()
        );
        assert!(
            start.elapsed() < std::time::Duration::from_secs(120),
            "no {} after 120 s",
            path.display()
        );
        std::thread::sleep(std::time::Duration::from_micros(200));
    }
}

fn kill(signal: &str, pid: u32) {
    let s = std::process::Command::new("kill")
        .args([signal, &pid.to_string()])
        .status()
        .unwrap();
    assert!(s.success(), "kill {signal} {pid}");
}

/// Pins a dropped signal: Ctrl-C while the outputs were being written (after the last sweep
/// point) let them finish and exited 0, so a shell loop under Ctrl-C went on to its next run.
/// The outputs still finish, complete, and the exit is 130 with a note that says so. The
/// run is caught in its output phase (transmissibility.csv written, summary.json not yet)
/// with SIGSTOP, signalled, and continued.
#[test]
fn a_signal_while_the_outputs_are_written_lets_them_finish_and_exits_130() {
    let dir = tempfile::tempdir().unwrap();
    let sc = short_scenario(dir.path(), "");
    // A linear sweep of 4000 points: its figures take a while to draw.
    let text = std::fs::read_to_string(&sc)
        .unwrap()
        .replace("points = 6", "points = 4000");
    std::fs::write(&sc, text).unwrap();
    let out = dir.path().join("out");
    for attempt in 0.. {
        assert!(attempt < 5, "the output phase was never caught");
        let _ = std::fs::remove_dir_all(&out);
        let child = std::process::Command::new(EXE)
            .args(["transmissibility", sc.to_str().unwrap(), "--out"])
            .arg(&out)
            .args(["--quiet", "--no-rerun"])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        wait_for(&out.join("transmissibility.csv"), child.id());
        kill("-STOP", child.id());
        let caught = !out.join("summary.json").exists();
        if caught {
            kill("-INT", child.id());
        }
        kill("-CONT", child.id());
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        if !caught {
            assert!(o.status.success(), "{err}");
            continue;
        }
        assert_eq!(o.status.code(), Some(130), "{err}");
        assert!(
            err.contains("the outputs had been written and are complete; stopped by SIGINT"),
            "{err}"
        );
        assert!(out.join("summary.json").exists());
        let status = run_status(&std::fs::read(out.join("run.mcap")).unwrap());
        assert_eq!(status["complete"], "true");
        break;
    }
}

/// A second signal stops at once (a way out when finishing hangs), with the second
/// signal's code (130 or 143); the next run into the folder removes what that left (the lock and the
/// recording's `.partial`). Both signals are queued while the run is stopped (SIGSTOP), so
/// that the second arrives before the first can be acted on.
#[test]
fn a_second_signal_stops_at_once_and_the_next_run_cleans_up() {
    let dir = tempfile::tempdir().unwrap();
    let sc = short_scenario(dir.path(), "");
    let text = std::fs::read_to_string(&sc)
        .unwrap()
        .replace("duration_s = 0.5", "duration_s = 30.0");
    std::fs::write(&sc, text).unwrap();
    let out = dir.path().join("out");
    let args = |out: &Path| {
        vec![
            "run".to_string(),
            sc.to_str().unwrap().to_string(),
            "--out".to_string(),
            out.to_str().unwrap().to_string(),
            "--quiet".to_string(),
            "--no-rerun".to_string(),
        ]
    };
    let child = std::process::Command::new(EXE)
        .args(args(&out))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    wait_for(&out.join("run.mcap.partial"), child.id());
    std::thread::sleep(std::time::Duration::from_millis(300));
    kill("-STOP", child.id());
    kill("-INT", child.id());
    kill("-TERM", child.id());
    kill("-CONT", child.id());
    let o = child.wait_with_output().unwrap();
    // The second signal's code: the two may be handled on different threads, in either
    // order.
    assert!(
        matches!(o.status.code(), Some(130 | 143)),
        "{:?} {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        out.join(".mvis.lock").exists(),
        "stopped at once: no clean-up"
    );
    assert!(out.join("run.mcap.partial").exists());
    assert!(!out.join("run.mcap").exists());
    // The next run takes over the lock and removes the partial recording.
    let short = short_scenario(dir.path(), "");
    let o = mvis_test_support::run_mvis(
        EXE,
        &[
            "run",
            short.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--no-rerun",
            "--no-mcap",
        ],
    );
    assert!(o.status.success(), "{}", mvis_test_support::stderr(&o));
    let left: Vec<String> = mvis_test_support::list_dir(&out)
        .into_iter()
        .filter(|n| n.contains("partial") || n.contains("lock") || n.starts_with("run."))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}
