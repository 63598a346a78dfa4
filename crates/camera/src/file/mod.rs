//! Camera files: OpenCV FileStorage YAML and ROS camera_info YAML, read and written.
//!
//! Both layouts share their field names, so one reader takes either:
//!
//! * `image_width`, `image_height`: the image size (required, positive integers);
//! * `camera_matrix`: 3x3 `K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]` (required; no skew);
//! * `distortion_coefficients`: a 1xN or Nx1 matrix in OpenCV's order (required);
//! * `distortion_model` (optional): `plumb_bob`, `rational_polynomial`, `equidistant` (ROS's
//!   names; `radtan`, `radial-tangential`, `fisheye` and `none` are accepted too); when absent
//!   the coefficient count decides (4 or 5: plumb_bob, 8: rational_polynomial; 12 or 14 when the
//!   thin-prism and tilt terms are zero), as OpenCV does;
//! * `camera_name`, `rectification_matrix` (3x3), `projection_matrix` (3x4): ROS's, optional.
//!
//! Matrices are OpenCV's `!!opencv-matrix` mappings (`rows`, `cols`, `dt`, `data`) or ROS's
//! untagged `rows`, `cols`, `data`. Other fields (OpenCV's calibration sample writes
//! `avg_reprojection_error`, `extrinsic_parameters`...) are ignored.
//!
//! Writing: [`CameraFile::to_opencv_yaml`] produces what `cv::FileStorage` writes (OpenCV 4.7
//! and later: `%YAML:1.0` header, `%.17g` numbers, integers as `1.`, flow data wrapped at
//! column 71), so OpenCV reads it back with `fs["camera_matrix"] >> K`;
//! [`CameraFile::to_ros_yaml`] produces what ROS's camera_calibration_parsers write.
//!
//! Errors name the file and the field ([`CameraError`]).

mod yaml;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Matrix3x4};

use crate::camera::Camera;
use crate::distortion::{Distortion, Fisheye, RadialTangential};
use crate::error::CameraError;
use crate::pinhole::Intrinsics;
use yaml::{Node, Value};

/// The two layouts of camera files.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileFormat {
    /// OpenCV FileStorage YAML (`%YAML:1.0`, `!!opencv-matrix`).
    OpenCv,
    /// ROS camera_info YAML (camera_calibration_parsers).
    Ros,
}

/// What a camera file holds: the camera and ROS's extra fields.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraFile {
    /// The camera.
    pub camera: Camera,
    /// ROS `camera_name` (written as `camera` to ROS files when `None`).
    pub name: Option<String>,
    /// ROS `rectification_matrix` (identity when written and `None`).
    pub rectification: Option<Matrix3<f64>>,
    /// ROS `projection_matrix` (`[K | 0]` when written and `None`).
    pub projection: Option<Matrix3x4<f64>>,
    /// The layout the file was read in.
    pub format: FileFormat,
}

/// The cameras shipped in `calib/cameras/`, by name: (name, YAML text).
const SHIPPED: &[(&str, &str)] = &[
    ("opencv-samples-left", include_str!("../../../../calib/cameras/opencv-samples-left.yaml")),
    (
        "opencv-samples-left-visp",
        include_str!("../../../../calib/cameras/opencv-samples-left-visp.yaml"),
    ),
    ("opencv-extra-calib1", include_str!("../../../../calib/cameras/opencv-extra-calib1.yaml")),
    ("euroc-mh01-cam0", include_str!("../../../../calib/cameras/euroc-mh01-cam0.yaml")),
    ("visp-apriltag", include_str!("../../../../calib/cameras/visp-apriltag.yaml")),
    (
        "visp-apriltag-benchmark",
        include_str!("../../../../calib/cameras/visp-apriltag-benchmark.yaml"),
    ),
    ("visp-castle-simu", include_str!("../../../../calib/cameras/visp-castle-simu.yaml")),
    ("visp-mbt-cube", include_str!("../../../../calib/cameras/visp-mbt-cube.yaml")),
    ("visp-franka-handeye", include_str!("../../../../calib/cameras/visp-franka-handeye.yaml")),
    (
        "visp-franka-eye-to-hand-doc",
        include_str!("../../../../calib/cameras/visp-franka-eye-to-hand-doc.yaml"),
    ),
    ("visp-rbt-color", include_str!("../../../../calib/cameras/visp-rbt-color.yaml")),
    ("visp-circles", include_str!("../../../../calib/cameras/visp-circles.yaml")),
];

