//! The study's plots and `study.json`.
//!
//! - `metric_<name>.svg`: the metric against every parameter (one chart per parameter, the
//!   ok designs as markers; at most [`MAX_PLOTTED`] designs, every k-th, for a large study).
//! - `heatmap_<name>.svg`: for a grid over exactly two parameters, the metric over the grid
//!   (failed designs grey).
//! - `convergence.svg`: for optimize, the objective of every evaluation and the best
//!   feasible value so far.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use mvis_report::plot::{Chart, HeatMap, Series, render_heatmap_svg, render_svg};
use serde::Serialize;

use crate::StudyError;
use crate::file::{Domain, Study, StudyKind};
use crate::run::{RunOutcome, format_of};
use crate::table::{ExistingRows, numeric_cells, status_ok};

/// Most designs drawn in one scatter plot.
pub const MAX_PLOTTED: u64 = 20_000;

fn unit_of_key(key: &str) -> String {
    let last = key.rsplit('.').next().unwrap_or(key);
    // Longest suffixes first: `_n_s_per_m` before `_per_m` before `_m`.
    for (suffix, unit) in [
        ("_n_m_per_rad", "N·m/rad"),
        ("_n_s_per_m", "N·s/m"),
        ("_n_m_s", "N·m·s"),
        ("_n_per_m", "N/m"),
        ("_kg_m3", "kg/m³"),
        ("_kg_m2", "kg·m²"),
        ("_rad_s", "rad/s"),
        ("_cst", "cSt"),
        ("_rpm", "rpm"),
        ("_rad", "rad"),
        ("_kg", "kg"),
        ("_hz", "Hz"),
        ("_pa", "Pa"),
        ("_m", "m"),
        ("_s", "s"),
        ("_c", "°C"),
        ("_n", "N"),
    ] {
        if last.ends_with(suffix) {
            return format!("{key} [{unit}]");
        }
    }
    key.to_string()
}

/// Writes the plots of a finished study from its CSV; returns the files written.
pub fn write_plots(
    study: &Study,
    csv: &Path,
    optimum: Option<&crate::optimize::Optimum>,
) -> Result<Vec<PathBuf>, StudyError> {
    let dir = csv.parent().unwrap_or(Path::new("."));
    let format = format_of(study);
    let (np, nm) = (study.parameters.len(), study.metrics.len());
    // Count the ok rows, then keep every k-th.
    let mut rows = ExistingRows::open(csv, &format)?;
    let mut ok_rows = 0u64;
    while let Some((_, line)) = rows.next_row()? {
        ok_rows += u64::from(status_ok(&line, &format));
    }
    let stride = ok_rows.div_ceil(MAX_PLOTTED).max(1);
    let mut points: Vec<(u64, Vec<f64>)> = Vec::new();
    let mut rows = ExistingRows::open(csv, &format)?;
    let mut k = 0u64;
    while let Some((d, line)) = rows.next_row()? {
        if status_ok(&line, &format) {
            if k.is_multiple_of(stride) {
                points.push((d, numeric_cells(&line, &format)));
            }
            k += 1;
        }
    }
    let mut written = Vec::new();
    for (m, metric) in study.metrics.iter().enumerate() {
        let charts: Vec<Chart> = study
            .parameters
            .iter()
            .enumerate()
            .map(|(p, param)| {
                let pts: Vec<(f64, f64)> = points.iter().map(|(_, c)| (c[p], c[np + m])).collect();
                let mut chart = Chart::new(
                    format!("{} against {}", metric.name, param.key),
                    unit_of_key(&param.key),
                    format!("{} [{}]", metric.name, metric.kind.unit()),
                    vec![Series::markers(format!("{} designs", pts.len()), pts)],
                );
                chart.log_x = is_log(&param.domain);
                chart
            })
            .collect();
        let path = dir.join(format!("metric_{}.svg", metric.name));
        let svg = render_svg(&charts, 900, 320)?;
        mvis_report::write_atomic(&path, svg.as_bytes())?;
        written.push(path);
    }
    if study.kind == StudyKind::Grid
        && np == 2
        && let (Domain::Values(xs), Domain::Values(ys)) =
            (&study.parameters[1].domain, &study.parameters[0].domain)
    {
        // Grid order: the last parameter fastest, so design = iy·nx + ix with y the first
        // parameter. Every design's cell, for every metric, in one pass over the file.
        let nx = xs.len() as u64;
        let mut cells = vec![vec![vec![None; xs.len()]; ys.len()]; nm];
        let mut rows = ExistingRows::open(csv, &format)?;
        while let Some((d, line)) = rows.next_row()? {
            let (iy, ix) = ((d / nx) as usize, (d % nx) as usize);
            if status_ok(&line, &format) && iy < ys.len() {
                let values = numeric_cells(&line, &format);
                for (m, z) in cells.iter_mut().enumerate() {
                    z[iy][ix] = Some(values[np + m]);
                }
            }
        }
        for (metric, z) in study.metrics.iter().zip(cells) {
            let map = HeatMap {
                title: format!("{} over the grid", metric.name),
                x_label: unit_of_key(&study.parameters[1].key),
                y_label: unit_of_key(&study.parameters[0].key),
                z_label: format!("{} [{}]", metric.name, metric.kind.unit()),
                x: xs.clone(),
                y: ys.clone(),
                z,
            };
            let path = dir.join(format!("heatmap_{}.svg", metric.name));
            mvis_report::write_atomic(&path, render_heatmap_svg(&map, 900, 640)?.as_bytes())?;
            written.push(path);
        }
    }
    if let (Some(opt), Some(obj)) = (optimum, &study.objective) {
        let name = &study.metrics[obj.metric].name;
        let points = |feasible: bool| -> Vec<(f64, f64)> {
            opt.history
                .iter()
                .filter(|e| e.feasible == feasible)
                .filter_map(|e| e.objective.map(|v| (e.design as f64, v)))
                .collect()
        };
        let best: Vec<(f64, f64)> = opt
            .history
            .iter()
            .filter_map(|e| e.best_so_far.map(|v| (e.design as f64, v)))
            .collect();
        let chart = Chart::new(
            format!(
                "{} {name}: convergence",
                if obj.maximize { "maximise" } else { "minimise" }
            ),
            "evaluation (design)",
            format!("{name} [{}]", study.metrics[obj.metric].kind.unit()),
            vec![
                Series::markers("feasible evaluation", points(true)),
                Series::markers("infeasible (violates a constraint)", points(false)),
                Series::solid("best feasible so far", best),
            ],
        );
        let path = dir.join("convergence.svg");
        mvis_report::write_atomic(&path, render_svg(&[chart], 900, 420)?.as_bytes())?;
        written.push(path);
    }
    Ok(written)
}

