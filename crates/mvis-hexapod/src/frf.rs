//! Frequency responses of the linear model: (jωI − A)⁻¹ against a wrench at a point or a
//! prescribed base motion, and the transmissibilities built on them.

use nalgebra::{DMatrix, DVector, Vector3};
use num_complex::Complex64;

use crate::LinearModel;
use crate::geometry::skew;

/// Input-to-output maps of the linear model at one frequency.
impl LinearModel {
    /// (jωI − A)⁻¹·B for a real input matrix B (n×m).
    pub fn solve_at(&self, omega_rad_s: f64, b: &DMatrix<f64>) -> Option<DMatrix<Complex64>> {
        let n = self.layout.n;
        let m = DMatrix::from_fn(n, n, |r, c| {
            let d = if r == c {
                Complex64::new(0.0, omega_rad_s)
            } else {
                Complex64::new(0.0, 0.0)
            };
            d - Complex64::new(self.a[(r, c)], 0.0)
        });
        let rhs = b.map(|v| Complex64::new(v, 0.0));
        m.lu().solve(&rhs)
    }

    /// Maps a wrench [F; M_P] at point P (payload frame) to the generalised force
    /// [F; M_c] at the COM: M_c = M_P + (P − c) × F.
    pub fn wrench_at_point_to_com(&self, point_m: &Vector3<f64>) -> DMatrix<f64> {
        let mut s = DMatrix::identity(6, 6);
        s.view_mut((3, 0), (3, 3))
            .copy_from(&skew(&(point_m - self.payload_com_m)));
        s
    }

    /// Maps the payload's rigid coordinates [δc; θ] to its motion at point P:
    /// [δc + θ × (P − c); θ].
    pub fn motion_at_point(&self, point_m: &Vector3<f64>) -> DMatrix<f64> {
        let mut o = DMatrix::identity(6, 6);
        o.view_mut((0, 3), (3, 3))
            .copy_from(&(-skew(&(point_m - self.payload_com_m))));
        o
    }

    /// Force transmissibility T_F(jω) (6×6): base reaction wrench about the base origin per
    /// unit disturbance wrench at `point_m`; axes fx fy fz mx my mz. Fixed base.
    pub fn force_transmissibility(
        &self,
        omega_rad_s: f64,
        point_m: &Vector3<f64>,
    ) -> Option<DMatrix<Complex64>> {
        let (b, out) = self.force_maps(point_m);
        let x = self.solve_at(omega_rad_s, &b)?;
        Some(out.map(|v| Complex64::new(v, 0.0)) * x)
    }

    /// The force transmissibility's input map B_w·S (n×6, a wrench at `point_m`) and output
    /// map J_b0ᵀ·C_f (6×n, the base reaction wrench about the base origin).
    pub fn force_maps(&self, point_m: &Vector3<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
        let b = &self.b_wrench * self.wrench_at_point_to_com(point_m);
        let jt = DMatrix::from_fn(6, 6, |r, c| self.base_jacobian_origin[(c, r)]);
        (b, jt * &self.c_tension + &self.joint_base_reaction)
    }

