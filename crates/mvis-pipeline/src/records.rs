//! What the recorders are given: the run's metadata, the spectra and the transmissibility
//! curves, built from the analysis results.

use std::path::Path;

use mvis_analysis::transmissibility::Point;
use mvis_model::{Disturbance, IsolatorScenario};

use crate::transmissibility::TransmissibilityOutcome;

/// The recorder's channel group of a scenario's `[recording] channels` entry.
fn recorded_channel(c: mvis_model::isolator_scenario::RecordingChannel) -> mvis_record::Channels {
    use mvis_model::isolator_scenario::RecordingChannel as C;
    use mvis_record::Channels;
    match c {
        C::Poses => Channels::POSES,
        C::Scene => Channels::SCENE,
        C::Struts => Channels::STRUTS,
        C::Twist => Channels::TWIST,
        C::Disturbance => Channels::DISTURBANCE,
        C::BaseWrench => Channels::BASE_WRENCH,
        C::Transmissibility => Channels::TRANSMISSIBILITY,
        C::Spectra => Channels::SPECTRA,
        C::Sensors => Channels::SENSORS,
    }
}

/// What the recorders are told about a scenario: the rates and the 3D scene's
/// magnification come from the plan (`[recording] exaggeration` overrides the automatic
/// magnification), the recording id from the run's identity.
/// Without a plan (`mvis transmissibility` records no time series) the defaults apply.
pub(crate) fn run_meta(
    sc: &IsolatorScenario,
    plan: Option<&mvis_analysis::run_plan::RunPlan>,
    dir: &Path,
) -> mvis_record::RunMeta {
    let r = &sc.recording;
    let options = mvis_record::RecordingOptions {
        rate_hz: plan.map_or(mvis_analysis::run_plan::DEFAULT_RECORD_RATE_HZ, |p| {
            p.record_rate_hz
        }),
        channels: r
            .channels
            .as_ref()
            .map(|c| mvis_record::Channels::union(c.iter().map(|&c| recorded_channel(c))))
            .unwrap_or(mvis_record::Channels::ALL),
        magnification: r
            .exaggeration
            .unwrap_or_else(|| plan.map_or(1.0, |p| p.motion.magnification())),
        scene_rate_hz: mvis_record::scene::SCENE_RATE_HZ,
    };
    let boxes = |v: &[mvis_model::VisualBox]| {
        v.iter()
            .map(|b| mvis_record::SceneBox {
                size_m: b.size_m,
                pose: b.root_from_box,
            })
            .collect()
    };
    let iso = &sc.isolator;
    let model = serde_json::json!({
        "payload": {"mass_kg": iso.payload.mass_kg, "com_m": [iso.payload.com_m.x, iso.payload.com_m.y, iso.payload.com_m.z],
                    "inertia_kg_m2": (0..3).map(|i| (0..3).map(|j| iso.payload.inertia_kg_m2[(i, j)]).collect::<Vec<_>>()).collect::<Vec<_>>()},
        "base_anchors_m": iso.hexapod.base_anchors_m.iter().map(|a| [a.x, a.y, a.z]).collect::<Vec<_>>(),
        "payload_anchors_m": iso.hexapod.payload_anchors_m.iter().map(|a| [a.x, a.y, a.z]).collect::<Vec<_>>(),
        "strut_laws": iso.struts.iter().map(|s| s.law.name()).collect::<Vec<_>>(),
        "strut_parallel_stiffness_n_per_m": iso.struts.iter().map(|s| s.parallel_stiffness_n_per_m).collect::<Vec<_>>(),
        "base": match iso.base { mvis_hexapod::BaseKind::Fixed => "fixed", mvis_hexapod::BaseKind::Prescribed => "prescribed", mvis_hexapod::BaseKind::Free(_) => "free" },
        "internal_momentum_n_m_s": [iso.internal_momentum_n_m_s.x, iso.internal_momentum_n_m_s.y, iso.internal_momentum_n_m_s.z],
    });
    let version = crate::MVIS_VERSION;
    // The same scenario, seed and output folder give the same id (the outputs are
    // deterministic); any difference gives another.
    let dir_abs = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
    let command = if plan.is_some() {
        mvis_record::RecordingCommand::Run
    } else {
        mvis_record::RecordingCommand::Transmissibility
    };
    // The command too: `run` and `transmissibility` into one folder are two recordings.
    let id_source = format!(
        "{}\n{}\n{}\n{:?}\n{}\n{}",
        command.name(),
        dir_abs.display(),
        sc.path.display(),
        plan.and_then(|p| p.seed),
        version,
        sc.source_text
    );
    mvis_record::RunMeta {
        title: sc.title.clone(),
        recording_id: mvis_record::recording_id(&id_source),
        scenario_path: sc.path.display().to_string(),
        scenario_text: sc.source_text.clone(),
        urdf_files: sc
            .urdf_files
            .iter()
            .map(|(p, t)| (p.display().to_string(), t.clone()))
            .collect(),
        model_json: model.to_string(),
        mvis_version: version.to_string(),
        command,
        time_series: plan.is_some() && sc.has_time_series(),
        transmissibility: sc.records_transmissibility(),
        base_anchors_m: iso.hexapod.base_anchors_m,
        payload_anchors_m: iso.hexapod.payload_anchors_m,
        payload_com_m: iso.payload.com_m,
        payload_boxes: boxes(&sc.payload_visuals),
        base_boxes: boxes(&sc.base_visuals),
        base_moves: !matches!(iso.base, mvis_hexapod::BaseKind::Fixed),
        rotor_center_m: match &sc.disturbance {
            Disturbance::Cmg(m) => Some(m.spec.rotor_center_m),
            _ => None,
        },
        seed: match &sc.disturbance {
            Disturbance::Cmg(m) => Some(m.spec.seed),
            _ => None,
        },
        tension_scale_n: plan.map_or(1.0, |p| p.tension_scale_n),
        settle_s: sc.settle_s,
        duration_s: sc.duration_s,
        options,
        sensors: sc.sensors.clone(),
    }
}

