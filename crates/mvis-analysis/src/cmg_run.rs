//! The coupled run: the disturbance drives the time-domain isolator every step, as the
//! payload's applied wrench (at the rotor centre) and its internal angular momentum.

use mvis_cmg::{CmgModel, CmgStepper, DisturbanceSample};
use mvis_model::Disturbance;
use mvis_sim::{Inputs, SimError, SimModel, SimState, StepOutput, step};

use crate::disturbance::sine_sample;

/// Runs `steps` steps from the current state, calling `each(step_output, disturbance)` after
/// every step. Returns the number of steps run.
pub fn run_coupled(
    model: &SimModel,
    state: &mut SimState,
    disturbance: &Disturbance,
    steps: u64,
    mut each: impl FnMut(&StepOutput, &DisturbanceSample) -> std::ops::ControlFlow<()>,
) -> Result<u64, SimError> {
    let dt = model.dt_s;
    let t0 = state.output.t_s;
    let cmg: Option<CmgModel> = match disturbance {
        Disturbance::Cmg(spec) => Some(spec.build().map_err(|e| SimError::InvalidInput {
            t_s: t0,
            reason: e.to_string(),
        })?),
        _ => None,
    };
    let mut stepper = cmg.as_ref().map(|m| CmgStepper::new(m, t0, dt));
    let (point, rotor) = match disturbance {
        Disturbance::Sine { point_m, .. } => (Some(*point_m), false),
        Disturbance::Cmg(spec) => (Some(spec.rotor_center_m), true),
        Disturbance::None => (None, false),
    };
    for k in 0..steps {
        let t = t0 + k as f64 * dt;
        let d = match (disturbance, stepper.as_mut()) {
            (Disturbance::Cmg(_), Some(s)) => s.next_sample(),
            (
                Disturbance::Sine {
                    force_n,
                    torque_n_m,
                    frequency_hz,
                    ..
                },
                _,
            ) => sine_sample(force_n, torque_n_m, *frequency_hz, t),
            _ => DisturbanceSample::default(),
        };
        // The CMG's wrench is in payload axes (it turns with the payload); a sine wrench is
        // given in base axes.
        let r = state.output.payload_pose.rotation;
        let (force, torque) = if rotor {
            (r * d.force_n, r * d.torque_n_m)
        } else {
            (d.force_n, d.torque_n_m)
        };
        let inputs = Inputs {
            force_n: force,
            torque_n_m: torque,
            application_point_m: point,
            internal_momentum_n_m_s: d.momentum_n_m_s,
            internal_momentum_rate_n_m: d.momentum_rate_n_m,
            ..Inputs::default()
        };
        let out = step(model, state, &inputs)?;
        if each(&out, &d).is_break() {
            return Ok(k + 1);
        }
    }
    Ok(steps)
}
