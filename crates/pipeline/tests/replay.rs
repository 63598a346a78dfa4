//! A recorded run through the loop again: `--record` of the default scenario, replayed with its
//! joint states, gives the run's records (commands bit for bit); without joints, the law's
//! command is the camera twist, which for the Puma's square, invertible Jacobian `M = cVe eJe`
//! is parallel to the twist the recorded joint velocities gave the camera:
//! `M (L M)^+ e = L^+ e` when `L` has full column rank. Only the adaptive gain differs, as it
//! is evaluated on `||J1^+ e||_inf` (ViSP's `vpServo`), joint velocities in one case, the camera
//! twist in the other.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use kinesight_dataset::{Dataset, DatasetWriter, FrameRow, WriterOptions};
use kinesight_pipeline::scenario::{Scenario, build_replay, compare_commands};
use kinesight_pipeline::{FrameLog, PipelineConfig, RecordSink, Sink, SinkError, run};
use kinesight_stage::StopReason;

fn scenario(frames: usize) -> Scenario {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../calib/scenarios/ibvs-apriltag.toml");
    let text = std::fs::read_to_string(path)
        .unwrap()
        .replace("max_iterations = 400", &format!("max_iterations = {frames}"));
    Scenario::from_toml_str(&text, "ibvs-apriltag").unwrap()
}

/// Keeps the camera twist of every frame.
struct Twists(Arc<Mutex<Vec<Option<[f64; 6]>>>>);

impl Sink for Twists {
    fn frame(&mut self, log: &FrameLog) -> Result<(), SinkError> {
        self.0.lock().unwrap().push(log.camera_twist);
        Ok(())
    }
}

#[test]
fn a_recorded_run_replays_to_its_own_commands() {
    let s = scenario(40);
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("run");
    let twists = Arc::new(Mutex::new(Vec::new()));
    let sinks: Vec<Box<dyn Sink>> =
        vec![Box::new(RecordSink::new(&rec)), Box::new(Twists(twists.clone()))];
    let original =
        run(s.build().unwrap().into_stages(), &PipelineConfig::default(), sinks).unwrap().report;
    assert_eq!((original.iterations, &original.stop), (40, &StopReason::MaxIterations));

    let dataset = Dataset::open(&rec).unwrap();
    assert_eq!(dataset.len(), 40);
    let recorded = dataset.clone();
    let replay = build_replay(&s.spec, &s.origin, dataset).unwrap().run().unwrap();
    // the recorder wrote the commands that were sent: the replay computes them again exactly
    let c = compare_commands(&replay, &recorded).expect("commands recorded");
    assert_eq!((c.frames, c.max_difference), (40, 0.0));
    assert_eq!(replay.stop, original.stop);
    assert_eq!(replay.iterations, original.iterations);
    for (a, b) in original.frames.iter().zip(&replay.frames) {
        let k = a.iteration;
        assert_eq!(a.q, b.q, "frame {k}: the recorded joints");
        assert_eq!(a.qd_command, b.qd_command, "frame {k}: the command, bit for bit");
        assert_eq!(a.image_error_px.to_bits(), b.image_error_px.to_bits(), "frame {k}");
        assert_eq!(a.error_norm.to_bits(), b.error_norm.to_bits(), "frame {k}");
        assert_eq!(a.time, b.time, "frame {k}: the recorded timestamp");
        // the true pose comes back through the recorded pose vector (theta-u): to rounding
        assert!((a.translation_error - b.translation_error).abs() < 1e-12, "frame {k}");
    }

    // the same frames without joints: the camera alone, its command the camera twist
    let bare = dir.path().join("bare");
    let source = Dataset::open(&rec).unwrap();
    let mut writer =
        DatasetWriter::create(&bare, source.camera(), WriterOptions::default()).unwrap();
    for (k, meta) in source.frames().iter().enumerate() {
        writer.copy_frame(source.frame_path(k), &FrameRow::at(meta.timestamp.unwrap())).unwrap();
    }
    writer.finish().unwrap();
    let camera_only = build_replay(&s.spec, &s.origin, Dataset::open(&bare).unwrap()).unwrap();
    assert_eq!(camera_only.stages.model, None);
    let report = camera_only.run().unwrap();
    assert_eq!(report.iterations, 40);
    let twists = twists.lock().unwrap();
    let v = nalgebra::Vector6::from_column_slice(&report.frames[0].qd_command);
    let w = nalgebra::Vector6::from(twists[0].unwrap());
    assert!(v.norm() > 1e-3, "the camera is asked to move: {v:?}");
    let ratio = v.dot(&w) / w.dot(&w);
    assert!((v - ratio * w).norm() < 1e-9 * v.norm(), "not parallel: {v:?} vs {w:?}");
    // both gains lie between lambda(inf) = 0.6 and lambda(0) = 2
    assert!((0.3..=3.4).contains(&ratio), "{ratio}");
}

