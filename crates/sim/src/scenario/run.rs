//! The stages of the closed loop and the lock-step runner.
//!
//! The stages are separate so the pipeline can put each on its own thread: [`SceneSource`]
//! (render from the robot's state), [`Perception`] (detect and estimate), [`ServoLaw`] (features,
//! interaction matrix, joint velocities) and the [`SimulatedRobot`]. [`ClosedLoop`] runs them one
//! after the other, which is deterministic: the same scenario gives the same records.

use kinesight_camera::Camera;
use kinesight_robot::ik::{IkOptions, IkSolver};
use kinesight_robot::{Frame as JacobianFrame, KinematicsData, Robot as Model};
use kinesight_servo::feature::{
    DepthFeature, ImageMoments, ImagePoint, LineFeature, MAX_MOMENT_ORDER, MomentFeature,
    MomentKind, RotationKind, ThetaUFeature, TranslationFeature, TranslationKind,
};
use kinesight_servo::scenario::GainSpec;
use kinesight_servo::{ControlMode, FeatureId, Gain, IntegralEstimator, ServoTask, VisualFeature};
use kinesight_spatial::{Pose, Twist, exp_se3, pose_to_vector, twist_transform};
use kinesight_vision::lines::{LineConfig, LineDetector};
use kinesight_vision::moments::{Polarity, binary_moments, threshold};
use kinesight_vision::pose::{VvsSettings, tag_object_points, tag_pose};
use kinesight_vision::{CTagDetector, DetectorConfig, GrayImage, TagDetector, TagFamily};
use nalgebra::{DVector, Matrix6xX, Point2, Vector3};
use serde::Serialize;

use super::ScenarioError;
use super::spec::{FaultPolicy, FeatureKind, Mount, PatternSpec, ScenarioSpec};
use crate::plant::PlantConfig;
use crate::render::{EyeInHand, EyeToHand, Frame, RenderSettings, Renderer, Scene, Target};
use crate::robot::{JointCommand, Robot, SimulatedRobot};

/// Gray level of the scene behind the targets.
const BACKGROUND: u8 = 160;
/// The sheet a polygon or square is printed on, as a margin around it (fraction of its size).
const SHEET_MARGIN: f64 = 0.5;

/// Where the targets are: in the world (eye-in-hand) or on the flange (eye-to-hand).
#[derive(Debug, Clone, Copy)]
enum Mounting {
    EyeInHand(EyeInHand),
    EyeToHand { world_from_camera: Pose },
}

/// The simulated camera and its scene: renders a frame from the robot's flange pose.
#[derive(Debug, Clone)]
pub struct SceneSource {
    renderer: Renderer,
    scene: Scene,
    mounting: Mounting,
    /// Per target: its pose at t = 0 (`world_from_target`, or `flange_from_target` eye-to-hand)
    /// and its constant world twist.
    placements: Vec<(Pose, Option<Twist>)>,
    frame: Frame,
}

impl SceneSource {
    fn new(spec: &ScenarioSpec, camera: Camera, model: &Model) -> Result<Self, ScenarioError> {
        let settings = RenderSettings {
            noise_sigma: spec.camera.noise_sigma,
            seed: spec.camera.seed,
            ..RenderSettings::default()
        };
        let renderer = Renderer::new(camera, settings)?;
        let mut kinematics = model.kinematics_data();
        let mut flange_at = |field: &str, q: &[f64]| -> Result<Pose, ScenarioError> {
            if q.len() != model.dof() {
                return Err(ScenarioError::spec(
                    &spec.name,
                    format!("field `{field}`: {} values for {} joints", q.len(), model.dof()),
                ));
            }
            Ok(*model.forward_kinematics(q, &mut kinematics)?)
        };
        let mounting = match spec.camera.mount {
            Mount::EyeInHand => Mounting::EyeInHand(EyeInHand {
                flange_from_camera: spec.camera.flange_from_camera.unwrap_or_default().pose(),
            }),
            Mount::EyeToHand => Mounting::EyeToHand {
                world_from_camera: match (&spec.camera.world_from_camera, &spec.camera.seen_from) {
                    (Some(p), _) => p.pose(),
                    (None, Some(seen)) => {
                        let flange_from_target = spec.targets[0].pose.unwrap_or_default().pose();
                        flange_at("camera.seen_from.q", &seen.q)?
                            * flange_from_target
                            * seen.camera_from_target.pose().inverse()
                    }
                    (None, None) => {
                        return Err(ScenarioError::spec(
                            &spec.name,
                            "field `camera.world_from_camera`: an eye-to-hand camera needs it or \
                             `camera.seen_from`",
                        ));
                    }
                },
            },
        };
        let mut scene = Scene::new(BACKGROUND);
        let mut placements = Vec::new();
        for (k, t) in spec.targets.iter().enumerate() {
            scene.add(target_of(&t.pattern)?, Pose::identity());
            let pose = match (&t.pose, &t.seen_from, mounting) {
                (Some(p), _, _) => p.pose(),
                (None, Some(seen), Mounting::EyeInHand(m)) => {
                    let world_from_flange =
                        flange_at(&format!("targets[{k}].seen_from.q"), &seen.q)?;
                    m.world_from_camera(&world_from_flange) * seen.camera_from_target.pose()
                }
                _ => {
                    return Err(ScenarioError::spec(
                        &spec.name,
                        format!(
                            "field `targets[{k}]`: give `pose`, or `seen_from` with an \
                             eye-in-hand camera"
                        ),
                    ));
                }
            };
            placements.push((pose, t.velocity.map(|v| Twist::from_column_slice(&v))));
        }
        let frame = renderer.new_frame();
        Ok(Self { renderer, scene, mounting, placements, frame })
    }

