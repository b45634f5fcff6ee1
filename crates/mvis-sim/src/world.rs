use mvis_hexapod::linear::DtCheck;
pub use mvis_hexapod::output::{StepOutput, StrutOutput};
use mvis_hexapod::{BaseKind, Isolator, LinearModel, Strut, StrutState};
use nalgebra::{Isometry3, Matrix3, Point3, Vector3};
use rapier3d_f64::prelude::{
    BroadPhaseBvh, CCDSolver, ColliderSet, ImpulseJointSet, IntegrationParameters, IslandManager,
    MassProperties as RapierMass, MultibodyJointSet, NarrowPhase, PhysicsPipeline,
    RigidBodyBuilder, RigidBodyHandle, RigidBodySet, SoftBodySet,
};

use crate::convert::{mat_to_glam, pose_to_na, to_glam, to_na};
use crate::rotor::{PayloadStep, RotorModel, RotorState, coupled_update};

/// Simulation errors.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum SimError {
    /// The model is invalid.
    #[error(transparent)]
    Model(#[from] mvis_hexapod::HexapodError),
    /// A flexible wheel's rotor ran away on its bearings.
    #[error("diverged at t = {t_s:.6} s in the wheel's bearings: {reason}")]
    WheelDiverged {
        /// Simulation time \[s\].
        t_s: f64,
        /// What was seen.
        reason: String,
    },
    /// The step is too long for the model's modes.
    #[error(
        "dt_s = {dt_s} s cannot resolve the highest mode ({frequency_hz:.1} Hz, {steps_per_period:.1} steps per period; at least {min_steps} needed): use dt_s ≤ {suggested_dt_s:.3e} s"
    )]
    DtTooLarge {
        /// The requested step \[s\].
        dt_s: f64,
        /// The highest rigid-body-coupled mode \[Hz\].
        frequency_hz: f64,
        /// Steps per period of that mode.
        steps_per_period: f64,
        /// The minimum accepted.
        min_steps: f64,
        /// A step giving 200 steps per period \[s\].
        suggested_dt_s: f64,
    },
    /// No eigenvalue method converged on the linearised model (needed for the dt check).
    #[error("modes: {0}")]
    Modes(#[from] mvis_hexapod::eigen::EigenError),
    /// An input is not a finite number.
    #[error("invalid input at t = {t_s:.6} s: {reason}")]
    InvalidInput {
        /// Simulation time \[s\].
        t_s: f64,
        /// What was wrong.
        reason: String,
    },
    /// The run blew up.
    #[error("diverged at t = {t_s:.6} s in strut {strut}: {reason}")]
    Diverged {
        /// Simulation time \[s\].
        t_s: f64,
        /// The strut where it was detected.
        strut: usize,
        /// What was seen.
        reason: String,
    },
}

/// Checks dt against the linearised model: rejects fewer than
/// [`MIN_STEPS_PER_PERIOD`](mvis_hexapod::linear::MIN_STEPS_PER_PERIOD) steps per period of the
/// highest rigid-body-coupled mode, with a suggested dt.
pub fn check_dt(linear: &LinearModel, dt_s: f64) -> Result<DtCheck, SimError> {
    let c = linear.dt_check(dt_s)?;
    if !(dt_s.is_finite() && dt_s > 0.0)
        || c.steps_per_period < mvis_hexapod::linear::MIN_STEPS_PER_PERIOD
    {
        return Err(SimError::DtTooLarge {
            dt_s,
            frequency_hz: c.highest_frequency_hz,
            steps_per_period: c.steps_per_period,
            min_steps: mvis_hexapod::linear::MIN_STEPS_PER_PERIOD,
            suggested_dt_s: c.recommended_dt_s,
        });
    }
    Ok(c)
}

