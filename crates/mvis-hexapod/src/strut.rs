//! Strut force laws (DESIGN.md §3). A strut's tension is f = k_a·δ + f_d, with k_a the
//! parallel stiffness (bellows or flexure) and f_d the damper law driven by the elongation δ.
//! Tension is positive when the strut pulls its anchors together; the force on the payload
//! is −f·s at p_i and on the base +f·s at b_i.
//!
//! | law | f_d | internal states |
//! |---|---|---|
//! | `dashpot` | c·δ̇ | none |
//! | `three_parameter` | k_b·(δ − y), c·ẏ = k_b·(δ − y) (the D-strut: k_a ‖ (k_b in series with c)) | y |
//! | `fluid_linear` | A_P·ΔP, the paper's model with R = R_h | ΔP, Q |
//! | `fluid_entrance` | A_P·ΔP, with R = c(u)·R_h (entrance effect) | ΔP, Q |
//!
//! Every law has a time-domain step (exact for the linear laws with the elongation linear over
//! the step) and a linear state-space form, the same one used by the modal and frequency
//! analyses, so that the time and frequency domains are checked against each other.

use mvis_damper::{DamperParams, FluidDamperModel, FluidDamperState};
use nalgebra::{DMatrix, DVector};

use crate::HexapodError;

/// The damper law of a strut.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DamperLaw {
    /// f_d = c·δ̇.
    Dashpot {
        /// c [N·s/m].
        damping_n_s_per_m: f64,
    },
    /// k_b in series with c.
    ThreeParameter {
        /// k_b [N/m].
        series_stiffness_n_per_m: f64,
        /// c [N·s/m].
        damping_n_s_per_m: f64,
    },
    /// The paper's fluid damper with R = R_h.
    FluidLinear(DamperParams),
    /// The paper's fluid damper with the entrance effect.
    FluidEntrance(DamperParams),
}

impl DamperLaw {
    /// The scenario name of the law.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Dashpot { .. } => "dashpot",
            Self::ThreeParameter { .. } => "three_parameter",
            Self::FluidLinear(_) => "fluid_linear",
            Self::FluidEntrance(_) => "fluid_entrance",
        }
    }

    /// Whether the law is linear (then the state-space form is exact).
    pub fn is_linear(&self) -> bool {
        !matches!(self, Self::FluidEntrance(_))
    }
}

/// The stiffest flexure joint accepted [N·m/rad] (a clamp beyond; 1e6 already puts the
/// default design's modes at 354 Hz).
pub const MAX_JOINT_STIFFNESS_N_M_PER_RAD: f64 = 1e6;

/// One strut: parallel stiffness, damper law and the flexure joints at its two ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrutSpec {
    /// k_a [N/m].
    pub parallel_stiffness_n_per_m: f64,
    /// The damper.
    pub law: DamperLaw,
    /// Isotropic bending stiffness of each end's flexure joint [N·m/rad] (0: a ball joint).
    pub joint_bending_stiffness_n_m_per_rad: f64,
    /// Torsion stiffness of each end's flexure joint [N·m/rad]; the strut's spin between them
    /// is free, so the two act in series on the bodies' relative twist about the strut (0:
    /// free).
    pub joint_torsion_stiffness_n_m_per_rad: f64,
}

/// The linear state-space form of a strut:
/// ẋ = A·x + b_δ·δ + b_v·δ̇,  f = c·x + d_δ·δ + d_v·δ̇.
#[derive(Clone, Debug, PartialEq)]
pub struct StrutStateSpace {
    /// A (n×n).
    pub a: DMatrix<f64>,
    /// b_δ (n).
    pub b_elongation: DVector<f64>,
    /// b_v (n).
    pub b_rate: DVector<f64>,
    /// c (n).
    pub c: DVector<f64>,
    /// d_δ [N/m].
    pub d_elongation: f64,
    /// d_v [N·s/m].
    pub d_rate: f64,
    /// Potential-energy weights of the internal states: E_pot = ½·Σ w_k·x_k².
    pub potential_weights: DVector<f64>,
    /// Kinetic-energy weights of the internal states (the oil column): E_kin = ½·Σ w_k·x_k².
    pub kinetic_weights: DVector<f64>,
    /// Names of the internal states, with units.
    pub state_names: Vec<&'static str>,
    /// The series stiffness K_s [N/m] through which the damper force f_d acts (k_b of a
    /// three-parameter strut, the oil column's K0 = 2β·A_P²/V0; infinite for a dashpot): it
    /// stores the energy f_d²/(2·K_s).
    pub series_stiffness_n_per_m: f64,
}

/// A strut's mutable state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StrutState {
    /// three_parameter: dashpot elongation y \[m\].
    pub dashpot_elongation_m: f64,
    /// fluid laws: ΔP, Q.
    pub fluid: FluidDamperState,
}

/// The fastest relaxation k_b/c a three-parameter strut may have \[1/s\].
pub const MAX_RELAXATION_RATE_PER_S: f64 = 1e9;

