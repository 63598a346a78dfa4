//! The renderer: inverse mapping of pixel squares onto target planes, exact area coverage.
//!
//! For a target at `camera_from_target = (R, t)`, a point `(X, Y, 0)` of its plane projects to
//! normalized coordinates `lambda (x, y, 1) = [r1 r2 t] (X, Y, 1)` ([6.12] on the plane's
//! homography), so `(X, Y, 1) / lambda = [r1 r2 t]^-1 (x, y, 1)`, and `lambda > 0` (the third
//! component positive) says the ray meets the plane in front of the camera. Without distortion
//! `(x, y, 1) = K^-1 (u, v, 1)` [6.17]; with distortion `(x, y)` comes from a per-camera table of
//! undistorted pixel corners built once (iterative undistortion, so the per-frame loop has no
//! iteration).
//!
//! Pixel `(u, v)` covers `[u - 1/2, u + 1/2] x [v - 1/2, v + 1/2]` (centres at integer
//! coordinates, the project's convention). Its four corners mapped to the plane bound a convex
//! quad `Q` (exactly, without distortion: a homography maps segments to segments; to second
//! order in the pixel size with distortion), and the pixel's value is the area-weighted mean of
//! the target over `Q`: `I = I_prev (1 - a) + sum_shapes area(Q ∩ shape) value / area(Q)`,
//! `a` the covered fraction. The areas are exact (clipping for cells and polygons, circular
//! segments for discs), so there is no supersampling and no aliasing bias; the only
//! approximation is the homography's area distortion across one pixel (relative
//! `O(pixel / depth)`, far below the 8-bit quantisation). Each primitive is rasterised over the
//! bounding box of its projection only, and pixels whose quad lies inside one cell (or one
//! colour) take the value directly.

use kinesight_camera::Camera;
use kinesight_spatial::Pose;
use kinesight_stage::GrayImage;
use nalgebra::{Matrix3, Point3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::RenderError;
use super::geometry::{
    P2, point_in_polygon, polygon_disc_area, polygon_quad_area, quad_box_area, twice_signed_area,
};
use super::post::PostProcess;
use super::scene::Scene;
use super::target::{CellGrid, Disc, Polygon, Primitive};
use super::truth::{FrameTruth, ground_truth};

/// Image formation settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderSettings {
    /// Exposure gain: a reflectance `r` (0-255) gives the gray level `exposure * r`, saturating
    /// at 255 (default 1).
    pub exposure: f64,
    /// Standard deviation of additive Gaussian noise, gray levels (default 0: none).
    pub noise_sigma: f64,
    /// Standard deviation of the Gaussian blur (defocus), pixels (default 0: none).
    pub blur_sigma: f64,
    /// Seed of the noise generator (ChaCha8); the same seed gives the same frames.
    pub seed: u64,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self { exposure: 1.0, noise_sigma: 0.0, blur_sigma: 0.0, seed: 0 }
    }
}

impl RenderSettings {
    /// Checks that the exposure is finite and positive, the noise and blur finite and >= 0.
    pub fn validate(&self) -> Result<(), RenderError> {
        let bad = |name, reason: String| Err(RenderError::InvalidSetting { name, reason });
        if !(self.exposure.is_finite() && self.exposure > 0.0) {
            return bad("exposure", format!("{} is not finite and positive", self.exposure));
        }
        if !(self.noise_sigma.is_finite() && self.noise_sigma >= 0.0) {
            return bad("noise_sigma", format!("{} is not finite and >= 0", self.noise_sigma));
        }
        if !(self.blur_sigma.is_finite() && self.blur_sigma >= 0.0 && self.blur_sigma <= 50.0) {
            return bad("blur_sigma", format!("{} is not in [0, 50] pixels", self.blur_sigma));
        }
        Ok(())
    }
}

/// A rendered image with its ground truth.
#[derive(Debug, Clone)]
pub struct Frame {
    /// The image.
    pub image: GrayImage,
    /// What is in it, exactly.
    pub truth: FrameTruth,
}

