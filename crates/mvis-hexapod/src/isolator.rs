//! The isolator: a rigid payload on six struts over a held, moved or free base. The model's
//! root type, which the linear model ([`crate::linear`]), the time domain (`mvis-sim`) and the
//! analyses all take.

use nalgebra::{Matrix3, Matrix6, Vector3};

use crate::{CubicGeometry, DamperLaw, Hexapod, HexapodError, StrutSpec, Wheel};

/// Mass properties of a rigid body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassProperties {
    /// m \[kg\].
    pub mass_kg: f64,
    /// COM in the body frame (= base frame at rest) \[m\].
    pub com_m: Vector3<f64>,
    /// Inertia about the COM, body axes [kg·m²].
    pub inertia_kg_m2: Matrix3<f64>,
}

impl MassProperties {
    /// Checks mass > 0 and inertia symmetric positive definite (triangle inequalities hold
    /// automatically for a physical body and are checked too).
    pub fn validate(&self, what: &'static str) -> Result<(), HexapodError> {
        let bad_field = |field: &'static str, reason: String| HexapodError::InvalidMass {
            what,
            field,
            reason,
        };
        let bad = |reason: String| bad_field("inertia_kg_m2", reason);
        if !(self.mass_kg.is_finite() && self.mass_kg > 0.0) {
            return Err(bad_field(
                "mass_kg",
                format!(
                    "mass {} kg must be finite and strictly positive",
                    self.mass_kg
                ),
            ));
        }
        let com_finite = self.com_m.iter().all(|v| v.is_finite());
        if !com_finite || !self.inertia_kg_m2.iter().all(|v| v.is_finite()) {
            return Err(bad_field(
                if com_finite { "inertia_kg_m2" } else { "com_m" },
                "COM and inertia must be finite".into(),
            ));
        }
        let i = &self.inertia_kg_m2;
        let asym = (i - i.transpose()).abs().max();
        if asym > 1e-9 * i.abs().max() {
            return Err(bad(format!(
                "inertia tensor is not symmetric (asymmetry {asym:e} kg·m²)"
            )));
        }
        let eig = i.symmetric_eigenvalues();
        let min = eig.min();
        if !(min > 0.0) {
            return Err(bad(format!(
                "inertia tensor is not positive definite (principal moments {:?} kg·m²)",
                eig.as_slice()
            )));
        }
        let (a, b, c) = (eig[0], eig[1], eig[2]);
        let tol = 1e-9 * (a + b + c);
        if a + b < c - tol || a + c < b - tol || b + c < a - tol {
            return Err(bad(format!(
                "principal moments {:?} kg·m² violate the triangle inequality",
                eig.as_slice()
            )));
        }
        Ok(())
    }

    /// The 6×6 mass matrix about the COM, diag(m·I, I_com).
    pub fn mass_matrix(&self) -> Matrix6<f64> {
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * self.mass_kg));
        m.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&self.inertia_kg_m2);
        m
    }
}

/// How the base is held.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BaseKind {
    /// Rigidly fixed (force transmissibility).
    Fixed,
    /// Prescribed motion (motion transmissibility).
    Prescribed,
    /// A free body (the spacecraft bus).
    Free(MassProperties),
}

/// Everything the linear model needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Isolator {
    /// Payload.
    pub payload: MassProperties,
    /// Geometry.
    pub hexapod: Hexapod,
    /// The six struts.
    pub struts: [StrutSpec; 6],
    /// Base.
    pub base: BaseKind,
    /// Constant internal angular momentum of the payload (a spinning rotor fixed in the
    /// housing), payload frame [N·m·s]. A flexible wheel carries its own momentum
    /// (J_s·Ω·ŝ, see [`Isolator::wheel`]): do not count it here too.
    pub internal_momentum_n_m_s: Vector3<f64>,
    /// The wheel as a flexible rotor on its bearings inside the payload (`None`: a rigid
    /// rotor, whose momentum is `internal_momentum_n_m_s`). The payload's mass properties
    /// include the rotor at rest.
    pub wheel: Option<MountedWheel>,
}

/// A wheel mounted in the payload: the rotor on its bearings at `center_m`, spinning at
/// `spin_rate_rad_s` about `spin_axis`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MountedWheel {
    /// The rotor and its bearings.
    pub wheel: Wheel,
    /// The rotor centre (the bearings' centre), payload frame \[m\].
    pub center_m: Vector3<f64>,
    /// The spin axis, payload frame (normalised when used).
    pub spin_axis: Vector3<f64>,
    /// Ω about `spin_axis` \[rad/s\].
    pub spin_rate_rad_s: f64,
}

/// Right-handed axes (e1, e2, ŝ) with ŝ along `axis` (normalised): e1 is the frame axis least
/// aligned with ŝ, made perpendicular to it.
pub fn axes_about(axis: &Vector3<f64>) -> [Vector3<f64>; 3] {
    let s = axis.normalize();
    // The payload axis least aligned with ŝ, made perpendicular.
    let pick = if s.x.abs() <= s.y.abs() && s.x.abs() <= s.z.abs() {
        Vector3::x()
    } else if s.y.abs() <= s.z.abs() {
        Vector3::y()
    } else {
        Vector3::z()
    };
    let e1 = (pick - s * s.dot(&pick)).normalize();
    [e1, s.cross(&e1), s]
}

