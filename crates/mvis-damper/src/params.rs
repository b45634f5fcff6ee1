//! Damper geometry and oil properties, and the quantities derived from them.
//!
//! Field names carry their units, as in the scenario files. Everything is SI except the
//! kinematic viscosity, which oil data sheets quote in centistokes (1 cSt = 1e-6 m²/s); the
//! conversion happens in [`DamperParams::dynamic_viscosity_pa_s`].

use std::f64::consts::PI;

use crate::DamperError;

/// Geometry and oil of a single-tube fluid viscous damper (paper Fig. 1).
///
/// With the `serde` feature this is also the `[damper]` table of scenario files (unknown
/// keys rejected).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct DamperParams {
    /// Piston diameter D \[m\]; the piston area is A_P = πD²/4.
    pub piston_diameter_m: f64,
    /// Chamber length L \[m\]; each chamber holds V0 = A_P·L.
    pub chamber_length_m: f64,
    /// Orifice diameter d \[m\]; the orifice area is A_g = πd²/4.
    pub orifice_diameter_m: f64,
    /// Orifice length L_g \[m\].
    pub orifice_length_m: f64,
    /// Oil density ρ [kg/m³].
    pub density_kg_m3: f64,
    /// Oil kinematic viscosity ν \[cSt\] (1 cSt = 1e-6 m²/s).
    pub kinematic_viscosity_cst: f64,
    /// Oil bulk modulus β \[Pa\].
    pub bulk_modulus_pa: f64,
}

impl DamperParams {
    /// The damper of the shipped example design (`scenarios/default.toml`): a 5 mm piston over
    /// a 39 mm chamber, a 0.93 × 20 mm orifice, 1000 cSt silicone oil, an effective bulk
    /// modulus of 1e8 Pa (oil and bellows); c0 = A_P²·R_h ≈ 400 N·s/m.
    pub const DEFAULT_DESIGN: Self = Self {
        piston_diameter_m: 0.005,
        chamber_length_m: 0.039,
        orifice_diameter_m: 0.00093,
        orifice_length_m: 0.020,
        density_kg_m3: 960.0,
        kinematic_viscosity_cst: 1000.0,
        bulk_modulus_pa: 1.0e8,
    };

    /// The damper of the paper's tables: D = 25 mm, L = 50 mm, d = 2 mm, L_g = 10 mm,
    /// ρ = 903 kg/m³, ν = 200 cSt, β = 100 MPa (Table 4).
    pub const PAPER_TABLE4: Self = Self {
        piston_diameter_m: 0.025,
        chamber_length_m: 0.050,
        orifice_diameter_m: 0.002,
        orifice_length_m: 0.010,
        density_kg_m3: 903.0,
        kinematic_viscosity_cst: 200.0,
        bulk_modulus_pa: 100e6,
    };

    /// Checks that every field is finite and strictly positive, and that the orifice is
    /// narrower than the piston. The error names the field.
    pub fn validate(&self) -> Result<(), DamperError> {
        let fields = [
            ("piston_diameter_m", self.piston_diameter_m),
            ("chamber_length_m", self.chamber_length_m),
            ("orifice_diameter_m", self.orifice_diameter_m),
            ("orifice_length_m", self.orifice_length_m),
            ("density_kg_m3", self.density_kg_m3),
            ("kinematic_viscosity_cst", self.kinematic_viscosity_cst),
            ("bulk_modulus_pa", self.bulk_modulus_pa),
        ];
        for (field, value) in fields {
            if !value.is_finite() {
                return Err(DamperError::InvalidParameter {
                    field,
                    value,
                    reason: "must be a finite number".into(),
                });
            }
            if value <= 0.0 {
                return Err(DamperError::InvalidParameter {
                    field,
                    value,
                    reason: "must be strictly positive".into(),
                });
            }
        }
        let d = self.derived();
        for (name, v) in [
            ("R_h", d.laminar_resistance_pa_s_m3),
            ("K0", d.oil_stiffness_n_per_m),
            ("A1", d.a1_per_s),
            ("A3", d.a3_per_s2),
            ("A1² − 4·A3", d.discriminant_per_s2),
        ] {
            if !(v.is_finite() && (name.starts_with("A1²") || v > 0.0)) {
                return Err(DamperError::InvalidParameter {
                    field: "damper",
                    value: v,
                    reason: format!(
                        "the parameters give {name} = {v}, outside floating-point range; check the units"
                    ),
                });
            }
        }
        if self.orifice_diameter_m >= self.piston_diameter_m {
            return Err(DamperError::InvalidParameter {
                field: "orifice_diameter_m",
                value: self.orifice_diameter_m,
                reason: format!(
                    "must be smaller than piston_diameter_m = {} m",
                    self.piston_diameter_m
                ),
            });
        }
        Ok(())
    }

