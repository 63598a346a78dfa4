//! Record then replay: a synthetic sequence of a tag rendered at known poses is recorded with
//! its ground truth; replay finds the same detections as detecting on the frames directly, with
//! corners and poses matching the ground truth; the JSON log says what the reports say.

use crate::common;

use kinesight_camera::{Camera, Intrinsics};
use kinesight_dataset::{
    Dataset, DatasetWriter, FrameRow, ReplayConfig, ReplayEvent, TagPose, WriterOptions, replay,
};
use kinesight_spatial::{Pose, pose_from_vector};
use kinesight_vision::pose::{project_points, tag_object_points};
use kinesight_vision::{Backend, DetectorConfig, GrayImage, load_gray, new_detector};
use nalgebra::{Vector3, Vector6};

const W: usize = 320;
const H: usize = 240;
const TAG_SIZE: f64 = 0.08;

fn camera() -> Camera {
    Camera::pinhole(Intrinsics::new(400.0, 400.0, 159.5, 119.5), W as u32, H as u32).unwrap()
}

/// Renders the apriltag-imgs tag `tag` (10x10 cells, the outer black square is the inner 8x8)
/// seen from `camera_from_tag` (the tag frame of `tag_object_points`: x right, y up on the
/// printed face, z out of it), 4x4 supersampled, on a white background. Pixel `(u, v)` covers
/// `[u - 1/2, u + 1/2] x [v - 1/2, v + 1/2]` (the project's convention).
fn render(tag: &GrayImage, camera_from_tag: &Pose, k: &Intrinsics) -> GrayImage {
    let tag_from_camera = camera_from_tag.inverse();
    let origin = tag_from_camera.translation.vector;
    let cell = TAG_SIZE / 8.0;
    let ss = 4;
    let mut out = GrayImage::filled(W, H, 255);
    for v in 0..H {
        for u in 0..W {
            let mut acc = 0u32;
            for a in 0..ss {
                for b in 0..ss {
                    let pu = u as f64 - 0.5 + (b as f64 + 0.5) / ss as f64;
                    let pv = v as f64 - 0.5 + (a as f64 + 0.5) / ss as f64;
                    let (x, y) = k.normalized_from_pixel(pu, pv);
                    let d = tag_from_camera.rotation * Vector3::new(x, y, 1.0);
                    let s = -origin.z / d.z;
                    let p = origin + d * s;
                    // tag cell coordinates: column from x, row from y (row 0 at the top)
                    let (c, r) = (p.x / cell + 5.0, 5.0 - p.y / cell);
                    acc += if s > 0.0 && (0.0..10.0).contains(&c) && (0.0..10.0).contains(&r) {
                        tag.get(c as usize, r as usize).unwrap() as u32
                    } else {
                        255
                    };
                }
            }
            out.as_mut_slice()[v * W + u] = ((acc + 8) / 16) as u8;
        }
    }
    out
}

/// Four views of a tag about 0.4 m away (the camera looks at the printed face: tag z towards it).
fn poses() -> Vec<Pose> {
    let pi = std::f64::consts::PI;
    [
        [0.00, 0.00, 0.40, pi, 0.0, 0.0],
        [0.02, -0.01, 0.42, pi * 0.93, 0.2, 0.05],
        [-0.03, 0.015, 0.38, pi * 1.05, -0.25, -0.1],
        [0.01, 0.02, 0.45, pi * 0.97, 0.1, 0.3],
    ]
    .iter()
    .map(|v| pose_from_vector(&Vector6::from_row_slice(v)))
    .collect()
}

