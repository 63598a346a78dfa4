//! Redundancy: the hybrid task on a sphere (digest A.11, A.15), the projection operators and the
//! joint-limit avoidance.

use kinesight_servo::feature::model::Sphere3d;
use kinesight_servo::feature::{EllipseFeature, ImagePoint, MomentFeature, MomentKind};
use kinesight_servo::{
    ArmCamera, ControlMode, FeatureId, FreeFlyingCamera, Gain, InteractionChoice, JointLimitParams,
    Selection, ServoTask, joint_limit_gradient,
};
use kinesight_spatial::{Pose, Twist, pose_from_translation_theta_u};
use nalgebra::{DMatrix, DVector, Translation3, Vector3};

fn sphere_features(c_m_o: &Pose, sphere: &Sphere3d) -> (MomentFeature, MomentFeature) {
    let e = EllipseFeature::from_sphere(c_m_o, sphere).unwrap();
    let m = e.moments().unwrap();
    (
        MomentFeature::new(MomentKind::Area, m, e.plane).unwrap(),
        MomentFeature::new(MomentKind::Centroid, m, e.plane).unwrap(),
    )
}

/// Digest A.15 (sphere_ch6.py): s = (a, xg, yg) of a sphere (bearing link, [6.88]), W = L_s,
/// C = I3, v2 = (0, 0, 0, 0.1, 0.1, 0.1): L_s (I - W+W) = 0 at every step, e1 decays like
/// (1 - lambda dt)^k and the final command is (-0.04, 0.04, 0, 0.08, 0.08, 0.1).
#[test]
fn sphere_hybrid_task() {
    let sphere = Sphere3d { center: Vector3::zeros(), radius: 0.1 };
    let w_m_o =
        Pose::from_parts(Translation3::new(0.1, -0.05, 0.9), nalgebra::Rotation3::identity());
    let desired_pose =
        Pose::from_parts(Translation3::new(0.0, 0.0, 0.5), nalgebra::Rotation3::identity());
    let (ad, gd) = sphere_features(&desired_pose, &sphere);
    let r = 0.1f64;
    let a_star = std::f64::consts::PI * r * r / (0.25 - r * r);
    assert!((a_star - 0.1308997).abs() < 1e-7);
    let mut a_val = [0.0];
    kinesight_servo::Feature::value(&ad, &mut a_val);
    assert!((a_val[0] - a_star).abs() < 1e-12);
    let mut task = ServoTask::new(ControlMode::EyeInHandCamera);
    task.set_interaction(InteractionChoice::Current);
    task.set_gain(Gain::constant(0.5).unwrap());
    let (a0, g0) = sphere_features(&w_m_o, &sphere);
    task.add_feature(a0, ad, Selection::ALL).unwrap();
    task.add_feature(g0, gd, Selection::ALL).unwrap();
    let mut cam = FreeFlyingCamera::new(Pose::identity());
    let v2 = [0.0, 0.0, 0.0, 0.1, 0.1, 0.1];
    let mut e0 = DVector::zeros(3);
    let mut v = DVector::zeros(6);
    for k in 0..=600 {
        let c_m_o = cam.world_from_camera.inverse() * w_m_o;
        let (a, g) = sphere_features(&c_m_o, &sphere);
        task.set_current(FeatureId(0), a).unwrap();
        task.set_current(FeatureId(1), g).unwrap();
        v.copy_from(task.compute_control_law().unwrap());
        assert_eq!(task.diagnostics().rank, 3);
        assert_eq!(task.diagnostics().kernel_dim, 3, "bearing link: class 3 ([6.87], Figure 6.20)");
        // [6.93]: the projector never disturbs the primary task
        let lp = task.interaction_matrix() * task.projector();
        assert!(lp.norm() < 1e-13, "L (I - W+W) = {:e}", lp.norm());
        if k == 0 {
            e0.copy_from(task.error());
        }
        if k == 100 {
            let want = [0.130, 0.134, 0.134];
            for i in 0..3 {
                let ratio = task.error()[i] / e0[i];
                assert!((ratio - want[i]).abs() < 1.5e-3, "component {i}: e1(100)/e1(0) = {ratio}");
            }
        }
        v += task.secondary_task(&v2, false).unwrap();
        cam.apply(&Twist::from_column_slice(v.as_slice())).unwrap();
    }
    let want = [-0.04, 0.04, 0.0, 0.08, 0.08, 0.1];
    for i in 0..6 {
        assert!((v[i] - want[i]).abs() < 1e-6, "final command {v} vs {want:?}");
    }
    // the hybrid law [6.97] with e2 = 0 and de2/dt = -v2 is the same command
    let hv = task.hybrid_control_law(&[0.0; 6], Some(&v2.map(|x| -x)), None).unwrap();
    for i in 0..6 {
        assert!((hv[i] - want[i]).abs() < 1e-6);
    }
}

