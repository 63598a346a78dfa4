//! Rendered regions against kinesight-vision's thresholding, connected components and region
//! moments: the analytic moments of projected polygons and the exact ellipses of projected discs.

use std::f64::consts::PI;

use kinesight_camera::{Camera, Intrinsics};
use kinesight_sim::render::{RenderSettings, Renderer, Scene, Target, facing_pose};
use kinesight_stage::GrayImage;
use kinesight_vision::moments::{Connectivity, Polarity, connected_components, region_moments};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub(crate) fn pinhole() -> Camera {
    Camera::pinhole(Intrinsics::new(600.0, 600.0, 320.0, 240.0), 640, 480).unwrap()
}

pub(crate) fn distorted() -> Camera {
    Camera::load("opencv-samples-left").unwrap()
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
