//! [`Effects`]: what a real camera adds to the rendered image — exposure, sensor noise and
//! motion blur at the vehicle's body rates. Applied to the RGB only (mask and depth stay
//! the ground truth).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::frame::Frame;

/// Camera effects, each off at its default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Effects {
    /// Exposure gain range: each episode draws one gain uniform in `[low, high]` that
    /// multiplies every channel (`[1, 1]`: none).
    pub exposure: [f32; 2],
    /// Standard deviation of the per-pixel, per-channel sensor noise, 8-bit levels (a
    /// zero-mean triangular distribution; 0: none).
    pub noise_std: f32,
    /// Shutter time, s: the image is smeared along the motion the body rates cause during
    /// it (`rate * shutter * focal` pixels; 0: none).
    pub shutter: f32,
}

impl Default for Effects {
    fn default() -> Self {
        Self {
            exposure: [1.0, 1.0],
            noise_std: 0.0,
            shutter: 0.0,
        }
    }
}

/// The longest blur, pixels (a rate that would smear further is clamped).
pub const MAX_BLUR: f32 = 16.0;

impl Effects {
    /// Checks the settings; errors name the key.
    pub fn validate(&self) -> Result<()> {
        let [lo, hi] = self.exposure;
        if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo <= hi && hi <= 16.0) {
            return Err(Error::Invalid {
                name: "effects.exposure",
                reason: format!("need 0 < low <= high <= 16, got [{lo}, {hi}]"),
            });
        }
        if !(self.noise_std.is_finite() && (0.0..=64.0).contains(&self.noise_std)) {
            return Err(Error::Invalid {
                name: "effects.noise_std",
                reason: format!("must be in [0, 64] levels, got {}", self.noise_std),
            });
        }
        if !(self.shutter.is_finite() && (0.0..=0.1).contains(&self.shutter)) {
            return Err(Error::Invalid {
                name: "effects.shutter",
                reason: format!("must be in [0, 0.1] s, got {}", self.shutter),
            });
        }
        Ok(())
    }

    /// Whether any effect is on.
    pub fn any(&self) -> bool {
        self.exposure != [1.0, 1.0] || self.noise_std > 0.0 || self.shutter > 0.0
    }

    /// The episode's exposure gain from a uniform draw `u` in [0, 1).
    pub fn gain(&self, u: f32) -> f32 {
        let [lo, hi] = self.exposure;
        lo + (hi - lo) * u
    }

    /// The blur vector, pixels, for camera-frame angular rates `(rate_x, rate_y)` about the
    /// image's vertical and horizontal axes (rad/s) and focal length `focal` (pixels).
    pub fn blur(&self, rate_x: f32, rate_y: f32, focal: f32) -> [f32; 2] {
        let k = self.shutter * focal;
        [rate_x * k, rate_y * k].map(|b| b.clamp(-MAX_BLUR, MAX_BLUR))
    }

    /// Applies the effects to `frame.rgb`: motion blur by `blur` pixels (`dx`, `dy`), then
    /// the exposure `gain`, then noise from the generator state `noise_seed` (one seed per
    /// frame gives the same image every time). `scratch` is reused between calls.
    pub fn apply(
        &self,
        frame: &mut Frame,
        gain: f32,
        blur: [f32; 2],
        noise_seed: u64,
        scratch: &mut Vec<u8>,
    ) {
        let (w, h) = (frame.width as usize, frame.height as usize);
        let len = blur[0].abs().max(blur[1].abs());
        if self.shutter > 0.0 && len >= 1.0 {
            // A box filter along the motion: the mean of `taps` samples from the pixel back
            // along the blur vector (nearest pixel, clamped at the border).
            scratch.clear();
            scratch.extend_from_slice(&frame.rgb);
            let taps = len.ceil() as usize + 1;
            let (sx, sy) = (blur[0] / (taps - 1) as f32, blur[1] / (taps - 1) as f32);
            for j in 0..h {
                for i in 0..w {
                    let mut acc = [0u32; 3];
                    for t in 0..taps {
                        let x = (i as f32 - sx * t as f32)
                            .round()
                            .clamp(0.0, (w - 1) as f32);
                        let y = (j as f32 - sy * t as f32)
                            .round()
                            .clamp(0.0, (h - 1) as f32);
                        let k = 3 * (y as usize * w + x as usize);
                        for (a, &c) in acc.iter_mut().zip(&scratch[k..k + 3]) {
                            *a += c as u32;
                        }
                    }
                    let k = 3 * (j * w + i);
                    for (o, a) in frame.rgb[k..k + 3].iter_mut().zip(acc) {
                        *o = ((a + taps as u32 / 2) / taps as u32) as u8;
                    }
                }
            }
        }
        let noisy = self.noise_std > 0.0;
        if gain == 1.0 && !noisy {
            return;
        }
        // Triangular noise: the sum of two uniforms on [-1, 1) has standard deviation
        // sqrt(2/3); scale to `noise_std`.
        let scale = self.noise_std / (2.0f32 / 3.0).sqrt() / 128.0;
        let mut state = noise_seed | 1;
        for px in frame.rgb.chunks_exact_mut(3) {
            let r = if noisy { xorshift(&mut state) } else { 0 };
            for (c, v) in px.iter_mut().enumerate() {
                let mut x = *v as f32 * gain;
                if noisy {
                    let a = ((r >> (16 * c)) & 0xff) as f32 - 127.5;
                    let b = ((r >> (16 * c + 8)) & 0xff) as f32 - 127.5;
                    x += (a + b) * scale;
                }
                *v = x.round().clamp(0.0, 255.0) as u8;
            }
        }
    }
}

