//! The frequency-domain methods: the linear FRF and the equivalent-linear fixed point.

use super::*;

/// The linear FRF at every frequency, for the requested inputs and all six outputs.
pub fn linear(isolator: &Isolator, spec: &Spec) -> Result<Vec<Point>, TransmissibilityError> {
    check(isolator, spec)?;
    let lin = model_for(isolator, spec.kind).linearise()?;
    linear_prepared(
        &prepared_frf(&lin, spec.kind, &spec.reference_point_m, None),
        spec,
    )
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
        });
    }
}

/// Per-strut orifice data for the equivalent-linear fixed point.
pub(super) fn entrance_laws(isolator: &Isolator) -> [Option<(EntranceLaw, usize)>; 6] {
    std::array::from_fn(|i| match isolator.struts[i].law {
        DamperLaw::FluidEntrance(p) => Some((EntranceLaw::new(&p), i)),
        _ => None,
    })
}

/// The equivalent-linear FRF at the excitation amplitude: for each input axis and frequency,
/// every `fluid_entrance` strut's resistance is evaluated at the amplitude of its own steady
/// orifice speed, iterated to a fixed point. Returns the points and the converged factors.
pub fn equivalent_linear(
    isolator: &Isolator,
    spec: &Spec,
) -> Result<Vec<Point>, TransmissibilityError> {
    check(isolator, spec)?;
    let iso = model_for(isolator, spec.kind);
    let laws = entrance_laws(&iso);
    let base = iso.linearise()?;
    let mut out = Vec::new();
    for &f in &spec.frequencies_hz {
        let w = TAU * f;
        for &j in &spec.inputs {
            let mut factors = [1.0; 6];
            let mut regime: Option<(f64, f64)> = None;
            let mut t = frf(&base, spec.kind, w, &spec.reference_point_m)
                .ok_or(TransmissibilityError::Singular(f))?;
            if laws.iter().any(Option::is_some) {
                for _ in 0..200 {
                    let lin = iso.linearise_with_resistance_factors(&factors)?;
                    let x = match spec.kind {
                        Kind::Force => lin.wrench_state_response(w, &spec.reference_point_m),
                        Kind::Motion => lin.base_state_response(w),
                    }
                    .ok_or(TransmissibilityError::Singular(f))?;
                    t = frf(&lin, spec.kind, w, &spec.reference_point_m)
                        .ok_or(TransmissibilityError::Singular(f))?;
                    let mut change: f64 = 0.0;
                    let mut next = factors;
                    let mut here = (0.0f64, 0.0f64);
                    for (i, law) in laws.iter().enumerate() {
                        if let Some((law, _)) = law {
                            let (o, _) = lin.layout.strut_offsets[i];
                            let q_amp = x[(o + 1, j)].norm() * spec.drive_amplitude(f);
                            let u = q_amp * law.inverse_orifice_area_per_m2;
                            let c = law.factor(u);
                            here = (here.0.max(law.reynolds(u)), here.1.max(c - 1.0));
                            // Relaxed update: the map is decreasing in c, so plain iteration
                            // can oscillate.
                            next[i] = 0.5 * (factors[i] + c);
                            change = change.max((c / factors[i] - 1.0).abs());
                        }
                    }
                    factors = next;
                    regime = Some(here);
                    if change < 1e-10 {
                        break;
                    }
                }
            }
            push_column(&mut out, spec, Method::EquivalentLinear, f, &t, j, regime);
        }
    }
    Ok(out)
}
