//! The CMG disturbance model (DESIGN.md §5).
//!
//! The rotor spins at Ω(t) about its axis a, which the gimbal turns about g by θ_g(t). With
//! e1, e2 unit vectors perpendicular to a (e2 = a × e1) and the spin angle φ(t) = ∫Ω dt:
//!
//! - static imbalance U_s [kg·m]: F = U_s·Ω²·(cos(φ+φ_s)·e1 + sin(φ+φ_s)·e2), minus the
//!   tangential U_s·Ω̇ term during run-up;
//! - dynamic imbalance U_d [kg·m²]: T = U_d·Ω²·(cos(φ+φ_d)·e1 + sin(φ+φ_d)·e2);
//! - empirical harmonics (Masterson, Miller & Grogan, JSV 2002): amplitude C_i·f_s² at
//!   frequency h_i·f_s (f_s = Ω/2π in Hz), phase h_i·φ + α_i with α_i from the seeded
//!   generator; radial terms rotate in the (e1, e2) plane, axial terms act along a;
//! - band-limited broadband noise: a sum of equally spaced lines of seeded random phase whose
//!   power matches the requested one-sided PSD over the band;
//! - gyroscopic: the rotor momentum h = J_s·Ω·a and its rate relative to the payload,
//!   ḣ_rel = J_s·Ω̇·a + ω_g·g × h; the torque on the housing is −(ω × h + ḣ_rel), applied by the
//!   simulation. The CMG output torque from gimbal motion is therefore −ω_g·g × h.
//!
//! Everything is in the payload frame; torques are about the rotor centre. Assumptions: rigid
//! rotor and gimbal, gimbal inertia neglected, harmonic amplitudes scale with f_s² at all
//! speeds (no structural amplification, which the isolator model supplies).

use std::f64::consts::TAU;

use nalgebra::{Unit, Vector3};

use crate::CmgError;
use crate::rng::SplitMix64;

/// The fastest rotor speed mvis accepts \[rpm\] (ten times the fastest flywheels).
pub const MAX_SPEED_RPM: f64 = 1e6;

/// The largest line amplitude (and broadband RMS) at the top speed a wheel may have [N or
/// N·m], and a sine disturbance's amplitude: far beyond any wheel's (a large CMG's imbalance
/// is tens of N), so that a unit slip is caught and the history, its spectra and fits stay
/// far from overflow.
pub const MAX_LINE_AMPLITUDE: f64 = 1e6;

/// The fastest gimbal rate mvis accepts \[rad/s\] (a hundred times a fast CMG's gimbal).
pub const MAX_GIMBAL_RATE_RAD_S: f64 = 100.0;

/// The rotor's speed against time.
#[derive(Clone, Debug, PartialEq)]
pub enum SpinProfile {
    /// Constant speed \[rpm\].
    Constant {
        /// Ω \[rpm\].
        speed_rpm: f64,
    },
    /// A linear run-up (or run-down) from `from_rpm` to `to_rpm` over `duration_s`, starting at
    /// `start_s`; constant before and after.
    Ramp {
        /// Speed before the ramp \[rpm\].
        from_rpm: f64,
        /// Speed after the ramp \[rpm\].
        to_rpm: f64,
        /// Ramp start \[s\].
        start_s: f64,
        /// Ramp length \[s\].
        duration_s: f64,
    },
}

const RPM: f64 = TAU / 60.0;

impl SpinProfile {
    /// The largest |speed| the profile reaches \[rpm\].
    pub fn top_speed_rpm(&self) -> f64 {
        match *self {
            Self::Constant { speed_rpm } => speed_rpm.abs(),
            Self::Ramp {
                from_rpm, to_rpm, ..
            } => from_rpm.abs().max(to_rpm.abs()),
        }
    }
}