    /// The input map (n×6) of a wrench [F; T] acting on the rotor at its centre, payload
    /// axes: the imbalances' and harmonics' wrench. With a flexible wheel F does work on the
    /// rotor centre's absolute displacement (the payload's motion there plus the bearing
    /// translations) and T on the rotor's absolute rotation (the payload's plus the bearing
    /// tilts), so the housing feels them only through the bearings; the generalised force is
    /// then divided by the mass matrix. Without a wheel the rotor is rigid in the housing and
    /// this is the payload wrench at `center_m` (with a wheel its own centre is used). A stiff
    /// wheel gives the rigid rotor's map. `None` if the mass matrix is not positive definite
    /// (never for a model that [`crate::Isolator::linearise`] built).
    pub fn rotor_wrench_map(&self, center_m: &Vector3<f64>) -> Option<DMatrix<f64>> {
        let Some(w) = &self.wheel else {
            return Some(&self.b_wrench * self.wrench_at_point_to_com(center_m));
        };
        let n_q = self.layout.n_q;
        let mut q = DMatrix::zeros(n_q, 6);
        q.view_mut((0, 0), (3, 3)).fill_with_identity();
        q.view_mut((3, 0), (3, 3)).copy_from(&skew(&w.arm_m));
        q.view_mut((3, 3), (3, 3)).fill_with_identity();
        for k in 0..w.translations {
            for i in 0..3 {
                q[(w.offset + k, i)] = w.axes[k][i];
            }
        }
        for k in 0..2 {
            for i in 0..3 {
                q[(w.offset + w.translations + k, 3 + i)] = w.axes[k][i];
            }
        }
        let accel = self.mass.clone().cholesky()?.solve(&q);
        let mut b = DMatrix::zeros(self.layout.n, 6);
        b.view_mut((n_q, 0), (n_q, 6)).copy_from(&accel);
        Some(b)
    }

    /// T(jω) (6×6) from a wrench on the rotor at its centre ([`Self::rotor_wrench_map`]) to
    /// the base reaction wrench about the base origin. Fixed base.
    pub fn rotor_force_transmissibility(
        &self,
        omega_rad_s: f64,
        center_m: &Vector3<f64>,
    ) -> Option<DMatrix<Complex64>> {
        let (_, out) = self.force_maps(center_m);
        let x = self.solve_at(omega_rad_s, &self.rotor_wrench_map(center_m)?)?;
        Some(out.map(|v| Complex64::new(v, 0.0)) * x)
    }

    /// The prescribed-base input maps for q_b and q̇_b (n×6 each).
    pub fn base_input_maps(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = self.layout.n;
        (
            self.b_base.view((0, 0), (n, 6)).clone_owned(),
            self.b_base.view((0, 6), (n, 6)).clone_owned(),
        )
    }

    /// The motion transmissibility's output map (6×n): the payload's motion at `point_m`
    /// from the state (its rigid coordinates through [`Self::motion_at_point`]).
    pub fn motion_output_map(&self, point_m: &Vector3<f64>) -> DMatrix<f64> {
        let mut c = DMatrix::zeros(6, self.layout.n);
        c.view_mut((0, 0), (6, 6))
            .copy_from(&self.motion_at_point(point_m));
        c
    }

    /// Motion transmissibility T_X(jω) (6×6): payload motion at `point_m` per unit base
    /// motion at the base origin; axes x y z rx ry rz. Prescribed base.
    pub fn motion_transmissibility(
        &self,
        omega_rad_s: f64,
        point_m: &Vector3<f64>,
    ) -> Option<DMatrix<Complex64>> {
        let n_q = self.layout.n_q;
        let x = self.base_state_response(omega_rad_s)?;
        let o = self
            .motion_at_point(point_m)
            .map(|v| Complex64::new(v, 0.0));
        Some(o * x.view((0, 0), (6.min(n_q), 6)).clone_owned())
    }

    /// The full state response (jωI − A)⁻¹·B_w·S for a wrench at `point_m` (n×6), used for
    /// warm starts and strut-level quantities.
    pub fn wrench_state_response(
        &self,
        omega_rad_s: f64,
        point_m: &Vector3<f64>,
    ) -> Option<DMatrix<Complex64>> {
        let b = &self.b_wrench * self.wrench_at_point_to_com(point_m);
        self.solve_at(omega_rad_s, &b)
    }

    /// The full state response to prescribed base motion (n×6).
    pub fn base_state_response(&self, omega_rad_s: f64) -> Option<DMatrix<Complex64>> {
        // Base input [q_b; q̇_b] = [I; jω·I]·q_b.
        let (bp, bv) = self.base_input_maps();
        let xp = self.solve_at(omega_rad_s, &bp)?;
        let xv = self.solve_at(omega_rad_s, &bv)?;
        Some(xp + xv * Complex64::new(0.0, omega_rad_s))
    }
}

