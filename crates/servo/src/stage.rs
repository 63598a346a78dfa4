//! The law stage of the closed loop: the visual task of this crate (IBVS on tag corners or
//! lines, PBVS, 2 1/2-D, moments), from a [`Measurement`] and the arm's state to joint
//! velocities, eye-in-hand [6.5] or eye-to-hand [6.10].

use kinesight_camera::Camera;
use kinesight_spatial::{Pose, twist_transform};
use kinesight_stage::message::{ArmState, Measurement, Mounting};
use kinesight_stage::stage::{Law, LawOutput, StageError};
use kinesight_stage::tag::tag_object_points;
use nalgebra::{DVector, Matrix6xX, Point2, Vector3};
use serde::{Deserialize, Serialize};

use crate::feature::{
    DepthFeature, ImageMoments, ImagePoint, LineFeature, MAX_MOMENT_ORDER, MomentFeature,
    MomentKind, RotationKind, ThetaUFeature, TranslationFeature, TranslationKind,
};
use crate::scenario::GainSpec;
use crate::task::InteractionChoice;
use crate::{
    ControlMode, FeatureId, Gain, IntegralEstimator, ServoError, ServoTask, VisualFeature,
};

/// The feature set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FeatureKind {
    /// IBVS on the 4 tag corners (normalized points [6.16], depths from the estimated pose).
    TagCorners,
    /// PBVS from the estimated tag pose (`c*tc`, theta-u), [6.70]-[6.72].
    Pbvs,
    /// 2 1/2-D: the image point of the tag centre, log(Z/Z*), theta-u [6.73]-[6.76].
    TwoHalfD,
    /// IBVS on the 4 lines of a square (rho, theta) [6.31].
    SquareLines,
    /// Moments of a polygon's region: normalized area, centroid, orientation [6.34]-[6.40].
    PolygonMoments,
}

/// The servoed target's geometry (target frame, z = 0), what the features are built from.
#[derive(Debug, Clone, PartialEq)]
pub enum TargetGeometry {
    /// A tag of this edge (m).
    Tag {
        /// Edge of the black square (m).
        size: f64,
    },
    /// A square of this edge (m).
    Square {
        /// Edge (m).
        size: f64,
    },
    /// A polygon (vertices `(x, y)`, m).
    Polygon {
        /// Vertices, counter-clockwise.
        vertices: Vec<[f64; 2]>,
    },
}

/// What the law servoes and how.
#[derive(Debug, Clone, PartialEq)]
pub struct LawConfig {
    /// The features (and thereby the law).
    pub features: FeatureKind,
    /// The servoed target.
    pub target: TargetGeometry,
    /// The desired `camera_from_target`.
    pub desired: Pose,
    /// Which interaction matrix.
    pub interaction: InteractionChoice,
    /// The gain.
    pub gain: GainSpec,
    /// Feed-forward of the target motion by the integrator [6.101] with this gain `mu`.
    pub tracking_mu: Option<f64>,
}

fn invalid(name: &'static str, reason: impl Into<String>) -> ServoError {
    ServoError::InvalidParameter { name, reason: reason.into() }
}

/// Raw moments of order <= 3 into the servo's moment type.
fn image_moments(m: &kinesight_stage::moments::Moments) -> Result<ImageMoments, ServoError> {
    let mut raw = [[0.0; MAX_MOMENT_ORDER + 1]; MAX_MOMENT_ORDER + 1];
    for (i, row) in m.m.iter().enumerate() {
        raw[i][..4].copy_from_slice(row);
    }
    ImageMoments::from_raw(3, raw)
}

/// The visual task: builds the features from a measurement and computes joint velocities.
#[derive(Debug)]
pub struct ServoLaw {
    task: ServoTask,
    features: FeatureKind,
    ids: Vec<FeatureId>,
    camera: Camera,
    tag_size: f64,
    /// The measurement of the desired image.
    desired: Measurement,
    desired_pose: Pose,
    /// Plane `1/Z = A x + B y + C` of the target at the desired pose (moments).
    desired_plane: [f64; 3],
    desired_area: f64,
    desired_depth: f64,
    mounting: Mounting,
    tracking: Option<IntegralEstimator>,
    error: DVector<f64>,
    joint_command: DVector<f64>,
}

