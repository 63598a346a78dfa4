//! A small chessboard corner finder for the hand-eye test data (clean, fully visible boards):
//! black squares as blobs, inner corners where two squares' corners meet, sub-pixel refinement
//! (OpenCV's `cornerSubPix` iteration), ordering by the board's hull and its colour asymmetry.
//! Test support only: the project's chessboard calibration is another crate's job.

use kinesight_vision::GrayImage;
use kinesight_vision::moments::{BinaryImage, Connectivity, connected_components, otsu_threshold};
use kinesight_vision::pose::{apply_homography, homography_dlt};
use nalgebra::{Matrix2, Point2, Vector2};

/// Bilinear sample (clamped at the border).
fn sample(img: &GrayImage, x: f64, y: f64) -> f64 {
    let (w, h) = (img.width() as f64, img.height() as f64);
    let x = x.clamp(0.0, w - 1.001);
    let y = y.clamp(0.0, h - 1.001);
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let p = |u: usize, v: usize| img.get(u, v).unwrap() as f64;
    (1.0 - fy) * ((1.0 - fx) * p(x0, y0) + fx * p(x0 + 1, y0))
        + fy * ((1.0 - fx) * p(x0, y0 + 1) + fx * p(x0 + 1, y0 + 1))
}

/// OpenCV's cornerSubPix: the point q where every gradient in the window is orthogonal to
/// (p - q), `sum w g g^T q = sum w g g^T p`, iterated (Gaussian window weights).
pub fn corner_subpix(
    img: &GrayImage,
    start: Point2<f64>,
    half: i32,
    iterations: usize,
) -> Point2<f64> {
    let mut q = start;
    for _ in 0..iterations {
        let mut a = Matrix2::zeros();
        let mut b = Vector2::zeros();
        for dy in -half..=half {
            for dx in -half..=half {
                let (x, y) = (q.x + dx as f64, q.y + dy as f64);
                let gx = 0.5 * (sample(img, x + 1.0, y) - sample(img, x - 1.0, y));
                let gy = 0.5 * (sample(img, x, y + 1.0) - sample(img, x, y - 1.0));
                let r2 = ((dx * dx + dy * dy) as f64) / (half * half) as f64;
                let wgt = (-r2).exp();
                let g = Vector2::new(gx, gy);
                let ggt = g * g.transpose() * wgt;
                a += ggt;
                b += ggt * Vector2::new(x, y);
            }
        }
        let Some(inv) = a.try_inverse() else { break };
        let next = inv * b;
        let moved = (next - q.coords).norm();
        q = Point2::from(next);
        if moved < 1e-3 {
            break;
        }
    }
    q
}

fn cross(o: Point2<f64>, a: Point2<f64>, b: Point2<f64>) -> f64 {
    (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
}

/// Convex hull (Andrew's monotone chain), counter-clockwise in (x, y) axes.
fn hull(points: &[Point2<f64>]) -> Vec<Point2<f64>> {
    let mut p = points.to_vec();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let mut lower: Vec<Point2<f64>> = Vec::new();
    for &q in &p {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], q) <= 0.0 {
            lower.pop();
        }
        lower.push(q);
    }
    let mut upper: Vec<Point2<f64>> = Vec::new();
    for &q in p.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], q) <= 0.0 {
            upper.pop();
        }
        upper.push(q);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// The `cols x rows` inner corners of a chessboard, row-major (`i` along the `cols` side
