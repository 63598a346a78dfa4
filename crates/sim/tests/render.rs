//! The synthetic camera against independent oracles: exact area coverage of straight edges, the
//! exact moments of discs against fine polygons, the symmetry of chessboard corners, ViSP-style
//! line features of kinesight-servo, noise and blur statistics, hand-eye compositions, and a
//! counting allocator. (Rendered images against the detectors and the region moments of
//! kinesight-vision, and the tag tables against the official tag images, are tested where both
//! meet: kinesight-pipeline's and kinesight-vision's tests.)

use std::f64::consts::PI;

use kinesight_camera::{Camera, Intrinsics};
use kinesight_sim::render::{
    EyeInHand, EyeToHand, FamilyLayout, Frame, RenderError, RenderSettings, Renderer, Scene,
    Stripe, Target, TargetKind, facing_pose,
};
use kinesight_spatial::{Pose, Rotation};
use kinesight_stage::tag::TagLayoutError;
use kinesight_stage::{GrayImage, TagFamily};
use kinesight_testkit::allocations;
use nalgebra::{Point2, Point3, Translation3, Vector3};

pub(crate) fn pinhole() -> Camera {
    Camera::pinhole(Intrinsics::new(600.0, 600.0, 320.0, 240.0), 640, 480).unwrap()
}

pub(crate) fn distorted() -> Camera {
    Camera::load("opencv-samples-left").unwrap()
}

/// A hand-made 16-bit family (a 4x4 data grid in a black border and a white ring, two codes):
/// what the renderer needs of a family, without the C library's tables.
fn toy_family() -> &'static FamilyLayout {
    static LAYOUT: std::sync::OnceLock<FamilyLayout> = std::sync::OnceLock::new();
    LAYOUT.get_or_init(|| FamilyLayout {
        family: TagFamily::Tag16h5,
        codes: vec![0x27c8, 0x31b6],
        nbits: 16,
        bit_x: (0..16).map(|i| 1 + i % 4).collect(),
        bit_y: (0..16).map(|i| 1 + i / 4).collect(),
        width_at_border: 6,
        total_width: 8,
        reversed_border: false,
    })
}

#[test]
fn straight_edges_have_exact_area_coverage() {
    // A fronto-parallel plane (the pixel -> plane map is a scaling): the edge of a half-plane
    // polygon at angle 17 degrees through a known point. In each row the pixel coverages must
    // sum to the exact area of the row band right of the edge, up to 8-bit rounding.
    let camera = pinhole();
    let mut renderer = Renderer::new(camera, RenderSettings::default()).unwrap();
    let mut image = renderer.new_image();
    let z = 1.0;
    let f = camera.intrinsics.fx;
    let (a, slope) = (0.0123, 17f64.to_radians().tan());
    // Edge x = a + slope y (target metres), dark to its right. Camera axes = target x right,
    // y up: camera_from_target = Rx(pi) at depth z.
    let big = 10.0;
    let poly = [[a - slope * big, -big], [big, -big], [big, big], [a + slope * big, big]];
    let pose = facing_pose(Vector3::new(0.0, 0.0, z), 0.0, 0.0, 0.0);
    let mut scene = Scene::new(255);
    scene.add(Target::polygon(&poly, 0, None).unwrap(), pose);
    renderer.render(&scene, &mut image).unwrap();
    let k = camera.intrinsics;
    let mut worst: f64 = 0.0;
    for v in 0..480usize {
        // Row v spans image y in [v - 1/2, v + 1/2]; target Y = -(v - cy) z / f.
        let covered: f64 = image.row(v).iter().map(|&p| (255.0 - p as f64) / 255.0).sum();
        // Edge at image u_e(v) = cx + f (a + slope Y) / z, Y = -(v - cy) / f * z: linear in v,
        // so the band's mean edge position is u_e(v); covered = (width - 1/2) - u_e(v).
        let y = -(v as f64 - k.cy) * z / f;
        let ue = k.cx + f * (a + slope * y) / z;
        let want = 639.5 - ue;
        worst = worst.max((covered - want).abs());
    }
    eprintln!("edge coverage: worst row error {worst:.4} px");
    // A row crosses the edge in 1-2 pixels: rounding error at most 2 * 0.5 / 255.
    assert!(worst <= 1.0 / 255.0 + 1e-9, "worst row error {worst}");
}

