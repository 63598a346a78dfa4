//! Hand-eye calibration: ViSP's synthetic cases (catchCalibHandEye.cpp) and the real Franka data
//! of ViSP's tutorial (visp-calibration-handeye).

use crate::common;

use std::path::Path;

use kinesight_camera::Intrinsics;
use kinesight_spatial::{Pose, exp_se3, pose_from_vector, pose_to_vector, theta_u};
use kinesight_vision::handeye::{HandEyeMethod, HandEyeSettings, HandEyeSetup, calibrate_hand_eye};
use kinesight_vision::pose::{VvsSettings, tag_pose};
use kinesight_vision::{Backend, DetectorConfig, PoseError, load_gray, new_detector};
use nalgebra::Vector6;

use common::floats;

fn deg(x: f64) -> f64 {
    x.to_radians()
}

fn pose(t: [f64; 3], tu_deg: [f64; 3]) -> Pose {
    pose_from_vector(&Vector6::new(
        t[0],
        t[1],
        t[2],
        deg(tu_deg[0]),
        deg(tu_deg[1]),
        deg(tu_deg[2]),
    ))
}

/// Largest component differences (translation, theta-u) of two poses.
fn diff(a: &Pose, b: &Pose) -> (f64, f64) {
    let (va, vb) = (pose_to_vector(a), pose_to_vector(b));
    (
        (0..3).map(|i| (va[i] - vb[i]).abs()).fold(0.0, f64::max),
        (3..6).map(|i| (va[i] - vb[i]).abs()).fold(0.0, f64::max),
    )
}

/// The robot poses of catchCalibHandEye.cpp: `rMe_0`, then `rMe_i = rMe_{i-1} exp(v_i)` with
/// `v_i` = omega_x pi/8, omega_y pi/8, omega_z pi/10, v_x 0.5, v_y 0.8 (or the given ones).
fn robot_poses(start: Pose, steps: [(usize, f64); 5]) -> Vec<Pose> {
    let mut out = vec![start];
    for (axis, value) in steps {
        let mut v = Vector6::zeros();
        v[axis] = value;
        let next = out.last().unwrap() * exp_se3(&v, 1.0);
        out.push(next);
    }
    out
}

