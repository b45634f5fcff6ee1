//! Modes of the linearised isolator and the time-step check derived from them.
//!
//! Every eigenvalue of the state matrix comes from [`crate::eigen::eigenvalues`], which
//! never returns an empty list: it falls back between methods and checks each eigenpair's
//! residual, or fails with an error. An eigenvalue's mode is classified as a rigid-body mode
//! or a strut internal mode by where its energy lives (see [`Mode::rigid_energy_fraction`]):
//! the rigid bodies own 2·n_q states, so the oscillatory eigenvalues whose energy is mostly
//! rigid, then the others by their rigid share, are taken until those states are used (a
//! complex pair counts two, a real pole one). An overdamped rigid-body mode (two real poles)
//! is therefore listed among the rigid modes, with ζ = 1 and its time constant, not among
//! the strut modes.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use crate::LinearModel;
use crate::eigen::{EigenError, balance};

/// Minimum steps per period of the highest rigid-body-coupled mode that a run accepts.
/// Symplectic Euler is stable up to ω·dt = 2 (π steps per period); below 10 steps its
/// frequency error exceeds 1.6 %, which no user wants.
pub const MIN_STEPS_PER_PERIOD: f64 = 10.0;
/// Steps per period used for the recommended dt.
pub const RECOMMENDED_STEPS_PER_PERIOD: f64 = 200.0;

/// How a time step compares with the model's modes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DtCheck {
    /// The highest frequency the explicit rigid-body step must resolve \[Hz\]: |λ|/2π of the
    /// fastest pole in which the rigid bodies carry at least 1 % of the kinetic energy.
    pub highest_frequency_hz: f64,
    /// Steps per period (2π/|λ|) of that pole at the requested dt.
    pub steps_per_period: f64,
    /// The recommended dt (200 steps per period, i.e. 200/2π ≈ 32 steps per time constant
    /// of a real pole) \[s\].
    pub recommended_dt_s: f64,
    /// The time constant 1/|λ| \[s\] when the limiting pole is real (an overdamped motion,
    /// which has no period), `None` when it oscillates.
    pub real_pole_time_constant_s: Option<f64>,
    /// Where the limiting pole is listed: `Some(ζ)` for a strut internal mode (of the
    /// `strut` list, not the six rigid-body modes), `None` for a rigid-body mode.
    pub strut_mode_damping_ratio: Option<f64>,
}

impl DtCheck {
    /// A phrase naming the limiting pole: "the 12.3 Hz mode" or "the real pole with time
    /// constant 1.2e-4 s".
    pub fn limiting_pole(&self) -> String {
        match self.real_pole_time_constant_s {
            Some(tau) => format!("the real pole with time constant {tau:.3e} s"),
            // A strut mode said as such: "the 35.2 Hz mode" named no mode of the rigid-body
            // list (it is a strut mode with ζ = 0.9995).
            None => match self.strut_mode_damping_ratio {
                Some(z) => format!(
                    "the {:.1} Hz strut mode with ζ = {z:.4}",
                    self.highest_frequency_hz
                ),
                None => format!("the {:.1} Hz mode", self.highest_frequency_hz),
            },
        }
    }
}

/// One eigenmode of the linear model.
#[derive(Clone, Debug, PartialEq)]
pub struct Mode {
    /// The eigenvalue λ [1/s] (Im ≥ 0 of a pair).
    pub eigenvalue: Complex64,
    /// Undamped natural frequency |λ|/2π \[Hz\].
    pub frequency_hz: f64,
    /// Damped frequency Im λ/2π \[Hz\].
    pub damped_frequency_hz: f64,
    /// Damping ratio −Re λ/|λ| (1 for a real pole).
    pub damping_ratio: f64,
    /// Rigid-body part of the eigenvector (n_q complex numbers, payload then bus: x y z \[m\],
    /// rx ry rz \[rad\]), scaled so that its largest entry is 1 (magnitude 1, phase 0). A
    /// gyroscopic whirl mode has two rotations of equal magnitude 90° apart.
    pub shape_complex: Vec<Complex64>,
    /// The real part of [`Self::shape_complex`] (the shape at the instant its largest entry
    /// peaks).
    pub shape: Vec<f64>,
    /// Fraction of the kinetic energy in the rigid bodies (the rest in the oil columns): the
    /// dt check uses it (≥ 1 %: the explicit rigid-body step must resolve the pole).
    pub rigid_kinetic_fraction: f64,
    /// Fraction of the mode's energy (kinetic plus potential) in the rigid bodies and the
    /// parallel springs; the rest is stored in the struts' series springs (the oil column's
    /// compressibility, k_b of a three-parameter strut) and the oil's motion. Used to tell
    /// rigid-body modes from strut internal modes.
    pub rigid_energy_fraction: f64,
    /// The number of leading entries of the shape that are the bodies' (6, or 12 with a free
    /// bus); a flexible wheel's bearing coordinates follow.
    pub body_coordinates: usize,
    /// The whirl of a flexible wheel's rotor in this mode ([`LinearModel::whirl`]; `None`
    /// without a wheel).
    pub whirl: crate::Whirl,
}