/// The names of the shipped cameras (`calib/cameras/<name>.yaml`).
pub fn shipped_names() -> impl Iterator<Item = &'static str> {
    SHIPPED.iter().map(|(name, _)| *name)
}

/// A shipped camera by name (`calib/cameras/<name>.yaml`, embedded at build time), or a camera
/// file by path.
pub fn load(name_or_path: &str) -> Result<CameraFile, CameraError> {
    if let Some((name, text)) = SHIPPED.iter().find(|(name, _)| *name == name_or_path) {
        return from_yaml_str(text, Path::new(&format!("calib/cameras/{name}.yaml")));
    }
    let path = Path::new(name_or_path);
    if path.exists() {
        return load_file(path);
    }
    Err(CameraError::UnknownCamera {
        name: name_or_path.to_owned(),
        known: shipped_names().collect::<Vec<_>>().join(", "),
    })
}

/// Reads a camera file (either layout).
pub fn load_file(path: &Path) -> Result<CameraFile, CameraError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| CameraError::Io { path: path.to_owned(), source })?;
    from_yaml_str(&text, path)
}

/// Parses a camera file's text; `path` names it in errors (use `<string>` for in-memory text).
pub fn from_yaml_str(text: &str, path: &Path) -> Result<CameraFile, CameraError> {
    let doc = yaml::parse(text).map_err(|e| CameraError::Syntax {
        path: path.to_owned(),
        line: e.line,
        message: e.message,
    })?;
    let Value::Map(fields) = &doc.root.value else {
        return Err(CameraError::Syntax {
            path: path.to_owned(),
            line: doc.root.line,
            message: "expected a mapping of fields at the top level".into(),
        });
    };
    let r = Reader { path, fields };
    let width = r.dimension("image_width")?;
    let height = r.dimension("image_height")?;

    let (k, opencv_k) = r.matrix("camera_matrix")?.ok_or_else(|| r.missing("camera_matrix"))?;
    if (k.rows, k.cols) != (3, 3) {
        return Err(r.field("camera_matrix", format!("expected 3x3, found {}x{}", k.rows, k.cols)));
    }
    let intrinsics = Intrinsics::from_matrix(&Matrix3::from_row_slice(&k.data))
        .map_err(|e| r.field("camera_matrix", invalid_problem(e)))?;

    let (d, opencv_d) =
        r.matrix("distortion_coefficients")?.ok_or_else(|| r.missing("distortion_coefficients"))?;
    if d.rows != 1 && d.cols != 1 && !d.data.is_empty() {
        return Err(r.field(
            "distortion_coefficients",
            format!("expected a 1xN or Nx1 vector, found {}x{}", d.rows, d.cols),
        ));
    }
    let model = r.string("distortion_model")?;
    let distortion = distortion_of(&r, model.as_deref(), &d.data)?;

    let name = r.string("camera_name")?;
    let rectification = match r.matrix("rectification_matrix")? {
        None => None,
        Some((m, _)) if (m.rows, m.cols) == (3, 3) => Some(Matrix3::from_row_slice(&m.data)),
        Some((m, _)) => {
            return Err(r.field(
                "rectification_matrix",
                format!("expected 3x3, found {}x{}", m.rows, m.cols),
            ));
        }
    };
    let projection = match r.matrix("projection_matrix")? {
        None => None,
        Some((m, _)) if (m.rows, m.cols) == (3, 4) => Some(Matrix3x4::from_row_slice(&m.data)),
        Some((m, _)) => {
            return Err(
                r.field("projection_matrix", format!("expected 3x4, found {}x{}", m.rows, m.cols))
            );
        }
    };
    let format = if doc.yaml_directive.is_some() || opencv_k || opencv_d {
        FileFormat::OpenCv
    } else {
        FileFormat::Ros
    };
    let camera = Camera { intrinsics, distortion, width, height };
    Ok(CameraFile { camera, name, rectification, projection, format })
}