/// A synthetic camera: renders [`Scene`]s through a [`Camera`] (intrinsics and distortion) into
/// 8-bit gray images. Everything a frame needs is allocated when the renderer is made (the
/// undistortion table, row buffers, blur buffers) or on the first frame that needs more
/// (polygon clipping buffers); rendering a frame then allocates nothing.
#[derive(Debug, Clone)]
pub struct Renderer {
    camera: Camera,
    settings: RenderSettings,
    k_inv: Matrix3<f64>,
    /// Undistorted normalized coordinates of the pixel corners `(i - 1/2, j - 1/2)`,
    /// `i = 0..=width`, `j = 0..=height`, row-major; NaN where undistortion fails. Empty
    /// without distortion.
    corner_map: Vec<P2>,
    rows: [Vec<P2>; 2],
    cells: [Vec<[i32; 2]>; 2],
    outline: Vec<P2>,
    spans: Vec<(usize, usize)>,
    clip_a: Vec<P2>,
    clip_b: Vec<P2>,
    post: PostProcess,
    rng: ChaCha8Rng,
}

impl Renderer {
    /// A renderer for `camera` (checked) with `settings` (checked). With distortion this
    /// undistorts every pixel corner once (about `width * height` Newton solves).
    pub fn new(camera: Camera, settings: RenderSettings) -> Result<Self, RenderError> {
        camera.validate()?;
        settings.validate()?;
        let (w, h) = (camera.width as usize, camera.height as usize);
        let k = &camera.intrinsics;
        let k_inv = Matrix3::new(
            1.0 / k.fx,
            0.0,
            -k.cx / k.fx,
            0.0,
            1.0 / k.fy,
            -k.cy / k.fy,
            0.0,
            0.0,
            1.0,
        );
        let mut corner_map = Vec::new();
        if !camera.distortion.is_none() {
            corner_map.reserve_exact((w + 1) * (h + 1));
            for j in 0..=h {
                for i in 0..=w {
                    let p = camera.unproject(i as f64 - 0.5, j as f64 - 0.5);
                    corner_map.push(match p {
                        Ok((x, y)) => [x, y],
                        Err(_) => [f64::NAN, f64::NAN],
                    });
                }
            }
        }
        Ok(Self {
            camera,
            settings,
            k_inv,
            corner_map,
            rows: [vec![[0.0; 2]; w + 1], vec![[0.0; 2]; w + 1]],
            cells: [vec![[0; 2]; w + 1], vec![[0; 2]; w + 1]],
            outline: Vec::with_capacity(64),
            spans: Vec::with_capacity(h),
            clip_a: Vec::new(),
            clip_b: Vec::new(),
            post: PostProcess::new(w, h, settings.blur_sigma),
            rng: ChaCha8Rng::seed_from_u64(settings.seed),
        })
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The settings.
    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }

    /// Restarts the noise generator from `seed`.
    pub fn reseed(&mut self, seed: u64) {
        self.settings.seed = seed;
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    /// A black image of the camera's size, to render into (allocate it once, reuse it).
    pub fn new_image(&self) -> GrayImage {
        GrayImage::filled(self.camera.width as usize, self.camera.height as usize, 0)
    }

    /// A frame (image and empty ground truth) of the camera's size, to render into.
    pub fn new_frame(&self) -> Frame {
        Frame { image: self.new_image(), truth: FrameTruth::default() }
    }

    /// Renders `scene` into `image` (which must have the camera's size): background, then each
    /// target in order, then blur and noise. Targets seen from behind (the camera on the back
    /// side of their plane) are not drawn.
    pub fn render(&mut self, scene: &Scene, image: &mut GrayImage) -> Result<(), RenderError> {
        let (w, h) = (self.camera.width as usize, self.camera.height as usize);
        if image.width() != w || image.height() != h {
            return Err(RenderError::ImageSize {
                expected: (w, h),
                found: (image.width(), image.height()),
            });
        }
        for (i, o) in scene.objects.iter().enumerate() {
            if !pose_is_finite(&o.camera_from_target) {
                return Err(RenderError::NonFinitePose { index: i });
            }
        }
        let gain = self.settings.exposure;
        let pixels = image.as_mut_slice();
        pixels.fill(quantize(scene.background as f64 * gain));
        for o in &scene.objects {
            let Some(map) = self.plane_map(&o.camera_from_target) else { continue };
            for p in &o.target.primitives {
                self.draw(&map, &o.camera_from_target, p, gain, pixels);
            }
        }
        let s = self.settings;
        if s.blur_sigma > 0.0 || s.noise_sigma > 0.0 {
            self.post.apply(pixels, s.blur_sigma > 0.0, s.noise_sigma, &mut self.rng);
        }
        Ok(())
    }

    /// Renders `scene` into `frame.image` and writes its ground truth into `frame.truth`
    /// (reusing the buffers of both).
    pub fn render_frame(&mut self, scene: &Scene, frame: &mut Frame) -> Result<(), RenderError> {
        self.render(scene, &mut frame.image)?;
        ground_truth(&self.camera, scene, &mut frame.truth)
    }

    /// The pixel -> plane map of a target, or `None` when the camera is not in front of its
    /// printed face (`t . r3 >= 0`: the plane's normal points away from the camera).
    fn plane_map(&self, camera_from_target: &Pose) -> Option<PlaneMap> {
        let r = camera_from_target.rotation.matrix();
        let t = camera_from_target.translation.vector;
        if !(t.dot(&r.column(2)) < 0.0) {
            return None;
        }
        let hn = Matrix3::from_columns(&[r.column(0).into(), r.column(1).into(), t]);
        let ginv = hn.try_inverse()?;
        Some(PlaneMap {
            g: if self.corner_map.is_empty() { ginv * self.k_inv } else { ginv },
            distorted: !self.corner_map.is_empty(),
        })
    }

    /// Rasterises one primitive over the image of its bounds, in the primitive's own
    /// coordinates (the affine map into them composed with the plane map, so each pixel corner
    /// costs one 3x3 product and one division).
    fn draw(&mut self, map: &PlaneMap, pose: &Pose, p: &Primitive, gain: f64, pixels: &mut [u8]) {
        let distorted = map.distorted;
        let Some(rows_range) = image_spans(
            &self.camera,
            distorted,
            pose,
            p.bounds(),
            &mut self.outline,
            &mut self.spans,
        ) else {
            return;
        };
        let mut ctx = Raster {
            g: map.g,
            distorted,
            corner_map: &self.corner_map,
            width: self.camera.width as usize,
            rows: rows_range,
            spans: &self.spans,
        };
        let rows = &mut self.rows;
        match p {
            Primitive::Grid(g) => {
                // Grid coordinates: cells are unit squares, column right, row down.
                let (iw, ih) = (1.0 / g.cell[0], 1.0 / g.cell[1]);
                let a = Matrix3::new(
                    iw,
                    0.0,
                    -g.origin[0] * iw,
                    0.0,
                    -ih,
                    g.origin[1] * ih,
                    0.0,
                    0.0,
                    1.0,
                );
                ctx.g = a * map.g;
                ctx.run_grid(rows, &mut self.cells, pixels, g, gain);
            }
            Primitive::Polygon(poly) => {
                let (a, b) = (&mut self.clip_a, &mut self.clip_b);
                ctx.run(rows, pixels, |q, prev| polygon_pixel(poly, q, prev, gain, a, b));
            }
            Primitive::Disc(d) => {
                // Coordinates centred on the disc.
                let [cx, cy] = d.centre;
                ctx.g = Matrix3::new(1.0, 0.0, -cx, 0.0, 1.0, -cy, 0.0, 0.0, 1.0) * map.g;
                ctx.run(rows, pixels, |q, prev| disc_pixel(d, q, prev, gain));
            }
        }
    }
}

/// The pixels to visit for the rectangle `b` of a target plane: its outline is projected
/// (corners without distortion, where edges stay straight; 16 points per edge with
/// distortion) and each pixel row gets the span of columns its band (widened by a margin: 1 px,
/// 2 px with distortion for the bending between samples) meets the outline in, clamped to the
/// image; `spans[v - v0] = (u_first, u_last)`, empty when `u_first > u_last`. Returns the rows
/// `(v0, v1)`, or `None` when nothing is in view. When the outline reaches behind the camera
/// or out of the distortion model's range, every pixel is visited.
fn image_spans(
    camera: &Camera,
    distorted: bool,
    pose: &Pose,
    b: [f64; 4],
    outline: &mut Vec<P2>,
    spans: &mut Vec<(usize, usize)>,
) -> Option<(usize, usize)> {
    let (w, h) = (camera.width as usize, camera.height as usize);
    spans.clear();
    outline.clear();
    let corners = [[b[0], b[2]], [b[1], b[2]], [b[1], b[3]], [b[0], b[3]]];
    let steps = if distorted { 16 } else { 1 };
    let mut all = true;
    'outline: for k in 0..4 {
        let (a, c) = (corners[k], corners[(k + 1) % 4]);
        for s in 0..steps {
            let f = s as f64 / steps as f64;
            let p = Point3::new(a[0] + f * (c[0] - a[0]), a[1] + f * (c[1] - a[1]), 0.0);
            match camera.project(&(pose * p)) {
                Ok((u, v)) => outline.push([u, v]),
                Err(_) => {
                    all = false;
                    break 'outline;
                }
            }
        }
    }
    if !all {
        spans.extend(std::iter::repeat_n((0, w - 1), h));
        return Some((0, h - 1));
    }
    let margin = if distorted { 2.0 } else { 1.0 };
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in outline.iter() {
        lo = lo.min(p[1]);
        hi = hi.max(p[1]);
    }
    let v0 = (lo - margin).floor().max(0.0);
    let v1 = (hi + margin).ceil().min(h as f64 - 1.0);
    if !(v0 <= v1) {
        return None;
    }
    let (v0, v1) = (v0 as usize, v1 as usize);
    let n = outline.len();
    let mut any = false;
    for v in v0..=v1 {
        // The band [v - 1/2 - margin, v + 1/2 + margin] against each outline segment.
        let (y0, y1) = (v as f64 - 0.5 - margin, v as f64 + 0.5 + margin);
        let (mut umin, mut umax) = (f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..n {
            let (p, q) = (outline[k], outline[(k + 1) % n]);
            let (pv, qv) = (p[1].min(q[1]), p[1].max(q[1]));
            if qv < y0 || pv > y1 {
                continue;
            }
            let dv = q[1] - p[1];
            let (ta, tb) = if dv.abs() < 1e-12 {
                (0.0, 1.0)
            } else {
                let (t0, t1) = ((y0 - p[1]) / dv, (y1 - p[1]) / dv);
                (t0.min(t1).max(0.0), t0.max(t1).min(1.0))
            };
            for t in [ta, tb] {
                let u = p[0] + t * (q[0] - p[0]);
                umin = umin.min(u);
                umax = umax.max(u);
            }
        }
        let ua = (umin - margin).floor().max(0.0);
        let ub = (umax + margin).ceil().min(w as f64 - 1.0);
        if ua <= ub {
            spans.push((ua as usize, ub as usize));
            any = true;
        } else {
            spans.push((1, 0));
        }
    }
    any.then_some((v0, v1))
}

/// Pixel (or undistorted normalized) coordinates -> homogeneous plane coordinates.
struct PlaneMap {
    g: Matrix3<f64>,
    distorted: bool,
}

struct Raster<'a> {
    /// Pixel (or undistorted normalized) coordinates -> homogeneous primitive coordinates.
    g: Matrix3<f64>,
    distorted: bool,
    corner_map: &'a [P2],
    width: usize,
    /// Pixel rows `(v0, v1)` and the column span of each.
    rows: (usize, usize),
    spans: &'a [(usize, usize)],
}