#[test]
fn a_dataset_that_does_not_fit_the_scenario_is_refused() {
    let s = scenario(5);
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("three-joints");
    let dataset = Dataset::open(&rec);
    assert!(dataset.is_err(), "no dataset yet");
    let camera = kinesight_camera::Camera::load(&s.spec.camera.file).unwrap();
    let mut writer =
        DatasetWriter::create(&rec, &camera, WriterOptions { joints: 3, ..Default::default() })
            .unwrap();
    let image =
        kinesight_stage::GrayImage::filled(camera.width as usize, camera.height as usize, 9);
    writer.write_frame(&image, &FrameRow::at(0.0).with_joints(&[0.0, 0.1, 0.2])).unwrap();
    writer.finish().unwrap();
    match build_replay(&s.spec, &s.origin, Dataset::open(&rec).unwrap()) {
        Ok(_) => panic!("a 3-joint recording replayed on a 6-joint robot"),
        Err(e) => assert!(e.to_string().contains("3 joints, the robot 6"), "{e}"),
    }
}

/// ViSP's real AprilTag-grid sequence (no joints: the camera alone) with IBVS on its tag 0,
/// the desired view the first frame's pose 15 cm farther: every frame gives a command, and the
/// camera is asked to back away (`v_z < 0`, the optical axis pointing at the tag).
#[test]
fn visp_rbt_sequence_replays_with_ibvs_on_its_tag() {
    let Some(root) = kinesight_testkit::testdata("visp-images-rbt-apriltag-seq") else { return };
    let dataset = Dataset::open(root.join("rbt/sequence")).unwrap();
    let frames = dataset.len();
    assert_eq!(dataset.joint_count(), 0);
    let text = r#"
name = "visp-rbt-ibvs"
[robot]
file = "puma560"
q0 = [0.0, 0.5, -2.0, 0.0, -1.0, 0.0]
[camera]
file = "visp-apriltag"
flange_from_camera = { translation = [0.0, 0.0, 0.05] }
[[targets]]
pattern = { kind = "apriltag", family = "36h11", id = 0, size = 0.0955 }
pose = { translation = [0.0, 0.0, 0.0] }
[servo]
features = "tag-corners"
desired = { translation = [-0.174, -0.267, 1.112], theta_u_deg = [171.685, 2.999, 47.109] }
interaction = "current"
gain = 0.5
[stop]
max_iterations = 1000
feature_error_px = 0.001
on_fault = "wait"
"#;
    let s = Scenario::from_toml_str(text, "visp-rbt-ibvs").unwrap();
    let report = build_replay(&s.spec, &s.origin, dataset).unwrap().run().unwrap();
    assert_eq!(report.stop, StopReason::EndOfSource);
    assert_eq!(report.iterations, frames, "every frame accounted for");
    for f in &report.frames {
        assert_eq!(f.held, None, "frame {}: tag 0 is in every frame", f.iteration);
        assert_eq!(f.qd_command.len(), 6);
        assert!(f.qd_command.iter().all(|v| v.is_finite()), "{:?}", f.qd_command);
        assert!(f.qd_command[2] < -1e-3, "frame {}: backs away: {:?}", f.iteration, f.qd_command);
        assert!(f.image_error_px > 1.0 && f.image_error_px.is_finite());
    }
}

