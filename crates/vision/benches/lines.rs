//! Line extraction on 640x480 images, one core (OpenCV's thread pool set to 1 thread): the
//! whole [`LineDetector::detect`] (segments, merging, sub-pixel refinement) with the LSD and
//! Hough backends, and LSD alone for comparison. Images: ViSP's castle render (640x480, test
//! data) and OpenCV's left01.jpg chessboard view (640x480, many edges); a synthetic 640x480
//! quadrilateral when the test data is absent.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use kinesight_camera::{Camera, Intrinsics};
use kinesight_vision::GrayImage;
use kinesight_vision::lines::{LineConfig, LineDetector, SegmentDetector};

fn testdata() -> Option<PathBuf> {
    let root = std::env::var_os("KINESIGHT_TESTDATA").map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/testdata"))
    });
    root.is_dir().then_some(root)
}

/// A bright quadrilateral on a dark background, 640x480 (fallback image).
fn synthetic() -> GrayImage {
    let (w, h) = (640, 480);
    let mut data = vec![40u8; w * h];
    for v in 0..h {
        for u in 0..w {
            let (x, y) = (u as f64, v as f64);
            if y > 0.1 * x + 100.0 && y < 380.0 - 0.05 * x && x > 120.0 + 0.1 * y && x < 540.0 {
                data[v * w + u] = 200;
            }
        }
    }
    GrayImage::new(w, h, data).unwrap()
}

fn bench_lines(c: &mut Criterion) {
    opencv::core::set_num_threads(1).unwrap();
    let mut images: Vec<(&str, GrayImage)> = Vec::new();
    if let Some(root) = testdata() {
        let castle =
            root.join("visp-images-castle-simu/mbt-depth/Castle-simu/Images/Image_0001.png");
        let left = root.join("opencv-samples-calib/left01.jpg");
        images.push(("castle", kinesight_vision::load_gray(castle).unwrap()));
        images.push(("left01", kinesight_vision::load_gray(left).unwrap()));
    } else {
        eprintln!("no test data (set KINESIGHT_TESTDATA): synthetic image only");
        images.push(("synthetic", synthetic()));
    }
    let camera = Camera::pinhole(Intrinsics::new(600.0, 600.0, 319.5, 239.5), 640, 480).unwrap();
    let mut group = c.benchmark_group("lines 640x480");
    for (name, img) in &images {
        assert_eq!((img.width(), img.height()), (640, 480));
        for (backend, segments) in [
            ("lsd", SegmentDetector::lsd()),
            (
                "lsd-scale-0.5",
                match SegmentDetector::lsd() {
                    SegmentDetector::Lsd {
                        sigma_scale,
                        quant,
                        angle_tolerance_deg,
                        density,
                        ..
                    } => SegmentDetector::Lsd {
                        scale: 0.5,
                        sigma_scale,
                        quant,
                        angle_tolerance_deg,
                        density,
                    },
                    other => other,
                },
            ),
            ("hough", SegmentDetector::hough()),
            ("contours", SegmentDetector::contours()),
        ] {
            let config = LineConfig { segments, ..LineConfig::default() };
            let mut detector = LineDetector::new(config).unwrap();
            let n = detector.detect(img, &camera).unwrap().len();
            eprintln!("{name} {backend}: {} segments, {n} lines", detector.segments().len());
            group.bench_function(format!("{name}/{backend}"), |b| {
                b.iter(|| black_box(detector.detect(black_box(img), &camera).unwrap().len()))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_lines);
criterion_main!(benches);
