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
use crate::locate::{Location, offset_to_location};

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

/// An error about the element `<tag name="name">`, located at its line in `text`.
fn err_at(
    path: &Path,
    text: &str,
    (tag, name): (&str, &str),
    element: impl Into<String>,
    reason: impl Into<String>,
) -> ModelError {
    ModelError::Invalid {
        path: path.to_path_buf(),
        field: element.into(),
        reason: reason.into(),
        location: element_location(text, tag, name),
    }
}

/// The `<tag …>` openings in `text`: the offset of each `<` and of its head's `>` (the end
/// of the text when the head is not closed).
fn openings<'a>(text: &'a str, tag: &str) -> impl Iterator<Item = (usize, usize)> + 'a {
    let open = format!("<{tag}");
    let mut from = 0;
    std::iter::from_fn(move || {
        while let Some(i) = text[from..].find(&open).map(|i| i + from) {
            from = i + open.len();
            let after = &text[from..];
            if after.starts_with(|c: char| c.is_whitespace() || c == '>' || c == '/') {
                return Some((i, after.find('>').map_or(text.len(), |k| from + k)));
            }
        }
        None
    })
}

/// Where `<tag … name="name" …>` starts in `text` (the first such element).
pub fn element_location(text: &str, tag: &str, name: &str) -> Option<Location> {
    let (double, single) = (format!("name=\"{name}\""), format!("name='{name}'"));
    openings(text, tag)
        .find(|&(i, head_end)| {
            let attrs = &text[i + 1 + tag.len()..head_end];
            attrs.contains(&double) || attrs.contains(&single)
        })
        .map(|(i, _)| offset_to_location(text, i))
}

/// Where a field error of the URDF parser ("duplicate field `parent`", "missing field
/// `child`", which carry no position) happens: the first `<link>` or `<joint>` element that
/// holds the field twice, or lacks it.
fn locate_field_error(text: &str, message: &str) -> Option<Location> {
    let field = message.split('`').nth(1)?;
    let duplicate = message.contains("duplicate field");
    let missing = message.contains("missing field");
    if !(duplicate || missing) {
        return None;
    }
    let child = format!("<{field}");
    let attribute = format!(" {field}=");
    for tag in ["joint", "link"] {
        let close = format!("</{tag}>");
        for (i, head_end) in openings(text, tag) {
            let end = if text[..head_end].ends_with('/') {
                head_end
            } else {
                text[i..].find(&close).map_or(text.len(), |k| i + k)
            };
            let hits: Vec<usize> = text[i..end]
                .match_indices(&child)
                .map(|(k, _)| i + k)
                .collect();
            if duplicate && hits.len() >= 2 {
                return Some(offset_to_location(text, hits[1]));
            }
            let in_attrs = text[i..head_end].contains(&attribute);
            if missing && hits.is_empty() && !in_attrs && (tag == "joint" || field == "name") {
                return Some(offset_to_location(text, i));
            }
        }
    }
    None
}

/// The deepest element nesting a URDF may have (real ones nest 5 deep: robot, link, visual,
/// geometry, box). The XML parser recurses, so a deeper file would overflow the stack.
pub const MAX_URDF_DEPTH: usize = 64;

/// Checks the XML's element structure without recursion before the parser sees it: nesting
/// deeper than [`MAX_URDF_DEPTH`], a file that ends inside an element (truncated), or one
/// with no element at all, each with the line it concerns.
fn check_structure(path: &Path, text: &str) -> Result<(), ModelError> {
    let bad = |offset: usize, reason: String| ModelError::Invalid {
        path: path.to_path_buf(),
        field: "malformed URDF".into(),
        reason,
        location: Some(offset_to_location(text, offset.min(text.len()))),
    };
    let mut open: Vec<(&str, usize)> = Vec::new();
    let mut any = false;
    let mut i = 0;
    while let Some(j) = text[i..].find('<').map(|j| j + i) {
        let rest = &text[j..];
        let skip = |end: &str| rest.find(end).map(|k| j + k + end.len());
        let next = if rest.starts_with("<!--") {
            skip("-->")
        } else if rest.starts_with("<![CDATA[") {
            skip("]]>")
        } else if rest.starts_with("<?") {
            skip("?>")
        } else if rest.starts_with("<!") {
            skip(">")
        } else {
            let Some(k) = rest.find('>') else {
                return Err(bad(j, "the file ends inside a tag (truncated?)".into()));
            };
            let tag = &rest[..k];
            let name_of = |t: &str| {
                t.split(|c: char| c.is_whitespace() || c == '/')
                    .next()
                    .unwrap_or("")
                    .to_string()
            };
            if let Some(close) = tag.strip_prefix("</") {
                let name = name_of(close);
                match open.pop() {
                    Some((n, _)) if n == name => {}
                    Some((n, at)) => {
                        return Err(bad(
                            j,
                            format!(
                                "</{name}> closes <{n}> (opened on line {})",
                                offset_to_location(text, at).line
                            ),
                        ));
                    }
                    None => return Err(bad(j, format!("</{name}> closes nothing"))),
                }
            } else if !tag.ends_with('/') {
                any = true;
                let name = &rest[1..1 + name_of(&tag[1..]).len()];
                open.push((name, j));
                if open.len() > MAX_URDF_DEPTH {
                    return Err(bad(
                        j,
                        format!(
                            "elements nest deeper than {MAX_URDF_DEPTH} levels (a URDF nests about 5)"
                        ),
                    ));
                }
            } else {
                any = true;
            }
            Some(j + k + 1)
        };
        let Some(n) = next else {
            return Err(bad(
                j,
                "the file ends inside a comment or declaration (truncated?)".into(),
            ));
        };
        i = n;
    }
    if let Some((n, at)) = open.last() {
        return Err(bad(
            text.len(),
            format!(
                "the file ends before <{n}> (opened on line {}) is closed (truncated?)",
                offset_to_location(text, *at).line
            ),
        ));
    }
    if !any {
        return Err(bad(0, "no XML elements: expected <robot>".into()));
    }
    Ok(())
}

