//! An amplitude family's answer per level: the peak, where it is, the fluid struts' regime,
//! and each strut's equivalent stiffness and damping at the peak.

use super::*;

/// One amplitude of a family.
#[derive(Clone, Debug, PartialEq)]
pub struct AmplitudePeak {
    /// Excitation amplitude (in the spec's unit: N, N·m, m, rad, m/s² or rad/s²).
    pub excitation_amplitude: f64,
    /// The method the peaks are read from: the most exact present, in the order
    /// harmonic_balance, time_domain, equivalent_linear, linear.
    pub method: Method,
    /// The regime of that method at this amplitude over the sweep: (peak orifice Re, peak
    /// c − 1); `None` without fluid_entrance struts or for the linear method.
    pub regime: Option<(f64, f64)>,
    /// Per input axis (ascending): its diagonal pair's peak.
    pub inputs: Vec<InputPeak>,
}

/// The peak of one input's diagonal pair at one amplitude.
#[derive(Clone, Debug, PartialEq)]
pub struct InputPeak {
    /// Input axis (0–5); the pair is input → input.
    pub input: usize,
    /// Peak |T|: found exactly between the grid neighbours of the grid's maximum for
    /// harmonic balance ([`refine_peak`]); for the other methods the vertex of the parabola
    /// through the grid maximum and its neighbours (ln f, dB; [`parabolic_peak`]).
    pub peak_magnitude: f64,
    /// Its frequency \[Hz\].
    pub peak_frequency_hz: f64,
    /// Each strut's describing function at the peak (harmonic balance at this amplitude,
    /// input and frequency); `None` where Newton did not converge there.
    pub struts: Option<Vec<StrutEquivalent>>,
}

/// The grid neighbours of the grid's maximum (`None` at either end of the grid).
fn grid_bracket(f: &[f64], m: &[f64]) -> Option<(f64, f64)> {
    let (i, _) = m.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    (i > 0 && i + 1 < f.len()).then(|| (f[i - 1], f[i + 1]))
}

/// The method whose points answer for a level: the most exact present.
fn preferred(points: &[Point]) -> Option<Method> {
    [
        Method::HarmonicBalance,
        Method::TimeDomain,
        Method::EquivalentLinear,
        Method::Linear,
    ]
    .into_iter()
    .find(|m| points.iter().any(|p| p.method == *m))
}

/// Per amplitude of `points` (ascending): the preferred method's regime and, per input, its
/// diagonal pair's peak with the struts' describing functions there. `spec` is the family's spec (its
/// own amplitude is replaced by each level's).
pub fn amplitude_peaks(
    isolator: &Isolator,
    spec: &Spec,
    points: &[Point],
) -> Result<Vec<AmplitudePeak>, TransmissibilityError> {
    let Some(method) = preferred(points) else {
        return Ok(Vec::new());
    };
    let mut amplitudes: Vec<f64> = points.iter().map(|p| p.excitation_amplitude).collect();
    amplitudes.sort_by(f64::total_cmp);
    amplitudes.dedup();
    let mut inputs: Vec<usize> = points.iter().map(|p| p.input).collect();
    inputs.sort();
    inputs.dedup();
    let mut out = Vec::with_capacity(amplitudes.len());
    for a in amplitudes {
        let level: Vec<&Point> = points
            .iter()
            .filter(|p| p.method == method && p.excitation_amplitude == a)
            .collect();
        let regime = level
            .iter()
            .filter_map(|p| p.regime)
            .reduce(|x, y| (x.0.max(y.0), x.1.max(y.1)));
        let level_spec = Spec {
            excitation_amplitude: a,
            ..spec.clone()
        };
        let mut peaks = Vec::with_capacity(inputs.len());
        for &j in &inputs {
            let mut curve: Vec<&&Point> = level
                .iter()
                .filter(|p| p.input == j && p.output == j && p.value.is_finite())
                .collect();
            curve.sort_by(|x, y| x.frequency_hz.total_cmp(&y.frequency_hz));
            let f: Vec<f64> = curve.iter().map(|p| p.frequency_hz).collect();
            let m: Vec<f64> = curve.iter().map(|p| p.value.norm()).collect();
            let Some(parabolic) = parabolic_peak(&f, &m) else {
                continue;
            };
            // Harmonic balance solves at any frequency: its peak is found exactly between
            // the grid neighbours of the grid's maximum; the other methods take the
            // parabola's vertex.
            let (peak_frequency_hz, peak_magnitude) = match grid_bracket(&f, &m) {
                Some((lo, hi)) if method == Method::HarmonicBalance => {
                    refine_peak(isolator, &level_spec, j, lo, hi)?
                        .filter(|r| r.1 >= m.iter().copied().fold(0.0, f64::max))
                        .unwrap_or(parabolic)
                }
                _ => parabolic,
            };
            peaks.push(InputPeak {
                input: j,
                peak_magnitude,
                peak_frequency_hz,
                struts: strut_equivalents(isolator, &level_spec, j, peak_frequency_hz)?,
            });
        }
        out.push(AmplitudePeak {
            excitation_amplitude: a,
            method,
            regime,
            inputs: peaks,
        });
    }
    Ok(out)
}
