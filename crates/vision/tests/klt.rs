//! Corners and pyramidal KLT on real texture with exactly known sub-pixel motion, loss reports
//! when points leave the image, re-detection with fresh ids, and the real EuRoC MH_01 pair
//! against its ground-truth relative pose.
//!
//! Known sub-pixel motion without an interpolation model: a real image shifted by an integer
//! number of pixels, then both images box-averaged by `s`, differ by exactly `shift / s` pixels
//! (each output pixel is the mean of the same original block).

use crate::common;

use kinesight_camera::Camera;
use kinesight_testkit::allocations;
use kinesight_vision::GrayImage;
use kinesight_vision::klt::{CornerConfig, CornerDetector, KltConfig, KltTracker, LossReason};
use nalgebra::{Point2, Vector2};
use opencv::core::{Mat, Point2d, Vector};
use opencv::prelude::*;

/// `img` shifted by whole pixels (content moves by `-(dx, dy)`: output `(u, v)` is input
/// `(u + dx, v + dy)`), then box-averaged by `s` (width and height divided by `s`, rounded
/// down after removing a margin of `m` pixels on each side so that every block is inside).
fn shifted_down(img: &GrayImage, dx: i64, dy: i64, s: usize, m: usize) -> GrayImage {
    let (w, h) = ((img.width() - 2 * m) / s, (img.height() - 2 * m) / s);
    let mut data = vec![0u8; w * h];
    for v in 0..h {
        for u in 0..w {
            let mut sum = 0u32;
            for j in 0..s {
                for i in 0..s {
                    let x = (m + u * s + i) as i64 + dx;
                    let y = (m + v * s + j) as i64 + dy;
                    sum += img.get(x as usize, y as usize).unwrap() as u32;
                }
            }
            data[v * w + u] = ((sum as f64) / (s * s) as f64).round() as u8;
        }
    }
    GrayImage::new(w, h, data).unwrap()
}

fn euroc(dir: &std::path::Path, frame: u32) -> GrayImage {
    kinesight_vision::load_gray(dir.join(format!("mh01_frame{frame}.png"))).unwrap()
}

