//! `mvis run --live foxglove` (issue 20): the Foxglove SDK's WebSocket server serves the run
//! while it goes. A Foxglove WebSocket client on localhost (Python `websockets`, the protocol
//! by hand: serverInfo, advertise, subscribe, binary message data and time frames) connects
//! during a run, sees every run.mcap topic advertised with its protobuf schema, subscribes
//! to `/struts` and `/tf`, and decodes what arrives with Google's protobuf from the
//! advertised schema; the run still writes a complete run.mcap. Bad flag combinations are
//! refused before anything runs.

#![allow(clippy::unwrap_used, missing_docs)]

use std::path::Path;

use mvis_test_support::{python_with_readers, repo_path, run_mvis, run_python, stderr};

const EXE: &str = env!("CARGO_BIN_EXE_mvis");

const CLIENT: &str = r#"
import asyncio, base64, json, struct, sys, time
import websockets
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

url, want = sys.argv[1], int(sys.argv[2])

def message_class(schema_b64, name):
    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(schema_b64))
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))

async def main():
    deadline = time.time() + 60
    while True:
        try:
            ws = await websockets.connect(url, subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"], max_size=None)
            break
        except OSError:
            if time.time() > deadline:
                raise
            await asyncio.sleep(0.05)
    out = {"subprotocol": ws.subprotocol, "topics": {}, "times": 0}
    subs, classes, counts, last = {}, {}, {}, {}
    async with ws:
        while True:
            msg = await asyncio.wait_for(ws.recv(), 60)
            if isinstance(msg, str):
                m = json.loads(msg)
                if m["op"] == "serverInfo":
                    out["server"] = m["name"]
                    out["capabilities"] = m.get("capabilities", [])
                if m["op"] == "advertise":
                    new = []
                    for c in m["channels"]:
                        out["topics"][c["topic"]] = [c["schemaName"], c["encoding"], c.get("schemaEncoding")]
                        if c["topic"] in ("/struts", "/tf", "/scene/static"):
                            sid = len(subs) + 1
                            subs[sid] = c
                            classes[sid] = message_class(c["schema"], c["schemaName"])
                            new.append({"id": sid, "channelId": c["id"]})
                    if new:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
            elif msg[0] == 2:
                out["times"] += 1
            elif msg[0] == 1:
                sid, t = struct.unpack_from("<IQ", msg, 1)
                decoded = classes[sid].FromString(msg[13:])
                topic = subs[sid]["topic"]
                counts[topic] = counts.get(topic, 0) + 1
                out.setdefault("first", {}).setdefault(topic, t)
                if topic != "/scene/static":
                    assert decoded.timestamp.seconds * 10**9 + decoded.timestamp.nanos == t, topic
                if topic == "/struts":
                    # (/tf is not monotonic: a fixed base's transform is sent again on subscribing)
                    assert t >= last.get(topic, 0), topic
                    last[topic] = t
                    assert len(decoded.tension_n) == 6 and len(decoded.length_m) == 6
                    assert all(0.1 < x < 1.0 for x in decoded.length_m), list(decoded.length_m)
                if topic == "/tf":
                    assert decoded.parent_frame_id == "world"
                    assert decoded.child_frame_id in ("base", "payload", "payload_magnified")
                    if decoded.child_frame_id == "base":
                        out["base"] = True
                if topic == "/scene/static":
                    assert len(decoded.entities[0].texts) >= 8
            if min(counts.get("/struts", 0), counts.get("/tf", 0)) >= want and counts.get("/scene/static") and out.get("base"):
                break
    out["counts"] = counts
    print(json.dumps(out, sort_keys=True))

asyncio.run(main())
"#;

/// The default design for `duration_s` without its transmissibility (the live part is the
/// CMG run).
fn scenario(dir: &Path, duration_s: f64) -> std::path::PathBuf {
    let text = std::fs::read_to_string(repo_path("scenarios/default.toml"))
        .unwrap()
        .replace(
            "\"../models/",
            &format!("\"{}/", repo_path("models").display()),
        )
        .replace("duration_s = 4.0", &format!("duration_s = {duration_s}"));
    let (head, tail) = text.split_once("[transmissibility]").unwrap();
    let recording = tail
        .split_once("[recording]")
        .map(|(_, r)| format!("[recording]{r}"))
        .unwrap_or_default();
    let p = dir.join("live.toml");
    std::fs::write(&p, format!("{head}{recording}")).unwrap();
    p
}

/// Starts `mvis run SCENARIO --out OUT --quiet --live foxglove --live-addr 127.0.0.1:0
/// EXTRA…` and returns it with the URL it prints (with --quiet too: the port is the
/// system's choice).
#[allow(clippy::zombie_processes)] // the caller waits for the child it is handed
fn live_run(sc: &Path, out: &Path, extra: &[&str]) -> (std::process::Child, String) {
    let mut child = std::process::Command::new(EXE)
        .args(["run", sc.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .args([
            "--quiet",
            "--live",
            "foxglove",
            "--live-addr",
            "127.0.0.1:0",
        ])
        .args(extra)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    loop {
        line.clear();
        let n = std::io::BufRead::read_line(&mut err, &mut line).unwrap();
        if n == 0 {
            let status = child.wait().unwrap();
            panic!("mvis ended ({status:?}) without printing its live address");
        }
        if let Some(rest) = line.strip_prefix("live: Foxglove WebSocket on ") {
            let url = rest.split_whitespace().next().unwrap().to_string();
            // Keep draining stderr, so that the run never blocks on a full pipe.
            std::thread::spawn(move || std::io::copy(&mut err, &mut std::io::sink()));
            return (child, url);
        }
    }
}

#[test]
fn a_foxglove_client_follows_a_run_live() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenario(dir.path(), 120.0);
    let python = python_with_readers(Path::new(env!("CARGO_TARGET_TMPDIR")));
    let out = dir.path().join("out");
    let (mut child, url) = live_run(&sc, &out, &["--no-rerun"]);
    assert!(url.starts_with("ws://127.0.0.1:"), "{url}");
    let (ok, text, err) = run_python(&python, CLIENT, &[&url, "300"]);
    // Stop the run once the client has what it needs (it stops by pid; Ctrl-C finalises).
    let _ = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let status = child.wait().unwrap();
    assert!(ok, "client: {err}");
    let v: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    assert_eq!(v["server"], "mvis", "{v}");
    assert!(
        v["capabilities"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c == "time"),
        "{v}"
    );
    // About one per frame (the client stops reading once it has its 300 messages, and each
    // frame's time follows the frame's messages).
    assert!(
        v["times"].as_u64().unwrap() >= 250,
        "the simulation time is broadcast: {v}"
    );
    // Every topic of run.mcap, as protobuf; no sweep in this run, so no transmissibility
    // topics (run.mcap has none either).
    for t in mvis_record::mcap_sink::TOPICS {
        let c = &v["topics"][t];
        if t.starts_with("/transmissibility") {
            assert!(c.is_null(), "{t}: {v}");
        } else {
            assert_eq!(c[1], "protobuf", "{t}: {v}");
            assert_eq!(c[2], "protobuf", "{t}: {v}");
        }
    }
    assert_eq!(v["topics"]["/tf"][0], "foxglove.FrameTransform");
    assert_eq!(v["topics"]["/struts"][0], "mvis.StrutStates");
    // Written once at the start, sent again on subscribing (pins a review finding: a live
    // view had no base, legend or strut labels).
    assert!(v["counts"]["/scene/static"].as_u64().unwrap() >= 1, "{v}");
    assert_eq!(v["base"], true, "{v}");
    // Interrupted (exit 130; 0 had the 120 s run ended first), the file is finalised.
    assert!(matches!(status.code(), Some(130 | 0)), "{status:?}");
    let bytes = std::fs::read(out.join("run.mcap")).unwrap();
    assert!(mcap::Summary::read(&bytes).unwrap().is_some());
}

/// Pins a review finding: a client that stops reading (a laptop asleep) held the finished
/// run in its shutdown until the client went away, deaf to SIGINT and SIGTERM. The server
/// now stops without waiting for its clients.
#[test]
fn a_client_that_stops_reading_does_not_hold_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenario(dir.path(), 15.0);
    let python = python_with_readers(Path::new(env!("CARGO_TARGET_TMPDIR")));
    let out = dir.path().join("out");
    let (mut child, url) = live_run(&sc, &out, &[]);
    let stall = r#"
import asyncio, json, sys, websockets
async def main():
    ws = await websockets.connect(sys.argv[1], subprotocols=["foxglove.sdk.v1"], max_size=None, max_queue=1, ping_interval=None)
    subs, n = [], 0
    while not subs:
        m = await ws.recv()
        if not isinstance(m, str):
            continue  # a time broadcast
        m = json.loads(m)
        if m["op"] == "advertise":
            subs = [{"id": i + 1, "channelId": c["id"]} for i, c in enumerate(m["channels"])]
    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
    print("stalled", flush=True)
    await asyncio.sleep(600)
asyncio.run(main())
"#;
    let mut client = std::process::Command::new(&python)
        .args(["-c", stall, &url])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut said = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(client.stdout.as_mut().unwrap()),
        &mut said,
    )
    .unwrap();
    assert_eq!(said.trim(), "stalled");
    // The run (about 6 s here) must end on its own while the client never reads.
    let started = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if started.elapsed() > std::time::Duration::from_secs(60) {
            break None;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    };
    let _ = client.kill();
    let _ = client.wait();
    if status.is_none() {
        let _ = child.kill();
        let _ = child.wait();
    }
    let status = status.expect("the run ended with a stalled client connected");
    assert!(status.success(), "{status:?}");
    assert!(out.join("summary.json").exists() && out.join("run.rrd").exists());
}

