//! Dots, blobs and region moments: thresholding, connected components, and the moments
//! `m_ij` and centred moments `mu_ij` up to order 3 (`i + j <= 3`) of each region.
//!
//! Moments of a region `R` of pixels (pixel centres at integer coordinates, u right, v down):
//! `m_ij = sum_{(u, v) in R} u^i v^j` [Chaumette 2004, eq. 1, with the integral over the
//! region discretised at pixel centres]; centred moments `mu_ij = sum (u - u_g)^i (v - v_g)^j`
//! with `u_g = m10 / m00`, `v_g = m01 / m00`. They are summed row by row over runs of
//! foreground pixels with prefix sums of `u^k`, so the cost is per run, not per pixel.
//!
//! [`polygon_moments`] gives the exact moments of a polygon (Green's theorem), the oracle the
//! pixel sums are tested against.

pub use kinesight_stage::moments::{CentralMoments, Moments, polygon_moments};

use crate::GrayImage;

/// Which pixels are foreground.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Polarity {
    /// Pixels darker than the threshold (`value < threshold`): dark dots on a light background.
    Dark,
    /// Pixels at least as bright as the threshold (`value >= threshold`).
    Bright,
}

/// A binary image: `true` = foreground. Row-major, like [`GrayImage`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BinaryImage {
    width: usize,
    height: usize,
    data: Vec<bool>,
}

impl BinaryImage {
    /// A binary image from its pixels; `None` if `data.len() != width * height`.
    pub fn new(width: usize, height: usize, data: Vec<bool>) -> Option<Self> {
        (data.len() == width * height).then_some(Self { width, height, data })
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The pixels, row-major.
    pub fn as_slice(&self) -> &[bool] {
        &self.data
    }

    /// Row `v`.
    pub fn row(&self, v: usize) -> &[bool] {
        &self.data[v * self.width..(v + 1) * self.width]
    }
}

/// Thresholds a gray image: foreground where `value < threshold` ([`Polarity::Dark`]) or
/// `value >= threshold` ([`Polarity::Bright`]).
pub fn threshold(image: &GrayImage, threshold: u8, polarity: Polarity) -> BinaryImage {
    let data = image
        .as_slice()
        .iter()
        .map(|&p| match polarity {
            Polarity::Dark => p < threshold,
            Polarity::Bright => p >= threshold,
        })
        .collect();
    BinaryImage { width: image.width(), height: image.height(), data }
}

/// Otsu's threshold (Otsu 1979): the gray level maximizing the between-class variance of the
/// histogram; pixels `< t` form one class, `>= t` the other.
pub fn otsu_threshold(image: &GrayImage) -> u8 {
    let mut hist = [0u64; 256];
    for &p in image.as_slice() {
        hist[p as usize] += 1;
    }
    let total = image.as_slice().len() as f64;
    let sum_all: f64 = hist.iter().enumerate().map(|(i, &h)| i as f64 * h as f64).sum();
    let (mut w0, mut sum0) = (0.0, 0.0);
    let (mut best_t, mut best) = (0u8, -1.0);
    for t in 1..256 {
        w0 += hist[t - 1] as f64;
        sum0 += (t - 1) as f64 * hist[t - 1] as f64;
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let (m0, m1) = (sum0 / w0, (sum_all - sum0) / w1);
        let between = w0 * w1 * (m0 - m1) * (m0 - m1);
        if between > best {
            best = between;
            best_t = t as u8;
        }
    }
    best_t
}

/// Pixel connectivity of regions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Connectivity {
    /// Edge neighbours only.
    Four,
    /// Edge and corner neighbours.
    Eight,
}

/// Connected components: `labels[v * width + u]` is 0 for background and `1..=count` for the
/// regions, numbered in raster order of their first pixel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Labels {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Label per pixel, row-major.
    pub labels: Vec<u32>,
    /// Number of regions.
    pub count: u32,
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        parent[x as usize] = parent[parent[x as usize] as usize];
        x = parent[x as usize];
    }
    x
}

fn union(parent: &mut [u32], a: u32, b: u32) -> u32 {
    let (ra, rb) = (find(parent, a), find(parent, b));
    let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
    parent[hi as usize] = lo;
    lo
}

