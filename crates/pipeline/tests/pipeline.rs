//! The threaded pipeline against the single-threaded closed loop, and its safety paths.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use kinesight_pipeline::scenario::Scenario;
use kinesight_pipeline::{
    Event, EventKind, FrameLog, Mode, PipelineConfig, PipelineError, RunInfo, Sink, SinkError,
    Summary, run,
};
use kinesight_stage::{LostReason, StopReason};

fn scenario(name: &str) -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../../calib/scenarios/{name}.toml"));
    Scenario::from_file(&path).unwrap()
}

fn with_text(name: &str, edit: impl Fn(String) -> String) -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../../calib/scenarios/{name}.toml"));
    Scenario::from_toml_str(&edit(std::fs::read_to_string(path).unwrap()), name).unwrap()
}

/// What a probe saw: frames, events, started, finished.
type Seen = Arc<Mutex<(usize, Vec<Event>, bool, bool)>>;

/// Counts what it is given; fails or interrupts on request.
#[derive(Default)]
struct Probe {
    seen: Seen,
    fail_at: Option<usize>,
    interrupt_at: Option<(usize, Arc<AtomicBool>)>,
}

impl Sink for Probe {
    fn start(&mut self, info: &RunInfo) -> Result<(), SinkError> {
        assert!(info.frame_period > 0.0);
        self.seen.lock().unwrap().2 = true;
        Ok(())
    }
    fn frame(&mut self, log: &FrameLog) -> Result<(), SinkError> {
        let mut seen = self.seen.lock().unwrap();
        assert_eq!(log.record.iteration, seen.0, "frames arrive in order, none lost");
        seen.0 += 1;
        if self.fail_at == Some(log.record.iteration) {
            return Err("the probe sink fails".into());
        }
        if let Some((k, flag)) = &self.interrupt_at
            && *k == log.record.iteration
        {
            flag.store(true, Ordering::SeqCst);
        }
        Ok(())
    }
    fn event(&mut self, event: &Event) -> Result<(), SinkError> {
        self.seen.lock().unwrap().1.push(event.clone());
        Ok(())
    }
    fn finish(&mut self, _summary: Option<&Summary>) -> Result<(), SinkError> {
        self.seen.lock().unwrap().3 = true;
        Ok(())
    }
}

#[test]
fn lock_step_pipeline_equals_the_closed_loop_and_itself() {
    let s = scenario("ibvs-apriltag");
    let reference = s.run().unwrap();
    let a = run(s.build().unwrap().into_stages(), &PipelineConfig::default(), vec![]).unwrap();
    let b = run(s.build().unwrap().into_stages(), &PipelineConfig::default(), vec![]).unwrap();
    let json = |x: &dyn erased::Json| x.json();
    assert_eq!(json(&a.report), json(&reference), "threads change nothing in lock step");
    assert_eq!(json(&a.report), json(&b.report));
    assert_eq!(
        serde_json::to_string(&a.events).unwrap(),
        serde_json::to_string(&b.events).unwrap()
    );
    assert_eq!(a.report.stop, StopReason::Converged);
    assert_eq!(a.events.last().map(|e| e.kind), Some(EventKind::Converged));
    assert_eq!(a.dropped, Default::default());
    let l = a.latency;
    assert_eq!(l.frame_to_command.count, a.report.iterations);
    eprintln!(
        "lock step, {} frames in {:.2} s: render p50 {:.2} ms, perceive p50 {:.2} ms, law p50 {:.3} ms, \
         frame->command p50 {:.2} p99 {:.2} ms",
        a.report.iterations,
        a.wall_time,
        1e3 * l.render.p50,
        1e3 * l.perceive.p50,
        1e3 * l.decide.p50,
        1e3 * l.frame_to_command.p50,
        1e3 * l.frame_to_command.p99
    );
}

mod erased {
    pub trait Json {
        fn json(&self) -> String;
    }
    impl<T: serde::Serialize> Json for T {
        fn json(&self) -> String {
            serde_json::to_string(self).unwrap()
        }
    }
}

#[test]
fn tag_leaving_the_view_stops_the_arm_and_says_why() {
    let s = with_text("tracking-apriltag", |t| {
        t.replace("velocity = [0.0, 0.02, 0.0", "velocity = [0.0, 0.5, 0.0")
            .replace("tracking_mu = 0.15", "")
    });
    let probe = Probe::default();
    let seen = probe.seen.clone();
    let summary =
        run(s.build().unwrap().into_stages(), &PipelineConfig::default(), vec![Box::new(probe)])
            .unwrap();
    let StopReason::FeaturesLost { reason } = &summary.report.stop else {
        panic!("{:?}", summary.report.stop)
    };
    assert_eq!(*reason, LostReason::TagNotDetected { id: 7 });
    let last = summary.report.frames.last().unwrap();
    assert!(last.qd_command.iter().all(|&x| x == 0.0), "zero command in the period of the loss");
    let seen = seen.lock().unwrap();
    assert_eq!(seen.0, summary.report.iterations);
    assert_eq!(seen.1.last().map(|e| e.kind), Some(EventKind::FeaturesLost));
    assert!(seen.2 && seen.3, "sink started and finished");
}

