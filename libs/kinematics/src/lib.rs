//! URDF serial chains for cabwipe: extraction of the chain between two links, joint limits,
//! forward kinematics and the geometric Jacobian of a point fixed on the tip link.
//!
//! Conventions (as URDF and ROS define them):
//! - a joint's `origin` is the pose of the joint frame in the parent link frame, with
//!   `rpy` = fixed-axis roll about x, then pitch about y, then yaw about z, i.e.
//!   `R = Rz(yaw) · Ry(pitch) · Rx(roll)`;
//! - the joint motion (rotation about, or translation along, the unit `axis`) is applied after the
//!   origin, in the joint frame; the child link frame is the joint frame after the motion;
//! - the Jacobian is 6×n, linear rows (vx, vy, vz) first, then angular rows (wx, wy, wz), all
//!   expressed in the base frame, columns in chain order.
//!
//! The per-cycle functions ([`Chain::forward`], [`Chain::jacobian`]) write into pre-sized buffers
//! ([`ChainWorkspace`], a 6×n matrix) and never allocate.

pub mod tool;
pub mod tree;

use nalgebra::{Isometry3, Matrix6xX, Point3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Errors of URDF loading and chain extraction. Every variant names the file it concerns.
#[derive(Debug, thiserror::Error)]
pub enum KinematicsError {
    #[error("{path}: cannot read URDF: {reason}")]
    Read { path: PathBuf, reason: String },
    #[error("{path}: malformed URDF: {reason}")]
    Parse { path: PathBuf, reason: String },
    #[error("{path}: link `{link}` is not in the URDF (links: {known})")]
    UnknownLink { path: PathBuf, link: String, known: String },
    #[error(
        "{path}: no serial chain from base link `{base}` to tip link `{tip}` (`{base}` is not an ancestor of `{tip}`)"
    )]
    NoChain { path: PathBuf, base: String, tip: String },
    #[error("{path}: joint `{joint}` on the chain has type `{kind}`, which a serial chain cannot use (revolute, continuous, prismatic and fixed are supported)")]
    UnsupportedJoint { path: PathBuf, joint: String, kind: String },
    #[error("{path}: joint `{joint}` has a zero-length or non-finite axis")]
    BadAxis { path: PathBuf, joint: String },
    #[error("{path}: link `{link}` has more than one parent joint (`{first}` and `{second}`)")]
    TwoParents { path: PathBuf, link: String, first: String, second: String },
    #[error("{path}: joint `{joint}` has a non-finite origin")]
    BadOrigin { path: PathBuf, joint: String },
    #[error("{path}: two {kind}s are named `{name}`")]
    DuplicateName { path: PathBuf, kind: &'static str, name: String },
    #[error("{path}: the joints form a cycle through link `{link}`: a URDF must be a tree")]
    Cycle { path: PathBuf, link: String },
    #[error("{path}: joint `{joint}` on the chain: {reason}")]
    BadLimit { path: PathBuf, joint: String, reason: String },
}

/// Motion type of a movable joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis; `continuous` joints are revolute joints without position limits.
    Revolute,
    /// Translation along the axis.
    Prismatic,
}

/// Limits of a movable joint, from the URDF `<limit>` element. Missing limits are infinite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lower position limit (rad or m); `-inf` when unlimited.
    pub lower: f64,
    /// Upper position limit (rad or m); `+inf` when unlimited.
    pub upper: f64,
    /// Velocity limit (rad/s or m/s); `+inf` when the URDF gives none (or 0).
    pub velocity: f64,
}

/// One movable joint of a chain.
#[derive(Debug, Clone)]
pub struct ChainJoint {
    pub name: String,
    pub kind: JointKind,
    /// Unit axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    pub limits: JointLimits,
    /// Fixed transform from the previous movable joint's child frame (or the base link, for the
    /// first joint) to this joint's frame, all fixed joints in between composed into it.
    pub pre: Isometry3<f64>,
}

/// The serial chain between two links of a URDF.
#[derive(Debug, Clone)]
pub struct Chain {
    base: String,
    tip: String,
    joints: Vec<ChainJoint>,
    /// Fixed transform from the last movable joint's child frame to the tip link frame.
    tip_offset: Isometry3<f64>,
}

/// Pre-sized per-joint buffers filled by [`Chain::forward`] and read by [`Chain::jacobian`].
#[derive(Debug, Clone)]
pub struct ChainWorkspace {
    /// World (base-frame) axis of each movable joint.
    axes: Vec<Vector3<f64>>,
    /// World (base-frame) origin of each movable joint frame.
    origins: Vec<Point3<f64>>,
    /// Pose of the tip link in the base frame.
    tip: Isometry3<f64>,
}