/// The immutable simulation model.
#[derive(Clone, Debug)]
pub struct SimModel {
    /// The isolator.
    isolator: Isolator,
    /// Prepared struts (built from the isolator's strut specs).
    struts: [Strut; 6],
    /// Rest lengths L0 \[m\] (of the isolator's hexapod).
    rest_lengths_m: [f64; 6],
    /// Step \[s\] (checked against the model's fastest pole).
    dt_s: f64,
    /// The linearised model (modes, dt check).
    linear: LinearModel,
    /// The dt check.
    dt_check: DtCheck,
    /// A flexible wheel's constants (`None`: the rotor, if any, is rigid in the housing).
    rotor: Option<RotorModel>,
    /// Each strut's flexure joints (bending, torsion [N·m/rad], rest direction), `None`
    /// without ([`mvis_hexapod::joints`]).
    joints: [Option<(f64, f64, Vector3<f64>)>; 6],
}

impl SimModel {
    /// The isolator it was built from.
    pub fn isolator(&self) -> &Isolator {
        &self.isolator
    }

    /// The prepared struts.
    pub fn struts(&self) -> &[Strut; 6] {
        &self.struts
    }

    /// Rest lengths L0 \[m\].
    pub fn rest_lengths_m(&self) -> &[f64; 6] {
        &self.rest_lengths_m
    }

    /// The step \[s\].
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// The linearised model.
    pub fn linear(&self) -> &LinearModel {
        &self.linear
    }

    /// The dt check of [`Self::dt_s`].
    pub fn dt_check(&self) -> &DtCheck {
        &self.dt_check
    }

    /// A flexible wheel's constants (`None` without one).
    pub fn rotor(&self) -> Option<&RotorModel> {
        self.rotor.as_ref()
    }

    /// Builds and validates the model; rejects a dt that cannot resolve the highest mode.
    pub fn new(isolator: Isolator, dt_s: f64) -> Result<Self, SimError> {
        isolator.validate()?;
        if isolator.wheel.is_some() && isolator.internal_momentum_n_m_s != Vector3::zeros() {
            // Inputs::internal_momentum_n_m_s is the wheel's then: the other would be lost.
            return Err(SimError::Model(mvis_hexapod::HexapodError::InvalidWheel {
                field: "internal_momentum_n_m_s",
                reason: "the time domain carries one internal momentum, a flexible wheel's: the payload's other internal momentum must be zero".into(),
            }));
        }
        let mut struts = Vec::with_capacity(6);
        for (i, s) in isolator.struts.iter().enumerate() {
            struts.push(s.build().map_err(|e| e.in_strut(i))?);
        }
        let struts: [Strut; 6] = std::array::from_fn(|i| struts[i]);
        let linear = isolator.linearise()?;
        let dt_check = check_dt(&linear, dt_s)?;
        let rotor = isolator
            .wheel
            .as_ref()
            .map(|w| RotorModel::new(w, &isolator.payload.com_m));
        let hex = &isolator.hexapod;
        let joints = std::array::from_fn(|i| {
            let s = &isolator.struts[i];
            let (kb, kt) = (
                s.joint_bending_stiffness_n_m_per_rad,
                s.joint_torsion_stiffness_n_m_per_rad,
            );
            (kb != 0.0 || kt != 0.0).then(|| {
                (
                    kb,
                    kt,
                    (hex.payload_anchors_m[i] - hex.base_anchors_m[i]).normalize(),
                )
            })
        });
        Ok(Self {
            rotor,
            joints,
            rest_lengths_m: isolator.hexapod.rest_lengths_m(),
            isolator,
            struts,
            dt_s,
            linear,
            dt_check,
        })
    }
}

/// Inputs applied during one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inputs {
    /// External force on the payload, base (world) frame \[N\].
    pub force_n: Vector3<f64>,
    /// External torque on the payload, base (world) frame [N·m].
    pub torque_n_m: Vector3<f64>,
    /// Where the force acts, payload frame \[m\] (`None`: the payload COM).
    pub application_point_m: Option<Vector3<f64>>,
    /// The wrench acts on the rotor of a flexible wheel (the force at the rotor's centre;
    /// `application_point_m` is then not used), so that the housing feels it through the
    /// bearings. Without a flexible wheel it acts on the payload at `application_point_m`.
    pub wrench_on_rotor: bool,
    /// Internal angular momentum h of the payload (a rotor), payload frame [N·m·s]. With a
    /// flexible wheel this is the wheel's momentum: it tilts with the rotor.
    pub internal_momentum_n_m_s: Vector3<f64>,
    /// Its rate relative to the payload, ḣ_rel, payload frame [N·m].
    pub internal_momentum_rate_n_m: Vector3<f64>,
    /// Prescribed base pose at the end of the step (base kind `prescribed`).
    pub base_pose: Isometry3<f64>,
    /// Prescribed base velocity of the base origin at the end of the step, world [m/s].
    pub base_velocity_m_s: Vector3<f64>,
    /// Prescribed base angular velocity at the end of the step, world [rad/s].
    pub base_angular_velocity_rad_s: Vector3<f64>,
}