/// A strut ready to step: its spec and, for the fluid laws, the prepared damper model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Strut {
    /// The spec.
    pub spec: StrutSpec,
    fluid: Option<FluidDamperModel>,
}

impl StrutSpec {
    /// Checks the parameters; the error names the field.
    pub fn validate(&self) -> Result<(), HexapodError> {
        let bad = |field: &'static str, v: f64, why: &str| HexapodError::InvalidStrut {
            field,
            reason: format!("{v}: {why}"),
        };
        let k = self.parallel_stiffness_n_per_m;
        if !(k.is_finite() && k >= 0.0) {
            return Err(bad(
                "stiffness_n_per_m",
                k,
                "must be finite and non-negative",
            ));
        }
        for (field, v) in [
            (
                "joint_bending_stiffness_n_m_per_rad",
                self.joint_bending_stiffness_n_m_per_rad,
            ),
            (
                "joint_torsion_stiffness_n_m_per_rad",
                self.joint_torsion_stiffness_n_m_per_rad,
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(field, v, "must be finite and non-negative"));
            }
            if v > MAX_JOINT_STIFFNESS_N_M_PER_RAD {
                return Err(bad(
                    field,
                    v,
                    &format!(
                        "is above {MAX_JOINT_STIFFNESS_N_M_PER_RAD:e} N·m/rad: a joint that stiff clamps the strut (its modes leave any time step and the eigensolver's range); flexures are about 0.1–1000 N·m/rad"
                    ),
                ));
            }
        }
        match self.law {
            DamperLaw::Dashpot {
                damping_n_s_per_m: c,
            } => {
                if !(c.is_finite() && c >= 0.0) {
                    return Err(bad(
                        "damping_n_s_per_m",
                        c,
                        "must be finite and non-negative",
                    ));
                }
            }
            DamperLaw::ThreeParameter {
                series_stiffness_n_per_m: kb,
                damping_n_s_per_m: c,
            } => {
                if !(kb.is_finite() && kb > 0.0) {
                    return Err(bad(
                        "series_stiffness_n_per_m",
                        kb,
                        "must be finite and strictly positive",
                    ));
                }
                if !(c.is_finite() && c > 0.0) {
                    return Err(bad(
                        "damping_n_s_per_m",
                        c,
                        "must be finite and strictly positive",
                    ));
                }
                // The series branch relaxes at k_b/c: beyond 1e9 /s (a nanosecond) no step
                // resolves it and the eigenvalues lose all precision (c = 1e-300 made the
                // modes fail with "no eigenvalue method converged").
                let rate = kb / c;
                if !(rate <= MAX_RELAXATION_RATE_PER_S) {
                    return Err(HexapodError::InvalidStrut {
                        field: "damping_n_s_per_m",
                        reason: format!(
                            "{c:e}: with series_stiffness_n_per_m = {kb:e} the series branch relaxes at k_b/c = {rate:.3e} /s, above {MAX_RELAXATION_RATE_PER_S:e} /s (faster than any step can follow); for a strut without that branch use law = \"dashpot\""
                        ),
                    });
                }
            }
            DamperLaw::FluidLinear(p) | DamperLaw::FluidEntrance(p) => {
                p.validate().map_err(|e| HexapodError::InvalidStrut {
                    field: "damper",
                    reason: e.to_string(),
                })?;
            }
        }
        Ok(())
    }

    /// The linear state-space form (for `fluid_entrance`, linearised at u = 0: R = R_h).
    pub fn state_space(&self) -> StrutStateSpace {
        self.state_space_with_resistance_factor(1.0)
    }

    /// The time-domain internal state matching the strut's states of the state-space form
    /// (`x`, in the order of [`Self::state_space`]) and their time derivatives (`x_dot`):
    /// the one place that knows which linear state is which (a warm start from a linear
    /// steady state asks the strut, instead of guessing from the state count).
    pub fn state_from_linear(&self, x: &[f64], x_dot: &[f64]) -> StrutState {
        let mut s = StrutState::default();
        match self.law {
            DamperLaw::Dashpot { .. } => {}
            DamperLaw::ThreeParameter { .. } => s.dashpot_elongation_m = x[0],
            DamperLaw::FluidLinear(_) | DamperLaw::FluidEntrance(_) => {
                s.fluid.pressure_difference_pa = x[0];
                s.fluid.flow_m3_s = x[1];
                s.fluid.flow_rate_m3_s2 = x_dot[1];
            }
        }
        s
    }

    /// The state-space form with the orifice resistance scaled by `factor` (R = factor·R_h):
    /// the equivalent-linear strut at a given orifice speed amplitude. Ignored by the
    /// non-fluid laws.
    pub fn state_space_with_resistance_factor(&self, factor: f64) -> StrutStateSpace {
        let ka = self.parallel_stiffness_n_per_m;
        match self.law {
            DamperLaw::Dashpot {
                damping_n_s_per_m: c,
            } => StrutStateSpace {
                a: DMatrix::zeros(0, 0),
                b_elongation: DVector::zeros(0),
                b_rate: DVector::zeros(0),
                c: DVector::zeros(0),
                d_elongation: ka,
                d_rate: c,
                potential_weights: DVector::zeros(0),
                kinetic_weights: DVector::zeros(0),
                state_names: vec![],
                series_stiffness_n_per_m: f64::INFINITY,
            },
            DamperLaw::ThreeParameter {
                series_stiffness_n_per_m: kb,
                damping_n_s_per_m: c,
            } => StrutStateSpace {
                a: DMatrix::from_element(1, 1, -kb / c),
                b_elongation: DVector::from_element(1, kb / c),
                b_rate: DVector::zeros(1),
                c: DVector::from_element(1, -kb),
                d_elongation: ka + kb,
                d_rate: 0.0,
                potential_weights: DVector::from_element(1, kb),
                kinetic_weights: DVector::zeros(1),
                state_names: vec!["dashpot_elongation_m"],
                series_stiffness_n_per_m: kb,
            },
            DamperLaw::FluidLinear(p) | DamperLaw::FluidEntrance(p) => {
                let k1 = p.compliance_gain_pa_per_m3();
                let k2 = p.inertance_gain_m4_per_kg();
                let r = factor * p.laminar_resistance_pa_s_m3();
                let ap = p.piston_area_m2();
                StrutStateSpace {
                    a: DMatrix::from_row_slice(2, 2, &[0.0, -k1, k2, -k2 * r]),
                    b_elongation: DVector::zeros(2),
                    b_rate: DVector::from_column_slice(&[k1 * ap, 0.0]),
                    c: DVector::from_column_slice(&[ap, 0.0]),
                    d_elongation: ka,
                    d_rate: 0.0,
                    // Compressibility energy ΔP²/(2·k1) and oil-column kinetic energy Q²/(2·k2).
                    potential_weights: DVector::from_column_slice(&[1.0 / k1, 0.0]),
                    kinetic_weights: DVector::from_column_slice(&[0.0, 1.0 / k2]),
                    state_names: vec!["pressure_difference_pa", "flow_m3_s"],
                    series_stiffness_n_per_m: k1 * ap * ap,
                }
            }
        }
    }

    /// Prepares the strut for time stepping.
    pub fn build(&self) -> Result<Strut, HexapodError> {
        self.validate()?;
        let fluid = match self.law {
            DamperLaw::FluidLinear(p) => Some(FluidDamperModel::laminar(&p)),
            DamperLaw::FluidEntrance(p) => Some(FluidDamperModel::entrance(&p)),
            _ => None,
        };
        Ok(Strut { spec: *self, fluid })
    }
}