impl ServoLaw {
    /// The law of `config` for a camera `camera` mounted as `mounting` on an arm of `dof`
    /// joints; `desired` is the measurement of the desired image (teach by showing). Errors
    /// when the features do not fit the target, the mounting or the desired measurement.
    pub fn new(
        config: &LawConfig,
        camera: Camera,
        desired: Measurement,
        mounting: Mounting,
        dof: usize,
    ) -> Result<Self, ServoError> {
        let moments = config.features == FeatureKind::PolygonMoments;
        let mode = match mounting {
            // the moment features leave wx, wy free: the law computes a camera twist with those
            // components zero, which the arm's Jacobian then turns into joint velocities
            Mounting::EyeInHand { .. } if moments => ControlMode::EyeInHandCamera,
            Mounting::EyeInHand { .. } => ControlMode::EyeInHandJoint,
            Mounting::EyeToHand { .. } if moments => {
                return Err(invalid("features", "polygon moments are servoed eye-in-hand only"));
            }
            Mounting::EyeToHand { .. } => ControlMode::EyeToHandBase,
        };
        let mut task = ServoTask::new(mode);
        task.set_interaction(config.interaction);
        task.set_gain(match config.gain {
            GainSpec::Constant(c) => Gain::constant(c)?,
            GainSpec::Adaptive { at_zero, at_infinity, slope_at_zero } => {
                Gain::adaptive(at_zero, at_infinity, slope_at_zero)?
            }
        });
        if moments {
            // 4 features (area, centroid, orientation) servo tx, ty, tz and wz: keep wx, wy
            // out of the minimum-norm solution, which would otherwise trade vx for wy.
            task.set_camera_dof([true, true, true, false, false, true]);
        }
        let (tag_size, desired_pose, plane, area) = match (&config.target, &desired) {
            (TargetGeometry::Tag { size }, Measurement::Tag { camera_from_target, .. }) => {
                (*size, *camera_from_target, [0.0; 3], 0.0)
            }
            (TargetGeometry::Square { size }, Measurement::Lines { .. }) => {
                let pose = config.desired;
                let h = 0.5 * size;
                let v = [[-h, -h], [h, -h], [h, h], [-h, h]].map(|p| Vector3::new(p[0], p[1], 0.0));
                let (_, plane) = ImageMoments::from_polygon_model(&pose, &v, 3)?;
                (0.0, pose, plane, 0.0)
            }
            (TargetGeometry::Polygon { vertices }, Measurement::Region { moments }) => {
                let pose = config.desired;
                let v: Vec<Vector3<f64>> =
                    vertices.iter().map(|p| Vector3::new(p[0], p[1], 0.0)).collect();
                let (_, plane) = ImageMoments::from_polygon_model(&pose, &v, 3)?;
                (0.0, pose, plane, moments.area())
            }
            (_, Measurement::Lost { reason }) => {
                return Err(invalid(
                    "desired measurement",
                    format!("the desired image cannot be measured: {reason}"),
                ));
            }
            _ => {
                return Err(invalid(
                    "features",
                    format!("{:?} cannot servo on this target and measurement", config.features),
                ));
            }
        };
        let mut law = Self {
            task,
            features: config.features,
            ids: Vec::new(),
            camera,
            tag_size,
            desired_pose,
            desired_plane: plane,
            desired_area: area,
            desired_depth: desired_pose.translation.vector.z,
            desired: desired.clone(),
            mounting,
            tracking: None,
            error: DVector::zeros(0),
            joint_command: DVector::zeros(dof),
        };
        let current = law.features_of(&desired)?;
        let target = law.desired_features()?;
        for (c, d) in current.into_iter().zip(target) {
            let id = law.task.add_feature(c, d, crate::Selection::ALL)?;
            law.ids.push(id);
        }
        let k = law.task.dimension();
        law.error = DVector::zeros(k);
        if let Some(mu) = config.tracking_mu {
            law.tracking = Some(IntegralEstimator::new(k, mu)?);
        }
        Ok(law)
    }

