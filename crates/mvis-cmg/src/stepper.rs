//! Evaluating the disturbance on a uniform time grid, fast.
//!
//! At constant spin speed every harmonic's phase advances by the same angle each step, so its
//! phasor e^{jθ} can be advanced by one complex multiplication instead of a sin/cos. The
//! phasors are re-seeded from the exact [`CmgModel::evaluate`] every
//! [`RESYNC_STEPS`] steps, which bounds the rounding drift far below 1e-12 of the amplitude.
//! During a speed ramp (or with broadband noise) it falls back to `evaluate` on every step.

use crate::{CmgModel, DisturbanceSample, SpinProfile};

/// Steps between exact re-seeds of the phasors.
pub const RESYNC_STEPS: u64 = 4096;

/// A uniform-grid evaluator of one model: sample k is the disturbance at t0 + k·dt.
#[derive(Clone, Debug)]
pub struct CmgStepper<'a> {
    model: &'a CmgModel,
    t0_s: f64,
    dt_s: f64,
    k: u64,
    fast: bool,
    /// (cos, sin) of each harmonic's phase, in the grouped order, and its per-step rotation.
    phasors: Vec<(f64, f64)>,
    rotations: Vec<(f64, f64)>,
    /// Imbalance phasors (static, dynamic) and their rotation.
    imbalance: [(f64, f64); 2],
    imbalance_rotation: (f64, f64),
}

impl<'a> CmgStepper<'a> {
    /// An evaluator for t = t0 + k·dt, k = 0, 1, 2, …
    pub fn new(model: &'a CmgModel, t0_s: f64, dt_s: f64) -> Self {
        let fast = matches!(model.spec.spin, SpinProfile::Constant { .. })
            && model.spec.broadband.is_none();
        let mut s = Self {
            model,
            t0_s,
            dt_s,
            k: 0,
            fast,
            phasors: Vec::new(),
            rotations: Vec::new(),
            imbalance: [(1.0, 0.0); 2],
            imbalance_rotation: (1.0, 0.0),
        };
        if fast {
            let (_, w, _) = model.spec.spin.at(0.0);
            let dphi = w * dt_s;
            s.rotations = model
                .grouped_harmonics()
                .map(|(h, _, _)| (h * dphi).sin_cos())
                .map(|(sn, cs)| (cs, sn))
                .collect();
            let (sn, cs) = dphi.sin_cos();
            s.imbalance_rotation = (cs, sn);
            s.resync();
        }
        s
    }

    fn resync(&mut self) {
        let t = self.t0_s + self.k as f64 * self.dt_s;
        let (phi, _, _) = self.model.spec.spin.at(t);
        self.phasors = self
            .model
            .grouped_harmonics()
            .map(|(h, _, alpha)| {
                let (sn, cs) = (h * phi + alpha).sin_cos();
                (cs, sn)
            })
            .collect();
        let sp = self.model.spec.static_phase_rad;
        let dp = self.model.spec.dynamic_phase_rad;
        let (s1, c1) = (phi + sp).sin_cos();
        let (s2, c2) = (phi + dp).sin_cos();
        self.imbalance = [(c1, s1), (c2, s2)];
    }

    /// The next sample.
    pub fn next_sample(&mut self) -> DisturbanceSample {
        let t = self.t0_s + self.k as f64 * self.dt_s;
        if !self.fast {
            self.k += 1;
            return self.model.evaluate(t);
        }
        if self.k > 0 && self.k.is_multiple_of(RESYNC_STEPS) {
            self.resync();
        }
        let sample = self
            .model
            .evaluate_with_phasors(t, &self.phasors, &self.imbalance);
        // Advance every phasor by its rotation.
        for (z, r) in self.phasors.iter_mut().zip(&self.rotations) {
            *z = (z.0 * r.0 - z.1 * r.1, z.0 * r.1 + z.1 * r.0);
        }
        let r = self.imbalance_rotation;
        for z in &mut self.imbalance {
            *z = (z.0 * r.0 - z.1 * r.1, z.0 * r.1 + z.1 * r.0);
        }
        self.k += 1;
        sample
    }
}