impl ChainWorkspace {
    /// Pose of the tip link in the base frame from the last [`Chain::forward`].
    pub fn tip_pose(&self) -> &Isometry3<f64> {
        &self.tip
    }
}

/// Each link's parent joint, checked: unique link and joint names, one parent per link, no cycle.
fn parent_joints<'r>(
    robot: &'r urdf_rs::Robot,
    path: &Path,
) -> Result<HashMap<&'r str, &'r urdf_rs::Joint>, KinematicsError> {
    let p = || path.to_path_buf();
    // Link names and joint names live in separate maps: URDFs such as Baxter's reuse names.
    // Within each, a name is unique.
    let mut names = std::collections::HashSet::new();
    for l in &robot.links {
        if !names.insert(l.name.as_str()) {
            return Err(KinematicsError::DuplicateName { path: p(), kind: "link", name: l.name.clone() });
        }
    }
    names.clear();
    for j in &robot.joints {
        if !names.insert(j.name.as_str()) {
            return Err(KinematicsError::DuplicateName { path: p(), kind: "joint", name: j.name.clone() });
        }
    }
    let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
    for j in &robot.joints {
        if let Some(prev) = parent_joint.insert(j.child.link.as_str(), j) {
            return Err(KinematicsError::TwoParents {
                path: p(),
                link: j.child.link.clone(),
                first: prev.name.clone(),
                second: j.name.clone(),
            });
        }
    }
    // A tree: walking up from any link ends at a root within as many steps as there are joints.
    for start in robot.links.iter().map(|l| l.name.as_str()) {
        let mut link = start;
        for _ in 0..=robot.joints.len() {
            match parent_joint.get(link) {
                Some(j) => link = j.parent.link.as_str(),
                None => break,
            }
        }
        if parent_joint.contains_key(link) {
            return Err(KinematicsError::Cycle { path: p(), link: link.to_string() });
        }
    }
    Ok(parent_joint)
}

/// The moving joints of the base → tip path, each with the fixed transforms before it folded in;
/// the fixed transform after the last one.
fn chain_joints(
    path_joints: Vec<&urdf_rs::Joint>,
    path: &Path,
) -> Result<(Vec<ChainJoint>, Isometry3<f64>), KinematicsError> {
    let p = || path.to_path_buf();
    let mut joints = Vec::new();
    let mut acc = Isometry3::identity();
    for j in path_joints {
        if j.origin.xyz.0.iter().chain(j.origin.rpy.0.iter()).any(|v| !v.is_finite()) {
            return Err(KinematicsError::BadOrigin { path: p(), joint: j.name.clone() });
        }
        let origin = pose_to_isometry(&j.origin);
        let kind = match j.joint_type {
            urdf_rs::JointType::Fixed => {
                acc *= origin;
                continue;
            }
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => JointKind::Revolute,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            ref other => {
                return Err(KinematicsError::UnsupportedJoint {
                    path: p(),
                    joint: j.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                })
            }
        };
        let a = Vector3::from(j.axis.xyz.0);
        let norm = a.norm();
        if !(norm.is_finite() && norm > 1e-12) {
            return Err(KinematicsError::BadAxis { path: p(), joint: j.name.clone() });
        }
        // URDF requires <limit> with a positive velocity on revolute and prismatic joints; the
        // IK and the bridge clamp to it, so a missing or non-positive one is an error here.
        let bad = |reason: String| KinematicsError::BadLimit { path: p(), joint: j.name.clone(), reason };
        let v = j.limit.velocity;
        if j.joint_type != urdf_rs::JointType::Continuous && !(v > 0.0 && v.is_finite()) {
            return Err(bad(format!(
                "velocity limit {v} is not positive (a {} joint needs <limit velocity=\"...\"> in rad/s or m/s)",
                format!("{:?}", j.joint_type).to_lowercase()
            )));
        }
        if !(j.limit.lower.is_finite() && j.limit.upper.is_finite()) || j.limit.lower > j.limit.upper {
            return Err(bad(format!(
                "position limits [{}, {}] are not a finite interval",
                j.limit.lower, j.limit.upper
            )));
        }
        let limits = if j.joint_type == urdf_rs::JointType::Continuous {
            JointLimits { lower: f64::NEG_INFINITY, upper: f64::INFINITY, velocity: vel_limit(j.limit.velocity) }
        } else {
            let (lo, hi) = (j.limit.lower, j.limit.upper);
            // URDF < 1.2 writes no limits as 0/0 on a revolute joint; treat that as unlimited.
            let (lo, hi) = if lo == 0.0 && hi == 0.0 { (f64::NEG_INFINITY, f64::INFINITY) } else { (lo, hi) };
            JointLimits { lower: lo, upper: hi, velocity: vel_limit(j.limit.velocity) }
        };
        joints.push(ChainJoint { name: j.name.clone(), kind, axis: Unit::new_normalize(a), limits, pre: acc * origin });
        acc = Isometry3::identity();
    }
    Ok((joints, acc))
}

