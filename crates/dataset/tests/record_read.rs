//! Record a dataset, read it back: frames byte-identical, CSV values exact, camera identical; a
//! recording cut short keeps every frame written; the recorder refuses bad input.

use crate::common;

use kinesight_camera::Camera;
use kinesight_dataset::{
    Dataset, DatasetError, DatasetWriter, FrameRow, Layout, WriterOptions, format,
};
use kinesight_spatial::{pose_from_vector, pose_to_vector};
use nalgebra::Vector6;

const W: usize = 64;
const H: usize = 48;

/// Awkward values: thirds, tiny and huge magnitudes, negative zero.
fn record_values(k: usize) -> (f64, Vector6<f64>, [f64; 3]) {
    let t = 1.0 / 3.0 + k as f64 * 0.033_333_333_333_333_33;
    let pose = Vector6::new(
        0.1 * k as f64 - 1.0 / 7.0,
        -0.0,
        1.5e-17 + k as f64,
        0.3 / (k as f64 + 1.0),
        -2.9,
        1e-300,
    );
    let joints = [std::f64::consts::PI / (k as f64 + 2.0), -1e12 * k as f64, 5e-324];
    (t, pose, joints)
}

#[test]
fn write_then_read_back_exactly() {
    let tmp = common::scratch();
    let dir = tmp.path().join("run");
    let camera = common::small_camera(W as u32, H as u32);
    let options = WriterOptions { joints: 3, ..Default::default() };
    let mut writer = DatasetWriter::create(&dir, &camera, options).unwrap();
    let images: Vec<_> = (0..6).map(|k| common::noise_image(W, H, k as u64 + 1)).collect();
    for (k, img) in images.iter().enumerate() {
        let (t, pose, q) = record_values(k);
        let mut record = FrameRow::at(t);
        // frame 2 without ground truth, frame 4 without joints, frame 5 without a timestamp
        if k != 2 {
            record = record.with_pose_vector(pose);
        }
        if k != 4 {
            record = record.with_joints(&q);
        }
        if k == 5 {
            record.timestamp = None;
        }
        assert_eq!(writer.write_frame(img, &record).unwrap(), k as u64);
    }
    assert_eq!(writer.finish().unwrap(), 6);

    let ds = Dataset::open(&dir).unwrap();
    assert_eq!(ds.layout(), Layout::Kinesight);
    assert_eq!(ds.len(), 6);
    assert_eq!(ds.joint_count(), 3);
    assert_eq!(*ds.camera(), camera, "camera file round trip");
    for (k, (meta, img)) in ds.frames().iter().zip(&images).enumerate() {
        let (t, pose, q) = record_values(k);
        assert_eq!(meta.index, k as u64);
        assert_eq!(meta.file.to_str().unwrap(), format!("frames/{k:06}.png"));
        let expect_t = (k != 5).then_some(t);
        assert_eq!(meta.timestamp.map(f64::to_bits), expect_t.map(f64::to_bits), "frame {k}");
        let expect_pose = (k != 2).then_some(pose);
        let bits = |v: &Vector6<f64>| v.map(f64::to_bits);
        assert_eq!(meta.camera_from_target.as_ref().map(bits), expect_pose.as_ref().map(bits));
        let expect_q = (k != 4).then(|| q.to_vec());
        assert_eq!(
            meta.joints.as_ref().map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>()),
            expect_q.map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>()),
            "frame {k}"
        );
        let back = ds.load_frame(k).unwrap();
        assert_eq!(back.as_slice(), img.as_slice(), "frame {k}: pixels differ");
        assert_eq!((back.width(), back.height()), (W, H));
    }
    // No temporary file left behind.
    let leftovers: Vec<_> = std::fs::read_dir(dir.join(format::FRAMES_DIR))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| !n.ends_with(".png"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    // The file starts with the version comment and the header.
    let text = std::fs::read_to_string(dir.join(format::FRAMES_CSV)).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("# kinesight dataset format 1"));
    assert_eq!(
        lines.next(),
        Some("index,timestamp,file,cMo_tx,cMo_ty,cMo_tz,cMo_tux,cMo_tuy,cMo_tuz,q1,q2,q3")
    );
    // frame 2: no ground truth, so six empty cells
    let row2 = lines.nth(2).unwrap();
    let (t2, _, _) = record_values(2);
    assert_eq!(
        row2,
        format!("2,{t2:?},frames/000002.png,,,,,,,0.7853981633974483,-2000000000000.0,5e-324")
    );
}