impl Raster<'_> {
    /// The corner columns `i0..=i1` (corner `i` at `u = i - 1/2`) that corner row `j` (at
    /// `v = j - 1/2`) needs: the union of the spans of the pixel rows above and below it.
    #[inline]
    fn corner_span(&self, j: usize) -> (usize, usize) {
        let (v0, v1) = self.rows;
        let (mut i0, mut i1) = (usize::MAX, 0);
        for v in [j.wrapping_sub(1), j] {
            if v >= v0 && v <= v1 {
                let (a, b) = self.spans[v - v0];
                if a <= b {
                    i0 = i0.min(a);
                    i1 = i1.max(b + 1);
                }
            }
        }
        (i0, i1)
    }

    /// Primitive coordinates of the corners `(i - 1/2, j - 1/2)`, `i = i0..=i1`, into
    /// `out[i]` (NaN behind the camera or where undistortion failed).
    #[inline]
    fn fill_row(&self, j: usize, (i0, i1): (usize, usize), out: &mut [P2]) {
        if i0 > i1 {
            return;
        }
        let g = &self.g;
        let to_plane = |hv: Vector3<f64>| {
            if hv.z > 0.0 {
                let iz = 1.0 / hv.z;
                [hv.x * iz, hv.y * iz]
            } else {
                [f64::NAN, f64::NAN]
            }
        };
        let out = &mut out[i0..=i1];
        if self.distorted {
            let row = &self.corner_map[j * (self.width + 1) + i0..];
            for (o, xy) in out.iter_mut().zip(row) {
                *o = to_plane(g * Vector3::new(xy[0], xy[1], 1.0));
            }
        } else {
            let mut hv = g * Vector3::new(i0 as f64 - 0.5, j as f64 - 0.5, 1.0);
            let step: Vector3<f64> = g.column(0).into();
            for o in out.iter_mut() {
                *o = to_plane(hv);
                hv += step;
            }
        }
    }

    /// A cell grid over the spans. Each corner gets its cell index once (`-1` and `n` standing
    /// for everything left of and beyond the grid, `i32::MIN` for an invalid corner); a pixel
    /// whose four corners share a cell lies inside that cell (quad and cell are convex) and
    /// takes its value directly, the others go through [`grid_pixel`].
    fn run_grid(
        &self,
        rows: &mut [Vec<P2>; 2],
        cells: &mut [Vec<[i32; 2]>; 2],
        pixels: &mut [u8],
        g: &CellGrid,
        gain: f64,
    ) {
        let (v0, v1) = self.rows;
        let [top, bottom] = rows;
        let (mut top, mut bottom) = (&mut top[..], &mut bottom[..]);
        let [ctop, cbottom] = cells;
        let (mut ctop, mut cbottom) = (&mut ctop[..], &mut cbottom[..]);
        let (nx, ny) = (g.nx as i32, g.ny as i32);
        let (fx, fy) = (g.nx as f64, g.ny as f64);
        let index = |p: &[P2], out: &mut [[i32; 2]], (i0, i1): (usize, usize)| {
            if i0 > i1 {
                return;
            }
            for (o, c) in out[i0..=i1].iter_mut().zip(&p[i0..=i1]) {
                *o = if c[0].is_nan() {
                    [i32::MIN, i32::MIN]
                } else {
                    // Truncation is the floor for x >= 0; everything below 0 is "left" (-1).
                    let ix = if c[0] < 0.0 {
                        -1
                    } else if c[0] >= fx {
                        nx
                    } else {
                        c[0] as i32
                    };
                    let iy = if c[1] < 0.0 {
                        -1
                    } else if c[1] >= fy {
                        ny
                    } else {
                        c[1] as i32
                    };
                    [ix, iy]
                };
            }
        };
        let span = self.corner_span(v0);
        self.fill_row(v0, span, top);
        index(top, ctop, span);
        for v in v0..=v1 {
            let span = self.corner_span(v + 1);
            self.fill_row(v + 1, span, bottom);
            index(bottom, cbottom, span);
            let (ua, ub) = self.spans[v - v0];
            if ua <= ub {
                let line = &mut pixels[v * self.width + ua..=v * self.width + ub];
                for (px, u) in line.iter_mut().zip(ua..) {
                    let (a, b, c, d) = (ctop[u], ctop[u + 1], cbottom[u + 1], cbottom[u]);
                    if a == b && a == c && a == d {
                        if a[0] >= 0 && a[0] < nx && a[1] >= 0 && a[1] < ny {
                            let value = g.values[a[1] as usize * g.nx + a[0] as usize];
                            *px = quantize(gain * value as f64);
                        }
                        continue;
                    }
                    if a[0] == i32::MIN || b[0] == i32::MIN || c[0] == i32::MIN || d[0] == i32::MIN
                    {
                        continue;
                    }
                    let q = [top[u], top[u + 1], bottom[u + 1], bottom[u]];
                    if let Some(value) = grid_pixel(g, &q, *px as f64, gain) {
                        *px = quantize(value);
                    }
                }
            }
            std::mem::swap(&mut top, &mut bottom);
            std::mem::swap(&mut ctop, &mut cbottom);
        }
    }

    /// Runs `shade(quad, previous value) -> new value` over the spans.
    #[inline]
    fn run<F: FnMut(&[P2; 4], f64) -> Option<f64>>(
        &self,
        rows: &mut [Vec<P2>; 2],
        pixels: &mut [u8],
        mut shade: F,
    ) {
        let (v0, v1) = self.rows;
        let [top, bottom] = rows;
        let (mut top, mut bottom) = (&mut top[..], &mut bottom[..]);
        self.fill_row(v0, self.corner_span(v0), top);
        for v in v0..=v1 {
            self.fill_row(v + 1, self.corner_span(v + 1), bottom);
            let (ua, ub) = self.spans[v - v0];
            if ua <= ub {
                let line = &mut pixels[v * self.width + ua..=v * self.width + ub];
                for (px, u) in line.iter_mut().zip(ua..) {
                    let q = [top[u], top[u + 1], bottom[u + 1], bottom[u]];
                    if q[0][0].is_nan() || q[1][0].is_nan() || q[2][0].is_nan() || q[3][0].is_nan()
                    {
                        continue;
                    }
                    if let Some(value) = shade(&q, *px as f64) {
                        *px = quantize(value);
                    }
                }
            }
            std::mem::swap(&mut top, &mut bottom);
        }
    }
}

