//! Corners and pyramidal KLT tracking (feature `opencv`).
//!
//! * [`CornerDetector`]: Shi-Tomasi corners (`cv::goodFeaturesToTrack`: pixels whose structure
//!   tensor's smaller eigenvalue `min(l1, l2)` is above `quality_level` times the image's best,
//!   non-maximum suppressed and kept `min_distance` apart), or Harris corners
//!   (`det M - k trace(M)^2`), optionally refined by `cv::cornerSubPix`.
//! * [`KltTracker`]: pyramidal Lucas-Kanade (`cv::calcOpticalFlowPyrLK`, Bouguet's
//!   implementation): per level, coarse to fine, the displacement `d` that minimises
//!   `sum_window (J(x + d) - I(x))^2`, iterated by Gauss-Newton `G d = b` with `G` the window's
//!   gradient tensor. Tracks carry ids; each frame reports the tracks lost and why (left the
//!   image, flow failed, forward-backward inconsistency), and re-detects corners when fewer
//!   than [`KltConfig::min_tracks`] remain.
//!
//! Pixel centres are at integer coordinates (OpenCV's and the project's convention). The
//! tracker keeps its pyramids and point buffers between frames; after the first frames the Rust
//! side allocates nothing per frame as long as the number of tracks does not grow past its
//! previous maximum (OpenCV's own buffers are on the C++ heap).

use nalgebra::Point2;
use opencv::core::{self, Mat, Point2f, Size, TermCriteria, Vector};
use opencv::{imgproc, video};

use crate::GrayImage;
use crate::cv::{CvContext, CvError, gray_mat, non_negative, positive};

/// Settings of the [`CornerDetector`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CornerConfig {
    /// At most this many corners, the strongest first. Default 500.
    pub max_corners: usize,
    /// Corners weaker than this fraction of the strongest are dropped. Default 0.01.
    pub quality_level: f64,
    /// Least distance between two corners, pixels. Default 8.
    pub min_distance: f64,
    /// Side of the structure tensor's averaging window, pixels. Default 3.
    pub block_size: usize,
    /// `Some(k)`: Harris' response `det - k trace^2` instead of Shi-Tomasi's `min(l1, l2)`.
    /// Default `None`.
    pub harris_k: Option<f64>,
    /// Half side of the `cornerSubPix` window for sub-pixel refinement; 0 keeps the integer
    /// positions. Default 3.
    pub subpixel_half_window: usize,
}

impl Default for CornerConfig {
    fn default() -> Self {
        Self {
            max_corners: 500,
            quality_level: 0.01,
            min_distance: 8.0,
            block_size: 3,
            harris_k: None,
            subpixel_half_window: 3,
        }
    }
}

impl CornerConfig {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), CvError> {
        if self.max_corners == 0 || self.max_corners > i32::MAX as usize {
            return Err(CvError::InvalidParameter {
                name: "corners.max_corners",
                reason: format!("{} (must be positive)", self.max_corners),
            });
        }
        if !(self.quality_level > 0.0 && self.quality_level < 1.0) {
            return Err(CvError::InvalidParameter {
                name: "corners.quality_level",
                reason: format!("{} (must be in (0, 1))", self.quality_level),
            });
        }
        non_negative(self.min_distance, "corners.min_distance")?;
        if !(1..=63).contains(&self.block_size) {
            return Err(CvError::InvalidParameter {
                name: "corners.block_size",
                reason: format!("{} (must be in 1..=63)", self.block_size),
            });
        }
        if let Some(k) = self.harris_k {
            positive(k, "corners.harris_k")?;
        }
        if self.subpixel_half_window > 63 {
            return Err(CvError::InvalidParameter {
                name: "corners.subpixel_half_window",
                reason: format!("{} (must be at most 63)", self.subpixel_half_window),
            });
        }
        Ok(())
    }
}

/// Shi-Tomasi / Harris corners with reusable buffers.
pub struct CornerDetector {
    config: CornerConfig,
    found: Vector<Point2f>,
    corners: Vec<Point2<f64>>,
}

