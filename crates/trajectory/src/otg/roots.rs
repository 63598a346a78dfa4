//! Real roots of polynomials of degree <= 4 on an interval, by derivative isolation: the roots
//! of p' split the interval into pieces on which p is monotone, and each sign change is refined
//! by a safeguarded Newton iteration (started at the regula-falsi point; bisection when Newton
//! leaves the bracket). Exact to the last bits and free of the cancellations of the closed-form
//! cubic and quartic formulas. Allocates nothing.

/// Evaluates `c[0] x^d + ... + c[d]` (highest degree first) and its derivative.
#[inline(always)]
fn eval_with_derivative<const N: usize>(c: &[f64; N], x: f64) -> (f64, f64) {
    let mut p = c[0];
    let mut dp = 0.0;
    for &ci in &c[1..] {
        dp = dp * x + p;
        p = p * x + ci;
    }
    (p, dp)
}

/// Evaluates the polynomial `c` (highest degree first) at `x`.
#[inline(always)]
fn eval<const N: usize>(c: &[f64; N], x: f64) -> f64 {
    let mut p = c[0];
    for &ci in &c[1..] {
        p = p * x + ci;
    }
    p
}

/// The root of `c` in `[lo, hi]` where `c(lo) = f_lo` and `c(hi) = f_hi` have opposite signs.
#[inline]
fn refine<const N: usize>(
    c: &[f64; N],
    mut lo: f64,
    mut hi: f64,
    mut f_lo: f64,
    mut f_hi: f64,
) -> f64 {
    let lo_negative = f_lo < 0.0;
    // absolute resolution for roots near zero
    let floor = 1e-9 * f64::EPSILON * (lo.abs() + hi.abs());
    // regula falsi start
    let mut x = lo - f_lo * (hi - lo) / (f_hi - f_lo);
    if !(x > lo && x < hi) {
        x = 0.5 * (lo + hi);
    }
    for _ in 0..100 {
        let (f, df) = eval_with_derivative(c, x);
        if f == 0.0 {
            return x;
        }
        if (f < 0.0) == lo_negative {
            lo = x;
            f_lo = f;
        } else {
            hi = x;
            f_hi = f;
        }
        let step = f / df;
        let newton = x - step;
        if newton > lo && newton < hi {
            if step.abs() <= 4.0 * f64::EPSILON * newton.abs() + floor {
                return newton;
            }
            x = newton;
        } else {
            // Newton left the bracket: a secant step on the bracket, else bisection
            let secant = lo - f_lo * (hi - lo) / (f_hi - f_lo);
            let mid = 0.5 * (lo + hi);
            x = if secant > lo && secant < hi && (secant - mid).abs() < 0.4 * (hi - lo) {
                secant
            } else {
                mid
            };
        }
        if hi - lo <= 2.0 * f64::EPSILON * lo.abs().max(hi.abs()) + floor {
            return x;
        }
    }
    x
}

/// Appends `x` to the sorted list unless it repeats the last root.
#[inline]
fn push(x: f64, out: &mut [f64; 4], count: &mut usize) {
    if (*count == 0 || (x - out[*count - 1]).abs() > 1e-14 * x.abs().max(1e-300)) && *count < 4 {
        out[*count] = x;
        *count += 1;
    }
}

/// Roots of `c` in `[lo, hi]` given its sorted critical points there.
#[inline]
fn walk<const N: usize>(c: &[f64; N], lo: f64, hi: f64, crit: &[f64], out: &mut [f64; 4]) -> usize {
    let scale = c.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let zero_tol = 1e-14 * scale;
    let mut count = 0;
    let mut a = lo;
    let mut fa = eval(c, a);
    if fa == 0.0 {
        push(a, out, &mut count);
    }
    for k in 0..=crit.len() {
        let b = if k < crit.len() { crit[k] } else { hi };
        let fb = eval(c, b);
        if fb == 0.0 {
            push(b, out, &mut count);
        } else if fa != 0.0 && (fa < 0.0) != (fb < 0.0) {
            push(refine(c, a, b, fa, fb), out, &mut count);
        } else if k < crit.len() && fb.abs() <= zero_tol {
            push(b, out, &mut count); // a double root at a critical point
        }
        a = b;
        fa = fb;
    }
    count
}

