//! Camera files: the shipped cameras load; OpenCV FileStorage output is reproduced byte for byte
//! (the shipped files and two fixtures were written by cv::FileStorage itself); ROS camera_info
//! files read; write-then-read round trips are exact; bad files give errors naming the file and
//! the field.
//!
//! Real data: `KINESIGHT_TESTDATA` (default `../shared/testdata` beside the workspace) holds
//! OpenCV's sample calibration; tests that need it say so and skip when it is absent.

use std::path::{Path, PathBuf};

use kinesight_camera::file::{self, from_yaml_str, load_file};
use kinesight_camera::{
    Camera, CameraError, CameraFile, Distortion, FileFormat, Fisheye, Intrinsics, RadialTangential,
};
use nalgebra::{Matrix3, Matrix3x4};

fn testdata() -> Option<PathBuf> {
    kinesight_testkit::testdata("")
}

fn shipped_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../calib/cameras/{name}.yaml"))
}

/// The text without comment lines (the shipped files carry a provenance comment).
fn without_comments(text: &str) -> String {
    text.lines().filter(|l| !l.starts_with('#')).map(|l| format!("{l}\n")).collect()
}

#[test]
#[allow(clippy::excessive_precision)] // the digits of OpenCV's left_intrinsics.yml, as written
fn every_shipped_camera_loads_and_is_valid() {
    let names: Vec<&str> = file::shipped_names().collect();
    assert_eq!(names.len(), 12);
    for name in names {
        let f = file::load(name).unwrap_or_else(|e| panic!("{e}"));
        f.camera.validate().unwrap();
        assert_eq!(f.format, FileFormat::OpenCv);
        // The embedded copy is the file on disk.
        assert_eq!(load_file(&shipped_path(name)).unwrap(), f, "{name}");
        // Every shipped file documents its source in a comment.
        let text = std::fs::read_to_string(shipped_path(name)).unwrap();
        assert!(text.contains("# Camera ") && text.contains("Source:"), "{name}");
    }
    let c = Camera::load("opencv-samples-left").unwrap();
    assert_eq!(
        c.intrinsics,
        Intrinsics::new(535.915733961632, 535.915733961632, 342.28315473308373, 235.57082909788173)
    );
    assert_eq!(
        c.distortion,
        Distortion::RadialTangential(RadialTangential::new(
            -0.26637260909660682,
            -0.038588898922304653,
            0.0017831947042852964,
            -0.00028122100441115472,
            0.23839153080878486
        ))
    );
    assert_eq!((c.width, c.height), (640, 480));
    let euroc = Camera::load("euroc-mh01-cam0").unwrap();
    assert_eq!((euroc.width, euroc.height), (752, 480));
    assert_eq!(Camera::load("visp-apriltag").unwrap().distortion, Distortion::None);
    let circles = Camera::load("visp-circles").unwrap();
    assert_eq!(
        circles.distortion,
        Distortion::RadialTangential(RadialTangential::new(0.03120756464, 0.0, 0.0, 0.0, 0.0))
    );
}

#[test]
fn writer_reproduces_cv_filestorage_byte_for_byte() {
    // The shipped files were written by cv::FileStorage (OpenCV 4.14): 12 cameras, plumb_bob.
    for name in file::shipped_names() {
        let text = std::fs::read_to_string(shipped_path(name)).unwrap();
        let camera = file::load(name).unwrap().camera;
        assert_eq!(camera.to_opencv_yaml(), without_comments(&text), "{name}");
    }
    // Fixtures by make_opencv_fixtures.py: rational (8 coefficients) and fisheye with a name, a
    // rectification and a projection matrix.
    for fixture in ["opencv-rational.yaml", "opencv-fisheye.yaml"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(fixture);
        let text = std::fs::read_to_string(&path).unwrap();
        let f = load_file(&path).unwrap();
        assert_eq!(f.to_opencv_yaml(), text, "{fixture}");
    }
    let f =
        load_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/opencv-fisheye.yaml"))
            .unwrap();
    assert_eq!(f.name.as_deref(), Some("t265 left/fisheye1"));
    assert_eq!(
        f.camera.distortion,
        Distortion::Fisheye(Fisheye::new(-0.0022, 0.0367, -0.0347, 0.0055))
    );
    assert_eq!(f.projection.unwrap()[(0, 0)], 200.0);
    assert!((f.rectification.unwrap()[(1, 0)] - 0.01f64.sin()).abs() < 1e-16);
}

