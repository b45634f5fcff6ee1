//! Oil temperature (DESIGN.md §11): silicone-oil viscosity halves over a few tens of kelvin,
//! so a damper's resistance moves with its thermal environment (−20 to +60 °C in orbit).
//!
//! Andrade's law, T in kelvin:
//!
//! ```text
//! ν(T) = ν_ref · exp(B · (1/T − 1/T_ref)),
//! B = ln(1 − VTC) / (1/372.05 K − 1/310.95 K),
//! ```
//!
//! with the viscosity–temperature coefficient VTC = 1 − ν(98.9 °C)/ν(37.8 °C) of the oil's data
//! sheet (0.6 is typical of PDMS silicone oils: B ≈ 1735 K, ν(−20 °C) ≈ 2.8·ν(25 °C),
//! ν(60 °C) ≈ 0.54·ν(25 °C)). Every laminar resistance is ∝ μ = ρ·ν, so the low-frequency
//! damping c0 = A_P²·R_h follows the same exponential: ln c0 is linear in 1/T with slope B.
//!
//! Limitations: the density and the bulk modulus stay at their reference values; one
//! coefficient B over the whole range (Andrade's two-parameter law).
//!
//! ```
//! use mvis_damper::thermal::OilTemperature;
//! let oil = OilTemperature { temperature_c: -20.0, ..OilTemperature::default() };
//! assert!((oil.viscosity_factor() - 2.8).abs() < 0.1);
//! ```

use crate::DamperError;

/// 0 °C in kelvin.
pub const ZERO_CELSIUS_K: f64 = 273.15;
/// The upper temperature of the VTC definition \[°C\].
pub const VTC_HIGH_C: f64 = 98.9;
/// The lower temperature of the VTC definition \[°C\].
pub const VTC_LOW_C: f64 = 37.8;
/// The default reference temperature, at which `kinematic_viscosity_cst` is given \[°C\].
pub const DEFAULT_REFERENCE_TEMPERATURE_C: f64 = 25.0;
/// The default viscosity–temperature coefficient (typical of PDMS silicone oils).
pub const DEFAULT_VISCOSITY_TEMPERATURE_COEFFICIENT: f64 = 0.6;
/// The smallest ν(T)/ν_ref accepted.
pub const MIN_VISCOSITY_FACTOR: f64 = 1e-3;
/// The largest ν(T)/ν_ref accepted.
pub const MAX_VISCOSITY_FACTOR: f64 = 1e3;
/// Temperatures outside this range \[°C\] are warned about.
pub const PLAUSIBLE_TEMPERATURE_C: (f64, f64) = (-60.0, 150.0);
/// VTCs outside this range are warned about.
pub const PLAUSIBLE_VTC: (f64, f64) = (0.4, 0.9);

/// The oil's temperature and its viscosity law. The scenario keys of `[damper]` and
/// `[strut.damper]`, same names.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OilTemperature {
    /// The oil's temperature \[°C\].
    pub temperature_c: f64,
    /// The temperature at which the damper's `kinematic_viscosity_cst` is given \[°C\].
    pub reference_temperature_c: f64,
    /// VTC = 1 − ν(98.9 °C)/ν(37.8 °C), in (0, 1).
    pub viscosity_temperature_coefficient: f64,
}

impl Default for OilTemperature {
    /// At the default reference temperature, with the default VTC.
    fn default() -> Self {
        Self {
            temperature_c: DEFAULT_REFERENCE_TEMPERATURE_C,
            reference_temperature_c: DEFAULT_REFERENCE_TEMPERATURE_C,
            viscosity_temperature_coefficient: DEFAULT_VISCOSITY_TEMPERATURE_COEFFICIENT,
        }
    }
}