impl std::fmt::Debug for CornerDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CornerDetector").field("config", &self.config).finish_non_exhaustive()
    }
}

impl CornerDetector {
    /// A detector; checks the settings.
    pub fn new(config: CornerConfig) -> Result<Self, CvError> {
        config.validate()?;
        Ok(Self { config, found: Vector::new(), corners: Vec::new() })
    }

    /// The settings.
    pub fn config(&self) -> &CornerConfig {
        &self.config
    }

    /// The corners of `image`, strongest first.
    pub fn detect(&mut self, image: &GrayImage) -> Result<&[Point2<f64>], CvError> {
        self.detect_masked(image, None)
    }

    /// The corners of `image` where `mask` (an 8-bit image of the same size) is non-zero.
    pub fn detect_masked(
        &mut self,
        image: &GrayImage,
        mask: Option<&GrayImage>,
    ) -> Result<&[Point2<f64>], CvError> {
        let mat = gray_mat(image, "image")?;
        match mask {
            Some(m) => {
                if m.width() != image.width() || m.height() != image.height() {
                    return Err(CvError::BadImage {
                        name: "mask",
                        reason: format!(
                            "{}x{} for a {}x{} image",
                            m.width(),
                            m.height(),
                            image.width(),
                            image.height()
                        ),
                    });
                }
                let mask = gray_mat(m, "mask")?;
                self.run(&mat, &mask)?;
            }
            None => self.run(&mat, &core::no_array())?,
        }
        Ok(&self.corners)
    }

    fn run(
        &mut self,
        image: &impl core::ToInputArray,
        mask: &impl core::ToInputArray,
    ) -> Result<(), CvError> {
        let c = &self.config;
        imgproc::good_features_to_track(
            image,
            &mut self.found,
            c.max_corners as i32,
            c.quality_level,
            c.min_distance,
            mask,
            c.block_size as i32,
            c.harris_k.is_some(),
            c.harris_k.unwrap_or(0.04),
        )
        .call("goodFeaturesToTrack")?;
        if c.subpixel_half_window > 0 && !self.found.is_empty() {
            let half = c.subpixel_half_window as i32;
            imgproc::corner_sub_pix(
                image,
                &mut self.found,
                Size::new(half, half),
                Size::new(-1, -1),
                criteria(40, 1e-3)?,
            )
            .call("cornerSubPix")?;
        }
        self.corners.clear();
        self.corners.extend(self.found.iter().map(|p| Point2::new(p.x as f64, p.y as f64)));
        Ok(())
    }
}

fn criteria(iterations: usize, epsilon: f64) -> Result<TermCriteria, CvError> {
    TermCriteria::new(
        core::TermCriteria_Type::COUNT as i32 + core::TermCriteria_Type::EPS as i32,
        iterations.min(i32::MAX as usize) as i32,
        epsilon,
    )
    .call("TermCriteria")
}

/// Settings of the [`KltTracker`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KltConfig {
    /// Side of the tracking window, pixels (odd). Default 21 (OpenCV's).
    pub window: usize,
    /// Pyramid levels above the image (0: no pyramid). Default 3 (OpenCV's).
    pub levels: usize,
    /// Gauss-Newton iterations per level at most. Default 30.
    pub max_iterations: usize,
    /// Iterations stop when the update is shorter than this, pixels. Default 0.01.
    pub epsilon: f64,
    /// Points whose window's smallest gradient-tensor eigenvalue (divided by the window's pixel
    /// count) is below this fail (OpenCV's `minEigThreshold`). Default 1e-4.
    pub min_eigen: f64,
    /// `Some(e)`: track back from the new frame and drop points that do not return within `e`
    /// pixels of where they started. Default `Some(0.5)`.
    pub max_forward_backward: Option<f64>,
    /// Points closer than this to the image border (pixels from the outer pixel centres) are
    /// lost as [`LossReason::LeftImage`]. Default 1.
    pub border: f64,
    /// Detect new corners (away from the tracks) when fewer tracks remain. Default 100; 0 never
    /// re-detects after the first frame.
    pub min_tracks: usize,
    /// The corner detector used on the first frame and for re-detection.
    pub corners: CornerConfig,
}