/// How an [`Frf`] evaluates its frequency response.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrfMethod {
    /// Modal superposition T(jω) = Σ_k (P_k + jω·Q_k)/(jω − λ_k): O(n·36) per frequency.
    Modal,
    /// One elimination on the Hessenberg form H = Zᵀ·A·Z per frequency: O(n²·6). Used when
    /// the eigenvector basis is ill-conditioned (a defective or nearly defective A) or the
    /// modal sum disagrees with it at the check frequencies.
    Hessenberg,
}

/// Largest accepted condition number ‖V‖_F·‖V⁻¹‖_F of the (column-normalised) eigenvector
/// basis for the modal FRF; above it the Hessenberg solve is used.
pub const MODAL_CONDITION_LIMIT: f64 = 1e8;
/// Largest accepted relative difference between the modal and the Hessenberg FRF at the
/// check frequencies (relative to the largest entry there).
pub const MODAL_CHECK_TOLERANCE: f64 = 1e-8;

/// A 6×6 frequency response T(jω) = C·(jωI − A)⁻¹·(B_p + jω·B_v) prepared once for many
/// frequencies: by modal superposition when the eigenvector basis is well conditioned, by a
/// Hessenberg solve otherwise. Both forms are always built, so either can be evaluated (the
/// modal one is checked against the Hessenberg one at three frequencies when it is built).
#[derive(Clone, Debug)]
pub struct Frf {
    method: FrfMethod,
    /// The modal terms: one per conjugate pair (its pole with Im λ > 0) and one per real or
    /// unpaired pole.
    terms: Vec<ModalTerm>,
    condition: f64,
    h: DMatrix<f64>,
    zt_bp: DMatrix<f64>,
    zt_bv: Option<DMatrix<f64>>,
    c_z: DMatrix<f64>,
}

impl Frf {
    /// Prepares C·(jωI − A)⁻¹·(B_p + jω·B_v) for a 6-row C and 6-column B's.
    pub fn new(
        a: &DMatrix<f64>,
        b_p: &DMatrix<f64>,
        b_v: Option<&DMatrix<f64>>,
        c: &DMatrix<f64>,
    ) -> Self {
        Self::with_poles(a, b_p, b_v, c, None)
    }

    /// As [`Self::new`], with A's eigenvalues already known (all n, conjugate pairs exact,
    /// as [`crate::eigen::eigenvalues`] gives them): the modal form then skips its own
    /// Schur decomposition. Wrong poles cannot pass unnoticed: the modal form is checked
    /// against the Hessenberg solve either way.
    pub fn with_poles(
        a: &DMatrix<f64>,
        b_p: &DMatrix<f64>,
        b_v: Option<&DMatrix<f64>>,
        c: &DMatrix<f64>,
        poles: Option<&[Complex64]>,
    ) -> Self {
        // On the balanced matrix A_b = D⁻¹·A·D (T = C·D·(jωI − A_b)⁻¹·D⁻¹·B): the
        // orthogonal reduction is accurate relative to ‖A‖, and unbalanced, the fluid
        // struts' Pa and m³/s entries swamp the rigid bodies' (errors of order 1 were seen).
        let (balanced, scale) = crate::eigen::balance(a);
        let d_inv_b =
            |b: &DMatrix<f64>| DMatrix::from_fn(b.nrows(), b.ncols(), |r, j| b[(r, j)] / scale[r]);
        let c_d = DMatrix::from_fn(c.nrows(), c.ncols(), |r, k| c[(r, k)] * scale[k]);
        let (z, h) = balanced.hessenberg().unpack();
        let zt = z.transpose();
        let mut frf = Self {
            method: FrfMethod::Hessenberg,
            terms: Vec::new(),
            condition: f64::INFINITY,
            zt_bp: &zt * d_inv_b(b_p),
            zt_bv: b_v.map(|b| &zt * d_inv_b(b)),
            c_z: c_d * &z,
            h,
        };
        if let Some((terms, condition)) =
            modal_form(&frf.h, &frf.c_z, &frf.zt_bp, frf.zt_bv.as_ref(), poles)
        {
            frf.terms = terms;
            frf.condition = condition;
            if condition <= MODAL_CONDITION_LIMIT && frf.modal_agrees_with_hessenberg() {
                frf.method = FrfMethod::Modal;
            }
        }
        frf
    }

