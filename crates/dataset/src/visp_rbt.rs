//! Importer for ViSP's RGB-D AprilTag-grid sequence (lagadic/visp-images `rbt/sequence`, the
//! data of ViSP's render-based tracker tests), read in place or converted once to the kinesight
//! layout ([`convert`]).
//!
//! The folder holds:
//!
//! * `cam.json`: `{"w", "h", "px", "py", "u0", "v0", "model", ...}`, ViSP's
//!   `vpCameraParameters` (`perspectiveProjWithoutDistortion`, or `perspectiveProjWithDistortion`
//!   with `kud`, which is OpenCV's `k1`);
//! * `color_image_NNNN.png`: the frames (RGB; frame index `NNNN`);
//! * `apriltag_data.json` (optional): `{"tag_size", "grid": [cMg per frame, 4x4],
//!   "detections": [per frame {"<id>": {"tag_corners": 4 x [row, col], "cMo": 4x4,
//!   "confidence"}}]}`, the detections ViSP's AprilTag detector made (ViSP and the AprilTag
//!   library put pixel centres at +0.5: [`ReferenceTag::corners`] are converted to the project's
//!   convention) and the grid pose, taken as the ground truth `camera_from_target`.
//!   `cMo_refined` is ignored (it holds garbage in places).

use std::path::{Path, PathBuf};

use kinesight_camera::{Camera, Distortion, Intrinsics, RadialTangential};
use kinesight_spatial::{Pose, Rotation};
use nalgebra::{Matrix3, Point2, Translation3};
use serde_json::Value;

use crate::error::DatasetError;
use crate::format::FrameMeta;
use crate::reader::Dataset;
use crate::writer::{DatasetWriter, FrameRow, WriterOptions};

/// The camera file of the layout.
pub const CAMERA_JSON: &str = "cam.json";
/// The detections and grid poses of the layout.
pub const APRILTAG_JSON: &str = "apriltag_data.json";
const FRAME_PREFIX: &str = "color_image_";

/// One tag as ViSP detected it in a frame of the sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceTag {
    /// The tag's id (family 36h11).
    pub id: u32,
    /// Its corners, pixels in the project's convention (pixel centres at integer coordinates:
    /// ViSP's `(row, col)` minus 0.5), in the AprilTag library's order.
    pub corners: [Point2<f64>; 4],
    /// ViSP's pose of the tag, `camera_from_tag` (`cMo`).
    pub camera_from_tag: Pose,
    /// ViSP's detection confidence, when the file gives it.
    pub confidence: Option<f64>,
}

/// The ViSP sequence as read: camera, frames present and, when `apriltag_data.json` is there,
/// the tag size, the grid poses and the reference detections.
#[derive(Debug, Clone)]
pub struct VispRbtSequence {
    /// The folder.
    pub dir: PathBuf,
    /// The colour camera (from `cam.json`).
    pub camera: Camera,
    /// The frames present (`color_image_NNNN.png`, by index), with the grid pose as ground truth
    /// when known. No timestamps: the sequence has none.
    pub frames: Vec<FrameMeta>,
    /// Side of the tags, metres (`tag_size`; `None` without `apriltag_data.json`).
    pub tag_size: Option<f64>,
    /// ViSP's detections per frame index (all frames of the JSON file, present or not).
    pub references: Vec<Vec<ReferenceTag>>,
}

/// Whether `dir` looks like the ViSP layout: a `color_image_*.png` and `cam.json` or
/// `apriltag_data.json`.
pub(crate) fn looks_like(dir: &Path) -> bool {
    let has_meta = dir.join(CAMERA_JSON).is_file() || dir.join(APRILTAG_JSON).is_file();
    has_meta && frame_files(dir).map(|f| !f.is_empty()).unwrap_or(false)
}

/// The `color_image_NNNN.png` files of `dir`, sorted by index.
fn frame_files(dir: &Path) -> Result<Vec<(u64, String)>, DatasetError> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| DatasetError::io(dir, e))? {
        let entry = entry.map_err(|e| DatasetError::io(dir, e))?;
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let Some(number) = name.strip_prefix(FRAME_PREFIX).and_then(|r| r.strip_suffix(".png"))
        else {
            continue;
        };
        if let Ok(index) = number.parse::<u64>() {
            out.push((index, name.to_string()));
        }
    }
    out.sort();
    Ok(out)
}

fn field_error(path: &Path, field: impl Into<String>, message: impl Into<String>) -> DatasetError {
    DatasetError::Field { path: path.to_path_buf(), field: field.into(), message: message.into() }
}