/// ViSP's synthetic cases, eye-in-hand and eye-to-hand, every method, with and without
/// refinement: each component of t and theta-u within ViSP's 1e-3 (the data are exact, so
/// within 1e-9 in fact).
#[test]
fn visp_synthetic_cases() {
    use std::f64::consts::PI;
    // eye-in-hand
    let e_m_c = pose([0.1, 0.2, 0.3], [10.0, -10.0, 25.0]);
    let r_m_o = pose([-0.1, 0.2, 0.5], [-10.0, 10.0, 30.0]);
    let r_m_e = robot_poses(
        Pose::identity(),
        [(3, PI / 8.0), (4, PI / 8.0), (5, PI / 10.0), (0, 0.5), (1, 0.8)],
    );
    let c_m_o: Vec<Pose> = r_m_e.iter().map(|re| e_m_c.inverse() * re.inverse() * r_m_o).collect();
    // eye-to-hand
    let e_m_o = pose([0.2, -0.1, 0.15], [-15.0, 10.0, -25.0]);
    let r_m_c = pose([1.0, 0.0, 0.0], [10.0, 20.0, 90.0]);
    let start = pose_from_vector(&Vector6::new(0.1, -0.1, 1.0, 0.1, -0.2, 0.3));
    let r_m_e2 =
        robot_poses(start, [(3, PI / 4.0), (4, -PI / 8.0), (5, PI / 3.0), (0, -0.5), (1, 0.4)]);
    let c_m_o2: Vec<Pose> = r_m_e2.iter().map(|re| r_m_c.inverse() * re * e_m_o).collect();
    for method in [HandEyeMethod::Tsai, HandEyeMethod::Park] {
        for refine in [false, true] {
            let s = HandEyeSettings { method, refine, ..Default::default() };
            let sol = calibrate_hand_eye(HandEyeSetup::EyeInHand, &r_m_e, &c_m_o, &s).unwrap();
            let (a, b) = (diff(&sol.camera, &e_m_c), diff(&sol.target, &r_m_o));
            assert!(
                a.0 < 1e-9 && a.1 < 1e-9 && b.0 < 1e-9 && b.1 < 1e-9,
                "eye-in-hand {method:?} {refine}: {a:?} {b:?}"
            );
            assert!(sol.rotation_rms < 1e-9 && sol.translation_rms < 1e-9);
            let sol = calibrate_hand_eye(HandEyeSetup::EyeToHand, &r_m_e2, &c_m_o2, &s).unwrap();
            let (a, b) = (diff(&sol.camera, &r_m_c), diff(&sol.target, &e_m_o));
            assert!(
                a.0 < 1e-9 && a.1 < 1e-9 && b.0 < 1e-9 && b.1 < 1e-9,
                "eye-to-hand {method:?} {refine}: {a:?} {b:?}"
            );
        }
    }
    // with noise on the measured poses (0.5 mm, 0.1 deg): the refinement does not worsen the
    // loop closures, and the estimate stays within 2 mm / 0.3 deg
    let mut seed = 1u64;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let noisy: Vec<Pose> = c_m_o
        .iter()
        .map(|p| {
            exp_se3(
                &Vector6::new(
                    5e-4 * rnd(),
                    5e-4 * rnd(),
                    5e-4 * rnd(),
                    deg(0.1) * rnd(),
                    deg(0.1) * rnd(),
                    deg(0.1) * rnd(),
                ),
                1.0,
            ) * p
        })
        .collect();
    for method in [HandEyeMethod::Tsai, HandEyeMethod::Park] {
        let raw = calibrate_hand_eye(
            HandEyeSetup::EyeInHand,
            &r_m_e,
            &noisy,
            &HandEyeSettings { method, refine: false, ..Default::default() },
        )
        .unwrap();
        let fine = calibrate_hand_eye(
            HandEyeSetup::EyeInHand,
            &r_m_e,
            &noisy,
            &HandEyeSettings { method, refine: true, ..Default::default() },
        )
        .unwrap();
        let (dt, dr) = diff(&fine.camera, &e_m_c);
        eprintln!(
            "noisy {method:?}: closed form loop rms {:.2e} m, refined {:.2e} m; eMc error {dt:.1e} m {:.3} deg",
            raw.translation_rms,
            fine.translation_rms,
            dr.to_degrees()
        );
        assert!(fine.translation_rms <= raw.translation_rms * 1.0001);
        assert!(dt < 2e-3 && dr < deg(0.3));
    }
    // bad input
    assert!(matches!(
        calibrate_hand_eye(
            HandEyeSetup::EyeInHand,
            &r_m_e[..2],
            &c_m_o[..2],
            &HandEyeSettings::default()
        ),
        Err(PoseError::HandEye(_))
    ));
    assert!(
        calibrate_hand_eye(
            HandEyeSetup::EyeInHand,
            &r_m_e,
            &c_m_o[..4],
            &HandEyeSettings::default()
        )
        .is_err()
    );
    // rotations about one axis only: undetermined
    let one_axis =
        robot_poses(Pose::identity(), [(5, 0.3), (5, 0.4), (0, 0.1), (5, 0.2), (1, 0.2)]);
    let c1: Vec<Pose> = one_axis.iter().map(|re| e_m_c.inverse() * re.inverse() * r_m_o).collect();
    for method in [HandEyeMethod::Tsai, HandEyeMethod::Park] {
        let r = calibrate_hand_eye(
            HandEyeSetup::EyeInHand,
            &one_axis,
            &c1,
            &HandEyeSettings { method, ..Default::default() },
        );
        assert!(matches!(r, Err(PoseError::HandEye(_))), "{method:?}: {r:?}");
    }
}

/// `franka_pose_rPe_N.yaml`: a ViSP pose vector `[tx ty tz tux tuy tuz]` as a 6x1 matrix.
fn read_pose_yaml(path: &Path) -> Pose {
    let text = std::fs::read_to_string(path).unwrap();
    let data = &text[text.find("data:").expect("data:")..];
    let f = floats(data);
    assert_eq!(f.len(), 6, "{}", path.display());
    pose_from_vector(&Vector6::from_column_slice(&f))
}

