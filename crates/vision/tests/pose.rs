//! Pose estimation: ViSP's testPose cases, both solutions of the planar ambiguity, RANSAC, the
//! covariance against Monte Carlo, and tag poses on real images with ground truth.

use crate::common;

use kinesight_camera::Intrinsics;
use kinesight_spatial::{Pose, pose_from_vector, pose_to_vector, theta_u};
use kinesight_vision::pose::{
    RansacSettings, VvsSettings, pose_covariance, project_points, refine_pose_vvs, solve_pnp,
    solve_pnp_ransac, tag_object_points, tag_pose,
};
use kinesight_vision::{Backend, DetectorConfig, PoseError, TagFamily, load_gray, new_detector};
use nalgebra::{Matrix4, Matrix6, Point2, Point3, Rotation3, Translation3, Vector3, Vector6};

use common::floats;

/// ViSP's default camera (`vpCameraParameters()`: px = py = 600, u0 = 192, v0 = 144).
fn visp_default_camera() -> Intrinsics {
    Intrinsics::new(600.0, 600.0, 192.0, 144.0)
}

fn deg(x: f64) -> f64 {
    x.to_radians()
}

fn project(pose: &Pose, pts: &[Point3<f64>], k: &Intrinsics) -> Vec<Point2<f64>> {
    project_points(pose, pts, k).into_iter().map(|p| p.expect("point in front")).collect()
}

/// Largest |component| difference of translation and of theta-u between two poses.
fn pose_diff(a: &Pose, b: &Pose) -> (f64, f64) {
    let (va, vb) = (pose_to_vector(a), pose_to_vector(b));
    let dt = (0..3).map(|i| (va[i] - vb[i]).abs()).fold(0.0, f64::max);
    let dr = (3..6).map(|i| (va[i] - vb[i]).abs()).fold(0.0, f64::max);
    (dt, dr)
}

fn rotation_angle(a: &Pose, b: &Pose) -> f64 {
    theta_u(&(a.rotation.inverse() * b.rotation)).norm()
}

/// A small deterministic noise source (uniform in [-1, 1]).
struct Noise(u64);
impl Noise {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    /// approximately standard normal (sum of 12 uniforms)
    fn gauss(&mut self) -> f64 {
        (0..12).map(|_| 0.5 * (self.next() + 1.0)).sum::<f64>() - 6.0
    }
}

fn visp_planar_case() -> (Pose, Vec<Point3<f64>>) {
    let l = 0.035;
    let truth =
        pose_from_vector(&Vector6::new(-0.01, -0.02, 0.3, deg(20.0), deg(-20.0), deg(10.0)));
    let pts = vec![
        Point3::new(-l, -l, 0.05),
        Point3::new(l, -l, 0.05),
        Point3::new(l, l, 0.05),
        Point3::new(-l, l, 0.05),
    ];
    (truth, pts)
}

fn visp_non_planar_case() -> (Pose, Vec<Point3<f64>>) {
    let l = 0.035;
    let truth = pose_from_vector(&Vector6::new(0.01, 0.02, 0.25, deg(5.0), 0.0, deg(10.0)));
    let pts = vec![
        Point3::new(-l, -l, -0.02),
        Point3::new(l, -l, 0.0),
        Point3::new(l, l, 0.0),
        Point3::new(-2.0 * l, 3.0 * l, 0.0),
        Point3::new(-l, l, 0.01),
        Point3::new(l, l / 2.0, 0.03),
    ];
    (truth, pts)
}

