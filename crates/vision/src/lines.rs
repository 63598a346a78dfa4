//! Straight lines (feature `opencv`): segments from OpenCV (Canny edge chains split by
//! Douglas-Peucker, the default; LSD; or Canny + probabilistic Hough), merged into infinite lines, each refined by a least-squares fit on sub-pixel edge
//! points and given as `(rho, theta)` in normalized coordinates, the convention of
//! `kinesight_servo`'s line feature.
//!
//! # Convention
//!
//! A line is `x cos(theta) + y sin(theta) - rho = 0` [6.27] in undistorted normalized
//! coordinates `(x, y) = ((u - cx) / fx, (v - cy) / fy)` after undistortion ([6.17]; the
//! convention of `kinesight_servo::feature::LineFeature`). The detector fixes the
//! representation by the edge's polarity: the normal `(cos(theta), sin(theta))` points from the
//! dark side to the bright side, `theta` in `(-pi, pi]`, and `rho` is signed. A moving line thus
//! keeps a continuous `(rho, theta)` (no flip when it crosses the principal point), as long as
//! its contrast does not invert. The same line is given in undistorted pixel coordinates too:
//! `u cos(theta_px) + v sin(theta_px) = rho_px`. Pixel centres are at integer coordinates.
//!
//! # Method
//!
//! 1. Segments: `cv::Canny` edge chains (`cv::findContours`) cut into straight pieces by
//!    Douglas-Peucker, each piece moved onto the least-squares line of its pixels (default);
//!    LSD (`cv::createLineSegmentDetector`); or `cv::Canny` + `cv::HoughLinesP`; segments
//!    shorter than [`LineConfig::min_segment_length`] are dropped.
//! 2. Polarity: the sign of the intensity step across each segment's middle.
//! 3. Merging, longest segment first: a segment joins a line when their oriented normals differ
//!    by less than [`LineConfig::merge_angle`] and both its (undistorted) end points lie within
//!    [`LineConfig::merge_distance`] of it; a line's geometry is the principal axis of its
//!    segments' mass (each segment a uniform rod: mean `m`, second moment
//!    `L (m m^T + d d^T / 12)`).
//! 4. Edge points: every [`LineConfig::sample_step`] pixels along each member segment, the
//!    intensity profile across it (bilinear samples 1 px apart within
//!    [`LineConfig::edge_search`]) gives the edge position as the centroid of its differences
//!    `t_e = sum t_k D_k / sum D_k` over the step (for an area-sampled step edge and a profile
//!    along a pixel axis this is exact: the sums of bilinear samples 1 px apart equal the pixel
//!    sums, whatever the sampling phase). Steps weaker than [`LineConfig::min_contrast`] are
//!    skipped. Points are undistorted through the camera model.
//! 5. Fit: total least squares (the line through the centroid along the principal axis of the
//!    points' scatter, which minimises the sum of squared orthogonal distances), twice more
//!    after dropping points farther than `max(2.5 rms, 0.25 px)`.
//!
//! A [`LineDetector`] keeps its buffers between calls: after the first image of a size, the
//! Rust side of [`LineDetector::detect`] allocates nothing (OpenCV's own buffers live on the
//! C++ heap and are reused by OpenCV where it can).

use kinesight_camera::{Camera, Distortion};
use nalgebra::{Point2, Vector2};
use opencv::core::{Mat, Point, Ptr, Vec4f, Vec4i, Vector};
use opencv::imgproc;
use opencv::prelude::*;

use crate::GrayImage;
use crate::cv::{CvContext, CvError, gray_mat, non_negative, positive};

/// Largest supported [`LineConfig::edge_search`], in pixels.
pub const MAX_EDGE_SEARCH: f64 = 8.0;

/// The segment detector of step 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SegmentDetector {
    /// LSD, the line segment detector of Grompone von Gioi et al. (`cv::LineSegmentDetector`),
    /// with its a-contrario validation. OpenCV's defaults: `scale = 0.8`,
    /// `sigma_scale = 0.6`, `quant = 2`, `angle_tolerance = 22.5 deg`, `density = 0.7`.
    Lsd {
        /// Image scale for the detection (`scale`, in (0, 1]; smaller is faster and coarser).
        scale: f64,
        /// Gaussian sigma factor, `sigma = sigma_scale / scale`.
        sigma_scale: f64,
        /// Gradient quantization error bound (`quant`).
        quant: f64,
        /// Region-growing angle tolerance, degrees (`ang_th`).
        angle_tolerance_deg: f64,
        /// Minimal density of aligned pixels in a rectangle (`density_th`).
        density: f64,
    },
    /// `cv::Canny` (3x3 Sobel, L2 gradient), its edge chains (`cv::findContours`) split into
    /// straight pieces by Douglas-Peucker (`cv::approxPolyDP`, each chain cut at its point
    /// farthest from its start first; holes, which repeat their boundary, skipped), each
    /// piece's ends projected on the least-squares line of its pixels. The default: about 7x
    /// LSD's speed on 640x480 frames (1.44 ms on ViSP's castle), as accurate on the synthetic
    /// and ViSP tests (tests/lines.rs runs them with both), and the lines-square closed loop
    /// converges with it as with LSD.
    Contours {
        /// Canny's low hysteresis threshold.
        canny_low: f64,
        /// Canny's high hysteresis threshold.
        canny_high: f64,
        /// Douglas-Peucker tolerance: largest distance of a chain pixel to its piece, pixels.
        tolerance: f64,
    },
    /// `cv::Canny` (3x3 Sobel, L2 gradient) then `cv::HoughLinesP`.
    Hough {
        /// Canny's low hysteresis threshold.
        canny_low: f64,
        /// Canny's high hysteresis threshold.
        canny_high: f64,
        /// Accumulator distance resolution, pixels.
        rho_step: f64,
        /// Accumulator angle resolution, radians.
        theta_step: f64,
        /// Accumulator votes needed.
        votes: usize,
        /// Longest gap bridged on a segment, pixels.
        max_gap: f64,
    },
}

