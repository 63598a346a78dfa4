//! The control laws on the digest's substitute scenario (ch. 6 digest A.15: ViSP's 4-point
//! tutorial set-up, lambda = 0.5, dt = 0.04): first commands of the eight laws, the generic task
//! against the closed forms, decay ratios after 100 iterations, the exact theta decay of PBVS
//! and the straight-line properties.

use kinesight_servo::feature::model::Line3d;
use kinesight_servo::feature::{
    DepthFeature, ImagePoint, LineFeature, Point3dFeature, RotationKind, Selection, ThetaUFeature,
    TranslationFeature, TranslationKind,
};
use kinesight_servo::{ControlMode, FreeFlyingCamera, Gain, InteractionChoice, ServoTask, laws};
use kinesight_spatial::{Pose, Twist, pose_from_translation_theta_u, theta_u};
use nalgebra::{DMatrix, DVector, Vector3};

const LAMBDA: f64 = 0.5;

fn deg(v: [f64; 3]) -> Vector3<f64> {
    Vector3::new(v[0].to_radians(), v[1].to_radians(), v[2].to_radians())
}

fn initial() -> Pose {
    pose_from_translation_theta_u(Vector3::new(0.15, -0.1, 1.0), deg([10.0, -10.0, 50.0]))
}

fn desired() -> Pose {
    pose_from_translation_theta_u(Vector3::new(0.0, 0.0, 0.75), Vector3::zeros())
}

fn points() -> [Vector3<f64>; 4] {
    [
        Vector3::new(-0.1, -0.1, 0.0),
        Vector3::new(0.1, -0.1, 0.0),
        Vector3::new(0.1, 0.1, 0.0),
        Vector3::new(-0.1, 0.1, 0.0),
    ]
}

fn assert_twist(got: &[f64], want: [f64; 6], tol: f64, what: &str) {
    for k in 0..6 {
        assert!(
            (got[k] - want[k]).abs() < tol,
            "{what}: component {k}: {} vs {} (all {got:?})",
            got[k],
            want[k]
        );
    }
}

/// The task of a law, with its feature builder.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Law {
    PbvsObject,
    PbvsDesired,
    Malis,
    Chaumette,
    Ibvs(InteractionChoice),
    Lines,
}

fn lines3d() -> Vec<Line3d> {
    let p = points();
    (0..4).map(|i| Line3d::new(p[i], p[(i + 1) % 4] - p[i]).unwrap()).collect()
}

fn build_task(law: Law, c_m_o: &Pose) -> ServoTask {
    let mut task = ServoTask::new(ControlMode::EyeInHandCamera);
    task.set_gain(Gain::constant(LAMBDA).unwrap());
    task.set_interaction(InteractionChoice::Current);
    update(law, &mut task, c_m_o, true);
    task
}

fn features(
    law: Law,
    c_m_o: &Pose,
) -> Vec<(kinesight_servo::VisualFeature, kinesight_servo::VisualFeature, Selection)> {
    let d = desired();
    let o = Vector3::zeros();
    let all = Selection::ALL;
    match law {
        Law::PbvsObject => vec![
            (
                Point3dFeature::from_model(c_m_o, &o).unwrap().into(),
                Point3dFeature::from_model(&d, &o).unwrap().into(),
                all,
            ),
            (
                ThetaUFeature::from_model(RotationKind::DesiredFromCurrent, c_m_o, &d)
                    .unwrap()
                    .into(),
                ThetaUFeature::zero(RotationKind::DesiredFromCurrent).into(),
                all,
            ),
        ],
        Law::PbvsDesired => vec![
            (
                TranslationFeature::from_model(TranslationKind::DesiredFromCurrent, c_m_o, &d)
                    .unwrap()
                    .into(),
                TranslationFeature::zero(TranslationKind::DesiredFromCurrent).into(),
                all,
            ),
            (
                ThetaUFeature::from_model(RotationKind::DesiredFromCurrent, c_m_o, &d)
                    .unwrap()
                    .into(),
                ThetaUFeature::zero(RotationKind::DesiredFromCurrent).into(),
                all,
            ),
        ],
        Law::Malis => {
            let pd = ImagePoint::from_model(&d, &o).unwrap();
            vec![
                (ImagePoint::from_model(c_m_o, &o).unwrap().into(), pd.into(), all),
                (
                    DepthFeature::from_model(c_m_o, &o, pd.z).unwrap().into(),
                    DepthFeature::desired(pd.x, pd.y, pd.z).unwrap().into(),
                    all,
                ),
                (
                    ThetaUFeature::from_model(RotationKind::DesiredFromCurrent, c_m_o, &d)
                        .unwrap()
                        .into(),
                    ThetaUFeature::zero(RotationKind::DesiredFromCurrent).into(),
                    all,
                ),
            ]
        }
        Law::Chaumette => vec![
            (
                TranslationFeature::from_model(TranslationKind::DesiredFromCurrent, c_m_o, &d)
                    .unwrap()
                    .into(),
                TranslationFeature::zero(TranslationKind::DesiredFromCurrent).into(),
                all,
            ),
            (
                ImagePoint::from_model(c_m_o, &o).unwrap().into(),
                ImagePoint::from_model(&d, &o).unwrap().into(),
                all,
            ),
            (
                ThetaUFeature::from_model(RotationKind::DesiredFromCurrent, c_m_o, &d)
                    .unwrap()
                    .into(),
                ThetaUFeature::zero(RotationKind::DesiredFromCurrent).into(),
                Selection::only(2),
            ),
        ],
        Law::Ibvs(_) => points()
            .iter()
            .map(|p| {
                (
                    ImagePoint::from_model(c_m_o, p).unwrap().into(),
                    ImagePoint::from_model(&d, p).unwrap().into(),
                    all,
                )
            })
            .collect(),
        Law::Lines => lines3d()
            .iter()
            .map(|l| {
                (
                    LineFeature::from_model(c_m_o, l).unwrap().into(),
                    LineFeature::from_model(&d, l).unwrap().into(),
                    all,
                )
            })
            .collect(),
    }
}

