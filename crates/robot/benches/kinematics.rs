//! Direct geometric and kinematic models: forward kinematics and the base Jacobian of the RX-90,
//! Puma 560 and Panda, with a reused workspace (no allocation per call), over 1000 random
//! configurations so that no single point is measured.

use criterion::{Criterion, criterion_group, criterion_main};
use kinesight_robot::{Frame, description};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

fn configurations(dof: usize) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    (0..1000).map(|_| (0..dof).map(|_| rng.random_range(-3.0..3.0)).collect()).collect()
}

fn bench(c: &mut Criterion) {
    for name in ["rx90", "puma560", "panda"] {
        let robot = description::load(name).unwrap();
        let qs = configurations(robot.dof());
        let mut data = robot.kinematics_data();
        let mut i = 0;
        c.bench_function(&format!("{name}/forward_kinematics"), |b| {
            b.iter(|| {
                i = (i + 1) % qs.len();
                black_box(
                    robot.forward_kinematics(black_box(&qs[i]), &mut data).unwrap().translation.x,
                )
            })
        });
        c.bench_function(&format!("{name}/base_jacobian"), |b| {
            b.iter(|| {
                i = (i + 1) % qs.len();
                black_box(
                    robot.jacobian(black_box(&qs[i]), &mut data, Frame::Base).unwrap()[(0, 0)],
                )
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