/// fastest), origin at the corner next to the short side whose end squares are black, the `j`
/// axis such that `(i, j, z)` with z into the board is right-handed. `None` if not found.
pub fn find_chessboard(img: &GrayImage, cols: usize, rows: usize) -> Option<Vec<Point2<f64>>> {
    let (w, h) = (img.width(), img.height());
    let t = otsu_threshold(img);
    // dark: below the local mean (81x81 box, integral image) by 10 gray levels, which copes with
    // glare on the board; eroded by one pixel to cut the squares' diagonal contacts
    let mut integral = vec![0u64; (w + 1) * (h + 1)];
    for v in 0..h {
        let mut row = 0u64;
        for u in 0..w {
            row += img.get(u, v).unwrap() as u64;
            integral[(v + 1) * (w + 1) + u + 1] = integral[v * (w + 1) + u + 1] + row;
        }
    }
    let half = 40usize;
    let mut below = vec![false; w * h];
    for v in 0..h {
        for u in 0..w {
            let (u0, v0, u1, v1) = (
                u.saturating_sub(half),
                v.saturating_sub(half),
                (u + half + 1).min(w),
                (v + half + 1).min(h),
            );
            let sum = integral[v1 * (w + 1) + u1] + integral[v0 * (w + 1) + u0]
                - integral[v0 * (w + 1) + u1]
                - integral[v1 * (w + 1) + u0];
            let mean = sum as f64 / ((u1 - u0) * (v1 - v0)) as f64;
            below[v * w + u] = (img.get(u, v).unwrap() as f64) < mean - 10.0;
        }
    }
    let mut dark = vec![false; w * h];
    for v in 1..h - 1 {
        for u in 1..w - 1 {
            dark[v * w + u] = (0..3).all(|a| (0..3).all(|b| below[(v + a - 1) * w + u + b - 1]));
        }
    }
    let labels = connected_components(&BinaryImage::new(w, h, dark)?, Connectivity::Four);
    let mut pixels: Vec<Vec<(f64, f64)>> = vec![Vec::new(); labels.count as usize];
    for v in 0..h {
        for u in 0..w {
            let l = labels.labels[v * w + u];
            if l != 0 {
                pixels[l as usize - 1].push((u as f64, v as f64));
            }
        }
    }
    let mut areas: Vec<usize> = pixels.iter().map(|p| p.len()).filter(|&n| n >= 50).collect();
    areas.sort();
    let median = *areas.get(areas.len() / 2)? as f64;
    let squares: Vec<&Vec<(f64, f64)>> = pixels
        .iter()
        .filter(|p| (p.len() as f64) > 0.3 * median && (p.len() as f64) < 3.0 * median)
        .collect();
    // four corners of each square
    let mut corners: Vec<(usize, Point2<f64>)> = Vec::new();
    for (s, px) in squares.iter().enumerate() {
        let n = px.len() as f64;
        let c = px.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
        let c = Point2::new(c.0 / n, c.1 / n);
        let far = |from: Point2<f64>| {
            px.iter()
                .map(|&(x, y)| Point2::new(x, y))
                .max_by(|a, b| (a - from).norm().total_cmp(&(b - from).norm()))
                .unwrap()
        };
        let c1 = far(c);
        let c3 = far(c1);
        let side = |sign: f64| {
            px.iter()
                .map(|&(x, y)| Point2::new(x, y))
                .max_by(|a, b| (sign * cross(c1, c3, *a)).total_cmp(&(sign * cross(c1, c3, *b))))
                .unwrap()
        };
        let quad = [c1, side(1.0), c3, side(-1.0)];
        // a square blob fills its quad (the background's dark patches do not)
        let area = 0.5
            * (0..4)
                .map(|k| cross(Point2::origin(), quad[k], quad[(k + 1) % 4]))
                .sum::<f64>()
                .abs();
        if !(0.8..1.25).contains(&(n / area)) {
            continue;
        }
        for q in quad {
            corners.push((s, q));
        }
    }
    // inner corners: pairs of corners of different squares that nearly touch
    let near = 0.35 * median.sqrt();
    let mut inner = Vec::new();
    for a in 0..corners.len() {
        for b in a + 1..corners.len() {
            if corners[a].0 != corners[b].0 && (corners[a].1 - corners[b].1).norm() < near {
                inner.push(Point2::from((corners[a].1.coords + corners[b].1.coords) / 2.0));
            }
        }
    }
    if inner.len() != cols * rows {
        return None;
    }
    let inner: Vec<Point2<f64>> = inner.iter().map(|&p| corner_subpix(img, p, 11, 30)).collect();
    // the four extreme corners: hull vertices that turn by more than 20 degrees
    let hv = hull(&inner);
    let n = hv.len();
    let turn = |i: usize| {
        let (a, b, c) = (hv[(i + n - 1) % n], hv[i], hv[(i + 1) % n]);
        let (d1, d2) = (b - a, c - b);
        d1.angle(&d2)
    };
    let ext: Vec<Point2<f64>> =
        (0..n).filter(|&i| turn(i) > 20f64.to_radians()).map(|i| hv[i]).collect();
    if ext.len() != 4 {
        return None;
    }
    // which sides are long: count the points along each
    let along = |a: Point2<f64>, b: Point2<f64>| {
        let d = (b - a).normalize();
        inner.iter().filter(|p| (d.x * (p.y - a.y) - d.y * (p.x - a.x)).abs() < 3.0).count()
    };
    let start = (0..4).find(|&k| along(ext[k], ext[(k + 1) % 4]) == cols)?;
    let hc: Vec<Point2<f64>> = (0..4).map(|k| ext[(start + k) % 4]).collect();
    let (cm, rm) = ((cols - 1) as f64, (rows - 1) as f64);
    let grid =
        [Point2::new(0.0, 0.0), Point2::new(cm, 0.0), Point2::new(cm, rm), Point2::new(0.0, rm)];
    let hmat = homography_dlt(&grid, &hc).ok()?;
    let hinv = hmat.try_inverse()?;
    let mut out = vec![None; cols * rows];
    for p in &inner {
        let g = apply_homography(&hinv, p);
        let (i, j) = (g.x.round(), g.y.round());
        if (g.x - i).abs() > 0.3 || (g.y - j).abs() > 0.3 || i < 0.0 || j < 0.0 || i > cm || j > rm
        {
            return None;
        }
        let idx = j as usize * cols + i as usize;
        if out[idx].is_some() {
            return None;
        }
        out[idx] = Some(*p);
    }
    let mut grid_pts: Vec<Point2<f64>> = out.into_iter().collect::<Option<Vec<_>>>()?;
    // orientation: the outer squares beyond corners (0, 0) and (0, rows-1) must be black
    let dark_at = |gx: f64, gy: f64| {
        let p = apply_homography(&hmat, &Point2::new(gx, gy));
        sample(img, p.x, p.y) < t as f64
    };
    let black_low = dark_at(-0.5, -0.5) && dark_at(-0.5, rm + 0.5);
    let black_high = dark_at(cm + 0.5, -0.5) && dark_at(cm + 0.5, rm + 0.5);
    if black_low == black_high {
        return None;
    }
    let at = |pts: &Vec<Point2<f64>>, i: usize, j: usize| pts[j * cols + i];
    if black_high {
        grid_pts = (0..rows)
            .flat_map(|j| (0..cols).map(move |i| (i, j)))
            .map(|(i, j)| at(&grid_pts, cols - 1 - i, j))
            .collect();
    }
    // right-handed with z into the board: in the image (v down), i x j > 0
    let di = at(&grid_pts, 1, 0) - at(&grid_pts, 0, 0);
    let dj = at(&grid_pts, 0, 1) - at(&grid_pts, 0, 0);
    if di.x * dj.y - di.y * dj.x < 0.0 {
        grid_pts = (0..rows)
            .flat_map(|j| (0..cols).map(move |i| (i, j)))
            .map(|(i, j)| at(&grid_pts, i, rows - 1 - j))
            .collect();
    }
    Some(grid_pts)
}