/// `--live-wait`: a short run (2 s simulated, about a second of wall time) waits for its
/// client, which connects 3 s after the server is up and sees the run from its first
/// recorded frame; without the wait such a run was over before a client could connect.
/// Ctrl-C during the wait stops the run before it starts: exit 130, run.mcap finalised
/// incomplete with the reason, no summary.json.
#[test]
fn a_run_that_waits_for_its_client_is_seen_from_its_first_frame() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenario(dir.path(), 2.0);
    let python = python_with_readers(Path::new(env!("CARGO_TARGET_TMPDIR")));
    let out = dir.path().join("out");
    let (mut child, url) = live_run(&sc, &out, &["--no-rerun", "--live-wait"]);
    std::thread::sleep(std::time::Duration::from_secs(3));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the run did not wait for its client"
    );
    assert!(!out.join("summary.json").exists());
    let (ok, text, err) = run_python(&python, CLIENT, &[&url, "100"]);
    let status = child.wait().unwrap();
    assert!(ok, "client: {err}");
    assert!(status.success(), "{status:?}");
    let v: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    let bytes = std::fs::read(out.join("run.mcap")).unwrap();
    let first_struts = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .find(|m| m.channel.topic == "/struts")
        .unwrap()
        .log_time;
    assert_eq!(v["first"]["/struts"], first_struts, "{v}");
    assert!(out.join("summary.json").exists());

    // Interrupted while it waits.
    let out = dir.path().join("stopped");
    let (mut child, _) = live_run(&sc, &out, &["--no-rerun", "--live-wait"]);
    std::thread::sleep(std::time::Duration::from_millis(500));
    let _ = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{status:?}");
    assert!(!out.join("summary.json").exists());
    let bytes = std::fs::read(out.join("run.mcap")).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let idx = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == "run_status")
        .unwrap();
    let run_status = mcap::read::metadata(&bytes, idx).unwrap().metadata;
    assert_eq!(run_status["complete"], "false");
    assert!(
        run_status["reason"].contains("while waiting for a live client"),
        "{run_status:?}"
    );
    assert!(
        !mcap::MessageStream::new(&bytes)
            .unwrap()
            .any(|m| m.unwrap().channel.topic == "/struts"),
        "nothing simulated"
    );
}

