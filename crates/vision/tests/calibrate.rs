//! Chessboard calibration against OpenCV's references: the solver alone on opencv_extra's
//! calib1.dat (Bouguet's toolbox result), and the whole chain (detection, sub-pixel corners,
//! solver) on OpenCV's 13 left*.jpg sample views (left_intrinsics.yml). Views without a board
//! are reported, not fatal.

use crate::common;

use std::path::PathBuf;

use kinesight_camera::{Distortion, Intrinsics};
use kinesight_vision::calib::{
    CalibrationOptions, Chessboard, DistortionTerms, ImageCalibrationOptions, Progress, Rejection,
    calibrate, calibrate_from_images,
};
use kinesight_vision::{CvError, GrayImage, find_chessboard};
use nalgebra::{Matrix3, Point2, Point3, Vector3};

/// calib1.dat's numbers (layout in its SOURCE.txt).
struct Calib1 {
    size: (u32, u32),
    object: Vec<Vec<Point3<f64>>>,
    image: Vec<Vec<Point2<f64>>>,
    /// fx fy cx cy k1 k2 p1 p2
    reference: [f64; 8],
    rotations: Vec<Matrix3<f64>>,
    translations: Vec<Vector3<f64>>,
}

fn read_calib1(path: &std::path::Path) -> Calib1 {
    let text = std::fs::read_to_string(path).unwrap();
    let nums: Vec<f64> = text.split_whitespace().map_while(|t| t.parse::<f64>().ok()).collect();
    let (w, h, cols, rows, views) = (nums[0], nums[1], nums[2], nums[3], nums[4] as usize);
    let n = (cols * rows) as usize;
    let mut at = 6; // after the flags
    let mut object = Vec::new();
    for _ in 0..views {
        object.push(
            (0..n)
                .map(|i| Point3::new(nums[at + 3 * i], nums[at + 3 * i + 1], nums[at + 3 * i + 2]))
                .collect(),
        );
        at += 3 * n;
    }
    let mut image = Vec::new();
    for _ in 0..views {
        image.push((0..n).map(|i| Point2::new(nums[at + 2 * i], nums[at + 2 * i + 1])).collect());
        at += 2 * n;
    }
    let mut reference = [0.0; 8];
    reference.copy_from_slice(&nums[at..at + 8]);
    at += 8;
    // Stored transposed (row-major R^T).
    let rotations = (0..views)
        .map(|v| Matrix3::from_row_slice(&nums[at + 9 * v..at + 9 * v + 9]).transpose())
        .collect();
    at += 9 * views;
    let translations =
        (0..views).map(|v| Vector3::from_row_slice(&nums[at + 3 * v..at + 3 * v + 3])).collect();
    Calib1 { size: (w as u32, h as u32), object, image, reference, rotations, translations }
}

/// The solver alone on calib1.dat (flags 14464: k1, k2, p1, p2 free; intrinsic guess
/// [807, 807, (W-1)/2, (H-1)/2] as OpenCV's test): the reference intrinsics within OpenCV's
/// test tolerances (relative 0.1 on fx, fy, cx, cy, k1..p2 and translations, 0.05 on the
/// rotation matrices) and, tighter, within 1e-3 relative on fx, fy, cx, cy and 2e-3 on k1..p2
/// (the check run of SOURCE.txt matches to ~1e-3).
#[test]
fn solver_reproduces_calib1_reference() {
    let dir = require_testdata!("opencv-extra-calib");
    let data = read_calib1(&dir.join("calib1.dat"));
    assert_eq!(data.object.len(), 7);
    let (w, h) = data.size;
    let options = CalibrationOptions {
        distortion: DistortionTerms::K1K2P1P2,
        initial: Some(Intrinsics::new(
            807.0,
            807.0,
            (w as f64 - 1.0) / 2.0,
            (h as f64 - 1.0) / 2.0,
        )),
        ..CalibrationOptions::default()
    };
    let cal = calibrate(&data.object, &data.image, data.size, &options).unwrap();
    let k = cal.camera.intrinsics;
    let Distortion::RadialTangential(d) = cal.camera.distortion else { panic!("distortion") };
    let got = [k.fx, k.fy, k.cx, k.cy, d.k1, d.k2, d.p1, d.p2];
    eprintln!("calib1: got {got:?}, rms {:.4} px", cal.rms);
    eprintln!("calib1: reference {:?}", data.reference);
    assert_eq!(d.k3, 0.0, "k3 is fixed");
    let names = ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"];
    for i in 0..8 {
        let (g, r) = (got[i], data.reference[i]);
        let rel = (g - r).abs() / r.abs();
        assert!(rel < 0.1, "{}: {g} vs {r} (OpenCV's test tolerance)", names[i]);
        let tight = if i < 4 { 1e-3 * r.abs() } else { 2e-3 };
        assert!((g - r).abs() < tight, "{}: {g} vs {r}", names[i]);
    }
    for (v, view) in cal.views.iter().enumerate() {
        let r = view.camera_from_board.rotation.matrix();
        let dr = (r - data.rotations[v]).abs().max();
        let t = view.camera_from_board.translation.vector;
        let dt = (t - data.translations[v]).norm() / data.translations[v].norm();
        assert!(dr < 0.05 && dt < 0.1, "view {v}: rotation {dr}, translation {dt}");
        assert!(dr < 5e-3 && dt < 2e-3, "view {v}: rotation {dr}, translation {dt}");
    }
    // The per-view errors, computed with the project's camera model, add up to OpenCV's RMS.
    let n: usize = data.object.iter().map(|o| o.len()).sum();
    let total: f64 = cal.views.iter().map(|v| v.rms.powi(2) * 35.0).sum();
    assert!(((total / n as f64).sqrt() - cal.rms).abs() < 1e-6, "{} vs {}", total, cal.rms);
    // Bouguet's pixel error (std of the residuals) is 0.10179 0.09492: RMS ~0.14 px.
    assert!(cal.rms < 0.15, "rms {}", cal.rms);
}

