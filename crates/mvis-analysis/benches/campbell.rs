//! `mvis campbell`'s work: the Campbell diagram of the fluid hexapod with a flexible wheel at
//! 200 speeds 0–12000 rpm (linearise, eigenvalues, mode shapes, tracking and crossings;
//! issue 15's target: under 0.5 s).
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use mvis_analysis::campbell::{Rotor, campbell, speed_grid};
use mvis_damper::DamperParams;
use mvis_hexapod::*;
use nalgebra::Vector3;

fn bench(c: &mut Criterion) {
    let iso = Isolator {
        wheel: Some(MountedWheel {
            wheel: Wheel::example(0.02),
            center_m: Vector3::new(0.002, -0.001, 0.12),
            spin_axis: Vector3::z(),
            spin_rate_rad_s: 0.0,
        }),
        ..Isolator::cmg_example(DamperLaw::FluidEntrance(DamperParams::DEFAULT_DESIGN))
    };
    let speeds = speed_grid(0.0, 12000.0, 200);
    let mut g = c.benchmark_group("campbell");
    g.sample_size(10);
    g.bench_function("campbell_200_speeds_fluid_hexapod_with_wheel", |b| {
        b.iter(|| {
            campbell(&iso, Rotor::Flexible, &speeds, &[1.0, 2.0, 3.0])
                .unwrap()
                .points
                .len()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
