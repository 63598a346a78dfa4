//! Control modes and options: eye-to-hand in its three forms ([6.9]-[6.11]) on a Panda holding
//! the target, the [6.56] identity, the transpose law, continuous sequencing with e_dot_init,
//! camera-dof selection, and ViSP's testFeatureMoment structure check (anchors 1.2, S12).

use kinesight_robot::Frame;
use kinesight_servo::feature::{
    ImagePoint, MomentFeature, MomentKind, TranslationFeature, TranslationKind, interaction_matrix,
};
use kinesight_servo::{
    ArmCamera, ControlMode, FeatureId, Gain, InteractionChoice, Inversion, Selection, ServoTask,
};
use kinesight_spatial::{Pose, pose_from_translation_theta_u, twist_transform};
use nalgebra::{DMatrix, Matrix3, Vector3};

fn points() -> [Vector3<f64>; 4] {
    [
        Vector3::new(-0.05, -0.05, 0.0),
        Vector3::new(0.05, -0.05, 0.0),
        Vector3::new(0.05, 0.05, 0.0),
        Vector3::new(-0.05, 0.06, 0.0),
    ]
}

/// A static camera looks at a target held by a Panda; the three eye-to-hand forms give the
/// same joint velocities at every step and bring the image to the one seen at `q_desired`.
#[test]
fn eye_to_hand_three_forms() {
    let robot = kinesight_robot::description::load("panda").unwrap();
    let q0 = [0.1, -0.2, 0.05, -2.0, 0.1, 1.9, 0.7];
    let q_desired = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8];
    let ee_from_object =
        pose_from_translation_theta_u(Vector3::new(0.0, 0.0, 0.1), Vector3::zeros());
    let mut arm = ArmCamera::new(robot.clone(), &q0, Pose::identity(), 0.04).unwrap();
    let mut data = robot.kinematics_data();
    // the camera 1 m in front of the target at q_desired, looking at it
    let w_m_e_d = *robot.forward_kinematics(&q_desired, &mut data).unwrap();
    let w_m_c = w_m_e_d
        * ee_from_object
        * pose_from_translation_theta_u(Vector3::new(0.0, 0.0, -0.8), Vector3::zeros());
    let c_m_w = w_m_c.inverse();
    let desired_c_m_o = c_m_w * w_m_e_d * ee_from_object;
    let mut tasks: Vec<ServoTask> =
        [ControlMode::EyeToHand, ControlMode::EyeToHandBase, ControlMode::EyeToHandBaseJacobian]
            .into_iter()
            .map(|mode| {
                let mut t = ServoTask::new(mode);
                t.set_interaction(InteractionChoice::Current);
                t.set_gain(Gain::constant(0.5).unwrap());
                t
            })
            .collect();
    let w_m_e0 = *robot.forward_kinematics(&q0, &mut data).unwrap();
    let c_m_o0 = c_m_w * w_m_e0 * ee_from_object;
    for t in tasks.iter_mut() {
        for p in points() {
            t.add_feature(
                ImagePoint::from_model(&c_m_o0, &p).unwrap(),
                ImagePoint::from_model(&desired_c_m_o, &p).unwrap(),
                Selection::ALL,
            )
            .unwrap();
        }
    }
    let mut last = f64::INFINITY;
    for _ in 0..400 {
        let q = arm.joints().clone();
        let w_m_e = *robot.forward_kinematics(q.as_slice(), &mut data).unwrap();
        let c_m_e = c_m_w * w_m_e;
        let c_m_o = c_m_e * ee_from_object;
        let e_j_e = robot.jacobian(q.as_slice(), &mut data, Frame::Tool).unwrap().clone();
        let f_j_e = robot.jacobian(q.as_slice(), &mut data, Frame::World).unwrap().clone();
        let mut commands = Vec::new();
        for t in tasks.iter_mut() {
            for (i, p) in points().iter().enumerate() {
                t.set_current(FeatureId(i), ImagePoint::from_model(&c_m_o, p).unwrap()).unwrap();
            }
            match t.mode() {
                // [6.9]: cVe from the (estimated) pose of the end-effector in the camera frame
                ControlMode::EyeToHand => {
                    t.set_camera_from_ee(twist_transform(&c_m_e));
                    t.set_ee_jacobian(&e_j_e).unwrap();
                }
                // [6.10]
                ControlMode::EyeToHandBase => {
                    t.set_camera_from_base(twist_transform(&c_m_w));
                    t.set_base_from_ee(twist_transform(&w_m_e));
                    t.set_ee_jacobian(&e_j_e).unwrap();
                }
                // [6.11]
                _ => {
                    t.set_camera_from_base(twist_transform(&c_m_w));
                    t.set_base_jacobian(&f_j_e, w_m_e.translation.vector).unwrap();
                }
            }
            commands.push(t.compute_control_law().unwrap().clone());
        }
        assert!((&commands[0] - &commands[1]).norm() < 1e-10 * commands[0].norm().max(1e-12));
        assert!((&commands[0] - &commands[2]).norm() < 1e-10 * commands[0].norm().max(1e-12));
        last = tasks[0].diagnostics().error_sum_square;
        arm.apply(&commands[0]).unwrap();
    }
    assert!(last < 1e-7, "eye-to-hand did not converge: {last:e}");
}

