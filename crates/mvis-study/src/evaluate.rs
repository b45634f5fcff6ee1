//! One design: the base scenario's text with the parameters set (`mvis_model::edit`),
//! validated like a file, then the modal check and the metrics.
//!
//! The transmissibility metrics are those `mvis transmissibility` reports in its summary for
//! the same design: the base scenario's `[transmissibility]` request with its first method and
//! smallest amplitude ([`mvis_analysis::transmissibility::metrics`]), refined on the exact FRF for
//! the linear method ([`mvis_analysis::transmissibility::refine_linear_metrics`]: the peak by
//! golden-section search, the corner by bisection, |T| at `frequency_hz` exactly); the other
//! methods read their grid (`attenuation_db` log-interpolated between grid points). `mode_hz`
//! is the frequency (|λ|/2π) of the linearised payload's rigid-body mode `index`, ascending,
//! after the same passivity check as `mvis modes`.

use mvis_analysis::transmissibility::{
    Method, base_for, equivalent_linear, harmonic_balance, linear, linear_prepared, metrics,
    prepared_frf, refine_linear_metrics, refine_linear_metrics_prepared, spec_from_request,
    stepped_sine,
};
use mvis_model::ModelError;

use crate::file::{MetricKind, Study};

/// Why a design failed (one line, for the `error` column).
fn one_line(s: String) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn model_error(e: ModelError) -> String {
    one_line(match e {
        // The location would point into the edited text, not a file the user has: name the
        // field and the reason.
        ModelError::Invalid { field, reason, .. } => format!("{field}: {reason}"),
        other => other.to_string(),
    })
}

/// The scenario warnings (an oil temperature outside what oils see, a unit slip) that the
/// study's parameters reach and the base scenario does not have: each parameter set alone
/// on the base scenario to each value of its list (its least and largest of more than 256)
/// or to the ends of its range (a box's bounds, mean ± 3 std, median·e^(±3σ)). A design's
/// row records only its metrics or its error, so without this a study of 2000 °C oil was all
/// `ok` rows. A value the scenario refuses is skipped here (its designs fail, with the
/// reason in their rows).
pub fn range_warnings(study: &Study) -> Vec<String> {
    use crate::file::Domain;
    let warnings_with = |edit: Option<(&str, f64)>| -> Option<Vec<String>> {
        let edits: Vec<(&str, toml::Value)> = edit
            .map(|(k, v)| (k, toml::Value::Float(v)))
            .into_iter()
            .collect();
        mvis_model::edit::with_values(&study.scenario_path, &study.scenario_text, &edits)
            .ok()
            .map(|(_, sc)| sc.warnings)
    };
    let base = warnings_with(None).unwrap_or_default();
    let mut out: Vec<String> = Vec::new();
    for p in &study.parameters {
        let values: Vec<f64> = match &p.domain {
            Domain::Values(v) if v.len() <= 256 => v.clone(),
            Domain::Values(v) => vec![
                v.iter().copied().fold(f64::INFINITY, f64::min),
                v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            ],
            Domain::Uniform { low, high, .. } | Domain::Bounds { low, high, .. } => {
                vec![*low, *high]
            }
            Domain::Normal { mean, std } => vec![mean - 3.0 * std, mean + 3.0 * std],
            Domain::Lognormal { median, sigma } => {
                vec![median * (-3.0 * sigma).exp(), median * (3.0 * sigma).exp()]
            }
        };
        for x in values {
            for w in warnings_with(Some((p.key.as_str(), x))).unwrap_or_default() {
                if !base.contains(&w) {
                    let line = format!("at {} = {x}: {w}", p.key);
                    if !out.contains(&line) {
                        out.push(line);
                    }
                }
            }
        }
    }
    out
}

