//! Exact areas of intersections, the core of the renderer's anti-aliasing: a pixel's coverage
//! by a shape is `area(Q ∩ shape) / area(Q)`, `Q` the pixel square mapped to the target plane
//! (a convex quadrilateral: a homography maps the square's edges to straight lines).
//!
//! Everything here works on fixed-size arrays or caller buffers and allocates nothing.

/// A point of the plane.
pub(crate) type P2 = [f64; 2];

/// Twice the signed area of a polygon (shoelace formula; positive counter-clockwise in a
/// y-up frame).
#[inline]
pub(crate) fn twice_signed_area(p: &[P2]) -> f64 {
    let n = p.len();
    if n < 3 {
        return 0.0;
    }
    let mut s = 0.0;
    let mut prev = p[n - 1];
    for &q in p {
        s += prev[0] * q[1] - q[0] * prev[1];
        prev = q;
    }
    s
}

/// Clips the convex polygon `src[..n]` to the half-plane `sign * (p[axis] - bound) >= 0`, into
/// `dst` (Sutherland-Hodgman); returns the output vertex count.
#[inline]
fn clip_axis(src: &[P2], dst: &mut [P2; 8], axis: usize, bound: f64, sign: f64) -> usize {
    let n = src.len();
    let mut m = 0;
    if n == 0 {
        return 0;
    }
    let mut prev = src[n - 1];
    let mut dprev = sign * (prev[axis] - bound);
    for &cur in src {
        let dcur = sign * (cur[axis] - bound);
        if dcur >= 0.0 {
            if dprev < 0.0 {
                let t = dprev / (dprev - dcur);
                dst[m] = [prev[0] + t * (cur[0] - prev[0]), prev[1] + t * (cur[1] - prev[1])];
                m += 1;
            }
            dst[m] = cur;
            m += 1;
        } else if dprev >= 0.0 {
            let t = dprev / (dprev - dcur);
            dst[m] = [prev[0] + t * (cur[0] - prev[0]), prev[1] + t * (cur[1] - prev[1])];
            m += 1;
        }
        prev = cur;
        dprev = dcur;
    }
    m
}

/// Area of the intersection of the convex quadrilateral `q` with the box
/// `[x0, x1] x [y0, y1]`: Sutherland-Hodgman clipping by the four sides (a convex quad cut by
/// four half-planes keeps at most 8 vertices), then the shoelace formula.
#[inline]
pub(crate) fn quad_box_area(q: &[P2; 4], x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
    let mut a = [[0.0; 2]; 8];
    let mut b = [[0.0; 2]; 8];
    let n = clip_axis(q, &mut a, 0, x0, 1.0);
    let n = clip_axis(&a[..n], &mut b, 0, x1, -1.0);
    let n = clip_axis(&b[..n], &mut a, 1, y0, 1.0);
    let n = clip_axis(&a[..n], &mut b, 1, y1, -1.0);
    0.5 * twice_signed_area(&b[..n]).abs()
}

/// Signed area of the intersection of the disc of radius `r` centred at the origin with the
/// triangle `(0, a, b)` (positive when `a -> b` turns counter-clockwise). Summed over the edges
/// of a polygon it gives the area of polygon ∩ disc. The segment `a b` is split where it
/// crosses the circle: the part inside contributes its triangle, the parts outside a circular
/// sector `r^2 angle / 2`.
#[inline]
pub(crate) fn disc_triangle_area(a: P2, b: P2, r: f64) -> f64 {
    let r2 = r * r;
    let aa = a[0] * a[0] + a[1] * a[1];
    let bb = b[0] * b[0] + b[1] * b[1];
    let cross = |u: P2, v: P2| u[0] * v[1] - u[1] * v[0];
    let sector = |u: P2, v: P2| 0.5 * r2 * cross(u, v).atan2(u[0] * v[0] + u[1] * v[1]);
    if aa <= r2 && bb <= r2 {
        return 0.5 * cross(a, b);
    }
    let d = [b[0] - a[0], b[1] - a[1]];
    let qa = d[0] * d[0] + d[1] * d[1];
    if qa == 0.0 {
        return 0.0;
    }
    // |a + t d|^2 = r^2: qa t^2 + 2 qb t + qc = 0.
    let qb = a[0] * d[0] + a[1] * d[1];
    let qc = aa - r2;
    let disc = qb * qb - qa * qc;
    if disc <= 0.0 {
        return sector(a, b);
    }
    let s = disc.sqrt();
    let t1 = (-qb - s) / qa;
    let t2 = (-qb + s) / qa;
    if t2 <= 0.0 || t1 >= 1.0 {
        return sector(a, b);
    }
    let (t1, t2) = (t1.max(0.0), t2.min(1.0));
    let p1 = [a[0] + t1 * d[0], a[1] + t1 * d[1]];
    let p2 = [a[0] + t2 * d[0], a[1] + t2 * d[1]];
    sector(a, p1) + 0.5 * cross(p1, p2) + sector(p2, b)
}

/// Area of the intersection of the polygon `q` with the disc of radius `r` centred at `c`.
#[inline]
pub(crate) fn polygon_disc_area(q: &[P2], c: P2, r: f64) -> f64 {
    let n = q.len();
    let mut s = 0.0;
    for i in 0..n {
        let a = q[i];
        let b = q[(i + 1) % n];
        s += disc_triangle_area([a[0] - c[0], a[1] - c[1]], [b[0] - c[0], b[1] - c[1]], r);
    }
    s.abs()
}

