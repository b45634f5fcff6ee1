//! `mvis modes` end to end: the summary.json contract, URDF against inline models, and the
//! error corpus in `tests/corpus/` (each bad scenario or URDF gives its stated message).

#![allow(clippy::unwrap_used, missing_docs)]

use mvis_test_support::{repo_path, run_mvis, stderr, stdout};
use serde_json::Value;

const EXE: &str = env!("CARGO_BIN_EXE_mvis");

fn modes_json(scenario: &str) -> Value {
    let dir = tempfile::tempdir().unwrap();
    let o = run_mvis(
        EXE,
        &[
            "modes",
            scenario,
            "--json",
            "--quiet",
            "--out",
            dir.path().to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let on_disk: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(v, on_disk);
    v
}

#[test]
fn summary_json_contract() {
    let v = modes_json("scenarios/hexapod/cubic_dashpot.toml");
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 6);
    let mut last = 0.0;
    for m in modes {
        let f = m["frequency_hz"].as_f64().unwrap();
        assert!(f >= last, "sorted by frequency");
        last = f;
        assert!(m["damping_ratio"].as_f64().unwrap() > 0.0);
        assert_eq!(m["shape"].as_array().unwrap().len(), 6);
    }
    let k = v["stiffness_matrix_about_com"].as_array().unwrap();
    assert_eq!(k.len(), 6);
    assert!(k.iter().all(|r| r.as_array().unwrap().len() == 6));
    // Cubic with k = 2e4 N/m per strut: 2k = 4e4 N/m on each translation axis.
    for i in 0..3 {
        assert!((k[i][i].as_f64().unwrap() / 4.0e4 - 1.0).abs() < 1e-9);
    }
    assert!(
        v["strut_modes"].as_array().unwrap().is_empty(),
        "dashpot struts have no internal modes"
    );
}

#[test]
fn urdf_model_equals_the_same_model_written_inline() {
    // models/cmg_isolator.urdf holds the inline payload of cubic_dashpot.toml and the anchors
    // of its cubic generator: the modes must agree to rounding of the URDF's 6 decimals.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo_path("scenarios/hexapod/cubic_dashpot.toml"))
        .unwrap()
        .replace(
            "mass_kg = 24.0\ncom_m = [0.002, -0.001, 0.10]\ninertia_kg_m2 = [[0.42, 0.008, -0.004], [0.008, 0.45, 0.006], [-0.004, 0.006, 0.36]]",
            &format!("urdf = \"{}\"\nlink = \"payload\"", repo_path("models/cmg_isolator.urdf").display()),
        )
        .replace("geometry = \"cubic\"", "geometry = \"urdf\"\n# cube_edge_m etc. below are unused");
    let text = text
        .lines()
        .filter(|l| {
            !l.starts_with("cube_")
                && !l.starts_with("base_plane")
                && !l.starts_with("top_plane")
                && !l.starts_with("box_size")
        })
        .collect::<Vec<_>>()
        .join("\n");
    let p = dir.path().join("urdf_version.toml");
    std::fs::write(&p, text).unwrap();
    let a = modes_json("scenarios/hexapod/cubic_dashpot.toml");
    let b = modes_json(p.to_str().unwrap());
    for (x, y) in a["modes"]
        .as_array()
        .unwrap()
        .iter()
        .zip(b["modes"].as_array().unwrap())
    {
        let (fx, fy) = (
            x["frequency_hz"].as_f64().unwrap(),
            y["frequency_hz"].as_f64().unwrap(),
        );
        assert!((fx / fy - 1.0).abs() < 1e-5, "{fx} vs {fy}");
    }
    assert_eq!(b["payload_mass_kg"], 24.0);
}

#[test]
fn fluid_struts_report_their_internal_modes_separately() {
    let v = modes_json("scenarios/hexapod/cmg_urdf_fluid.toml");
    assert_eq!(v["modes"].as_array().unwrap().len(), 6);
    let strut = v["strut_modes"].as_array().unwrap();
    // Two states per fluid strut: one oscillatory oil-column pair each.
    assert_eq!(strut.len(), 6, "{strut:?}");
    let fmax_rigid = v["modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["frequency_hz"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert!(
        strut
            .iter()
            .all(|m| m["frequency_hz"].as_f64().unwrap() > 10.0 * fmax_rigid)
    );
}

/// Pins a review finding: the dt line said "200 steps per period of the 35.2 Hz mode", and
/// the six rigid-body modes stop at 28.1 Hz: the limiting pole is a strut mode (ζ = 0.9995),
/// said so now.
#[test]
fn a_strut_mode_that_limits_the_step_is_named_as_one() {
    let o = run_mvis(EXE, &["check", "scenarios/default.toml"]);
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        text.contains("200 steps per period of the 35.2 Hz strut mode with ζ = 0.9995"),
        "{text}"
    );
}

