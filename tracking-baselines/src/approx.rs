//! Branch-free elementary functions for the trackers' vectorised loops: plain f32
//! arithmetic and bit manipulation, so that LLVM vectorises any loop that calls them and
//! every instruction set gives the same bits (no fused multiply-adds are asked for).

/// `e^-a` for `a >= 0`, branch-free so that loops over it vectorise: range reduction to
/// `2^n e^r` (|r| <= ln2 / 2) with a degree-7 Taylor polynomial (relative error below
/// 1e-8 before rounding). `a` is clamped to 30, where `1 + e^-a` is 1 in f32 anyway; the
/// clamp keeps every intermediate a normal number (subnormals are slow).
#[inline(always)]
pub(crate) fn exp_neg(a: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    // 1.5 * 2^23: adding it rounds to an integer held in the low mantissa bits.
    const MAGIC: f32 = 12_582_912.0;
    // ln 2 split in two (Cody and Waite) so that `x - n ln2` is exact enough.
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    let x = -a.min(30.0);
    let shifted = x * LOG2E + MAGIC;
    let n = shifted - MAGIC;
    let u = (x - n * LN2_HI) - n * LN2_LO;
    let p = 1.0
        + u * (1.0
            + u * (0.5
                + u * (1.0 / 6.0
                    + u * (1.0 / 24.0 + u * (1.0 / 120.0 + u * (1.0 / 720.0 + u / 5040.0))))));
    let ni = shifted.to_bits().wrapping_sub(MAGIC.to_bits()) as i32;
    p * f32::from_bits(((ni + 127) as u32) << 23)
}

/// `ln x` for positive normal `x`, branch-free: `x = 2^e m` with `m` in `[sqrt(1/2),
/// sqrt(2))`, `ln m = 2 atanh(z)`, `z = (m - 1) / (m + 1)` (|z| < 0.172) by its odd series to
/// the 9th power (error below 1e-9 before rounding).
#[inline(always)]
pub(crate) fn ln_pos(x: f32) -> f32 {
    let bits = x.to_bits();
    let mut e = ((bits >> 23) & 0xff) as i32 - 127;
    let mut m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    let big = m > std::f32::consts::SQRT_2;
    m = if big { 0.5 * m } else { m };
    e += big as i32;
    let z = (m - 1.0) / (m + 1.0);
    let z2 = z * z;
    let series = 1.0 + z2 * (1.0 / 3.0 + z2 * (1.0 / 5.0 + z2 * (1.0 / 7.0 + z2 / 9.0)));
    e as f32 * std::f32::consts::LN_2 + 2.0 * z * series
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_neg_matches_the_function() {
        for k in 0..40000 {
            let a = k as f32 * 0.001;
            let exact = (-(a as f64)).exp();
            let got = exp_neg(a) as f64;
            if a <= 30.0 {
                assert!((got - exact).abs() <= 3e-7 * exact, "a = {a}");
            } else {
                assert!(got < 1e-13 && (1.0 + got as f32) == 1.0);
            }
        }
        assert!(exp_neg(f32::INFINITY) < 1e-13);
    }

    #[test]
    fn ln_pos_matches_the_function() {
        for k in -3000..3000 {
            let x = (k as f32 * 0.01).exp();
            let exact = (x as f64).ln();
            assert!(
                (ln_pos(x) as f64 - exact).abs() <= 2e-7 * (1.0 + exact.abs()),
                "x = {x}"
            );
        }
        assert_eq!(ln_pos(1.0), 0.0);
    }
}
