//! `mvis compare`: a transmissibility regression check of a new CSV against a golden one.

use std::path::Path;

use crate::run::sig;
use crate::{Cli, Failure};

/// The flags of `mvis compare`.
pub struct CompareFlags {
    /// \[dB\].
    pub tolerance_db: f64,
    /// \[deg\].
    pub tolerance_deg: f64,
    /// Absolute.
    pub tolerance_thd: f64,
    /// \[dB\].
    pub floor_db: f64,
    /// \[dB\].
    pub thd_floor_db: f64,
    /// Relative.
    pub frequency_tolerance: f64,
    /// Fail on extra rows.
    pub strict: bool,
}

fn check_range(flag: &str, v: f64, lo: f64, hi: f64, lo_open: bool) -> Result<(), Failure> {
    let ok = v.is_finite() && if lo_open { v > lo } else { v >= lo } && v <= hi;
    if !ok {
        return Err(Failure::bad_input(anyhow::anyhow!(
            "--{flag} {v}: must be finite and in {}{lo}, {hi}]",
            if lo_open { "(" } else { "[" }
        )));
    }
    Ok(())
}

pub fn compare(
    cli: &Cli,
    golden: &Path,
    new: &Path,
    f: &CompareFlags,
    json: bool,
) -> Result<(), Failure> {
    check_range("tolerance-db", f.tolerance_db, 0.0, 60.0, true)?;
    check_range("tolerance-deg", f.tolerance_deg, 0.0, 180.0, true)?;
    check_range("tolerance-thd", f.tolerance_thd, 0.0, 10.0, true)?;
    check_range("floor-db", f.floor_db, 0.0, 400.0, true)?;
    check_range("thd-floor-db", f.thd_floor_db, 0.0, 400.0, true)?;
    check_range(
        "frequency-tolerance",
        f.frequency_tolerance,
        0.0,
        1e-3,
        false,
    )?;
    let opts = mvis_report::compare::CompareOptions {
        tolerance_db: f.tolerance_db,
        tolerance_deg: f.tolerance_deg,
        tolerance_thd: f.tolerance_thd,
        floor_db: f.floor_db,
        thd_floor_db: f.thd_floor_db,
        match_tolerance: f.frequency_tolerance,
        strict: f.strict,
        keep_worst: 100,
    };
    let c = mvis_report::compare::compare(golden, new, &opts).map_err(Failure::bad_input)?;
    if json {
        let v = serde_json::json!({
            "command": "compare", "golden": golden.display().to_string(), "new": new.display().to_string(),
            "tolerance_db": f.tolerance_db, "tolerance_deg": f.tolerance_deg, "tolerance_thd": f.tolerance_thd,
            "floor_db": f.floor_db, "thd_floor_db": f.thd_floor_db, "frequency_tolerance": f.frequency_tolerance, "strict": f.strict,
            "pass": c.pass, "compared": c.compared, "compared_db": c.compared_db,
            "compared_absolute": c.compared_absolute, "phase_skipped": c.phase_skipped,
            "thd_skipped": c.thd_skipped, "status_changed": c.status_changed,
            "failures": c.failures, "missing_count": c.missing_count, "missing": c.missing,
            "extra_count": c.extra_count, "extra": c.extra, "kinds_differ": c.kinds_differ,
            "unsettled_count": c.unsettled_count, "unsettled": c.unsettled,
            "worst": c.worst, "diagonal": c.diagonal,
        });
        crate::print_json(&v)?;
    } else if !cli.quiet || !c.pass {
        outln!(
            "compared {} rows of {} against {}: {} in dB (tolerance {} dB, {}°, THD {}; THD of {} rows more than {} dB below their input's largest output at their frequency skipped), {} in absolute terms below the {} dB floor (phase and THD skipped){}",
            c.compared,
            new.display(),
            golden.display(),
            c.compared_db,
            sig(Some(f.tolerance_db)),
            sig(Some(f.tolerance_deg)),
            sig(Some(f.tolerance_thd)),
            c.thd_skipped,
            sig(Some(f.thd_floor_db)),
            c.compared_absolute,
            sig(Some(f.floor_db)),
            // The rest: a changed status (a failure), or failed in both (no numbers).
            match c.compared - c.compared_db - c.compared_absolute {
                0 => String::new(),
                n => format!(
                    ", {n} by their status ({} changed, {} failed in both)",
                    c.status_changed,
                    n - c.status_changed
                ),
            }
        );
        if let Some(k) = &c.kinds_differ {
            outln!("{k}");
        }
        let shown: Vec<_> = c
            .worst
            .iter()
            .filter(|d| d.significance > 0.0)
            .take(10)
            .collect();
        if !shown.is_empty() {
            outln!(
                "{:<38} {:>11} {:>9} {:>10} {:>10} {:>9} {:>8} {:>8} {:>9}",
                "pair (most significant first)",
                "f [Hz]",
                "amp",
                "golden dB",
                "new dB",
                "Δ dB",
                "Δ deg",
                "Δ THD",
                "Δ/tol"
            );
        }
        let dbs = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.3}"));
        for d in shown {
            let flag = if d.significance > 1.0 { "  FAIL" } else { "" };
            outln!(
                "{:<38} {:>11.4} {:>9} {:>10} {:>10} {:>9} {:>8.3} {:>8.4} {:>9}{flag}{}",
                d.pair,
                d.frequency_hz,
                sig(Some(d.excitation_amplitude)),
                dbs(d.golden_db),
                dbs(d.new_db),
                d.delta_db
                    .map_or_else(|| "-".to_string(), |v| format!("{v:.4}")),
                d.delta_deg,
                d.delta_thd,
                if d.significance.is_infinite() {
                    "inf".to_string()
                } else {
                    sig(Some(d.significance))
                },
                match d.compared {
                    "absolute" => " (absolute, below floor)".to_string(),
                    "status" => format!(" (golden {}, new {})", d.golden_status, d.new_status),
                    _ => String::new(),
                }
            );
        }
        // The design's own response: each diagonal pair's largest change and its peak.
        if c.diagonal.iter().any(|d| d.delta_db != 0.0) {
            outln!("diagonal pairs: largest change in dB, and the peak |T| golden → new [dB]");
            for d in &c.diagonal {
                outln!(
                    "  {:<36} amp {:>9}  Δ {:+8.4} dB at {:>10.4} Hz   peak {:8.3} → {:8.3}",
                    d.pair,
                    sig(Some(d.excitation_amplitude)),
                    d.delta_db,
                    d.frequency_hz,
                    d.golden_peak_db,
                    d.new_peak_db
                );
            }
        }
        for m in c.missing.iter().take(10) {
            outln!("missing in new: {m}");
        }
        if c.missing_count > 10 {
            outln!("… and {} more missing rows", c.missing_count - 10);
        }
        for e in c.extra.iter().take(10) {
            outln!("extra in new: {e}");
        }
        if c.extra_count > 10 {
            outln!("… and {} more extra rows", c.extra_count - 10);
        }
        if c.extra_count > 0 && !f.strict {
            outln!(
                "({} extra rows are not compared; --strict fails on them)",
                c.extra_count
            );
        }
        for u in c.unsettled.iter().take(10) {
            outln!("not a steady response in new: {u}");
        }
        if c.unsettled_count > 10 {
            outln!("… and {} more unsettled rows", c.unsettled_count - 10);
        }
        outln!(
            "{}: {} of {} rows beyond tolerance{}, {} missing, {} extra",
            if c.pass { "ok" } else { "FAILED" },
            c.failures,
            c.compared,
            if c.status_changed > 0 {
                format!(" ({} of them a changed status)", c.status_changed)
            } else {
                String::new()
            },
            c.missing_count,
            c.extra_count
        );
    }
    if !c.pass {
        return Err(Failure::analysis(anyhow::anyhow!(
            "transmissibility regression: {} rows beyond tolerance, {} missing, {} extra, {} unsettled{}{}",
            c.failures,
            c.missing_count,
            c.extra_count,
            c.unsettled_count,
            if f.strict { " (--strict)" } else { "" },
            c.kinds_differ
                .as_ref()
                .map(|k| format!("; {k}"))
                .unwrap_or_default()
        )));
    }
    Ok(())
}
