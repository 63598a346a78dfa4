//! Closed-form position-based and 2 1/2-D laws ([6.70]-[6.76]), for a 6-dof camera with
//! perfect pose estimation. Each equals the generic task law ([`crate::ServoTask`]) with the
//! corresponding feature stack and the current interaction matrix (its exact inverse), and is
//! cheaper (no pseudo-inverse).

use kinesight_spatial::{Pose, Twist, l_omega, theta_u};
use nalgebra::{Matrix3, Vector3};

use crate::error::ServoError;

fn twist(v: Vector3<f64>, w: Vector3<f64>) -> Twist {
    Twist::new(v.x, v.y, v.z, w.x, w.y, w.z)
}

fn check(p: &Pose, what: &'static str) -> Result<(), ServoError> {
    if p.translation.vector.iter().chain(p.rotation.matrix().iter()).all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ServoError::NonFinite { what })
    }
}

/// PBVS with `s = (X, theta-u)`, `X` an object point in the camera frame (the object origin
/// `c_t_o` by default) and theta-u of `c*_R_c` [6.70]: `omega = -lambda theta-u`,
/// `v = lambda (X - X*) - lambda [X]x theta-u` (explicit inverse, using
/// `L_omega^-1 theta-u = theta-u`). The image of the point moves on a straight line.
///
/// `camera_from_object` and `desired_camera_from_object` give `X`, `X*` (for the object point
/// `object_point`) and `c*_R_c`.
pub fn pbvs_object_point(
    camera_from_object: &Pose,
    desired_camera_from_object: &Pose,
    object_point: &Vector3<f64>,
    lambda: f64,
) -> Result<Twist, ServoError> {
    check(camera_from_object, "camera_from_object")?;
    check(desired_camera_from_object, "desired_camera_from_object")?;
    let x = camera_from_object.rotation * object_point + camera_from_object.translation.vector;
    let xd = desired_camera_from_object.rotation * object_point
        + desired_camera_from_object.translation.vector;
    let tu =
        theta_u(&(desired_camera_from_object.rotation * camera_from_object.rotation.inverse()));
    // [6.70]
    Ok(twist((x - xd) * lambda - x.cross(&tu) * lambda, -tu * lambda))
}

/// PBVS with `s = (c*_t_c, theta-u)` [6.71] from the displacement `c*_M_c`:
/// `v = -lambda c_R_c* c*_t_c`, `omega = -lambda theta-u`. The camera origin moves on a straight
/// line (ViSP's `servoSimu3D_cdMc_CamVelocityWithoutVpServo`).
pub fn pbvs_desired_from_camera(
    desired_from_camera: &Pose,
    lambda: f64,
) -> Result<Twist, ServoError> {
    check(desired_from_camera, "desired_from_camera")?;
    let r = desired_from_camera.rotation.matrix();
    let t = desired_from_camera.translation.vector;
    let tu = theta_u(&desired_from_camera.rotation);
    // [6.71]
    Ok(twist(-(r.transpose() * t) * lambda, -tu * lambda))
}

/// The eye-to-hand PBVS law [6.72] with `s = (f_t_o, theta-u(o*_R_o))`: returns the linear
/// velocity of the object origin expressed in the base frame, `-lambda (f_t_o - f_t_o*)`, and
/// the object's angular velocity expressed in the object frame, `-lambda theta-u`.
pub fn pbvs_eye_to_hand(
    base_from_object: &Pose,
    desired_base_from_object: &Pose,
    lambda: f64,
) -> Result<(Vector3<f64>, Vector3<f64>), ServoError> {
    check(base_from_object, "base_from_object")?;
    check(desired_base_from_object, "desired_base_from_object")?;
    let dt = base_from_object.translation.vector - desired_base_from_object.translation.vector;
    // theta-u of o*_R_o = (f_R_o*)^T f_R_o
    let tu = theta_u(&(desired_base_from_object.rotation.inverse() * base_from_object.rotation));
    // [6.72]
    Ok((-dt * lambda, -tu * lambda))
}

/// The 2 1/2-D law of Malis et al. [6.73]-[6.74] with `e = (x - x*, y - y*, log(Z/Z*), theta-u)`,
/// `theta-u` of `c*_R_c`, `(x, y)` and `Z` the current image coordinates and depth of the
/// characteristic point:
/// `v = -lambda [[Z L_ev^-1, -Z L_ev^-1 L_evw], [0, I]] e`.
#[allow(clippy::too_many_arguments)]
pub fn two_half_d_malis(
    x: f64,
    y: f64,
    z: f64,
    x_desired: f64,
    y_desired: f64,
    z_desired: f64,
    desired_from_camera_theta_u: &Vector3<f64>,
    lambda: f64,
) -> Result<Twist, ServoError> {
    for v in [x, y, x_desired, y_desired, lambda] {
        crate::error::finite(v, "2 1/2-D law input")?;
    }
    crate::error::positive_depth(z, "2 1/2-D point")?;
    crate::error::positive_depth(z_desired, "2 1/2-D desired point")?;
    let tu = *desired_from_camera_theta_u;
    let e_v = Vector3::new(x - x_desired, y - y_desired, (z / z_desired).ln());
    // [6.74]
    let lev_inv = Matrix3::new(-1.0, 0.0, -x, 0.0, -1.0, -y, 0.0, 0.0, -1.0);
    let levw = Matrix3::new(x * y, -(1.0 + x * x), y, 1.0 + y * y, -x * y, -x, -y, x, 0.0);
    let v = -(lev_inv * e_v - lev_inv * levw * tu) * (lambda * z);
    Ok(twist(v, -tu * lambda))
}

/// The 2 1/2-D law of Chaumette and Malis [6.75]-[6.76] with `e = (c*_t_c, x - x*, y - y*,
/// theta u_z)`: the camera moves on a straight line and the point on a straight image line.
/// The third row of `L_ew` is that of the sign-corrected `L_omega` (digest A.7.2). Errors when
/// `L_ew` is singular.
pub fn two_half_d_chaumette(
    desired_from_camera: &Pose,
    x: f64,
    y: f64,
    z: f64,
    x_desired: f64,
    y_desired: f64,
    lambda: f64,
) -> Result<Twist, ServoError> {
    check(desired_from_camera, "desired_from_camera")?;
    crate::error::positive_depth(z, "2 1/2-D point")?;
    let r_cd_c = desired_from_camera.rotation.matrix();
    let t = desired_from_camera.translation.vector;
    let tu = theta_u(&desired_from_camera.rotation);
    let lw = l_omega(&tu);
    let lewv = Matrix3::new(-1.0, 0.0, x, 0.0, -1.0, y, 0.0, 0.0, 0.0);
    let lew = Matrix3::new(
        x * y,
        -(1.0 + x * x),
        y,
        1.0 + y * y,
        -x * y,
        -x,
        lw[(2, 0)],
        lw[(2, 1)],
        lw[(2, 2)],
    );
    let lew_inv = lew.try_inverse().ok_or(ServoError::Degenerate {
        feature: "2 1/2-D law [6.76]",
        reason: "L_ew is singular",
    })?;
    let r = r_cd_c.transpose(); // c_R_c*
    let e_w = Vector3::new(x - x_desired, y - y_desired, tu.z);
    // [6.76]
    let v = -(r * t) * lambda;
    let w = -(-(lew_inv * lewv * r * t) / z + lew_inv * e_w) * lambda;
    Ok(twist(v, w))
}
