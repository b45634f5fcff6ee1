//! Hexapod geometry: anchors, strut vectors, Jacobians and stiffness matrices (DESIGN.md §4).
//!
//! Frames: the base frame has z pointing up toward the payload. At rest the payload frame
//! coincides with the base frame, so both anchor sets are given in the same coordinates at
//! equilibrium. Strut i joins base anchor b_i to payload anchor p_i.

use nalgebra::{Isometry3, Matrix3, Matrix6, Point3, Rotation3, Unit, Vector3, Vector6};

use crate::HexapodError;

/// The six anchor pairs of a hexapod.
#[derive(Clone, Debug, PartialEq)]
pub struct Hexapod {
    /// b_i in the base frame \[m\].
    pub base_anchors_m: [Vector3<f64>; 6],
    /// p_i in the payload frame \[m\] (equal to the base frame at rest).
    pub payload_anchors_m: [Vector3<f64>; 6],
}

/// One strut's geometry at a given pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrutGeometry {
    /// l_i = r + R·p_i − b_i, from base anchor to payload anchor, base frame \[m\].
    pub vector_m: Vector3<f64>,
    /// L_i = |l_i| \[m\].
    pub length_m: f64,
    /// s_i = l_i/L_i.
    pub unit: Vector3<f64>,
    /// The payload anchor in the base frame, r + R·p_i \[m\].
    pub payload_anchor_m: Vector3<f64>,
}

/// Parameters of the `general` generator: a Gough–Stewart platform with anchor pairs on two
/// circles. Base pairs are centred at azimuths 0°, 120°, 240°, top pairs at 60°, 180°, 300°;
/// each base anchor joins the nearer anchor of the neighbouring top pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeneralGeometry {
    /// Radius of the base anchor circle \[m\].
    pub base_radius_m: f64,
    /// Radius of the payload anchor circle \[m\].
    pub top_radius_m: f64,
    /// Half the angular spacing of a base anchor pair \[deg\].
    pub base_half_spacing_deg: f64,
    /// Half the angular spacing of a payload anchor pair \[deg\].
    pub top_half_spacing_deg: f64,
    /// z of the base anchor plane \[m\].
    pub base_z_m: f64,
    /// Height of the payload anchor plane above the base anchor plane \[m\].
    pub height_m: f64,
}

/// Parameters of the `cubic` generator: struts along the six edges of a cube that do not
/// touch the two corners on its vertical body diagonal, so that they are mutually orthogonal
/// in pairs. Each strut runs along its edge line between the two cut planes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CubicGeometry {
    /// Cube edge length \[m\].
    pub cube_edge_m: f64,
    /// Height of the cube centre \[m\] (base frame).
    pub cube_center_height_m: f64,
    /// z of the base cut plane \[m\] (the base anchors).
    pub base_plane_z_m: f64,
    /// z of the top cut plane \[m\] (the payload anchors).
    pub top_plane_z_m: f64,
}

fn finite_positive(field: &'static str, v: f64) -> Result<(), HexapodError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(HexapodError::InvalidGeometry {
            field,
            reason: format!("{v} must be finite and strictly positive"),
        })
    }
}

impl GeneralGeometry {
    /// The anchors.
    pub fn build(&self) -> Result<Hexapod, HexapodError> {
        finite_positive("base_radius_m", self.base_radius_m)?;
        finite_positive("top_radius_m", self.top_radius_m)?;
        finite_positive("height_m", self.height_m)?;
        for (f, v) in [
            ("base_half_spacing_deg", self.base_half_spacing_deg),
            ("top_half_spacing_deg", self.top_half_spacing_deg),
        ] {
            if !(v.is_finite() && (0.0..60.0).contains(&v)) {
                return Err(HexapodError::InvalidGeometry {
                    field: f,
                    reason: format!("{v} must be in [0, 60) degrees"),
                });
            }
        }
        let mut base = [Vector3::zeros(); 6];
        let mut top = [Vector3::zeros(); 6];
        let zb = self.base_z_m;
        let zt = self.base_z_m + self.height_m;
        for k in 0..3 {
            let cb = (120.0 * k as f64).to_radians();
            let ab = self.base_half_spacing_deg.to_radians();
            let at = self.top_half_spacing_deg.to_radians();
            // Strut 2k: base anchor at cb + ab → top anchor at cb + 60° − at.
            // Strut 2k+1: base anchor at cb + 120° − ab → top anchor at cb + 60° + at.
            let angles = [
                (cb + ab, cb + 60f64.to_radians() - at),
                (cb + 120f64.to_radians() - ab, cb + 60f64.to_radians() + at),
            ];
            for (j, (tb, tt)) in angles.into_iter().enumerate() {
                base[2 * k + j] = Vector3::new(
                    self.base_radius_m * tb.cos(),
                    self.base_radius_m * tb.sin(),
                    zb,
                );
                top[2 * k + j] = Vector3::new(
                    self.top_radius_m * tt.cos(),
                    self.top_radius_m * tt.sin(),
                    zt,
                );
            }
        }
        Hexapod::new(base, top)
    }
}