#[test]
fn opencv_sample_calibration_reads_as_the_shipped_camera() {
    let Some(dir) = testdata() else { return };
    // OpenCV 4.6's calibration sample output: %.16e numbers, extra fields, 13x6 extrinsics.
    let f = load_file(&dir.join("opencv-samples-calib/left_intrinsics.yml")).unwrap();
    assert_eq!(f.format, FileFormat::OpenCv);
    assert_eq!(f.camera, Camera::load("opencv-samples-left").unwrap());
    // The stereo sample's intrinsics.yml has no image size: an error naming the field.
    let e = load_file(&dir.join("opencv-samples-calib/intrinsics.yml")).unwrap_err();
    assert!(matches!(&e, CameraError::MissingField { field, .. } if field == "image_width"), "{e}");
    assert!(e.to_string().contains("intrinsics.yml"), "{e}");
}

/// What ROS's camera_calibration writes (ost.yaml of the monocular calibration tutorial layout:
/// padded, multi-line flow data).
const ROS_OST: &str = "image_width: 640
image_height: 480
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [ 423.4,    0.  , 335.4,
            0.  ,  421.9, 232.8,
            0.  ,    0.  ,   1.  ]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.341, 0.114, -0.000, 0.001, 0.000]
rectification_matrix:
  rows: 3
  cols: 3
  data: [ 1.,  0.,  0.,
          0.,  1.,  0.,
          0.,  0.,  1.]
projection_matrix:
  rows: 3
  cols: 4
  data: [ 310.4,   0.  , 334.7,   0.  ,
            0.  , 358.5, 233.7,   0.  ,
            0.  ,   0.  ,   1.  ,   0.  ]
";

#[test]
fn ros_camera_info_reads() {
    let f = from_yaml_str(ROS_OST, Path::new("ost.yaml")).unwrap();
    assert_eq!(f.format, FileFormat::Ros);
    assert_eq!(f.name.as_deref(), Some("narrow_stereo"));
    assert_eq!(f.camera.intrinsics, Intrinsics::new(423.4, 421.9, 335.4, 232.8));
    assert_eq!(
        f.camera.distortion,
        Distortion::RadialTangential(RadialTangential::new(-0.341, 0.114, -0.0, 0.001, 0.0))
    );
    assert_eq!(f.rectification, Some(Matrix3::identity()));
    assert_eq!(f.projection.unwrap()[(1, 1)], 358.5);
    // And it writes back in ROS's layout, reading back equal.
    let again = from_yaml_str(&f.to_ros_yaml(), Path::new("<string>")).unwrap();
    assert_eq!(again, f);
}

fn round_trip_cameras() -> Vec<CameraFile> {
    let k = Intrinsics::new(535.915733961632, 536.1, 342.28315473308373, 235.57082909788173);
    let models = [
        Distortion::None,
        Distortion::RadialTangential(RadialTangential::new(
            -0.2663726090966068,
            -0.0386,
            1.78e-3,
            -2.8e-4,
            0.238,
        )),
        Distortion::RadialTangential(RadialTangential::new(
            -0.28340811,
            0.07395907,
            0.00019359,
            1.76187114e-05,
            0.0,
        )),
        Distortion::RadialTangential(RadialTangential::rational(
            0.1, -0.05, 1e-3, -5e-4, 0.01, 0.4, -0.02, 0.005,
        )),
        Distortion::Fisheye(Fisheye::new(-0.0022, 0.0367, -0.0347, 0.0055)),
        Distortion::Fisheye(Fisheye::default()),
    ];
    let mut files = Vec::new();
    for (i, d) in models.into_iter().enumerate() {
        let mut f = CameraFile::new(Camera::new(k, d, 640 + i as u32, 480).unwrap());
        if i % 2 == 1 {
            f.name = Some(format!("cam {i}: \"quoted\" #hash"));
            f.rectification = Some(Matrix3::new(1.0, 1e-3, 0.0, -1e-3, 1.0, 2e-7, 0.0, 0.0, 1.0));
            f.projection = Some(Matrix3x4::new(
                500.0,
                0.0,
                320.0,
                -0.1 * 500.0,
                0.0,
                500.0,
                240.0,
                0.0,
                0.0,
                0.0,
                1.0,
                0.0,
            ));
        }
        files.push(f);
    }
    files
}