impl Mode {
    /// Whether the pole is real (no oscillation).
    pub fn is_real(&self) -> bool {
        self.eigenvalue.im.abs() <= 1e-9 * self.eigenvalue.norm()
    }

    /// The time constant 1/|λ| \[s\] of a real pole.
    pub fn time_constant_s(&self) -> Option<f64> {
        (self.is_real() && self.eigenvalue.norm() > 0.0).then(|| 1.0 / self.eigenvalue.norm())
    }

    /// The time for the mode's amplitude to fall by e: 1/(ζ·ω) = 1/|Re λ| \[s\] (infinite for
    /// an undamped mode).
    pub fn decay_time_s(&self) -> f64 {
        let s = -self.eigenvalue.re;
        if s > 0.0 { 1.0 / s } else { f64::INFINITY }
    }
}

/// Modes split into rigid-body modes and strut internal modes.
#[derive(Clone, Debug, PartialEq)]
pub struct Modes {
    /// The rigid-body modes, by frequency.
    pub rigid: Vec<Mode>,
    /// The strut internal modes (fluid columns, relaxation), by frequency.
    pub strut: Vec<Mode>,
    /// The eigenvalue method that converged (`schur`, `hqr`, …).
    pub method: &'static str,
    /// The largest relative residual of the eigenpairs.
    pub max_residual: f64,
}

impl LinearModel {
    /// All eigenvalues of A (see [`crate::eigen::eigenvalues`]: balanced, several methods,
    /// each eigenpair's residual checked).
    pub fn eigenvalues(&self) -> Result<Vec<Complex64>, EigenError> {
        crate::eigen::eigenvalues(&self.a).map(|e| e.values)
    }

    /// The eigenvector for eigenvalue λ by inverse iteration (on the balanced matrix, mapped
    /// back to the original states).
    pub fn eigenvector(&self, lambda: Complex64) -> DVector<Complex64> {
        self.eigenvector_avoiding(lambda, &[])
    }

    /// As [`eigenvector`](Self::eigenvector), kept orthogonal (in the balanced coordinates)
    /// to `found`: eigenvectors already returned for the same repeated eigenvalue. Plain
    /// inverse iteration from one start vector returns the same vector for every copy of a
    /// repeated eigenvalue (the cubic hexapod's three equal translation modes); with the
    /// projection it returns independent vectors spanning the eigenspace.
    pub fn eigenvector_avoiding(
        &self,
        lambda: Complex64,
        found: &[DVector<Complex64>],
    ) -> DVector<Complex64> {
        eigenvector_of(&self.a, lambda, found)
    }