fn left_images(dir: &std::path::Path) -> Vec<PathBuf> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let name = p.file_name().unwrap().to_string_lossy();
            name.starts_with("left") && name.ends_with(".jpg")
        })
        .collect();
    paths.sort();
    paths
}

fn sample_options() -> ImageCalibrationOptions {
    // OpenCV's calibration sample with -a 1 (what left_intrinsics.yml records: flags 2).
    ImageCalibrationOptions {
        calibration: CalibrationOptions {
            fix_aspect_ratio: Some(1.0),
            ..CalibrationOptions::default()
        },
        ..ImageCalibrationOptions::default()
    }
}

/// The 13 left*.jpg views, 9x6 board of 25 mm squares: every board found; fx, fy within 0.5%
/// of the reference 535.916, cx, cy within 1.5 px of (342.283, 235.571), RMS <= 0.45 px; the
/// per-view errors within 0.1 px of the reference's per-view errors; the written YAML reads
/// back as the same camera.
#[test]
fn opencv_left_views_reproduce_the_reference() {
    let dir = require_testdata!("opencv-samples-calib");
    let paths = left_images(&dir);
    assert_eq!(paths.len(), 13);
    let board = Chessboard::new(9, 6, 0.025).unwrap();
    let mut seen = 0;
    let report = calibrate_from_images(&paths, &board, &sample_options(), |p| {
        if let Progress::View { .. } = p {
            seen += 1;
        }
    })
    .unwrap();
    assert_eq!(seen, 13);
    assert!(report.rejected.is_empty(), "{:?}", report.rejected);
    let k = report.camera.intrinsics;
    eprintln!(
        "left views: fx {:.3} fy {:.3} cx {:.3} cy {:.3}, rms {:.4} px, distortion {:?}",
        k.fx, k.fy, k.cx, k.cy, report.rms, report.camera.distortion
    );
    let f_ref = 535.915_733_961_632;
    assert!((k.fx - f_ref).abs() / f_ref < 0.005, "fx {}", k.fx);
    assert!((k.fy - f_ref).abs() / f_ref < 0.005, "fy {}", k.fy);
    assert!((k.fx - k.fy).abs() < 1e-9, "aspect ratio fixed at 1");
    assert!((k.cx - 342.283_154_733_083_7).abs() < 1.5, "cx {}", k.cx);
    assert!((k.cy - 235.570_829_097_881_7).abs() < 1.5, "cy {}", k.cy);
    assert!(report.rms <= 0.45, "rms {}", report.rms);
    let Distortion::RadialTangential(d) = report.camera.distortion else { panic!() };
    assert!((d.k1 - -0.266_372_609_096_607).abs() < 0.01, "k1 {}", d.k1);
    // left_intrinsics.yml's per-view errors (OpenCV's sample prints the RMS per view).
    let reference_views = [
        0.192965463,
        1.18204820,
        0.173180386,
        0.193417311,
        0.159574091,
        0.179683909,
        0.230989486,
        0.241952404,
        0.296267658,
        0.167184874,
        0.202002615,
        0.381039530,
        0.174401343,
    ];
    for (v, r) in report.views.iter().zip(reference_views) {
        eprintln!(
            "  {}: rms {:.4} (reference {r:.4}), max {:.3} px",
            v.path.display(),
            v.rms,
            v.max_error
        );
        assert!((v.rms - r).abs() < 0.1, "{}: {} vs {r}", v.path.display(), v.rms);
    }
    // YAML written with crates/camera's writer reads back as the camera.
    let out = std::env::temp_dir().join(format!("kinesight-calib-{}.yaml", std::process::id()));
    report.save_yaml(&out).unwrap();
    let back = kinesight_camera::file::load_file(&out).unwrap().camera;
    std::fs::remove_file(&out).ok();
    let kb = back.intrinsics;
    assert!((kb.fx - k.fx).abs() < 1e-9 && (kb.cy - k.cy).abs() < 1e-9, "{back:?}");
    assert_eq!((back.width, back.height), (640, 480));
}

