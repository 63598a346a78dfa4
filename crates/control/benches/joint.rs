//! One control step of each joint-space controller for the Puma 560 (friction and rotor
//! inertia compensated), over 1000 random states; target <= 3 us each.

use criterion::{Criterion, criterion_group, criterion_main};
use kinesight_control::joint::{
    ComputedTorque, FrictionVelocity, JointController, JointGains, JointReference, PdGravity,
    VelocityTracker,
};
use kinesight_robot::{DynamicsOptions, description};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let robot = description::load("puma560").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut v = |s: f64| -> [f64; 6] { std::array::from_fn(|_| rng.random_range(-s..s)) };
    let states: Vec<[[f64; 6]; 5]> =
        (0..1000).map(|_| [v(1.5), v(1.0), v(1.5), v(1.0), v(2.0)]).collect();
    let options = DynamicsOptions::default();
    let mut ct =
        ComputedTorque::new(robot.clone(), options, JointGains::triple_pole(6, 10.0)).unwrap();
    let mut ct_ref = ct.clone().with_friction_velocity(FrictionVelocity::Reference);
    let gains = PdGravity::gains_for(&robot, &[0.0; 6], 10.0).unwrap();
    let mut pd = PdGravity::new(robot.clone(), gains).unwrap();
    let mut tracker = VelocityTracker::new(6);
    tracker.set_command(&[0.1, -0.2, 0.3, 0.0, 0.1, -0.1]).unwrap();
    let mut i = 0;
    let mut next = move || {
        i = (i + 1) % 1000;
        i
    };
    c.bench_function("puma560/computed_torque", |b| {
        b.iter(|| {
            let s = &states[next()];
            black_box(ct.torque(black_box(&s[0]), &s[1], &reference(s), 1e-3).unwrap()[0])
        })
    });
    c.bench_function("puma560/computed_torque_friction_at_reference", |b| {
        b.iter(|| {
            let s = &states[next()];
            black_box(ct_ref.torque(black_box(&s[0]), &s[1], &reference(s), 1e-3).unwrap()[0])
        })
    });
    c.bench_function("puma560/pd_gravity", |b| {
        b.iter(|| {
            let s = &states[next()];
            black_box(pd.torque(black_box(&s[0]), &s[1], &reference(s), 1e-3).unwrap()[0])
        })
    });
    let mut ct2 =
        ComputedTorque::new(robot.clone(), options, JointGains::critically_damped(6, 20.0))
            .unwrap();
    c.bench_function("puma560/velocity_tracker_computed_torque", |b| {
        b.iter(|| {
            let s = &states[next()];
            black_box(tracker.torque(&mut ct2, black_box(&s[0]), &s[1], 1e-3).unwrap()[0])
        })
    });
}

fn reference(s: &[[f64; 6]; 5]) -> JointReference<'_> {
    JointReference { q: &s[2], qd: &s[3], qdd: &s[4] }
}

criterion_group!(benches, bench);
criterion_main!(benches);
