//! What one instant of a time-domain run looks like: the data the simulation hands to the
//! analyses and the recorders (plain data, nalgebra only, so that the recorders need no
//! solver).

use nalgebra::{Isometry3, Vector3};

/// Per-strut outputs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StrutOutput {
    /// Length L \[m\].
    pub length_m: f64,
    /// Elongation δ = L − L0 \[m\].
    pub elongation_m: f64,
    /// Elongation rate δ̇ [m/s].
    pub rate_m_s: f64,
    /// Tension f \[N\].
    pub tension_n: f64,
    /// ΔP \[Pa\] (fluid laws; 0 otherwise).
    pub pressure_difference_pa: f64,
    /// Q [m³/s] (fluid laws; 0 otherwise).
    pub flow_m3_s: f64,
}

/// Outputs after a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutput {
    /// Time \[s\].
    pub t_s: f64,
    /// Payload pose (base frame).
    pub payload_pose: Isometry3<f64>,
    /// Payload COM velocity, world [m/s].
    pub payload_velocity_m_s: Vector3<f64>,
    /// Payload angular velocity, world [rad/s].
    pub payload_angular_velocity_rad_s: Vector3<f64>,
    /// Payload COM acceleration of the step that ended here, (v_n+1 − v_n)/dt: the
    /// acceleration the forces at the step's start gave, world [m/s²] (zero before the
    /// first step).
    pub payload_acceleration_m_s2: Vector3<f64>,
    /// Payload angular acceleration of the step that ended here, (ω_n+1 − ω_n)/dt, world
    /// [rad/s²] (zero before the first step).
    pub payload_angular_acceleration_rad_s2: Vector3<f64>,
    /// Base pose.
    pub base_pose: Isometry3<f64>,
    /// Velocity of the base origin, world [m/s] (zero on a fixed base).
    pub base_velocity_m_s: Vector3<f64>,
    /// Base angular velocity, world [rad/s].
    pub base_angular_velocity_rad_s: Vector3<f64>,
    /// Acceleration of the base origin of the step that ended here, world [m/s²].
    pub base_acceleration_m_s2: Vector3<f64>,
    /// Base angular acceleration of the step that ended here, world [rad/s²].
    pub base_angular_acceleration_rad_s2: Vector3<f64>,
    /// Struts.
    pub struts: [StrutOutput; 6],
    /// Force the struts exert on the base, base frame \[N\].
    pub base_reaction_force_n: Vector3<f64>,
    /// Moment the struts exert on the base about the base origin, base frame [N·m].
    pub base_reaction_torque_n_m: Vector3<f64>,
}

impl Default for StepOutput {
    /// At rest at t = 0: identity poses; every velocity, acceleration, force and strut
    /// output zero (a simulation's state before its first step, and the base of test frames:
    /// `StepOutput { t_s, ..Default::default() }`).
    fn default() -> Self {
        let z = Vector3::zeros();
        Self {
            t_s: 0.0,
            payload_pose: Isometry3::identity(),
            payload_velocity_m_s: z,
            payload_angular_velocity_rad_s: z,
            payload_acceleration_m_s2: z,
            payload_angular_acceleration_rad_s2: z,
            base_pose: Isometry3::identity(),
            base_velocity_m_s: z,
            base_angular_velocity_rad_s: z,
            base_acceleration_m_s2: z,
            base_angular_acceleration_rad_s2: z,
            struts: [StrutOutput::default(); 6],
            base_reaction_force_n: z,
            base_reaction_torque_n_m: z,
        }
    }
}
