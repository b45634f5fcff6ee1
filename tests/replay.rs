//! Offline replay shows the truth (issue 19): no aliased lines, every MCAP topic decodes
//! with Foxglove's own reader and schema rules, each run is its own Rerun recording, the
//! transmissibility views open populated, `[recording] channels` is honoured, and the shown
//! payload pose stays within its rotation bound and above the base.

#![allow(clippy::unwrap_used, missing_docs)]

use std::path::{Path, PathBuf};

use mvis_test_support::{
    python_with_readers, repo_path, require, require_program, run_mvis, run_python, run_quiet,
    stderr, with_file_lock,
};

#[path = "support/mcap_read.rs"]
mod mcap_read;

const EXE: &str = env!("CARGO_BIN_EXE_mvis");

/// The default design, shortened; `extra` replaces the `[recording]` channels line.
fn scenario(dir: &Path, duration_s: f64, recording: &str) -> PathBuf {
    let text = std::fs::read_to_string(repo_path("scenarios/default.toml")).unwrap();
    let channels = text
        .lines()
        .find(|l| l.starts_with("channels = "))
        .unwrap()
        .to_string();
    let text = text
        .replace(
            "\"../models/",
            &format!("\"{}/", repo_path("models").display()),
        )
        .replace("duration_s = 4.0", &format!("duration_s = {duration_s}"))
        .replace("settle_s = 1.0", "settle_s = 0.2")
        .replace("points = 50", "points = 8")
        .replace(
            "methods = [\"linear\", \"time_domain\"]",
            "methods = [\"linear\"]",
        )
        .replace(
            &channels,
            if recording.is_empty() {
                &channels
            } else {
                recording
            },
        );
    let p = dir.join("replay.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn run(dir: &Path, scenario: &Path) -> String {
    run_quiet(EXE, scenario, dir)
}

/// Messages of one topic: (log time [s], the protobuf message as JSON).
fn messages(mcap_path: &Path, topic: &str) -> Vec<(f64, serde_json::Value)> {
    mcap_read::messages(&std::fs::read(mcap_path).unwrap(), topic)
}

/// The metadata record `name` of a finalised MCAP file.
fn mcap_metadata(mcap_path: &Path, name: &str) -> std::collections::BTreeMap<String, String> {
    let bytes = std::fs::read(mcap_path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let idx = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == name)
        .unwrap_or_else(|| panic!("no {name} metadata"));
    mcap::read::metadata(&bytes, idx).unwrap().metadata
}

/// |Σ x_k w_k e^{−iωt_k}| / Σ w_k with a Hann window: a line's amplitude at `f_hz`.
fn line_amplitude(t: &[f64], x: &[f64], f_hz: f64) -> f64 {
    let n = t.len();
    let (mut re, mut im, mut ws) = (0.0, 0.0, 0.0);
    for k in 0..n {
        let w = 0.5 - 0.5 * (std::f64::consts::TAU * k as f64 / (n - 1) as f64).cos();
        let a = std::f64::consts::TAU * f_hz * t[k];
        re += w * x[k] * a.cos();
        im -= w * x[k] * a.sin();
        ws += w;
    }
    2.0 * (re * re + im * im).sqrt() / ws
}

/// Pins the aliasing bug: recorded every 25th step at 1 kHz with no filter, the default's
/// 610 Hz torque line showed at 390 Hz. The record rate is now ≥ 2.5× the top line; an FFT
/// of the recorded `/disturbance` shows the line at 610 Hz and nothing at 390 Hz.
#[test]
fn recorded_lines_appear_at_their_true_frequency_not_aliased() {
    let dir = tempfile::tempdir().unwrap();
    // Ask for the old 1 kHz: it is raised, with a warning naming the field.
    let sc = scenario(
        dir.path(),
        1.2,
        "rate_hz = 1000.0\nchannels = [\"disturbance\"]",
    );
    let err = run(dir.path(), &sc);
    let o = run_mvis(
        EXE,
        &[
            "run",
            sc.to_str().unwrap(),
            "--out",
            dir.path().to_str().unwrap(),
        ],
    );
    let err_loud = stderr(&o);
    assert!(
        err_loud.contains("recording.rate_hz = 1000 Hz is below 2.5 × the top line (610.0 Hz)"),
        "{err_loud}"
    );
    assert!(!err.contains("panic"), "{err}");
    let m = messages(&dir.path().join("run.mcap"), "/disturbance");
    let t: Vec<f64> = m.iter().map(|(t, _)| *t).filter(|t| *t >= 0.2).collect();
    let rate = (t.len() - 1) as f64 / (t[t.len() - 1] - t[0]);
    assert!(rate >= 2.5 * 610.0, "record rate {rate} Hz");
    let comp = |axis: &str| -> Vec<f64> {
        m.iter()
            .filter(|(t, _)| *t >= 0.2)
            .map(|(_, v)| v["torque_n_m"][axis].as_f64().unwrap())
            .collect()
    };
    let amp = |f: f64| -> f64 {
        ["x", "y", "z"]
            .iter()
            .map(|a| line_amplitude(&t, &comp(a), f).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let (true_line, alias) = (amp(610.0), amp(390.0));
    // The 610 Hz radial torque line is a rotating vector of 1e-3 N·m (scenarios/default.toml):
    // 1e-3 N·m on each of the two in-plane axes, √2·1e-3 over x, y, z.
    assert!(
        (true_line - 2f64.sqrt() * 1e-3).abs() < 0.1e-3,
        "610 Hz line amplitude {true_line:.3e} N·m"
    );
    assert!(
        alias < 1e-3 * true_line,
        "a line at 390 Hz ({alias:.3e}) where none exists"
    );
}

/// Runs `tools/foxglove-check` (Foxglove's own `@mcap/core` reader and `@foxglove/schemas`,
/// installed from the pinned lockfile) on a file; returns its JSON report.
fn foxglove_check(mcap: &Path) -> serde_json::Value {
    let tool = repo_path("tools/foxglove-check");
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    require_program("node", &["nodejs"], tmp);
    require_program("npm", &["npm"], tmp);
    // One install at a time (npm ci replaces node_modules).
    with_file_lock(&tmp.join("foxglove-check.lock"), 600.0, || {
        if !tool.join("node_modules/@mcap/core").exists() {
            let o = std::process::Command::new("npm")
                .args(["ci", "--no-audit", "--no-fund", "--prefix"])
                .arg(&tool)
                .output()
                .expect("npm runs (Node.js is required: see README)");
            assert!(
                o.status.success(),
                "npm ci tools/foxglove-check: {}",
                String::from_utf8_lossy(&o.stderr)
            );
        }
    });
    let o = std::process::Command::new("node")
        .arg(tool.join("check.mjs"))
        .arg("--strict")
        .arg(mcap)
        .output()
        .expect("node runs");
    let out = String::from_utf8_lossy(&o.stdout);
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap_or_else(|e| {
        panic!(
            "foxglove-check output ({e}): {out}\n{}",
            String::from_utf8_lossy(&o.stderr)
        )
    });
    assert_eq!(o.status.success(), v["ok"] == true, "{v}");
    v
}

/// Pins the `/transmissibility` schema bug (`items: {"type": "object"}` without properties
/// made Foxglove's schema parser throw): every topic decodes with Foxglove's reader and
/// every message validates against the official foxglove.* schemas.
#[test]
fn every_mcap_topic_decodes_in_foxglove() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenario(dir.path(), 0.4, "");
    run(dir.path(), &sc);
    let v = foxglove_check(&dir.path().join("run.mcap"));
    assert_eq!(v["ok"], true, "{v}");
    let channels = v["channels"].as_array().unwrap();
    for want in mvis_record::mcap_sink::TOPICS {
        let c = channels
            .iter()
            .find(|c| c["topic"] == want)
            .unwrap_or_else(|| panic!("{want} not recorded: {v}"));
        assert!(c["messages"].as_u64().unwrap() > 0, "{c}");
        assert_eq!(c["decoded"], c["messages"], "{c}");
        assert!(c["error"].is_null(), "{c}");
        // Protobuf throughout, under Foxglove's own schema names where Foxglove has one.
        assert_eq!(c["schema_encoding"], "protobuf", "{c}");
        assert_eq!(c["message_encoding"], "protobuf", "{c}");
        let schema = c["schema"].as_str().unwrap();
        match want {
            "/tf" => assert_eq!(schema, "foxglove.FrameTransform"),
            "/scene" | "/scene/static" => assert_eq!(schema, "foxglove.SceneUpdate"),
            "/transmissibility/bode" => assert_eq!(schema, "foxglove.CompressedImage"),
            _ => assert!(schema.starts_with("mvis."), "{c}"),
        }
    }
    // The checker itself fails on a schema Foxglove rejects (its self-test covers the rule
    // set); here the old /transmissibility schema, written by hand, is rejected.
    let bad = dir.path().join("bad.mcap");
    {
        let f = std::io::BufWriter::new(std::fs::File::create(&bad).unwrap());
        let mut w = mcap::Writer::new(f).unwrap();
        let schema = br#"{"type":"object","properties":{"pairs":{"type":"array","items":{"type":"object"}}}}"#;
        let sid = w
            .add_schema("mvis.TransmissibilityPoint", "jsonschema", schema)
            .unwrap();
        let cid = w
            .add_channel(sid, "/transmissibility", "json", &Default::default())
            .unwrap();
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: cid,
                sequence: 1,
                log_time: 1,
                publish_time: 1,
            },
            br#"{"pairs":[{"input":"fx"}]}"#,
        )
        .unwrap();
        w.finish().unwrap();
    }
    let v = foxglove_check(&bad);
    assert_eq!(v["ok"], false, "{v}");
}

