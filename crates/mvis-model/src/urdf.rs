//! URDF models: mass properties, visuals and anchor frames, read with urdf-rs.
//!
//! Every link's pose is resolved relative to the URDF's root link by composing the joint
//! origins (joints at their zero position). mvis takes the root link's frame as the base
//! frame, so a payload link's COM, inertia and anchors come out in base-frame coordinates at
//! rest, which is exactly the payload frame (the two coincide at rest).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use mvis_hexapod::MassProperties;
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

use crate::ModelError;

/// A box visual, posed in the root frame.
#[derive(Clone, Debug, PartialEq)]
pub struct VisualBox {
    /// Edge lengths \[m\].
    pub size_m: Vector3<f64>,
    /// Pose of the box centre in the root frame.
    pub root_from_box: Isometry3<f64>,
}

/// A parsed URDF with every link posed in the root frame.
#[derive(Clone, Debug)]
pub struct UrdfModel {
    /// The file.
    pub path: PathBuf,
    /// The file's text.
    pub text: String,
    /// The robot.
    pub robot: urdf_rs::Robot,
    /// root_from_link for every link reachable from the root.
    pub poses: HashMap<String, Isometry3<f64>>,
    /// The root link.
    pub root: String,
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [r, pi, y] = p.rpy.0;
    // URDF rpy: fixed-axis roll about x, then pitch about y, then yaw about z.
    let q = UnitQuaternion::from_euler_angles(r, pi, y);
    Isometry3::from_parts(Translation3::new(p.xyz.0[0], p.xyz.0[1], p.xyz.0[2]), q)
}

fn err(path: &Path, element: impl Into<String>, reason: impl Into<String>) -> ModelError {
    ModelError::Invalid {
        path: path.to_path_buf(),
        field: element.into(),
        reason: reason.into(),
        location: None,
    }
}

impl UrdfModel {
    /// Reads and resolves a URDF file.
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let robot = urdf_rs::read_from_string(&text).map_err(|e| ModelError::Parse {
            path: path.to_path_buf(),
            message: format!("malformed URDF: {e}"),
        })?;
        if robot.links.is_empty() {
            return Err(err(path, "robot", "the URDF has no <link>"));
        }
        let children: std::collections::HashSet<&str> =
            robot.joints.iter().map(|j| j.child.link.as_str()).collect();
        let roots: Vec<&str> = robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|n| !children.contains(n))
            .collect();
        if roots.len() != 1 {
            return Err(err(
                path,
                "robot",
                format!("expected one root link, found {}: {roots:?}", roots.len()),
            ));
        }
        let root = roots[0].to_string();
        for j in &robot.joints {
            for (what, l) in [("parent", &j.parent.link), ("child", &j.child.link)] {
                if !robot.links.iter().any(|k| &k.name == l) {
                    return Err(err(
                        path,
                        format!("joint {:?} <{what} link={l:?}>", j.name),
                        "names a link that does not exist",
                    ));
                }
            }
        }
        let mut poses = HashMap::new();
        poses.insert(root.clone(), Isometry3::identity());
        // Resolve breadth-first from the root.
        let mut frontier = vec![root.clone()];
        while let Some(parent) = frontier.pop() {
            let parent_pose = poses[&parent];
            for j in robot.joints.iter().filter(|j| j.parent.link == parent) {
                if poses.contains_key(&j.child.link) {
                    return Err(err(
                        path,
                        format!("joint {:?}", j.name),
                        "the joint graph has a cycle",
                    ));
                }
                poses.insert(j.child.link.clone(), parent_pose * pose(&j.origin));
                frontier.push(j.child.link.clone());
            }
        }
        Ok(Self {
            path: path.to_path_buf(),
            text,
            robot,
            poses,
            root,
        })
    }

    fn link(&self, name: &str) -> Result<&urdf_rs::Link, ModelError> {
        self.robot
            .links
            .iter()
            .find(|l| l.name == name)
            .ok_or_else(|| {
                let names: Vec<&str> = self.robot.links.iter().map(|l| l.name.as_str()).collect();
                err(
                    &self.path,
                    format!("<link name={name:?}>"),
                    format!("no such link (links: {})", names.join(", ")),
                )
            })
    }

    /// Mass properties of a link in the root frame: COM and inertia about the COM in root
    /// axes. A link without `<inertial>` (or with zero mass) is an error, as is an inertia
    /// that is not positive definite.
    pub fn mass_properties(&self, name: &str) -> Result<MassProperties, ModelError> {
        let link = self.link(name)?;
        let i = &link.inertial;
        if !(i.mass.value > 0.0) {
            return Err(err(
                &self.path,
                format!("<link name={name:?}>/<inertial>"),
                format!(
                    "missing <inertial> or non-positive mass ({} kg)",
                    i.mass.value
                ),
            ));
        }
        let root_from_link = self.poses[name];
        let link_from_inertial = pose(&i.origin);
        let root_from_inertial = root_from_link * link_from_inertial;
        let t = &i.inertia;
        let local = Matrix3::new(
            t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
        );
        let r = root_from_inertial.rotation.to_rotation_matrix();
        let mp = MassProperties {
            mass_kg: i.mass.value,
            com_m: root_from_inertial.translation.vector,
            inertia_kg_m2: r * local * r.transpose(),
        };
        mp.validate("inertial").map_err(|e| {
            err(
                &self.path,
                format!("<link name={name:?}>/<inertial>/<inertia>"),
                mass_reason(e),
            )
        })?;
        Ok(mp)
    }

    /// The position of a link's origin in the root frame \[m\].
    pub fn link_origin(&self, name: &str) -> Result<Vector3<f64>, ModelError> {
        self.link(name)?;
        self.poses
            .get(name)
            .map(|p| p.translation.vector)
            .ok_or_else(|| {
                err(
                    &self.path,
                    format!("<link name={name:?}>"),
                    "is not connected to the root link",
                )
            })
    }

    /// The six anchors `{prefix}0` … `{prefix}5` (fixed child links), root frame \[m\].
    pub fn anchors(&self, prefix: &str) -> Result<[Vector3<f64>; 6], ModelError> {
        let mut out = [Vector3::zeros(); 6];
        for (i, a) in out.iter_mut().enumerate() {
            *a = self.link_origin(&format!("{prefix}{i}"))?;
        }
        Ok(out)
    }

    /// Box visuals of a link, posed in the root frame.
    pub fn visual_boxes(&self, name: &str) -> Result<Vec<VisualBox>, ModelError> {
        let link = self.link(name)?;
        let root_from_link = self
            .poses
            .get(name)
            .copied()
            .unwrap_or_else(Isometry3::identity);
        Ok(link
            .visual
            .iter()
            .filter_map(|v| match &v.geometry {
                urdf_rs::Geometry::Box { size } => Some(VisualBox {
                    size_m: Vector3::new(size.0[0], size.0[1], size.0[2]),
                    root_from_box: root_from_link * pose(&v.origin),
                }),
                _ => None,
            })
            .collect())
    }
}

/// The reason of a mass-properties error, without its prefix.
pub(crate) fn mass_reason(e: mvis_hexapod::HexapodError) -> String {
    match e {
        mvis_hexapod::HexapodError::InvalidMass { reason, .. } => reason,
        other => other.to_string(),
    }
}