impl SpinProfile {
    /// (φ \[rad\], Ω [rad/s], Ω̇ [rad/s²]) at t.
    pub fn at(&self, t_s: f64) -> (f64, f64, f64) {
        match *self {
            Self::Constant { speed_rpm } => {
                let w = speed_rpm * RPM;
                (w * t_s, w, 0.0)
            }
            Self::Ramp {
                from_rpm,
                to_rpm,
                start_s,
                duration_s,
            } => {
                let (w0, w1) = (from_rpm * RPM, to_rpm * RPM);
                let acc = (w1 - w0) / duration_s;
                if t_s <= start_s {
                    (w0 * t_s, w0, 0.0)
                } else if t_s <= start_s + duration_s {
                    let tau = t_s - start_s;
                    (
                        w0 * start_s + w0 * tau + 0.5 * acc * tau * tau,
                        w0 + acc * tau,
                        acc,
                    )
                } else {
                    let phi_end = w0 * start_s + 0.5 * (w0 + w1) * duration_s;
                    (phi_end + w1 * (t_s - start_s - duration_s), w1, 0.0)
                }
            }
        }
    }

    /// The highest speed reached [rad/s].
    pub fn max_rad_s(&self) -> f64 {
        match *self {
            Self::Constant { speed_rpm } => speed_rpm.abs() * RPM,
            Self::Ramp {
                from_rpm, to_rpm, ..
            } => from_rpm.abs().max(to_rpm.abs()) * RPM,
        }
    }
}

/// The gimbal's rate against time.
#[derive(Clone, Debug, PartialEq)]
pub enum GimbalRate {
    /// Constant rate [rad/s] (0: a fixed gimbal, i.e. a reaction wheel).
    Constant(f64),
    /// Piecewise-linear rate through (t \[s\], rate [rad/s]) points, held outside them.
    Profile(Vec<(f64, f64)>),
}

impl GimbalRate {
    /// Whether the gimbal never turns (a reaction wheel).
    pub fn is_fixed(&self) -> bool {
        match self {
            Self::Constant(r) => *r == 0.0,
            Self::Profile(pts) => pts.iter().all(|(_, r)| *r == 0.0),
        }
    }

    /// (angle increment since t = 0 \[rad\], rate [rad/s]) at t.
    pub fn at(&self, t_s: f64) -> (f64, f64) {
        match self {
            Self::Constant(r) => (r * t_s, *r),
            Self::Profile(pts) => {
                // Integrate the piecewise-linear rate exactly.
                let (t0, r0) = pts[0];
                if t_s <= t0 {
                    return (r0 * t_s, r0);
                }
                let mut angle = r0 * t0;
                for w in pts.windows(2) {
                    let ((ta, ra), (tb, rb)) = (w[0], w[1]);
                    if t_s <= tb {
                        let tau = t_s - ta;
                        let r = ra + (rb - ra) * tau / (tb - ta);
                        return (angle + 0.5 * (ra + r) * tau, r);
                    }
                    angle += 0.5 * (ra + rb) * (tb - ta);
                }
                let (tl, rl) = pts[pts.len() - 1];
                (angle + rl * (t_s - tl), rl)
            }
        }
    }
}

/// What an empirical harmonic excites.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum HarmonicKind {
    /// A force rotating in the rotor plane \[N\].
    RadialForce,
    /// A force along the spin axis \[N\].
    AxialForce,
    /// A torque rotating in the rotor plane [N·m].
    RadialTorque,
}

impl HarmonicKind {
    /// The scenario/CSV name.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::RadialForce => "radial_force",
            Self::AxialForce => "axial_force",
            Self::RadialTorque => "radial_torque",
        }
    }

    /// Parses a scenario/CSV name.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "radial_force" => Some(Self::RadialForce),
            "axial_force" => Some(Self::AxialForce),
            "radial_torque" => Some(Self::RadialTorque),
            _ => None,
        }
    }
}

/// One empirical harmonic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Harmonic {
    /// h_i: frequency as a multiple of the spin rate.
    pub harmonic: f64,
    /// C_i [N/Hz² or N·m/Hz²]: amplitude C_i·f_s².
    pub coefficient: f64,
    /// What it excites.
    pub kind: HarmonicKind,
}

/// Band-limited broadband noise.
#[derive(Clone, Debug, PartialEq)]
pub struct Broadband {
    /// One-sided force PSD per axis [N²/Hz].
    pub force_psd_n2_per_hz: f64,
    /// One-sided torque PSD per axis [N²·m²/Hz].
    pub torque_psd_n2m2_per_hz: f64,
    /// Band \[Hz\].
    pub band_hz: (f64, f64),
    /// Number of lines spanning the band.
    pub lines: usize,
}