/// xorshift64*: a fast generator for per-pixel noise (not for anything that needs quality).
#[inline]
fn xorshift(s: &mut u64) -> u64 {
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    s.wrapping_mul(0x2545_f491_4f6c_dd1d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn frame(seed: u8) -> Frame {
        let mut f = Frame::new(16, 12);
        for (k, v) in f.rgb.iter_mut().enumerate() {
            *v = (k as u8).wrapping_mul(37).wrapping_add(seed);
        }
        f
    }

    proptest! {
        #[test]
        fn effects_are_deterministic_and_leave_labels_alone(
            gain in 0.2f32..3.0,
            noise in 0.0f32..20.0,
            shutter in 0.0f32..0.05,
            rx in -3.0f32..3.0,
            ry in -3.0f32..3.0,
            seed in any::<u64>(),
        ) {
            let e = Effects { exposure: [gain, gain], noise_std: noise, shutter };
            prop_assert!(e.validate().is_ok());
            let blur = e.blur(rx, ry, 55.0);
            prop_assert!(blur.iter().all(|b| b.abs() <= MAX_BLUR));
            let (mut a, mut b) = (frame(3), frame(3));
            let mut s = Vec::new();
            e.apply(&mut a, gain, blur, seed, &mut s);
            e.apply(&mut b, gain, blur, seed, &mut s);
            prop_assert_eq!(&a.rgb, &b.rgb);
            prop_assert_eq!(&a.mask, &frame(3).mask);
            prop_assert_eq!(&a.depth, &frame(3).depth);
        }

        #[test]
        fn noise_has_about_the_configured_spread(std in 2.0f32..20.0, seed in any::<u64>()) {
            let e = Effects { noise_std: std, ..Effects::default() };
            let mut f = Frame::new(64, 64);
            f.rgb.fill(128);
            e.apply(&mut f, 1.0, [0.0, 0.0], seed, &mut Vec::new());
            let n = f.rgb.len() as f32;
            let mean = f.rgb.iter().map(|&v| v as f32).sum::<f32>() / n;
            let var = f.rgb.iter().map(|&v| (v as f32 - mean).powi(2)).sum::<f32>() / n;
            // Zero mean to within five standard errors.
            prop_assert!((mean - 128.0).abs() < 5.0 * std / n.sqrt() + 0.05, "mean {mean}");
            prop_assert!((var.sqrt() / std - 1.0).abs() < 0.1, "std {} for {std}", var.sqrt());
        }
    }

    #[test]
    fn defaults_change_nothing_and_bad_values_are_errors() {
        let e = Effects::default();
        assert!(!e.any());
        let mut f = frame(9);
        e.apply(&mut f, 1.0, e.blur(2.0, 1.0, 55.0), 7, &mut Vec::new());
        assert_eq!(f, frame(9));
        for bad in [
            Effects {
                exposure: [f32::NAN, 1.0],
                ..e
            },
            Effects {
                exposure: [2.0, 1.0],
                ..e
            },
            Effects {
                noise_std: -1.0,
                ..e
            },
            Effects {
                shutter: f32::INFINITY,
                ..e
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }

    #[test]
    fn blur_smears_an_edge_along_the_motion() {
        let mut f = Frame::new(16, 4);
        for j in 0..4 {
            for i in 8..16 {
                f.rgb[3 * (j * 16 + i)..3 * (j * 16 + i) + 3].fill(240);
            }
        }
        let e = Effects {
            shutter: 0.02,
            ..Effects::default()
        };
        let blur = e.blur(4.0, 0.0, 50.0); // 4 px to the right
        assert_eq!(blur, [4.0, 0.0]);
        e.apply(&mut f, 1.0, blur, 1, &mut Vec::new());
        let row: Vec<u8> = (0..16).map(|i| f.rgb[3 * i]).collect();
        // Left of the edge stays dark, far right stays bright, the edge ramps over 4 px.
        assert_eq!(row[7], 0);
        assert_eq!(row[15], 240);
        assert!(row[9] > 0 && row[9] < 240, "{row:?}");
        assert!(row.windows(2).all(|w| w[0] <= w[1]), "{row:?}");
    }
}
