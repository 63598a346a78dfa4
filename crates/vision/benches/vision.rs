//! Benchmarks of kinesight-vision: AprilTag detection with both backends on the same images
//! (one thread; ratio and recall printed), tag pose from 4 corners with VVS refinement, PnP,
//! and region moments of a 640x480 binary image.
//!
//! `cargo bench -p kinesight-vision --bench vision`. The detection benchmarks need the shared
//! test data (`KINESIGHT_TESTDATA` or `../shared/testdata`); they are skipped without it.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use kinesight_camera::Intrinsics;
use kinesight_spatial::pose_from_vector;
use kinesight_vision::moments::{
    BinaryImage, Connectivity, binary_moments, connected_components, region_moments,
};
use kinesight_vision::pose::{VvsSettings, project_points, solve_pnp, tag_object_points, tag_pose};
use kinesight_vision::{
    Backend, DetectorConfig, GrayImage, TagDetection, TagFamily, load_gray, new_detector,
};
use nalgebra::{Point2, Point3, Vector6};

fn testdata() -> Option<PathBuf> {
    let root = std::env::var_os("KINESIGHT_TESTDATA").map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/testdata"))
    });
    root.is_dir().then_some(root)
}

fn floats(s: &str) -> Vec<f64> {
    s.split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
        .filter(|t| !t.is_empty())
        .filter_map(|t| t.parse().ok())
        .collect()
}

/// Reference corners (C-library convention) of an image: `(id, corners)`.
type Refs = Vec<(u32, [Point2<f64>; 4])>;

fn visp_refs(path: &std::path::Path) -> Refs {
    let text = std::fs::read_to_string(path).unwrap();
    let mut out = Vec::new();
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    while let Some(head) = lines.next() {
        let id = head.rsplit('_').next().unwrap().trim().parse().unwrap();
        let c = std::array::from_fn(|_| {
            let f = floats(lines.next().unwrap());
            Point2::new(f[1], f[0])
        });
        out.push((id, c));
    }
    out
}

fn apriltag_refs(path: &std::path::Path) -> Refs {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let f = floats(l);
            (f[0] as u32, std::array::from_fn(|k| Point2::new(f[1 + 2 * k], f[2 + 2 * k])))
        })
        .collect()
}

/// Reference tags found within 1 px.
fn recall(refs: &Refs, dets: &[TagDetection]) -> usize {
    refs.iter()
        .filter(|(id, c)| {
            dets.iter().any(|d| {
                d.id == *id
                    && d.corners_c_convention()
                        .iter()
                        .zip(c)
                        .all(|(p, q)| (p.x - q.x).abs() <= 1.0 && (p.y - q.y).abs() <= 1.0)
            })
        })
        .count()
}

fn bench_detection(c: &mut Criterion) {
    let Some(root) = testdata() else {
        eprintln!("SKIPPED detection benchmarks: no test data (set KINESIGHT_TESTDATA)");
        return;
    };
    let images: Vec<(&str, GrayImage, Refs)> = vec![
        (
            "AprilTag.png 640x480 (12 tags)",
            load_gray(root.join("visp-images-apriltag/AprilTag/AprilTag.png")).unwrap(),
            visp_refs(&root.join("visp-images-apriltag/AprilTag/ground_truth_detection.txt")),
        ),
        (
            "34085369442 799x533 (25 tags)",
            load_gray(root.join("apriltag-test-data/34085369442_304b6bafd9_c.jpg")).unwrap(),
            apriltag_refs(&root.join("apriltag-test-data/34085369442_304b6bafd9_c.txt")),
        ),
    ];
    let mut group = c.benchmark_group("apriltag");
    group.sample_size(30);
    let mut summary = Vec::new();
    for (name, img, refs) in &images {
        for decimation in [1.0f32, 2.0] {
            let mut times = [0.0f64; 2];
            let mut found = [0usize; 2];
            for (b, backend) in [Backend::C, Backend::Kornia].into_iter().enumerate() {
                let cfg = DetectorConfig {
                    decimation,
                    threads: 1,
                    ..DetectorConfig::for_family(TagFamily::Tag36h11)
                };
                let mut det = new_detector(backend, cfg).unwrap();
                found[b] = recall(refs, &det.detect(img).unwrap());
                group.bench_function(
                    format!("{name} / {backend} / decimation {decimation}"),
                    |bch| bch.iter(|| black_box(det.detect(black_box(img)).unwrap())),
                );
                // a direct timing for the side-by-side table (criterion's report has the
                // confidence intervals)
                let n = 20;
                let t0 = Instant::now();
                for _ in 0..n {
                    black_box(det.detect(img).unwrap());
                }
                times[b] = t0.elapsed().as_secs_f64() * 1e3 / n as f64;
            }
            summary.push(format!(
                "{name:32} decimation {decimation}: C {:7.2} ms (recall {:2}/{}), kornia {:7.2} ms (recall {:2}/{}), C/kornia time ratio {:.2}",
                times[0],
                found[0],
                refs.len(),
                times[1],
                found[1],
                refs.len(),
                times[0] / times[1]
            ));
        }
    }
    group.finish();
    eprintln!(
        "\nAprilTag detection, one thread, tag36h11 (recall: reference tags found within 1 px):"
    );
    for line in summary {
        eprintln!("  {line}");
    }
}