fn update(law: Law, task: &mut ServoTask, c_m_o: &Pose, first: bool) {
    let fs = features(law, c_m_o);
    if first {
        for (c, d, s) in fs {
            task.add_feature(c, d, s).unwrap();
        }
        task.set_interaction(match law {
            Law::Ibvs(choice) => choice,
            Law::Lines => InteractionChoice::Desired,
            _ => InteractionChoice::Current,
        });
    } else {
        for (i, (c, _, _)) in fs.into_iter().enumerate() {
            task.set_current(kinesight_servo::FeatureId(i), c).unwrap();
        }
    }
}

fn closed_form(law: Law, c_m_o: &Pose) -> Option<Twist> {
    let d = desired();
    let o = Vector3::zeros();
    match law {
        Law::PbvsObject => Some(laws::pbvs_object_point(c_m_o, &d, &o, LAMBDA).unwrap()),
        Law::PbvsDesired => {
            Some(laws::pbvs_desired_from_camera(&(d * c_m_o.inverse()), LAMBDA).unwrap())
        }
        Law::Malis => {
            let p = ImagePoint::from_model(c_m_o, &o).unwrap();
            let pd = ImagePoint::from_model(&d, &o).unwrap();
            let tu = theta_u(&(d * c_m_o.inverse()).rotation);
            Some(laws::two_half_d_malis(p.x, p.y, p.z, pd.x, pd.y, pd.z, &tu, LAMBDA).unwrap())
        }
        Law::Chaumette => {
            let p = ImagePoint::from_model(c_m_o, &o).unwrap();
            let pd = ImagePoint::from_model(&d, &o).unwrap();
            Some(
                laws::two_half_d_chaumette(
                    &(d * c_m_o.inverse()),
                    p.x,
                    p.y,
                    p.z,
                    pd.x,
                    pd.y,
                    LAMBDA,
                )
                .unwrap(),
            )
        }
        _ => None,
    }
}

const ALL_LAWS: [Law; 8] = [
    Law::PbvsObject,
    Law::PbvsDesired,
    Law::Malis,
    Law::Chaumette,
    Law::Ibvs(InteractionChoice::Desired),
    Law::Ibvs(InteractionChoice::Current),
    Law::Ibvs(InteractionChoice::Mean),
    Law::Lines,
];

#[test]
fn initial_state_matches_the_digest() {
    let c = initial();
    let m = c.to_homogeneous();
    let want = [
        [0.63040567, -0.77208087, -0.08049731, 0.15],
        [0.74365054, 0.63040567, -0.22264897, -0.10],
        [0.22264897, 0.08049731, 0.97156967, 1.00],
    ];
    for r in 0..3 {
        for k in 0..4 {
            assert!((m[(r, k)] - want[r][k]).abs() < 1e-8);
        }
    }
    let depths = [0.96969, 1.01422, 1.03031, 0.98578];
    let xy = [(0.16930, -0.24483), (0.28618, -0.08743), (0.13184, 0.03631), (0.00989, -0.11293)];
    for (i, p) in points().iter().enumerate() {
        let f = ImagePoint::from_model(&c, p).unwrap();
        assert!(
            (f.z - depths[i]).abs() < 1e-5
                && (f.x - xy[i].0).abs() < 1e-5
                && (f.y - xy[i].1).abs() < 1e-5
        );
    }
    let cd_m_c = desired() * c.inverse();
    let t = cd_m_c.translation.vector;
    let tu = theta_u(&cd_m_c.rotation);
    assert_twist(
        &[t.x, t.y, t.z, tu.x, tu.y, tu.z],
        [-0.24284477, 0.09835539, -0.23175997, -0.17453293, 0.17453293, -0.87266463],
        1e-8,
        "c*Mc",
    );
}

