//! A fast, accurate `sin_cos` for the kinematic and dynamic recursions: one range reduction and
//! the two fdlibm minimax kernels, inlined (std's `sin_cos` makes two libm calls; six joints
//! paid about 100 ns for them in forward kinematics).

/// `(sin x, cos x)`, within about 1 ulp of the correctly rounded values for |x| < 1e5 (std's
/// functions beyond that, and for non-finite x).
#[inline]
#[allow(clippy::excessive_precision)] // fdlibm's literals, kept as published
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() >= 1e5 {
        return x.sin_cos();
    }
    // Cody-Waite reduction by pi/2 in three parts (fdlibm's pio2_1, pio2_2, pio2_3; the first
    // two have 33 significant bits, so k * part is exact for |k| < 2^20).
    const PIO2_1: f64 = 1.570_796_326_734_125_6;
    const PIO2_2: f64 = 6.077_100_506_303_965_98e-11;
    const PIO2_3: f64 = 2.022_266_248_711_166_46e-21;
    // Nearest integer by the 1.5 * 2^52 trick: f64::round is a libm call on baseline x86-64
    // (no SSE4.1), which cost as much as the rest. Exact for |y| < 2^51; ties go to even, which
    // is as good for the reduction.
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    let k = (x * std::f64::consts::FRAC_2_PI + SHIFT) - SHIFT;
    let r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
    let z = r * r;
    // fdlibm __kernel_sin and __kernel_cos on |r| <= pi/4.
    let s = r + r
        * z
        * (-1.666_666_666_666_663_2e-1
            + z * (8.333_333_333_322_489_5e-3
                + z * (-1.984_126_982_985_795e-4
                    + z * (2.755_731_370_707_006_8e-6
                        + z * (-2.505_076_025_340_686_3e-8 + z * 1.589_690_995_211_55e-10)))));
    let p = z
        * (4.166_666_666_666_660_2e-2
            + z * (-1.388_888_888_887_411e-3
                + z * (2.480_158_728_947_673e-5
                    + z * (-2.755_731_435_139_066_3e-7
                        + z * (2.087_572_321_298_175e-9 + z * -1.135_964_755_778_819_5e-11)))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let c = w + (((1.0 - w) - hz) + z * p);
    match (k as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}
