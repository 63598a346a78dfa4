//! One closed-loop step of the default scenario (the target: >= 100 Hz on one core):
//! render 640x480, detect the tag (AprilTag 3, one thread), planar pose with VVS, the IBVS law
//! through the arm's Jacobian, and 40 plant steps at 1 kHz under computed torque. Steps are
//! taken along the real convergence (the loop is rebuilt, untimed, when it converges).

use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use kinesight_pipeline::scenario::{Scenario, SimLoop};

fn bench(c: &mut Criterion) {
    let scenario = Scenario::load("ibvs-apriltag").unwrap();
    let mut group = c.benchmark_group("closed_loop");
    group.bench_function("ibvs_apriltag_step", |b| {
        let mut closed: Option<SimLoop> = None;
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let l = closed.get_or_insert_with(|| scenario.build().unwrap());
                let t = Instant::now();
                let d = l.step().unwrap().expect("a simulated camera never ends");
                total += t.elapsed();
                if d.stop.is_some() {
                    closed = None;
                }
            }
            total
        });
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
