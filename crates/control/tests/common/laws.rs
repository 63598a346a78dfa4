//! The gains, targets and constraint frame the no-allocation test and the control bench give
//! every law on the Puma 560 (one place, so the bench times what the test checks). Included by
//! `tests/common/mod.rs` and by `benches/control.rs` (`#[path]`).

use kinesight_control::{
    CartesianGains, CartesianTarget, ConstraintFrame, ForceGains, ForceLoop, ImpedanceParameters,
    WrenchReference,
};
use kinesight_spatial::{Pose, Rotation, Wrench};
use nalgebra::Vector6;

/// Settings of the Cartesian, impedance and force laws.
pub struct LawSettings {
    /// The Cartesian target (at rest).
    pub target: CartesianTarget,
    /// Operational-space gains, critically damped at 20 rad/s.
    pub gains: CartesianGains,
    /// Desired impedance: inertia 2, damping 50, stiffness 500.
    pub impedance: ImpedanceParameters,
    /// A measured wrench.
    pub wrench: Wrench,
    /// A surface constraint frame (force along z).
    pub frame: ConstraintFrame,
    /// Force-loop gains of the parallel hybrid law.
    pub force_gains: ForceGains,
    /// The external / velocity hybrid force loop.
    pub force_loop: ForceLoop,
    /// The desired wrench: 10 N along -z.
    pub force: WrenchReference,
}

impl LawSettings {
    /// The settings with the target at `target`.
    pub fn new(target: Pose) -> Self {
        let frame = ConstraintFrame::surface(Rotation::identity());
        Self {
            target: CartesianTarget::at_rest(target),
            gains: CartesianGains::critically_damped(20.0, 20.0).unwrap(),
            impedance: ImpedanceParameters::new(
                Vector6::from_element(2.0),
                Vector6::from_element(50.0),
                Vector6::from_element(500.0),
            )
            .unwrap(),
            wrench: Wrench::new(1.0, 2.0, -10.0, 0.0, 0.1, 0.0),
            frame,
            force_gains: ForceGains {
                kp: Vector6::from_element(100.0),
                kv: Vector6::from_element(20.0),
                ki: Vector6::from_element(50.0),
                stiffness: Vector6::from_element(1e4),
            },
            force_loop: ForceLoop::new(
                Vector6::from_element(1e-4),
                Vector6::from_element(1e-3),
                frame.force_axes(),
                0.05,
            )
            .unwrap(),
            force: WrenchReference::constant(Wrench::new(0.0, 0.0, -10.0, 0.0, 0.0, 0.0)),
        }
    }
}