fn is_log(d: &Domain) -> bool {
    match d {
        Domain::Values(v) => {
            v.len() >= 3
                && v.iter().all(|x| *x > 0.0)
                && v.windows(3).all(|w| {
                    let (r1, r2) = (w[1] / w[0], w[2] / w[1]);
                    (r1 - r2).abs() < 1e-9 * r1 && (r1 - 1.0).abs() > 1e-6
                })
                && {
                    // Equal ratios but not equal steps.
                    let d1 = v[1] - v[0];
                    let d2 = v[2] - v[1];
                    (d1 - d2).abs() > 1e-9 * d1.abs()
                }
        }
        Domain::Lognormal { .. } => true,
        Domain::Uniform { log, .. } | Domain::Bounds { log, .. } => *log,
        _ => false,
    }
}

/// `study.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Summary<'a> {
    /// "study".
    pub command: &'static str,
    /// Title.
    pub title: &'a str,
    /// grid | monte_carlo | latin_hypercube | optimize.
    pub kind: &'static str,
    /// The study file.
    pub study: String,
    /// The base scenario.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// The transmissibility method the metrics read (`linear`, …), if any.
    pub method: Option<&'static str>,
    /// Designs in this run's scope.
    pub designs: u64,
    /// Counts.
    pub counts: Counts,
    /// Whether every design in scope has a row.
    pub complete: bool,
    /// Wall time of this run \[s\].
    pub wall_time_s: f64,
    /// Designs evaluated per second of wall time.
    pub designs_per_second: f64,
    /// Threads.
    pub threads: usize,
    /// The shard (`I/N`), if sharded.
    pub shard: Option<String>,
    /// Parameters: key and how it was varied.
    pub parameters: Vec<BTreeMap<&'static str, serde_json::Value>>,
    /// Metrics: name, kind, pair, unit.
    pub metrics: Vec<BTreeMap<&'static str, serde_json::Value>>,
    /// optimize: the result and the evaluation history.
    pub optimum: Option<&'a crate::optimize::Optimum>,
    /// optimize: the best design (also in `optimum`).
    pub best: Option<serde_json::Value>,
    /// Per metric over the ok designs: count, mean, std (n − 1), min, 5th, 50th and 95th
    /// percentiles (linear interpolation between order statistics) and max.
    pub statistics: BTreeMap<String, Statistics>,
    /// The scenario warnings the parameters reach at the ends of their ranges
    /// ([`crate::evaluate::range_warnings`]): the rows of such designs are `ok`.
    pub warnings: Vec<String>,
    /// The files written.
    pub files: Vec<String>,
}

/// A metric's distribution over the ok designs.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Statistics {
    /// Designs with a value.
    pub count: u64,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for one design).
    pub std: f64,
    /// Smallest.
    pub min: f64,
    /// 5th percentile.
    pub p05: f64,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest.
    pub max: f64,
}

/// The percentile q ∈ [0, 1] of sorted values (linear between order statistics).
fn percentile(sorted: &[f64], q: f64) -> f64 {
    let x = q * (sorted.len() - 1) as f64;
    let (i, f) = (x.floor() as usize, x.fract());
    if i + 1 < sorted.len() {
        sorted[i] + f * (sorted[i + 1] - sorted[i])
    } else {
        sorted[i]
    }
}