/// Area of the intersection of the simple polygon `subject` (any orientation, convex or not)
/// with the convex quadrilateral `q`: Sutherland-Hodgman clipping of the subject by the quad's
/// four edges (correct in area for a concave subject: the degenerate edges it may leave along
/// the clip boundary enclose no area), through the caller's buffers `a` and `b`.
pub(crate) fn polygon_quad_area(
    subject: &[P2],
    q: &[P2; 4],
    a: &mut Vec<P2>,
    b: &mut Vec<P2>,
) -> f64 {
    let orient = twice_signed_area(q).signum();
    if orient == 0.0 {
        return 0.0;
    }
    a.clear();
    a.extend_from_slice(subject);
    for k in 0..4 {
        let e0 = q[k];
        let e1 = q[(k + 1) % 4];
        let (ex, ey) = (e1[0] - e0[0], e1[1] - e0[1]);
        // inside: orient * cross(e1 - e0, p - e0) >= 0
        let side = |p: P2| orient * (ex * (p[1] - e0[1]) - ey * (p[0] - e0[0]));
        b.clear();
        let n = a.len();
        if n == 0 {
            return 0.0;
        }
        let mut prev = a[n - 1];
        let mut dprev = side(prev);
        for &cur in a.iter() {
            let dcur = side(cur);
            if dcur >= 0.0 {
                if dprev < 0.0 {
                    let t = dprev / (dprev - dcur);
                    b.push([prev[0] + t * (cur[0] - prev[0]), prev[1] + t * (cur[1] - prev[1])]);
                }
                b.push(cur);
            } else if dprev >= 0.0 {
                let t = dprev / (dprev - dcur);
                b.push([prev[0] + t * (cur[0] - prev[0]), prev[1] + t * (cur[1] - prev[1])]);
            }
            prev = cur;
            dprev = dcur;
        }
        std::mem::swap(a, b);
    }
    0.5 * twice_signed_area(a).abs()
}

/// Whether `p` lies inside the polygon (crossing number; points on an edge may go either way).
#[inline]
pub(crate) fn point_in_polygon(poly: &[P2], p: P2) -> bool {
    let n = poly.len();
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_clip_of_a_rotated_square_is_exact() {
        // A unit square rotated 45 degrees about (0, 0): the part with x >= 0 is half of it.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let q = [[h, 0.0], [0.0, h], [-h, 0.0], [0.0, -h]];
        assert!((quad_box_area(&q, 0.0, 10.0, -10.0, 10.0) - 0.5).abs() < 1e-15);
        // The quadrant x, y >= 0: a quarter.
        assert!((quad_box_area(&q, 0.0, 10.0, 0.0, 10.0) - 0.25).abs() < 1e-15);
        // Disjoint.
        assert_eq!(quad_box_area(&q, 1.0, 2.0, 0.0, 1.0), 0.0);
        // An axis-aligned square clipped by an offset box: 0.3 x 0.6.
        let s = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert!((quad_box_area(&s, 0.7, 2.0, -1.0, 0.6) - 0.18).abs() < 1e-15);
    }

    #[test]
    fn disc_areas_match_closed_forms() {
        let r = 1.3;
        // A square containing the disc: pi r^2.
        let big = [[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0], [-2.0, 2.0]];
        assert!(
            (polygon_disc_area(&big, [0.1, -0.2], r) - std::f64::consts::PI * r * r).abs() < 1e-12
        );
        // A half-plane x >= 0 through the centre (large rectangle): half the disc.
        let half = [[0.0, -5.0], [5.0, -5.0], [5.0, 5.0], [0.0, 5.0]];
        assert!(
            (polygon_disc_area(&half, [0.0, 0.0], r) - 0.5 * std::f64::consts::PI * r * r).abs()
                < 1e-12
        );
        // A circular segment: x >= d cuts area r^2 acos(d/r) - d sqrt(r^2 - d^2).
        let d = 0.4;
        let seg = [[d, -5.0], [5.0, -5.0], [5.0, 5.0], [d, 5.0]];
        let want = r * r * (d / r).acos() - d * (r * r - d * d).sqrt();
        assert!((polygon_disc_area(&seg, [0.0, 0.0], r) - want).abs() < 1e-12);
        // A small square inside: its own area.
        let small = [[0.1, 0.1], [0.3, 0.1], [0.3, 0.3], [0.1, 0.3]];
        assert!((polygon_disc_area(&small, [0.0, 0.0], r) - 0.04).abs() < 1e-15);
    }

    #[test]
    fn concave_polygon_clipped_by_a_quad() {
        // An L shape (area 3) and the square [0.5, 1.5]^2: overlap 0.75 (one quarter is the
        // notch).
        let l = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]];
        let q = [[0.5, 0.5], [1.5, 0.5], [1.5, 1.5], [0.5, 1.5]];
        let (mut a, mut b) = (Vec::new(), Vec::new());
        assert!((polygon_quad_area(&l, &q, &mut a, &mut b) - 0.75).abs() < 1e-15);
        // Clockwise quad, same answer.
        let qr = [q[3], q[2], q[1], q[0]];
        assert!((polygon_quad_area(&l, &qr, &mut a, &mut b) - 0.75).abs() < 1e-15);
        assert!(point_in_polygon(&l, [0.5, 1.5]));
        assert!(!point_in_polygon(&l, [1.5, 1.5]));
    }
}