impl SegmentDetector {
    /// LSD with OpenCV's default parameters.
    pub const fn lsd() -> Self {
        SegmentDetector::Lsd {
            scale: 0.8,
            sigma_scale: 0.6,
            quant: 2.0,
            angle_tolerance_deg: 22.5,
            density: 0.7,
        }
    }

    /// Canny (50, 150), edge chains split at 2 px (at 1 px, Canny's rounded corners split off
    /// short bent pieces that no longer merge with their side).
    pub const fn contours() -> Self {
        SegmentDetector::Contours { canny_low: 50.0, canny_high: 150.0, tolerance: 2.0 }
    }

    /// Canny (50, 150) + probabilistic Hough (1 px, 0.5 deg, 40 votes, gaps up to 3 px).
    pub const fn hough() -> Self {
        SegmentDetector::Hough {
            canny_low: 50.0,
            canny_high: 150.0,
            rho_step: 1.0,
            theta_step: std::f64::consts::PI / 360.0,
            votes: 40,
            max_gap: 3.0,
        }
    }
}

/// Settings of the [`LineDetector`] (the steps are in the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineConfig {
    /// Step 1's detector. Default [`SegmentDetector::contours`].
    pub segments: SegmentDetector,
    /// Segments shorter than this (pixels) are dropped. Default 10.
    pub min_segment_length: f64,
    /// Largest angle between the normals of a segment and the line it joins, radians.
    /// Default 2 degrees.
    pub merge_angle: f64,
    /// Largest distance of a joining segment's end points to the line, pixels. Default 1.5.
    pub merge_distance: f64,
    /// Half-width of the edge profile, pixels (at most [`MAX_EDGE_SEARCH`]). Default 3.
    pub edge_search: f64,
    /// Distance between edge samples along a segment, pixels. Default 1.
    pub sample_step: f64,
    /// Smallest intensity step (gray levels per pixel) an edge sample needs. Default 8.
    pub min_contrast: f64,
    /// Lines whose edge points span less than this (pixels) are dropped. Default 20.
    pub min_length: f64,
    /// Lines with fewer edge points are dropped. Default 8.
    pub min_points: usize,
    /// At most this many lines, the best supported first. Default 256.
    pub max_lines: usize,
}

impl Default for LineConfig {
    fn default() -> Self {
        Self {
            segments: SegmentDetector::contours(),
            min_segment_length: 10.0,
            merge_angle: 2f64.to_radians(),
            merge_distance: 1.5,
            edge_search: 3.0,
            sample_step: 1.0,
            min_contrast: 8.0,
            min_length: 20.0,
            min_points: 8,
            max_lines: 256,
        }
    }
}