    /// (kinetic fraction, energy fraction) of the rigid bodies in eigenvector `v`.
    fn energy_fractions(&self, v: &DVector<Complex64>) -> (f64, f64) {
        let n_q = self.layout.n_q;
        let quad = |m: &DMatrix<f64>, off: usize| -> f64 {
            let mut e = 0.0;
            for r in 0..n_q {
                for c in 0..n_q {
                    e += (v[off + r].conj() * v[off + c]).re * m[(r, c)];
                }
            }
            e
        };
        // Rigid: kinetic ½q̇ᴴMq̇ (q̇ = λq, the second half of the rigid states) and the
        // parallel springs' potential ½qᴴK_a q.
        let ke_rigid = quad(&self.mass, n_q);
        let pe_rigid = quad(&self.parallel_stiffness, 0);
        let ke_internal: f64 = (0..self.layout.n)
            .map(|k| self.kinetic_weights[k] * v[k].norm_sqr())
            .sum();
        // Series springs: |f_d|²/K_s with the damper force f_d = C_f·x − k_a·δ.
        let mut pe_internal = 0.0;
        for i in 0..6 {
            let ks = self.series_stiffness_n_per_m[i];
            if !(ks.is_finite() && ks > 0.0) {
                continue;
            }
            let mut f = Complex64::new(0.0, 0.0);
            for k in 0..self.layout.n {
                f += v[k] * self.c_tension[(i, k)];
            }
            let mut delta = Complex64::new(0.0, 0.0);
            for k in 0..n_q {
                delta += v[k] * self.elongation_jacobian[(i, k)];
            }
            f -= delta * self.parallel_stiffness_per_strut[i];
            pe_internal += f.norm_sqr() / ks;
        }
        let frac = |a: f64, b: f64| if a + b > 0.0 { a / (a + b) } else { 0.0 };
        (
            frac(ke_rigid, ke_internal),
            frac(ke_rigid + pe_rigid, ke_internal + pe_internal),
        )
    }

    /// Modes: rigid-body modes and strut internal modes, classified by where their energy
    /// lives (module docs). Fails only if no eigenvalue method converges.
    ///
    /// A free base adds rigid-body motions of the whole system: eigenvalues at zero (double,
    /// numerically split by ~√ε). They are reported as zero-frequency modes with shapes from
    /// the null space of the strut Jacobian (motions that stretch no strut).
    pub fn modes(&self) -> Result<Modes, EigenError> {
        self.modes_with(&crate::eigen::eigenvalues(&self.a)?)
    }

