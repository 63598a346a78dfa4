//! Every control step allocates nothing once its workspace exists.

use crate::common;

use common::laws::LawSettings;
use kinesight_control::joint::JointReference;
use kinesight_control::{
    AdaptiveComputedTorque, DecentralizedPid, ExplicitImpedance, ExternalHybrid, ImpedanceForm,
    ImplicitImpedance, OperationalSpaceController, ParallelHybrid, SlidingGains, SlidingMode,
    Twisting, VelocityForceHybrid,
};
use kinesight_robot::dynamics::RegressorLayout;
use kinesight_robot::{DynamicsOptions, description};
use kinesight_spatial::Pose;
use kinesight_testkit::allocations;
use nalgebra::Vector6;

#[test]
fn control_steps_do_not_allocate() {
    let robot = description::load("puma560").unwrap();
    let options = DynamicsOptions::default();
    let q = [0.1, -0.6, 0.4, 0.2, 0.7, -0.3];
    let qd = [0.2, 0.1, -0.3, 0.4, 0.0, 0.2];
    let LawSettings {
        target,
        gains,
        impedance: imp,
        wrench,
        frame,
        force_gains,
        force_loop: clf,
        force,
    } = LawSettings::new(Pose::translation(0.01, 0.0, 0.0) * robot.tool_pose(&q).unwrap());
    let mut osc = OperationalSpaceController::new(&robot, gains, options);
    let mut implicit = ImplicitImpedance::new(&robot, imp);
    let mut joint =
        ExplicitImpedance::new(&robot, imp, ImpedanceForm::JointSpace, options).unwrap();
    let mut cart = ExplicitImpedance::new(&robot, imp, ImpedanceForm::Cartesian, options).unwrap();
    let mut hybrid = ParallelHybrid::new(&robot, gains, force_gains, frame, options).unwrap();
    let mut external = ExternalHybrid::new(&robot, frame, clf);
    let mut velocity = VelocityForceHybrid::new(&robot, frame, clf);
    let mut pid = DecentralizedPid::new(&[100.0; 6], &[20.0; 6], &[10.0; 6]).unwrap();
    let sgains =
        SlidingGains::from_bounds(&[5.0; 6], &[1.0; 6], &[1.0; 6], &[1.0; 6], 1.0, &[0.01; 6])
            .unwrap();
    let mut smc = SlidingMode::new(&robot, sgains, options).unwrap();
    let mut tw = Twisting::new(&robot, &[5.0; 6], &[2.0; 6], 10.0, 30.0, options).unwrap();
    let layout = RegressorLayout::default();
    let mut adaptive = AdaptiveComputedTorque::new(
        &robot,
        layout,
        &[100.0; 6],
        &[20.0; 6],
        &[5.0; 6],
        &vec![1e-3; 6 * layout.per_joint()],
        1e-4,
    )
    .unwrap();
    let reference = JointReference { q: &[0.0; 6], qd: &[0.0; 6], qdd: &[0.0; 6] };
    let check = |name: &str, f: &mut dyn FnMut()| {
        f();
        let (n, _) = allocations(|| {
            for _ in 0..3 {
                f();
            }
        });
        assert_eq!(n, 0, "{name} allocated {n} times");
    };
    check("osc", &mut || {
        osc.torque(&robot, &q, &qd, &target).unwrap();
    });
    check("implicit", &mut || {
        implicit.torque(&robot, &q, &qd, &target).unwrap();
    });
    check("explicit joint", &mut || {
        joint.torque(&robot, &q, &qd, &target, &wrench).unwrap();
    });
    check("explicit cartesian", &mut || {
        cart.torque(&robot, &q, &qd, &target, &wrench).unwrap();
    });
    check("parallel hybrid", &mut || {
        hybrid.torque(&robot, &q, &qd, &target, &force, &wrench, 1e-3).unwrap();
    });
    check("external target", &mut || {
        external.corrected_target(&target, &force.wrench, &wrench, 1e-3).unwrap();
    });
    check("external joint", &mut || {
        external.joint_reference(&robot, &q).unwrap();
    });
    check("velocity/force", &mut || {
        velocity
            .joint_reference(&robot, &q, &Vector6::zeros(), &force.wrench, &wrench, 1e-3)
            .unwrap();
    });
    check("pid", &mut || {
        pid.torque(&q, &qd, &qd, &q, 1e-3).unwrap();
    });
    check("sliding", &mut || {
        smc.torque(&robot, &q, &qd, &reference).unwrap();
    });
    check("twisting", &mut || {
        tw.torque(&robot, &q, &qd, &reference, 1e-3).unwrap();
    });
    check("adaptive", &mut || {
        adaptive.torque(&q, &qd, &qd, &q, &qd, &qd, 1e-3).unwrap();
    });
    // The singular path (J^+) too.
    let singular = [0.2, -0.5, 0.3, 0.4, 0.0, 0.1];
    let (n, _) = allocations(|| osc.torque(&robot, &singular, &qd, &target).map(|_| ()));
    assert_eq!(n, 0);
}
