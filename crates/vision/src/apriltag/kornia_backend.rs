//! The kornia-apriltag backend (pure Rust).

use kornia_apriltag::{AprilTagDecoder, DecodeTagsConfig, family::TagFamilyKind};
use kornia_image::{Image, ImageSize};
use nalgebra::Point2;

use super::{DetectorConfig, TagDetection, TagDetector, TagFamily, sort_detections, too_small};
use crate::{Backend, Error, GrayImage};

const BACKEND: &str = "kornia";

/// kornia-apriltag's detector.
///
/// kornia reports the quad's corners in the C library's pixel convention (pixel centres at
/// `+0.5`) in the order of its quad fit (`[top-right, bottom-right, bottom-left, top-left]` of the
/// quad in the image, whatever the tag's orientation); they are put in the C library's order
/// (fixed on the tag, from the decoded orientation) and shifted by `-0.5` here. Quad search runs on a private rayon pool of `config.threads` threads.
/// Not supported: non-integer decimation, blur (`blur_sigma != 0`).
pub struct KorniaTagDetector {
    config: DetectorConfig,
    decode_config: DecodeTagsConfig,
    /// The decoder for the last image size (kornia preallocates per size).
    decoder: Option<(ImageSize, AprilTagDecoder)>,
    pool: rayon::ThreadPool,
}

impl std::fmt::Debug for KorniaTagDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("KorniaTagDetector").field("config", &self.config).finish_non_exhaustive()
    }
}

fn kornia_family(family: TagFamily) -> TagFamilyKind {
    match family {
        TagFamily::Tag16h5 => TagFamilyKind::Tag16H5,
        TagFamily::Tag25h9 => TagFamilyKind::Tag25H9,
        TagFamily::Tag36h10 => TagFamilyKind::Tag36H10,
        TagFamily::Tag36h11 => TagFamilyKind::Tag36H11,
        TagFamily::TagCircle21h7 => TagFamilyKind::TagCircle21H7,
        TagFamily::TagCircle49h12 => TagFamilyKind::TagCircle49H12,
        TagFamily::TagCustom48h12 => TagFamilyKind::TagCustom48H12,
        TagFamily::TagStandard41h12 => TagFamilyKind::TagStandard41H12,
        TagFamily::TagStandard52h13 => TagFamilyKind::TagStandard52H13,
    }
}

fn our_family(kind: &TagFamilyKind) -> Option<TagFamily> {
    Some(match kind {
        TagFamilyKind::Tag16H5 => TagFamily::Tag16h5,
        TagFamilyKind::Tag25H9 => TagFamily::Tag25h9,
        TagFamilyKind::Tag36H10 => TagFamily::Tag36h10,
        TagFamilyKind::Tag36H11 => TagFamily::Tag36h11,
        TagFamilyKind::TagCircle21H7 => TagFamily::TagCircle21h7,
        TagFamilyKind::TagCircle49H12 => TagFamily::TagCircle49h12,
        TagFamilyKind::TagCustom48H12 => TagFamily::TagCustom48h12,
        TagFamilyKind::TagStandard41H12 => TagFamily::TagStandard41h12,
        TagFamilyKind::TagStandard52H13 => TagFamily::TagStandard52h13,
        TagFamilyKind::Custom(_) => return None,
    })
}

fn backend_err(e: impl std::fmt::Display) -> Error {
    Error::Backend { backend: BACKEND, reason: e.to_string() }
}