impl LineConfig {
    /// Checks every setting's range.
    pub fn validate(&self) -> Result<(), CvError> {
        match self.segments {
            SegmentDetector::Lsd { scale, sigma_scale, quant, angle_tolerance_deg, density } => {
                if !(scale > 0.0 && scale <= 1.0) {
                    return Err(CvError::InvalidParameter {
                        name: "segments.scale",
                        reason: format!("{scale} (must be in (0, 1])"),
                    });
                }
                positive(sigma_scale, "segments.sigma_scale")?;
                positive(quant, "segments.quant")?;
                if !(angle_tolerance_deg > 0.0 && angle_tolerance_deg < 180.0) {
                    return Err(CvError::InvalidParameter {
                        name: "segments.angle_tolerance_deg",
                        reason: format!("{angle_tolerance_deg} (must be in (0, 180))"),
                    });
                }
                if !(density > 0.0 && density <= 1.0) {
                    return Err(CvError::InvalidParameter {
                        name: "segments.density",
                        reason: format!("{density} (must be in (0, 1])"),
                    });
                }
            }
            SegmentDetector::Contours { canny_low, canny_high, tolerance } => {
                non_negative(canny_low, "segments.canny_low")?;
                positive(canny_high, "segments.canny_high")?;
                positive(tolerance, "segments.tolerance")?;
            }
            SegmentDetector::Hough {
                canny_low,
                canny_high,
                rho_step,
                theta_step,
                votes,
                max_gap,
            } => {
                non_negative(canny_low, "segments.canny_low")?;
                positive(canny_high, "segments.canny_high")?;
                positive(rho_step, "segments.rho_step")?;
                positive(theta_step, "segments.theta_step")?;
                non_negative(max_gap, "segments.max_gap")?;
                if votes == 0 || votes > i32::MAX as usize {
                    return Err(CvError::InvalidParameter {
                        name: "segments.votes",
                        reason: format!("{votes} (must be positive)"),
                    });
                }
            }
        }
        positive(self.min_segment_length, "min_segment_length")?;
        positive(self.merge_angle, "merge_angle")?;
        non_negative(self.merge_distance, "merge_distance")?;
        if !(self.edge_search >= 1.0 && self.edge_search <= MAX_EDGE_SEARCH) {
            return Err(CvError::InvalidParameter {
                name: "edge_search",
                reason: format!("{} (must be in [1, {MAX_EDGE_SEARCH}])", self.edge_search),
            });
        }
        if !(self.sample_step >= 0.1) || !self.sample_step.is_finite() {
            return Err(CvError::InvalidParameter {
                name: "sample_step",
                reason: format!("{} (must be >= 0.1)", self.sample_step),
            });
        }
        non_negative(self.min_contrast, "min_contrast")?;
        non_negative(self.min_length, "min_length")?;
        if self.min_points < 2 {
            return Err(CvError::InvalidParameter {
                name: "min_points",
                reason: format!("{} (a line needs at least 2 points)", self.min_points),
            });
        }
        Ok(())
    }
}

/// A detected segment (step 1), in the image's (distorted) pixel coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// One end.
    pub a: Point2<f64>,
    /// The other end.
    pub b: Point2<f64>,
}

/// A detected line (see the module docs for the convention).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageLine {
    /// Signed distance to the principal point in normalized coordinates:
    /// `x cos(theta) + y sin(theta) = rho` [6.27].
    pub rho: f64,
    /// Angle of the normal in normalized coordinates (pointing from dark to bright), in
    /// `(-pi, pi]`.
    pub theta: f64,
    /// The line in undistorted pixel coordinates: `u cos(theta_px) + v sin(theta_px) = rho_px`.
    pub rho_px: f64,
    /// Angle of the normal in undistorted pixel coordinates (dark to bright).
    pub theta_px: f64,
    /// The extreme edge points' projections on the line (undistorted pixels).
    pub ends: [Point2<f64>; 2],
    /// Distance between [`ImageLine::ends`], pixels.
    pub length: f64,
    /// Number of edge points in the final fit.
    pub points: usize,
    /// RMS orthogonal distance of those points to the line, pixels.
    pub rms: f64,
    /// Mean intensity step across the edge, gray levels per pixel.
    pub contrast: f64,
    /// Number of merged segments.
    pub segments: usize,
}

impl ImageLine {
    /// Signed distance (pixels, positive on the bright side) of an undistorted pixel to the line.
    pub fn distance_px(&self, u: f64, v: f64) -> f64 {
        u * self.theta_px.cos() + v * self.theta_px.sin() - self.rho_px
    }
}

/// Per-segment working data (undistorted geometry, polarity, cluster).
#[derive(Debug, Clone, Copy)]
struct SegInfo {
    /// Detected ends (distorted pixels).
    a: Point2<f64>,
    b: Point2<f64>,
    /// Undistorted ends.
    ua: Vector2<f64>,
    ub: Vector2<f64>,
    /// Undistorted length.
    len: f64,
    /// Unit normal, undistorted, pointing dark to bright.
    normal: Vector2<f64>,
    /// Cluster index.
    cluster: usize,
}

/// A line being merged: mass moments of its segments and the current principal axis.
#[derive(Debug, Clone, Copy)]
struct Cluster {
    w: f64,
    sx: f64,
    sy: f64,
    sxx: f64,
    sxy: f64,
    syy: f64,
    normal: Vector2<f64>,
    c: f64,
    segments: usize,
}

impl Cluster {
    fn new(s: &SegInfo) -> Self {
        let mut c = Cluster {
            w: 0.0,
            sx: 0.0,
            sy: 0.0,
            sxx: 0.0,
            sxy: 0.0,
            syy: 0.0,
            normal: s.normal,
            c: 0.0,
            segments: 0,
        };
        c.add(s);
        c
    }

