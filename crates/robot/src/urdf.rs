//! URDF import for serial chains.
//!
//! A URDF joint is `origin` (xyz, rpy) followed by a motion about `axis`. It is mapped exactly to
//! the chain model: the joint frame is `origin * A` with `A` the rotation taking z to the axis, the
//! motion is about z, and the `A^T` that brings the URDF child link frame back is folded into the
//! next joint's placement (or the tool frame). Fixed joints are folded the same way.

use std::collections::HashMap;
use std::path::Path;

use kinesight_spatial::Pose;
use nalgebra::{Rotation3, Translation3, Unit, Vector3};

use crate::{Joint, JointType, Robot, RobotError};

/// Builds a robot from URDF text: the chain from the root link to `tip` (default: the only leaf
/// link). `path` is used in error messages. The tool frame is the tip link's frame.
pub fn from_urdf_str(text: &str, tip: Option<&str>, path: &Path) -> Result<Robot, RobotError> {
    let error = |message: String| RobotError::Urdf { path: path.to_path_buf(), message };
    let urdf = urdf_rs::read_from_string(text).map_err(|e| error(e.to_string()))?;
    let by_child: HashMap<&str, &urdf_rs::Joint> =
        urdf.joints.iter().map(|j| (j.child.link.as_str(), j)).collect();
    let parents: std::collections::HashSet<&str> =
        urdf.joints.iter().map(|j| j.parent.link.as_str()).collect();
    let tip = match tip {
        Some(t) => {
            if !urdf.links.iter().any(|l| l.name == t) {
                return Err(error(format!("no link named `{t}`")));
            }
            t.to_string()
        }
        None => {
            let leaves: Vec<&str> = urdf
                .links
                .iter()
                .map(|l| l.name.as_str())
                .filter(|n| !parents.contains(n))
                .collect();
            match leaves.as_slice() {
                [one] => one.to_string(),
                [] => return Err(error("no leaf link: the joints form a loop".into())),
                many => {
                    return Err(error(format!(
                        "the robot is a tree with leaves {}: name the tip link",
                        many.join(", ")
                    )));
                }
            }
        }
    };
    // Walk up from the tip to the root.
    let mut chain = Vec::new();
    let mut link = tip.as_str();
    while let Some(joint) = by_child.get(link) {
        if chain.len() > urdf.joints.len() {
            return Err(error("the joints form a loop".into()));
        }
        chain.push(*joint);
        link = joint.parent.link.as_str();
    }
    chain.reverse();

    let mut joints = Vec::new();
    let mut pending = Pose::identity();
    for j in chain {
        let origin = Pose::from_parts(
            Translation3::new(j.origin.xyz[0], j.origin.xyz[1], j.origin.xyz[2]),
            Rotation3::from_euler_angles(j.origin.rpy[0], j.origin.rpy[1], j.origin.rpy[2]),
        );
        let joint_type = match j.joint_type {
            urdf_rs::JointType::Fixed => {
                pending *= origin;
                continue;
            }
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => JointType::Revolute,
            urdf_rs::JointType::Prismatic => JointType::Prismatic,
            ref other => {
                return Err(error(format!(
                    "joint `{}` is {other:?}: only revolute, continuous, prismatic and fixed joints make a serial chain",
                    j.name
                )));
            }
        };
        if j.mimic.is_some() {
            return Err(error(format!("joint `{}` mimics another joint: not supported", j.name)));
        }
        let axis = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
        if axis.iter().any(|v| !v.is_finite()) || axis.norm() <= 1e-12 {
            return Err(error(format!("joint `{}` has a zero or non-finite axis", j.name)));
        }
        let align = z_to(&Unit::new_normalize(axis));
        let placement = pending * origin * Pose::from_parts(Translation3::identity(), align);
        let mut joint = Joint::from_placement(j.name.clone(), joint_type, placement, 0.0, 0.0);
        if !matches!(j.joint_type, urdf_rs::JointType::Continuous) {
            let (lo, hi) = (j.limit.lower, j.limit.upper);
            if lo.is_finite() && hi.is_finite() && lo < hi {
                joint = joint.with_limits(lo, hi);
            }
        }
        joints.push(joint);
        pending = Pose::from_parts(Translation3::identity(), align.inverse());
    }
    if joints.is_empty() {
        return Err(error(format!("no moving joint between the root and `{tip}`")));
    }
    Ok(Robot::new(urdf.name, joints).with_tool(pending))
}

/// A rotation taking the z axis onto `axis`.
fn z_to(axis: &Unit<Vector3<f64>>) -> Rotation3<f64> {
    let z = Vector3::z();
    Rotation3::rotation_between(&z, axis)
        .unwrap_or_else(|| Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI))
}
