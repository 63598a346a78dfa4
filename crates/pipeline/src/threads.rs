//! The stage threads of [`run`](crate::run()): the arm (lock step, or real time against the wall
//! clock), the source, perception, and the law with the supervisor, and the channels between
//! them (blocking in lock step, latest-wins in real time).

use std::sync::atomic::{AtomicBool, Ordering};
use std::thread;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, TrySendError, bounded};
use kinesight_stage::message::{ArmState, Command, Frame, LostReason, Measurement, StopReason};
use kinesight_stage::stage::{Arm, FrameSource, Law, Perception};
use nalgebra::DVector;

use crate::channel::{Latest, LatestReceiver, latest};
use crate::run::{Mode, PipelineError, stage_error};
use crate::sink::{Event, EventKind, FrameLog, StageLatency};
use crate::supervisor::{FrameRecord, Supervisor};

pub(crate) struct FrameMsg {
    pub(crate) arm: ArmState,
    pub(crate) frame: Frame,
    pub(crate) t_capture: Instant,
    pub(crate) render: f64,
}

pub(crate) struct PerceivedMsg {
    pub(crate) frame: FrameMsg,
    pub(crate) measurement: Measurement,
    pub(crate) perceive: f64,
}

pub(crate) struct CommandMsg {
    pub(crate) qd: DVector<f64>,
    pub(crate) stop: Option<StopReason>,
    pub(crate) sent: Instant,
}

pub(crate) enum LogMsg {
    Frame(Box<FrameLog>),
    Event(Event),
}

/// A sender that blocks (lock step) or replaces the waiting message (real time).
pub(crate) enum Tx<T> {
    Blocking(Sender<T>),
    Latest(Latest<T>),
}

impl<T> Tx<T> {
    pub(crate) fn send(&self, m: T) -> Result<(), ()> {
        match self {
            Tx::Blocking(tx) => tx.send(m).map_err(|_| ()),
            Tx::Latest(tx) => tx.send(m).map_err(|_| ()),
        }
    }
    pub(crate) fn dropped(&self) -> u64 {
        match self {
            Tx::Blocking(_) => 0,
            Tx::Latest(tx) => tx.dropped(),
        }
    }
}