    /// The desired feature values.
    fn desired_features(&self) -> Result<Vec<VisualFeature>, ServoError> {
        match self.features {
            FeatureKind::Pbvs => Ok(vec![
                TranslationFeature::from_model(
                    TranslationKind::DesiredFromCurrent,
                    &self.desired_pose,
                    &self.desired_pose,
                )?
                .into(),
                ThetaUFeature::zero(RotationKind::DesiredFromCurrent).into(),
            ]),
            FeatureKind::TwoHalfD => {
                let Measurement::Tag { corners, .. } = &self.desired else {
                    return Err(invalid("desired measurement", "2 1/2-D servoes on a tag"));
                };
                let (x, y) = self.tag_centre(corners)?;
                Ok(vec![
                    ImagePoint::new(x, y, self.desired_depth)?.into(),
                    DepthFeature::desired(x, y, self.desired_depth)?.into(),
                    ThetaUFeature::zero(RotationKind::DesiredFromCurrent).into(),
                ])
            }
            _ => self.features_of(&self.desired.clone()),
        }
    }

    /// The image of the tag's centre (normalized): the intersection of the diagonals of its
    /// corners, which a projective map preserves.
    fn tag_centre(&self, c: &[Point2<f64>; 4]) -> Result<(f64, f64), ServoError> {
        let mut n = [(0.0, 0.0); 4];
        for (k, p) in c.iter().enumerate() {
            n[k] = self.unproject(p)?;
        }
        let h = |a: (f64, f64)| Vector3::new(a.0, a.1, 1.0);
        let x = h(n[0]).cross(&h(n[2])).cross(&h(n[1]).cross(&h(n[3])));
        Ok((x.x / x.z, x.y / x.z))
    }

    /// The current features of a measurement.
    fn features_of(&self, m: &Measurement) -> Result<Vec<VisualFeature>, ServoError> {
        match (self.features, m) {
            (FeatureKind::TagCorners, Measurement::Tag { corners, camera_from_target, .. }) => {
                let object = tag_object_points(self.tag_size);
                let mut out = Vec::with_capacity(4);
                for (c, p) in corners.iter().zip(&object) {
                    let (x, y) = self.unproject(c)?;
                    let z = (camera_from_target * p).z;
                    out.push(ImagePoint::new(x, y, z)?.into());
                }
                Ok(out)
            }
            (FeatureKind::Pbvs, Measurement::Tag { camera_from_target, .. }) => Ok(vec![
                TranslationFeature::from_model(
                    TranslationKind::DesiredFromCurrent,
                    camera_from_target,
                    &self.desired_pose,
                )?
                .into(),
                ThetaUFeature::from_model(
                    RotationKind::DesiredFromCurrent,
                    camera_from_target,
                    &self.desired_pose,
                )?
                .into(),
            ]),
            (FeatureKind::TwoHalfD, Measurement::Tag { corners, camera_from_target, .. }) => {
                let (x, y) = self.tag_centre(corners)?;
                let z = camera_from_target.translation.vector.z;
                Ok(vec![
                    ImagePoint::new(x, y, z)?.into(),
                    DepthFeature::new(x, y, z, self.desired_depth)?.into(),
                    ThetaUFeature::from_model(
                        RotationKind::DesiredFromCurrent,
                        camera_from_target,
                        &self.desired_pose,
                    )?
                    .into(),
                ])
            }
            (FeatureKind::PolygonMoments, Measurement::Region { moments }) => {
                let (a, z) = (self.desired_area, self.desired_depth);
                let kinds = [
                    MomentKind::AreaNormalized { area_desired: a, depth_desired: z },
                    MomentKind::CentroidNormalized { area_desired: a, depth_desired: z },
                    MomentKind::Orientation,
                ];
                let moments = image_moments(moments)?;
                kinds
                    .into_iter()
                    .map(|k| Ok(MomentFeature::new(k, moments, self.desired_plane)?.into()))
                    .collect()
            }
            (FeatureKind::SquareLines, Measurement::Lines { lines, .. }) => {
                let [a, b, c] = self.desired_plane;
                let order = self.line_order(m);
                order
                    .into_iter()
                    .zip(self.desired_lines())
                    .map(|(k, (_, theta_desired))| {
                        let (rho, theta, _) = lines[k];
                        // the angle nearest the desired one (no wrap between the two)
                        let theta = theta_desired + wrap_angle(theta - theta_desired);
                        Ok(LineFeature::new(rho, theta, a, b, c)?.into())
                    })
                    .collect()
            }
            (_, Measurement::Lost { reason }) => {
                Err(invalid("measurement", format!("no features to servo on: {reason}")))
            }
            (kind, _) => Err(invalid(
                "measurement",
                format!("features {kind:?} cannot be built from this measurement"),
            )),
        }
    }