/// Labels the connected foreground regions (two-pass algorithm with union-find, Rosenfeld &
/// Pfaltz 1966).
pub fn connected_components(binary: &BinaryImage, connectivity: Connectivity) -> Labels {
    let (w, h) = (binary.width, binary.height);
    let mut labels = vec![0u32; w * h];
    let mut parent: Vec<u32> = vec![0];
    for v in 0..h {
        for u in 0..w {
            if !binary.data[v * w + u] {
                continue;
            }
            let mut neighbours = [0u32; 4];
            let mut k = 0;
            let mut push = |l: u32| {
                if l != 0 {
                    neighbours[k] = l;
                    k += 1;
                }
            };
            if u > 0 {
                push(labels[v * w + u - 1]);
            }
            if v > 0 {
                push(labels[(v - 1) * w + u]);
                if connectivity == Connectivity::Eight {
                    if u > 0 {
                        push(labels[(v - 1) * w + u - 1]);
                    }
                    if u + 1 < w {
                        push(labels[(v - 1) * w + u + 1]);
                    }
                }
            }
            let l = if k == 0 {
                let l = parent.len() as u32;
                parent.push(l);
                l
            } else {
                let mut l = neighbours[0];
                for &n in &neighbours[1..k] {
                    l = union(&mut parent, l, n);
                }
                find(&mut parent, l)
            };
            labels[v * w + u] = l;
        }
    }
    // resolve and renumber in raster order
    let mut remap = vec![0u32; parent.len()];
    let mut count = 0;
    for l in labels.iter_mut() {
        if *l == 0 {
            continue;
        }
        let r = find(&mut parent, *l) as usize;
        if remap[r] == 0 {
            count += 1;
            remap[r] = count;
        }
        *l = remap[r];
    }
    Labels { width: w, height: h, labels, count }
}

/// Prefix sums `P_k(u) = sum_{t < u} t^k`, `k = 0..=3`, for `u = 0..=width`.
struct PowerPrefix {
    p: Vec<[f64; 4]>,
}

impl PowerPrefix {
    fn new(width: usize) -> Self {
        let mut p = vec![[0.0; 4]; width + 1];
        for u in 0..width {
            let x = u as f64;
            let prev = p[u];
            p[u + 1] = [prev[0] + 1.0, prev[1] + x, prev[2] + x * x, prev[3] + x * x * x];
        }
        Self { p }
    }

    /// `sum_{a <= t < b} t^k` for k = 0..=3.
    #[inline]
    fn run(&self, a: usize, b: usize) -> [f64; 4] {
        let (pa, pb) = (self.p[a], self.p[b]);
        [pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2], pb[3] - pa[3]]
    }
}

/// Adds the row sums `s_i = sum u^i` of row `v` to the moments: `m_ij += v^j s_i`.
#[inline]
#[allow(clippy::needless_range_loop)] // m_ij with j < 4 - i
fn accumulate_row(m: &mut Moments, s: &[f64; 4], v: f64) {
    let vp = [1.0, v, v * v, v * v * v];
    for i in 0..4 {
        for j in 0..4 - i {
            m.m[i][j] += vp[j] * s[i];
        }
    }
}

/// The moments of all foreground pixels of a binary image.
pub fn binary_moments(binary: &BinaryImage) -> Moments {
    let prefix = PowerPrefix::new(binary.width);
    let mut m = Moments::default();
    for v in 0..binary.height {
        let row = binary.row(v);
        let mut s = [0.0; 4];
        let mut u = 0;
        while u < row.len() {
            if !row[u] {
                u += 1;
                continue;
            }
            let a = u;
            while u < row.len() && row[u] {
                u += 1;
            }
            let r = prefix.run(a, u);
            for k in 0..4 {
                s[k] += r[k];
            }
        }
        if s[0] != 0.0 {
            accumulate_row(&mut m, &s, v as f64);
        }
    }
    m
}

/// The moments of every region of `labels`: element `l - 1` holds region `l`'s.
pub fn region_moments(labels: &Labels) -> Vec<Moments> {
    let n = labels.count as usize;
    let prefix = PowerPrefix::new(labels.width);
    let mut out = vec![Moments::default(); n];
    let mut rows = vec![[0.0f64; 4]; n];
    let mut touched: Vec<usize> = Vec::new();
    for v in 0..labels.height {
        let row = &labels.labels[v * labels.width..(v + 1) * labels.width];
        let mut u = 0;
        while u < row.len() {
            let l = row[u];
            if l == 0 {
                u += 1;
                continue;
            }
            let a = u;
            while u < row.len() && row[u] == l {
                u += 1;
            }
            let idx = l as usize - 1;
            if rows[idx][0] == 0.0 {
                touched.push(idx);
            }
            let r = prefix.run(a, u);
            for k in 0..4 {
                rows[idx][k] += r[k];
            }
        }
        for &idx in &touched {
            accumulate_row(&mut out[idx], &rows[idx], v as f64);
            rows[idx] = [0.0; 4];
        }
        touched.clear();
    }
    out
}