/// The metric values of the design with `values` (in the order of `study.metrics`), or why
/// it failed. `keep_going` is polled by a stepped sine between frequencies.
pub fn evaluate(
    study: &Study,
    values: &[f64],
    keep_going: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<f64>, String> {
    let edits: Vec<(&str, toml::Value)> = study
        .parameters
        .iter()
        .zip(values)
        .map(|(p, v)| (p.key.as_str(), toml::Value::Float(*v)))
        .collect();
    let (_, sc) = mvis_model::edit::with_values(&study.scenario_path, &study.scenario_text, &edits)
        .map_err(model_error)?;
    let modes = mvis_analysis::analyse_modes(&sc.isolator, None).map_err(|e| {
        let e = e.to_string();
        one_line(if e.starts_with("modes") {
            e
        } else {
            format!("modes: {e}")
        })
    })?;
    let curves = match (&study.request, &sc.transmissibility) {
        (Some(_), Some(req)) => {
            let mut spec = spec_from_request(&sc.isolator, req);
            let mut inputs: Vec<usize> = study
                .metrics
                .iter()
                .filter_map(|m| m.pair)
                .map(|p| p.0)
                .collect();
            inputs.sort_unstable();
            inputs.dedup();
            spec.inputs = inputs;
            let attenuation: Vec<f64> = study
                .metrics
                .iter()
                .filter_map(|m| m.frequency_hz)
                .collect();
            // The first method as the file lists it (the design's request is re-resolved from
            // the edited text, its `methods` in running order: ["equivalent_linear", "linear"]
            // still took linear's numbers under an equivalent_linear label).
            let method = req.first_method;
            let fail = |e: mvis_analysis::transmissibility::TransmissibilityError| {
                one_line(format!("transmissibility ({}): {e}", method.as_str()))
            };
            // The linear method on the model the modes were found for (a fixed base for a
            // force transmissibility): one linearisation, one eigen-decomposition and one
            // prepared FRF serve the modes, the curve and the refinement.
            let reuse = method == Method::Linear && base_for(req.kind) == sc.isolator.base;
            let prepared = reuse.then(|| {
                prepared_frf(
                    &modes.linear,
                    req.kind,
                    &spec.reference_point_m,
                    Some(&modes.eigenvalues),
                )
            });
            let points = match (method, &prepared) {
                (Method::Linear, Some(frf)) => linear_prepared(frf, &spec),
                (Method::Linear, None) => linear(&sc.isolator, &spec),
                (Method::EquivalentLinear, _) => equivalent_linear(&sc.isolator, &spec),
                (Method::TimeDomain, _) => stepped_sine(&sc.isolator, &spec, keep_going),
                (Method::HarmonicBalance, _) => harmonic_balance(&sc.isolator, &spec),
            }
            .map_err(fail)?;
            if let Some(p) = points.iter().find(|p| !p.value.is_finite()) {
                return Err(format!(
                    "harmonic balance did not converge at {} Hz (input {})",
                    p.frequency_hz,
                    req.kind.axes()[p.input]
                ));
            }
            let mut m = metrics(&points, &attenuation);
            m.retain(|c| {
                study
                    .metrics
                    .iter()
                    .any(|x| x.pair == Some((c.input, c.output)))
            });
            match &prepared {
                Some(frf) => {
                    let f: Vec<f64> = modes.modes.rigid.iter().map(|r| r.frequency_hz).collect();
                    refine_linear_metrics_prepared(frf, &f, &spec, &mut m);
                }
                None => refine_linear_metrics(&sc.isolator, &spec, &mut m).map_err(fail)?,
            }
            m
        }
        (Some(_), None) => {
            return Err("the edited scenario has no [transmissibility] section".into());
        }
        (None, _) => Vec::new(),
    };
    let axes = study
        .request
        .as_ref()
        .map(|r| r.kind.axes())
        .unwrap_or_default();
    // The isolation modes: a free bus's zero-frequency rigid motions are not counted.
    let isolation_modes: Vec<&mvis_hexapod::Mode> = modes
        .modes
        .rigid
        .iter()
        .filter(|r| r.frequency_hz > 0.0)
        .collect();
    study
        .metrics
        .iter()
        .map(|m| {
            let value = match m.kind {
                MetricKind::ModeHz | MetricKind::ModeDampingRatio => {
                    let k = m.index.unwrap_or(1);
                    let mode = isolation_modes.get(k - 1).ok_or_else(|| {
                        format!(
                            "{}: the model has {} rigid-body modes of non-zero frequency, not {k}",
                            m.name,
                            isolation_modes.len()
                        )
                    })?;
                    if m.kind == MetricKind::ModeHz {
                        mode.frequency_hz
                    } else {
                        mode.damping_ratio
                    }
                }
                kind => {
                    let (i, o) = m.pair.unwrap_or((0, 0));
                    let c = curves
                        .iter()
                        .find(|c| c.input == i && c.output == o)
                        .ok_or_else(|| format!("{}: no curve {}>{}", m.name, axes[i], axes[o]))?;
                    match kind {
                        MetricKind::PeakDb => 20.0 * c.peak_magnitude.max(1e-300).log10(),
                        MetricKind::PeakHz => c.peak_frequency_hz,
                        MetricKind::CornerHz => c.corner_frequency_hz.ok_or_else(|| {
                            format!(
                                "{}: |T| of {}>{} does not fall below 0 dB above its peak within the frequency grid",
                                m.name, axes[i], axes[o]
                            )
                        })?,
                        MetricKind::AttenuationDb => {
                            let f = m.frequency_hz.unwrap_or(0.0);
                            c.attenuation_db
                                .iter()
                                .find(|(x, _)| *x == f)
                                .and_then(|(_, db)| *db)
                                .ok_or_else(|| {
                                    format!("{}: {f} Hz is outside the design's frequency grid", m.name)
                                })?
                        }
                        MetricKind::ModeHz | MetricKind::ModeDampingRatio => {
                            return Err(format!("{}: a modal metric reads no curve", m.name));
                        }
                    }
                }
            };
            if value.is_finite() {
                Ok(value)
            } else {
                Err(format!("{}: the value is not finite ({value})", m.name))
            }
        })
        .collect()
}