/// The disturbance source description (immutable).
#[derive(Clone, Debug, PartialEq)]
pub struct CmgSpec {
    /// Rotor centre, payload frame \[m\].
    pub rotor_center_m: Vector3<f64>,
    /// Spin axis at gimbal angle 0, payload frame (normalised on build).
    pub spin_axis: Vector3<f64>,
    /// J_s [kg·m²].
    pub spin_inertia_kg_m2: f64,
    /// Speed profile.
    pub spin: SpinProfile,
    /// Gimbal axis, payload frame (normalised on build; must be ⟂ to the spin axis).
    pub gimbal_axis: Vector3<f64>,
    /// θ0 \[rad\].
    pub gimbal_initial_angle_rad: f64,
    /// Gimbal rate.
    pub gimbal_rate: GimbalRate,
    /// U_s [kg·m].
    pub static_imbalance_kg_m: f64,
    /// φ_s \[rad\].
    pub static_phase_rad: f64,
    /// U_d [kg·m²].
    pub dynamic_imbalance_kg_m2: f64,
    /// φ_d \[rad\].
    pub dynamic_phase_rad: f64,
    /// Empirical harmonics.
    pub harmonics: Vec<Harmonic>,
    /// Broadband noise.
    pub broadband: Option<Broadband>,
    /// Seed of the phases.
    pub seed: u64,
}

impl CmgSpec {
    /// The HR16-100-class wheel (U_s = 4.8e-6 kg·m, U_d = 1.54e-6 kg·m², 6000 rpm,
    /// J_s = 0.159 kg·m² for 100 N·m·s at 6000 rpm), spinning about z at `rotor_center_m`,
    /// with a fixed gimbal. At 6000 rpm: 1.90 N and 0.61 N·m.
    pub fn hr16_100(rotor_center_m: Vector3<f64>) -> Self {
        Self {
            rotor_center_m,
            spin_axis: Vector3::z(),
            spin_inertia_kg_m2: 100.0 / (6000.0 * RPM),
            spin: SpinProfile::Constant { speed_rpm: 6000.0 },
            gimbal_axis: Vector3::x(),
            gimbal_initial_angle_rad: 0.0,
            gimbal_rate: GimbalRate::Constant(0.0),
            static_imbalance_kg_m: 4.8e-6,
            static_phase_rad: 0.0,
            dynamic_imbalance_kg_m2: 1.54e-6,
            dynamic_phase_rad: 0.0,
            harmonics: Vec::new(),
            broadband: None,
            seed: 1,
        }
    }

    /// A representative small-satellite CMG (not a specific product): J_s = 0.0318 kg·m²
    /// (20 N·m·s at 6000 rpm), U_s = 2.0e-6 kg·m, U_d = 6.0e-7 kg·m², spin about z, gimbal
    /// about x at 0.1 rad/s.
    pub fn cmg_example(rotor_center_m: Vector3<f64>) -> Self {
        Self {
            spin_inertia_kg_m2: 20.0 / (6000.0 * RPM),
            static_imbalance_kg_m: 2.0e-6,
            dynamic_imbalance_kg_m2: 6.0e-7,
            gimbal_rate: GimbalRate::Constant(0.1),
            ..Self::hr16_100(rotor_center_m)
        }
    }