/// The CMG run's spectra for the recordings: vector amplitude spectra of the transmitted
/// force and moment against the rigid mount's, and of the payload acceleration, with the
/// expected lines marked.
pub(crate) fn spectra_record(
    r: &mvis_analysis::cmg_run::CmgRunResult,
    plan: &mvis_analysis::run_plan::RunPlan,
) -> mvis_record::SpectraRecord {
    let s = &r.spectrum;
    let vector = |c: std::ops::Range<usize>| -> Vec<f64> {
        (0..s.frequencies_hz.len())
            .map(|k| {
                c.clone()
                    .map(|ch| s.amplitude[ch].get(k).copied().unwrap_or(0.0).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .collect()
    };
    let group =
        |name: &str, unit: &str, rigid: Vec<f64>, isolated: Vec<f64>| mvis_record::SpectrumGroup {
            name: name.into(),
            unit: unit.into(),
            rigid,
            isolated,
        };
    let lines = if r.lines.is_empty() {
        plan.lines_at_top_speed
            .iter()
            .map(|l| mvis_record::LineMark {
                frequency_hz: l.frequency_hz,
                label: format!("{} (at top speed)", l.kind.as_str()),
                amplitudes: Vec::new(),
            })
            .collect()
    } else {
        r.lines
            .iter()
            .map(|l| mvis_record::LineMark {
                frequency_hz: l.frequency_hz,
                label: l.kind(),
                amplitudes: vec![
                    Some((l.rigid_force_n, l.transmitted_force_n)),
                    Some((l.rigid_moment_n_m, l.transmitted_moment_n_m)),
                    None,
                ],
            })
            .collect()
    };
    mvis_record::SpectraRecord {
        frequencies_hz: s.frequencies_hz.clone(),
        groups: {
            let mut g = vec![
                group("force", "N", vector(6..9), vector(0..3)),
                group("moment", "N·m", vector(9..12), vector(3..6)),
                group("acceleration", "m/s²", Vec::new(), vector(12..15)),
            ];
            // Each sensor's acceleration and jitter (µrad), against the rigid mount where it
            // moves.
            for (k, sr) in r.sensors.iter().enumerate() {
                let c = mvis_analysis::cmg_run::sensor_channel(k);
                let rigid = |v: Vec<f64>| if sr.rigid_moves { v } else { Vec::new() };
                let urad = |v: Vec<f64>| v.into_iter().map(|x| x * 1e6).collect::<Vec<f64>>();
                g.push(group(
                    &format!("sensor/{}/acceleration", sr.sensor.name),
                    "m/s²",
                    rigid(vector(c + 9..c + 12)),
                    vector(c..c + 3),
                ));
                g.push(group(
                    &format!("sensor/{}/jitter", sr.sensor.name),
                    "µrad",
                    rigid(urad(vector(c + 15..c + 18))),
                    urad(vector(c + 6..c + 9)),
                ));
            }
            g
        },
        lines,
        waterfalls: Vec::new(),
    }
}

/// The transmissibility curves for the recordings, one per method, amplitude and pair.
pub(crate) fn transmissibility_record(
    t: &TransmissibilityOutcome,
) -> mvis_record::TransmissibilityRecord {
    let axes = t.kind.axes();
    let mut keys: Vec<(u8, u64, usize, usize)> = t
        .points
        .iter()
        .map(|p| {
            (
                p.method as u8,
                p.excitation_amplitude.to_bits(),
                p.input,
                p.output,
            )
        })
        .collect();
    keys.sort_unstable();
    keys.dedup();
    // The numbers transmissibility.csv holds: a structural zero is exactly 0 (its phase and
    // THD are round-off, which the recordings showed as numbers), a failed point none.
    let written =
        mvis_report::transmissibility_report::written_numbers(&t.points, &t.sensor_outputs);
    let curves = keys
        .into_iter()
        .filter_map(|(m, a, i, o)| {
            let mut c: Vec<(&Point, (f64, f64, f64))> = t
                .points
                .iter()
                .zip(&written)
                .filter(|(p, _)| {
                    p.method as u8 == m
                        && p.excitation_amplitude.to_bits() == a
                        && p.input == i
                        && p.output == o
                })
                // A failed point has no value: it is left out of the recorded curve
                // (summary.json and the CSV list it).
                .filter_map(|(p, n)| n.map(|n| (p, n)))
                .collect();
            c.sort_by(|x, y| x.0.frequency_hz.total_cmp(&y.0.frequency_hz));
            let first = c.first()?.0;
            Some(mvis_record::Curve {
                method: first.method.as_str().to_string(),
                excitation_amplitude: first.excitation_amplitude,
                input: axes[i].to_string(),
                output: mvis_model::transmissibility::output_name(t.kind, &t.sensor_outputs, o),
                frequency_hz: c.iter().map(|(p, _)| p.frequency_hz).collect(),
                magnitude: c.iter().map(|(_, n)| n.0).collect(),
                phase_deg: c.iter().map(|(_, n)| n.1).collect(),
                thd: c.iter().map(|(_, n)| n.2).collect(),
                stable: c.iter().map(|(p, _)| p.stable).collect(),
                settled: c.iter().map(|(p, _)| p.settled).collect(),
            })
        })
        .collect();
    mvis_record::TransmissibilityRecord {
        kind: t.kind.as_str().to_string(),
        excitation: t.summary.excitation.to_string(),
        curves,
        bode_png: Some(t.png.clone()),
    }
}

#[cfg(test)]
mod tests {
    /// The scenario's channel names and the recorder's (used in outputs) are one table.
    #[test]
    fn scenario_channels_map_to_the_recorder_channels_of_the_same_name() {
        use mvis_model::isolator_scenario::RecordingChannel;
        assert_eq!(
            RecordingChannel::ALL.len(),
            mvis_record::Channels::NAMES.len()
        );
        for c in RecordingChannel::ALL {
            let bits = mvis_record::Channels::NAMES
                .iter()
                .find(|(n, _)| *n == c.as_str())
                .map(|(_, b)| *b);
            assert_eq!(Some(super::recorded_channel(c)), bits, "{c:?}");
        }
        assert_eq!(
            mvis_record::Channels::union(RecordingChannel::ALL.map(super::recorded_channel)),
            mvis_record::Channels::ALL
        );
    }
}