fn invalid_problem(e: CameraError) -> String {
    match e {
        CameraError::Invalid { field, problem } => format!("{field}: {problem}"),
        other => other.to_string(),
    }
}

/// The distortion model of a file's `distortion_model` and coefficients.
fn distortion_of(
    r: &Reader<'_>,
    model: Option<&str>,
    c: &[f64],
) -> Result<Distortion, CameraError> {
    const FIELD: &str = "distortion_coefficients";
    let count_error = |model: &str, expected: &str| {
        r.field(FIELD, format!("{model} takes {expected} coefficients, found {}", c.len()))
    };
    // OpenCV's 12 and 14 coefficient vectors add thin-prism (s1-s4) and tilt (tauX, tauY) terms.
    let rational_prefix = |name: &str| -> Result<RadialTangential, CameraError> {
        if c.len() > 8 && c[8..].iter().any(|&v| v != 0.0) {
            return Err(r.field(
                FIELD,
                format!(
                    "{name}: thin-prism (s1-s4) and tilt (tauX, tauY) coefficients are not \
                     supported, found {:?}",
                    &c[8..]
                ),
            ));
        }
        Ok(RadialTangential::from_coefficients(&c[..8]).expect("8 coefficients"))
    };
    let radial_tangential = |rt: RadialTangential| {
        if rt.is_zero() { Distortion::None } else { Distortion::RadialTangential(rt) }
    };
    let lower = model.map(|m| m.trim().to_ascii_lowercase());
    match lower.as_deref() {
        None => match c.len() {
            0 => Ok(Distortion::None),
            4 | 5 => Ok(radial_tangential(RadialTangential::from_coefficients(c).expect("4 or 5"))),
            8 | 12 | 14 => Ok(radial_tangential(rational_prefix("distortion vector")?)),
            _ => Err(count_error("an OpenCV distortion vector", "4, 5, 8, 12 or 14")),
        },
        Some("plumb_bob" | "radtan" | "radial-tangential" | "radial_tangential") => match c.len() {
            4 | 5 => Ok(radial_tangential(RadialTangential::from_coefficients(c).expect("4 or 5"))),
            _ => Err(count_error("plumb_bob", "4 or 5")),
        },
        Some("rational_polynomial") => match c.len() {
            8 | 12 | 14 => Ok(radial_tangential(rational_prefix("rational_polynomial")?)),
            _ => Err(count_error("rational_polynomial", "8")),
        },
        Some("equidistant" | "fisheye") => match *c {
            [k1, k2, k3, k4] => Ok(Distortion::Fisheye(Fisheye::new(k1, k2, k3, k4))),
            _ => Err(count_error("equidistant", "4")),
        },
        Some("none") => {
            if c.iter().all(|&v| v == 0.0) {
                Ok(Distortion::None)
            } else {
                Err(r.field(FIELD, "distortion_model is `none` but coefficients are not zero"))
            }
        }
        Some(_) => Err(r.field(
            "distortion_model",
            format!(
                "unknown distortion model `{}` (expected plumb_bob, rational_polynomial or \
                 equidistant)",
                model.unwrap_or_default()
            ),
        )),
    }
}

struct Matrix {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

struct Reader<'a> {
    path: &'a Path,
    fields: &'a [(String, Node)],
}

