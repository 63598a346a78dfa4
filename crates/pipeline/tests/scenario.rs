//! Closed-loop scenarios on rendered images: every shipped scenario converges.

use std::path::PathBuf;

use kinesight_pipeline::scenario::Scenario;
use kinesight_stage::{LostReason, StopReason};

fn scenario_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../calib/scenarios")
}

fn run(name: &str) -> kinesight_pipeline::ScenarioReport {
    let path = scenario_dir().join(format!("{name}.toml"));
    let scenario = Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let report = scenario.run().unwrap_or_else(|e| panic!("{name}: {e}"));
    let last = report.frames.last().unwrap();
    eprintln!(
        "{name}: {} frames, stop {:?}, image error {:.4} px, pose error {:.3} mm {:.4} deg, \
         velocity tracking max {:.2e} rms {:.2e}",
        report.iterations,
        report.stop,
        report.final_image_error_px,
        1e3 * report.final_translation_error,
        report.final_rotation_error_deg,
        report.max_velocity_tracking_error,
        report.rms_velocity_tracking_error,
    );
    let _ = last;
    report
}

#[test]
fn ibvs_apriltag_converges() {
    let r = run("ibvs-apriltag");
    assert_eq!(r.stop, StopReason::Converged);
    assert!(r.final_translation_error < 1e-3, "{}", r.final_translation_error);
    assert!(r.final_rotation_error_deg < 0.1, "{}", r.final_rotation_error_deg);
}

#[test]
#[ignore = "debugging aid: writes the first frame to /tmp/first.pgm"]
fn dump_first_frame() {
    let name = std::env::var("SCENARIO").unwrap_or("ibvs-apriltag".into());
    let s = Scenario::from_file(&scenario_dir().join(format!("{name}.toml"))).unwrap();
    let mut l = s.build().unwrap();
    let d = l.step().unwrap().unwrap();
    eprintln!("{:?} {:?}", d.record, d.stop);
    let img = &l.stages.source.last_frame().image;
    let mut out = format!("P5\n{} {}\n255\n", img.width(), img.height()).into_bytes();
    out.extend_from_slice(img.as_slice());
    std::fs::write("/tmp/first.pgm", out).unwrap();
}

fn assert_converged(name: &str) {
    let r = run(name);
    assert_eq!(r.stop, StopReason::Converged, "{name}");
    assert!(r.final_translation_error < 1e-3, "{name}: {} m", r.final_translation_error);
    assert!(r.final_rotation_error_deg < 0.1, "{name}: {} deg", r.final_rotation_error_deg);
}

#[test]
fn pbvs_apriltag_converges() {
    assert_converged("pbvs-apriltag");
}

#[test]
fn two_half_d_apriltag_converges() {
    assert_converged("two-half-d-apriltag");
}

#[test]
fn eye_to_hand_apriltag_converges() {
    assert_converged("eye-to-hand-apriltag");
}

#[test]
fn tracking_apriltag_converges() {
    assert_converged("tracking-apriltag");
}

#[test]
fn lines_square_converges() {
    assert_converged("lines-square");
}

#[test]
fn moments_polygon_converges() {
    assert_converged("moments-polygon");
}

fn default_text() -> String {
    std::fs::read_to_string(scenario_dir().join("ibvs-apriltag.toml")).unwrap()
}

