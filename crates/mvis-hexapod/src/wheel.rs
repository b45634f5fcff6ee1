//! The wheel as a flexible rotor (DESIGN.md §12): a rigid rotor (mass m_r, transverse inertia
//! J_t about its centre, spin inertia J_s) on bearing springs at its centre: radial k_r on the
//! two translations perpendicular to the spin axis, rocking k_θ on the two tilts, and an
//! optional axial k_z. Its momentum h = J_s·Ω·ŝ tilts with it, so the rocking is gyroscopic.
//!
//! Coordinates relative to the housing, in rotor axes (spin along +z, right-handed with the
//! spin Ω > 0): q = [x, y, (z), θx, θy] \[m, rad\]. With ŝ ≈ (θy, −θx, 1) the angular momentum
//! is J_t·(θ̇x, θ̇y) + J_s·Ω·ŝ, so
//!
//! ```text
//! M·q̈ + (C + G(Ω))·q̇ + K·q = 0,  M = diag(m_r, m_r, (m_r), J_t, J_t),
//! G(Ω) = J_s·Ω·[[0, 1], [−1, 0]] on (θx, θy),  K = diag(k_r, k_r, (k_z), k_θ, k_θ),
//! C = diag(2ζ·√(k·m)) per coordinate (ζ of each bearing mode at zero speed).
//! ```
//!
//! On a rigid housing the rocking splits into the whirl modes
//! ω = (±J_s·Ω + √(J_s²·Ω² + 4·J_t·k_θ)) / (2·J_t) (forward with +: the tilt turns with the
//! spin), while the radial mode stays √(k_r/m_r) whatever the speed.
//!
//! Limitations: the spin about the rotor's own axis is held by the motor (no torsion mode);
//! the bearings are isotropic about the spin axis; the rotor is rigid (no disc modes).

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use crate::HexapodError;

/// The rotor on its bearings. Every field in SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wheel {
    /// Rotor mass m_r \[kg\].
    pub rotor_mass_kg: f64,
    /// Transverse inertia J_t about the rotor centre [kg·m²].
    pub transverse_inertia_kg_m2: f64,
    /// Spin inertia J_s [kg·m²].
    pub spin_inertia_kg_m2: f64,
    /// Radial bearing stiffness k_r, on each of the two translations ⊥ the spin axis \[N/m\].
    pub radial_stiffness_n_per_m: f64,
    /// Rocking stiffness k_θ, on each of the two tilts [N·m/rad].
    pub rocking_stiffness_n_m_per_rad: f64,
    /// Axial stiffness k_z \[N/m\]; `None`: rigid axially (no axial coordinate).
    pub axial_stiffness_n_per_m: Option<f64>,
    /// Damping ratio of each bearing mode at zero speed (on a rigid housing).
    pub damping_ratio: f64,
}

/// The sense of a mode's whirl relative to the spin.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Whirl {
    /// The tilt (or the centre) turns with the spin.
    Forward,
    /// Against the spin.
    Backward,
    /// No definite sense (a translation mode, which the gyroscopic term does not split, or
    /// any mode at rest).
    None,
}

impl Whirl {
    /// `forward`, `backward`, `none`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Forward => "forward",
            Self::Backward => "backward",
            Self::None => "none",
        }
    }
}

/// Which bearing motion a wheel mode is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WheelModeKind {
    /// Radial translation ⊥ the spin axis.
    Lateral,
    /// Axial translation.
    Axial,
    /// Tilt of the spin axis.
    Rocking,
}

impl WheelModeKind {
    /// `lateral`, `axial`, `rocking`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Lateral => "lateral",
            Self::Axial => "axial",
            Self::Rocking => "rocking",
        }
    }
}

/// One mode of the wheel on a rigid housing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WheelMode {
    /// Undamped-equivalent natural frequency |λ|/(2π) \[Hz\].
    pub frequency_hz: f64,
    /// Damping ratio −Re λ/|λ|.
    pub damping_ratio: f64,
    /// What moves.
    pub kind: WheelModeKind,
    /// Its whirl.
    pub whirl: Whirl,
}