    /// Adds a segment as a uniform rod and refits the axis.
    fn add(&mut self, s: &SegInfo) {
        let l = s.len;
        let m = 0.5 * (s.ua + s.ub);
        let d = s.ub - s.ua;
        self.w += l;
        self.sx += l * m.x;
        self.sy += l * m.y;
        self.sxx += l * (m.x * m.x + d.x * d.x / 12.0);
        self.sxy += l * (m.x * m.y + d.x * d.y / 12.0);
        self.syy += l * (m.y * m.y + d.y * d.y / 12.0);
        self.segments += 1;
        let (n, c) =
            principal_normal(self.w, self.sx, self.sy, self.sxx, self.sxy, self.syy, &self.normal);
        self.normal = n;
        self.c = c;
    }

    fn distance(&self, p: &Vector2<f64>) -> f64 {
        self.normal.dot(p) - self.c
    }
}

/// The normal (oriented as `hint`) and offset `n . p = c` of the TLS line of weighted moments.
fn principal_normal(
    w: f64,
    sx: f64,
    sy: f64,
    sxx: f64,
    sxy: f64,
    syy: f64,
    hint: &Vector2<f64>,
) -> (Vector2<f64>, f64) {
    let (mx, my) = (sx / w, sy / w);
    let cxx = sxx / w - mx * mx;
    let cxy = sxy / w - mx * my;
    let cyy = syy / w - my * my;
    // Major axis angle of the scatter; the normal is perpendicular to it.
    let phi = 0.5 * (2.0 * cxy).atan2(cxx - cyy);
    let mut n = Vector2::new(-phi.sin(), phi.cos());
    if n.dot(hint) < 0.0 {
        n = -n;
    }
    (n, n.x * mx + n.y * my)
}

/// Line extraction with its reusable buffers (see the module docs).
pub struct LineDetector {
    config: LineConfig,
    lsd: Option<Ptr<imgproc::LineSegmentDetector>>,
    lsd_out: Mat,
    edges: Mat,
    hough_out: Vector<Vec4i>,
    contours: Vector<Vector<Point>>,
    hierarchy: Vector<Vec4i>,
    half: Vector<Point>,
    piece: Vector<Point>,
    raw: Vec<Segment>,
    segs: Vec<SegInfo>,
    order: Vec<usize>,
    clusters: Vec<Cluster>,
    points: Vec<(Vector2<f64>, f64)>,
    lines: Vec<ImageLine>,
}

impl std::fmt::Debug for LineDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LineDetector").field("config", &self.config).finish_non_exhaustive()
    }
}

impl LineDetector {
    /// A detector; checks the settings.
    pub fn new(config: LineConfig) -> Result<Self, CvError> {
        config.validate()?;
        let lsd = match config.segments {
            SegmentDetector::Lsd { scale, sigma_scale, quant, angle_tolerance_deg, density } => {
                Some(
                    imgproc::create_line_segment_detector(
                        imgproc::LSD_REFINE_STD,
                        scale,
                        sigma_scale,
                        quant,
                        angle_tolerance_deg,
                        0.0,
                        density,
                        1024,
                    )
                    .call("createLineSegmentDetector")?,
                )
            }
            SegmentDetector::Hough { .. } | SegmentDetector::Contours { .. } => None,
        };
        Ok(Self {
            config,
            lsd,
            lsd_out: Mat::default(),
            edges: Mat::default(),
            hough_out: Vector::new(),
            contours: Vector::new(),
            hierarchy: Vector::new(),
            half: Vector::new(),
            piece: Vector::new(),
            raw: Vec::new(),
            segs: Vec::new(),
            order: Vec::new(),
            clusters: Vec::new(),
            points: Vec::new(),
            lines: Vec::new(),
        })
    }

    /// The settings.
    pub fn config(&self) -> &LineConfig {
        &self.config
    }

    /// The lines of the last [`LineDetector::detect`] call.
    pub fn lines(&self) -> &[ImageLine] {
        &self.lines
    }

    /// The segments of the last [`LineDetector::detect`] call (step 1, before merging).
    pub fn segments(&self) -> &[Segment] {
        &self.raw
    }

    /// Detects the lines of `image` taken by `camera` (whose size must be the image's), best
    /// supported first.
    pub fn detect(&mut self, image: &GrayImage, camera: &Camera) -> Result<&[ImageLine], CvError> {
        if image.width() != camera.width as usize || image.height() != camera.height as usize {
            return Err(CvError::BadImage {
                name: "image",
                reason: format!(
                    "{}x{} but the camera is {}x{}",
                    image.width(),
                    image.height(),
                    camera.width,
                    camera.height
                ),
            });
        }
        if image.width() < 3 || image.height() < 3 {
            return Err(CvError::BadImage { name: "image", reason: "smaller than 3x3".into() });
        }
        self.detect_segments(image)?;
        let geometry = Geometry::new(camera);
        self.prepare_segments(image, &geometry);
        self.merge();
        self.refine(image, &geometry);
        Ok(&self.lines)
    }