#[test]
fn exact_ellipse_moments_agree_with_a_fine_polygon() {
    // The pinhole truth of a dot (conic) against the same disc as a 4096-gon polygon target's
    // truth (polygon_moments of the projected vertices, exact for the polygon).
    let camera = pinhole();
    let renderer = Renderer::new(camera, RenderSettings::default()).unwrap();
    let pose = facing_pose(Vector3::new(0.03, -0.02, 0.4), 0.3, 0.7, 1.1);
    let (c, r) = ([0.01, -0.005], 0.02);
    let n = 4096;
    let gon: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let a = 2.0 * PI * i as f64 / n as f64;
            [c[0] + r * a.cos(), c[1] + r * a.sin()]
        })
        .collect();
    let mut scene = Scene::new(255);
    scene.add(Target::dots(&[c], r, 0, None).unwrap(), pose);
    scene.add(Target::polygon(&gon, 0, None).unwrap(), pose);
    let mut truth = kinesight_sim::render::FrameTruth::default();
    kinesight_sim::render::ground_truth(renderer.camera(), &scene, &mut truth).unwrap();
    let (e, p) = (truth.targets[0].regions[0].unwrap(), truth.targets[1].regions[0].unwrap());
    // A 4096-gon inscribed in a circle misses 2 pi^2 / (3 n^2) = 4e-7 of its area.
    for i in 0..4 {
        for j in 0..4 - i {
            let rel = (e.m[i][j] - p.m[i][j]).abs() / e.m[i][j].abs();
            assert!(rel < 2e-6, "m{i}{j}: {} vs {} ({rel:.1e})", e.m[i][j], p.m[i][j]);
        }
    }
    let (ec, pc) = (e.central(), p.central());
    for (i, j) in [(2, 0), (1, 1), (0, 2)] {
        assert!((ec.mu[i][j] - pc.mu[i][j]).abs() < 1e-5 * ec.mu[2][0], "mu{i}{j}");
    }
    // Central third-order moments of an ellipse vanish; the polygon's nearly do.
    for (i, j) in [(3, 0), (2, 1), (1, 2), (0, 3)] {
        assert!(pc.mu[i][j].abs() < 1e-4 * ec.mu[2][0].powf(1.5), "mu{i}{j} = {}", pc.mu[i][j]);
    }
}