    /// As [`Self::modes`], from A's eigenvalues already found by
    /// [`crate::eigen::eigenvalues`] (so that a caller that also needs them, for a modal
    /// FRF, decomposes A once).
    pub fn modes_with(&self, eig: &crate::eigen::Eigenvalues) -> Result<Modes, EigenError> {
        let n_q = self.layout.n_q;
        let body_coordinates = self.wheel.map_or(n_q, |w| w.offset);
        let eigenvalues = eig.values.clone();
        let scale = eigenvalues.iter().map(|l| l.norm()).fold(0.0, f64::max);
        let zero_tol = 1e-6 * scale;
        let n_zero = eigenvalues.iter().filter(|l| l.norm() <= zero_tol).count();
        let mut zero_modes = Vec::new();
        // Rigid motions that no strut resists statically: the null space of the static
        // stiffness Jᵀ·diag(k_parallel)·J. Only those are zero-frequency modes; eigenvalues
        // that are merely small (a very soft strut's relaxation pole −k_h/c, e.g. with a
        // bulk modulus of 500 Pa) are ordinary poles, classified below. (Taking the
        // smallest directions of JᵀJ for them invented three 0 Hz rigid modes and pushed
        // three real ones into the strut list.)
        let null_directions = {
            let j = &self.elongation_jacobian;
            let kd = DMatrix::from_diagonal(&DVector::from_iterator(
                j.nrows(),
                (0..j.nrows()).map(|i| {
                    self.parallel_stiffness_per_strut
                        .get(i)
                        .copied()
                        .unwrap_or(0.0)
                }),
            ));
            let k = j.transpose() * kd * j;
            let eig = k.symmetric_eigen();
            let kmax = eig.eigenvalues.iter().map(|e| e.abs()).fold(0.0, f64::max);
            let mut idx: Vec<usize> = (0..n_q)
                .filter(|&r| eig.eigenvalues[r].abs() <= 1e-9 * kmax || kmax == 0.0)
                .collect();
            idx.sort_by(|a, b| eig.eigenvalues[*a].total_cmp(&eig.eigenvalues[*b]));
            (idx, eig.eigenvectors)
        };
        let n_zero = n_zero.min(2 * null_directions.0.len());
        if n_zero >= 2 {
            let (idx, vectors) = &null_directions;
            for &k in idx.iter().take(n_zero / 2) {
                let v = vectors.column(k);
                let (imax, _) = (0..n_q)
                    .map(|r| (r, v[r].abs()))
                    .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
                let pivot = v[imax];
                let shape: Vec<f64> = (0..n_q).map(|r| v[r] / pivot).collect();
                zero_modes.push(Mode {
                    eigenvalue: Complex64::new(0.0, 0.0),
                    frequency_hz: 0.0,
                    damped_frequency_hz: 0.0,
                    damping_ratio: 0.0,
                    shape_complex: shape.iter().map(|s| Complex64::new(*s, 0.0)).collect(),
                    shape,
                    rigid_kinetic_fraction: 1.0,
                    rigid_energy_fraction: 1.0,
                    body_coordinates,
                    whirl: crate::Whirl::None,
                });
            }
        }
        let mut candidates = Vec::new();
        // Eigenvectors found so far, to keep the copies of a repeated eigenvalue independent.
        let mut found: Vec<(Complex64, DVector<Complex64>)> = Vec::new();
        for lambda in eigenvalues {
            if lambda.im < -1e-9 * lambda.norm() {
                continue; // the conjugate of a pair already listed
            }
            if n_zero >= 2 && lambda.norm() <= zero_tol {
                continue; // reported as a zero-frequency rigid motion
            }
            let lambda = if lambda.im.abs() <= 1e-9 * lambda.norm() {
                Complex64::new(lambda.re, 0.0)
            } else {
                lambda
            };
            let same: Vec<DVector<Complex64>> = found
                .iter()
                .filter(|(l, _)| (l - lambda).norm() <= 1e-6 * lambda.norm().max(1e-300))
                .map(|(_, v)| v.clone())
                .collect();
            let v = self.eigenvector_avoiding(lambda, &same);
            found.push((lambda, v.clone()));
            let (kinetic, energy) = self.energy_fractions(&v);
            // Shape: the q part, aligned to its largest component.
            let (imax, _) = (0..n_q)
                .map(|k| (k, v[k].norm()))
                .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
            let pivot = v[imax];
            let shape_complex: Vec<Complex64> = (0..n_q)
                .map(|k| {
                    if pivot.norm() > 0.0 {
                        v[k] / pivot
                    } else {
                        Complex64::new(0.0, 0.0)
                    }
                })
                .collect();
            let w = lambda.norm();
            candidates.push(Mode {
                eigenvalue: lambda,
                frequency_hz: w / std::f64::consts::TAU,
                damped_frequency_hz: lambda.im.abs() / std::f64::consts::TAU,
                damping_ratio: if w > 0.0 { -lambda.re / w } else { 0.0 },
                shape: shape_complex.iter().map(|z| z.re).collect(),
                shape_complex,
                rigid_kinetic_fraction: kinetic,
                rigid_energy_fraction: energy,
                body_coordinates,
                whirl: if lambda.im > 0.0 {
                    self.whirl(&v)
                } else {
                    crate::Whirl::None
                },
            });
        }
        // The rigid bodies own 2·n_q states (less the zero-frequency motions): take first
        // the oscillatory pairs whose energy is mostly rigid, then any eigenvalue by its
        // rigid energy share, until those states are used (a complex pair counts two, a real
        // pole one). A strut's relaxation pole can carry much of the payload's motion (the
        // creep on the parallel spring) yet is not a rigid-body mode while six oscillatory
        // ones exist; an overdamped rigid-body mode, whose two real poles have no
        // oscillatory competitor, takes its two states.
        let class = |m: &Mode| u8::from(m.is_real() || m.rigid_energy_fraction < 0.5);
        candidates.sort_by(|a, b| {
            class(a)
                .cmp(&class(b))
                .then(b.rigid_energy_fraction.total_cmp(&a.rigid_energy_fraction))
                .then(a.frequency_hz.total_cmp(&b.frequency_hz))
        });
        let mut budget = (2 * n_q).saturating_sub(2 * zero_modes.len());
        let mut rigid = zero_modes;
        let mut strut = Vec::new();
        for m in candidates {
            let cost = if m.is_real() { 1 } else { 2 };
            if cost <= budget {
                budget -= cost;
                rigid.push(m);
            } else {
                strut.push(m);
            }
        }
        rigid.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
        strut.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
        Ok(Modes {
            rigid,
            strut,
            method: eig.method,
            max_residual: eig.max_residual,
        })
    }