fn percentile(mut v: Vec<f64>, q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Real texture (EuRoC frame 1) moved by exactly known sub-pixel amounts: (1.5, -0.5) px and
/// (2.5, 1.0) px (shift then 2x box average), (1.75, -0.75) px (4x), and a large (20.5, 8.5) px
/// that needs the pyramid. Tracked displacements: median error below 0.06 px, 90th percentile
/// below 0.12 px (measured: medians 0.023-0.041 px, p90 0.054-0.088 px; the half-pixel phases
/// are the hardest for the bilinear model on this aliased texture), and at least 90% of the
/// corners kept (75% for the large shift, which moves a 20 px strip out of the image).
#[test]
fn tracked_displacement_matches_known_sub_pixel_shift() {
    let dir = require_testdata!("kornia-euroc-mh01-pair");
    let img = euroc(&dir, 1);
    for (dx, dy, s) in [(3i64, -1i64, 2usize), (5, 2, 2), (7, -3, 4), (41, 17, 2)] {
        let a = shifted_down(&img, 0, 0, s, 48);
        let b = shifted_down(&img, dx, dy, s, 48);
        let truth = Vector2::new(-(dx as f64) / s as f64, -(dy as f64) / s as f64);
        let mut tracker =
            KltTracker::new(KltConfig { min_tracks: 0, ..KltConfig::default() }).unwrap();
        tracker.process(&a).unwrap();
        let started = tracker.tracks().len();
        assert!(started > 50, "{started} corners");
        tracker.process(&b).unwrap();
        let errors: Vec<f64> =
            tracker.tracks().iter().map(|t| (t.position - t.previous - truth).norm()).collect();
        let kept = errors.len() as f64 / started as f64;
        let (median, p90) = (percentile(errors.clone(), 0.5), percentile(errors, 0.9));
        eprintln!(
            "shift ({:.2}, {:.2}) px: {started} corners, {:.0}% kept, error median {median:.4} px, p90 {p90:.4} px, lost {:?}",
            truth.x,
            truth.y,
            kept * 100.0,
            tracker.lost().iter().map(|l| l.reason).collect::<Vec<_>>().len()
        );
        assert!(median < 0.06 && p90 < 0.12, "median {median} p90 {p90}");
        // The large shift moves the corners of a 20 px strip out of the image.
        assert!(kept > if dx > 20 { 0.75 } else { 0.9 }, "kept {kept}");
        for t in tracker.tracks() {
            assert_eq!(t.age, 1);
        }
    }
}

/// The content moves 40 px to the left (a crop of one image): the corners that leave the image
/// are reported lost (every one whose true position is outside; at least 90% of them as
/// `LeftImage`, the others failing the flow or the forward-backward check), the others keep their ids, and at most 2% of them
/// track more than 0.05 px off the truth; re-detection then adds corners with new ids in the
/// uncovered strip.
#[test]
fn points_leaving_the_image_are_reported() {
    let dir = require_testdata!("kornia-euroc-mh01-pair");
    let full = euroc(&dir, 1);
    let crop = |x0: usize| {
        let (w, h) = (600, 400);
        let mut data = Vec::with_capacity(w * h);
        for v in 0..h {
            data.extend_from_slice(&full.row(v + 40)[x0..x0 + w]);
        }
        GrayImage::new(w, h, data).unwrap()
    };
    let (a, b) = (crop(40), crop(80)); // b(u) = a(u + 40)
    let config = KltConfig { min_tracks: 600, ..KltConfig::default() };
    let mut tracker = KltTracker::new(config).unwrap();
    tracker.process(&a).unwrap();
    let before: Vec<_> = tracker.tracks().to_vec();
    let max_id = before.iter().map(|t| t.id).max().unwrap();
    tracker.process(&b).unwrap();
    let border = config.border;
    let inside = |p: Point2<f64>| p.x >= border && p.x <= 599.0 - border;
    let (mut left, mut wrong) = (0, 0);
    for t in &before {
        let truth = t.position - Vector2::new(40.0, 0.0);
        let lost = tracker.lost().iter().find(|l| l.id == t.id);
        let live = tracker.tracks().iter().find(|l| l.id == t.id);
        assert!(lost.is_some() != live.is_some(), "track {} both or neither", t.id);
        if !inside(Point2::from(truth)) {
            left += 1;
            let l =
                lost.unwrap_or_else(|| panic!("track {} at {} left but is live", t.id, t.position));
            assert_eq!(l.last_position, t.position);
        } else if let Some(live) = live {
            if (live.position - truth).norm() > 0.05 {
                wrong += 1;
            }
            assert_eq!(live.previous, t.position);
        }
    }
    // KLT's occasional false match (similar texture, consistent both ways) stays rare.
    let survivors = tracker.tracks().iter().filter(|t| t.age == 1).count();
    assert!(wrong * 50 <= survivors, "{wrong} of {survivors} tracks off by more than 0.05 px");
    let left_reported = tracker.lost().iter().filter(|l| l.reason == LossReason::LeftImage).count();
    eprintln!(
        "{} corners, {left} truly left, {left_reported} reported LeftImage, {} lost in all, {} live, {wrong} off by > 0.05 px",
        before.len(),
        tracker.lost().len(),
        tracker.tracks().len()
    );
    assert!(left > 10, "the test moves corners out ({left})");
    assert!(left_reported * 10 >= left * 9, "{left_reported} of {left} reported as LeftImage");
    // LeftImage reports are right but for KLT's rare false matches near the border.
    let false_left = tracker
        .lost()
        .iter()
        .filter(|l| l.reason == LossReason::LeftImage && l.last_position.x - 40.0 > border + 2.0)
        .count();
    let flow = tracker.lost().iter().filter(|l| l.reason == LossReason::FlowFailed).count();
    eprintln!("{false_left} LeftImage reports for points inside, {flow} flow failures");
    assert!(false_left <= 2, "{false_left} LeftImage reports for points that stay inside");
    // Re-detection: new ids, age 0, some in the strip that came into view.
    let new: Vec<_> = tracker.tracks().iter().filter(|t| t.age == 0).collect();
    assert!(!new.is_empty());
    assert!(new.iter().all(|t| t.id > max_id));
    assert!(new.iter().any(|t| t.position.x > 560.0));
    let mut ids: Vec<u64> = tracker.tracks().iter().map(|t| t.id).collect();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), tracker.tracks().len(), "ids are unique");
    // Deterministic: a second tracker gives the same tracks and losses.
    let mut again = KltTracker::new(config).unwrap();
    again.process(&a).unwrap();
    again.process(&b).unwrap();
    assert_eq!(again.tracks(), tracker.tracks());
    assert_eq!(again.lost(), tracker.lost());
}

