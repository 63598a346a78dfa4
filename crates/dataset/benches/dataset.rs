//! Recording and replay costs per 640x480 frame: PNG encoding + CSV row, loading a frame, and
//! replaying one (load, detect, both poses per tag).
//!
//! Frames: ViSP's AprilTag-grid sequence (../shared/testdata/visp-images-rbt-apriltag-seq, or
//! `$KINESIGHT_TESTDATA`); without it, a synthetic gradient with a checkerboard.

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use kinesight_camera::{Camera, Intrinsics};
use kinesight_dataset::{Dataset, DatasetWriter, FrameRow, ReplayConfig, Replayer, WriterOptions};
use kinesight_vision::{DetectorConfig, GrayImage, load_gray};

fn sequence_dir() -> Option<PathBuf> {
    let root = std::env::var_os("KINESIGHT_TESTDATA").map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/testdata"))
    });
    let dir = root.join("visp-images-rbt-apriltag-seq/rbt/sequence");
    dir.is_dir().then_some(dir)
}

fn frame() -> (GrayImage, Camera) {
    let camera = Camera::pinhole(
        Intrinsics::new(
            607.178466796875,
            607.2342529296875,
            321.39129638671875,
            241.91822814941406,
        ),
        640,
        480,
    )
    .unwrap();
    if let Some(dir) = sequence_dir() {
        return (load_gray(dir.join("color_image_0000.png")).unwrap(), camera);
    }
    eprintln!("test data not found: benchmarking a synthetic frame");
    let data = (0..480 * 640)
        .map(|i| {
            let (u, v) = (i % 640, i / 640);
            if (u / 40 + v / 40) % 2 == 0 { (u / 3) as u8 } else { 255 - (v / 2) as u8 }
        })
        .collect();
    (GrayImage::new(640, 480, data).unwrap(), camera)
}

fn bench(c: &mut Criterion) {
    let (image, camera) = frame();
    let tmp = std::env::temp_dir().join(format!("kinesight-dataset-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let dir = tmp.join("fast");
    let options = WriterOptions { joints: 6, ..Default::default() };
    let mut writer = DatasetWriter::create(&dir, &camera, options).unwrap();
    let q = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6];
    let mut t = 0.0;
    c.bench_function("write_frame_640x480", |b| {
        b.iter(|| {
            t += 1.0 / 30.0;
            writer.write_frame(&image, &FrameRow::at(t).with_joints(&q)).unwrap()
        })
    });
    let size = std::fs::metadata(dir.join("frames/000000.png")).unwrap().len();
    eprintln!("write_frame_640x480: {size} bytes per frame");
    let ds = Dataset::open(&dir).unwrap();
    c.bench_function("load_frame_640x480", |b| b.iter(|| ds.load_frame(0).unwrap()));
    let config = ReplayConfig {
        detector: DetectorConfig { decimation: 2.0, ..DetectorConfig::default() },
        tag_size: Some(0.0955),
        ..ReplayConfig::default()
    };
    let mut replayer = Replayer::new(config).unwrap();
    c.bench_function("replay_frame_640x480_c_dec2", |b| {
        b.iter(|| replayer.process_frame(&ds, 0).unwrap())
    });
    let _ = std::fs::remove_dir_all(&tmp);
}

criterion_group!(benches, bench);
criterion_main!(benches);
