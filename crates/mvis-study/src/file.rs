//! The study file (`docs/study.md`): its TOML schema and its validation into a [`Study`].
//!
//! Unknown keys are errors with file:line:column (serde's `deny_unknown_fields` on every
//! table); a validation error names the field (`parameter[1].low`) and is located in the
//! file from the TOML spans. The parameter keys are checked against the scenario schema
//! before any design runs: the base scenario is edited with every key set to its first
//! value, and a key the schema does not know is bad input.

use std::path::{Path, PathBuf};

use mvis_model::transmissibility::TransmissibilityRequest;
use mvis_model::{IsolatorScenario, ModelError};
use serde::Deserialize;

/// `kind` of `[study]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StudyKind {
    /// Every combination of the parameters' values (the last parameter varies fastest).
    Grid,
    /// `samples` independent draws from the parameters' distributions.
    MonteCarlo,
    /// `samples` stratified draws: each parameter's distribution is cut into `samples`
    /// equally likely strata, each used once.
    LatinHypercube,
    /// COBYLA over the parameters' `low`–`high` boxes, minimising the objective subject to
    /// the constraints.
    Optimize,
}

impl StudyKind {
    /// The name in files.
    pub fn as_str(self) -> &'static str {
        match self {
            StudyKind::Grid => "grid",
            StudyKind::MonteCarlo => "monte_carlo",
            StudyKind::LatinHypercube => "latin_hypercube",
            StudyKind::Optimize => "optimize",
        }
    }
}

/// `spacing` of a `start`/`stop`/`points` parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ValueSpacing {
    /// Equal steps.
    Linear,
    /// Equal ratios.
    Log,
}

/// `distribution` of a parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DistributionName {
    /// Uniform on [`low`, `high`].
    Uniform,
    /// Normal with `mean` and `std`.
    Normal,
    /// Log-normal with `median` and `sigma` (the standard deviation of the logarithm).
    Lognormal,
}

/// `kind` of a `[[metric]]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MetricKind {
    /// 20·log10 of the peak |T| of `pair` \[dB\].
    PeakDb,
    /// Frequency of that peak \[Hz\].
    PeakHz,
    /// First frequency above the peak where |T| of a diagonal `pair` falls below 0 dB \[Hz\].
    CornerHz,
    /// 20·log10|T| of `pair` at `frequency_hz` \[dB\].
    AttenuationDb,
    /// Natural frequency |λ|/2π of rigid-body mode `index` (1-based, ascending; zero-frequency
    /// rigid motions of a free bus not counted) of the linearised model \[Hz\].
    ModeHz,
    /// Damping ratio ζ = −Re λ/|λ| of that mode (1 for a real, overdamped pole).
    ModeDampingRatio,
}

impl MetricKind {
    /// The name in files.
    pub fn as_str(self) -> &'static str {
        match self {
            MetricKind::PeakDb => "peak_db",
            MetricKind::PeakHz => "peak_hz",
            MetricKind::CornerHz => "corner_hz",
            MetricKind::AttenuationDb => "attenuation_db",
            MetricKind::ModeHz => "mode_hz",
            MetricKind::ModeDampingRatio => "mode_damping_ratio",
        }
    }

    /// Whether the metric reads a transmissibility curve (and so needs `pair`).
    pub fn needs_pair(self) -> bool {
        !matches!(self, MetricKind::ModeHz | MetricKind::ModeDampingRatio)
    }

    /// The unit of the metric's value.
    pub fn unit(self) -> &'static str {
        match self {
            MetricKind::PeakDb | MetricKind::AttenuationDb => "dB",
            MetricKind::PeakHz | MetricKind::CornerHz | MetricKind::ModeHz => "Hz",
            MetricKind::ModeDampingRatio => "1",
        }
    }
}

/// The file as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// Title.
    pub title: Option<String>,
    /// `[study]`.
    pub study: StudyTable,
    /// `[[parameter]]`.
    #[serde(default)]
    pub parameter: Vec<ParameterTable>,
    /// `[[metric]]`.
    #[serde(default)]
    pub metric: Vec<MetricTable>,
    /// `[objective]` (optimize).
    pub objective: Option<ObjectiveTable>,
    /// `[[constraint]]` (optimize).
    #[serde(default)]
    pub constraint: Vec<ConstraintTable>,
}

