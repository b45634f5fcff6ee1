//! Issue 21: what users and scripts feed mvis. Each test is named after the failure it pins
//! (a hang, a crash, NaN with exit 0, an accepted invalid input, a missing location).
#![allow(clippy::unwrap_used, missing_docs)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use mvis_test_support::{list_dir, repo_path, stderr};

const EXE: &str = env!("CARGO_BIN_EXE_mvis");

/// `scenarios/hexapod/cubic_dashpot.toml`, with a short run and a linear sweep.
const BASE: &str = r#"title = "hardening"
[payload]
mass_kg = 24.0
com_m = [0.002, -0.001, 0.10]
inertia_kg_m2 = [[0.42, 0.008, -0.004], [0.008, 0.45, 0.006], [-0.004, 0.006, 0.36]]
box_size_m = [0.26, 0.26, 0.20]
[hexapod]
geometry = "cubic"
cube_edge_m = 0.25
cube_center_height_m = 0.10
base_plane_z_m = 0.02
top_plane_z_m = 0.17
[strut]
law = "dashpot"
stiffness_n_per_m = 2.0e4
damping_n_s_per_m = 10.0
[simulation]
duration_s = 0.5
[transmissibility]
kind = "force"
methods = ["linear"]
start_hz = 1.0
stop_hz = 1000.0
points = 20
"#;

const CMG: &str = "[disturbance]\nkind = \"cmg\"\npreset = \"cmg_example\"\n";

const FLUID: &str = "law = \"fluid_entrance\"\nstiffness_n_per_m = 2.0e4\n[strut.damper]\npiston_diameter_m = 0.005\nchamber_length_m = 0.039\norifice_diameter_m = 0.00093\norifice_length_m = 0.020\ndensity_kg_m3 = 960.0\nkinematic_viscosity_cst = 1000.0\nbulk_modulus_pa = 1.0e8";

const DASHPOT: &str = "law = \"dashpot\"\nstiffness_n_per_m = 2.0e4\ndamping_n_s_per_m = 10.0";

fn with(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "{from:?} not in the base text");
    text.replacen(from, to, 1)
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn mvis(args: &[&str]) -> Output {
    Command::new("timeout")
        .args(["--signal=KILL", "60", EXE])
        .args(args)
        .output()
        .unwrap()
}