impl OilTemperature {
    /// Checks the temperatures (finite, above absolute zero) and the VTC (finite, in (0, 1)).
    /// The error names the field.
    pub fn validate(&self) -> Result<(), DamperError> {
        for (field, value) in [
            ("reference_temperature_c", self.reference_temperature_c),
            ("temperature_c", self.temperature_c),
        ] {
            if !(value.is_finite() && value > -ZERO_CELSIUS_K) {
                return Err(DamperError::InvalidParameter {
                    field,
                    value,
                    reason: format!(
                        "must be a finite temperature above absolute zero (−{ZERO_CELSIUS_K} °C)"
                    ),
                });
            }
        }
        let vtc = self.viscosity_temperature_coefficient;
        if !(vtc.is_finite() && vtc > 0.0 && vtc < 1.0) {
            return Err(DamperError::InvalidParameter {
                field: "viscosity_temperature_coefficient",
                value: vtc,
                reason: "must be in (0, 1): VTC = 1 − ν(98.9 °C)/ν(37.8 °C) of an oil whose viscosity falls with temperature (silicone oils about 0.5–0.62)".into(),
            });
        }
        // Andrade's exponential extrapolated far from its data (37.8–98.9 °C) runs away: near
        // absolute zero ν is infinite.
        let factor = self.viscosity_factor();
        if !(factor.is_finite() && (MIN_VISCOSITY_FACTOR..=MAX_VISCOSITY_FACTOR).contains(&factor))
        {
            // The key of the temperature that runs away: the reference, where it alone is
            // outside what oils see (a reference just above absolute zero was blamed on
            // temperature_c = 25).
            let plausible =
                |t: f64| (PLAUSIBLE_TEMPERATURE_C.0..=PLAUSIBLE_TEMPERATURE_C.1).contains(&t);
            let (field, value) =
                if plausible(self.temperature_c) && !plausible(self.reference_temperature_c) {
                    ("reference_temperature_c", self.reference_temperature_c)
                } else {
                    ("temperature_c", self.temperature_c)
                };
            return Err(DamperError::InvalidParameter {
                field,
                value,
                reason: format!(
                    "gives ν(T) = {factor:.3e} × its value at reference_temperature_c = {} °C (at temperature_c = {} °C), beyond the {MIN_VISCOSITY_FACTOR:e}–{MAX_VISCOSITY_FACTOR:e} that Andrade's law may be extrapolated to (silicone oils are used between about −60 and +150 °C)",
                    self.reference_temperature_c, self.temperature_c
                ),
            });
        }
        Ok(())
    }

    /// Warnings for a temperature or VTC outside what damper oils see (accepted).
    pub fn plausibility(&self, table: &str) -> Vec<String> {
        let mut w = Vec::new();
        for (field, t) in [
            ("temperature_c", self.temperature_c),
            ("reference_temperature_c", self.reference_temperature_c),
        ] {
            if !(PLAUSIBLE_TEMPERATURE_C.0..=PLAUSIBLE_TEMPERATURE_C.1).contains(&t) {
                w.push(format!(
                    "{table}.{field} = {t} °C is outside {}–{} °C, where silicone damper oils are used (Andrade's law is fitted on 37.8–98.9 °C through the VTC; far outside it the viscosity is an extrapolation)",
                    PLAUSIBLE_TEMPERATURE_C.0, PLAUSIBLE_TEMPERATURE_C.1
                ));
            }
        }
        let vtc = self.viscosity_temperature_coefficient;
        if !(PLAUSIBLE_VTC.0..=PLAUSIBLE_VTC.1).contains(&vtc) {
            w.push(format!(
                "{table}.viscosity_temperature_coefficient = {vtc} is outside {}–{}, unusual for a damper oil (silicone oils about 0.5–0.62, mineral oils higher)",
                PLAUSIBLE_VTC.0, PLAUSIBLE_VTC.1
            ));
        }
        w
    }

    /// Andrade's B \[K\] from the VTC.
    pub fn andrade_b_k(&self) -> f64 {
        let inv = |c: f64| 1.0 / (c + ZERO_CELSIUS_K);
        (1.0 - self.viscosity_temperature_coefficient).ln() / (inv(VTC_HIGH_C) - inv(VTC_LOW_C))
    }

    /// ν(T)/ν_ref = exp(B·(1/T − 1/T_ref)).
    pub fn viscosity_factor(&self) -> f64 {
        let t = self.temperature_c + ZERO_CELSIUS_K;
        let t_ref = self.reference_temperature_c + ZERO_CELSIUS_K;
        (self.andrade_b_k() * (1.0 / t - 1.0 / t_ref)).exp()
    }

