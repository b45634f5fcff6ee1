//! The frequency-domain methods: the linear FRF and the equivalent-linear fixed point.

use nalgebra::DVector;

use super::*;

/// The linear FRF at every frequency, for the requested inputs and all six outputs.
/// With sensor outputs, their FRFs follow ([`linear_sensors`]).
pub fn linear(isolator: &Isolator, spec: &Spec) -> Result<Vec<Point>, TransmissibilityError> {
    check(isolator, spec)?;
    let lin = model_for(isolator, spec.kind).linearise()?;
    let mut out = linear_prepared(
        &prepared_frf(&lin, spec.kind, &spec.reference_point_m, None),
        spec,
    )?;
    if !spec.sensor_outputs.is_empty() {
        out.extend(linear_sensors(&lin, spec, None)?);
        sort_points(&mut out);
    }
    Ok(out)
}

/// The linear FRF of every sensor output (index 6 + its position in
/// [`Spec::sensor_outputs`]) for the requested inputs: the payload's motion at the sensor's
/// point per unit input (a wrench at the reference point, or base motion), turned into the
/// quantity by [`sensor_value`]. `lin` is the model of the spec's kind
/// (fixed or prescribed base).
pub fn linear_sensors(
    lin: &LinearModel,
    spec: &Spec,
    poles: Option<&[Complex64]>,
) -> Result<Vec<Point>, TransmissibilityError> {
    let frfs = sensor_frfs(lin, spec, poles);
    let mut out = Vec::new();
    for &f in &spec.frequencies_hz {
        let w = TAU * f;
        let at: Vec<DMatrix<Complex64>> = frfs
            .iter()
            .map(|(_, frf)| frf.at(w).ok_or(TransmissibilityError::Singular(f)))
            .collect::<Result<_, _>>()?;
        for &j in &spec.inputs {
            for (k, s) in spec.sensor_outputs.iter().enumerate() {
                let Some(i) = frfs.iter().position(|(p, _)| *p == s.point_m) else {
                    continue;
                };
                let t = &at[i];
                let x = [t[(0, j)], t[(1, j)], t[(2, j)]];
                let r = [t[(3, j)], t[(4, j)], t[(5, j)]];
                out.push(Point {
                    kind: spec.kind,
                    method: Method::Linear,
                    input: j,
                    output: 6 + k,
                    frequency_hz: f,
                    excitation_amplitude: spec.excitation_amplitude,
                    value: sensor_value(s, w, &x, &r),
                    thd: 0.0,
                    settled: true,
                    integrator_error_db: None,
                    regime: None,
                    stable: None,
                });
            }
        }
    }
    Ok(out)
}

/// [`linear`] from an FRF already prepared for the spec's kind and reference point (the
/// caller has checked the spec).
pub fn linear_prepared(
    prepared: &mvis_hexapod::Frf,
    spec: &Spec,
) -> Result<Vec<Point>, TransmissibilityError> {
    let mut out = Vec::with_capacity(spec.frequencies_hz.len() * spec.inputs.len() * 6);
    for &f in &spec.frequencies_hz {
        let t = prepared
            .at(TAU * f)
            .ok_or(TransmissibilityError::Singular(f))?;
        push_matrix(&mut out, spec, Method::Linear, f, &t);
    }
    keep_outputs(&mut out, &spec.outputs);
    Ok(out)
}

pub(super) fn push_matrix(
    out: &mut Vec<Point>,
    spec: &Spec,
    method: Method,
    f: f64,
    t: &DMatrix<Complex64>,
) {
    for &j in &spec.inputs {
        push_column(out, spec, method, f, t, j, None);
    }
}