impl KorniaTagDetector {
    /// A detector with these settings. Errors on an empty family list, a non-integer
    /// decimation, a blur, or another setting out of range.
    pub fn new(config: DetectorConfig) -> Result<Self, Error> {
        config.validate_common(BACKEND)?;
        let bad = |name, reason: String| Error::InvalidSetting { name, backend: BACKEND, reason };
        if config.decimation.fract() != 0.0 {
            return Err(bad("decimation", format!("{} is not an integer", config.decimation)));
        }
        if config.blur_sigma != 0.0 {
            return Err(bad("blur_sigma", "kornia-apriltag has no quad blur; use 0".into()));
        }
        let mut families = config.families.clone();
        families.sort();
        families.dedup();
        let kinds = families.iter().map(|&f| kornia_family(f)).collect();
        let mut decode_config = DecodeTagsConfig::new(kinds).map_err(backend_err)?;
        let factor = config.decimation as usize;
        // DecodeTagsConfig::new derives the minimum quad width from its default factor (2).
        decode_config.min_tag_width =
            (decode_config.min_tag_width * decode_config.downscale_factor / factor).max(3);
        decode_config.downscale_factor = factor;
        decode_config.refine_edges_enabled = config.refine_edges;
        decode_config.decode_sharpening = config.decode_sharpening as f32;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(config.threads)
            .thread_name(|i| format!("kornia-apriltag-{i}"))
            .build()
            .map_err(backend_err)?;
        Ok(Self {
            config: DetectorConfig { families, ..config },
            decode_config,
            decoder: None,
            pool,
        })
    }

    /// kornia-apriltag's own settings, for tuning what [`DetectorConfig`] does not cover (for
    /// example `threshold_split`, kornia's 0.33 against the classic 0.5). Takes effect at the
    /// next image.
    pub fn decode_config_mut(&mut self) -> &mut DecodeTagsConfig {
        self.decoder = None;
        &mut self.decode_config
    }
}

impl TagDetector for KorniaTagDetector {
    fn detect(&mut self, image: &GrayImage) -> Result<Vec<TagDetection>, Error> {
        let size = ImageSize { width: image.width(), height: image.height() };
        if too_small(image, self.config.decimation) {
            return Ok(Vec::new());
        }
        if !matches!(&self.decoder, Some((s, _)) if *s == size) {
            let decoder =
                AprilTagDecoder::new(self.decode_config.clone(), size).map_err(backend_err)?;
            self.decoder = Some((size, decoder));
        }
        let Some((_, decoder)) = self.decoder.as_mut() else { unreachable!("set above") };
        let img = Image::<u8, 1>::from_size_slice(size, image.as_slice()).map_err(backend_err)?;
        decoder.clear();
        let raw = self.pool.install(|| decoder.decode(&img)).map_err(backend_err)?;
        let mut out = Vec::with_capacity(raw.len());
        for d in raw {
            if !self.config.keeps(d.hamming, d.decision_margin) {
                continue;
            }
            let Some(family) = our_family(&d.tag_family_kind) else { continue };
            // kornia keeps the quad's corners in the order of the quad fit and rotates only the
            // homography (tag square [-1, 1]^2 -> image) by the decoded orientation. The C
            // library's corner i is the image of the tag point ((-1, 1), (1, 1), (1, -1),
            // (-1, -1))[i] under that homography: take the quad corner nearest to it.
            let corner = |tx: f32, ty: f32| {
                let p = d.quad.homography_project(tx, ty);
                let nearest = d
                    .quad
                    .corners
                    .iter()
                    .min_by(|a, b| {
                        let da = (a.x - p.x).powi(2) + (a.y - p.y).powi(2);
                        let db = (b.x - p.x).powi(2) + (b.y - p.y).powi(2);
                        da.total_cmp(&db)
                    })
                    .copied()
                    .unwrap_or(p);
                // C convention -> OpenCV's
                Point2::new(nearest.x as f64 - 0.5, nearest.y as f64 - 0.5)
            };
            let corners =
                [corner(-1.0, 1.0), corner(1.0, 1.0), corner(1.0, -1.0), corner(-1.0, -1.0)];
            out.push(TagDetection {
                family,
                id: d.id as u32,
                hamming: d.hamming,
                decision_margin: d.decision_margin,
                corners,
                center: Point2::new(d.center.x as f64 - 0.5, d.center.y as f64 - 0.5),
            });
        }
        sort_detections(&mut out);
        Ok(out)
    }

    fn backend(&self) -> Backend {
        Backend::Kornia
    }

    fn config(&self) -> &DetectorConfig {
        &self.config
    }
}