const RRD_INSPECT: &str = r#"
import json, sys, rerun as rr
r = rr.experimental.RrdReader(sys.argv[1])
out = {"recordings": [s.recording_id for s in r.recordings()]}
store = r.store()
paths = sorted(str(p) for p in store.schema().entity_paths())
out["paths"] = paths
static_rows = {}
for chunk in store.stream().to_chunks():
    if chunk.is_static:
        p = str(chunk.entity_path)
        static_rows[p] = static_rows.get(p, 0) + chunk.num_rows
bp = r.store(store=r.blueprints()[0])
views = {}
for chunk in bp.stream().filter(content="/view/**").to_chunks():
    p = str(chunk.entity_path)
    d = chunk.to_record_batch().to_pydict()
    parts = p.strip("/").split("/")
    v = views.setdefault(parts[1], {})
    if len(parts) == 2:
        v["class"] = d["ViewBlueprint:class_identifier"][-1][0]
        v["name"] = d["ViewBlueprint:display_name"][-1][0]
    elif parts[2] == "ViewContents":
        v["contents"] = d["ViewContents:query"][-1]
timeline = None
for chunk in bp.stream().filter(content="/time_panel").to_chunks():
    d = chunk.to_record_batch().to_pydict()
    for k, val in d.items():
        if k.endswith(":timeline") and val[-1]:
            timeline = val[-1][0]