    /// The method in use.
    pub fn method(&self) -> FrfMethod {
        self.method
    }

    /// The eigenvector basis's condition number (∞ if it could not be formed).
    pub fn condition(&self) -> f64 {
        self.condition
    }

    /// T(jω) at ω \[rad/s\] by the method in use (None if singular there).
    pub fn at(&self, omega_rad_s: f64) -> Option<DMatrix<Complex64>> {
        match self.method {
            FrfMethod::Modal => self.modal_at(omega_rad_s),
            FrfMethod::Hessenberg => self.hessenberg_at(omega_rad_s),
        }
    }

    /// One entry T\[o, j\](jω) (cheap by the modal form).
    pub fn entry(&self, omega_rad_s: f64, o: usize, j: usize) -> Option<Complex64> {
        match self.method {
            FrfMethod::Modal => {
                let e = o * 6 + j;
                let s = Complex64::new(0.0, omega_rad_s);
                let mut t = Complex64::new(0.0, 0.0);
                for term in &self.terms {
                    let (u, v) = term.weights(s)?;
                    t += u * term.p_re[e] + v * term.p_im[e];
                    if let Some((q_re, q_im)) = &term.q {
                        t += s * (u * q_re[e] + v * q_im[e]);
                    }
                }
                t.is_finite().then_some(t)
            }
            FrfMethod::Hessenberg => self.hessenberg_at(omega_rad_s).map(|t| t[(o, j)]),
        }
    }

    /// T(jω) by modal superposition (None without a modal form or at a pole).
    pub fn modal_at(&self, omega_rad_s: f64) -> Option<DMatrix<Complex64>> {
        if self.terms.is_empty() {
            return None;
        }
        let s = Complex64::new(0.0, omega_rad_s);
        let mut t = [Complex64::new(0.0, 0.0); 36];
        for term in &self.terms {
            let (u, v) = term.weights(s)?;
            let (pr, pi) = (&term.p_re, &term.p_im);
            match &term.q {
                Some((qr, qi)) => {
                    let (su, sv) = (s * u, s * v);
                    for e in 0..36 {
                        t[e] += u * pr[e] + v * pi[e] + su * qr[e] + sv * qi[e];
                    }
                }
                None => {
                    for e in 0..36 {
                        t[e] += u * pr[e] + v * pi[e];
                    }
                }
            }
        }
        t.iter()
            .all(|v| v.is_finite())
            .then(|| DMatrix::from_row_slice(6, 6, &t))
    }

    /// T(jω) by Gaussian elimination on the Hessenberg form (None if singular there).
    pub fn hessenberg_at(&self, omega_rad_s: f64) -> Option<DMatrix<Complex64>> {
        let s = Complex64::new(0.0, omega_rad_s);
        let mut y = self.zt_bp.map(|v| Complex64::new(v, 0.0));
        if let Some(bv) = &self.zt_bv {
            y += bv.map(|v| s * v);
        }
        solve_shifted_hessenberg(&self.h, s, &mut y)?;
        let t = self.c_z.map(|v| Complex64::new(v, 0.0)) * y;
        t.iter().all(|v| v.is_finite()).then_some(t)
    }

