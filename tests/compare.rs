//! `mvis compare` as a team's CI uses it: it must not fail designs that did not change
//! (round-off rows, frequencies one ulp off, Excel round trips, BOMs) and must not pass files
//! that did (NaN, duplicates, amplitude, THD, extra rows), with a report that names the
//! physical change first.

#![allow(clippy::unwrap_used, missing_docs)]

use std::path::{Path, PathBuf};

use mvis_test_support::{repo_path, run_mvis, stderr, stdout};
use serde_json::Value;

const EXE: &str = env!("CARGO_BIN_EXE_mvis");
const HEADER: &str =
    "kind,method,input,output,frequency_hz,excitation_amplitude,magnitude,phase_deg,thd";

/// The starter design of `mvis init` (a cubic hexapod) with the linear method only, its
/// viscosity replaced, through `mvis transmissibility`.
fn starter_csv(dir: &Path, name: &str, viscosity: &str) -> PathBuf {
    let text = std::fs::read_to_string(repo_path("crates/mvis/src/starter.toml"))
        .unwrap()
        .replace(
            "methods = [\"linear\", \"time_domain\"]",
            "methods = [\"linear\"]",
        )
        .replace(
            "kinematic_viscosity_cst = 1000.0",
            &format!("kinematic_viscosity_cst = {viscosity}"),
        );
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    let out = dir.join(name);
    let o = run_mvis(
        EXE,
        &[
            "transmissibility",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--no-mcap",
            "--no-rerun",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    out.join("transmissibility.csv")
}

fn json(golden: &Path, new: &Path, extra: &[&str]) -> (Option<i32>, Value, String) {
    let mut args = vec![
        "compare",
        golden.to_str().unwrap(),
        new.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    let o = run_mvis(EXE, &args);
    (
        o.status.code(),
        serde_json::from_str(&stdout(&o)).unwrap_or(Value::Null),
        stderr(&o),
    )
}

/// Rewrites every data row of a CSV through `f(columns) -> Option<line>`.
fn rewrite(src: &Path, dst: &Path, mut f: impl FnMut(usize, &mut Vec<String>)) {
    let text = std::fs::read_to_string(src).unwrap();
    let mut out = String::new();
    for (i, l) in text.lines().enumerate() {
        if i == 0 {
            out.push_str(l);
        } else {
            let mut c: Vec<String> = l.split(',').map(str::to_string).collect();
            f(i, &mut c);
            out.push_str(&c.join(","));
        }
        out.push('\n');
    }
    std::fs::write(dst, out).unwrap();
}

/// Pins the round-off swamp: on the starter design, a 5 % viscosity change failed 2364 of
/// 2880 rows and its table was all −6000 dB → −340 dB round-off rows. The physical pairs
/// come first now, and round-off rows are compared on the curve's scale.
#[test]
fn a_viscosity_change_is_reported_on_the_physical_pairs() {
    let dir = tempfile::tempdir().unwrap();
    let a = starter_csv(dir.path(), "a", "1000.0");
    let b = starter_csv(dir.path(), "b", "1050.0");
    // Structural zeros are written as exactly 0 (no −6000 dB rows in a golden).
    let text = std::fs::read_to_string(&a).unwrap();
    let zeros = text
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(6) == Some("0"))
        .count();
    assert!(zeros > 500, "{zeros} structural zeros");
    let (code, v, e) = json(&a, &b, &[]);
    assert_eq!(code, Some(1), "{e}");
    let worst = v["worst"].as_array().unwrap();
    assert!(!worst.is_empty());
    for w in worst.iter().take(10) {
        assert_eq!(w["compared"], "db", "a round-off row heads the report: {w}");
        // Physical rows: the diagonal, and the rocking pairs the rotor's momentum couples;
        // all within 40 dB of unity (the round-off rows were −340 to −6000 dB).
        assert!(w["golden_db"].as_f64().unwrap() > -40.0, "{w}");
        assert!(w["significance"].as_f64().unwrap() > 1.0, "{w}");
    }
    // Pins a review finding: the worst rows were all cross-couplings far below the response
    // (ranked by deviation over tolerance), and the design's own change was in no table.
    // Each diagonal pair's largest change and its peaks are reported apart.
    let diagonal = v["diagonal"].as_array().unwrap();
    assert_eq!(diagonal.len(), 6, "{diagonal:?}");
    for d in diagonal {
        let pair = d["pair"].as_str().unwrap();
        let (i, o) = pair.rsplit(' ').next().unwrap().split_once('→').unwrap();
        assert_eq!(i, o, "{d}");
        assert!(d["delta_db"].as_f64().unwrap().abs() > 1e-3, "{d}");
        assert!(d["golden_peak_db"].as_f64().unwrap() > -40.0, "{d}");
    }
    let n = |k: &str| v[k].as_u64().unwrap();
    assert_eq!(n("compared"), n("compared_db") + n("compared_absolute"));
    assert_eq!(n("phase_skipped"), n("compared_absolute"));
    assert!(n("compared_absolute") > 1000, "{v}");
    // The same design regenerated at another round-off level passes: the rows below the
    // floor move by 1e-13 of their column peak.
    let c = dir.path().join("c.csv");
    let peak: f64 = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(6).unwrap().parse::<f64>().unwrap())
        .fold(0.0, f64::max);
    rewrite(&a, &c, |i, col| {
        let m: f64 = col[6].parse().unwrap();
        if m < 1e-6 * peak {
            col[6] = format!("{}", m + 1e-13 * peak * (1.0 + (i % 7) as f64));
            col[7] = format!("{}", (i * 37 % 360) as f64 - 180.0);
        }
    });
    let (code, v, e) = json(&a, &c, &[]);
    assert_eq!(code, Some(0), "{e}{v}");
}

/// A 0.2 dB change of one physical row fails and heads the table; frequencies moved by one
/// ulp, or through a 15-digit round trip, still match.
#[test]
fn one_changed_row_heads_the_report_and_ulp_shifts_match() {
    let dir = tempfile::tempdir().unwrap();
    let golden = repo_path("tests/golden/fluid_linear_cubic.csv");
    let one = dir.path().join("one.csv");
    // A diagonal row well above the floor.
    let target = std::fs::read_to_string(&golden)
        .unwrap()
        .lines()
        .enumerate()
        .skip(100)
        .find(|(_, l)| {
            let c: Vec<&str> = l.split(',').collect();
            c[2] == c[3]
        })
        .unwrap()
        .0;
    rewrite(&golden, &one, |i, c| {
        if i == target {
            c[6] = format!("{}", c[6].parse::<f64>().unwrap() * 10f64.powf(0.2 / 20.0));
        }
    });
    let line = std::fs::read_to_string(&golden)
        .unwrap()
        .lines()
        .nth(target)
        .unwrap()
        .to_string();
    let (code, v, _) = json(&golden, &one, &[]);
    assert_eq!(code, Some(1));
    assert_eq!(v["failures"], 1);
    let w = &v["worst"][0];
    assert_eq!(w["golden_line"], target + 1, "{w} vs {line}");
    assert!((w["delta_db"].as_f64().unwrap() - 0.2).abs() < 1e-9);
    // One ulp, and Excel's 15 significant digits.
    for (name, f) in [
        (
            "ulp.csv",
            Box::new(|x: f64| f64::from_bits(x.to_bits() + 1)) as Box<dyn Fn(f64) -> f64>,
        ),
        (
            "excel.csv",
            Box::new(|x: f64| format!("{x:.14e}").parse().unwrap()),
        ),
    ] {
        let p = dir.path().join(name);
        rewrite(&golden, &p, |_, c| {
            c[4] = format!("{}", f(c[4].parse().unwrap()));
            c[6] = format!("{}", f(c[6].parse().unwrap()));
        });
        let (code, v, e) = json(&golden, &p, &[]);
        assert_eq!(code, Some(0), "{name}: {e}{}", v["missing"]);
    }
    // A frequency moved beyond the tolerance: missing, with the nearest one named.
    let p = dir.path().join("moved.csv");
    rewrite(&golden, &p, |i, c| {
        if i == 5 {
            c[4] = format!("{}", c[4].parse::<f64>().unwrap() * 1.001);
        }
    });
    let (code, v, _) = json(&golden, &p, &[]);
    assert_eq!(code, Some(1));
    assert_eq!(v["missing_count"], 1);
    assert!(
        v["missing"][0].as_str().unwrap().contains("nearest in new"),
        "{v}"
    );
    assert_eq!(v["extra_count"], 1);
}

/// Non-finite values, duplicates, bad amplitudes and empty goldens are bad input (exit 2,
/// naming the line); they passed or were dropped silently.
#[test]
fn bad_rows_are_bad_input_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let golden = repo_path("tests/golden/dashpot_cubic.csv");
    type Edit = Box<dyn Fn(usize, &mut Vec<String>)>;
    let cases: Vec<(&str, Edit, &str)> = vec![
        (
            "nan_phase.csv",
            Box::new(|_, c: &mut Vec<String>| c[7] = "NaN".into()),
            "line 2",
        ),
        (
            "inf_mag.csv",
            Box::new(|i, c: &mut Vec<String>| {
                if i == 3 {
                    c[6] = "inf".into()
                }
            }),
            "line 4",
        ),
        (
            "abc_amp.csv",
            Box::new(|i, c: &mut Vec<String>| {
                if i == 9 {
                    c[5] = "abc".into()
                }
            }),
            "line 10",
        ),
        (
            "bad_kind.csv",
            Box::new(|i, c: &mut Vec<String>| {
                if i == 2 {
                    c[0] = "forse".into()
                }
            }),
            "line 3",
        ),
        (
            "bad_axis.csv",
            Box::new(|i, c: &mut Vec<String>| {
                if i == 4 {
                    c[2] = "qq".into()
                }
            }),
            "line 5",
        ),
        (
            "negative_thd.csv",
            Box::new(|i, c: &mut Vec<String>| {
                if i == 6 {
                    c[8] = "-0.5".into()
                }
            }),
            "line 7",
        ),
        (
            "bad_settled.csv",
            Box::new(|i, c: &mut Vec<String>| {
                if i == 7 {
                    c[9] = "maybe".into()
                }
            }),
            "line 8",
        ),
    ];
    for (name, f, want) in cases {
        let p = dir.path().join(name);
        rewrite(&golden, &p, f);
        for (g, n) in [(&golden, &p), (&p, &golden)] {
            let (code, _, e) = json(g, n, &[]);
            assert_eq!(code, Some(2), "{name}: {e}");
            assert!(e.contains(want) && e.contains(name), "{name}: {e}");
        }
    }
    // Two all-NaN files do not pass against each other.
    let nan = dir.path().join("nan.csv");
    rewrite(&golden, &nan, |_, c| c[6] = "NaN".into());
    assert_eq!(json(&nan, &nan, &[]).0, Some(2));
    // Duplicates: a +20 dB wrong duplicate first.
    let text = std::fs::read_to_string(&golden).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut bad = lines[5].split(',').map(str::to_string).collect::<Vec<_>>();
    bad[6] = format!("{}", bad[6].parse::<f64>().unwrap() * 10.0);
    lines.insert(5, bad.join(","));
    let dup = dir.path().join("dup.csv");
    std::fs::write(&dup, lines.join("\n")).unwrap();
    for (g, n) in [(&golden, &dup), (&dup, &golden)] {
        let (code, _, e) = json(g, n, &[]);
        assert_eq!(code, Some(2), "{e}");
        assert!(
            e.contains("duplicate row") && e.contains("line 6") && e.contains("line 7"),
            "{e}"
        );
    }
    // Pins a silent pass: a new row that did not settle (`settled` false) is no steady
    // response; the comparison fails on it and names it.
    let unsettled = dir.path().join("unsettled.csv");
    rewrite(&golden, &unsettled, |i, c| {
        if i == 3 {
            c[9] = "false".into()
        }
    });
    let (code, v, e) = json(&golden, &unsettled, &[]);
    assert_eq!(code, Some(1), "{e}");
    assert_eq!(v["unsettled_count"], 1, "{v}");
    assert!(
        v["unsettled"][0].as_str().unwrap().contains("line 4"),
        "{v}"
    );
    // A golden with a header only.
    let empty = dir.path().join("empty.csv");
    std::fs::write(&empty, format!("{HEADER}\n")).unwrap();
    let (code, _, e) = json(&empty, &golden, &[]);
    assert_eq!(code, Some(2));
    assert!(e.contains("no data rows"), "{e}");
}

