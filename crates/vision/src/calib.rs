//! Intrinsic camera calibration from chessboard views (feature `opencv`): OpenCV's
//! `findChessboardCorners` + `cornerSubPix` for the corners, `calibrateCamera` (Zhang's method,
//! then Levenberg-Marquardt on the reprojection error) for the solver.
//!
//! * [`find_chessboard`]: the inner corners of one view, refined to sub-pixel precision, in the
//!   board's row-major order (or `None` when the board is not found).
//! * [`calibrate`]: the solver alone, on given 3-D/2-D correspondences.
//! * [`calibrate_from_images`]: the whole chain over image files, with per-view reprojection
//!   errors, views without a board reported (not fatal), a progress callback and the resulting
//!   [`Camera`] (written with crates/camera's OpenCV FileStorage writer by
//!   [`CalibrationReport::save_yaml`]).
//!
//! The camera model is the project's ([`Camera`]): `u = cx + fx x_d`, `v = cy + fy y_d` [6.17]
//! with OpenCV's radial-tangential distortion `(x, y) -> (x_d, y_d)` on the normalized
//! coordinates `x = X/Z, y = Y/Z` [6.12]. Pixel centres are at integer coordinates (OpenCV's
//! convention), so corners and intrinsics pass unchanged.

use std::path::{Path, PathBuf};

use kinesight_camera::{Camera, CameraFile, Distortion, FileFormat, Intrinsics, RadialTangential};
use kinesight_spatial::Pose;
use nalgebra::{Point2, Point3, Vector3};
use opencv::core::{self, Mat, Point2f, Point3f, Size, TermCriteria, Vector};
use opencv::prelude::*;
use opencv::{calib3d, imgproc};

use crate::GrayImage;
use crate::cv::{CvContext, CvError, gray_mat, positive};

/// A chessboard target: its inner-corner grid and square size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chessboard {
    /// Inner corners per row (OpenCV's `board_width`, the `9` of `9x6`).
    pub cols: usize,
    /// Inner corners per column (`board_height`).
    pub rows: usize,
    /// Side of a square, in metres (any unit: the translations come out in it).
    pub square: f64,
}

impl Chessboard {
    /// A board of `cols x rows` inner corners and squares of side `square`; checked.
    pub fn new(cols: usize, rows: usize, square: f64) -> Result<Self, CvError> {
        let board = Self { cols, rows, square };
        board.validate()?;
        Ok(board)
    }

    /// Checks at least 2 x 2 inner corners (and fewer than 2^15 per side) and a positive square.
    pub fn validate(&self) -> Result<(), CvError> {
        for (n, name) in [(self.cols, "board.cols"), (self.rows, "board.rows")] {
            if !(2..32768).contains(&n) {
                return Err(CvError::InvalidParameter {
                    name,
                    reason: format!("{n} inner corners (must be 2 or more)"),
                });
            }
        }
        positive(self.square, "board.square")
    }

    /// Number of inner corners.
    pub fn corner_count(&self) -> usize {
        self.cols * self.rows
    }

    /// The inner corners in the board frame, in [`find_chessboard`]'s order: row by row,
    /// `(j * square, i * square, 0)` for row `i`, column `j` (OpenCV's calibration sample).
    pub fn object_points(&self) -> Vec<Point3<f64>> {
        (0..self.rows)
            .flat_map(|i| {
                (0..self.cols)
                    .map(move |j| Point3::new(j as f64 * self.square, i as f64 * self.square, 0.0))
            })
            .collect()
    }

    fn size(&self) -> Size {
        // validate() bounds both below 2^15.
        Size::new(self.cols as i32, self.rows as i32)
    }
}

/// Settings of the chessboard corner finder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChessboardOptions {
    /// Adaptive thresholding (`CALIB_CB_ADAPTIVE_THRESH`). Default true.
    pub adaptive_threshold: bool,
    /// Histogram equalisation before thresholding (`CALIB_CB_NORMALIZE_IMAGE`). Default true.
    pub normalize_image: bool,
    /// A quick rejection of images without a board (`CALIB_CB_FAST_CHECK`). Default false.
    pub fast_check: bool,
    /// Half side of `cornerSubPix`'s search window, in pixels (the window is
    /// `2 * half + 1` wide). Default 11, as OpenCV's calibration sample.
    pub subpix_half_window: usize,
    /// `cornerSubPix` iterations. Default 30.
    pub subpix_iterations: usize,
    /// `cornerSubPix` stops when a corner moves less than this (pixels). Default 1e-4.
    pub subpix_epsilon: f64,
}