/// Pins three review findings. The transmissibility results come in a burst after the CMG
/// run, on topics that were advertised only then: a client subscribing 0.1 s after an
/// advertisement (Foxglove's panels take at least that) got none of them, and a fast one
/// was refused as subscribing to an unknown channel; they are now advertised from the start,
/// sent again to a client subscribing late, and the server stays up a second for what is
/// queued. And a `--live-wait` run whose client never subscribes starts once the client has
/// been connected two seconds (a run whose channels advertised nothing waited for ever).
#[test]
fn late_transmissibility_topics_reach_a_live_client_and_do_not_hold_the_wait() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo_path("scenarios/default.toml"))
        .unwrap()
        .replace(
            "\"../models/",
            &format!("\"{}/", repo_path("models").display()),
        )
        .replace("duration_s = 4.0", "duration_s = 1.5")
        .replace("settle_s = 1.0", "settle_s = 0.5")
        .replace("points = 50", "points = 20")
        .replace(
            "methods = [\"linear\", \"time_domain\"]",
            "methods = [\"linear\"]",
        );
    let sc = dir.path().join("late.toml");
    std::fs::write(&sc, text).unwrap();
    let python = python_with_readers(Path::new(env!("CARGO_TARGET_TMPDIR")));
    let client = r#"
import asyncio, json, struct, sys, websockets
subscribe = sys.argv[2] == "subscribe"
async def main():
    ws = await websockets.connect(sys.argv[1], subprotocols=["foxglove.sdk.v1"], max_size=None)
    topics, counts, frequencies, errors = {}, {}, set(), []
    try:
        while True:
            m = await asyncio.wait_for(ws.recv(), 120)
            if isinstance(m, str):
                m = json.loads(m)
                if m["op"] == "status" and m.get("level", 0) >= 2:
                    errors.append(m["message"])
                if m["op"] == "advertise" and subscribe:
                    await asyncio.sleep(0.1)
                    subs = []
                    for c in m["channels"]:
                        topics[len(topics) + 1] = c["topic"]
                        subs.append({"id": len(topics), "channelId": c["id"]})
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            elif m[0] == 1:
                sid, t = struct.unpack_from("<IQ", m, 1)
                topic = topics[sid]
                counts[topic] = counts.get(topic, 0) + 1
                if topic == "/transmissibility":
                    frequencies.add(t)
    except websockets.ConnectionClosed:
        pass
    print(json.dumps({"counts": counts, "distinct": len(frequencies), "errors": errors}))