impl Reader<'_> {
    fn get(&self, key: &str) -> Option<&Node> {
        self.fields.iter().find(|(k, _)| k == key).map(|(_, v)| v)
    }

    fn missing(&self, field: &str) -> CameraError {
        CameraError::MissingField { path: self.path.to_owned(), field: field.to_owned() }
    }

    fn field(&self, field: &str, problem: impl Into<String>) -> CameraError {
        CameraError::Field {
            path: self.path.to_owned(),
            field: field.to_owned(),
            problem: problem.into(),
        }
    }

    fn dimension(&self, key: &str) -> Result<u32, CameraError> {
        let node = self.get(key).ok_or_else(|| self.missing(key))?;
        let text = match &node.value {
            Value::Scalar { text, quoted: false } => text,
            _ => return Err(self.field(key, "expected a positive integer")),
        };
        match text.parse::<u32>() {
            Ok(n) if n > 0 => Ok(n),
            _ => Err(self.field(key, format!("expected a positive integer, found `{text}`"))),
        }
    }

    fn string(&self, key: &str) -> Result<Option<String>, CameraError> {
        match self.get(key) {
            None => Ok(None),
            Some(Node { value: Value::Scalar { text, .. }, .. }) => Ok(Some(text.clone())),
            Some(Node { value: Value::Null, .. }) => Ok(Some(String::new())),
            Some(_) => Err(self.field(key, "expected a string")),
        }
    }

    /// A matrix field and whether it was tagged `!!opencv-matrix` (or had `dt`).
    fn matrix(&self, key: &str) -> Result<Option<(Matrix, bool)>, CameraError> {
        let Some(node) = self.get(key) else { return Ok(None) };
        let Value::Map(m) = &node.value else {
            return Err(self.field(key, "expected a matrix (a mapping with rows, cols and data)"));
        };
        let sub = |name: &str| m.iter().find(|(k, _)| k == name).map(|(_, v)| v);
        let tagged = node.tag.as_deref().is_some_and(|t| t.contains("opencv-matrix"));
        if let Some(tag) = node.tag.as_deref()
            && !tagged
        {
            return Err(
                self.field(key, format!("unexpected tag `{tag}` (expected !!opencv-matrix)"))
            );
        }
        let int = |name: &str| -> Result<usize, CameraError> {
            let full = format!("{key}.{name}");
            match sub(name) {
                None => Err(self.missing(&full)),
                Some(Node { value: Value::Scalar { text, quoted: false }, .. }) => {
                    text.parse::<usize>().map_err(|_| {
                        self.field(
                            &full,
                            format!("expected a non-negative integer, found `{text}`"),
                        )
                    })
                }
                Some(_) => Err(self.field(&full, "expected a non-negative integer")),
            }
        };
        let rows = int("rows")?;
        let cols = int("cols")?;
        let dt = match sub("dt") {
            None => None,
            Some(Node { value: Value::Scalar { text, .. }, .. }) => Some(text.as_str()),
            Some(_) => {
                return Err(self.field(&format!("{key}.dt"), "expected an OpenCV type letter"));
            }
        };
        if let Some(dt) = dt {
            // OpenCV's element types: u (uchar), c (char), w (ushort), s (short), i (int),
            // f (float), d (double), h (float16).
            if !matches!(dt, "u" | "c" | "w" | "s" | "i" | "f" | "d" | "h") {
                return Err(self.field(
                    &format!("{key}.dt"),
                    format!("unsupported element type `{dt}` (expected d, f or an integer type)"),
                ));
            }
        }
        let data_field = format!("{key}.data");
        let items = match sub("data") {
            None => return Err(self.missing(&data_field)),
            Some(Node { value: Value::Seq(items), .. }) => items,
            Some(Node { value: Value::Null, .. }) => &Vec::new(),
            Some(_) => return Err(self.field(&data_field, "expected a sequence of numbers")),
        };
        if items.len() != rows * cols {
            return Err(self.field(
                &data_field,
                format!("{rows}x{cols} matrix needs {} values, found {}", rows * cols, items.len()),
            ));
        }
        let mut data = Vec::with_capacity(items.len());
        for (i, item) in items.iter().enumerate() {
            let value = match &item.value {
                Value::Scalar { text, quoted: false } => parse_number(text),
                _ => None,
            };
            match value {
                Some(v) if v.is_finite() => data.push(v),
                Some(v) => {
                    return Err(
                        self.field(&format!("{data_field}[{i}]"), format!("not finite ({v})"))
                    );
                }
                None => {
                    return Err(self.field(&format!("{data_field}[{i}]"), "expected a number"));
                }
            }
        }
        Ok(Some((Matrix { rows, cols, data }, tagged || dt.is_some())))
    }
}

