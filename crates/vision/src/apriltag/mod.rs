//! AprilTag detection: one interface ([`TagDetector`]), two backends.
//!
//! * [`CTagDetector`]: the AprilTag 3 C library (Olson 2011, Wang & Olson 2016, Krogius et al.
//!   2019), version 3.4.5 as bundled with `apriltag-sys` 0.4, built statically.
//! * [`KorniaTagDetector`] (feature `kornia`, on by default): kornia-apriltag, a pure-Rust port.
//!
//! Both return [`TagDetection`]s in the project's conventions, converted at the backend's
//! boundary:
//!
//! * **Pixels**: OpenCV's convention, pixel centres at integer coordinates (the convention of
//!   camera matrices; see `kinesight_camera`). The C library puts pixel centres at `+0.5`, so its
//!   corners are shifted by `-0.5` in u and v here; kornia-apriltag uses the same convention as
//!   the C library (its parity test compares the two raw) and is shifted likewise. Use
//!   [`TagDetection::corners_c_convention`] to compare with files written by the C library.
//! * **Corner order**: the C library's (and ViSP's): seen on the printed tag, corner 0 is the
//!   bottom-left of the black square, then bottom-right, top-right, top-left (counter-clockwise
//!   in the image, whose v axis points down). kornia's `[TR, BR, BL, TL]` is re-ordered to it.
//!   [`crate::pose::tag_object_points`] gives the matching 3-D points.

mod c_backend;
#[cfg(feature = "kornia")]
mod kornia_backend;
mod layout;

use std::fmt;
use std::str::FromStr;

use nalgebra::Point2;

pub use c_backend::CTagDetector;
pub(crate) use c_backend::decode_jpeg_pjpeg;
#[cfg(feature = "kornia")]
pub use kornia_backend::KorniaTagDetector;
pub use layout::family_layout;

pub use kinesight_stage::tag::{FamilyLayout, TagFamily, UnknownFamilyError};

use crate::{Error, GrayImage};

/// Which detector implementation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Backend {
    /// The AprilTag 3 C library.
    C,
    /// kornia-apriltag (pure Rust).
    Kornia,
}

impl Backend {
    /// `"c"` or `"kornia"`.
    pub fn name(self) -> &'static str {
        match self {
            Backend::C => "c",
            Backend::Kornia => "kornia",
        }
    }
}

impl fmt::Display for Backend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Backend {
    type Err = Error;

    /// `c` (also `apriltag`) or `kornia`, case-insensitive.
    fn from_str(s: &str) -> Result<Self, Error> {
        match s.trim().to_ascii_lowercase().as_str() {
            "c" | "apriltag" => Ok(Backend::C),
            "kornia" => Ok(Backend::Kornia),
            _ => Err(Error::UnknownBackend(s.to_string())),
        }
    }
}

/// Detector settings, common to both backends (each refuses, with
/// [`Error::InvalidSetting`], what it cannot do).
#[derive(Debug, Clone, PartialEq)]
pub struct DetectorConfig {
    /// Families to look for (at least one).
    pub families: Vec<TagFamily>,
    /// Quad detection runs on the image decimated by this factor (>= 1; decoding stays at full
    /// resolution). Default 2, both libraries' default. The kornia backend takes integers only.
    pub decimation: f32,
    /// Standard deviation (pixels) of the Gaussian blur applied before quad detection; 0 = none
    /// (default). A negative value sharpens (C library). kornia: 0 only.
    pub blur_sigma: f32,
    /// Worker threads (>= 1). Default 1.
    pub threads: usize,
    /// Snap the quad edges to the strongest nearby gradient (default true).
    pub refine_edges: bool,
    /// Sharpening of the sampled payload before decoding (default 0.25).
    pub decode_sharpening: f64,
    /// Keep detections whose code is at most this many bits from a valid one (default 2). The C
    /// backend also builds its decoding table for this many corrected bits, capped at 1 for the
    /// families of more than 40 bits, whose 2-bit tables the library would size in gigabytes.
    pub max_hamming: u8,
    /// Drop detections whose decision margin (mean difference between the sampled bits and the
    /// black/white threshold, in gray levels) is below this value (default 0: keep all).
    pub min_decision_margin: f32,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            families: vec![TagFamily::Tag36h11],
            decimation: 2.0,
            blur_sigma: 0.0,
            threads: 1,
            refine_edges: true,
            decode_sharpening: 0.25,
            max_hamming: 2,
            min_decision_margin: 0.0,
        }
    }
}

impl DetectorConfig {
    /// The default settings for one family.
    pub fn for_family(family: TagFamily) -> Self {
        Self { families: vec![family], ..Self::default() }
    }