asyncio.run(main())
"#;
    for (run, mode) in [("sub", "subscribe"), ("idle", "idle")] {
        let out = dir.path().join(run);
        let (mut child, url) = live_run(&sc, &out, &["--no-rerun", "--live-wait"]);
        let started = std::time::Instant::now();
        let (ok, text, err) = run_python(&python, client, &[&url, mode]);
        let status = child.wait().unwrap();
        assert!(ok, "client: {err}");
        assert!(status.success(), "{status:?}");
        let v: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
        assert_eq!(v["errors"], serde_json::json!([]), "{v}");
        if mode == "subscribe" {
            // 20 frequencies of one method, each a message (rarely one twice: a point sent
            // in the microseconds between a subscription and its replay).
            assert_eq!(v["distinct"], 20, "{v}");
            assert!(
                v["counts"]["/transmissibility"].as_u64().unwrap() >= 20,
                "{v}"
            );
            assert!(
                v["counts"]["/transmissibility/bode"].as_u64().unwrap() >= 1,
                "{v}"
            );
            assert!(v["counts"]["/struts"].as_u64().unwrap() > 0, "{v}");
        } else {
            // Never subscribing, it still let the run start (and saw nothing).
            assert!(started.elapsed() >= std::time::Duration::from_secs(2));
            assert!(v["counts"].as_object().unwrap().is_empty(), "{v}");
        }
    }
}

#[test]
fn live_needs_the_mcap_and_its_address_needs_live() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenario(dir.path(), 2.0);
    let out = dir.path().join("out");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    for (args, says) in [
        (
            vec!["--live", "foxglove", "--no-mcap"],
            "cannot be used with '--no-mcap'",
        ),
        (vec!["--live-addr", "127.0.0.1:9"], "--live <LIVE>"),
        (vec!["--live-wait"], "--live <LIVE>"),
        (vec!["--live", "rerun"], "invalid value 'rerun'"),
        (
            vec!["--live", "foxglove", "--live-addr", "localhost"],
            "invalid value 'localhost'",
        ),
    ] {
        let mut a = vec!["run".to_string(), s(&sc), "--out".into(), s(&out)];
        a.extend(args.iter().map(|x| x.to_string()));
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let o = run_mvis(EXE, &a);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(says), "{args:?}: {e}");
        assert!(!out.exists(), "{args:?}");
    }
    // A port already taken: refused (exit 2) before the run starts, with no recording left.
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let o = run_mvis(
        EXE,
        &[
            "run",
            &s(&sc),
            "--out",
            &s(&out),
            "--live",
            "foxglove",
            "--live-addr",
            &addr,
        ],
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("live server") && e.contains(&addr), "{e}");
    let left: Vec<String> = mvis_test_support::list_dir(&out)
        .into_iter()
        .filter(|n| n.contains("mcap"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}