#[test]
fn classical_projector_needs_a_free_dof_and_large_projector_is_finite_at_convergence() {
    let mut task = ServoTask::new(ControlMode::EyeInHandCamera);
    let pts = [(-0.1, -0.1), (0.1, -0.1), (0.1, 0.1), (-0.1, 0.1)];
    for (x, y) in pts {
        let p = ImagePoint::new(x, y, 1.0).unwrap();
        task.add_feature(p, p, Selection::ALL).unwrap();
    }
    let v = task.compute_control_law().unwrap();
    assert!(v.iter().all(|x| *x == 0.0));
    assert!(matches!(
        task.secondary_task(&[1.0; 6], false),
        Err(kinesight_servo::ServoError::NoFreeDof { rank: 6, dof: 6 })
    ));
    // at s = s*, ViSP's P_norm_e divides 0 by 0; here P falls back to I - W+W (= 0) and stays finite
    let s = task.secondary_task(&[1.0; 6], true).unwrap();
    assert!(s.iter().all(|x| x.is_finite() && x.abs() < 1e-12));
    assert!(task.large_projector().iter().all(|x| x.is_finite()));
}

/// ViSP's joint-limit avoidance through the large projection operator, and the gradient
/// projection of the classical cost, on a Panda holding a 2-point task (4 free joints).
#[test]
fn joint_limit_avoidance_pushes_away_without_disturbing_the_task() {
    let robot = kinesight_robot::description::load("panda").unwrap();
    let q0 = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 2.75];
    let mut arm = ArmCamera::new(robot, &q0, Pose::identity(), 0.04).unwrap();
    let (lo, hi) = arm.joint_limits();
    let c_m_o = pose_from_translation_theta_u(Vector3::new(0.01, -0.01, 0.8), Vector3::zeros());
    let mut task = ServoTask::new(ControlMode::EyeInHandJoint);
    task.set_interaction(InteractionChoice::Current);
    task.set_camera_from_ee(arm.camera_from_ee_twist());
    let j = arm.ee_jacobian().unwrap().clone();
    task.set_ee_jacobian(&j).unwrap();
    for p in [Vector3::new(-0.05, 0.0, 0.0), Vector3::new(0.05, 0.0, 0.0)] {
        let c = ImagePoint::from_model(&c_m_o, &p).unwrap();
        let d = ImagePoint::new(c.x + 0.001, c.y - 0.001, 0.8).unwrap();
        task.add_feature(c, d, Selection::ALL).unwrap();
    }
    task.compute_control_law().unwrap();
    assert!(task.diagnostics().error_norm < 0.1, "small error: P = I - W+W");
    assert_eq!(task.diagnostics().kernel_dim, 3);
    // joint 7 is in its activation band (q > q_max - 0.1 range) and moving toward the limit
    let mut dq = vec![0.0; 7];
    dq[6] = 0.05 * task.large_projector()[(6, 6)];
    let q2 = task
        .joint_limit_avoidance(&q0, &dq, &lo, &hi, JointLimitParams::default())
        .unwrap()
        .clone();
    assert!(q2[6] < 0.0, "pushed away from the upper limit: {q2}");
    // b = |dq| / |P77| = 0.05 < 1; beyond q_l1 the sigmoid is 1: q2_7 = -(1 + 0.7) b P77
    let p77 = task.large_projector()[(6, 6)];
    let range = hi[6] - lo[6];
    let (l0, l1) = (hi[6] - 0.1 * range, hi[6] - 0.1 * range + 0.1 * 0.3 * range);
    let x = (q0[6] - l0) / (l1 - l0);
    let sig = if q0[6] > l1 { 1.0 } else { 1.0 / (1.0 + (-12.0 * x + 6.0).exp()) };
    assert!(
        (q2[6] + sig * 1.7 * 0.05 * p77).abs() < 1e-12,
        "{} vs {}",
        q2[6],
        -sig * 1.7 * 0.05 * p77
    );
    // inside the null space of J1: no disturbance of the visual task
    let j1 = task.task_jacobian_matrix().clone();
    assert!((&j1 * &q2).norm() < 1e-10 * q2.norm().max(1e-300));
    // the gradient projection of the classical cost
    let mut g = vec![0.0; 7];
    joint_limit_gradient(&q0, &lo, &hi, 0.1, 1.0, &mut g).unwrap();
    assert!(g[6] > 0.0 && g[..6].iter().all(|&x| x == 0.0));
    let sec = task.secondary_task_with_error(&g, &[0.0; 7], false).unwrap().clone();
    assert!(sec[6] < 0.0);
    assert!((&j1 * &sec).norm() < 1e-10);
    let _ = DMatrix::<f64>::zeros(1, 1);
}