/// [6.55]-[6.56]: `L_{c_t_o} cV_o = [-c_R_o, 0]`.
#[test]
fn eye_to_hand_point_identity() {
    let c_m_o =
        pose_from_translation_theta_u(Vector3::new(0.1, -0.2, 0.9), Vector3::new(0.3, -0.1, 0.4));
    let f = TranslationFeature::from_pose(TranslationKind::ObjectInCamera, &c_m_o).unwrap();
    let l = interaction_matrix(&f);
    let v = twist_transform(&c_m_o);
    let lv = &l * DMatrix::from_fn(6, 6, |i, j| v[(i, j)]);
    let r: Matrix3<f64> = *c_m_o.rotation.matrix();
    for i in 0..3 {
        for j in 0..3 {
            assert!((lv[(i, j)] + r[(i, j)]).abs() < 1e-14);
            assert!(lv[(i, 3 + j)].abs() < 1e-14);
        }
    }
}

fn four_point_task() -> ServoTask {
    let mut task = ServoTask::new(ControlMode::EyeInHandCamera);
    task.set_interaction(InteractionChoice::Current);
    task.set_gain(Gain::constant(0.5).unwrap());
    let c =
        pose_from_translation_theta_u(Vector3::new(0.05, -0.03, 0.9), Vector3::new(0.1, 0.05, 0.2));
    let d = pose_from_translation_theta_u(Vector3::new(0.0, 0.0, 0.75), Vector3::zeros());
    for p in points() {
        task.add_feature(
            ImagePoint::from_model(&c, &p).unwrap(),
            ImagePoint::from_model(&d, &p).unwrap(),
            Selection::ALL,
        )
        .unwrap();
    }
    task
}

#[test]
fn transpose_law_and_sequencing_and_dof_selection() {
    let mut t = four_point_task();
    t.set_inversion(Inversion::Transpose).unwrap();
    let v = t.compute_control_law().unwrap().clone();
    let want = -(t.interaction_matrix().transpose() * t.error()) * 0.5;
    assert!((v - want).norm() < 1e-15);
    // continuous sequencing: the first command is zero (v = -l e1 + l e1(0) exp(0)), and with
    // e_dot_init it is e_dot_init
    let mut t = four_point_task();
    let v0 = t.compute_control_law_at(0.0).unwrap();
    assert!(v0.norm() < 1e-15);
    let mut t = four_point_task();
    let ed = [0.01, 0.02, -0.03, 0.0, 0.01, 0.0];
    let v0 = t.compute_control_law_at_with_rate(0.0, &ed).unwrap();
    for k in 0..6 {
        assert!((v0[k] - ed[k]).abs() < 1e-15);
    }
    // camera dof: only wx, wy (a pan-tilt head)
    let mut t = four_point_task();
    t.set_camera_dof([false, false, false, true, true, false]);
    let v = t.compute_control_law().unwrap();
    assert!(v[0] == 0.0 && v[1] == 0.0 && v[2] == 0.0 && v[5] == 0.0 && v[3] != 0.0 && v[4] != 0.0);
    // the user interaction matrix
    let mut t = four_point_task();
    t.compute_control_law().unwrap();
    let l = t.interaction_matrix().clone();
    let v_current = t.command().unwrap().clone();
    t.set_interaction(InteractionChoice::User);
    t.set_user_interaction(&l).unwrap();
    assert!((t.compute_control_law().unwrap() - v_current).norm() < 1e-12);
}

