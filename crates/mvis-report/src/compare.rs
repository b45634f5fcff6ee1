//! `mvis compare`: a transmissibility regression check between two `transmissibility.csv`
//! files, for users' CI.

use std::collections::BTreeMap;
use std::path::Path;

use crate::ReportError;

/// One row's key: (kind, method, input, output, frequency bits).
type Key = (String, String, String, String, u64);

/// A parsed transmissibility CSV: key → (magnitude, phase_deg).
pub fn parse_csv(path: &Path) -> Result<BTreeMap<Key, (f64, f64)>, ReportError> {
    let text = std::fs::read_to_string(path).map_err(|source| ReportError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let bad = |line: usize, why: String| ReportError::Csv {
        path: path.to_path_buf(),
        line,
        reason: why,
    };
    let mut lines = text.lines().enumerate();
    let header = lines.next().map(|(_, h)| h.trim()).unwrap_or("");
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let contract = crate::transmissibility_report::CONTRACT_COLUMNS;
    if cols.len() < contract.len() || cols[..contract.len()] != contract {
        return Err(bad(
            1,
            format!("expected a header starting `{}`", contract.join(",")),
        ));
    }
    let width = cols.len();
    let mut out = BTreeMap::new();
    for (n, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let c: Vec<&str> = line.split(',').collect();
        if c.len() != width {
            return Err(bad(
                n + 1,
                format!("expected {width} columns, found {}", c.len()),
            ));
        }
        let num = |s: &str, what: &str| {
            s.trim()
                .parse::<f64>()
                .map_err(|_| bad(n + 1, format!("{what} `{s}` is not a number")))
        };
        let f = num(c[4], "frequency_hz")?;
        let key = (
            c[0].into(),
            c[1].into(),
            c[2].into(),
            c[3].into(),
            f.to_bits(),
        );
        out.insert(key, (num(c[6], "magnitude")?, num(c[7], "phase_deg")?));
    }
    Ok(out)
}

/// One compared row.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Deviation {
    /// kind, method, input, output.
    pub pair: String,
    /// \[Hz\].
    pub frequency_hz: f64,
    /// Golden |T| \[dB\].
    pub golden_db: f64,
    /// New |T| \[dB\].
    pub new_db: f64,
    /// New − golden \[dB\].
    pub delta_db: f64,
    /// New − golden phase, wrapped to ±180 \[deg\].
    pub delta_deg: f64,
}

/// The comparison.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Comparison {
    /// Rows compared.
    pub compared: usize,
    /// Rows in the golden file missing from the new one.
    pub missing: Vec<String>,
    /// Rows in the new file not in the golden one.
    pub extra: usize,
    /// All deviations, worst first (by excess over tolerance).
    pub deviations: Vec<Deviation>,
    /// Rows beyond tolerance.
    pub failures: usize,
}

/// Compares `new` against `golden`. Phase is compared only where the golden magnitude is
/// within `phase_floor_db` of the pair's peak (phase of a vanishing entry is noise).
pub fn compare(
    golden: &Path,
    new: &Path,
    tol_db: f64,
    tol_deg: f64,
) -> Result<Comparison, ReportError> {
    let g = parse_csv(golden)?;
    let n = parse_csv(new)?;
    let phase_floor_db = 60.0;
    let mut peaks: BTreeMap<String, f64> = BTreeMap::new();
    for (k, (m, _)) in &g {
        let pair = format!("{} {} {}→{}", k.0, k.1, k.2, k.3);
        let e = peaks.entry(pair).or_insert(0.0);
        *e = e.max(*m);
    }
    let mut devs = Vec::new();
    let mut missing = Vec::new();
    let mut failures = 0;
    for (k, (gm, gp)) in &g {
        let pair = format!("{} {} {}→{}", k.0, k.1, k.2, k.3);
        let f = f64::from_bits(k.4);
        let Some((nm, np)) = n.get(k) else {
            missing.push(format!("{pair} at {f} Hz"));
            continue;
        };
        let db = |m: f64| 20.0 * m.max(1e-300).log10();
        let (gdb, ndb) = (db(*gm), db(*nm));
        let mut dp = (np - gp + 180.0).rem_euclid(360.0) - 180.0;
        let peak_db = db(peaks[&pair]);
        if gdb < peak_db - phase_floor_db {
            dp = 0.0;
        }
        let d = Deviation {
            pair,
            frequency_hz: f,
            golden_db: gdb,
            new_db: ndb,
            delta_db: ndb - gdb,
            delta_deg: dp,
        };
        if d.delta_db.abs() > tol_db || d.delta_deg.abs() > tol_deg {
            failures += 1;
        }
        devs.push(d);
    }
    let excess = |d: &Deviation| (d.delta_db.abs() / tol_db).max(d.delta_deg.abs() / tol_deg);
    devs.sort_by(|a, b| excess(b).total_cmp(&excess(a)));
    let extra = n.keys().filter(|k| !g.contains_key(*k)).count();
    Ok(Comparison {
        compared: devs.len(),
        missing,
        extra,
        deviations: devs,
        failures,
    })
}
