//! The online jerk-limited step allocates nothing: the counting global allocator sees no
//! allocation over planning, replanning and continuing cycles once the generator exists. Nor
//! does the reachability-analysis time-optimal parameterisation once its planner and output
//! have held a problem of the size.

use kinesight_testkit::allocations;
use kinesight_trajectory::JointTrajectory;
use kinesight_trajectory::otg::{
    DofLimits, DofState, JerkLimitedTrajectory, OnlineGenerator, OtgInput, OtgStatus, Planner,
};
use kinesight_trajectory::topp::{
    Discretization, PathDynamics, SplinePath, ToppLimits, ToppOptions,
};
use kinesight_trajectory::topp_ra::ReachabilityPlanner;

#[test]
fn online_cycles_and_plans_do_not_allocate() {
    let mut inp = OtgInput::new(6, DofLimits::symmetric(1.0, 2.0, 10.0));
    for i in 0..6 {
        inp.current[i] = DofState::new(0.1 * i as f64, 0.2, -0.3);
        inp.target[i] = DofState::new(1.0 - 0.3 * i as f64, 0.0, 0.0);
    }
    let mut generator = OnlineGenerator::new(6, 0.001).unwrap();
    let mut planner = Planner::new(6);
    let mut traj = JerkLimitedTrajectory::new(6);
    let mut next = vec![DofState::default(); 6];
    // warm up: the first plan sizes every buffer
    generator.update(&inp, &mut next).unwrap();
    planner.plan(&inp, &mut traj).unwrap();
    let (count, ()) = allocations(|| {
        for k in 0..2000 {
            if k % 100 == 0 {
                // a new target every 100 cycles: a full replan
                for (i, t) in inp.target.iter_mut().enumerate() {
                    t.position = ((k / 100 + i) as f64 * 0.37).sin();
                }
            }
            if generator.update(&inp, &mut next).unwrap() == OtgStatus::Working {
                inp.current.copy_from_slice(&next);
            }
            planner.plan(&inp, &mut traj).unwrap();
            std::hint::black_box(traj.duration());
        }
    });
    assert_eq!(count, 0, "allocations in the online loop");
    assert!(generator.replans() >= 20);
}

#[test]
fn reachability_plans_do_not_allocate() {
    let robot = kinesight_robot::description::load("puma560").unwrap();
    let path = SplinePath::through(&[
        vec![0.0, -0.6, 0.4, 0.0, 0.5, 0.0],
        vec![0.9, -0.2, 0.2, 0.6, 0.9, 0.7],
        vec![1.6, 0.3, -0.5, 1.1, 0.2, 1.4],
    ])
    .unwrap();
    let torque = vec![97.6, 186.4, 89.4, 24.2, 20.1, 21.3];
    let limits = [
        ToppLimits {
            max_torque: torque.clone(),
            max_velocity: Some(vec![6.5, 6.5, 6.5, 4.5, 4.5, 4.5]),
            max_acceleration: None,
        },
        ToppLimits {
            max_torque: torque,
            max_velocity: None,
            max_acceleration: Some(vec![8.0, 8.0, 10.0, 20.0, 20.0, 20.0]),
        },
    ];
    let problems: Vec<PathDynamics> =
        [100, 60].iter().map(|&n| PathDynamics::compute(&robot, &path, n).unwrap()).collect();
    let mut planner = ReachabilityPlanner::with_capacity(100, 6);
    // warm up: the first plan sizes the output
    let mut out = planner.solve(&problems[0], &limits[1], &ToppOptions::default()).unwrap();
    let mut total = 0.0;
    let (count, ()) = allocations(|| {
        for k in 0..40 {
            let options = ToppOptions {
                discretization: if k % 2 == 0 {
                    Discretization::Interpolation
                } else {
                    Discretization::Collocation
                },
                end_speed: if k % 3 == 0 { 0.3 } else { 0.0 },
                ..ToppOptions::default()
            };
            planner.plan(&problems[k % 2], &limits[(k / 2) % 2], &options, &mut out).unwrap();
            total += std::hint::black_box(out.duration);
        }
    });
    assert_eq!(count, 0, "allocations in reachability plans");
    assert!(total > 0.0);
}