/// A YAML number (with `.inf`, `.nan` as YAML writes them).
fn parse_number(text: &str) -> Option<f64> {
    match text.to_ascii_lowercase().as_str() {
        ".inf" | "+.inf" => Some(f64::INFINITY),
        "-.inf" => Some(f64::NEG_INFINITY),
        ".nan" => Some(f64::NAN),
        t => t.parse::<f64>().ok(),
    }
}

impl CameraFile {
    /// A file for a camera, without ROS's extra fields.
    pub fn new(camera: Camera) -> Self {
        Self {
            camera,
            name: None,
            rectification: None,
            projection: None,
            format: FileFormat::OpenCv,
        }
    }

    /// The text in the given layout.
    pub fn to_yaml(&self, format: FileFormat) -> String {
        match format {
            FileFormat::OpenCv => self.to_opencv_yaml(),
            FileFormat::Ros => self.to_ros_yaml(),
        }
    }

    /// Writes the file in the given layout.
    pub fn save(&self, path: &Path, format: FileFormat) -> Result<(), CameraError> {
        std::fs::write(path, self.to_yaml(format))
            .map_err(|source| CameraError::Io { path: PathBuf::from(path), source })
    }

    /// OpenCV FileStorage YAML, as `cv::FileStorage` writes `image_width`, `image_height`,
    /// `camera_matrix`, `distortion_model` and `distortion_coefficients` (Nx1); then
    /// `camera_name`, `rectification_matrix` and `projection_matrix` when present.
    pub fn to_opencv_yaml(&self) -> String {
        let c = &self.camera;
        let mut s = String::from("%YAML:1.0\n---\n");
        let _ = writeln!(s, "image_width: {}", c.width);
        let _ = writeln!(s, "image_height: {}", c.height);
        opencv_matrix(&mut s, "camera_matrix", 3, 3, c.intrinsics.matrix().transpose().as_slice());
        let _ = writeln!(s, "distortion_model: {}", c.distortion.model_name());
        let (coefficients, n) = c.distortion.coefficients();
        opencv_matrix(&mut s, "distortion_coefficients", n, 1, &coefficients[..n]);
        if let Some(name) = &self.name {
            let _ = writeln!(s, "camera_name: {}", opencv_string(name));
        }
        if let Some(r) = &self.rectification {
            opencv_matrix(&mut s, "rectification_matrix", 3, 3, r.transpose().as_slice());
        }
        if let Some(p) = &self.projection {
            opencv_matrix(&mut s, "projection_matrix", 3, 4, p.transpose().as_slice());
        }
        s
    }

    /// ROS camera_info YAML, in camera_calibration_parsers' order. The rectification defaults
    /// to the identity and the projection to `[K | 0]` (a monocular camera rectified to its own
    /// intrinsics) when absent.
    pub fn to_ros_yaml(&self) -> String {
        let c = &self.camera;
        let mut s = String::new();
        let _ = writeln!(s, "image_width: {}", c.width);
        let _ = writeln!(s, "image_height: {}", c.height);
        let _ =
            writeln!(s, "camera_name: {}", ros_string(self.name.as_deref().unwrap_or("camera")));
        ros_matrix(&mut s, "camera_matrix", 3, 3, c.intrinsics.matrix().transpose().as_slice());
        let _ = writeln!(s, "distortion_model: {}", c.distortion.model_name());
        let (coefficients, n) = c.distortion.coefficients();
        ros_matrix(&mut s, "distortion_coefficients", 1, n, &coefficients[..n]);
        let r = self.rectification.unwrap_or_else(Matrix3::identity);
        ros_matrix(&mut s, "rectification_matrix", 3, 3, r.transpose().as_slice());
        let p = self.projection.unwrap_or_else(|| {
            let mut p = Matrix3x4::zeros();
            p.fixed_view_mut::<3, 3>(0, 0).copy_from(&c.intrinsics.matrix());
            p
        });
        ros_matrix(&mut s, "projection_matrix", 3, 4, p.transpose().as_slice());
        s
    }
}