#[test]
fn line_truth_matches_the_servo_line_feature_and_the_image() {
    use kinesight_servo::feature::LineFeature;
    use kinesight_servo::feature::model::Line3d;
    let camera = pinhole();
    let mut renderer = Renderer::new(camera, RenderSettings::default()).unwrap();
    let mut frame = renderer.new_frame();
    // A thin near-vertical stripe (about 4 px wide).
    let stripe = Stripe { from: [-0.01, -0.12], to: [0.02, 0.12], width: 0.004, value: 0 };
    let target = Target::lines(&[stripe], None).unwrap();
    let pose = facing_pose(Vector3::new(0.01, 0.0, 0.6), 0.1, 0.4, 0.3);
    let mut scene = Scene::new(255);
    scene.add(target, pose);
    renderer.render_frame(&scene, &mut frame).unwrap();
    let line = frame.truth.targets[0].lines[0];
    // The servo crate's image of the 3-D line [6.31] (its own derivation).
    let l3 = Line3d::new(
        Vector3::new(stripe.from[0], stripe.from[1], 0.0),
        Vector3::new(stripe.to[0] - stripe.from[0], stripe.to[1] - stripe.from[1], 0.0),
    )
    .unwrap();
    let f = LineFeature::from_model(&pose, &l3).unwrap();
    let same = ((f.rho - line.rho).abs() < 1e-12 && (f.theta - line.theta).abs() < 1e-12)
        || ((f.rho + line.rho).abs() < 1e-12 && ((f.theta - line.theta).abs() - PI).abs() < 1e-12);
    assert!(same, "servo ({}, {}) vs truth ({}, {})", f.rho, f.theta, line.rho, line.theta);
    // The pixel line passes through both projected ends.
    let (c, s) = (line.theta_pixels.cos(), line.theta_pixels.sin());
    for e in line.endpoints {
        assert!((e.x * c + e.y * s - line.rho_pixels).abs() < 1e-9);
    }
    // The image: in each row band, with a split column s inside the stripe, the coverages
    // left of s sum to s - L and right of s to R - s exactly (L, R: the band's mean edge
    // positions), so the stripe's centre in that row is (L + R) / 2 = s + (right - left) / 2,
    // up to 8-bit rounding (+-0.5/255 per pixel) and the perspective shift of a 4 px wide
    // stripe's mid-points (about (w / f) tan(tilt) w / 2 = 0.006 px here).
    let (v0, v1) = (
        line.endpoints[0].y.min(line.endpoints[1].y),
        line.endpoints[0].y.max(line.endpoints[1].y),
    );
    let mut worst: f64 = 0.0;
    for v in (v0.ceil() as usize + 3)..(v1.floor() as usize - 3) {
        // The true centre column in this row, from the true line.
        let uc = (line.rho_pixels - v as f64 * s) / c;
        let split = uc.round() as usize;
        let cov = |u: usize| (255.0 - frame.image.row(v)[u] as f64) / 255.0;
        let left: f64 = (split - 8..=split).map(cov).sum();
        let right: f64 = (split + 1..=split + 8).map(cov).sum();
        let u = split as f64 + 0.5 + 0.5 * (right - left);
        let e = u * c + v as f64 * s - line.rho_pixels;
        worst = worst.max(e.abs());
    }
    eprintln!(
        "stripe centre line: worst distance of the row centres to the true line {worst:.4} px"
    );
    assert!(worst < 0.01, "{worst}");
}

#[test]
fn chessboard_corners_are_the_image_symmetry_centres() {
    // Around a true inner corner the image is point-symmetric (to first order), so
    // E(c) = sum_d (I(c + d) - I(c - d))^2 over a ring of offsets is smallest at c: search a
    // +-0.6 px grid of 0.02 px steps around each true corner and find the minimum there.
    let camera = pinhole();
    let mut renderer = Renderer::new(camera, RenderSettings::default()).unwrap();
    let mut frame = renderer.new_frame();
    let target = Target::chessboard(9, 7, 0.02, 0.02).unwrap();
    assert_eq!(target.object_points().len(), 8 * 6);
    assert!(matches!(target.kind(), TargetKind::Chessboard { columns: 9, rows: 7, .. }));
    let pose = facing_pose(Vector3::new(0.01, -0.005, 0.45), 0.2, 0.5, 0.7);
    let mut scene = Scene::new(128);
    scene.add(target, pose);
    renderer.render_frame(&scene, &mut frame).unwrap();
    let truth = &frame.truth.targets[0];
    assert!(truth.points_in_image);
    let img = &frame.image;
    let bilinear = |x: f64, y: f64| {
        let (u, v) = (x.floor(), y.floor());
        let (fx, fy) = (x - u, y - v);
        let p = |a: f64, b: f64| img.get(a as usize, b as usize).unwrap() as f64;
        (1.0 - fy) * ((1.0 - fx) * p(u, v) + fx * p(u + 1.0, v))
            + fy * ((1.0 - fx) * p(u, v + 1.0) + fx * p(u + 1.0, v + 1.0))
    };
    let energy = |c: Point2<f64>| {
        let mut e = 0.0;
        for k in 0..32 {
            let a = PI * k as f64 / 32.0;
            for r in [2.0, 3.0, 4.0] {
                let (dx, dy) = (r * a.cos(), r * a.sin());
                e += (bilinear(c.x + dx, c.y + dy) - bilinear(c.x - dx, c.y - dy)).powi(2);
            }
        }
        e
    };
    let mut worst: f64 = 0.0;
    for &t in &truth.points {
        let mut best = (f64::INFINITY, t);
        for i in -30..=30 {
            for j in -30..=30 {
                let c = Point2::new(t.x + 0.02 * i as f64, t.y + 0.02 * j as f64);
                let e = energy(c);
                if e < best.0 {
                    best = (e, c);
                }
            }
        }
        worst = worst.max((best.1 - t).norm());
    }
    eprintln!("chessboard: worst symmetry-centre distance to the true corner {worst:.3} px");
    assert!(worst <= 0.06, "{worst}");
}