/// The range of a cubic hexapod's cube edge, in units of its cut planes' separation.
/// Below it the struts nearly meet in a point; the top only keeps the numbers in range (a cube
/// 250 times its planes' separation, short flexure struts, is a valid design).
pub const CUBE_EDGE_RATIO: (f64, f64) = (1e-2, 1e6);

impl CubicGeometry {
    /// The anchors.
    pub fn build(&self) -> Result<Hexapod, HexapodError> {
        finite_positive("cube_edge_m", self.cube_edge_m)?;
        if !(self.base_plane_z_m.is_finite()
            && self.top_plane_z_m.is_finite()
            && self.cube_center_height_m.is_finite())
        {
            return Err(HexapodError::InvalidGeometry {
                field: "base_plane_z_m",
                reason: "cut planes and cube centre must be finite".into(),
            });
        }
        if self.top_plane_z_m <= self.base_plane_z_m {
            return Err(HexapodError::InvalidGeometry {
                field: "top_plane_z_m",
                reason: format!(
                    "{} must be above base_plane_z_m = {}",
                    self.top_plane_z_m, self.base_plane_z_m
                ),
            });
        }
        let a = self.cube_edge_m;
        // The struts are the cube's edges extended to the cut planes: a cube far smaller than
        // the planes' separation puts them through one point (1e-6 m: modes at 0.000 Hz);
        // far larger (short struts near the cube's equator) is valid, until the numbers under-
        // or overflow (1e-300 m gave struts of length NaN, 1e300 m of length 0).
        let gap = self.top_plane_z_m - self.base_plane_z_m;
        let ratio = a / gap;
        if !(CUBE_EDGE_RATIO.0..=CUBE_EDGE_RATIO.1).contains(&ratio) {
            return Err(HexapodError::InvalidGeometry {
                field: "cube_edge_m",
                reason: format!(
                    "{a:e} m is {ratio:.3e} times the cut planes' separation {} m (top_plane_z_m − base_plane_z_m); it must be {:e} to {:e} times it (below, the struts nearly meet in a point; above, the numbers leave double precision)",
                    format!("{gap:.9}")
                        .trim_end_matches('0')
                        .trim_end_matches('.'),
                    CUBE_EDGE_RATIO.0,
                    CUBE_EDGE_RATIO.1
                ),
            });
        }
        let c = Vector3::new(0.0, 0.0, self.cube_center_height_m);
        // Rotation taking the cube diagonal (1,1,1)/√3 to +z.
        let diag = Unit::new_normalize(Vector3::new(1.0, 1.0, 1.0));
        let rot =
            Rotation3::rotation_between(&diag, &Vector3::z()).unwrap_or_else(Rotation3::identity);
        // Corners of the unit cube about the cube centre (the edge test below must not lose
        // a tiny cube's edges in the round-off of a large centre height, nor an extreme one's
        // in under- or overflow: 1e-300 m found no edges), scaled when placed.
        let corner = |sx: f64, sy: f64, sz: f64| rot * Vector3::new(sx, sy, sz) * 0.5;
        // Lower ring: the corners adjacent to (−,−,−); upper ring: adjacent to (+,+,+).
        let lower = [
            corner(1.0, -1.0, -1.0),
            corner(-1.0, 1.0, -1.0),
            corner(-1.0, -1.0, 1.0),
        ];
        let upper = [
            corner(-1.0, 1.0, 1.0),
            corner(1.0, -1.0, 1.0),
            corner(1.0, 1.0, -1.0),
        ];
        // Equator edges: lower[i] joins the two upper corners that differ from it in one sign.
        let mut edges = Vec::with_capacity(6);
        for lo in &lower {
            for up in &upper {
                if ((up - lo).norm() - 1.0).abs() < 1e-9 {
                    edges.push((c + lo * a, c + up * a));
                }
            }
        }
        if edges.len() != 6 {
            return Err(HexapodError::InvalidGeometry {
                field: "cube_edge_m",
                reason: format!("internal: found {} equator edges instead of 6", edges.len()),
            });
        }
        let mut struts: Vec<(Vector3<f64>, Vector3<f64>)> = edges
            .into_iter()
            .map(|(lo, up)| {
                let d = up - lo;
                let at = |z: f64| lo + d * ((z - lo.z) / d.z);
                (at(self.base_plane_z_m), at(self.top_plane_z_m))
            })
            .collect();
        // Order by the azimuth of the base anchor, starting near +x.
        struts.sort_by(|x, y| {
            let ax = x.0.y.atan2(x.0.x).rem_euclid(std::f64::consts::TAU);
            let ay = y.0.y.atan2(y.0.x).rem_euclid(std::f64::consts::TAU);
            ax.total_cmp(&ay)
        });
        let mut base = [Vector3::zeros(); 6];
        let mut top = [Vector3::zeros(); 6];
        for (i, (b, p)) in struts.into_iter().enumerate() {
            base[i] = b;
            top[i] = p;
        }
        Hexapod::new(base, top)
    }
}

