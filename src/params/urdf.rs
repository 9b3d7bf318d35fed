//! Arms from URDF files: the reader of the URDF elements that carry dynamics, and the chain
//! from a root link to a tip link made into the spatial model's joints.
//!
//! The reader is ours, over quick-xml, rather than the `urdf-rs` crate: `urdf-rs` reads
//! through two more XML parsers (RustyXML to sort the elements, serde-xml-rs to map them) and
//! a second quick-xml, reads a link without `<inertial>` as one of zero mass (so a mesh-only
//! file cannot be told from a massless link), and its errors do not name the element. Ours
//! reads `<link>` (`<inertial>`: `<origin>`, `<mass>`, `<inertia>`) and `<joint>` (`type`,
//! `<origin>`, `<parent>`, `<child>`, `<axis>`, `<limit>`), skips everything else (visuals,
//! collisions, materials, transmissions, simulator extensions), and names the element in
//! every error.
//!
//! The chain ([`arm_from_urdf`]): revolute and continuous joints on the path from `root` to
//! `tip` become the arm's joints, with URDF's `origin xyz rpy` and `axis` exactly; a fixed
//! joint on the path merges its child's inertia into the body before it (rotated and moved
//! by the parallel-axis theorem) and carries its transform into the next joint's origin;
//! every joint off the path is locked (at zero, or at the position the caller gives) and its
//! subtree merged into the chain body it hangs from, one line each in the report. Prismatic
//! joints on the path are refused (the spatial model's arm joints are revolute), as are
//! floating and planar ones.

use std::collections::{BTreeMap, HashMap};

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;

use super::spatial::{JointLimits, JointParams, SpatialBodyParams};
use crate::error::{g, Error, Result};

/// The largest URDF accepted, bytes: the largest public arm descriptions are a few hundred
/// kilobytes, and a file is read whole.
pub const MAX_URDF_BYTES: usize = 16 << 20;

/// A URDF joint's type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UrdfJointType {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
    Floating,
    Planar,
}

impl UrdfJointType {
    fn parse(text: &str) -> Option<Self> {
        Some(match text {
            "revolute" => Self::Revolute,
            "continuous" => Self::Continuous,
            "prismatic" => Self::Prismatic,
            "fixed" => Self::Fixed,
            "floating" => Self::Floating,
            "planar" => Self::Planar,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Revolute => "revolute",
            Self::Continuous => "continuous",
            Self::Prismatic => "prismatic",
            Self::Fixed => "fixed",
            Self::Floating => "floating",
            Self::Planar => "planar",
        }
    }
}

/// URDF's `<origin xyz rpy>`: a frame in its parent's, `R = Rz(yaw) Ry(pitch) Rx(roll)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
}

impl Pose {
    fn rotation(&self) -> Matrix3<f64> {
        let [r, p, y] = self.rpy;
        *Rotation3::from_euler_angles(r, p, y).matrix()
    }

    fn is_identity(&self) -> bool {
        self.xyz == [0.0; 3] && self.rpy == [0.0; 3]
    }
}

/// A rigid transform (rotation, translation) from a child frame to its parent's.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Transform {
    rotation: Matrix3<f64>,
    translation: Vector3<f64>,
    /// The pose it was made from when it is one (kept so that a transform composed with the
    /// identity gives back its `xyz` and `rpy` exactly, not through a rotation matrix).
    pose: Option<Pose>,
}

impl Transform {
    const IDENTITY: Transform = Transform { rotation: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), translation: Vector3::new(0.0, 0.0, 0.0), pose: Some(Pose { xyz: [0.0; 3], rpy: [0.0; 3] }) };

    fn from_pose(pose: &Pose) -> Self {
        Transform { rotation: pose.rotation(), translation: Vector3::from(pose.xyz), pose: Some(*pose) }
    }

    fn is_identity(&self) -> bool {
        self.pose.is_some_and(|p| p.is_identity())
    }

    /// `self * other`: `other`'s frame in `self`'s parent.
    fn then(&self, other: &Transform) -> Transform {
        if self.is_identity() {
            return *other;
        }
        if other.is_identity() {
            return *self;
        }
        Transform { rotation: self.rotation * other.rotation, translation: self.translation + self.rotation * other.translation, pose: None }
    }

    /// As URDF's `xyz` and `rpy` (the same numbers when it was made from a pose).
    fn pose(&self) -> Pose {
        if let Some(p) = self.pose {
            return p;
        }
        let (r, p, y) = Rotation3::from_matrix_unchecked(self.rotation).euler_angles();
        Pose { xyz: self.translation.into(), rpy: [r, p, y] }
    }
}

/// `<limit>`: absent attributes are infinite (lower: minus infinity), as URDF 1.2 reads them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UrdfLimits {
    /// rad.
    pub lower: f64,
    /// rad.
    pub upper: f64,
    /// N m.
    pub effort: f64,
    /// rad/s.
    pub velocity: f64,
}

impl UrdfLimits {
    /// The limits as a spatial joint states them: an infinite one is none.
    pub fn joint_limits(&self) -> JointLimits {
        let finite = |v: f64| v.is_finite().then_some(v);
        JointLimits { lower: finite(self.lower), upper: finite(self.upper), effort: finite(self.effort), velocity: finite(self.velocity) }
    }
}

impl Default for UrdfLimits {
    fn default() -> Self {
        UrdfLimits { lower: f64::NEG_INFINITY, upper: f64::INFINITY, effort: f64::INFINITY, velocity: f64::INFINITY }
    }
}

/// `<inertial>`: the body's mass, its centre of mass and its inertia about it in the frame
/// `origin` places in the link's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UrdfInertial {
    pub origin: Pose,
    pub mass: f64,
    /// `[ixx, ixy, ixz, iyy, iyz, izz]`.
    pub inertia: [f64; 6],
}

#[derive(Debug, Clone, PartialEq)]
pub struct UrdfLink {
    pub name: String,
    pub inertial: Option<UrdfInertial>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct UrdfJoint {
    pub name: String,
    pub kind: UrdfJointType,
    pub origin: Pose,
    pub parent: String,
    pub child: String,
    /// In the joint's frame; URDF's default `(1, 0, 0)`.
    pub axis: [f64; 3],
    pub limits: UrdfLimits,
}

/// A URDF file's links and joints, as written.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfRobot {
    pub name: String,
    pub links: Vec<UrdfLink>,
    pub joints: Vec<UrdfJoint>,
}

fn urdf_error(element: impl Into<String>, reason: impl Into<String>) -> Error {
    Error::InvalidParameter { name: format!("urdf {}", element.into()), reason: reason.into() }
}