out["views"] = list(views.values())
out["time_panel_timeline"] = timeline
out["static_rows"] = static_rows
print(json.dumps(out))
"#;

fn inspect_rrd(python: &Path, rrd: &Path) -> serde_json::Value {
    let (ok, out, err) = run_python(python, RRD_INSPECT, &[rrd.to_str().unwrap()]);
    assert!(ok, "rerun RrdReader: {err}");
    serde_json::from_str(out.trim()).unwrap()
}

/// The entity paths of a recording, read with Rerun's own Python reader.
fn rrd_paths(python: &Path, rrd: &Path) -> Vec<String> {
    inspect_rrd(python, rrd)["paths"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap().to_string())
        .collect()
}

/// Pins three bugs: every run had the recording id `mvis-run` (two runs opened together
/// merged), the transmissibility tab sat on `sim_time` with data on another timeline (it
/// opened empty), and the blueprint's tabs were all "Vertical container".
#[test]
fn runs_are_separate_recordings_and_transmissibility_views_open_populated() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let sa = scenario(a.path(), 0.3, "");
    run(a.path(), &sa);
    let text = std::fs::read_to_string(&sa)
        .unwrap()
        .replace("seed = 1", "seed = 2");
    let sb = b.path().join("replay.toml");
    std::fs::write(&sb, text).unwrap();
    run(b.path(), &sb);
    let python = python_with_readers(Path::new(env!("CARGO_TARGET_TMPDIR")));
    let ia = inspect_rrd(&python, &a.path().join("run.rrd"));
    let ib = inspect_rrd(&python, &b.path().join("run.rrd"));
    let id = |v: &serde_json::Value| v["recordings"][0].as_str().unwrap().to_string();
    assert_ne!(id(&ia), id(&ib), "two runs, two recordings");
    assert_ne!(id(&ia), "mvis-run");
    // The views open on sim_time; the |T| and phase views of each method hold the diagonal
    // pairs as static data, which every timeline shows.
    assert_eq!(
        ia["time_panel_timeline"], "sim_time",
        "{}",
        ia["time_panel_timeline"]
    );
    let views = ia["views"].as_array().unwrap();
    let statics = ia["static_rows"].as_object().unwrap();
    let mut tviews = 0;
    for v in views {
        let name = v["name"].as_str().unwrap();
        if !name.contains("|T|") && !name.contains("phase") {
            continue;
        }
        tviews += 1;
        assert_eq!(v["class"], "2D", "{v}");
        let contents: Vec<&str> = v["contents"]
            .as_array()
            .unwrap()
            .iter()
            .map(|q| {
                q.as_str()
                    .unwrap()
                    .trim_start_matches("+ ")
                    .trim_end_matches("/**")
            })
            .collect();
        let curves: Vec<&String> = statics
            .keys()
            .filter(|p| contents.contains(&p.as_str()) && p.contains("_to_"))
            .collect();
        assert_eq!(
            curves.len(),
            6,
            "{name}: the six diagonal pairs, {curves:?}"
        );
        assert!(curves.iter().all(|p| {
            let parts: Vec<&str> = p.rsplit('/').next().unwrap().split("_to_").collect();
            parts[0] == parts[1]
        }));
    }
    assert_eq!(tviews, 2, "|T| and phase of the linear method: {views:?}");
    // Named tabs and titled views, no "Vertical container".
    let names: Vec<&str> = views.iter().map(|v| v["name"].as_str().unwrap()).collect();
    assert!(
        names
            .iter()
            .any(|n| n.starts_with("payload ×") && n.contains("vs base")),
        "{names:?}"
    );
    assert!(names.contains(&"strut tension [N]"), "{names:?}");
    assert!(names.contains(&"payload rotation [µrad]"), "{names:?}");
}

/// The topics of an MCAP file's channels.
fn mcap_topics(path: &Path) -> Vec<String> {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    summary.channels.values().map(|c| c.topic.clone()).collect()
}

/// `[recording] channels` is honoured by both sinks: only the strut states are recorded.
#[test]
fn recording_channels_are_honoured_in_both_files() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenario(dir.path(), 0.3, "channels = [\"struts\"]");
    run(dir.path(), &sc);
    assert_eq!(mcap_topics(&dir.path().join("run.mcap")), ["/struts"]);
    let python = python_with_readers(Path::new(env!("CARGO_TARGET_TMPDIR")));
    let paths = rrd_paths(&python, &dir.path().join("run.rrd"));
    assert!(
        paths.iter().any(|p| p.starts_with("/plots/struts/")),
        "{paths:?}"
    );
    assert!(
        !paths.iter().any(|p| p.starts_with("/world")
            || p.starts_with("/plots/payload")
            || p.starts_with("/transmissibility")),
        "{paths:?}"
    );
    // Poses only (pins the bug: the Rerun sink recorded every strut and wrench plot whatever
    // `channels` said): no plot entity at all; the poses are the MCAP's `/tf`.
    let poses = tempfile::tempdir().unwrap();
    let sc = scenario(poses.path(), 0.3, "channels = [\"poses\"]");
    run(poses.path(), &sc);
    assert_eq!(mcap_topics(&poses.path().join("run.mcap")), ["/tf"]);
    let paths = rrd_paths(&python, &poses.path().join("run.rrd"));
    let plots: Vec<&String> = paths
        .iter()
        .filter(|p| p.starts_with("/plots") || p.starts_with("/transmissibility"))
        .collect();
    assert!(plots.is_empty(), "{plots:?}");
    // Twist only: the payload's motion relative to the base and its twist, nothing else.
    let twist = tempfile::tempdir().unwrap();
    let sc = scenario(twist.path(), 0.3, "channels = [\"twist\"]");
    run(twist.path(), &sc);
    let paths = rrd_paths(&python, &twist.path().join("run.rrd"));
    let plots: Vec<&String> = paths.iter().filter(|p| p.starts_with("/plots")).collect();
    assert!(
        plots
            .iter()
            .any(|p| p.starts_with("/plots/payload/displacement_um")),
        "{plots:?}"
    );
    assert!(
        plots.iter().all(|p| p.starts_with("/plots/payload/")),
        "{plots:?}"
    );
}

