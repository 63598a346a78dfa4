//! The loop over stages that are not simulated (tests/support/toy_stages.rs): a source that
//! ends, lost features, a singular law, a failing stage, the lock-step runner against the
//! threads, and the checks of `Stages::new` and `Supervisor::new`.

use kinesight_camera::{Camera, Intrinsics};
use kinesight_pipeline::{
    ClosedLoop, EventKind, Mode, PipelineConfig, PipelineError, Stages, Supervisor,
    SupervisorConfig, run,
};
use kinesight_spatial::Pose;
use kinesight_stage::{LostReason, StopReason};

use crate::support::toy_stages::{
    SawSaturated, ToyArm, ToyLaw, ToyPerception, ToySource, toy_stages,
};

/// A point at x = 60 in every frame (the law never converges: the toy source does not move).
fn still(_: usize) -> u8 {
    60
}

#[test]
fn a_source_that_ends_ends_the_run_with_its_reason() {
    let report = ClosedLoop::new(toy_stages(5, still, 100)).run().unwrap();
    assert_eq!(report.stop, StopReason::EndOfSource);
    assert_eq!(report.iterations, 5);
    // each frame: e = 60 - 10, qd = -50 on both joints; the arm integrates 40 ms of it
    for (k, f) in report.frames.iter().enumerate() {
        assert_eq!(f.iteration, k);
        assert_eq!(f.qd_command, vec![-50.0, -50.0]);
        assert!((f.q[0] - (-50.0 * 0.04 * k as f64)).abs() < 1e-9, "{:?}", f.q);
        assert!(f.translation_error.is_nan(), "no ground truth, no true error");
        assert_eq!(f.pose_estimate_error, None);
    }
    for mode in [Mode::LockStep, Mode::RealTime] {
        let config = PipelineConfig { mode, ..PipelineConfig::default() };
        let summary = run(toy_stages(5, still, 100), &config, Vec::new()).unwrap();
        assert_eq!(summary.report.stop, StopReason::EndOfSource, "{mode:?}");
        assert_eq!(summary.events.last().map(|e| e.kind), Some(EventKind::EndOfSource));
        if mode == Mode::LockStep {
            // (serialized: the NaN of the absent truth is never equal to itself)
            let json = |r| serde_json::to_string(r).unwrap();
            assert_eq!(
                json(&summary.report),
                json(&report),
                "the threads give the lock-step records"
            );
        }
    }
}

#[test]
fn lost_features_stop_the_arm_at_once() {
    fn lost_at_3(k: usize) -> u8 {
        if k == 3 { 0 } else { 60 }
    }
    let report = ClosedLoop::new(toy_stages(10, lost_at_3, 100)).run().unwrap();
    assert_eq!(report.stop, StopReason::FeaturesLost { reason: LostReason::NoRegion });
    assert_eq!(report.iterations, 4);
    assert_eq!(report.frames[3].qd_command, vec![0.0, 0.0]);
}

#[test]
fn a_singular_law_stops_the_arm() {
    fn singular_at_2(k: usize) -> u8 {
        if k == 2 { 200 } else { 60 }
    }
    let report = ClosedLoop::new(toy_stages(10, singular_at_2, 100)).run().unwrap();
    assert_eq!(report.stop, StopReason::SingularLaw { rank: 0, needed: 1 });
    assert_eq!(report.iterations, 3);
    assert_eq!(report.frames[2].qd_command, vec![0.0, 0.0]);
}

#[test]
fn a_joint_at_its_limit_stops_the_arm() {
    // the toy arm moves -2 per frame (qd = -50 for 40 ms): joint 2 reaches -5 at frame 3
    let mut stages = toy_stages(10, still, 100);
    let limits = vec![[-100.0, 100.0], [-5.0, 5.0]];
    stages.supervisor = Supervisor::new(SupervisorConfig {
        threshold_px: 0.5,
        max_iterations: 100,
        max_joint_velocity: None,
        joint_limits: Some(limits),
        desired_pose: Pose::identity(),
        on_fault: kinesight_pipeline::FaultPolicy::Wait,
    })
    .unwrap();
    let report = ClosedLoop::new(stages).run().unwrap();
    let StopReason::JointLimit { joint, position } = report.stop else {
        panic!("{:?}", report.stop)
    };
    assert_eq!(joint, 1);
    assert!(position <= -5.0 && position > -7.0, "{position}");
    assert_eq!(report.iterations, 4);
    assert_eq!(report.frames[3].qd_command, vec![0.0, 0.0], "stopped, also with on_fault = wait");
}

#[test]
fn convergence_and_the_iteration_limit() {
    fn at_10(_: usize) -> u8 {
        10
    }
    let report = ClosedLoop::new(toy_stages(10, at_10, 100)).run().unwrap();
    assert_eq!((report.stop.clone(), report.iterations), (StopReason::Converged, 1));
    assert!(report.converged);
    let report = ClosedLoop::new(toy_stages(10, still, 4)).run().unwrap();
    assert_eq!((report.stop, report.iterations), (StopReason::MaxIterations, 4));
}

#[test]
fn a_failing_stage_is_named_and_its_error_kept() {
    fn saturated_at_1(k: usize) -> u8 {
        if k == 1 { 255 } else { 60 }
    }
    let e = ClosedLoop::new(toy_stages(10, saturated_at_1, 100)).run().unwrap_err();
    assert_eq!(e.stage, "perception");
    assert!(e.source.downcast_ref::<SawSaturated>().is_some(), "{e}");
    let e = run(toy_stages(10, saturated_at_1, 100), &PipelineConfig::default(), Vec::new())
        .unwrap_err();
    match e {
        PipelineError::Stage(f) => {
            assert_eq!(f.stage, "perception");
            assert!(f.source.downcast_ref::<SawSaturated>().is_some());
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn stages_and_supervisor_refuse_what_cannot_run() {
    let config = SupervisorConfig {
        threshold_px: 0.5,
        max_iterations: 10,
        max_joint_velocity: None,
        joint_limits: None,
        desired_pose: Pose::identity(),
        on_fault: Default::default(),
    };
    for bad in [
        SupervisorConfig { threshold_px: 0.0, ..config.clone() },
        SupervisorConfig { threshold_px: f64::NAN, ..config.clone() },
        SupervisorConfig { max_iterations: 0, ..config.clone() },
        SupervisorConfig { max_joint_velocity: Some(vec![1.0, -1.0]), ..config.clone() },
        SupervisorConfig { joint_limits: Some(vec![[1.0, -1.0], [0.0, 1.0]]), ..config.clone() },
        SupervisorConfig {
            joint_limits: Some(vec![[f64::NAN, 1.0], [0.0, 1.0]]),
            ..config.clone()
        },
    ] {
        assert!(Supervisor::new(bad.clone()).is_err(), "{bad:?}");
    }
    let camera = Camera::pinhole(Intrinsics::new(100.0, 100.0, 4.0, 4.0), 8, 8).unwrap();
    // 25.5 ms is not a whole number of the toy arm's 1 ms steps; 0 and NaN are no period
    for period in [0.0255, 0.0, f64::NAN, 0.0005] {
        let stages = Stages::new(
            "bad",
            ToySource::new(1, still),
            ToyPerception,
            ToyLaw::new(2, 10.0, 1.0),
            ToyArm::new(2),
            Supervisor::new(config.clone()).unwrap(),
            camera,
            None,
            period,
        );
        assert!(stages.is_err(), "frame period {period}");
    }
}
