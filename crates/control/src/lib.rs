//! Robot control (Dombre & Khalil, chapter 5).
//!
//! * [`joint`]: computed torque in joint space [5.9]-[5.12] and PD + gravity compensation.
//! * [`task`]: the task-space workspace (J, `Jdot qd`, M, H, J^-1 or J^+) the operational-space
//!   laws share.
//! * [`operational`]: dynamic control in operational space (Fig. 5.6).
//! * [`force`]: 1-dof force control [5.38] and the outer force loop of external hybrid control.
//! * [`pid`]: decentralized PID per joint [5.17] with anti-windup and Routh's condition.
//! * [`sliding`]: sliding-mode control [5.18]-[5.29] with a boundary layer, and twisting.
//! * [`adaptive`]: Craig-Hsu-Sastry adaptive computed torque with parameter projection.
//! * [`actuator`]: the actuator layer [5.2]-[5.8].
//! * [`joint_laws`]: every joint-space law behind [`joint::JointController`] (one call shape,
//!   one error type): PID, sliding mode and twisting on their model, the adaptive law.
//! * [`hybrid`]: constrained-space decoupling, parallel hybrid (and velocity/force) and
//!   external hybrid position/force control.
//! * [`impedance`]: implicit [5.33] and explicit ([5.35], Cartesian) impedance control.

#![warn(missing_docs)]
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

pub mod actuator;
pub mod adaptive;
mod error;
pub mod force;
pub mod hybrid;
pub mod impedance;
pub mod joint;
pub mod joint_laws;
mod linalg;
pub mod operational;
pub mod pid;
pub mod sliding;
pub mod task;

pub use actuator::Actuators;
pub use adaptive::AdaptiveComputedTorque;
pub use error::ControlError;
pub use force::{ForceFeedforward, ForceLoop, ForceReference, MassSpringForceControl};
pub use hybrid::{
    ConstraintFrame, ExternalHybrid, ForceGains, ParallelHybrid, VelocityForceHybrid,
    WrenchReference, displace,
};
pub use impedance::{ExplicitImpedance, ImpedanceForm, ImpedanceParameters, ImplicitImpedance};
pub use joint_laws::{AdaptiveJoint, OnModel};
pub use linalg::{sat, sign};
pub use operational::{CartesianGains, OperationalSpaceController};
pub use pid::{DecentralizedPid, routh_integral_limit, routh_stable, triple_pole_gains};
pub use sliding::{SlidingGains, SlidingMode, Twisting};
pub use task::{CartesianTarget, TaskDynamics, jdot_qd, resolve_twist};