    /// The largest image error (pixels) between a measurement and the desired image: the
    /// corners of a tag, or for a region its centroid (and `sqrt(area)` change).
    pub fn image_error_px(&self, m: &Measurement) -> f64 {
        match (m, &self.desired) {
            (Measurement::Tag { corners, .. }, Measurement::Tag { corners: d, .. }) => {
                corners.iter().zip(d).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max)
            }
            (Measurement::Region { moments }, Measurement::Region { moments: d }) => {
                let f = self.camera.intrinsics.fx;
                let centroid = |m: &kinesight_stage::moments::Moments| {
                    (m.m[1][0] / m.m[0][0], m.m[0][1] / m.m[0][0])
                };
                let ((x, y), (xd, yd)) = (centroid(moments), centroid(d));
                let scale = (moments.area().sqrt() - d.area().sqrt()).abs();
                (f * (x - xd)).abs().max((f * (y - yd)).abs()).max(f * scale)
            }
            (Measurement::Lines { pixel_lines, .. }, Measurement::Lines { lines: d, .. }) => {
                // the largest distance of a desired edge's end points to its current line
                let order = self.line_order(m);
                let mut worst = 0.0f64;
                for (k, desired) in order.into_iter().zip(d) {
                    let (rho, theta) = pixel_lines[k];
                    for e in desired.2 {
                        worst = worst.max((e.x * theta.cos() + e.y * theta.sin() - rho).abs());
                    }
                }
                worst
            }
            _ => f64::INFINITY,
        }
    }

    /// The desired lines' `(rho, theta)`.
    fn desired_lines(&self) -> [(f64, f64); 4] {
        match &self.desired {
            Measurement::Lines { lines, .. } => lines.map(|l| (l.0, l.1)),
            _ => [(0.0, 0.0); 4],
        }
    }

    /// For each desired line, the index of the current line whose normal is nearest in angle
    /// (the edges are 90 degrees apart: unambiguous for rotations below 45 degrees).
    fn line_order(&self, m: &Measurement) -> [usize; 4] {
        let Measurement::Lines { lines, .. } = m else { return [0, 1, 2, 3] };
        self.desired_lines().map(|(_, td)| {
            (0..4)
                .min_by(|&i, &j| {
                    wrap_angle(lines[i].1 - td).abs().total_cmp(&wrap_angle(lines[j].1 - td).abs())
                })
                .expect("4 lines")
        })
    }

    /// Joint velocities from a measurement: `q' = -lambda (L cVe eJe)^+ e` [6.5] eye-in-hand,
    /// `J1 = -L cVf fVe eJe` [6.10] eye-to-hand.
    pub fn joint_velocities(
        &mut self,
        m: &Measurement,
        world_from_flange: &Pose,
        ee_jacobian: &Matrix6xX<f64>,
    ) -> Result<&DVector<f64>, ServoError> {
        let features = self.features_of(m)?;
        for (f, id) in features.into_iter().zip(&self.ids) {
            self.task.set_current(*id, f)?;
        }
        match self.mounting {
            Mounting::EyeInHand { flange_from_camera } => {
                self.task.set_camera_from_ee(twist_transform(&flange_from_camera.inverse()));
            }
            Mounting::EyeToHand { world_from_camera } => {
                self.task.set_camera_from_base(twist_transform(&world_from_camera.inverse()));
                self.task.set_base_from_ee(twist_transform(world_from_flange));
            }
        }
        if self.task.mode() != ControlMode::EyeInHandCamera {
            self.task.set_ee_jacobian(ee_jacobian)?;
        }
        self.task.compute_control_law()?;
        if let Some(tracking) = &mut self.tracking {
            self.error.copy_from(self.task.error());
            let de_dt = tracking.update(&self.error)?;
            self.task.add_feedforward(de_dt.as_slice())?;
        }
        let command = self.task.command()?;
        if self.task.mode() != ControlMode::EyeInHandCamera {
            return Ok(command);
        }
        // q' = (cVe eJe)^+ v_c
        let Mounting::EyeInHand { flange_from_camera } = self.mounting else {
            return Err(invalid("mounting", "a camera-twist law needs an eye-in-hand camera"));
        };
        let camera_jacobian = twist_transform(&flange_from_camera.inverse()) * ee_jacobian;
        let inverse = camera_jacobian
            .pseudo_inverse(1e-9)
            .map_err(|_| invalid("arm Jacobian", "it has no pseudo-inverse"))?;
        self.joint_command = inverse * command;
        Ok(&self.joint_command)
    }

    /// The camera twist (camera frame, `[v; omega]`) that joint velocities `qd` give an
    /// eye-in-hand camera: `v_c = cVe eJe qd` [6.5]; `None` eye-to-hand.
    pub fn camera_twist(&self, qd: &[f64], ee_jacobian: &Matrix6xX<f64>) -> Option<[f64; 6]> {
        let Mounting::EyeInHand { flange_from_camera } = self.mounting else { return None };
        if qd.len() != ee_jacobian.ncols() {
            return None;
        }
        let qd = nalgebra::DVectorView::from_slice(qd, qd.len());
        let v = twist_transform(&flange_from_camera.inverse()) * (ee_jacobian * qd);
        Some([v[0], v[1], v[2], v[3], v[4], v[5]])
    }

    /// The measurement of the desired image (the desired features' source).
    pub fn desired(&self) -> &Measurement {
        &self.desired
    }

    /// The task (diagnostics, error vector).
    pub fn task(&self) -> &ServoTask {
        &self.task
    }

    fn unproject(&self, p: &Point2<f64>) -> Result<(f64, f64), ServoError> {
        self.camera
            .unproject(p.x, p.y)
            .map_err(|e| invalid("image point", format!("({}, {}): {e}", p.x, p.y)))
    }
}

