//! Line extraction: sub-pixel accuracy on synthetic images with known lines (anti-aliased
//! edges drawn here with exact pixel coverage), the `(rho, theta)` convention against
//! kinesight-servo's line feature, lines curved by lens distortion, and smoke runs on the ViSP
//! line sequence and OpenCV's line samples (real images, no numeric ground truth: plausible
//! counts, frame-to-frame consistency).

use crate::common;

use kinesight_camera::{Camera, Distortion, Intrinsics, RadialTangential};
use kinesight_servo::Feature;
use kinesight_servo::feature::LineFeature;
use kinesight_testkit::allocations;
use kinesight_vision::GrayImage;
use kinesight_vision::lines::{ImageLine, LineConfig, LineDetector, SegmentDetector};
use nalgebra::{Vector2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const DARK: f64 = 50.0;
const BRIGHT: f64 = 190.0;

/// `F` with `F'' = clamp(z, 0, 1)`' antiderivative: the integral of `clamp(z, 0, 1)`.
fn clamp_integral(z: f64) -> f64 {
    if z <= 0.0 {
        0.0
    } else if z <= 1.0 {
        0.5 * z * z
    } else {
        z - 0.5
    }
}

/// Exact fraction of the pixel square `[u - 1/2, u + 1/2] x [v - 1/2, v + 1/2]` on the side
/// `n . p > c` of a line (`n` unit): integrate, along the axis where the line is flatter, the
/// clamped linear length of the bright part of each column (row).
fn coverage(n: Vector2<f64>, c: f64, u: f64, v: f64) -> f64 {
    // Swap axes so that |n.1| >= |n.0| (the line is flatter along axis 0).
    let (n0, n1, p0, p1) = if n.y.abs() >= n.x.abs() { (n.x, n.y, u, v) } else { (n.y, n.x, v, u) };
    // For fixed s (axis-0 position), the bright part of [p1 - 1/2, p1 + 1/2] has length
    // clamp(a + b s): n1 > 0: y > (c - n0 s)/n1; n1 < 0: y < (c - n0 s)/n1.
    let (a, b) =
        if n1 > 0.0 { (p1 + 0.5 - c / n1, n0 / n1) } else { (c / n1 - p1 + 0.5, -n0 / n1) };
    let (s0, s1) = (p0 - 0.5, p0 + 0.5);
    if b.abs() < 1e-12 {
        return (a + b * p0).clamp(0.0, 1.0);
    }
    (clamp_integral(a + b * s1) - clamp_integral(a + b * s0)) / b
}

/// An image, dark on `n . p < c` and bright beyond, each pixel its exact area mix, plus
/// Gaussian noise of `sigma` gray levels.
fn render(w: usize, h: usize, lines: &[(Vector2<f64>, f64)], sigma: f64, seed: u64) -> GrayImage {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut data = vec![0u8; w * h];
    for v in 0..h {
        for u in 0..w {
            // A convex bright region: the product of the half-planes' coverages (exact away
            // from the corners).
            let cov: f64 =
                lines.iter().map(|(n, c)| coverage(*n, *c, u as f64, v as f64)).product();
            let mut value = DARK + (BRIGHT - DARK) * cov;
            if sigma > 0.0 {
                // Box-Muller
                let (a, b): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
                value += sigma * (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos();
            }
            data[v * w + u] = value.round().clamp(0.0, 255.0) as u8;
        }
    }
    GrayImage::new(w, h, data).unwrap()
}

/// The LSD backend's settings (the default but for the segments).
fn lsd() -> LineConfig {
    LineConfig { segments: SegmentDetector::lsd(), ..LineConfig::default() }
}

fn pinhole(w: u32, h: u32) -> Camera {
    Camera::pinhole(Intrinsics::new(500.0, 480.0, (w as f64 - 1.0) / 2.0 + 3.2, 118.7), w, h)
        .unwrap()
}

/// Largest distance between the true line and the detected one over the true line's visible
/// part (its clip to the image), pixels; and the angle between their normals, radians.
fn line_error(n: Vector2<f64>, c: f64, w: usize, h: usize, found: &ImageLine) -> (f64, f64) {
    let t = Vector2::new(-n.y, n.x);
    let foot = n * c;
    let mut worst = 0.0f64;
    // Walk the true line across the image.
    for k in -2000..=2000 {
        let p = foot + t * (k as f64 * 0.5);
        if p.x < 0.0 || p.y < 0.0 || p.x > w as f64 - 1.0 || p.y > h as f64 - 1.0 {
            continue;
        }
        worst = worst.max(found.distance_px(p.x, p.y).abs());
    }
    let nf = Vector2::new(found.theta_px.cos(), found.theta_px.sin());
    (worst, nf.dot(&n).clamp(-1.0, 1.0).acos())
}

/// The detected line closest (in normal angle and offset) to the true one.
fn closest(lines: &[ImageLine], n: Vector2<f64>, c: f64) -> Option<&ImageLine> {
    lines.iter().min_by(|a, b| {
        let score = |l: &ImageLine| {
            let nf = Vector2::new(l.theta_px.cos(), l.theta_px.sin());
            (1.0 - nf.dot(&n)) * 1e4 + (l.rho_px - c).abs()
        };
        score(a).total_cmp(&score(b))
    })
}

/// One random line per image (random direction, passing within 40 px of the centre): the
/// fitted line stays within 0.02 px of the truth over the whole image and its normal within
/// 0.006 deg noise-free; within 0.03 px and 0.01 deg with Gaussian noise of 2 gray levels, and
/// 0.06 px, 0.02 deg with 5 gray levels (contrast 140). Measured: 0.0097 px, 0.0031 deg
/// (noise-free); 0.0100 px, 0.0029 deg (sigma 2).
fn random_lines_are_found_to_sub_pixel_accuracy_with(config: LineConfig) {
    let (w, h) = (320usize, 240usize);
    let camera = pinhole(w as u32, h as u32);
    let mut detector = LineDetector::new(config).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for (sigma, tol_px, tol_deg) in [(0.0, 0.02, 0.006), (2.0, 0.03, 0.01), (5.0, 0.06, 0.02)] {
        let (mut worst_px, mut worst_deg) = (0.0f64, 0.0f64);
        for i in 0..16 {
            let phi: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            let n = Vector2::new(phi.cos(), phi.sin());
            let centre = Vector2::new(
                w as f64 / 2.0 + rng.random_range(-40.0..40.0),
                h as f64 / 2.0 + rng.random_range(-40.0..40.0),
            );
            let c = n.dot(&centre);
            let img = render(w, h, &[(n, c)], sigma, 100 + i);
            let lines = detector.detect(&img, &camera).unwrap();
            assert!(!lines.is_empty(), "line {i} (phi {phi}) not found");
            // The best-supported line is the drawn one.
            let (dist, angle) = line_error(n, c, w, h, &lines[0]);
            worst_px = worst_px.max(dist);
            worst_deg = worst_deg.max(angle.to_degrees());
            assert!(
                dist < tol_px && angle.to_degrees() < tol_deg,
                "sigma {sigma}, line {i} (phi {phi:.4}): {dist:.4} px, {:.4} deg, {} lines",
                angle.to_degrees(),
                lines.len()
            );
            // Spurious lines: none with a comparable support.
            for l in &lines[1..] {
                assert!(l.points * 4 < lines[0].points, "spurious line {l:?}");
            }
        }
        eprintln!("sigma {sigma}: worst {worst_px:.4} px, {worst_deg:.5} deg");
    }
}

#[test]
fn random_lines_are_found_to_sub_pixel_accuracy() {
    random_lines_are_found_to_sub_pixel_accuracy_with(LineConfig::default());
}

/// The same with LSD segments.
#[test]
fn random_lines_are_found_to_sub_pixel_accuracy_lsd() {
    random_lines_are_found_to_sub_pixel_accuracy_with(lsd());
}

/// Vertical, horizontal and diagonal edges at sub-pixel offsets (0, 1/4, 1/2, 0.8 px from a
/// pixel centre): within 0.02 px and 1e-3 rad (measured: 0.012 px).
fn axis_aligned_and_diagonal_edges_at_sub_pixel_offsets_with(config: LineConfig) {
    let (w, h) = (200usize, 160usize);
    let camera = pinhole(w as u32, h as u32);
    let mut detector = LineDetector::new(config).unwrap();
    let mut worst = 0.0f64;
    for phi in [0.0, std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_4, 2.0] {
        for frac in [0.0, 0.25, 0.5, 0.8] {
            let n = Vector2::new(f64::cos(phi), f64::sin(phi));
            let c = n.dot(&Vector2::new(100.0, 80.0)) + frac;
            let img = render(w, h, &[(n, c)], 0.0, 1);
            let lines = detector.detect(&img, &camera).unwrap();
            let (dist, angle) = line_error(n, c, w, h, &lines[0]);
            worst = worst.max(dist);
            assert!(dist < 0.02 && angle < 1e-3, "phi {phi} offset {frac}: {dist} px {angle} rad");
        }
    }
    eprintln!("axis/diagonal edges: worst {worst:.5} px");
}

#[test]
fn axis_aligned_and_diagonal_edges_at_sub_pixel_offsets() {
    axis_aligned_and_diagonal_edges_at_sub_pixel_offsets_with(LineConfig::default());
}

/// The same with LSD segments.
#[test]
fn axis_aligned_and_diagonal_edges_at_sub_pixel_offsets_lsd() {
    axis_aligned_and_diagonal_edges_at_sub_pixel_offsets_with(lsd());
}

/// A bright quadrilateral: its four sides, each within 0.05 px (corners excluded from the
/// truth's comparison by the fit's outlier rejection), and nothing else of note.
fn a_quadrilateral_gives_its_four_sides_with(config: LineConfig) {
    let (w, h) = (320usize, 240usize);
    let camera = pinhole(w as u32, h as u32);
    let corners = [
        Vector2::new(70.3, 50.8),
        Vector2::new(250.6, 70.1),
        Vector2::new(230.2, 200.4),
        Vector2::new(60.9, 180.7),
    ];
    // Inward normals (bright inside).
    let sides: Vec<(Vector2<f64>, f64)> = (0..4)
        .map(|i| {
            let (a, b) = (corners[i], corners[(i + 1) % 4]);
            let d = (b - a).normalize();
            let n = Vector2::new(-d.y, d.x);
            (n, n.dot(&a))
        })
        .collect();
    let centre = corners.iter().sum::<Vector2<f64>>() / 4.0;
    for (n, c) in &sides {
        assert!(n.dot(&centre) > *c, "normals point inwards");
    }
    let img = render(w, h, &sides, 1.0, 3);
    let mut detector = LineDetector::new(config).unwrap();
    let lines = detector.detect(&img, &camera).unwrap().to_vec();
    assert!(lines.len() >= 4, "{} lines", lines.len());
    for (i, (n, c)) in sides.iter().enumerate() {
        let l = closest(&lines, *n, *c).unwrap();
        let t = Vector2::new(-n.y, n.x);
        // Distance at both corners of the side.
        let (a, b) = (corners[i], corners[(i + 1) % 4]);
        let da = l.distance_px(a.x, a.y).abs();
        let db = l.distance_px(b.x, b.y).abs();
        let angle = Vector2::new(l.theta_px.cos(), l.theta_px.sin()).dot(n).acos();
        eprintln!("side {i}: {da:.4} {db:.4} px at the corners, {angle:.2e} rad");
        assert!(da < 0.05 && db < 0.05 && angle < 3e-4, "side {i}: {da} {db} px, {angle} rad");
        // Its end points are near the corners (within the corner zone LSD leaves out).
        let (s0, s1) = (t.dot(&l.ends[0].coords), t.dot(&l.ends[1].coords));
        let (ta, tb) = (t.dot(&a), t.dot(&b));
        assert!(
            (s0.min(s1) - ta.min(tb)).abs() < 8.0 && (s0.max(s1) - ta.max(tb)).abs() < 8.0,
            "side {i}: ends at {s0:.1}, {s1:.1} along the side, corners at {ta:.1}, {tb:.1}"
        );
    }
    // The four sides are the four best-supported lines.
    for l in &lines[..4] {
        assert!(sides.iter().any(|(n, c)| {
            closest(std::slice::from_ref(l), *n, *c).is_some_and(|l| (l.rho_px - c).abs() < 0.1)
        }));
    }
}

#[test]
fn a_quadrilateral_gives_its_four_sides() {
    a_quadrilateral_gives_its_four_sides_with(LineConfig::default());
}

/// The same with LSD segments.
#[test]
fn a_quadrilateral_gives_its_four_sides_lsd() {
    a_quadrilateral_gives_its_four_sides_with(lsd());
}

/// The `(rho, theta)` of a 3-D line's image equals kinesight-servo's `LineFeature` of the same
/// line (up to its `(-rho, theta + pi)` equivalence, resolved by `align_to`), to 2e-6 in rho
/// (normalized units; 0.001 px at f = 500) and 2e-5 rad in theta (measured: 4.3e-7, 7.9e-6);
/// and theta's normal points from dark to bright.
#[test]
fn rho_theta_match_the_servo_line_feature() {
    let (w, h) = (320u32, 240u32);
    let camera = pinhole(w, h);
    let k = camera.intrinsics;
    let mut detector = LineDetector::new(LineConfig::default()).unwrap();
    let cases = [
        (Vector3::new(0.05, -0.02, 1.0), Vector3::new(1.0, 0.3, 0.2)),
        (Vector3::new(-0.1, 0.04, 0.8), Vector3::new(0.2, 1.0, -0.4)),
        (Vector3::new(0.0, 0.0, 1.2), Vector3::new(-0.7, 0.7, 0.5)),
        // Through (almost) the principal point: rho near 0.
        (Vector3::new(0.0001, 0.0, 1.0), Vector3::new(0.3, 1.0, 0.0)),
    ];
    for (i, (point, dir)) in cases.iter().enumerate() {
        let model = LineFeature::from_camera_line(point, dir).unwrap();
        // The model line in pixels: x = (u - cx)/fx, y = (v - cy)/fy in [6.27].
        let (ct, st) = (model.theta.cos(), model.theta.sin());
        let (a, b) = (ct / k.fx, st / k.fy);
        let c0 = model.rho + k.cx * ct / k.fx + k.cy * st / k.fy;
        let norm = a.hypot(b);
        let (n, c) = (Vector2::new(a, b) / norm, c0 / norm);
        for bright_side in [1.0, -1.0] {
            let img = render(w as usize, h as usize, &[(n * bright_side, c * bright_side)], 0.0, 5);
            let found = detector.detect(&img, &camera).unwrap()[0];
            // dark-to-bright normal in normalized coordinates: bright side is n.p > c in pixels
            let bright = Vector2::new(k.fx * found.theta.cos(), k.fy * found.theta.sin());
            assert!(bright.dot(&(n * bright_side)) > 0.0, "case {i}: normal not dark to bright");
            let mut measured = LineFeature::new(found.rho, found.theta, 0.0, 0.0, 1.0).unwrap();
            measured.align_to(&model);
            let dtheta = kinesight_servo::feature::wrap_angle(measured.theta - model.theta);
            eprintln!(
                "case {i} side {bright_side}: rho error {:.2e}, theta error {:.2e}",
                measured.rho - model.rho,
                dtheta
            );
            assert!(
                (measured.rho - model.rho).abs() < 2e-6 && dtheta.abs() < 2e-5,
                "case {i} side {bright_side}: measured ({}, {}) model ({}, {})",
                measured.rho,
                measured.theta,
                model.rho,
                model.theta
            );
        }
    }
}

/// A straight 3-D edge through a lens with strong barrel distortion is curved in the image;
/// LSD breaks it into pieces, which merge (in undistorted coordinates) into one line whose
/// normalized `(rho, theta)` matches the truth within 1e-4 (0.05 px at f = 500).
#[test]
fn lines_curved_by_distortion_merge_into_the_straight_line() {
    let (w, h) = (320u32, 240u32);
    let k = Intrinsics::new(300.0, 300.0, 160.2, 119.7);
    let camera = Camera::new(
        k,
        Distortion::RadialTangential(RadialTangential::new(-0.28, 0.07, 0.0, 0.0, 0.0)),
        w,
        h,
    )
    .unwrap();
    // The true line in undistorted normalized coordinates.
    let (rho, theta) = (-0.22f64, 1.4f64);
    let (n, c) = (Vector2::new(theta.cos(), theta.sin()), rho);
    let mut data = vec![0u8; (w * h) as usize];
    for v in 0..h as usize {
        for u in 0..w as usize {
            // 8x8 supersampling of the undistorted side, near the curve only.
            let side = |du: f64, dv: f64| {
                let (x, y) = camera.unproject(u as f64 + du, v as f64 + dv).unwrap();
                n.dot(&Vector2::new(x, y)) - c
            };
            let d0 = side(0.0, 0.0) * k.fx;
            let cov = if d0 > 3.0 {
                1.0
            } else if d0 < -3.0 {
                0.0
            } else {
                let mut inside = 0;
                for i in 0..8 {
                    for j in 0..8 {
                        if side((i as f64 + 0.5) / 8.0 - 0.5, (j as f64 + 0.5) / 8.0 - 0.5) > 0.0 {
                            inside += 1;
                        }
                    }
                }
                inside as f64 / 64.0
            };
            data[v * w as usize + u] = (DARK + (BRIGHT - DARK) * cov).round() as u8;
        }
    }
    let img = GrayImage::new(w as usize, h as usize, data).unwrap();
    let mut detector = LineDetector::new(LineConfig::default()).unwrap();
    detector.detect(&img, &camera).unwrap();
    let segments = detector.segments().len();
    let best = detector.lines()[0];
    eprintln!(
        "distorted: {segments} segments, best line from {} segments: rho {:.6} theta {:.6}, rms {:.3} px",
        best.segments, best.rho, best.theta, best.rms
    );
    assert!(best.segments >= 2, "the curve should come as several segments");
    assert!((best.rho - rho).abs() < 1e-4 && (best.theta - theta).abs() < 1e-4, "{best:?}");
    // Without the distortion model the same pixels do not fit one line as well.
    let pin = Camera::pinhole(k, w, h).unwrap();
    let straight = detector.detect(&img, &pin).unwrap()[0];
    assert!(straight.rms > 3.0 * best.rms, "rms {} vs {}", straight.rms, best.rms);
}

/// The Hough backend finds the same line (its segments are coarser; the refinement is shared).
#[test]
fn hough_backend_agrees() {
    let (w, h) = (320usize, 240usize);
    let camera = pinhole(w as u32, h as u32);
    let config = LineConfig { segments: SegmentDetector::hough(), ..LineConfig::default() };
    let mut detector = LineDetector::new(config).unwrap();
    let n = Vector2::new(0.6f64, -0.8);
    let c = n.dot(&Vector2::new(150.3, 110.9));
    let img = render(w, h, &[(n, c)], 1.0, 11);
    let lines = detector.detect(&img, &camera).unwrap();
    let (dist, angle) = line_error(n, c, w, h, &lines[0]);
    eprintln!("hough: {dist:.4} px, {angle:.2e} rad");
    assert!(dist < 0.05 && angle < 5e-4, "{dist} px {angle} rad");
}

/// Bad input is an error naming it, not a panic.
#[test]
fn bad_input_is_an_error() {
    let camera = pinhole(320, 240);
    let bad = LineConfig { merge_angle: f64::NAN, ..LineConfig::default() };
    let e = LineDetector::new(bad).unwrap_err().to_string();
    assert!(e.contains("merge_angle"), "{e}");
    let bad = LineConfig { edge_search: 20.0, ..LineConfig::default() };
    assert!(LineDetector::new(bad).unwrap_err().to_string().contains("edge_search"));
    let mut detector = LineDetector::new(LineConfig::default()).unwrap();
    let e = detector.detect(&GrayImage::filled(100, 100, 0), &camera).unwrap_err().to_string();
    assert!(e.contains("100x100") && e.contains("320x240"), "{e}");
    // A flat image has no lines.
    assert!(detector.detect(&GrayImage::filled(320, 240, 90), &camera).unwrap().is_empty());
}

/// After a first call, detection allocates nothing on the Rust side.
#[test]
fn detection_does_not_allocate_after_warm_up() {
    let (w, h) = (320usize, 240usize);
    let camera = pinhole(w as u32, h as u32);
    let n = Vector2::new(0.6f64, 0.8);
    let img = render(w, h, &[(n, n.dot(&Vector2::new(160.0, 120.0)))], 1.0, 2);
    let mut detector = LineDetector::new(LineConfig::default()).unwrap();
    let first = detector.detect(&img, &camera).unwrap().len();
    let (count, found) = allocations(|| detector.detect(&img, &camera).map(|l| l.len()));
    assert_eq!(found.unwrap(), first);
    assert_eq!(count, 0, "{count} allocations");
}

/// The ViSP moving-edge sequence (365x256, one dark/bright straight edge): on each frame the
/// best line spans most of the edge (> 200 px, rms < 0.5 px), few other lines are found, and
/// the edge's (rho, theta) moves smoothly from frame to frame (< 3 deg, < 0.05 in rho).
fn visp_line_sequence_with(config: LineConfig) {
    let dir = require_testdata!("visp-images-line-ellipse/line");
    // No calibration ships with the sequence: a nominal pinhole camera.
    let camera = Camera::pinhole(Intrinsics::new(600.0, 600.0, 182.0, 127.5), 365, 256).unwrap();
    let mut detector = LineDetector::new(config).unwrap();
    let mut previous: Option<ImageLine> = None;
    for i in 1..=10 {
        let img = kinesight_vision::load_gray(dir.join(format!("image.{i:04}.png"))).unwrap();
        let lines = detector.detect(&img, &camera).unwrap();
        let best = lines[0];
        eprintln!(
            "image.{i:04}: {} lines; best: length {:.1} px, {} points, rms {:.3} px, rho {:.4} theta {:.4}",
            lines.len(),
            best.length,
            best.points,
            best.rms,
            best.rho,
            best.theta
        );
        assert!(best.length > 200.0 && best.rms < 0.5, "{best:?}");
        assert!(lines.len() <= 12, "{} lines", lines.len());
        if let Some(p) = previous {
            assert!(
                (best.theta - p.theta).abs() < 3f64.to_radians() && (best.rho - p.rho).abs() < 0.05
            );
        }
        previous = Some(best);
    }
}

#[test]
fn visp_line_sequence() {
    visp_line_sequence_with(LineConfig::default());
}

/// The same with LSD segments.
#[test]
fn visp_line_sequence_lsd() {
    visp_line_sequence_with(lsd());
}

/// OpenCV's line samples: plausible line counts (smoke; no numeric ground truth) and lines
/// that fit their edge points to well under a pixel.
#[test]
fn opencv_line_samples() {
    let dir = require_testdata!("opencv-samples-lines");
    let mut detector = LineDetector::new(LineConfig::default()).unwrap();
    for (name, range) in [
        ("building.jpg", 80..=600),
        ("sudoku.png", 20..=300),
        ("pic1.png", 8..=200),
        ("pic3.png", 8..=200),
    ] {
        let img = kinesight_vision::load_gray(dir.join(name)).unwrap();
        let camera = Camera::pinhole(
            Intrinsics::new(500.0, 500.0, img.width() as f64 / 2.0, img.height() as f64 / 2.0),
            img.width() as u32,
            img.height() as u32,
        )
        .unwrap();
        detector.detect(&img, &camera).unwrap();
        let (lines, segments) = (detector.lines(), detector.segments().len());
        let long = lines.iter().filter(|l| l.length > 100.0).count();
        let median_rms = {
            let mut r: Vec<f64> = lines.iter().map(|l| l.rms).collect();
            r.sort_by(f64::total_cmp);
            r[r.len() / 2]
        };
        eprintln!(
            "{name}: {segments} segments -> {} lines ({long} longer than 100 px), median rms {median_rms:.3} px",
            lines.len()
        );
        assert!(range.contains(&lines.len()), "{name}: {} lines", lines.len());
        assert!(median_rms < 0.5, "{name}: median rms {median_rms}");
    }
}