/// Pins the flip: the ×1000 magnification about the base origin drew the payload upside
/// down inside the base plate. From the recorded scene: the shown rotation stays within the
/// bound (0.1 rad by design, capped at 0.25), and the payload box stays above the base.
#[test]
fn the_shown_payload_stays_upright_above_the_base() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenario(dir.path(), 1.0, "");
    run(dir.path(), &sc);
    let mcap_path = dir.path().join("run.mcap");
    let status = mcap_metadata(&mcap_path, "run_status");
    let max_rot: f64 = status["max_shown_rotation_rad"].parse().unwrap();
    assert!(max_rot > 1e-3, "the motion is visible: {max_rot}");
    assert!(max_rot <= 0.25, "{max_rot}");
    assert_eq!(status["capped_scene_frames"], "0", "the prediction held");
    // The payload box (its centre and its up axis) against the base box's top, every scene
    // frame: the COM stays within a tenth of its rest height of where it is at rest, and the
    // box stays upright within the rotation bound.
    let pose_of = |c: &serde_json::Value| {
        let p = &c["pose"]["position"];
        let o = &c["pose"]["orientation"];
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            o["w"].as_f64().unwrap(),
            o["x"].as_f64().unwrap(),
            o["y"].as_f64().unwrap(),
            o["z"].as_f64().unwrap(),
        ));
        (
            p["z"].as_f64().unwrap(),
            c["size"]["z"].as_f64().unwrap(),
            q,
        )
    };
    let statics = messages(&mcap_path, "/scene/static");
    let base_top = statics[0].1["entities"][0]["cubes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let (z, h, _) = pose_of(c);
            z + 0.5 * h
        })
        .fold(f64::NEG_INFINITY, f64::max);
    let scenes = messages(&mcap_path, "/scene");
    assert!(scenes.len() > 100);
    let payload_box = |s: &serde_json::Value| {
        let e = s["entities"]
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e["id"] == "payload")
            .unwrap()
            .clone();
        pose_of(&e["cubes"][0])
    };
    let rest_height = payload_box(&scenes[0].1).0 - base_top;
    assert!(rest_height > 0.0);
    for (t, s) in &scenes {
        let (z, _, q) = payload_box(s);
        assert!(
            z - base_top >= 0.9 * rest_height,
            "t = {t} s: payload centre {z} m, {rest_height} m above the base top at rest"
        );
        let up = q * nalgebra::Vector3::z();
        assert!(up.z >= 0.25f64.cos() - 1e-6, "t = {t} s: tilted {up}");
    }
    // The shown pose on /tf agrees: its rotation from the base is within the bound.
    for (_, tf) in messages(&mcap_path, "/tf") {
        if tf["child_frame_id"] == "payload_magnified" {
            let w = tf["rotation"]["w"].as_f64().unwrap().abs().min(1.0);
            assert!(2.0 * w.acos() <= 0.25 + 1e-6, "{tf}");
        }
    }
}

/// Measures a viewer screenshot: the fraction of near-black pixels where the 3D view sits
/// (a viewer without the recording's blueprint, or still loading, shows the empty dark
/// viewport there), and the fraction of payload-orange pixels in that region.
const SHOT_INSPECT: &str = r#"
import json, sys
import numpy as np
from PIL import Image
out = {}
for path in sys.argv[1:]:
    a = np.asarray(Image.open(path).convert("RGB")).astype(float)
    h, w, _ = a.shape
    view = a[int(0.10 * h):int(0.70 * h), int(0.16 * w):int(0.42 * w)]
    dark = float((view.max(axis=2) < 40).mean())
    r, g, b = view[..., 0], view[..., 1], view[..., 2]
    orange = float(((r > 170) & (g > 100) & (g < 200) & (b < 90)).mean())
    out[path] = {"dark_fraction": dark, "payload_fraction": orange, "bytes": len(open(path, "rb").read())}
print(json.dumps(out))
"#;