/// Eye-to-hand on the real data (fixed camera, 36h11 tag id 10 of 0.048 m on the flange, 8
/// views): rMc within 2 cm / 2 deg of ViSP's documented result (the documented run used
/// intrinsics with distortion that differ from the shipped franka_camera.xml, hence the
/// tolerance of SOURCE.txt).
#[test]
fn eye_to_hand_on_franka_apriltag_data() {
    let dir = require_testdata!("visp-calibration-handeye");
    let data = dir.join("apps/calibration/hand-eye/data-eye-to-hand");
    let k =
        Intrinsics::new(607.5931396484375, 607.574951171875, 323.46282958984375, 243.2552947998047);
    let mut det =
        new_detector(Backend::C, DetectorConfig { decimation: 1.0, ..Default::default() }).unwrap();
    let (mut r_m_e, mut c_m_o) = (Vec::new(), Vec::new());
    for i in 1..=8 {
        let img = load_gray(data.join(format!("franka_image-{i}.png"))).unwrap();
        let dets = det.detect(&img).unwrap();
        let tag =
            dets.iter().find(|d| d.id == 10).unwrap_or_else(|| panic!("image {i}: no tag 10"));
        let poses = tag_pose(&tag.corners, &k, 0.048, &VvsSettings::default()).unwrap();
        c_m_o.push(poses.best.camera_from_object);
        r_m_e.push(read_pose_yaml(&data.join(format!("franka_pose_rPe_{i}.yaml"))));
    }
    let r_m_c_doc = pose_from_vector(&Vector6::new(
        0.9540358034,
        -0.05123574465,
        0.4762201018,
        -1.104108108,
        -1.112745553,
        1.289540899,
    ));
    let e_m_o_doc = pose_from_vector(&Vector6::new(
        0.02203508116,
        -0.005138296199,
        -0.05563139449,
        1.226817252,
        1.221684136,
        1.19265196,
    ));
    for method in [HandEyeMethod::Tsai, HandEyeMethod::Park] {
        for refine in [false, true] {
            let s = HandEyeSettings { method, refine, ..Default::default() };
            let sol = calibrate_hand_eye(HandEyeSetup::EyeToHand, &r_m_e, &c_m_o, &s).unwrap();
            let dt = (sol.camera.translation.vector - r_m_c_doc.translation.vector).norm();
            let dr = theta_u(&(sol.camera.rotation.inverse() * r_m_c_doc.rotation)).norm();
            let dto = (sol.target.translation.vector - e_m_o_doc.translation.vector).norm();
            eprintln!(
                "eye-to-hand {method:?} refine {refine}: rMc {:?}, |dt| {:.1} mm, dR {:.2} deg; eMo |dt| {:.1} mm; loop rms {:.1} mm {:.2} deg",
                pose_to_vector(&sol.camera).as_slice(),
                dt * 1e3,
                dr.to_degrees(),
                dto * 1e3,
                sol.translation_rms * 1e3,
                sol.rotation_rms.to_degrees()
            );
            assert!(dt < 0.02 && dr < deg(2.0), "{method:?} {refine}");
        }
    }
}

/// Eye-in-hand on the real data (camera on the Franka's flange, 9x6 chessboard of 23.6 mm
/// squares, 8 views; franka_camera.xml has no distortion): eMc within 1 mm and 0.1 deg of ViSP's
/// documented result, with Park, Tsai and the refinement. The chessboard corners come from the
/// test's own finder (tests/common/chessboard.rs), the board poses from `solve_pnp`.
#[test]
fn eye_in_hand_on_franka_chessboard_data() {
    let dir = require_testdata!("visp-calibration-handeye");
    let data = dir.join("apps/calibration/hand-eye/data-eye-in-hand");
    let k =
        Intrinsics::new(607.5931396484375, 607.574951171875, 323.46282958984375, 243.2552947998047);
    let square = 0.0236;
    let object: Vec<nalgebra::Point3<f64>> = (0..6)
        .flat_map(|j| {
            (0..9).map(move |i| nalgebra::Point3::new(i as f64 * square, j as f64 * square, 0.0))
        })
        .collect();
    let (mut r_m_e, mut c_m_o) = (Vec::new(), Vec::new());
    for i in 1..=8 {
        let img = load_gray(data.join(format!("franka_image-{i}.png"))).unwrap();
        let corners = common::chessboard::find_chessboard(&img, 9, 6)
            .unwrap_or_else(|| panic!("image {i}: no chessboard"));
        let sol = kinesight_vision::pose::solve_pnp(&object, &corners, &k, &VvsSettings::default())
            .unwrap();
        eprintln!("image {i}: board pose residual {:.3} px", sol.reprojection_error);
        assert!(sol.reprojection_error < 1.0, "image {i}: {} px", sol.reprojection_error);
        c_m_o.push(sol.camera_from_object);
        r_m_e.push(read_pose_yaml(&data.join(format!("franka_pose_rPe_{i}.yaml"))));
    }
    let e_m_c_doc = pose_from_vector(&Vector6::new(
        0.05771519632,
        -0.03392488515,
        -0.04227690244,
        0.001783530191,
        0.009173747947,
        1.581782359,
    ));
    for method in [HandEyeMethod::Tsai, HandEyeMethod::Park] {
        for refine in [false, true] {
            let s = HandEyeSettings { method, refine, ..Default::default() };
            let sol = calibrate_hand_eye(HandEyeSetup::EyeInHand, &r_m_e, &c_m_o, &s).unwrap();
            let dt = (sol.camera.translation.vector - e_m_c_doc.translation.vector).norm();
            let dr = theta_u(&(sol.camera.rotation.inverse() * e_m_c_doc.rotation)).norm();
            eprintln!(
                "eye-in-hand {method:?} refine {refine}: eMc {:?}, |dt| {:.2} mm, dR {:.3} deg; loop rms {:.1} mm {:.2} deg",
                pose_to_vector(&sol.camera).as_slice(),
                dt * 1e3,
                dr.to_degrees(),
                sol.translation_rms * 1e3,
                sol.rotation_rms.to_degrees()
            );
            assert!(
                dt < 1e-3 && dr < deg(0.1),
                "{method:?} refine {refine}: {dt} m, {} deg",
                dr.to_degrees()
            );
        }
    }
}