impl Strut {
    /// Tension f = k_a·δ + f_d \[N\] for elongation δ \[m\] and rate δ̇ [m/s].
    #[inline]
    pub fn tension_n(&self, state: &StrutState, elongation_m: f64, rate_m_s: f64) -> f64 {
        let ka = self.spec.parallel_stiffness_n_per_m;
        ka * elongation_m + self.damper_force_n(state, elongation_m, rate_m_s)
    }

    /// The damper part f_d \[N\].
    #[inline]
    pub fn damper_force_n(&self, state: &StrutState, elongation_m: f64, rate_m_s: f64) -> f64 {
        match self.spec.law {
            DamperLaw::Dashpot { damping_n_s_per_m } => damping_n_s_per_m * rate_m_s,
            DamperLaw::ThreeParameter {
                series_stiffness_n_per_m,
                ..
            } => series_stiffness_n_per_m * (elongation_m - state.dashpot_elongation_m),
            DamperLaw::FluidLinear(_) | DamperLaw::FluidEntrance(_) => match &self.fluid {
                Some(m) => m.force_n(&state.fluid),
                None => 0.0,
            },
        }
    }

    /// Advances the internal state over `dt_s`, with the elongation and its rate taken linear
    /// between their values at the two ends of the step.
    #[inline]
    pub fn advance(
        &self,
        state: &mut StrutState,
        dt_s: f64,
        elongation_start_m: f64,
        elongation_end_m: f64,
        rate_start_m_s: f64,
        rate_end_m_s: f64,
    ) {
        match self.spec.law {
            DamperLaw::Dashpot { .. } => {}
            DamperLaw::ThreeParameter {
                series_stiffness_n_per_m: kb,
                damping_n_s_per_m: c,
            } => {
                // ẏ = a(δ − y), a = k_b/c, δ linear over the step: exact solution.
                let a = kb / c;
                let e = (-a * dt_s).exp();
                let em1 = (-a * dt_s).exp_m1(); // e − 1
                let slope = (elongation_end_m - elongation_start_m) / dt_s;
                // y(h) = e·y0 + (1 − e)·δ0 + slope·(h − (1 − e)/a)
                let y0 = state.dashpot_elongation_m;
                state.dashpot_elongation_m =
                    e * y0 - em1 * elongation_start_m + slope * (dt_s + em1 / a);
            }
            DamperLaw::FluidLinear(_) | DamperLaw::FluidEntrance(_) => {
                if let Some(m) = &self.fluid {
                    m.step(&mut state.fluid, dt_s, rate_start_m_s, rate_end_m_s);
                }
            }
        }
    }
}
