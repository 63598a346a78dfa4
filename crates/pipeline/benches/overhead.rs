//! The loop's own cost per frame, without rendering, detection or dynamics: the toy stages of
//! tests/support/toy_stages.rs (a few additions each) through the supervisor, in lock step on
//! one thread (`ClosedLoop::step`) and on the pipeline's threads (channels and hand-offs), and
//! the frame-to-command latency percentiles of a threaded run (printed after the benches).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use kinesight_pipeline::{ClosedLoop, Mode, PipelineConfig, run};

#[path = "../tests/support/toy_stages.rs"]
#[allow(dead_code)]
mod toy_stages;

use toy_stages::toy_stages;

const FRAMES: usize = 1000;

/// The same point every frame: the run ends with the source (no convergence).
fn still(_: usize) -> u8 {
    60
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("pipeline_overhead");
    group.bench_function("lock_step_closed_loop_step", |b| {
        let mut l = ClosedLoop::new(toy_stages(usize::MAX, still, usize::MAX));
        b.iter(|| black_box(l.step().unwrap()));
    });
    group.bench_function("threads_lock_step_1000_frames", |b| {
        b.iter(|| {
            let summary =
                run(toy_stages(FRAMES, still, usize::MAX), &PipelineConfig::default(), Vec::new())
                    .unwrap();
            black_box(summary.report.iterations)
        });
    });
    group.finish();
    // the percentiles of one threaded lock-step run: from frame to command over the threads
    let config = PipelineConfig { mode: Mode::LockStep, ..PipelineConfig::default() };
    let s = run(toy_stages(2 * FRAMES, still, usize::MAX), &config, Vec::new()).unwrap();
    let p = s.latency.frame_to_command;
    eprintln!(
        "pipeline_overhead: {} frames on threads, frame to command p50 {:.1} us, p99 {:.1} us, \
         max {:.1} us; wall {:.3} s ({:.1} us per frame)",
        s.report.iterations,
        1e6 * p.p50,
        1e6 * p.p99,
        1e6 * p.max,
        s.wall_time,
        1e6 * s.wall_time / s.report.iterations as f64
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