/// ViSP testPose.cpp, planar case (4 points at Z = 0.05) and non-planar case (6 points): the
/// pose within 1 mm and 1e-3 rad per component and a residual below 1 px; with 0.3 px noise,
/// within ViSP's noisy-variant thresholds (5 mm, 1 deg).
#[test]
fn visp_test_pose_cases() {
    let k = visp_default_camera();
    for (name, (truth, pts)) in
        [("planar", visp_planar_case()), ("non-planar", visp_non_planar_case())]
    {
        let img = project(&truth, &pts, &k);
        let sol = solve_pnp(&pts, &img, &k, &VvsSettings::default()).unwrap();
        let (dt, dr) = pose_diff(&sol.camera_from_object, &truth);
        eprintln!(
            "{name}: planar {} dt {dt:.2e} m, dtu {dr:.2e} rad, residual {:.2e} px",
            sol.planar, sol.reprojection_error
        );
        assert_eq!(sol.planar, name == "planar");
        assert!(dt <= 1e-3 && dr <= 1e-3, "{name}: {dt} m, {dr} rad");
        assert!(
            dt <= 1e-9 && dr <= 1e-9,
            "{name}: exact data should give an exact pose: {dt} {dr}"
        );
        assert!(sol.reprojection_error <= 1.0);

        let mut noise = Noise(7);
        let noisy: Vec<_> = img
            .iter()
            .map(|p| Point2::new(p.x + 0.3 * noise.next(), p.y + 0.3 * noise.next()))
            .collect();
        let sol = solve_pnp(&pts, &noisy, &k, &VvsSettings::default()).unwrap();
        let (dt, _) = pose_diff(&sol.camera_from_object, &truth);
        let angle = rotation_angle(&sol.camera_from_object, &truth);
        eprintln!(
            "{name} with 0.3 px noise: dt {dt:.2e} m, rotation error {:.3} deg",
            angle.to_degrees()
        );
        assert!(dt <= 0.005 && angle <= deg(1.0), "{name} noisy: {dt} m, {angle} rad");
        assert!(sol.reprojection_error <= 1.0);
    }
}

/// The two solutions of the planar ambiguity for a tag: the best one is the true pose (exact
/// corners), the second is a distinct local minimum of the reprojection error (VVS does not
/// move it) with a larger error; for a small, distant, nearly fronto-parallel tag with noisy
/// corners the two errors are close (the ambiguity is real).
#[test]
fn tag_pose_returns_both_solutions() {
    let k = Intrinsics::new(800.0, 800.0, 320.0, 240.0);
    let size = 0.1;
    let truth = Pose::from_parts(
        Translation3::new(0.05, -0.03, 0.8),
        Rotation3::from_euler_angles(deg(150.0), deg(20.0), deg(10.0)),
    );
    let obj = tag_object_points(size);
    let img = project(&truth, &obj, &k);
    let corners: [Point2<f64>; 4] = [img[0], img[1], img[2], img[3]];
    let poses = tag_pose(&corners, &k, size, &VvsSettings::default()).unwrap();
    let (dt, dr) = pose_diff(&poses.best.camera_from_object, &truth);
    assert!(dt < 1e-9 && dr < 1e-9, "best: {dt} {dr}");
    assert!(poses.best.reprojection_error < 1e-9);
    let sep = rotation_angle(&poses.best.camera_from_object, &poses.second.camera_from_object);
    eprintln!(
        "tag pose: second solution {:.1} deg away, errors {:.2e} / {:.3} px",
        sep.to_degrees(),
        poses.best.reprojection_error,
        poses.second.reprojection_error
    );
    assert!(sep > deg(5.0), "the second solution is the same pose");
    assert!(poses.second.reprojection_error > 0.1);
    let (again, rep) = refine_pose_vvs(
        &poses.second.camera_from_object,
        &obj,
        &corners,
        &k,
        &VvsSettings::default(),
    )
    .unwrap();
    assert!(rep.converged);
    assert!(
        pose_diff(&again, &poses.second.camera_from_object).0 < 1e-6,
        "the second solution is not a minimum"
    );

    // small, distant, nearly fronto-parallel: ambiguous
    let far = Pose::from_parts(
        Translation3::new(0.0, 0.0, 3.0),
        Rotation3::from_euler_angles(deg(180.0 + 8.0), deg(5.0), 0.0),
    );
    let mut noise = Noise(3);
    let img = project(&far, &obj, &k);
    let corners: [Point2<f64>; 4] = std::array::from_fn(|i| {
        Point2::new(img[i].x + 0.2 * noise.gauss(), img[i].y + 0.2 * noise.gauss())
    });
    let poses = tag_pose(&corners, &k, size, &VvsSettings::default()).unwrap();
    eprintln!(
        "ambiguous tag: errors {:.3} / {:.3} px, ratio {:.2}",
        poses.best.reprojection_error,
        poses.second.reprojection_error,
        poses.ambiguity_ratio()
    );
    assert!(poses.ambiguity_ratio() < 3.0);
    assert!(poses.best.reprojection_error <= poses.second.reprojection_error);

    // bad input
    let bad = [Point2::new(f64::NAN, 0.0); 4];
    assert!(matches!(
        tag_pose(&bad, &k, size, &VvsSettings::default()),
        Err(PoseError::NonFinite(_))
    ));
    assert!(tag_pose(&corners, &k, -1.0, &VvsSettings::default()).is_err());
    let collinear = [
        Point2::new(0.0, 0.0),
        Point2::new(1.0, 1.0),
        Point2::new(2.0, 2.0),
        Point2::new(3.0, 3.0),
    ];
    assert!(matches!(
        tag_pose(&collinear, &k, size, &VvsSettings::default()),
        Err(PoseError::Degenerate(_))
    ));
}