    /// The kinematic viscosity at the temperature \[cSt\], from the one at the reference.
    pub fn viscosity_cst(&self, reference_viscosity_cst: f64) -> f64 {
        reference_viscosity_cst * self.viscosity_factor()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DamperParams;

    fn at(temperature_c: f64) -> OilTemperature {
        OilTemperature {
            temperature_c,
            ..OilTemperature::default()
        }
    }

    /// The law against its definition: the VTC it reproduces, ν at the reference unchanged.
    #[test]
    fn the_law_reproduces_its_vtc_and_leaves_the_reference_viscosity_unchanged() {
        for vtc in [0.05, 0.3, 0.6, 0.62, 0.95] {
            let oil = |t: f64| OilTemperature {
                temperature_c: t,
                reference_temperature_c: 25.0,
                viscosity_temperature_coefficient: vtc,
            };
            let reproduced =
                1.0 - oil(VTC_HIGH_C).viscosity_cst(1000.0) / oil(VTC_LOW_C).viscosity_cst(1000.0);
            assert!((reproduced - vtc).abs() < 1e-12, "VTC {vtc}: {reproduced}");
            assert_eq!(oil(25.0).viscosity_cst(1000.0), 1000.0);
        }
    }

    /// DESIGN.md §11's figures for VTC = 0.6: B ≈ 1735 K, 2.8× at −20 °C, 0.54× at +60 °C.
    #[test]
    fn pdms_figures_of_the_design_reference() {
        let b = at(25.0).andrade_b_k();
        assert!((b / 1735.0 - 1.0).abs() < 1e-3, "{b}");
        assert!((at(-20.0).viscosity_factor() / 2.8 - 1.0).abs() < 0.02);
        assert!((at(60.0).viscosity_factor() / 0.54 - 1.0).abs() < 0.02);
        // Colder is more viscous, monotonically.
        let f: Vec<f64> = (-40..=80)
            .step_by(10)
            .map(|t| at(t as f64).viscosity_factor())
            .collect();
        assert!(f.windows(2).all(|w| w[1] < w[0]), "{f:?}");
    }

    /// The damping coefficient's Arrhenius slope: ln c0 against 1/T is a line of slope B
    /// (c0 = A_P²·R_h ∝ μ), read by finite differences of the damper's own c0.
    #[test]
    fn the_damping_coefficient_has_the_arrhenius_slope() {
        let c0 = |t: f64| {
            DamperParams {
                kinematic_viscosity_cst: at(t).viscosity_cst(1000.0),
                ..DamperParams::DEFAULT_DESIGN
            }
            .low_frequency_damping_n_s_per_m()
        };
        let b = at(25.0).andrade_b_k();
        for (t1, t2) in [(-20.0, 0.0), (0.0, 25.0), (25.0, 60.0)] {
            let slope = (c0(t2).ln() - c0(t1).ln())
                / (1.0 / (t2 + ZERO_CELSIUS_K) - 1.0 / (t1 + ZERO_CELSIUS_K));
            assert!(
                (slope / b - 1.0).abs() < 1e-9,
                "{t1}–{t2} °C: {slope} vs {b}"
            );
        }
    }

    #[test]
    fn impossible_temperatures_and_coefficients_are_refused_by_name() {
        let bad = [
            (at(-300.0), "temperature_c"),
            (
                OilTemperature {
                    reference_temperature_c: f64::NAN,
                    ..OilTemperature::default()
                },
                "reference_temperature_c",
            ),
            // Pins a review finding: a reference just above absolute zero was blamed on
            // temperature_c (25 °C); and the reverse stays temperature_c's.
            (
                OilTemperature {
                    reference_temperature_c: -273.149999,
                    ..OilTemperature::default()
                },
                "reference_temperature_c",
            ),
            (at(-273.149999), "temperature_c"),
            (
                OilTemperature {
                    viscosity_temperature_coefficient: 1.0,
                    ..OilTemperature::default()
                },
                "viscosity_temperature_coefficient",
            ),
            (
                OilTemperature {
                    viscosity_temperature_coefficient: 0.0,
                    ..OilTemperature::default()
                },
                "viscosity_temperature_coefficient",
            ),
        ];
        for (oil, field) in bad {
            match oil.validate() {
                Err(DamperError::InvalidParameter { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{oil:?}: {other:?}"),
            }
        }
        // Above absolute zero but beyond the law's reach (ν ×1e303): refused at the
        // temperature; the orbit's range is accepted.
        match at(-273.0).validate() {
            Err(DamperError::InvalidParameter { field, .. }) => assert_eq!(field, "temperature_c"),
            other => panic!("{other:?}"),
        }
        assert!(at(-60.0).validate().is_ok() && at(150.0).validate().is_ok());
    }
}
