//! Singular configurations are detected and reported (rank drop), undefined features are
//! errors, and no command is ever NaN. Also the L_omega identities and the virtual-link classes.

use kinesight_servo::feature::model::Sphere3d;
use kinesight_servo::feature::{
    EllipseFeature, GenericFeature, ImageMoments, ImagePoint, LineFeature, MomentFeature,
    MomentKind, PolarPoint, RotationKind, ThetaUFeature,
};
use kinesight_servo::{ControlMode, Gain, InteractionChoice, Selection, ServoError, ServoTask};
use kinesight_spatial::{Pose, exp_so3, l_omega, l_omega_inverse};
use nalgebra::{DMatrix, Matrix3, Translation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A task on three points seen from `camera_in_object` (camera axes parallel to the object's,
/// looking along +z), desired slightly shifted; returns the task after one law.
fn three_points(points: &[Vector3<f64>; 3], camera_in_object: Vector3<f64>) -> ServoTask {
    let c_m_o =
        Pose::from_parts(Translation3::from(-camera_in_object), nalgebra::Rotation3::identity());
    let mut task = ServoTask::new(ControlMode::EyeInHandCamera);
    task.set_interaction(InteractionChoice::Current);
    task.set_gain(Gain::constant(0.5).unwrap());
    for p in points {
        let f = ImagePoint::from_model(&c_m_o, p).unwrap();
        let d = ImagePoint::new(f.x + 0.01, f.y - 0.02, f.z).unwrap();
        task.add_feature(f, d, Selection::ALL).unwrap();
    }
    let v = task.compute_control_law().unwrap();
    assert!(v.iter().all(|x| x.is_finite()), "the command is finite: {v}");
    task
}

#[test]
fn three_aligned_points_drop_the_rank() {
    let pts = [
        Vector3::new(-0.1, 0.02, 0.0),
        Vector3::new(0.0, 0.02, 0.0),
        Vector3::new(0.15, 0.02, 0.0),
    ];
    let task = three_points(&pts, Vector3::new(0.05, -0.03, -1.0));
    let d = task.diagnostics();
    let s = &d.singular_values;
    assert!(s[5] < 1e-14 * s[0], "smallest singular value {:e}", s[5] / s[0]);
    assert_eq!(d.rank, 5);
    assert!(d.rank_deficient);
    assert!(d.condition_number > 1e13);
    assert_eq!(d.kernel_dim, 1);
}

#[test]
fn camera_on_the_circumcircle_cylinder_drops_the_rank() {
    // [MIC 93]: C on the cylinder whose base is the circumcircle of the three points
    let r = 0.1;
    let pts = [0.0f64, 2.1, 4.0].map(|a| Vector3::new(r * a.cos(), r * a.sin(), 0.0));
    let psi = 1.0f64;
    let on = three_points(&pts, Vector3::new(r * psi.cos(), r * psi.sin(), -1.0));
    let s = &on.diagnostics().singular_values;
    assert!(s[5] < 1e-13 * s[0], "on the cylinder: {:e}", s[5] / s[0]);
    assert_eq!(on.diagnostics().rank, 5);
    assert!(on.diagnostics().rank_deficient);
    // generic position (on the axis of the circle): well conditioned
    let generic = three_points(&pts, Vector3::new(0.0, 0.0, -1.0));
    let g = &generic.diagnostics().singular_values;
    assert!(g[5] > 1e-3 && g[5] / g[0] > 1e-3, "generic smallest singular value {}", g[5]);
    assert_eq!(generic.diagnostics().rank, 6);
    assert!(!generic.diagnostics().rank_deficient);
}

#[test]
fn undefined_features_are_errors_not_nan() {
    assert!(matches!(ImagePoint::new(f64::NAN, 0.0, 1.0), Err(ServoError::NonFinite { .. })));
    assert!(matches!(ImagePoint::new(0.1, 0.0, 0.0), Err(ServoError::NotInFront { .. })));
    assert!(matches!(ImagePoint::new(0.1, 0.0, -1.0), Err(ServoError::NotInFront { .. })));
    assert!(matches!(
        PolarPoint::from_cartesian(0.0, 0.0, 1.0),
        Err(ServoError::Degenerate { .. })
    ));
    assert!(matches!(
        LineFeature::from_camera_line(&Vector3::new(0.0, 0.0, 1.0), &Vector3::new(0.0, 0.0, 1.0)),
        Err(ServoError::Degenerate { .. })
    ));
    // alpha of a square (mu20 = mu02, mu11 = 0) [6.39]
    let square =
        ImageMoments::from_polygon(&[(-0.1, -0.1), (0.1, -0.1), (0.1, 0.1), (-0.1, 0.1)], 3)
            .unwrap();
    assert!(matches!(
        MomentFeature::new(MomentKind::Orientation, square, [0.0, 0.0, 1.0]),
        Err(ServoError::Degenerate { .. })
    ));
    // a rectangle is fine
    let rect = ImageMoments::from_polygon(&[(-0.2, -0.1), (0.2, -0.1), (0.2, 0.1), (-0.2, 0.1)], 3)
        .unwrap();
    assert!(MomentFeature::new(MomentKind::Orientation, rect, [0.0, 0.0, 1.0]).is_ok());
    // the camera inside a sphere
    let inside =
        Pose::from_parts(Translation3::new(0.0, 0.0, 0.05), nalgebra::Rotation3::identity());
    assert!(
        EllipseFeature::from_sphere(&inside, &Sphere3d { center: Vector3::zeros(), radius: 0.1 })
            .is_err()
    );
    // not enough moment orders for the interaction matrix
    let low = ImageMoments::from_polygon(&[(-0.2, -0.1), (0.2, -0.1), (0.2, 0.1)], 2).unwrap();
    assert!(MomentFeature::new(MomentKind::Centred { i: 2, j: 0 }, low, [0.0, 0.0, 1.0]).is_err());
    assert!(GenericFeature::with(&[f64::NAN], &[[0.0; 6]]).is_err());
}

#[test]
fn non_finite_matrices_are_errors() {
    let mut task = ServoTask::new(ControlMode::EyeInHandJoint);
    let p = ImagePoint::new(0.1, 0.2, 1.0).unwrap();
    task.add_feature(p, ImagePoint::new(0.0, 0.0, 1.0).unwrap(), Selection::ALL).unwrap();
    assert!(matches!(task.compute_control_law(), Err(ServoError::Missing { .. })));
    task.set_camera_from_ee(nalgebra::Matrix6::identity());
    let mut j = DMatrix::identity(6, 6);
    j[(2, 3)] = f64::INFINITY;
    task.set_ee_jacobian(&j).unwrap();
    assert!(matches!(task.compute_control_law(), Err(ServoError::NonFinite { .. })));
    let mut user = ServoTask::new(ControlMode::EyeInHandCamera);
    user.add_feature(p, p, Selection::ALL).unwrap();
    user.set_interaction(InteractionChoice::User);
    assert!(user.compute_control_law().is_err());
    let mut l = DMatrix::zeros(2, 6);
    l[(0, 0)] = f64::NAN;
    user.set_user_interaction(&l).unwrap();
    assert!(matches!(user.compute_control_law(), Err(ServoError::NonFinite { .. })));
    // an empty task
    assert!(matches!(
        ServoTask::new(ControlMode::EyeInHandCamera).compute_control_law(),
        Err(ServoError::EmptyTask)
    ));
    // kinds must match
    let t = ThetaUFeature::zero(RotationKind::DesiredFromCurrent);
    assert!(matches!(user.add_feature(p, t, Selection::ALL), Err(ServoError::KindMismatch { .. })));
    assert!(matches!(user.add_feature(p, p, Selection(0)), Err(ServoError::BadSelection { .. })));
    assert!(matches!(
        user.add_feature(p, p, Selection::only(2)),
        Err(ServoError::BadSelection { .. })
    ));
}

#[test]
fn a_zero_interaction_matrix_gives_a_zero_command() {
    let mut task = ServoTask::new(ControlMode::EyeInHandCamera);
    let g = GenericFeature::with(&[1.0, 2.0], &[[0.0; 6]; 2]).unwrap();
    task.add_feature(g, GenericFeature::new(2).unwrap(), Selection::ALL).unwrap();
    let v = task.compute_control_law().unwrap();
    assert!(v.iter().all(|&x| x == 0.0));
    assert_eq!(task.diagnostics().rank, 0);
    assert!(task.diagnostics().rank_deficient);
}

/// L_omega identities (digest E.3) with the corrected sign, at 1000 random rotations.
#[test]
fn l_omega_identities() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..1000 {
        let axis = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
        .normalize();
        let theta = rng.random_range(0.0..3.1);
        let tu = axis * theta;
        let l = l_omega(&tu);
        let li = l_omega_inverse(&tu);
        // [6.48]
        assert!((li * tu - tu).norm() < 1e-13);
        assert!((l * li - Matrix3::identity()).norm() < 1e-12);
        let h = theta / 2.0;
        let sinc_h = if h == 0.0 { 1.0 } else { h.sin() / h };
        assert!((l.determinant() - 1.0 / (sinc_h * sinc_h)).abs() < 1e-12 * l.determinant());
        // the c_R_c* form [6.49]-[6.50]: (-L_omega)^-1 theta-u' = -theta-u'
        let r = exp_so3(&tu);
        let f = ThetaUFeature::from_pose(
            RotationKind::CurrentFromDesired,
            &Pose::from_parts(Translation3::identity(), r.inverse()),
        )
        .unwrap();
        let block = f.angular_block();
        let inv = block.try_inverse().unwrap();
        assert!((inv * f.theta_u + f.theta_u).norm() < 1e-12);
    }
    assert!((l_omega(&Vector3::new(1e-9, 0.0, 0.0)) - Matrix3::identity()).norm() < 1e-8);
}

/// Virtual links ([6.87], Figure 6.20): the class is dim Ker L. Four points: rigid (0); a
/// sphere: bearing (3); four proximity sensors on a plane [6.105]: plane-to-plane contact (3),
/// kernel span(e1, e2, e6).
#[test]
fn virtual_link_classes() {
    let mut four = ServoTask::new(ControlMode::EyeInHandCamera);
    for (x, y) in [(-0.1, -0.1), (0.1, -0.1), (0.1, 0.1), (-0.1, 0.12)] {
        let p = ImagePoint::new(x, y, 1.0).unwrap();
        four.add_feature(p, p, Selection::ALL).unwrap();
    }
    four.compute_control_law().unwrap();
    assert_eq!(four.diagnostics().kernel_dim, 0);
    let mut prox = ServoTask::new(ControlMode::EyeInHandCamera);
    prox.set_interaction(InteractionChoice::Current);
    for (x, y) in [(0.1, 0.0), (0.0, 0.1), (-0.1, 0.0), (0.05, -0.1)] {
        // [6.105]: L_Zi = [0 0 -1 -Y_i X_i 0]
        let rows = [[0.0, 0.0, -1.0, -y, x, 0.0]];
        prox.add_feature(
            GenericFeature::with(&[0.3], &rows).unwrap(),
            GenericFeature::with(&[0.25], &rows).unwrap(),
            Selection::ALL,
        )
        .unwrap();
    }
    prox.compute_control_law().unwrap();
    assert_eq!(prox.diagnostics().rank, 3);
    assert_eq!(prox.diagnostics().kernel_dim, 3);
    let p = prox.projector();
    for k in [0, 1, 5] {
        let mut e = nalgebra::DVector::zeros(6);
        e[k] = 1.0;
        assert!((p * &e - &e).norm() < 1e-12, "e{} is in the kernel", k + 1);
    }
}
