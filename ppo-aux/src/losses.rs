//! The loss terms of Eq. 20 and the diagnostics CleanRL logs, as small functions.

use candle_core::Tensor;

use crate::error::Result;

/// Clipped surrogate of Eq. 5, as a loss to minimise:
/// `mean(max(-A r, -A clip(r, 1 - eps, 1 + eps)))` with `r = exp(logp_new - logp_old)`.
pub fn clipped_surrogate(
    new_log_prob: &Tensor,
    old_log_prob: &Tensor,
    advantages: &Tensor,
    clip: f64,
) -> Result<Tensor> {
    let ratio = (new_log_prob - old_log_prob)?.exp()?;
    let l1 = (advantages.neg()? * &ratio)?;
    let l2 = (advantages.neg()? * ratio.clamp(1.0 - clip, 1.0 + clip)?)?;
    Ok(l1.maximum(&l2)?.mean_all()?)
}

/// Value loss `0.5 mean((V - R)^2)`, or CleanRL's clipped form
/// `0.5 mean(max((V - R)^2, (V_old + clip(V - V_old, -eps, eps) - R)^2))`.
pub fn value_loss(
    new_values: &Tensor,
    old_values: &Tensor,
    returns: &Tensor,
    clip: Option<f64>,
) -> Result<Tensor> {
    let unclipped = (new_values - returns)?.sqr()?;
    let l = match clip {
        None => unclipped,
        Some(eps) => {
            let v = (old_values + (new_values - old_values)?.clamp(-eps, eps)?)?;
            unclipped.maximum(&(v - returns)?.sqr()?)?
        }
    };
    Ok((l.mean_all()? * 0.5)?)
}

/// Segmentation loss of Eq. 14: per frame the mean binary cross-entropy of
/// `sigmoid(Z)` against the mask over its pixels, summed over the frames, averaged over
/// the batch. `logits` and `masks` are `(B, frames, H, W)`.
pub fn segmentation_loss(logits: &Tensor, masks: &Tensor) -> Result<Tensor> {
    // Every frame has the same pixel count, so the sum over frames of the per-frame means
    // is `frames` times the mean over all pixels: one fused pass.
    let (_, frames, _, _) = logits.dims4()?;
    let mean = rl_policy::loss::bce_with_logits_mean(logits, masks)?;
    Ok((mean * frames as f64)?)
}

/// Motion-in-depth loss of Eq. 19: the mean over W's values of `(log m - w)^2`, the
/// one-channel label `(B, h, w)` broadcast over W's channels `(B, C, h, w)`.
pub fn motion_in_depth_loss(w: &Tensor, log_m: &Tensor) -> Result<Tensor> {
    let (b, _, h, ww) = w.dims4()?;
    let m = log_m.reshape((b, 1, h, ww))?;
    Ok(w.broadcast_sub(&m)?.sqr()?.mean_all()?)
}

/// The channels of W that [`motion_in_depth_loss`] reads under `mode`: all of them, or
/// channel 0 alone as `(B, 1, h, w)`.
pub fn dep_channels(w: &Tensor, mode: crate::config::DepChannels) -> Result<Tensor> {
    Ok(match mode {
        crate::config::DepChannels::All => w.clone(),
        crate::config::DepChannels::First => w.narrow(1, 0, 1)?,
    })
}

/// CleanRL's approximate KL `mean((r - 1) - ln r)` and the old estimator `mean(-ln r)`,
/// from the log-ratios.
pub fn approx_kl(log_ratio: &[f32]) -> (f64, f64) {
    let n = log_ratio.len().max(1) as f64;
    let old = log_ratio.iter().map(|&l| -(l as f64)).sum::<f64>() / n;
    let new = log_ratio
        .iter()
        .map(|&l| ((l as f64).exp() - 1.0) - l as f64)
        .sum::<f64>()
        / n;
    (new, old)
}

/// Fraction of ratios outside `[1 - clip, 1 + clip]`.
pub fn clip_fraction(log_ratio: &[f32], clip: f64) -> f64 {
    let n = log_ratio.len().max(1) as f64;
    log_ratio
        .iter()
        .filter(|&&l| ((l as f64).exp() - 1.0).abs() > clip)
        .count() as f64
        / n
}

/// Explained variance `1 - Var(R - V) / Var(R)` (NaN when the returns are constant).
pub fn explained_variance(values: &[f32], returns: &[f32]) -> f64 {
    let n = returns.len() as f64;
    let mean = |x: &mut dyn Iterator<Item = f64>| x.sum::<f64>() / n;
    let mr = mean(&mut returns.iter().map(|&r| r as f64));
    let var_r = mean(&mut returns.iter().map(|&r| (r as f64 - mr).powi(2)));
    let md = mean(&mut returns.iter().zip(values).map(|(&r, &v)| (r - v) as f64));
    let var_d = mean(
        &mut returns
            .iter()
            .zip(values)
            .map(|(&r, &v)| ((r - v) as f64 - md).powi(2)),
    );
    if var_r == 0.0 {
        f64::NAN
    } else {
        1.0 - var_d / var_r
    }
}