fn bench_pose(c: &mut Criterion) {
    let k = Intrinsics::new(615.0, 615.0, 312.0, 243.0);
    let truth = pose_from_vector(&Vector6::new(0.02, -0.1, 0.5, 2.16, 0.96, -0.35));
    let size = 0.053;
    let p = project_points(&truth, &tag_object_points(size), &k);
    // corners with 0.1 px of deterministic "noise" so that VVS has work to do
    let corners: [Point2<f64>; 4] = std::array::from_fn(|i| {
        let q = p[i].unwrap();
        Point2::new(q.x + [0.1, -0.07, 0.05, -0.1][i], q.y + [-0.05, 0.1, -0.08, 0.06][i])
    });
    let settings = VvsSettings::default();
    c.bench_function("tag pose from 4 corners (IPPE, both solutions, VVS)", |b| {
        b.iter(|| black_box(tag_pose(black_box(&corners), &k, size, &settings).unwrap()))
    });
    // general PnP, 20 non-planar points
    let mut s = 1u64;
    let mut rnd = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let obj: Vec<Point3<f64>> =
        (0..20).map(|_| Point3::new(0.2 * rnd(), 0.15 * rnd(), 0.1 * rnd())).collect();
    let img: Vec<Point2<f64>> = project_points(&truth, &obj, &k)
        .into_iter()
        .map(|q| {
            let q = q.unwrap();
            Point2::new(q.x + 0.2 * rnd(), q.y + 0.2 * rnd())
        })
        .collect();
    c.bench_function("PnP 20 points (DLT, VVS, covariance)", |b| {
        b.iter(|| black_box(solve_pnp(black_box(&obj), black_box(&img), &k, &settings).unwrap()))
    });
}

fn bench_moments(c: &mut Criterion) {
    // 640x480 binary image: 12 filled ellipses
    let (w, h) = (640usize, 480usize);
    let mut data = vec![false; w * h];
    for e in 0..12 {
        let (cx, cy) = (60.0 + 100.0 * (e % 6) as f64, 120.0 + 240.0 * (e / 6) as f64);
        let (a, bb) = (35.0 + 2.0 * e as f64, 60.0 - 2.0 * e as f64);
        for v in 0..h {
            for u in 0..w {
                let (x, y) = ((u as f64 - cx) / a, (v as f64 - cy) / bb);
                if x * x + y * y <= 1.0 {
                    data[v * w + u] = true;
                }
            }
        }
    }
    let binary = BinaryImage::new(w, h, data).unwrap();
    c.bench_function("moments m_ij i+j<=3 of a 640x480 binary image", |b| {
        b.iter(|| black_box(binary_moments(black_box(&binary))))
    });
    c.bench_function("connected components + per-region moments, 640x480", |b| {
        b.iter(|| {
            let l = connected_components(black_box(&binary), Connectivity::Eight);
            black_box(region_moments(&l))
        })
    });
}

criterion_group!(benches, bench_pose, bench_moments, bench_detection);
criterion_main!(benches);
