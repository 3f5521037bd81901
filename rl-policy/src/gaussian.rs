//! The diagonal Gaussian head: sampling (Eq. 9), clipping (Eq. 10), log-probability and
//! entropy.

use candle_core::{D, Tensor};

use crate::error::Result;

/// `ln(2 pi) / 2`.
const HALF_LN_2PI: f64 = 0.918_938_533_204_672_8;

/// Log-density of `x` under `N(mean, diag(exp(log_std))^2)`, summed over the action
/// dimensions: `(B, A)` to `(B)`.
pub fn log_prob(mean: &Tensor, log_std: &Tensor, x: &Tensor) -> Result<Tensor> {
    let z = x.sub(mean)?.broadcast_div(&log_std.exp()?)?;
    let per = ((z.sqr()? * -0.5)?.broadcast_sub(log_std)? - HALF_LN_2PI)?;
    Ok(per.sum(D::Minus1)?)
}

/// Entropy of the diagonal Gaussian, `sum_i (1/2 + ln(2 pi)/2 + log_std_i)`, the same for
/// every row of a batch of `b`: `(b)`.
pub fn entropy(log_std: &Tensor, b: usize) -> Result<Tensor> {
    let e = (log_std + (0.5 + HALF_LN_2PI))?.sum_all()?;
    Ok(e.broadcast_as(b)?.contiguous()?)
}

/// Clips each action to [-1, 1] (Eq. 10); NaN becomes 0 so that an environment never
/// receives it.
pub fn clip_action(x: f32) -> f32 {
    if x.is_nan() { 0.0 } else { x.clamp(-1.0, 1.0) }
}