/// Renders one run.rrd in the real Rerun viewer, headless (Xvfb and Mesa's Vulkan llvmpipe,
/// DESIGN.md §7), at three times: at the start (40 ms), after the settle time (0.35 s) and at
/// the end (0.6 s). A blueprint cannot set the time cursor (Rerun's docs), and the viewer
/// plays a file from its start and stops at its end, so the recording is cut at each time with
/// Rerun's own `rerun rrd split` (the part before the time) and `rerun rrd optimize` (which
/// puts the blueprint first again); each cut is shown at its end once playback has reached it
/// (here the screenshot comes about 0.8 s of playback after opening, measured on the 1 s run,
/// so the 0.6 s end is reached; a slower machine only plays further). Each screenshot must show the recording's blueprint (the 3D view
/// drawn, not the empty dark viewport) with the payload in it. The shown pose itself is
/// checked from the recorded data, every scene frame, in
/// `the_shown_payload_stays_upright_above_the_base`.
#[test]
fn the_real_viewer_renders_the_recording_headless_at_three_times() {
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    require_program("Xvfb", &["xvfb"], tmp);
    require(
        "Mesa's Vulkan software driver (llvmpipe)",
        || {
            std::fs::read_dir("/usr/share/vulkan/icd.d").is_ok_and(|d| {
                d.flatten()
                    .any(|e| e.file_name().to_string_lossy().starts_with("lvp_icd"))
            })
        },
        &["mesa-vulkan-drivers"],
        tmp,
    );
    let python = python_with_readers(tmp);
    let rerun = python.parent().unwrap().join("rerun");
    let dir = tempfile::tempdir().unwrap();
    let sc = scenario(dir.path(), 0.6, "");
    run(dir.path(), &sc);
    let rrd = dir.path().join("run.rrd");
    // The cuts: [0, t) of the one recording, blueprint first.
    let mut files = Vec::new();
    for (name, t_ns) in [("start", 40_000_000u64), ("after_settle", 350_000_000)] {
        let split_dir = dir.path().join(format!("split_{name}"));
        std::fs::create_dir_all(&split_dir).unwrap();
        let o = std::process::Command::new(&rerun)
            .args(["rrd", "split", "--timeline", "sim_time", "--time"])
            .arg(t_ns.to_string())
            .arg("--output-dir")
            .arg(&split_dir)
            .arg(&rrd)
            .output()
            .expect("rerun rrd split runs");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let mut parts = mvis_test_support::list_dir(&split_dir);
        parts.retain(|p| p.starts_with("run_0ns__"));
        assert_eq!(parts.len(), 1, "{parts:?}");
        let cut = dir.path().join(format!("{name}.rrd"));
        let o = std::process::Command::new(&rerun)
            .args(["rrd", "optimize", "-o"])
            .arg(&cut)
            .arg(split_dir.join(&parts[0]))
            .output()
            .expect("rerun rrd optimize runs");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        files.push((name, cut));
    }
    files.push(("end", rrd.clone()));
    // Xvfb picks a free display and tells it on the fd we give it.
    let mut xvfb = std::process::Command::new("Xvfb")
        .args([
            "-displayfd",
            "1",
            "-screen",
            "0",
            "1600x1000x24",
            "-nolisten",
            "tcp",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("Xvfb starts");
    let display = {
        use std::io::BufRead;
        let mut line = String::new();
        std::io::BufReader::new(xvfb.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        format!(":{}", line.trim())
    };
    let mut shots = Vec::new();
    for (name, file) in &files {
        let shot = dir.path().join(format!("{name}.png"));
        let runtime = tempfile::tempdir().unwrap();
        // The viewer exits non-zero even after saving the screenshot, so the PNG is the
        // evidence, measured below.
        let _ = std::process::Command::new(&rerun)
            .args([
                "--bind",
                "127.0.0.1",
                "--port",
                "0",
                "--window-size",
                "1400x900",
                "--screenshot-to",
            ])
            .arg(&shot)
            .arg(file)
            .env("DISPLAY", &display)
            .env("XDG_RUNTIME_DIR", runtime.path())
            .output();
        shots.push((name, shot));
    }
    let _ = xvfb.kill();
    let _ = xvfb.wait();
    for (name, shot) in &shots {
        assert!(shot.exists(), "{name}: no screenshot");
    }
    let args: Vec<&str> = shots.iter().map(|(_, s)| s.to_str().unwrap()).collect();
    let (ok, out, err) = run_python(&python, SHOT_INSPECT, &args);
    assert!(ok, "{err}");
    let measured: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    for (name, shot) in &shots {
        let m = &measured[shot.to_str().unwrap()];
        let dark = m["dark_fraction"].as_f64().unwrap();
        let payload = m["payload_fraction"].as_f64().unwrap();
        // Measured: 0.00–0.06 dark and 0.8–1.9 % payload with the blueprint; 0.96–1.0 dark
        // and no payload for a viewer without it (or still loading it).
        assert!(dark < 0.3, "{name}: the 3D view is not drawn ({m})");
        assert!(payload > 0.005, "{name}: no payload in the 3D view ({m})");
    }
}

/// Pins the colour-scale bug: the scale was 0.2× the largest line while the quasi-static
/// tensions are ±2–6 N, so the struts showed saturated 99.75 % of the time. The scale now
/// comes from the strut Jacobian of the quasi-static deflection: after the settle time the
/// colours saturate (almost) never, and the scale is not so large that they stay grey.
#[test]
fn strut_colours_span_the_steady_tensions() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenario(dir.path(), 1.5, "");
    run(dir.path(), &sc);
    let mcap_path = dir.path().join("run.mcap");
    let md = mcap_metadata(&mcap_path, "mvis");
    let scale: f64 = md["tension_scale_n"].parse().unwrap();
    let (mut saturated, mut total, mut steady_max) = (0, 0, 0.0f64);
    for (t, v) in messages(&mcap_path, "/struts") {
        if t < 1.0 {
            continue;
        }
        for x in v["tension_n"].as_array().unwrap() {
            let x = x.as_f64().unwrap().abs();
            total += 1;
            steady_max = steady_max.max(x);
            if x >= scale {
                saturated += 1;
            }
        }
    }
    assert!(
        f64::from(saturated) < 0.01 * f64::from(total),
        "{saturated} of {total} saturated at {scale} N"
    );
    assert!(
        steady_max > scale / 3.0,
        "steady tensions up to {steady_max} N on a {scale} N scale stay grey"
    );
}

/// Pins a review finding: broadband noise was ignored when choosing the record rate, so a
/// 10–5000 Hz band recorded at 1.6 kHz aliased silently. The rate now follows the band's
/// upper edge like a line, and the recorded disturbance carries the band's content at its
/// true frequencies (no power folded below the old Nyquist).
#[test]
fn broadband_noise_sets_the_record_rate_like_a_line() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenario(dir.path(), 0.6, "");
    let text = std::fs::read_to_string(&sc).unwrap().replace(
        "[disturbance.rotor]",
        "[disturbance.broadband]\nforce_psd_n2_per_hz = 1e-8\nband_hz = [10.0, 5000.0]\nlines = 16\n\n[disturbance.rotor]",
    );
    std::fs::write(&sc, text).unwrap();
    run(dir.path(), &sc);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    let rate = summary["recording"]["rate_hz"].as_f64().unwrap();
    assert!(rate >= 2.5 * 5000.0 * (1.0 - 1e-9), "{rate} Hz");
    let rule = summary["recording"]["rate_rule"].as_str().unwrap();
    assert!(rule.contains("broadband"), "{rule}");
    let md = mcap_metadata(&dir.path().join("run.mcap"), "mvis");
    assert_eq!(md["record_rate_hz"].parse::<f64>().unwrap(), rate);
}

/// Pins two review findings: a `--seed` run carried `seed = 1` (the file's) as its only
/// provenance and the same recording name as the file's seed; and a second run into the
/// same folder left the first run's outputs beside its own.
#[test]
fn a_seeded_run_says_its_seed_and_replaces_the_previous_runs_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenario(dir.path(), 0.3, "");
    run(dir.path(), &sc);
    assert!(dir.path().join("transmissibility.csv").exists());
    // The same folder, a seed on the command line, no transmissibility, no Rerun file.
    let text = std::fs::read_to_string(&sc).unwrap();
    let cut = text.find("[transmissibility]").unwrap();
    let end = text[cut..].find("[recording]").unwrap() + cut;
    let sc2 = dir.path().join("seeded.toml");
    std::fs::write(&sc2, format!("{}{}", &text[..cut], &text[end..])).unwrap();
    let o = run_mvis(
        EXE,
        &[
            "run",
            sc2.to_str().unwrap(),
            "--out",
            dir.path().to_str().unwrap(),
            "--quiet",
            "--seed",
            "7",
            "--no-rerun",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let files = mvis_test_support::list_dir(dir.path());
    for stale in ["transmissibility.csv", "run.rrd", "bode_force.svg"] {
        assert!(
            !files.contains(&stale.to_string()),
            "{stale} left: {files:?}"
        );
    }
    let md = mcap_metadata(&dir.path().join("run.mcap"), "mvis");
    assert_eq!(md["seed"], "7");
    assert!(md["title"].ends_with("(--seed 7)"), "{}", md["title"]);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["scenario"], sc2.display().to_string());
}

/// A run with a speed ramp carries its waterfalls in run.rrd: one image entity per channel
/// under `/waterfall`, each shown by a 2D view of the blueprint's waterfall tab.
#[test]
fn a_speed_ramp_puts_its_waterfalls_in_the_recording_and_the_blueprint() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(scenario(dir.path(), 2.0, ""))
        .unwrap()
        .replace(
            "[disturbance.rotor]\n",
            "[disturbance.rotor]\nramp_from_rpm = 3000.0\nramp_to_rpm = 6000.0\nramp_start_s = 0.2\nramp_duration_s = 1.8\n",
        );
    let sc = dir.path().join("ramp.toml");
    std::fs::write(&sc, text).unwrap();
    run(dir.path(), &sc);
    let python = python_with_readers(Path::new(env!("CARGO_TARGET_TMPDIR")));
    let info = inspect_rrd(&python, &dir.path().join("run.rrd"));
    let paths: Vec<&str> = info["paths"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap())
        .collect();
    for c in ["base_force", "payload_acceleration"] {
        let entity = format!("/waterfall/{c}");
        assert!(paths.contains(&entity.as_str()), "{paths:?}");
        let views = info["views"].as_array().unwrap();
        assert!(
            views.iter().any(|v| v["class"] == "2D"
                && v["name"]
                    .as_str()
                    .unwrap()
                    .starts_with(&format!("waterfall of {c}"))),
            "{views:?}"
        );
    }
}