#[test]
fn write_then_read_is_exact_in_both_layouts() {
    let dir = std::env::temp_dir().join(format!("kinesight-camera-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (i, f) in round_trip_cameras().into_iter().enumerate() {
        for format in [FileFormat::OpenCv, FileFormat::Ros] {
            let path = dir.join(format!("cam{i}-{format:?}.yaml"));
            f.save(&path, format).unwrap();
            let mut back =
                load_file(&path).unwrap_or_else(|e| panic!("{e}\n{}", f.to_yaml(format)));
            assert_eq!(back.format, format);
            // ROS files always carry a name, a rectification and a projection.
            if format == FileFormat::Ros && f.name.is_none() {
                assert_eq!(back.name.as_deref(), Some("camera"));
                assert_eq!(back.rectification, Some(Matrix3::identity()));
                let mut p = Matrix3x4::zeros();
                p.fixed_view_mut::<3, 3>(0, 0).copy_from(&f.camera.intrinsics.matrix());
                assert_eq!(back.projection, Some(p));
                (back.name, back.rectification, back.projection) = (None, None, None);
            }
            back.format = f.format;
            assert_eq!(back, f, "{}", f.to_yaml(format));
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn zero_radial_tangential_coefficients_read_as_no_distortion() {
    let f = CameraFile::new(Camera {
        distortion: Distortion::RadialTangential(RadialTangential::default()),
        ..Camera::load("visp-apriltag").unwrap()
    });
    let back = from_yaml_str(&f.to_opencv_yaml(), Path::new("<string>")).unwrap();
    assert_eq!(back.camera.distortion, Distortion::None);
}

/// The shipped OpenCV sample camera's text, with one edit.
fn edited(from: &str, to: &str) -> String {
    let text = Camera::load("opencv-samples-left").unwrap().to_opencv_yaml();
    assert!(text.contains(from), "{from}");
    text.replacen(from, to, 1)
}

#[test]
fn bad_files_name_the_file_and_the_field() {
    let path = Path::new("bad/cam.yaml");
    let cases: Vec<(String, &str, &str)> = vec![
        (
            edited("camera_matrix: !!opencv-matrix", "K: !!opencv-matrix"),
            "camera_matrix",
            "missing",
        ),
        (edited("   cols: 3\n", "   cols: 4\n"), "camera_matrix.data", "needs 12 values, found 9"),
        (
            edited("   rows: 3\n   cols: 3\n", "   rows: 1\n   cols: 9\n"),
            "camera_matrix",
            "expected 3x3, found 1x9",
        ),
        (edited("[ 535.91573396163199", "[ .NaN"), "camera_matrix.data[0]", "not finite"),
        (edited("[ 535.91573396163199", "[ abc"), "camera_matrix.data[0]", "expected a number"),
        (
            edited("[ 535.91573396163199", "[ -535.9"),
            "camera_matrix",
            "fx: focal length must be finite and positive",
        ),
        (edited("535.91573396163199, 0.,", "535.91573396163199, 0.5,"), "camera_matrix", "skew"),
        (edited("   rows: 3\n", "   rows: x\n"), "camera_matrix.rows", "non-negative integer"),
        (edited("   dt: d\n", "   dt: q\n"), "camera_matrix.dt", "unsupported element type"),
        (edited("   data: [ 535.9", "   dota: [ 535.9"), "camera_matrix.data", "missing"),
        (
            edited("distortion_model: plumb_bob", "distortion_model: mei"),
            "distortion_model",
            "unknown distortion model `mei`",
        ),
        (
            edited("distortion_model: plumb_bob", "distortion_model: equidistant"),
            "distortion_coefficients",
            "equidistant takes 4",
        ),
        (
            edited("distortion_model: plumb_bob", "distortion_model: rational_polynomial"),
            "distortion_coefficients",
            "rational_polynomial takes 8",
        ),
        (
            edited("   rows: 5\n   cols: 1\n", "   rows: 5\n   cols: 2\n"),
            "distortion_coefficients.data",
            "needs 10 values",
        ),
        (
            edited("distortion_coefficients: !!opencv-matrix", "distortion: !!opencv-matrix"),
            "distortion_coefficients",
            "missing",
        ),
        (edited("image_width: 640", "image_width: -640"), "image_width", "positive integer"),
        (edited("image_width: 640", "image_width: 0"), "image_width", "positive integer"),
        (edited("image_height: 480\n", ""), "image_height", "missing"),
        (
            edited("camera_matrix: !!opencv-matrix", "camera_matrix: !!opencv-nd-matrix"),
            "camera_matrix",
            "unexpected tag",
        ),
        (
            edited("camera_matrix: !!opencv-matrix\n", "camera_matrix: 3\nold: !!opencv-matrix\n"),
            "camera_matrix",
            "expected a matrix",
        ),
        (
            format!(
                "{}rectification_matrix:\n  rows: 2\n  cols: 2\n  data: [1, 0, 0, 1]\n",
                edited("", "")
            ),
            "rectification_matrix",
            "expected 3x3",
        ),
        (
            format!(
                "{}projection_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n",
                edited("", "")
            ),
            "projection_matrix",
            "expected 3x4",
        ),
    ];
    for (text, field, problem) in cases {
        let e = from_yaml_str(&text, path).expect_err(field);
        let message = e.to_string();
        assert!(message.contains("bad/cam.yaml"), "{message}");
        assert!(message.contains(&format!("`{field}`")), "want field {field}: {message}");
        assert!(message.contains(problem), "want `{problem}`: {message}");
    }
    // Thin-prism / tilt terms (OpenCV's 12- and 14-coefficient vectors) are refused unless zero.
    let fourteen = |last: &str| {
        edited("   rows: 5\n", "   rows: 14\n")
            .replace(
                "0.23839153080878486 ]",
                &format!("0.23839153080878486, 0., 0., 0., 0., 0., 0., 0., 0., {last} ]"),
            )
            .replace("distortion_model: plumb_bob\n", "")
    };
    let e = from_yaml_str(&fourteen("0.01"), path).unwrap_err().to_string();
    assert!(e.contains("`distortion_coefficients`") && e.contains("tilt"), "{e}");
    let ok = from_yaml_str(&fourteen("0."), path).unwrap();
    assert!(matches!(ok.camera.distortion, Distortion::RadialTangential(rt) if !rt.is_rational()));
}

#[test]
fn syntax_errors_name_the_line() {
    let path = Path::new("bad.yaml");
    for (text, line) in [
        ("%YAML:1.0\n---\nimage_width: 640\n  image_height: 480\n", 4),
        ("image_width: 640\ncamera_matrix:\n  rows: 3\n  data: [1, 2,\n", 4),
        ("image_width: 640\nimage_width: 640\n", 2),
        ("image_width: 640\njust text\n", 2),
        ("a: \"unterminated\n", 1),
        ("", 1),
    ] {
        match from_yaml_str(text, path) {
            Err(CameraError::Syntax { line: l, path: p, .. }) => {
                assert_eq!((l, p.as_path()), (line, path), "{text:?}")
            }
            other => panic!("{text:?}: {other:?}"),
        }
    }
}

#[test]
fn loading_reports_unknown_names_and_missing_files() {
    let e = file::load("no-such-camera").unwrap_err();
    assert!(matches!(e, CameraError::UnknownCamera { .. }));
    assert!(e.to_string().contains("opencv-samples-left"), "{e}");
    let e = load_file(Path::new("/nonexistent/cam.yaml")).unwrap_err();
    assert!(matches!(e, CameraError::Io { .. }) && e.to_string().contains("/nonexistent/cam.yaml"));
    // A path loads through `load` too.
    let path = shipped_path("visp-mbt-cube");
    assert_eq!(file::load(path.to_str().unwrap()).unwrap(), file::load("visp-mbt-cube").unwrap());
}

#[test]
fn distortion_model_is_optional_and_aliases_are_accepted() {
    let no_model = edited("distortion_model: plumb_bob\n", "");
    let a = from_yaml_str(&no_model, Path::new("a")).unwrap();
    assert_eq!(a.camera, Camera::load("opencv-samples-left").unwrap());
    let radtan = edited("distortion_model: plumb_bob", "distortion_model: radtan");
    assert_eq!(from_yaml_str(&radtan, Path::new("b")).unwrap().camera, a.camera);
    // Four coefficients (k1, k2, p1, p2), as EuRoC and Bouguet give them.
    let four =
        edited("   rows: 5\n", "   rows: 4\n").replace(",\n       0.23839153080878486 ]", " ]");
    let f = from_yaml_str(&four, Path::new("c")).unwrap_or_else(|e| panic!("{e}\n{four}"));
    let Distortion::RadialTangential(rt) = f.camera.distortion else { panic!() };
    assert_eq!(rt.k3, 0.0);
}