impl Default for KltConfig {
    fn default() -> Self {
        Self {
            window: 21,
            levels: 3,
            max_iterations: 30,
            epsilon: 0.01,
            min_eigen: 1e-4,
            max_forward_backward: Some(0.5),
            border: 1.0,
            min_tracks: 100,
            corners: CornerConfig::default(),
        }
    }
}

impl KltConfig {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), CvError> {
        if !(3..=255).contains(&self.window) || self.window.is_multiple_of(2) {
            return Err(CvError::InvalidParameter {
                name: "window",
                reason: format!("{} (must be odd, in 3..=255)", self.window),
            });
        }
        if self.levels > 16 {
            return Err(CvError::InvalidParameter {
                name: "levels",
                reason: format!("{} (must be at most 16)", self.levels),
            });
        }
        if !(1..=10_000).contains(&self.max_iterations) {
            return Err(CvError::InvalidParameter {
                name: "max_iterations",
                reason: format!("{} (must be in 1..=10000)", self.max_iterations),
            });
        }
        positive(self.epsilon, "epsilon")?;
        non_negative(self.min_eigen, "min_eigen")?;
        if let Some(e) = self.max_forward_backward {
            positive(e, "max_forward_backward")?;
        }
        non_negative(self.border, "border")?;
        self.corners.validate()
    }
}

/// A live track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Track {
    /// Its id, unique over the tracker's life (never reused).
    pub id: u64,
    /// Position in the last frame (pixels).
    pub position: Point2<f64>,
    /// Position in the frame before (equal to `position` for a track started on this frame).
    pub previous: Point2<f64>,
    /// Frames it has been tracked over (0 on the frame it started).
    pub age: usize,
}

/// Why a track was lost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LossReason {
    /// Its new position is outside the image (less [`KltConfig::border`]).
    LeftImage,
    /// Lucas-Kanade failed (window without texture, diverged, or out of the pyramid).
    FlowFailed,
    /// Tracking back did not return to the start: the distance, pixels.
    ForwardBackward(f64),
}

/// A track lost on the last frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LostTrack {
    /// Its id.
    pub id: u64,
    /// Its last position that was tracked (previous frame).
    pub last_position: Point2<f64>,
    /// Where the flow put it on this frame, if anywhere.
    pub predicted: Option<Point2<f64>>,
    /// Why.
    pub reason: LossReason,
    /// Frames it had been tracked over.
    pub age: usize,
}

/// Pyramidal KLT tracker with track ids, loss reports and re-detection.
pub struct KltTracker {
    config: KltConfig,
    corners: CornerDetector,
    size: Option<(usize, usize)>,
    frames: usize,
    next_id: u64,
    prev_pyr: Vector<Mat>,
    next_pyr: Vector<Mat>,
    prev_pts: Vector<Point2f>,
    next_pts: Vector<Point2f>,
    back_pts: Vector<Point2f>,
    status: Vector<u8>,
    back_status: Vector<u8>,
    errors: Vector<f32>,
    tracks: Vec<Track>,
    kept: Vec<Track>,
    lost: Vec<LostTrack>,
    mask_image: GrayImage,
}

impl std::fmt::Debug for KltTracker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("KltTracker")
            .field("config", &self.config)
            .field("frames", &self.frames)
            .field("tracks", &self.tracks.len())
            .finish_non_exhaustive()
    }
}