/// Rounds to the nearest gray level, saturating.
#[inline]
pub(crate) fn quantize(v: f64) -> u8 {
    (v + 0.5) as u8
}

#[inline]
fn quad_bounds(q: &[P2; 4]) -> [f64; 4] {
    let (mut x0, mut x1, mut y0, mut y1) = (q[0][0], q[0][0], q[0][1], q[0][1]);
    for p in &q[1..] {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    [x0, x1, y0, y1]
}

/// A cell grid over the quad `c` (grid coordinates): the value of the cells when `c` lies in
/// one colour, else the exact area-weighted mean of the cells it overlaps.
#[inline]
fn grid_pixel(g: &CellGrid, c: &[P2; 4], prev: f64, gain: f64) -> Option<f64> {
    let [x0, x1, y0, y1] = quad_bounds(c);
    let (nx, ny) = (g.nx as f64, g.ny as f64);
    if !(x1 > 0.0 && x0 < nx && y1 > 0.0 && y0 < ny) {
        return None;
    }
    // Cells overlapped (one more than needed when x1 or y1 is an integer: its area is 0).
    let ix0 = x0.max(0.0) as usize;
    let iy0 = y0.max(0.0) as usize;
    let ix1 = (x1 as usize).min(g.nx - 1).max(ix0);
    let iy1 = (y1 as usize).min(g.ny - 1).max(iy0);
    let inside = x0 >= 0.0 && x1 <= nx && y0 >= 0.0 && y1 <= ny;
    let vref = g.values[iy0 * g.nx + ix0];
    if inside {
        let uniform = (iy0..=iy1)
            .all(|iy| g.values[iy * g.nx + ix0..=iy * g.nx + ix1].iter().all(|&v| v == vref));
        if uniform {
            return Some(gain * vref as f64);
        }
    }
    let area = 0.5 * twice_signed_area(c).abs();
    if !(area > 0.0) {
        return None;
    }
    if inside {
        // Fully covered: only the cells of another colour change the value.
        let mut acc = 0.0;
        for iy in iy0..=iy1 {
            for ix in ix0..=ix1 {
                let v = g.values[iy * g.nx + ix];
                if v != vref {
                    let (fx, fy) = (ix as f64, iy as f64);
                    acc += quad_box_area(c, fx, fx + 1.0, fy, fy + 1.0) * (v as f64 - vref as f64);
                }
            }
        }
        Some(gain * (vref as f64 + acc / area))
    } else {
        let (mut cov, mut acc) = (0.0, 0.0);
        for iy in iy0..=iy1 {
            for ix in ix0..=ix1 {
                let (fx, fy) = (ix as f64, iy as f64);
                let a = quad_box_area(c, fx, fx + 1.0, fy, fy + 1.0);
                cov += a;
                acc += a * g.values[iy * g.nx + ix] as f64;
            }
        }
        let alpha = (cov / area).min(1.0);
        Some(prev * (1.0 - alpha) + gain * acc / area)
    }
}

/// A polygon over the quad: its value inside, the exact coverage on its edges.
#[inline]
fn polygon_pixel(
    p: &Polygon,
    q: &[P2; 4],
    prev: f64,
    gain: f64,
    a: &mut Vec<P2>,
    b: &mut Vec<P2>,
) -> Option<f64> {
    let [x0, x1, y0, y1] = quad_bounds(q);
    let pb = p.bounds;
    if x1 < pb[0] || x0 > pb[1] || y1 < pb[2] || y0 > pb[3] {
        return None;
    }
    let n = p.vertices.len();
    let near_edge = (0..n).any(|i| {
        let (s, e) = (p.vertices[i], p.vertices[(i + 1) % n]);
        !(s[0].max(e[0]) < x0 || s[0].min(e[0]) > x1 || s[1].max(e[1]) < y0 || s[1].min(e[1]) > y1)
    });
    if !near_edge {
        return point_in_polygon(&p.vertices, q[0]).then_some(gain * p.value as f64);
    }
    let area = 0.5 * twice_signed_area(q).abs();
    if !(area > 0.0) {
        return None;
    }
    let alpha = (polygon_quad_area(&p.vertices, q, a, b) / area).min(1.0);
    Some(prev * (1.0 - alpha) + alpha * gain * p.value as f64)
}

/// A disc over the quad: exact coverage by circular segments.
#[inline]
fn disc_pixel(d: &Disc, q: &[P2; 4], prev: f64, gain: f64) -> Option<f64> {
    // q is centred on the disc.
    let [x0, x1, y0, y1] = quad_bounds(q);
    let (cx, cy) = (0.0, 0.0);
    let r2 = d.radius * d.radius;
    let dx = (x0 - cx).max(cx - x1).max(0.0);
    let dy = (y0 - cy).max(cy - y1).max(0.0);
    if dx * dx + dy * dy >= r2 {
        return None;
    }
    let inside = q.iter().all(|p| (p[0] - cx).powi(2) + (p[1] - cy).powi(2) <= r2);
    if inside {
        return Some(gain * d.value as f64);
    }
    let area = 0.5 * twice_signed_area(q).abs();
    if !(area > 0.0) {
        return None;
    }
    let alpha = (polygon_disc_area(q, [0.0, 0.0], d.radius) / area).min(1.0);
    Some(prev * (1.0 - alpha) + alpha * gain * d.value as f64)
}

fn pose_is_finite(p: &Pose) -> bool {
    p.rotation.matrix().iter().all(|v| v.is_finite())
        && p.translation.vector.iter().all(|v| v.is_finite())
}