    /// Piston area A_P = πD²/4 \[m²\].
    pub fn piston_area_m2(&self) -> f64 {
        0.25 * PI * self.piston_diameter_m * self.piston_diameter_m
    }

    /// Orifice area A_g = πd²/4 \[m²\].
    pub fn orifice_area_m2(&self) -> f64 {
        0.25 * PI * self.orifice_diameter_m * self.orifice_diameter_m
    }

    /// Volume of each chamber at rest, V0 = A_P·L \[m³\].
    ///
    /// This is the reading that reproduces the paper's tables (A_P·L/2 does not).
    pub fn chamber_volume_m3(&self) -> f64 {
        self.piston_area_m2() * self.chamber_length_m
    }

    /// Dynamic viscosity μ = ρ·ν [Pa·s], with ν converted from cSt.
    pub fn dynamic_viscosity_pa_s(&self) -> f64 {
        self.density_kg_m3 * self.kinematic_viscosity_cst * 1e-6
    }

    /// Hagen–Poiseuille resistance of the orifice, R_h = 128 μ L_g/(π d⁴) [Pa·s/m³].
    pub fn laminar_resistance_pa_s_m3(&self) -> f64 {
        128.0 * self.dynamic_viscosity_pa_s() * self.orifice_length_m
            / (PI * self.orifice_diameter_m.powi(4))
    }

    /// Chamber compliance gain 2β/V0 [Pa/m³]: the pressure-difference rate per unit of
    /// net volume flow into chamber 1.
    pub fn compliance_gain_pa_per_m3(&self) -> f64 {
        2.0 * self.bulk_modulus_pa / self.chamber_volume_m3()
    }

    /// Orifice inertance gain A_g/(ρ L_g) [m⁴/kg]: the flow acceleration per unit of
    /// pressure difference.
    pub fn inertance_gain_m4_per_kg(&self) -> f64 {
        self.orifice_area_m2() / (self.density_kg_m3 * self.orifice_length_m)
    }

    /// Oil-column stiffness K0 = 2βA_P²/V0 [N/m]: the high-frequency limit of H(s).
    pub fn oil_stiffness_n_per_m(&self) -> f64 {
        self.compliance_gain_pa_per_m3() * self.piston_area_m2().powi(2)
    }

    /// Linear damping coefficient at low frequency, c0 = A_P²·R_h [N·s/m].
    pub fn low_frequency_damping_n_s_per_m(&self) -> f64 {
        self.piston_area_m2().powi(2) * self.laminar_resistance_pa_s_m3()
    }

    /// A1 = R·A_g/(ρ L_g) [1/s] for a given orifice resistance R [Pa·s/m³].
    pub fn a1_per_s(&self, resistance_pa_s_m3: f64) -> f64 {
        resistance_pa_s_m3 * self.inertance_gain_m4_per_kg()
    }

    /// A3 = 2βA_g/(ρ L_g V0) [1/s²].
    pub fn a3_per_s2(&self) -> f64 {
        self.compliance_gain_pa_per_m3() * self.inertance_gain_m4_per_kg()
    }