#[test]
fn first_commands_of_the_eight_laws() {
    let table: [(Law, [f64; 6]); 8] = [
        (
            Law::PbvsObject,
            [0.11863323, -0.02818338, 0.12063668, 0.08726646, -0.08726646, 0.43633231],
        ),
        (
            Law::PbvsDesired,
            [0.10518649, 0.03349336, 0.13566137, 0.08726646, -0.08726646, 0.43633231],
        ),
        (Law::Malis, [0.14020939, -0.04256749, 0.13947771, 0.08726646, -0.08726646, 0.43633231]),
        (Law::Chaumette, [0.10518649, 0.03349336, 0.13566137, 0.16304103, -0.05555208, 0.44519105]),
        (
            Law::Ibvs(InteractionChoice::Desired),
            [0.09978442, -0.06550805, 0.20116637, -0.03560056, -0.05737487, 0.29080412],
        ),
        (
            Law::Ibvs(InteractionChoice::Current),
            [0.01003309, -0.04475670, -0.06391671, 0.07512369, 0.00116386, 0.51585369],
        ),
        (
            Law::Ibvs(InteractionChoice::Mean),
            [0.18908099, 0.00235142, 0.13424640, 0.09401709, -0.15595807, 0.45171922],
        ),
        (Law::Lines, [0.07198315, -0.04555357, 0.09778612, 0.02899663, -0.08691039, 0.44904083]),
    ];
    let c = initial();
    for (law, want) in table {
        let mut task = build_task(law, &c);
        let v = task.compute_control_law().unwrap().clone();
        assert_twist(v.as_slice(), want, 1e-7, &format!("{law:?} (task)"));
        if let Some(cf) = closed_form(law, &c) {
            assert_twist(cf.as_slice(), want, 1e-7, &format!("{law:?} (closed form)"));
            // the closed form is the exact inverse of the task's L
            assert_twist(
                cf.as_slice(),
                [v[0], v[1], v[2], v[3], v[4], v[5]],
                1e-12,
                &format!("{law:?} closed form vs task"),
            );
        }
        if let Law::Ibvs(_) = law {
            let e0 = [
                0.30263311,
                -0.11149414,
                0.15284722,
                0.04590069,
                -0.00149741,
                -0.09702829,
                0.14322529,
                -0.24626314,
            ];
            for (k, e) in e0.iter().enumerate() {
                assert!((task.error()[k] - e).abs() < 1e-7);
            }
        }
    }
    // lines: the desired (rho, theta) of the digest (after alignment)
    let mut task = build_task(Law::Lines, &c);
    task.compute_control_law().unwrap();
    let want = [
        (-0.133333, std::f64::consts::FRAC_PI_2),
        (-0.133333, std::f64::consts::PI),
        (-0.133333, -std::f64::consts::FRAC_PI_2),
        (-0.133333, 0.0),
    ];
    let sd = task.desired_features();
    for (i, (r, t)) in want.iter().enumerate() {
        let (rho, th) = (sd[2 * i], sd[2 * i + 1]);
        let same = ((rho - r).abs() < 1e-5
            && kinesight_servo::feature::wrap_angle(th - t).abs() < 1e-9)
            || ((rho + r).abs() < 1e-5
                && kinesight_servo::feature::wrap_angle(th - t - std::f64::consts::PI).abs()
                    < 1e-9);
        assert!(same, "line {i}: ({rho}, {th}) vs ({r}, {t})");
    }
}

#[test]
fn desired_interaction_matrix_of_the_square() {
    let task_c = initial();
    let mut task = build_task(Law::Ibvs(InteractionChoice::Desired), &task_c);
    task.compute_control_law().unwrap();
    let l = task.interaction_matrix();
    let a = 0.13333333333333333;
    let want0 = [-1.3333333333, 0.0, -0.1777777778, 0.0177777778, -1.0177777778, -a];
    let want1 = [0.0, -1.3333333333, -0.1777777778, 1.0177777778, -0.0177777778, a];
    for k in 0..6 {
        assert!((l[(0, k)] - want0[k]).abs() < 1e-9 && (l[(1, k)] - want1[k]).abs() < 1e-9);
    }
    let lp = task.task_jacobian_inverse();
    let allowed = [0.1875, 10.734375, 0.703125, 14.0625, 0.9375, 0.0];
    for x in lp.iter() {
        assert!(
            allowed.iter().any(|&v| (x.abs() - v).abs() < 1e-9),
            "unexpected pseudo-inverse entry {x}"
        );
    }
}

