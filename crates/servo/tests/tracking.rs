//! Target tracking ([6.101]-[6.102], digest E.14): a target moving at constant velocity leaves a
//! steady error `e_ss = (de/dt) / lambda` without compensation; the integrator and the Kalman
//! estimate of the target motion remove it.

use kinesight_servo::feature::{RotationKind, ThetaUFeature, TranslationFeature, TranslationKind};
use kinesight_servo::{
    ControlMode, FeatureId, FreeFlyingCamera, Gain, IntegralEstimator, InteractionChoice,
    KalmanVelocityEstimator, Selection, ServoTask,
};
use kinesight_spatial::{Pose, Twist, pose_from_translation_theta_u};
use nalgebra::{DVector, Translation3, Vector3};

#[derive(Clone, Copy, PartialEq, Debug)]
enum Estimate {
    None,
    Integral,
    Kalman,
}

/// Returns the translation error norm at the end and its largest value over the last 100
/// iterations.
fn track(mode: Estimate, steps: usize) -> (f64, f64) {
    let dt = 0.04;
    let lambda = 0.5;
    let v_o = Vector3::new(0.05, -0.02, 0.01);
    let w_m_o0 =
        pose_from_translation_theta_u(Vector3::new(0.1, -0.05, 0.9), Vector3::new(0.1, -0.1, 0.2));
    let desired = pose_from_translation_theta_u(Vector3::new(0.0, 0.0, 0.75), Vector3::zeros());
    let mut cam = FreeFlyingCamera::new(Pose::identity());
    let mut task = ServoTask::new(ControlMode::EyeInHandCamera);
    task.set_interaction(InteractionChoice::Current);
    task.set_gain(Gain::constant(lambda).unwrap());
    let tk = TranslationKind::ObjectInCamera;
    let rk = RotationKind::DesiredFromCurrent;
    task.add_feature(
        TranslationFeature::from_model(tk, &w_m_o0, &desired).unwrap(),
        TranslationFeature::from_pose(tk, &desired).unwrap(),
        Selection::ALL,
    )
    .unwrap();
    task.add_feature(
        ThetaUFeature::from_model(rk, &w_m_o0, &desired).unwrap(),
        ThetaUFeature::zero(rk),
        Selection::ALL,
    )
    .unwrap();
    let mut integ = IntegralEstimator::new(6, 0.05).unwrap();
    let mut kf = KalmanVelocityEstimator::new(6, dt, 1.0, 1e-6).unwrap();
    let mut norms = Vec::new();
    let mut applied = DVector::zeros(6);
    for k in 0..steps {
        let w_m_o = Pose::from_parts(
            Translation3::from(v_o * (k as f64 * dt)),
            nalgebra::Rotation3::identity(),
        ) * w_m_o0;
        let c_m_o = cam.world_from_camera.inverse() * w_m_o;
        task.set_current(
            FeatureId(0),
            TranslationFeature::from_model(tk, &c_m_o, &desired).unwrap(),
        )
        .unwrap();
        task.set_current(FeatureId(1), ThetaUFeature::from_model(rk, &c_m_o, &desired).unwrap())
            .unwrap();
        task.compute_control_law().unwrap();
        let e = task.error().clone();
        norms.push(e.rows(0, 3).norm());
        match mode {
            Estimate::None => {}
            Estimate::Integral => {
                // [6.101]: the estimate I_k, then I_{k+1} = I_k + mu e_k
                let i = integ.estimate().clone();
                task.add_feedforward(i.as_slice()).unwrap();
                integ.update(&e).unwrap();
            }
            Estimate::Kalman => {
                // [6.102]
                let d = kf.update(&e).unwrap().clone();
                task.add_feedforward(d.as_slice()).unwrap();
            }
        }
        let v = task.command().unwrap().clone();
        let a = cam.apply(&Twist::from_column_slice(v.as_slice())).unwrap();
        applied.copy_from_slice(a.as_slice());
        if mode == Estimate::Kalman {
            let j1 = task.task_jacobian_matrix().clone();
            kf.record_command(&e, &j1, &applied).unwrap();
        }
    }
    let last = *norms.last().unwrap();
    let tail = norms[norms.len() - 100..].iter().copied().fold(0.0, f64::max);
    (last, tail)
}

#[test]
fn constant_velocity_target() {
    let (plain, plain_tail) = track(Estimate::None, 1500);
    let expected: f64 = Vector3::new(0.05f64, -0.02, 0.01).norm() / 0.5;
    assert!(
        (plain - expected).abs() < 1e-3 * expected,
        "steady error {plain} vs |de/dt| / lambda = {expected}"
    );
    assert!((plain_tail - expected).abs() < 1e-3 * expected);
    let (integral, integral_tail) = track(Estimate::Integral, 1500);
    assert!(
        integral_tail < 1e-3,
        "integrator: {integral} (max over the last 100: {integral_tail})"
    );
    let (kalman, kalman_tail) = track(Estimate::Kalman, 1500);
    assert!(kalman_tail < 1e-3, "Kalman: {kalman} (max over the last 100: {kalman_tail})");
}