/// An element's attribute, unescaped.
fn attribute(e: &BytesStart, key: &str, element: &str) -> Result<Option<String>> {
    for a in e.attributes() {
        let a = a.map_err(|err| urdf_error(element, format!("malformed attribute: {err}")))?;
        if a.key.as_ref() == key.as_bytes() {
            let value = a.unescape_value().map_err(|err| urdf_error(element, format!("malformed attribute `{key}`: {err}")))?;
            return Ok(Some(value.into_owned()));
        }
    }
    Ok(None)
}

fn required(e: &BytesStart, key: &str, element: &str) -> Result<String> {
    attribute(e, key, element)?.ok_or_else(|| urdf_error(element, format!("has no `{key}` attribute")))
}

/// A finite number.
fn number(text: &str, what: &str, element: &str) -> Result<f64> {
    let v: f64 = text.trim().parse().map_err(|_| urdf_error(element, format!("`{what}` is not a number: {:?}", truncated(text))))?;
    if !v.is_finite() {
        return Err(urdf_error(element, format!("`{what}` is not finite: {}", g(v))));
    }
    Ok(v)
}

fn truncated(text: &str) -> String {
    text.chars().take(40).collect()
}

fn vector3(text: &str, what: &str, element: &str) -> Result<[f64; 3]> {
    let parts: Vec<&str> = text.split_whitespace().collect();
    if parts.len() != 3 {
        return Err(urdf_error(element, format!("`{what}` needs 3 numbers, got {:?}", truncated(text))));
    }
    Ok([number(parts[0], what, element)?, number(parts[1], what, element)?, number(parts[2], what, element)?])
}

fn pose(e: &BytesStart, element: &str) -> Result<Pose> {
    let xyz = attribute(e, "xyz", element)?.map(|t| vector3(&t, "xyz", element)).transpose()?.unwrap_or([0.0; 3]);
    let rpy = attribute(e, "rpy", element)?.map(|t| vector3(&t, "rpy", element)).transpose()?.unwrap_or([0.0; 3]);
    Ok(Pose { xyz, rpy })
}

/// What the reader is inside of.
enum Open {
    Link { name: String, inertial: Option<PartialInertial>, inertial_done: Option<UrdfInertial> },
    Joint(PartialJoint),
}

#[derive(Default)]
struct PartialInertial {
    origin: Pose,
    mass: Option<f64>,
    inertia: Option<[f64; 6]>,
}

struct PartialJoint {
    name: String,
    kind: UrdfJointType,
    origin: Pose,
    parent: Option<String>,
    child: Option<String>,
    axis: [f64; 3],
    limits: UrdfLimits,
}

/// Reads a URDF document (at most [`MAX_URDF_BYTES`]).
pub fn parse_urdf(text: &str) -> Result<UrdfRobot> {
    if text.len() > MAX_URDF_BYTES {
        return Err(Error::LimitExceeded { what: "URDF size, bytes".into(), value: text.len() as f64, limit: MAX_URDF_BYTES as f64 });
    }
    let mut reader = Reader::from_str(text);
    reader.config_mut().trim_text(true);
    let mut robot: Option<String> = None;
    let mut links: Vec<UrdfLink> = Vec::new();
    let mut joints: Vec<UrdfJoint> = Vec::new();
    // Element names from the document's root down, and the link or joint being read.
    let mut path: Vec<String> = Vec::new();
    let mut open: Option<Open> = None;
    loop {
        let event = reader.read_event().map_err(|err| urdf_error("document", format!("malformed XML at byte {}: {err}", reader.error_position())))?;
        let (start, empty) = match &event {
            Event::Start(e) => (Some(e.clone()), false),
            Event::Empty(e) => (Some(e.clone()), true),
            Event::End(_) => (None, false),
            Event::Eof => break,
            _ => continue,
        };
        if let Some(e) = start {
            let tag = String::from_utf8_lossy(e.name().as_ref()).into_owned();
            let depth = path.len();
            match (depth, tag.as_str()) {
                (0, "robot") => robot = Some(attribute(&e, "name", "<robot>")?.unwrap_or_default()),
                (0, other) => return Err(urdf_error("document", format!("the root element is <{}>, not <robot>", truncated(other)))),
                (1, "link") => {
                    let name = required(&e, "name", "<link>")?;
                    open = Some(Open::Link { name, inertial: None, inertial_done: None });
                }
                (1, "joint") => {
                    let name = required(&e, "name", "<joint>")?;
                    let element = format!("<joint name=\"{name}\">");
                    let kind_text = required(&e, "type", &element)?;
                    let kind = UrdfJointType::parse(&kind_text).ok_or_else(|| urdf_error(&element, format!("unknown type {:?}", truncated(&kind_text))))?;
                    open = Some(Open::Joint(PartialJoint { name, kind, origin: Pose::default(), parent: None, child: None, axis: [1.0, 0.0, 0.0], limits: UrdfLimits::default() }));
                }
                _ => read_child(&e, &tag, &path, &mut open)?,
            }
            if !empty {
                path.push(tag);
            } else {
                close(&[path.as_slice(), &[tag]].concat(), &mut open, &mut links, &mut joints)?;
            }
        } else {
            close(&path, &mut open, &mut links, &mut joints)?;
            path.pop();
        }
    }
    let Some(name) = robot else { return Err(urdf_error("document", "has no <robot> element")) };
    Ok(UrdfRobot { name, links, joints })
}