    /// Step 1 into `self.raw`.
    fn detect_segments(&mut self, image: &GrayImage) -> Result<(), CvError> {
        let mat = gray_mat(image, "image")?;
        self.raw.clear();
        let min_len2 = self.config.min_segment_length.powi(2);
        match (&mut self.lsd, self.config.segments) {
            (Some(lsd), _) => {
                lsd.detect(
                    &mat,
                    &mut self.lsd_out,
                    &mut opencv::core::no_array(),
                    &mut opencv::core::no_array(),
                    &mut opencv::core::no_array(),
                )
                .call("LineSegmentDetector::detect")?;
                if !self.lsd_out.empty() {
                    let data = self.lsd_out.data_typed::<Vec4f>().call("Mat::data_typed")?;
                    for s in data {
                        let seg = Segment {
                            a: Point2::new(s[0] as f64, s[1] as f64),
                            b: Point2::new(s[2] as f64, s[3] as f64),
                        };
                        if (seg.b - seg.a).norm_squared() >= min_len2 {
                            self.raw.push(seg);
                        }
                    }
                }
            }
            (
                None,
                SegmentDetector::Hough {
                    canny_low,
                    canny_high,
                    rho_step,
                    theta_step,
                    votes,
                    max_gap,
                },
            ) => {
                imgproc::canny(&mat, &mut self.edges, canny_low, canny_high, 3, true)
                    .call("Canny")?;
                imgproc::hough_lines_p(
                    &self.edges,
                    &mut self.hough_out,
                    rho_step,
                    theta_step,
                    votes as i32,
                    self.config.min_segment_length,
                    max_gap,
                )
                .call("HoughLinesP")?;
                for s in self.hough_out.iter() {
                    let seg = Segment {
                        a: Point2::new(s[0] as f64, s[1] as f64),
                        b: Point2::new(s[2] as f64, s[3] as f64),
                    };
                    if (seg.b - seg.a).norm_squared() >= min_len2 {
                        self.raw.push(seg);
                    }
                }
            }
            (None, SegmentDetector::Contours { canny_low, canny_high, tolerance }) => {
                imgproc::canny(&mat, &mut self.edges, canny_low, canny_high, 3, true)
                    .call("Canny")?;
                // Two levels: the outer boundaries of the edge pixels, and the holes inside
                // them. A thin closed edge (a square's outline) is an outer boundary with a
                // hole that runs the same loop the other way; a thin open edge is an outer
                // boundary alone that runs out along it and back.
                imgproc::find_contours_with_hierarchy(
                    &self.edges,
                    &mut self.contours,
                    &mut self.hierarchy,
                    imgproc::RETR_CCOMP,
                    imgproc::CHAIN_APPROX_NONE,
                    Point::new(0, 0),
                )
                .call("findContours")?;
                for (index, chain) in self.contours.iter().enumerate() {
                    let [_, _, child, parent] = *self.hierarchy.get(index).call("Vector::get")?;
                    // a hole repeats its outer boundary's loop
                    if parent >= 0 || (chain.len() as f64) < self.config.min_segment_length {
                        continue;
                    }
                    // Douglas-Peucker measures distances to the line through the chain's two
                    // ends, neighbours on a loop, which for a straight edge holds every point:
                    // cut the loop at its point farthest from the start. A closed edge's
                    // loop is all of it (both halves); an open edge's out-and-back loop is
                    // its first half.
                    let first = chain.get(0).call("Vector::get")?;
                    let (mut far, mut far_d2) = (0, 0);
                    for (k, p) in chain.iter().enumerate() {
                        let d2 = (p.x - first.x).pow(2) + (p.y - first.y).pow(2);
                        if d2 > far_d2 {
                            (far, far_d2) = (k, d2);
                        }
                    }
                    let closed = child >= 0;
                    let halves = [0..far + 1, if closed { far..chain.len() } else { 0..0 }];
                    for (second, half) in halves.into_iter().enumerate().map(|(h, r)| (h == 1, r)) {
                        self.half.clear();
                        for k in half {
                            self.half.push(chain.get(k).call("Vector::get")?);
                        }
                        if second && self.half.len() > 1 {
                            // close the loop: the second half ends where the first began
                            self.half.push(first);
                        }
                        if self.half.len() < 2 {
                            continue;
                        }
                        imgproc::approx_poly_dp(&self.half, &mut self.piece, tolerance, false)
                            .call("approxPolyDP")?;
                        // The piece's ends are the chain's pixels at its vertices, projected
                        // on the least-squares line of the pixels between them (the vertices
                        // alone are a pixel off, enough to tilt a short piece past
                        // merge_angle).
                        let mut start = 0;
                        for k in 1..self.piece.len() {
                            let (p, q) = (
                                self.piece.get(k - 1).call("Vector::get")?,
                                self.piece.get(k).call("Vector::get")?,
                            );
                            let end = (start..self.half.len())
                                .find(|&i| self.half.get(i).is_ok_and(|h| h == q))
                                .unwrap_or(self.half.len() - 1);
                            let range = start..end + 1;
                            start = end;
                            let (a, b) = (
                                Point2::new(p.x as f64, p.y as f64),
                                Point2::new(q.x as f64, q.y as f64),
                            );
                            if (b - a).norm_squared() >= min_len2 {
                                self.raw.push(fit_chain(&self.half, range, a, b));
                            }
                        }
                    }
                }
            }
            (None, SegmentDetector::Lsd { .. }) => unreachable!("LSD detector built in new()"),
        }
        Ok(())
    }