/// Every metric's [`Statistics`] over the ok rows of a study CSV.
pub fn statistics(study: &Study, csv: &Path) -> Result<BTreeMap<String, Statistics>, StudyError> {
    let format = format_of(study);
    let np = study.parameters.len();
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); study.metrics.len()];
    let mut rows = ExistingRows::open(csv, &format)?;
    while let Some((_, line)) = rows.next_row()? {
        if status_ok(&line, &format) {
            let cells = numeric_cells(&line, &format);
            for (m, v) in values.iter_mut().enumerate() {
                v.push(cells[np + m]);
            }
        }
    }
    Ok(study
        .metrics
        .iter()
        .zip(values)
        .filter(|(_, v)| !v.is_empty())
        .map(|(m, mut v)| {
            v.sort_by(f64::total_cmp);
            let n = v.len() as f64;
            let mean = v.iter().sum::<f64>() / n;
            let var = if v.len() > 1 {
                v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
            } else {
                0.0
            };
            (
                m.name.clone(),
                Statistics {
                    count: v.len() as u64,
                    mean,
                    std: var.sqrt(),
                    min: v[0],
                    p05: percentile(&v, 0.05),
                    p50: percentile(&v, 0.5),
                    p95: percentile(&v, 0.95),
                    max: v[v.len() - 1],
                },
            )
        })
        .collect())
}

/// ok / failed / resumed / evaluated.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Counts {
    /// Rows with status ok.
    pub ok: u64,
    /// Rows with status failed.
    pub failed: u64,
    /// Rows kept from an earlier run (resume).
    pub resumed: u64,
    /// Designs evaluated by this run.
    pub evaluated: u64,
}

/// The summary of a run. `warnings`: [`crate::evaluate::range_warnings`] of the study, which
/// the caller has (it prints them before the run).
pub fn summary<'a>(
    study: &'a Study,
    outcome: &'a RunOutcome,
    files: &[PathBuf],
    warnings: Vec<String>,
) -> Result<Summary<'a>, StudyError> {
    let axes = study.request.as_ref().map(|r| r.kind.axes());
    let parameters = study
        .parameters
        .iter()
        .map(|p| {
            let mut m = BTreeMap::new();
            m.insert("key", serde_json::json!(p.key));
            let (how, detail) = match &p.domain {
                Domain::Values(v) => ("values", serde_json::json!(v)),
                Domain::Uniform { low, high, log } => (
                    "uniform",
                    serde_json::json!({"low": low, "high": high, "log": log}),
                ),
                Domain::Normal { mean, std } => {
                    ("normal", serde_json::json!({"mean": mean, "std": std}))
                }
                Domain::Lognormal { median, sigma } => (
                    "lognormal",
                    serde_json::json!({"median": median, "sigma": sigma}),
                ),
                Domain::Bounds { low, high, log } => (
                    "bounds",
                    serde_json::json!({"low": low, "high": high, "log": log}),
                ),
            };
            m.insert("domain", serde_json::json!(how));
            m.insert(how_key(how), detail);
            m
        })
        .collect();
    let metrics = study
        .metrics
        .iter()
        .map(|x| {
            let mut m = BTreeMap::new();
            m.insert("name", serde_json::json!(x.name));
            m.insert("kind", serde_json::json!(x.kind.as_str()));
            m.insert("unit", serde_json::json!(x.kind.unit()));
            if let (Some((i, o)), Some(axes)) = (x.pair, axes) {
                m.insert(
                    "pair",
                    serde_json::json!(format!("{}>{}", axes[i], axes[o])),
                );
            }
            if let Some(f) = x.frequency_hz {
                m.insert("frequency_hz", serde_json::json!(f));
            }
            if let Some(k) = x.index {
                m.insert("index", serde_json::json!(k));
            }
            m
        })
        .collect();
    let best = outcome.optimum.as_ref().and_then(|o| {
        o.best_design.map(
            |d| serde_json::json!({"design": d, "parameters": o.parameters, "metrics": o.metrics}),
        )
    });
    Ok(Summary {
        command: "study",
        title: &study.title,
        kind: study.kind.as_str(),
        study: study.path.display().to_string(),
        scenario: study.scenario_path.display().to_string(),
        seed: study.seed,
        method: study.request.as_ref().map(|r| r.methods[0].as_str()),
        designs: outcome.total,
        counts: Counts {
            ok: outcome.ok,
            failed: outcome.failed,
            resumed: outcome.resumed,
            evaluated: outcome.evaluated,
        },
        complete: outcome.complete,
        wall_time_s: outcome.wall_time_s,
        designs_per_second: outcome.designs_per_second(),
        threads: outcome.threads,
        shard: None,
        parameters,
        metrics,
        optimum: outcome.optimum.as_ref(),
        best,
        statistics: statistics(study, &outcome.csv)?,
        warnings,
        files: files
            .iter()
            .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
            .collect(),
    })
}

fn how_key(how: &str) -> &'static str {
    match how {
        "values" => "values",
        _ => "distribution",
    }
}
