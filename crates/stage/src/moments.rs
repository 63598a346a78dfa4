//! Region moments: the raw moments `m_ij` and centred moments `mu_ij` up to order 3
//! (`i + j <= 3`) a region measurement carries, and the exact moments of a polygon.
//!
//! `m_ij = integral of u^i v^j over the region` [Chaumette 2004, eq. 1] (over pixel centres for
//! an image region); `mu_ij = integral of (u - u_g)^i (v - v_g)^j` with `u_g = m10 / m00`,
//! `v_g = m01 / m00`.

/// Raw moments `m_ij`, `i + j <= 3`, of a region or shape.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Moments {
    /// `m[i][j] = sum u^i v^j` for `i + j <= 3` (other entries are 0).
    pub m: [[f64; 4]; 4],
}

impl Moments {
    /// `m_ij` (0 when `i + j > 3`).
    #[inline]
    pub fn m(&self, i: usize, j: usize) -> f64 {
        if i + j <= 3 { self.m[i][j] } else { 0.0 }
    }

    /// The area `m00` (pixels).
    #[inline]
    pub fn area(&self) -> f64 {
        self.m[0][0]
    }

    /// The centroid `(m10 / m00, m01 / m00)`, or `None` for an empty region.
    pub fn centroid(&self) -> Option<(f64, f64)> {
        let a = self.m[0][0];
        (a != 0.0).then(|| (self.m[1][0] / a, self.m[0][1] / a))
    }

    /// Centred moments `mu_ij`, `i + j <= 3`, from the raw moments (binomial expansion; for
    /// order 2 and 3, e.g. `mu20 = m20 - u_g m10`, `mu30 = m30 - 3 u_g m20 + 2 u_g^2 m10`,
    /// `mu21 = m21 - 2 u_g m11 - v_g m20 + 2 u_g^2 m01`). All zero for an empty region.
    #[allow(clippy::needless_range_loop)] // index arithmetic of the binomial expansion
    pub fn central(&self) -> CentralMoments {
        let mut mu = [[0.0; 4]; 4];
        let Some((ug, vg)) = self.centroid() else { return CentralMoments { mu } };
        // mu_pq = sum_{a<=p} sum_{b<=q} C(p,a) C(q,b) (-ug)^(p-a) (-vg)^(q-b) m_ab
        for p in 0..4 {
            for q in 0..4 - p {
                let mut s = 0.0;
                for a in 0..=p {
                    for b in 0..=q {
                        s += binom(p, a)
                            * binom(q, b)
                            * (-ug).powi((p - a) as i32)
                            * (-vg).powi((q - b) as i32)
                            * self.m[a][b];
                    }
                }
                mu[p][q] = s;
            }
        }
        mu[1][0] = 0.0;
        mu[0][1] = 0.0;
        CentralMoments { mu }
    }

    /// The sum of two regions' moments.
    pub fn add(&self, other: &Moments) -> Moments {
        let mut m = self.m;
        for (row, orow) in m.iter_mut().zip(&other.m) {
            for (x, y) in row.iter_mut().zip(orow) {
                *x += y;
            }
        }
        Moments { m }
    }
}

/// Centred moments `mu_ij`, `i + j <= 3`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CentralMoments {
    /// `mu[i][j]` for `i + j <= 3` (`mu10 = mu01 = 0`; other entries 0).
    pub mu: [[f64; 4]; 4],
}

impl CentralMoments {
    /// `mu_ij` (0 when `i + j > 3`).
    #[inline]
    pub fn mu(&self, i: usize, j: usize) -> f64 {
        if i + j <= 3 { self.mu[i][j] } else { 0.0 }
    }

    /// The orientation of the region's principal axis,
    /// `alpha = atan2(2 mu11, mu20 - mu02) / 2` (radians, from the u axis towards v).
    pub fn orientation(&self) -> f64 {
        0.5 * (2.0 * self.mu[1][1]).atan2(self.mu[2][0] - self.mu[0][2])
    }
}

fn binom(n: usize, k: usize) -> f64 {
    const C: [[f64; 4]; 4] =
        [[1.0, 0.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0], [1.0, 2.0, 1.0, 0.0], [1.0, 3.0, 3.0, 1.0]];
    C[n][k]
}

/// The exact moments `m_ij`, `i + j <= 3`, of the polygon with these vertices (in order,
/// either orientation; simple, not self-intersecting), by Green's theorem (Steger 1996, "On the
/// calculation of arbitrary moments of polygons", eq. 8):
///
/// ```text
/// m_pq = 1 / ((p+q+2)(p+q+1) C(p+q, p)) * sum_k a_k sum_{i<=p} sum_{j<=q}
///        C(i+j, i) C(p+q-i-j, p-i) x_k^i x_{k+1}^(p-i) y_k^j y_{k+1}^(q-j),
/// a_k = x_k y_{k+1} - x_{k+1} y_k
/// ```
///
/// (the signs are made positive for a clockwise polygon). `m00` is the area.
pub fn polygon_moments(vertices: &[(f64, f64)]) -> Moments {
    let n = vertices.len();
    let mut m = Moments::default();
    if n < 3 {
        return m;
    }
    let binom_n = |n: usize, k: usize| -> f64 {
        // n <= 3 here
        const C: [[f64; 4]; 4] = [
            [1.0, 0.0, 0.0, 0.0],
            [1.0, 1.0, 0.0, 0.0],
            [1.0, 2.0, 1.0, 0.0],
            [1.0, 3.0, 3.0, 1.0],
        ];
        C[n][k]
    };
    for p in 0..4 {
        for q in 0..4 - p {
            let mut s = 0.0;
            for k in 0..n {
                let (x0, y0) = vertices[k];
                let (x1, y1) = vertices[(k + 1) % n];
                let a = x0 * y1 - x1 * y0;
                let mut inner = 0.0;
                for i in 0..=p {
                    for j in 0..=q {
                        inner += binom_n(i + j, i)
                            * binom_n(p + q - i - j, p - i)
                            * x0.powi(i as i32)
                            * x1.powi((p - i) as i32)
                            * y0.powi(j as i32)
                            * y1.powi((q - j) as i32);
                    }
                }
                s += a * inner;
            }
            let d = ((p + q + 2) * (p + q + 1)) as f64 * binom_n(p + q, p);
            m.m[p][q] = s / d;
        }
    }
    if m.m[0][0] < 0.0 {
        for row in m.m.iter_mut() {
            for x in row.iter_mut() {
                *x = -*x;
            }
        }
    }
    m
}