/// The matrices of M·q̈ + (C + G)·q̇ + K·q = f in the coordinates of the module docs.
#[derive(Clone, Debug, PartialEq)]
pub struct RotorMatrices {
    /// M.
    pub mass: DMatrix<f64>,
    /// C (bearing damping).
    pub damping: DMatrix<f64>,
    /// G(Ω) (skew).
    pub gyroscopic: DMatrix<f64>,
    /// K.
    pub stiffness: DMatrix<f64>,
    /// Index of θx (θy follows); the translations come first.
    pub tilt_index: usize,
}

/// The lowest bearing mode frequency on a rigid housing a wheel may have \[Hz\].
pub const MIN_BEARING_MODE_HZ: f64 = 0.01;

/// The highest \[Hz\]: above it no practical time step resolves the mode (a 100 kHz mode
/// takes 2e7 steps per second of simulation).
pub const MAX_BEARING_MODE_HZ: f64 = 1e5;

/// A circularity |x·ẏ − y·ẋ| / (ω·(|x|² + |y|²)) above this gives a mode a whirl sense (1 for a
/// circular whirl, 0 for a straight line).
pub const WHIRL_CIRCULARITY: f64 = 0.5;

impl Wheel {
    /// An example rotor, the one fixture the tests and benches share: 3 kg, J_t 0.012 and
    /// J_s 0.02 kg·m², bearing modes on a rigid housing at 300 Hz (radial), 400 Hz (axial)
    /// and 100 Hz (rocking at rest), with `damping_ratio`.
    pub fn example(damping_ratio: f64) -> Self {
        let k = |m: f64, f_hz: f64| m * (std::f64::consts::TAU * f_hz).powi(2);
        Self {
            rotor_mass_kg: 3.0,
            transverse_inertia_kg_m2: 0.012,
            spin_inertia_kg_m2: 0.02,
            radial_stiffness_n_per_m: k(3.0, 300.0),
            rocking_stiffness_n_m_per_rad: k(0.012, 100.0),
            axial_stiffness_n_per_m: Some(k(3.0, 400.0)),
            damping_ratio,
        }
    }

