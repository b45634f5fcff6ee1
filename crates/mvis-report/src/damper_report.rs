//! Outputs of `mvis damper`: `summary.json`, one CSV history per case, and SVG figures
//! (per case: force decomposition over time and hysteresis loop; for multi-case files, one
//! overlay chart per figure kind, as in the paper's Figs. 27–41).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use mvis_analysis::damper_cases::CaseResult;
use mvis_damper::{DamperParams, SteadyHarmonic};
use mvis_model::DamperScenario;
use serde::Serialize;

use crate::plot::{Chart, Series, render_svg};
use crate::{ReportError, write_atomic};

/// The `linear` and `equivalent_linear` blocks of `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct SteadyJson {
    /// x0·|H(jω)| \[N\].
    pub force_amplitude_n: f64,
    /// k_eq [N/m].
    pub stiffness_n_per_m: f64,
    /// c_eq [N·s/m].
    pub damping_n_s_per_m: f64,
    /// π·c_eq·ω·x0² \[J\].
    pub energy_per_cycle_j: f64,
    /// arg H(jω) \[deg\].
    pub phase_deg: f64,
}

impl From<&SteadyHarmonic> for SteadyJson {
    fn from(s: &SteadyHarmonic) -> Self {
        Self {
            force_amplitude_n: s.force_amplitude_n,
            stiffness_n_per_m: s.stiffness_n_per_m,
            damping_n_s_per_m: s.damping_n_s_per_m,
            energy_per_cycle_j: s.energy_per_cycle_j,
            phase_deg: s.phase_rad.to_degrees(),
        }
    }
}

/// The `equivalent_linear` block: the steady fields plus the fixed point.
#[derive(Clone, Debug, Serialize)]
pub struct EquivalentLinearJson {
    /// Steady response fields.
    #[serde(flatten)]
    pub steady: SteadyJson,
    /// Root case of the equivalent-linear damper.
    pub root_case: &'static str,
    /// Amplitude of the mean orifice speed U [m/s].
    pub orifice_speed_amplitude_m_s: f64,
    /// Re at U.
    pub reynolds: f64,
    /// c(U).
    pub resistance_factor: f64,
}

/// The `time_domain` block.
#[derive(Clone, Debug, Serialize)]
pub struct TimeDomainJson {
    /// Peak |F| of the steady cycle \[N\].
    pub force_amplitude_n: f64,
    /// Loop area ∮F dx of the steady cycle \[J\].
    pub energy_per_cycle_j: f64,
    /// Periods simulated until the cycle repeated.
    pub cycles_run: usize,
    /// Relative change of peak and loop area between the last two periods.
    pub cycle_to_cycle_change: f64,
    /// Steps per period.
    pub steps_per_cycle: usize,
    /// Peak orifice Reynolds number in the steady cycle.
    pub peak_reynolds: f64,
    /// Peak c − 1 in the steady cycle.
    pub peak_resistance_factor_minus_one: f64,
}

/// Damper parameters and derived quantities, for reference.
#[derive(Clone, Debug, Serialize)]
pub struct DamperJson {
    /// The scenario fields (SI, ν in cSt: at the oil's temperature).
    #[serde(flatten)]
    pub params: DamperParams,
    /// The oil's temperature \[°C\] (with a temperature key).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub temperature_c: Option<f64>,
    /// Where the table's viscosity is given \[°C\] (with a temperature key).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference_temperature_c: Option<f64>,
    /// The VTC of the law (with a temperature key).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub viscosity_temperature_coefficient: Option<f64>,
    /// R_h [Pa·s/m³].
    pub laminar_resistance_pa_s_m3: f64,
    /// K0 [N/m].
    pub oil_stiffness_n_per_m: f64,
    /// A_P²R_h [N·s/m].
    pub low_frequency_damping_n_s_per_m: f64,
    /// A1 [1/s].
    pub a1_per_s: f64,
    /// A3 [1/s²].
    pub a3_per_s2: f64,
    /// Ω_F/2π \[Hz\].
    pub fluid_natural_frequency_hz: f64,
    /// Δ [1/s²].
    pub discriminant_per_s2: f64,
}