impl Hexapod {
    /// A hexapod from explicit anchors; every strut must have a positive length.
    pub fn new(
        base_anchors_m: [Vector3<f64>; 6],
        payload_anchors_m: [Vector3<f64>; 6],
    ) -> Result<Self, HexapodError> {
        for i in 0..6 {
            let l = (payload_anchors_m[i] - base_anchors_m[i]).norm();
            if !(l.is_finite() && l > 1e-9) {
                return Err(HexapodError::InvalidGeometry {
                    field: "payload_anchors_m",
                    reason: format!(
                        "strut {i} has length {l} m; anchors must be distinct and finite"
                    ),
                });
            }
        }
        let h = Self {
            base_anchors_m,
            payload_anchors_m,
        };
        // The struts must constrain all six degrees of freedom.
        let j = h.jacobian_at_rest(&Vector3::zeros());
        let sv = j.singular_values();
        let (max, min) = (sv.max(), sv.min());
        if !(min > 1e-8 * max) {
            return Err(HexapodError::InvalidGeometry {
                field: "payload_anchors_m",
                reason: format!(
                    "the six struts are singular (Jacobian condition number {:.1e}); they do not constrain all six degrees of freedom",
                    max / min
                ),
            });
        }
        Ok(h)
    }

    /// Strut lengths at rest L0_i \[m\].
    pub fn rest_lengths_m(&self) -> [f64; 6] {
        std::array::from_fn(|i| (self.payload_anchors_m[i] - self.base_anchors_m[i]).norm())
    }

    /// Strut geometry with the payload at `base_from_payload` and the base at rest.
    pub fn struts(&self, base_from_payload: &Isometry3<f64>) -> [StrutGeometry; 6] {
        std::array::from_fn(|i| {
            let p = base_from_payload
                .transform_point(&Point3::from(self.payload_anchors_m[i]))
                .coords;
            let l = p - self.base_anchors_m[i];
            let len = l.norm();
            StrutGeometry {
                vector_m: l,
                length_m: len,
                unit: l / len,
                payload_anchor_m: p,
            }
        })
    }

    /// The Jacobian at rest about the point `about_m` (base frame): row i is
    /// [s_iᵀ, ((p_i − O) × s_i)ᵀ], mapping a small payload motion [translation of O; rotation]
    /// to strut elongations.
    pub fn jacobian_at_rest(&self, about_m: &Vector3<f64>) -> Matrix6<f64> {
        let mut j = Matrix6::zeros();
        for i in 0..6 {
            let l = self.payload_anchors_m[i] - self.base_anchors_m[i];
            let s = l / l.norm();
            let r = self.payload_anchors_m[i] - about_m;
            let m = r.cross(&s);
            j.fixed_view_mut::<1, 3>(i, 0).copy_from(&s.transpose());
            j.fixed_view_mut::<1, 3>(i, 3).copy_from(&m.transpose());
        }
        j
    }

    /// The base-side Jacobian about `about_m`: row i is [s_iᵀ, ((b_i − O) × s_i)ᵀ]; a small
    /// base motion q_b changes the elongations by −J_b·q_b.
    pub fn base_jacobian_at_rest(&self, about_m: &Vector3<f64>) -> Matrix6<f64> {
        let mut j = Matrix6::zeros();
        for i in 0..6 {
            let l = self.payload_anchors_m[i] - self.base_anchors_m[i];
            let s = l / l.norm();
            let r = self.base_anchors_m[i] - about_m;
            j.fixed_view_mut::<1, 3>(i, 0).copy_from(&s.transpose());
            j.fixed_view_mut::<1, 3>(i, 3)
                .copy_from(&r.cross(&s).transpose());
        }
        j
    }

    /// Stiffness matrix about `about_m`, K = Jᵀ·diag(k)·J [N/m, N/rad, N·m/rad].
    pub fn stiffness_matrix(
        &self,
        strut_stiffness_n_per_m: &[f64; 6],
        about_m: &Vector3<f64>,
    ) -> Matrix6<f64> {
        let j = self.jacobian_at_rest(about_m);
        let k = Matrix6::from_diagonal(&Vector6::from_column_slice(strut_stiffness_n_per_m));
        j.transpose() * k * j
    }
}

/// The skew matrix \[v\]× with \[v\]×·w = v × w.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}