impl Default for Inputs {
    fn default() -> Self {
        Self {
            force_n: Vector3::zeros(),
            torque_n_m: Vector3::zeros(),
            application_point_m: None,
            wrench_on_rotor: false,
            internal_momentum_n_m_s: Vector3::zeros(),
            internal_momentum_rate_n_m: Vector3::zeros(),
            base_pose: Isometry3::identity(),
            base_velocity_m_s: Vector3::zeros(),
            base_angular_velocity_rad_s: Vector3::zeros(),
        }
    }
}

/// A rigid body's state in world coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyKinematics {
    /// World COM \[m\].
    pub com_m: Vector3<f64>,
    /// COM velocity [m/s].
    pub velocity_m_s: Vector3<f64>,
    /// Angular velocity [rad/s].
    pub angular_velocity_rad_s: Vector3<f64>,
    /// Inertia about the COM, world axes [kg·m²].
    pub inertia_world_kg_m2: Matrix3<f64>,
    /// Mass \[kg\].
    pub mass_kg: f64,
}

/// The mutable simulation state: the rapier world and the strut states.
pub struct SimState {
    pipeline: PhysicsPipeline,
    params: IntegrationParameters,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
    payload: RigidBodyHandle,
    base: Option<RigidBodyHandle>,
    /// Strut internal states (set with [`SimState::set_strut_states`], which re-measures).
    strut_states: [StrutState; 6],
    /// A flexible wheel's bearing coordinates (at rest and unused without one).
    rotor: RotorState,
    /// The last output: the geometry and tensions of the bodies' current poses (kept in step
    /// with them by every setter; the next step's forces are taken from it).
    output: StepOutput,
    /// Steps taken.
    steps: u64,
    /// The struts' lines at the poses of `output` (computed once per step).
    lines: StrutLines,
    prescribed_base: (Isometry3<f64>, Vector3<f64>, Vector3<f64>),
}

/// The six struts' world anchor points and unit vectors (payload anchor minus base anchor,
/// normalised) at one pair of body poses.
#[derive(Clone, Copy, Debug, Default)]
struct StrutLines {
    payload_m: [Vector3<f64>; 6],
    base_m: [Vector3<f64>; 6],
    unit: [Vector3<f64>; 6],
    /// The flexure joints' wrenches at these poses (zero without joints).
    joints: [mvis_hexapod::joints::JointWrench; 6],
}

fn rapier_mass(m: &mvis_hexapod::MassProperties) -> RapierMass {
    RapierMass::with_inertia_matrix(to_glam(&m.com_m), m.mass_kg, mat_to_glam(&m.inertia_kg_m2))
}

