//! The `[damper]` and `[strut.damper]` tables as written: the damper's geometry and oil
//! ([`DamperParams`], its viscosity given at a reference temperature) and the oil's
//! temperature ([`OilTemperature`], DESIGN.md §11). The model uses the viscosity at the
//! temperature.

use mvis_damper::{DamperError, DamperParams, OilTemperature};
use serde::Deserialize;

/// A damper table. Every [`DamperParams`] key (required), and the temperature keys (optional:
/// absent, the oil is at its reference temperature and `kinematic_viscosity_cst` is used as
/// given). The seven fields repeat [`DamperParams`]' because serde's `flatten` does not work
/// with `deny_unknown_fields`; [`Self::at_reference`] is the one place they meet.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DamperTable {
    /// D \[m\].
    pub piston_diameter_m: f64,
    /// L \[m\].
    pub chamber_length_m: f64,
    /// d \[m\].
    pub orifice_diameter_m: f64,
    /// L_g \[m\].
    pub orifice_length_m: f64,
    /// ρ [kg/m³].
    pub density_kg_m3: f64,
    /// ν at `reference_temperature_c` \[cSt\].
    pub kinematic_viscosity_cst: f64,
    /// β \[Pa\].
    pub bulk_modulus_pa: f64,
    /// The oil's temperature \[°C\] (default: the reference temperature).
    pub temperature_c: Option<f64>,
    /// Where `kinematic_viscosity_cst` is given \[°C\] (default 25).
    pub reference_temperature_c: Option<f64>,
    /// VTC = 1 − ν(98.9 °C)/ν(37.8 °C) (default 0.6, typical of PDMS).
    pub viscosity_temperature_coefficient: Option<f64>,
}

impl DamperTable {
    /// The damper at the reference temperature (the table's own viscosity).
    pub fn at_reference(&self) -> DamperParams {
        DamperParams {
            piston_diameter_m: self.piston_diameter_m,
            chamber_length_m: self.chamber_length_m,
            orifice_diameter_m: self.orifice_diameter_m,
            orifice_length_m: self.orifice_length_m,
            density_kg_m3: self.density_kg_m3,
            kinematic_viscosity_cst: self.kinematic_viscosity_cst,
            bulk_modulus_pa: self.bulk_modulus_pa,
        }
    }

    /// The oil's temperature and law (`None` when no temperature key is given).
    pub fn oil(&self) -> Option<OilTemperature> {
        if self.temperature_c.is_none()
            && self.reference_temperature_c.is_none()
            && self.viscosity_temperature_coefficient.is_none()
        {
            return None;
        }
        let d = OilTemperature::default();
        let reference = self
            .reference_temperature_c
            .unwrap_or(d.reference_temperature_c);
        Some(OilTemperature {
            temperature_c: self.temperature_c.unwrap_or(reference),
            reference_temperature_c: reference,
            viscosity_temperature_coefficient: self
                .viscosity_temperature_coefficient
                .unwrap_or(d.viscosity_temperature_coefficient),
        })
    }

    /// Validates the temperature keys and the damper, and returns the damper with the
    /// viscosity at the oil's temperature. The error names the field.
    pub fn resolve(&self) -> Result<DamperParams, DamperError> {
        let reference = self.at_reference();
        // The typed values first (an error shows what the file says), then the temperature.
        reference.validate()?;
        if let Some(o) = &self.oil() {
            o.validate()?;
        }
        let params = self.at_temperature();
        params.validate()?;
        Ok(params)
    }

    /// Warnings on the table as written: the damper's typed values
    /// ([`crate::damper_scenario::damper_plausibility`]) and the oil's temperature and VTC.
    pub fn plausibility(&self, table: &str) -> Vec<String> {
        let mut w = crate::damper_scenario::damper_plausibility(table, &self.at_reference());
        if let Some(o) = self.oil() {
            w.extend(o.plausibility(table));
        }
        w
    }

    /// The damper at the oil's temperature without validation (for warnings on a table that
    /// [`Self::resolve`] accepted).
    pub fn at_temperature(&self) -> DamperParams {
        let reference = self.at_reference();
        DamperParams {
            kinematic_viscosity_cst: self.oil().map_or(reference.kinematic_viscosity_cst, |o| {
                o.viscosity_cst(reference.kinematic_viscosity_cst)
            }),
            ..reference
        }
    }

    /// "ν = 2.79e3 cSt at −20 °C (1000 cSt at 25 °C, VTC 0.6)", or "ν = 1000 cSt" without a
    /// temperature.
    pub fn describe_viscosity(&self) -> String {
        let p = self.at_temperature();
        match self.oil() {
            None => format!("ν = {} cSt", p.kinematic_viscosity_cst),
            Some(o) => format!(
                "ν = {:.4} cSt at {} °C ({} cSt at {} °C, VTC {}: ×{:.4})",
                p.kinematic_viscosity_cst,
                o.temperature_c,
                self.kinematic_viscosity_cst,
                o.reference_temperature_c,
                o.viscosity_temperature_coefficient,
                o.viscosity_factor()
            ),
        }
    }
}
