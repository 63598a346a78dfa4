//! The perception stage: the AprilTag 3 C detector and planar pose, square lines, or region
//! moments, from one image.

use kinesight_camera::Camera;
use kinesight_servo::feature::{ImageMoments, MAX_MOMENT_ORDER};
use kinesight_spatial::Pose;
use kinesight_vision::lines::{LineConfig, LineDetector};
use kinesight_vision::moments::{Polarity, binary_moments, threshold};
use kinesight_vision::pose::{VvsSettings, tag_pose};
use kinesight_vision::{CTagDetector, DetectorConfig, GrayImage, TagDetector, TagFamily};
use nalgebra::Point2;

use super::ScenarioError;
use super::source::BACKGROUND;
use super::spec::{FeatureKind, PatternSpec, ScenarioSpec};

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
    pub(super) fn new(spec: &ScenarioSpec, camera: Camera) -> Result<Self, ScenarioError> {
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
