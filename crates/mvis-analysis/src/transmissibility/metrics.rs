//! Curve metrics: the peak, its frequency, the corner, the attenuation at given frequencies
//! (interpolated on the grid), refined on the linear model.

use super::*;

/// Curve metrics of one input/output pair.
#[derive(Clone, Debug, PartialEq)]
pub struct PairMetrics {
    /// Method.
    pub method: Method,
    /// Excitation amplitude of the curve.
    pub excitation_amplitude: f64,
    /// Input axis.
    pub input: usize,
    /// Output axis.
    pub output: usize,
    /// Peak |T| and its frequency \[Hz\].
    pub peak_magnitude: f64,
    /// Frequency of the peak \[Hz\].
    pub peak_frequency_hz: f64,
    /// First frequency above the peak where |T| falls below 1 (0 dB), log-interpolated
    /// (diagonal pairs only).
    pub corner_frequency_hz: Option<f64>,
    /// |T| in dB at the attenuation frequencies (log-interpolated; None outside the grid).
    pub attenuation_db: Vec<(f64, Option<f64>)>,
    /// Slope of |T| in dB per decade over the last decade of the grid.
    pub high_frequency_slope_db_per_decade: Option<f64>,
    /// Whether the peak, corner and attenuation values were refined on the exact FRF
    /// ([`refine_linear_metrics`]); otherwise they are read off the sweep grid.
    pub refined: bool,
}

pub(super) fn interp_db(f: &[f64], db: &[f64], at: f64) -> Option<f64> {
    if f.is_empty() || at < f[0] || at > f[f.len() - 1] {
        return None;
    }
    for w in 0..f.len().saturating_sub(1) {
        if at >= f[w] && at <= f[w + 1] {
            let u = (at.ln() - f[w].ln()) / (f[w + 1].ln() - f[w].ln());
            return Some(db[w] + u * (db[w + 1] - db[w]));
        }
    }
    (f.len() == 1).then(|| db[0])
}

/// Metrics of every (method, input, output) curve in `points`.
pub fn metrics(points: &[Point], attenuation_frequencies_hz: &[f64]) -> Vec<PairMetrics> {
    let mut keys: Vec<(Method, u64, usize, usize)> = points
        .iter()
        .map(|p| {
            (
                p.method,
                p.excitation_amplitude.to_bits(),
                p.input,
                p.output,
            )
        })
        .collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .filter_map(|(method, amp_bits, input, output)| {
            let mut curve: Vec<&Point> = points
                .iter()
                .filter(|p| {
                    p.method == method
                        && p.excitation_amplitude.to_bits() == amp_bits
                        && p.input == input
                        && p.output == output
                        // A failed harmonic-balance point has no value (and is reported).
                        && p.value.is_finite()
                })
                .collect();
            // A pair whose every point failed has no metrics (the failures are reported).
            if curve.is_empty() {
                return None;
            }
            curve.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
            let f: Vec<f64> = curve.iter().map(|p| p.frequency_hz).collect();
            let mag: Vec<f64> = curve.iter().map(|p| p.value.norm()).collect();
            let db: Vec<f64> = mag.iter().map(|m| 20.0 * m.max(1e-300).log10()).collect();
            let (ipk, _) = mag
                .iter()
                .enumerate()
                .fold((0, 0.0), |a, (i, m)| if *m > a.1 { (i, *m) } else { a });
            // The peak between grid points: the parabola's vertex (the linear method's is
            // refined on the exact FRF afterwards).
            let (peak_f, pk) = parabolic_peak(&f, &mag).unwrap_or((0.0, 0.0));
            let corner = if input == output {
                (ipk..f.len().saturating_sub(1))
                    .find(|&i| mag[i] >= 1.0 && mag[i + 1] < 1.0)
                    .map(|i| {
                        let u = (0.0 - db[i]) / (db[i + 1] - db[i]);
                        (f[i].ln() + u * (f[i + 1].ln() - f[i].ln())).exp()
                    })
            } else {
                None
            };
            let slope = f.last().and_then(|&fmax| {
                let sel: Vec<usize> = (0..f.len()).filter(|&i| f[i] >= fmax / 10.0).collect();
                if sel.len() < 2 || f[sel[0]] >= fmax {
                    return None;
                }
                let n = sel.len() as f64;
                let xs: Vec<f64> = sel.iter().map(|&i| f[i].log10()).collect();
                let ys: Vec<f64> = sel.iter().map(|&i| db[i]).collect();
                let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
                let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
                let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
                (sxx > 0.0).then(|| sxy / sxx)
            });
            Some(PairMetrics {
                method,
                excitation_amplitude: f64::from_bits(amp_bits),
                input,
                output,
                peak_magnitude: pk,
                peak_frequency_hz: peak_f,
                corner_frequency_hz: corner,
                attenuation_db: attenuation_frequencies_hz
                    .iter()
                    .map(|&a| (a, interp_db(&f, &db, a)))
                    .collect(),
                high_frequency_slope_db_per_decade: slope,
                refined: false,
            })
        })
        .collect()
}