/// EuRoC MH_01 frames 1 and 2 (real motion: 2.70 deg rotation, 659 mm mostly forward): KLT
/// tracks, undistorted with the published cam0 calibration (calib/cameras/euroc-mh01-cam0.yaml),
/// give through OpenCV's 5-point RANSAC and recoverPose a rotation within 1 deg of the ground
/// truth's 2.7021 deg and a translation direction within 5 deg of [0.2422, -0.2330, 0.9418]
/// (kornia-rs's tolerances for the same pair; the sign of t is folded as kornia does).
#[test]
fn euroc_pair_relative_pose_from_tracks() {
    let dir = require_testdata!("kornia-euroc-mh01-pair");
    let camera = Camera::load("euroc-mh01-cam0").unwrap();
    let config = KltConfig {
        levels: 4,
        window: 31,
        max_forward_backward: Some(1.0),
        corners: CornerConfig { max_corners: 1500, min_distance: 6.0, ..CornerConfig::default() },
        ..KltConfig::default()
    };
    let mut tracker = KltTracker::new(config).unwrap();
    tracker.process(&euroc(&dir, 1)).unwrap();
    let started = tracker.tracks().len();
    tracker.process(&euroc(&dir, 2)).unwrap();
    let mut p1 = Vector::<Point2d>::new();
    let mut p2 = Vector::<Point2d>::new();
    for t in tracker.tracks().iter().filter(|t| t.age == 1) {
        let (x1, y1) = camera.unproject(t.previous.x, t.previous.y).unwrap();
        let (x2, y2) = camera.unproject(t.position.x, t.position.y).unwrap();
        p1.push(Point2d::new(x1, y1));
        p2.push(Point2d::new(x2, y2));
    }
    let tracked = p1.len();
    assert!(tracked > 150, "{tracked} of {started} tracked");
    let k = Mat::eye(3, 3, opencv::core::CV_64F).unwrap().to_mat().unwrap();
    let mut mask = Mat::default();
    // 1 px at f = 458 in normalized units.
    let e = opencv::calib3d::find_essential_mat_matrix(
        &p1,
        &p2,
        &k,
        opencv::calib3d::RANSAC,
        0.999,
        1.0 / 458.0,
        &mut mask,
    )
    .unwrap();
    let (mut r, mut t) = (Mat::default(), Mat::default());
    let inliers =
        opencv::calib3d::recover_pose_estimated(&e, &p1, &p2, &k, &mut r, &mut t, &mut mask)
            .unwrap();
    let r = |i, j| *r.at_2d::<f64>(i, j).unwrap();
    let trace = r(0, 0) + r(1, 1) + r(2, 2);
    let angle = ((trace - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees();
    let t = nalgebra::Vector3::new(
        *t.at_2d::<f64>(0, 0).unwrap(),
        *t.at_2d::<f64>(1, 0).unwrap(),
        *t.at_2d::<f64>(2, 0).unwrap(),
    )
    .normalize();
    let gt = nalgebra::Vector3::new(0.2422, -0.2330, 0.9418).normalize();
    let dir_err = t.dot(&gt).abs().clamp(-1.0, 1.0).acos().to_degrees();
    eprintln!(
        "EuRoC pair: {started} corners, {tracked} tracked, {inliers} inliers; rotation {angle:.3} deg (truth 2.7021), translation direction error {dir_err:.2} deg"
    );
    assert!((angle - 2.7021).abs() < 1.0, "rotation {angle}");
    assert!(dir_err < 5.0, "translation direction error {dir_err}");
}

/// The error function (Abramowitz and Stegun 7.1.26, absolute error below 1.5e-7).
fn erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.3275911 * x.abs());
    let y = 1.0
        - (((((1.061405429 * t - 1.453152027) * t) + 1.421413741) * t - 0.284496736) * t
            + 0.254829592)
            * t
            * (-x * x).exp();
    y.copysign(x)
}