    /// Checks every parameter: masses, inertias and stiffnesses finite and > 0, the damping
    /// ratio finite in [0, 1).
    pub fn validate(&self) -> Result<(), HexapodError> {
        let positive = |field: &'static str, v: f64, unit: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(HexapodError::InvalidWheel {
                    field,
                    reason: format!("{v} {unit} must be finite and strictly positive"),
                })
            }
        };
        positive("rotor_mass_kg", self.rotor_mass_kg, "kg")?;
        positive(
            "transverse_inertia_kg_m2",
            self.transverse_inertia_kg_m2,
            "kg·m²",
        )?;
        positive("spin_inertia_kg_m2", self.spin_inertia_kg_m2, "kg·m²")?;
        positive(
            "radial_stiffness_n_per_m",
            self.radial_stiffness_n_per_m,
            "N/m",
        )?;
        positive(
            "rocking_stiffness_n_m_per_rad",
            self.rocking_stiffness_n_m_per_rad,
            "N·m/rad",
        )?;
        if let Some(k) = self.axial_stiffness_n_per_m {
            positive("axial_stiffness_n_per_m", k, "N/m")?;
        }
        // A rigid rotor's transverse inertia about its centre is J_s/2 plus m·(axial extent)².
        if self.transverse_inertia_kg_m2 < 0.5 * self.spin_inertia_kg_m2 {
            return Err(HexapodError::InvalidWheel {
                field: "transverse_inertia_kg_m2",
                reason: format!(
                    "J_t = {} kg·m² is below half the spin inertia J_s = {} kg·m² (rotor.spin_inertia_kg_m2): no rigid rotor has that (a thin disc has J_t = J_s/2, a longer rotor more)",
                    self.transverse_inertia_kg_m2, self.spin_inertia_kg_m2
                ),
            });
        }
        // The bearing modes on a rigid housing must be modes a time step can resolve and a
        // spectrum can show: between MIN and MAX_BEARING_MODE_HZ.
        let mut modes = vec![
            (
                "radial_stiffness_n_per_m",
                self.radial_stiffness_n_per_m / self.rotor_mass_kg,
            ),
            (
                "rocking_stiffness_n_m_per_rad",
                self.rocking_stiffness_n_m_per_rad / self.transverse_inertia_kg_m2,
            ),
        ];
        if let Some(k) = self.axial_stiffness_n_per_m {
            modes.push(("axial_stiffness_n_per_m", k / self.rotor_mass_kg));
        }
        for (field, w2) in modes {
            let f_hz = w2.sqrt() / std::f64::consts::TAU;
            if !(f_hz.is_finite() && (MIN_BEARING_MODE_HZ..=MAX_BEARING_MODE_HZ).contains(&f_hz)) {
                return Err(HexapodError::InvalidWheel {
                    field,
                    reason: format!(
                        "gives a bearing mode at {f_hz:.4e} Hz (at rest, on a rigid housing), outside {MIN_BEARING_MODE_HZ}–{MAX_BEARING_MODE_HZ:e} Hz: a bearing that stiff is rigid (remove [disturbance.wheel], or the axial key, for a rigid rotor) and one that soft holds nothing; check the units (N/m, N·m/rad) and the rotor's mass and J_t"
                    ),
                });
            }
        }
        if !(self.damping_ratio.is_finite() && (0.0..1.0).contains(&self.damping_ratio)) {
            return Err(HexapodError::InvalidWheel {
                field: "damping_ratio",
                reason: format!(
                    "{} must be finite, at least 0 and below 1 (an underdamped bearing mode)",
                    self.damping_ratio
                ),
            });
        }
        Ok(())
    }

    /// The number of bearing coordinates: 4, or 5 with an axial spring.
    pub fn coordinates(&self) -> usize {
        if self.axial_stiffness_n_per_m.is_some() {
            5
        } else {
            4
        }
    }

    /// M, C, G(Ω) and K at spin rate `spin_rate_rad_s` (Ω, about the spin axis).
    pub fn matrices(&self, spin_rate_rad_s: f64) -> RotorMatrices {
        let n = self.coordinates();
        let t = n - 2;
        let (m, jt) = (self.rotor_mass_kg, self.transverse_inertia_kg_m2);
        let (kr, kt) = (
            self.radial_stiffness_n_per_m,
            self.rocking_stiffness_n_m_per_rad,
        );
        let mut masses = vec![m, m];
        let mut springs = vec![kr, kr];
        if let Some(kz) = self.axial_stiffness_n_per_m {
            masses.push(m);
            springs.push(kz);
        }
        masses.extend([jt, jt]);
        springs.extend([kt, kt]);
        let c: Vec<f64> = masses
            .iter()
            .zip(&springs)
            .map(|(m, k)| 2.0 * self.damping_ratio * (k * m).sqrt())
            .collect();
        let mut g = DMatrix::zeros(n, n);
        let h = self.spin_inertia_kg_m2 * spin_rate_rad_s;
        g[(t, t + 1)] = h;
        g[(t + 1, t)] = -h;
        RotorMatrices {
            mass: DMatrix::from_diagonal(&DVector::from_vec(masses)),
            damping: DMatrix::from_diagonal(&DVector::from_vec(c)),
            gyroscopic: g,
            stiffness: DMatrix::from_diagonal(&DVector::from_vec(springs)),
            tilt_index: t,
        }
    }

    /// The fastest bearing mode on a rigid housing up to the spin rate `top_spin_rad_s`
    /// (radial, axial, or the forward whirl, which rises with speed) \[rad/s\].
    pub fn fastest_mode_rad_s(&self, top_spin_rad_s: f64) -> f64 {
        [
            (self.radial_stiffness_n_per_m / self.rotor_mass_kg).sqrt(),
            self.axial_stiffness_n_per_m
                .map_or(0.0, |k| (k / self.rotor_mass_kg).sqrt()),
            self.whirl_frequencies_rad_s(top_spin_rad_s).1,
        ]
        .into_iter()
        .fold(0.0, f64::max)
    }

    /// The undamped whirl frequencies on a rigid housing, (backward, forward) \[rad/s\]: the
    /// closed form of the module docs.
    pub fn whirl_frequencies_rad_s(&self, spin_rate_rad_s: f64) -> (f64, f64) {
        let (js, jt, k) = (
            self.spin_inertia_kg_m2,
            self.transverse_inertia_kg_m2,
            self.rocking_stiffness_n_m_per_rad,
        );
        let h = js * spin_rate_rad_s.abs();
        let root = (h * h + 4.0 * jt * k).sqrt();
        ((-h + root) / (2.0 * jt), (h + root) / (2.0 * jt))
    }

    /// The modes on a rigid housing at spin rate Ω, ascending in frequency: the eigenvalues
    /// of the first-order form, each mode's kind from its eigenvector's largest energy and its
    /// whirl from the sense in which its (x, y) or (θx, θy) pair turns.
    pub fn modes_on_rigid_housing(
        &self,
        spin_rate_rad_s: f64,
    ) -> Result<Vec<WheelMode>, crate::eigen::EigenError> {
        let mats = self.matrices(spin_rate_rad_s);
        let n = mats.mass.nrows();
        let m_inv = DMatrix::from_diagonal(&mats.mass.diagonal().map(|m| 1.0 / m));
        let mut a = DMatrix::zeros(2 * n, 2 * n);
        a.view_mut((0, n), (n, n)).fill_with_identity();
        a.view_mut((n, 0), (n, n))
            .copy_from(&(-(&m_inv * &mats.stiffness)));
        a.view_mut((n, n), (n, n))
            .copy_from(&(-(&m_inv * (&mats.damping + &mats.gyroscopic))));
        let eig = crate::eigen::eigenvalues(&a)?;
        let mut modes: Vec<WheelMode> = eig
            .values
            .iter()
            .filter(|l| l.im > 0.0)
            .map(|&lambda| {
                let v = crate::modes::eigenvector_of(&a, lambda, &[]);
                classify(&mats, lambda, &v, spin_rate_rad_s)
            })
            .collect();
        modes.sort_by(|x, y| x.frequency_hz.total_cmp(&y.frequency_hz));
        Ok(modes)
    }
}