#[test]
fn exposure_noise_and_blur_follow_their_models() {
    let camera = pinhole();
    let flat = Scene::new(100);
    // Exposure scales reflectance and saturates.
    for (gain, want) in [(1.0, 100u8), (1.5, 150), (3.0, 255)] {
        let s = RenderSettings { exposure: gain, ..Default::default() };
        let mut r = Renderer::new(camera, s).unwrap();
        let mut im = r.new_image();
        r.render(&flat, &mut im).unwrap();
        assert!(im.as_slice().iter().all(|&p| p == want), "gain {gain}");
    }
    // Noise: mean and standard deviation of a flat frame; the same seed gives the same frame.
    let s = RenderSettings { noise_sigma: 4.0, seed: 9, ..Default::default() };
    let mut r = Renderer::new(camera, s).unwrap();
    let mut im = r.new_image();
    r.render(&flat, &mut im).unwrap();
    let n = im.as_slice().len() as f64;
    let mean = im.as_slice().iter().map(|&p| p as f64).sum::<f64>() / n;
    let var = im.as_slice().iter().map(|&p| (p as f64 - mean).powi(2)).sum::<f64>() / n;
    // Rounding to integers adds 1/12 to the variance (Sheppard).
    let sd = (var - 1.0 / 12.0).sqrt();
    eprintln!("noise: mean {mean:.3}, sd {sd:.3} (sigma 4)");
    assert!((mean - 100.0).abs() < 0.05 && (sd - 4.0).abs() < 0.04);
    let mut again = Renderer::new(camera, s).unwrap();
    let mut im2 = again.new_image();
    again.render(&flat, &mut im2).unwrap();
    assert_eq!(im, im2);
    r.render(&flat, &mut im2).unwrap();
    assert_ne!(im, im2, "the generator moves on between frames");

    // Blur: a vertical edge at u = 320.3; the edge profile's derivative is the Gaussian
    // convolved with the pixel box, mean at the edge, variance sigma^2 + 1/12.
    let edge = [
        [0.0003 * 0.0 + (320.3 - 320.0) / 600.0, -5.0],
        [5.0, -5.0],
        [5.0, 5.0],
        [(320.3 - 320.0) / 600.0, 5.0],
    ];
    let mut scene = Scene::new(250);
    scene.add(
        Target::polygon(&edge, 50, None).unwrap(),
        facing_pose(Vector3::new(0.0, 0.0, 1.0), 0.0, 0.0, 0.0),
    );
    for sigma in [0.0, 1.5, 3.0] {
        let s = RenderSettings { blur_sigma: sigma, ..Default::default() };
        let mut r = Renderer::new(camera, s).unwrap();
        let mut im = r.new_image();
        r.render(&scene, &mut im).unwrap();
        let row = im.row(240);
        let (mut w, mut m1, mut m2) = (0.0, 0.0, 0.0);
        for u in 280..360 {
            let d = row[u] as f64 - row[u + 1] as f64;
            let x = u as f64 + 0.5;
            w += d;
            m1 += d * x;
            m2 += d * x * x;
        }
        let mean = m1 / w;
        let var = m2 / w - mean * mean;
        eprintln!(
            "blur sigma {sigma}: edge at {mean:.4}, profile variance {var:.4} (want {:.4})",
            sigma * sigma + 1.0 / 12.0
        );
        assert!((mean - 320.3).abs() < 0.01, "edge {mean}");
        if sigma > 0.0 {
            assert!((var / (sigma * sigma + 1.0 / 12.0) - 1.0).abs() < 0.03, "variance {var}");
        }
    }
}