/// Real roots of `a x² + b x + c` in `[lo, hi]`, sorted.
#[inline]
fn quadratic_in(a: f64, b: f64, c: f64, lo: f64, hi: f64, out: &mut [f64; 4]) -> usize {
    let mut count = 0;
    if a == 0.0 {
        if b != 0.0 {
            let x = -c / b;
            if x >= lo && x <= hi {
                push(x, out, &mut count);
            }
        }
        return count;
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return 0;
    }
    let q = -0.5 * (b + if b >= 0.0 { disc.sqrt() } else { -disc.sqrt() });
    let (mut x1, mut x2) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
    if x1 > x2 {
        std::mem::swap(&mut x1, &mut x2);
    }
    for x in [x1, x2] {
        if x >= lo && x <= hi {
            push(x, out, &mut count);
        }
    }
    count
}

/// Real roots of the cubic `c` (highest degree first) in `[lo, hi]`, sorted.
#[inline]
fn cubic_in(c: &[f64; 4], lo: f64, hi: f64, out: &mut [f64; 4]) -> usize {
    if c[0] == 0.0 {
        return quadratic_in(c[1], c[2], c[3], lo, hi, out);
    }
    let mut crit = [0.0; 4];
    let n = quadratic_in(3.0 * c[0], 2.0 * c[1], c[2], lo, hi, &mut crit);
    walk(c, lo, hi, &crit[..n], out)
}

/// The real roots of `c` (degree `N - 1`, 1..=4, highest degree first) in `[lo, hi]`, written
/// sorted into `out`; returns how many. Double roots (a critical point where the value is zero
/// to rounding) count once.
pub(crate) fn roots_in<const N: usize>(
    c: &[f64; N],
    lo: f64,
    hi: f64,
    out: &mut [f64; 4],
) -> usize {
    if !(lo <= hi) {
        return 0;
    }
    match N {
        2 => quadratic_in(0.0, c[0], c[1], lo, hi, out),
        3 => quadratic_in(c[0], c[1], c[2], lo, hi, out),
        4 => cubic_in(&[c[0], c[1], c[2], c[3]], lo, hi, out),
        5 => {
            if c[0] == 0.0 {
                return cubic_in(&[c[1], c[2], c[3], c[4]], lo, hi, out);
            }
            let q = [c[0], c[1], c[2], c[3], c[4]];
            let mut crit = [0.0; 4];
            let n = cubic_in(&[4.0 * q[0], 3.0 * q[1], 2.0 * q[2], q[3]], lo, hi, &mut crit);
            walk(&q, lo, hi, &crit[..n], out)
        }
        _ => 0,
    }
}