    /// Step 2: undistorted ends and polarity of each segment, into `self.segs`.
    fn prepare_segments(&mut self, image: &GrayImage, g: &Geometry<'_>) {
        self.segs.clear();
        let search = self.config.edge_search;
        for s in &self.raw {
            let (Some(ua), Some(ub)) = (g.undistort(s.a), g.undistort(s.b)) else { continue };
            let d = ub - ua;
            let len = d.norm();
            if !(len > 0.0) {
                continue;
            }
            let dir = s.b - s.a;
            let n_img = Vector2::new(-dir.y, dir.x) / dir.norm();
            let mid = Point2::from(0.5 * (s.a.coords + s.b.coords));
            // Polarity: the sign of the step across the middle of the segment.
            let Some(edge) = locate_edge(image, mid, n_img, search, 0.0, 0.0) else { continue };
            let mut normal = Vector2::new(-d.y, d.x) / len;
            if edge.step < 0.0 {
                normal = -normal;
            }
            self.segs.push(SegInfo { a: s.a, b: s.b, ua, ub, len, normal, cluster: usize::MAX });
        }
    }

    /// Step 3: clusters of collinear segments, longest segment first.
    fn merge(&mut self) {
        self.order.clear();
        self.order.extend(0..self.segs.len());
        let segs = &self.segs;
        self.order.sort_unstable_by(|&i, &j| segs[j].len.total_cmp(&segs[i].len));
        self.clusters.clear();
        let cos_tol = self.config.merge_angle.cos();
        let dist_tol = self.config.merge_distance;
        for k in 0..self.order.len() {
            let i = self.order[k];
            let s = self.segs[i];
            let mut best: Option<(usize, f64)> = None;
            for (ci, c) in self.clusters.iter().enumerate() {
                if c.normal.dot(&s.normal) < cos_tol {
                    continue;
                }
                let (da, db) = (c.distance(&s.ua).abs(), c.distance(&s.ub).abs());
                if da <= dist_tol && db <= dist_tol {
                    let score = da + db;
                    if best.is_none_or(|(_, b)| score < b) {
                        best = Some((ci, score));
                    }
                }
            }
            let ci = match best {
                Some((ci, _)) => {
                    self.clusters[ci].add(&s);
                    ci
                }
                None => {
                    self.clusters.push(Cluster::new(&s));
                    self.clusters.len() - 1
                }
            };
            self.segs[i].cluster = ci;
        }
    }

    /// Steps 4 and 5 into `self.lines`.
    fn refine(&mut self, image: &GrayImage, g: &Geometry<'_>) {
        self.lines.clear();
        let cfg = self.config;
        for ci in 0..self.clusters.len() {
            let cluster = self.clusters[ci];
            if cluster.w < cfg.min_length {
                continue;
            }
            self.points.clear();
            for s in self.segs.iter().filter(|s| s.cluster == ci) {
                let dir = s.b - s.a;
                let len_img = dir.norm();
                let t = dir / len_img;
                // The image-side normal with the segment's polarity (dark to bright).
                // (-t.y, t.x) in the image maps to (-d.y, d.x) undistorted (distortion keeps
                // orientation locally); flip it where the polarity normal is the other one.
                let mut n_img = Vector2::new(-t.y, t.x);
                let d = s.ub - s.ua;
                if Vector2::new(-d.y, d.x).dot(&s.normal) < 0.0 {
                    n_img = -n_img;
                }
                let count = (len_img / cfg.sample_step).floor() as usize;
                let offset = 0.5 * (len_img - count.saturating_sub(1) as f64 * cfg.sample_step);
                for k in 0..count {
                    let p = s.a + t * (offset + k as f64 * cfg.sample_step);
                    let Some(e) =
                        locate_edge(image, p, n_img, cfg.edge_search, 1.0, cfg.min_contrast)
                    else {
                        continue;
                    };
                    let q = p + n_img * e.offset;
                    if let Some(uq) = g.undistort(q) {
                        self.points.push((uq, e.step));
                    }
                }
            }
            if let Some(mut line) = fit_line(&mut self.points, &cluster, cfg.min_points, g)
                && line.length >= cfg.min_length
            {
                line.segments = cluster.segments;
                self.lines.push(line);
            }
        }
        self.lines.sort_unstable_by(|a, b| {
            (b.points as f64 * b.contrast).total_cmp(&(a.points as f64 * a.contrast))
        });
        self.lines.truncate(cfg.max_lines);
    }
}