/// The shipped recording as a Motion-JPEG video file through the loop (OpenCV's videoio, the
/// camera alone as the arm): a command per frame, the first within 2% of the one computed on
/// the lossless frames (JPEG moves the corners by a fraction of a pixel).
#[test]
fn a_video_file_runs_through_the_loop() {
    use kinesight_dataset::{DatasetSource, VideoFrameSource};
    use kinesight_pipeline::scenario::build_on_source;
    let s = scenario(400);
    let shipped = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../datasets/ibvs-apriltag");
    let dataset = Dataset::open(&shipped).unwrap();
    let camera = *dataset.camera();
    let (w, h) = (camera.width as usize, camera.height as usize);
    let dir = tempfile::tempdir().unwrap();
    let clip = dir.path().join("clip.avi");
    let mut writer = kinesight_vision::VideoWriter::mjpeg(&clip, w, h, 25.0).unwrap();
    for k in 0..12 {
        writer.write(&dataset.load_frame(k).unwrap()).unwrap();
    }
    writer.finish().unwrap();

    let reader = kinesight_vision::VideoReader::open_file(&clip).unwrap();
    let video = VideoFrameSource::new(reader, w, h);
    let l = build_on_source(&s.spec, &s.origin, "video".into(), video, camera, None).unwrap();
    let report = l.run().unwrap();
    assert_eq!(report.stop, StopReason::EndOfSource);
    assert_eq!(report.iterations, 12, "every frame of the file");
    let lossless = build_on_source(
        &s.spec,
        &s.origin,
        "lossless".into(),
        DatasetSource::new(dataset),
        camera,
        None,
    )
    .unwrap()
    .run()
    .unwrap();
    let a = nalgebra::Vector6::from_column_slice(&report.frames[0].qd_command);
    let b = nalgebra::Vector6::from_column_slice(&lossless.frames[0].qd_command);
    assert!(b.norm() > 1e-3);
    assert!((a - b).norm() < 0.02 * b.norm(), "{a:?} vs {b:?}");
    // frame k at k frame periods of the loop (25 Hz)
    assert!((report.frames[11].time - 11.0 / 25.0).abs() < 1e-6, "{}", report.frames[11].time);
}

/// A live source through OpenCV's GStreamer backend, without hardware: `videotestsrc is-live`
/// delivers 40 frames at 25 Hz (a test pattern, no tag: every frame is lost and, with
/// `on_fault = wait`, held), run in real time on the camera alone. The run ends with the
/// source, frames arrive at the camera's pace, and every frame is either servoed or counted as
/// dropped.
#[test]
fn a_live_gstreamer_source_runs_in_real_time() {
    use kinesight_dataset::VideoFrameSource;
    use kinesight_pipeline::Mode;
    use kinesight_pipeline::scenario::build_on_source;
    let text = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../calib/scenarios/ibvs-apriltag.toml"),
    )
    .unwrap()
    .replace("feature_error_px = 0.05", "feature_error_px = 0.05\non_fault = \"wait\"");
    let s = Scenario::from_toml_str(&text, "live").unwrap();
    let camera = kinesight_camera::Camera::load(&s.spec.camera.file).unwrap();
    let (w, h) = (camera.width, camera.height);
    let pipeline = format!(
        "videotestsrc is-live=true num-buffers=40 ! video/x-raw,width={w},height={h},\
         framerate=25/1 ! videoconvert ! video/x-raw,format=GRAY8 ! appsink"
    );
    let reader = kinesight_vision::VideoReader::open_gstreamer(&pipeline)
        .unwrap_or_else(|e| panic!("{e} (cargo xtask install installs GStreamer's base plugins)"));
    let live = VideoFrameSource::new(reader, w as usize, h as usize);
    let l = build_on_source(&s.spec, &s.origin, "live".into(), live, camera, None).unwrap();
    let config = PipelineConfig { mode: Mode::RealTime, ..PipelineConfig::default() };
    let summary = run(l.into_stages(), &config, Vec::new()).unwrap();
    let r = &summary.report;
    assert_eq!(r.stop, StopReason::EndOfSource, "{:?}", r.stop);
    assert!(r.frames.iter().all(|f| f.held.is_some()), "no tag in a test pattern");
    assert!(
        r.iterations + summary.dropped.frames as usize <= 40,
        "{} + {:?}",
        r.iterations,
        summary.dropped
    );
    assert!(r.iterations >= 20, "{} frames servoed of 40", r.iterations);
    // 40 frames of a live 25 Hz source take 1.6 s
    assert!(summary.wall_time > 1.4, "{} s", summary.wall_time);

    let bad = kinesight_vision::VideoReader::open_gstreamer("no-such-element ! appsink");
    assert!(bad.is_err_and(|e| e.to_string().contains("GStreamer")));
}
