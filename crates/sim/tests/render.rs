//! The synthetic camera against independent oracles (the detector on rendered tags is in
//! render_tags): the official tag images, analytic
//! moments of projected polygons and discs, exact area coverage of straight edges, the
//! symmetry of chessboard corners, ViSP-style line features of kinesight-servo, noise and blur
//! statistics, and a counting allocator.

use std::f64::consts::PI;
use std::path::Path;

use kinesight_camera::{Camera, Intrinsics};
use kinesight_sim::render::{
    EyeInHand, EyeToHand, FamilyLayout, Frame, RenderError, RenderSettings, Renderer, Scene,
    Stripe, Target, TargetKind,
};
use kinesight_spatial::{Pose, Rotation};
use kinesight_testkit::allocations;
use kinesight_vision::moments::{Connectivity, Polarity, connected_components, region_moments};
use kinesight_vision::{GrayImage, TagFamily};
use nalgebra::{Point2, Point3, Translation3, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub(crate) fn pinhole() -> Camera {
    Camera::pinhole(Intrinsics::new(600.0, 600.0, 320.0, 240.0), 640, 480).unwrap()
}

pub(crate) fn distorted() -> Camera {
    Camera::load("opencv-samples-left").unwrap()
}

pub(crate) fn testdata(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/testdata").join(rel)
}

/// A pose looking at the target's face: the target's z axis towards the camera, its y axis up
/// in the image, rolled by `roll`, tilted by `tilt` about a random in-plane axis, at `t`.
pub(crate) fn facing_pose(t: Vector3<f64>, roll: f64, tilt: f64, tilt_axis: f64) -> Pose {
    let face = Rotation::from_axis_angle(&Vector3::x_axis(), PI);
    let roll = Rotation::from_axis_angle(&Vector3::z_axis(), roll);
    let axis = Unit::new_normalize(Vector3::new(tilt_axis.cos(), tilt_axis.sin(), 0.0));
    let tilt = Rotation::from_axis_angle(&axis, tilt);
    Pose::from_parts(Translation3::from(t), tilt * face * roll)
}

/// Darkness-weighted ("gray-level") moments of an image of dark shapes on white: the coverage
/// `c = (255 - I) / 255` of each pixel times `u^i v^j`.
fn coverage_moments(image: &GrayImage, white: f64) -> [[f64; 4]; 4] {
    let mut m = [[0.0; 4]; 4];
    for v in 0..image.height() {
        for (u, &px) in image.row(v).iter().enumerate() {
            let c = (white - px as f64) / white;
            if c == 0.0 {
                continue;
            }
            let (uf, vf) = (u as f64, v as f64);
            for (i, row) in m.iter_mut().enumerate() {
                for (j, mij) in row.iter_mut().enumerate().take(4 - i) {
                    *mij += c * uf.powi(i as i32) * vf.powi(j as i32);
                }
            }
        }
    }
    m
}

#[test]
fn official_tag_images_match_the_family_tables() {
    // Every id of tag36h11 and tag16h5 against the PNGs of apriltag-imgs (one pixel per cell).
    for (family, dir, prefix, n) in [
        (TagFamily::Tag36h11, "tag36h11", "tag36_11_", 587),
        (TagFamily::Tag16h5, "tag16h5", "tag16_05_", 30),
    ] {
        let layout = FamilyLayout::get(family).unwrap();
        assert_eq!(layout.ncodes(), n);
        for id in 0..n as u32 {
            let path = testdata(&format!("apriltag-imgs/{dir}/{prefix}{id:05}.png"));
            let png = kinesight_vision::load_gray(&path).unwrap();
            let cells = layout.cells(id).unwrap();
            assert_eq!(png.width(), layout.total_width);
            let bits: Vec<u8> =
                png.as_slice().iter().map(|&p| if p > 127 { 255 } else { 0 }).collect();
            assert_eq!(bits, cells, "{family} id {id}");
        }
    }
}

#[test]
fn polygon_moments_match_the_projected_polygon() {
    // A concave hexagon, dark on white, tilted 35 degrees, 150-250 px across.
    let hexagon =
        [[-0.06, -0.05], [0.07, -0.06], [0.05, 0.0], [0.08, 0.06], [-0.02, 0.04], [-0.07, 0.05]];
    let camera = pinhole();
    let mut renderer = Renderer::new(camera, RenderSettings::default()).unwrap();
    let mut frame = renderer.new_frame();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..5 {
        let pose = facing_pose(
            Vector3::new(rng.random_range(-0.05..0.05), rng.random_range(-0.04..0.04), 0.55),
            rng.random_range(-PI..PI),
            35f64.to_radians(),
            rng.random_range(-PI..PI),
        );
        let mut scene = Scene::new(255);
        scene.add(Target::polygon(&hexagon, 0, None).unwrap(), pose);
        renderer.render_frame(&scene, &mut frame).unwrap();
        let truth = frame.truth.targets[0].regions[0].unwrap();
        let tc = truth.central();
        let area = truth.area();
        let (tu, tv) = truth.centroid().unwrap();

        // Exact coverage: sum c = area up to the 8-bit rounding (+-0.5/255 per edge pixel); the
        // centroid within 0.005 px (each edge pixel weights its coverage at its centre, errors
        // of either sign cancel along the edges); second central moments once the pixel box's
        // own variance 1/12 per unit area is added back (Sheppard's correction), within 0.1 %.
        let m = coverage_moments(&frame.image, 255.0);
        let (gu, gv) = (m[1][0] / m[0][0], m[0][1] / m[0][0]);
        let mu20 = m[2][0] - gu * m[1][0] + m[0][0] / 12.0;
        let mu02 = m[0][2] - gv * m[0][1] + m[0][0] / 12.0;
        let mu11 = m[1][1] - gu * m[0][1];
        eprintln!(
            "polygon area {area:.1}: gray area err {:.3}, centroid err ({:.4}, {:.4}), mu20 rel {:.2e}, mu11 {:.2e}, mu02 {:.2e}",
            m[0][0] - area,
            gu - tu,
            gv - tv,
            mu20 / tc.mu[2][0] - 1.0,
            (mu11 - tc.mu[1][1]) / tc.mu[2][0],
            mu02 / tc.mu[0][2] - 1.0
        );
        assert!((m[0][0] - area).abs() < 0.5, "area {} vs {area}", m[0][0]);
        assert!((gu - tu).abs() < 0.005 && (gv - tv).abs() < 0.005);
        assert!((mu20 / tc.mu[2][0] - 1.0).abs() < 1e-3);
        assert!((mu02 / tc.mu[0][2] - 1.0).abs() < 1e-3);
        assert!(((mu11 - tc.mu[1][1]) / tc.mu[2][0]).abs() < 1e-3);

        // The binary moments of kinesight-vision on the image thresholded at mid-gray: a pixel
        // is in when more than half of it is, i.e. the region is the polygon sampled at pixel
        // centres. Its area then differs by the lattice-point discrepancy, a fraction of the
        // perimeter P in pixels (here |err| < 0.1 P), its centroid by less than P / area px.
        let binary = kinesight_vision::moments::threshold(&frame.image, 128, Polarity::Dark);
        let labels = connected_components(&binary, Connectivity::Eight);
        let regions = region_moments(&labels);
        assert_eq!(regions.len(), 1);
        let b = regions[0];
        let pts = &frame.truth.targets[0].points;
        let perimeter: f64 =
            (0..pts.len()).map(|i| (pts[(i + 1) % pts.len()] - pts[i]).norm()).sum();
        let (bu, bv) = b.centroid().unwrap();
        eprintln!(
            "  binary: area err {:.1} (perimeter {perimeter:.0} px), centroid err ({:.3}, {:.3}), orientation err {:.2e} rad",
            b.area() - area,
            bu - tu,
            bv - tv,
            b.central().orientation() - tc.orientation()
        );
        // Centroid: each misclassified edge pixel moves m10 by at most 0.5 |u - u_g| <= 0.5 R
        // (R the polygon's radius about its centroid); with about P such pixels of random sign
        // the error scale is 0.5 sqrt(P) R / area; the tolerance is twice that (0.1 px here).
        let radius = pts.iter().map(|p| (p.x - tu).hypot(p.y - tv)).fold(0.0, f64::max);
        let tol = perimeter.sqrt() * radius / area;
        assert!((b.area() - area).abs() < 0.1 * perimeter);
        assert!((bu - tu).abs() < tol && (bv - tv).abs() < tol, "tolerance {tol}");
        // Orientation: d theta = d(mu) / (lambda1 - lambda2) with each pixel changing a second
        // moment by at most 0.5 R^2: the same random-walk argument gives sqrt(P) R^2 / (l1 - l2).
        let spread = ((tc.mu[2][0] - tc.mu[0][2]).powi(2) + 4.0 * tc.mu[1][1].powi(2)).sqrt();
        let tol_theta = perimeter.sqrt() * radius * radius / spread;
        let d_theta = b.central().orientation() - tc.orientation();
        eprintln!("  tolerances: centroid {tol:.3} px, orientation {tol_theta:.2e} rad");
        assert!(d_theta.abs() < tol_theta, "orientation {d_theta} (tolerance {tol_theta})");
        // The gray-level orientation is exact to the rounding.
        let gray_theta = 0.5 * (2.0 * mu11).atan2(mu20 - mu02);
        assert!((gray_theta - tc.orientation()).abs() < 1e-4, "gray orientation");
    }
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
fn dots_image_to_their_exact_ellipses_and_centroids() {
    let target = Target::dot_grid(3, 2, 0.05, 0.012).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for (name, camera) in [("pinhole", pinhole()), ("distorted", distorted())] {
        let mut renderer = Renderer::new(camera, RenderSettings::default()).unwrap();
        let mut frame = renderer.new_frame();
        let mut worst_c: f64 = 0.0;
        let mut worst_a: f64 = 0.0;
        for _ in 0..4 {
            let pose = facing_pose(
                Vector3::new(rng.random_range(-0.08..0.08), rng.random_range(-0.05..0.05), 0.45),
                rng.random_range(-PI..PI),
                rng.random_range(0.0..0.8),
                rng.random_range(-PI..PI),
            );
            let mut scene = Scene::new(255);
            scene.add(target.clone(), pose);
            renderer.render_frame(&scene, &mut frame).unwrap();
            let truth = &frame.truth.targets[0];
            assert!(truth.points_in_image);
            let labels = connected_components(
                &kinesight_vision::moments::threshold(&frame.image, 250, Polarity::Dark),
                Connectivity::Eight,
            );
            assert_eq!(labels.count, 6);
            for (i, region) in truth.regions.iter().enumerate() {
                let t = region.unwrap();
                let (tu, tv) = t.centroid().unwrap();
                // The gray-level moments over the dot's own pixels (its label, dilated by the
                // anti-aliased rim: every pixel darker than white belongs to some dot).
                let (mut s, mut su, mut sv) = (0.0, 0.0, 0.0);
                for v in 0..frame.image.height() {
                    for u in 0..frame.image.width() {
                        let l = labels.labels[v * labels.width + u];
                        if l == 0 {
                            continue;
                        }
                        let p = truth.points[i];
                        let reach = 1.3 * (t.area() / PI).sqrt() + 3.0;
                        if ((u as f64 - p.x).powi(2) + (v as f64 - p.y).powi(2)).sqrt() > reach {
                            continue;
                        }
                        let c = (255.0 - frame.image.get(u, v).unwrap() as f64) / 255.0;
                        s += c;
                        su += c * u as f64;
                        sv += c * v as f64;
                    }
                }
                worst_c = worst_c.max((su / s - tu).abs()).max((sv / s - tv).abs());
                worst_a = worst_a.max((s / t.area() - 1.0).abs());
                if name == "pinhole" {
                    // The exact ellipse against the projected centre: the centroid of a disc's
                    // image is not the image of its centre under perspective (the classic bias).
                    let p = truth.points[i];
                    assert!((p.x - tu).abs() < 0.5 && (p.y - tv).abs() < 0.5);
                }
            }
        }
        eprintln!(
            "dots {name}: worst centroid error {worst_c:.4} px, worst area rel {worst_a:.2e}"
        );
        assert!(worst_c < 0.005, "{name}: centroid {worst_c}");
        assert!(worst_a < 2e-3, "{name}: area {worst_a}");
    }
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
        Target::tag(TagFamily::Tag36h11, 5, 0.06).unwrap(),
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
    assert_eq!(field(Target::tag(TagFamily::Tag36h11, 0, -0.1)), "tag size");
    assert_eq!(field(Target::chessboard(1, 5, 0.02, 0.0)), "chessboard size");
    assert_eq!(field(Target::dot_grid(3, 3, 0.02, 0.011)), "dot radius");
    assert_eq!(field(Target::polygon(&[[0.0, 0.0], [1.0, 0.0]], 0, None)), "polygon vertices");
    assert_eq!(
        field(Target::polygon(&[[0.0, 0.0], [1.0, f64::NAN], [0.0, 1.0]], 0, None)),
        "polygon vertices"
    );
    assert!(matches!(
        Target::tag(TagFamily::Tag36h11, 587, 0.1),
        Err(RenderError::InvalidTagId { id: 587, codes: 587, .. })
    ));
    assert!(matches!(
        Target::tag(TagFamily::Tag36h10, 0, 0.1),
        Err(RenderError::UnsupportedFamily(TagFamily::Tag36h10))
    ));

    let mut r = Renderer::new(camera, RenderSettings::default()).unwrap();
    let mut small = GrayImage::filled(10, 10, 0);
    assert!(matches!(
        r.render(&Scene::new(0), &mut small),
        Err(RenderError::ImageSize { expected: (640, 480), found: (10, 10) })
    ));
    let mut scene = Scene::new(0);
    scene.add(Target::tag(TagFamily::Tag16h5, 0, 0.1).unwrap(), Pose::identity());
    let mut nan = Pose::identity();
    nan.translation.vector.x = f64::NAN;
    scene.add(Target::tag(TagFamily::Tag16h5, 1, 0.1).unwrap(), nan);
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
        Target::tag(TagFamily::Tag36h11, 3, 0.1).unwrap(),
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