    /// The last rendered frame.
    pub fn last_frame(&self) -> &Frame {
        &self.frame
    }

    /// The camera model.
    pub fn camera(&self) -> &Camera {
        self.renderer.camera()
    }

    /// Target `k`'s pose at time `t`: `world_from_target` (eye-in-hand) or
    /// `flange_from_target` (eye-to-hand).
    fn placement(&self, k: usize, t: f64) -> Pose {
        let (pose, velocity) = &self.placements[k];
        match velocity {
            // a constant twist in the world frame: T(t) = exp(V t) T(0)
            Some(v) => exp_se3(v, t) * pose,
            None => *pose,
        }
    }

    /// The true `camera_from_target` of target `k` at time `t` with the flange at
    /// `world_from_flange`.
    pub fn camera_from_target(&self, k: usize, t: f64, world_from_flange: &Pose) -> Pose {
        let placement = self.placement(k, t);
        match self.mounting {
            Mounting::EyeInHand(m) => m.camera_from_target(world_from_flange, &placement),
            Mounting::EyeToHand { world_from_camera } => {
                EyeToHand { world_from_camera, flange_from_target: placement }
                    .camera_from_target(world_from_flange)
            }
        }
    }

    /// The camera in the world at this flange pose.
    pub fn world_from_camera(&self, world_from_flange: &Pose) -> Pose {
        match self.mounting {
            Mounting::EyeInHand(m) => m.world_from_camera(world_from_flange),
            Mounting::EyeToHand { world_from_camera } => world_from_camera,
        }
    }

    /// Renders the scene at time `t` with the flange at `world_from_flange`.
    pub fn render(&mut self, t: f64, world_from_flange: &Pose) -> Result<&Frame, ScenarioError> {
        for k in 0..self.placements.len() {
            self.scene.objects[k].camera_from_target =
                self.camera_from_target(k, t, world_from_flange);
        }
        self.scene.world_from_camera = Some(self.world_from_camera(world_from_flange));
        self.renderer.render_frame(&self.scene, &mut self.frame)?;
        Ok(&self.frame)
    }

    /// Renders the scene as seen with target 0 at `camera_from_target0` (the others keep their
    /// place relative to it, at t = 0): the desired image.
    pub fn render_relative(&mut self, camera_from_target0: &Pose) -> Result<&Frame, ScenarioError> {
        let target0_inverse = self.placement(0, 0.0).inverse();
        for k in 0..self.placements.len() {
            self.scene.objects[k].camera_from_target =
                camera_from_target0 * target0_inverse * self.placement(k, 0.0);
        }
        self.scene.world_from_camera = None;
        self.renderer.render_frame(&self.scene, &mut self.frame)?;
        Ok(&self.frame)
    }
}

fn target_of(pattern: &PatternSpec) -> Result<Target, ScenarioError> {
    Ok(match pattern {
        PatternSpec::Apriltag { family, id, size } => {
            let family: TagFamily = family.parse()?;
            Target::tag(family, *id, *size)?
        }
        PatternSpec::Square { size } => {
            let h = 0.5 * size;
            let s = h * (1.0 + 2.0 * SHEET_MARGIN);
            Target::polygon(&[[-h, -h], [h, -h], [h, h], [-h, h]], 0, Some(([-s, s, -s, s], 255)))?
        }
        PatternSpec::Polygon { vertices } => {
            let r = vertices.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
            let s = r * (1.0 + SHEET_MARGIN);
            Target::polygon(vertices, 0, Some(([-s, s, -s, s], 255)))?
        }
    })
}