fn read_json(path: &Path) -> Result<Value, DatasetError> {
    let text = std::fs::read_to_string(path).map_err(|e| DatasetError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| DatasetError::Csv {
        path: path.to_path_buf(),
        line: e.line(),
        message: format!("invalid JSON: {e}"),
    })
}

fn number(v: &Value, path: &Path, field: &str) -> Result<f64, DatasetError> {
    match v.get(field).map(Value::as_f64) {
        Some(Some(x)) if x.is_finite() => Ok(x),
        Some(_) => Err(field_error(path, field, "not a finite number")),
        None => Err(field_error(path, field, "missing")),
    }
}

/// The camera of `cam.json`.
fn camera_from_json(path: &Path) -> Result<Camera, DatasetError> {
    let v = read_json(path)?;
    let (px, py) = (number(&v, path, "px")?, number(&v, path, "py")?);
    let (u0, v0) = (number(&v, path, "u0")?, number(&v, path, "v0")?);
    let size = |f: &str| -> Result<u32, DatasetError> {
        let x = number(&v, path, f)?;
        if x >= 1.0 && x.fract() == 0.0 && x <= u32::MAX as f64 {
            Ok(x as u32)
        } else {
            Err(field_error(path, f, format!("{x} is not a positive integer")))
        }
    };
    let (w, h) = (size("w")?, size("h")?);
    let model = v.get("model").and_then(Value::as_str).unwrap_or("");
    // ViSP's radial model u = u0 + px x (1 + kud r^2) is OpenCV's with k1 = kud.
    let distortion = match model {
        "perspectiveProjWithoutDistortion" => Distortion::None,
        "perspectiveProjWithDistortion" => {
            let kud = number(&v, path, "kud")?;
            Distortion::RadialTangential(RadialTangential::new(kud, 0.0, 0.0, 0.0, 0.0))
        }
        other => {
            return Err(field_error(
                path,
                "model",
                format!(
                    "{other:?}: expected perspectiveProjWithoutDistortion or \
                     perspectiveProjWithDistortion"
                ),
            ));
        }
    };
    Camera::new(Intrinsics::new(px, py, u0, v0), distortion, w, h).map_err(DatasetError::from)
}

/// A 4x4 homogeneous matrix (rows) as a pose.
fn pose_from_rows(v: &Value, path: &Path, field: &str) -> Result<Pose, DatasetError> {
    let bad = || field_error(path, field, "expected a 4x4 matrix of finite numbers");
    let rows = v.as_array().filter(|r| r.len() == 4).ok_or_else(bad)?;
    let mut m = [[0.0; 4]; 4];
    for (i, row) in rows.iter().enumerate() {
        let row = row.as_array().filter(|r| r.len() == 4).ok_or_else(bad)?;
        for (j, x) in row.iter().enumerate() {
            m[i][j] = x.as_f64().filter(|x| x.is_finite()).ok_or_else(bad)?;
        }
    }
    let r = Matrix3::new(
        m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2],
    );
    if (r.transpose() * r - Matrix3::identity()).abs().max() > 1e-6 {
        return Err(field_error(path, field, "the rotation block is not a rotation"));
    }
    Ok(Pose::from_parts(
        Translation3::new(m[0][3], m[1][3], m[2][3]),
        Rotation::from_matrix_unchecked(r),
    ))
}

/// The content of `apriltag_data.json`: tag size, grid poses, detections per frame.
type AprilTagData = (f64, Vec<Pose>, Vec<Vec<ReferenceTag>>);