#[test]
fn error_corpus_gives_clear_messages() {
    let cases: &[(&str, &[&str])] = &[
        (
            "urdf_missing_file.toml",
            &[
                "urdf_missing_file.toml",
                "payload.urdf",
                "does_not_exist.urdf",
                "does not exist",
            ],
        ),
        (
            "urdf_missing_link.toml",
            &[
                "cmg_isolator.urdf",
                "<link name=\"cmg\">",
                "no such link",
                "payload",
            ],
        ),
        (
            "urdf_missing_inertial.toml",
            &["missing_inertial.urdf", "<inertial>", "missing <inertial>"],
        ),
        (
            "urdf_not_positive_definite.toml",
            &[
                "not_positive_definite.urdf",
                "<inertia>",
                "not positive definite",
            ],
        ),
        ("urdf_malformed.toml", &["malformed.urdf", "malformed URDF"]),
        (
            "urdf_missing_anchor.toml",
            &["missing_anchor.urdf", "base_anchor_0", "no such link"],
        ),
        (
            "unknown_key.toml",
            &["unknown_key.toml", "unknown field `damping`", "line"],
        ),
        ("unknown_law.toml", &["strut.law", "viscoelastic"]),
        (
            "missing_stiffness.toml",
            &["strut.stiffness_n_per_m", "required"],
        ),
        (
            "negative_damping.toml",
            &["strut.damping_n_s_per_m", "non-negative"],
        ),
        (
            "override_index.toml",
            // Physical errors carry the line and column of the value (TOML spans).
            &[
                "override_index.toml:28:9: strut.override[0].index",
                "0 to 5",
            ],
        ),
        ("fluid_without_damper.toml", &["strut.damper", "required"]),
        (
            "negative_viscosity.toml",
            &[
                "negative_viscosity.toml:33:27: strut.damper.kinematic_viscosity_cst: -100:",
                "strictly positive",
            ],
        ),
        (
            "dt_too_large.toml",
            &[
                "dt_too_large.toml:24:8: simulation.dt_s: 0.02 s",
                "cannot resolve",
                "use dt_s ≤",
            ],
        ),
        (
            "inline_not_positive_definite.toml",
            &["payload.inertia_kg_m2", "positive definite"],
        ),
        (
            "cubic_missing_edge.toml",
            // A missing key: the line of the table that should hold it.
            &[
                "cubic_missing_edge.toml:11:1: hexapod.cube_edge_m",
                "required",
            ],
        ),
        ("bad_geometry_name.toml", &["hexapod.geometry", "octopod"]),
        (
            "explicit_five_anchors.toml",
            &["hexapod.base_anchors_m", "exactly 6"],
        ),
    ];
    let dir = repo_path("tests/corpus/isolator");
    let listed: std::collections::BTreeSet<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        listed.len(),
        cases.len(),
        "every corpus file has an expectation"
    );
    for (file, needles) in cases {
        let path = dir.join(file);
        let o = run_mvis(EXE, &["modes", path.to_str().unwrap()]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{file}: exit code; {err}");
        assert!(!err.contains("panicked"), "{file}: {err}");
        for n in *needles {
            assert!(err.contains(n), "{file}: message lacks {n:?}:\n{err}");
        }
    }
}

#[test]
fn free_bus_has_twelve_rigid_modes_six_at_zero() {
    let v = modes_json("scenarios/hexapod/cmg_free_bus.toml");
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 12);
    let zero = modes
        .iter()
        .filter(|m| m["frequency_hz"].as_f64().unwrap() < 1e-3)
        .count();
    assert_eq!(zero, 6);
    assert!(
        modes
            .iter()
            .all(|m| m["base_shape"].as_array().map(|a| a.len()) == Some(6))
    );
    // Against the fixed-base case: the elastic modes rise by the payload/bus reduced mass.
    let fixed = modes_json("scenarios/hexapod/cmg_urdf_fluid.toml");
    let f_fixed: Vec<f64> = fixed["modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["frequency_hz"].as_f64().unwrap())
        .collect();
    let f_free: Vec<f64> = modes
        .iter()
        .map(|m| m["frequency_hz"].as_f64().unwrap())
        .filter(|f| *f > 1e-3)
        .collect();
    for (a, b) in f_free.iter().zip(&f_fixed) {
        // Interlacing: freeing the base can only raise the k-th elastic frequency.
        assert!(*a >= b * (1.0 - 1e-6) && *a < b * 1.1, "{a} vs {b}");
    }
}