#[test]
fn rendering_and_ground_truth_allocate_nothing() {
    let settings = RenderSettings { noise_sigma: 2.0, blur_sigma: 1.0, ..Default::default() };
    let mut renderer = Renderer::new(distorted(), settings).unwrap();
    let mut frame: Frame = renderer.new_frame();
    let mut scene = Scene::new(90);
    scene.add(
        Target::tag(toy_family(), 1, 0.06).unwrap(),
        facing_pose(Vector3::new(-0.05, 0.0, 0.5), 0.3, 0.4, 0.0),
    );
    scene.add(
        Target::dot_grid(2, 2, 0.03, 0.01).unwrap(),
        facing_pose(Vector3::new(0.08, 0.05, 0.5), 0.0, 0.2, 1.0),
    );
    scene.add(
        Target::polygon(
            &[[0.0, 0.0], [0.03, 0.0], [0.0, 0.03]],
            30,
            Some(([-0.01, 0.04, -0.01, 0.04], 200)),
        )
        .unwrap(),
        facing_pose(Vector3::new(0.05, -0.07, 0.5), 0.0, 0.0, 0.0),
    );
    scene.add(
        Target::lines(
            &[Stripe { from: [0.0, -0.05], to: [0.0, 0.05], width: 0.003, value: 0 }],
            None,
        )
        .unwrap(),
        facing_pose(Vector3::new(-0.1, 0.06, 0.5), 0.5, 0.0, 0.0),
    );
    renderer.render_frame(&scene, &mut frame).unwrap();
    for k in 0..3 {
        scene.objects[0].camera_from_target =
            facing_pose(Vector3::new(-0.05 + 0.01 * k as f64, 0.0, 0.5), 0.3, 0.4, 0.0);
        let (n, r) = allocations(|| renderer.render_frame(&scene, &mut frame));
        r.unwrap();
        assert_eq!(n, 0, "frame {k}: {n} allocations");
    }
}

#[test]
fn bad_input_is_an_error_naming_it() {
    let camera = pinhole();
    let bad_setting = |s: RenderSettings, name: &str| match Renderer::new(camera, s) {
        Err(RenderError::InvalidSetting { name: n, .. }) => assert_eq!(n, name),
        other => panic!("{name}: {other:?}"),
    };
    bad_setting(RenderSettings { exposure: 0.0, ..Default::default() }, "exposure");
    bad_setting(RenderSettings { noise_sigma: f64::NAN, ..Default::default() }, "noise_sigma");
    bad_setting(RenderSettings { blur_sigma: -1.0, ..Default::default() }, "blur_sigma");
    let mut bad_camera = camera;
    bad_camera.intrinsics.fx = -1.0;
    assert!(matches!(
        Renderer::new(bad_camera, RenderSettings::default()),
        Err(RenderError::Camera(_))
    ));

    let field = |r: Result<Target, RenderError>| match r {
        Err(RenderError::InvalidTarget { field, .. }) => field,
        other => panic!("{other:?}"),
    };
    assert_eq!(field(Target::tag(toy_family(), 0, -0.1)), "tag size");
    assert_eq!(field(Target::chessboard(1, 5, 0.02, 0.0)), "chessboard size");
    assert_eq!(field(Target::dot_grid(3, 3, 0.02, 0.011)), "dot radius");
    assert_eq!(field(Target::polygon(&[[0.0, 0.0], [1.0, 0.0]], 0, None)), "polygon vertices");
    assert_eq!(
        field(Target::polygon(&[[0.0, 0.0], [1.0, f64::NAN], [0.0, 1.0]], 0, None)),
        "polygon vertices"
    );
    assert!(matches!(
        Target::tag(toy_family(), 2, 0.1),
        Err(RenderError::TagLayout(TagLayoutError::InvalidTagId { id: 2, codes: 2, .. }))
    ));
    let mut broken = toy_family().clone();
    broken.bit_x[3] = 9;
    assert!(matches!(
        Target::tag(&broken, 0, 0.1),
        Err(RenderError::TagLayout(TagLayoutError::Table { .. }))
    ));

    let mut r = Renderer::new(camera, RenderSettings::default()).unwrap();
    let mut small = GrayImage::filled(10, 10, 0);
    assert!(matches!(
        r.render(&Scene::new(0), &mut small),
        Err(RenderError::ImageSize { expected: (640, 480), found: (10, 10) })
    ));
    let mut scene = Scene::new(0);
    scene.add(Target::tag(toy_family(), 0, 0.1).unwrap(), Pose::identity());
    let mut nan = Pose::identity();
    nan.translation.vector.x = f64::NAN;
    scene.add(Target::tag(toy_family(), 1, 0.1).unwrap(), nan);
    let mut im = r.new_image();
    assert!(matches!(r.render(&scene, &mut im), Err(RenderError::NonFinitePose { index: 1 })));
}