fn read_apriltag_data(path: &Path) -> Result<AprilTagData, DatasetError> {
    let v = read_json(path)?;
    let tag_size = number(&v, path, "tag_size")?;
    if !(tag_size > 0.0) {
        return Err(field_error(path, "tag_size", format!("{tag_size} is not positive")));
    }
    let grid = v
        .get("grid")
        .and_then(Value::as_array)
        .ok_or_else(|| field_error(path, "grid", "missing or not a list"))?
        .iter()
        .enumerate()
        .map(|(i, m)| pose_from_rows(m, path, &format!("grid[{i}]")))
        .collect::<Result<Vec<_>, _>>()?;
    let dets = v
        .get("detections")
        .and_then(Value::as_array)
        .ok_or_else(|| field_error(path, "detections", "missing or not a list"))?;
    if dets.len() != grid.len() {
        return Err(field_error(
            path,
            "detections",
            format!("{} frames, `grid` has {}", dets.len(), grid.len()),
        ));
    }
    let mut references = Vec::with_capacity(dets.len());
    for (i, frame) in dets.iter().enumerate() {
        let tags = frame
            .as_object()
            .ok_or_else(|| field_error(path, format!("detections[{i}]"), "not an object"))?;
        let mut out = Vec::with_capacity(tags.len());
        for (id, tag) in tags {
            let f = format!("detections[{i}].{id}");
            let id: u32 =
                id.parse().map_err(|_| field_error(path, &f, "the key is not a tag id"))?;
            let bad = || field_error(path, format!("{f}.tag_corners"), "expected 4 [row, col]");
            let c = tag.get("tag_corners").and_then(Value::as_array).ok_or_else(bad)?;
            if c.len() != 4 {
                return Err(bad());
            }
            let mut corners = [Point2::origin(); 4];
            for (k, rc) in c.iter().enumerate() {
                let rc = rc.as_array().filter(|a| a.len() == 2).ok_or_else(bad)?;
                let (row, col) = (rc[0].as_f64().ok_or_else(bad)?, rc[1].as_f64().ok_or_else(bad)?);
                // ViSP (and the AprilTag library) put pixel centres at +0.5.
                corners[k] = Point2::new(col - 0.5, row - 0.5);
            }
            let cmo =
                tag.get("cMo").ok_or_else(|| field_error(path, format!("{f}.cMo"), "missing"))?;
            let camera_from_tag = pose_from_rows(cmo, path, &format!("{f}.cMo"))?;
            let confidence = tag.get("confidence").and_then(Value::as_f64);
            out.push(ReferenceTag { id, corners, camera_from_tag, confidence });
        }
        out.sort_by_key(|t| t.id);
        references.push(out);
    }
    Ok((tag_size, grid, references))
}

impl VispRbtSequence {
    /// Reads the sequence in `dir`. Refuses it without `cam.json` (the camera); reads
    /// `apriltag_data.json` when present (then every frame present must have an entry in it).
    pub fn open(dir: impl AsRef<Path>) -> Result<Self, DatasetError> {
        let dir = dir.as_ref().to_path_buf();
        let cam_path = dir.join(CAMERA_JSON);
        if !cam_path.is_file() {
            return Err(DatasetError::MissingCamera {
                dir,
                expected: cam_path,
                what: "ViSP's camera parameters JSON with px, py, u0, v0, w, h and model",
            });
        }
        let camera = camera_from_json(&cam_path)?;
        let files = frame_files(&dir)?;
        if files.is_empty() {
            return Err(DatasetError::NotADataset {
                path: dir,
                reason: format!("no {FRAME_PREFIX}NNNN.png frames"),
            });
        }
        let data_path = dir.join(APRILTAG_JSON);
        let (tag_size, grid, references) = if data_path.is_file() {
            let (size, grid, refs) = read_apriltag_data(&data_path)?;
            (Some(size), grid, refs)
        } else {
            (None, Vec::new(), Vec::new())
        };
        let mut frames = Vec::with_capacity(files.len());
        for (index, name) in files {
            let camera_from_target = if grid.is_empty() {
                None
            } else {
                let pose = grid.get(index as usize).ok_or_else(|| {
                    field_error(
                        &data_path,
                        "grid",
                        format!("frame {name} has no entry (the file has {} frames)", grid.len()),
                    )
                })?;
                Some(kinesight_spatial::pose_to_vector(pose))
            };
            frames.push(FrameMeta {
                index,
                timestamp: None,
                file: PathBuf::from(name),
                camera_from_target,
                joints: None,
                command: None,
                line: 0,
            });
        }
        Ok(Self { dir, camera, frames, tag_size, references })
    }

    /// ViSP's detections in the frame of index `index` (empty when unknown).
    pub fn reference(&self, index: u64) -> &[ReferenceTag] {
        self.references.get(index as usize).map(Vec::as_slice).unwrap_or(&[])
    }
}

/// Converts the ViSP sequence in `src` to a kinesight dataset in `dst` (created; must not hold
/// a dataset already): `camera.yaml` from `cam.json`, the frames copied byte for byte, the grid
/// pose as each row's ground truth, no timestamps. Returns the new dataset, opened.
pub fn convert(src: impl AsRef<Path>, dst: impl AsRef<Path>) -> Result<Dataset, DatasetError> {
    let seq = VispRbtSequence::open(src)?;
    let mut writer = DatasetWriter::create(&dst, &seq.camera, WriterOptions::default())?;
    for frame in &seq.frames {
        let record = FrameRow {
            index: Some(frame.index),
            timestamp: None,
            camera_from_target: frame.camera_from_target,
            joints: None,
            command: None,
        };
        writer.copy_frame(seq.dir.join(&frame.file), &record)?;
    }
    writer.finish()?;
    Dataset::open_kinesight(dst)
}