/// One entry of `cases`.
#[derive(Clone, Debug, Serialize)]
pub struct CaseJson {
    /// Case name.
    pub name: String,
    /// f \[Hz\].
    pub frequency_hz: f64,
    /// x0 \[m\].
    pub amplitude_m: f64,
    /// `complex` | `distinct_real` | `repeated` (linear model).
    pub root_case: &'static str,
    /// Closed form without entrance effect.
    pub linear: SteadyJson,
    /// Closed form with the entrance effect at its fixed point.
    pub equivalent_linear: EquivalentLinearJson,
    /// Entrance-effect law integrated in time.
    pub time_domain: TimeDomainJson,
    /// The damper of this case.
    pub damper: DamperJson,
    /// The CSV history file, relative to the output folder.
    pub history_csv: String,
}

/// `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct DamperSummary {
    /// `"damper"`.
    pub command: &'static str,
    /// The scenario file.
    pub scenario: String,
    /// The scenario title.
    pub title: String,
    /// mvis version.
    pub mvis_version: &'static str,
    /// Accepted but doubtful inputs.
    pub warnings: Vec<String>,
    /// The cases, in file order.
    pub cases: Vec<CaseJson>,
}

/// Builds the summary.
pub fn summary(scenario: &DamperScenario, results: &[CaseResult]) -> DamperSummary {
    DamperSummary {
        command: "damper",
        scenario: scenario.path.display().to_string(),
        title: scenario.title.clone(),
        mvis_version: env!("CARGO_PKG_VERSION"),
        warnings: scenario.warnings.clone(),
        cases: results.iter().map(case_json).collect(),
    }
}

fn case_json(r: &CaseResult) -> CaseJson {
    let p = &r.case.params;
    let d = &r.derived;
    let eq = &r.equivalent_linear;
    let td = &r.time_domain;
    CaseJson {
        name: r.case.name.clone(),
        frequency_hz: r.case.frequency_hz,
        amplitude_m: r.case.amplitude_m,
        root_case: r.root_case.as_str(),
        linear: SteadyJson::from(&r.linear),
        equivalent_linear: EquivalentLinearJson {
            steady: SteadyJson::from(&eq.steady),
            root_case: eq.root_case().as_str(),
            orifice_speed_amplitude_m_s: eq.orifice_speed_amplitude_m_s,
            reynolds: eq.reynolds,
            resistance_factor: eq.resistance_factor,
        },
        time_domain: TimeDomainJson {
            force_amplitude_n: td.cycle.metrics.peak_force_n,
            energy_per_cycle_j: td.cycle.metrics.energy_per_cycle_j,
            cycles_run: td.cycle.cycles_run,
            cycle_to_cycle_change: td.cycle.cycle_to_cycle_change,
            steps_per_cycle: td.steps_per_cycle,
            peak_reynolds: td.peak_reynolds,
            peak_resistance_factor_minus_one: td.peak_resistance_factor_minus_one,
        },
        damper: DamperJson {
            params: *p,
            temperature_c: r.case.oil.map(|o| o.temperature_c),
            reference_temperature_c: r.case.oil.map(|o| o.reference_temperature_c),
            viscosity_temperature_coefficient: r
                .case
                .oil
                .map(|o| o.viscosity_temperature_coefficient),
            laminar_resistance_pa_s_m3: d.laminar_resistance_pa_s_m3,
            oil_stiffness_n_per_m: d.oil_stiffness_n_per_m,
            low_frequency_damping_n_s_per_m: d.low_frequency_damping_n_s_per_m,
            a1_per_s: d.a1_per_s,
            a3_per_s2: d.a3_per_s2,
            fluid_natural_frequency_hz: d.fluid_natural_frequency_rad_s
                / (2.0 * std::f64::consts::PI),
            discriminant_per_s2: d.discriminant_per_s2,
        },
        history_csv: format!("{}.csv", r.case.name),
    }
}