/// Runs `mvis CMD file [--out dir]` and asserts exit 2 with `file:line:col` and `needle`.
fn rejected_at(cmd: &str, text: &str, needle: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let sc = write(dir.path(), "s.toml", text);
    let out = dir.path().join("out");
    let mut args = vec![cmd, sc.to_str().unwrap()];
    if cmd != "check" && cmd != "modes" {
        args.extend(["--out", out.to_str().unwrap()]);
    }
    let o = mvis(&args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{cmd}: {err}");
    assert!(err.contains(needle), "{cmd}: {needle:?} not in: {err}");
    let located = err
        .split_once("s.toml:")
        .is_some_and(|(_, r)| r.split(':').take(2).all(|n| n.parse::<usize>().is_ok()))
        || err.contains("TOML parse error at line");
    assert!(located, "{cmd}: no file:line:col in: {err}");
    assert!(!out.join("summary.json").exists());
    err
}

#[test]
fn non_finite_numbers_are_rejected_at_the_toml_boundary_in_every_command() {
    let cases = [
        (
            format!("{BASE}{CMG}[disturbance.gimbal]\ninitial_angle_deg = nan\n"),
            "disturbance.gimbal.initial_angle_deg",
        ),
        (
            format!("{BASE}{CMG}[disturbance.gimbal]\nrate_deg_s = inf\n"),
            "disturbance.gimbal.rate_deg_s",
        ),
        (
            format!("{BASE}{CMG}[disturbance.imbalance]\nstatic_phase_deg = nan\n"),
            "disturbance.imbalance.static_phase_deg",
        ),
        (
            with(BASE, "box_size_m = [0.26", "box_size_m = [nan"),
            "payload.box_size_m[0]",
        ),
        (with(BASE, "stop_hz = 1000.0", "stop_hz = 1e400"), "stop_hz"),
    ];
    for (text, field) in &cases {
        for cmd in ["check", "run", "disturbance"] {
            if cmd == "disturbance" && !text.contains("[disturbance]") {
                continue;
            }
            rejected_at(cmd, text, field);
        }
    }
}

#[test]
fn overflowing_rotor_inputs_are_bounded_not_nan() {
    rejected_at(
        "disturbance",
        &format!("{BASE}{CMG}[disturbance.rotor]\nspeed_rpm = 1e300\n"),
        "disturbance.rotor.speed_rpm",
    );
    rejected_at(
        "check",
        &format!("{BASE}{CMG}[disturbance.rotor]\nspin_axis = [0.0, 0.0, 1e300]\n"),
        "disturbance.rotor.spin_axis",
    );
}

/// Found by the bad-input review: each was accepted with exit 0 and a meaningless result.
#[test]
fn review_findings_meaningless_but_finite_inputs_are_rejected() {
    rejected_at(
        "run",
        &format!("{BASE}[recording]\nexaggeration = 1e300\n"),
        "recording.exaggeration",
    );
    rejected_at(
        "run",
        &format!(
            "{BASE}{CMG}[disturbance.broadband]\nforce_psd_n2_per_hz = 1e-6\nband_hz = [1.0, 1e9]\n"
        ),
        "disturbance.broadband.band_hz",
    );
    rejected_at(
        "disturbance",
        &format!("{BASE}{CMG}[disturbance.gimbal]\nrate_profile = [[0.0, 1e300], [1.0, 1e300]]\n"),
        "disturbance.gimbal.rate_profile",
    );
    rejected_at(
        "check",
        &with(BASE, "title = \"hardening\"", "title = \"a\\u001b[31mRED\""),
        "control characters",
    );
    // c = 1e-300 on a three-parameter strut: the modes failed with "no eigenvalue method
    // converged" (exit 1); the relaxation rate k_b/c is bounded instead.
    rejected_at(
        "modes",
        &with(
            BASE,
            "law = \"dashpot\"\nstiffness_n_per_m = 2.0e4\ndamping_n_s_per_m = 10.0",
            "law = \"three_parameter\"\nstiffness_n_per_m = 2.0e4\nseries_stiffness_n_per_m = 5.0e4\ndamping_n_s_per_m = 1e-300",
        ),
        "strut.damping_n_s_per_m",
    );
}

/// Pins review findings: struts that hold the payload in no useful sense were accepted. A
/// cube edge of 1e-6 m put the struts on three lines (modes at 0.000 Hz, which a study read as
/// a mode frequency); zero stiffness and damping passed `check`, and `mvis modes` then failed
/// on its own summary.json ("dt.steps_per_period is not finite"); a cube edge of 1e-300 m
/// gave "internal: found 0 equator edges".
#[test]
fn struts_that_leave_the_payload_free_are_rejected_at_their_key() {
    let tiny = with(BASE, "cube_edge_m = 0.25", "cube_edge_m = 1e-6");
    for cmd in ["check", "modes", "transmissibility"] {
        rejected_at(
            cmd,
            &tiny,
            "hexapod.cube_edge_m: 1e-6 m is 6.667e-6 times the cut planes' separation 0.15 m",
        );
    }
    // Struts that nearly meet in a point without a cube (a general hexapod whose payload
    // anchors are one point's neighbours): the payload's rotations are held by nothing.
    let general = |spread: f64| {
        let base: Vec<String> = (0..6)
            .map(|i| {
                let t = std::f64::consts::TAU * (i as f64 + 0.5 * (i % 2) as f64) / 6.0;
                format!("[{:.6}, {:.6}, 0.02]", 0.15 * t.cos(), 0.15 * t.sin())
            })
            .collect();
        let top: Vec<String> = (0..6)
            .map(|i| {
                let t = std::f64::consts::TAU * (i as f64 + 0.5) / 6.0;
                format!("[{:e}, {:e}, 0.17]", spread * t.cos(), spread * t.sin())
            })
            .collect();
        with(
            BASE,
            "geometry = \"cubic\"\ncube_edge_m = 0.25\ncube_center_height_m = 0.10\nbase_plane_z_m = 0.02\ntop_plane_z_m = 0.17",
            &format!(
                "geometry = \"explicit\"\nbase_anchors_m = [{}]\npayload_anchors_m = [{}]",
                base.join(", "),
                top.join(", ")
            ),
        )
    };
    rejected_at(
        "check",
        &general(1e-7),
        "hexapod: the struts leave the payload (nearly) free",
    );
    let free = with(
        BASE,
        "stiffness_n_per_m = 2.0e4\ndamping_n_s_per_m = 10.0",
        "stiffness_n_per_m = 0.0\ndamping_n_s_per_m = 0.0",
    );
    for cmd in ["check", "modes"] {
        rejected_at(
            cmd,
            &free,
            "strut.stiffness_n_per_m: the struts leave the payload",
        );
    }
    // A payload far too light for its struts: its modes in round-off (a negative one), the
    // geometry was blamed.
    rejected_at(
        "check",
        &with(BASE, "mass_kg = 24.0", "mass_kg = 1e-300"),
        "payload: the struts leave the payload (nearly) free",
    );
    // A second review: a flat cubic hexapod (cube 250 times its planes' separation, short
    // struts) is a valid design and was refused by an upper bound of 1e2.
    let flat = with(
        &with(BASE, "base_plane_z_m = 0.02", "base_plane_z_m = 0.0995"),
        "top_plane_z_m = 0.17",
        "top_plane_z_m = 0.1005",
    );
    let dir = tempfile::tempdir().unwrap();
    let o = mvis(&[
        "check",
        write(dir.path(), "flat.toml", &flat).to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // One strut without stiffness (an override) is blamed on the struts, naming it.
    let one = format!(
        "{BASE}[[strut.override]]\nindex = 0\nlaw = \"dashpot\"\nstiffness_n_per_m = 0.0\ndamping_n_s_per_m = 10.0\n"
    );
    rejected_at("check", &one, "strut(s) [0] have no static stiffness");
    for edge in ["1e-300", "1e300"] {
        let err = rejected_at(
            "check",
            &with(BASE, "cube_edge_m = 0.25", &format!("cube_edge_m = {edge}")),
            "hexapod.cube_edge_m",
        );
        assert!(!err.contains("internal"), "{err}");
    }
}

/// Pins a bug: an orifice 1000× too small made `modes` list growing modes (ζ = −0.94) and
/// `transmissibility` exit 0; the bulk modulus 1e-9 Pa the same.
#[test]
fn an_ill_conditioned_damper_is_an_analysis_error_not_a_table() {
    let dir = tempfile::tempdir().unwrap();
    for (from, to) in [
        (
            "orifice_diameter_m = 0.00093",
            "orifice_diameter_m = 9.3e-7",
        ),
        ("bulk_modulus_pa = 1.0e8", "bulk_modulus_pa = 1e-9"),
    ] {
        let text = with(&with(BASE, DASHPOT, FLUID), from, to);
        let sc = write(dir.path(), "s.toml", &text);
        for cmd in ["modes", "transmissibility"] {
            let out = dir.path().join(format!("out_{cmd}"));
            let o = mvis(&[cmd, sc.to_str().unwrap(), "--out", out.to_str().unwrap()]);
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(1), "{cmd} {to}: {err}");
            assert!(
                err.contains("grows, which no passive isolator can"),
                "{err}"
            );
            assert!(!out.join("summary.json").exists());
        }
    }
}

#[test]
fn a_line_above_nyquist_at_an_explicit_dt_is_rejected_naming_the_line() {
    // 60,000 rpm: the example harmonics reach 6.1 × 1000 Hz, above the 5 kHz Nyquist of
    // dt = 1e-4 s.
    let text = format!(
        "{}[disturbance]\nkind = \"cmg\"\npreset = \"cmg_example\"\nharmonics_csv = \"{}\"\n[disturbance.rotor]\nspeed_rpm = 60000.0\n",
        with(BASE, "duration_s = 0.5", "duration_s = 0.5\ndt_s = 1e-4"),
        repo_path("models/wheel_harmonics_example.csv").display()
    );
    let err = rejected_at("run", &text, "simulation.dt_s");
    assert!(err.contains("Nyquist") && err.contains("harmonic"), "{err}");
}

#[test]
fn a_run_too_short_to_analyse_is_rejected_not_an_empty_table() {
    let text = format!(
        "{}{CMG}",
        with(BASE, "duration_s = 0.5", "duration_s = 2e-4\ndt_s = 1e-4")
    );
    rejected_at("run", &text, "analysed samples");
}

/// Pins a hang: a time-domain point at 1e-3 Hz costs ∝ 1/f (21.6 s, and far more with
/// max_windows); the bound is known before the sweep starts.
#[test]
fn an_unbounded_stepped_sine_is_rejected_before_it_starts() {
    let text = with(
        BASE,
        "methods = [\"linear\"]\nstart_hz = 1.0\nstop_hz = 1000.0\npoints = 20",
        "methods = [\"time_domain\"]\nfrequencies_hz = [1e-3]",
    );
    for cmd in ["check", "transmissibility"] {
        rejected_at(cmd, &text, "transmissibility.frequencies_hz");
    }
    // A generated grid names start_hz, even when a comment mentions frequencies_hz (the key
    // was picked by searching the file's text for "frequencies_hz").
    let generated = with(
        BASE,
        "methods = [\"linear\"]\nstart_hz = 1.0",
        "# frequencies_hz would list them one by one\nmethods = [\"time_domain\"]\nstart_hz = 1e-4",
    );
    rejected_at("check", &generated, "transmissibility.start_hz");
}

/// Pins a hang: a 1e6 harmonic (a 1e8 Hz line) gave dt = 2.5e-10 s and a 2.5e8 Hz recording;
/// the run is announced and refused before anything is written.
#[test]
fn a_run_that_would_record_without_bound_is_refused_and_its_work_announced() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "{BASE}{CMG}[[disturbance.harmonic]]\nharmonic = 1e6\ncoefficient = 1e-9\nkind = \"radial_force\"\n"
    );
    let sc = write(dir.path(), "s.toml", &text);
    let check = mvis(&["check", sc.to_str().unwrap()]);
    assert!(
        String::from_utf8_lossy(&check.stdout).contains("work: the CMG run is 2.00e9 steps"),
        "{}",
        String::from_utf8_lossy(&check.stdout)
    );
    let out = dir.path().join("out");
    let o = mvis(&["run", sc.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("note: the CMG run is about 2.00e9 steps"),
        "{err}"
    );
    assert!(err.contains("samples a recording may hold"), "{err}");
    assert!(
        !out.exists() || list_dir(&out).is_empty(),
        "{:?}",
        list_dir(&out)
    );
}

#[test]
fn located_errors_name_the_key_and_print_huge_numbers_in_scientific_notation() {
    // The mass, not the inertia.
    rejected_at(
        "check",
        &with(BASE, "mass_kg = 24.0", "mass_kg = 0.0"),
        "payload.mass_kg",
    );
    let err = rejected_at(
        "check",
        &with(BASE, "mass_kg = 24.0", "mass_kg = -1e300"),
        "payload.mass_kg",
    );
    assert!(
        err.contains("-1e300") && !err.contains("000000000000"),
        "{err}"
    );
    // A dt that cannot resolve the model, at its key.
    rejected_at(
        "check",
        &with(BASE, "duration_s = 0.5", "duration_s = 0.5\ndt_s = 0.01"),
        "simulation.dt_s",
    );
    // Type errors and quoted keys, by the TOML parser with their line.
    for (text, needle) in [
        (
            with(BASE, "title = \"hardening\"", "title = 5"),
            "invalid type",
        ),
        (
            with(BASE, "mass_kg = 24.0", "\"mass_kg \" = 24.0"),
            "unknown field `mass_kg `",
        ),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let sc = write(dir.path(), "s.toml", &text);
        let o = mvis(&["check", sc.to_str().unwrap()]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(needle) && err.contains("line"), "{err}");
    }
    // A tiny cube is a user's geometry, not an internal error.
    let dir = tempfile::tempdir().unwrap();
    let sc = write(
        dir.path(),
        "s.toml",
        &with(BASE, "cube_edge_m = 0.25", "cube_edge_m = 1e-9"),
    );
    let o = mvis(&["check", sc.to_str().unwrap()]);
    assert!(!stderr(&o).contains("internal"), "{}", stderr(&o));
    assert_ne!(o.status.code(), Some(101));
}

fn damper_file(extra: &str, name: &str) -> String {
    format!(
        "[damper]\npiston_diameter_m = 0.025\nchamber_length_m = 0.050\norifice_diameter_m = 0.002\norifice_length_m = 0.03\ndensity_kg_m3 = 903.0\nkinematic_viscosity_cst = 700.0\nbulk_modulus_pa = 100e6\n[[case]]\nname = \"{name}\"\namplitude_m = 0.001\nfrequency_hz = 50.0\n{extra}"
    )
}

/// Pins an abort: the documented maxima of `[time_domain]` asked for 1.1 TB; min_cycles 1e8
/// ran for hours; a 300-character case name failed after the whole computation.
#[test]
fn damper_work_memory_and_names_are_bounded_in_validation() {
    rejected_at(
        "damper",
        &damper_file(
            "[time_domain]\nsteps_per_cycle = 1000000\nhistory_cycles = 10000\nhistory_samples_per_cycle = 1000000\n",
            "a",
        ),
        "time_domain.history_cycles",
    );
    rejected_at(
        "damper",
        &damper_file(
            "[time_domain]\nmin_cycles = 100000000\nmax_cycles = 100000000\n",
            "a",
        ),
        "time_domain.max_cycles",
    );
    rejected_at("check", &damper_file("", &"x".repeat(300)), "at most 100");
}

#[test]
fn a_second_writer_into_one_output_folder_is_refused_and_a_stale_lock_taken_over() {
    let dir = tempfile::tempdir().unwrap();
    let sc = write(dir.path(), "s.toml", BASE);
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    let transmissibility = || {
        mvis(&[
            "transmissibility",
            sc.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
    };
    // A live writer: this test process, holding the lock (the operating system's lock on
    // the file; its pid is in it for the message).
    std::fs::write(out.join(".mvis.lock"), format!("{}\n", std::process::id())).unwrap();
    let held = std::fs::File::open(out.join(".mvis.lock")).unwrap();
    held.try_lock().unwrap();
    let o = transmissibility();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("another mvis process") && err.contains(&std::process::id().to_string()),
        "{err}"
    );
    assert!(!out.join("transmissibility.csv").exists());
    // A writer that is gone (it released the lock, and its pid is no process's): taken over,
    // and so is an empty lock file, as a full disk leaves one.
    drop(held);
    for content in ["4000000000\n", ""] {
        std::fs::write(out.join(".mvis.lock"), content).unwrap();
        let o = transmissibility();
        assert!(o.status.success(), "{content:?}: {}", stderr(&o));
        assert!(out.join("summary.json").exists());
        assert!(!out.join(".mvis.lock").exists(), "lock released");
    }
}

/// Pins a leftover: a blocked output name left `bode_force.png.partial.png` behind.
#[test]
fn a_blocked_output_name_leaves_no_partial_file() {
    let dir = tempfile::tempdir().unwrap();
    let sc = write(dir.path(), "s.toml", BASE);
    let out = dir.path().join("out");
    std::fs::create_dir_all(out.join("bode_force.png")).unwrap();
    let o = mvis(&[
        "transmissibility",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_ne!(o.status.code(), Some(0));
    let left: Vec<String> = list_dir(&out)
        .into_iter()
        .filter(|n| n.contains("partial") || n.contains("lock"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

fn urdf_scenario(dir: &Path, urdf: &str) -> PathBuf {
    write(dir, "m.urdf", urdf);
    write(
        dir,
        "s.toml",
        &with(
            &with(
                BASE,
                "mass_kg = 24.0\ncom_m = [0.002, -0.001, 0.10]\ninertia_kg_m2 = [[0.42, 0.008, -0.004], [0.008, 0.45, 0.006], [-0.004, 0.006, 0.36]]\n",
                "urdf = \"m.urdf\"\nlink = \"payload\"\n",
            ),
            "box_size_m = [0.26, 0.26, 0.20]\n",
            "",
        ),
    )
}

const URDF_HEAD: &str = "<?xml version=\"1.0\"?>\n<robot name=\"r\">\n  <link name=\"bus\"/>\n";
const URDF_PAYLOAD: &str = "  <link name=\"payload\">\n    <inertial>\n      <origin xyz=\"0.002 -0.001 0.10\"/>\n      <mass value=\"24.0\"/>\n      <inertia ixx=\"0.42\" ixy=\"0\" ixz=\"0\" iyy=\"0.45\" iyz=\"0\" izz=\"0.36\"/>\n    </inertial>\n  </link>\n  <joint name=\"iso\" type=\"floating\">\n    <parent link=\"bus\"/>\n    <child link=\"payload\"/>\n  </joint>\n";

fn urdf_error(urdf: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let sc = urdf_scenario(dir.path(), urdf);
    let o = mvis(&["check", sc.to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    err
}

/// Pins an abort (stack overflow, exit 134) on a URDF nested 15,000 elements deep, and
/// "No elements found" for a truncated one.
#[test]
fn deep_truncated_and_wrong_urdfs_get_located_errors() {
    let deep = format!(
        "{URDF_HEAD}{}{}{URDF_PAYLOAD}</robot>\n",
        "<a>".repeat(15_000),
        "</a>".repeat(15_000)
    );
    let err = urdf_error(&deep);
    assert!(
        err.contains("m.urdf:4:") && err.contains("nest deeper than 64"),
        "{err}"
    );
    let full = format!("{URDF_HEAD}{URDF_PAYLOAD}</robot>\n");
    let err = urdf_error(&full[..full.len() - 30]);
    assert!(
        err.contains("m.urdf:") && err.contains("truncated"),
        "{err}"
    );
    let zero_mass = full.replace("<mass value=\"24.0\"/>", "<mass value=\"0\"/>");
    let err = urdf_error(&zero_mass);
    assert!(
        err.contains("m.urdf:4:3") && err.contains("payload"),
        "{err}"
    );
    let dangling = full.replace("<parent link=\"bus\"/>", "<parent link=\"nobody\"/>");
    let err = urdf_error(&dangling);
    assert!(
        err.contains("m.urdf:11:3") && err.contains("does not exist"),
        "{err}"
    );
}

/// Pins a slowdown: link resolution was quadratic (40,000 links took 8.75 s); 200,000 links
/// (≈ 220 s at that rate) must finish well inside the 60 s timeout.
#[test]
fn a_urdf_with_200000_links_resolves_in_linear_time() {
    let mut urdf = format!("{URDF_HEAD}{URDF_PAYLOAD}");
    for i in 0..200_000 {
        urdf.push_str(&format!(
            "  <link name=\"l{i}\"/>\n  <joint name=\"j{i}\" type=\"fixed\"><parent link=\"{}\"/><child link=\"l{i}\"/></joint>\n",
            if i == 0 { "bus".to_string() } else { format!("l{}", i - 1) }
        ));
    }
    urdf.push_str("</robot>\n");
    let dir = tempfile::tempdir().unwrap();
    let sc = urdf_scenario(dir.path(), &urdf);
    let o = mvis(&["check", sc.to_str().unwrap(), "--quiet"]);
    // Not killed by the timeout: it ends, one way or the other, with a clean exit code.
    assert!(
        matches!(o.status.code(), Some(0 | 2)),
        "{:?}: {}",
        o.status,
        stderr(&o)
    );
}

/// Pins the replay review's bad-input findings: an empty or repeated channel list was
/// accepted (an empty `run.mcap`), a vanishing magnification was accepted, and one that
/// caps most scene frames said nothing.
#[test]
fn recording_options_that_record_nothing_or_show_nothing_are_rejected_or_warned() {
    rejected_at(
        "run",
        &format!("{BASE}[recording]\nchannels = []\n"),
        "recording.channels: is empty",
    );
    rejected_at(
        "check",
        &format!("{BASE}[recording]\nchannels = [\"poses\", \"struts\", \"poses\"]\n"),
        "recording.channels[2]: \"poses\" is listed twice",
    );
    rejected_at(
        "check",
        &format!("{BASE}[recording]\nexaggeration = 1e-300\n"),
        "recording.exaggeration",
    );
    let dir = tempfile::tempdir().unwrap();
    let sc = write(
        dir.path(),
        "s.toml",
        &format!("{BASE}{CMG}[recording]\nexaggeration = 1e6\n"),
    );
    let o = mvis(&["check", sc.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("above the 3D scene's 0.25 rad cap"),
        "{}",
        stderr(&o)
    );
}

/// Pins a review finding: `check` passed a scenario whose recording `run` refuses (more
/// samples than a recording may hold); it now says so, and a run that records no time series
/// is not refused.
#[test]
fn check_warns_about_a_recording_that_run_would_refuse() {
    let dir = tempfile::tempdir().unwrap();
    let long = with(
        &format!("{BASE}{CMG}"),
        "duration_s = 0.5",
        "duration_s = 6000.0",
    );
    let sc = write(dir.path(), "s.toml", &long);
    let o = mvis(&["check", sc.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("mvis run would refuse to record this"),
        "{}",
        stderr(&o)
    );
    let only = write(
        dir.path(),
        "t.toml",
        &format!("{long}[recording]\nchannels = [\"transmissibility\", \"spectra\"]\n"),
    );
    let o = mvis(&["check", only.to_str().unwrap()]);
    assert!(
        !stderr(&o).contains("would refuse to record"),
        "{}",
        stderr(&o)
    );
}

/// Pins a fuzz finding (case 1662): a base-motion level of 1e9 m made the stepped sine run
/// away, which was reported as bad input without a location. It is bad input, located at the
/// amplitude, and nothing is written.
#[test]
fn a_runaway_stepped_sine_blames_the_excitation_level() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo_path(
        "scenarios/reference/motion_three_parameter_cubic.toml",
    ))
    .unwrap()
    .replace(
        "excitation_amplitudes = [1e-6, 2e-6]",
        "excitation_amplitudes = [1e9, 2e-6]",
    );
    let p = dir.path().join("runaway.toml");
    std::fs::write(&p, &text).unwrap();
    let out = dir.path().join("out");
    let o = Command::new(EXE)
        .args([
            "transmissibility",
            p.to_str().unwrap(),
            "--quiet",
            "--no-mcap",
            "--no-rerun",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let line = text
        .lines()
        .position(|l| l.starts_with("excitation_amplitudes"))
        .unwrap()
        + 1;
    let e = stderr(&o);
    assert!(
        e.contains(&format!("runaway.toml:{line}:"))
            && e.contains("transmissibility.excitation_amplitudes")
            && e.contains("diverged"),
        "{e}"
    );
    assert!(
        list_dir(&out)
            .iter()
            .all(|f| f == ".mvis.lock" || !f.ends_with(".csv")),
        "{:?}",
        list_dir(&out)
    );
}

/// Pins a review finding: a symlink left at `run.mcap.partial` (or `run.rrd.partial`) was
/// followed, so the recording overwrote a file outside the output folder. The temporary
/// files are created fresh.
#[test]
fn a_symlink_at_a_temporary_name_is_replaced_not_followed() {
    let dir = tempfile::tempdir().unwrap();
    let sc = write(dir.path(), "s.toml", &format!("{BASE}{CMG}"));
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    let victim = dir.path().join("victim.txt");
    std::fs::write(&victim, "precious").unwrap();
    for name in ["run.mcap.partial", "run.rrd.partial"] {
        std::os::unix::fs::symlink(&victim, out.join(name)).unwrap();
    }
    let o = mvis(&[
        "run",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    for name in ["run.mcap", "run.rrd"] {
        let m = std::fs::symlink_metadata(out.join(name)).unwrap();
        assert!(m.file_type().is_file(), "{name} is a regular file");
    }
}

/// Pins a review finding: `mvis run --json > summary.json` on a full disk printed "cannot
/// write to stdout" and exited 0, leaving a script an empty file.
#[test]
fn a_failed_write_to_stdout_fails_the_command() {
    let dir = tempfile::tempdir().unwrap();
    let sc = write(dir.path(), "s.toml", BASE);
    let out = dir.path().join("out");
    let o = Command::new(EXE)
        .args(["modes", sc.to_str().unwrap(), "--json", "--out"])
        .arg(&out)
        .stdout(std::fs::File::create("/dev/full").unwrap())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("cannot write to stdout"),
        "{}",
        stderr(&o)
    );
}

/// Pins a review finding: `channels = ["transmissibility"]` without a `[transmissibility]`
/// (or only `"spectra"`) wrote a run.mcap with no messages, without a word.
#[test]
fn recording_channels_that_fill_no_message_are_warned() {
    let dir = tempfile::tempdir().unwrap();
    let no_sweep = BASE.split("[transmissibility]").next().unwrap();
    for (channels, says) in [
        (
            "[\"transmissibility\"]",
            "names \"transmissibility\", but the scenario has no [transmissibility]",
        ),
        ("[\"spectra\"]", "run.mcap holds no messages"),
    ] {
        let sc = write(
            dir.path(),
            "s.toml",
            &format!("{no_sweep}{CMG}[recording]\nchannels = {channels}\n"),
        );
        let o = mvis(&["check", sc.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stderr(&o).contains(says), "{channels}: {}", stderr(&o));
    }
}

/// Pins a review finding: when the disk filled while run.rrd was written, Rerun's file writer
/// stopped, and finishing the file waited for it forever, deaf to SIGINT and SIGTERM. The
/// flush is bounded: the run ends, exit 1, naming run.rrd.
#[test]
fn a_full_disk_under_the_rerun_recording_ends_the_run_instead_of_hanging() {
    let dir = tempfile::tempdir().unwrap();
    // The default design, 1.2 s, a 10-point linear sweep (the reviewer's case: run.rrd
    // reaches the limit while it is written).
    let text = std::fs::read_to_string(repo_path("scenarios/default.toml")).unwrap();
    let text = text
        .replace(
            "\"../models/",
            &format!("\"{}/", repo_path("models").display()),
        )
        .replace("duration_s = 4.0", "duration_s = 1.2")
        .replace("settle_s = 1.0", "settle_s = 0.5")
        .replace("points = 50", "points = 10")
        .replace(
            "methods = [\"linear\", \"time_domain\"]",
            "methods = [\"linear\"]",
        );
    let sc = write(dir.path(), "s.toml", &text);
    let out = dir.path().join("out");
    // Files may not grow past 1500 KiB (EFBIG, with SIGXFSZ ignored).
    let script = format!(
        "trap '' XFSZ; ulimit -f 1500; exec timeout --signal=KILL 150 {EXE} run {} --out {} --quiet",
        sc.display(),
        out.display()
    );
    let o = Command::new("bash").args(["-c", &script]).output().unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("run.rrd") || e.contains("too large"), "{e}");
    let left: Vec<String> = list_dir(&out)
        .into_iter()
        .filter(|n| n.contains("lock"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

/// Pins two leftovers of killed runs: a `.summary.json.mvis-partial-<pid>` (half-written when
/// `mvis campbell` was killed) and a recording's `run.mcap.partial` (after a full disk) were
/// never removed, the second keeping the disk full for every later run. The next run into
/// the folder removes mvis's temporaries of dead processes, and leaves a live process's, a
/// study's (its shards may live on another node) and a user's look-alike files.
#[test]
fn a_killed_runs_temporaries_are_removed_by_the_next_run() {
    let dir = tempfile::tempdir().unwrap();
    let sc = write(dir.path(), "s.toml", BASE);
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    let dead = (900_000..u32::MAX)
        .find(|p| !Path::new(&format!("/proc/{p}")).exists())
        .unwrap();
    let live = std::process::id();
    let kept = [
        format!(".bode_force_fx.svg.mvis-partial-{live}"),
        format!(".bashrc.partial-{dead}"),
        format!(".shard-1-of-2.csv.mvis-partial-{dead}"),
        format!(".study.csv.mvis-partial-{dead}"),
        "notes.partial-1".to_string(),
    ];
    for name in kept.iter().cloned().chain([
        format!(".summary.json.mvis-partial-{dead}"),
        format!(".bode_force.png.mvis-partial-{dead}"),
        "run.mcap.partial".to_string(),
        "run.rrd.partial".to_string(),
    ]) {
        std::fs::write(out.join(name), b"left").unwrap();
    }
    let o = mvis(&[
        "transmissibility",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--no-mcap",
        "--no-rerun",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let left: Vec<String> = list_dir(&out)
        .into_iter()
        .filter(|n| n.contains("partial"))
        .collect();
    let mut kept = kept.to_vec();
    kept.sort();
    assert_eq!(left, kept);
}

/// Pins a folder blocked for good: a lock left by an earlier process that had this
/// process's pid (a run stopped by a second signal, in a container whose runs get the same
/// pids) was taken for a live writer ("another mvis process (pid <its own>)"), and so were
/// that process's temporaries.
#[test]
fn a_lock_left_by_an_earlier_process_of_the_same_pid_is_taken_over() {
    let dir = tempfile::tempdir().unwrap();
    let sc = write(dir.path(), "s.toml", BASE);
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    // The shell writes its pid into the lock and a temporary, then becomes mvis (exec keeps
    // the pid).
    let script = format!(
        "echo $$ > {o}/.mvis.lock && echo x > {o}/.summary.json.mvis-partial-$$ && exec {exe} transmissibility {sc} --out {o} --quiet --no-mcap --no-rerun",
        o = out.display(),
        exe = EXE,
        sc = sc.display()
    );
    let o = Command::new("sh").args(["-c", &script]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let left: Vec<String> = list_dir(&out)
        .into_iter()
        .filter(|n| n.contains("partial") || n.contains("lock"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    assert!(out.join("summary.json").exists());
}

/// Pins mixed results: `mvis campbell` and `mvis disturbance` did not remove their previous
/// outputs, so a run that failed at a figure left its new CSV beside the old summary.json
/// (`"speeds": 3` over a 5-speed campbell.csv), and nothing told them apart. The previous
/// run's files go first, and summary.json comes last.
#[test]
fn a_failed_campbell_or_disturbance_run_leaves_no_previous_summary() {
    let dir = tempfile::tempdir().unwrap();
    let wheel = repo_path("scenarios/wheel/flexible_wheel.toml");
    let hr16 = repo_path("scenarios/disturbance/hr16_wheel.toml");
    for (args, blocker) in [
        (
            vec!["campbell", wheel.to_str().unwrap(), "--points", "3"],
            "campbell.png",
        ),
        (
            vec!["disturbance", hr16.to_str().unwrap()],
            "disturbance_time.svg",
        ),
    ] {
        let out = dir.path().join(args[0]);
        let out_s = out.to_str().unwrap().to_string();
        let run = |extra: &[&str]| {
            let mut a: Vec<&str> = args.clone();
            a.extend(["--out", &out_s, "--quiet"]);
            a.extend(extra);
            mvis(&a)
        };
        let o = run(&[]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(out.join("summary.json").exists());
        std::fs::remove_file(out.join(blocker)).unwrap();
        std::fs::create_dir(out.join(blocker)).unwrap();
        let o = run(&[]);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(stderr(&o).contains(blocker), "{}", stderr(&o));
        assert!(
            !out.join("summary.json").exists(),
            "{}: the previous run's summary.json stayed beside the new files",
            args[0]
        );
        let left: Vec<String> = list_dir(&out)
            .into_iter()
            .filter(|n| n.contains("partial") || n.contains("lock"))
            .collect();
        assert!(left.is_empty(), "{left:?}");
    }
}