/// Views without a board, unreadable files and images of another size are reported with their
/// reason; the calibration goes on with the others; too few views is an error.
#[test]
fn bad_views_are_reported_not_fatal() {
    let calib = require_testdata!("opencv-samples-calib");
    let castle = require_testdata!("visp-images-castle-simu");
    let line = require_testdata!("visp-images-line-ellipse");
    let mut paths: Vec<PathBuf> = left_images(&calib)[..5].to_vec();
    let no_board = castle.join("mbt-depth/Castle-simu/Images/Image_0001.png"); // 640x480
    let missing = calib.join("no-such-file.jpg");
    let small = line.join("line/image.0001.png"); // 365x256
    paths.insert(2, no_board.clone());
    paths.push(missing.clone());
    paths.push(small.clone());
    let board = Chessboard::new(9, 6, 0.025).unwrap();
    let mut events = Vec::new();
    let report = calibrate_from_images(&paths, &board, &sample_options(), |p| {
        events.push(match p {
            Progress::View { index, rejected, .. } => format!("{index}:{}", rejected.is_none()),
            Progress::Calibrating { views } => format!("calibrating {views}"),
        })
    })
    .unwrap();
    assert_eq!(
        events,
        [
            "0:true",
            "1:true",
            "2:false",
            "3:true",
            "4:true",
            "5:true",
            "6:false",
            "7:false",
            "calibrating 5"
        ]
    );
    assert_eq!(report.views.len(), 5);
    let reasons: Vec<_> =
        report.rejected.iter().map(|r| (r.path.clone(), r.reason.clone())).collect();
    assert_eq!(reasons[0], (no_board, Rejection::BoardNotFound));
    assert_eq!(reasons[1].0, missing);
    assert!(matches!(&reasons[1].1, Rejection::Unreadable(why) if why.contains("no-such-file")));
    assert_eq!(reasons[2], (small, Rejection::WrongSize { got: (365, 256), expected: (640, 480) }));
    assert!(report.rms < 0.6, "rms {}", report.rms);

    // Two views only: not enough.
    let two = &left_images(&calib)[..2];
    let e = calibrate_from_images(two, &board, &sample_options(), |_| {}).unwrap_err();
    assert!(matches!(e, CvError::NotEnoughViews { needed: 3, got: 2 }), "{e}");
}

/// The corner finder alone: all 54 corners of left01.jpg, row by row, sub-pixel (not all on
/// integer or half-integer positions), `None` on a blank image; bad boards and options are
/// errors naming the field.
#[test]
fn chessboard_corners_and_bad_input() {
    let dir = require_testdata!("opencv-samples-calib");
    let img = kinesight_vision::load_gray(dir.join("left01.jpg")).unwrap();
    let board = Chessboard::new(9, 6, 0.025).unwrap();
    let corners = find_chessboard(&img, &board, &Default::default()).unwrap().unwrap();
    assert_eq!(corners.len(), 54);
    let frac = corners.iter().filter(|p| (p.x * 2.0).fract().abs() > 1e-3).count();
    assert!(frac > 40, "sub-pixel positions: {frac}");
    // Row-major: consecutive corners of a row are about one square apart, rows too.
    let step = (corners[1] - corners[0]).norm();
    let row = (corners[9] - corners[0]).norm();
    assert!(step > 15.0 && row > 15.0, "{step} {row}");
    assert!(
        find_chessboard(&GrayImage::filled(640, 480, 128), &board, &Default::default())
            .unwrap()
            .is_none()
    );

    let e = Chessboard::new(1, 6, 0.025).unwrap_err().to_string();
    assert!(e.contains("board.cols"), "{e}");
    let e = Chessboard::new(9, 6, -1.0).unwrap_err().to_string();
    assert!(e.contains("board.square"), "{e}");
    let e = calibrate(
        &vec![vec![Point3::origin(); 4]; 3],
        &vec![vec![Point2::origin(); 3]; 3],
        (640, 480),
        &Default::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("image_points[0]"), "{e}");
    let bad = CalibrationOptions { fix_aspect_ratio: Some(f64::NAN), ..Default::default() };
    let e = calibrate(&[], &[], (640, 480), &bad).unwrap_err().to_string();
    assert!(e.contains("fix_aspect_ratio"), "{e}");
}