impl Default for ChessboardOptions {
    fn default() -> Self {
        Self {
            adaptive_threshold: true,
            normalize_image: true,
            fast_check: false,
            subpix_half_window: 11,
            subpix_iterations: 30,
            subpix_epsilon: 1e-4,
        }
    }
}

impl ChessboardOptions {
    /// Checks the sub-pixel settings.
    pub fn validate(&self) -> Result<(), CvError> {
        if !(1..=1000).contains(&self.subpix_half_window) {
            return Err(CvError::InvalidParameter {
                name: "subpix_half_window",
                reason: format!("{} (must be in 1..=1000)", self.subpix_half_window),
            });
        }
        if !(1..=100_000).contains(&self.subpix_iterations) {
            return Err(CvError::InvalidParameter {
                name: "subpix_iterations",
                reason: format!("{} (must be in 1..=100000)", self.subpix_iterations),
            });
        }
        positive(self.subpix_epsilon, "subpix_epsilon")
    }
}

/// Finds the inner corners of `board` in `image` and refines them to sub-pixel precision
/// (`cornerSubPix`: the point where the window's gradients are all orthogonal to the rays from
/// it, iterated). Returns them row by row as [`Chessboard::object_points`], or `None` when the
/// board is not found (not an error).
pub fn find_chessboard(
    image: &GrayImage,
    board: &Chessboard,
    options: &ChessboardOptions,
) -> Result<Option<Vec<Point2<f64>>>, CvError> {
    board.validate()?;
    options.validate()?;
    let mat = gray_mat(image, "image")?;
    let mut flags = 0;
    if options.adaptive_threshold {
        flags |= calib3d::CALIB_CB_ADAPTIVE_THRESH;
    }
    if options.normalize_image {
        flags |= calib3d::CALIB_CB_NORMALIZE_IMAGE;
    }
    if options.fast_check {
        flags |= calib3d::CALIB_CB_FAST_CHECK;
    }
    let mut corners = Vector::<Point2f>::new();
    let found = calib3d::find_chessboard_corners(&mat, board.size(), &mut corners, flags)
        .call("findChessboardCorners")?;
    if !found || corners.len() != board.corner_count() {
        return Ok(None);
    }
    let half = options.subpix_half_window as i32;
    let criteria = TermCriteria::new(
        core::TermCriteria_Type::COUNT as i32 + core::TermCriteria_Type::EPS as i32,
        options.subpix_iterations as i32,
        options.subpix_epsilon,
    )
    .call("TermCriteria")?;
    imgproc::corner_sub_pix(&mat, &mut corners, Size::new(half, half), Size::new(-1, -1), criteria)
        .call("cornerSubPix")?;
    Ok(Some(corners.iter().map(|p| Point2::new(p.x as f64, p.y as f64)).collect()))
}

/// Which distortion coefficients the solver estimates (OpenCV's radial-tangential model).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DistortionTerms {
    /// No distortion (all coefficients fixed at zero).
    None,
    /// `k1, k2, p1, p2` (`CALIB_FIX_K3`; what calib1.dat's flags 14464 ask).
    K1K2P1P2,
    /// `k1, k2, p1, p2, k3`: OpenCV's default. The default.
    #[default]
    K1K2P1P2K3,
    /// The rational model `k1..k6, p1, p2` (`CALIB_RATIONAL_MODEL`).
    Rational,
}

/// Settings of the calibration solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationOptions {
    /// The estimated distortion coefficients. Default `k1, k2, p1, p2, k3`.
    pub distortion: DistortionTerms,
    /// Fix the tangential coefficients at zero (`CALIB_ZERO_TANGENT_DIST`). Default false.
    pub zero_tangent: bool,
    /// Keep `fx / fy` at this ratio (`CALIB_FIX_ASPECT_RATIO`); `None` (the default) leaves
    /// both free. OpenCV's calibration sample and the reference of the OpenCV left images use
    /// `Some(1.0)`.
    pub fix_aspect_ratio: Option<f64>,
    /// Keep the principal point at the centre or at the guess (`CALIB_FIX_PRINCIPAL_POINT`).
    pub fix_principal_point: bool,
    /// Start from these intrinsics (`CALIB_USE_INTRINSIC_GUESS`) instead of Zhang's closed form.
    pub initial: Option<Intrinsics>,
    /// Levenberg-Marquardt iterations at most. Default 30 (OpenCV's).
    pub max_iterations: usize,
    /// Levenberg-Marquardt stops when the relative change falls below this. Default
    /// `f64::EPSILON` (OpenCV's).
    pub epsilon: f64,
    /// Fewest views [`calibrate`] accepts. Default 3 (fewer do not determine 4 intrinsics and 5
    /// distortion terms with one plane per view).
    pub min_views: usize,
}