impl Law for ServoLaw {
    fn command(
        &mut self,
        measurement: &Measurement,
        arm: &ArmState,
    ) -> Result<LawOutput<'_>, StageError> {
        self.joint_velocities(measurement, &arm.world_from_flange, &arm.ee_jacobian)?;
        let camera_law = self.task.mode() == ControlMode::EyeInHandCamera;
        let d = self.task.diagnostics();
        let singular = d.rank_deficient.then(|| (d.rank, d.task_dim.min(d.dof).min(6)));
        let joint_velocities = if camera_law {
            self.joint_command.as_slice()
        } else {
            self.task.command()?.as_slice()
        };
        Ok(LawOutput { joint_velocities, error: self.task.error().as_slice(), singular })
    }

    fn image_error_px(&self, measurement: &Measurement) -> f64 {
        ServoLaw::image_error_px(self, measurement)
    }

    fn camera_twist(&self, qd: &[f64], arm: &ArmState) -> Option<[f64; 6]> {
        ServoLaw::camera_twist(self, qd, &arm.ee_jacobian)
    }

    fn desired(&self) -> &Measurement {
        &self.desired
    }
}

/// `a` brought into `(-pi, pi]`.
fn wrap_angle(a: f64) -> f64 {
    let t = a.rem_euclid(std::f64::consts::TAU);
    if t > std::f64::consts::PI { t - std::f64::consts::TAU } else { t }
}
