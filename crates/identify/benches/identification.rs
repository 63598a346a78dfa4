//! Dynamic identification of the Puma 560 (RTB's parameters) from 20 000 samples (20 s at
//! 1 kHz of a Fourier trajectory, torques from the inverse dynamic model plus noise):
//!
//! * `stack+ols`: the base regressor stacked by joint (unit-parameter Newton-Euler at every
//!   sample) and ordinary least squares with sigma_rho, the covariance and %sigma;
//! * `stack+ols-normal-equations`: the same with the normal-equations factorisation;
//! * `stack`, `ols` and `ols-normal-equations` separately;
//! * `sdp`: the standard regressor stacked and the physically consistent fit (clarabel).

use criterion::{Criterion, criterion_group, criterion_main};
use kinesight_identify::base_parameters::{BaseParameterOptions, numeric_base_parameters};
use kinesight_identify::identification::{
    Columns, FourierTrajectory, LeastSquaresOptions, LsMethod, StackOptions,
    ordinary_least_squares, simulate, stack,
};
use kinesight_robot::{DynamicsOptions, description};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let robot = description::load("puma560").unwrap();
    let n = robot.dof();
    let base = numeric_base_parameters(&robot, &BaseParameterOptions::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut coefficients =
        || (0..n).map(|_| (0..5).map(|_| rng.random_range(-0.3..0.3)).collect()).collect();
    let (a, b) = (coefficients(), coefficients());
    let trajectory =
        FourierTrajectory::new(2.0 * std::f64::consts::PI / 10.0, vec![0.0; n], a, b).unwrap();
    // 20 000 samples: 19.999 s at 1 kHz.
    let mut samples =
        simulate(&robot, &trajectory, 1000.0, 19.999, DynamicsOptions::default()).unwrap();
    assert_eq!(samples.len(), 20_000);
    for v in samples.tau.iter_mut() {
        *v += rng.random_range(-0.1..0.1);
    }
    let options = StackOptions::default();
    let ls = LeastSquaresOptions::default();
    let mut group = c.benchmark_group("identification/puma560/20000");
    group.sample_size(10);
    group.bench_function("stack+ols", |bench| {
        bench.iter(|| {
            let system =
                stack(&robot, black_box(&samples), Columns::Base(&base), &options, None).unwrap();
            let estimate = ordinary_least_squares(&system, &ls).unwrap();
            black_box(estimate.relative_std[0])
        })
    });
    let normal = LeastSquaresOptions { method: LsMethod::NormalEquations, ..Default::default() };
    group.bench_function("stack+ols-normal-equations", |bench| {
        bench.iter(|| {
            let system =
                stack(&robot, black_box(&samples), Columns::Base(&base), &options, None).unwrap();
            let estimate = ordinary_least_squares(&system, &normal).unwrap();
            black_box(estimate.relative_std[0])
        })
    });
    group.bench_function("stack", |bench| {
        bench.iter(|| {
            let system =
                stack(&robot, black_box(&samples), Columns::Base(&base), &options, None).unwrap();
            black_box(system.y[0])
        })
    });
    let system = stack(&robot, &samples, Columns::Base(&base), &options, None).unwrap();
    group.bench_function("ols", |bench| {
        bench.iter(|| black_box(ordinary_least_squares(black_box(&system), &ls).unwrap().std[0]))
    });
    group.bench_function("ols-normal-equations", |bench| {
        bench
            .iter(|| black_box(ordinary_least_squares(black_box(&system), &normal).unwrap().std[0]))
    });
    #[cfg(feature = "sdp")]
    {
        use kinesight_identify::identification::consistent::{
            ConsistentOptions, consistent_least_squares,
        };
        let layout = base.layout;
        let nominal = layout.parameters(&robot);
        group.bench_function("sdp", |bench| {
            bench.iter(|| {
                let standard =
                    stack(&robot, black_box(&samples), Columns::Standard(layout), &options, None)
                        .unwrap();
                let fit = consistent_least_squares(
                    &standard,
                    &ConsistentOptions { nominal: Some(nominal.clone()), ..Default::default() },
                )
                .unwrap();
                black_box(fit.values[0])
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