/// The mode of eigenpair (λ, v) (v over [q; q̇]).
fn classify(
    mats: &RotorMatrices,
    lambda: Complex64,
    v: &DVector<Complex64>,
    spin_rate_rad_s: f64,
) -> WheelMode {
    let n = mats.mass.nrows();
    let t = mats.tilt_index;
    // Potential energy per coordinate picks the kind.
    let energy = |i: usize| mats.stiffness[(i, i)] * v[i].norm_sqr();
    let lateral = energy(0) + energy(1);
    let axial = if n == 5 { energy(2) } else { 0.0 };
    let rocking = energy(t) + energy(t + 1);
    let (kind, (i, j)) = if rocking >= lateral && rocking >= axial {
        (WheelModeKind::Rocking, (t, t + 1))
    } else if lateral >= axial {
        (WheelModeKind::Lateral, (0, 1))
    } else {
        (WheelModeKind::Axial, (2, 2))
    };
    // x·ẏ − y·ẋ averaged over a cycle of Re(v·e^{λt}): ω·(−Im(conj(v_i)·v_j)), positive when
    // the pair turns counter-clockwise about +z, i.e. with a positive spin.
    let sense = -(v[i].conj() * v[j]).im;
    let size = v[i].norm_sqr() + v[j].norm_sqr();
    let spin_sign = spin_rate_rad_s.signum();
    let whirl = if kind == WheelModeKind::Rocking
        && spin_rate_rad_s != 0.0
        && size > 0.0
        && 2.0 * sense.abs() / size > WHIRL_CIRCULARITY
    {
        if sense * spin_sign > 0.0 {
            Whirl::Forward
        } else {
            Whirl::Backward
        }
    } else {
        Whirl::None
    };
    WheelMode {
        frequency_hz: lambda.norm() / std::f64::consts::TAU,
        damping_ratio: -lambda.re / lambda.norm(),
        kind,
        whirl,
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn wheel(damping_ratio: f64) -> Wheel {
        Wheel::example(damping_ratio)
    }

    /// The eigenvalues against the closed form at 10 speeds up to 12000 rpm, both spin
    /// senses: the whirl frequencies to 1e-9 relative (undamped: |λ| is the frequency), the
    /// radial and axial modes independent of speed, the higher rocking mode forward.
    #[test]
    fn whirl_modes_on_a_rigid_housing_follow_the_closed_form() {
        let w = wheel(0.0);
        for i in 0..10 {
            for sign in [1.0, -1.0] {
                let omega = sign * f64::from(i) * 12000.0 / 9.0 * std::f64::consts::TAU / 60.0;
                let modes = w.modes_on_rigid_housing(omega).unwrap();
                assert_eq!(modes.len(), 5, "{modes:?}");
                let (back, fwd) = w.whirl_frequencies_rad_s(omega);
                let rocking: Vec<&WheelMode> = modes
                    .iter()
                    .filter(|m| m.kind == WheelModeKind::Rocking)
                    .collect();
                assert_eq!(rocking.len(), 2);
                let rel = |f_hz: f64, w_rad_s: f64| {
                    (f_hz * std::f64::consts::TAU - w_rad_s).abs() / w_rad_s
                };
                assert!(
                    rel(rocking[0].frequency_hz, back) < 1e-9,
                    "{omega}: {rocking:?}"
                );
                assert!(
                    rel(rocking[1].frequency_hz, fwd) < 1e-9,
                    "{omega}: {rocking:?}"
                );
                if i == 0 {
                    assert!(rocking.iter().all(|m| m.whirl == Whirl::None));
                } else {
                    assert_eq!(rocking[0].whirl, Whirl::Backward, "{omega}");
                    assert_eq!(rocking[1].whirl, Whirl::Forward, "{omega}");
                }
                let lateral_rad_s = (w.radial_stiffness_n_per_m / w.rotor_mass_kg).sqrt();
                let lateral: Vec<&WheelMode> = modes
                    .iter()
                    .filter(|m| m.kind == WheelModeKind::Lateral)
                    .collect();
                assert_eq!(lateral.len(), 2);
                for m in lateral {
                    assert!(rel(m.frequency_hz, lateral_rad_s) < 1e-9, "{m:?}");
                    assert_eq!(m.whirl, Whirl::None);
                }
                let axial: Vec<&WheelMode> = modes
                    .iter()
                    .filter(|m| m.kind == WheelModeKind::Axial)
                    .collect();
                assert_eq!(axial.len(), 1);
                assert!(rel(axial[0].frequency_hz, std::f64::consts::TAU * 400.0) < 1e-9);
            }
        }
    }

    /// At rest the damping ratio of each bearing mode is the one given (the damping is
    /// 2ζ·√(k·m) per coordinate).
    #[test]
    fn each_bearing_mode_has_the_given_damping_ratio_at_rest() {
        let w = wheel(0.02);
        let modes = w.modes_on_rigid_housing(0.0).unwrap();
        assert_eq!(modes.len(), 5);
        for m in &modes {
            assert!((m.damping_ratio - 0.02).abs() < 1e-9, "{m:?}");
        }
        // Without the axial spring there are four.
        let rigid_axially = Wheel {
            axial_stiffness_n_per_m: None,
            ..w
        };
        assert_eq!(
            rigid_axially.modes_on_rigid_housing(100.0).unwrap().len(),
            4
        );
    }

    /// The gyroscopic matrix is skew and scales with the spin: it does no work.
    #[test]
    fn the_gyroscopic_matrix_is_skew_and_proportional_to_the_spin() {
        let w = wheel(0.0);
        let g1 = w.matrices(100.0).gyroscopic;
        let g2 = w.matrices(200.0).gyroscopic;
        assert_eq!(&g1 + g1.transpose(), DMatrix::zeros(5, 5));
        assert_eq!(g1 * 2.0, g2);
        assert_eq!(w.matrices(100.0).gyroscopic[(3, 4)], 0.02 * 100.0);
    }

    #[test]
    fn bad_wheel_parameters_name_their_field() {
        let cases = [
            (
                Wheel {
                    rotor_mass_kg: 0.0,
                    ..wheel(0.0)
                },
                "rotor_mass_kg",
            ),
            (
                Wheel {
                    transverse_inertia_kg_m2: f64::NAN,
                    ..wheel(0.0)
                },
                "transverse_inertia_kg_m2",
            ),
            (
                Wheel {
                    rocking_stiffness_n_m_per_rad: -1.0,
                    ..wheel(0.0)
                },
                "rocking_stiffness_n_m_per_rad",
            ),
            (
                Wheel {
                    axial_stiffness_n_per_m: Some(0.0),
                    ..wheel(0.0)
                },
                "axial_stiffness_n_per_m",
            ),
            (
                Wheel {
                    damping_ratio: 1.0,
                    ..wheel(0.0)
                },
                "damping_ratio",
            ),
            (
                Wheel {
                    damping_ratio: -0.1,
                    ..wheel(0.0)
                },
                "damping_ratio",
            ),
        ];
        for (w, field) in cases {
            match w.validate() {
                Err(HexapodError::InvalidWheel { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{field}: {other:?}"),
            }
        }
        assert!(wheel(0.02).validate().is_ok());
    }
}