/// A child element of a `<link>` or `<joint>` (others are skipped).
fn read_child(e: &BytesStart, tag: &str, path: &[String], open: &mut Option<Open>) -> Result<()> {
    let parent = path.last().map(String::as_str);
    match open {
        Some(Open::Link { name, inertial, .. }) => {
            let element = format!("<link name=\"{name}\">");
            match (path.len(), parent, tag) {
                (2, Some("link"), "inertial") => *inertial = Some(PartialInertial::default()),
                (3, Some("inertial"), "origin") => inertial.get_or_insert_with(Default::default).origin = pose(e, &element)?,
                (3, Some("inertial"), "mass") => inertial.get_or_insert_with(Default::default).mass = Some(number(&required(e, "value", &element)?, "mass value", &element)?),
                (3, Some("inertial"), "inertia") => {
                    let mut values = [0.0; 6];
                    for (v, key) in values.iter_mut().zip(["ixx", "ixy", "ixz", "iyy", "iyz", "izz"]) {
                        *v = number(&required(e, key, &element)?, key, &element)?;
                    }
                    inertial.get_or_insert_with(Default::default).inertia = Some(values);
                }
                _ => {}
            }
        }
        Some(Open::Joint(joint)) if path.len() == 2 => {
            let element = format!("<joint name=\"{}\">", joint.name);
            match tag {
                "origin" => joint.origin = pose(e, &element)?,
                "parent" => joint.parent = Some(required(e, "link", &element)?),
                "child" => joint.child = Some(required(e, "link", &element)?),
                "axis" => joint.axis = vector3(&required(e, "xyz", &element)?, "axis xyz", &element)?,
                "limit" => {
                    let mut limits = UrdfLimits::default();
                    for (slot, key) in [(&mut limits.lower, "lower"), (&mut limits.upper, "upper"), (&mut limits.effort, "effort"), (&mut limits.velocity, "velocity")] {
                        if let Some(text) = attribute(e, key, &element)? {
                            *slot = number(&text, key, &element)?;
                        }
                    }
                    joint.limits = limits;
                }
                _ => {}
            }
        }
        _ => {}
    }
    Ok(())
}

/// The end of the element at the end of `path`.
fn close(path: &[String], open: &mut Option<Open>, links: &mut Vec<UrdfLink>, joints: &mut Vec<UrdfJoint>) -> Result<()> {
    match (path.len(), path.last().map(String::as_str)) {
        (3, Some("inertial")) => {
            if let Some(Open::Link { name, inertial, inertial_done }) = open {
                let element = format!("<link name=\"{name}\">");
                let partial = inertial.take().unwrap_or_default();
                let mass = partial.mass.ok_or_else(|| urdf_error(&element, "its <inertial> has no <mass>"))?;
                let inertia = partial.inertia.ok_or_else(|| urdf_error(&element, "its <inertial> has no <inertia>"))?;
                if mass < 0.0 {
                    return Err(urdf_error(&element, format!("has a negative mass, {} kg", g(mass))));
                }
                if mass > 0.0 {
                    let [xx, xy, xz, yy, yz, zz] = inertia;
                    let smallest = Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz).symmetric_eigenvalues().min();
                    if !(smallest > 0.0) {
                        return Err(urdf_error(&element, format!("its inertia is not positive definite: smallest principal moment {} kg m^2", g(smallest))));
                    }
                }
                *inertial_done = Some(UrdfInertial { origin: partial.origin, mass, inertia });
            }
        }
        (2, Some("link")) => {
            if let Some(Open::Link { name, inertial_done, .. }) = open.take() {
                links.push(UrdfLink { name, inertial: inertial_done });
            }
        }
        (2, Some("joint")) => {
            if let Some(Open::Joint(j)) = open.take() {
                let element = format!("<joint name=\"{}\">", j.name);
                let parent = j.parent.ok_or_else(|| urdf_error(&element, "has no <parent>"))?;
                let child = j.child.ok_or_else(|| urdf_error(&element, "has no <child>"))?;
                joints.push(UrdfJoint { name: j.name, kind: j.kind, origin: j.origin, parent, child, axis: j.axis, limits: j.limits });
            }
        }
        _ => {}
    }
    Ok(())
}

/// Which part of a URDF is the arm, and how it sits on the base.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmSelection {
    /// The link mounted on the base; `None`: the URDF's root link.
    pub root: Option<String>,
    /// The link carrying the tip; `None`: the only leaf below `root`.
    pub tip: Option<String>,
    /// The tip in the tip link's frame, m.
    pub tip_offset: [f64; 3],
    /// Positions of joints off the chain (rad, or m for prismatic ones); others lock at zero.
    pub locked: BTreeMap<String, f64>,
    /// The root link's frame in the base body's frame.
    pub mount_on_base: Pose,
}

/// The arm a URDF describes, ready for the spatial model.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfArm {
    /// The root link's inertia with whatever is fixed to it, in the base body's frame (to be
    /// merged into the base body); `None` when massless.
    pub on_base: Option<SpatialBodyParams>,
    pub joints: Vec<JointParams>,
    /// The chain's joint names, proximal first.
    pub joint_names: Vec<String>,
    /// The chain's joint limits, proximal first.
    pub limits: Vec<UrdfLimits>,
    /// The tip in the last joint's frame.
    pub tip_offset: [f64; 3],
    /// One line per joint off the chain (locked and merged) and per fixed joint merged.
    pub merged: Vec<String>,
}

/// A body's mass, centre of mass and inertia about it, in some frame.
#[derive(Debug, Clone, Copy)]
struct Body {
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
    /// The parameters it came from when it is one unmoved body (kept to return them exactly).
    exact: Option<SpatialBodyParams>,
}

impl Body {
    fn from_params(p: &SpatialBodyParams) -> Self {
        Body { mass: p.mass, com: Vector3::from(p.com), inertia: p.inertia_matrix(), exact: Some(*p) }
    }

    /// A link's inertial in the link's frame.
    fn of_inertial(i: &UrdfInertial) -> Option<Self> {
        if i.mass == 0.0 {
            return None;
        }
        let [xx, xy, xz, yy, yz, zz] = i.inertia;
        let local = Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
        if i.origin.rpy == [0.0; 3] {
            return Some(Body::from_params(&SpatialBodyParams { mass: i.mass, com: i.origin.xyz, inertia: i.inertia }));
        }
        let r = i.origin.rotation();
        Some(Body { mass: i.mass, com: Vector3::from(i.origin.xyz), inertia: r * local * r.transpose(), exact: None })
    }

    /// This body seen from the frame in which `t` places the body's frame.
    fn moved(&self, t: &Transform) -> Body {
        if t.is_identity() {
            return *self;
        }
        Body { mass: self.mass, com: t.translation + t.rotation * self.com, inertia: t.rotation * self.inertia * t.rotation.transpose(), exact: None }
    }

    /// The two bodies as one (parallel-axis theorem about the joint centre of mass).
    fn plus(&self, other: &Body) -> Body {
        let mass = self.mass + other.mass;
        let com = (self.com * self.mass + other.com * other.mass) / mass;
        let shift = |b: &Body| {
            let d = b.com - com;
            b.inertia + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * b.mass
        };
        Body { mass, com, inertia: shift(self) + shift(other), exact: None }
    }

    fn params(&self) -> SpatialBodyParams {
        if let Some(p) = self.exact {
            return p;
        }
        let i = (self.inertia + self.inertia.transpose()) * 0.5;
        SpatialBodyParams { mass: self.mass, com: self.com.into(), inertia: [i[(0, 0)], i[(0, 1)], i[(0, 2)], i[(1, 1)], i[(1, 2)], i[(2, 2)]] }
    }
}