impl UrdfModel {
    /// Reads and resolves a URDF file.
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        check_structure(path, &text)?;
        let robot = urdf_rs::read_from_string(&text).map_err(|e| {
            let message = e.to_string();
            match locate_field_error(&text, &message) {
                Some(location) => ModelError::Invalid {
                    path: path.to_path_buf(),
                    field: "malformed URDF".into(),
                    reason: message,
                    location: Some(location),
                },
                None => ModelError::Parse {
                    path: path.to_path_buf(),
                    message: format!("malformed URDF: {message}"),
                },
            }
        })?;
        if robot.links.is_empty() {
            return Err(err(path, "robot", "the URDF has no <link>"));
        }
        // Every step below is linear in the number of links and joints (40,000 links took
        // 8.75 s with the quadratic searches of the first version).
        let mut link_names: std::collections::HashSet<&str> = std::collections::HashSet::new();
        for l in &robot.links {
            if !link_names.insert(l.name.as_str()) {
                return Err(err_at(
                    path,
                    &text,
                    ("link", &l.name),
                    format!("<link name={:?}>", l.name),
                    "is defined twice",
                ));
            }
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
            let shown: Vec<&str> = roots.iter().take(10).copied().collect();
            return Err(err(
                path,
                "robot",
                format!(
                    "expected one root link, found {}: {shown:?}{}",
                    roots.len(),
                    if roots.len() > 10 { " …" } else { "" }
                ),
            ));
        }
        let root = roots[0].to_string();
        let mut joints_of: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
        for j in &robot.joints {
            for (what, l) in [("parent", &j.parent.link), ("child", &j.child.link)] {
                if !link_names.contains(l.as_str()) {
                    return Err(err_at(
                        path,
                        &text,
                        ("joint", &j.name),
                        format!("joint {:?} <{what} link={l:?}>", j.name),
                        "names a link that does not exist",
                    ));
                }
            }
            joints_of.entry(j.parent.link.as_str()).or_default().push(j);
        }
        let mut poses = HashMap::new();
        poses.insert(root.clone(), Isometry3::identity());
        // Resolve depth-first from the root, without recursion.
        let mut frontier = vec![root.clone()];
        while let Some(parent) = frontier.pop() {
            let parent_pose = poses[&parent];
            for j in joints_of.get(parent.as_str()).into_iter().flatten() {
                if poses.contains_key(&j.child.link) {
                    return Err(err_at(
                        path,
                        &text,
                        ("joint", &j.name),
                        format!("joint {:?}", j.name),
                        "the joint graph has a cycle",
                    ));
                }
                let o = &j.origin;
                if !o.xyz.0.iter().chain(o.rpy.0.iter()).all(|v| v.is_finite()) {
                    return Err(err_at(
                        path,
                        &text,
                        ("joint", &j.name),
                        format!("joint {:?} <origin>", j.name),
                        "xyz and rpy must be finite numbers",
                    ));
                }
                poses.insert(j.child.link.clone(), parent_pose * pose(o));
                frontier.push(j.child.link.clone());
            }
        }
        for l in &robot.links {
            for v in &l.visual {
                let finite_pose = v
                    .origin
                    .xyz
                    .0
                    .iter()
                    .chain(v.origin.rpy.0.iter())
                    .all(|x| x.is_finite());
                let box_ok = match &v.geometry {
                    urdf_rs::Geometry::Box { size } => {
                        size.0.iter().all(|x| x.is_finite() && *x > 0.0)
                    }
                    _ => true,
                };
                if !(finite_pose && box_ok) {
                    return Err(err_at(
                        path,
                        &text,
                        ("link", &l.name),
                        format!("<link name={:?}>/<visual>", l.name),
                        "origin must be finite and a box size finite and positive",
                    ));
                }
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
                let names: Vec<&str> = self
                    .robot
                    .links
                    .iter()
                    .take(20)
                    .map(|l| l.name.as_str())
                    .collect();
                err(
                    &self.path,
                    format!("<link name={name:?}>"),
                    format!(
                        "no such link (links: {}{})",
                        names.join(", "),
                        if self.robot.links.len() > 20 {
                            ", …"
                        } else {
                            ""
                        }
                    ),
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
            return Err(err_at(
                &self.path,
                &self.text,
                ("link", name),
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
            err_at(
                &self.path,
                &self.text,
                ("link", name),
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
                err_at(
                    &self.path,
                    &self.text,
                    ("link", name),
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