impl Default for CalibrationOptions {
    fn default() -> Self {
        Self {
            distortion: DistortionTerms::default(),
            zero_tangent: false,
            fix_aspect_ratio: None,
            fix_principal_point: false,
            initial: None,
            max_iterations: 30,
            epsilon: f64::EPSILON,
            min_views: 3,
        }
    }
}

impl CalibrationOptions {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), CvError> {
        if let Some(r) = self.fix_aspect_ratio {
            positive(r, "fix_aspect_ratio")?;
        }
        if let Some(k) = &self.initial {
            k.validate()?;
        }
        if !(1..=100_000).contains(&self.max_iterations) {
            return Err(CvError::InvalidParameter {
                name: "max_iterations",
                reason: format!("{} (must be in 1..=100000)", self.max_iterations),
            });
        }
        positive(self.epsilon, "epsilon")?;
        if self.min_views == 0 {
            return Err(CvError::InvalidParameter {
                name: "min_views",
                reason: "0 (must be 1 or more)".into(),
            });
        }
        Ok(())
    }

    fn flags(&self) -> i32 {
        let mut flags = 0;
        match self.distortion {
            DistortionTerms::None => {
                flags |= calib3d::CALIB_FIX_K1
                    | calib3d::CALIB_FIX_K2
                    | calib3d::CALIB_FIX_K3
                    | calib3d::CALIB_ZERO_TANGENT_DIST
            }
            DistortionTerms::K1K2P1P2 => flags |= calib3d::CALIB_FIX_K3,
            DistortionTerms::K1K2P1P2K3 => {}
            DistortionTerms::Rational => flags |= calib3d::CALIB_RATIONAL_MODEL,
        }
        if self.zero_tangent {
            flags |= calib3d::CALIB_ZERO_TANGENT_DIST;
        }
        if self.fix_aspect_ratio.is_some() {
            flags |= calib3d::CALIB_FIX_ASPECT_RATIO;
        }
        if self.fix_principal_point {
            flags |= calib3d::CALIB_FIX_PRINCIPAL_POINT;
        }
        if self.initial.is_some() {
            flags |= calib3d::CALIB_USE_INTRINSIC_GUESS;
        }
        flags
    }
}

/// One view's result.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewResult {
    /// The board's pose in the camera frame (`cMo`: board coordinates to camera coordinates).
    pub camera_from_board: Pose,
    /// RMS reprojection error of the view's points, pixels: `sqrt(sum |p - proj(P)|^2 / n)`,
    /// computed with the resulting [`Camera`] (the project's projection, not OpenCV's).
    pub rms: f64,
    /// Largest reprojection error of the view, pixels.
    pub max_error: f64,
}

/// What [`calibrate`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The calibrated camera (intrinsics, radial-tangential distortion, image size).
    pub camera: Camera,
    /// RMS reprojection error over all points, pixels (OpenCV's returned value).
    pub rms: f64,
    /// Per view, in input order.
    pub views: Vec<ViewResult>,
    /// Standard deviations of the estimated intrinsics, OpenCV's order
    /// `fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6` (then the thin-prism and tilt terms
    /// OpenCV adds; zero for fixed parameters).
    pub intrinsics_std: Vec<f64>,
}