/// Distortion handling: undistorted pixel coordinates of detected pixels.
struct Geometry<'a> {
    camera: &'a Camera,
    distorted: bool,
}

impl<'a> Geometry<'a> {
    fn new(camera: &'a Camera) -> Self {
        Self { camera, distorted: !matches!(camera.distortion, Distortion::None) }
    }

    #[inline]
    fn undistort(&self, p: Point2<f64>) -> Option<Vector2<f64>> {
        if self.distorted {
            self.camera.undistort_pixel(p.x, p.y).ok().map(|(u, v)| Vector2::new(u, v))
        } else {
            Some(p.coords)
        }
    }
}

/// Step 5: the TLS line of the points with two rounds of outlier rejection; `None` when fewer
/// than `min_points` remain.
fn fit_line(
    points: &mut Vec<(Vector2<f64>, f64)>,
    cluster: &Cluster,
    min_points: usize,
    g: &Geometry<'_>,
) -> Option<ImageLine> {
    let mut fit = tls(points, &cluster.normal)?;
    for _ in 0..2 {
        let gate = (2.5 * fit.2).max(0.25);
        let before = points.len();
        points.retain(|(p, _)| (fit.0.dot(p) - fit.1).abs() <= gate);
        if points.len() < min_points {
            return None;
        }
        if points.len() == before {
            break;
        }
        fit = tls(points, &cluster.normal)?;
    }
    if points.len() < min_points {
        return None;
    }
    let (n, c, rms) = fit;
    let t = Vector2::new(-n.y, n.x);
    let (mut smin, mut smax, mut step) = (f64::INFINITY, f64::NEG_INFINITY, 0.0);
    for (p, s) in points.iter() {
        let a = t.dot(p);
        smin = smin.min(a);
        smax = smax.max(a);
        step += s;
    }
    let foot = n * c;
    let ends = [Point2::from(foot + t * smin), Point2::from(foot + t * smax)];
    let theta_px = n.y.atan2(n.x);
    // u = cx + fx x, v = cy + fy y in n . (u, v) = c [6.17]:
    // (fx n_u) x + (fy n_v) y = c - n_u cx - n_v cy, then normalised [6.27].
    let k = &g.camera.intrinsics;
    let (a, b) = (k.fx * n.x, k.fy * n.y);
    let h = a.hypot(b);
    let rho = (c - n.x * k.cx - n.y * k.cy) / h;
    Some(ImageLine {
        rho,
        theta: b.atan2(a),
        rho_px: c,
        theta_px,
        ends,
        length: smax - smin,
        points: points.len(),
        rms,
        contrast: step / points.len() as f64,
        segments: 0,
    })
}