fn pose_to_isometry(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = pose.xyz.0;
    let [r, p, yaw] = pose.rpy.0;
    // nalgebra's from_euler_angles(roll, pitch, yaw) is Rz(yaw)·Ry(pitch)·Rx(roll), the URDF rule.
    let rot = Rotation3::from_euler_angles(r, p, yaw);
    Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::from_rotation_matrix(&rot))
}

impl Chain {
    /// Loads `path` and extracts the chain from `base` to `tip`.
    pub fn from_urdf_file(path: &Path, base: &str, tip: &str) -> Result<Self, KinematicsError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| KinematicsError::Read { path: path.to_path_buf(), reason: e.to_string() })?;
        Self::from_urdf_str(&text, path, base, tip)
    }

    /// Parses URDF text (`path` is used in error messages only) and extracts the chain.
    pub fn from_urdf_str(text: &str, path: &Path, base: &str, tip: &str) -> Result<Self, KinematicsError> {
        let robot = urdf_rs::read_from_string(text)
            .map_err(|e| KinematicsError::Parse { path: path.to_path_buf(), reason: e.to_string() })?;
        Self::from_robot(&robot, path, base, tip)
    }

    /// Extracts the chain from an already parsed URDF.
    pub fn from_robot(robot: &urdf_rs::Robot, path: &Path, base: &str, tip: &str) -> Result<Self, KinematicsError> {
        let p = || path.to_path_buf();
        let known = || {
            let mut names: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
            names.sort_unstable();
            names.join(", ")
        };
        for link in [base, tip] {
            if !robot.links.iter().any(|l| l.name == link) {
                return Err(KinematicsError::UnknownLink { path: p(), link: link.to_string(), known: known() });
            }
        }
        let parent_joint = parent_joints(robot, path)?;
        // Walk from the tip up to the base.
        let mut path_joints: Vec<&urdf_rs::Joint> = Vec::new();
        let mut link = tip;
        while link != base {
            match parent_joint.get(link) {
                Some(j) => {
                    path_joints.push(j);
                    link = j.parent.link.as_str();
                    if path_joints.len() > robot.joints.len() {
                        // A cycle: cannot be a tree.
                        return Err(KinematicsError::NoChain { path: p(), base: base.into(), tip: tip.into() });
                    }
                }
                None => {
                    return Err(KinematicsError::NoChain { path: p(), base: base.into(), tip: tip.into() });
                }
            }
        }
        path_joints.reverse();

        let (joints, acc) = chain_joints(path_joints, path)?;
        Ok(Chain { base: base.to_string(), tip: tip.to_string(), joints, tip_offset: acc })
    }

    /// Builds a chain directly (used by tests and by robots described in code).
    pub fn from_parts(base: &str, tip: &str, joints: Vec<ChainJoint>, tip_offset: Isometry3<f64>) -> Self {
        Chain { base: base.into(), tip: tip.into(), joints, tip_offset }
    }

    pub fn base(&self) -> &str {
        &self.base
    }
    pub fn tip(&self) -> &str {
        &self.tip
    }
    /// An upper bound (m) on the tip's distance from the base in any configuration: the
    /// lengths of the fixed offsets between joints added up, plus each prismatic joint's longest
    /// travel (infinite for an unlimited one).
    pub fn reach(&self) -> f64 {
        let offsets: f64 = self.joints.iter().map(|j| j.pre.translation.vector.norm()).sum::<f64>()
            + self.tip_offset.translation.vector.norm();
        let travel: f64 = self
            .joints
            .iter()
            .filter(|j| j.kind == JointKind::Prismatic)
            .map(|j| j.limits.lower.abs().max(j.limits.upper.abs()))
            .sum();
        offsets + travel
    }

    /// Number of movable joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }
    pub fn joints(&self) -> &[ChainJoint] {
        &self.joints
    }
    pub fn joint_names(&self) -> impl Iterator<Item = &str> {
        self.joints.iter().map(|j| j.name.as_str())
    }
    pub fn limits(&self) -> impl Iterator<Item = &JointLimits> {
        self.joints.iter().map(|j| &j.limits)
    }

    /// A workspace sized for this chain. Allocates; create it once, outside the control loop.
    pub fn workspace(&self) -> ChainWorkspace {
        let n = self.dof();
        ChainWorkspace {
            axes: vec![Vector3::zeros(); n],
            origins: vec![Point3::origin(); n],
            tip: Isometry3::identity(),
        }
    }

    /// A 6×n Jacobian buffer for this chain. Allocates; create it once.
    pub fn jacobian_buffer(&self) -> Matrix6xX<f64> {
        Matrix6xX::zeros(self.dof())
    }

    /// Forward kinematics: fills `ws` with the joint axes and origins in the base frame and
    /// returns the tip link pose. `q.len()` must equal [`Chain::dof`] (checked with a panic-free
    /// early return of `None`).
    pub fn forward(&self, q: &[f64], ws: &mut ChainWorkspace) -> Option<Isometry3<f64>> {
        if q.len() != self.dof() || ws.axes.len() != self.dof() {
            return None;
        }
        let mut t = Isometry3::identity();
        for (i, j) in self.joints.iter().enumerate() {
            t *= j.pre;
            ws.axes[i] = t.rotation * j.axis.into_inner();
            ws.origins[i] = Point3::from(t.translation.vector);
            t *= joint_motion(j, q[i]);
        }
        t *= self.tip_offset;
        ws.tip = t;
        Some(t)
    }

    /// Tip pose only (convenience; uses a temporary workspace and so allocates).
    pub fn tip_pose(&self, q: &[f64]) -> Option<Isometry3<f64>> {
        let mut ws = self.workspace();
        self.forward(q, &mut ws)
    }

    /// Geometric Jacobian of the point `point_in_tip` (coordinates in the tip link frame), from
    /// the state left in `ws` by [`Chain::forward`]. Writes into `jac` (6×n) and returns the
    /// point's base-frame position. Returns `None` if `jac` has the wrong size.
    pub fn jacobian(
        &self,
        ws: &ChainWorkspace,
        point_in_tip: &Vector3<f64>,
        jac: &mut Matrix6xX<f64>,
    ) -> Option<Point3<f64>> {
        if jac.ncols() != self.dof() {
            return None;
        }
        let p = ws.tip * Point3::from(*point_in_tip);
        for (i, j) in self.joints.iter().enumerate() {
            let z = ws.axes[i];
            let (lin, ang) = match j.kind {
                JointKind::Revolute => (z.cross(&(p - ws.origins[i])), z),
                JointKind::Prismatic => (z, Vector3::zeros()),
            };
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&ang);
        }
        Some(p)
    }
}

