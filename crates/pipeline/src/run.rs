//! The stage threads and the run.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, TrySendError, bounded};
use kinesight_sim::render::Frame;
use kinesight_sim::scenario::{
    Arm, ArmState, FrameRecord, Measurement, Perception, ScenarioError, ScenarioReport,
    SceneSource, ServoLaw, Stages, StopReason, Supervisor,
};
use nalgebra::DVector;
use serde::Serialize;

use crate::channel::{Latest, LatestReceiver, latest};
use crate::stats::{DropCounts, Percentiles};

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

/// What the sinks get before the first frame.
#[derive(Debug, Clone)]
pub struct RunInfo {
    /// The scenario's name.
    pub name: String,
    /// The camera model.
    pub camera: kinesight_camera::Camera,
    /// The measurement of the desired image.
    pub desired: Measurement,
    /// The robot model (links for the 3-D view).
    pub model: kinesight_robot::Robot,
    /// Frame period (s).
    pub frame_period: f64,
    /// The mode.
    pub mode: Mode,
}

/// Wall-clock time spent in each stage for one frame (seconds).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct StageLatency {
    /// Rendering.
    pub render: f64,
    /// Detection and pose.
    pub perceive: f64,
    /// Features, interaction matrix and law.
    pub decide: f64,
    /// From the start of rendering to the command being sent to the robot.
    pub frame_to_command: f64,
}

/// Everything logged for one frame.
#[derive(Debug, Clone)]
pub struct FrameLog {
    /// The deterministic record (errors, joints, command).
    pub record: FrameRecord,
    /// The arm when the frame was taken.
    pub arm: ArmState,
    /// The image and its ground truth.
    pub frame: Frame,
    /// What perception measured.
    pub measurement: Measurement,
    /// The task error vector `e = s - s*`.
    pub error: Vec<f64>,
    /// The camera twist the law asked for (camera frame, `[v; omega]`), when computed.
    pub camera_twist: Option<[f64; 6]>,
    /// Stage latencies.
    pub latency: StageLatency,
}

/// What happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum EventKind {
    /// The error fell below the threshold.
    Converged,
    /// The iteration limit.
    MaxIterations,
    /// Perception lost the features: the arm was stopped.
    FeaturesLost,
    /// A frame or a command was too old: the arm was stopped.
    Stale,
    /// The law lost rank: the arm was stopped.
    SingularLaw,
    /// A fault (`stop.on_fault = "wait"`): the arm is held still until it clears.
    Holding,
    /// The fault cleared: servoing goes on.
    Resumed,
    /// The run was interrupted (Ctrl-C): the arm was stopped.
    Interrupted,
    /// A stage failed: the arm was stopped.
    StageFailed,
}

/// A logged event.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Event {
    /// Robot time (s).
    pub time: f64,
    /// The frame it concerns.
    pub frame: Option<usize>,
    /// What.
    pub kind: EventKind,
    /// Details.
    pub message: String,
}

/// The outcome of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Records and final errors (deterministic in lock step).
    pub report: ScenarioReport,
    /// Events in order (deterministic in lock step).
    pub events: Vec<Event>,
    /// The mode.
    pub mode: Mode,
    /// Per-stage latency percentiles (wall clock).
    pub latency: LatencySummary,
    /// Messages dropped between stages.
    pub dropped: DropCounts,
    /// Wall-clock duration of the run (s).
    pub wall_time: f64,
}

/// Latency percentiles of each stage (seconds).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct LatencySummary {
    /// Rendering.
    pub render: Percentiles,
    /// Detection and pose.
    pub perceive: Percentiles,
    /// The law.
    pub decide: Percentiles,
    /// From frame to command.
    pub frame_to_command: Percentiles,
}

/// A sink's error.
pub type SinkError = Box<dyn std::error::Error + Send + Sync>;