/// The peak of a sampled magnitude curve refined by the parabola through the grid maximum
/// and its two neighbours in (ln f, dB): its vertex (frequency \[Hz\], |T|). At either end
/// of the grid, or where the three points do not bend down, the grid maximum itself.
/// `frequencies_hz` ascending, `magnitudes` the same length.
pub fn parabolic_peak(frequencies_hz: &[f64], magnitudes: &[f64]) -> Option<(f64, f64)> {
    let (i, _) = magnitudes
        .iter()
        .enumerate()
        .filter(|(_, m)| m.is_finite())
        .max_by(|a, b| a.1.total_cmp(b.1))?;
    let grid = (frequencies_hz[i], magnitudes[i]);
    if i == 0 || i + 1 >= magnitudes.len() {
        return Some(grid);
    }
    let x: [f64; 3] = std::array::from_fn(|k| frequencies_hz[i + k - 1].ln());
    let y: [f64; 3] = std::array::from_fn(|k| 20.0 * magnitudes[i + k - 1].max(1e-300).log10());
    if !y.iter().all(|v| v.is_finite()) {
        return Some(grid);
    }
    // y = a·(x − x1)² + b·(x − x1) + y1 through the three points.
    let (h0, h2) = (x[0] - x[1], x[2] - x[1]);
    let (d0, d2) = (y[0] - y[1], y[2] - y[1]);
    let a = (d2 / h2 - d0 / h0) / (h2 - h0);
    let b = d0 / h0 - a * h0;
    if !(a < 0.0) {
        return Some(grid);
    }
    let dx = (-b / (2.0 * a)).clamp(h0, h2);
    let peak_db = y[1] + b * dx + a * dx * dx;
    Some(((x[1] + dx).exp(), 10f64.powf(peak_db / 20.0)))
}

/// Golden-section maximisation of g over [a, b] (in whatever variable g takes).
pub(super) fn golden_max(
    g: &dyn Fn(f64) -> f64,
    mut a: f64,
    mut b: f64,
    iterations: usize,
) -> (f64, f64) {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - r * (b - a);
    let mut d = a + r * (b - a);
    let (mut gc, mut gd) = (g(c), g(d));
    for _ in 0..iterations {
        if gc > gd {
            b = d;
            d = c;
            gd = gc;
            c = b - r * (b - a);
            gc = g(c);
        } else {
            a = c;
            c = d;
            gc = gd;
            d = a + r * (b - a);
            gd = g(d);
        }
    }
    if gc > gd { (c, gc) } else { (d, gd) }
}