impl Camera {
    /// Reads a shipped camera by name or a camera file by path (see [`load`]).
    pub fn load(name_or_path: &str) -> Result<Camera, CameraError> {
        Ok(load(name_or_path)?.camera)
    }

    /// The camera as OpenCV FileStorage YAML ([`CameraFile::to_opencv_yaml`]).
    pub fn to_opencv_yaml(&self) -> String {
        CameraFile::new(*self).to_opencv_yaml()
    }
}

/// `cv::FileStorage`'s matrix block: 3-space indented fields, flow data wrapped as its YAML
/// emitter does (a new line, indented 7, when an item would end past column 71).
fn opencv_matrix(s: &mut String, key: &str, rows: usize, cols: usize, row_major: &[f64]) {
    let _ = writeln!(s, "{key}: !!opencv-matrix");
    let _ = writeln!(s, "   rows: {rows}");
    let _ = writeln!(s, "   cols: {cols}");
    s.push_str("   dt: d\n");
    let mut line = String::from("   data: [");
    for (i, &v) in row_major.iter().enumerate() {
        let item = opencv_double(v);
        if i > 0 {
            line.push(',');
        }
        let new_offset = line.len() + item.len();
        if i > 0 && new_offset > 71 && new_offset - 7 > 10 {
            s.push_str(&line);
            s.push('\n');
            line.clear();
            line.push_str("       ");
        } else {
            line.push(' ');
        }
        line.push_str(&item);
    }
    line.push_str(" ]");
    s.push_str(&line);
    s.push('\n');
}

/// A double as OpenCV's FileStorage writes it: `%d.` for integral values, `%.17g` otherwise,
/// `.Inf`, `-.Inf`, `.Nan`.
pub(crate) fn opencv_double(v: f64) -> String {
    if v.is_nan() {
        return ".Nan".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { ".Inf".into() } else { "-.Inf".into() };
    }
    if v == v.round() && v.abs() < 2147483647.0 {
        return format!("{}.", v.round() as i64);
    }
    format_g17(v)
}

/// C's `printf("%.17g", v)` for finite `v`.
fn format_g17(v: f64) -> String {
    const P: i32 = 17;
    // `{:.16e}`: 17 significant digits, correctly rounded, as `d.dddde[-]X`.
    let e_form = format!("{:.16e}", v);
    let (mantissa, exp) = e_form.split_once('e').expect("exponent");
    let exp: i32 = exp.parse().expect("integer exponent");
    let negative = mantissa.starts_with('-');
    let digits: String = mantissa.chars().filter(char::is_ascii_digit).collect();
    let mut out = String::new();
    if negative {
        out.push('-');
    }
    if (-4..P).contains(&exp) {
        // Fixed notation with P - 1 - exp decimals.
        if exp >= 0 {
            let int_len = (exp + 1) as usize;
            out.push_str(&digits[..int_len]);
            let frac = digits[int_len..].trim_end_matches('0');
            if !frac.is_empty() {
                out.push('.');
                out.push_str(frac);
            }
        } else {
            out.push_str("0.");
            for _ in 0..(-exp - 1) {
                out.push('0');
            }
            out.push_str(digits.trim_end_matches('0'));
        }
    } else {
        out.push_str(&digits[..1]);
        let frac = digits[1..].trim_end_matches('0');
        if !frac.is_empty() {
            out.push('.');
            out.push_str(frac);
        }
        let _ = write!(out, "e{}{:02}", if exp < 0 { '-' } else { '+' }, exp.abs());
    }
    out
}

/// A string as OpenCV's YAML emitter writes it: plain when it is a simple word, else quoted.
fn opencv_string(text: &str) -> String {
    let plain = !text.is_empty()
        && !text.starts_with(' ')
        && !text.starts_with(|c: char| c.is_ascii_digit() || matches!(c, '+' | '-' | '.'))
        && text.chars().all(|c| c.is_ascii_alphanumeric() || " _-()/+;".contains(c));
    if plain { text.to_owned() } else { quoted(text) }
}

