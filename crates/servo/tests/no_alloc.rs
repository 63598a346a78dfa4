//! The hot paths allocate nothing once the task exists: building features, the interaction
//! matrices, the pseudo-inverse, the law (every interaction choice, camera and joint modes),
//! the projection operators and secondary tasks, polygon moments, the target-motion estimators
//! and the simulators. A counting global allocator, per thread, checks it.

use kinesight_servo::feature::model::Line3d;
use kinesight_servo::feature::{
    ImageMoments, ImagePoint, LineFeature, MomentFeature, MomentKind, polygon_moments_order3,
};
use kinesight_servo::{
    ArmCamera, ControlMode, FeatureId, FreeFlyingCamera, Gain, InteractionChoice, JointLimitParams,
    KalmanVelocityEstimator, Selection, ServoTask,
};
use kinesight_spatial::{Pose, Twist, pose_from_translation_theta_u};
use kinesight_testkit::allocations;
use nalgebra::{DVector, Vector3};

#[test]
fn the_counter_counts() {
    let (n, v) = allocations(|| vec![1.0f64; 10]);
    assert_eq!(n, 1);
    drop(v);
}

fn points() -> [Vector3<f64>; 4] {
    [
        Vector3::new(-0.1, -0.1, 0.0),
        Vector3::new(0.1, -0.1, 0.0),
        Vector3::new(0.1, 0.1, 0.0),
        Vector3::new(-0.1, 0.1, 0.0),
    ]
}

#[test]
fn ibvs_iterations_do_not_allocate() {
    let w_m_o = pose_from_translation_theta_u(
        Vector3::new(0.15, -0.1, 1.0),
        Vector3::new(0.17, -0.17, 0.87),
    );
    let desired = pose_from_translation_theta_u(Vector3::new(0.0, 0.0, 0.75), Vector3::zeros());
    for choice in [InteractionChoice::Current, InteractionChoice::Desired, InteractionChoice::Mean]
    {
        let mut task = ServoTask::new(ControlMode::EyeInHandCamera);
        task.set_interaction(choice);
        task.set_gain(Gain::adaptive(4.0, 0.4, 30.0).unwrap());
        for p in points() {
            task.add_feature(
                ImagePoint::from_model(&w_m_o, &p).unwrap(),
                ImagePoint::from_model(&desired, &p).unwrap(),
                Selection::ALL,
            )
            .unwrap();
        }
        let mut cam = FreeFlyingCamera::new(Pose::identity());
        let mut step = |task: &mut ServoTask, k: usize| {
            let c_m_o = cam.world_from_camera.inverse() * w_m_o;
            for (i, p) in points().iter().enumerate() {
                task.set_current(FeatureId(i), ImagePoint::from_model(&c_m_o, p).unwrap()).unwrap();
            }
            let v = if k.is_multiple_of(2) {
                task.compute_control_law().unwrap()
            } else {
                task.compute_control_law_at(k as f64 * 0.04).unwrap()
            };
            let t = Twist::from_column_slice(v.as_slice());
            let _ = task.secondary_task(&[0.0; 6], true).unwrap();
            cam.apply(&t).unwrap();
        };
        step(&mut task, 0);
        let (n, _) = allocations(|| {
            for k in 1..50 {
                step(&mut task, k);
            }
        });
        assert_eq!(n, 0, "{choice:?}: {n} allocations in 49 iterations");
    }
}

#[test]
fn joint_space_lines_and_moments_do_not_allocate() {
    let robot = kinesight_robot::description::load("panda").unwrap();
    let q0 = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8];
    let mut arm = ArmCamera::new(robot, &q0, Pose::identity(), 0.04).unwrap();
    let (lo, hi) = arm.joint_limits();
    let w_m_o = arm.world_from_camera().unwrap()
        * pose_from_translation_theta_u(
            Vector3::new(0.05, -0.02, 0.9),
            Vector3::new(0.1, 0.0, 0.2),
        );
    let desired = pose_from_translation_theta_u(Vector3::new(0.0, 0.0, 0.8), Vector3::zeros());
    let p = points();
    let lines: Vec<Line3d> =
        (0..4).map(|i| Line3d::new(p[i], p[(i + 1) % 4] - p[i]).unwrap()).collect();
    let poly: Vec<Vector3<f64>> =
        [(0.1, 0.0), (0.05, 0.09), (-0.07, 0.06), (-0.09, -0.05), (0.03, -0.1)]
            .iter()
            .map(|&(x, y)| Vector3::new(x, y, 0.0))
            .collect();
    let mut task = ServoTask::new(ControlMode::EyeInHandJoint);
    task.set_interaction(InteractionChoice::Current);
    task.set_camera_from_ee(arm.camera_from_ee_twist());
    let c0 = arm.world_from_camera().unwrap().inverse() * w_m_o;
    for l in &lines {
        task.add_feature(
            LineFeature::from_model(&c0, l).unwrap(),
            LineFeature::from_model(&desired, l).unwrap(),
            Selection::ALL,
        )
        .unwrap();
    }
    let kinds = [
        MomentKind::Centroid,
        MomentKind::Orientation,
        MomentKind::AreaNormalized { area_desired: 0.03, depth_desired: 0.8 },
    ];
    for k in kinds {
        task.add_feature(
            MomentFeature::from_polygon_model(k, &c0, &poly).unwrap(),
            MomentFeature::from_polygon_model(k, &desired, &poly).unwrap(),
            Selection::ALL,
        )
        .unwrap();
    }
    let mut kf = KalmanVelocityEstimator::new(task.dimension(), 0.04, 1.0, 1e-4).unwrap();
    let mut qd = DVector::zeros(7);
    let step = |task: &mut ServoTask,
                arm: &mut ArmCamera,
                kf: &mut KalmanVelocityEstimator,
                qd: &mut DVector<f64>| {
        let c_m_o = arm.world_from_camera().unwrap().inverse() * w_m_o;
        for (i, l) in lines.iter().enumerate() {
            task.set_current(FeatureId(i), LineFeature::from_model(&c_m_o, l).unwrap()).unwrap();
        }
        for (i, k) in kinds.iter().enumerate() {
            task.set_current(
                FeatureId(4 + i),
                MomentFeature::from_polygon_model(*k, &c_m_o, &poly).unwrap(),
            )
            .unwrap();
        }
        let j = arm.ee_jacobian().unwrap();
        task.set_ee_jacobian(j).unwrap();
        qd.copy_from(task.compute_control_law().unwrap());
        *qd += task
            .joint_limit_avoidance(
                arm.joints().as_slice(),
                &[0.0; 7],
                &lo,
                &hi,
                JointLimitParams::default(),
            )
            .unwrap();
        let est = kf.update(task.error()).unwrap();
        let _ = est;
        kf.record_command(task.error(), task.task_jacobian_matrix(), qd).unwrap();
        arm.apply(qd).unwrap();
    };
    step(&mut task, &mut arm, &mut kf, &mut qd);
    let (n, _) = allocations(|| {
        for _ in 0..20 {
            step(&mut task, &mut arm, &mut kf, &mut qd);
        }
    });
    assert_eq!(n, 0, "{n} allocations in 20 iterations");
    let verts = [(0.1, 0.0), (0.05, 0.09), (-0.07, 0.06), (-0.09, -0.05), (0.03, -0.1)];
    let (n, m) = allocations(|| {
        let a = polygon_moments_order3(verts.iter().copied()).unwrap();
        let b = ImageMoments::from_polygon(&verts, 5).unwrap();
        a[0] + b.m[0][0]
    });
    assert_eq!(n, 0);
    assert!(m > 0.0);
}