    /// Checks the settings both backends share.
    pub(crate) fn validate_common(&self, backend: &'static str) -> Result<(), Error> {
        let bad = |name, reason: String| Err(Error::InvalidSetting { name, backend, reason });
        if self.families.is_empty() {
            return bad("families", "at least one family is needed".into());
        }
        if !(self.decimation.is_finite() && self.decimation >= 1.0) {
            return bad("decimation", format!("{} is not a number >= 1", self.decimation));
        }
        if !self.blur_sigma.is_finite() {
            return bad("blur_sigma", format!("{} is not finite", self.blur_sigma));
        }
        if self.threads == 0 || self.threads > 255 {
            return bad("threads", format!("{} is not in 1..=255", self.threads));
        }
        if !self.decode_sharpening.is_finite() || self.decode_sharpening < 0.0 {
            return bad("decode_sharpening", format!("{} is not >= 0", self.decode_sharpening));
        }
        if !self.min_decision_margin.is_finite() {
            return bad("min_decision_margin", "not finite".into());
        }
        Ok(())
    }

    /// Whether a detection passes the hamming and decision-margin filters.
    #[inline]
    pub(crate) fn keeps(&self, hamming: u8, decision_margin: f32) -> bool {
        hamming <= self.max_hamming && decision_margin >= self.min_decision_margin
    }
}

/// One detected tag, in the project's conventions (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct TagDetection {
    /// The family.
    pub family: TagFamily,
    /// The tag id within its family.
    pub id: u32,
    /// Number of bits corrected to decode the id.
    pub hamming: u8,
    /// Decision margin (higher is more confident; typically 30-200 for good detections).
    pub decision_margin: f32,
    /// Corners of the outer black square, in pixels (OpenCV convention), in the C library's
    /// order (bottom-left, bottom-right, top-right, top-left of the printed tag).
    pub corners: [Point2<f64>; 4],
    /// The image of the tag centre (the intersection of the diagonals), pixels.
    pub center: Point2<f64>,
}

impl TagDetection {
    /// The corners in the C library's pixel convention (`+0.5`), as the AprilTag library and
    /// ViSP write them to files.
    pub fn corners_c_convention(&self) -> [Point2<f64>; 4] {
        self.corners.map(|p| Point2::new(p.x + 0.5, p.y + 0.5))
    }
}

/// An AprilTag detector.
pub trait TagDetector: fmt::Debug {
    /// Detects the tags of the configured families in `image`, sorted by (family, id, then
    /// corner 0's v and u).
    fn detect(&mut self, image: &GrayImage) -> Result<Vec<TagDetection>, Error>;

    /// Which backend this is.
    fn backend(&self) -> Backend;

    /// The settings in force.
    fn config(&self) -> &DetectorConfig;
}

/// A detector of the given backend with the given settings.
pub fn new_detector(
    backend: Backend,
    config: DetectorConfig,
) -> Result<Box<dyn TagDetector + Send>, Error> {
    match backend {
        Backend::C => Ok(Box::new(CTagDetector::new(config)?)),
        #[cfg(feature = "kornia")]
        Backend::Kornia => Ok(Box::new(KorniaTagDetector::new(config)?)),
        #[cfg(not(feature = "kornia"))]
        Backend::Kornia => Err(Error::Backend {
            backend: "kornia",
            reason: "kinesight-vision was built without its `kornia` feature".into(),
        }),
    }
}

/// Whether the image is too small for any tag once decimated (fewer than 8 pixels across): the
/// backends return no detection for it (the C library reads out of bounds on images of 2
/// decimated rows, kornia refuses images smaller than its 4 px tiles).
pub(crate) fn too_small(image: &GrayImage, decimation: f32) -> bool {
    (image.width() as f32) < 8.0 * decimation || (image.height() as f32) < 8.0 * decimation
}

/// Sorts detections by (family, id, corner 0's v, corner 0's u), the order [`TagDetector::detect`]
/// promises.
pub(crate) fn sort_detections(dets: &mut [TagDetection]) {
    dets.sort_by(|a, b| {
        (a.family, a.id)
            .cmp(&(b.family, b.id))
            .then(a.corners[0].y.total_cmp(&b.corners[0].y))
            .then(a.corners[0].x.total_cmp(&b.corners[0].x))
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backend_names_parse() {
        assert_eq!("C".parse::<Backend>().unwrap(), Backend::C);
        assert_eq!("kornia".parse::<Backend>().unwrap(), Backend::Kornia);
        assert!("opencv".parse::<Backend>().is_err());
    }
}
