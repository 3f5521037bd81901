//! Loss terms shared by the training code of this crate and of `ppo-aux`.

use candle_core::{CpuStorage, CustomOp2, DType, Layout, Shape, Storage, Tensor};
use rayon::prelude::*;

use crate::error::Result;
use crate::fast::{cpu_f32, fast_exp};

/// Element-wise binary cross-entropy of `sigmoid(logits)` against `targets` (the
/// segmentation term of Eq. 14 before its means), in the stable form
/// `max(x, 0) - x t + ln(1 + exp(-|x|))`.
pub fn bce_with_logits(logits: &Tensor, targets: &Tensor) -> Result<Tensor> {
    let relu = logits.relu()?;
    let soft = (logits.abs()?.neg()?.exp()? + 1.0)?.log()?;
    Ok(((relu - logits.mul(targets)?)? + soft)?)
}

/// The mean of [`bce_with_logits`] over every element, as one fused operation on the CPU:
/// one pass forward, one pass backward (`d/dx = (sigmoid(x) - t) / N`), where the
/// composed form makes about twenty passes over tensors of the logits' size. It is what
/// PyTorch's `binary_cross_entropy_with_logits` computes. The targets are labels: no
/// gradient flows to them. Off the CPU, or in another dtype than f32, it is the composed
/// form.
pub fn bce_with_logits_mean(logits: &Tensor, targets: &Tensor) -> Result<Tensor> {
    if logits.dims() != targets.dims() {
        return Err(crate::error::Error::Shape {
            what: "bce_with_logits_mean targets",
            expected: format!("the logits' shape {:?}", logits.dims()),
            got: format!("{:?}", targets.dims()),
        });
    }
    let fused = logits.device().is_cpu()
        && targets.device().is_cpu()
        && logits.dtype() == DType::F32
        && targets.dtype() == DType::F32
        && logits.elem_count() > 0;
    if !fused {
        return Ok(bce_with_logits(logits, targets)?.mean_all()?);
    }
    let (x, t) = (logits.contiguous()?, targets.contiguous()?);
    Ok(x.apply_op2(&t, BceMean)?)
}

/// Values per parallel chunk of the fused loss (fixed, so sums do not depend on the
/// number of threads).
const BCE_CHUNK: usize = 1 << 14;

/// `1 / (1 + exp(-x))`, vectorisable.
#[inline(always)]
fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + fast_exp(-x))
}

/// `ln(1 + exp(-|x|))`, vectorisable: with `e = exp(-|x|)` in (0, 1], `ln(1 + e) = 2
/// atanh(s)` for `s = e / (2 + e)` in (0, 1/3], whose odd series to `s^13` is within
/// 1e-8 relative.
#[inline(always)]
fn softplus_neg_abs(x: f32) -> f32 {
    let e = fast_exp(-x.abs());
    let s = e / (2.0 + e);
    let s2 = s * s;
    let p = 1.0 / 13.0;
    let p = p * s2 + 1.0 / 11.0;
    let p = p * s2 + 1.0 / 9.0;
    let p = p * s2 + 1.0 / 7.0;
    let p = p * s2 + 1.0 / 5.0;
    let p = p * s2 + 1.0 / 3.0;
    let p = p * s2 + 1.0;
    2.0 * s * p
}

/// `(logits, targets) -> mean loss` (a scalar), and its gradient with respect to the logits.
struct BceMean;