/// The real roots of the quartic `c` in the union of two disjoint intervals `first` and `second`
/// (sorted, `first` below `second`): one derivative isolation serves both (the critical points
/// of the whole span are computed once).
pub(crate) fn quartic_roots_in_two(
    c: &[f64; 5],
    first: (f64, f64),
    second: (f64, f64),
    out: &mut [f64; 4],
) -> usize {
    if c[0] == 0.0 {
        let mut n = roots_in(&[c[1], c[2], c[3], c[4]], first.0, first.1, out);
        let mut more = [0.0; 4];
        let m = roots_in(&[c[1], c[2], c[3], c[4]], second.0, second.1, &mut more);
        for &x in &more[..m] {
            push(x, out, &mut n);
        }
        return n;
    }
    let (lo, hi) = (first.0.min(second.0), first.1.max(second.1));
    let mut crit = [0.0; 4];
    let n_crit = cubic_in(&[4.0 * c[0], 3.0 * c[1], 2.0 * c[2], c[3]], lo, hi, &mut crit);
    let mut count = 0;
    for (a, b) in [first, second] {
        if !(a <= b) {
            continue;
        }
        let inside: [f64; 4] = crit;
        let from = inside[..n_crit].partition_point(|x| *x <= a);
        let to = inside[..n_crit].partition_point(|x| *x < b);
        let mut part = [0.0; 4];
        let m = walk(c, a, b, &inside[from..to.max(from)], &mut part);
        for &x in &part[..m] {
            push(x, out, &mut count);
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;

    fn roots<const N: usize>(c: &[f64; N], lo: f64, hi: f64) -> Vec<f64> {
        let mut out = [0.0; 4];
        let n = roots_in(c, lo, hi, &mut out);
        out[..n].to_vec()
    }

    #[test]
    fn quartic_with_four_roots() {
        // (x-1)(x-2)(x-3)(x+0.5) = x^4 - 5.5x^3 + 8x^2 - 0.5x - 3
        let c = [1.0, -5.5, 8.0, -0.5, -3.0];
        let r = roots(&c, -10.0, 10.0);
        assert_eq!(r.len(), 4);
        for (x, e) in r.iter().zip([-0.5, 1.0, 2.0, 3.0]) {
            assert!((x - e).abs() < 1e-14, "{x} vs {e}");
        }
        assert_eq!(roots(&c, 1.5, 2.5), vec![2.0]);
    }

    #[test]
    fn double_root_and_no_root() {
        // (x-1)^2 (x^2+1)
        let c = [1.0, -2.0, 2.0, -2.0, 1.0];
        let r = roots(&c, -3.0, 3.0);
        assert_eq!(r.len(), 1);
        assert!((r[0] - 1.0).abs() < 1e-7);
        assert!(roots(&[1.0, 0.0, 1.0], -5.0, 5.0).is_empty());
    }

    #[test]
    fn lower_degree_and_linear() {
        assert_eq!(roots(&[0.0, 0.0, 2.0, -1.0], -1.0, 1.0), vec![0.5]);
        let r = roots(&[1.0, 0.0, -2.0], 0.0, 2.0);
        assert!((r[0] - 2f64.sqrt()).abs() < 1e-15);
        let r = roots(&[1.0, -6.0, 11.0, -6.0], 0.0, 10.0);
        assert_eq!(r.len(), 3);
        for (x, e) in r.iter().zip([1.0, 2.0, 3.0]) {
            assert!((x - e).abs() < 1e-14);
        }
    }

    #[test]
    fn two_intervals_match_two_calls() {
        let c = [1.0, -5.5, 8.0, -0.5, -3.0];
        let mut out = [0.0; 4];
        let n = quartic_roots_in_two(&c, (-1.0, 0.0), (1.5, 4.0), &mut out);
        assert_eq!(&out[..n], &[-0.5, 2.0, 3.0]);
    }

    #[test]
    fn random_quartics_agree_with_their_factors() {
        let mut seed = 99u64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
        };
        for _ in 0..2000 {
            let mut r = [rnd(), rnd(), rnd(), rnd()];
            r.sort_by(f64::total_cmp);
            if r.windows(2).any(|w| w[1] - w[0] < 1e-3) {
                continue;
            }
            let s = 0.5 + rnd().abs();
            // s (x - r0)(x - r1)(x - r2)(x - r3)
            let e1 = r.iter().sum::<f64>();
            let e2 = r[0] * (r[1] + r[2] + r[3]) + r[1] * (r[2] + r[3]) + r[2] * r[3];
            let e3 =
                r[0] * r[1] * r[2] + r[0] * r[1] * r[3] + r[0] * r[2] * r[3] + r[1] * r[2] * r[3];
            let e4 = r[0] * r[1] * r[2] * r[3];
            let c = [s, -s * e1, s * e2, -s * e3, s * e4];
            let found = roots(&c, -3.0, 3.0);
            assert_eq!(found.len(), 4, "{r:?}: {found:?}");
            for (x, e) in found.iter().zip(r) {
                assert!((x - e).abs() < 1e-9, "{x} vs {e}");
            }
        }
    }
}
