//! Image degradations after rendering: Gaussian blur (defocus) and additive Gaussian noise.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::raster::quantize;

/// The blur kernel and its buffers, sized once for the camera.
#[derive(Debug, Clone)]
pub(crate) struct PostProcess {
    width: usize,
    height: usize,
    /// Normalised weights `w_k ∝ exp(-k^2 / (2 sigma^2))`, `k = -r..=r`, `r = ceil(3 sigma)`.
    kernel: Vec<f32>,
    tmp: Vec<f32>,
    /// One row of the vertical pass's sums.
    column: Vec<f32>,
}

impl PostProcess {
    pub(crate) fn new(width: usize, height: usize, blur_sigma: f64) -> Self {
        let mut kernel = Vec::new();
        let mut tmp = Vec::new();
        let mut column = Vec::new();
        if blur_sigma > 0.0 {
            let r = (3.0 * blur_sigma).ceil().max(1.0) as i64;
            kernel = (-r..=r)
                .map(|k| (-(k * k) as f64 / (2.0 * blur_sigma * blur_sigma)).exp() as f32)
                .collect();
            let s: f32 = kernel.iter().sum();
            kernel.iter_mut().for_each(|w| *w /= s);
            tmp = vec![0.0; width * height];
            column = vec![0.0; width];
        }
        Self { width, height, kernel, tmp, column }
    }

    /// Blurs (separable Gaussian, borders replicated) when `blur`, adds noise of standard
    /// deviation `noise_sigma` (Box-Muller on the seeded generator), quantises.
    pub(crate) fn apply(
        &mut self,
        pixels: &mut [u8],
        blur: bool,
        noise_sigma: f64,
        rng: &mut ChaCha8Rng,
    ) {
        let (w, h) = (self.width, self.height);
        let mut noise = Gaussian::default();
        if !blur || self.kernel.is_empty() {
            for p in pixels.iter_mut() {
                *p = quantize(*p as f64 + noise_sigma * noise.sample(rng));
            }
            return;
        }
        let r = (self.kernel.len() / 2) as isize;
        // Horizontal pass into tmp.
        for v in 0..h {
            let row = &pixels[v * w..(v + 1) * w];
            let out = &mut self.tmp[v * w..(v + 1) * w];
            for (u, o) in out.iter_mut().enumerate() {
                let mut s = 0.0f32;
                for (k, &wk) in self.kernel.iter().enumerate() {
                    let x = (u as isize + k as isize - r).clamp(0, w as isize - 1) as usize;
                    s += wk * row[x] as f32;
                }
                *o = s;
            }
        }
        // Vertical pass row by row (contiguous rows of tmp, vectorisable), plus noise.
        for v in 0..h {
            let acc = &mut self.column[..w];
            acc.fill(0.0);
            for (k, &wk) in self.kernel.iter().enumerate() {
                let y = (v as isize + k as isize - r).clamp(0, h as isize - 1) as usize;
                for (a, &t) in acc.iter_mut().zip(&self.tmp[y * w..(y + 1) * w]) {
                    *a += wk * t;
                }
            }
            let out = &mut pixels[v * w..(v + 1) * w];
            if noise_sigma > 0.0 {
                for (o, &a) in out.iter_mut().zip(acc.iter()) {
                    *o = quantize(a as f64 + noise_sigma * noise.sample(rng));
                }
            } else {
                for (o, &a) in out.iter_mut().zip(acc.iter()) {
                    *o = quantize(a as f64);
                }
            }
        }
    }
}

/// Standard normal samples by Marsaglia's polar method (Box-Muller without trigonometry), two
/// per accepted pair of uniforms.
#[derive(Debug, Default)]
struct Gaussian {
    spare: Option<f64>,
}

impl Gaussian {
    #[inline]
    fn sample(&mut self, rng: &mut ChaCha8Rng) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        loop {
            let x = 2.0 * rng.random::<f64>() - 1.0;
            let y = 2.0 * rng.random::<f64>() - 1.0;
            let s = x * x + y * y;
            if s > 0.0 && s < 1.0 {
                let f = (-2.0 * s.ln() / s).sqrt();
                self.spare = Some(y * f);
                return x * f;
            }
        }
    }
}