fn vel_limit(v: f64) -> f64 {
    if v > 0.0 && v.is_finite() {
        v
    } else {
        f64::INFINITY
    }
}

fn joint_motion(j: &ChainJoint, q: f64) -> Isometry3<f64> {
    match j.kind {
        JointKind::Revolute => {
            Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&j.axis, q))
        }
        JointKind::Prismatic => {
            Isometry3::from_parts(Translation3::from(j.axis.into_inner() * q), UnitQuaternion::identity())
        }
    }
}

/// `cabwipe kin`'s answer: the chain's joint names, the joints, the point fixed on the tip (in
/// tip coordinates) and its position in the base, the tip's rotation, and the point Jacobian
/// (6 × n, linear rows first); `urdf`, `base`, `tip` as the caller names them.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PointReport {
    pub urdf: String,
    pub base: String,
    pub tip: String,
    pub joint_names: Vec<String>,
    pub q: Vec<f64>,
    pub point: [f64; 3],
    pub position: [f64; 3],
    pub rotation: [[f64; 3]; 3],
    pub jacobian: Vec<Vec<f64>>,
}

/// The [`PointReport`] at `q`; `None` when `q` does not fit the chain.
pub fn point_report(chain: &Chain, q: &[f64], point: [f64; 3]) -> Option<PointReport> {
    let mut ws = chain.workspace();
    let tip = chain.forward(q, &mut ws)?;
    let mut jac = chain.jacobian_buffer();
    let p = chain.jacobian(&ws, &Vector3::from(point), &mut jac)?;
    let r = tip.rotation.to_rotation_matrix();
    Some(PointReport {
        urdf: String::new(),
        base: String::new(),
        tip: String::new(),
        joint_names: chain.joint_names().map(String::from).collect(),
        q: q.to_vec(),
        point,
        position: [p.x, p.y, p.z],
        rotation: std::array::from_fn(|i| std::array::from_fn(|k| r[(i, k)])),
        jacobian: (0..6).map(|i| (0..chain.dof()).map(|k| jac[(i, k)]).collect()).collect(),
    })
}

#[cfg(test)]
mod tests;