fn cloud(n: usize, noise: &mut Noise) -> Vec<Point3<f64>> {
    (0..n)
        .map(|_| Point3::new(0.2 * noise.next(), 0.15 * noise.next(), 0.1 * noise.next()))
        .collect()
}

/// RANSAC finds the pose among 30% gross outliers (non-planar and planar objects), flags
/// exactly the outliers, and the inlier-only pose is exact; plain solve_pnp is thrown off.
#[test]
fn ransac_rejects_outliers() {
    let k = Intrinsics::new(700.0, 700.0, 320.0, 240.0);
    let truth = pose_from_vector(&Vector6::new(0.02, -0.05, 0.9, 0.3, -0.2, 0.1));
    let mut noise = Noise(11);
    for planar in [false, true] {
        let mut pts = cloud(40, &mut noise);
        if planar {
            for p in &mut pts {
                p.z = 0.0;
            }
        }
        let mut img = project(&truth, &pts, &k);
        let outliers: Vec<usize> = (0..40).filter(|i| i % 3 == 1).collect();
        for &i in &outliers {
            img[i].x += 30.0 + 40.0 * noise.next().abs();
            img[i].y -= 25.0 + 40.0 * noise.next().abs();
        }
        let sol = solve_pnp_ransac(&pts, &img, &k, &RansacSettings::default()).unwrap();
        let expected: Vec<usize> = (0..40).filter(|i| !outliers.contains(i)).collect();
        assert_eq!(sol.inliers, expected, "planar {planar}");
        assert_eq!(sol.planar, planar);
        let (dt, dr) = pose_diff(&sol.camera_from_object, &truth);
        eprintln!(
            "RANSAC planar {planar}: {} inliers, dt {dt:.1e} dtu {dr:.1e}",
            sol.inliers.len()
        );
        assert!(dt < 1e-8 && dr < 1e-8);
        let plain = solve_pnp(&pts, &img, &k, &VvsSettings::default()).unwrap();
        assert!(pose_diff(&plain.camera_from_object, &truth).0 > 1e-3);
    }
    // too few points, or all outliers
    let pts = cloud(5, &mut noise);
    let img = project(&truth, &pts, &k);
    assert!(matches!(
        solve_pnp_ransac(&pts, &img, &k, &RansacSettings::default()),
        Err(PoseError::NotEnoughPoints { .. })
    ));
    let pts = cloud(12, &mut noise);
    let junk: Vec<_> = (0..12)
        .map(|_| Point2::new(320.0 + 300.0 * noise.next(), 240.0 + 200.0 * noise.next()))
        .collect();
    let r = solve_pnp_ransac(
        &pts,
        &junk,
        &k,
        &RansacSettings { min_inliers: Some(10), ..Default::default() },
    );
    assert!(matches!(r, Err(PoseError::NoConsensus { .. })), "{r:?}");
}