/// What perception made of one image.
#[derive(Debug, Clone, PartialEq)]
pub enum Measurement {
    /// The servoed tag: its corners (pixels, detector order) and the better pose solution.
    Tag {
        /// Corners, pixels.
        corners: [Point2<f64>; 4],
        /// `camera_from_target`, refined by VVS.
        camera_from_target: Pose,
        /// RMS reprojection error of that pose, pixels.
        reprojection_error: f64,
    },
    /// The moments (normalized coordinates, orders 0-3) of the dark region.
    Region {
        /// The moments (boxed: they are 10 times larger than a tag measurement).
        moments: Box<ImageMoments>,
    },
    /// The 4 edges of the square (the 4 strongest lines), sorted by `theta`.
    Lines {
        /// `(rho, theta)` in normalized coordinates, the normal from dark to bright, and the
        /// line's end points (undistorted pixels).
        lines: [(f64, f64, [Point2<f64>; 2]); 4],
        /// The same lines in undistorted pixels `(rho_px, theta_px)`.
        pixel_lines: [(f64, f64); 4],
    },
    /// Nothing usable in the image.
    Lost {
        /// Why.
        reason: String,
    },
}

/// The perception stage: the AprilTag 3 C detector and planar pose, or region moments.
#[derive(Debug)]
pub struct Perception {
    camera: Camera,
    features: FeatureKind,
    detector: Option<CTagDetector>,
    tag: Option<(u32, f64)>,
    lines: Option<LineDetector>,
    vvs: VvsSettings,
}

impl Perception {
    fn new(spec: &ScenarioSpec, camera: Camera) -> Result<Self, ScenarioError> {
        let (detector, tag) = match &spec.targets[0].pattern {
            PatternSpec::Apriltag { family, id, size } => {
                let family: TagFamily = family.parse()?;
                let config = DetectorConfig { families: vec![family], ..DetectorConfig::default() };
                (Some(CTagDetector::new(config)?), Some((*id, *size)))
            }
            _ => (None, None),
        };
        let lines = match spec.servo.features {
            FeatureKind::SquareLines => Some(LineDetector::new(LineConfig::default())?),
            _ => None,
        };
        Ok(Self {
            camera,
            features: spec.servo.features,
            detector,
            tag,
            lines,
            vvs: VvsSettings::default(),
        })
    }

    /// Measures one image.
    pub fn measure(&mut self, image: &GrayImage) -> Result<Measurement, ScenarioError> {
        if let (Some(detector), Some((id, size))) = (self.detector.as_mut(), self.tag) {
            let detections = detector.detect(image)?;
            let Some(d) = detections.iter().find(|d| d.id == id) else {
                return Ok(Measurement::Lost { reason: format!("tag {id} not detected") });
            };
            let poses = tag_pose(&d.corners, &self.camera.intrinsics, size, &self.vvs)?;
            return Ok(Measurement::Tag {
                corners: d.corners,
                camera_from_target: poses.best.camera_from_object,
                reprojection_error: poses.best.reprojection_error,
            });
        }
        if let Some(detector) = self.lines.as_mut() {
            let found = detector.detect(image, &self.camera)?;
            // the square's edges (black on white) are the 4 strongest steps; the sheet's edges
            // (white on the gray background) are weaker; short pieces (a corner's edge
            // pixels can give one of higher contrast than the sides) are not the square's
            let longest = found.iter().map(|l| l.length).fold(0.0, f64::max);
            let mut best: Vec<&kinesight_vision::ImageLine> =
                found.iter().filter(|l| l.length >= 0.25 * longest).collect();
            best.sort_by(|a, b| b.contrast.total_cmp(&a.contrast));
            if best.len() < 4 {
                return Ok(Measurement::Lost {
                    reason: format!("{} lines found, the square needs 4", best.len()),
                });
            }
            best.truncate(4);
            best.sort_by(|a, b| a.theta.total_cmp(&b.theta));
            let lines = std::array::from_fn(|k| (best[k].rho, best[k].theta, best[k].ends));
            let pixel_lines = std::array::from_fn(|k| (best[k].rho_px, best[k].theta_px));
            return Ok(Measurement::Lines { lines, pixel_lines });
        }
        debug_assert_eq!(self.features, FeatureKind::PolygonMoments);
        let binary = threshold(image, BACKGROUND / 2, Polarity::Dark);
        let pixel = binary_moments(&binary);
        if !(pixel.area() > 0.0) {
            return Ok(Measurement::Lost { reason: "no dark region in the image".into() });
        }
        Ok(Measurement::Region { moments: Box::new(normalized_moments(&pixel, &self.camera)?) })
    }
}

