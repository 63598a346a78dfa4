//! 8-bit gray images: the pixels a frame carries between the stages.
//!
//! Colour images become gray with OpenCV's `cvtColor(..., COLOR_RGB2GRAY)` integer formula
//! `Y = (4899 R + 9617 G + 1868 B + 8192) >> 14` (ITU-R BT.601 weights 0.299, 0.587, 0.114 in
//! 14-bit fixed point); an alpha channel is dropped, as `cv::imread` does.

/// A pixel buffer that does not match the image size it is given with.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("a {width}x{height} gray image needs {expected} bytes, the buffer has {actual}")]
pub struct ImageSizeError {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// The bytes needed.
    pub expected: usize,
    /// The bytes given.
    pub actual: usize,
}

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
    pub fn new(width: usize, height: usize, data: Vec<u8>) -> Result<Self, ImageSizeError> {
        let expected = width.saturating_mul(height);
        if data.len() != expected {
            return Err(ImageSizeError { width, height, expected, actual: data.len() });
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
    pub fn from_rgb8(width: usize, height: usize, rgb: &[u8]) -> Result<Self, ImageSizeError> {
        Self::from_interleaved(width, height, rgb, 3)
    }

    /// Gray image of interleaved 8-bit RGBA pixels; alpha is ignored.
    pub fn from_rgba8(width: usize, height: usize, rgba: &[u8]) -> Result<Self, ImageSizeError> {
        Self::from_interleaved(width, height, rgba, 4)
    }

    fn from_interleaved(
        width: usize,
        height: usize,
        px: &[u8],
        channels: usize,
    ) -> Result<Self, ImageSizeError> {
        let n = width.saturating_mul(height);
        if px.len() != n.saturating_mul(channels) {
            return Err(ImageSizeError {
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