/// A receiver of either kind of channel.
pub(crate) enum Rx<T> {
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

pub(crate) fn channel<T>(mode: Mode) -> (Tx<T>, Rx<T>) {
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

pub(crate) type RobotResult<A> = (Result<A, PipelineError>, u64);

/// Commands the arm and lets `steps` control periods pass.
pub(crate) fn follow<A: Arm>(
    arm: &mut A,
    command: Command<'_>,
    steps: usize,
) -> Result<(), PipelineError> {
    let err = stage_error("robot");
    arm.command(command).map_err(&err)?;
    for _ in 0..steps {
        arm.step().map_err(&err)?;
    }
    Ok(())
}

/// Lock step: one frame period of control steps per command.
pub(crate) fn robot_lock_step<A: Arm>(
    mut arm: A,
    steps_per_frame: usize,
    state_tx: Tx<ArmState>,
    cmd_rx: Rx<CommandMsg>,
    shutdown: &AtomicBool,
    failed: &AtomicBool,
) -> RobotResult<A> {
    let mut run = || -> Result<(), PipelineError> {
        let err = stage_error("robot");
        if state_tx.send(arm.state().map_err(&err)?).is_err() {
            return Ok(());
        }
        for cmd in cmd_rx.iter() {
            if shutdown.load(Ordering::SeqCst) || failed.load(Ordering::SeqCst) {
                follow(&mut arm, Command::Stop, steps_per_frame)?;
                return Ok(());
            }
            if matches!(cmd.stop, Some(StopReason::Converged)) {
                return Ok(());
            }
            follow(&mut arm, Command::JointVelocity(cmd.qd.as_slice()), steps_per_frame)?;
            if cmd.stop.is_some() || state_tx.send(arm.state().map_err(&err)?).is_err() {
                return Ok(());
            }
        }
        Ok(())
    };
    let r = run();
    (r.map(|()| arm), state_tx.dropped())
}

/// Real time: the arm steps at its own rate against the wall clock, the latest command held.
pub(crate) fn robot_real_time<A: Arm>(
    mut arm: A,
    spf: usize,
    state_tx: Tx<ArmState>,
    cmd_rx: Rx<CommandMsg>,
    shutdown: &AtomicBool,
    failed: &AtomicBool,
    stale_after: Duration,
) -> RobotResult<A> {
    let dt = arm.control_period();
    let n = arm.dof();
    let zero = vec![0.0; n];
    let mut command = zero.clone();
    let mut last_command = Instant::now();
    let mut stopping: Option<usize> = None;
    let mut run = |arm: &mut A| -> Result<(), PipelineError> {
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
            arm.command(Command::JointVelocity(&command)).map_err(&err)?;
            arm.step().map_err(&err)?;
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
pub(crate) fn sleep_until(deadline: Instant) {
    let now = Instant::now();
    if deadline > now + Duration::from_micros(200) {
        thread::sleep(deadline - now - Duration::from_micros(200));
    }
    while Instant::now() < deadline {
        std::hint::spin_loop();
    }
}

pub(crate) fn source_stage<S: FrameSource>(
    mut source: S,
    state_rx: Rx<ArmState>,
    frame_tx: Tx<FrameMsg>,
) -> Result<(u64,), PipelineError> {
    let err = stage_error("source");
    for arm in state_rx.iter() {
        let t_capture = Instant::now();
        let Some(frame) = source.frame(&arm).map_err(&err)? else { break };
        let frame = frame.clone();
        let render = t_capture.elapsed().as_secs_f64();
        if frame_tx.send(FrameMsg { arm, frame, t_capture, render }).is_err() {
            break;
        }
    }
    Ok((frame_tx.dropped(),))
}

pub(crate) fn perception_stage<P: Perception>(
    mut perception: P,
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

pub(crate) type LawResult = (Vec<(FrameRecord, StageLatency)>, Option<StopReason>, u64, u64);

#[allow(clippy::too_many_arguments)]
pub(crate) fn law_stage<L: Law>(
    mut law: L,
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
            Err(RecvTimeoutError::Disconnected) => {
                if shutdown.load(Ordering::SeqCst) || failed.load(Ordering::SeqCst) {
                    break None;
                }
                // the source ended (a recording's last frame): a normal end
                let stop = StopReason::EndOfSource;
                let (kind, message) = stop_event(&stop);
                log(LogMsg::Event(event_after(&frames, kind, message)), &mut log_drops);
                break Some(stop);
            }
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
        let truth = p.frame.frame.truth;
        let age = p.frame.t_capture.elapsed();
        let measurement = if mode == Mode::RealTime && age > stale_after {
            Measurement::Lost { reason: LostReason::StaleFrame { age } }
        } else {
            p.measurement
        };
        let decision = supervisor
            .decide(&mut law, &measurement, &p.frame.arm, truth.as_ref())
            .map_err(&err)?;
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
            if computed { law.camera_twist(decision.qd.as_slice(), &p.frame.arm) } else { None };
        frames.push((decision.record.clone(), latency));
        let entry = FrameLog {
            record: decision.record.clone(),
            arm: p.frame.arm.clone(),
            frame: p.frame.frame,
            measurement,
            error: decision.error,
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
            let (kind, message) = stop_event(&stop);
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
        let message = "interrupted: the arm was stopped".to_string();
        log(LogMsg::Event(event_after(&frames, EventKind::Interrupted, message)), &mut log_drops);
    }
    Ok((frames, stop, cmd_tx.dropped(), log_drops))
}

/// The event that says why the run stopped.
fn stop_event(stop: &StopReason) -> (EventKind, String) {
    let stopped = |kind| (kind, format!("{stop}: the arm was stopped"));
    match stop {
        StopReason::Converged => (EventKind::Converged, stop.to_string()),
        StopReason::MaxIterations => (EventKind::MaxIterations, stop.to_string()),
        StopReason::FeaturesLost { reason } => {
            let kind = match reason {
                LostReason::StaleFrame { .. } => EventKind::Stale,
                _ => EventKind::FeaturesLost,
            };
            (kind, format!("{reason}: the arm was stopped"))
        }
        StopReason::SingularLaw { .. } => stopped(EventKind::SingularLaw),
        StopReason::JointLimit { .. } => stopped(EventKind::JointLimit),
        StopReason::EndOfSource => (EventKind::EndOfSource, stop.to_string()),
    }
}

/// An event after the last frame decided (at the start when there is none).
fn event_after(frames: &[(FrameRecord, StageLatency)], kind: EventKind, message: String) -> Event {
    let last = frames.last().map(|(r, _)| r);
    Event { time: last.map_or(0.0, |r| r.time), frame: last.map(|r| r.iteration), kind, message }
}