impl SimState {
    /// The state at rest (all struts at their rest length, dampers relaxed).
    pub fn new(model: &SimModel) -> Self {
        let mut bodies = RigidBodySet::new();
        let builder = |m: &mvis_hexapod::MassProperties| {
            RigidBodyBuilder::dynamic()
                .additional_mass_properties(rapier_mass(m))
                .can_sleep(false)
                // The gyroscopic terms (the body's ω × I·ω and the rotor's ω × h) are
                // integrated here, implicitly ([`gyroscopic_torque`]); rapier's explicit
                // correction would add energy with a rotor on board.
                .gyroscopic_forces_enabled(false)
                .allow_fast_rotation(true)
                .linear_damping(0.0)
                .angular_damping(0.0)
                .build()
        };
        let payload = bodies.insert(builder(&model.isolator.payload));
        let base = match &model.isolator.base {
            BaseKind::Free(m) => Some(bodies.insert(builder(m))),
            _ => None,
        };
        let params = IntegrationParameters {
            dt: model.dt_s,
            num_solver_iterations: 1,
            normalized_max_linear_velocity: f64::MAX,
            ..Default::default()
        };
        let mut state = Self {
            pipeline: PhysicsPipeline::new(),
            params,
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            bodies,
            colliders: ColliderSet::new(),
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
            payload,
            base,
            strut_states: [StrutState::default(); 6],
            rotor: RotorState::default(),
            output: StepOutput::default(),
            steps: 0,
            lines: StrutLines::default(),
            prescribed_base: (Isometry3::identity(), Vector3::zeros(), Vector3::zeros()),
        };
        // A zero-length step makes rapier take the mass properties in.
        state.params.dt = 0.0;
        state.rapier_step();
        state.params.dt = model.dt_s;
        (state.output, state.lines) = state.measure(model, 0.0);
        state
    }

    fn rapier_step(&mut self) {
        self.pipeline.step(
            rapier3d_f64::glamx::DVec3::ZERO,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        );
    }

    /// The last output: geometry and tensions at the current time.
    pub fn output(&self) -> &StepOutput {
        &self.output
    }

    /// The struts' internal states.
    pub fn strut_states(&self) -> &[StrutState; 6] {
        &self.strut_states
    }

    /// A flexible wheel's bearing coordinates and rates (`None` without one).
    pub fn rotor_state(&self, model: &SimModel) -> Option<&RotorState> {
        model.rotor.as_ref().map(|_| &self.rotor)
    }

    /// Sets a flexible wheel's bearing coordinates and rates (initial conditions; slots that
    /// are not coordinates, z without an axial spring, are kept at zero). Ignored without one.
    pub fn set_rotor_state(&mut self, model: &SimModel, rotor: &RotorState) {
        if let Some(r) = &model.rotor {
            for k in 0..crate::rotor::SLOTS {
                if r.active[k] {
                    self.rotor.coordinates[k] = rotor.coordinates[k];
                    self.rotor.rates[k] = rotor.rates[k];
                }
            }
        }
    }

    /// Steps taken since the state was created.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Payload pose (body frame = payload frame) in the base/world frame.
    pub fn payload_pose(&self) -> Isometry3<f64> {
        pose_to_na(self.bodies[self.payload].position())
    }

    /// Sets the payload's velocity (initial conditions for free-response runs).
    pub fn set_payload_velocity(
        &mut self,
        model: &SimModel,
        linear_m_s: &Vector3<f64>,
        angular_rad_s: &Vector3<f64>,
    ) {
        let b = &mut self.bodies[self.payload];
        b.set_linvel(to_glam(linear_m_s), true);
        b.set_angvel(to_glam(angular_rad_s), true);
        (self.output, self.lines) = self.measure(model, self.output.t_s);
    }

    /// Sets the prescribed base pose and velocity at the current time (initial conditions of a
    /// prescribed-base run); ignored for other base kinds.
    pub fn set_prescribed_base(
        &mut self,
        model: &SimModel,
        pose: &Isometry3<f64>,
        velocity_m_s: &Vector3<f64>,
        angular_velocity_rad_s: &Vector3<f64>,
    ) {
        if matches!(model.isolator.base, BaseKind::Prescribed) {
            self.prescribed_base = (*pose, *velocity_m_s, *angular_velocity_rad_s);
            (self.output, self.lines) = self.measure(model, self.output.t_s);
        }
    }

    /// Sets the strut internal states (initial conditions) and re-measures the tensions.
    pub fn set_strut_states(&mut self, model: &SimModel, states: [StrutState; 6]) {
        self.strut_states = states;
        (self.output, self.lines) = self.measure(model, self.output.t_s);
    }