/// Normalises advantages to zero mean and unit standard deviation (unbiased, + 1e-8).
pub fn normalise(adv: &[f32]) -> Vec<f32> {
    let n = adv.len() as f64;
    let mean = adv.iter().map(|&a| a as f64).sum::<f64>() / n;
    let var = adv.iter().map(|&a| (a as f64 - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    let sd = var.sqrt() + 1e-8;
    adv.iter()
        .map(|&a| ((a as f64 - mean) / sd) as f32)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    fn t(v: &[f32]) -> Tensor {
        Tensor::from_slice(v, v.len(), &Device::Cpu).unwrap()
    }
    fn s(x: &Tensor) -> f32 {
        x.to_scalar().unwrap()
    }

    #[test]
    fn surrogate_by_hand() {
        // ratios e^0.5 = 1.6487 (clipped to 1.2 for A > 0), e^-0.5 = 0.6065 (for A < 0 the
        // max picks the clipped 0.8 * 1 = 0.8 vs 0.6065: -A r = 0.6065, -A clip = 0.8).
        let new = t(&[0.5, -0.5]);
        let old = t(&[0.0, 0.0]);
        let adv = t(&[2.0, -1.0]);
        let l = s(&clipped_surrogate(&new, &old, &adv, 0.2).unwrap());
        let want = (-2.0 * 1.2 + 0.8) / 2.0;
        assert!((l - want).abs() < 1e-6, "{l} vs {want}");
    }

    #[test]
    fn value_loss_by_hand() {
        let v = t(&[1.0, 3.0]);
        let old = t(&[0.0, 2.9]);
        let r = t(&[0.0, 3.0]);
        assert!((s(&value_loss(&v, &old, &r, None).unwrap()) - 0.25).abs() < 1e-6);
        // Clipped: first value limited to 0.2 from old 0: (0.2 - 0)^2 = 0.04 < 1 so max is
        // still 1; second (3 - 3)^2 = 0 vs (3.0 - 3)^2 = 0.
        assert!((s(&value_loss(&v, &old, &r, Some(0.2)).unwrap()) - 0.25).abs() < 1e-6);
        // A case where clipping raises the loss: old 5, new 0.1, return 0.
        let l = value_loss(&t(&[0.1]), &t(&[5.0]), &t(&[0.0]), Some(0.2)).unwrap();
        assert!((s(&l) - 0.5 * 4.8f32.powi(2)).abs() < 1e-4);
    }

    #[test]
    fn segmentation_loss_by_hand() {
        // One sample, two frames of 1x2 pixels; logits 0 give ln 2 per pixel whatever the
        // mask: sum over 2 frames = 2 ln 2.
        let z = Tensor::zeros((1, 2, 1, 2), candle_core::DType::F32, &Device::Cpu).unwrap();
        let m = Tensor::from_slice(&[1f32, 0., 0., 1.], (1, 2, 1, 2), &Device::Cpu).unwrap();
        assert!((s(&segmentation_loss(&z, &m).unwrap()) - 2.0 * 2f32.ln()).abs() < 1e-6);
        // Logit 2 on a positive pixel: ln(1 + e^-2).
        let z = Tensor::from_slice(&[2f32], (1, 1, 1, 1), &Device::Cpu).unwrap();
        let m = Tensor::from_slice(&[1f32], (1, 1, 1, 1), &Device::Cpu).unwrap();
        assert!((s(&segmentation_loss(&z, &m).unwrap()) - (1.0 + (-2f32).exp()).ln()).abs() < 1e-6);
    }

    #[test]
    fn motion_in_depth_loss_by_hand() {
        let w = Tensor::from_slice(&[0.5f32, 0.0, 0.1, 0.2], (1, 2, 1, 2), &Device::Cpu).unwrap();
        let m = Tensor::from_slice(&[0.5f32, 0.2], (1, 1, 2), &Device::Cpu).unwrap();
        // (0, 0.2^2, 0.4^2, 0) / 4
        let want = (0.04 + 0.16) / 4.0;
        assert!((s(&motion_in_depth_loss(&w, &m).unwrap()) - want).abs() < 1e-6);
    }

    #[test]
    fn kl_clipfrac_and_explained_variance_by_hand() {
        let lr = [0.0f32, 0.1f32.ln() + 0.0, 0.3];
        let (new, old) = approx_kl(&lr);
        let want_old = -(lr.iter().map(|&x| x as f64).sum::<f64>()) / 3.0;
        let want_new = lr
            .iter()
            .map(|&x| ((x as f64).exp() - 1.0) - x as f64)
            .sum::<f64>()
            / 3.0;
        assert!((old - want_old).abs() < 1e-12 && (new - want_new).abs() < 1e-12);
        assert!(new >= 0.0);
        // ratios 1, 0.1, 1.35: two of three outside [0.8, 1.2].
        assert!((clip_fraction(&lr, 0.2) - 2.0 / 3.0).abs() < 1e-12);
        assert!((explained_variance(&[1.0, 2.0, 3.0], &[1.0, 2.0, 3.0]) - 1.0).abs() < 1e-12);
        // V = 0: Var(R - V) = Var(R): explained variance 0.
        assert!(explained_variance(&[0.0, 0.0, 0.0], &[1.0, 2.0, 3.0]).abs() < 1e-12);
        assert!(explained_variance(&[0.0; 2], &[1.0, 1.0]).is_nan());
        let n = normalise(&[1.0, 2.0, 3.0]);
        assert!((n[0] + 1.0).abs() < 1e-6 && n[1].abs() < 1e-6 && (n[2] - 1.0).abs() < 1e-6);
    }
}