/// `[study]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyTable {
    /// The base scenario, relative to the study file.
    pub scenario: String,
    /// The kind of study.
    pub kind: StudyKind,
    /// Designs drawn (monte_carlo, latin_hypercube).
    pub samples: Option<u64>,
    /// Seed of the draws (default 1).
    pub seed: Option<u64>,
}

/// `[[parameter]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterTable {
    /// A dotted path into the base scenario's TOML.
    pub key: String,
    /// Explicit values.
    pub values: Option<Vec<f64>>,
    /// First value of a generated list.
    pub start: Option<f64>,
    /// Last value of a generated list.
    pub stop: Option<f64>,
    /// Number of generated values.
    pub points: Option<u64>,
    /// linear | log (default linear).
    pub spacing: Option<ValueSpacing>,
    /// uniform | normal | lognormal.
    pub distribution: Option<DistributionName>,
    /// Lower bound (uniform, optimize).
    pub low: Option<f64>,
    /// Upper bound (uniform, optimize).
    pub high: Option<f64>,
    /// Mean (normal).
    pub mean: Option<f64>,
    /// Standard deviation (normal).
    pub std: Option<f64>,
    /// Median (lognormal).
    pub median: Option<f64>,
    /// Standard deviation of ln (lognormal).
    pub sigma: Option<f64>,
}

/// `[[metric]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricTable {
    /// Column name in study.csv.
    pub name: String,
    /// What it measures.
    pub kind: MetricKind,
    /// `input>output` axes, e.g. `fz>fz` (force) or `z>z` (motion).
    pub pair: Option<String>,
    /// attenuation_db: the frequency \[Hz\].
    pub frequency_hz: Option<f64>,
    /// mode_hz: the mode, 1-based in ascending frequency.
    pub index: Option<u64>,
}

/// `[objective]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectiveTable {
    /// The metric to minimise.
    pub minimize: Option<String>,
    /// The metric to maximise (instead of `minimize`).
    pub maximize: Option<String>,
    /// Evaluation budget (default 200).
    pub max_evaluations: Option<u64>,
}

/// `[[constraint]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstraintTable {
    /// The metric constrained.
    pub metric: String,
    /// Upper bound of the metric.
    pub max: Option<f64>,
    /// Lower bound of the metric.
    pub min: Option<f64>,
}

/// Where a parameter's values come from.
#[derive(Clone, Debug, PartialEq)]
pub enum Domain {
    /// A list (grid; monte_carlo and latin_hypercube pick among them uniformly).
    Values(Vec<f64>),
    /// Uniform on [low, high] (log-uniform with `spacing = "log"`).
    Uniform {
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
        /// Uniform in ln x.
        log: bool,
    },
    /// Normal.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        std: f64,
    },
    /// Log-normal.
    Lognormal {
        /// Median.
        median: f64,
        /// Standard deviation of ln.
        sigma: f64,
    },
    /// optimize: the box [low, high] (searched in ln x with `spacing = "log"`).
    Bounds {
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
        /// Scaled logarithmically.
        log: bool,
    },
}

/// A validated parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    /// The dotted scenario key (the study.csv column).
    pub key: String,
    /// Its values or distribution.
    pub domain: Domain,
}

/// A validated metric.
#[derive(Clone, Debug, PartialEq)]
pub struct Metric {
    /// Column name.
    pub name: String,
    /// Kind.
    pub kind: MetricKind,
    /// (input, output) axes 0–5, for the transmissibility metrics.
    pub pair: Option<(usize, usize)>,
    /// attenuation_db: the frequency \[Hz\].
    pub frequency_hz: Option<f64>,
    /// mode_hz: the 1-based index.
    pub index: Option<usize>,
}

/// The optimisation goal.
#[derive(Clone, Debug, PartialEq)]
pub struct Objective {
    /// Index into the metrics.
    pub metric: usize,
    /// Maximise instead of minimise.
    pub maximize: bool,
    /// Evaluation budget.
    pub max_evaluations: usize,
}

/// A constraint on a metric: min ≤ metric ≤ max.
#[derive(Clone, Debug, PartialEq)]
pub struct Constraint {
    /// Index into the metrics.
    pub metric: usize,
    /// Lower bound.
    pub min: Option<f64>,
    /// Upper bound.
    pub max: Option<f64>,
}