/// Harmonic balance's unstable periodic solutions are ringed in run.rrd's transmissibility
/// views (they were drawn on the curve like any other point), read back with Rerun's own
/// reader: a ring entity on the magnitude and phase plots of the curve that has one, none
/// on the others. The record is synthetic: the shipped passive struts give no unstable
/// solution.
#[test]
fn unstable_harmonic_balance_points_are_ringed_in_the_rerun_views() {
    use mvis_record::{Curve, Recorder, RunMeta, RunStatus, TransmissibilityRecord};
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("run.rrd");
    let mut rec = mvis_rerun::RerunRecorder::create(&rrd).unwrap();
    rec.begin(&RunMeta::default()).unwrap();
    let curve = |method: &str, output: &str, stable: Vec<Option<bool>>| Curve {
        method: method.into(),
        excitation_amplitude: 1.0,
        input: "fx".into(),
        output: output.into(),
        frequency_hz: vec![10.0, 20.0, 40.0],
        magnitude: vec![2.0, 3.0, 0.5],
        phase_deg: vec![-10.0, -90.0, -170.0],
        thd: vec![0.0; 3],
        stable,
        settled: Vec::new(),
    };
    rec.transmissibility(&TransmissibilityRecord {
        kind: "force".into(),
        excitation: "force".into(),
        curves: vec![
            curve("linear", "fx", vec![None; 3]),
            curve(
                "harmonic_balance",
                "fx",
                vec![Some(true), Some(false), Some(true)],
            ),
            curve("harmonic_balance", "fy", vec![Some(true); 3]),
        ],
        bode_png: None,
    })
    .unwrap();
    rec.finish(&RunStatus::Complete).unwrap();
    let python = python_with_readers(Path::new(env!("CARGO_TARGET_TMPDIR")));
    let rings: Vec<String> = rrd_paths(&python, &rrd)
        .into_iter()
        .filter(|p| p.ends_with("/unstable"))
        .collect();
    assert_eq!(
        rings,
        [
            "/transmissibility/harmonic_balance/magnitude_db/fx_to_fx/unstable",
            "/transmissibility/harmonic_balance/phase_deg/fx_to_fx/unstable",
        ]
    );
}