/// The covariance `s^2 (J^T J)^-1` predicts the spread of the estimates under pixel noise:
/// Monte Carlo over 400 noisy draws (sigma = 0.5 px, 12 points), the standard deviation of every
/// twist component within 20% of the prediction, and the mean predicted covariance within 20% of
/// the empirical one (Frobenius).
#[test]
fn covariance_matches_monte_carlo() {
    let k = Intrinsics::new(700.0, 700.0, 320.0, 240.0);
    let truth = pose_from_vector(&Vector6::new(0.02, -0.05, 0.7, 0.3, -0.2, 0.1));
    let mut noise = Noise(5);
    let pts = cloud(12, &mut noise);
    let img = project(&truth, &pts, &k);
    let sigma = 0.5;
    let trials = 400;
    let mut errs: Vec<Vector6<f64>> = Vec::new();
    let mut predicted = Matrix6::zeros();
    for _ in 0..trials {
        let noisy: Vec<_> = img
            .iter()
            .map(|p| Point2::new(p.x + sigma * noise.gauss(), p.y + sigma * noise.gauss()))
            .collect();
        let sol = solve_pnp(&pts, &noisy, &k, &VvsSettings::default()).unwrap();
        // the twist v with truth = exp(v)^-1 estimate, i.e. exp(v) = estimate truth^-1
        let d = sol.camera_from_object * truth.inverse();
        errs.push(kinesight_spatial::log_se3(&d));
        predicted += sol.covariance;
    }
    predicted /= trials as f64;
    let mut empirical = Matrix6::zeros();
    for e in &errs {
        empirical += e * e.transpose();
    }
    empirical /= trials as f64;
    // the noise-free prediction with the true sigma
    let exact = pose_covariance(&truth, &pts, &img, &k);
    assert!(exact.is_ok());
    for i in 0..6 {
        let r = (empirical[(i, i)] / predicted[(i, i)]).sqrt();
        eprintln!("twist component {i}: empirical/predicted std {r:.3}");
        assert!((0.8..1.2).contains(&r), "component {i}: ratio {r}");
    }
    let rel = (empirical - predicted).norm() / predicted.norm();
    eprintln!("covariance relative difference {rel:.3}");
    assert!(rel < 0.2);
}

fn read_matrix4(path: &std::path::Path) -> Pose {
    let f = floats(&std::fs::read_to_string(path).unwrap());
    assert_eq!(f.len(), 16, "{}", path.display());
    let m = Matrix4::from_row_slice(&f);
    let r = Rotation3::from_matrix(&m.fixed_view::<3, 3>(0, 0).into_owned());
    Pose::from_parts(Translation3::from(Vector3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)])), r)
}

/// ViSP's benchmark poses (catchAprilTag.cpp): for each of the 8 families and 5 tags, the RMS
/// over the 3 components of the translation error and of the theta-u error of the best tag pose
/// below ViSP's per-tag thresholds ({0.025, 0.09, 0.05, 0.13, 0.09} m, {0.04, 0.075, 0.07, 0.18,
/// 0.13} rad for ids 0..4), for both backends.
#[test]
fn visp_benchmark_poses() {
    let dir = require_testdata!("visp-images-apriltag");
    let bench = dir.join("AprilTag/benchmark/640x480");
    let k = Intrinsics::new(700.0, 700.0, 320.0, 240.0);
    let tol_t = [0.025, 0.09, 0.05, 0.13, 0.09];
    let tol_r = [0.04, 0.075, 0.07, 0.18, 0.13];
    let truth: Vec<Pose> =
        (0..5).map(|i| read_matrix4(&bench.join(format!("cMo_{i}.txt")))).collect();
    let families = [
        ("tag16_05", TagFamily::Tag16h5, 6.0 / 8.0),
        ("tag21_07", TagFamily::TagCircle21h7, 5.0 / 9.0),
        ("tag25_09", TagFamily::Tag25h9, 7.0 / 9.0),
        ("tag36_11", TagFamily::Tag36h11, 8.0 / 10.0),
        ("tag41_12", TagFamily::TagStandard41h12, 5.0 / 9.0),
        ("tag48_12", TagFamily::TagCustom48h12, 6.0 / 10.0),
        ("tag49_12", TagFamily::TagCircle49h12, 5.0 / 11.0),
        ("tag52_13", TagFamily::TagStandard52h13, 6.0 / 10.0),
    ];
    for backend in [Backend::C, Backend::Kornia] {
        let (mut worst_t, mut worst_r) = (0.0f64, 0.0f64);
        for (stem, family, scale) in families {
            let img = load_gray(bench.join(format!("{stem}_640x480.png"))).unwrap();
            let cfg = DetectorConfig { decimation: 1.0, ..DetectorConfig::for_family(family) };
            let dets = new_detector(backend, cfg).unwrap().detect(&img).unwrap();
            for d in &dets {
                let id = d.id as usize;
                let size = if id <= 2 { 0.25 } else { 0.125 } * scale;
                let poses = tag_pose(&d.corners, &k, size, &VvsSettings::default()).unwrap();
                let (v, vt) =
                    (pose_to_vector(&poses.best.camera_from_object), pose_to_vector(&truth[id]));
                let rms_t = ((0..3).map(|i| (v[i] - vt[i]).powi(2)).sum::<f64>() / 3.0).sqrt();
                let rms_r = ((3..6).map(|i| (v[i] - vt[i]).powi(2)).sum::<f64>() / 3.0).sqrt();
                worst_t = worst_t.max(rms_t / tol_t[id]);
                worst_r = worst_r.max(rms_r / tol_r[id]);
                assert!(rms_t < tol_t[id], "{backend} {family} id {id}: translation RMS {rms_t}");
                assert!(rms_r < tol_r[id], "{backend} {family} id {id}: theta-u RMS {rms_r}");
            }
            assert_eq!(dets.len(), 5);
        }
        eprintln!(
            "{backend}: worst error / threshold over 40 tags: translation {worst_t:.2}, theta-u {worst_r:.2}"
        );
    }
}