/// A validated study.
#[derive(Clone, Debug)]
pub struct Study {
    /// The study file.
    pub path: PathBuf,
    /// What the study's rows depend on: a hash (FNV-1a, 64 bits, hex) of the study file's
    /// text, the base scenario's and its URDF files'. `--resume` and `study merge` refuse
    /// rows written under another fingerprint.
    pub fingerprint: String,
    /// Title.
    pub title: String,
    /// Kind.
    pub kind: StudyKind,
    /// Seed.
    pub seed: u64,
    /// The number of designs (optimize: the evaluation budget).
    pub designs: u64,
    /// The base scenario file.
    pub scenario_path: PathBuf,
    /// Its text.
    pub scenario_text: String,
    /// The base scenario, validated.
    pub base: IsolatorScenario,
    /// The transmissibility request the metrics read (the base scenario's, first method
    /// only), if any metric needs one.
    pub request: Option<TransmissibilityRequest>,
    /// Parameters, in file order.
    pub parameters: Vec<Parameter>,
    /// Metrics, in file order.
    pub metrics: Vec<Metric>,
    /// optimize: the goal.
    pub objective: Option<Objective>,
    /// optimize: the constraints.
    pub constraints: Vec<Constraint>,
}

/// Largest number of designs a study may have (the grid's product, or `samples`).
pub const MAX_DESIGNS: u64 = 100_000_000;

impl Study {
    /// Reads and validates a study file (bad input is a located [`ModelError`]).
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(path, &text)
    }

    /// Validates a study's text (`path` names it in errors and anchors relative paths).
    pub fn from_toml(path: &Path, text: &str) -> Result<Self, ModelError> {
        let file: StudyFile = toml::from_str(text).map_err(|e| ModelError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let mut study = resolve(path, &file).map_err(|e| e.located(path, text))?;
        let mut parts: Vec<&[u8]> = vec![text.as_bytes(), study.scenario_text.as_bytes()];
        parts.extend(study.base.urdf_files.iter().map(|(_, t)| t.as_bytes()));
        study.fingerprint = fingerprint(&parts);
        Ok(study)
    }

    /// Column names of study.csv: `design`, the parameter keys, the metric names, `status`,
    /// `error`.
    pub fn columns(&self) -> Vec<String> {
        let mut c = vec!["design".to_string()];
        c.extend(self.parameters.iter().map(|p| p.key.clone()));
        c.extend(self.metrics.iter().map(|m| m.name.clone()));
        c.push("status".into());
        c.push("error".into());
        c
    }
}