    /// Moves the payload (initial conditions); the damper states are left as they are.
    pub fn set_payload_pose(&mut self, model: &SimModel, pose: &Isometry3<f64>) {
        let b = &mut self.bodies[self.payload];
        b.set_position(crate::convert::pose_to_glam(pose), true);
        // Let rapier update its world COM, then re-measure.
        self.params.dt = 0.0;
        self.rapier_step();
        self.params.dt = model.dt_s;
        (self.output, self.lines) = self.measure(model, self.output.t_s);
    }

    /// The payload's world kinematics.
    pub fn payload_kinematics(&self) -> BodyKinematics {
        Self::kinematics(&self.bodies[self.payload])
    }

    /// The free bus's world kinematics (`None` unless the base is free).
    pub fn base_kinematics(&self) -> Option<BodyKinematics> {
        Some(Self::kinematics(&self.bodies[self.base?]))
    }

    fn kinematics(b: &rapier3d_f64::prelude::RigidBody) -> BodyKinematics {
        let r = pose_to_na(b.position()).rotation.to_rotation_matrix();
        let i_body = Self::inertia_body(b);
        BodyKinematics {
            com_m: to_na(b.center_of_mass()),
            velocity_m_s: to_na(b.linvel()),
            angular_velocity_rad_s: to_na(b.angvel()),
            inertia_world_kg_m2: r * i_body * r.transpose(),
            mass_kg: b.mass(),
        }
    }

    fn inertia_body(b: &rapier3d_f64::prelude::RigidBody) -> Matrix3<f64> {
        let mp = &b.mass_properties().local_mprops;
        let q = crate::convert::quat_to_na(mp.principal_inertia_local_frame);
        let r = q.to_rotation_matrix();
        let d = Matrix3::from_diagonal(&to_na(mp.principal_inertia()));
        r * d * r.transpose()
    }

    fn base_pose_and_velocity(
        &self,
        model: &SimModel,
    ) -> (Isometry3<f64>, Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        // Returns pose, velocity of the base origin, angular velocity, world COM of the base.
        match (&model.isolator.base, self.base) {
            (BaseKind::Free(_), Some(h)) => {
                let b = &self.bodies[h];
                let pose = pose_to_na(b.position());
                let com = to_na(b.center_of_mass());
                let w = to_na(b.angvel());
                let v_origin = to_na(b.linvel()) + w.cross(&(pose.translation.vector - com));
                (pose, v_origin, w, com)
            }
            (BaseKind::Prescribed, _) => {
                let (p, v, w) = self.prescribed_base;
                (p, v, w, p.translation.vector)
            }
            _ => (
                Isometry3::identity(),
                Vector3::zeros(),
                Vector3::zeros(),
                Vector3::zeros(),
            ),
        }
    }