#[test]
fn interruption_stops_every_thread_and_finishes_the_sinks() {
    let config = PipelineConfig::default();
    let probe = Probe { interrupt_at: Some((10, config.shutdown.clone())), ..Probe::default() };
    let seen = probe.seen.clone();
    let r = run(
        scenario("ibvs-apriltag").build().unwrap().into_stages(),
        &config,
        vec![Box::new(probe)],
    );
    match r {
        Err(PipelineError::Interrupted { frames }) => {
            assert!((11..=13).contains(&frames), "{frames}")
        }
        other => panic!("{other:?}"),
    }
    let seen = seen.lock().unwrap();
    assert!(seen.3, "the sink was finished (recording flushed)");
    assert_eq!(seen.1.last().map(|e| e.kind), Some(EventKind::Interrupted));
}

#[test]
fn a_failing_stage_ends_the_run_with_its_error() {
    let probe = Probe { fail_at: Some(5), ..Probe::default() };
    let seen = probe.seen.clone();
    let r = run(
        scenario("ibvs-apriltag").build().unwrap().into_stages(),
        &PipelineConfig::default(),
        vec![Box::new(probe)],
    );
    match r {
        Err(PipelineError::Sink(e)) => assert!(e.to_string().contains("probe sink fails")),
        other => panic!("{other:?}"),
    }
    assert!(seen.lock().unwrap().3);
}

#[test]
fn real_time_mode_converges_and_reports_latency() {
    let s = scenario("ibvs-apriltag");
    let config = PipelineConfig { mode: Mode::RealTime, ..PipelineConfig::default() };
    let summary = run(s.build().unwrap().into_stages(), &config, vec![]).unwrap();
    let l = summary.latency.frame_to_command;
    eprintln!(
        "real time: {} frames in {:.2} s, {:?}, frame->command p50 {:.2} ms p99 {:.2} ms, dropped {:?}",
        summary.report.iterations,
        summary.wall_time,
        summary.report.stop,
        1e3 * l.p50,
        1e3 * l.p99,
        summary.dropped
    );
    assert_eq!(summary.report.stop, StopReason::Converged);
    assert!(summary.report.final_translation_error < 1e-3);
    // robot time kept up with the wall clock
    let last = summary.report.frames.last().unwrap();
    assert!(
        summary.wall_time > 0.9 * last.time,
        "{} s wall for {} s",
        summary.wall_time,
        last.time
    );
}

/// Keeps the corners perception measured in every frame.
struct Corners(Arc<Mutex<Vec<[[f64; 2]; 4]>>>);

impl Sink for Corners {
    fn frame(&mut self, log: &FrameLog) -> Result<(), SinkError> {
        if let kinesight_stage::Measurement::Tag { corners, .. } = &log.measurement {
            self.0.lock().unwrap().push(corners.map(|c| [c.x, c.y]));
        }
        Ok(())
    }
}

#[test]
fn a_recorded_run_replays_to_the_same_features() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("rec");
    let s =
        with_text("ibvs-apriltag", |t| t.replace("max_iterations = 400", "max_iterations = 20"));
    let seen = Arc::new(Mutex::new(Vec::new()));
    let summary = run(
        s.build().unwrap().into_stages(),
        &PipelineConfig::default(),
        vec![Box::new(kinesight_pipeline::RecordSink::new(&rec)), Box::new(Corners(seen.clone()))],
    )
    .unwrap();
    assert_eq!(summary.report.iterations, 20);
    let dataset = kinesight_dataset::Dataset::open(&rec).unwrap();
    assert_eq!(dataset.len(), 20);
    // the truth and the joints were recorded with every frame
    let f0 = &dataset.frames()[0];
    assert!(f0.camera_from_target_pose().is_some());
    let config = kinesight_dataset::ReplayConfig { tag_size: Some(0.1), ..Default::default() };
    let mut replayed = Vec::new();
    let r = kinesight_dataset::replay(&dataset, config, |_, e| {
        if let kinesight_dataset::ReplayEvent::Frame(f) = e {
            replayed.push(f.tags[0].detection.corners.map(|c| [c.x, c.y]));
        }
    })
    .unwrap();
    assert!(r.skipped.is_empty());
    assert_eq!(replayed, *seen.lock().unwrap(), "replay measures exactly what the run measured");
}
