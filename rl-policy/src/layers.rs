//! The two trainable layer kinds of the network: [`Conv2d`] and [`Linear`], PyTorch's
//! weight layouts (`(out, in, kh, kw)` and `(out, in)`).

use candle_core::{Tensor, Var};

use crate::error::Result;

/// A 2-D convolution with bias.
#[derive(Debug, Clone)]
pub struct Conv2d {
    /// `(out, in, kh, kw)`.
    pub weight: Var,
    /// `(out)`.
    pub bias: Var,
    /// Zero padding on each side.
    pub padding: usize,
    /// Stride.
    pub stride: usize,
}

impl Conv2d {
    /// Convolves `x` (`(N, in, H, W)`).
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let y = x.conv2d(self.weight.as_tensor(), self.padding, self.stride, 1, 1)?;
        let out = self.bias.dims()[0];
        Ok(y.broadcast_add(&self.bias.as_tensor().reshape((1, out, 1, 1))?)?)
    }
}

/// A fully connected layer `y = x W^T + b`.
#[derive(Debug, Clone)]
pub struct Linear {
    /// `(out, in)`.
    pub weight: Var,
    /// `(out)`.
    pub bias: Var,
}

impl Linear {
    /// Applies the layer to `x` (`(N, in)`).
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        Ok(x.matmul(&self.weight.as_tensor().t()?)?
            .broadcast_add(self.bias.as_tensor())?)
    }

    /// A 1x1 convolution's weight `(out, in, 1, 1)` used as a linear layer on `(N, in)`.
    pub fn forward_1x1(&self, x: &Tensor) -> Result<Tensor> {
        let (out, inp) = (self.weight.dims()[0], self.weight.dims()[1]);
        Ok(
            x.matmul(&self.weight.as_tensor().reshape((out, inp))?.t()?)?
                .broadcast_add(self.bias.as_tensor())?,
        )
    }
}
