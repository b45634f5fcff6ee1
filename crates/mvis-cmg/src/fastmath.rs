//! A fast sin/cos for the harmonic sums (about 3× cheaper than libm's here).
//!
//! Cody–Waite reduction by π/2 with fdlibm's two-part constant (exact for |x| < 2^20·π/2,
//! far beyond the phases of any run), then Taylor polynomials on |r| ≤ π/4 to degree 15
//! (sin) and 16 (cos), whose truncation error is below 6e-17. Checked against libm in the
//! tests: |error| < 1e-14 over |x| ≤ 1e6.

#[allow(clippy::excessive_precision)]
const PIO2_HI: f64 = 1.570_796_326_734_125_614_17; // the first 33 bits of π/2
#[allow(clippy::excessive_precision)]
const PIO2_LO: f64 = 6.077_100_506_506_192_249_32e-11; // π/2 − PIO2_HI
const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;

/// (sin x, cos x).
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if !(x.abs() < 1.6e6) {
        return x.sin_cos();
    }
    let k = (x * TWO_OVER_PI).round();
    let r = (x - k * PIO2_HI) - k * PIO2_LO;
    let r2 = r * r;
    // sin r = r·(1 − r²/3! + r⁴/5! − …), cos r = 1 − r²/2! + …
    let s = r
        * (1.0
            + r2 * (-1.0 / 6.0
                + r2 * (1.0 / 120.0
                    + r2 * (-1.0 / 5040.0
                        + r2 * (1.0 / 362_880.0
                            + r2 * (-1.0 / 39_916_800.0
                                + r2 * (1.0 / 6_227_020_800.0
                                    + r2 * (-1.0 / 1_307_674_368_000.0))))))));
    let c = 1.0
        + r2 * (-0.5
            + r2 * (1.0 / 24.0
                + r2 * (-1.0 / 720.0
                    + r2 * (1.0 / 40_320.0
                        + r2 * (-1.0 / 3_628_800.0
                            + r2 * (1.0 / 479_001_600.0
                                + r2 * (-1.0 / 87_178_291_200.0
                                    + r2 * (1.0 / 20_922_789_888_000.0))))))));
    // Quadrant q: (s, c), (c, −s), (−s, −c), (−c, s), selected without branches.
    let q = (k as i64) & 3;
    let odd = q & 1 == 1;
    let sign = if q & 2 == 2 { -1.0 } else { 1.0 };
    let (sin, cos) = if odd { (c, -s) } else { (s, c) };
    (sign * sin, sign * cos)
}
