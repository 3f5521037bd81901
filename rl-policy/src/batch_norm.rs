//! [`BatchNorm2d`]: batch normalisation over `(N, H, W)` per channel, with running
//! statistics, PyTorch's semantics.

use std::sync::Mutex;

use candle_core::{D, Tensor, Var};

use crate::error::Result;

/// Which statistics batch normalisation uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BnMode {
    /// The running averages; nothing is updated (inference, rollouts).
    #[default]
    Eval,
    /// The batch's own mean and biased variance; the running averages are updated with
    /// momentum 0.1 and the unbiased variance (training).
    Train,
}

/// Batch normalisation of a `(N, C, H, W)` tensor (Conv1a's "BN" in Table A1).
#[derive(Debug)]
pub struct BatchNorm2d {
    /// Scale gamma, `(C)`.
    pub weight: Var,
    /// Shift beta, `(C)`.
    pub bias: Var,
    /// Running mean and variance, `(C)` each (buffers, not trained).
    pub(crate) running: Mutex<(Tensor, Tensor)>,
    /// Added to the variance: 1e-5 (PyTorch).
    pub eps: f64,
    /// Weight of the new batch in the running averages: 0.1 (PyTorch).
    pub momentum: f64,
}

impl BatchNorm2d {
    /// The running mean and variance.
    pub fn running_stats(&self) -> (Tensor, Tensor) {
        self.running.lock().expect("running-stat lock").clone()
    }

    /// Replaces the running mean and variance.
    pub fn set_running_stats(&self, mean: Tensor, var: Tensor) {
        *self.running.lock().expect("running-stat lock") = (mean, var);
    }

    /// Normalises `x` (`(N, C, H, W)`).
    pub fn forward(&self, x: &Tensor, mode: BnMode) -> Result<Tensor> {
        let c = self.weight.dims()[0];
        let shape = (1, c, 1, 1);
        let (mean, var) = match mode {
            BnMode::Eval => {
                let (m, v) = self.running_stats();
                (m.reshape(shape)?, v.reshape(shape)?)
            }
            BnMode::Train => {
                let (n, _, h, w) = x.dims4()?;
                let count = (n * h * w) as f64;
                // Per-channel mean over batch and space.
                let mean = x.mean_keepdim(D::Minus1)?.mean_keepdim(D::Minus2)?;
                let mean = mean.mean_keepdim(0)?;
                let centred = x.broadcast_sub(&mean)?;
                let var = centred
                    .sqr()?
                    .mean_keepdim(D::Minus1)?
                    .mean_keepdim(D::Minus2)?
                    .mean_keepdim(0)?;
                {
                    let mut run = self.running.lock().expect("running-stat lock");
                    let unbiased =
                        (var.detach().flatten_all()? * (count / (count - 1.0).max(1.0)))?;
                    let m = self.momentum;
                    let new_mean = ((&run.0 * (1.0 - m))? + (mean.detach().flatten_all()? * m)?)?;
                    let new_var = ((&run.1 * (1.0 - m))? + (unbiased * m)?)?;
                    *run = (new_mean, new_var);
                }
                (mean, var)
            }
        };
        let inv = (var + self.eps)?.sqrt()?.recip()?;
        let y = x.broadcast_sub(&mean)?.broadcast_mul(&inv)?;
        Ok(y.broadcast_mul(&self.weight.as_tensor().reshape(shape)?)?
            .broadcast_add(&self.bias.as_tensor().reshape(shape)?)?)
    }
}