/// A connected region ("dot", "blob") with its moments.
#[derive(Debug, Clone, PartialEq)]
pub struct Blob {
    /// Its label in the [`Labels`] it came from.
    pub label: u32,
    /// Bounding box `(u_min, v_min, u_max, v_max)`, inclusive, pixels.
    pub bbox: (usize, usize, usize, usize),
    /// Raw moments up to order 3.
    pub moments: Moments,
}

/// Dots: the regions of `image` thresholded at `threshold` with `polarity` (8-connected), of at
/// least `min_area` pixels, with their moments, in raster order of their first pixel.
pub fn find_blobs(
    image: &GrayImage,
    threshold_value: u8,
    polarity: Polarity,
    min_area: usize,
) -> Vec<Blob> {
    let labels =
        connected_components(&threshold(image, threshold_value, polarity), Connectivity::Eight);
    let moments = region_moments(&labels);
    let mut bbox = vec![(usize::MAX, usize::MAX, 0usize, 0usize); labels.count as usize];
    for v in 0..labels.height {
        for u in 0..labels.width {
            let l = labels.labels[v * labels.width + u];
            if l != 0 {
                let b = &mut bbox[l as usize - 1];
                b.0 = b.0.min(u);
                b.1 = b.1.min(v);
                b.2 = b.2.max(u);
                b.3 = b.3.max(v);
            }
        }
    }
    moments
        .into_iter()
        .zip(bbox)
        .enumerate()
        .filter(|(_, (m, _))| m.area() >= min_area as f64)
        .map(|(i, (moments, bbox))| Blob { label: i as u32 + 1, bbox, moments })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rectangle_moments_are_exact() {
        // the polygon of a w x h rectangle vs closed forms
        let (w, h) = (4.0, 3.0);
        let m = polygon_moments(&[(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]);
        assert!((m.m[0][0] - w * h).abs() < 1e-12);
        assert!((m.m[1][0] - w * w * h / 2.0).abs() < 1e-12);
        assert!((m.m[0][1] - w * h * h / 2.0).abs() < 1e-12);
        assert!((m.m[2][0] - w.powi(3) * h / 3.0).abs() < 1e-12);
        assert!((m.m[1][1] - w * w * h * h / 4.0).abs() < 1e-12);
        assert!((m.m[3][0] - w.powi(4) * h / 4.0).abs() < 1e-12);
        assert!((m.m[2][1] - w.powi(3) * h * h / 6.0).abs() < 1e-12);
        let mu = m.central();
        assert!((mu.mu[2][0] - w.powi(3) * h / 12.0).abs() < 1e-12);
        assert!(mu.mu[3][0].abs() < 1e-12 && mu.mu[1][1].abs() < 1e-12);
        // reversed orientation: same moments
        let r = polygon_moments(&[(0.0, h), (w, h), (w, 0.0), (0.0, 0.0)]);
        assert!((r.m[2][1] - m.m[2][1]).abs() < 1e-12);
    }

    #[test]
    fn pixel_rectangle_moments_match_closed_sums() {
        // pixels u in 2..=5, v in 1..=3
        let mut data = vec![false; 8 * 6];
        for v in 1..=3 {
            for u in 2..=5 {
                data[v * 8 + u] = true;
            }
        }
        let b = BinaryImage::new(8, 6, data).unwrap();
        let m = binary_moments(&b);
        let su = |k: i32| (2..=5).map(|u| (u as f64).powi(k)).sum::<f64>();
        let sv = |k: i32| (1..=3).map(|v| (v as f64).powi(k)).sum::<f64>();
        for i in 0..4 {
            for j in 0..4 - i {
                assert_eq!(m.m[i][j], su(i as i32) * sv(j as i32), "m{i}{j}");
            }
        }
        let labels = connected_components(&b, Connectivity::Four);
        assert_eq!(labels.count, 1);
        assert_eq!(region_moments(&labels)[0], m);
    }

    #[test]
    fn components_split_and_merge() {
        // two diagonal pixels: 2 regions 4-connected, 1 region 8-connected; a U shape merges
        let img = BinaryImage::new(3, 2, vec![true, false, false, false, true, false]).unwrap();
        assert_eq!(connected_components(&img, Connectivity::Four).count, 2);
        assert_eq!(connected_components(&img, Connectivity::Eight).count, 1);
        let u = BinaryImage::new(3, 2, vec![true, false, true, true, true, true]).unwrap();
        let l = connected_components(&u, Connectivity::Four);
        assert_eq!(l.count, 1);
        assert!(l.labels.iter().all(|&x| x <= 1));
    }

    #[test]
    fn otsu_splits_two_levels() {
        let mut px = vec![40u8; 100];
        px[50..].fill(200);
        let img = GrayImage::new(10, 10, px).unwrap();
        let t = otsu_threshold(&img);
        assert!(t > 40 && t <= 200, "{t}");
    }
}