    /// Validates and prepares the model.
    ///
    /// Speeds are bounded by [`MAX_SPEED_RPM`], a physical bound with a wide margin: at
    /// 1e300 rpm the imbalance force U·Ω² overflows.
    pub fn build(&self) -> Result<CmgModel, CmgError> {
        let bad = |field: &'static str, reason: String| Err(CmgError::Invalid { field, reason });
        let finite3 = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        if !finite3(&self.rotor_center_m) {
            return bad("rotor.center_m", "must be finite".into());
        }
        // The norm must be representable too: [0, 0, 1e300] squares to infinity and
        // normalises to NaN.
        let usable = |v: &Vector3<f64>| finite3(v) && v.norm().is_finite() && v.norm() > 1e-150;
        if !usable(&self.spin_axis) {
            return bad(
                "rotor.spin_axis",
                "must be a finite non-zero vector of moderate size (|a| between 1e-150 and 1e150; it is normalised)".into(),
            );
        }
        if !usable(&self.gimbal_axis) {
            return bad(
                "gimbal.axis",
                "must be a finite non-zero vector of moderate size (|a| between 1e-150 and 1e150; it is normalised)".into(),
            );
        }
        let a0 = self.spin_axis.normalize();
        let g = self.gimbal_axis.normalize();
        if a0.dot(&g).abs() > 1e-6 {
            return bad(
                "gimbal.axis",
                format!(
                    "must be perpendicular to rotor.spin_axis (cos = {:.3e})",
                    a0.dot(&g)
                ),
            );
        }
        for (f, v) in [
            ("rotor.spin_inertia_kg_m2", self.spin_inertia_kg_m2),
            ("imbalance.static_kg_m", self.static_imbalance_kg_m),
            ("imbalance.dynamic_kg_m2", self.dynamic_imbalance_kg_m2),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(f, format!("{v} must be finite and non-negative"));
            }
        }
        match &self.spin {
            SpinProfile::Constant { speed_rpm } if !(speed_rpm.abs() <= MAX_SPEED_RPM) => {
                return bad(
                    "rotor.speed_rpm",
                    format!(
                        "{speed_rpm:e} rpm must be finite and within ±{MAX_SPEED_RPM:e} rpm (flywheels spin below about 1e5 rpm)"
                    ),
                );
            }
            SpinProfile::Ramp {
                from_rpm,
                to_rpm,
                start_s,
                duration_s,
            } => {
                if !(from_rpm.abs() <= MAX_SPEED_RPM && to_rpm.abs() <= MAX_SPEED_RPM) {
                    return bad(
                        "rotor.ramp_from_rpm",
                        format!("ramp speeds must be finite and within ±{MAX_SPEED_RPM:e} rpm"),
                    );
                }
                if !(start_s.is_finite() && *start_s >= 0.0) {
                    return bad(
                        "rotor.ramp_start_s",
                        format!("{start_s} must be finite and ≥ 0"),
                    );
                }
                if !(duration_s.is_finite() && *duration_s > 0.0) {
                    return bad(
                        "rotor.ramp_duration_s",
                        format!("{duration_s} must be finite and strictly positive"),
                    );
                }
            }
            _ => {}
        }
        let rate_ok = |r: f64| r.abs() <= MAX_GIMBAL_RATE_RAD_S;
        match &self.gimbal_rate {
            GimbalRate::Constant(r) if !rate_ok(*r) => {
                return bad(
                    "gimbal.rate_deg_s",
                    format!(
                        "{:e} deg/s is beyond ±{:e} deg/s (CMG gimbals turn below a few rad/s)",
                        r.to_degrees(),
                        MAX_GIMBAL_RATE_RAD_S.to_degrees()
                    ),
                );
            }
            GimbalRate::Profile(p) if p.iter().any(|(_, r)| !rate_ok(*r)) => {
                return bad(
                    "gimbal.rate_profile",
                    format!(
                        "rates must be within ±{:e} deg/s (CMG gimbals turn below a few rad/s)",
                        MAX_GIMBAL_RATE_RAD_S.to_degrees()
                    ),
                );
            }
            _ => {}
        }
        if let GimbalRate::Profile(p) = &self.gimbal_rate
            && (p.is_empty()
                || p.windows(2).any(|w| !(w[1].0 > w[0].0))
                || p.iter().any(|(t, _)| !t.is_finite()))
        {
            return bad(
                "gimbal.rate_profile",
                "needs finite [t_s, rate_deg_s] points with strictly increasing times".into(),
            );
        }
        for (i, h) in self.harmonics.iter().enumerate() {
            if !(h.harmonic.is_finite()
                && h.harmonic > 0.0
                && h.coefficient.is_finite()
                && h.coefficient >= 0.0)
            {
                return Err(CmgError::Invalid {
                    field: "harmonic",
                    reason: format!(
                        "entry {i}: harmonic must be > 0 and coefficient ≥ 0 (got h = {}, C = {})",
                        h.harmonic, h.coefficient
                    ),
                });
            }
        }
        let mut rng = SplitMix64::new(self.seed);
        let phases: Vec<f64> = self.harmonics.iter().map(|_| rng.phase()).collect();
        let broadband = match &self.broadband {
            None => None,
            Some(b) => {
                let (f0, f1) = b.band_hz;
                if !(f0.is_finite() && f1.is_finite() && f0 > 0.0 && f1 > f0) {
                    return bad(
                        "broadband.band_hz",
                        format!("[{f0}, {f1}] must satisfy 0 < low < high"),
                    );
                }
                if !(b.lines >= 1 && b.lines <= 100_000) {
                    return bad(
                        "broadband.lines",
                        format!("{} must be in 1..=100000", b.lines),
                    );
                }
                for (f, v) in [
                    ("broadband.force_psd_n2_per_hz", b.force_psd_n2_per_hz),
                    ("broadband.torque_psd_n2m2_per_hz", b.torque_psd_n2m2_per_hz),
                ] {
                    if !(v.is_finite() && v >= 0.0) {
                        return bad(f, format!("{v} must be finite and non-negative"));
                    }
                }
                // Lines at the centres of `lines` equal sub-bands; amplitude √(2·S·Δf) each.
                let df = (f1 - f0) / b.lines as f64;
                let lines = (0..b.lines)
                    .map(|k| {
                        let f = f0 + (k as f64 + 0.5) * df;
                        let ph: [f64; 6] = std::array::from_fn(|_| rng.phase());
                        (TAU * f, ph)
                    })
                    .collect();
                Some(BroadbandLines {
                    lines,
                    force_amplitude_n: (2.0 * b.force_psd_n2_per_hz * df).sqrt(),
                    torque_amplitude_n_m: (2.0 * b.torque_psd_n2m2_per_hz * df).sqrt(),
                })
            }
        };
        // e1 ⟂ a0, deterministic: along g × a0 (g ⟂ a0, so this is a unit vector).
        let e1 = g.cross(&a0).normalize();
        let mut grouped: [Vec<(f64, f64, f64)>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        for (h, alpha) in self.harmonics.iter().zip(&phases) {
            let k = match h.kind {
                HarmonicKind::RadialForce => 0,
                HarmonicKind::AxialForce => 1,
                HarmonicKind::RadialTorque => 2,
            };
            grouped[k].push((h.harmonic, h.coefficient, *alpha));
        }
        let model = CmgModel {
            spec: self.clone(),
            a0,
            e1_0: e1,
            g_cross_a0: g.cross(&a0),
            g_cross_e1_0: g.cross(&e1),
            g: Unit::new_unchecked(g),
            grouped,
            phases,
            broadband,
        };
        // Lines and noise beyond any wheel's: a harmonic coefficient of 1e150 made a 1e154 N
        // line that passed check, then overflowed the run (diverged) or `mvis disturbance`'s
        // fit after its CSVs were written.
        let top = self.spin.max_rad_s();
        if let Some(l) = model
            .lines_at(top)
            .into_iter()
            .find(|l| !(l.amplitude <= MAX_LINE_AMPLITUDE))
        {
            let field = match l.source {
                "static_imbalance" => "imbalance.static_kg_m",
                "dynamic_imbalance" => "imbalance.dynamic_kg_m2",
                _ => "harmonic",
            };
            return bad(
                field,
                format!(
                    "the {} {} line (h = {}) is {:.3e} N or N·m at the top speed, beyond the {MAX_LINE_AMPLITUDE:e} of any wheel (a unit slip?)",
                    l.source,
                    l.kind.as_str(),
                    l.harmonic,
                    l.amplitude
                ),
            );
        }
        if let Some(b) = &self.broadband {
            let band = b.band_hz.1 - b.band_hz.0;
            for (f, psd) in [
                ("broadband.force_psd_n2_per_hz", b.force_psd_n2_per_hz),
                ("broadband.torque_psd_n2m2_per_hz", b.torque_psd_n2m2_per_hz),
            ] {
                let rms = (psd * band).sqrt();
                if !(rms <= MAX_LINE_AMPLITUDE) {
                    return bad(
                        f,
                        format!(
                            "{psd:e} over the {band} Hz band is an RMS of {rms:.3e} N or N·m, beyond the {MAX_LINE_AMPLITUDE:e} of any wheel (a unit slip?)"
                        ),
                    );
                }
            }
        }
        Ok(model)
    }
}

