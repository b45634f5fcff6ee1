//! `summary.json` of `mvis modes`.

use mvis_analysis::ModesAnalysis;
use mvis_hexapod::Mode;
use mvis_model::IsolatorScenario;
use serde::Serialize;

/// One mode.
#[derive(Clone, Debug, Serialize)]
pub struct ModeJson {
    /// Undamped natural frequency |λ|/2π \[Hz\].
    pub frequency_hz: f64,
    /// Damping ratio −Re λ/|λ|.
    pub damping_ratio: f64,
    /// Payload mode shape [x, y, z, rx, ry, rz] about the COM (m, rad): the real part of the
    /// complex shape, scaled so that its largest entry is 1 (the shape at the instant the
    /// largest entry peaks). A whirl mode needs the magnitude and phase below.
    pub shape: Vec<f64>,
    /// |shape| per DOF [x y z in m, rx ry rz in rad, relative to the largest entry = 1].
    pub shape_magnitude: Vec<f64>,
    /// Phase of each DOF relative to the largest entry \[deg\].
    pub shape_phase_deg: Vec<f64>,
    /// Bus mode shape (free base only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base_shape: Option<Vec<f64>>,
    /// Bus |shape| (free base only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base_shape_magnitude: Option<Vec<f64>>,
    /// Bus shape phase \[deg\] (free base only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base_shape_phase_deg: Option<Vec<f64>>,
    /// A flexible wheel's rotor whirl in this mode: `forward`, `backward` or `none` (only with
    /// `[disturbance.wheel]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub whirl: Option<&'static str>,
    /// |shape| of the wheel's bearing coordinates [rotor-axis translations e1 e2 (ŝ) in m,
    /// tilts about e1 e2 in rad, relative to the largest entry of the whole shape] (only with
    /// `[disturbance.wheel]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wheel_shape_magnitude: Option<Vec<f64>>,
    /// Time constant 1/|λ| of a real (non-oscillating) pole \[s\].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_constant_s: Option<f64>,
    /// Damped frequency Im λ/2π \[Hz\].
    pub damped_frequency_hz: f64,
    /// Re λ [1/s].
    pub eigenvalue_re_per_s: f64,
    /// Im λ [rad/s].
    pub eigenvalue_im_rad_s: f64,
    /// Share of the kinetic energy in the rigid bodies.
    pub rigid_kinetic_fraction: f64,
    /// Share of the mode's energy (kinetic and potential) in the rigid bodies and parallel
    /// springs: how rigid modes are told from strut modes.
    pub rigid_energy_fraction: f64,
}

/// Mode JSON from a mode.
pub fn mode_json(m: &Mode) -> ModeJson {
    // Payload, then the bus (a free base), then a flexible wheel's coordinates.
    let bodies = m.body_coordinates;
    let split = |v: Vec<f64>| -> (Vec<f64>, Option<Vec<f64>>) {
        if bodies > 6 {
            (v[..6].to_vec(), Some(v[6..bodies].to_vec()))
        } else {
            (v[..6].to_vec(), None)
        }
    };
    let has_wheel = m.shape.len() > bodies;
    let wheel_shape_magnitude = has_wheel.then(|| {
        m.shape_complex[bodies..]
            .iter()
            .map(|z| if z.norm() < 1e-12 { 0.0 } else { z.norm() })
            .collect()
    });
    let clean = |x: f64| if x.abs() < 1e-12 { 0.0 } else { x };
    let (shape, base) = split(m.shape.iter().map(|v| clean(*v)).collect());
    let (mag, base_mag) = split(m.shape_complex.iter().map(|z| clean(z.norm())).collect());
    let (ph, base_ph) = split(
        m.shape_complex
            .iter()
            .map(|z| {
                if z.norm() < 1e-9 {
                    0.0
                } else {
                    let d = z.arg().to_degrees();
                    if d.abs() < 1e-9 { 0.0 } else { d }
                }
            })
            .collect(),
    );
    ModeJson {
        frequency_hz: m.frequency_hz,
        damping_ratio: m.damping_ratio,
        shape,
        shape_magnitude: mag,
        shape_phase_deg: ph,
        base_shape: base,
        base_shape_magnitude: base_mag,
        base_shape_phase_deg: base_ph,
        whirl: has_wheel.then(|| m.whirl.as_str()),
        wheel_shape_magnitude,
        time_constant_s: m.time_constant_s(),
        damped_frequency_hz: m.damped_frequency_hz,
        eigenvalue_re_per_s: m.eigenvalue.re,
        eigenvalue_im_rad_s: m.eigenvalue.im,
        rigid_kinetic_fraction: m.rigid_kinetic_fraction,
        rigid_energy_fraction: m.rigid_energy_fraction,
    }
}

/// The dt block.
#[derive(Clone, Debug, Serialize)]
pub struct DtJson {
    /// The dt checked \[s\].
    pub dt_s: f64,
    /// Whether the scenario gave it.
    pub requested: bool,
    /// Highest frequency to resolve \[Hz\].
    pub highest_frequency_hz: f64,
    /// Steps per period at dt.
    pub steps_per_period: f64,
    /// Recommended dt \[s\].
    pub recommended_dt_s: f64,
    /// Time constant of the limiting pole when it is real (no period) \[s\].
    pub limiting_real_pole_time_constant_s: Option<f64>,
    /// The eigenvalue method that converged.
    pub eigen_method: &'static str,
}

