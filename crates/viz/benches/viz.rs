//! What streaming one servo frame to rerun costs on the thread that logs it (the pipeline's
//! sink thread): a 640x480 gray image, 4 detected points and their tracks, the Puma 560's links
//! from its forward model, the camera pose and path, and nine scalar rows (the RerunSink's
//! frame). Into memory (the SDK's batching and encoding, no I/O) and into an .rrd file.

use criterion::{Criterion, criterion_group, criterion_main};
use kinesight_camera::{Camera, Intrinsics};
use kinesight_viz::{Color, Recording, RecordingOptions, RobotView, Track2, Track3};

struct Frame {
    robot: RobotView,
    tracks: Track2,
    path: Track3,
    image: Vec<u8>,
    k: u64,
}

impl Frame {
    fn new(rec: &Recording) -> Self {
        let model = kinesight_robot::description::load("puma560").expect("the Puma 560 model");
        let robot = RobotView::new("world/robot", &model);
        robot.log_static(rec, 0.05).unwrap();
        let camera =
            Camera::pinhole(Intrinsics::new(800.0, 800.0, 320.0, 240.0), 640, 480).unwrap();
        rec.log_pinhole("world/camera/image", &camera).unwrap();
        let image = (0..640 * 480).map(|i| (i % 251) as u8).collect();
        Self {
            robot,
            tracks: Track2::new("world/camera/image/tracks", Color::TRACK),
            path: Track3::new("world/camera_path", Color::PATH),
            image,
            k: 0,
        }
    }

    fn log(&mut self, rec: &Recording) {
        let k = self.k;
        self.k += 1;
        // tracks grow without bound in a run; keep them at a typical run's length (150 frames)
        if k.is_multiple_of(150) {
            self.tracks = Track2::new("world/camera/image/tracks", Color::TRACK);
            self.path = Track3::new("world/camera_path", Color::PATH);
        }
        rec.set_time(k, 0.04 * k as f64).unwrap();
        rec.log_gray_image("world/camera/image", 640, 480, &self.image).unwrap();
        let s = 1e-3 * (k % 150) as f64;
        let pixels = [(200.0 + s, 150.0), (440.0, 150.0 + s), (440.0 - s, 330.0), (200.0, 330.0)];
        rec.log_points2d("world/camera/image/detected", pixels, Color::DETECTED, 4.0).unwrap();
        self.tracks.push(&pixels);
        self.tracks.log(rec).unwrap();
        let q = [0.1 + s, -0.6, 0.4, 0.2, 0.7 - s, 0.3];
        self.robot.log(rec, &q).unwrap();
        let tool = self.robot.kinematics().world_from_tool;
        rec.log_pose("world/camera", &tool).unwrap();
        self.path.push(&tool);
        self.path.log(rec).unwrap();
        let e = [s, -s, 0.5 * s, 2.0 * s, -s, s, 0.1, 0.2];
        rec.log_scalars("plots/error", &e).unwrap();
        rec.log_scalars("plots/error_norm", &[s]).unwrap();
        rec.log_scalars("plots/image_error_px", &[s]).unwrap();
        rec.log_scalars("plots/pose_error", &[s, s]).unwrap();
        rec.log_scalars("plots/twist", &[s; 6]).unwrap();
        rec.log_scalars("plots/joints/q", &q).unwrap();
        rec.log_scalars("plots/joints/qd", &q).unwrap();
        rec.log_scalars("plots/joints/qd_command", &q).unwrap();
        rec.log_scalars("plots/joints/tau", &q).unwrap();
    }
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("viz");
    {
        let (rec, memory) = Recording::memory(&RecordingOptions::default()).unwrap();
        let mut frame = Frame::new(&rec);
        group.bench_function("servo_frame_to_memory", |b| {
            b.iter(|| {
                frame.log(&rec);
                // drop what was logged now and then so memory stays bounded
                if frame.k.is_multiple_of(256) {
                    drop(memory.take_chunks());
                }
            })
        });
        rec.finish().unwrap();
    }
    {
        let dir = tempfile::tempdir().unwrap();
        let options = RecordingOptions {
            rrd: Some(dir.path().join("bench.rrd")),
            ..RecordingOptions::default()
        };
        let rec = Recording::open(&options).unwrap();
        let mut frame = Frame::new(&rec);
        group.bench_function("servo_frame_to_rrd", |b| b.iter(|| frame.log(&rec)));
        rec.finish().unwrap();
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
