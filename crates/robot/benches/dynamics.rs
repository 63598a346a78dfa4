//! Dynamic models of the Puma 560 (RTB's parameters, friction and rotor inertia on), the RX-90
//! (illustrative parameters) and the Panda (Gaz et al.'s): inverse dynamics, gravity, inertia
//! matrix, both direct models, regressor, Coriolis matrix; a reused workspace, 1000 random states.

use criterion::{Criterion, criterion_group, criterion_main};
use kinesight_robot::{DynamicsOptions, description};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

struct State {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

fn states(dof: usize) -> Vec<State> {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut v = |s: f64| (0..dof).map(|_| rng.random_range(-s..s)).collect::<Vec<f64>>();
    (0..1000).map(|_| State { q: v(3.0), qd: v(2.0), qdd: v(5.0) }).collect()
}

fn bench(c: &mut Criterion) {
    let options = DynamicsOptions::default();
    for name in ["puma560", "rx90", "panda"] {
        let robot = description::load(name).unwrap();
        let states = states(robot.dof());
        let mut data = robot.dynamics_data();
        let mut i = 0;
        let mut next = || {
            i = (i + 1) % states.len();
            &states[i]
        };
        c.bench_function(&format!("{name}/inverse_dynamics"), |b| {
            b.iter(|| {
                let s = next();
                black_box(
                    robot
                        .inverse_dynamics(black_box(&s.q), &s.qd, &s.qdd, None, options, &mut data)
                        .unwrap()[0],
                )
            })
        });
        c.bench_function(&format!("{name}/gravity_torques"), |b| {
            b.iter(|| black_box(robot.gravity_torques(black_box(&next().q), &mut data).unwrap()[0]))
        });
        c.bench_function(&format!("{name}/inertia_matrix"), |b| {
            b.iter(|| {
                black_box(
                    robot.inertia_matrix(black_box(&next().q), options, &mut data).unwrap()[(0, 0)],
                )
            })
        });
        c.bench_function(&format!("{name}/forward_dynamics_crba_cholesky"), |b| {
            b.iter(|| {
                let s = next();
                black_box(
                    robot
                        .forward_dynamics(black_box(&s.q), &s.qd, &s.qdd, None, options, &mut data)
                        .unwrap()[0],
                )
            })
        });
        c.bench_function(&format!("{name}/forward_dynamics_aba"), |b| {
            b.iter(|| {
                let s = next();
                black_box(
                    robot
                        .forward_dynamics_aba(
                            black_box(&s.q),
                            &s.qd,
                            &s.qdd,
                            None,
                            options,
                            &mut data,
                        )
                        .unwrap()[0],
                )
            })
        });
        let layout = kinesight_robot::dynamics::RegressorLayout::default();
        let mut w = robot.regressor_matrix(layout);
        c.bench_function(&format!("{name}/regressor"), |b| {
            b.iter(|| {
                let s = next();
                robot.regressor(black_box(&s.q), &s.qd, &s.qdd, layout, &mut data, &mut w).unwrap();
                black_box(w[(0, 0)])
            })
        });
        c.bench_function(&format!("{name}/coriolis_matrix"), |b| {
            b.iter(|| {
                let s = next();
                black_box(robot.coriolis_matrix(black_box(&s.q), &s.qd, &mut data).unwrap()[(0, 0)])
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