/// Refines the linear method's metrics on the exact frequency response, which is cheap:
/// the peak by golden-section search (on log f) around the grid's maximum and around every
/// rigid-body mode inside the sweep, the corner (the first 0 dB crossing above the peak) by
/// a 200-per-decade scan and bisection, and |T| at the attenuation frequencies exactly. The
/// results stay inside the sweep's frequency range. Other methods keep their grid-read
/// values (`refined = false`).
pub fn refine_linear_metrics(
    isolator: &Isolator,
    spec: &Spec,
    metrics: &mut [PairMetrics],
) -> Result<(), TransmissibilityError> {
    if !metrics.iter().any(|m| m.method == Method::Linear) {
        return Ok(());
    }
    let lin = model_for(isolator, spec.kind).linearise()?;
    let modes = lin
        .modes()
        .map_err(|e| TransmissibilityError::Sim(SimError::Modes(e)))?;
    let mode_freqs: Vec<f64> = modes.rigid.iter().map(|m| m.frequency_hz).collect();
    let prepared = prepared_frf(&lin, spec.kind, &spec.reference_point_m, None);
    refine_linear_metrics_prepared(&prepared, &mode_freqs, spec, metrics);
    Ok(())
}

/// [`refine_linear_metrics`] with the FRF already prepared (for the spec's kind and
/// reference point) and the rigid-body modes' frequencies \[Hz\] already known.
pub fn refine_linear_metrics_prepared(
    prepared: &mvis_hexapod::Frf,
    rigid_mode_frequencies_hz: &[f64],
    spec: &Spec,
    metrics: &mut [PairMetrics],
) {
    let (lo, hi) = spec
        .frequencies_hz
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &f| (a.min(f), b.max(f)));
    if !(lo < hi) {
        return;
    }
    let mode_freqs: Vec<f64> = rigid_mode_frequencies_hz
        .iter()
        .copied()
        .filter(|f| *f > lo && *f < hi)
        .collect();
    let mag = |f: f64, o: usize, j: usize| -> f64 {
        prepared.entry(TAU * f, o, j).map_or(0.0, |t| t.norm())
    };
    let mut grid = spec.frequencies_hz.clone();
    grid.sort_by(f64::total_cmp);
    // Sensor outputs (6 and up) keep their grid-read values: the prepared FRF holds the
    // six axes only.
    for m in metrics
        .iter_mut()
        .filter(|m| m.method == Method::Linear && m.output < 6)
    {
        let (o, j) = (m.output, m.input);
        let g = |x: f64| mag(x.exp(), o, j);
        // Start from the grid's maximum (not the parabola's vertex, which can overshoot the
        // exact curve). Brackets: its grid neighbours, and ±20 % around each mode.
        let ipk = grid
            .iter()
            .enumerate()
            .max_by(|a, b| mag(*a.1, o, j).total_cmp(&mag(*b.1, o, j)))
            .map_or(0, |(i, _)| i);
        let mut best = (grid[ipk], mag(grid[ipk], o, j));
        let mut brackets = vec![(
            grid[ipk.saturating_sub(1)],
            grid[(ipk + 1).min(grid.len() - 1)],
        )];
        brackets.extend(
            mode_freqs
                .iter()
                .map(|f| ((f / 1.2).max(lo), (f * 1.2).min(hi))),
        );
        for (a, b) in brackets {
            if b > a {
                let (x, v) = golden_max(&g, a.ln(), b.ln(), 60);
                if v > best.1 {
                    best = (x.exp(), v);
                }
            }
        }
        m.peak_frequency_hz = best.0;
        m.peak_magnitude = best.1;
        if o == j {
            m.corner_frequency_hz = None;
            if best.1 >= 1.0 {
                let n = ((hi / best.0).log10() * 200.0).ceil().max(1.0) as usize;
                let mut prev = (best.0, best.1);
                for k in 1..=n {
                    let f = best.0 * (hi / best.0).powf(k as f64 / n as f64);
                    let v = mag(f, o, j);
                    if prev.1 >= 1.0 && v < 1.0 {
                        let (mut a, mut b) = (prev.0.ln(), f.ln());
                        for _ in 0..60 {
                            let c = 0.5 * (a + b);
                            if mag(c.exp(), o, j) >= 1.0 {
                                a = c;
                            } else {
                                b = c;
                            }
                        }
                        m.corner_frequency_hz = Some((0.5 * (a + b)).exp());
                        break;
                    }
                    prev = (f, v);
                }
            }
        }
        for (f, db) in &mut m.attenuation_db {
            if *f >= lo && *f <= hi {
                *db = Some(20.0 * mag(*f, o, j).max(1e-300).log10());
            }
        }
        m.refined = true;
    }
}
