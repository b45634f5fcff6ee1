//! Transmissibility benchmarks (issue targets: linear 6×6 FRF at 1000 frequencies ≤ 20 ms;
//! nonlinear stepped sine, 6 inputs × 50 log-spaced frequencies 1 Hz–1 kHz with
//! `fluid_entrance` struts, ≤ 20 s wall on two cores; harmonic balance on the same points at
//! least 20× faster than that stepped sine, timed side by side here, and the same at the
//! launch level of `scenarios/launch/force_sine.toml`, where Newton and the monodromy work
//! hardest).
#![allow(missing_docs, clippy::unwrap_used)]

use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use mvis_analysis::transmissibility::{
    Kind, Spec, frequency_grid, harmonic_balance, linear, spec_from_request, stepped_sine,
};
use mvis_damper::DamperParams;
use mvis_hexapod::*;
use nalgebra::Vector3;

fn isolator() -> Isolator {
    Isolator::cmg_example(DamperLaw::FluidEntrance(DamperParams::DEFAULT_DESIGN))
}

fn spec(points: usize) -> Spec {
    Spec {
        kind: Kind::Force,
        frequencies_hz: frequency_grid(1.0, 1000.0, points, true),
        inputs: (0..6).collect(),
        outputs: (0..6).collect(),
        sensor_outputs: Vec::new(),
        excitation_amplitude: 1.0,
        excitation: Default::default(),
        reference_point_m: Vector3::new(0.002, -0.001, 0.10),
        settle_tolerance: 1e-5,
        min_steps_per_cycle: 400,
        window_cycles: 2,
        max_windows: 400,
        harmonics: 5,
    }
}

fn bench(c: &mut Criterion) {
    let iso = isolator();
    let mut g = c.benchmark_group("transmissibility");
    let s = spec(1000);
    g.bench_function("linear_6x6_1000_frequencies", |b| {
        b.iter(|| linear(&iso, &s).unwrap())
    });
    g.sample_size(10)
        .measurement_time(Duration::from_secs(60))
        .warm_up_time(Duration::from_secs(1));
    let s = spec(50);
    g.bench_function("stepped_sine_6x50_fluid_entrance", |b| {
        b.iter(|| stepped_sine(&iso, &s, || true).unwrap())
    });
    g.sample_size(20).measurement_time(Duration::from_secs(10));
    g.bench_function("harmonic_balance_6x50_fluid_entrance", |b| {
        b.iter(|| harmonic_balance(&iso, &s).unwrap())
    });
    // The launch hexapod at its top force level (c − 1 ≈ 0.25 at the resonance).
    let launch = mvis_model::IsolatorScenario::load(
        &std::env::var_os("CARGO_MANIFEST_DIR")
            .map_or_else(
                || std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")),
                std::path::PathBuf::from,
            )
            .join("../../scenarios/launch/force_sine.toml"),
    )
    .unwrap();
    let req = launch.transmissibility.as_ref().unwrap();
    let s = Spec {
        frequencies_hz: frequency_grid(1.0, 1000.0, 50, true),
        inputs: (0..6).collect(),
        excitation_amplitude: 40.0,
        ..spec_from_request(&launch.isolator, req)
    };
    g.bench_function("harmonic_balance_6x50_launch_40N", |b| {
        b.iter(|| harmonic_balance(&launch.isolator, &s).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