fn add(total: &mut Option<Body>, body: Option<Body>) {
    if let Some(b) = body {
        *total = Some(match total {
            Some(t) => t.plus(&b),
            None => b,
        });
    }
}

/// A joint's own motion at position `q`, as a transform of its child frame.
fn joint_motion(joint: &UrdfJoint, q: f64) -> Result<Transform> {
    if q == 0.0 || joint.kind == UrdfJointType::Fixed {
        return Ok(Transform::IDENTITY);
    }
    let element = format!("<joint name=\"{}\">", joint.name);
    let axis = Vector3::from(joint.axis);
    let Some(unit) = Unit::try_new(axis, 1e-12) else { return Err(urdf_error(element, "its axis is zero")) };
    Ok(match joint.kind {
        UrdfJointType::Revolute | UrdfJointType::Continuous => Transform { rotation: *Rotation3::from_axis_angle(&unit, q).matrix(), translation: Vector3::zeros(), pose: None },
        UrdfJointType::Prismatic => Transform { rotation: Matrix3::identity(), translation: unit.into_inner() * q, pose: None },
        _ => return Err(urdf_error(element, format!("a {} joint cannot be locked at a position; lock it at 0", joint.kind.name()))),
    })
}

/// The arm of `robot` that `selection` names, checked: the links form a tree, `root` and
/// `tip` exist, `tip` lies below `root`, the chain's joints are revolute, continuous or
/// fixed, every body on it that a joint moves has mass.
pub fn arm_from_urdf(robot: &UrdfRobot, selection: &ArmSelection) -> Result<UrdfArm> {
    let mut link_index: HashMap<&str, usize> = HashMap::new();
    for (i, link) in robot.links.iter().enumerate() {
        if link_index.insert(link.name.as_str(), i).is_some() {
            return Err(urdf_error(format!("<link name=\"{}\">", link.name), "is defined twice"));
        }
    }
    // Each link's parent joint (a tree: one at most).
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (j, joint) in robot.joints.iter().enumerate() {
        let element = format!("<joint name=\"{}\">", joint.name);
        let parent = *link_index.get(joint.parent.as_str()).ok_or_else(|| urdf_error(&element, format!("its parent link {:?} is not defined", truncated(&joint.parent))))?;
        let child = *link_index.get(joint.child.as_str()).ok_or_else(|| urdf_error(&element, format!("its child link {:?} is not defined", truncated(&joint.child))))?;
        if let Some(other) = parent_joint[child] {
            return Err(urdf_error(format!("<link name=\"{}\">", joint.child), format!("has two parents (joints {:?} and {:?}): a URDF is a tree", robot.joints[other].name, joint.name)));
        }
        parent_joint[child] = Some(j);
        children[parent].push(j);
    }
    // Loops: every link must reach a root by its parents.
    for start in 0..robot.links.len() {
        let (mut link, mut steps) = (start, 0);
        while let Some(j) = parent_joint[link] {
            link = link_index[robot.joints[j].parent.as_str()];
            steps += 1;
            if steps > robot.links.len() {
                return Err(urdf_error(format!("<link name=\"{}\">", robot.links[start].name), "lies on a loop of joints: a URDF is a tree"));
            }
        }
    }
    let root = match &selection.root {
        Some(name) => *link_index.get(name.as_str()).ok_or_else(|| urdf_error("root", format!("no link is named {:?}", truncated(name))))?,
        None => {
            let roots: Vec<usize> = (0..robot.links.len()).filter(|&l| parent_joint[l].is_none()).collect();
            match roots.as_slice() {
                [r] => *r,
                [] => return Err(urdf_error("document", "has no links")),
                _ => return Err(urdf_error("root", format!("the file has {} root links; name one", roots.len()))),
            }
        }
    };
    let tip = match &selection.tip {
        Some(name) => *link_index.get(name.as_str()).ok_or_else(|| urdf_error("tip", format!("no link is named {:?}", truncated(name))))?,
        None => {
            let mut leaves = Vec::new();
            let mut stack = vec![root];
            while let Some(l) = stack.pop() {
                let kids: Vec<usize> = children[l].iter().map(|&j| link_index[robot.joints[j].child.as_str()]).collect();
                if kids.is_empty() {
                    leaves.push(l);
                }
                stack.extend(kids);
            }
            match leaves.as_slice() {
                [l] => *l,
                _ => return Err(urdf_error("tip", format!("{} links below the root are leaves ({}...); name the tip", leaves.len(), robot.links[leaves[0]].name))),
            }
        }
    };
    // The chain's joints, root to tip.
    let mut chain: Vec<usize> = Vec::new();
    let mut link = tip;
    while link != root {
        let Some(j) = parent_joint[link] else {
            return Err(urdf_error("tip", format!("link {:?} is not below the root link {:?}", robot.links[tip].name, robot.links[root].name)));
        };
        chain.push(j);
        link = link_index[robot.joints[j].parent.as_str()];
    }
    chain.reverse();
    let on_chain: Vec<bool> = {
        let mut v = vec![false; robot.links.len()];
        v[root] = true;
        for &j in &chain {
            v[link_index[robot.joints[j].child.as_str()]] = true;
        }
        v
    };
    for (name, _) in &selection.locked {
        match robot.joints.iter().position(|j| &j.name == name) {
            None => return Err(urdf_error("locked", format!("no joint is named {:?}", truncated(name)))),
            Some(j) if chain.contains(&j) => return Err(urdf_error("locked", format!("joint {:?} is on the chain from root to tip", truncated(name)))),
            Some(_) => {}
        }
    }
    let mut merged = Vec::new();
    // The mass of a link and of everything locked below it off the chain, in its frame.
    let subtree = |link: usize, merged: &mut Vec<String>| -> Result<Option<Body>> {
        let mut total = robot.links[link].inertial.as_ref().and_then(Body::of_inertial);
        let mut stack: Vec<(usize, Transform)> = children[link].iter().filter(|&&j| !on_chain[link_index[robot.joints[j].child.as_str()]]).map(|&j| (j, Transform::IDENTITY)).collect();
        while let Some((j, above)) = stack.pop() {
            let joint = &robot.joints[j];
            let q = selection.locked.get(&joint.name).copied().unwrap_or(0.0);
            let t = above.then(&Transform::from_pose(&joint.origin)).then(&joint_motion(joint, q)?);
            let child = link_index[joint.child.as_str()];
            let body = robot.links[child].inertial.as_ref().and_then(Body::of_inertial).map(|b| b.moved(&t));
            add(&mut total, body);
            merged.push(if joint.kind == UrdfJointType::Fixed {
                format!("merged link {} (fixed joint {}) into {}", joint.child, joint.name, robot.links[link].name)
            } else {
                format!("locked {} joint {} at {} and merged link {} into {}", joint.kind.name(), joint.name, g(q), joint.child, robot.links[link].name)
            });
            stack.extend(children[child].iter().map(|&k| (k, t)));
        }
        Ok(total)
    };
    // Walk the chain: `carrier` is the body the next mass joins (the root's, then each
    // revolute joint's), `offset` the current link's frame in the carrier's.
    let mut on_base: Option<Body> = None;
    let mut bodies: Vec<Option<Body>> = Vec::new();
    let mut joints: Vec<JointParams> = Vec::new();
    let mut joint_names = Vec::new();
    let mut limits = Vec::new();
    let mut offset = Transform::IDENTITY;
    add(&mut on_base, subtree(root, &mut merged)?);
    for &j in &chain {
        let joint = &robot.joints[j];
        let element = format!("<joint name=\"{}\">", joint.name);
        let child = link_index[joint.child.as_str()];
        let origin = offset.then(&Transform::from_pose(&joint.origin));
        let here = subtree(child, &mut merged)?;
        match joint.kind {
            UrdfJointType::Fixed => {
                offset = origin;
                let moved = here.map(|b| b.moved(&offset));
                match bodies.last_mut() {
                    Some(carrier) => add(carrier, moved),
                    None => add(&mut on_base, moved),
                }
                merged.push(format!("merged link {} (fixed joint {} on the chain)", joint.child, joint.name));
            }
            UrdfJointType::Revolute | UrdfJointType::Continuous => {
                if Unit::try_new(Vector3::from(joint.axis), 1e-12).is_none() {
                    return Err(urdf_error(element, "its axis is zero"));
                }
                let p = origin.pose();
                let stated = if joint.kind == UrdfJointType::Continuous { UrdfLimits { lower: f64::NEG_INFINITY, upper: f64::INFINITY, ..joint.limits } } else { joint.limits };
                let joint_limits = stated.joint_limits();
                // Named as the reader's errors are: `urdf <joint name="q"> <limit>.lower`.
                joint_limits.validate(&format!("urdf {element} <limit>"))?;
                joints.push(JointParams { xyz: p.xyz, rpy: p.rpy, axis: joint.axis, body: None, limits: joint_limits.any().then_some(joint_limits) });
                joint_names.push(joint.name.clone());
                limits.push(stated);
                bodies.push(here);
                offset = Transform::IDENTITY;
            }
            UrdfJointType::Prismatic => return Err(urdf_error(element, "is prismatic: the arm's joints are revolute (lock it off the chain, or make it fixed)")),
            kind => return Err(urdf_error(element, format!("is {}: the chain from root to tip may hold revolute, continuous and fixed joints only", kind.name()))),
        }
    }
    if joints.is_empty() {
        return Err(urdf_error("tip", format!("the chain from {:?} to {:?} has no revolute joint", robot.links[root].name, robot.links[tip].name)));
    }
    if robot.links.iter().all(|l| l.inertial.is_none()) {
        return Err(urdf_error("document", "has no <inertial> in any link: a visual-only description carries no dynamics"));
    }
    // A link between two joints may be massless (a frame the next joint turns in), but every
    // joint must move some mass, or the mass matrix is singular.
    let mut distal_mass = 0.0;
    for (body, name) in bodies.iter().zip(&joint_names).rev() {
        distal_mass += body.map_or(0.0, |b| b.mass);
        if distal_mass == 0.0 {
            return Err(urdf_error(format!("<joint name=\"{name}\">"), "moves no mass: its child link and every link after it have no <inertial> or zero mass"));
        }
    }
    for (joint, body) in joints.iter_mut().zip(&bodies) {
        joint.body = body.map(|b| b.params());
    }
    let tip_offset: [f64; 3] = if offset.is_identity() { selection.tip_offset } else { (offset.translation + offset.rotation * Vector3::from(selection.tip_offset)).into() };
    // The root's frame on the base: the first joint's origin and the root's mass move with it.
    let mount = Transform::from_pose(&selection.mount_on_base);
    let first = Transform::from_pose(&Pose { xyz: joints[0].xyz, rpy: joints[0].rpy });
    let placed = mount.then(&first).pose();
    joints[0].xyz = placed.xyz;
    joints[0].rpy = placed.rpy;
    let on_base = on_base.map(|b| b.moved(&mount).params());
    Ok(UrdfArm { on_base, joints, joint_names, limits, tip_offset, merged })
}

