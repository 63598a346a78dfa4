//! The perception stage: from one image to the [`Measurement`] of the servoed target, by the
//! AprilTag 3 C detector and planar pose, the 4 edges of a square (OpenCV lines, feature
//! `opencv`), or the moments of the dark region.

use kinesight_camera::{Camera, ProjectionError};
use kinesight_stage::message::{LostReason, Measurement};
use kinesight_stage::moments::Moments;
use kinesight_stage::stage::{Perception, StageError};
use nalgebra::Point2;

use crate::apriltag::{CTagDetector, DetectorConfig, TagDetector, TagFamily};
use crate::moments::{Polarity, binary_moments, threshold};
use crate::pose::{VvsSettings, tag_pose};
use crate::{Error, GrayImage};

/// What the stage measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PerceptionTarget {
    /// A tag: its corners and its pose (the better solution of the planar ambiguity, refined
    /// by VVS).
    Tag {
        /// The family.
        family: TagFamily,
        /// The servoed id.
        id: u32,
        /// Edge of the black square (m).
        size: f64,
    },
    /// The 4 edges of a dark square on a bright sheet (needs the `opencv` feature).
    SquareLines,
    /// The moments of the pixels darker than `threshold`.
    DarkRegion {
        /// The gray level.
        threshold: u8,
    },
}

/// What can go wrong building the stage.
#[derive(Debug, thiserror::Error)]
pub enum PerceptionError {
    /// The tag detector.
    #[error("tag detector: {0}")]
    Detector(#[from] Error),
    /// The line detector.
    #[cfg(feature = "opencv")]
    #[error("line detector: {0}")]
    Lines(#[from] crate::CvError),
    /// Lines without OpenCV.
    #[error("line perception needs kinesight-vision's `opencv` feature")]
    NoOpenCv,
    /// A tag size that is not a positive length.
    #[error("tag size {0} is not a positive length")]
    TagSize(f64),
}

/// The perception stage (module docs).
#[derive(Debug)]
pub struct TargetPerception {
    camera: Camera,
    target: PerceptionTarget,
    detector: Option<CTagDetector>,
    #[cfg(feature = "opencv")]
    lines: Option<crate::lines::LineDetector>,
    vvs: VvsSettings,
}

impl TargetPerception {
    /// The stage for `target` seen through `camera`.
    pub fn new(camera: Camera, target: PerceptionTarget) -> Result<Self, PerceptionError> {
        let detector = match target {
            PerceptionTarget::Tag { family, size, .. } => {
                if !(size.is_finite() && size > 0.0) {
                    return Err(PerceptionError::TagSize(size));
                }
                let config = DetectorConfig { families: vec![family], ..DetectorConfig::default() };
                Some(CTagDetector::new(config)?)
            }
            _ => None,
        };
        #[cfg(feature = "opencv")]
        let lines = match target {
            PerceptionTarget::SquareLines => {
                Some(crate::lines::LineDetector::new(crate::lines::LineConfig::default())?)
            }
            _ => None,
        };
        #[cfg(not(feature = "opencv"))]
        if target == PerceptionTarget::SquareLines {
            return Err(PerceptionError::NoOpenCv);
        }
        Ok(Self {
            camera,
            target,
            detector,
            #[cfg(feature = "opencv")]
            lines,
            vvs: VvsSettings::default(),
        })
    }

    fn measure_target(&mut self, image: &GrayImage) -> Result<Measurement, StageError> {
        match self.target {
            PerceptionTarget::Tag { id, size, .. } => {
                let Some(detector) = self.detector.as_mut() else {
                    return Err("the tag detector was not built".into());
                };
                let detections = detector.detect(image)?;
                let Some(d) = detections.iter().find(|d| d.id == id) else {
                    return Ok(Measurement::Lost { reason: LostReason::TagNotDetected { id } });
                };
                let poses = tag_pose(&d.corners, &self.camera.intrinsics, size, &self.vvs)?;
                Ok(Measurement::Tag {
                    corners: d.corners,
                    camera_from_target: poses.best.camera_from_object,
                    reprojection_error: poses.best.reprojection_error,
                })
            }
            PerceptionTarget::SquareLines => self.square_lines(image),
            PerceptionTarget::DarkRegion { threshold: level } => {
                let binary = threshold(image, level, Polarity::Dark);
                let pixel = binary_moments(&binary);
                if !(pixel.area() > 0.0) {
                    return Ok(Measurement::Lost { reason: LostReason::NoRegion });
                }
                Ok(Measurement::Region { moments: normalized_moments(&pixel, &self.camera)? })
            }
        }
    }

    #[cfg(feature = "opencv")]
    fn square_lines(&mut self, image: &GrayImage) -> Result<Measurement, StageError> {
        let Some(detector) = self.lines.as_mut() else {
            return Err("the line detector was not built".into());
        };
        let found = detector.detect(image, &self.camera)?;
        // the square's edges (black on white) are the 4 strongest steps; the sheet's edges
        // (white on the gray background) are weaker; short pieces (a corner's edge pixels can
        // give one of higher contrast than the sides) are not the square's
        let longest = found.iter().map(|l| l.length).fold(0.0, f64::max);
        let mut best: Vec<&crate::ImageLine> =
            found.iter().filter(|l| l.length >= 0.25 * longest).collect();
        best.sort_by(|a, b| b.contrast.total_cmp(&a.contrast));
        if best.len() < 4 {
            let reason = LostReason::TooFewLines { found: best.len(), needed: 4 };
            return Ok(Measurement::Lost { reason });
        }
        best.truncate(4);
        best.sort_by(|a, b| a.theta.total_cmp(&b.theta));
        let lines: [(f64, f64, [Point2<f64>; 2]); 4] =
            std::array::from_fn(|k| (best[k].rho, best[k].theta, best[k].ends));
        let pixel_lines = std::array::from_fn(|k| (best[k].rho_px, best[k].theta_px));
        Ok(Measurement::Lines { lines, pixel_lines })
    }

    #[cfg(not(feature = "opencv"))]
    fn square_lines(&mut self, _image: &GrayImage) -> Result<Measurement, StageError> {
        Err(PerceptionError::NoOpenCv.into())
    }
}

impl Perception for TargetPerception {
    fn measure(&mut self, image: &GrayImage) -> Result<Measurement, StageError> {
        self.measure_target(image)
    }
}

/// Moments of a region in normalized coordinates `x = (u - cx) / fx`, `y = (v - cy) / fy` from
/// its pixel moments: `m'_ij = sum_ab C(i,a) C(j,b) (-cx)^(i-a) (-cy)^(j-b) m_ab / (fx^(i+1)
/// fy^(j+1))` (the area element is `du dv / (fx fy)`), up to order 3. Distortion is ignored.
#[allow(clippy::needless_range_loop)] // index arithmetic of the binomial expansion
pub fn normalized_moments(pixel: &Moments, camera: &Camera) -> Result<Moments, ProjectionError> {
    let k = &camera.intrinsics;
    let (fx, fy, cx, cy) = (k.fx, k.fy, k.cx, k.cy);
    let binomial = |n: usize, r: usize| -> f64 {
        (0..r).fold(1.0, |c, i| c * (n - i) as f64 / (i + 1) as f64)
    };
    let mut m = [[0.0; 4]; 4];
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
    if m.iter().flatten().any(|x| !x.is_finite()) {
        return Err(ProjectionError::NotFinite);
    }
    Ok(Moments { m })
}
