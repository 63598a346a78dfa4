//! Serial robot chains in the Khalil-Kleinfinger convention (Dombre & Khalil, chapter 1).
//!
//! * [`Robot`] is the constant model (joints, base frame Z, tool frame E); per-call workspaces
//!   such as [`KinematicsData`] hold everything the models write, so that evaluating a model
//!   allocates nothing (Pinocchio's model/data split).
//! * Robots are described in TOML files ([`description`]) in Khalil-Kleinfinger or standard
//!   Denavit-Hartenberg form, or imported from URDF ([`urdf`]).
//! * Modules by model: [`geometry`] (direct geometric model), [`jacobian`] (kinematic model),
//!   [`igm`] (closed-form inverse geometric models), [`ik`] (numeric inverse geometric model),
//!   [`ikm`] (inverse kinematic model), [`dexterity`] (local performance measures, section 3.6).

pub mod description;
pub mod dexterity;
pub mod dynamics;
mod error;
pub mod geometry;
pub mod igm;
pub mod ik;
pub mod ikm;
mod inertia;
pub mod jacobian;
mod model;
pub mod urdf;

pub use dynamics::{DynamicsData, DynamicsOptions};
pub use error::RobotError;
pub use geometry::KinematicsData;
pub use inertia::{JointDrive, LinkInertia};
pub use jacobian::Frame;
pub use model::{DhParameters, EncoderMap, Joint, JointType, Limits, MdhParameters, Robot};
