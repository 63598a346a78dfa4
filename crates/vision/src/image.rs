//! 8-bit gray images and their loading from PNG and JPEG files.
//!
//! Colour images become gray with OpenCV's `cvtColor(..., COLOR_RGB2GRAY)` integer formula
//! `Y = (4899 R + 9617 G + 1868 B + 8192) >> 14` (ITU-R BT.601 weights 0.299, 0.587, 0.114 in
//! 14-bit fixed point); an alpha channel is dropped, as `cv::imread` does. JPEG files are decoded
//! straight to their luma plane (what the AprilTag library's own JPEG reader and libjpeg's
//! grayscale output give), not through RGB.

use std::path::Path;

use crate::Error;
pub use kinesight_stage::image::{GrayImage, ImageSizeError, rgb_to_gray};

/// Which JPEG decoder [`load_gray_with`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum JpegDecoder {
    /// zune-jpeg (pure Rust; baseline and progressive). The default.
    #[default]
    Zune,
    /// The AprilTag C library's own baseline decoder (pjpeg), which its tests use; for
    /// bit-identical comparisons with the library's reference detections. Trusted files only
    /// (the C decoder asserts on some corrupt streams).
    AprilTag,
}

/// Loads a PNG or JPEG file (recognised by its first bytes, not its name) as a gray image.
pub fn load_gray(path: impl AsRef<Path>) -> Result<GrayImage, Error> {
    load_gray_with(path, JpegDecoder::Zune)
}

/// [`load_gray`] with a choice of JPEG decoder.
pub fn load_gray_with(path: impl AsRef<Path>, jpeg: JpegDecoder) -> Result<GrayImage, Error> {
    let path = path.as_ref();
    let bytes = std::fs::read(path)
        .map_err(|source| Error::ImageRead { path: path.to_path_buf(), source })?;
    decode_gray_named(&bytes, path, jpeg)
}

/// Decodes an in-memory PNG or JPEG file as a gray image.
pub fn decode_gray(bytes: &[u8]) -> Result<GrayImage, Error> {
    decode_gray_named(bytes, Path::new("<memory>"), JpegDecoder::Zune)
}

fn decode_gray_named(bytes: &[u8], path: &Path, jpeg: JpegDecoder) -> Result<GrayImage, Error> {
    let err = |reason: String| Error::ImageDecode { path: path.to_path_buf(), reason };
    if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        match jpeg {
            JpegDecoder::Zune => decode_jpeg_luma(bytes).map_err(err),
            JpegDecoder::AprilTag => crate::apriltag::decode_jpeg_pjpeg(bytes).map_err(err),
        }
    } else if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        decode_png_gray(bytes).map_err(err)
    } else {
        Err(err("not a PNG or JPEG file (unrecognised signature)".into()))
    }
}

fn decode_jpeg_luma(bytes: &[u8]) -> Result<GrayImage, String> {
    use zune_core::{bytestream::ZCursor, colorspace::ColorSpace, options::DecoderOptions};
    let options = DecoderOptions::default().jpeg_set_out_colorspace(ColorSpace::Luma);
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), options);
    let data = decoder.decode().map_err(|e| format!("JPEG: {e:?}"))?;
    let (width, height) = decoder.dimensions().ok_or("JPEG: no image dimensions")?;
    GrayImage::new(width, height, data).map_err(|e| format!("JPEG: {e}"))
}

fn decode_png_gray(bytes: &[u8]) -> Result<GrayImage, String> {
    use image::{DynamicImage, ImageFormat};
    let img = image::load_from_memory_with_format(bytes, ImageFormat::Png)
        .map_err(|e| format!("PNG: {e}"))?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    let gray = match img {
        DynamicImage::ImageLuma8(g) => GrayImage::new(w, h, g.into_raw()),
        DynamicImage::ImageLumaA8(g) => {
            GrayImage::new(w, h, g.into_raw().chunks_exact(2).map(|p| p[0]).collect())
        }
        DynamicImage::ImageRgb8(c) => GrayImage::from_rgb8(w, h, c.as_raw()),
        DynamicImage::ImageRgba8(c) => GrayImage::from_rgba8(w, h, c.as_raw()),
        // 16-bit and other layouts: through 8-bit RGB (keeps the same gray formula).
        other => GrayImage::from_rgb8(w, h, other.to_rgb8().as_raw()),
    };
    gray.map_err(|e| format!("PNG: {e}"))
}
