//! The flexible wheel's linear modes: one linearisation and eigen-decomposition of the
//! fluid hexapod with a wheel at 6000 rpm (24 + 10 states), and the eigenvalues at 200 speeds
//! 0–12000 rpm, the work of a Campbell diagram (issue 15's target: 200 speeds in under
//! 0.5 s).
#![allow(missing_docs, clippy::unwrap_used)]

use std::f64::consts::TAU;

use criterion::{Criterion, criterion_group, criterion_main};
use mvis_damper::DamperParams;
use mvis_hexapod::*;
use nalgebra::Vector3;

fn with_wheel(spin_rate_rad_s: f64) -> Isolator {
    Isolator {
        wheel: Some(MountedWheel {
            wheel: Wheel::example(0.02),
            center_m: Vector3::new(0.002, -0.001, 0.12),
            spin_axis: Vector3::z(),
            spin_rate_rad_s,
        }),
        ..Isolator::cmg_example(DamperLaw::FluidEntrance(DamperParams::DEFAULT_DESIGN))
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("wheel");
    let iso = with_wheel(6000.0 * TAU / 60.0);
    g.bench_function("linearise_and_modes_fluid_hexapod_with_wheel", |b| {
        b.iter(|| iso.linearise().unwrap().modes().unwrap())
    });
    let speeds: Vec<Isolator> = (0..200)
        .map(|i| with_wheel(f64::from(i) * 12000.0 / 199.0 * TAU / 60.0))
        .collect();
    g.sample_size(10);
    g.bench_function("eigenvalues_at_200_speeds", |b| {
        b.iter(|| {
            speeds
                .iter()
                .map(|iso| iso.linearise().unwrap().eigenvalues().unwrap().len())
                .sum::<usize>()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