    /// Geometry, rates and tensions at the current state.
    fn measure(&self, model: &SimModel, t_s: f64) -> (StepOutput, StrutLines) {
        let pb = &self.bodies[self.payload];
        let pose = pose_to_na(pb.position());
        let com = to_na(pb.center_of_mass());
        let v = to_na(pb.linvel());
        let w = to_na(pb.angvel());
        let (base_pose, vb, wb, _) = self.base_pose_and_velocity(model);
        let hex = &model.isolator.hexapod;
        let mut struts = [StrutOutput::default(); 6];
        let mut lines = StrutLines::default();
        let mut force = Vector3::zeros();
        let mut torque = Vector3::zeros();
        for i in 0..6 {
            let p = pose
                .transform_point(&Point3::from(hex.payload_anchors_m[i]))
                .coords;
            let b = base_pose
                .transform_point(&Point3::from(hex.base_anchors_m[i]))
                .coords;
            let l = p - b;
            let len = l.norm();
            let s = l / len;
            (lines.payload_m[i], lines.base_m[i], lines.unit[i]) = (p, b, s);
            if let Some((kb, kt, s0)) = &model.joints[i] {
                let jw = mvis_hexapod::joints::joint_wrench(
                    &s,
                    len,
                    s0,
                    &pose.rotation,
                    &base_pose.rotation,
                    *kb,
                    *kt,
                );
                lines.joints[i] = jw;
                // The shear +f_s at the base anchor and the base joint's moment.
                let shear = -jw.payload_force_n;
                force += shear;
                torque += (b - base_pose.translation.vector).cross(&shear) + jw.base_moment_n_m;
            }
            let vp = v + w.cross(&(p - com));
            let vbp = vb + wb.cross(&(b - base_pose.translation.vector));
            let rate = s.dot(&(vp - vbp));
            let delta = len - model.rest_lengths_m[i];
            let st = &self.strut_states[i];
            let tension = model.struts[i].tension_n(st, delta, rate);
            struts[i] = StrutOutput {
                length_m: len,
                elongation_m: delta,
                rate_m_s: rate,
                tension_n: tension,
                pressure_difference_pa: st.fluid.pressure_difference_pa,
                flow_m3_s: st.fluid.flow_m3_s,
            };
            // Force on the base: +f·s at b (world); about the base origin, in base axes.
            let fb = s * tension;
            force += fb;
            torque += (b - base_pose.translation.vector).cross(&fb);
        }
        let rb_inv = base_pose.rotation.inverse();
        let out = StepOutput {
            t_s,
            payload_pose: pose,
            payload_velocity_m_s: v,
            payload_angular_velocity_rad_s: w,
            payload_acceleration_m_s2: self.output.payload_acceleration_m_s2,
            payload_angular_acceleration_rad_s2: self.output.payload_angular_acceleration_rad_s2,
            base_pose,
            base_velocity_m_s: vb,
            base_angular_velocity_rad_s: wb,
            base_acceleration_m_s2: self.output.base_acceleration_m_s2,
            base_angular_acceleration_rad_s2: self.output.base_angular_acceleration_rad_s2,
            struts,
            base_reaction_force_n: rb_inv * force,
            base_reaction_torque_n_m: rb_inv * torque,
        };
        (out, lines)
    }
}

/// The torque that makes rapier's explicit velocity update ω⁺ = ω⁻ + dt·I⁻¹·T land on the
/// implicit-midpoint solution of the gyrostat's Euler equation (world axes)
///
/// ```text
/// I·(ω⁺ − ω⁻)/dt = τ + L̃ × ω̄,   ω̄ = (ω⁻ + ω⁺)/2,   L̃ = I·ω̄ + h,
/// ```
///
/// that is I·ω̇ = τ − ω × (I·ω + h). Whatever L̃ is, L̃ × ω̄ is perpendicular to ω̄, so the
/// gyroscopic terms do no work over a step (ω̄ᵀ·I·(ω⁺ − ω⁻) = 0): an undamped gyroscopic
/// isolator keeps its energy, where the explicit −ω⁻ × h of the first version fed energy in
/// every step (a stable design diverged). L̃ is refined by one fixed-point pass so that the
/// quadratic ω × I·ω term is second order too. `tau` holds every other torque about the COM.
pub fn gyroscopic_torque(
    inertia_world_kg_m2: &Matrix3<f64>,
    omega_rad_s: &Vector3<f64>,
    momentum_world_n_m_s: &Vector3<f64>,
    tau_n_m: &Vector3<f64>,
    dt_s: f64,
) -> Vector3<f64> {
    let i = inertia_world_kg_m2;
    let w0 = omega_rad_s;
    let mut l = i * w0 + momentum_world_n_m_s;
    let mut w1 = *w0;
    for _ in 0..2 {
        // (I − dt/2·[L̃]×)·ω⁺ = (I + dt/2·[L̃]×)·ω⁻ + dt·τ
        let s = l.cross_matrix() * (0.5 * dt_s);
        let a = i - s;
        let b = (i + s) * w0 + tau_n_m * dt_s;
        w1 = match a.lu().solve(&b) {
            Some(x) => x,
            None => return *tau_n_m - w0.cross(&l),
        };
        l = i * (0.5 * (w0 + w1)) + momentum_world_n_m_s;
    }
    i * (w1 - w0) / dt_s
}

