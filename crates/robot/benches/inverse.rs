//! Inverse models on the RX-90 (and the Panda for the redundant numeric IGM): the closed-form IGM
//! (all 8 branches), the numeric IGM to 1e-10 from near the solution and from a fixed generic
//! start, and the 6x6 pseudo-inverse. Inputs are pre-generated (seeded) and cycled through, so no
//! single point is measured; workspaces are reused, so nothing allocates inside the loops.

use criterion::{Criterion, criterion_group, criterion_main};
use kinesight_robot::igm::Rx90Igm;
use kinesight_robot::ik::{IkOptions, IkSolver};
use kinesight_robot::ikm::PseudoInverse;
use kinesight_robot::{Frame, Robot, description};
use kinesight_spatial::Pose;
use nalgebra::Matrix6xX;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

const SAMPLES: usize = 1000;

fn random_q(robot: &Robot, rng: &mut ChaCha8Rng) -> Vec<f64> {
    robot
        .joints()
        .iter()
        .map(|j| match j.limits {
            Some(l) => rng.random_range(l.lower..=l.upper),
            None => rng.random_range(-3.0..3.0),
        })
        .collect()
}

/// (q_true, target, start near q_true) triples whose numeric IGM converges from the start.
fn problems(robot: &Robot, seed: u64, noise: f64) -> Vec<(Vec<f64>, Pose, Vec<f64>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut solver = IkSolver::new(robot, IkOptions::default());
    let mut out = Vec::with_capacity(SAMPLES);
    while out.len() < SAMPLES {
        let q = random_q(robot, &mut rng);
        let target = robot.tool_pose(&q).unwrap();
        let mut start: Vec<f64> = q.iter().map(|v| v + rng.random_range(-noise..noise)).collect();
        robot.clamp_to_limits(&mut start);
        let mut check = start.clone();
        if solver.solve(robot, &target, &mut check).is_ok() {
            out.push((q, target, start));
        }
    }
    out
}

fn bench(c: &mut Criterion) {
    let rx90 = description::load("rx90").unwrap();
    let igm = Rx90Igm::new(&rx90).unwrap();
    let near = problems(&rx90, 1, 0.1);

    let mut i = 0;
    c.bench_function("rx90/igm_closed_form_8_branches", |b| {
        b.iter(|| {
            i = (i + 1) % near.len();
            let (q, target, _) = &near[i];
            black_box(igm.solve(black_box(target), q).unwrap().branches[0].q[0])
        })
    });

    let mut solver = IkSolver::new(&rx90, IkOptions::default());
    let mut q = vec![0.0; 6];
    c.bench_function("rx90/ik_numeric_near_solution_1e-10", |b| {
        b.iter(|| {
            i = (i + 1) % near.len();
            let (_, target, start) = &near[i];
            q.copy_from_slice(start);
            black_box(solver.solve(&rx90, black_box(target), &mut q).unwrap().iterations)
        })
    });

    // From one fixed generic start to random targets: converged or not (the cost of a failure,
    // NotConverged after its iterations, is part of the figure), no restarts.
    let generic = [0.3, -0.4, 0.9, 0.5, 0.8, -0.6];
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let targets: Vec<Pose> =
        (0..SAMPLES).map(|_| rx90.tool_pose(&random_q(&rx90, &mut rng)).unwrap()).collect();
    let mut converged = 0;
    for t in &targets {
        q.copy_from_slice(&generic);
        converged += usize::from(solver.solve(&rx90, t, &mut q).is_ok());
    }
    println!("rx90 numeric IGM from the fixed start: {converged}/{SAMPLES} converge (no restarts)");
    c.bench_function("rx90/ik_numeric_fixed_start_1e-10", |b| {
        b.iter(|| {
            i = (i + 1) % targets.len();
            q.copy_from_slice(&generic);
            black_box(solver.solve(&rx90, black_box(&targets[i]), &mut q).is_ok())
        })
    });

    let mut data = rx90.kinematics_data();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let jacobians: Vec<Matrix6xX<f64>> = (0..SAMPLES)
        .map(|_| {
            rx90.jacobian(&random_q(&rx90, &mut rng), &mut data, Frame::World).unwrap().clone()
        })
        .collect();
    let mut pinv = PseudoInverse::new(6);
    c.bench_function("rx90/pseudo_inverse_6x6", |b| {
        b.iter(|| {
            i = (i + 1) % jacobians.len();
            black_box(pinv.compute(black_box(&jacobians[i])).unwrap()[(0, 0)])
        })
    });

    let panda = description::load("panda").unwrap();
    let near_panda = problems(&panda, 4, 0.1);
    let mut solver = IkSolver::new(&panda, IkOptions::default());
    let mut q = vec![0.0; 7];
    c.bench_function("panda/ik_numeric_near_solution_1e-10", |b| {
        b.iter(|| {
            i = (i + 1) % near_panda.len();
            let (_, target, start) = &near_panda[i];
            q.copy_from_slice(start);
            black_box(solver.solve(&panda, black_box(target), &mut q).unwrap().iterations)
        })
    });
    let mut data = panda.kinematics_data();
    let jacobians: Vec<Matrix6xX<f64>> = (0..SAMPLES)
        .map(|_| {
            panda.jacobian(&random_q(&panda, &mut rng), &mut data, Frame::World).unwrap().clone()
        })
        .collect();
    let mut pinv = PseudoInverse::new(7);
    c.bench_function("panda/pseudo_inverse_7x6", |b| {
        b.iter(|| {
            i = (i + 1) % jacobians.len();
            black_box(pinv.compute(black_box(&jacobians[i])).unwrap()[(0, 0)])
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