/// The amplitude is part of a row's key, THD is compared, and extra rows are listed (and
/// fail with --strict).
#[test]
fn amplitude_thd_and_extra_rows_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let golden = repo_path("tests/golden/default.csv");
    // 1 N → 50 N: every row is missing (and extra), never silently compared.
    let p = dir.path().join("amp.csv");
    rewrite(&golden, &p, |_, c| c[5] = "50".into());
    let (code, v, _) = json(&golden, &p, &[]);
    assert_eq!(code, Some(1));
    assert_eq!(v["compared"], 0);
    assert!(v["missing_count"].as_u64().unwrap() > 1000);
    // JSON lists are capped, the counts are not.
    assert_eq!(v["missing"].as_array().unwrap().len(), 100);
    assert_eq!(v["extra"].as_array().unwrap().len(), 100);
    // THD ×100 on the time-domain rows.
    let p = dir.path().join("thd.csv");
    rewrite(&golden, &p, |_, c| {
        if c[1] == "time_domain" {
            c[8] = format!("{}", (c[8].parse::<f64>().unwrap() * 100.0).max(0.05));
        }
    });
    let (code, v, _) = json(
        &golden,
        &p,
        &["--tolerance-db", "0.01", "--tolerance-deg", "0.1"],
    );
    assert_eq!(code, Some(1));
    assert!(
        v["worst"][0]["delta_thd"].as_f64().unwrap().abs() > 0.01,
        "{}",
        v["worst"][0]
    );
    // An extra pair: listed; passes without --strict, fails with it.
    let text = std::fs::read_to_string(&golden).unwrap();
    let p = dir.path().join("extra.csv");
    std::fs::write(
        &p,
        format!("{text}force,linear,fx,fx,1234.5,1,0.001,-170,0,true\n"),
    )
    .unwrap();
    let (code, v, _) = json(&golden, &p, &[]);
    assert_eq!(code, Some(0), "{v}");
    assert_eq!(v["extra_count"], 1);
    let (code, _, _) = json(&golden, &p, &["--strict"]);
    assert_eq!(code, Some(1));
    // Force against motion: "kinds differ", not thousands of missing lines.
    let motion = dir.path().join("motion.csv");
    rewrite(&golden, &motion, |_, c| {
        c[0] = "motion".into();
        let axes = ["fx", "fy", "fz", "mx", "my", "mz"];
        let names = ["x", "y", "z", "rx", "ry", "rz"];
        for k in [2, 3] {
            let i = axes.iter().position(|a| *a == c[k]).unwrap();
            c[k] = names[i].into();
        }
    });
    let o = run_mvis(
        EXE,
        &[
            "compare",
            golden.to_str().unwrap(),
            motion.to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(stdout(&o).contains("kinds differ"), "{}", stdout(&o));
}

/// Pins two review findings. A file compared with itself reported Δ THD = 4.7e-7 (the golden
/// THD was kept in single precision), so identical files did not give zero. And THD was
/// compared down to the 80 dB floor, where a stepped sine's THD is its fit's noise over a
/// tiny fundamental: THD changes of cross-couplings 75 dB down headed the report, ahead of
/// the design's own change. THD is now compared within `--thd-floor-db` (40 dB, the rule of
/// summary.json's `max_thd`) of the input's largest output at the row's frequency.
#[test]
fn a_file_compared_with_itself_gives_zero_and_deep_thd_is_not_compared() {
    let golden = repo_path("tests/golden/default.csv");
    // The time-domain diagonal rows alone, whose THD is not 0 and is compared (the 100 rows
    // the report keeps would otherwise be linear ones).
    let text = std::fs::read_to_string(&golden).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let td = dir.path().join("time_domain.csv");
    let rows: Vec<&str> = text
        .lines()
        .enumerate()
        .filter(|(i, l)| {
            let c: Vec<&str> = l.split(',').collect();
            *i == 0 || (c[1] == "time_domain" && c[2] == c[3])
        })
        .map(|(_, l)| l)
        .collect();
    std::fs::write(&td, rows.join("\n") + "\n").unwrap();
    let (code, v, e) = json(&td, &td, &[]);
    assert_eq!(code, Some(0), "{e}");
    let worst = v["worst"].as_array().unwrap();
    let with_thd = worst
        .iter()
        .filter(|w| w["compared"] == "db" && w["golden_db"].as_f64().unwrap() > -40.0)
        .count();
    assert_eq!(with_thd, 100, "rows with THD compared");
    for d in v["diagonal"].as_array().unwrap() {
        assert_eq!(d["delta_db"].as_f64(), Some(0.0), "{d}");
        assert_eq!(d["golden_peak_db"], d["new_peak_db"], "{d}");
    }
    for w in worst {
        assert_eq!(w["significance"].as_f64(), Some(0.0), "{w}");
        assert_eq!(w["delta_thd"].as_f64(), Some(0.0), "{w}");
        assert_eq!(w["delta_db"].as_f64(), Some(0.0), "{w}");
    }
    // Column peaks (kind, method, input, amplitude; the magnitude floor's) and the largest
    // output at each frequency (the THD floor's), then THD + 0.5 on the rows more than
    // 40 dB below the latter and less than 80 dB below the former.
    let col = |c: &[&str]| format!("{},{},{},{}", c[0], c[1], c[2], c[5]);
    let here = |c: &[&str]| format!("{},{}", col(c), c[4]);
    let mut peak = std::collections::HashMap::<String, f64>::new();
    for l in text.lines().skip(1) {
        let c: Vec<&str> = l.split(',').collect();
        let m: f64 = c[6].parse().unwrap();
        for k in [col(&c), here(&c)] {
            let e = peak.entry(k).or_insert(0.0);
            *e = e.max(m);
        }
    }
    let p = dir.path().join("deep_thd.csv");
    let mut changed = 0;
    rewrite(&golden, &p, |_, c| {
        let m: f64 = c[6].parse().unwrap();
        let c_ref: Vec<&str> = c.iter().map(String::as_str).collect();
        let (r_col, r_here) = (m / peak[&col(&c_ref)], m / peak[&here(&c_ref)]);
        if c[1] == "time_domain" && r_here < 1e-2 && r_col > 1e-4 {
            c[8] = format!("{}", c[8].parse::<f64>().unwrap() + 0.5);
            changed += 1;
        }
    });
    assert!(changed > 20, "{changed} deep rows");
    let (code, v, e) = json(&golden, &p, &[]);
    assert_eq!(code, Some(0), "{e}{}", v["worst"][0]);
    // Every such row, of either method (the linear rows' THD is 0 on both sides).
    let skipped = v["thd_skipped"].as_u64().unwrap();
    assert!(skipped >= changed, "{skipped} skipped, {changed} changed");
    assert_eq!(v["thd_floor_db"].as_f64(), Some(40.0));
    // Down to 80 dB they are compared again, and fail.
    let (code, v, _) = json(&golden, &p, &["--thd-floor-db", "80"]);
    assert_eq!(code, Some(1));
    assert_eq!(v["failures"].as_u64(), Some(changed), "{}", v["failures"]);
    assert_eq!(v["thd_skipped"].as_u64(), Some(0));
}

/// Pins a review finding: a golden holding harmonic balance's unstable branch (`stable =
/// false`) or a failed point (no numbers) could never pass, not even against itself: every
/// such row of the new file failed as "unsettled". A row now fails when its status differs
/// from the golden's (either way), and is compared on its numbers when it is the same.
#[test]
fn a_golden_with_unstable_or_failed_points_passes_against_itself() {
    let golden = repo_path("tests/golden/default.csv");
    let dir = tempfile::tempdir().unwrap();
    // A `stable` column; line 11 unstable, line 21 failed (no numbers).
    let with_status = |name: &str, unstable: &[usize], failed: &[usize]| {
        let text = std::fs::read_to_string(&golden).unwrap();
        let mut out = String::new();
        for (i, l) in text.lines().enumerate() {
            let line = i + 1;
            if i == 0 {
                out.push_str(&format!("{l},stable\n"));
                continue;
            }
            let mut c: Vec<String> = l.split(',').map(str::to_string).collect();
            if failed.contains(&line) {
                for k in 6..9 {
                    c[k].clear();
                }
                c[9] = "false".into();
                c.push(String::new());
            } else {
                c.push((!unstable.contains(&line)).to_string());
            }
            out.push_str(&c.join(","));
            out.push('\n');
        }
        let p = dir.path().join(name);
        std::fs::write(&p, out).unwrap();
        p
    };
    let plain = with_status("plain.csv", &[], &[]);
    let marked = with_status("marked.csv", &[11], &[21]);
    let (code, v, e) = json(&marked, &marked, &[]);
    assert_eq!(code, Some(0), "{e}{}", v["unsettled"]);
    assert_eq!(v["status_changed"], 0);
    assert_eq!(v["unsettled_count"], 0);
    // Stable where the golden was unstable, numbers where it had none: both fail.
    let (code, v, _) = json(&marked, &plain, &[]);
    assert_eq!(code, Some(1));
    assert_eq!(v["status_changed"], 2);
    assert_eq!(v["failures"], 2);
    let worst = v["worst"].as_array().unwrap();
    let by_line = |n: u64| {
        worst
            .iter()
            .find(|w| w["golden_line"].as_u64() == Some(n))
            .unwrap()
    };
    assert_eq!(by_line(11)["compared"], "status");
    assert_eq!(by_line(11)["golden_status"], "unstable");
    assert_eq!(by_line(11)["new_status"], "settled");
    assert_eq!(by_line(21)["golden_status"], "failed (no numbers)");
    assert_eq!(by_line(21)["golden_db"], Value::Null);
    assert_eq!(by_line(21)["delta_db"], Value::Null);
    // The other way: the new file's unstable and failed rows are named as such.
    let (code, v, _) = json(&plain, &marked, &[]);
    assert_eq!(code, Some(1));
    assert_eq!(v["unsettled_count"], 2);
    let listed = v["unsettled"].to_string();
    assert!(
        listed.contains("(line 11): unstable, settled in the golden")
            && listed.contains("(line 21): failed (no numbers), settled in the golden"),
        "{listed}"
    );
    let o = run_mvis(
        EXE,
        &["compare", plain.to_str().unwrap(), marked.to_str().unwrap()],
    );
    let table = stdout(&o);
    assert!(
        table.contains("2 by their status (2 changed, 0 failed in both)")
            && table.contains("(golden settled, new unstable)")
            && table.contains("(golden settled, new failed (no numbers))"),
        "{table}"
    );
}

/// Excel's byte-order mark is accepted, CR-only line endings are named, spaces around text
/// fields are trimmed.
#[test]
fn byte_order_marks_line_endings_and_spaces() {
    let dir = tempfile::tempdir().unwrap();
    let golden = repo_path("tests/golden/dashpot_cubic.csv");
    let text = std::fs::read_to_string(&golden).unwrap();
    let bom = dir.path().join("bom.csv");
    std::fs::write(&bom, format!("\u{feff}{text}")).unwrap();
    assert_eq!(json(&golden, &bom, &[]).0, Some(0));
    let cr = dir.path().join("cr.csv");
    std::fs::write(&cr, text.replace('\n', "\r")).unwrap();
    let (code, _, e) = json(&golden, &cr, &[]);
    assert_eq!(code, Some(2));
    assert!(e.contains("carriage return"), "{e}");
    let spaces = dir.path().join("spaces.csv");
    rewrite(&golden, &spaces, |_, c| {
        for k in 0..4 {
            c[k] = format!(" {} ", c[k]);
        }
    });
    assert_eq!(json(&golden, &spaces, &[]).0, Some(0));
}

/// Tolerances: negative values reach the real message, infinities are rejected, the help
/// states the range and lists only the flags that apply.
#[test]
fn tolerance_flags_are_validated_and_help_lists_only_what_applies() {
    let g = repo_path("tests/golden/dashpot_cubic.csv");
    let g = g.to_str().unwrap();
    for (flag, v) in [
        ("--tolerance-db", "-0.1"),
        ("--tolerance-db", "inf"),
        ("--tolerance-db", "1e999"),
        ("--tolerance-deg", "0"),
        ("--floor-db", "NaN"),
    ] {
        let o = run_mvis(EXE, &["compare", g, g, flag, v]);
        assert_eq!(o.status.code(), Some(2), "{flag} {v}");
        assert!(
            stderr(&o).contains("must be finite and in"),
            "{flag} {v}: {}",
            stderr(&o)
        );
    }
    let help = stdout(&run_mvis(EXE, &["compare", "--help"]));
    assert!(
        help.contains("(0, 60]") && !help.contains("--threads") && !help.contains("--seed"),
        "{help}"
    );
    for cmd in ["init", "check", "modes"] {
        let help = stdout(&run_mvis(EXE, &[cmd, "--help"]));
        assert!(
            !help.contains("--threads") && !help.contains("--seed"),
            "{cmd}: {help}"
        );
    }
    assert!(stdout(&run_mvis(EXE, &["run", "--help"])).contains("--seed"));
}

/// A closed stdout ends the output quietly (it panicked with exit 101).
#[test]
fn a_closed_stdout_is_not_a_crash() {
    let g = repo_path("tests/golden/default.csv");
    let mut child = std::process::Command::new(EXE)
        .args([
            "compare",
            g.to_str().unwrap(),
            g.to_str().unwrap(),
            "--json",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Close our end of the pipe before the child writes its (large) JSON.
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
}