/// Runs a law for `steps` iterations of `dt`; returns the error norms and, per step, the camera
/// origin in the desired frame and the image of the object origin.
type Trajectory = (Vec<f64>, Vec<Vector3<f64>>, Vec<(f64, f64)>);

fn simulate(law: Law, steps: usize, dt: f64) -> Trajectory {
    let mut cam = FreeFlyingCamera::new(Pose::identity());
    cam.dt = dt;
    let w_m_o = initial();
    let mut task = build_task(law, &w_m_o);
    let (mut norms, mut path, mut image) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..steps {
        let c_m_o = cam.world_from_camera.inverse() * w_m_o;
        if k > 0 {
            update(law, &mut task, &c_m_o, false);
        }
        let v = task.compute_control_law().unwrap();
        let v = Twist::from_column_slice(v.as_slice());
        norms.push(task.diagnostics().error_norm);
        path.push((desired() * c_m_o.inverse()).translation.vector);
        let o = ImagePoint::from_model(&c_m_o, &Vector3::zeros()).unwrap();
        image.push((o.x, o.y));
        let applied = cam.apply(&v).unwrap();
        assert_eq!(applied, v, "no saturation in this scenario");
    }
    (norms, path, image)
}

#[test]
fn decay_ratios_after_100_iterations_and_convergence() {
    let table: [(Law, f64); 8] = [
        (Law::PbvsObject, 0.13262),
        (Law::PbvsDesired, 0.13262),
        (Law::Malis, 0.13257),
        (Law::Chaumette, 0.13259),
        (Law::Ibvs(InteractionChoice::Desired), 0.19954),
        (Law::Ibvs(InteractionChoice::Current), 0.13208),
        (Law::Ibvs(InteractionChoice::Mean), 0.16471),
        (Law::Lines, 0.12847),
    ];
    for (law, want) in table {
        let (norms, _, _) = simulate(law, 501, 0.04);
        let ratio = norms[100] / norms[0];
        assert!((ratio - want).abs() < 1e-5, "{law:?}: ||e_100|| / ||e_0|| = {ratio:.6} vs {want}");
        assert!(norms[500] < 1e-4 * norms[0], "{law:?} did not converge: {:e}", norms[500]);
    }
    assert!(ALL_LAWS.len() == table.len());
}

#[test]
fn pbvs_theta_decays_exactly_geometrically() {
    for law in [Law::PbvsObject, Law::PbvsDesired] {
        let mut cam = FreeFlyingCamera::new(Pose::identity());
        let w_m_o = initial();
        let theta0 = theta_u(&(desired() * w_m_o.inverse()).rotation).norm();
        let mut task = build_task(law, &w_m_o);
        for k in 0..200 {
            let c_m_o = cam.world_from_camera.inverse() * w_m_o;
            let theta = theta_u(&(desired() * c_m_o.inverse()).rotation).norm();
            let want = theta0 * (1.0 - LAMBDA * 0.04f64).powi(k);
            assert!((theta - want).abs() < 1e-12, "{law:?} k = {k}: {theta} vs {want}");
            if k > 0 {
                update(law, &mut task, &c_m_o, false);
            }
            let v = task.compute_control_law().unwrap();
            cam.apply(&Twist::from_column_slice(v.as_slice())).unwrap();
        }
    }
}

#[test]
fn chaumette_theta_u_z_decays_like_the_corrected_sign_predicts() {
    // digest A.7.2: with the corrected L_omega, theta u_z of [6.75] decays as (1 - lambda dt)^k
    let mut cam = FreeFlyingCamera::new(Pose::identity());
    let w_m_o = initial();
    let tuz = |c: &Pose| theta_u(&(desired() * c.inverse()).rotation).z;
    let z0 = tuz(&w_m_o);
    let mut task = build_task(Law::Chaumette, &w_m_o);
    for k in 0..=100 {
        let c_m_o = cam.world_from_camera.inverse() * w_m_o;
        let r = tuz(&c_m_o) / z0;
        for (kk, want) in [(10, 0.8171), (50, 0.3642), (100, 0.1326)] {
            if k == kk {
                assert!((r - want).abs() < 1e-4, "k = {k}: {r} vs {want}");
            }
        }
        if k > 0 {
            update(Law::Chaumette, &mut task, &c_m_o, false);
        }
        let v = task.compute_control_law().unwrap();
        cam.apply(&Twist::from_column_slice(v.as_slice())).unwrap();
    }
}