/// Moments of a region in normalized coordinates `x = (u - cx) / fx`, `y = (v - cy) / fy` from
/// its pixel moments: `m'_ij = sum_ab C(i,a) C(j,b) (-cx)^(i-a) (-cy)^(j-b) m_ab / (fx^(i+1)
/// fy^(j+1))` (the area element is `du dv / (fx fy)`), up to order 3. Distortion is ignored.
fn normalized_moments(
    pixel: &kinesight_vision::moments::Moments,
    camera: &Camera,
) -> Result<ImageMoments, ScenarioError> {
    let k = &camera.intrinsics;
    let (fx, fy, cx, cy) = (k.fx, k.fy, k.cx, k.cy);
    let binomial = |n: usize, r: usize| -> f64 {
        (0..r).fold(1.0, |c, i| c * (n - i) as f64 / (i + 1) as f64)
    };
    let mut m = [[0.0; MAX_MOMENT_ORDER + 1]; MAX_MOMENT_ORDER + 1];
    for i in 0..=3 {
        for j in 0..=3 - i {
            let mut sum = 0.0;
            for a in 0..=i {
                for b in 0..=j {
                    sum += binomial(i, a)
                        * binomial(j, b)
                        * (-cx).powi((i - a) as i32)
                        * (-cy).powi((j - b) as i32)
                        * pixel.m(a, b);
                }
            }
            m[i][j] = sum / (fx.powi(i as i32 + 1) * fy.powi(j as i32 + 1));
        }
    }
    Ok(ImageMoments::from_raw(3, m)?)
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
    fn new(
        spec: &ScenarioSpec,
        camera: Camera,
        desired: Measurement,
        mounting: Mounting,
        dof: usize,
    ) -> Result<Self, ScenarioError> {
        let moments = spec.servo.features == FeatureKind::PolygonMoments;
        let mode = match mounting {
            // the moment features leave wx, wy free: the law computes a camera twist with those
            // components zero, which the arm's Jacobian then turns into joint velocities
            Mounting::EyeInHand(_) if moments => ControlMode::EyeInHandCamera,
            Mounting::EyeInHand(_) => ControlMode::EyeInHandJoint,
            Mounting::EyeToHand { .. } if moments => {
                return Err(ScenarioError::spec(
                    &spec.name,
                    "field `servo.features`: polygon moments are servoed eye-in-hand only",
                ));
            }
            Mounting::EyeToHand { .. } => ControlMode::EyeToHandBase,
        };
        let mut task = ServoTask::new(mode);
        task.set_interaction(spec.servo.interaction);
        task.set_gain(match spec.servo.gain {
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
        let (tag_size, desired_pose, plane, area) = match (&spec.targets[0].pattern, &desired) {
            (PatternSpec::Apriltag { size, .. }, Measurement::Tag { camera_from_target, .. }) => {
                (*size, *camera_from_target, [0.0; 3], 0.0)
            }
            (PatternSpec::Square { size }, Measurement::Lines { .. }) => {
                let pose = spec.servo.desired.pose();
                let h = 0.5 * size;
                let v = [[-h, -h], [h, -h], [h, h], [-h, h]].map(|p| Vector3::new(p[0], p[1], 0.0));
                let (_, plane) = ImageMoments::from_polygon_model(&pose, &v, 3)?;
                (0.0, pose, plane, 0.0)
            }
            (PatternSpec::Polygon { vertices }, Measurement::Region { moments }) => {
                let pose = spec.servo.desired.pose();
                let v: Vec<Vector3<f64>> =
                    vertices.iter().map(|p| Vector3::new(p[0], p[1], 0.0)).collect();
                let (_, plane) = ImageMoments::from_polygon_model(&pose, &v, 3)?;
                (0.0, pose, plane, moments.area())
            }
            (_, Measurement::Lost { reason }) => {
                return Err(ScenarioError::spec(
                    &spec.name,
                    format!("the desired image cannot be measured: {reason}"),
                ));
            }
            _ => {
                return Err(ScenarioError::spec(
                    &spec.name,
                    format!(
                        "field `servo.features`: {:?} cannot servo on target 0's pattern",
                        spec.servo.features
                    ),
                ));
            }
        };
        let mut law = Self {
            task,
            features: spec.servo.features,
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
            let id = law.task.add_feature(c, d, kinesight_servo::Selection::ALL)?;
            law.ids.push(id);
        }
        let k = law.task.dimension();
        law.error = DVector::zeros(k);
        if let Some(mu) = spec.servo.tracking_mu {
            law.tracking = Some(IntegralEstimator::new(k, mu)?);
        }
        Ok(law)
    }

    /// The desired feature values.
    fn desired_features(&self) -> Result<Vec<VisualFeature>, ScenarioError> {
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
                let Measurement::Tag { corners, .. } = &self.desired else { unreachable!() };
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
    fn tag_centre(&self, c: &[Point2<f64>; 4]) -> Result<(f64, f64), ScenarioError> {
        let mut n = [(0.0, 0.0); 4];
        for (k, p) in c.iter().enumerate() {
            n[k] = self.camera.unproject(p.x, p.y)?;
        }
        let h = |a: (f64, f64)| Vector3::new(a.0, a.1, 1.0);
        let x = h(n[0]).cross(&h(n[2])).cross(&h(n[1]).cross(&h(n[3])));
        Ok((x.x / x.z, x.y / x.z))
    }

    /// The current features of a measurement.
    fn features_of(&self, m: &Measurement) -> Result<Vec<VisualFeature>, ScenarioError> {
        match (self.features, m) {
            (FeatureKind::TagCorners, Measurement::Tag { corners, camera_from_target, .. }) => {
                let object = tag_object_points(self.tag_size);
                let mut out = Vec::with_capacity(4);
                for (c, p) in corners.iter().zip(&object) {
                    let (x, y) = self.camera.unproject(c.x, c.y)?;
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
                kinds
                    .into_iter()
                    .map(|k| Ok(MomentFeature::new(k, **moments, self.desired_plane)?.into()))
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
                Err(ScenarioError::spec("servo", format!("no features to servo on: {reason}")))
            }
            (kind, _) => Err(ScenarioError::spec(
                "servo",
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
                let (x, y) = moments.centroid();
                let (xd, yd) = d.centroid();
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
    ) -> Result<&DVector<f64>, ScenarioError> {
        let features = self.features_of(m)?;
        for (f, id) in features.into_iter().zip(&self.ids) {
            self.task.set_current(*id, f)?;
        }
        match self.mounting {
            Mounting::EyeInHand(mount) => {
                self.task.set_camera_from_ee(twist_transform(&mount.flange_from_camera.inverse()));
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
        let Mounting::EyeInHand(mount) = self.mounting else { unreachable!("checked in new") };
        let camera_jacobian = twist_transform(&mount.flange_from_camera.inverse()) * ee_jacobian;
        let inverse = camera_jacobian.pseudo_inverse(1e-9).map_err(|_| {
            ScenarioError::spec("servo", "the arm's Jacobian has no pseudo-inverse")
        })?;
        self.joint_command = inverse * command;
        Ok(&self.joint_command)
    }

    /// The camera twist (camera frame, `[v; omega]`) that joint velocities `qd` give an
    /// eye-in-hand camera: `v_c = cVe eJe qd` [6.5]; `None` eye-to-hand.
    pub fn camera_twist(
        &self,
        qd: &DVector<f64>,
        ee_jacobian: &Matrix6xX<f64>,
    ) -> Option<[f64; 6]> {
        let Mounting::EyeInHand(mount) = self.mounting else { return None };
        let v = twist_transform(&mount.flange_from_camera.inverse()) * (ee_jacobian * qd);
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
}

/// Why a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum StopReason {
    /// The image error fell below the threshold.
    Converged,
    /// `stop.max_iterations` frames went by.
    MaxIterations,
    /// Perception lost the features; the robot was commanded to stop at once.
    FeaturesLost {
        /// What perception said.
        reason: String,
    },
    /// The law's Jacobian lost rank (a singular configuration); the robot was stopped.
    SingularLaw {
        /// Its rank.
        rank: usize,
        /// The rank it needs.
        needed: usize,
    },
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Converged => write!(f, "converged"),
            StopReason::MaxIterations => write!(f, "iteration limit reached"),
            StopReason::FeaturesLost { reason } => write!(f, "features lost: {reason}"),
            StopReason::SingularLaw { rank, needed } => {
                write!(f, "singular law: rank {rank} of {needed}")
            }
        }
    }
}

/// One frame of a run (all values from the lock-step loop: identical run to run).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameRecord {
    /// Frame number.
    pub iteration: usize,
    /// Simulation time at the frame (s).
    pub time: f64,
    /// Largest image error against the desired image (pixels).
    pub image_error_px: f64,
    /// `||e||` of the task.
    pub error_norm: f64,
    /// True translation error `|t - t*|` of `camera_from_target` (m).
    pub translation_error: f64,
    /// True rotation error (deg).
    pub rotation_error_deg: f64,
    /// Estimated minus true pose (translation, m) when a tag pose was estimated.
    pub pose_estimate_error: Option<f64>,
    /// Joint positions.
    pub q: Vec<f64>,
    /// Joint velocities commanded by the law.
    pub qd_command: Vec<f64>,
    /// `|qd_cmd - qd|` of the joint-level loop at the frame (rad/s): how well the arm follows
    /// the previous command.
    pub velocity_tracking_error: f64,
    /// Why the arm is held still at this frame (`stop.on_fault = "wait"`), if it is.
    pub held: Option<String>,
}

/// The outcome of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScenarioReport {
    /// The scenario's name.
    pub name: String,
    /// Frames processed.
    pub iterations: usize,
    /// Why it ended.
    pub stop: StopReason,
    /// Whether it converged.
    pub converged: bool,
    /// Final image error (pixels).
    pub final_image_error_px: f64,
    /// Final true translation error of `camera_from_target` against the desired pose (m).
    pub final_translation_error: f64,
    /// Final true rotation error (deg).
    pub final_rotation_error_deg: f64,
    /// Largest joint-velocity tracking error of the computed-torque loop (rad/s).
    pub max_velocity_tracking_error: f64,
    /// RMS joint-velocity tracking error (rad/s).
    pub rms_velocity_tracking_error: f64,
    /// Plant steps in which a joint stop was hit.
    pub joint_limit_hits: u64,
    /// Every frame.
    pub frames: Vec<FrameRecord>,
}

/// The arm at a frame: what the source renders from and the law needs.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmState {
    /// Robot time (s).
    pub time: f64,
    /// Joint positions.
    pub q: DVector<f64>,
    /// Joint velocities.
    pub qd: DVector<f64>,
    /// Joint torques applied over the last plant step.
    pub tau: DVector<f64>,
    /// The flange (tool frame) in the world.
    pub world_from_flange: Pose,
    /// The tool Jacobian `eJe` (6 x n, tool frame).
    pub ee_jacobian: Matrix6xX<f64>,
    /// The joint-velocity tracking error of the last plant step (rad/s).
    pub velocity_tracking_error: f64,
}

/// The simulated arm stage: the plant under computed torque, and its forward model.
#[derive(Debug, Clone)]
pub struct Arm {
    /// The plant and its joint-level controller.
    pub robot: SimulatedRobot,
    model: Model,
    kinematics: KinematicsData,
    steps_per_frame: usize,
}

impl Arm {
    /// The state the other stages see.
    pub fn state(&mut self) -> Result<ArmState, ScenarioError> {
        let q = self.robot.state().q.clone();
        let world_from_flange =
            *self.model.forward_kinematics(q.as_slice(), &mut self.kinematics)?;
        let ee_jacobian =
            self.model.jacobian(q.as_slice(), &mut self.kinematics, JacobianFrame::Tool)?.clone();
        let state = self.robot.plant().state();
        Ok(ArmState {
            time: state.time,
            q,
            qd: state.qd.clone(),
            tau: state.tau.clone(),
            world_from_flange,
            ee_jacobian,
            velocity_tracking_error: self.robot.velocity_tracking().last,
        })
    }

    /// Commands joint velocities and lets one frame period pass (the plant's steps).
    pub fn follow(&mut self, qd: &[f64]) -> Result<(), ScenarioError> {
        self.robot.command(JointCommand::Velocity(qd))?;
        for _ in 0..self.steps_per_frame {
            self.robot.step()?;
        }
        Ok(())
    }

    /// Commands joint velocities and lets one plant step pass (real-time loops).
    pub fn step_once(&mut self, qd: Option<&[f64]>) -> Result<(), ScenarioError> {
        if let Some(qd) = qd {
            self.robot.command(JointCommand::Velocity(qd))?;
        }
        self.robot.step()?;
        Ok(())
    }

    /// Plant steps per camera frame.
    pub fn steps_per_frame(&self) -> usize {
        self.steps_per_frame
    }

    /// The robot model.
    pub fn model(&self) -> &Model {
        &self.model
    }
}

/// What the supervisor decided for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// Joint velocities to command (zero when the run stops for safety).
    pub qd: DVector<f64>,
    /// The frame's record.
    pub record: FrameRecord,
    /// Why the run ends after this frame, if it does.
    pub stop: Option<StopReason>,
}

/// The per-frame logic around the law: safety stop when the features are lost, saturation,
/// convergence and the iteration limit, and the frame's record.
#[derive(Debug, Clone)]
pub struct Supervisor {
    threshold_px: f64,
    max_iterations: usize,
    max_joint_velocity: Option<Vec<f64>>,
    desired_pose: Pose,
    iteration: usize,
    on_fault: FaultPolicy,
}

impl Supervisor {
    /// Decides the command for a measurement of the frame taken at `arm`, whose true
    /// `camera_from_target` (of the servoed target) is `truth`.
    pub fn decide(
        &mut self,
        law: &mut ServoLaw,
        measurement: &Measurement,
        arm: &ArmState,
        truth: &Pose,
    ) -> Result<Decision, ScenarioError> {
        let (te, re) = pose_error(truth, &self.desired_pose);
        let mut record = FrameRecord {
            iteration: self.iteration,
            time: arm.time,
            image_error_px: law.image_error_px(measurement),
            error_norm: f64::NAN,
            translation_error: te,
            rotation_error_deg: re,
            pose_estimate_error: match measurement {
                Measurement::Tag { camera_from_target, .. } => {
                    Some((camera_from_target.translation.vector - truth.translation.vector).norm())
                }
                _ => None,
            },
            q: arm.q.iter().copied().collect(),
            qd_command: Vec::new(),
            velocity_tracking_error: arm.velocity_tracking_error,
            held: None,
        };
        self.iteration += 1;
        let mut qd = DVector::zeros(arm.q.len());
        let mut stop = None;
        if let Measurement::Lost { reason } = measurement {
            // safety: the arm is commanded to stop within this control period
            stop = Some(StopReason::FeaturesLost { reason: reason.clone() });
        } else {
            qd.copy_from(law.joint_velocities(
                measurement,
                &arm.world_from_flange,
                &arm.ee_jacobian,
            )?);
            if let Some(max) = &self.max_joint_velocity {
                kinesight_servo::saturate_velocities(qd.as_mut_slice(), max);
            }
            record.error_norm = law.task().error().norm();
            let d = law.task().diagnostics();
            if d.rank_deficient {
                // the pseudo-inverse dropped directions: do not move along what is left
                qd.fill(0.0);
                let needed = d.task_dim.min(d.dof).min(6);
                stop = Some(StopReason::SingularLaw { rank: d.rank, needed });
            } else if record.image_error_px < self.threshold_px {
                stop = Some(StopReason::Converged);
                qd.fill(0.0);
            }
        }
        if self.on_fault == FaultPolicy::Wait
            && let Some(fault @ (StopReason::FeaturesLost { .. } | StopReason::SingularLaw { .. })) =
                &stop
        {
            record.held = Some(fault.to_string());
            stop = None;
        }
        if stop.is_none() && self.iteration >= self.max_iterations {
            stop = Some(StopReason::MaxIterations);
        }
        record.qd_command = qd.iter().copied().collect();
        Ok(Decision { qd, record, stop })
    }

    /// Frames decided so far.
    pub fn iterations(&self) -> usize {
        self.iteration
    }
}

/// Every stage of a scenario, for a caller (the pipeline) that runs them on threads.
#[derive(Debug)]
pub struct Stages {
    /// The scenario's name.
    pub name: String,
    /// The camera and scene.
    pub source: SceneSource,
    /// Detector and pose.
    pub perception: Perception,
    /// The visual task.
    pub law: ServoLaw,
    /// Safety, convergence, records.
    pub supervisor: Supervisor,
    /// The arm.
    pub arm: Arm,
    /// The camera's frame period (s).
    pub frame_period: f64,
}

impl Stages {
    /// The report of a run from its records and the arm's statistics.
    pub fn report(&self, frames: Vec<FrameRecord>, stop: StopReason) -> ScenarioReport {
        ScenarioReport::new(&self.name, frames, stop, &self.arm)
    }
}

impl ScenarioReport {
    /// The report of a run from its records and the arm's statistics.
    pub fn new(name: &str, frames: Vec<FrameRecord>, stop: StopReason, arm: &Arm) -> Self {
        let last = frames.last().cloned().unwrap_or(FrameRecord {
            iteration: 0,
            time: 0.0,
            image_error_px: f64::NAN,
            error_norm: f64::NAN,
            translation_error: f64::NAN,
            rotation_error_deg: f64::NAN,
            pose_estimate_error: None,
            q: Vec::new(),
            qd_command: Vec::new(),
            velocity_tracking_error: f64::NAN,
            held: None,
        });
        let tracking = arm.robot.velocity_tracking();
        ScenarioReport {
            name: name.to_string(),
            iterations: frames.len(),
            converged: stop == StopReason::Converged,
            final_image_error_px: last.image_error_px,
            final_translation_error: last.translation_error,
            final_rotation_error_deg: last.rotation_error_deg,
            max_velocity_tracking_error: tracking.max,
            rms_velocity_tracking_error: tracking.rms(),
            joint_limit_hits: arm.robot.plant().events().limit_hits,
            stop,
            frames,
        }
    }
}

/// The stages in lock step on one thread: deterministic, the same records run after run.
#[derive(Debug)]
pub struct ClosedLoop {
    /// The stages.
    pub stages: Stages,
}

impl ClosedLoop {
    /// Checks the scenario ([`ScenarioSpec::validate`]), builds every stage and measures the
    /// desired image.
    pub fn new(spec: &ScenarioSpec, origin: &str) -> Result<Self, ScenarioError> {
        spec.validate(origin)?;
        let model = kinesight_robot::description::load(&spec.robot.file)?;
        if let Some(v) = &spec.robot.max_joint_velocity
            && v.len() != model.dof()
        {
            return Err(ScenarioError::spec(
                origin,
                format!("field `robot.max_joint_velocity`: {} values for {}", v.len(), model.dof()),
            ));
        }
        let camera = Camera::load(&spec.camera.file)?;
        let config = PlantConfig { dt: spec.robot.plant_dt, ..PlantConfig::default() };
        let mut robot = SimulatedRobot::with_computed_torque(
            model.clone(),
            config,
            spec.robot.controller_omega,
        )?;
        let source = SceneSource::new(spec, camera, &model)?;
        let q0 = initial_joints(spec, origin, &model, &source)?;
        robot.set_state(&q0, &vec![0.0; model.dof()])?;
        let mut source = source;
        let mut perception = Perception::new(spec, camera)?;
        let desired_pose = spec.servo.desired.pose();
        let desired_frame = source.render_relative(&desired_pose)?;
        let desired = perception.measure(&desired_frame.image)?;
        let law = ServoLaw::new(spec, camera, desired, source.mounting, model.dof())?;
        let frame_period = 1.0 / spec.camera.frame_rate;
        let steps_per_frame = (frame_period / spec.robot.plant_dt).round() as usize;
        let supervisor = Supervisor {
            threshold_px: spec.stop.feature_error_px,
            max_iterations: spec.stop.max_iterations,
            max_joint_velocity: spec.robot.max_joint_velocity.clone(),
            desired_pose,
            iteration: 0,
            on_fault: spec.stop.on_fault,
        };
        let arm = Arm { robot, kinematics: model.kinematics_data(), model, steps_per_frame };
        Ok(Self {
            stages: Stages {
                name: spec.name.clone(),
                source,
                perception,
                law,
                supervisor,
                arm,
                frame_period,
            },
        })
    }

    /// One frame: render, measure, decide, let the plant follow for one frame period (not
    /// after the last frame).
    pub fn step(&mut self) -> Result<Decision, ScenarioError> {
        let s = &mut self.stages;
        let arm = s.arm.state()?;
        let frame = s.source.render(arm.time, &arm.world_from_flange)?;
        let truth = frame.truth.targets[0].camera_from_target;
        let measurement = s.perception.measure(&frame.image)?;
        let decision = s.supervisor.decide(&mut s.law, &measurement, &arm, &truth)?;
        if !matches!(decision.stop, Some(StopReason::Converged)) {
            s.arm.follow(decision.qd.as_slice())?;
        }
        Ok(decision)
    }

    /// Runs to the end.
    pub fn run(mut self) -> Result<ScenarioReport, ScenarioError> {
        let mut frames = Vec::new();
        let stop = loop {
            let decision = self.step()?;
            frames.push(decision.record);
            if let Some(s) = decision.stop {
                break s;
            }
        };
        Ok(self.stages.report(frames, stop))
    }

    /// Hands the stages over (to run them on threads).
    pub fn into_stages(self) -> Stages {
        self.stages
    }
}

/// `robot.q0`, or the joints where the camera sees target 0 at `robot.start`.
fn initial_joints(
    spec: &ScenarioSpec,
    origin: &str,
    model: &Model,
    source: &SceneSource,
) -> Result<Vec<f64>, ScenarioError> {
    let (q, field) = match (&spec.robot.q0, &spec.robot.start) {
        (Some(q0), _) => (q0.clone(), "robot.q0"),
        (None, Some(start)) => (start.q.clone(), "robot.start.q"),
        (None, None) => {
            return Err(ScenarioError::spec(
                origin,
                "field `robot`: give exactly one of `q0` and `start`",
            ));
        }
    };
    if q.len() != model.dof() {
        return Err(ScenarioError::spec(
            origin,
            format!("field `{field}`: {} values for a robot of {} joints", q.len(), model.dof()),
        ));
    }
    let (Some(start), Mounting::EyeInHand(mount)) = (&spec.robot.start, source.mounting) else {
        return Ok(q);
    };
    let world_from_camera = source.placement(0, 0.0)
        * spec.servo.desired.pose().inverse()
        * start.desired_from_camera.pose();
    let world_from_flange = world_from_camera * mount.flange_from_camera.inverse();
    let mut solver = IkSolver::new(model, IkOptions::default());
    let mut q = q;
    solver.solve(model, &world_from_flange, &mut q).map_err(|e| {
        ScenarioError::spec(origin, format!("field `robot.start`: no joint solution: {e}"))
    })?;
    Ok(q)
}

/// `a` brought into `(-pi, pi]`.
fn wrap_angle(a: f64) -> f64 {
    let t = a.rem_euclid(std::f64::consts::TAU);
    if t > std::f64::consts::PI { t - std::f64::consts::TAU } else { t }
}

/// `(|t - t*|, angle of R*^T R in degrees)`.
fn pose_error(actual: &Pose, desired: &Pose) -> (f64, f64) {
    let t = (actual.translation.vector - desired.translation.vector).norm();
    let v = pose_to_vector(&(desired.inverse() * actual));
    (t, Vector3::new(v[3], v[4], v[5]).norm().to_degrees())
}