/// Advances the simulation by one step of `model.dt_s` and returns the outputs at the new
/// time. Errors (NaN, runaway) name the time and the strut.
pub fn step(
    model: &SimModel,
    state: &mut SimState,
    inputs: &Inputs,
) -> Result<StepOutput, SimError> {
    let dt = model.dt_s;
    let before = state.output;
    let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
    if !(finite(&inputs.force_n)
        && finite(&inputs.torque_n_m)
        && inputs.application_point_m.as_ref().is_none_or(finite)
        && finite(&inputs.internal_momentum_n_m_s)
        && finite(&inputs.internal_momentum_rate_n_m)
        && finite(&inputs.base_velocity_m_s)
        && finite(&inputs.base_angular_velocity_rad_s)
        && finite(&inputs.base_pose.translation.vector))
    {
        return Err(SimError::InvalidInput {
            t_s: before.t_s,
            reason: "non-finite force, torque, momentum or base motion".into(),
        });
    }
    // Forces at t_n, along the struts' lines at the current poses (measured with `before`).
    {
        let pose = before.payload_pose;
        let (_, _, _, base_com) = state.base_pose_and_velocity(model);
        let lines = state.lines;
        let pb = &state.bodies[state.payload];
        let com = to_na(pb.center_of_mass());
        let w = to_na(pb.angvel());
        let mut f_payload = Vector3::zeros();
        let mut t_payload = Vector3::zeros();
        let mut f_base = Vector3::zeros();
        let mut t_base = Vector3::zeros();
        for i in 0..6 {
            let (p, b) = (lines.payload_m[i], lines.base_m[i]);
            let f = lines.unit[i] * before.struts[i].tension_n;
            f_payload -= f;
            t_payload -= (p - com).cross(&f);
            f_base += f;
            t_base += (b - base_com).cross(&f);
            if model.joints[i].is_some() {
                let jw = &lines.joints[i];
                f_payload += jw.payload_force_n;
                t_payload += (p - com).cross(&jw.payload_force_n) + jw.payload_moment_n_m;
                f_base -= jw.payload_force_n;
                t_base += (b - base_com).cross(&(-jw.payload_force_n)) + jw.base_moment_n_m;
            }
        }
        // Disturbance wrench: on the payload, or on a flexible wheel's rotor.
        let on_rotor = inputs.wrench_on_rotor && model.rotor.is_some();
        if !on_rotor {
            let point = match inputs.application_point_m {
                Some(pt) => pose.transform_point(&Point3::from(pt)).coords,
                None => com,
            };
            f_payload += inputs.force_n;
            t_payload += (point - com).cross(&inputs.force_n) + inputs.torque_n_m;
        }
        // Gyrostat: torque on the housing −(ω × h + ḣ_rel), h in world axes; with the
        // body's own ω × I·ω, integrated by the implicit midpoint rule (below), so that the
        // gyroscopic coupling does no work. A flexible wheel's h rides on its rotor's tilt.
        let h_w = pose.rotation * inputs.internal_momentum_n_m_s;
        let hdot_w = pose.rotation * inputs.internal_momentum_rate_n_m;
        let k = SimState::kinematics(pb);
        let (f_payload, t_payload) = match &model.rotor {
            None => (
                f_payload,
                gyroscopic_torque(&k.inertia_world_kg_m2, &w, &h_w, &(t_payload - hdot_w), dt),
            ),
            Some(rotor) => {
                let (rotor_force_n, rotor_torque_n_m) = if on_rotor {
                    (inputs.force_n, inputs.torque_n_m)
                } else {
                    (Vector3::zeros(), Vector3::zeros())
                };
                let step = PayloadStep {
                    rotation: &pose.rotation,
                    mass_kg: k.mass_kg,
                    inertia_world_kg_m2: &k.inertia_world_kg_m2,
                    velocity_m_s: &k.velocity_m_s,
                    angular_velocity_rad_s: &w,
                    force_n: f_payload,
                    torque_n_m: t_payload - hdot_w,
                    rotor_force_n,
                    rotor_torque_n_m,
                    rotor_momentum_n_m_s: h_w,
                };
                coupled_update(rotor, &step, &mut state.rotor, dt)
            }
        };
        let pb = &mut state.bodies[state.payload];
        pb.reset_forces(false);
        pb.reset_torques(false);
        pb.add_force(to_glam(&f_payload), false);
        pb.add_torque(to_glam(&t_payload), false);
        if let Some(h) = state.base {
            let bb = &mut state.bodies[h];
            let k = SimState::kinematics(bb);
            let t_base = gyroscopic_torque(
                &k.inertia_world_kg_m2,
                &k.angular_velocity_rad_s,
                &Vector3::zeros(),
                &t_base,
                dt,
            );
            bb.reset_forces(false);
            bb.reset_torques(false);
            bb.add_force(to_glam(&f_base), false);
            bb.add_torque(to_glam(&t_base), false);
        }
    }
    if matches!(model.isolator.base, BaseKind::Prescribed) {
        state.prescribed_base = (
            inputs.base_pose,
            inputs.base_velocity_m_s,
            inputs.base_angular_velocity_rad_s,
        );
    }
    state.rapier_step();
    state.steps += 1;
    let t = state.steps as f64 * dt;
    // New geometry; the tensions in `after` still use the old damper states.
    let (mut after, lines) = state.measure(model, t);
    after.payload_acceleration_m_s2 =
        (after.payload_velocity_m_s - before.payload_velocity_m_s) / dt;
    after.payload_angular_acceleration_rad_s2 =
        (after.payload_angular_velocity_rad_s - before.payload_angular_velocity_rad_s) / dt;
    after.base_acceleration_m_s2 = (after.base_velocity_m_s - before.base_velocity_m_s) / dt;
    after.base_angular_acceleration_rad_s2 =
        (after.base_angular_velocity_rad_s - before.base_angular_velocity_rad_s) / dt;
    for i in 0..6 {
        let (b, a) = (before.struts[i], after.struts[i]);
        model.struts[i].advance(
            &mut state.strut_states[i],
            dt,
            b.elongation_m,
            a.elongation_m,
            (a.elongation_m - b.elongation_m) / dt,
            (a.elongation_m - b.elongation_m) / dt,
        );
        let st = &state.strut_states[i];
        let tension = model.struts[i].tension_n(st, a.elongation_m, a.rate_m_s);
        let s_out = &mut after.struts[i];
        s_out.tension_n = tension;
        s_out.pressure_difference_pa = st.fluid.pressure_difference_pa;
        s_out.flow_m3_s = st.fluid.flow_m3_s;
        if !(tension.is_finite() && a.elongation_m.is_finite() && a.rate_m_s.is_finite()) {
            return Err(SimError::Diverged {
                t_s: t,
                strut: i,
                reason: "non-finite elongation, rate or tension".into(),
            });
        }
        if a.elongation_m.abs() > 0.5 * model.rest_lengths_m[i] {
            return Err(SimError::Diverged {
                t_s: t,
                strut: i,
                reason: format!(
                    "elongation {:.3e} m exceeds half the rest length {:.3e} m (runaway motion; reduce dt_s or check the inputs)",
                    a.elongation_m, model.rest_lengths_m[i]
                ),
            });
        }
    }
    if model.rotor.is_some() {
        let r = &state.rotor;
        if !r.coordinates.iter().chain(&r.rates).all(|x| x.is_finite()) {
            return Err(SimError::WheelDiverged {
                t_s: t,
                reason: "non-finite rotor displacement or rate".into(),
            });
        }
    }
    // Base reaction with the updated tensions, along the lines just measured.
    let base_pose = after.base_pose;
    let mut force = Vector3::zeros();
    let mut torque = Vector3::zeros();
    for i in 0..6 {
        let mut f = lines.unit[i] * after.struts[i].tension_n;
        let mut m = Vector3::zeros();
        if model.joints[i].is_some() {
            f -= lines.joints[i].payload_force_n;
            m = lines.joints[i].base_moment_n_m;
        }
        force += f;
        torque += (lines.base_m[i] - base_pose.translation.vector).cross(&f) + m;
    }
    let rb_inv = base_pose.rotation.inverse();
    after.base_reaction_force_n = rb_inv * force;
    after.base_reaction_torque_n_m = rb_inv * torque;
    state.output = after;
    state.lines = lines;
    Ok(after)
}