fn spec_error(text: &str) -> String {
    match Scenario::from_toml_str(text, "test.toml") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_fields_are_named() {
    let t = default_text();
    let e = spec_error(&t.replace("gain = {", "gainz = {"));
    assert!(e.contains("test.toml") && e.contains("gainz"), "{e}");
    let e = spec_error(&t.replace("family = \"36h11\"", "family = \"37h11\""));
    assert!(e.contains("targets[0].pattern.family"), "{e}");
    let e = spec_error(&t.replace("size = 0.1", "size = -0.1"));
    assert!(e.contains("targets[0].pattern.size"), "{e}");
    let e = spec_error(&t.replace("feature_error_px = 0.05", "feature_error_px = 0"));
    assert!(e.contains("stop.feature_error_px"), "{e}");
    let e = spec_error(&t.replace("features = \"tag-corners\"", "features = \"polygon-moments\""));
    assert!(e.contains("targets[0].pattern"), "{e}");
    let e = spec_error(&t.replace("flange_from_camera", "world_from_camera"));
    assert!(e.contains("camera.flange_from_camera"), "{e}");
    let e = spec_error(&t.replace("interaction = \"current\"", "interaction = \"sometimes\""));
    assert!(e.contains("servo.interaction"), "{e}");
    // a wrong joint count is found when the robot is loaded
    let s = Scenario::from_toml_str(
        &t.replace("q0 = [0.03, 0.49, -1.96, 0.06, -1.04, 0.4]", "q0 = [0.0, 0.5]"),
        "test.toml",
    )
    .unwrap();
    let e = s.build().unwrap_err().to_string();
    assert!(e.contains("robot.q0") && e.contains("2 values"), "{e}");
}

/// A spec built in code (its fields are public) is checked by `build_loop` too: each bad
/// combination is an error naming the field, never a panic.
#[test]
fn build_loop_checks_a_spec_built_in_code() {
    use kinesight_pipeline::scenario::{Mount, PatternSpec, ScenarioSpec, build_loop};
    let good = Scenario::from_toml_str(&default_text(), "test.toml").unwrap().spec;
    let error = |spec: &ScenarioSpec| match build_loop(spec, "code") {
        Ok(_) => panic!("accepted: {spec:?}"),
        Err(e) => e.to_string(),
    };
    let mut spec = good.clone();
    spec.robot.q0 = None;
    spec.robot.start = None;
    let e = error(&spec);
    assert!(e.contains("code") && e.contains("`robot`"), "{e}");
    let mut spec = good.clone();
    spec.camera.mount = Mount::EyeToHand;
    spec.camera.world_from_camera = None;
    spec.camera.seen_from = None;
    let e = error(&spec);
    assert!(e.contains("camera.world_from_camera"), "{e}");
    let mut spec = good.clone();
    spec.targets[0].pose = None;
    spec.targets[0].seen_from = None;
    let e = error(&spec);
    assert!(e.contains("targets[0]"), "{e}");
    let mut spec = good.clone();
    spec.targets[0].pattern = PatternSpec::Square { size: 0.1 };
    let e = error(&spec);
    assert!(e.contains("targets[0].pattern"), "{e}");
    let mut spec = good;
    spec.targets.clear();
    let e = error(&spec);
    assert!(e.contains("`targets`"), "{e}");
}

#[test]
fn lock_step_runs_are_identical() {
    let text = default_text().replace("max_iterations = 400", "max_iterations = 30");
    let a = Scenario::from_toml_str(&text, "a").unwrap().run().unwrap();
    let b = Scenario::from_toml_str(&text, "a").unwrap().run().unwrap();
    assert_eq!(a.stop, StopReason::MaxIterations);
    let ja = serde_json::to_string(&a).unwrap();
    let jb = serde_json::to_string(&b).unwrap();
    assert_eq!(ja, jb);
    assert!(a.frames.len() == 30 && a.frames[29].image_error_px < a.frames[0].image_error_px);
}

#[test]
fn tag_out_of_view_stops_the_arm_at_once() {
    // the target moves out of view at 0.5 m/s along the world y axis
    let text = std::fs::read_to_string(scenario_dir().join("tracking-apriltag.toml"))
        .unwrap()
        .replace("velocity = [0.0, 0.02, 0.0", "velocity = [0.0, 0.5, 0.0")
        .replace("tracking_mu = 0.15", "");
    let mut l = Scenario::from_toml_str(&text, "lost").unwrap().build().unwrap();
    let mut decision = None;
    let mut speed_before = 0.0;
    for _ in 0..100 {
        speed_before = l.stages.arm.robot.plant().state().qd.norm();
        let d = l.step().unwrap().expect("a simulated camera never ends");
        if d.stop.is_some() {
            decision = Some(d);
            break;
        }
    }
    let d = decision.expect("the tag must leave the view within 100 frames");
    match &d.stop {
        Some(StopReason::FeaturesLost { reason }) => {
            assert_eq!(*reason, LostReason::TagNotDetected { id: 7 })
        }
        other => panic!("{other:?}"),
    }
    assert!(d.qd.iter().all(|&x| x == 0.0), "the command after the loss must be zero");
    assert!(d.record.iteration > 3, "the tag was in view at the start");
    // one frame period later the arm follows a zero-velocity reference: the joint speed falls
    // as the critically damped computed-torque loop's (1 + w t) exp(-w t) at w = 40 rad/s,
    // t = 40 ms: to 0.52 of its value at the stop (0.6 allows for the reference's transient)
    let speed_after = l.stages.arm.robot.plant().state().qd.norm();
    eprintln!(
        "stop at frame {}: joint speed {speed_before:.3e} -> {speed_after:.3e}",
        d.record.iteration
    );
    assert!(speed_before > 0.0 && speed_after < 0.6 * speed_before);
}

#[test]
fn every_shipped_scenario_is_embedded() {
    let mut files: Vec<String> = std::fs::read_dir(scenario_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    files.sort();
    let mut shipped: Vec<String> =
        kinesight_pipeline::scenario::SHIPPED.iter().map(|(n, _)| n.to_string()).collect();
    shipped.sort();
    assert_eq!(files, shipped);
    for (name, _) in kinesight_pipeline::scenario::SHIPPED {
        let s = Scenario::load(name).unwrap();
        assert_eq!(&s.spec.name, name, "the file's name field matches its file name");
    }
}

#[test]
fn with_on_fault_wait_the_arm_holds_until_the_tag_returns() {
    // the tag is hidden by moving it far out of view and back: a target moving out at 0.5 m/s
    // cannot come back, so instead check the hold itself: the run goes on, the arm stays still
    let text = std::fs::read_to_string(scenario_dir().join("tracking-apriltag.toml"))
        .unwrap()
        .replace("velocity = [0.0, 0.02, 0.0", "velocity = [0.0, 0.5, 0.0")
        .replace("tracking_mu = 0.15", "")
        .replace("max_iterations = 500", "max_iterations = 40")
        .replace("feature_error_px = 0.1", "feature_error_px = 0.1\non_fault = \"wait\"");
    let report = Scenario::from_toml_str(&text, "wait").unwrap().run().unwrap();
    assert_eq!(report.stop, StopReason::MaxIterations);
    let held: Vec<_> = report.frames.iter().filter(|f| f.held.is_some()).collect();
    assert!(held.len() > 20, "{} frames held", held.len());
    assert!(held[0].held.as_ref().unwrap().contains("features lost"));
    for f in &held {
        assert!(f.qd_command.iter().all(|&x| x == 0.0));
    }
    // held still: the joints do not move over the last held frames
    let (a, b) = (&held[held.len() - 5].q, &held[held.len() - 1].q);
    let moved = a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(moved < 1e-6, "joints moved {moved} rad while held");
}

/// The arm under PD + gravity instead of computed torque (`robot.controller`): the same IBVS
/// brings the tag from 124 px to about a pixel, where the Puma's Coulomb friction and stiction,
/// which PD + gravity does not compensate (computed torque does, at the reference velocity),
/// hold the joints: the 0.05 px threshold is not reached, the pose is within a millimetre.
#[test]
fn ibvs_under_pd_gravity_stops_at_the_friction_limit() {
    let text = default_text().replace("[robot]\n", "[robot]\ncontroller = \"pd-gravity\"\n");
    assert!(text.contains("pd-gravity"));
    let pd = Scenario::from_toml_str(&text, "pd").unwrap().run().unwrap();
    let ct = Scenario::from_toml_str(&default_text(), "ct").unwrap().run().unwrap();
    eprintln!(
        "PD + gravity: {} frames, velocity tracking max {:.3e}; computed torque: {} frames, {:.3e}",
        pd.iterations,
        pd.max_velocity_tracking_error,
        ct.iterations,
        ct.max_velocity_tracking_error
    );
    assert_eq!(ct.stop, StopReason::Converged);
    assert_eq!(pd.stop, StopReason::MaxIterations);
    assert!(pd.frames[0].image_error_px > 100.0 && pd.final_image_error_px < 1.5);
    assert!(pd.final_translation_error < 1e-3 && pd.final_rotation_error_deg < 0.5);
    // stuck: the last 50 frames move the image by less than 0.1 px
    let late: Vec<f64> = pd.frames[350..].iter().map(|f| f.image_error_px).collect();
    let spread =
        late.iter().fold(0.0f64, |a, &b| a.max(b)) - late.iter().fold(f64::MAX, |a, &b| a.min(b));
    assert!(spread < 0.1, "{spread}");
    assert_ne!(pd.frames[5].q, ct.frames[5].q, "another controller, another trajectory");
}