/// Pins review findings: `mvis transmissibility`'s recordings, which hold no time series,
/// stated a run's facts with default values (`record_rate_hz` 1000, `magnification` 1,
/// `settle_s` 1, `tension_scale_n` 1, `simulated_s` 0), and run.rrd opened on four tabs of
/// sixteen empty time-series plots, a sim_time event log and a "payload ×1 vs base" scene;
/// so did `mvis run` without a disturbance, and both commands into one folder gave one
/// recording id.
#[test]
fn a_transmissibility_recording_states_no_run_facts_and_opens_on_its_results() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenario(dir.path(), 0.3, "");
    let (t, r) = (dir.path().join("t"), dir.path().join("r"));
    let o = run_mvis(
        EXE,
        &[
            "transmissibility",
            sc.to_str().unwrap(),
            "--out",
            t.to_str().unwrap(),
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    run(&r, &sc);
    let md = mcap_metadata(&t.join("run.mcap"), "mvis");
    assert_eq!(md["command"], "transmissibility");
    for k in [
        "magnification",
        "record_rate_hz",
        "scene_rate_hz",
        "scene_lowpass_hz",
        "settle_s",
        "tension_scale_n",
        "seed",
    ] {
        assert_eq!(md[k], "none", "{k}: {md:?}");
    }
    assert_eq!(
        mcap_metadata(&t.join("run.mcap"), "run_status")["simulated_s"],
        "none"
    );
    // Its Foxglove scene is the isolator at rest (it drew the base and the labels only: no
    // `/scene` frame draws the payload and the struts without time series), and says so.
    let (text, cubes, strut_points) = static_scene(&t.join("run.mcap"));
    assert_eq!(
        text,
        "the isolator at rest: transmissibility results only, no motion is recorded"
    );
    let run_static = static_scene(&r.join("run.mcap"));
    let run_scene = &messages(&r.join("run.mcap"), "/scene")[0].1;
    let run_payload = run_scene["entities"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["id"] == "payload")
        .unwrap()["cubes"]
        .as_array()
        .unwrap()
        .clone();
    assert_eq!(cubes.len(), run_static.1.len() + run_payload.len());
    // The payload at rest sits where the run's first (magnified µm) frame draws it: within
    // 1 mm.
    for (rest, first) in cubes[run_static.1.len()..].iter().zip(&run_payload) {
        for k in ["x", "y", "z"] {
            let (a, b) = (
                rest["pose"]["position"][k].as_f64().unwrap(),
                first["pose"]["position"][k].as_f64().unwrap(),
            );
            assert!(
                (a - b).abs() < 1e-3,
                "{k}: at rest {a} m, first frame {b} m"
            );
        }
        assert_eq!(rest["size"], first["size"]);
    }
    assert_eq!(strut_points.len(), 12, "six struts, two ends each");
    let run_struts = run_scene["entities"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["id"] == "struts")
        .unwrap()["lines"][0]["points"]
        .as_array()
        .unwrap()
        .clone();
    for (rest, first) in strut_points.iter().zip(&run_struts) {
        for k in ["x", "y", "z"] {
            let (a, b) = (rest[k].as_f64().unwrap(), first[k].as_f64().unwrap());
            assert!(
                (a - b).abs() < 1e-3,
                "strut end {k}: at rest {a} m, first frame {b} m"
            );
        }
    }
    // The run's recording of the same scenario states them.
    let run_md = mcap_metadata(&r.join("run.mcap"), "mvis");
    assert_eq!(run_md["command"], "run");
    assert_eq!(run_md["record_rate_hz"].parse::<f64>().unwrap(), 1600.0);
    assert_eq!(run_md["settle_s"], "0.2");
    assert_eq!(run_md["seed"], "1");
    assert_eq!(
        mcap_metadata(&r.join("run.mcap"), "run_status")["simulated_s"],
        "0.3"
    );
    // run.rrd: the transmissibility views, the Bode image, the isolator at rest, the run
    // info; no time series, no timeline events.
    let python = python_with_readers(Path::new(env!("CARGO_TARGET_TMPDIR")));
    let it = inspect_rrd(&python, &t.join("run.rrd"));
    let names: Vec<(&str, &str)> = it["views"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| (v["class"].as_str().unwrap(), v["name"].as_str().unwrap()))
        .collect();
    assert!(
        names
            .iter()
            .all(|(c, _)| *c != "TimeSeries" && *c != "TextLog"),
        "{names:?}"
    );
    assert!(
        names.contains(&("3D", "the isolator at rest (no time series)")),
        "{names:?}"
    );
    assert_eq!(
        names.iter().filter(|(c, _)| *c == "2D").count(),
        3,
        "|T|, phase and the Bode image: {names:?}"
    );
    let paths: Vec<&str> = it["paths"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap())
        .collect();
    assert!(
        paths
            .iter()
            .all(|p| !p.starts_with("/plots") && !p.starts_with("/events")),
        "{paths:?}"
    );
    // The run's has them.
    let ir = inspect_rrd(&python, &r.join("run.rrd"));
    let rnames: Vec<&str> = ir["views"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["class"].as_str().unwrap())
        .collect();
    assert!(rnames.contains(&"TimeSeries") && rnames.contains(&"TextLog"));
    // Both commands into one folder are two recordings (they had one id, and Rerun merged
    // them when opened together).
    let run_id = ir["recordings"][0].as_str().unwrap().to_string();
    let o = run_mvis(
        EXE,
        &[
            "transmissibility",
            sc.to_str().unwrap(),
            "--out",
            r.to_str().unwrap(),
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let tr = inspect_rrd(&python, &r.join("run.rrd"));
    assert_ne!(tr["recordings"][0].as_str().unwrap(), run_id);
    // `mvis run` of a scenario without a disturbance simulates no time series either: it
    // stated the defaults too (record rate 1000 Hz, magnification 1, tension scale 1e-9 N).
    let text = std::fs::read_to_string(&sc).unwrap();
    let (a, b) = (
        text.find("[disturbance]").unwrap(),
        text.find("[simulation]").unwrap(),
    );
    let quiet = dir.path().join("quiet.toml");
    std::fs::write(
        &quiet,
        format!(
            "{}[disturbance]\nkind = \"none\"\n\n{}",
            &text[..a],
            &text[b..]
        ),
    )
    .unwrap();
    let q = dir.path().join("q");
    run(&q, &quiet);
    let md = mcap_metadata(&q.join("run.mcap"), "mvis");
    assert_eq!(md["command"], "run");
    assert_eq!(md["record_rate_hz"], "none");
    assert_eq!(md["magnification"], "none");
    assert_eq!(
        mcap_metadata(&q.join("run.mcap"), "run_status")["max_shown_rotation_rad"],
        "none"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(q.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["recording"]["time_series"], false);
    assert!(summary["recording"]["rate_hz"].is_null());
    assert!(summary["recording"]["tension_scale_n"].is_null());
    assert!(summary["recording"]["magnification_auto"].is_null());
    // The groups recorded are those that got content (it listed all nine).
    assert_eq!(
        summary["recording"]["channels"],
        serde_json::json!(["scene", "transmissibility"])
    );
    let iq = inspect_rrd(&python, &q.join("run.rrd"));
    assert!(
        iq["views"]
            .as_array()
            .unwrap()
            .iter()
            .all(|v| v["class"] != "TimeSeries" && v["class"] != "TextLog"),
        "{}",
        iq["views"]
    );
    assert_eq!(
        static_scene(&q.join("run.mcap")).0,
        "the isolator at rest: transmissibility results only, no motion is recorded"
    );
    // Without [transmissibility] either, the scene does not claim transmissibility results
    // (it said "transmissibility results only").
    let quiet_text = std::fs::read_to_string(&quiet).unwrap();
    let (a, b) = (
        quiet_text.find("[transmissibility]").unwrap(),
        quiet_text.find("[recording]").unwrap(),
    );
    let bare = dir.path().join("bare.toml");
    std::fs::write(&bare, format!("{}{}", &quiet_text[..a], &quiet_text[b..])).unwrap();
    let n = dir.path().join("n");
    run(&n, &bare);
    assert_eq!(
        static_scene(&n.join("run.mcap")).0,
        "the isolator at rest: no motion and no transmissibility results are recorded"
    );
}

/// Pins a review finding: without time series, a base that moves (prescribed, or a free
/// bus) was drawn by no message (the `/scene` frames draw a moving base, and there are
/// none): the struts hung from nothing. The static scene draws it at rest.
#[test]
fn a_moving_base_without_time_series_is_drawn_at_rest() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t");
    let o = run_mvis(
        EXE,
        &[
            "transmissibility",
            repo_path("scenarios/launch/sine_qualification.toml")
                .to_str()
                .unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--no-rerun",
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (_, cubes, struts) = static_scene(&out.join("run.mcap"));
    let colour = |c: &serde_json::Value, k: &str| c["color"][k].as_f64().unwrap();
    let base = cubes
        .iter()
        .filter(|c| (colour(c, "r") - 0.45).abs() < 1e-6 && (colour(c, "g") - 0.47).abs() < 1e-6)
        .count();
    assert!(base >= 1, "no base box: {cubes:?}");
    assert!(cubes.len() > base, "and the payload");
    assert_eq!(struts.len(), 12);
}

/// A run.mcap's `/scene/static`: its first text, its cubes and its strut lines' points.
fn static_scene(mcap_path: &Path) -> (String, Vec<serde_json::Value>, Vec<serde_json::Value>) {
    let statics = messages(mcap_path, "/scene/static");
    assert_eq!(statics.len(), 1);
    let e = &statics[0].1["entities"][0];
    let points = e["lines"]
        .as_array()
        .unwrap()
        .first()
        .map(|l| l["points"].as_array().unwrap().clone())
        .unwrap_or_default();
    (
        e["texts"][0]["text"].as_str().unwrap().to_string(),
        e["cubes"].as_array().unwrap().clone(),
        points,
    )
}
