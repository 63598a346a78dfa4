//! Every joint-space law of this crate behind [`JointController`]: one call shape
//! (`torque(q, qd, reference, dt)`) and one error type ([`JointError`]), so that a simulated
//! robot (kinesight-sim's `SimulatedRobot<C>`) or a driver runs any of them.
//!
//! * [`DecentralizedPid`] [5.17] directly (the reference's acceleration is not used).
//! * [`OnModel`]: a law that takes its estimated model at every call ([`SlidingMode`] [5.29],
//!   [`Twisting`]) with the model it runs on.
//! * [`AdaptiveJoint`]: the adaptive computed torque (Craig-Hsu-Sastry), its measured joint
//!   acceleration the backward difference of the joint velocities (zero at the first call).

use kinesight_robot::Robot;
use nalgebra::DVector;

use crate::adaptive::AdaptiveComputedTorque;
use crate::joint::{JointController, JointError, JointReference};
use crate::pid::DecentralizedPid;
use crate::sliding::{SlidingMode, Twisting};

impl<T: JointController + ?Sized> JointController for Box<T> {
    fn dof(&self) -> usize {
        (**self).dof()
    }

    fn torque(
        &mut self,
        q: &[f64],
        qd: &[f64],
        reference: &JointReference<'_>,
        dt: f64,
    ) -> Result<&[f64], JointError> {
        (**self).torque(q, qd, reference, dt)
    }

    fn reset(&mut self) {
        (**self).reset();
    }
}

impl JointController for DecentralizedPid {
    fn dof(&self) -> usize {
        DecentralizedPid::dof(self)
    }

    fn torque(
        &mut self,
        q: &[f64],
        qd: &[f64],
        reference: &JointReference<'_>,
        dt: f64,
    ) -> Result<&[f64], JointError> {
        Ok(DecentralizedPid::torque(self, reference.q, reference.qd, q, qd, dt)?.as_slice())
    }

    fn reset(&mut self) {
        DecentralizedPid::reset(self);
    }
}

/// A law that takes its estimated model at every call, with that model.
#[derive(Debug, Clone)]
pub struct OnModel<L> {
    /// The law.
    pub law: L,
    /// The model it runs on (its estimate of the robot).
    pub model: Robot,
}

impl<L> OnModel<L> {
    /// `law` on the estimated `model`.
    pub fn new(law: L, model: Robot) -> Self {
        Self { law, model }
    }
}

impl JointController for OnModel<SlidingMode> {
    fn dof(&self) -> usize {
        self.model.dof()
    }

    fn torque(
        &mut self,
        q: &[f64],
        qd: &[f64],
        reference: &JointReference<'_>,
        _dt: f64,
    ) -> Result<&[f64], JointError> {
        Ok(self.law.torque(&self.model, q, qd, reference)?.as_slice())
    }

    /// Sliding mode keeps no state between calls.
    fn reset(&mut self) {}
}

impl JointController for OnModel<Twisting> {
    fn dof(&self) -> usize {
        self.model.dof()
    }

    fn torque(
        &mut self,
        q: &[f64],
        qd: &[f64],
        reference: &JointReference<'_>,
        dt: f64,
    ) -> Result<&[f64], JointError> {
        Ok(self.law.torque(&self.model, q, qd, reference, dt)?.as_slice())
    }

    fn reset(&mut self) {
        self.law.reset();
    }
}

/// The adaptive computed torque with the joint acceleration it adapts on estimated from the
/// joint velocities: `qdd_k = (qd_k - qd_(k-1)) / dt`.
#[derive(Debug, Clone)]
pub struct AdaptiveJoint {
    /// The law (its estimate and parameters).
    pub law: AdaptiveComputedTorque,
    last_qd: DVector<f64>,
    qdd: DVector<f64>,
    started: bool,
}

impl AdaptiveJoint {
    /// `law` behind [`JointController`].
    pub fn new(law: AdaptiveComputedTorque) -> Self {
        let n = law.estimate().dof();
        Self { law, last_qd: DVector::zeros(n), qdd: DVector::zeros(n), started: false }
    }
}

impl JointController for AdaptiveJoint {
    fn dof(&self) -> usize {
        self.law.estimate().dof()
    }

    fn torque(
        &mut self,
        q: &[f64],
        qd: &[f64],
        reference: &JointReference<'_>,
        dt: f64,
    ) -> Result<&[f64], JointError> {
        let n = self.qdd.len();
        if qd.len() != n {
            return Err(JointError::Length { what: "qd", expected: n, got: qd.len() });
        }
        if self.started && dt > 0.0 {
            for i in 0..n {
                self.qdd[i] = (qd[i] - self.last_qd[i]) / dt;
            }
        }
        self.started = true;
        self.last_qd.copy_from_slice(qd);
        let r = reference;
        let tau = self.law.torque(q, qd, self.qdd.as_slice(), r.q, r.qd, r.qdd, dt)?;
        Ok(tau.as_slice())
    }

    /// Forgets the last velocity (the parameter estimate is kept).
    fn reset(&mut self) {
        self.started = false;
        self.qdd.fill(0.0);
    }
}
