//! The run: the stages on their threads ([`crate::threads`]), the sinks on the caller's, until
//! the loop converges, stops or fails.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread;
use std::time::{Duration, Instant};

use crossbeam_channel::bounded;
use kinesight_stage::message::ArmState;
use kinesight_stage::stage::{Arm, FrameSource, Law, Perception};
use serde::Serialize;

use crate::lock_step::{ScenarioReport, StageFailure, Stages, failed as stage_failed};
use crate::sink::{LatencySummary, RunInfo, Sink, SinkError, Summary};
use crate::stats::{DropCounts, Percentiles};
use crate::threads::{
    CommandMsg, FrameMsg, LogMsg, PerceivedMsg, RobotResult, channel, law_stage, perception_stage,
    robot_lock_step, robot_real_time, source_stage,
};

/// How the stages are paced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Each stage waits for the previous one; deterministic.
    #[default]
    LockStep,
    /// The robot loop against the wall clock; latest message wins between stages.
    RealTime,
}

/// Run settings.
#[derive(Debug, Clone)]
pub struct PipelineConfig {
    /// Lock-step or real time.
    pub mode: Mode,
    /// Real time: a frame older than this when the law gets it, or a command older than this
    /// in the robot loop, stops the arm (default: three frame periods when `None`).
    pub stale_after: Option<Duration>,
    /// Set it (e.g. from a Ctrl-C handler) to stop the run: the arm is stopped, every thread
    /// ends, the sinks are finished and the run returns [`PipelineError::Interrupted`].
    pub shutdown: Arc<AtomicBool>,
    /// Log messages queued for the sinks at most (lock step waits for the sinks, real time
    /// drops and counts).
    pub log_capacity: usize,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        Self {
            mode: Mode::LockStep,
            stale_after: None,
            shutdown: Arc::new(AtomicBool::new(false)),
            log_capacity: 64,
        }
    }
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// A stage failed; the arm was stopped and every thread ended.
    #[error(transparent)]
    Stage(#[from] StageFailure),
    /// A sink failed.
    #[error("sink: {0}")]
    Sink(SinkError),
    /// A stage thread panicked.
    #[error("{0} stage panicked")]
    Panicked(&'static str),
    /// The run was interrupted; the arm was stopped and the sinks finished.
    #[error("interrupted at frame {frames}: the arm was stopped")]
    Interrupted {
        /// Frames processed.
        frames: usize,
    },
}

pub(crate) fn stage_error(
    stage: &'static str,
) -> impl Fn(kinesight_stage::StageError) -> PipelineError {
    let f = stage_failed(stage);
    move |source| PipelineError::Stage(f(source))
}

/// Runs the stages on threads until the loop converges, stops or fails. The arm is given
/// back with the summary (its statistics are in the report).
pub fn run<S, P, L, A>(
    stages: Stages<S, P, L, A>,
    config: &PipelineConfig,
    mut sinks: Vec<Box<dyn Sink>>,
) -> Result<Summary, PipelineError>
where
    S: FrameSource + 'static,
    P: Perception + 'static,
    L: Law + 'static,
    A: Arm + 'static,
{
    let started = Instant::now();
    let frame_period = stages.frame_period();
    let steps_per_frame = stages.steps_per_frame();
    let Stages {
        name,
        source,
        perception,
        law,
        supervisor,
        arm,
        camera,
        model,
        target_outline,
        ..
    } = stages;
    let info = RunInfo {
        name: name.clone(),
        camera,
        desired: law.desired().clone(),
        model,
        frame_period,
        mode: config.mode,
        target_outline,
    };
    for s in &mut sinks {
        s.start(&info).map_err(PipelineError::Sink)?;
    }
    let stale_after =
        config.stale_after.unwrap_or_else(|| Duration::from_secs_f64(3.0 * frame_period));
    let mode = config.mode;
    let failed = Arc::new(AtomicBool::new(false));
    let (state_tx, state_rx) = channel::<ArmState>(mode);
    let (frame_tx, frame_rx) = channel::<FrameMsg>(mode);
    let (meas_tx, meas_rx) = channel::<PerceivedMsg>(mode);
    let (cmd_tx, cmd_rx) = channel::<CommandMsg>(mode);
    let (log_tx, log_rx) = bounded::<LogMsg>(config.log_capacity.max(1));

    let shutdown = config.shutdown.clone();
    let robot = {
        let (failed, shutdown) = (failed.clone(), shutdown.clone());
        spawn_stage("robot", &failed.clone(), move || match mode {
            Mode::LockStep => {
                robot_lock_step(arm, steps_per_frame, state_tx, cmd_rx, &shutdown, &failed)
            }
            Mode::RealTime => robot_real_time(
                arm,
                steps_per_frame,
                state_tx,
                cmd_rx,
                &shutdown,
                &failed,
                stale_after,
            ),
        })
    };
    let source_thread =
        spawn_stage("source", &failed, move || source_stage(source, state_rx, frame_tx));
    let perception_thread =
        spawn_stage("perception", &failed, move || perception_stage(perception, frame_rx, meas_tx));
    let law_thread = {
        let (failed, shutdown) = (failed.clone(), shutdown.clone());
        spawn_stage("law", &failed.clone(), move || {
            law_stage(
                law,
                supervisor,
                meas_rx,
                cmd_tx,
                log_tx,
                mode,
                stale_after,
                &shutdown,
                &failed,
            )
        })
    };
    // the sinks run on this thread
    let mut sink_error = None;
    let mut events = Vec::new();
    for msg in log_rx.iter() {
        let r = match &msg {
            LogMsg::Frame(log) => sinks.iter_mut().try_for_each(|s| s.frame(log)),
            LogMsg::Event(e) => {
                events.push(e.clone());
                sinks.iter_mut().try_for_each(|s| s.event(e))
            }
        };
        if let Err(e) = r
            && sink_error.is_none()
        {
            failed.store(true, Ordering::SeqCst);
            sink_error = Some(e);
        }
    }
    fn join<T>(h: thread::JoinHandle<T>, stage: &'static str) -> Result<T, PipelineError> {
        h.join().map_err(|_| PipelineError::Panicked(stage))
    }
    let law_result = join(law_thread, "law");
    let perception_result = join(perception_thread, "perception");
    let source_result = join(source_thread, "source");
    let robot_result = join(robot, "robot");
    let finish = |sinks: &mut Vec<Box<dyn Sink>>, summary: Option<&Summary>| {
        let mut first = None;
        for s in sinks.iter_mut() {
            if let Err(e) = s.finish(summary)
                && first.is_none()
            {
                first = Some(e);
            }
        }
        first
    };
    // the first failure in pipeline order, the robot's last (it mostly sees the others end)
    let failure = (|| -> Result<_, PipelineError> {
        let (frames, stop, command_drops, log_drops) = law_result??;
        let (measurement_drops,) = perception_result??;
        let (frame_drops,) = source_result??;
        let (arm, state_drops) = robot_result?;
        let drops = DropCounts {
            states: state_drops,
            frames: frame_drops,
            measurements: measurement_drops,
            commands: command_drops,
            logs: log_drops,
        };
        Ok((frames, stop, arm?, drops))
    })();
    match failure {
        Err(e) => {
            let _ = finish(&mut sinks, None);
            Err(e)
        }
        Ok(_) if sink_error.is_some() => {
            let _ = finish(&mut sinks, None);
            Err(PipelineError::Sink(sink_error.expect("checked")))
        }
        Ok((frames, stop, arm, dropped)) => {
            let Some(stop) = stop else {
                let n = frames.len();
                let _ = finish(&mut sinks, None);
                return Err(PipelineError::Interrupted { frames: n });
            };
            let mut lat: [Vec<f64>; 4] = Default::default();
            for (_, l) in &frames {
                lat[0].push(l.render);
                lat[1].push(l.perceive);
                lat[2].push(l.decide);
                lat[3].push(l.frame_to_command);
            }
            let [mut a, mut b, mut c, mut d] = lat;
            let records = frames.into_iter().map(|(r, _)| r).collect();
            let summary = Summary {
                report: ScenarioReport::new(&name, records, stop, arm.statistics()),
                events,
                mode,
                latency: LatencySummary {
                    render: Percentiles::of(&mut a),
                    perceive: Percentiles::of(&mut b),
                    decide: Percentiles::of(&mut c),
                    frame_to_command: Percentiles::of(&mut d),
                },
                dropped,
                wall_time: started.elapsed().as_secs_f64(),
            };
            match finish(&mut sinks, Some(&summary)) {
                Some(e) => Err(PipelineError::Sink(e)),
                None => Ok(summary),
            }
        }
    }
}

/// What a stage thread ends with: whether it failed (then every other stage is told to stop).
trait StageOutcome {
    fn failed(&self) -> bool;
}

impl<T> StageOutcome for Result<T, PipelineError> {
    fn failed(&self) -> bool {
        self.is_err()
    }
}

impl<A> StageOutcome for RobotResult<A> {
    fn failed(&self) -> bool {
        self.0.is_err()
    }
}

/// Runs a stage on its own named thread; a failure raises the shared `failed` flag.
fn spawn_stage<R: StageOutcome + Send + 'static>(
    name: &'static str,
    failed: &Arc<AtomicBool>,
    stage: impl FnOnce() -> R + Send + 'static,
) -> thread::JoinHandle<R> {
    let failed = failed.clone();
    thread::Builder::new()
        .name(name.into())
        .spawn(move || {
            let r = stage();
            if r.failed() {
                failed.store(true, Ordering::SeqCst);
            }
            r
        })
        .expect("spawn a stage thread")
}
