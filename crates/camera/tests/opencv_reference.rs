//! Agreement with OpenCV itself: `tests/data/opencv_reference.txt` holds projections, their
//! Jacobians and undistorted points computed by OpenCV 4.14 (`cv2.projectPoints`,
//! `cv2.fisheye.projectPoints`, `cv2.undistortPointsIter`, `cv2.fisheye.undistortPoints`) for
//! four cameras; `tests/data/opencv_reference.py` regenerates it.

use kinesight_camera::{Camera, Distortion, Fisheye, Intrinsics, RadialTangential};
use nalgebra::{Matrix2x3, Point3};

const REFERENCE: &str = include_str!("data/opencv_reference.txt");

/// A 3-D point, OpenCV's pixel and OpenCV's Jacobian d(u,v)/d(X,Y,Z).
type Projection = (Point3<f64>, (f64, f64), Matrix2x3<f64>);

struct Case {
    camera: Camera,
    name: String,
    projections: Vec<Projection>,
    unprojections: Vec<((f64, f64), (f64, f64))>,
}

fn numbers(fields: &[&str]) -> Vec<f64> {
    fields.iter().map(|f| f.parse().expect("number")).collect()
}

fn cases() -> Vec<Case> {
    let mut cases: Vec<Case> = Vec::new();
    for line in REFERENCE.lines() {
        let fields: Vec<&str> = line.split_whitespace().collect();
        match fields.first().copied() {
            Some("camera") => {
                let name = fields[1].to_owned();
                let w: u32 = fields[2].parse().unwrap();
                let h: u32 = fields[3].parse().unwrap();
                let k = numbers(&fields[4..8]);
                let c = numbers(&fields[9..]);
                let distortion = match fields[8] {
                    "equidistant" => Distortion::Fisheye(Fisheye::new(c[0], c[1], c[2], c[3])),
                    _ => Distortion::RadialTangential(
                        RadialTangential::from_coefficients(&c).unwrap(),
                    ),
                };
                let camera =
                    Camera::new(Intrinsics::new(k[0], k[1], k[2], k[3]), distortion, w, h).unwrap();
                cases.push(Case { camera, name, projections: vec![], unprojections: vec![] });
            }
            Some("project") => {
                let n = numbers(&fields[1..]);
                let case = cases.last_mut().unwrap();
                case.projections.push((
                    Point3::new(n[0], n[1], n[2]),
                    (n[3], n[4]),
                    Matrix2x3::from_row_slice(&n[5..11]),
                ));
            }
            Some("unproject") => {
                let n = numbers(&fields[1..]);
                cases.last_mut().unwrap().unprojections.push(((n[0], n[1]), (n[2], n[3])));
            }
            _ => {}
        }
    }
    cases
}

#[test]
fn the_reference_covers_every_model() {
    let cases = cases();
    assert_eq!(cases.len(), 4);
    for case in &cases {
        assert_eq!(case.projections.len(), 8, "{}", case.name);
        assert_eq!(case.unprojections.len(), 8, "{}", case.name);
    }
}

#[test]
fn projections_and_jacobians_agree_with_opencv() {
    for case in cases() {
        for (p, (u, v), j_cv) in &case.projections {
            let ((pu, pv), j) = case.camera.project_with_jacobian(p).unwrap();
            assert!(
                (pu - u).abs() < 1e-9 && (pv - v).abs() < 1e-9,
                "{}: ({pu}, {pv}) vs OpenCV ({u}, {v})",
                case.name
            );
            let scale = j_cv.abs().max();
            assert!(
                (j - j_cv).abs().max() < 1e-9 * scale,
                "{}: Jacobian {j} vs OpenCV {j_cv}",
                case.name
            );
        }
    }
}

#[test]
fn unprojections_agree_with_opencv() {
    let mut refused = 0;
    for case in cases() {
        for ((u, v), (x, y)) in &case.unprojections {
            match case.camera.unproject(*u, *v) {
                Ok((ux, uy)) => {
                    // OpenCV iterates to its own stopping rule; both agree far below a pixel.
                    assert!(
                        (ux - x).abs() < 1e-10 && (uy - y).abs() < 1e-10,
                        "{}: ({ux}, {uy}) vs OpenCV ({x}, {y})",
                        case.name
                    );
                }
                Err(e) => {
                    // Only beyond the fisheye's 90 degrees, where no (x, y) exists: OpenCV clips
                    // and returns a point that does not project back to the pixel.
                    let Distortion::Fisheye(f) = case.camera.distortion else {
                        panic!("{} ({u}, {v}): {e}", case.name)
                    };
                    let (xd, yd) = case.camera.intrinsics.normalized_from_pixel(*u, *v);
                    let t = std::f64::consts::FRAC_PI_2;
                    let td_90 = t
                        * (1.0
                            + f.k1 * t.powi(2)
                            + f.k2 * t.powi(4)
                            + f.k3 * t.powi(6)
                            + f.k4 * t.powi(8));
                    assert!(xd.hypot(yd) > td_90, "{} ({u}, {v}): {e}", case.name);
                    let (pu, pv) = case.camera.project_normalized(*x, *y).unwrap();
                    assert!((pu - u).abs() + (pv - v).abs() > 1.0, "OpenCV's ({x}, {y}) is valid");
                    refused += 1;
                }
            }
        }
    }
    assert_eq!(refused, 1, "one reference pixel lies beyond the fisheye's 90 degrees");
}