#[derive(Clone, Debug, PartialEq)]
struct BroadbandLines {
    lines: Vec<(f64, [f64; 6])>,
    force_amplitude_n: f64,
    torque_amplitude_n_m: f64,
}

/// The prepared disturbance model: evaluate it at any time (it has no state).
#[derive(Clone, Debug, PartialEq)]
pub struct CmgModel {
    /// The description.
    pub spec: CmgSpec,
    a0: Vector3<f64>,
    e1_0: Vector3<f64>,
    g_cross_a0: Vector3<f64>,
    g_cross_e1_0: Vector3<f64>,
    g: Unit<Vector3<f64>>,
    /// The harmonics grouped by kind: (h, C, α) for radial force, axial force, radial torque.
    grouped: [Vec<(f64, f64, f64)>; 3],
    /// α_i of each harmonic \[rad\].
    pub phases: Vec<f64>,
    broadband: Option<BroadbandLines>,
}

/// The disturbance at one instant, payload frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DisturbanceSample {
    /// Force on the payload at the rotor centre \[N\].
    pub force_n: Vector3<f64>,
    /// Torque on the payload about the rotor centre [N·m] (imbalance, harmonics, noise; the
    /// gyroscopic torque is applied by the simulation from the momentum below).
    pub torque_n_m: Vector3<f64>,
    /// Rotor angular momentum h = J_s·Ω·a [N·m·s].
    pub momentum_n_m_s: Vector3<f64>,
    /// ḣ relative to the payload [N·m].
    pub momentum_rate_n_m: Vector3<f64>,
    /// Ω [rad/s].
    pub spin_rate_rad_s: f64,
    /// φ \[rad\].
    pub spin_angle_rad: f64,
    /// θ_g \[rad\].
    pub gimbal_angle_rad: f64,
    /// Gimbal rate [rad/s].
    pub gimbal_rate_rad_s: f64,
    /// Spin axis a [unit].
    pub spin_axis: Vector3<f64>,
}

