//! Region moments: the pixel sums of a rendered polygon against its exact (Green's theorem)
//! moments, and blobs of a real image.

use crate::common;

use kinesight_vision::GrayImage;
use kinesight_vision::moments::{Polarity, find_blobs, otsu_threshold, polygon_moments};

/// Renders a polygon as a gray image: a pixel is black (0) when its centre is inside (even-odd
/// rule), else white (255).
fn render(vertices: &[(f64, f64)], w: usize, h: usize) -> GrayImage {
    let mut img = GrayImage::filled(w, h, 255);
    for v in 0..h {
        for u in 0..w {
            let (x, y) = (u as f64, v as f64);
            let mut inside = false;
            for k in 0..vertices.len() {
                let (x0, y0) = vertices[k];
                let (x1, y1) = vertices[(k + 1) % vertices.len()];
                if (y0 > y) != (y1 > y) && x < x0 + (y - y0) * (x1 - x0) / (y1 - y0) {
                    inside = !inside;
                }
            }
            if inside {
                img.as_mut_slice()[v * w + u] = 0;
            }
        }
    }
    img
}

/// The pixel-sum moments of a rendered polygon (centre sampling) agree with the exact polygon
/// moments to within the discretisation error: sampling a region at pixel centres misclassifies
/// only pixels cut by the boundary, with errors of both signs that cancel along straight edges,
/// so the area is off by O(1) pixel per edge, not O(perimeter). Stated and tested bounds, for
/// polygons of about 200-300 px (measured values 5 to 20 times smaller): area within 2e-4
/// relative, centroid within 0.02 px, second-order centred moments within 1e-3 of their scale
/// `m00 L^2 / 12` and third-order within 1e-4 of `m00 L^3` (`L = sqrt(m00)`; the pixel sums of
/// `u^2` also differ from the integral by the `m00 / 12` of the pixel squares, far below this).
#[test]
fn rendered_polygon_moments_match_green() {
    let shapes: [&[(f64, f64)]; 3] = [
        &[(100.3, 80.7), (420.9, 120.2), (380.4, 390.6), (140.2, 330.1)],
        &[(200.5, 60.25), (520.0, 240.75), (90.75, 410.5)],
        &[
            (150.0, 100.0),
            (300.7, 90.2),
            (450.1, 200.9),
            (400.4, 380.3),
            (250.0, 420.8),
            (120.6, 300.3),
        ],
    ];
    for (s, poly) in shapes.iter().enumerate() {
        let img = render(poly, 640, 480);
        let blobs = find_blobs(&img, 128, Polarity::Dark, 10);
        assert_eq!(blobs.len(), 1, "shape {s}");
        let m = blobs[0].moments;
        let exact = polygon_moments(poly);
        let area_err = (m.area() - exact.area()).abs() / exact.area();
        let (cu, cv) = m.centroid().unwrap();
        let (eu, ev) = exact.centroid().unwrap();
        let dc = (cu - eu).abs().max((cv - ev).abs());
        let (mu, emu) = (m.central(), exact.central());
        let l = exact.area().sqrt();
        let mut second = 0.0f64;
        let mut third = 0.0f64;
        for (i, j) in [(2, 0), (1, 1), (0, 2)] {
            second = second.max((mu.mu(i, j) - emu.mu(i, j)).abs() / (exact.area() * l * l / 12.0));
        }
        for (i, j) in [(3, 0), (2, 1), (1, 2), (0, 3)] {
            third = third.max((mu.mu(i, j) - emu.mu(i, j)).abs() / (exact.area() * l * l * l));
        }
        eprintln!(
            "shape {s}: area {:.1} vs {:.1} ({area_err:.2e}), centroid {dc:.4} px, second order {second:.2e}, third order {third:.2e}",
            m.area(),
            exact.area()
        );
        assert!(area_err < 2e-4, "shape {s}: area");
        assert!(dc < 0.02, "shape {s}: centroid");
        assert!(second < 1e-3, "shape {s}: second order");
        assert!(third < 1e-4, "shape {s}: third order");
        // orientation of the principal axis
        let da = (mu.orientation() - emu.orientation()).abs();
        assert!(da < 1e-2, "shape {s}: orientation {da}");
    }
}

/// Blobs on a real image: the black squares of the eye-in-hand chessboard (9x6 inner corners:
/// 10x7 squares, 35 black) are found as separate dots with Otsu's threshold, once the diagonal
/// contacts between squares are cut by a one-pixel erosion (`find_blobs` is 8-connected).
#[test]
fn chessboard_squares_are_blobs() {
    let dir = require_testdata!("visp-calibration-handeye");
    let img = kinesight_vision::load_gray(
        dir.join("apps/calibration/hand-eye/data-eye-in-hand/franka_image-1.png"),
    )
    .unwrap();
    let t = otsu_threshold(&img);
    // erode the dark squares by one pixel (a pixel stays dark if its 3x3 neighbourhood is dark)
    let (w, h) = (img.width(), img.height());
    let mut eroded = GrayImage::filled(w, h, 255);
    for v in 1..h - 1 {
        for u in 1..w - 1 {
            let dark = (0..3).all(|a| (0..3).all(|b| img.get(u + b - 1, v + a - 1).unwrap() < t));
            if dark {
                eroded.as_mut_slice()[v * w + u] = 0;
            }
        }
    }
    let blobs = find_blobs(&eroded, 128, Polarity::Dark, 200);
    let areas: Vec<f64> = blobs.iter().map(|b| b.moments.area()).collect();
    eprintln!(
        "Otsu threshold {t}: {} blobs, areas {:.0}..{:.0}",
        blobs.len(),
        areas.iter().cloned().fold(f64::INFINITY, f64::min),
        areas.iter().cloned().fold(0.0, f64::max)
    );
    assert_eq!(blobs.len(), 35);
}