    /// The modal and the Hessenberg forms agree at three frequencies spanning the poles
    /// (the smallest, the geometric mean and the largest pole modulus, nudged off the poles).
    fn modal_agrees_with_hessenberg(&self) -> bool {
        let moduli: Vec<f64> = self
            .terms
            .iter()
            .map(|t| t.pole.norm())
            .filter(|w| *w > 0.0)
            .collect();
        let lo = moduli.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = moduli.iter().copied().fold(0.0, f64::max);
        if !(lo.is_finite() && hi > 0.0) {
            return false;
        }
        [lo, (lo * hi).sqrt(), hi].iter().all(|w| {
            let w = w * 1.013;
            match (self.modal_at(w), self.hessenberg_at(w)) {
                (Some(m), Some(h)) => {
                    let scale = h.iter().map(|v| v.norm()).fold(0.0, f64::max);
                    let diff = (m - &h).iter().map(|v| v.norm()).fold(0.0, f64::max);
                    diff <= MODAL_CHECK_TOLERANCE * scale.max(f64::MIN_POSITIVE)
                }
                _ => false,
            }
        })
    }
}

/// Solves (s·I − H)·X = Y in place for an upper Hessenberg H by Gaussian elimination with
/// partial pivoting (one sub-diagonal entry per column: O(n²) per right-hand side). None if
/// singular.
fn solve_shifted_hessenberg(
    h: &DMatrix<f64>,
    s: Complex64,
    y: &mut DMatrix<Complex64>,
) -> Option<()> {
    let n = h.nrows();
    let zero = Complex64::new(0.0, 0.0);
    let mut m = DMatrix::from_fn(n, n, |r, c| {
        if r > c + 1 {
            zero
        } else {
            (if r == c { s } else { zero }) - Complex64::new(h[(r, c)], 0.0)
        }
    });
    let m_rhs = y.ncols();
    for k in 0..n.saturating_sub(1) {
        if m[(k + 1, k)].norm() > m[(k, k)].norm() {
            m.swap_rows(k, k + 1);
            y.swap_rows(k, k + 1);
        }
        let piv = m[(k, k)];
        if piv.norm() == 0.0 {
            return None;
        }
        let f = m[(k + 1, k)] / piv;
        if f.norm() != 0.0 {
            for c in k..n {
                let v = m[(k, c)];
                m[(k + 1, c)] -= f * v;
            }
            for c in 0..m_rhs {
                let v = y[(k, c)];
                y[(k + 1, c)] -= f * v;
            }
        }
    }
    for k in (0..n).rev() {
        let piv = m[(k, k)];
        if piv.norm() == 0.0 {
            return None;
        }
        for c in 0..m_rhs {
            let mut acc = y[(k, c)];
            for j in k + 1..n {
                acc -= m[(k, j)] * y[(j, c)];
            }
            y[(k, c)] = acc / piv;
        }
    }
    Some(())
}

/// The eigenvector of the Hessenberg matrix H for λ by inverse iteration (three O(n²)
/// Hessenberg solves from a generic start, shifted by 1e-10·|λ| off the pole), kept
/// orthogonal to `found` (vectors already taken for a repeated λ, so that its copies get
/// independent vectors), normalised.
fn hessenberg_eigenvector(
    h: &DMatrix<f64>,
    lambda: Complex64,
    found: &[&DVector<Complex64>],
) -> Option<DVector<Complex64>> {
    let n = h.nrows();
    let shift = lambda + Complex64::new(1e-10, 1e-10) * lambda.norm().max(1.0);
    let project = |v: &mut DMatrix<Complex64>| {
        for u in found {
            let c = u.dotc(&v.column(0));
            for r in 0..n {
                v[(r, 0)] -= u[r] * c;
            }
        }
    };
    let mut v = DMatrix::from_fn(n, 1, |i, _| Complex64::new(1.0 + 0.1 * i as f64, 0.3));
    project(&mut v);
    for _ in 0..3 {
        solve_shifted_hessenberg(h, shift, &mut v)?;
        project(&mut v);
        let norm = v.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            return None;
        }
        v /= Complex64::new(norm, 0.0);
    }
    Some(v.column(0).into_owned())
}