impl MountedWheel {
    /// Rotor axes in the payload frame: (e1, e2, ŝ), right-handed, ŝ along the spin axis.
    pub fn axes(&self) -> [Vector3<f64>; 3] {
        axes_about(&self.spin_axis)
    }

    /// The rotor's momentum J_s·Ω·ŝ, payload frame [N·m·s].
    pub fn momentum_n_m_s(&self) -> Vector3<f64> {
        self.spin_axis.normalize() * (self.wheel.spin_inertia_kg_m2 * self.spin_rate_rad_s)
    }

    /// Checks the wheel, a finite centre, a finite non-zero axis and a finite speed.
    pub fn validate(&self) -> Result<(), HexapodError> {
        self.wheel.validate()?;
        let bad = |field: &'static str, reason: &str| HexapodError::InvalidWheel {
            field,
            reason: reason.into(),
        };
        if !self.center_m.iter().all(|v| v.is_finite()) {
            return Err(bad("center_m", "must be finite"));
        }
        let n = self.spin_axis.norm();
        if !(n.is_finite() && n > 1e-12) {
            return Err(bad("spin_axis", "must be a finite, non-zero vector"));
        }
        if !self.spin_rate_rad_s.is_finite() {
            return Err(bad("spin_rate_rad_s", "must be finite"));
        }
        Ok(())
    }
}

impl Isolator {
    /// Validates all parts.
    pub fn validate(&self) -> Result<(), HexapodError> {
        self.payload.validate("payload")?;
        if let BaseKind::Free(b) = &self.base {
            b.validate("base")?;
        }
        for (i, s) in self.struts.iter().enumerate() {
            s.validate().map_err(|e| e.in_strut(i))?;
        }
        if let Some(w) = &self.wheel {
            w.validate()?;
            self.validate_wheel_mass()?;
        }
        Ok(())
    }

    /// The static stiffness about the payload COM (base fixed): Jᵀ·diag(k_static)·J, where a
    /// strut's static stiffness is k_a (every damper law relaxes at zero frequency), plus the
    /// flexure joints' stiffness ([`crate::joints`]).
    pub fn static_stiffness_about_com(&self) -> Matrix6<f64> {
        let k: [f64; 6] = std::array::from_fn(|i| self.struts[i].parallel_stiffness_n_per_m);
        let joints = self.joint_matrices(6, 6, &Vector3::zeros()).stiffness;
        self.hexapod.stiffness_matrix(&k, &self.payload.com_m)
            + Matrix6::from_fn(|r, c| joints[(r, c)])
    }

    /// The payload's undamped natural frequencies on the struts' static stiffness (base
    /// fixed, no rotor momentum), ascending \[Hz\]: √eig(M⁻¹K)/2π, with K
    /// [`Self::static_stiffness_about_com`] and M the payload's mass matrix. A negative
    /// eigenvalue (a statically unstable payload) reads as a negative frequency.
    pub fn static_natural_frequencies_hz(&self) -> [f64; 6] {
        let m = self.payload.mass_matrix();
        let k = self.static_stiffness_about_com();
        let nan = [f64::NAN; 6];
        let Some(l) = m.cholesky().map(|c| c.l()) else {
            return nan;
        };
        let Some(l_inv) = l.try_inverse() else {
            return nan;
        };
        let a = l_inv * k * l_inv.transpose();
        let a = (a + a.transpose()) * 0.5;
        let mut f: Vec<f64> = a
            .symmetric_eigenvalues()
            .iter()
            .map(|&w2| w2.signum() * w2.abs().sqrt() / std::f64::consts::TAU)
            .collect();
        f.sort_by(f64::total_cmp);
        std::array::from_fn(|i| f[i])
    }

    /// The shipped example design (`scenarios/default.toml`): a 24 kg CMG, its COM slightly off
    /// axis at the cube centre, on the 0.25 m cubic hexapod cut at z = 0.02 and 0.17 m, six
    /// struts of `law` with k_a = 2e4 N/m, on a held base, rotor at rest. The one fixture the
    /// benches and tests share.
    pub fn cmg_example(law: DamperLaw) -> Self {
        let hexapod = CubicGeometry {
            cube_edge_m: 0.25,
            cube_center_height_m: 0.10,
            base_plane_z_m: 0.02,
            top_plane_z_m: 0.17,
        }
        .build()
        .expect("the example geometry is valid");
        Self {
            payload: MassProperties {
                mass_kg: 24.0,
                com_m: Vector3::new(0.002, -0.001, 0.10),
                inertia_kg_m2: Matrix3::new(
                    0.42, 0.008, -0.004, 0.008, 0.45, 0.006, -0.004, 0.006, 0.36,
                ),
            },
            hexapod,
            struts: [StrutSpec {
                joint_bending_stiffness_n_m_per_rad: 0.0,
                joint_torsion_stiffness_n_m_per_rad: 0.0,
                parallel_stiffness_n_per_m: 2e4,
                law,
            }; 6],
            base: BaseKind::Fixed,
            internal_momentum_n_m_s: Vector3::zeros(),
            wheel: None,
        }
    }
}
