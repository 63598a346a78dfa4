//! Timings of one 1 kHz control step of each controller on the Puma 560 (6 dof): the law and
//! every model it evaluates (forward kinematics, Jacobian, Jdot qd, M, H, regressor...).
//! Budget: 3 us per step, no allocation (tests/no_alloc.rs).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use kinesight_control::joint::JointReference;
use kinesight_control::{
    AdaptiveComputedTorque, DecentralizedPid, ExplicitImpedance, ExternalHybrid, ImpedanceForm,
    ImplicitImpedance, OperationalSpaceController, ParallelHybrid, SlidingGains, SlidingMode,
    Twisting, VelocityForceHybrid,
};
use kinesight_robot::dynamics::RegressorLayout;
use kinesight_robot::{DynamicsOptions, description};
use kinesight_spatial::Pose;
use nalgebra::Vector6;

#[path = "../tests/common/laws.rs"]
mod laws;
use laws::LawSettings;

fn states() -> Vec<([f64; 6], [f64; 6])> {
    (0..1000)
        .map(|k| {
            let q = std::array::from_fn(|i| 0.3 + 0.5 * ((7 * k + 3 * i) as f64 * 0.37).sin());
            let qd = std::array::from_fn(|i| 0.8 * ((5 * k + i) as f64 * 0.91).cos());
            (q, qd)
        })
        .collect()
}

fn benches(c: &mut Criterion) {
    let robot = description::load("puma560").unwrap();
    let options = DynamicsOptions::default();
    let xs = states();
    let LawSettings {
        target,
        gains,
        impedance: imp,
        wrench,
        frame,
        force_gains: fg,
        force_loop: clf,
        force,
    } = LawSettings::new(robot.tool_pose(&[0.1, -0.6, 0.4, 0.2, 0.7, -0.3]).unwrap());
    let zero = [0.0; 6];
    let reference = JointReference { q: &zero, qd: &zero, qdd: &zero };
    let mut g = c.benchmark_group("control step, Puma 560");
    let mut k = 0usize;
    let mut next = || {
        k = (k + 1) % xs.len();
        xs[k]
    };

    let mut osc = OperationalSpaceController::new(&robot, gains, options);
    g.bench_function("operational space (Fig. 5.6)", |b| {
        b.iter(|| {
            let (q, qd) = next();
            black_box(osc.torque(&robot, &q, &qd, &target).unwrap()[0])
        })
    });
    let mut implicit = ImplicitImpedance::new(&robot, imp);
    g.bench_function("implicit impedance [5.33]", |b| {
        b.iter(|| {
            let (q, qd) = next();
            black_box(implicit.torque(&robot, &q, &qd, &target).unwrap()[0])
        })
    });
    for (name, form) in [
        ("explicit impedance, joint [5.35]", ImpedanceForm::JointSpace),
        ("explicit impedance, Cartesian", ImpedanceForm::Cartesian),
    ] {
        let mut ctl = ExplicitImpedance::new(&robot, imp, form, options).unwrap();
        g.bench_function(name, |b| {
            b.iter(|| {
                let (q, qd) = next();
                black_box(ctl.torque(&robot, &q, &qd, &target, &wrench).unwrap()[0])
            })
        });
    }
    let mut hybrid = ParallelHybrid::new(&robot, gains, fg, frame, options).unwrap();
    g.bench_function("parallel hybrid (Fig. 5.12)", |b| {
        b.iter(|| {
            let (q, qd) = next();
            black_box(hybrid.torque(&robot, &q, &qd, &target, &force, &wrench, 1e-3).unwrap()[0])
        })
    });
    let mut external = ExternalHybrid::new(&robot, frame, clf);
    let mut osc2 = OperationalSpaceController::new(&robot, gains, options);
    g.bench_function("external hybrid + operational-space inner loop", |b| {
        b.iter(|| {
            let (q, qd) = next();
            let t = external.corrected_target(&target, &force.wrench, &wrench, 1e-3).unwrap();
            black_box(osc2.torque(&robot, &q, &qd, &t).unwrap()[0])
        })
    });
    let mut velocity = VelocityForceHybrid::new(&robot, frame, clf);
    let mut pid6 = DecentralizedPid::new(&[100.0; 6], &[20.0; 6], &[10.0; 6]).unwrap();
    g.bench_function("velocity/force hybrid + joint PID", |b| {
        b.iter(|| {
            let (q, qd) = next();
            let r = *velocity
                .joint_reference(&robot, &q, &Vector6::zeros(), &force.wrench, &wrench, 1e-3)
                .unwrap()
                .as_slice()
                .first()
                .unwrap();
            black_box(r);
            black_box(pid6.torque(&q, &zero, &q, &qd, 1e-3).unwrap()[0])
        })
    });
    let mut pid = DecentralizedPid::new(&[100.0; 6], &[20.0; 6], &[10.0; 6]).unwrap();
    g.bench_function("decentralized PID [5.17]", |b| {
        b.iter(|| {
            let (q, qd) = next();
            black_box(pid.torque(&zero, &zero, &q, &qd, 1e-3).unwrap()[0])
        })
    });
    let sg = SlidingGains::from_bounds(&[5.0; 6], &[1.0; 6], &[1.0; 6], &[1.0; 6], 1.0, &[0.01; 6])
        .unwrap();
    let mut smc = SlidingMode::new(&robot, sg, options).unwrap();
    g.bench_function("sliding mode [5.29]", |b| {
        b.iter(|| {
            let (q, qd) = next();
            black_box(smc.torque(&robot, &q, &qd, &reference).unwrap()[0])
        })
    });
    let mut tw = Twisting::new(&robot, &[5.0; 6], &[2.0; 6], 10.0, 30.0, options).unwrap();
    g.bench_function("twisting", |b| {
        b.iter(|| {
            let (q, qd) = next();
            black_box(tw.torque(&robot, &q, &qd, &reference, 1e-3).unwrap()[0])
        })
    });
    let layout = RegressorLayout::default();
    let mut adaptive = AdaptiveComputedTorque::new(
        &robot,
        layout,
        &[100.0; 6],
        &[20.0; 6],
        &[5.0; 6],
        &vec![1e-6; 6 * layout.per_joint()],
        1e-4,
    )
    .unwrap();
    g.bench_function("adaptive computed torque (78 parameters)", |b| {
        b.iter(|| {
            let (q, qd) = next();
            black_box(adaptive.torque(&q, &qd, &qd, &zero, &zero, &zero, 1e-3).unwrap()[0])
        })
    });
    g.finish();
    let _ = Pose::identity();
}

criterion_group!(control, benches);
criterion_main!(control);
