//! `kinesight detect`: AprilTag detection on image files, with both tag poses when a camera is
//! given.

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use kinesight_camera::{Camera, Intrinsics};
use kinesight_spatial::pose_to_vector;
use kinesight_vision::pose::{PoseSolution, VvsSettings, tag_pose};
use kinesight_vision::{Backend, DetectorConfig, TagDetection, TagFamily, load_gray, new_detector};
use nalgebra::Point2;
use serde_json::{Value, json};

/// Detect AprilTags in images; print ids, corners and (with a camera and a tag size) both
/// solutions of each tag's pose.
///
/// Corners are pixels in OpenCV's convention (pixel centres at integer coordinates), in the
/// AprilTag library's order (bottom-left, bottom-right, top-right, top-left of the printed tag);
/// poses are camera_from_tag (ViSP's cMo) as translation [m] and theta-u [rad], the tag frame
/// being ViSP's (corners at (-s/2, -s/2), (s/2, -s/2), (s/2, s/2), (-s/2, s/2)).
#[derive(Debug, clap::Args)]
pub struct DetectArgs {
    /// PNG or JPEG images.
    #[arg(required = true)]
    images: Vec<PathBuf>,
    /// Tag families, comma-separated (36h11, 25h9, 16h5, circle21h7, circle49h12,
    /// custom48h12, standard41h12, standard52h13; 36h10 with the kornia backend).
    #[arg(long, default_value = "36h11", value_delimiter = ',')]
    family: Vec<String>,
    /// Detector: `c` (the AprilTag 3 C library) or `kornia` (kornia-apriltag, pure Rust).
    #[arg(long, default_value = "c")]
    backend: String,
    /// Decimation of the quad search (1 = full resolution; the C backend accepts fractions).
    #[arg(long, default_value_t = 2.0)]
    decimation: f32,
    /// Camera file (OpenCV FileStorage or ROS camera_info YAML) or the name of a shipped
    /// camera; corners are undistorted with it before the pose.
    #[arg(long, conflicts_with = "intrinsics")]
    camera: Option<String>,
    /// Pinhole intrinsics without distortion, `fx,fy,cx,cy` (pixels), instead of --camera.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    intrinsics: Option<Vec<f64>>,
    /// Side of the tags' outer black square, metres (needed for poses).
    #[arg(long)]
    tag_size: Option<f64>,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

/// How corners become normalized-free pixels for the pose: the distortion-free intrinsics, and
/// the camera to undistort with when it has distortion.
struct PoseCamera {
    intrinsics: Intrinsics,
    camera: Option<Camera>,
    tag_size: f64,
}

impl PoseCamera {
    fn poses(&self, det: &TagDetection) -> Result<[PoseSolution; 2]> {
        let corners = match &self.camera {
            None => det.corners,
            Some(cam) => {
                let mut out = [Point2::origin(); 4];
                for (o, c) in out.iter_mut().zip(&det.corners) {
                    let (u, v) = cam.undistort_pixel(c.x, c.y).map_err(|e| {
                        anyhow::anyhow!("cannot undistort corner ({}, {}): {e}", c.x, c.y)
                    })?;
                    *o = Point2::new(u, v);
                }
                out
            }
        };
        let p = tag_pose(&corners, &self.intrinsics, self.tag_size, &VvsSettings::default())
            .with_context(|| format!("pose of tag {} {}", det.family.short_name(), det.id))?;
        Ok([p.best, p.second])
    }
}

fn pose_camera(args: &DetectArgs) -> Result<Option<PoseCamera>> {
    let (intrinsics, camera) = match (&args.camera, &args.intrinsics) {
        (Some(name), _) => {
            let cam = Camera::load(name).with_context(|| format!("camera {name}"))?;
            let undistort = (!cam.distortion.is_none()).then_some(cam);
            (Some(cam.intrinsics), undistort)
        }
        (None, Some(v)) => {
            let &[fx, fy, cx, cy] = v.as_slice() else {
                bail!("--intrinsics takes 4 numbers fx,fy,cx,cy, got {}", v.len());
            };
            let k = Intrinsics::new(fx, fy, cx, cy);
            k.validate().context("--intrinsics")?;
            (Some(k), None)
        }
        (None, None) => (None, None),
    };
    match (intrinsics, args.tag_size) {
        (Some(intrinsics), Some(tag_size)) => {
            if !(tag_size.is_finite() && tag_size > 0.0) {
                bail!("--tag-size must be a positive length in metres, got {tag_size}");
            }
            Ok(Some(PoseCamera { intrinsics, camera, tag_size }))
        }
        (Some(_), None) => bail!("--tag-size is needed to compute poses with a camera"),
        (None, Some(_)) => bail!("--tag-size needs --camera or --intrinsics"),
        (None, None) => Ok(None),
    }
}

fn pose_json(p: &PoseSolution) -> Value {
    let v = pose_to_vector(&p.camera_from_object);
    json!({
        "translation": [v[0], v[1], v[2]],
        "theta_u": [v[3], v[4], v[5]],
        "reprojection_error_px": p.reprojection_error,
    })
}

fn pose_text(p: &PoseSolution) -> String {
    let v = pose_to_vector(&p.camera_from_object);
    format!(
        "t = ({:.5}, {:.5}, {:.5}) m, theta-u = ({:.5}, {:.5}, {:.5}) rad, error {:.3} px",
        v[0], v[1], v[2], v[3], v[4], v[5], p.reprojection_error
    )
}

/// Runs `kinesight detect`.
pub fn run(args: DetectArgs) -> Result<()> {
    let families = args
        .family
        .iter()
        .map(|f| f.parse::<TagFamily>())
        .collect::<Result<Vec<_>, _>>()
        .context("--family")?;
    let backend: Backend = args.backend.parse().context("--backend")?;
    let config =
        DetectorConfig { families, decimation: args.decimation, ..DetectorConfig::default() };
    let mut detector = new_detector(backend, config).context("creating the detector")?;
    let cam = pose_camera(&args)?;
    let mut report = Vec::new();
    // Written with `writeln!` so that a closed pipe (`| head`) is an error, not a panic.
    let mut out = std::io::stdout().lock();
    for path in &args.images {
        let image = load_gray(path)?;
        let t0 = std::time::Instant::now();
        let dets =
            detector.detect(&image).with_context(|| format!("detecting in {}", path.display()))?;
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        let mut tags = Vec::new();
        if !args.json {
            writeln!(
                out,
                "{}: {}x{}, {} tag(s) ({backend} backend, {ms:.1} ms)",
                path.display(),
                image.width(),
                image.height(),
                dets.len()
            )?;
        }
        for d in &dets {
            let poses = cam.as_ref().map(|c| c.poses(d)).transpose()?;
            if args.json {
                let mut tag = json!({
                    "family": d.family.short_name(),
                    "id": d.id,
                    "hamming": d.hamming,
                    "decision_margin": d.decision_margin,
                    "corners": d.corners.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>(),
                    "center": [d.center.x, d.center.y],
                });
                if let Some([best, second]) = &poses {
                    tag["poses"] = json!([pose_json(best), pose_json(second)]);
                }
                tags.push(tag);
            } else {
                let corners: Vec<String> =
                    d.corners.iter().map(|p| format!("({:.2}, {:.2})", p.x, p.y)).collect();
                writeln!(
                    out,
                    "  {} id {:>3}  hamming {}  margin {:6.1}  corners {}",
                    d.family.short_name(),
                    d.id,
                    d.hamming,
                    d.decision_margin,
                    corners.join(" ")
                )?;
                if let Some([best, second]) = &poses {
                    writeln!(out, "    pose 1: {}", pose_text(best))?;
                    writeln!(out, "    pose 2: {}", pose_text(second))?;
                }
            }
        }
        if args.json {
            report.push(json!({
                "image": path.display().to_string(),
                "width": image.width(),
                "height": image.height(),
                "backend": backend.name(),
                "detection_ms": ms,
                "tags": tags,
            }));
        }
    }
    if args.json {
        let doc = json!({
            "pixel_convention": "opencv: pixel centres at integer coordinates",
            "corner_order": "bottom-left, bottom-right, top-right, top-left of the printed tag",
            "pose": "camera_from_tag (cMo): translation [m], theta-u [rad]",
            "images": report,
        });
        writeln!(out, "{}", serde_json::to_string_pretty(&doc)?)?;
    }
    Ok(())
}