    /// Compares a time step with the modes.
    pub fn dt_check(&self, dt_s: f64) -> Result<DtCheck, EigenError> {
        let modes = self.modes()?;
        Ok(self.dt_check_with(&modes, dt_s))
    }

    /// [`Self::dt_check`] with modes already computed.
    pub fn dt_check_with(&self, modes: &Modes, dt_s: f64) -> DtCheck {
        let limiting = self.limiting_pole(modes, 0.01);
        let (w, tau) = match limiting {
            Some(m) => (m.eigenvalue.norm(), m.time_constant_s()),
            None => (0.0, None),
        };
        let strut_mode_damping_ratio = limiting
            .filter(|m| modes.strut.iter().any(|s| std::ptr::eq(s, *m)))
            .map(|m| m.damping_ratio);
        let f = w / std::f64::consts::TAU;
        DtCheck {
            highest_frequency_hz: f,
            steps_per_period: if f > 0.0 {
                1.0 / (f * dt_s)
            } else {
                f64::INFINITY
            },
            recommended_dt_s: if f > 0.0 {
                1.0 / (f * RECOMMENDED_STEPS_PER_PERIOD)
            } else {
                1e-3
            },
            real_pole_time_constant_s: tau,
            strut_mode_damping_ratio,
        }
    }

    /// The fastest pole in which the rigid bodies carry at least `min_fraction` of the
    /// kinetic energy: the pole an explicit rigid-body step must resolve.
    pub fn limiting_pole<'m>(&self, modes: &'m Modes, min_fraction: f64) -> Option<&'m Mode> {
        modes
            .rigid
            .iter()
            .chain(modes.strut.iter())
            .filter(|m| m.rigid_kinetic_fraction >= min_fraction)
            .max_by(|a, b| a.eigenvalue.norm().total_cmp(&b.eigenvalue.norm()))
    }

    /// |λ| [rad/s] of [`Self::limiting_pole`] (0 without one).
    pub fn highest_rigid_frequency_rad_s(&self, modes: &Modes, min_fraction: f64) -> f64 {
        self.limiting_pole(modes, min_fraction)
            .map_or(0.0, |m| m.eigenvalue.norm())
    }
}

/// The eigenvector of `a` for its eigenvalue λ by inverse iteration on the balanced matrix,
/// mapped back to the original coordinates, kept orthogonal (in the balanced coordinates) to
/// `found` (see [`LinearModel::eigenvector_avoiding`]); unit norm.
pub fn eigenvector_of(
    a: &DMatrix<f64>,
    lambda: Complex64,
    found: &[DVector<Complex64>],
) -> DVector<Complex64> {
    let n = a.nrows();
    let (balanced, scale) = balance(a);
    let shift = lambda + Complex64::new(1e-10, 1e-10) * lambda.norm().max(1.0);
    let m = DMatrix::from_fn(n, n, |r, c| {
        Complex64::new(balanced[(r, c)], 0.0)
            - if r == c {
                shift
            } else {
                Complex64::new(0.0, 0.0)
            }
    });
    let lu = m.lu();
    // The found vectors in balanced coordinates (D⁻¹·u), normalised.
    let avoid: Vec<DVector<Complex64>> = found
        .iter()
        .map(|u| {
            let w = DVector::from_fn(n, |k, _| u[k] / Complex64::new(scale[k], 0.0));
            let norm = w.norm();
            w / Complex64::new(norm, 0.0)
        })
        .collect();
    let project = |v: &mut DVector<Complex64>| {
        for u in &avoid {
            let c = u.dotc(v);
            *v -= u * c;
        }
    };
    let mut v = DVector::from_fn(n, |i, _| Complex64::new(1.0 + 0.1 * i as f64, 0.3));
    project(&mut v);
    for _ in 0..3 {
        if let Some(mut x) = lu.solve(&v) {
            project(&mut x);
            let norm = x.norm();
            if norm > 0.0 && norm.is_finite() {
                v = x / Complex64::new(norm, 0.0);
            }
        }
    }
    // Balanced A = D⁻¹·A·D, so an eigenvector of A is D·v.
    for (k, s) in scale.iter().enumerate() {
        v[k] *= Complex64::new(*s, 0.0);
    }
    let norm = v.norm();
    v / Complex64::new(norm, 0.0)
}
