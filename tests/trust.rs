//! Numbers a user can trust (issue: the modal solver, the CMG-run analysis and the headline
//! metrics). Each test pins a wrong or silently missing number that users read, against an
//! independent value: the disturbance definition (C·f_s², U·Ω²), a closed form, or a dense
//! computation.

#![allow(clippy::unwrap_used, missing_docs)]

use std::path::{Path, PathBuf};

use mvis_test_support::{repo_path, run_mvis, stderr, stdout};
use serde_json::Value;

const EXE: &str = env!("CARGO_BIN_EXE_mvis");

/// The default scenario with `edits` (find, replace) applied, written into `dir` with its
/// model paths made absolute.
fn default_with(dir: &Path, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = std::fs::read_to_string(repo_path("scenarios/default.toml")).unwrap();
    let models = repo_path("models");
    text = text.replace("../models", models.to_str().unwrap());
    for (a, b) in edits {
        assert!(text.contains(a), "{a} not in the default scenario");
        text = text.replacen(a, b, 1);
    }
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn json_of(args: &[&str]) -> (std::process::Output, Value) {
    let o = run_mvis(EXE, args);
    let v = serde_json::from_str(&stdout(&o)).unwrap_or(Value::Null);
    (o, v)
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// The default run's summary, and its output folder.
fn default_run_in(extra: &[&str]) -> (Value, tempfile::TempDir) {
    let out = tempfile::tempdir().unwrap();
    let mut args = vec![
        "run",
        "--out",
        out.path().to_str().unwrap(),
        "--json",
        "--quiet",
        "--no-mcap",
        "--no-rerun",
    ];
    args.extend_from_slice(extra);
    let (o, v) = json_of(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    (v, out)
}

fn default_run(extra: &[&str]) -> Value {
    default_run_in(extra).0
}

fn line(v: &Value, f: f64) -> &Value {
    v["cmg_run"]["lines"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| (num(&l["frequency_hz"]) - f).abs() < 1e-6)
        .unwrap_or_else(|| panic!("no line at {f} Hz"))
}

/// Pins the vanishing modes: J_s = 0.035 kg·m² at 6000 rpm made `mvis modes` print an empty
/// table with exit 0 and "steps per period of 0.0 Hz".
#[test]
fn modes_never_vanish_on_the_gyroscopic_default() {
    let dir = tempfile::tempdir().unwrap();
    for js in ["0.035", "0.05", "0.0318309886"] {
        let p = default_with(
            dir.path(),
            "js.toml",
            &[(
                "[disturbance.rotor]\n",
                &format!("[disturbance.rotor]\nspin_inertia_kg_m2 = {js}\n"),
            )],
        );
        let out = dir.path().join("out");
        let (o, v) = json_of(&[
            "modes",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--json",
        ]);
        assert!(o.status.success(), "{js}: {}", stderr(&o));
        assert_eq!(
            v["modes"].as_array().unwrap().len(),
            6,
            "{js}: {}",
            v["modes"]
        );
        assert!(
            num(&v["dt"]["highest_frequency_hz"]) > 1.0,
            "{js}: {}",
            v["dt"]
        );
    }
}

/// Pins phantom modes: with a 500 Pa bulk modulus each strut's relaxation pole −k_h/c is
/// tiny but not zero; counted as "zero" eigenvalues, they made three 0 Hz rigid-body modes
/// (shapes from the smallest directions of a full-rank JᵀJ) and pushed three real rigid
/// modes (3.4 and 6.5 Hz) into the strut list. Zero-frequency modes now need a null space of
/// the static stiffness.
#[test]
fn a_soft_oil_column_gives_no_phantom_zero_frequency_modes() {
    let dir = tempfile::tempdir().unwrap();
    let p = default_with(
        dir.path(),
        "soft.toml",
        &[("bulk_modulus_pa = 1.0e8", "bulk_modulus_pa = 500.0")],
    );
    let out = dir.path().join("out");
    let (o, v) = json_of(&[
        "modes",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 6, "{}", v["modes"]);
    for m in modes {
        // The payload on its parallel springs: 3.4–13.3 Hz, nothing at 0 Hz.
        assert!(num(&m["frequency_hz"]) > 1.0, "{m}");
    }
    // The relaxation poles are strut modes, slow (τ = c/k_h of minutes).
    let slow = v["strut_modes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| num(&m["frequency_hz"]) < 0.01)
        .count();
    assert!(slow >= 5, "{}", v["strut_modes"]);
}

/// The rigid-mount reference carries the CMG's own momentum torque −ḣ (the gimbal output
/// torque, 2 N·m for a 20 N·m·s rotor at 0.1 rad/s): its quasi-static moment equals the
/// isolated one (it was 1.3e-4 N·m against 1.99 N·m), and the 199/200 Hz lines, 1 Hz apart,
/// read their defined amplitudes C·f_s² (they printed 0.0508 N twice).
#[test]
fn cmg_line_table_against_the_disturbance_definition() {
    let (v, out) = default_run_in(&[]);
    let out_dir = out.path().to_path_buf();
    let c = &v["cmg_run"];
    let q = &c["quasi_static"];
    let norm = |a: &Value| -> f64 {
        a.as_array()
            .unwrap()
            .iter()
            .map(|x| num(x).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let (iso, rig) = (norm(&q["moment_n_m"]), norm(&q["rigid_moment_n_m"]));
    // h·ω_g = 20 N·m·s × 0.1 rad/s, averaged over the 0.3 rad the gimbal turns in the
    // record: 2·sinc(0.15) = 1.9925 N·m.
    assert!(
        (rig / 1.9925 - 1.0).abs() < 2e-3,
        "rigid quasi-static {rig}"
    );
    assert!(
        (iso / rig - 1.0).abs() < 1e-2,
        "isolated {iso} vs rigid {rig}"
    );
    // Lines by least squares over the whole record: exact rigid amplitudes C·f_s² (vector
    // amplitudes) at f_s = 100 Hz.
    for (f, amp) in [
        (199.0, 3.2e-6 * 1e4),
        (200.0, 2.8e-6 * 1e4),
        (298.0, 1.1e-6 * 1e4),
        (300.0, 1.5e-6 * 1e4),
        (418.0, 6.0e-7 * 1e4),
        (420.0, 7.0e-7 * 1e4),
    ] {
        let l = line(&v, f);
        let rigid = num(&l["rigid_force_n"]);
        assert!(
            (rigid / amp - 1.0).abs() < 2e-3,
            "{f} Hz: rigid {rigid} vs {amp}"
        );
    }
    // The static imbalance at 100 Hz: U_s·Ω² with U_s = 2e-6 kg·m (a rotating vector).
    let w: f64 = std::f64::consts::TAU * 100.0;
    assert!((num(&line(&v, 100.0)["rigid_force_n"]) / (2e-6 * w * w) - 1.0).abs() < 2e-3);
    assert_eq!(c["line_method"], "least_squares");
    assert!((num(&c["line_resolution_hz"]) - 1.0 / 3.0).abs() < 1e-9);
    // A torque-only line reports no force attenuation (it was leakage: −30.8 dB).
    let t = line(&v, 425.0);
    assert!(
        t["force_attenuation_db"].is_null() && t["rigid_force_n"].is_null(),
        "{t}"
    );
    assert!(t["moment_attenuation_db"].is_number(), "{t}");
    // Bands: the 100 Hz line counts once, in [90, 1000); the low band holds no leakage of
    // the quasi-static gimbal torque (it held 1.78e-2 N·m), and the rigid-mount band RMS is
    // given.
    let bands = c["bands"].as_array().unwrap();
    let low = &bands[0];
    assert!(num(&low["rigid_moment_rms_n_m"]) < 1e-4, "{low}");
    let mid = &bands[1];
    // [10, 90): the 57 Hz line only: a rotating force of amplitude A has RMS A.
    assert!(
        (num(&mid["rigid_force_rms_n"]) / 0.012 - 1.0).abs() < 5e-3,
        "{mid}"
    );
    assert_eq!(num(&mid["lines"]), 1.0);
    // Regime: the steady value, the start-up transient separately.
    assert!(num(&c["peak_orifice_reynolds"]) < 0.1 * num(&c["transient_peak_orifice_reynolds"]));
    // The seed in effect.
    assert_eq!(num(&v["seed"]), 1.0);
    // max_thd over meaningful pairs only (it was 1.95e7, from cross terms at round-off):
    // the largest THD of the rows within 40 dB of their column (same method, input and
    // frequency), recomputed here from the CSV.
    let t = &v["transmissibility"];
    assert_eq!(num(&t["thd_floor_db"]), 40.0);
    let csv = std::fs::read_to_string(out_dir.join("transmissibility.csv")).unwrap();
    let rows: Vec<Vec<String>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .filter(|r: &Vec<String>| r[1] == "time_domain")
        .collect();
    let mut peak = std::collections::HashMap::new();
    for r in &rows {
        let e = peak.entry((r[2].clone(), r[4].clone())).or_insert(0.0f64);
        *e = e.max(r[6].parse::<f64>().unwrap());
    }
    let at = rows
        .iter()
        .filter(|r| r[6].parse::<f64>().unwrap() >= 1e-2 * peak[&(r[2].clone(), r[4].clone())])
        .max_by(|a, b| {
            a[8].parse::<f64>()
                .unwrap()
                .total_cmp(&b[8].parse::<f64>().unwrap())
        })
        .unwrap();
    let want: f64 = at[8].parse().unwrap();
    assert!(
        (num(&t["max_thd"]) - want).abs() <= 1e-12 * want,
        "{} vs {want}",
        t["max_thd"]
    );
    // And where it is (a user read 18 % in a linear regime, not knowing whose it was).
    let w = &t["max_thd_at"];
    assert_eq!(
        (
            w["method"].as_str(),
            w["input"].as_str(),
            w["output"].as_str()
        ),
        (
            Some("time_domain"),
            Some(at[2].as_str()),
            Some(at[3].as_str())
        ),
        "{w}"
    );
    assert_eq!(num(&w["frequency_hz"]), at[4].parse::<f64>().unwrap());
    assert!(want < 1.0, "{want}");
    let regime = v["transmissibility"]["regime"].as_array().unwrap();
    assert!(
        regime.iter().any(|r| r["method"] == "time_domain"),
        "{regime:?}"
    );
}

#[test]
fn seed_override_is_recorded() {
    let v = default_run(&["--seed", "7"]);
    assert_eq!(num(&v["seed"]), 7.0);
    assert_eq!(num(&v["cmg_run"]["seed"]), 7.0);
}

/// Lines closer than the record resolves are warned about, naming them.
#[test]
fn lines_closer_than_the_resolution_are_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let p = default_with(
        dir.path(),
        "short.toml",
        &[
            ("duration_s = 4.0", "duration_s = 1.6"),
            ("settle_s = 1.0", "settle_s = 1.0"),
        ],
    );
    let out = dir.path().join("out");
    let (o, v) = json_of(&[
        "run",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
        "--quiet",
        "--no-mcap",
        "--no-rerun",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let w: Vec<&str> = v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap())
        .collect();
    assert!(
        w.iter().any(|w| w.contains("199.000 and 200.000 Hz")),
        "{w:?}"
    );
}

/// A settle time shorter than four decay times of the least-damped mode is warned about,
/// naming the mode.
#[test]
fn a_short_settle_time_is_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let p = default_with(
        dir.path(),
        "settle.toml",
        &[
            ("settle_s = 1.0", "settle_s = 0.05"),
            ("duration_s = 4.0", "duration_s = 1.0"),
        ],
    );
    let o = run_mvis(EXE, &["check", p.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("shorter than four decay times") && stderr(&o).contains("Hz, ζ ="),
        "{}",
        stderr(&o)
    );
}

/// A run-up has no fixed-frequency line table (it mixed speeds: "+52.7 dB at 19 Hz").
#[test]
fn a_run_up_gives_no_fixed_frequency_line_table() {
    let dir = tempfile::tempdir().unwrap();
    let p = default_with(
        dir.path(),
        "runup.toml",
        &[
            (
                "[disturbance.rotor]\n",
                "[disturbance.rotor]\nramp_from_rpm = 1000.0\nramp_to_rpm = 6000.0\nramp_duration_s = 1.5\n",
            ),
            ("duration_s = 4.0", "duration_s = 2.0"),
        ],
    );
    let out = dir.path().join("out");
    let (o, v) = json_of(&[
        "run",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
        "--quiet",
        "--no-mcap",
        "--no-rerun",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let c = &v["cmg_run"];
    assert_eq!(c["lines"].as_array().unwrap().len(), 0, "{}", c["lines"]);
    assert_eq!(c["line_method"], "none");
    assert!(c["line_table_note"].as_str().unwrap().contains("run-up"));
    // mvis disturbance plots the end speed's lines (it cut at 1.3× the start speed's).
    let (o, d) = json_of(&[
        "disturbance",
        "scenarios/disturbance/cmg_runup.toml",
        "--out",
        dir.path().join("d").to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(d["lines"].as_array().unwrap().len(), 0);
    assert!(
        num(&d["plot_max_frequency_hz"]) >= 1.3 * 6.10 * 100.0 - 1e-6,
        "{}",
        d["plot_max_frequency_hz"]
    );
}

/// One amplitude convention in both commands: the vector amplitude (the HR16 imbalance
/// line reads U_s·Ω² = 1.895 N in both; `mvis run` printed the RSS 0.715 N of the axes for
/// a 0.505 N line).
#[test]
fn disturbance_and_run_use_one_line_amplitude_convention() {
    let dir = tempfile::tempdir().unwrap();
    let p = default_with(
        dir.path(),
        "hr16.toml",
        &[
            ("preset = \"cmg_example\"", "preset = \"hr16_100\""),
            ("harmonics_csv = \"", "# harmonics_csv = \""),
        ],
    );
    let (o, d) = json_of(&[
        "disturbance",
        p.to_str().unwrap(),
        "--out",
        dir.path().join("d").to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let dl = d["lines"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["source"] == "static_imbalance")
        .unwrap()
        .clone();
    let (o, r) = json_of(&[
        "run",
        p.to_str().unwrap(),
        "--out",
        dir.path().join("r").to_str().unwrap(),
        "--json",
        "--quiet",
        "--no-mcap",
        "--no-rerun",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let w: f64 = std::f64::consts::TAU * 100.0;
    let exact = 4.8e-6 * w * w;
    let measured_d = num(&dl["measured_amplitude"]);
    let measured_r = num(&line(&r, 100.0)["rigid_force_n"]);
    assert!(
        (measured_d / exact - 1.0).abs() < 1e-6,
        "{measured_d} vs {exact}"
    );
    assert!(
        (measured_r / exact - 1.0).abs() < 2e-3,
        "{measured_r} vs {exact}"
    );
}

/// Peak and corner of the linear FRF are refined, not read off the grid: five points put
/// the corner at 0.51 Hz instead of 5.27 Hz. Against a dense 4000-point sweep.
#[test]
fn linear_peak_and_corner_are_refined_beyond_the_grid() {
    let dir = tempfile::tempdir().unwrap();
    let get = |points: &str, name: &str| -> Value {
        let p = default_with(
            dir.path(),
            name,
            &[
                (
                    "methods = [\"linear\", \"time_domain\"]",
                    "methods = [\"linear\"]",
                ),
                ("points = 50", &format!("points = {points}")),
            ],
        );
        let (o, v) = json_of(&[
            "transmissibility",
            p.to_str().unwrap(),
            "--out",
            dir.path().join(name).with_extension("").to_str().unwrap(),
            "--json",
            "--quiet",
            "--no-mcap",
            "--no-rerun",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        v
    };
    let coarse = get("5", "coarse.toml");
    let dense = get("4000", "dense.toml");
    let pair = |v: &Value, pair: &str| -> Value {
        v["transmissibility"]["pairs"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| {
                format!(
                    "{}>{}",
                    p["input"].as_str().unwrap(),
                    p["output"].as_str().unwrap()
                ) == pair
            })
            .unwrap()
            .clone()
    };
    for name in ["fz>fz", "mx>mx", "mz>mz"] {
        let (c, d) = (pair(&coarse, name), pair(&dense, name));
        assert_eq!(c["resolution"], "refined");
        let rel = |k: &str| (num(&c[k]) / num(&d[k]) - 1.0).abs();
        assert!(
            (num(&c["peak_db"]) - num(&d["peak_db"])).abs() < 1e-3,
            "{name}: {c} vs {d}"
        );
        assert!(rel("peak_frequency_hz") < 3e-3, "{name}: {c} vs {d}");
        assert!(rel("corner_frequency_hz") < 1e-3, "{name}: {c} vs {d}");
    }
}

/// A gyroscopic whirl mode shows |rx| ≈ |ry| a quarter period apart (it printed pure ry):
/// magnitude and phase per DOF.
#[test]
fn whirl_modes_print_magnitude_and_phase() {
    let out = tempfile::tempdir().unwrap();
    let (o, v) = json_of(&[
        "modes",
        "scenarios/default.toml",
        "--out",
        out.path().to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let modes = v["modes"].as_array().unwrap();
    // The rocking pair split by the rotor: 3.4 and 12.2 Hz.
    for f in [3.388, 12.222] {
        let m = modes
            .iter()
            .find(|m| (num(&m["frequency_hz"]) - f).abs() < 0.01)
            .unwrap();
        let mag: Vec<f64> = m["shape_magnitude"]
            .as_array()
            .unwrap()
            .iter()
            .map(num)
            .collect();
        let ph: Vec<f64> = m["shape_phase_deg"]
            .as_array()
            .unwrap()
            .iter()
            .map(num)
            .collect();
        assert!((mag[3] / mag[4] - 1.0).abs() < 0.1, "{f} Hz: {mag:?}");
        let d = ((ph[3] - ph[4]).abs() - 90.0).abs();
        assert!(d < 5.0, "{f} Hz: phases {ph:?}");
    }
}

/// Contradictory or misplaced inputs are rejected in validation (they passed `check` and
/// failed after the whole CMG run, or did nothing), naming the field.
#[test]
fn contradictions_are_rejected_before_any_run() {
    let dir = tempfile::tempdir().unwrap();
    type Case<'a> = (&'a str, &'a [(&'a str, &'a str)], &'a str);
    let cases: &[Case] = &[
        (
            "free_base_transmissibility.toml",
            &[(
                "[base]\nkind = \"fixed\"",
                "[base]\nkind = \"free\"\nmass_kg = 600.0\ncom_m = [0.0, 0.0, -0.5]\ninertia_kg_m2 = [[100.0, 0.0, 0.0], [0.0, 100.0, 0.0], [0.0, 0.0, 100.0]]",
            )],
            "free-floating bus",
        ),
        (
            "motion_on_fixed.toml",
            &[("kind = \"force\"", "kind = \"motion\"")],
            "needs base.kind = \"prescribed\"",
        ),
        (
            "force_on_prescribed.toml",
            &[("[base]\nkind = \"fixed\"", "[base]\nkind = \"prescribed\"")],
            "needs base.kind = \"fixed\"",
        ),
        (
            "att_outside.toml",
            &[(
                "attenuation_frequencies_hz = [100.0, 200.0]",
                "attenuation_frequencies_hz = [5000.0]",
            )],
            "outside the sweep",
        ),
        (
            "bands_above_nyquist.toml",
            &[(
                "rms_bands_hz = [[1.0, 10.0], [10.0, 90.0], [90.0, 1000.0]]",
                "rms_bands_hz = [[1.0, 1.0e6]]",
            )],
            "Nyquist",
        ),
        (
            "damper_in_isolator.toml",
            &[(
                "[base]\nkind = \"fixed\"",
                "[damper]\npiston_diameter_m = 0.01\n\n[base]\nkind = \"fixed\"",
            )],
            "a scenario file is one kind",
        ),
    ];
    for (name, edits, want) in cases {
        let p = default_with(dir.path(), name, edits);
        let o = run_mvis(EXE, &["check", p.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stdout(&o));
        let e = stderr(&o);
        assert!(e.contains(want), "{name}: {e}");
        assert!(
            e.contains(&format!("{name}:")),
            "{name}: the message names the file: {e}"
        );
    }
    // Keys of another geometry are errors.
    let text = "title = \"t\"\n[payload]\nmass_kg = 20.0\ncom_m = [0.0, 0.0, 0.2]\ninertia_kg_m2 = [[0.3, 0.0, 0.0], [0.0, 0.3, 0.0], [0.0, 0.0, 0.3]]\n[hexapod]\ngeometry = \"general\"\nbase_radius_m = 0.2\ntop_radius_m = 0.15\nbase_half_spacing_deg = 12.0\ntop_half_spacing_deg = 22.0\nheight_m = 0.15\ncube_edge_m = 0.2\n[strut]\nlaw = \"dashpot\"\nstiffness_n_per_m = 2e4\ndamping_n_s_per_m = 50.0\n";
    let p = dir.path().join("mixed_geometry.toml");
    std::fs::write(&p, text).unwrap();
    let o = run_mvis(EXE, &["check", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("hexapod.cube_edge_m") && stderr(&o).contains(":15:"),
        "{}",
        stderr(&o)
    );
    // A file without [payload] but with isolator tables is an isolator scenario missing its
    // payload, not a disturbance scenario with the rest ignored.
    let no_payload = std::fs::read_to_string(repo_path("scenarios/default.toml"))
        .unwrap()
        .replace(
            "[payload]\nurdf = \"../models/cmg_isolator.urdf\"\nlink = \"payload\"\n",
            "",
        );
    let p = dir.path().join("no_payload.toml");
    std::fs::write(&p, no_payload).unwrap();
    for cmd in ["check", "disturbance"] {
        let o = run_mvis(EXE, &[cmd, p.to_str().unwrap(), "--quiet"]);
        assert_eq!(o.status.code(), Some(2), "{cmd}");
        assert!(stderr(&o).contains("payload"), "{cmd}: {}", stderr(&o));
    }
}

/// Values far outside physical ranges are warned about with the likely unit slip.
#[test]
fn implausible_values_are_warned_about_with_the_unit_slip() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&str, &str, &str)] = &[
        (
            "kinematic_viscosity_cst = 1000.0",
            "kinematic_viscosity_cst = 2e-4",
            "m²/s",
        ),
        ("bulk_modulus_pa = 1.0e8", "bulk_modulus_pa = 500.0", "MPa"),
    ];
    for (i, (a, b, want)) in cases.iter().enumerate() {
        let p = default_with(dir.path(), &format!("w{i}.toml"), &[(a, b)]);
        let o = run_mvis(EXE, &["check", p.to_str().unwrap()]);
        assert!(
            stderr(&o).contains(want),
            "{b}: {}{}",
            stdout(&o),
            stderr(&o)
        );
    }
    // A COM 30 m above a 0.2 m hexapod.
    let text = "title = \"t\"\n[payload]\nmass_kg = 20.0\ncom_m = [0.0, 0.0, 30.0]\ninertia_kg_m2 = [[0.3, 0.0, 0.0], [0.0, 0.3, 0.0], [0.0, 0.0, 0.3]]\n[hexapod]\ngeometry = \"cubic\"\ncube_edge_m = 0.2\ncube_center_height_m = 0.1\ntop_plane_z_m = 0.15\n[strut]\nlaw = \"dashpot\"\nstiffness_n_per_m = 2e4\ndamping_n_s_per_m = 50.0\n";
    let p = dir.path().join("com.toml");
    std::fs::write(&p, text).unwrap();
    let o = run_mvis(EXE, &["check", p.to_str().unwrap()]);
    assert!(
        stderr(&o).contains("ten times its size"),
        "{}{}",
        stdout(&o),
        stderr(&o)
    );
}

/// `mvis damper` prints forces with significant digits (`lin F [N] 0.0` for 5.96e-3 N).
#[test]
fn micro_vibration_damper_forces_keep_their_digits() {
    let dir = tempfile::tempdir().unwrap();
    let table4 = std::fs::read_to_string(repo_path("scenarios/paper/table4.toml")).unwrap();
    let damper = table4.split("[[case]]").next().unwrap();
    let p = dir.path().join("micro.toml");
    std::fs::write(
        &p,
        format!("{damper}[[case]]\nname = \"micro\"\namplitude_m = 1e-6\nfrequency_hz = 5.0\n"),
    )
    .unwrap();
    let o = run_mvis(
        EXE,
        &[
            "damper",
            p.to_str().unwrap(),
            "--out",
            dir.path().join("o").to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let row = stdout(&o)
        .lines()
        .find(|l| l.starts_with("micro"))
        .unwrap()
        .to_string();
    let fields: Vec<&str> = row.split_whitespace().collect();
    // Fields: name, f, x0 [mm], roots…, | lin F …: the first after the first "|".
    let bar = fields.iter().position(|f| *f == "|").unwrap();
    let lin_f: f64 = fields[bar + 1].parse().unwrap();
    assert!(lin_f > 0.0 && lin_f < 1.0, "{row}");
    // The equivalent-linear decomposition columns add up to the equivalent-linear force.
    let csv = std::fs::read_to_string(dir.path().join("o/micro.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (e, d, t, total) = (
        col("equivalent_linear_elastic_n"),
        col("equivalent_linear_damping_n"),
        col("equivalent_linear_transient_n"),
        col("entrance_equivalent_linear_force_n"),
    );
    let mut peak: f64 = 0.0;
    let mut worst: f64 = 0.0;
    for l in lines {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        peak = peak.max(v[total].abs());
        worst = worst.max((v[e] + v[d] + v[t] - v[total]).abs());
    }
    assert!(worst <= 1e-9 * peak, "{worst} of {peak}");
}

/// Unsettled stepped-sine points are warned about in summary.json and marked in the CSV.
#[test]
fn unsettled_points_are_in_the_summary_and_the_csv() {
    let dir = tempfile::tempdir().unwrap();
    let p = default_with(
        dir.path(),
        "unsettled.toml",
        &[(
            "points = 50",
            "points = 3\nmax_windows = 2\nsettle_tolerance = 1e-12\ninputs = [\"fz\"]",
        )],
    );
    let out = dir.path().join("o");
    let (o, v) = json_of(&[
        "transmissibility",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
        "--quiet",
        "--no-mcap",
        "--no-rerun",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let w = v["warnings"].as_array().unwrap();
    assert!(
        w.iter()
            .any(|w| w.as_str().unwrap().contains("did not settle")),
        "{w:?}"
    );
    let csv = std::fs::read_to_string(out.join("transmissibility.csv")).unwrap();
    // `settled`, then `stable` last (empty: the stepped sine gives no verdict).
    assert!(csv.lines().next().unwrap().ends_with(",settled,stable"));
    assert!(
        csv.lines()
            .any(|l| l.contains(",time_domain,") && l.ends_with(",false,"))
    );
}