/// One strut as resolved: its law, springs, flexure joints and oil.
#[derive(Clone, Debug, Serialize)]
pub struct StrutJson {
    /// 0–5.
    pub index: usize,
    /// dashpot | three_parameter | fluid_linear | fluid_entrance.
    pub law: &'static str,
    /// k_a \[N/m\].
    pub parallel_stiffness_n_per_m: f64,
    /// Flexure bending stiffness at each end [N·m/rad] (0: ball joints).
    pub joint_bending_stiffness_n_m_per_rad: f64,
    /// Flexure torsion stiffness at each end [N·m/rad].
    pub joint_torsion_stiffness_n_m_per_rad: f64,
    /// A fluid strut's oil: its temperature and the viscosity in use.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub oil: Option<OilJson>,
}

/// A fluid strut's oil.
#[derive(Clone, Debug, Serialize)]
pub struct OilJson {
    /// The viscosity in use, at the oil's temperature \[cSt\].
    pub kinematic_viscosity_cst: f64,
    /// The viscosity as written, at the reference temperature \[cSt\].
    pub reference_kinematic_viscosity_cst: f64,
    /// \[°C\] (absent: the damper table gives no temperature, ν as written).
    pub temperature_c: Option<f64>,
    /// \[°C\].
    pub reference_temperature_c: Option<f64>,
    /// VTC = 1 − ν(98.9 °C)/ν(37.8 °C).
    pub viscosity_temperature_coefficient: Option<f64>,
}

/// One sensor point (`[[sensor]]`).
#[derive(Clone, Debug, Serialize)]
pub struct SensorPointJson {
    /// Its name.
    pub name: String,
    /// payload | base.
    pub body: &'static str,
    /// In that body's frame \[m\].
    pub point_m: [f64; 3],
}

/// The struts of a scenario as resolved.
pub fn struts_json(sc: &IsolatorScenario) -> Vec<StrutJson> {
    sc.isolator
        .struts
        .iter()
        .enumerate()
        .map(|(index, st)| StrutJson {
            index,
            law: st.law.name(),
            parallel_stiffness_n_per_m: st.parallel_stiffness_n_per_m,
            joint_bending_stiffness_n_m_per_rad: st.joint_bending_stiffness_n_m_per_rad,
            joint_torsion_stiffness_n_m_per_rad: st.joint_torsion_stiffness_n_m_per_rad,
            oil: sc.damper_tables[index].as_ref().map(|t| {
                let o = t.oil();
                OilJson {
                    kinematic_viscosity_cst: t.at_temperature().kinematic_viscosity_cst,
                    reference_kinematic_viscosity_cst: t.kinematic_viscosity_cst,
                    temperature_c: o.map(|o| o.temperature_c),
                    reference_temperature_c: o.map(|o| o.reference_temperature_c),
                    viscosity_temperature_coefficient: o
                        .map(|o| o.viscosity_temperature_coefficient),
                }
            }),
        })
        .collect()
}

/// The sensor points of a scenario.
pub fn sensors_json(sc: &IsolatorScenario) -> Vec<SensorPointJson> {
    sc.sensors
        .iter()
        .map(|s| SensorPointJson {
            name: s.name.clone(),
            body: s.body.as_str(),
            point_m: s.point_m.into(),
        })
        .collect()
}

/// The whole summary.
#[derive(Clone, Debug, Serialize)]
pub struct ModesSummary {
    /// `"modes"`.
    pub command: &'static str,
    /// Scenario file.
    pub scenario: String,
    /// Title.
    pub title: String,
    /// mvis version.
    pub mvis_version: &'static str,
    /// Rigid-body modes by frequency.
    pub modes: Vec<ModeJson>,
    /// Strut internal modes by frequency.
    pub strut_modes: Vec<ModeJson>,
    /// Static stiffness about the payload COM [N/m, N/rad, N·m/m, N·m/rad].
    pub stiffness_matrix_about_com: Vec<Vec<f64>>,
    /// Payload mass \[kg\] and COM \[m\].
    pub payload_mass_kg: f64,
    /// Payload COM \[m\].
    pub payload_com_m: [f64; 3],
    /// Strut laws.
    pub strut_laws: Vec<&'static str>,
    /// Each strut as resolved (law, springs, flexure joints, oil).
    pub struts: Vec<StrutJson>,
    /// The sensor points (empty without `[[sensor]]`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sensors: Vec<SensorPointJson>,
    /// dt check.
    pub dt: DtJson,
    /// Warnings.
    pub warnings: Vec<String>,
}

/// Builds the summary.
pub fn modes_summary(sc: &IsolatorScenario, a: &ModesAnalysis) -> ModesSummary {
    let k = &a.stiffness_about_com;
    ModesSummary {
        command: "modes",
        scenario: sc.path.display().to_string(),
        title: sc.title.clone(),
        mvis_version: env!("CARGO_PKG_VERSION"),
        modes: a.modes.rigid.iter().map(mode_json).collect(),
        strut_modes: a.modes.strut.iter().map(mode_json).collect(),
        stiffness_matrix_about_com: (0..6)
            .map(|r| (0..6).map(|c| k[(r, c)]).collect())
            .collect(),
        payload_mass_kg: sc.isolator.payload.mass_kg,
        payload_com_m: [
            sc.isolator.payload.com_m.x,
            sc.isolator.payload.com_m.y,
            sc.isolator.payload.com_m.z,
        ],
        strut_laws: sc.isolator.struts.iter().map(|s| s.law.name()).collect(),
        struts: struts_json(sc),
        sensors: sensors_json(sc),
        dt: DtJson {
            dt_s: a.dt_s,
            requested: a.dt_requested,
            highest_frequency_hz: a.dt.highest_frequency_hz,
            steps_per_period: a.dt.steps_per_period,
            recommended_dt_s: a.dt.recommended_dt_s,
            limiting_real_pole_time_constant_s: a.dt.real_pole_time_constant_s,
            eigen_method: a.modes.method,
        },
        warnings: sc.warnings.clone(),
    }
}
