//! Shared test isolators.
#![allow(dead_code, clippy::unwrap_used, missing_docs)]

use mvis_hexapod::*;
use nalgebra::{Matrix3, Vector3};

/// A 20 kg payload with a full inertia tensor and an offset COM, on a general hexapod.
pub fn isolator(law: DamperLaw, k_parallel: f64) -> Isolator {
    let hexapod = GeneralGeometry {
        base_radius_m: 0.20,
        top_radius_m: 0.15,
        base_half_spacing_deg: 12.0,
        top_half_spacing_deg: 22.0,
        base_z_m: 0.0,
        height_m: 0.15,
    }
    .build()
    .unwrap();
    let inertia = Matrix3::new(0.40, 0.02, -0.01, 0.02, 0.55, 0.015, -0.01, 0.015, 0.30);
    Isolator {
        payload: MassProperties {
            mass_kg: 20.0,
            com_m: Vector3::new(0.01, -0.005, 0.22),
            inertia_kg_m2: inertia,
        },
        hexapod,
        struts: [StrutSpec {
            joint_bending_stiffness_n_m_per_rad: 0.0,
            joint_torsion_stiffness_n_m_per_rad: 0.0,
            parallel_stiffness_n_per_m: k_parallel,
            law,
        }; 6],
        base: BaseKind::Fixed,
        internal_momentum_n_m_s: Vector3::zeros(),
        wheel: None,
    }
}

/// Refines a spectral peak of `x` (sampled at `dt`) near `f0` by maximising the Hann-windowed
/// DTFT magnitude (golden-section search on ±`span` relative).
pub fn refine_peak_hz(signals: &[Vec<f64>], dt: f64, f0: f64, span: f64) -> f64 {
    let n = signals[0].len();
    let window: Vec<f64> = (0..n)
        .map(|k| 0.5 - 0.5 * (std::f64::consts::TAU * k as f64 / (n - 1) as f64).cos())
        .collect();
    let power = |f: f64| -> f64 {
        let w = std::f64::consts::TAU * f * dt;
        signals
            .iter()
            .map(|x| {
                let (mut re, mut im) = (0.0, 0.0);
                for k in 0..n {
                    let (s, c) = (w * k as f64).sin_cos();
                    re += window[k] * x[k] * c;
                    im -= window[k] * x[k] * s;
                }
                re * re + im * im
            })
            .sum()
    };
    // Coarse scan, then golden section around the best sample.
    let (lo, hi) = (f0 * (1.0 - span), f0 * (1.0 + span));
    let m = 200;
    let mut best = (lo, 0.0);
    for k in 0..=m {
        let f = lo + (hi - lo) * k as f64 / m as f64;
        let p = power(f);
        if p > best.1 {
            best = (f, p);
        }
    }
    let step = (hi - lo) / m as f64;
    let (mut a, mut b) = (best.0 - step, best.0 + step);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..40 {
        let c = b - g * (b - a);
        let d = a + g * (b - a);
        if power(c) > power(d) {
            b = d;
        } else {
            a = c;
        }
    }
    0.5 * (a + b)
}
