//! Sensor points end to end (issue 16): `scenarios/hexapod/sensor_points.toml` reports what
//! reaches a star tracker on a free bus and an accelerometer on the CMG housing (summary.json,
//! sensors.csv, sensors.svg, MCAP `/sensor/<name>` read by the independent Python reader, the
//! Rerun plots); a sensor at the bus's COM reads the transmitted force over the bus's mass
//! (an independent invariant: nothing else acts on the bus); `[transmissibility] outputs`
//! names sensor outputs; bad sensors are refused at their key (file:line:column), with
//! nothing written.

#![allow(clippy::unwrap_used, missing_docs)]

use std::path::Path;

use mvis_test_support::{
    assert_refused_at, python_with_readers, repo_path, run_mvis, run_python, stderr,
};
use serde_json::Value;

const EXE: &str = env!("CARGO_BIN_EXE_mvis");
const SENSORS: &str = "scenarios/hexapod/sensor_points.toml";

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The shipped scenario with its relative paths made absolute, so that a variant can be
/// written anywhere.
fn shipped_text() -> String {
    let models = repo_path("models");
    std::fs::read_to_string(repo_path(SENSORS))
        .unwrap()
        .replace("\"../../models/", &format!("\"{}/", models.display()))
}

#[test]
fn the_shipped_scenario_reports_what_reaches_each_sensor() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = run_mvis(EXE, &["run", s(&repo_path(SENSORS)), "--out", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let sensors = v["cmg_run"]["sensors"].as_array().unwrap();
    let names: Vec<&str> = sensors
        .iter()
        .map(|x| x["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["star_tracker", "cmg_housing"]);
    let bands = v["cmg_run"]["bands"].as_array().unwrap().len();
    for x in sensors {
        assert_eq!(x["rigid_mount_moves"], true);
        assert_eq!(x["bands"].as_array().unwrap().len(), bands);
        assert_eq!(
            x["lines"].as_array().unwrap().len(),
            v["cmg_run"]["lines"].as_array().unwrap().len()
        );
    }
    // The star tracker, on the bus, sees the spin line attenuated; the housing shakes more
    // than hard-mounted (the isolator lets it move).
    let line_100 = |x: &Value| -> Value {
        x["lines"]
            .as_array()
            .unwrap()
            .iter()
            .find(|l| (l["frequency_hz"].as_f64().unwrap() - 100.0).abs() < 1e-9)
            .unwrap()
            .clone()
    };
    let st = line_100(&sensors[0]);
    assert!(
        st["acceleration_attenuation_db"].as_f64().unwrap() < -20.0,
        "{st}"
    );
    assert!(
        st["jitter_attenuation_db"].as_f64().unwrap() < -20.0,
        "{st}"
    );
    let housing = line_100(&sensors[1]);
    assert!(
        housing["acceleration_attenuation_db"].as_f64().unwrap() > 0.0,
        "{housing}"
    );
    // sensors.csv: the documented columns, one row per spectrum bin, finite.
    let csv = std::fs::read_to_string(out.join("sensors.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header.len(), 1 + 2 * 18);
    for col in [
        "frequency_hz",
        "star_tracker_ax_m_s2",
        "star_tracker_wz_rad_s",
        "star_tracker_jitter_x_urad",
        "rigid_star_tracker_jitter_z_urad",
        "cmg_housing_az_m_s2",
        "rigid_cmg_housing_ax_m_s2",
    ] {
        assert!(header.contains(&col), "{col} in {header:?}");
    }
    let rows: Vec<&str> = lines.collect();
    // The Welch bins up to the top RMS band's edge (1000 Hz, above 1.3 × the 610 Hz top
    // line), as cmg_spectra.csv has them.
    let spectra_rows = std::fs::read_to_string(out.join("cmg_spectra.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .filter(|l| l.split(',').next().unwrap().parse::<f64>().unwrap() <= 1000.0)
        .count();
    assert_eq!(rows.len(), spectra_rows);
    assert!(
        rows.iter()
            .all(|r| r.split(',').all(|c| c.parse::<f64>().unwrap().is_finite()))
    );
    // cmg_spectra.csv keeps its own 16 columns.
    let spectra_header = std::fs::read_to_string(out.join("cmg_spectra.csv")).unwrap();
    let spectra_row = spectra_header.lines().nth(1).unwrap();
    assert_eq!(spectra_row.split(',').count(), 16);
    assert!(
        std::fs::read_to_string(out.join("sensors.svg"))
            .unwrap()
            .contains("star_tracker")
    );
    // The recordings, read by the independent readers.
    let python = python_with_readers(Path::new(env!("CARGO_TARGET_TMPDIR")));
    let mcap_check = r#"
import json, sys
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
counts, schemas = {}, {}
with open(sys.argv[1], "rb") as f:
    reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
    for schema, channel, message, doc in reader.iter_decoded_messages():
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        if channel.topic.startswith("/sensor/"):
            fields = [f.name for f in doc.DESCRIPTOR.fields]
            assert fields == ["timestamp", "frame_id", "acceleration_m_s2", "angular_rate_rad_s", "jitter_urad"], fields
            assert [f.name for f in doc.jitter_urad.DESCRIPTOR.fields] == ["x", "y", "z"]
            assert doc.frame_id == "world"
            schemas[channel.topic] = schema.name
print(json.dumps({"counts": counts, "schemas": schemas}, sort_keys=True))
"#;
    let (ok, text, err) = run_python(&python, mcap_check, &[s(&out.join("run.mcap"))]);
    assert!(ok, "python mcap reader: {err}");
    let r: Value = serde_json::from_str(text.trim()).unwrap();
    let struts = r["counts"]["/struts"].as_u64().unwrap();
    assert!(struts > 1000);
    for n in names {
        let topic = format!("/sensor/{n}");
        assert_eq!(r["counts"][&topic].as_u64(), Some(struts), "{topic}");
        assert_eq!(r["schemas"][&topic], "mvis.SensorReading");
    }
    let rrd_check = r#"
import sys, rerun as rr
paths = set(str(p) for p in rr.experimental.RrdReader(sys.argv[1]).store().schema().entity_paths())
for want in ["/plots/sensor/star_tracker/jitter_urad", "/plots/sensor/cmg_housing/acceleration_mm_s2"]:
    assert want in paths, (want, sorted(p for p in paths if "sensor" in p))
assert any(p.startswith("/spectra/sensor/star_tracker/jitter") for p in paths), sorted(paths)
"#;
    let (ok, _, err) = run_python(&python, rrd_check, &[s(&out.join("run.rrd"))]);
    assert!(ok, "rerun RrdReader: {err}");
    // Pins a review finding: a later run into the folder, of a scenario without sensors,
    // left sensors.csv and sensors.svg beside its summary (they were not among a run's
    // outputs to clear).
    assert!(out.join("sensors.csv").exists() && out.join("sensors.svg").exists());
    let o = run_mvis(
        EXE,
        &[
            "run",
            s(&repo_path("scenarios/reference/fluid_linear_cubic.toml")),
            "--out",
            s(&out),
            "--no-mcap",
            "--no-rerun",
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!out.join("sensors.csv").exists() && !out.join("sensors.svg").exists());
}

/// Nothing but the struts acts on a free bus, so an accelerometer at its COM reads the
/// transmitted force over its mass, line by line, isolated and hard-mounted (a different
/// channel of the run: the struts' force on the bus against the bus's motion). Measured:
/// within 7e-6 of each line plus 1e-3 of the largest (the least-squares fit's floor is near
/// 1e-8 of the column's largest line); tolerance 3e-5.
#[test]
fn a_sensor_at_the_bus_com_reads_the_transmitted_force_over_the_bus_mass() {
    let dir = tempfile::tempdir().unwrap();
    let (m, com) = (180.0, [0.03, -0.02, -0.25]);
    let models = repo_path("models");
    let bus = format!(
        "kind = \"free\"\nurdf = \"{}/cmg_isolator.urdf\"\nlink = \"bus\"",
        models.display()
    );
    let text = shipped_text();
    assert!(text.contains(&bus));
    let text = text
        .replace(
            &bus,
            &format!(
                "kind = \"free\"\nmass_kg = {m}\ncom_m = {com:?}\ninertia_kg_m2 = [[20.0, 0.5, 0.0], [0.5, 18.0, 0.3], [0.0, 0.3, 15.0]]"
            ),
        )
        .replace(
            "[simulation]",
            &format!("[[sensor]]\nname = \"bus_com\"\nbody = \"base\"\npoint_m = {com:?}\n\n[simulation]"),
        );
    let p = dir.path().join("bus_com.toml");
    std::fs::write(&p, &text).unwrap();
    let out = dir.path().join("run");
    let o = run_mvis(
        EXE,
        &[
            "run",
            s(&p),
            "--quiet",
            "--no-mcap",
            "--no-rerun",
            "--out",
            s(&out),
        ],
    );
    assert!(o.status.success(), "{}\n{text}", stderr(&o));
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let run = &v["cmg_run"];
    let sensor = run["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .find(|x| x["name"] == "bus_com")
        .unwrap();
    let lines = run["lines"].as_array().unwrap();
    let mut worst = 0.0f64;
    for (force, acc) in [
        ("transmitted_force_n", "acceleration_m_s2"),
        ("rigid_force_n", "rigid_acceleration_m_s2"),
    ] {
        let largest = lines
            .iter()
            .filter_map(|l| l[force].as_f64())
            .fold(0.0, f64::max);
        for (l, sl) in lines.iter().zip(sensor["lines"].as_array().unwrap()) {
            assert_eq!(l["frequency_hz"], sl["frequency_hz"]);
            let Some(f) = l[force].as_f64() else { continue };
            let a = sl[acc].as_f64().unwrap();
            // Relative to the line, with the fit's floor a little below 1e-8 of the column's
            // largest line (the 425 Hz torque line's 3e-7 N byproduct is 5 decades down).
            let e = (a * m - f).abs() / (f + 1e-3 * largest);
            worst = worst.max(e);
            assert!(
                e < 3e-5,
                "{} Hz {force}: {f} N vs {a} m/s² × {m} kg ({e:e})",
                l["frequency_hz"]
            );
        }
    }
    eprintln!("bus COM accelerometer vs F/m: worst {worst:e}");
}

#[test]
fn a_transmissibility_reports_sensor_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo_path("scenarios/reference/three_parameter_cubic.toml"))
        .unwrap()
        .replace(
            "[transmissibility]",
            "[[sensor]]\nname = \"imu\"\nbody = \"payload\"\npoint_m = [0.15, -0.05, 0.25]\n\n[transmissibility]\noutputs = [\"fz\", \"sensor:imu:acceleration_z\", \"sensor:imu:jitter_x\"]",
        );
    let p = dir.path().join("frf.toml");
    std::fs::write(&p, &text).unwrap();
    let out = dir.path().join("t");
    let o = run_mvis(
        EXE,
        &["transmissibility", s(&p), "--quiet", "--out", s(&out)],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("transmissibility.csv")).unwrap();
    let mut outputs: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(3).unwrap())
        .collect();
    outputs.sort();
    outputs.dedup();
    assert_eq!(
        outputs,
        ["fz", "sensor:imu:acceleration_z", "sensor:imu:jitter_x"]
    );
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let pairs = v["transmissibility"]["pairs"].as_array().unwrap();
    assert!(
        pairs
            .iter()
            .any(|p| p["input"] == "fz" && p["output"] == "sensor:imu:acceleration_z")
    );
    assert!(out.join("bode_force_sensors.svg").exists());
    // The compare reads sensor outputs back.
    let o = run_mvis(
        EXE,
        &[
            "compare",
            s(&out.join("transmissibility.csv")),
            s(&out.join("transmissibility.csv")),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // Review finding: the input column's peak mixed units (an acceleration in m/s² per N far
    // above a jitter in rad per N), so a 20 dB jitter error above 100 Hz passed, below the
    // floor. A sensor output is compared against its own quantity's peak.
    let bad: String = csv
        .lines()
        .enumerate()
        .map(|(k, l)| {
            let c: Vec<&str> = l.split(',').collect();
            if k > 0 && c[3] == "sensor:imu:jitter_x" && c[4].parse::<f64>().unwrap() >= 100.0 {
                let mut c: Vec<String> = c.iter().map(|x| x.to_string()).collect();
                c[6] = (c[6].parse::<f64>().unwrap() * 10.0).to_string();
                c.join(",")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n";
    let bad_path = dir.path().join("bad.csv");
    std::fs::write(&bad_path, bad).unwrap();
    let o = run_mvis(
        EXE,
        &[
            "compare",
            s(&out.join("transmissibility.csv")),
            s(&bad_path),
        ],
    );
    assert_eq!(
        o.status.code(),
        Some(1),
        "a 20 dB jitter error must fail: {}",
        stderr(&o)
    );
    // A study metric on an output the base scenario does not compute is refused up front.
    let study = dir.path().join("study.toml");
    std::fs::write(
        &study,
        "[study]\nscenario = \"frf.toml\"\nkind = \"grid\"\n\n[[parameter]]\nkey = \"strut.damping_n_s_per_m\"\nvalues = [300.0, 400.0]\n\n[[metric]]\nname = \"m\"\nkind = \"peak_db\"\npair = \"fx>fx\"\n",
    )
    .unwrap();
    let o = run_mvis(
        EXE,
        &["study", s(&study), "--out", s(&dir.path().join("st"))],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("metric[0].pair")
            && e.contains("not among the base scenario's transmissibility outputs"),
        "{e}"
    );
    assert!(!dir.path().join("st").exists());
}

#[test]
fn bad_sensors_are_refused_at_their_key() {
    let dir = tempfile::tempdir().unwrap();
    let fixed =
        std::fs::read_to_string(repo_path("scenarios/reference/three_parameter_cubic.toml"))
            .unwrap();
    let sensor =
        "[[sensor]]\nname = \"imu\"\nbody = \"payload\"\npoint_m = [0.15, -0.05, 0.25]\n\n";
    let with_outputs = |outputs: &str, methods: &str| {
        fixed
            .replace(
                "[transmissibility]",
                &format!("{sensor}[transmissibility]\noutputs = {outputs}"),
            )
            .replace("methods = [\"linear\"]", &format!("methods = {methods}"))
    };
    let cases: Vec<(String, &str, &str, &str)> = vec![
        (
            fixed.replace(
                "[transmissibility]",
                &format!(
                    "{}[transmissibility]",
                    sensor.replace("\"payload\"", "\"base\"")
                ),
            ),
            "sensor[0].body",
            "body = \"base\"",
            "free bus",
        ),
        (
            with_outputs("[\"fz\", \"sensor:star_tracker:jitter_x\"]", "[\"linear\"]"),
            "transmissibility.outputs[1]",
            "outputs = ",
            "unknown sensor \"star_tracker\"",
        ),
        (
            with_outputs("[\"sensor:imu:jerk_x\"]", "[\"linear\"]"),
            "transmissibility.outputs[0]",
            "outputs = ",
            "unknown quantity",
        ),
        (
            with_outputs(
                "[\"sensor:imu:jitter_x\"]",
                "[\"linear\", \"harmonic_balance\"]",
            ),
            "transmissibility.outputs[0]",
            "outputs = ",
            "linear and time_domain",
        ),
        (
            fixed.replace(
                "[transmissibility]",
                &format!("{sensor}{sensor}[transmissibility]"),
            ),
            "sensor[1].name",
            "name = \"imu\"",
            "already the name",
        ),
        (
            fixed.replace(
                "[transmissibility]",
                &format!(
                    "{}[transmissibility]",
                    sensor.replace("\"imu\"", "\"rigid_imu\"")
                ),
            ),
            "sensor[0].name",
            "name = \"rigid_imu\"",
            "reserved",
        ),
        (
            fixed.replace(
                "[transmissibility]",
                &format!("{}[transmissibility]", sensor.replace("0.15,", "nan,")),
            ),
            "sensor[0].point_m",
            "point_m = [nan",
            "finite",
        ),
    ];
    for (i, (text, key, line_start, reason)) in cases.iter().enumerate() {
        // The last line starting so (a duplicate's second entry, the outputs line).
        let line = text
            .lines()
            .enumerate()
            .filter(|(_, l)| l.starts_with(line_start))
            .map(|(k, _)| k + 1)
            .last()
            .unwrap();
        let e = assert_refused_at(EXE, "run", dir.path(), i, text, key, line);
        assert!(e.contains(reason), "{key}: {e}");
    }
}

/// The shipped payload-isolation scenario: the camera's jitter about x per unit base rotation
/// rx is the bench's rotation (the same number as the rx output), 1 rad/rad well below the
/// rocking modes (1.0066 at 0.5 Hz: 1 + (0.5/6)²) and falling at the mass line's −40 dB per
/// decade above them (measured −39.4 over 111–500 Hz).
#[test]
fn the_instrument_jitter_scenario_gives_the_cameras_jitter_per_unit_base_motion() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t");
    let o = run_mvis(
        EXE,
        &[
            "transmissibility",
            s(&repo_path("scenarios/hexapod/instrument_jitter.toml")),
            "--quiet",
            "--no-mcap",
            "--no-rerun",
            "--out",
            s(&out),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("transmissibility.csv")).unwrap();
    let curve = |output: &str| -> Vec<(f64, f64)> {
        csv.lines()
            .skip(1)
            .map(|l| l.split(',').collect::<Vec<_>>())
            .filter(|c| c[1] == "linear" && c[2] == "rx" && c[3] == output)
            .map(|c| (c[4].parse().unwrap(), c[6].parse().unwrap()))
            .collect()
    };
    let jitter = curve("sensor:camera:jitter_x");
    assert_eq!(jitter, curve("rx"));
    assert!((jitter[0].1 - 1.0).abs() < 0.01, "{:?}", jitter[0]);
    let (a, b) = (jitter[jitter.len() - 6], jitter[jitter.len() - 1]);
    let slope = 20.0 * (b.1 / a.1).log10() / (b.0 / a.0).log10();
    assert!((slope + 40.0).abs() < 2.0, "{slope} dB/decade");
    assert!(out.join("bode_motion_sensors.svg").exists());
}