/// Corners: Shi-Tomasi and Harris find the 4 corners of a rectangle and respect the mask;
/// sub-pixel refinement puts saddle corners within 0.05 px of the truth (measured 0.029 px); bad settings are
/// errors naming the field.
#[test]
fn corners_and_bad_settings() {
    // A bright rectangle with sub-pixel sides, edges blurred by a Gaussian of 1 px.
    let (w, h) = (120, 100);
    let (x0, x1, y0, y1) = (40.3, 90.6, 30.7, 70.2);
    let blurred = |p: f64, a: f64| erf((p - a) / 2f64.sqrt());
    let mut data = vec![0u8; w * h];
    for v in 0..h {
        for u in 0..w {
            let (u, v) = (u as f64, v as f64);
            let cover =
                0.25 * (blurred(u, x0) - blurred(u, x1)) * (blurred(v, y0) - blurred(v, y1));
            data[v as usize * w + u as usize] = (40.0 + 160.0 * cover).round() as u8;
        }
    }
    let img = GrayImage::new(w, h, data).unwrap();
    for harris in [None, Some(0.04)] {
        let mut det =
            CornerDetector::new(CornerConfig { harris_k: harris, ..CornerConfig::default() })
                .unwrap();
        let corners = det.detect(&img).unwrap().to_vec();
        assert_eq!(corners.len(), 4, "{harris:?}: {corners:?}");
        // L-corners: cornerSubPix is biased towards the inside of a blurred L-corner (its
        // tip is rounded), so only within 0.5 px here; the saddle test below is the accurate one.
        for truth in [(x0, y0), (x1, y0), (x1, y1), (x0, y1)] {
            let d = corners
                .iter()
                .map(|c| (c.x - truth.0).hypot(c.y - truth.1))
                .fold(f64::INFINITY, f64::min);
            assert!(d < 0.5, "{harris:?}: corner {truth:?} found {d} px off");
        }
        // Masked: only the left half.
        let mut m = GrayImage::filled(w, h, 0);
        for v in 0..h {
            for u in 0..60 {
                m.as_mut_slice()[v * w + u] = 255;
            }
        }
        let masked = det.detect_masked(&img, Some(&m)).unwrap();
        assert_eq!(masked.len(), 2);
        assert!(masked.iter().all(|c| c.x < 60.0));
    }
    // Saddle (chessboard X-) corners, the Gaussian-blurred (sigma 1 px) checkerboard
    // 1/2 (1 + erf(x) erf(y)): at sub-pixel positions, found within 0.05 px.
    let mut det = CornerDetector::new(CornerConfig::default()).unwrap();
    let mut worst = 0.0f64;
    for (cx, cy) in [(60.0, 50.0), (60.25, 49.5), (59.7, 50.35), (60.5, 50.5)] {
        let mut data = vec![0u8; w * h];
        for v in 0..h {
            for u in 0..w {
                let s = blurred(u as f64, cx) * blurred(v as f64, cy);
                data[v * w + u] = (40.0 + 160.0 * 0.5 * (1.0 + s)).round() as u8;
            }
        }
        let img = GrayImage::new(w, h, data).unwrap();
        let corners = det.detect(&img).unwrap();
        assert_eq!(corners.len(), 1, "{corners:?}");
        let d = (corners[0].x - cx).hypot(corners[0].y - cy);
        worst = worst.max(d);
        assert!(d < 0.05, "saddle ({cx}, {cy}) found at {}", corners[0]);
    }
    eprintln!("saddle corners: worst {worst:.4} px");
    let e = CornerDetector::new(CornerConfig { quality_level: 1.5, ..Default::default() })
        .unwrap_err()
        .to_string();
    assert!(e.contains("quality_level"), "{e}");
    let e =
        KltTracker::new(KltConfig { window: 20, ..Default::default() }).unwrap_err().to_string();
    assert!(e.contains("window"), "{e}");
    let mut tracker = KltTracker::new(KltConfig::default()).unwrap();
    assert!(tracker.add_points(&[Point2::new(1.0, 1.0)]).is_err(), "no frame yet");
    tracker.process(&img).unwrap();
    let e = tracker.process(&GrayImage::filled(50, 50, 0)).unwrap_err().to_string();
    assert!(e.contains("50x50") && e.contains("120x100"), "{e}");
    let e = tracker.add_points(&[Point2::new(500.0, 1.0)]).unwrap_err().to_string();
    assert!(e.contains("points[0]"), "{e}");
}

/// Hand-added points are tracked with the ids returned; a steady sequence keeps every id.
#[test]
fn added_points_keep_their_ids() {
    let dir = require_testdata!("kornia-euroc-mh01-pair");
    let img = euroc(&dir, 1);
    let a = shifted_down(&img, 0, 0, 2, 48);
    let b = shifted_down(&img, 2, 0, 2, 48);
    let mut tracker = KltTracker::new(KltConfig { min_tracks: 0, ..KltConfig::default() }).unwrap();
    tracker.process(&a).unwrap();
    let corners: Vec<_> = tracker.tracks().iter().take(5).map(|t| t.position).collect();
    let first = tracker.add_points(&corners).unwrap();
    tracker.process(&b).unwrap();
    for (i, c) in corners.iter().enumerate() {
        let t = tracker.tracks().iter().find(|t| t.id == first + i as u64).unwrap();
        assert!((t.position - (c - Vector2::new(1.0, 0.0))).norm() < 0.1, "{t:?}");
    }
}

/// Once the buffers have grown, tracking a frame allocates nothing on the Rust side.
#[test]
fn tracking_does_not_allocate_after_warm_up() {
    let dir = require_testdata!("kornia-euroc-mh01-pair");
    let img = euroc(&dir, 1);
    let frames: Vec<GrayImage> = (0..4).map(|k| shifted_down(&img, k, 0, 2, 48)).collect();
    let mut tracker = KltTracker::new(KltConfig { min_tracks: 0, ..KltConfig::default() }).unwrap();
    tracker.process(&frames[0]).unwrap();
    tracker.process(&frames[1]).unwrap();
    tracker.process(&frames[2]).unwrap();
    let (n, r) = allocations(|| tracker.process(&frames[3]));
    r.unwrap();
    assert!(!tracker.tracks().is_empty());
    assert_eq!(n, 0, "{n} allocations");
}