#[test]
fn record_then_replay_gives_the_same_detections_and_the_ground_truth() {
    let Some(imgs) = common::testdata("apriltag-imgs") else { return };
    let tag = load_gray(imgs.join("tag36h11/tag36_11_00007.png")).unwrap();
    let cam = camera();
    let truth = poses();
    let frames: Vec<GrayImage> = truth.iter().map(|p| render(&tag, p, &cam.intrinsics)).collect();

    let tmp = common::scratch();
    let mut w = DatasetWriter::create(tmp.path(), &cam, WriterOptions::default()).unwrap();
    for (k, (img, p)) in frames.iter().zip(&truth).enumerate() {
        w.write_frame(img, &FrameRow::at(k as f64 / 30.0).with_pose(p)).unwrap();
    }
    w.finish().unwrap();

    let ds = Dataset::open(tmp.path()).unwrap();
    for backend in [Backend::C, Backend::Kornia] {
        let config = ReplayConfig {
            backend,
            detector: DetectorConfig { decimation: 1.0, ..DetectorConfig::default() },
            tag_size: Some(TAG_SIZE),
            ..ReplayConfig::default()
        };
        let mut direct = new_detector(backend, config.detector.clone()).unwrap();
        let mut reports = Vec::new();
        let summary = replay(&ds, config, |_, ev| {
            if let ReplayEvent::Frame(r) = ev {
                reports.push(r.clone());
            }
        })
        .unwrap();
        assert_eq!((summary.processed, summary.detections), (4, 4), "{backend}: {summary}");
        let (mut corner_err, mut dt, mut dr): (f64, f64, f64) = (0.0, 0.0, 0.0);
        for (k, r) in reports.iter().enumerate() {
            assert_eq!(r.index, k as u64);
            assert_eq!(r.timestamp, Some(k as f64 / 30.0));
            // the same detections as on the frames before recording
            let expected = direct.detect(&frames[k]).unwrap();
            let got: Vec<_> = r.tags.iter().map(|t| t.detection.clone()).collect();
            assert_eq!(got, expected, "{backend} frame {k}");
            assert_eq!(r.tags.len(), 1);
            assert_eq!(r.tags[0].detection.id, 7);
            // against the ground truth recorded with the frame
            let gt = ds.frames()[k].camera_from_target_pose().unwrap();
            let projected = project_points(&gt, &tag_object_points(TAG_SIZE), &cam.intrinsics);
            for (c, p) in r.tags[0].detection.corners.iter().zip(&projected) {
                corner_err = corner_err.max((c - p.unwrap()).norm());
            }
            let TagPose::Solved(p) = &r.tags[0].pose else { panic!("{:?}", r.tags[0].pose) };
            let best = &p.best.camera_from_object;
            dt = dt.max((best.translation.vector - gt.translation.vector).norm());
            dr = dr.max((best.rotation.inverse() * gt.rotation).angle());
        }
        eprintln!(
            "{backend}: corners within {corner_err:.3} px of the truth, pose within {dt:.2e} m \
             and {dr:.2e} rad; {summary}"
        );
        assert!(corner_err < 0.5, "{backend}: {corner_err} px");
        // The C library's corners are within 0.06 px here (measured): pose within 1 mm and
        // 10 mrad (measured 0.05 mm, 2.4 mrad). kornia's are within 0.3 px, which on an 80 px
        // tag seen face-on leaves the tilt poorly determined (measured 0.05 rad): its poses are
        // checked through its corners only.
        if backend == Backend::C {
            assert!(dt < 1e-3 && dr < 1e-2, "{backend}: {dt} m, {dr} rad");
        }
    }
}

/// The JSON log of a frame carries what the report carries: index, timestamp, file, ids,
/// corners, both poses, timings.
#[test]
fn frame_reports_as_json() {
    let Some(imgs) = common::testdata("apriltag-imgs") else { return };
    let tag = load_gray(imgs.join("tag36h11/tag36_11_00003.png")).unwrap();
    let cam = camera();
    let truth = poses();
    let tmp = common::scratch();
    let mut w = DatasetWriter::create(tmp.path(), &cam, WriterOptions::default()).unwrap();
    w.write_frame(&render(&tag, &truth[1], &cam.intrinsics), &FrameRow::at(2.5)).unwrap();
    drop(w);
    let ds = Dataset::open(tmp.path()).unwrap();
    let mut json = Vec::new();
    let mut tags = Vec::new();
    let config = ReplayConfig { tag_size: Some(TAG_SIZE), ..ReplayConfig::default() };
    replay(&ds, config, |p, ev| {
        if let ReplayEvent::Frame(r) = ev {
            json.push(r.to_json());
            tags = r.tags.clone();
            assert_eq!(p.bar(4), "[####] 1/1");
        }
    })
    .unwrap();
    let j = &json[0];
    assert_eq!(j["index"], 0);
    assert_eq!(j["timestamp"], 2.5);
    assert_eq!(j["file"], "frames/000000.png");
    assert_eq!(j["tags"][0]["id"], 3);
    assert_eq!(j["tags"][0]["family"], "36h11");
    let c = &tags[0].detection.corners;
    assert_eq!(j["tags"][0]["corners"][2][1].as_f64().unwrap(), c[2].y);
    let TagPose::Solved(p) = &tags[0].pose else { panic!() };
    let t = p.second.camera_from_object.translation.vector;
    assert_eq!(j["tags"][0]["poses"][1]["translation"][2].as_f64().unwrap(), t.z);
    assert!(j["timing_ms"]["detect"].as_f64().unwrap() > 0.0);
    // text round trip of the log line
    let line = serde_json::to_string(j).unwrap();
    assert_eq!(&serde_json::from_str::<serde_json::Value>(&line).unwrap(), j);
}