    /// Ω_F = √A3 [rad/s], the natural frequency of the oil column in the orifice (eq. 7).
    pub fn fluid_natural_frequency_rad_s(&self) -> f64 {
        self.a3_per_s2().sqrt()
    }

    /// All derived quantities of the linear (R = R_h) model, for reports.
    pub fn derived(&self) -> Derived {
        let resistance = self.laminar_resistance_pa_s_m3();
        let a1 = self.a1_per_s(resistance);
        let a3 = self.a3_per_s2();
        Derived {
            piston_area_m2: self.piston_area_m2(),
            orifice_area_m2: self.orifice_area_m2(),
            chamber_volume_m3: self.chamber_volume_m3(),
            dynamic_viscosity_pa_s: self.dynamic_viscosity_pa_s(),
            laminar_resistance_pa_s_m3: resistance,
            oil_stiffness_n_per_m: self.oil_stiffness_n_per_m(),
            low_frequency_damping_n_s_per_m: self.low_frequency_damping_n_s_per_m(),
            a1_per_s: a1,
            a3_per_s2: a3,
            fluid_natural_frequency_rad_s: a3.sqrt(),
            discriminant_per_s2: a1 * a1 - 4.0 * a3,
            root_case: RootCase::classify(a1, a3),
        }
    }
}

/// Derived quantities of the linear model (R = R_h).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Derived {
    /// A_P \[m²\].
    pub piston_area_m2: f64,
    /// A_g \[m²\].
    pub orifice_area_m2: f64,
    /// V0 = A_P·L \[m³\].
    pub chamber_volume_m3: f64,
    /// μ [Pa·s].
    pub dynamic_viscosity_pa_s: f64,
    /// R_h [Pa·s/m³].
    pub laminar_resistance_pa_s_m3: f64,
    /// K0 [N/m].
    pub oil_stiffness_n_per_m: f64,
    /// A_P²R_h [N·s/m].
    pub low_frequency_damping_n_s_per_m: f64,
    /// A1 [1/s].
    pub a1_per_s: f64,
    /// A3 [1/s²].
    pub a3_per_s2: f64,
    /// Ω_F [rad/s].
    pub fluid_natural_frequency_rad_s: f64,
    /// Δ = A1² − 4A3 [1/s²].
    pub discriminant_per_s2: f64,
    /// The sign of Δ.
    pub root_case: RootCase,
}

/// Relative size of |Δ|/A1² below which the two poles are treated as one repeated pole.
///
/// At this threshold the poles differ by 1e-6·A1, so the distinct-root formula would lose
/// about 10 of 16 digits to cancellation; the repeated-root formula is exact to O(1e-12).
pub const REPEATED_ROOT_RELATIVE_TOLERANCE: f64 = 1e-12;

/// The nature of the poles of H(s), i.e. the roots of s² + A1·s + A3 (paper §2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RootCase {
    /// Δ < 0: a complex-conjugate pair; the transient oscillates.
    Complex,
    /// Δ > 0: two distinct real roots; the transient is a sum of two exponentials.
    DistinctReal,
    /// Δ = 0 (within [`REPEATED_ROOT_RELATIVE_TOLERANCE`]): one double root.
    Repeated,
}

impl RootCase {
    /// Classifies the roots of s² + a1·s + a3.
    pub fn classify(a1: f64, a3: f64) -> Self {
        let discriminant = a1 * a1 - 4.0 * a3;
        if discriminant.abs() <= REPEATED_ROOT_RELATIVE_TOLERANCE * a1 * a1 {
            Self::Repeated
        } else if discriminant < 0.0 {
            Self::Complex
        } else {
            Self::DistinctReal
        }
    }

    /// The name used in `summary.json`: `complex`, `distinct_real` or `repeated`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Complex => "complex",
            Self::DistinctReal => "distinct_real",
            Self::Repeated => "repeated",
        }
    }
}

impl std::fmt::Display for RootCase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}