/// ViSP's AprilTag regression (AprilTag.png, 12 tags of 0.053 m): the best tag pose of each
/// within 0.005 of ground_truth_pose.txt on every translation and theta-u component with the C
/// backend (ViSP's own detector; measured worst 0.0047). kornia's corners (up to 0.28 px from
/// the C library's) give up to 0.006 on these 70-px tags: checked at 0.01.
#[test]
fn visp_apriltag_png_poses() {
    let dir = require_testdata!("visp-images-apriltag");
    let k = Intrinsics::new(615.1674805, 615.1675415, 312.1889954, 243.4373779);
    let text = std::fs::read_to_string(dir.join("AprilTag/ground_truth_pose.txt")).unwrap();
    let mut truth = std::collections::BTreeMap::new();
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    while let Some(head) = lines.next() {
        let id: u32 = head.rsplit('_').next().unwrap().trim().parse().unwrap();
        let f = floats(lines.next().unwrap());
        truth.insert(id, Vector6::from_column_slice(&f));
    }
    assert_eq!(truth.len(), 12);
    let img = load_gray(dir.join("AprilTag/AprilTag.png")).unwrap();
    for (backend, tol) in [(Backend::C, 0.005), (Backend::Kornia, 0.01)] {
        let cfg = DetectorConfig { decimation: 1.0, ..Default::default() };
        let dets = new_detector(backend, cfg).unwrap().detect(&img).unwrap();
        assert_eq!(dets.len(), 12);
        let mut worst = 0.0f64;
        for d in &dets {
            let poses = tag_pose(&d.corners, &k, 0.053, &VvsSettings::default()).unwrap();
            let v = pose_to_vector(&poses.best.camera_from_object);
            let t = truth[&d.id];
            let err = (0..6).map(|i| (v[i] - t[i]).abs()).fold(0.0, f64::max);
            worst = worst.max(err);
            assert!(err <= tol, "{backend} id {}: pose {v:?} vs {t:?}", d.id);
        }
        eprintln!("{backend} AprilTag.png: worst pose component error {worst:.5}");
    }
}

/// VVS from a perturbed start converges to the exact pose in a few iterations; mismatched or
/// too few points are errors.
#[test]
fn vvs_converges_and_refuses_bad_input() {
    let k = Intrinsics::new(600.0, 610.0, 300.0, 250.0);
    let truth = pose_from_vector(&Vector6::new(0.1, 0.05, 1.2, -0.4, 0.3, 2.0));
    let mut noise = Noise(9);
    let pts = cloud(8, &mut noise);
    let img = project(&truth, &pts, &k);
    let start =
        kinesight_spatial::exp_se3(&Vector6::new(0.03, -0.02, 0.05, 0.05, -0.04, 0.03), 1.0)
            * truth;
    let (pose, rep) = refine_pose_vvs(&start, &pts, &img, &k, &VvsSettings::default()).unwrap();
    eprintln!("VVS: {} iterations, rms {:.1e}", rep.iterations, rep.rms_error);
    assert!(rep.converged && rep.iterations <= 10);
    assert!(pose_diff(&pose, &truth).0 < 1e-10);
    assert!(matches!(
        refine_pose_vvs(&start, &pts[..2], &img[..2], &k, &VvsSettings::default()),
        Err(PoseError::NotEnoughPoints { .. })
    ));
    assert!(matches!(
        refine_pose_vvs(&start, &pts, &img[..3], &k, &VvsSettings::default()),
        Err(PoseError::LengthMismatch { .. })
    ));
    let behind = Pose::from_parts(Translation3::new(0.0, 0.0, -2.0), Rotation3::identity());
    assert!(refine_pose_vvs(&behind, &pts, &img, &k, &VvsSettings::default()).is_err());
}