/// One expected spectral line of the disturbance at a given spin rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    /// Frequency \[Hz\].
    pub frequency_hz: f64,
    /// What it is.
    pub kind: HarmonicKind,
    /// Amplitude of the rotating (or axial) vector [N or N·m].
    pub amplitude: f64,
    /// h (1 for the imbalances).
    pub harmonic: f64,
    /// `static_imbalance`, `dynamic_imbalance` or `harmonic`.
    pub source: &'static str,
    /// The line's phase offset \[rad\]: φ_s or φ_d of an imbalance, the seeded α_i of a
    /// harmonic (its angle is h·φ + offset). Lines at one frequency combine with it.
    pub phase_rad: f64,
}

impl CmgModel {
    /// The spin axis and in-plane axes at gimbal angle θ_g.
    #[inline]
    pub fn frame(&self, gimbal_angle_rad: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        // Rodrigues about g for vectors ⟂ g: v' = v·cos θ + (g × v)·sin θ.
        let (sn, cs) = crate::fastmath::sin_cos(gimbal_angle_rad);
        let a = self.a0 * cs + self.g_cross_a0 * sn;
        let e1 = self.e1_0 * cs + self.g_cross_e1_0 * sn;
        (a, e1, a.cross(&e1))
    }

    /// The harmonics in grouped order: radial force, axial force, radial torque; (h, C, α).
    pub fn grouped_harmonics(&self) -> impl Iterator<Item = (f64, f64, f64)> + '_ {
        self.grouped.iter().flat_map(|g| g.iter().copied())
    }

    /// [`Self::evaluate`] with the harmonic and imbalance phasors (cos, sin) supplied by the
    /// caller (in [`Self::grouped_harmonics`] order): used by the uniform-grid stepper. The
    /// ramp's Ω̇ terms and broadband noise are not supported here.
    pub fn evaluate_with_phasors(
        &self,
        t_s: f64,
        phasors: &[(f64, f64)],
        imbalance: &[(f64, f64); 2],
    ) -> DisturbanceSample {
        let s = &self.spec;
        let (phi, w, _) = s.spin.at(t_s);
        let (dtheta, gr) = s.gimbal_rate.at(t_s);
        let theta = s.gimbal_initial_angle_rad + dtheta;
        let (a, e1, e2) = self.frame(theta);
        let w2 = w * w;
        let fs2 = (w / TAU).powi(2);
        let mut acc = [(0.0, 0.0); 3];
        let mut i = 0;
        for (g, out) in self.grouped.iter().zip(acc.iter_mut()) {
            for &(_, c, _) in g {
                let (cs, sn) = phasors[i];
                out.0 += c * cs;
                out.1 += c * sn;
                i += 1;
            }
        }
        let (c1, s1) = imbalance[0];
        let (c2, s2) = imbalance[1];
        let us = s.static_imbalance_kg_m * w2;
        let ud = s.dynamic_imbalance_kg_m2 * w2;
        let force =
            (us * c1 + fs2 * acc[0].0) * e1 + (us * s1 + fs2 * acc[0].1) * e2 + fs2 * acc[1].0 * a;
        let torque = (ud * c2 + fs2 * acc[2].0) * e1 + (ud * s2 + fs2 * acc[2].1) * e2;
        let h = s.spin_inertia_kg_m2 * w * a;
        DisturbanceSample {
            force_n: force,
            torque_n_m: torque,
            momentum_n_m_s: h,
            momentum_rate_n_m: gr * self.g.cross(&h),
            spin_rate_rad_s: w,
            spin_angle_rad: phi,
            gimbal_angle_rad: theta,
            gimbal_rate_rad_s: gr,
            spin_axis: a,
        }
    }

    /// The disturbance at time t \[s\].
    pub fn evaluate(&self, t_s: f64) -> DisturbanceSample {
        let s = &self.spec;
        let (phi, w, wdot) = s.spin.at(t_s);
        let (dtheta, gr) = s.gimbal_rate.at(t_s);
        let theta = s.gimbal_initial_angle_rad + dtheta;
        let (a, e1, e2) = self.frame(theta);
        let w2 = w * w;
        let mut force = Vector3::zeros();
        let mut torque = Vector3::zeros();
        if s.static_imbalance_kg_m > 0.0 {
            let (sn, cs) = crate::fastmath::sin_cos(phi + s.static_phase_rad);
            // Reaction of the imbalance's centripetal and tangential acceleration.
            force +=
                s.static_imbalance_kg_m * (w2 * (cs * e1 + sn * e2) - wdot * (-sn * e1 + cs * e2));
        }
        if s.dynamic_imbalance_kg_m2 > 0.0 {
            let (sn, cs) = crate::fastmath::sin_cos(phi + s.dynamic_phase_rad);
            torque += s.dynamic_imbalance_kg_m2
                * (w2 * (cs * e1 + sn * e2) - wdot * (-sn * e1 + cs * e2));
        }
        // Harmonics, grouped by kind: accumulate scalars, combine once.
        let fs2 = (w / TAU).powi(2);
        let sum = |group: &[(f64, f64, f64)]| {
            let (mut c_sum, mut s_sum) = (0.0, 0.0);
            for &(h, c, alpha) in group {
                let (sn, cs) = crate::fastmath::sin_cos(h * phi + alpha);
                c_sum += c * cs;
                s_sum += c * sn;
            }
            (fs2 * c_sum, fs2 * s_sum)
        };
        let (fc, fsn) = sum(&self.grouped[0]);
        let (fa, _) = sum(&self.grouped[1]);
        let (tc, tsn) = sum(&self.grouped[2]);
        force += fc * e1 + fsn * e2 + fa * a;
        torque += tc * e1 + tsn * e2;
        if let Some(b) = &self.broadband {
            let mut f = [0.0; 6];
            for (wl, ph) in &b.lines {
                for k in 0..6 {
                    f[k] += (wl * t_s + ph[k]).cos();
                }
            }
            force += b.force_amplitude_n * Vector3::new(f[0], f[1], f[2]);
            torque += b.torque_amplitude_n_m * Vector3::new(f[3], f[4], f[5]);
        }
        let h = s.spin_inertia_kg_m2 * w * a;
        let hdot = s.spin_inertia_kg_m2 * wdot * a + gr * self.g.cross(&h);
        DisturbanceSample {
            force_n: force,
            torque_n_m: torque,
            momentum_n_m_s: h,
            momentum_rate_n_m: hdot,
            spin_rate_rad_s: w,
            spin_angle_rad: phi,
            gimbal_angle_rad: theta,
            gimbal_rate_rad_s: gr,
            spin_axis: a,
        }
    }

    /// The expected lines at spin rate Ω [rad/s], sorted by frequency.
    pub fn lines_at(&self, spin_rate_rad_s: f64) -> Vec<Line> {
        let s = &self.spec;
        let fs = spin_rate_rad_s.abs() / TAU;
        let w2 = spin_rate_rad_s * spin_rate_rad_s;
        let mut out = Vec::new();
        if s.static_imbalance_kg_m > 0.0 {
            out.push(Line {
                frequency_hz: fs,
                kind: HarmonicKind::RadialForce,
                amplitude: s.static_imbalance_kg_m * w2,
                harmonic: 1.0,
                source: "static_imbalance",
                phase_rad: s.static_phase_rad,
            });
        }
        if s.dynamic_imbalance_kg_m2 > 0.0 {
            out.push(Line {
                frequency_hz: fs,
                kind: HarmonicKind::RadialTorque,
                amplitude: s.dynamic_imbalance_kg_m2 * w2,
                harmonic: 1.0,
                source: "dynamic_imbalance",
                phase_rad: s.dynamic_phase_rad,
            });
        }
        for (h, alpha) in s.harmonics.iter().zip(&self.phases) {
            out.push(Line {
                frequency_hz: h.harmonic * fs,
                kind: h.kind,
                amplitude: h.coefficient * fs * fs,
                harmonic: h.harmonic,
                source: "harmonic",
                phase_rad: *alpha,
            });
        }
        out.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
        out
    }
}