/// A spatial arm written as URDF: a root link `base_mount` (massless) placed on the base at
/// `mount_on_base`, then one revolute joint `joint<i>` and link `link<i>` per joint, and a
/// `tip` link fixed at `tip_offset` to the last; a joint's `limits` become its `<limit>`
/// (revolute with a position limit, else continuous). Numbers are written in Rust's
/// shortest round-trip form, so reading the file back gives the same bits.
pub fn arm_to_urdf(name: &str, joints: &[JointParams], tip_offset: [f64; 3], mount_on_base: &Pose) -> String {
    let v = |a: &[f64; 3]| format!("{} {} {}", a[0], a[1], a[2]);
    let mut out = format!("<?xml version=\"1.0\"?>\n<robot name=\"{name}\">\n  <link name=\"base_mount\"/>\n");
    for (i, joint) in joints.iter().enumerate() {
        let i = i + 1;
        let parent = if i == 1 { "base_mount".to_string() } else { format!("link{}", i - 1) };
        // The first joint's origin on the base is the mount's composed with it; written
        // relative to the mount only when the mount is the identity.
        let origin = if i == 1 && !mount_on_base.is_identity() {
            let t = Transform::from_pose(mount_on_base);
            let inverse = Transform { rotation: t.rotation.transpose(), translation: -(t.rotation.transpose() * t.translation), pose: None };
            inverse.then(&Transform::from_pose(&Pose { xyz: joint.xyz, rpy: joint.rpy })).pose()
        } else {
            Pose { xyz: joint.xyz, rpy: joint.rpy }
        };
        let limits = joint.limits.unwrap_or_default();
        // A joint with a position limit is revolute; without one continuous (no position
        // limit, whatever the file's <limit> says).
        let kind = if limits.lower.is_some() || limits.upper.is_some() { "revolute" } else { "continuous" };
        let limit_element = if limits.any() {
            let attributes: String = [("lower", limits.lower), ("upper", limits.upper), ("effort", limits.effort), ("velocity", limits.velocity)].iter().filter_map(|(key, value)| value.map(|v| format!(" {key}=\"{v}\""))).collect();
            format!("    <limit{attributes}/>\n")
        } else {
            String::new()
        };
        out += &format!("  <joint name=\"joint{i}\" type=\"{kind}\">\n    <origin xyz=\"{}\" rpy=\"{}\"/>\n    <parent link=\"{parent}\"/>\n    <child link=\"link{i}\"/>\n    <axis xyz=\"{}\"/>\n{limit_element}  </joint>\n", v(&origin.xyz), v(&origin.rpy), v(&joint.axis));
        out += &format!("  <link name=\"link{i}\">\n");
        if let Some(b) = &joint.body {
            let [xx, xy, xz, yy, yz, zz] = b.inertia;
            out += &format!("    <inertial>\n      <origin xyz=\"{}\" rpy=\"0 0 0\"/>\n      <mass value=\"{}\"/>\n      <inertia ixx=\"{xx}\" ixy=\"{xy}\" ixz=\"{xz}\" iyy=\"{yy}\" iyz=\"{yz}\" izz=\"{zz}\"/>\n    </inertial>\n", v(&b.com), b.mass);
        }
        out += "  </link>\n";
    }
    out += &format!("  <joint name=\"tip_joint\" type=\"fixed\">\n    <origin xyz=\"{}\"/>\n    <parent link=\"link{}\"/>\n    <child link=\"tip\"/>\n  </joint>\n  <link name=\"tip\"/>\n</robot>\n", v(&tip_offset), joints.len());
    out
}