impl KltTracker {
    /// A tracker; checks the settings.
    pub fn new(config: KltConfig) -> Result<Self, CvError> {
        config.validate()?;
        Ok(Self {
            config,
            corners: CornerDetector::new(config.corners)?,
            size: None,
            frames: 0,
            next_id: 0,
            prev_pyr: Vector::new(),
            next_pyr: Vector::new(),
            prev_pts: Vector::new(),
            next_pts: Vector::new(),
            back_pts: Vector::new(),
            status: Vector::new(),
            back_status: Vector::new(),
            errors: Vector::new(),
            tracks: Vec::new(),
            kept: Vec::new(),
            lost: Vec::new(),
            mask_image: GrayImage::filled(0, 0, 0),
        })
    }

    /// The settings.
    pub fn config(&self) -> &KltConfig {
        &self.config
    }

    /// Frames processed since creation or [`KltTracker::reset`].
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// The live tracks after the last frame (tracked ones first, then those started on it).
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// The tracks lost on the last frame.
    pub fn lost(&self) -> &[LostTrack] {
        &self.lost
    }

    /// Forgets all tracks and the previous frame (ids keep increasing).
    pub fn reset(&mut self) {
        self.size = None;
        self.frames = 0;
        self.tracks.clear();
        self.lost.clear();
    }

    /// Processes the next frame: tracks the live tracks into it (all frames must have the
    /// first frame's size), then detects new corners if fewer than [`KltConfig::min_tracks`]
    /// remain (always on the first frame).
    pub fn process(&mut self, image: &GrayImage) -> Result<(), CvError> {
        let size = (image.width(), image.height());
        if let Some(s) = self.size.filter(|s| *s != size) {
            return Err(CvError::BadImage {
                name: "image",
                reason: format!("{}x{} but the sequence is {}x{}", size.0, size.1, s.0, s.1),
            });
        }
        let win = Size::new(self.config.window as i32, self.config.window as i32);
        {
            let mat = gray_mat(image, "image")?;
            // No reuse of the input's pixels: the pyramid outlives this call.
            video::build_optical_flow_pyramid(
                &mat,
                &mut self.next_pyr,
                win,
                self.config.levels as i32,
                true,
                core::BORDER_REFLECT_101,
                core::BORDER_CONSTANT,
                false,
            )
            .call("buildOpticalFlowPyramid")?;
        }
        self.lost.clear();
        if self.size.is_some() && !self.tracks.is_empty() {
            self.track(size)?;
        } else {
            self.tracks.clear();
        }
        std::mem::swap(&mut self.prev_pyr, &mut self.next_pyr);
        self.size = Some(size);
        let detect = self.frames == 0 || self.tracks.len() < self.config.min_tracks;
        self.frames += 1;
        if detect {
            self.detect_new(image)?;
        }
        Ok(())
    }

    /// Starts tracks at given points of the last processed frame (e.g. picked by hand); returns
    /// the id of the first (the others follow in order). Errors before the first frame.
    pub fn add_points(&mut self, points: &[Point2<f64>]) -> Result<u64, CvError> {
        let Some((w, h)) = self.size else {
            return Err(CvError::BadInput {
                name: "points".into(),
                reason: "no frame processed yet".into(),
            });
        };
        for (i, p) in points.iter().enumerate() {
            if !self.inside(p, w, h) {
                return Err(CvError::BadInput {
                    name: format!("points[{i}]"),
                    reason: format!("({}, {}) is outside the {w}x{h} image", p.x, p.y),
                });
            }
        }
        let first = self.next_id;
        for p in points {
            self.start(*p);
        }
        Ok(first)
    }

    fn start(&mut self, p: Point2<f64>) {
        self.tracks.push(Track { id: self.next_id, position: p, previous: p, age: 0 });
        self.next_id += 1;
    }

    fn inside(&self, p: &Point2<f64>, w: usize, h: usize) -> bool {
        let b = self.config.border;
        p.x >= b && p.y >= b && p.x <= w as f64 - 1.0 - b && p.y <= h as f64 - 1.0 - b
    }

