//! The coupled CMG run (issue target: 10 s at dt = 1e-5 s, one million steps, no recording,
//! ≤ 6 s wall): an HR16-class wheel with 12 harmonics on a cubic hexapod of six
//! `fluid_entrance` struts.
#![allow(missing_docs, clippy::unwrap_used)]

use std::ops::ControlFlow;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use mvis_analysis::cmg_run::run_coupled;
use mvis_cmg::{CmgSpec, parse_harmonics_csv};
use mvis_damper::DamperParams;
use mvis_hexapod::*;
use mvis_model::Disturbance;
use mvis_sim::{SimModel, SimState};
use nalgebra::Vector3;

fn bench(c: &mut Criterion) {
    let damper = DamperParams {
        piston_diameter_m: 0.008,
        chamber_length_m: 0.05,
        orifice_diameter_m: 0.0012,
        orifice_length_m: 0.01,
        density_kg_m3: 960.0,
        kinematic_viscosity_cst: 100.0,
        bulk_modulus_pa: 1e9,
    };
    let mut spec = CmgSpec::hr16_100(Vector3::new(0.0, 0.0, 0.10));
    spec.harmonics =
        parse_harmonics_csv(include_str!("../../../models/wheel_harmonics_example.csv")).unwrap();
    let h = spec.build().unwrap().evaluate(0.0).momentum_n_m_s;
    let iso = Isolator {
        internal_momentum_n_m_s: h,
        ..Isolator::cmg_example(DamperLaw::FluidEntrance(damper))
    };
    let model = SimModel::new(iso, 1e-5).unwrap();
    let d = Disturbance::Cmg(Box::new(spec.build().unwrap()));
    let mut g = c.benchmark_group("coupled");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(40))
        .warm_up_time(Duration::from_secs(1));
    g.bench_function("cmg_run_10s_dt1e-5", |b| {
        b.iter(|| {
            let mut state = SimState::new(&model);
            run_coupled(&model, &mut state, &d, 1_000_000, |_, _| {
                ControlFlow::Continue(())
            })
            .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