/// Where a parameter file's arm comes from when it is a URDF: `system.arm` =
/// `{"urdf": PATH, "root": LINK, "tip": LINK, "tip_offset": [x, y, z], "locked": {JOINT:
/// position}, "mount_on_base": {"xyz": [..], "rpy": [..]}}`, all but `urdf` optional.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UrdfArmSource {
    /// The URDF file, relative to the parameter file's folder.
    pub urdf: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub root: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip: Option<String>,
    #[serde(default)]
    pub tip_offset: [f64; 3],
    #[serde(default)]
    pub locked: BTreeMap<String, f64>,
    /// The root link's frame on the base body; by default the base's tip end, where
    /// `spatial7`'s first joint sits (1.006 m along its x axis).
    #[serde(default = "default_mount_on_base")]
    pub mount_on_base: PoseJson,
}

/// A pose in a parameter file.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseJson {
    #[serde(default)]
    pub xyz: [f64; 3],
    #[serde(default)]
    pub rpy: [f64; 3],
}

/// The base's tip end on `spatial7`'s base body.
pub const DEFAULT_MOUNT_ON_BASE: [f64; 3] = [1.006, 0.0, 0.0];

fn default_mount_on_base() -> PoseJson {
    PoseJson { xyz: DEFAULT_MOUNT_ON_BASE, rpy: [0.0; 3] }
}

/// Reads a URDF file, refusing one above [`MAX_URDF_BYTES`] before reading it.
pub fn read_urdf_file(path: &std::path::Path) -> Result<UrdfRobot> {
    let size = std::fs::metadata(path).map_err(|e| Error::Io(format!("cannot read URDF {}: {e}", path.display())))?.len();
    if size > MAX_URDF_BYTES as u64 {
        return Err(Error::LimitExceeded { what: format!("URDF {} size, bytes", path.display()), value: size as f64, limit: MAX_URDF_BYTES as f64 });
    }
    let text = std::fs::read_to_string(path).map_err(|e| Error::Io(format!("cannot read URDF {}: {e}", path.display())))?;
    parse_urdf(&text)
}

/// The arm `source` names, its URDF read relative to `folder`.
pub fn load_arm(source: &UrdfArmSource, folder: &std::path::Path) -> Result<UrdfArm> {
    for (name, v) in source.tip_offset.iter().chain(source.mount_on_base.xyz.iter()).chain(source.mount_on_base.rpy.iter()).zip(["tip_offset"; 3].into_iter().chain(["mount_on_base.xyz"; 3]).chain(["mount_on_base.rpy"; 3])).map(|(v, n)| (n, v)) {
        if !v.is_finite() {
            return Err(Error::NonFinite { name: format!("system.arm.{name}") });
        }
    }
    if let Some((name, _)) = source.locked.iter().find(|(_, v)| !v.is_finite()) {
        return Err(Error::NonFinite { name: format!("system.arm.locked.{name}") });
    }
    let robot = read_urdf_file(&folder.join(&source.urdf))?;
    let selection = ArmSelection {
        root: source.root.clone(),
        tip: source.tip.clone(),
        tip_offset: source.tip_offset,
        locked: source.locked.clone(),
        mount_on_base: Pose { xyz: source.mount_on_base.xyz, rpy: source.mount_on_base.rpy },
    };
    arm_from_urdf(&robot, &selection)
}

/// `a` and `b` (both in the same frame) as one body.
pub fn merged_body(a: &SpatialBodyParams, b: &SpatialBodyParams) -> SpatialBodyParams {
    Body::from_params(a).plus(&Body::from_params(b)).params()
}