/// Total least squares line `n . p = c` of the points (normal oriented as `hint`), and the RMS
/// orthogonal residual.
fn tls(points: &[(Vector2<f64>, f64)], hint: &Vector2<f64>) -> Option<(Vector2<f64>, f64, f64)> {
    if points.len() < 2 {
        return None;
    }
    let w = points.len() as f64;
    // Centred sums for precision.
    let o = points[0].0;
    let (mut sx, mut sy, mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (p, _) in points {
        let (x, y) = (p.x - o.x, p.y - o.y);
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
    }
    let (n, c0) = principal_normal(w, sx, sy, sxx, sxy, syy, hint);
    let c = c0 + n.dot(&o);
    let mut r2 = 0.0;
    for (p, _) in points {
        r2 += (n.dot(p) - c).powi(2);
    }
    let rms = (r2 / w).sqrt();
    (n.x.is_finite() && c.is_finite()).then_some((n, c, rms))
}

/// An edge found across a profile.
#[derive(Debug, Clone, Copy)]
struct Edge {
    /// Position along the profile's direction, pixels from the profile's centre.
    offset: f64,
    /// Signed peak step (gray levels per pixel, positive = bright towards +direction).
    step: f64,
}

/// The edge across the profile through `p` along the unit `n`, samples 1 px apart within
/// `half` pixels: the centroid of the differences `t_e = sum t_k D_k / sum D_k` over the
/// strongest step (the differences within 2 samples of the largest). With
/// `polarity` 1 only bright-towards-`n` steps count; with 0 the strongest step of either sign.
/// `None` if the profile leaves the image or its step is below `min_step`.
fn locate_edge(
    image: &GrayImage,
    p: Point2<f64>,
    n: Vector2<f64>,
    half: f64,
    polarity: f64,
    min_step: f64,
) -> Option<Edge> {
    const CAP: usize = 2 * MAX_EDGE_SEARCH as usize + 1;
    let r = half.ceil().min(MAX_EDGE_SEARCH) as usize;
    let m = 2 * r + 1;
    let mut samples = [0.0f64; CAP];
    for (k, s) in samples[..m].iter_mut().enumerate() {
        let t = k as f64 - r as f64;
        *s = bilinear(image, p.x + t * n.x, p.y + t * n.y)?;
    }
    let mut diffs = [0.0f64; CAP];
    for k in 0..m - 1 {
        diffs[k] = samples[k + 1] - samples[k];
    }
    let sign = if polarity != 0.0 {
        polarity.signum()
    } else {
        let (mut best, mut sign) = (0.0, 0.0);
        for &d in &diffs[..m - 1] {
            if d.abs() > best {
                best = d.abs();
                sign = d.signum();
            }
        }
        sign
    };
    if sign == 0.0 {
        return None;
    }
    let (mut kmax, mut peak) = (0, f64::NEG_INFINITY);
    for (k, &d) in diffs[..m - 1].iter().enumerate() {
        if sign * d > peak {
            peak = sign * d;
            kmax = k;
        }
    }
    if !(peak > 0.0) || peak < min_step {
        return None;
    }
    // All differences within 2 of the peak, whatever their sign: the whole transition of an
    // edge up to ~4 px wide, and zero-mean noise stays zero-mean.
    let (lo, hi) = (kmax.saturating_sub(2), (kmax + 2).min(m - 2));
    let (mut num, mut den) = (0.0, 0.0);
    for (k, &d) in diffs.iter().enumerate().take(hi + 1).skip(lo) {
        let t = k as f64 + 0.5 - r as f64;
        num += t * sign * d;
        den += sign * d;
    }
    if !(den > 0.5 * peak) {
        return None;
    }
    Some(Edge { offset: num / den, step: sign * peak })
}

/// Bilinear interpolation at `(x, y)` (pixel centres at integers); `None` outside the image.
#[inline]
fn bilinear(image: &GrayImage, x: f64, y: f64) -> Option<f64> {
    let (w, h) = (image.width(), image.height());
    if !(x >= 0.0 && y >= 0.0) {
        return None;
    }
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    if x0 + 1 >= w || y0 + 1 >= h {
        return None;
    }
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let d = image.as_slice();
    let i = y0 * w + x0;
    let (p00, p01, p10, p11) = (d[i] as f64, d[i + 1] as f64, d[i + w] as f64, d[i + w + 1] as f64);
    Some((1.0 - fy) * (p00 + fx * (p01 - p00)) + fy * (p10 + fx * (p11 - p10)))
}

/// The segment from `a` to `b` moved onto the total-least-squares line of the chain pixels
/// `chain[range]` (their centroid and principal direction): `a` and `b` projected on it.
fn fit_chain(
    chain: &Vector<Point>,
    range: std::ops::Range<usize>,
    a: Point2<f64>,
    b: Point2<f64>,
) -> Segment {
    let n = range.len() as f64;
    if n < 3.0 {
        return Segment { a, b };
    }
    let (mut sx, mut sy) = (0.0, 0.0);
    for i in range.clone() {
        let p = chain.get(i).unwrap_or_default();
        sx += p.x as f64;
        sy += p.y as f64;
    }
    let c = Vector2::new(sx / n, sy / n);
    let (mut xx, mut xy, mut yy) = (0.0, 0.0, 0.0);
    for i in range {
        let p = chain.get(i).unwrap_or_default();
        let d = Vector2::new(p.x as f64, p.y as f64) - c;
        xx += d.x * d.x;
        xy += d.x * d.y;
        yy += d.y * d.y;
    }
    // principal direction of [[xx, xy], [xy, yy]]
    let angle = 0.5 * (2.0 * xy).atan2(xx - yy);
    let t = Vector2::new(angle.cos(), angle.sin());
    let project = |p: Point2<f64>| Point2::from(c + t * t.dot(&(p.coords - c)));
    Segment { a: project(a), b: project(b) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A vertical step edge, area-sampled: the centroid locates it exactly whatever the phase.
    #[test]
    fn centroid_is_exact_for_an_area_sampled_axis_edge() {
        for &e in &[10.0, 10.3, 10.5, 10.77] {
            let (w, h) = (24, 5);
            let mut data = vec![0u8; w * h];
            for v in 0..h {
                for u in 0..w {
                    // coverage of pixel [u - 0.5, u + 0.5] by the bright side x > e
                    let cover = ((u as f64 + 0.5) - e).clamp(0.0, 1.0);
                    data[v * w + u] = (40.0 + 160.0 * cover).round() as u8;
                }
            }
            let img = GrayImage::new(w, h, data).unwrap();
            for &phase in &[0.0, 0.25, 0.6] {
                let p = Point2::new(9.0 + phase, 2.0);
                let edge = locate_edge(&img, p, Vector2::new(1.0, 0.0), 4.0, 1.0, 1.0).unwrap();
                let found = p.x + edge.offset;
                // 8-bit rounding of the mixed pixel: at most 0.5/160 px.
                assert!((found - e).abs() < 0.004, "edge {e} phase {phase}: found {found}");
            }
        }
    }
}
