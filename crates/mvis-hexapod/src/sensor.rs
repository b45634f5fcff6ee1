//! Sensor points: what an accelerometer and a gyro at a point of the payload or of a free
//! bus read (DESIGN.md §11).
//!
//! On a rigid body with reference point O (the payload's COM, or the base origin), a point
//! at r from O (world axes) has the acceleration
//!
//! ```text
//! a = a_O + α × r + ω × (ω × r)
//! ```
//!
//! Its angular rate is the body's ω, and its angular displacement (jitter) is the body's
//! rotation θ from rest, the rotation vector of its attitude (the integral of ω to first
//! order; µrad in the outputs).
//!
//! Assumptions and limitations:
//! - the bodies are rigid: a sensor sees no structural mode of its body;
//! - readings are in world axes, which are the base's axes at rest (a free bus's small
//!   rotation is not taken out: an instrument on the bus reads its absolute motion);
//! - the accelerations are those of the step that ended at the sample ((v⁺ − v⁻)/dt, the
//!   simulation's [`StepOutput::payload_acceleration_m_s2`]), half a step behind the rates;
//! - gravity is absent (a spacecraft in orbit): an accelerometer reads a, not a − g.

use nalgebra::Vector3;

use crate::output::StepOutput;

/// The body a sensor is fixed to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SensorBody {
    /// The isolated payload (point in the payload frame).
    Payload,
    /// The base, a free bus (point in the base frame).
    Base,
}

impl SensorBody {
    /// `payload` | `base`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Payload => "payload",
            Self::Base => "base",
        }
    }
}

/// A sensor point.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensor {
    /// Its name (unique in a scenario).
    pub name: String,
    /// The body it is fixed to.
    pub body: SensorBody,
    /// Where, in that body's frame \[m\].
    pub point_m: Vector3<f64>,
}

/// What a sensor reads at one instant, world axes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SensorReading {
    /// Linear acceleration of the point [m/s²].
    pub acceleration_m_s2: Vector3<f64>,
    /// Angular rate of its body [rad/s].
    pub angular_rate_rad_s: Vector3<f64>,
    /// Angular displacement of its body from rest (the rotation vector) \[rad\].
    pub jitter_rad: Vector3<f64>,
}

/// The quantity of a sensor output.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SensorQuantity {
    /// Linear acceleration [m/s²].
    Acceleration,
    /// Angular rate [rad/s].
    AngularRate,
    /// Angular displacement \[rad\].
    Jitter,
}

impl SensorQuantity {
    /// Every quantity, in the order of the outputs.
    pub const ALL: [Self; 3] = [Self::Acceleration, Self::AngularRate, Self::Jitter];

    /// `acceleration` | `angular_rate` | `jitter`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Acceleration => "acceleration",
            Self::AngularRate => "angular_rate",
            Self::Jitter => "jitter",
        }
    }

    /// The SI unit of the quantity.
    pub fn unit(self) -> &'static str {
        match self {
            Self::Acceleration => "m/s²",
            Self::AngularRate => "rad/s",
            Self::Jitter => "rad",
        }
    }

    /// The quantity's value in a reading.
    pub fn of(self, r: &SensorReading) -> Vector3<f64> {
        match self {
            Self::Acceleration => r.acceleration_m_s2,
            Self::AngularRate => r.angular_rate_rad_s,
            Self::Jitter => r.jitter_rad,
        }
    }
}

/// The acceleration of a point at `r_m` from a body's reference point O:
/// a_O + α × r + ω × (ω × r).
pub fn point_acceleration(
    a_o_m_s2: &Vector3<f64>,
    alpha_rad_s2: &Vector3<f64>,
    omega_rad_s: &Vector3<f64>,
    r_m: &Vector3<f64>,
) -> Vector3<f64> {
    a_o_m_s2 + alpha_rad_s2.cross(r_m) + omega_rad_s.cross(&omega_rad_s.cross(r_m))
}

impl Sensor {
    /// The reading at a step's output. `payload_com_m` is the payload's COM in its frame
    /// (the reference point of its acceleration).
    pub fn read(&self, out: &StepOutput, payload_com_m: &Vector3<f64>) -> SensorReading {
        match self.body {
            SensorBody::Payload => {
                let rot = out.payload_pose.rotation;
                let r = rot * (self.point_m - payload_com_m);
                SensorReading {
                    acceleration_m_s2: point_acceleration(
                        &out.payload_acceleration_m_s2,
                        &out.payload_angular_acceleration_rad_s2,
                        &out.payload_angular_velocity_rad_s,
                        &r,
                    ),
                    angular_rate_rad_s: out.payload_angular_velocity_rad_s,
                    jitter_rad: rot.scaled_axis(),
                }
            }
            SensorBody::Base => {
                let rot = out.base_pose.rotation;
                let r = rot * self.point_m;
                SensorReading {
                    acceleration_m_s2: point_acceleration(
                        &out.base_acceleration_m_s2,
                        &out.base_angular_acceleration_rad_s2,
                        &out.base_angular_velocity_rad_s,
                        &r,
                    ),
                    angular_rate_rad_s: out.base_angular_velocity_rad_s,
                    jitter_rad: rot.scaled_axis(),
                }
            }
        }
    }
}
