//! One plant step of the Puma 560 (friction, rotor inertia, gravity; 1 kHz): the plant alone
//! (semi-implicit Euler, RK4) and with the computed-torque controller (the target,
//! <= 2 us), over 1000 random states.

use criterion::{Criterion, criterion_group, criterion_main};
use kinesight_robot::description;
use kinesight_sim::plant::{Integrator, Plant, PlantConfig};
use kinesight_sim::robot::{JointCommand, JointDriver, SimulatedRobot};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

fn states() -> Vec<([f64; 6], [f64; 6])> {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    (0..1000)
        .map(|_| {
            let q = std::array::from_fn(|_| rng.random_range(-1.5..1.5));
            let qd = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
            (q, qd)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let robot = description::load("puma560").unwrap();
    let states = states();
    for integrator in [Integrator::SemiImplicitEuler, Integrator::Rk4] {
        let config = PlantConfig { integrator, ..PlantConfig::default() };
        let mut plant = Plant::new(robot.clone(), config).unwrap();
        let mut i = 0;
        c.bench_function(&format!("puma560/plant_step_{integrator:?}"), |b| {
            b.iter(|| {
                i = (i + 1) % states.len();
                plant.set_state(&states[i].0, &states[i].1).unwrap();
                black_box(plant.step(black_box(&[1.0, -2.0, 0.5, 0.1, 0.0, 0.2])).unwrap().q[0])
            })
        });
    }
    let mut sim =
        SimulatedRobot::with_computed_torque(robot, PlantConfig::default(), 20.0).unwrap();
    let mut i = 0;
    c.bench_function("puma560/plant_step_with_computed_torque", |b| {
        b.iter(|| {
            i = (i + 1) % states.len();
            let (q, qd) = &states[i];
            sim.set_state(q, qd).unwrap();
            sim.command(JointCommand::Position(black_box(&[0.1; 6]))).unwrap();
            black_box(sim.step().unwrap().q[0])
        })
    });
    let mut i = 0;
    c.bench_function("puma560/set_state_and_command_only", |b| {
        b.iter(|| {
            i = (i + 1) % states.len();
            let (q, qd) = &states[i];
            sim.set_state(q, qd).unwrap();
            sim.command(JointCommand::Position(black_box(&[0.1; 6]))).unwrap();
            black_box(sim.state().q[0])
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