#[test]
fn targets_seen_from_behind_are_not_drawn() {
    let camera = pinhole();
    let mut r = Renderer::new(camera, RenderSettings::default()).unwrap();
    let mut frame = r.new_frame();
    let mut scene = Scene::new(77);
    // Identity pose: the target's z axis along the optical axis, its face looking away.
    scene.add(
        Target::tag(toy_family(), 1, 0.1).unwrap(),
        Pose::from_parts(Translation3::new(0.0, 0.0, 0.5), Rotation::identity()),
    );
    r.render_frame(&scene, &mut frame).unwrap();
    assert!(frame.image.as_slice().iter().all(|&p| p == 77));
    assert!(!frame.truth.targets[0].facing);
    // Turned to face the camera, it is drawn.
    scene.objects[0].camera_from_target = facing_pose(Vector3::new(0.0, 0.0, 0.5), 0.0, 0.0, 0.0);
    r.render_frame(&scene, &mut frame).unwrap();
    assert!(frame.truth.targets[0].facing);
    assert!(frame.image.as_slice().contains(&0));
}

#[test]
fn hand_eye_compositions_place_the_target_consistently() {
    let world_from_flange = Pose::from_parts(
        Translation3::new(0.4, -0.1, 0.6),
        Rotation::from_euler_angles(0.3, -2.8, 0.5),
    );
    let flange_from_camera = Pose::from_parts(
        Translation3::new(0.0, 0.05, 0.1),
        Rotation::from_euler_angles(0.0, 0.0, 1.2),
    );
    let world_from_target = Pose::from_parts(
        Translation3::new(0.5, 0.0, 0.0),
        Rotation::from_euler_angles(0.1, 0.2, -0.4),
    );
    let eih = EyeInHand { flange_from_camera };
    let c_t = eih.camera_from_target(&world_from_flange, &world_from_target);
    // A target point reaches the same world point along both paths.
    let p = Point3::new(0.02, -0.03, 0.0);
    let via_camera = world_from_flange * (flange_from_camera * (c_t * p));
    assert!((via_camera - world_from_target * p).norm() < 1e-12);
    assert!(
        (eih.world_from_camera(&world_from_flange) * Point3::origin()
            - world_from_flange * Point3::from(flange_from_camera.translation.vector))
        .norm()
            < 1e-12
    );
    // Eye-to-hand: a fixed camera, the target on the flange.
    let world_from_camera = Pose::from_parts(
        Translation3::new(0.5, 0.0, 1.2),
        Rotation::from_euler_angles(PI, 0.0, 0.0),
    );
    let flange_from_target =
        Pose::from_parts(Translation3::new(0.0, 0.0, 0.02), Rotation::identity());
    let eth = EyeToHand { world_from_camera, flange_from_target };
    let c_t = eth.camera_from_target(&world_from_flange);
    let via = world_from_camera * (c_t * p);
    assert!((via - world_from_flange * (flange_from_target * p)).norm() < 1e-12);
    assert!((eth.world_from_target(&world_from_flange) * p - via).norm() < 1e-12);
}