/// Column names of the per-case CSV history.
pub const HISTORY_COLUMNS: [&str; 14] = [
    "t_s",
    "x_m",
    "v_m_s",
    "linear_force_n",
    "linear_elastic_n",
    "linear_damping_n",
    "linear_transient_n",
    "entrance_force_n",
    "equivalent_linear_elastic_n",
    "equivalent_linear_damping_n",
    "equivalent_linear_transient_n",
    "entrance_equivalent_linear_force_n",
    "entrance_pressure_difference_pa",
    "entrance_flow_m3_s",
];

/// The CSV history of one case (full precision, `{:e}`-free decimal via Rust's shortest
/// round-trip formatting).
pub fn history_csv(r: &CaseResult) -> String {
    let mut out = HISTORY_COLUMNS.join(",");
    out.push('\n');
    for h in &r.history {
        let row = [
            h.t_s,
            h.displacement_m,
            h.velocity_m_s,
            h.linear_force_n,
            h.linear_elastic_n,
            h.linear_damping_n,
            h.linear_transient_n,
            h.entrance_force_n,
            h.equivalent_linear_elastic_n,
            h.equivalent_linear_damping_n,
            h.equivalent_linear_transient_n,
            h.entrance_equivalent_linear_force_n,
            h.entrance_pressure_difference_pa,
            h.entrance_flow_m3_s,
        ];
        for (i, v) in row.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            let _ = write!(out, "{v}");
        }
        out.push('\n');
    }
    out
}

fn decomposition_chart(r: &CaseResult) -> Vec<Chart> {
    let h = &r.history;
    let pick = |f: fn(&mvis_analysis::damper_cases::HistoryRow) -> f64| {
        h.iter().map(|row| (row.t_s, f(row))).collect::<Vec<_>>()
    };
    vec![
        Chart::new(
            format!("{}: linear law (R = R_h), decomposition", r.case.name),
            "time [s]",
            "force [N]",
            vec![
                Series::solid("F (total)", pick(|r| r.linear_force_n)),
                Series::solid("F_damping = c_eq·ẋ", pick(|r| r.linear_damping_n)),
                Series::solid("F_elastic = k_eq·x", pick(|r| r.linear_elastic_n)),
                Series::solid("F_transient", pick(|r| r.linear_transient_n)),
            ],
        ),
        Chart::new(
            format!("{}: entrance effect, decomposition", r.case.name),
            "time [s]",
            "force [N]",
            vec![
                Series::solid("F (time domain)", pick(|r| r.entrance_force_n)),
                Series::solid(
                    "F_damping (equivalent-linear)",
                    pick(|r| r.equivalent_linear_damping_n),
                ),
                Series::solid(
                    "F_elastic (equivalent-linear)",
                    pick(|r| r.equivalent_linear_elastic_n),
                ),
                Series::solid(
                    "F_transient (equivalent-linear)",
                    pick(|r| r.equivalent_linear_transient_n),
                ),
                Series::dashed(
                    "F (equivalent-linear)",
                    pick(|r| r.entrance_equivalent_linear_force_n),
                ),
            ],
        ),
    ]
}

fn ellipse(s: &SteadyHarmonic, n: usize) -> Vec<(f64, f64)> {
    (0..=n)
        .map(|k| {
            let th = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
            let x = s.amplitude_m * th.sin();
            let v = s.amplitude_m * s.omega_rad_s * th.cos();
            (x * 1e3, s.stiffness_n_per_m * x + s.damping_n_s_per_m * v)
        })
        .collect()
}

fn time_domain_loop(r: &CaseResult) -> Vec<(f64, f64)> {
    r.time_domain
        .cycle
        .samples
        .iter()
        .map(|s| (s.displacement_m * 1e3, s.force_n))
        .collect()
}

fn hysteresis_chart(r: &CaseResult) -> Chart {
    Chart::new(
        format!("{}: hysteresis loop (steady cycle)", r.case.name),
        "displacement x [mm]",
        "force [N]",
        vec![
            Series::solid("entrance effect, time domain", time_domain_loop(r)),
            Series::dashed(
                "entrance effect, equivalent-linear",
                ellipse(&r.equivalent_linear.steady, 400),
            ),
            Series::dashed("linear (R = R_h)", ellipse(&r.linear, 400)),
        ],
    )
}

