//! The AprilTag 3 C library's detector on rendered tags of every family, pinhole and distorted:
//! the corners it finds against the true projected corners.

use std::f64::consts::PI;

use kinesight_camera::Camera;
use kinesight_sim::render::{RenderSettings, Renderer, Scene, Target, facing_pose};
use kinesight_spatial::Pose;
use kinesight_vision::apriltag::family_layout;
use kinesight_vision::{CTagDetector, DetectorConfig, TagDetector, TagFamily};
use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::render_moments::{distorted, pinhole};

/// The corners of a tag target's painted area (its bounds) in the image, or None.
fn bounds_in_image(camera: &Camera, target: &Target, pose: &Pose, margin: f64) -> bool {
    let b = target.bounds();
    [[b[0], b[2]], [b[1], b[2]], [b[1], b[3]], [b[0], b[3]]].iter().all(|c| {
        camera.project(&(pose * Point3::new(c[0], c[1], 0.0))).is_ok_and(|(u, v)| {
            u > margin
                && v > margin
                && u < camera.width as f64 - 1.0 - margin
                && v < camera.height as f64 - 1.0 - margin
        })
    })
}

/// A random pose keeping the whole tag (with its quiet zone) in view, its side between
/// `min_px` and `max_px` pixels.
fn random_tag_pose(
    rng: &mut ChaCha8Rng,
    camera: &Camera,
    target: &Target,
    size: f64,
    min_px: f64,
    max_px: f64,
    max_tilt: f64,
) -> Pose {
    let f = camera.intrinsics.fx;
    loop {
        let side = rng.random_range(min_px..max_px);
        let z = f * size / side;
        let x = rng.random_range(-0.45..0.45) * z;
        let y = rng.random_range(-0.35..0.35) * z;
        let pose = facing_pose(
            Vector3::new(x, y, z),
            rng.random_range(-PI..PI),
            rng.random_range(0.0..max_tilt),
            rng.random_range(-PI..PI),
        );
        if bounds_in_image(camera, target, &pose, 2.0) {
            return pose;
        }
    }
}

struct CornerStats {
    errors: Vec<f64>,
    missed: usize,
}

impl CornerStats {
    fn median(&mut self) -> f64 {
        self.errors.sort_by(f64::total_cmp);
        self.errors[self.errors.len() / 2]
    }
    fn worst(&self) -> f64 {
        self.errors.iter().cloned().fold(0.0, f64::max)
    }
}

/// Renders `n` random poses of random tags of `family`, detects them with the C library, and
/// collects the corner errors against the ground truth.
fn tag_corner_errors(camera: Camera, family: TagFamily, n: usize, seed: u64) -> CornerStats {
    tag_corner_errors_sized(camera, family, n, seed, 70.0, 260.0)
}

fn tag_corner_errors_sized(
    camera: Camera,
    family: TagFamily,
    n: usize,
    seed: u64,
    min_px: f64,
    max_px: f64,
) -> CornerStats {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut renderer = Renderer::new(camera, RenderSettings::default()).unwrap();
    let mut frame = renderer.new_frame();
    let mut detector = CTagDetector::new(DetectorConfig::for_family(family)).unwrap();
    let layout = family_layout(family).unwrap();
    let codes = layout.ncodes() as u32;
    let size = 0.08;
    let mut stats = CornerStats { errors: Vec::new(), missed: 0 };
    for _ in 0..n {
        let id = rng.random_range(0..codes);
        let target = Target::tag(layout, id, size).unwrap();
        let pose =
            random_tag_pose(&mut rng, &camera, &target, size, min_px, max_px, 50f64.to_radians());
        let mut scene = Scene::new(128);
        scene.add(target, pose);
        renderer.render_frame(&scene, &mut frame).unwrap();
        let truth = &frame.truth.targets[0];
        assert!(truth.points_in_image && truth.facing);
        let dets = detector.detect(&frame.image).unwrap();
        let Some(d) = dets.iter().find(|d| d.id == id && d.hamming == 0) else {
            stats.missed += 1;
            continue;
        };
        assert_eq!(dets.len(), 1, "one tag, {} detections", dets.len());
        for (c, t) in d.corners.iter().zip(&truth.points) {
            stats.errors.push((c - t).norm());
        }
    }
    stats
}

#[test]
fn detector_finds_rendered_36h11_tags_at_true_corners_pinhole() {
    let mut s = tag_corner_errors(pinhole(), TagFamily::Tag36h11, 200, 1);
    let (median, worst) = (s.median(), s.worst());
    eprintln!(
        "36h11 pinhole: 200 poses, missed {}, median {median:.3} px, worst {worst:.3} px",
        s.missed
    );
    assert_eq!(s.missed, 0);
    assert!(median <= 0.15, "median corner error {median}");
    assert!(worst <= 0.4, "worst corner error {worst}");
}

#[test]
fn detector_finds_rendered_36h11_tags_at_true_corners_distorted() {
    // The strong barrel distortion of a real 640x480 camera (k1 = -0.27, k3 = 0.24): the
    // detector fits straight lines to edges that are curved in the image, so its corner error
    // grows with the tag's image size and linearly with the distortion; tags of 60-160 px here
    // (the renderer itself is exact under distortion: see the dot tests).
    let mut s = tag_corner_errors_sized(distorted(), TagFamily::Tag36h11, 200, 2, 60.0, 160.0);
    let (median, worst) = (s.median(), s.worst());
    eprintln!(
        "36h11 distorted: 200 poses, missed {}, median {median:.3} px, worst {worst:.3} px",
        s.missed
    );
    assert_eq!(s.missed, 0);
    assert!(median <= 0.25, "median corner error {median}");
}

#[test]
fn detector_finds_every_other_family() {
    for family in [
        TagFamily::Tag16h5,
        TagFamily::Tag25h9,
        TagFamily::TagCircle21h7,
        TagFamily::TagStandard41h12,
        TagFamily::TagCustom48h12,
        TagFamily::TagCircle49h12,
        TagFamily::TagStandard52h13,
    ] {
        let mut s = tag_corner_errors(pinhole(), family, 12, 3 + family.bits() as u64);
        let (median, worst) = (s.median(), s.worst());
        eprintln!(
            "{family}: 12 poses, missed {}, median {median:.3} px, worst {worst:.3} px",
            s.missed
        );
        assert_eq!(s.missed, 0, "{family}");
        assert!(median <= 0.15 && worst <= 0.4, "{family}: median {median}, worst {worst}");
    }
}