fn max_chord_deviation_3d(path: &[Vector3<f64>]) -> (f64, f64) {
    let (a, b) = (path[0], *path.last().unwrap());
    let d = (b - a).normalize();
    let dev = path.iter().map(|p| ((p - a) - d * d.dot(&(p - a))).norm()).fold(0.0, f64::max);
    let len = path.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    (dev, len)
}

fn max_chord_deviation_2d(path: &[(f64, f64)]) -> f64 {
    let v: Vec<Vector3<f64>> = path.iter().map(|&(x, y)| Vector3::new(x, y, 0.0)).collect();
    max_chord_deviation_3d(&v).0
}

#[test]
fn straight_line_properties() {
    // digest A.15: dt = 0.002, 3000 steps
    let (_, path, image_pbvs_o) = simulate(Law::PbvsObject, 3000, 0.002);
    let _ = path;
    let (_, cam_path, _) = simulate(Law::PbvsDesired, 3000, 0.002);
    let (dev, len) = max_chord_deviation_3d(&cam_path);
    assert!(dev < 2.5e-5, "PBVS (c*t_c, theta-u): camera path deviates {dev:e} from its chord");
    assert!((len - 0.3324).abs() < 5e-4, "path length {len}");
    let (_, cam_path_76, image_76) = simulate(Law::Chaumette, 3000, 0.002);
    let (dev76, _) = max_chord_deviation_3d(&cam_path_76);
    assert!(dev76 < 2.5e-5, "[6.76] camera path deviation {dev76:e}");
    let d_o = max_chord_deviation_2d(&image_pbvs_o);
    assert!(d_o < 2e-5, "PBVS (c_t_o, theta-u): image of O deviates {d_o:e}");
    let (_, _, image_74) = simulate(Law::Malis, 3000, 0.002);
    let d74 = max_chord_deviation_2d(&image_74);
    assert!(d74 < 2e-5, "[6.74] image of O deviation {d74:e}");
    let d76 = max_chord_deviation_2d(&image_76);
    assert!(d76 < 2e-5, "[6.76] image of O deviation {d76:e}");
    let (_, _, image_ibvs) = simulate(Law::Ibvs(InteractionChoice::Current), 3000, 0.002);
    let di = max_chord_deviation_2d(&image_ibvs);
    assert!(di > 1e-4, "IBVS image of O is not a straight line: {di:e}");
    eprintln!(
        "chord deviations: PBVS cdMc {dev:.2e} (len {len:.4}), [6.76] {dev76:.2e}; image: PBVS cMo {d_o:.2e}, [6.74] {d74:.2e}, [6.76] {d76:.2e}, IBVS {di:.2e}"
    );
}

#[test]
fn eye_in_hand_joint_space_equals_camera_space_through_cve_and_eje() {
    // [6.5]: with cVe = twist_transform(camera_from_ee) and eJe = the robot Jacobian, the
    // joint command q' satisfies cVe eJe q' = v when J is invertible
    let c = initial();
    let mut cam_task = build_task(Law::Ibvs(InteractionChoice::Current), &c);
    let v = cam_task.compute_control_law().unwrap().clone();
    let mut joint_task = ServoTask::new(ControlMode::EyeInHandJoint);
    joint_task.set_gain(Gain::constant(LAMBDA).unwrap());
    for (cf, d, s) in features(Law::Ibvs(InteractionChoice::Current), &c) {
        joint_task.add_feature(cf, d, s).unwrap();
    }
    joint_task.set_interaction(InteractionChoice::Current);
    let ee_from_camera = pose_from_translation_theta_u(
        Vector3::new(0.02, -0.01, 0.05),
        Vector3::new(0.1, 0.2, -0.3),
    );
    let cve = kinesight_spatial::twist_transform(&ee_from_camera.inverse());
    let eje = DMatrix::from_fn(6, 6, |i, j| {
        if i == j { 1.0 + 0.1 * i as f64 } else { 0.05 * (i as f64 - j as f64) }
    });
    joint_task.set_camera_from_ee(cve);
    joint_task.set_ee_jacobian(&eje).unwrap();
    let qd = joint_task.compute_control_law().unwrap().clone();
    let m = DMatrix::from_fn(6, 6, |i, j| cve[(i, j)]) * &eje;
    let v2: DVector<f64> = &m * &qd;
    assert!((v2 - v).norm() < 1e-12);
}