/// One modal term of T(s): a real or unpaired pole λ with residue P = P_re + i·P_im gives
/// P/(s − λ); a conjugate pair (λ, λ̄) with residues (P, P̄) gives P/(s − λ) + P̄/(s − λ̄)
/// = P_re·(a + b) + P_im·i·(a − b), a = 1/(s − λ), b = 1/(s − λ̄): real-by-complex products
/// only, half the work of two complex terms. A velocity input adds s·(the same with Q).
#[derive(Clone, Debug)]
struct ModalTerm {
    pole: Complex64,
    paired: bool,
    p_re: [f64; 36],
    p_im: [f64; 36],
    q: Option<([f64; 36], [f64; 36])>,
}

impl ModalTerm {
    /// The weights (u, v) of P_re and P_im at s (None at the pole).
    #[inline]
    fn weights(&self, s: Complex64) -> Option<(Complex64, Complex64)> {
        let d = s - self.pole;
        if d.norm_sqr() == 0.0 {
            return None;
        }
        let a = d.inv();
        if !self.paired {
            return Some((a, Complex64::new(0.0, 1.0) * a));
        }
        let d2 = s - self.pole.conj();
        if d2.norm_sqr() == 0.0 {
            return None;
        }
        let b = d2.inv();
        Some((a + b, Complex64::new(0.0, 1.0) * (a - b)))
    }
}

/// The modal terms of T(s) = C_Z·(s·I − H)⁻¹·(Zᵀ·B_p + s·Zᵀ·B_v), all in the Hessenberg
/// coordinates of the balanced matrix (H = Zᵀ·D⁻¹·A·D·Z, C_Z = C·D·Z), with the
/// eigenvector basis's condition number; None if the eigenvalues or the basis cannot be
/// formed.
fn modal_form(
    h: &DMatrix<f64>,
    c_z: &DMatrix<f64>,
    zt_bp: &DMatrix<f64>,
    zt_bv: Option<&DMatrix<f64>>,
    known_poles: Option<&[Complex64]>,
) -> Option<(Vec<ModalTerm>, f64)> {
    let n = h.nrows();
    if n == 0 || c_z.nrows() != 6 || zt_bp.ncols() != 6 || zt_bv.is_some_and(|b| b.ncols() != 6) {
        return None;
    }
    // nalgebra's Schur, without the eigen module's per-pair residual checks (the modal form
    // is checked against the Hessenberg solve instead); the eigen module's checked methods
    // where it does not converge.
    let poles: Vec<Complex64> = match known_poles {
        Some(p) => p.to_vec(),
        None => match nalgebra::linalg::Schur::try_new(h.clone(), f64::EPSILON, 10_000) {
            Some(schur) => schur.complex_eigenvalues().iter().copied().collect(),
            None => crate::eigen::eigenvalues(h).ok()?.values,
        },
    };
    if poles.len() != n || !poles.iter().all(|l| l.is_finite()) {
        return None;
    }
    let mut v = DMatrix::<Complex64>::zeros(n, n);
    let mut found: Vec<(Complex64, DVector<Complex64>)> = Vec::with_capacity(n);
    for (k, &lambda) in poles.iter().enumerate() {
        // The conjugate of a pair already found has the conjugate vector.
        let conj = found
            .iter()
            .position(|(l, _)| *l == lambda.conj() && lambda.im != 0.0);
        let vec = match conj {
            Some(i) if !found.iter().any(|(l, _)| *l == lambda) => found[i].1.map(|z| z.conj()),
            _ => {
                let same: Vec<&DVector<Complex64>> = found
                    .iter()
                    .filter(|(l, _)| (l - lambda).norm() <= 1e-6 * lambda.norm().max(1e-300))
                    .map(|(_, u)| u)
                    .collect();
                hessenberg_eigenvector(h, lambda, &same)?
            }
        };
        v.set_column(k, &vec);
        found.push((lambda, vec));
    }
    // In the balanced coordinates (and so in H's, an orthogonal change) the states' units
    // (m, Pa, m³/s) no longer spread the basis's columns over many decades: its condition
    // number measures how close A is to defective.
    let v_inv = v.clone().lu().try_inverse()?;
    let condition = v.norm() * v_inv.norm();
    if !condition.is_finite() {
        return None;
    }
    let cx = |m: &DMatrix<f64>| m.map(|x| Complex64::new(x, 0.0));
    let cv = cx(c_z) * &v; // 6×n
    let wp = &v_inv * cx(zt_bp); // n×6
    let wv = zt_bv.map(|b| &v_inv * cx(b));
    let split = |w: &DMatrix<Complex64>, k: usize| -> ([f64; 36], [f64; 36]) {
        let r: [Complex64; 36] = std::array::from_fn(|e| cv[(e / 6, k)] * w[(k, e % 6)]);
        (r.map(|z| z.re), r.map(|z| z.im))
    };
    let mut used = vec![false; n];
    let mut terms = Vec::with_capacity(n);
    let mut push = |k: usize, paired: bool| {
        let (p_re, p_im) = split(&wp, k);
        terms.push(ModalTerm {
            pole: poles[k],
            paired,
            p_re,
            p_im,
            q: wv.as_ref().map(|w| split(w, k)),
        });
    };
    // Each pole with Im λ > 0 and its exact conjugate (Schur's 2×2 blocks give exact
    // pairs) make one term: the pair's second residue is the first's conjugate (A, B, C
    // real). Every other pole is a term of its own.
    for k in 0..n {
        if poles[k].im > 0.0
            && let Some(m) = (0..n).find(|&m| !used[m] && poles[m] == poles[k].conj())
        {
            used[k] = true;
            used[m] = true;
            push(k, true);
        }
    }
    for k in 0..n {
        if !used[k] {
            push(k, false);
        }
    }
    Some((terms, condition))
}