/// Pushes the six outputs of input `j` of a frequency-domain matrix `t` at `f` (exact: no
/// distortion, settled, no integrator error).
fn push_column(
    out: &mut Vec<Point>,
    spec: &Spec,
    method: Method,
    f: f64,
    t: &DMatrix<Complex64>,
    j: usize,
    regime: Option<(f64, f64)>,
) {
    for o in 0..6 {
        out.push(Point {
            kind: spec.kind,
            method,
            input: j,
            output: o,
            frequency_hz: f,
            excitation_amplitude: spec.excitation_amplitude,
            value: t[(o, j)],
            thd: 0.0,
            settled: true,
            integrator_error_db: None,
            regime,
            stable: None,
        });
    }
}

/// The equivalent-linear FRF at the excitation amplitude: for each input axis and frequency,
/// every `fluid_entrance` strut's resistance is evaluated at the amplitude of its own steady
/// orifice speed, iterated to a fixed point (relaxed: the map is decreasing in c, so plain
/// iteration can oscillate).
///
/// Each iteration is the condensed linear solve of harmonic balance with one harmonic: with
/// P = S·(jωI − A)⁻¹·G at R = R_h (computed once per frequency), the flows at factors c
/// solve (I − P·diag((c − 1)·R_h))·Q̂ = Q̂_lin, an m×m system (m nonlinear struts) instead of
/// a new linearisation per iteration.
pub fn equivalent_linear(
    isolator: &Isolator,
    spec: &Spec,
) -> Result<Vec<Point>, TransmissibilityError> {
    check(isolator, spec)?;
    no_sensor_outputs(spec, Method::EquivalentLinear)?;
    let iso = model_for(isolator, spec.kind);
    let (ctx, _) = super::harmonic_balance::Context::new(&iso, spec, 1)?;
    let m = ctx.nonlinear.len();
    let columns: Vec<Vec<Point>> = spec
        .frequencies_hz
        .par_iter()
        .map(|&f| {
            let fd = ctx.frequency_data(f)?;
            let drive = spec.drive_amplitude(f);
            let mut out = Vec::with_capacity(6 * spec.inputs.len());
            for &j in &spec.inputs {
                let mut t = fd.t_lin.clone();
                let mut regime = None;
                if m > 0 {
                    let q_lin = DVector::from_fn(m, |i, _| fd.q_lin[(i, j)] * drive);
                    let mut factors = vec![1.0; m];
                    let mut excess = DVector::<Complex64>::zeros(m);
                    let mut q = q_lin.clone();
                    for _ in 0..200 {
                        for (i, nl) in ctx.nonlinear.iter().enumerate() {
                            excess[i] = Complex64::new(
                                (factors[i] - 1.0) * nl.law.laminar_resistance_pa_s_m3,
                                0.0,
                            );
                        }
                        let system = DMatrix::from_fn(m, m, |r, c| {
                            let d = if r == c { 1.0 } else { 0.0 };
                            Complex64::new(d, 0.0) - fd.p[0][(r, c)] * excess[c]
                        });
                        q = system
                            .lu()
                            .solve(&q_lin)
                            .ok_or(TransmissibilityError::Singular(f))?;
                        let mut change: f64 = 0.0;
                        let mut here = (0.0f64, 0.0f64);
                        for (i, nl) in ctx.nonlinear.iter().enumerate() {
                            let u = q[i].norm() * nl.law.inverse_orifice_area_per_m2;
                            let c = nl.law.factor(u);
                            here = (here.0.max(nl.law.reynolds(u)), here.1.max(c - 1.0));
                            change = change.max((c / factors[i] - 1.0).abs());
                            factors[i] = 0.5 * (factors[i] + c);
                        }
                        regime = Some(here);
                        if change < 1e-10 {
                            break;
                        }
                    }
                    // The transmissibility at the factors the flows were solved with.
                    let n_hat: DVector<Complex64> = q.component_mul(&excess);
                    let y = &fd.y[0] * n_hat;
                    for o in 0..6 {
                        t[(o, j)] += y[o] / drive;
                    }
                }
                push_column(&mut out, spec, Method::EquivalentLinear, f, &t, j, regime);
            }
            Ok(out)
        })
        .collect::<Result<_, TransmissibilityError>>()?;
    Ok(columns.into_iter().flatten().collect())
}