fn resolve(path: &Path, f: &StudyFile) -> Result<Study, ModelError> {
    let invalid = |field: String, reason: String| ModelError::invalid(path, field, reason);
    let kind = f.study.kind;
    let scenario_path = path
        .parent()
        .unwrap_or(Path::new("."))
        .join(&f.study.scenario);
    if !scenario_path.exists() {
        return Err(invalid(
            "study.scenario".into(),
            format!(
                "{} does not exist (the path is relative to the study file)",
                scenario_path.display()
            ),
        ));
    }
    let base = IsolatorScenario::load(&scenario_path)?;
    let scenario_text = base.source_text.clone();
    if f.parameter.is_empty() {
        return Err(invalid(
            "parameter".into(),
            "a study needs at least one [[parameter]]".into(),
        ));
    }
    if f.metric.is_empty() {
        return Err(invalid(
            "metric".into(),
            "a study needs at least one [[metric]]".into(),
        ));
    }
    let mut parameters = Vec::new();
    for (i, p) in f.parameter.iter().enumerate() {
        let at = |k: &str| format!("parameter[{i}].{k}");
        if parameters.iter().any(|q: &Parameter| q.key == p.key) {
            return Err(invalid(at("key"), format!("{} is given twice", p.key)));
        }
        let domain = parameter_domain(kind, p, &at).map_err(|(k, r)| invalid(k, r))?;
        parameters.push(Parameter {
            key: p.key.clone(),
            domain,
        });
    }
    // Keys against the scenario schema, before any design runs: each key alone must be a
    // scalar of the scenario (edit::check_key), and setting it alone to its values (the
    // first 200 of a list; the typical value of a distribution or a box) must fit the
    // schema's types. Only a value the schema rejects as unphysical is a failed design.
    for (i, p) in parameters.iter().enumerate() {
        let at = format!("parameter[{i}].key");
        mvis_model::edit::check_key(&scenario_path, &scenario_text, &p.key)
            .map_err(|e| invalid(at.clone(), edit_reason(&p.key, e)))?;
        let probes: Vec<f64> = match &p.domain {
            Domain::Values(v) => {
                let mut seen: Vec<f64> = Vec::new();
                for x in v {
                    if seen.len() >= 200 {
                        break;
                    }
                    if !seen.iter().any(|y| y.to_bits() == x.to_bits()) {
                        seen.push(*x);
                    }
                }
                seen
            }
            d => vec![d.typical()],
        };
        for v in probes {
            match mvis_model::edit::with_values(
                &scenario_path,
                &scenario_text,
                &[(p.key.as_str(), toml::Value::Float(v))],
            ) {
                Ok(_) => {}
                Err(ModelError::Invalid { reason, .. }) if reason.starts_with("is not a key") => {
                    return Err(invalid(at, format!("{} {reason}", p.key)));
                }
                Err(e @ ModelError::Parse { .. }) => {
                    return Err(invalid(
                        at,
                        format!(
                            "{} = {v} does not fit the scenario schema: {}",
                            p.key,
                            edit_reason(&p.key, e)
                        ),
                    ));
                }
                Err(e @ ModelError::Io { .. }) => return Err(e),
                Err(ModelError::Invalid { .. }) => {} // an unphysical value: a failed design
            }
        }
    }
    let designs = match kind {
        StudyKind::Grid => {
            let mut n: u64 = 1;
            for p in &parameters {
                if let Domain::Values(v) = &p.domain {
                    n = n.saturating_mul(v.len() as u64);
                }
            }
            n
        }
        StudyKind::MonteCarlo | StudyKind::LatinHypercube => match f.study.samples {
            Some(0) | None => {
                return Err(invalid(
                    "study.samples".into(),
                    format!("a {} study needs samples ≥ 1", kind.as_str()),
                ));
            }
            Some(s) => s,
        },
        StudyKind::Optimize => 0, // set from the objective below
    };
    if f.study.seed.is_some() && kind == StudyKind::Grid {
        return Err(invalid(
            "study.seed".into(),
            "a grid draws nothing: seed is for monte_carlo and latin_hypercube studies".into(),
        ));
    }
    if f.study.samples.is_some() && matches!(kind, StudyKind::Grid | StudyKind::Optimize) {
        return Err(invalid(
            "study.samples".into(),
            format!(
                "is for monte_carlo and latin_hypercube studies, not {}",
                kind.as_str()
            ),
        ));
    }
    if designs > MAX_DESIGNS {
        return Err(invalid(
            "study".into(),
            format!("{designs} designs is more than the {MAX_DESIGNS} a study may have"),
        ));
    }
    // Metrics.
    let needs_request = f.metric.iter().any(|m| m.kind.needs_pair());
    let request = match (&base.transmissibility, needs_request) {
        (Some(r), true) => Some(TransmissibilityRequest {
            // The first method as the file lists it (`methods` is in running order: a study
            // of ["harmonic_balance", "linear"] took linear's metrics).
            methods: vec![r.first_method],
            excitation_amplitudes: vec![r.excitation_amplitude],
            ..r.clone()
        }),
        (None, true) => {
            return Err(invalid(
                "metric".into(),
                format!(
                    "the transmissibility metrics read the base scenario's [transmissibility] section, and {} has none",
                    scenario_path.display()
                ),
            ));
        }
        (_, false) => None,
    };
    let mut metrics = Vec::new();
    for (i, m) in f.metric.iter().enumerate() {
        let at = |k: &str| format!("metric[{i}].{k}");
        let name_ok = !m.name.is_empty()
            && m.name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.' || c == '-');
        if !name_ok {
            return Err(invalid(
                at("name"),
                format!(
                    "{:?} must be a non-empty column name of letters, digits, _ . or -",
                    m.name
                ),
            ));
        }
        if metrics.iter().any(|q: &Metric| q.name == m.name)
            || parameters.iter().any(|p| p.key == m.name)
            || ["design", "status", "error"].contains(&m.name.as_str())
        {
            return Err(invalid(
                at("name"),
                format!("{} is already a column of study.csv", m.name),
            ));
        }
        let pair = match (m.kind.needs_pair(), &m.pair, &request) {
            (true, None, _) => {
                return Err(invalid(
                    at("pair"),
                    format!("a {} metric needs pair = \"input>output\"", m.kind.as_str()),
                ));
            }
            (true, Some(p), Some(req)) => {
                Some(parse_pair(p, req).map_err(|r| invalid(at("pair"), r))?)
            }
            (false, Some(_), _) => {
                return Err(invalid(
                    at("pair"),
                    format!("{} takes no pair", m.kind.as_str()),
                ));
            }
            _ => None,
        };
        if m.kind == MetricKind::CornerHz
            && let Some((i_in, i_out)) = pair
            && i_in != i_out
        {
            return Err(invalid(
                at("pair"),
                "corner_hz is defined for a diagonal pair (input = output axis)".into(),
            ));
        }
        let frequency_hz = match (m.kind, m.frequency_hz) {
            (MetricKind::AttenuationDb, Some(fr)) => {
                let req = request.as_ref().expect("checked above");
                let (lo, hi) = req
                    .frequencies_hz
                    .iter()
                    .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
                if !(fr.is_finite() && fr >= lo && fr <= hi) {
                    return Err(invalid(
                        at("frequency_hz"),
                        format!(
                            "{fr} Hz is outside the base scenario's transmissibility grid ({lo}–{hi} Hz)"
                        ),
                    ));
                }
                Some(fr)
            }
            (MetricKind::AttenuationDb, None) => {
                return Err(invalid(
                    at("frequency_hz"),
                    "attenuation_db needs frequency_hz".into(),
                ));
            }
            (_, Some(_)) => {
                return Err(invalid(
                    at("frequency_hz"),
                    "is only for attenuation_db".into(),
                ));
            }
            (_, None) => None,
        };
        let modal = matches!(m.kind, MetricKind::ModeHz | MetricKind::ModeDampingRatio);
        let index = match (modal, m.index) {
            (true, Some(k)) if (1..=6).contains(&k) => Some(k as usize),
            (true, Some(k)) => {
                return Err(invalid(
                    at("index"),
                    format!("{k} must be 1–6 (the payload's rigid-body modes, ascending)"),
                ));
            }
            (true, None) => {
                return Err(invalid(
                    at("index"),
                    format!("{} needs index (1-based)", m.kind.as_str()),
                ));
            }
            (false, Some(_)) => {
                return Err(invalid(
                    at("index"),
                    "is only for mode_hz and mode_damping_ratio".into(),
                ));
            }
            (false, None) => None,
        };
        metrics.push(Metric {
            name: m.name.clone(),
            kind: m.kind,
            pair,
            frequency_hz,
            index,
        });
    }
    let metric_index = |field: String, name: &str| -> Result<usize, ModelError> {
        metrics.iter().position(|m| m.name == name).ok_or_else(|| {
            invalid(
                field,
                format!(
                    "{name} is not a metric of the study (metrics: {})",
                    metrics
                        .iter()
                        .map(|m| m.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })
    };
    let (objective, constraints, designs) = if kind == StudyKind::Optimize {
        let Some(o) = &f.objective else {
            return Err(invalid(
                "objective".into(),
                "an optimize study needs [objective] with minimize (or maximize)".into(),
            ));
        };
        let (name, maximize, field) = match (&o.minimize, &o.maximize) {
            (Some(n), None) => (n, false, "objective.minimize"),
            (None, Some(n)) => (n, true, "objective.maximize"),
            _ => {
                return Err(invalid(
                    "objective".into(),
                    "give exactly one of minimize and maximize".into(),
                ));
            }
        };
        let metric = metric_index(field.into(), name)?;
        let max_evaluations = o.max_evaluations.unwrap_or(200);
        if !(1..=1_000_000).contains(&max_evaluations) {
            return Err(invalid(
                "objective.max_evaluations".into(),
                format!("{max_evaluations} must be in 1..=1000000"),
            ));
        }
        let mut constraints = Vec::new();
        for (i, c) in f.constraint.iter().enumerate() {
            let metric = metric_index(format!("constraint[{i}].metric"), &c.metric)?;
            if c.min.is_none() && c.max.is_none() {
                return Err(invalid(
                    format!("constraint[{i}]"),
                    "needs max, min or both".into(),
                ));
            }
            for (k, v) in [("min", c.min), ("max", c.max)] {
                if let Some(v) = v
                    && !v.is_finite()
                {
                    return Err(invalid(
                        format!("constraint[{i}].{k}"),
                        format!("{v} must be finite"),
                    ));
                }
            }
            if let (Some(lo), Some(hi)) = (c.min, c.max)
                && lo > hi
            {
                return Err(invalid(
                    format!("constraint[{i}].min"),
                    format!("min ({lo}) is above max ({hi})"),
                ));
            }
            constraints.push(Constraint {
                metric,
                min: c.min,
                max: c.max,
            });
        }
        (
            Some(Objective {
                metric,
                maximize,
                max_evaluations: max_evaluations as usize,
            }),
            constraints,
            max_evaluations,
        )
    } else {
        if f.objective.is_some() {
            return Err(invalid(
                "objective".into(),
                format!("is for optimize studies, not {}", kind.as_str()),
            ));
        }
        if !f.constraint.is_empty() {
            return Err(invalid(
                "constraint".into(),
                format!("is for optimize studies, not {}", kind.as_str()),
            ));
        }
        (None, Vec::new(), designs)
    };
    Ok(Study {
        path: path.to_path_buf(),
        fingerprint: String::new(),
        title: f
            .title
            .clone()
            .unwrap_or_else(|| format!("{} study of {}", kind.as_str(), base.title)),
        kind,
        seed: f.study.seed.unwrap_or(1),
        designs,
        scenario_path,
        scenario_text,
        base,
        request,
        parameters,
        metrics,
        objective,
        constraints,
    })
}

impl Domain {
    /// The point u ∈ [0, 1] of the box [low, high], linearly or in ln x.
    pub fn from_unit_box(low: f64, high: f64, log: bool, u: f64) -> f64 {
        if log {
            low * (high / low).powf(u)
        } else {
            low + u * (high - low)
        }
    }

    /// A representative value (first value, mean, median, midpoint): used to check the key.
    pub fn typical(&self) -> f64 {
        match self {
            Domain::Values(v) => v[0],
            Domain::Uniform { low, high, log } | Domain::Bounds { low, high, log } => {
                Domain::from_unit_box(*low, *high, *log, 0.5)
            }
            Domain::Normal { mean, .. } => *mean,
            Domain::Lognormal { median, .. } => *median,
        }
    }
}

type FieldError = (String, String);

fn parameter_domain(
    kind: StudyKind,
    p: &ParameterTable,
    at: &dyn Fn(&str) -> String,
) -> Result<Domain, FieldError> {
    let finite = |k: &str, v: f64| -> Result<f64, FieldError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err((at(k), format!("{v} must be finite")))
        }
    };
    let given = |k: &str, v: Option<f64>| -> Result<f64, FieldError> {
        match v {
            Some(v) => finite(k, v),
            None => Err((at(k), "is required".into())),
        }
    };
    let list = match (&p.values, p.start, p.stop, p.points) {
        (Some(v), None, None, None) => {
            if v.is_empty() {
                return Err((at("values"), "needs at least one value".into()));
            }
            for x in v {
                finite("values", *x)?;
            }
            if p.spacing.is_some() {
                return Err((at("spacing"), "is for start, stop and points".into()));
            }
            Some(v.clone())
        }
        (None, None, None, None) => None,
        (None, Some(a), Some(b), Some(n)) => {
            let (a, b) = (finite("start", a)?, finite("stop", b)?);
            if !(1..=1_000_000).contains(&n) {
                return Err((at("points"), format!("{n} must be in 1..=1000000")));
            }
            if n == 1 && a != b {
                return Err((
                    at("points"),
                    format!(
                        "points = 1 takes the one value start = stop (here {a} and {b}); use values = [...] or more points"
                    ),
                ));
            }
            let log = p.spacing == Some(ValueSpacing::Log);
            if log && !(a > 0.0 && b > 0.0) {
                return Err((
                    at("start"),
                    format!("log spacing needs start ({a}) and stop ({b}) > 0"),
                ));
            }
            Some(
                (0..n)
                    .map(|k| {
                        if n == 1 {
                            return a;
                        }
                        let u = k as f64 / (n - 1) as f64;
                        // Ends near the largest float overflowed the weighted forms (−1.7e308
                        // to 1.7e308 gave −inf and inf, rows the study's own table could not
                        // read back): those take forms that stay finite.
                        if log {
                            let x = a * (b / a).powf(u);
                            if x.is_finite() {
                                x
                            } else {
                                (a.ln() * (1.0 - u) + b.ln() * u).exp()
                            }
                        } else {
                            // Weighted ends: 0.0007…0.0013 in 7 points gives 0.0008, not
                            // 0.0007999999999999999.
                            let x = (a * (n - 1 - k) as f64 + b * k as f64) / (n - 1) as f64;
                            if x.is_finite() {
                                x
                            } else {
                                a * (1.0 - u) + b * u
                            }
                        }
                    })
                    .collect(),
            )
        }
        (Some(_), ..) => {
            return Err((
                at("values"),
                "give either values or start, stop and points".into(),
            ));
        }
        _ => {
            return Err((at("start"), "start, stop and points go together".into()));
        }
    };
    let check_unused = |names: &[(&str, bool)]| -> Result<(), FieldError> {
        for (k, present) in names {
            if *present {
                return Err((at(k), format!("is not used by a {} study", kind.as_str())));
            }
        }
        Ok(())
    };
    let bounds = |low: Option<f64>, high: Option<f64>| -> Result<(f64, f64), FieldError> {
        let (lo, hi) = (given("low", low)?, given("high", high)?);
        if !(lo < hi) {
            return Err((at("low"), format!("low ({lo}) must be below high ({hi})")));
        }
        // A value in the box is low + u·(high − low) (or low·(high/low)^u): both must stay
        // finite, or draws would be ±inf.
        if !(hi - lo).is_finite() || (lo > 0.0 && !(hi / lo).is_finite()) {
            return Err((
                at("low"),
                format!(
                    "the box [{lo:e}, {hi:e}] is wider than the largest float: its draws would overflow"
                ),
            ));
        }
        Ok((lo, hi))
    };
    // `spacing = "log"` on a box: ln-uniform draws, or an optimiser scaled in ln x.
    let log_box = |low: f64| -> Result<bool, FieldError> {
        match p.spacing {
            Some(ValueSpacing::Log) if !(low > 0.0) => {
                Err((at("spacing"), format!("log spacing needs low ({low}) > 0")))
            }
            Some(ValueSpacing::Log) => Ok(true),
            _ => Ok(false),
        }
    };
    let spacing_unused = p.spacing.is_some()
        && list.is_none()
        && !(matches!(kind, StudyKind::Optimize)
            || p.distribution == Some(DistributionName::Uniform));
    if spacing_unused {
        return Err((
            at("spacing"),
            "is for start/stop/points, a uniform distribution (log-uniform) and optimize boxes"
                .into(),
        ));
    }
    match kind {
        StudyKind::Grid => {
            check_unused(&[
                ("distribution", p.distribution.is_some()),
                ("low", p.low.is_some()),
                ("high", p.high.is_some()),
                ("mean", p.mean.is_some()),
                ("std", p.std.is_some()),
                ("median", p.median.is_some()),
                ("sigma", p.sigma.is_some()),
            ])?;
            list.map(Domain::Values).ok_or_else(|| {
                (
                    at("values"),
                    "a grid parameter needs values, or start, stop and points".into(),
                )
            })
        }
        StudyKind::Optimize => {
            check_unused(&[
                ("values", list.is_some()),
                ("distribution", p.distribution.is_some()),
                ("mean", p.mean.is_some()),
                ("std", p.std.is_some()),
                ("median", p.median.is_some()),
                ("sigma", p.sigma.is_some()),
            ])?;
            let (low, high) = bounds(p.low, p.high)?;
            Ok(Domain::Bounds {
                low,
                high,
                log: log_box(low)?,
            })
        }
        StudyKind::MonteCarlo | StudyKind::LatinHypercube => {
            if let Some(v) = list {
                check_unused(&[
                    ("distribution", p.distribution.is_some()),
                    ("low", p.low.is_some()),
                    ("high", p.high.is_some()),
                ])?;
                return Ok(Domain::Values(v));
            }
            let Some(d) = p.distribution else {
                return Err((
                    at("distribution"),
                    format!(
                        "a {} parameter needs distribution = \"uniform\" | \"normal\" | \"lognormal\" (or values)",
                        kind.as_str()
                    ),
                ));
            };
            match d {
                DistributionName::Uniform => {
                    check_unused(&[
                        ("mean", p.mean.is_some()),
                        ("std", p.std.is_some()),
                        ("median", p.median.is_some()),
                        ("sigma", p.sigma.is_some()),
                    ])?;
                    let (low, high) = bounds(p.low, p.high)?;
                    Ok(Domain::Uniform {
                        low,
                        high,
                        log: log_box(low)?,
                    })
                }
                DistributionName::Normal => {
                    check_unused(&[
                        ("low", p.low.is_some()),
                        ("high", p.high.is_some()),
                        ("median", p.median.is_some()),
                        ("sigma", p.sigma.is_some()),
                    ])?;
                    let mean = given("mean", p.mean)?;
                    let std = given("std", p.std)?;
                    if !(std > 0.0) {
                        return Err((at("std"), format!("{std} must be > 0")));
                    }
                    if !(mean.abs() + MAX_DRAWN_Z * std).is_finite() {
                        return Err((
                            at("std"),
                            format!(
                                "{std:e}: draws reach mean ± {MAX_DRAWN_Z}·std, beyond the largest float"
                            ),
                        ));
                    }
                    Ok(Domain::Normal { mean, std })
                }
                DistributionName::Lognormal => {
                    check_unused(&[
                        ("low", p.low.is_some()),
                        ("high", p.high.is_some()),
                        ("mean", p.mean.is_some()),
                        ("std", p.std.is_some()),
                    ])?;
                    let median = given("median", p.median)?;
                    let sigma = given("sigma", p.sigma)?;
                    if !(median > 0.0) {
                        return Err((at("median"), format!("{median} must be > 0")));
                    }
                    if !(sigma > 0.0) {
                        return Err((at("sigma"), format!("{sigma} must be > 0")));
                    }
                    if !(median * (MAX_DRAWN_Z * sigma).exp()).is_finite() {
                        return Err((
                            at("sigma"),
                            format!(
                                "{sigma}: draws reach median·exp({MAX_DRAWN_Z}·sigma), beyond the largest float (sigma is the standard deviation of ln x: 0.1 is about ±10 %)"
                            ),
                        ));
                    }
                    Ok(Domain::Lognormal { median, sigma })
                }
            }
        }
    }
}

/// The largest standard normal value a study draws, with margin (Box–Muller from 53-bit
/// uniforms reaches 8.7, the Latin hypercube's quantile of a million strata about 9.8):
/// a normal or lognormal parameter must stay finite out to it.
const MAX_DRAWN_Z: f64 = 10.0;

/// Parses `input>output` against the request's kind and inputs.
fn parse_pair(pair: &str, req: &TransmissibilityRequest) -> Result<(usize, usize), String> {
    let axes = req.kind.axes();
    let Some((a, b)) = pair.split_once('>') else {
        return Err(format!(
            "{pair:?} is not input>output (for example \"{0}>{0}\")",
            axes[2]
        ));
    };
    let axis = |s: &str| axes.iter().position(|x| *x == s.trim());
    if b.trim().starts_with("sensor:") {
        return Err(format!(
            "{pair:?}: study metrics read the six axes; sensor outputs (sensor:<name>:<quantity>) are not study metrics yet"
        ));
    }
    let (Some(i), Some(o)) = (axis(a), axis(b)) else {
        return Err(format!(
            "{pair:?}: the {} transmissibility's axes are {}",
            req.kind.as_str(),
            axes.join(", ")
        ));
    };
    let names = |v: &[usize]| v.iter().map(|k| axes[*k]).collect::<Vec<_>>().join(", ");
    if !req.outputs.contains(&o) {
        return Err(format!(
            "the output {} is not among the base scenario's transmissibility outputs ({}): no design would have its curve",
            axes[o],
            names(&req.outputs)
        ));
    }
    if !req.inputs.contains(&i) {
        return Err(format!(
            "the input {} is not among the base scenario's transmissibility inputs ({})",
            axes[i],
            names(&req.inputs)
        ));
    }
    Ok((i, o))
}

/// FNV-1a (64 bits) over the parts, each followed by a zero byte; as 16 hex digits.
pub fn fingerprint(parts: &[&[u8]]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        for b in p.iter().chain(std::iter::once(&0u8)) {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    format!("{h:016x}")
}

/// The reason of an edit error, without the location (which points into the edited text, not
/// a file the user has) and the key (named by the caller).
fn edit_reason(key: &str, e: ModelError) -> String {
    match e {
        ModelError::Invalid { field, reason, .. } if field == key => reason,
        ModelError::Invalid { field, reason, .. } => format!("{field}: {reason}"),
        // The parser's reason line: not its location, its snippet or its `field:` note.
        ModelError::Parse { message, .. } => message
            .lines()
            .rev()
            .map(str::trim)
            .find(|l| {
                !l.is_empty()
                    && !l.starts_with("TOML parse error")
                    && !l.starts_with("field:")
                    && !l.starts_with('|')
                    && !l.starts_with(|c: char| c.is_ascii_digit())
            })
            .unwrap_or_default()
            .to_string(),
        other => other.to_string(),
    }
}