/// ViSP's testFeatureMoment (anchors 1.2, S12): for an object parallel to the image plane, the
/// rows of (xn, yn, an, alpha) are decoupled: L[xn][vx] = L[yn][vy] = L[an][vz] = -1,
/// L[alpha][wz] = -1, and xn, yn, an, alpha do not depend on the other translations (nor an
/// on wz), within 2.22e-6, on ViSP's 960-pose grid. (ViSP's two C-invariant rows are not
/// implemented.)
#[test]
fn visp_feature_moment_structure() {
    let verts: Vec<Vector3<f64>> = [(0.2, -0.1), (0.2, 0.1), (-0.2, 0.1), (-0.2, -0.1)]
        .iter()
        .map(|&(x, y)| Vector3::new(x, y, 0.0))
        .collect();
    let desired = pose_from_translation_theta_u(Vector3::new(0.0, 0.0, 1.0), Vector3::zeros());
    let (m, _) =
        kinesight_servo::feature::ImageMoments::from_polygon_model(&desired, &verts, 3).unwrap();
    let (ad, zd) = (m.area(), 1.0);
    let mut count = 0;
    let tol = f64::EPSILON * 1e10;
    for i in 0..4 {
        for j in 0..4 {
            for a in 0..6 {
                for l in 0..10 {
                    let (x, y) = (-0.2 + 0.1 * i as f64, -0.2 + 0.1 * j as f64);
                    let alpha = (-30.0 + 10.0 * a as f64).to_radians();
                    let z = 0.5 + 0.1 * l as f64;
                    let c = pose_from_translation_theta_u(
                        Vector3::new(x, y, z),
                        Vector3::new(0.0, 0.0, alpha),
                    );
                    let xn = MomentFeature::from_polygon_model(
                        MomentKind::CentroidNormalized { area_desired: ad, depth_desired: zd },
                        &c,
                        &verts,
                    )
                    .unwrap();
                    let an = MomentFeature::from_polygon_model(
                        MomentKind::AreaNormalized { area_desired: ad, depth_desired: zd },
                        &c,
                        &verts,
                    )
                    .unwrap();
                    let al = MomentFeature::from_polygon_model(MomentKind::Orientation, &c, &verts)
                        .unwrap();
                    let lx = interaction_matrix(&xn);
                    let la = interaction_matrix(&an);
                    let lal = interaction_matrix(&al);
                    let near = |v: f64, w: f64| (v - w).abs() < tol;
                    assert!(
                        near(lx[(0, 0)], -1.0)
                            && near(lx[(1, 1)], -1.0)
                            && near(la[(0, 2)], -1.0)
                            && near(lal[(0, 5)], -1.0)
                    );
                    for (r, c) in [(0, 1), (0, 2), (1, 0), (1, 2)] {
                        assert!(near(lx[(r, c)], 0.0), "L[{r}][{c}] = {}", lx[(r, c)]);
                    }
                    for c in [0, 1, 5] {
                        assert!(near(la[(0, c)], 0.0));
                    }
                    for c in 0..3 {
                        assert!(near(lal[(0, c)], 0.0));
                    }
                    count += 1;
                }
            }
        }
    }
    assert_eq!(count, 960);
}
