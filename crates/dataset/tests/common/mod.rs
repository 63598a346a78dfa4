//! Shared helpers of the integration tests: where the test data is, scratch folders, synthetic
//! frames.

#![allow(dead_code)]

use std::path::PathBuf;

use kinesight_camera::{Camera, Distortion, Intrinsics, RadialTangential};
use kinesight_vision::GrayImage;

pub use kinesight_testkit::testdata;

/// Returns from the test when the test data is absent.
#[macro_export]
macro_rules! require_testdata {
    ($sub:expr) => {
        match common::testdata($sub) {
            Some(d) => d,
            None => return,
        }
    };
}

/// ViSP's AprilTag-grid sequence folder, if the test data is there.
pub fn visp_sequence() -> Option<PathBuf> {
    testdata("visp-images-rbt-apriltag-seq").map(|d| d.join("rbt/sequence"))
}

/// A fresh scratch folder (removed when dropped).
pub fn scratch() -> tempfile::TempDir {
    tempfile::Builder::new().prefix("kinesight-dataset-").tempdir().unwrap()
}

/// A small camera with distortion, so its file round trip exercises every field.
pub fn small_camera(width: u32, height: u32) -> Camera {
    Camera::new(
        Intrinsics::new(300.5, 301.25, 0.5 * width as f64 - 0.3, 0.5 * height as f64 + 0.7),
        Distortion::RadialTangential(RadialTangential::new(-0.12, 0.03, 1e-4, -2e-4, 0.0)),
        width,
        height,
    )
    .unwrap()
}

/// A deterministic pseudo-random image (xorshift), every byte value likely to appear.
pub fn noise_image(width: usize, height: usize, seed: u64) -> GrayImage {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let data = (0..width * height)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 24) as u8
        })
        .collect();
    GrayImage::new(width, height, data).unwrap()
}