/// Calibrates a camera from planar-target correspondences: per view the target points (board
/// frame, `z = 0` for a planar board) and their images (pixels). OpenCV's `calibrateCamera`:
/// Zhang's closed-form initialisation from the views' homographies (unless
/// [`CalibrationOptions::initial`] is given), then Levenberg-Marquardt minimising the sum of
/// squared reprojection errors `sum_ij |p_ij - proj(K, d, cMo_i, P_ij)|^2` over intrinsics,
/// distortion and every view's pose ([6.12], [6.17] with OpenCV's distortion).
pub fn calibrate(
    object_points: &[Vec<Point3<f64>>],
    image_points: &[Vec<Point2<f64>>],
    image_size: (u32, u32),
    options: &CalibrationOptions,
) -> Result<Calibration, CvError> {
    options.validate()?;
    if object_points.len() != image_points.len() {
        return Err(CvError::BadInput {
            name: "image_points".into(),
            reason: format!(
                "{} views of image points for {} views of object points",
                image_points.len(),
                object_points.len()
            ),
        });
    }
    if object_points.len() < options.min_views {
        return Err(CvError::NotEnoughViews {
            needed: options.min_views,
            got: object_points.len(),
        });
    }
    let (w, h) = image_size;
    if w == 0 || h == 0 || w > i32::MAX as u32 || h > i32::MAX as u32 {
        return Err(CvError::InvalidParameter {
            name: "image_size",
            reason: format!("{w}x{h} (must be positive)"),
        });
    }
    let mut obj = Vector::<Vector<Point3f>>::new();
    let mut img = Vector::<Vector<Point2f>>::new();
    for (i, (o, p)) in object_points.iter().zip(image_points).enumerate() {
        if o.len() != p.len() {
            return Err(CvError::BadInput {
                name: format!("image_points[{i}]"),
                reason: format!("{} image points for {} object points", p.len(), o.len()),
            });
        }
        if o.len() < 4 {
            return Err(CvError::BadInput {
                name: format!("object_points[{i}]"),
                reason: format!("{} points (a view needs at least 4)", o.len()),
            });
        }
        if o.iter().any(|q| !(q.x.is_finite() && q.y.is_finite() && q.z.is_finite())) {
            return Err(CvError::BadInput {
                name: format!("object_points[{i}]"),
                reason: "non-finite coordinate".into(),
            });
        }
        if p.iter().any(|q| !(q.x.is_finite() && q.y.is_finite())) {
            return Err(CvError::BadInput {
                name: format!("image_points[{i}]"),
                reason: "non-finite coordinate".into(),
            });
        }
        obj.push(o.iter().map(|q| Point3f::new(q.x as f32, q.y as f32, q.z as f32)).collect());
        img.push(p.iter().map(|q| Point2f::new(q.x as f32, q.y as f32)).collect());
    }

    let mut k = Mat::eye(3, 3, core::CV_64F).call("Mat::eye")?.to_mat().call("Mat::eye")?;
    if let Some(guess) = &options.initial {
        *k.at_2d_mut::<f64>(0, 0).call("Mat::at")? = guess.fx;
        *k.at_2d_mut::<f64>(1, 1).call("Mat::at")? = guess.fy;
        *k.at_2d_mut::<f64>(0, 2).call("Mat::at")? = guess.cx;
        *k.at_2d_mut::<f64>(1, 2).call("Mat::at")? = guess.cy;
    }
    if let Some(ratio) = options.fix_aspect_ratio {
        // OpenCV keeps the input fx/fy ratio (and ignores the values without a guess).
        let fy = options.initial.map_or(1.0, |g| g.fy);
        *k.at_2d_mut::<f64>(0, 0).call("Mat::at")? = ratio * fy;
        *k.at_2d_mut::<f64>(1, 1).call("Mat::at")? = fy;
    }
    let mut dist = Mat::default();
    let mut rvecs = Vector::<Mat>::new();
    let mut tvecs = Vector::<Mat>::new();
    let mut std_intrinsics = Mat::default();
    let mut std_extrinsics = Mat::default();
    let mut per_view = Mat::default();
    let criteria = TermCriteria::new(
        core::TermCriteria_Type::COUNT as i32 + core::TermCriteria_Type::EPS as i32,
        options.max_iterations as i32,
        options.epsilon,
    )
    .call("TermCriteria")?;
    let rms = calib3d::calibrate_camera_extended(
        &obj,
        &img,
        Size::new(w as i32, h as i32),
        &mut k,
        &mut dist,
        &mut rvecs,
        &mut tvecs,
        &mut std_intrinsics,
        &mut std_extrinsics,
        &mut per_view,
        options.flags(),
        criteria,
    )
    .call("calibrateCamera")?;

    let at = |m: &Mat, r: i32, c: i32| m.at_2d::<f64>(r, c).copied().call("Mat::at");
    let intrinsics = Intrinsics::new(at(&k, 0, 0)?, at(&k, 1, 1)?, at(&k, 0, 2)?, at(&k, 1, 2)?);
    let d = mat_values(&dist)?;
    let mut c = [0.0; 8];
    for (ci, di) in c.iter_mut().zip(&d) {
        *ci = *di;
    }
    let distortion = match options.distortion {
        DistortionTerms::None => Distortion::None,
        DistortionTerms::Rational => Distortion::RadialTangential(RadialTangential::rational(
            c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7],
        )),
        _ => Distortion::RadialTangential(RadialTangential::new(c[0], c[1], c[2], c[3], c[4])),
    };
    let camera = Camera::new(intrinsics, distortion, w, h)?;

    let mut views = Vec::with_capacity(object_points.len());
    for (i, (o, p)) in object_points.iter().zip(image_points).enumerate() {
        let r = mat_values(&rvecs.get(i).call("Vector::get")?)?;
        let t = mat_values(&tvecs.get(i).call("Vector::get")?)?;
        if r.len() != 3 || t.len() != 3 {
            return Err(CvError::BadInput {
                name: format!("view {i}"),
                reason: "OpenCV returned a pose that is not 3 + 3 values".into(),
            });
        }
        // rvec is the rotation's theta-u vector [6.44].
        let pose = kinesight_spatial::se3::pose_from_translation_theta_u(
            Vector3::new(t[0], t[1], t[2]),
            Vector3::new(r[0], r[1], r[2]),
        );
        let (rms_i, max_i) = reprojection_errors(&camera, &pose, o, p);
        views.push(ViewResult { camera_from_board: pose, rms: rms_i, max_error: max_i });
    }
    Ok(Calibration { camera, rms, views, intrinsics_std: mat_values(&std_intrinsics)? })
}

