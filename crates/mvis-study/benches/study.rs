//! Issue 13's study target: a 1000-design linear study (`linear_1000.toml`: validation,
//! modes, the 6×6 FRF of the fluid hexapod at 200 frequencies, three metrics) ≤ 2 s wall on
//! two cores; and one design alone. Rows go to a temporary folder.
#![allow(missing_docs, clippy::unwrap_used)]

use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use mvis_study::run::Silent;
use mvis_study::{RunOptions, Study};

fn bench(c: &mut Criterion) {
    let path = std::env::var_os("CARGO_MANIFEST_DIR")
        .map_or_else(
            || std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")),
            std::path::PathBuf::from,
        )
        .join("benches/linear_1000.toml");
    let study = Study::load(&path).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut g = c.benchmark_group("study");
    let strata = mvis_study::design::Strata::new(&study);
    let v = mvis_study::design::values(&study, &strata, 0).unwrap();
    g.bench_function("one_linear_design_fluid_hexapod_200_frequencies", |b| {
        b.iter(|| mvis_study::evaluate::evaluate(&study, &v, &|| true).unwrap())
    });
    g.sample_size(10)
        .measurement_time(Duration::from_secs(25))
        .warm_up_time(Duration::from_secs(2));
    g.bench_function("linear_study_1000_designs", |b| {
        b.iter(|| {
            let o = mvis_study::run::run(
                &study,
                &RunOptions {
                    out_dir: dir.path().to_path_buf(),
                    ..Default::default()
                },
                &Silent,
            )
            .unwrap();
            assert_eq!(o.ok, 1000);
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
