//! The OpenCV boundary (feature `opencv`): the error type of the OpenCV-backed modules
//! ([`calib`](crate::calib), [`klt`](crate::klt), [`lines`](crate::lines)) and the conversion of
//! [`GrayImage`] to `cv::Mat` without copying.
//!
//! Pixel convention: OpenCV's, the project's (pixel centres at integer coordinates), so points
//! cross this boundary unchanged.

use opencv::boxed_ref::BoxedRef;
use opencv::core::Mat;

use crate::GrayImage;

/// Errors of the OpenCV-backed modules. Each names the call, the parameter or the file.
#[derive(Debug, thiserror::Error)]
pub enum CvError {
    /// An OpenCV function returned an error.
    #[error("OpenCV {call} failed: {source}")]
    OpenCv {
        /// The OpenCV function (its C++ name).
        call: &'static str,
        /// OpenCV's error (code and message).
        #[source]
        source: opencv::Error,
    },
    /// A parameter out of its range (or NaN).
    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter {
        /// The parameter's field name.
        name: &'static str,
        /// Why it is refused.
        reason: String,
    },
    /// An input image that the call cannot use (empty, too small, of another size).
    #[error("image {name}: {reason}")]
    BadImage {
        /// Which image argument.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// Point lists that do not fit together (lengths, counts, non-finite values).
    #[error("invalid input {name}: {reason}")]
    BadInput {
        /// The argument (`object_points[3]`, `image_points`, ...).
        name: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Calibration needs more usable views than it got.
    #[error("calibration needs at least {needed} views with a detected board, got {got}")]
    NotEnoughViews {
        /// The minimum.
        needed: usize,
        /// Usable views.
        got: usize,
    },
    /// An image file could not be read or decoded.
    #[error(transparent)]
    Image(#[from] crate::Error),
    /// The resulting camera is invalid, or a camera argument is.
    #[error(transparent)]
    Camera(#[from] kinesight_camera::CameraError),
}

/// Wraps an OpenCV result, naming the call.
pub(crate) trait CvContext<T> {
    /// The result with the OpenCV error tagged by `call`.
    fn call(self, call: &'static str) -> Result<T, CvError>;
}

impl<T> CvContext<T> for opencv::Result<T> {
    #[inline]
    fn call(self, call: &'static str) -> Result<T, CvError> {
        self.map_err(|source| CvError::OpenCv { call, source })
    }
}

/// A `CV_8UC1` Mat header over the image's pixels (no copy; it borrows the image).
pub(crate) fn gray_mat<'a>(
    image: &'a GrayImage,
    name: &'static str,
) -> Result<BoxedRef<'a, Mat>, CvError> {
    if image.width() == 0 || image.height() == 0 {
        return Err(CvError::BadImage { name, reason: "empty image".into() });
    }
    let (w, h) = (to_i32(image.width(), name)?, to_i32(image.height(), name)?);
    Mat::new_rows_cols_with_data(h, w, image.as_slice()).call("Mat::new_rows_cols_with_data")
}

fn to_i32(n: usize, name: &'static str) -> Result<i32, CvError> {
    i32::try_from(n).map_err(|_| CvError::BadImage { name, reason: format!("size {n} too large") })
}

/// Checks that `value` is finite and `> 0`.
pub(crate) fn positive(value: f64, name: &'static str) -> Result<(), CvError> {
    if !(value > 0.0) || !value.is_finite() {
        return Err(CvError::InvalidParameter { name, reason: format!("{value} (must be > 0)") });
    }
    Ok(())
}

/// Checks that `value` is finite and `>= 0`.
pub(crate) fn non_negative(value: f64, name: &'static str) -> Result<(), CvError> {
    if !(value >= 0.0) || !value.is_finite() {
        return Err(CvError::InvalidParameter { name, reason: format!("{value} (must be >= 0)") });
    }
    Ok(())
}