/// A spatial system's JSON object whose `arm` names a URDF, made into the `joints`,
/// `tip_offset` and `base` that arm describes, `arm` removed: the root link's mass joins the
/// base body (the object's, or spatial7's when it gives none), so that the rest of loading
/// sees a hand-written arm. `prefix` is the object's path in the file (for messages). The
/// report: one line per joint locked or merged.
pub fn expand_arm(system: &mut serde_json::Map<String, serde_json::Value>, prefix: &str, folder: &std::path::Path) -> Result<Vec<String>> {
    let Some(arm) = system.remove("arm") else { return Ok(Vec::new()) };
    for key in ["joints", "tip_offset"] {
        if system.contains_key(key) {
            return Err(Error::InvalidParameter { name: format!("{prefix}{key}"), reason: format!("the arm comes from {prefix}arm's URDF: give one or the other") });
        }
    }
    let source: UrdfArmSource = serde_json::from_value(arm).map_err(|e| Error::Json(format!("{prefix}arm: {e}")))?;
    let loaded = load_arm(&source, folder)?;
    let base = match system.get("base") {
        Some(b) => serde_json::from_value::<SpatialBodyParams>(b.clone()).map_err(|e| Error::Json(format!("{prefix}base: {e}")))?,
        None => super::spatial::spatial7().base,
    };
    let base = match &loaded.on_base {
        Some(root) => merged_body(&base, root),
        None => base,
    };
    let json = |v: serde_json::Result<serde_json::Value>| v.expect("plain data always serializes");
    system.insert("base".into(), json(serde_json::to_value(base)));
    system.insert("joints".into(), json(serde_json::to_value(&loaded.joints)));
    system.insert("tip_offset".into(), json(serde_json::to_value(loaded.tip_offset)));
    Ok(loaded.merged)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::spatial::spatial7;

    fn selection() -> ArmSelection {
        ArmSelection { root: None, tip: None, tip_offset: [0.0; 3], locked: BTreeMap::new(), mount_on_base: Pose::default() }
    }

    #[test]
    fn spatial7_written_as_urdf_reads_back_bit_for_bit() {
        let system = spatial7();
        let text = arm_to_urdf("spatial7", &system.joints, system.tip_offset, &Pose::default());
        let robot = parse_urdf(&text).unwrap();
        let arm = arm_from_urdf(&robot, &selection()).unwrap();
        assert_eq!(arm.joints, system.joints);
        assert_eq!(arm.tip_offset, system.tip_offset);
        assert_eq!(arm.on_base, None);
        assert_eq!(arm.joint_names, (1..=7).map(|i| format!("joint{i}")).collect::<Vec<_>>());
        assert!(arm.limits.iter().all(|l| l.effort.is_infinite()));
    }

    #[test]
    fn a_mount_on_the_base_moves_the_first_joint_only() {
        let system = spatial7();
        let mount = Pose { xyz: [0.3, -0.1, 0.2], rpy: [0.1, -0.2, 0.3] };
        let text = arm_to_urdf("spatial7", &system.joints, system.tip_offset, &mount);
        let arm = arm_from_urdf(&parse_urdf(&text).unwrap(), &ArmSelection { mount_on_base: mount, ..selection() }).unwrap();
        assert_eq!(arm.joints[1..], system.joints[1..]);
        for (a, b) in arm.joints[0].xyz.iter().chain(&arm.joints[0].rpy).zip(system.joints[0].xyz.iter().chain(&system.joints[0].rpy)) {
            assert!((a - b).abs() < 1e-14, "{a} against {b}");
        }
    }

    /// Splitting a body into two fixed to each other, one rotated and moved, merges back to
    /// the body (mass, centre of mass, inertia about it).
    #[test]
    fn a_fixed_joint_merges_its_child_by_the_parallel_axis_theorem() {
        // Body A in the revolute joint's link frame, body B in a child frame fixed to it at `t`.
        let a = UrdfInertial { origin: Pose { xyz: [0.2, 0.0, 0.1], rpy: [0.0; 3] }, mass: 1.0, inertia: [0.2, 0.0, 0.0, 0.3, 0.0, 0.25] };
        let b = UrdfInertial { origin: Pose { xyz: [0.1, 0.2, 0.0], rpy: [0.3, 0.2, -0.1] }, mass: 2.0, inertia: [0.4, 0.01, 0.0, 0.5, 0.02, 0.35] };
        let t = Pose { xyz: [0.4, -0.1, 0.05], rpy: [-0.2, 0.1, 0.5] };
        let text = format!(
            "<robot name=\"r\"><link name=\"root\"/><link name=\"a\"><inertial><origin xyz=\"{ax}\"/><mass value=\"1\"/><inertia ixx=\"0.2\" ixy=\"0\" ixz=\"0\" iyy=\"0.3\" iyz=\"0\" izz=\"0.25\"/></inertial></link>\
             <link name=\"b\"><inertial><origin xyz=\"0.1 0.2 0\" rpy=\"0.3 0.2 -0.1\"/><mass value=\"2\"/><inertia ixx=\"0.4\" ixy=\"0.01\" ixz=\"0\" iyy=\"0.5\" iyz=\"0.02\" izz=\"0.35\"/></inertial></link>\
             <joint name=\"q\" type=\"revolute\"><parent link=\"root\"/><child link=\"a\"/><axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"10\" velocity=\"2\"/></joint>\
             <joint name=\"f\" type=\"fixed\"><origin xyz=\"0.4 -0.1 0.05\" rpy=\"-0.2 0.1 0.5\"/><parent link=\"a\"/><child link=\"b\"/></joint></robot>",
            ax = "0.2 0 0.1"
        );
        let arm = arm_from_urdf(&parse_urdf(&text).unwrap(), &ArmSelection { tip: Some("b".into()), ..selection() }).unwrap();
        // The truth: both bodies' point masses and rotated inertias summed about the link origin.
        let body_a = (Vector3::from(a.origin.xyz), Matrix3::new(0.2, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.25), a.mass);
        let rt = t.rotation();
        let rb = b.origin.rotation();
        let ib = Matrix3::new(0.4, 0.01, 0.0, 0.01, 0.5, 0.02, 0.0, 0.02, 0.35);
        let body_b = (Vector3::from(t.xyz) + rt * Vector3::from(b.origin.xyz), rt * rb * ib * rb.transpose() * rt.transpose(), b.mass);
        let about_origin = |(c, i, m): &(Vector3<f64>, Matrix3<f64>, f64)| i + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * *m;
        let truth = about_origin(&body_a) + about_origin(&body_b);
        let got = arm.joints[0].body.unwrap();
        let c = Vector3::from(got.com);
        let got_about_origin = got.inertia_matrix() + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * got.mass;
        assert_eq!(got.mass, 3.0);
        assert!((c - (body_a.0 * 1.0 + body_b.0 * 2.0) / 3.0).norm() < 1e-15);
        assert!((got_about_origin - truth).norm() < 1e-14 * truth.norm(), "{got_about_origin} against {truth}");
        // The tip sits at the fixed joint's origin, in the revolute joint's frame.
        assert!((Vector3::from(arm.tip_offset) - Vector3::from(t.xyz)).norm() < 1e-15);
        assert_eq!(arm.limits[0], UrdfLimits { lower: -1.0, upper: 1.0, effort: 10.0, velocity: 2.0 });
        assert_eq!(arm.merged.len(), 1);
    }

    /// A joint off the chain is locked and its link merged; the report says so.
    #[test]
    fn joints_off_the_chain_are_locked_and_listed() {
        let text = "<robot name=\"r\"><link name=\"root\"/>\
            <link name=\"a\"><inertial><mass value=\"1\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link>\
            <link name=\"finger\"><inertial><origin xyz=\"0 0.1 0\"/><mass value=\"0.5\"/><inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial></link>\
            <link name=\"tip\"/>\
            <joint name=\"q\" type=\"revolute\"><parent link=\"root\"/><child link=\"a\"/><axis xyz=\"0 0 1\"/></joint>\
            <joint name=\"g\" type=\"revolute\"><origin xyz=\"1 0 0\"/><parent link=\"a\"/><child link=\"finger\"/><axis xyz=\"0 0 1\"/></joint>\
            <joint name=\"t\" type=\"fixed\"><origin xyz=\"1 0 0\"/><parent link=\"a\"/><child link=\"tip\"/></joint></robot>";
        let robot = parse_urdf(text).unwrap();
        assert!(arm_from_urdf(&robot, &selection()).unwrap_err().to_string().contains("name the tip"));
        let locked = BTreeMap::from([("g".to_string(), std::f64::consts::FRAC_PI_2)]);
        let arm = arm_from_urdf(&robot, &ArmSelection { tip: Some("tip".into()), locked, ..selection() }).unwrap();
        let body = arm.joints[0].body.unwrap();
        // The finger's centre of mass turned a quarter about z: (1 - 0.1, 0, 0).
        assert_eq!(body.mass, 1.5);
        assert!((Vector3::from(body.com) - Vector3::new(0.9 * 0.5 / 1.5, 0.0, 0.0)).norm() < 1e-15);
        assert!(arm.merged.iter().any(|l| l.contains("locked revolute joint g")), "{:?}", arm.merged);
    }

    #[test]
    fn bad_urdfs_are_one_line_errors_naming_the_element() {
        let good_link = |n: &str| format!("<link name=\"{n}\"><inertial><mass value=\"1\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link>");
        let joint = |n: &str, kind: &str, p: &str, c: &str| format!("<joint name=\"{n}\" type=\"{kind}\"><parent link=\"{p}\"/><child link=\"{c}\"/><axis xyz=\"0 0 1\"/></joint>");
        let cases: Vec<(String, Option<&str>, &str)> = vec![
            ("<robot name=\"r\"><link name=\"a\"></robot>".into(), None, "malformed XML"),
            ("<notrobot/>".into(), None, "not <robot>"),
            (format!("<robot name=\"r\"><link name=\"root\"/><link name=\"a\"/>{}</robot>", joint("q", "revolute", "root", "a")), None, "no <inertial> in any link"),
            (format!("<robot name=\"r\">{}<link name=\"a\"/>{}</robot>", good_link("root"), joint("q", "revolute", "root", "a")), None, "moves no mass"),
            (format!("<robot name=\"r\"><link name=\"root\"/><link name=\"a\"><inertial><mass value=\"1\"/></inertial></link>{}</robot>", joint("q", "revolute", "root", "a")), None, "has no <inertia>"),
            (format!("<robot name=\"r\"><link name=\"root\"/>{}{}{}{}</robot>", good_link("a"), good_link("b"), joint("q", "revolute", "root", "a"), joint("p", "revolute", "b", "a")), None, "two parents"),
            (format!("<robot name=\"r\"><link name=\"root\"/><link name=\"a\"><inertial><mass value=\"-1\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link>{}</robot>", joint("q", "revolute", "root", "a")), None, "negative mass"),
            (format!("<robot name=\"r\"><link name=\"root\"/><link name=\"a\"><inertial><mass value=\"1\"/><inertia ixx=\"1\" ixy=\"2\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link>{}</robot>", joint("q", "revolute", "root", "a")), None, "not positive definite"),
            (format!("<robot name=\"r\">{}{}{}{}</robot>", good_link("a"), good_link("b"), joint("q", "revolute", "a", "b"), joint("p", "revolute", "b", "a")), Some("a"), "loop"),
            (format!("<robot name=\"r\"><link name=\"root\"/>{}{}</robot>", good_link("a"), joint("q", "floating", "root", "a")), None, "is floating"),
            (format!("<robot name=\"r\"><link name=\"root\"/>{}{}</robot>", good_link("a"), joint("q", "planar", "root", "a")), None, "is planar"),
            (format!("<robot name=\"r\"><link name=\"root\"/>{}{}</robot>", good_link("a"), joint("q", "prismatic", "root", "a")), None, "is prismatic"),
            (format!("<robot name=\"r\"><link name=\"root\"/>{}{}</robot>", good_link("a"), joint("q", "revolute", "root", "nope")), None, "not defined"),
            (format!("<robot name=\"r\"><link name=\"root\"/>{}<joint name=\"q\" type=\"revolute\"><parent link=\"root\"/><child link=\"a\"/><axis xyz=\"0 nan 1\"/></joint></robot>", good_link("a")), None, "not finite"),
            (format!("<robot name=\"r\"><link name=\"root\"/>{}<joint name=\"q\" type=\"revolute\"><parent link=\"root\"/><child link=\"a\"/><axis xyz=\"0 0 0\"/></joint></robot>", good_link("a")), None, "axis is zero"),
            (format!("<robot name=\"r\"><link name=\"root\"/>{}<joint name=\"q\" type=\"hinge\"><parent link=\"root\"/><child link=\"a\"/></joint></robot>", good_link("a")), None, "unknown type"),
        ];
        for (text, root, expected) in cases {
            let selection = ArmSelection { root: root.map(String::from), ..selection() };
            let err = parse_urdf(&text).and_then(|r| arm_from_urdf(&r, &selection)).expect_err(&text).to_string();
            assert!(err.contains(expected), "{text}: {err}");
            assert!(!err.contains('\n') && err.starts_with("invalid parameter `urdf"), "{err}");
        }
        let selection_of = |root: &str, tip: &str| ArmSelection { root: Some(root.into()), tip: Some(tip.into()), ..selection() };
        let text = format!("<robot name=\"r\"><link name=\"root\"/>{}{}{}{}</robot>", good_link("a"), good_link("b"), joint("q", "revolute", "root", "a"), joint("p", "revolute", "root", "b"));
        let robot = parse_urdf(&text).unwrap();
        assert!(arm_from_urdf(&robot, &selection_of("a", "b")).unwrap_err().to_string().contains("not below the root"));
        assert!(arm_from_urdf(&robot, &selection_of("root", "nope")).unwrap_err().to_string().contains("no link is named"));
        assert!(arm_from_urdf(&robot, &selection_of("nope", "a")).unwrap_err().to_string().contains("no link is named"));
        let huge = " ".repeat(MAX_URDF_BYTES + 1);
        assert!(matches!(parse_urdf(&huge), Err(Error::LimitExceeded { .. })));
    }
}