/// A pose given as a `Pose` is stored as its pose vector; reading gives the same pose back to
/// rounding.
#[test]
fn pose_ground_truth_round_trip() {
    let tmp = common::scratch();
    let camera =
        Camera::pinhole(kinesight_camera::Intrinsics::new(500.0, 500.0, 31.5, 23.5), 64, 48)
            .unwrap();
    let mut writer = DatasetWriter::create(tmp.path(), &camera, WriterOptions::default()).unwrap();
    let pose = pose_from_vector(&Vector6::new(0.1, -0.2, 0.9, 0.3, -0.4, 2.5));
    writer
        .write_frame(&common::noise_image(64, 48, 9), &FrameRow::at(0.0).with_pose(&pose))
        .unwrap();
    drop(writer);
    let ds = Dataset::open(tmp.path()).unwrap();
    let back = ds.frames()[0].camera_from_target_pose().unwrap();
    assert_eq!(ds.frames()[0].camera_from_target.unwrap(), pose_to_vector(&pose));
    let err = (back.inverse() * pose).to_homogeneous() - nalgebra::Matrix4::identity();
    assert!(err.abs().max() < 1e-14, "{err}");
}

/// A recording cut short (the writer dropped without `finish`, as when the run fails) keeps
/// every frame whose `write_frame` returned: the dataset opens and they all load.
#[test]
fn cut_short_recording_keeps_what_was_written() {
    let tmp = common::scratch();
    let camera = common::small_camera(W as u32, H as u32);
    let mut writer = DatasetWriter::create(tmp.path(), &camera, WriterOptions::default()).unwrap();
    for k in 0..3 {
        writer.write_frame(&common::noise_image(W, H, 100 + k), &FrameRow::at(k as f64)).unwrap();
    }
    // The rows are in the file while the writer is still alive (no buffering).
    let ds = Dataset::open(tmp.path()).unwrap();
    assert_eq!(ds.len(), 3);
    std::mem::forget(writer); // no destructor, no finish: as if the process died here
    for k in 0..3 {
        assert_eq!(ds.load_frame(k).unwrap(), common::noise_image(W, H, 100 + k as u64));
    }
}

/// `copy_frame` stores the file's bytes unchanged; explicit indices may skip numbers.
#[test]
fn copied_frames_are_byte_identical() {
    let tmp = common::scratch();
    let camera = common::small_camera(W as u32, H as u32);
    let src_dir = tmp.path().join("src");
    let mut first = DatasetWriter::create(&src_dir, &camera, WriterOptions::default()).unwrap();
    first.write_frame(&common::noise_image(W, H, 5), &FrameRow::at(0.5)).unwrap();
    first.finish().unwrap();
    let src = src_dir.join("frames/000000.png");

    let dst = tmp.path().join("dst");
    let mut writer = DatasetWriter::create(&dst, &camera, WriterOptions::default()).unwrap();
    let idx = writer.copy_frame(&src, &FrameRow::at(1.0).with_index(40)).unwrap();
    assert_eq!(idx, 40);
    assert_eq!(writer.write_frame(&common::noise_image(W, H, 6), &FrameRow::at(2.0)).unwrap(), 41);
    writer.finish().unwrap();
    assert_eq!(std::fs::read(&src).unwrap(), std::fs::read(dst.join("frames/000040.png")).unwrap());
    let ds = Dataset::open(&dst).unwrap();
    assert_eq!(ds.frames().iter().map(|f| f.index).collect::<Vec<_>>(), vec![40, 41]);
}

/// The recorder refuses, naming the field: a frame of the wrong size, non-finite or decreasing
/// timestamps, a wrong joint count, NaN ground truth, an index that does not increase, and a
/// folder that already holds a dataset.
#[test]
fn writer_refuses_bad_input() {
    let tmp = common::scratch();
    let camera = common::small_camera(W as u32, H as u32);
    let options = WriterOptions { joints: 2, ..Default::default() };
    let mut w = DatasetWriter::create(tmp.path(), &camera, options).unwrap();
    let img = common::noise_image(W, H, 1);
    let msg = |e: DatasetError| e.to_string();
    let e = w.write_frame(&common::noise_image(W + 1, H, 1), &FrameRow::at(0.0)).unwrap_err();
    assert!(msg(e).contains("65x48"));
    let e = w.write_frame(&img, &FrameRow::at(f64::NAN)).unwrap_err();
    assert!(msg(e).contains("timestamp"));
    let e = w.write_frame(&img, &FrameRow::at(0.0).with_joints(&[1.0])).unwrap_err();
    assert!(msg(e).contains("joints"));
    let e = w.write_frame(&img, &FrameRow::at(0.0).with_joints(&[1.0, f64::INFINITY])).unwrap_err();
    assert!(msg(e).contains("q2"));
    let nan_pose = Vector6::new(0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0);
    let e = w.write_frame(&img, &FrameRow::at(0.0).with_pose_vector(nan_pose)).unwrap_err();
    assert!(msg(e).contains("camera_from_target"));
    assert_eq!(w.write_frame(&img, &FrameRow::at(5.0)).unwrap(), 0);
    let e = w.write_frame(&img, &FrameRow::at(4.0)).unwrap_err();
    assert!(msg(e).contains("earlier"), "decreasing timestamp");
    let e = w.write_frame(&img, &FrameRow::at(6.0).with_index(0)).unwrap_err();
    assert!(msg(e).contains("index"));
    // refused frames left no row behind
    assert_eq!(w.frames_written(), 1);
    drop(w);
    assert_eq!(Dataset::open(tmp.path()).unwrap().len(), 1);
    let again = DatasetWriter::create(tmp.path(), &camera, options).unwrap_err();
    assert!(matches!(again, DatasetError::AlreadyExists { .. }), "{again}");
    assert!(again.to_string().contains("frames.csv"));
}

