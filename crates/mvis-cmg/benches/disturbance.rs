//! Disturbance evaluation (issue target: 12 harmonics ≤ 200 ns per step).
#![allow(missing_docs, clippy::unwrap_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use mvis_cmg::{CmgSpec, parse_harmonics_csv};
use nalgebra::Vector3;

fn bench(c: &mut Criterion) {
    let text = include_str!("../../../models/wheel_harmonics_example.csv");
    let mut spec = CmgSpec::cmg_example(Vector3::new(0.0, 0.0, 0.1));
    spec.harmonics = parse_harmonics_csv(text).unwrap();
    assert_eq!(spec.harmonics.len(), 12);
    let m = spec.build().unwrap();
    let mut k = 0u64;
    c.bench_function("cmg_evaluate_12_harmonics", |b| {
        b.iter(|| {
            // Times within a 10 s run at dt = 1e-5 s, as in the coupled simulation.
            k = (k + 1) % 1_000_000;
            black_box(m.evaluate(black_box(k as f64 * 1e-5)))
        })
    });
}

fn bench_stepper(c: &mut Criterion) {
    let text = include_str!("../../../models/wheel_harmonics_example.csv");
    let mut spec = CmgSpec::cmg_example(Vector3::new(0.0, 0.0, 0.1));
    spec.harmonics = parse_harmonics_csv(text).unwrap();
    let m = spec.build().unwrap();
    let mut stepper = mvis_cmg::CmgStepper::new(&m, 0.0, 1e-5);
    c.bench_function("cmg_stepper_12_harmonics", |b| {
        b.iter(|| black_box(stepper.next_sample()))
    });
}

fn bench_parts(c: &mut Criterion) {
    // Without harmonics: the imbalance terms, gimbal frame and momentum alone.
    let m = CmgSpec::cmg_example(Vector3::new(0.0, 0.0, 0.1))
        .build()
        .unwrap();
    let mut k = 0u64;
    c.bench_function("cmg_evaluate_imbalance_only", |b| {
        b.iter(|| {
            k = (k + 1) % 1_000_000;
            black_box(m.evaluate(black_box(k as f64 * 1e-5)))
        })
    });
}

criterion_group!(benches, bench, bench_stepper, bench_parts);
criterion_main!(benches);