/// RMS and largest reprojection error (pixels) of `points` seen from `camera_from_object`;
/// a point that does not project (behind the camera) counts as an infinite error.
pub fn reprojection_errors(
    camera: &Camera,
    camera_from_object: &Pose,
    object_points: &[Point3<f64>],
    image_points: &[Point2<f64>],
) -> (f64, f64) {
    let (mut sum, mut max) = (0.0, 0.0f64);
    for (o, p) in object_points.iter().zip(image_points) {
        let e2 = match camera.project(&(camera_from_object * o)) {
            Ok((u, v)) => (u - p.x).powi(2) + (v - p.y).powi(2),
            Err(_) => f64::INFINITY,
        };
        sum += e2;
        max = max.max(e2.sqrt());
    }
    let n = object_points.len().min(image_points.len()).max(1);
    ((sum / n as f64).sqrt(), max)
}

/// The values of a continuous `CV_64F` Mat, row-major.
fn mat_values(m: &Mat) -> Result<Vec<f64>, CvError> {
    if m.empty() {
        return Ok(Vec::new());
    }
    let m = if m.is_continuous() { m.clone() } else { m.try_clone().call("Mat::clone")? };
    Ok(m.data_typed::<f64>().call("Mat::data_typed")?.to_vec())
}

/// Why a view was left out of the calibration.
#[derive(Debug, Clone, PartialEq)]
pub enum Rejection {
    /// The file could not be read or decoded (the message says why).
    Unreadable(String),
    /// The image size differs from the first readable view's.
    WrongSize {
        /// This image's size.
        got: (u32, u32),
        /// The size of the first readable view.
        expected: (u32, u32),
    },
    /// The chessboard was not found (or not all its corners).
    BoardNotFound,
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Rejection::Unreadable(why) => write!(f, "unreadable: {why}"),
            Rejection::WrongSize { got, expected } => write!(
                f,
                "image is {}x{}, the first view is {}x{}",
                got.0, got.1, expected.0, expected.1
            ),
            Rejection::BoardNotFound => write!(f, "chessboard not found"),
        }
    }
}

/// A view left out, with the reason.
#[derive(Debug, Clone, PartialEq)]
pub struct RejectedView {
    /// The image file.
    pub path: PathBuf,
    /// Why.
    pub reason: Rejection,
}

/// A view used in the calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewReport {
    /// The image file.
    pub path: PathBuf,
    /// The refined corners, row by row (pixels).
    pub corners: Vec<Point2<f64>>,
    /// The board's pose in the camera frame.
    pub camera_from_board: Pose,
    /// RMS reprojection error of the view (pixels).
    pub rms: f64,
    /// Largest reprojection error of the view (pixels).
    pub max_error: f64,
}

/// What [`calibrate_from_images`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationReport {
    /// The calibrated camera.
    pub camera: Camera,
    /// RMS reprojection error over all points of the used views (pixels).
    pub rms: f64,
    /// The views used, in input order.
    pub views: Vec<ViewReport>,
    /// The views left out, in input order (reported, not fatal).
    pub rejected: Vec<RejectedView>,
    /// The board.
    pub board: Chessboard,
    /// Standard deviations of the intrinsics ([`Calibration::intrinsics_std`]).
    pub intrinsics_std: Vec<f64>,
}

