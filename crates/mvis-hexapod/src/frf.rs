//! Frequency responses of the linear model: (jωI − A)⁻¹ against a wrench at a point or a
//! prescribed base motion, and the transmissibilities built on them.

use nalgebra::{DMatrix, Vector3};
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
        let b = &self.b_wrench * self.wrench_at_point_to_com(point_m);
        let x = self.solve_at(omega_rad_s, &b)?;
        let jt = DMatrix::from_fn(6, 6, |r, c| self.base_jacobian_origin[(c, r)]);
        let out = jt * &self.c_tension; // 6×n
        Some(out.map(|v| Complex64::new(v, 0.0)) * x)
    }

    /// Motion transmissibility T_X(jω) (6×6): payload motion at `point_m` per unit base
    /// motion at the base origin; axes x y z rx ry rz. Prescribed base.
    pub fn motion_transmissibility(
        &self,
        omega_rad_s: f64,
        point_m: &Vector3<f64>,
    ) -> Option<DMatrix<Complex64>> {
        let n_q = self.layout.n_q;
        // Base input [q_b; q̇_b] = [I; jω·I]·q_b.
        let bp = self.b_base.view((0, 0), (self.layout.n, 6)).clone_owned();
        let bv = self.b_base.view((0, 6), (self.layout.n, 6)).clone_owned();
        let xp = self.solve_at(omega_rad_s, &bp)?;
        let xv = self.solve_at(omega_rad_s, &bv)?;
        let x = xp + xv * Complex64::new(0.0, omega_rad_s);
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
        let bp = self.b_base.view((0, 0), (self.layout.n, 6)).clone_owned();
        let bv = self.b_base.view((0, 6), (self.layout.n, 6)).clone_owned();
        let xp = self.solve_at(omega_rad_s, &bp)?;
        let xv = self.solve_at(omega_rad_s, &bv)?;
        Some(xp + xv * Complex64::new(0.0, omega_rad_s))
    }
}
