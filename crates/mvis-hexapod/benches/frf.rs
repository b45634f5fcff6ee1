//! The many-frequency FRF of the fluid hexapod (24 states): preparing it (eigenvalues,
//! eigenvectors, residues, Hessenberg form and the cross-check) and evaluating the 6×6
//! matrix at 1000 frequencies by each form. Issue 13's target for the whole 6×6 FRF at 1000
//! frequencies is ≤ 2 ms (`mvis-analysis` bench `linear_6x6_1000_frequencies`).
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use mvis_damper::DamperParams;
use mvis_hexapod::*;

fn bench(c: &mut Criterion) {
    let iso = Isolator::cmg_example(DamperLaw::FluidEntrance(DamperParams::DEFAULT_DESIGN));
    let lin = iso.linearise().unwrap();
    let p = iso.payload.com_m;
    let w: Vec<f64> = (0..1000)
        .map(|k| std::f64::consts::TAU * 10f64.powf(3.0 * k as f64 / 999.0))
        .collect();
    let mut g = c.benchmark_group("frf");
    g.bench_function("linearise_fluid_hexapod", |b| {
        b.iter(|| iso.linearise().unwrap())
    });
    g.bench_function("prepare_force_frf_24_states", |b| {
        b.iter(|| lin.force_frf(&p, None))
    });
    let frf = lin.force_frf(&p, None);
    assert_eq!(frf.method(), FrfMethod::Modal);
    g.bench_function("modal_6x6_at_1000_frequencies", |b| {
        b.iter(|| {
            w.iter()
                .map(|&w| frf.modal_at(w).unwrap()[(2, 2)])
                .sum::<num_complex::Complex64>()
        })
    });
    g.bench_function("hessenberg_6x6_at_1000_frequencies", |b| {
        b.iter(|| {
            w.iter()
                .map(|&w| frf.hessenberg_at(w).unwrap()[(2, 2)])
                .sum::<num_complex::Complex64>()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