    /// LK from `prev_pyr` to `next_pyr`, classification into kept and lost tracks.
    fn track(&mut self, (w, h): (usize, usize)) -> Result<(), CvError> {
        let c = self.config;
        let win = Size::new(c.window as i32, c.window as i32);
        let crit = criteria(c.max_iterations, c.epsilon)?;
        self.prev_pts.clear();
        for t in &self.tracks {
            self.prev_pts.push(Point2f::new(t.position.x as f32, t.position.y as f32));
        }
        video::calc_optical_flow_pyr_lk(
            &self.prev_pyr,
            &self.next_pyr,
            &self.prev_pts,
            &mut self.next_pts,
            &mut self.status,
            &mut self.errors,
            win,
            c.levels as i32,
            crit,
            0,
            c.min_eigen,
        )
        .call("calcOpticalFlowPyrLK")?;
        if c.max_forward_backward.is_some() {
            video::calc_optical_flow_pyr_lk(
                &self.next_pyr,
                &self.prev_pyr,
                &self.next_pts,
                &mut self.back_pts,
                &mut self.back_status,
                &mut self.errors,
                win,
                c.levels as i32,
                crit,
                0,
                c.min_eigen,
            )
            .call("calcOpticalFlowPyrLK (backward)")?;
        }
        self.kept.clear();
        for (i, t) in self.tracks.iter().enumerate() {
            let q = self.next_pts.get(i).call("Vector::get")?;
            let q = Point2::new(q.x as f64, q.y as f64);
            let finite = q.x.is_finite() && q.y.is_finite();
            let ok = self.status.get(i).call("Vector::get")? != 0 && finite;
            let reason = if finite && !self.inside(&q, w, h) {
                Some(LossReason::LeftImage)
            } else if !ok {
                Some(LossReason::FlowFailed)
            } else if let Some(max) = c.max_forward_backward {
                let b = self.back_pts.get(i).call("Vector::get")?;
                let e = (b.x as f64 - t.position.x).hypot(b.y as f64 - t.position.y);
                let back_ok = self.back_status.get(i).call("Vector::get")? != 0;
                (!back_ok || !(e <= max)).then_some(LossReason::ForwardBackward(e))
            } else {
                None
            };
            match reason {
                Some(reason) => self.lost.push(LostTrack {
                    id: t.id,
                    last_position: t.position,
                    predicted: finite.then_some(q),
                    reason,
                    age: t.age,
                }),
                None => self.kept.push(Track {
                    id: t.id,
                    position: q,
                    previous: t.position,
                    age: t.age + 1,
                }),
            }
        }
        std::mem::swap(&mut self.tracks, &mut self.kept);
        Ok(())
    }

    /// New corners at least `min_distance` from the live tracks.
    fn detect_new(&mut self, image: &GrayImage) -> Result<(), CvError> {
        let (w, h) = (image.width(), image.height());
        if self.mask_image.width() != w || self.mask_image.height() != h {
            self.mask_image = GrayImage::filled(w, h, 255);
        } else {
            self.mask_image.as_mut_slice().fill(255);
        }
        if !self.tracks.is_empty() {
            let r = self.config.corners.min_distance.max(1.0);
            let data = self.mask_image.as_mut_slice();
            for t in &self.tracks {
                let (x0, x1) = ((t.position.x - r).floor().max(0.0), (t.position.x + r).ceil());
                let (y0, y1) = ((t.position.y - r).floor().max(0.0), (t.position.y + r).ceil());
                let (x1, y1) = (x1.min(w as f64 - 1.0) as usize, y1.min(h as f64 - 1.0) as usize);
                for v in y0 as usize..=y1 {
                    for u in x0 as usize..=x1 {
                        let (dx, dy) = (u as f64 - t.position.x, v as f64 - t.position.y);
                        if dx * dx + dy * dy <= r * r {
                            data[v * w + u] = 0;
                        }
                    }
                }
            }
        }
        let n = self.corners.detect_masked(image, Some(&self.mask_image))?.len();
        let room = self.config.corners.max_corners.saturating_sub(self.tracks.len());
        for i in 0..n.min(room) {
            let p = self.corners.corners[i];
            if self.inside(&p, w, h) {
                self.start(p);
            }
        }
        Ok(())
    }
}