impl CalibrationReport {
    /// The camera as a camera file (for [`CameraFile::save`]).
    pub fn camera_file(&self) -> CameraFile {
        CameraFile::new(self.camera)
    }

    /// The camera as OpenCV FileStorage YAML (crates/camera's writer).
    pub fn to_yaml(&self) -> String {
        self.camera_file().to_yaml(FileFormat::OpenCv)
    }

    /// Writes the camera as OpenCV FileStorage YAML to `path`.
    pub fn save_yaml(&self, path: &Path) -> Result<(), CvError> {
        Ok(self.camera_file().save(path, FileFormat::OpenCv)?)
    }
}

/// A step of [`calibrate_from_images`], for progress display.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Progress<'a> {
    /// A view was processed: `index` of `total` (0-based), and whether its board was found.
    View {
        /// 0-based index in the input list.
        index: usize,
        /// Number of input files.
        total: usize,
        /// The file.
        path: &'a Path,
        /// `None` when the board was found, else why the view is left out.
        rejected: Option<&'a Rejection>,
    },
    /// All views are processed; the solver starts on `views` views.
    Calibrating {
        /// Views with a detected board.
        views: usize,
    },
}

/// Settings of [`calibrate_from_images`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImageCalibrationOptions {
    /// The corner finder's.
    pub chessboard: ChessboardOptions,
    /// The solver's.
    pub calibration: CalibrationOptions,
}

/// Calibrates a camera from chessboard images: per file, load it (PNG or JPEG, as gray),
/// [`find_chessboard`], then [`calibrate`] on the views where the board was found. Views that
/// cannot be read, differ in size from the first readable one, or show no board are reported
/// in [`CalibrationReport::rejected`]; fewer than [`CalibrationOptions::min_views`] usable views
/// is an error. `progress` is called after each view and before the solver.
pub fn calibrate_from_images<P: AsRef<Path>>(
    paths: &[P],
    board: &Chessboard,
    options: &ImageCalibrationOptions,
    mut progress: impl FnMut(Progress<'_>),
) -> Result<CalibrationReport, CvError> {
    board.validate()?;
    options.chessboard.validate()?;
    options.calibration.validate()?;
    let total = paths.len();
    let mut size: Option<(u32, u32)> = None;
    let mut found: Vec<(PathBuf, Vec<Point2<f64>>)> = Vec::new();
    let mut rejected = Vec::new();
    for (index, path) in paths.iter().enumerate() {
        let path = path.as_ref();
        let outcome = match crate::load_gray(path) {
            Err(e) => Err(Rejection::Unreadable(e.to_string())),
            Ok(image) => {
                let this = (image.width() as u32, image.height() as u32);
                match size {
                    Some(expected) if expected != this => {
                        Err(Rejection::WrongSize { got: this, expected })
                    }
                    _ => {
                        size.get_or_insert(this);
                        find_chessboard(&image, board, &options.chessboard)?
                            .ok_or(Rejection::BoardNotFound)
                    }
                }
            }
        };
        match outcome {
            Ok(corners) => {
                progress(Progress::View { index, total, path, rejected: None });
                found.push((path.to_path_buf(), corners));
            }
            Err(reason) => {
                progress(Progress::View { index, total, path, rejected: Some(&reason) });
                rejected.push(RejectedView { path: path.to_path_buf(), reason });
            }
        }
    }
    let Some(size) = size.filter(|_| found.len() >= options.calibration.min_views) else {
        return Err(CvError::NotEnoughViews {
            needed: options.calibration.min_views,
            got: found.len(),
        });
    };
    progress(Progress::Calibrating { views: found.len() });
    let object = board.object_points();
    let object_points = vec![object; found.len()];
    let image_points: Vec<Vec<Point2<f64>>> = found.iter().map(|(_, c)| c.clone()).collect();
    let calibration = calibrate(&object_points, &image_points, size, &options.calibration)?;
    let views = found
        .into_iter()
        .zip(calibration.views)
        .map(|((path, corners), v)| ViewReport {
            path,
            corners,
            camera_from_board: v.camera_from_board,
            rms: v.rms,
            max_error: v.max_error,
        })
        .collect();
    Ok(CalibrationReport {
        camera: calibration.camera,
        rms: calibration.rms,
        views,
        rejected,
        board: *board,
        intrinsics_std: calibration.intrinsics_std,
    })
}