/// Where the frames go (a rerun recording, a dataset writer, a test).
pub trait Sink: Send {
    /// Before the first frame.
    fn start(&mut self, _info: &RunInfo) -> Result<(), SinkError> {
        Ok(())
    }
    /// One frame.
    fn frame(&mut self, log: &FrameLog) -> Result<(), SinkError>;
    /// An event.
    fn event(&mut self, _event: &Event) -> Result<(), SinkError> {
        Ok(())
    }
    /// After the last frame, also after an error or an interruption: flush.
    fn finish(&mut self, _summary: Option<&Summary>) -> Result<(), SinkError> {
        Ok(())
    }
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// A stage failed; the arm was stopped and every thread ended.
    #[error("{stage} stage: {source}")]
    Stage {
        /// The stage.
        stage: &'static str,
        /// Its error.
        source: ScenarioError,
    },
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

struct FrameMsg {
    arm: ArmState,
    frame: Frame,
    t_capture: Instant,
    render: f64,
}

struct PerceivedMsg {
    frame: FrameMsg,
    measurement: Measurement,
    perceive: f64,
}

struct CommandMsg {
    qd: DVector<f64>,
    stop: Option<StopReason>,
    sent: Instant,
}

enum LogMsg {
    Frame(Box<FrameLog>),
    Event(Event),
}

/// A sender that blocks (lock step) or replaces the waiting message (real time).
enum Tx<T> {
    Blocking(Sender<T>),
    Latest(Latest<T>),
}

impl<T> Tx<T> {
    fn send(&self, m: T) -> Result<(), ()> {
        match self {
            Tx::Blocking(tx) => tx.send(m).map_err(|_| ()),
            Tx::Latest(tx) => tx.send(m).map_err(|_| ()),
        }
    }
    fn dropped(&self) -> u64 {
        match self {
            Tx::Blocking(_) => 0,
            Tx::Latest(tx) => tx.dropped(),
        }
    }
}

/// A receiver of either kind of channel.
enum Rx<T> {
    Blocking(Receiver<T>),
    Latest(LatestReceiver<T>),
}

impl<T> std::ops::Deref for Rx<T> {
    type Target = Receiver<T>;
    fn deref(&self) -> &Receiver<T> {
        match self {
            Rx::Blocking(rx) => rx,
            Rx::Latest(rx) => rx,
        }
    }
}

fn channel<T>(mode: Mode) -> (Tx<T>, Rx<T>) {
    match mode {
        Mode::LockStep => {
            let (tx, rx) = bounded(1);
            (Tx::Blocking(tx), Rx::Blocking(rx))
        }
        Mode::RealTime => {
            let (tx, rx) = latest();
            (Tx::Latest(tx), Rx::Latest(rx))
        }
    }
}

fn stage_error(stage: &'static str) -> impl Fn(ScenarioError) -> PipelineError {
    move |source| PipelineError::Stage { stage, source }
}

/// Runs the stages of a scenario on threads until it converges, stops or fails.
pub fn run(
    stages: Stages,
    config: &PipelineConfig,
    mut sinks: Vec<Box<dyn Sink>>,
) -> Result<Summary, PipelineError> {
    let started = Instant::now();
    let Stages { name, source, perception, law, supervisor, arm, frame_period } = stages;
    let info = RunInfo {
        name: name.clone(),
        camera: *source.camera(),
        desired: law.desired().clone(),
        model: arm.model().clone(),
        frame_period,
        mode: config.mode,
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
            Mode::LockStep => robot_lock_step(arm, state_tx, cmd_rx, &shutdown, &failed),
            Mode::RealTime => {
                robot_real_time(arm, state_tx, cmd_rx, &shutdown, &failed, stale_after)
            }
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
                report: ScenarioReport::new(&name, records, stop, &arm),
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

impl StageOutcome for RobotResult {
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

type RobotResult = (Result<Arm, PipelineError>, u64);

/// Lock step: one frame period of plant steps per command.
fn robot_lock_step(
    mut arm: Arm,
    state_tx: Tx<ArmState>,
    cmd_rx: Rx<CommandMsg>,
    shutdown: &AtomicBool,
    failed: &AtomicBool,
) -> RobotResult {
    let mut run = || -> Result<(), PipelineError> {
        let err = stage_error("robot");
        if state_tx.send(arm.state().map_err(&err)?).is_err() {
            return Ok(());
        }
        for cmd in cmd_rx.iter() {
            if shutdown.load(Ordering::SeqCst) || failed.load(Ordering::SeqCst) {
                arm.follow(&vec![0.0; arm.model().dof()]).map_err(&err)?;
                return Ok(());
            }
            if matches!(cmd.stop, Some(StopReason::Converged)) {
                return Ok(());
            }
            arm.follow(cmd.qd.as_slice()).map_err(&err)?;
            if cmd.stop.is_some() || state_tx.send(arm.state().map_err(&err)?).is_err() {
                return Ok(());
            }
        }
        Ok(())
    };
    let r = run();
    (r.map(|()| arm), state_tx.dropped())
}

/// Real time: the plant steps at its own rate against the wall clock, the latest command held.
fn robot_real_time(
    mut arm: Arm,
    state_tx: Tx<ArmState>,
    cmd_rx: Rx<CommandMsg>,
    shutdown: &AtomicBool,
    failed: &AtomicBool,
    stale_after: Duration,
) -> RobotResult {
    let dt = arm.robot.plant().dt();
    let spf = arm.steps_per_frame();
    let n = arm.model().dof();
    let zero = vec![0.0; n];
    let mut command = zero.clone();
    let mut last_command = Instant::now();
    let mut stopping: Option<usize> = None;
    let mut run = |arm: &mut Arm| -> Result<(), PipelineError> {
        let err = stage_error("robot");
        let start = Instant::now();
        let _ = state_tx.send(arm.state().map_err(&err)?);
        let mut step = 0u64;
        loop {
            let mut fresh = None;
            loop {
                match cmd_rx.try_recv() {
                    Ok(c) => fresh = Some(c),
                    Err(crossbeam_channel::TryRecvError::Empty) => break,
                    Err(crossbeam_channel::TryRecvError::Disconnected) => {
                        if stopping.is_none() {
                            stopping = Some(spf);
                            command.copy_from_slice(&zero);
                        }
                        break;
                    }
                }
            }
            if let Some(c) = fresh {
                last_command = c.sent;
                command.copy_from_slice(c.qd.as_slice());
                if c.stop.is_some() && stopping.is_none() {
                    stopping = Some(spf);
                    command.copy_from_slice(&zero);
                }
            }
            if shutdown.load(Ordering::SeqCst) || failed.load(Ordering::SeqCst) {
                command.copy_from_slice(&zero);
                stopping.get_or_insert(spf);
            }
            if stopping.is_none() && last_command.elapsed() > stale_after {
                // the law fell behind: stop the arm until a fresh command comes
                command.copy_from_slice(&zero);
            }
            arm.step_once(Some(&command)).map_err(&err)?;
            step += 1;
            if let Some(left) = &mut stopping {
                *left -= 1;
                if *left == 0 {
                    return Ok(());
                }
            } else if step.is_multiple_of(spf as u64) {
                let _ = state_tx.send(arm.state().map_err(&err)?);
            }
            sleep_until(start + Duration::from_secs_f64(step as f64 * dt));
        }
    };
    let r = run(&mut arm);
    (r.map(|()| arm), state_tx.dropped())
}

/// Sleeps to `deadline`, the last 200 us spinning (the OS timer's granularity).
fn sleep_until(deadline: Instant) {
    let now = Instant::now();
    if deadline > now + Duration::from_micros(200) {
        thread::sleep(deadline - now - Duration::from_micros(200));
    }
    while Instant::now() < deadline {
        std::hint::spin_loop();
    }
}

fn source_stage(
    mut source: SceneSource,
    state_rx: Rx<ArmState>,
    frame_tx: Tx<FrameMsg>,
) -> Result<(u64,), PipelineError> {
    let err = stage_error("source");
    for arm in state_rx.iter() {
        let t_capture = Instant::now();
        let frame = source.render(arm.time, &arm.world_from_flange).map_err(&err)?.clone();
        let render = t_capture.elapsed().as_secs_f64();
        if frame_tx.send(FrameMsg { arm, frame, t_capture, render }).is_err() {
            break;
        }
    }
    Ok((frame_tx.dropped(),))
}

fn perception_stage(
    mut perception: Perception,
    frame_rx: Rx<FrameMsg>,
    meas_tx: Tx<PerceivedMsg>,
) -> Result<(u64,), PipelineError> {
    let err = stage_error("perception");
    for frame in frame_rx.iter() {
        let t = Instant::now();
        let measurement = perception.measure(&frame.frame.image).map_err(&err)?;
        let perceive = t.elapsed().as_secs_f64();
        if meas_tx.send(PerceivedMsg { frame, measurement, perceive }).is_err() {
            break;
        }
    }
    Ok((meas_tx.dropped(),))
}

type LawResult = (Vec<(FrameRecord, StageLatency)>, Option<StopReason>, u64, u64);

#[allow(clippy::too_many_arguments)]
fn law_stage(
    mut law: ServoLaw,
    mut supervisor: Supervisor,
    meas_rx: Rx<PerceivedMsg>,
    cmd_tx: Tx<CommandMsg>,
    log_tx: Sender<LogMsg>,
    mode: Mode,
    stale_after: Duration,
    shutdown: &AtomicBool,
    failed: &AtomicBool,
) -> Result<LawResult, PipelineError> {
    let err = stage_error("law");
    let mut frames = Vec::new();
    let mut log_drops = 0u64;
    let mut holding = false;
    let log = |m: LogMsg, drops: &mut u64| match mode {
        Mode::LockStep => {
            let _ = log_tx.send(m);
        }
        Mode::RealTime => {
            if let Err(TrySendError::Full(_)) = log_tx.try_send(m) {
                *drops += 1;
            }
        }
    };
    let stop = loop {
        let p = match meas_rx.recv_timeout(Duration::from_millis(50)) {
            Ok(p) => p,
            Err(RecvTimeoutError::Timeout) => {
                if shutdown.load(Ordering::SeqCst) || failed.load(Ordering::SeqCst) {
                    break None;
                }
                continue;
            }
            Err(RecvTimeoutError::Disconnected) => break None,
        };
        if shutdown.load(Ordering::SeqCst) {
            let _ = cmd_tx.send(CommandMsg {
                qd: DVector::zeros(p.frame.arm.q.len()),
                stop: None,
                sent: Instant::now(),
            });
            break None;
        }
        let t = Instant::now();
        let truth = p.frame.frame.truth.targets[0].camera_from_target;
        let age = p.frame.t_capture.elapsed();
        let measurement = if mode == Mode::RealTime && age > stale_after {
            Measurement::Lost {
                reason: format!("stale frame ({:.1} ms old)", age.as_secs_f64() * 1e3),
            }
        } else {
            p.measurement
        };
        let decision =
            supervisor.decide(&mut law, &measurement, &p.frame.arm, &truth).map_err(&err)?;
        let decide = t.elapsed().as_secs_f64();
        let sent = Instant::now();
        let _ =
            cmd_tx.send(CommandMsg { qd: decision.qd.clone(), stop: decision.stop.clone(), sent });
        let latency = StageLatency {
            render: p.frame.render,
            perceive: p.perceive,
            decide,
            frame_to_command: (sent - p.frame.t_capture).as_secs_f64(),
        };
        let computed = !matches!(measurement, Measurement::Lost { .. });
        let camera_twist =
            if computed { law.camera_twist(&decision.qd, &p.frame.arm.ee_jacobian) } else { None };
        let error =
            if computed { law.task().error().iter().copied().collect() } else { Vec::new() };
        frames.push((decision.record.clone(), latency));
        let entry = FrameLog {
            record: decision.record.clone(),
            arm: p.frame.arm.clone(),
            frame: p.frame.frame,
            measurement,
            error,
            camera_twist,
            latency,
        };
        log(LogMsg::Frame(Box::new(entry)), &mut log_drops);
        if decision.record.held.is_some() != holding {
            holding = !holding;
            let (kind, message) = match &decision.record.held {
                Some(why) => (EventKind::Holding, format!("{why}: the arm is held still")),
                None => (EventKind::Resumed, "the features are back: servoing".to_string()),
            };
            let e = Event {
                time: decision.record.time,
                frame: Some(decision.record.iteration),
                kind,
                message,
            };
            log(LogMsg::Event(e), &mut log_drops);
        }
        if let Some(stop) = decision.stop {
            let (kind, message) = match &stop {
                StopReason::Converged => (EventKind::Converged, "converged".to_string()),
                StopReason::MaxIterations => {
                    (EventKind::MaxIterations, "iteration limit reached".to_string())
                }
                StopReason::FeaturesLost { reason } if reason.starts_with("stale") => {
                    (EventKind::Stale, format!("{reason}: the arm was stopped"))
                }
                StopReason::FeaturesLost { reason } => {
                    (EventKind::FeaturesLost, format!("{reason}: the arm was stopped"))
                }
                StopReason::SingularLaw { .. } => {
                    (EventKind::SingularLaw, format!("{stop}: the arm was stopped"))
                }
            };
            let e = Event {
                time: decision.record.time,
                frame: Some(decision.record.iteration),
                kind,
                message,
            };
            log(LogMsg::Event(e), &mut log_drops);
            break Some(stop);
        }
    };
    if stop.is_none() && shutdown.load(Ordering::SeqCst) {
        let e = Event {
            time: frames.last().map_or(0.0, |(r, _)| r.time),
            frame: frames.last().map(|(r, _)| r.iteration),
            kind: EventKind::Interrupted,
            message: "interrupted: the arm was stopped".into(),
        };
        log(LogMsg::Event(e), &mut log_drops);
    }
    Ok((frames, stop, cmd_tx.dropped(), log_drops))
}
