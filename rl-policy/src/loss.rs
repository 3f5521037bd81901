//! Loss terms shared by the training code of this crate and of `ppo-aux`.

use candle_core::Tensor;

use crate::error::Result;

/// Element-wise binary cross-entropy of `sigmoid(logits)` against `targets` (the
/// segmentation term of Eq. 14 before its means), in the stable form
/// `max(x, 0) - x t + ln(1 + exp(-|x|))`.
pub fn bce_with_logits(logits: &Tensor, targets: &Tensor) -> Result<Tensor> {
    let relu = logits.relu()?;
    let soft = (logits.abs()?.neg()?.exp()? + 1.0)?.log()?;
    Ok(((relu - logits.mul(targets)?)? + soft)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    #[test]
    fn matches_the_textbook_formula() {
        let d = Device::Cpu;
        let x = [-30.0f32, -2.0, -0.1, 0.0, 0.7, 3.0, 40.0];
        let t = [0.0f32, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0];
        let got: Vec<f32> = bce_with_logits(
            &Tensor::new(&x[..], &d).unwrap(),
            &Tensor::new(&t[..], &d).unwrap(),
        )
        .unwrap()
        .to_vec1()
        .unwrap();
        for i in 0..x.len() {
            let p = 1.0 / (1.0 + (-(x[i] as f64)).exp());
            let want = -(t[i] as f64 * p.max(1e-300).ln()
                + (1.0 - t[i] as f64) * (1.0 - p).max(1e-300).ln());
            assert!(
                (got[i] as f64 - want).abs() < 1e-5 * (1.0 + want),
                "{i}: {} vs {want}",
                got[i]
            );
        }
    }
}