impl CustomOp2 for BceMean {
    fn name(&self) -> &'static str {
        "bce-with-logits-mean"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (x, t) = (
            cpu_f32(s1, l1, "bce_with_logits_mean: logits")?,
            cpu_f32(s2, l2, "bce_with_logits_mean: targets")?,
        );
        let sum: f64 = x
            .par_chunks(BCE_CHUNK)
            .zip(t.par_chunks(BCE_CHUNK))
            .map(|(x, t)| {
                // In f32 lanes per chunk (vectorised), the chunks summed in f64.
                let mut acc = [0f32; 8];
                let mut xs = x.chunks_exact(8);
                let mut ts = t.chunks_exact(8);
                for (x, t) in (&mut xs).zip(&mut ts) {
                    for l in 0..8 {
                        acc[l] += x[l].max(0.0) - x[l] * t[l] + softplus_neg_abs(x[l]);
                    }
                }
                let tail: f32 = xs
                    .remainder()
                    .iter()
                    .zip(ts.remainder())
                    .map(|(&x, &t)| x.max(0.0) - x * t + softplus_neg_abs(x))
                    .sum();
                acc.iter().map(|&v| v as f64).sum::<f64>() + tail as f64
            })
            .collect::<Vec<f64>>()
            .iter()
            .sum();
        let mean = (sum / x.len() as f64) as f32;
        Ok((CpuStorage::F32(vec![mean]), Shape::from(())))
    }

    fn bwd(
        &self,
        logits: &Tensor,
        targets: &Tensor,
        _res: &Tensor,
        grad_res: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>)> {
        let g = grad_res.to_dtype(DType::F32)?.to_scalar::<f32>()? / logits.elem_count() as f32;
        let (xs, xl) = logits.storage_and_layout();
        let (ts, tl) = targets.storage_and_layout();
        let (Storage::Cpu(xs), Storage::Cpu(ts)) = (&*xs, &*ts) else {
            candle_core::bail!("bce_with_logits_mean: CPU tensors expected");
        };
        let (x, t) = (
            cpu_f32(xs, xl, "bce_with_logits_mean: logits")?,
            cpu_f32(ts, tl, "bce_with_logits_mean: targets")?,
        );
        let mut dx = vec![0f32; x.len()];
        dx.par_chunks_mut(BCE_CHUNK)
            .zip(x.par_chunks(BCE_CHUNK).zip(t.par_chunks(BCE_CHUNK)))
            .for_each(|(d, (x, t))| {
                for ((d, &x), &t) in d.iter_mut().zip(x).zip(t) {
                    *d = g * (sigmoid(x) - t);
                }
            });
        let dx = Tensor::from_vec(dx, logits.shape(), logits.device())?;
        Ok((Some(dx), None))
    }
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

    /// Random logits (some far out in both tails) and 0/1 or soft targets.
    fn inputs(n: usize, seed: u64) -> (Vec<f32>, Vec<f32>) {
        let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let x = (0..n)
            .map(|i| match i % 7 {
                0 => (next() - 0.5) * 120.0,
                _ => (next() - 0.5) * 8.0,
            })
            .collect();
        let t = (0..n)
            .map(|i| {
                if i % 5 == 0 {
                    next()
                } else {
                    (next() > 0.7) as u8 as f32
                }
            })
            .collect();
        (x, t)
    }

    #[test]
    fn the_fused_mean_matches_the_composed_form_and_its_gradient() {
        let d = Device::Cpu;
        // Over several chunks, with a partial last one.
        for (n, seed) in [(1usize, 1u64), (37, 2), (3 * BCE_CHUNK + 11, 3)] {
            let (x, t) = inputs(n, seed);
            let xv = candle_core::Var::from_slice(&x, (n,), &d).unwrap();
            let tt = Tensor::from_slice(&t, (n,), &d).unwrap();
            let fused = bce_with_logits_mean(xv.as_tensor(), &tt).unwrap();
            let composed = bce_with_logits(xv.as_tensor(), &tt)
                .unwrap()
                .mean_all()
                .unwrap();
            let (a, b) = (
                fused.to_scalar::<f32>().unwrap(),
                composed.to_scalar::<f32>().unwrap(),
            );
            assert!((a - b).abs() <= 1e-5 * b.abs().max(1.0), "{n}: {a} vs {b}");
            let grad = |loss: Tensor| -> Vec<f32> {
                let g = (loss * 3.0).unwrap().backward().unwrap();
                g.get(&xv).unwrap().to_vec1().unwrap()
            };
            let (ga, gb) = (grad(fused), grad(composed));
            for i in 0..n {
                let tol = 1e-5 * gb[i].abs().max(3.0 / n as f32);
                assert!(
                    (ga[i] - gb[i]).abs() <= tol,
                    "{n} {i}: {} vs {}",
                    ga[i],
                    gb[i]
                );
            }
        }
    }

    #[test]
    fn the_fused_mean_takes_views_and_refuses_mismatched_shapes() {
        let d = Device::Cpu;
        let (x, t) = inputs(6 * 10, 4);
        let x = Tensor::from_slice(&x, (6, 10), &d).unwrap();
        let t = Tensor::from_slice(&t, (6, 10), &d).unwrap();
        // A strided view of the logits, as a packed network output gives them.
        let (xv, tv) = (x.narrow(1, 2, 5).unwrap(), t.narrow(1, 0, 5).unwrap());
        let a = bce_with_logits_mean(&xv, &tv)
            .unwrap()
            .to_scalar::<f32>()
            .unwrap();
        let b = bce_with_logits(&xv, &tv)
            .unwrap()
            .mean_all()
            .unwrap()
            .to_scalar::<f32>()
            .unwrap();
        assert!((a - b).abs() < 1e-6, "{a} vs {b}");
        assert!(matches!(
            bce_with_logits_mean(&x, &tv),
            Err(crate::error::Error::Shape { .. })
        ));
    }

    #[test]
    fn the_vectorised_softplus_is_within_a_few_ulp() {
        let mut worst = 0f64;
        let mut x = -90.0f32;
        while x < 90.0 {
            let want = (-(x.abs() as f64)).exp().ln_1p();
            let got = softplus_neg_abs(x) as f64;
            if x.abs() <= 80.0 {
                worst = worst.max((got - want).abs() / want);
            } else {
                // Beyond, exp saturates at exp(-87): what is left is below 1e-34.
                assert!((got - want).abs() < 1e-34, "{x}: {got:e} vs {want:e}");
            }
            x += 0.0173;
        }
        assert!(
            worst < 4.0 * f32::EPSILON as f64,
            "relative error {worst:e}"
        );
    }
}
