//! 8-bit gray images and their loading from PNG and JPEG files.
//!
//! Colour images become gray with OpenCV's `cvtColor(..., COLOR_RGB2GRAY)` integer formula
//! `Y = (4899 R + 9617 G + 1868 B + 8192) >> 14` (ITU-R BT.601 weights 0.299, 0.587, 0.114 in
//! 14-bit fixed point); an alpha channel is dropped, as `cv::imread` does. JPEG files are decoded
//! straight to their luma plane (what the AprilTag library's own JPEG reader and libjpeg's
//! grayscale output give), not through RGB.

use std::path::Path;

use crate::Error;

/// An 8-bit, single-channel image stored row by row without padding: pixel `(u, v)` (column `u`,
/// row `v`) is `data[v * width + u]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GrayImage {
    width: usize,
    height: usize,
    data: Vec<u8>,
}

impl GrayImage {
    /// An image from its pixels, row-major; errors if `data.len() != width * height`.
    pub fn new(width: usize, height: usize, data: Vec<u8>) -> Result<Self, Error> {
        let expected = width.saturating_mul(height);
        if data.len() != expected {
            return Err(Error::ImageSize { width, height, expected, actual: data.len() });
        }
        Ok(Self { width, height, data })
    }

    /// An image filled with `value`.
    pub fn filled(width: usize, height: usize, value: u8) -> Self {
        Self { width, height, data: vec![value; width * height] }
    }

    /// Width in pixels (number of columns).
    #[inline]
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels (number of rows).
    #[inline]
    pub fn height(&self) -> usize {
        self.height
    }

    /// The pixels, row-major.
    #[inline]
    pub fn as_slice(&self) -> &[u8] {
        &self.data
    }

    /// The pixels, row-major, mutable.
    #[inline]
    pub fn as_mut_slice(&mut self) -> &mut [u8] {
        &mut self.data
    }

    /// The pixel at column `u`, row `v`, or `None` outside the image.
    #[inline]
    pub fn get(&self, u: usize, v: usize) -> Option<u8> {
        (u < self.width && v < self.height).then(|| self.data[v * self.width + u])
    }

    /// Row `v` as a slice (panics if `v >= height`, like slice indexing).
    #[inline]
    pub fn row(&self, v: usize) -> &[u8] {
        &self.data[v * self.width..(v + 1) * self.width]
    }

    /// The image into its pixel buffer.
    pub fn into_vec(self) -> Vec<u8> {
        self.data
    }

    /// Gray image of interleaved 8-bit RGB pixels (`rgb.len() == 3 * width * height`), with
    /// OpenCV's fixed-point BT.601 formula (module docs).
    pub fn from_rgb8(width: usize, height: usize, rgb: &[u8]) -> Result<Self, Error> {
        Self::from_interleaved(width, height, rgb, 3)
    }

    /// Gray image of interleaved 8-bit RGBA pixels; alpha is ignored.
    pub fn from_rgba8(width: usize, height: usize, rgba: &[u8]) -> Result<Self, Error> {
        Self::from_interleaved(width, height, rgba, 4)
    }

    fn from_interleaved(
        width: usize,
        height: usize,
        px: &[u8],
        channels: usize,
    ) -> Result<Self, Error> {
        let n = width.saturating_mul(height);
        if px.len() != n.saturating_mul(channels) {
            return Err(Error::ImageSize {
                width,
                height,
                expected: n.saturating_mul(channels),
                actual: px.len(),
            });
        }
        let data = px.chunks_exact(channels).map(|p| rgb_to_gray(p[0], p[1], p[2])).collect();
        Ok(Self { width, height, data })
    }
}

/// OpenCV's `RGB2GRAY` for 8-bit pixels: `(4899 R + 9617 G + 1868 B + 2^13) >> 14`.
#[inline]
pub fn rgb_to_gray(r: u8, g: u8, b: u8) -> u8 {
    ((4899 * r as u32 + 9617 * g as u32 + 1868 * b as u32 + (1 << 13)) >> 14) as u8
}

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
