//! Damper benchmarks (issue targets: one time-domain step ≤ 50 ns; closed-form steady result
//! for one (case, frequency) ≤ 1 µs).
#![allow(missing_docs)]

use std::f64::consts::PI;
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use mvis_damper::{
    DamperParams, FluidDamperModel, FluidDamperState, LinearDamper, equivalent_linear,
};

fn bench(c: &mut Criterion) {
    let p = DamperParams::PAPER_TABLE4;
    let dt = 1e-5;
    let w = 2.0 * PI * 50.0;

    let mut g = c.benchmark_group("damper_step");
    for (name, model) in [
        ("fluid_entrance", FluidDamperModel::entrance(&p)),
        ("fluid_linear", FluidDamperModel::laminar(&p)),
    ] {
        g.bench_function(name, |b| {
            // A 50 Hz, 1 mm drive so that R changes on every step (entrance law); the rates
            // are tabulated so that the bench times the step, not the cosines.
            let rates: Vec<f64> = (0..=2000)
                .map(|k| 1e-3 * w * (w * k as f64 * dt).cos())
                .collect();
            let mut state = FluidDamperState::default();
            let mut k = 0usize;
            b.iter(|| {
                let i = k % 2000;
                k += 1;
                model.step(&mut state, dt, black_box(rates[i]), black_box(rates[i + 1]));
                black_box(state.pressure_difference_pa)
            })
        });
    }
    // Six independent struts stepped together, as in the hexapod: the per-strut cost when
    // the dependency chains of different struts overlap.
    g.bench_function("fluid_entrance_x6_struts", |b| {
        let model = FluidDamperModel::entrance(&p);
        let rates: Vec<f64> = (0..=2000)
            .map(|k| 1e-3 * w * (w * k as f64 * dt).cos())
            .collect();
        let mut states = [FluidDamperState::default(); 6];
        let mut k = 0usize;
        b.iter(|| {
            let i = k % 2000;
            k += 1;
            for (j, s) in states.iter_mut().enumerate() {
                let scale = 1.0 + 0.1 * j as f64;
                model.step(
                    s,
                    dt,
                    black_box(rates[i] * scale),
                    black_box(rates[i + 1] * scale),
                );
            }
            black_box(states[5].pressure_difference_pa)
        })
    });
    g.finish();

    let mut g = c.benchmark_group("closed_form");
    g.bench_function("linear_steady", |b| {
        b.iter(|| LinearDamper::laminar(black_box(&p)).steady(1e-3, black_box(w)))
    });
    g.bench_function("linear_sine_response", |b| {
        b.iter(|| LinearDamper::laminar(black_box(&p)).sine_response(1e-3, black_box(w)))
    });
    g.bench_function("equivalent_linear_steady", |b| {
        b.iter(|| equivalent_linear(black_box(&p), 1e-3, black_box(w)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
