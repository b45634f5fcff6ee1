//! The shared example fixtures are the shipped default design: a bench or test that uses
//! `Isolator::cmg_example` and `DamperParams::DEFAULT_DESIGN` measures the design users run.

#![allow(clippy::unwrap_used, missing_docs)]

use mvis_damper::DamperParams;
use mvis_hexapod::{DamperLaw, Isolator};
use mvis_model::IsolatorScenario;
use mvis_test_support::repo_path;

#[test]
fn the_example_isolator_is_the_default_scenario() {
    let sc = IsolatorScenario::load(&repo_path("scenarios/default.toml")).unwrap();
    let fixture = Isolator::cmg_example(DamperLaw::FluidEntrance(DamperParams::DEFAULT_DESIGN));
    let iso = &sc.isolator;
    assert_eq!(iso.payload, fixture.payload);
    assert_eq!(iso.struts, fixture.struts);
    assert_eq!(iso.base, fixture.base);
    // The URDF lists the cubic anchors to 1 µm.
    for (a, b) in [
        (&iso.hexapod.base_anchors_m, &fixture.hexapod.base_anchors_m),
        (
            &iso.hexapod.payload_anchors_m,
            &fixture.hexapod.payload_anchors_m,
        ),
    ] {
        for k in 0..6 {
            assert!(
                (a[k] - b[k]).norm() < 1e-6,
                "anchor {k}: {} vs {}",
                a[k],
                b[k]
            );
        }
    }
}