/// A double-quoted YAML string.
fn quoted(text: &str) -> String {
    let mut s = String::from("\"");
    for c in text.chars() {
        match c {
            '"' => s.push_str("\\\""),
            '\\' => s.push_str("\\\\"),
            '\n' => s.push_str("\\n"),
            '\r' => s.push_str("\\r"),
            '\t' => s.push_str("\\t"),
            c => s.push(c),
        }
    }
    s.push('"');
    s
}

/// A string for ROS files: plain when it cannot be mistaken for anything else.
fn ros_string(text: &str) -> String {
    let plain = !text.is_empty()
        && text.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
        && text.chars().all(|c| c.is_ascii_alphanumeric() || "_-./".contains(c))
        && !matches!(
            text.to_ascii_lowercase().as_str(),
            "true" | "false" | "null" | "yes" | "no" | "on" | "off"
        );
    if plain { text.to_owned() } else { quoted(text) }
}

/// A ROS matrix: `rows`, `cols`, flow `data`, indented 2.
fn ros_matrix(s: &mut String, key: &str, rows: usize, cols: usize, row_major: &[f64]) {
    let _ = writeln!(s, "{key}:");
    let _ = writeln!(s, "  rows: {rows}");
    let _ = writeln!(s, "  cols: {cols}");
    let items: Vec<String> = row_major.iter().map(|&v| ros_double(v)).collect();
    let _ = writeln!(s, "  data: [{}]", items.join(", "));
}

/// A double for ROS (and any YAML 1.1 reader, e.g. PyYAML): integers plain, otherwise the
/// shortest text that reads back to the same value, with a `.` and a signed exponent.
fn ros_double(v: f64) -> String {
    if v == v.trunc() && v.abs() < 1e15 {
        return format!("{}", v as i64);
    }
    let a = v.abs();
    if (1e-4..1e15).contains(&a) {
        return format!("{v}");
    }
    let e = format!("{v:e}");
    let (mantissa, exp) = e.split_once('e').expect("exponent");
    let mantissa =
        if mantissa.contains('.') { mantissa.to_owned() } else { format!("{mantissa}.0") };
    let exp: i32 = exp.parse().expect("integer exponent");
    format!("{mantissa}e{}{:02}", if exp < 0 { '-' } else { '+' }, exp.abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::excessive_precision)] // glibc's printed digits, kept as printed
    fn g17_matches_c() {
        // Values and their `printf("%.17g")` text (glibc).
        for (v, want) in [
            (535.91573396163199, "535.91573396163199"),
            (-0.26637260909660682, "-0.26637260909660682"),
            (0.0017831947042852964, "0.0017831947042852964"),
            (-0.00028122100441115472, "-0.00028122100441115472"),
            (1.76187114e-05, "1.7618711400000001e-05"),
            (0.5, "0.5"),
            (1e20, "1e+20"),
            (1.5e-300, "1.5000000000000001e-300"),
            (123456789012345678.0, "1.2345678901234568e+17"),
        ] {
            assert_eq!(format_g17(v), want, "{v:e}");
        }
        assert_eq!(opencv_double(1.0), "1.");
        assert_eq!(opencv_double(-0.0), "0.");
        assert_eq!(opencv_double(640.0), "640.");
        assert_eq!(opencv_double(f64::NAN), ".Nan");
    }

    #[test]
    fn ros_doubles_read_back() {
        for v in [0.0, 1.0, -3.0, 535.915733961632, 1.76187114e-05, 5e-5, 1e300, -2.5e-7, 1e15] {
            let text = ros_double(v);
            assert_eq!(parse_number(&text), Some(v), "{text}");
            // YAML 1.1 floats need a dot and a signed exponent.
            if text.contains('e') {
                assert!(
                    text.contains('.') && (text.contains("e-") || text.contains("e+")),
                    "{text}"
                );
            }
        }
    }
}
