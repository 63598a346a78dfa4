//! Errors: [`CameraError`] for files and camera descriptions, [`ProjectionError`] for the models.

use std::path::PathBuf;

/// What can go wrong with a camera description or a camera file.
///
/// File errors name the file and the field (`camera file cam.yaml: field camera_matrix: expected
/// 3x3, found 3x4`); syntax errors name the line.
#[derive(Debug, thiserror::Error)]
pub enum CameraError {
    /// A camera file could not be read or written.
    #[error("cannot access camera file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The file is not in the YAML subset that OpenCV's FileStorage and ROS camera_info use.
    #[error("camera file {path}: line {line}: {message}")]
    Syntax {
        /// The file (or `<string>` for in-memory text).
        path: PathBuf,
        /// The 1-based line.
        line: usize,
        /// What is wrong there.
        message: String,
    },
    /// A required field is absent.
    #[error("camera file {path}: missing field `{field}`")]
    MissingField {
        /// The file.
        path: PathBuf,
        /// The field, e.g. `camera_matrix` or `camera_matrix.data`.
        field: String,
    },
    /// A field of a file has a value the models cannot use (wrong shape, NaN, negative focal
    /// length, unknown distortion model...).
    #[error("camera file {path}: field `{field}`: {problem}")]
    Field {
        /// The file.
        path: PathBuf,
        /// The field, e.g. `distortion_coefficients`.
        field: String,
        /// What is wrong with it.
        problem: String,
    },
    /// An in-memory camera description is invalid (the field names the parameter, e.g. `fx`).
    #[error("invalid camera: `{field}`: {problem}")]
    Invalid {
        /// The parameter.
        field: String,
        /// What is wrong with it.
        problem: String,
    },
    /// `load` was given a name that is neither a shipped camera nor an existing file.
    #[error("unknown camera `{name}`: not a file and not one of the shipped cameras ({known})")]
    UnknownCamera {
        /// The name asked for.
        name: String,
        /// The shipped cameras' names, comma separated.
        known: String,
    },
}

impl CameraError {
    pub(crate) fn invalid(field: &str, problem: impl Into<String>) -> Self {
        CameraError::Invalid { field: field.to_owned(), problem: problem.into() }
    }
}

/// Why a point could not be projected or a pixel unprojected. Cheap to create (`Copy`): the
/// models return it on their hot paths without allocating.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ProjectionError {
    /// The point is not in front of the camera (`Z <= 0`), where `x = X/Z` [6.12] is undefined.
    #[error("point is not in front of the camera (Z = {z})")]
    BehindCamera {
        /// The point's depth.
        z: f64,
    },
    /// The input or the result is NaN or infinite (e.g. a rational model's denominator vanished).
    #[error("non-finite input or result")]
    NotFinite,
    /// The point lies where the distortion model folds over (the Jacobian of the distortion map
    /// is not orientation-preserving, or the fisheye angle reaches 90 degrees): its pixel is not
    /// unique, so the model is not valid there.
    #[error("outside the region where the distortion model is invertible")]
    OutsideValidRegion,
    /// Iterative undistortion did not reach its tolerance.
    #[error("undistortion did not converge in {iterations} iterations (residual {residual:e})")]
    NotConverged {
        /// Iterations made.
        iterations: usize,
        /// The last residual, in normalized coordinates.
        residual: f64,
    },
}