impl LinearModel {
    /// The force transmissibility at `point_m` prepared for many frequencies (see
    /// [`Self::force_transmissibility`]).
    /// `poles`: A's eigenvalues if already known ([`Frf::with_poles`]).
    pub fn force_frf(&self, point_m: &Vector3<f64>, poles: Option<&[Complex64]>) -> Frf {
        let (b, c) = self.force_maps(point_m);
        Frf::with_poles(&self.a, &b, None, &c, poles)
    }

    /// The payload's motion at `output_point_m` (translation there and rotation, as
    /// [`Self::motion_output_map`]) per unit wrench at `point_m`, prepared for many
    /// frequencies: what a sensor on the payload sees of a disturbance wrench. Fixed base.
    /// `poles`: A's eigenvalues if already known ([`Frf::with_poles`]).
    pub fn compliance_frf(
        &self,
        point_m: &Vector3<f64>,
        output_point_m: &Vector3<f64>,
        poles: Option<&[Complex64]>,
    ) -> Frf {
        let b = &self.b_wrench * self.wrench_at_point_to_com(point_m);
        let c = self.motion_output_map(output_point_m);
        Frf::with_poles(&self.a, &b, None, &c, poles)
    }

    /// The motion transmissibility at `point_m` prepared for many frequencies (see
    /// [`Self::motion_transmissibility`]).
    /// `poles`: A's eigenvalues if already known ([`Frf::with_poles`]).
    pub fn motion_frf(&self, point_m: &Vector3<f64>, poles: Option<&[Complex64]>) -> Frf {
        let (bp, bv) = self.base_input_maps();
        let c = self.motion_output_map(point_m);
        Frf::with_poles(&self.a, &bp, Some(&bv), &c, poles)
    }
}