/// Parses an empirical harmonic table: CSV with header `harmonic,coefficient,kind`
/// (coefficient in N/Hz² or N·m/Hz²; kind radial_force | axial_force | radial_torque);
/// `#` starts a comment.
pub fn parse_harmonics_csv(text: &str) -> Result<Vec<Harmonic>, CmgError> {
    let mut out = Vec::new();
    let mut header_seen = false;
    for (n, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let cols: Vec<&str> = line.split(',').map(str::trim).collect();
        if !header_seen {
            if cols != ["harmonic", "coefficient", "kind"] {
                return Err(CmgError::Csv {
                    line: n + 1,
                    reason: format!("expected header `harmonic,coefficient,kind`, found `{line}`"),
                });
            }
            header_seen = true;
            continue;
        }
        if cols.len() != 3 {
            return Err(CmgError::Csv {
                line: n + 1,
                reason: format!("expected 3 columns, found {}", cols.len()),
            });
        }
        let num = |s: &str, what: &str| {
            s.parse::<f64>().map_err(|_| CmgError::Csv {
                line: n + 1,
                reason: format!("{what} `{s}` is not a number"),
            })
        };
        let harmonic = num(cols[0], "harmonic")?;
        let coefficient = num(cols[1], "coefficient")?;
        // Checked here, where the line is known (the model's check named the scenario's
        // disturbance.harmonic entry for a value of this file).
        if !(harmonic.is_finite() && harmonic > 0.0) {
            return Err(CmgError::Csv {
                line: n + 1,
                reason: format!("harmonic `{}` must be a finite number > 0", cols[0]),
            });
        }
        if !(coefficient.is_finite() && coefficient >= 0.0) {
            return Err(CmgError::Csv {
                line: n + 1,
                reason: format!("coefficient `{}` must be a finite number ≥ 0", cols[1]),
            });
        }
        let kind = HarmonicKind::parse(cols[2]).ok_or_else(|| CmgError::Csv {
            line: n + 1,
            reason: format!(
                "kind `{}` is not radial_force, axial_force or radial_torque",
                cols[2]
            ),
        })?;
        out.push(Harmonic {
            harmonic,
            coefficient,
            kind,
        });
    }
    if !header_seen {
        return Err(CmgError::Csv {
            line: 1,
            reason: "empty harmonic table".into(),
        });
    }
    Ok(out)
}