fn label(r: &CaseResult) -> String {
    r.case.name.clone()
}

/// Writes everything into `out_dir` (created if needed). Returns the files written.
pub fn write_damper_outputs(
    out_dir: &Path,
    scenario: &DamperScenario,
    results: &[CaseResult],
) -> Result<Vec<PathBuf>, ReportError> {
    std::fs::create_dir_all(out_dir).map_err(|source| ReportError::Io {
        path: out_dir.to_path_buf(),
        source,
    })?;
    // Every file is rendered and checked first, then written: a case whose history is not
    // finite fails the command before any file of the set is written (an earlier case's CSV
    // no longer stays behind beside no summary).
    let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    let mut put = |name: String, bytes: &[u8]| -> Result<(), ReportError> {
        files.push((out_dir.join(name), bytes.to_vec()));
        Ok(())
    };
    for r in results {
        put(format!("{}.csv", r.case.name), history_csv(r).as_bytes())?;
        put(
            format!("{}_force.svg", r.case.name),
            render_svg(&decomposition_chart(r), 1000, 420)?.as_bytes(),
        )?;
        put(
            format!("{}_hysteresis.svg", r.case.name),
            render_svg(&[hysteresis_chart(r)], 800, 600)?.as_bytes(),
        )?;
    }
    if results.len() > 1 {
        let title = &scenario.title;
        let overlay = |title: String, x_label: &str, y_label: &str, series: Vec<Series>| {
            Chart::new(title, x_label, y_label, series)
        };
        let hyst = overlay(
            format!("{title}: hysteresis loops (entrance effect, time domain)"),
            "displacement x [mm]",
            "force [N]",
            results
                .iter()
                .map(|r| Series::solid(label(r), time_domain_loop(r)))
                .collect(),
        );
        let split: Vec<_> = results
            .iter()
            .map(|r| (label(r), r.time_domain_restoring_split()))
            .collect();
        let elastic = overlay(
            format!("{title}: nonlinear elastic force over the steady cycle"),
            "phase t/T [-]",
            "elastic force [N]",
            split
                .iter()
                .map(|(l, s)| Series::solid(l.clone(), s.iter().map(|p| (p.0, p.1)).collect()))
                .collect(),
        );
        let damping = overlay(
            format!("{title}: nonlinear damping force over the steady cycle"),
            "phase t/T [-]",
            "damping force [N]",
            split
                .iter()
                .map(|(l, s)| Series::solid(l.clone(), s.iter().map(|p| (p.0, p.2)).collect()))
                .collect(),
        );
        let force = overlay(
            format!("{title}: force from rest (entrance effect, time domain)"),
            "time [s]",
            "force [N]",
            results
                .iter()
                .map(|r| {
                    Series::solid(
                        label(r),
                        r.history
                            .iter()
                            .map(|h| (h.t_s, h.entrance_force_n))
                            .collect(),
                    )
                })
                .collect(),
        );
        put(
            "overlay_hysteresis.svg".into(),
            render_svg(&[hyst], 900, 650)?.as_bytes(),
        )?;
        put(
            "overlay_elastic_force.svg".into(),
            render_svg(&[elastic], 900, 500)?.as_bytes(),
        )?;
        put(
            "overlay_damping_force.svg".into(),
            render_svg(&[damping], 900, 500)?.as_bytes(),
        )?;
        put(
            "overlay_force_history.svg".into(),
            render_svg(&[force], 1000, 500)?.as_bytes(),
        )?;
    }
    let json = crate::json_checked(&out_dir.join("summary.json"), &summary(scenario, results))?;
    // summary.json last: its presence means the folder is complete.
    put("summary.json".into(), format!("{json}\n").as_bytes())?;
    for (path, bytes) in &files {
        if path.extension().is_some_and(|e| e == "csv")
            && let Some(field) = crate::atomic::non_finite_csv_cell(bytes)
        {
            return Err(ReportError::NonFinite {
                path: path.clone(),
                field,
            });
        }
    }
    let mut written = Vec::new();
    for (path, bytes) in files {
        write_atomic(&path, &bytes)?;
        written.push(path);
    }
    Ok(written)
}