/// The example of datasets/README.md is a valid `frames.csv`.
#[test]
fn readme_example_parses() {
    let readme = concat!(env!("CARGO_MANIFEST_DIR"), "/../../datasets/README.md");
    let text = std::fs::read_to_string(readme).unwrap();
    let start = text.find("    # kinesight dataset format 1").expect("example in README");
    let example: String = text[start..]
        .lines()
        .take_while(|l| !l.trim().is_empty())
        .map(|l| format!("{}\n", l.trim_start()))
        .collect();
    let tmp = common::scratch();
    std::fs::write(tmp.path().join(format::FRAMES_CSV), &example).unwrap();
    let camera = common::small_camera(W as u32, H as u32);
    kinesight_camera::CameraFile::new(camera)
        .save(&tmp.path().join(format::CAMERA_FILE), kinesight_camera::FileFormat::OpenCv)
        .unwrap();
    let ds = Dataset::open(tmp.path()).unwrap();
    assert_eq!((ds.len(), ds.joint_count()), (2, 6));
    assert_eq!(ds.frames()[1].timestamp, Some(1.0 / 30.0));
    assert!(ds.frames()[0].camera_from_target.is_some());
    assert!(ds.frames()[1].camera_from_target.is_none());
}

/// Format 2: the commanded joint velocities next to the joints, read back bit for bit, empty
/// where a frame has none; a command without the columns, or of the wrong length, is refused.
#[test]
fn commands_round_trip_in_format_2() {
    let tmp = common::scratch();
    let dir = tmp.path().join("commanded");
    let camera = common::small_camera(W as u32, H as u32);
    let options = WriterOptions { joints: 2, commands: true, ..Default::default() };
    let mut writer = DatasetWriter::create(&dir, &camera, options).unwrap();
    let commands = [[0.1, -1.0 / 3.0], [1e-300, -0.0]];
    for (k, u) in commands.iter().enumerate() {
        let q = [k as f64, 0.5];
        let row = FrameRow::at(k as f64).with_joints(&q).with_command(u);
        writer.write_frame(&common::noise_image(W, H, k as u64 + 1), &row).unwrap();
    }
    let q = [2.0, 0.5];
    writer.write_frame(&common::noise_image(W, H, 9), &FrameRow::at(2.0).with_joints(&q)).unwrap();
    assert!(
        writer
            .write_frame(&common::noise_image(W, H, 9), &FrameRow::at(3.0).with_command(&[1.0]))
            .is_err()
    );
    writer.finish().unwrap();
    let text = std::fs::read_to_string(dir.join(format::FRAMES_CSV)).unwrap();
    assert!(text.starts_with("# kinesight dataset format 2\n"), "{text}");
    assert!(text.lines().nth(1).unwrap().ends_with(",q1,q2,qd_cmd1,qd_cmd2"));
    let ds = Dataset::open(&dir).unwrap();
    for (k, u) in commands.iter().enumerate() {
        let got = ds.frames()[k].command.as_ref().unwrap();
        assert_eq!(got.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), u.map(f64::to_bits));
    }
    assert_eq!(ds.frames()[2].command, None);

    // without the columns a command is refused, naming the field
    let plain = tmp.path().join("plain");
    let mut writer =
        DatasetWriter::create(&plain, &camera, WriterOptions { joints: 2, ..Default::default() })
            .unwrap();
    let e = writer
        .write_frame(&common::noise_image(W, H, 1), &FrameRow::at(0.0).with_command(&[0.0, 0.0]))
        .unwrap_err();
    assert!(e.to_string().contains("command"), "{e}");
}
