//! Conversion of `u8` frame stacks (the environment's layout) to the network's input.

use candle_core::{Device, Tensor};

use crate::error::{Error, Result};

/// Converts `batch` observations of `shape = (frames, channels, height, width)` (see
/// [`Actor::input_shape`](crate::Actor::input_shape)), each `frames x H x W x C` bytes (oldest frame first,
/// pixels row-major, channels interleaved: the `ppo-aux` `VecEnv` layout), to the
/// `(B, frames, C, H, W)` tensor in [0, 1] that [`TrackerNet::forward`](crate::TrackerNet::forward)
/// takes.
pub fn obs_to_tensor(
    obs: &[u8],
    batch: usize,
    shape: (usize, usize, usize, usize),
    device: &Device,
) -> Result<Tensor> {
    let (f, c, h, w) = shape;
    let per = f * h * w * c;
    if obs.len() != batch * per {
        return Err(Error::Shape {
            what: "observation bytes",
            expected: format!("{batch} x {per}"),
            got: obs.len().to_string(),
        });
    }
    let mut out = vec![0f32; obs.len()];
    for (o, src) in out.chunks_exact_mut(per).zip(obs.chunks_exact(per)) {
        write_obs_f32(o, src, shape);
    }
    Ok(Tensor::from_vec(out, (batch, f, c, h, w), device)?)
}

/// Converts one observation (`frames x H x W x C` bytes) into `dst` as
/// `frames x C x H x W` floats in [0, 1]. Both slices must have `frames * C * H * W`
/// elements.
pub fn write_obs_f32(dst: &mut [f32], src: &[u8], shape: (usize, usize, usize, usize)) {
    let (f, c, h, w) = shape;
    let plane = h * w;
    for fi in 0..f {
        let frame = &src[fi * plane * c..(fi + 1) * plane * c];
        let out = &mut dst[fi * plane * c..(fi + 1) * plane * c];
        for p in 0..plane {
            for ch in 0..c {
                out[ch * plane + p] = frame[p * c + ch] as f32 * (1.0 / 255.0);
            }
        }
    }
}
