//! The ground texture: a periodic procedural image with its mipmaps.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::scene::GroundTexture;

/// Texels per texture period at full resolution (a power of two).
const N: usize = 256;

/// A mipmapped, periodic ground texture.
#[derive(Debug, Clone)]
pub struct Texture {
    /// World size of one period, m.
    pub period: f32,
    levels: Vec<Vec<[u8; 3]>>,
}

/// `floor(v)` as an integer without a libm call (exact for |v| < 2^31).
#[inline(always)]
pub(crate) fn floor_i32(v: f32) -> i32 {
    let i = v as i32;
    i - (v < i as f32) as i32
}

fn smooth(t: f32) -> f32 {
    t * t * (3.0 - 2.0 * t)
}

/// Periodic value noise on an `n x n` lattice, sampled on the `N x N` texel grid.
fn value_noise(rng: &mut ChaCha8Rng, lattice: usize) -> Vec<f32> {
    let grid: Vec<f32> = (0..lattice * lattice)
        .map(|_| rng.random::<f32>())
        .collect();
    let mut out = vec![0.0; N * N];
    let scale = lattice as f32 / N as f32;
    for y in 0..N {
        for x in 0..N {
            let (fx, fy) = (x as f32 * scale, y as f32 * scale);
            let (ix, iy) = (fx as usize, fy as usize);
            let (tx, ty) = (smooth(fx - ix as f32), smooth(fy - iy as f32));
            let g = |i: usize, j: usize| grid[(j % lattice) * lattice + (i % lattice)];
            let top = g(ix, iy) * (1.0 - tx) + g(ix + 1, iy) * tx;
            let bottom = g(ix, iy + 1) * (1.0 - tx) + g(ix + 1, iy + 1) * tx;
            out[y * N + x] = top * (1.0 - ty) + bottom * ty;
        }
    }
    out
}

fn lerp(a: [u8; 3], b: [u8; 3], t: f32) -> [f32; 3] {
    let t = t.clamp(0.0, 1.0);
    [0, 1, 2].map(|i| a[i] as f32 * (1.0 - t) + b[i] as f32 * t)
}

impl Texture {
    /// Builds the texture and its mipmaps (deterministic for a given description).
    pub fn new(desc: &GroundTexture) -> Self {
        let (period, base) = match *desc {
            GroundTexture::Grass { seed } => {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let coarse = value_noise(&mut rng, 8);
                let mid = value_noise(&mut rng, 32);
                let patches = value_noise(&mut rng, 12);
                let mut img = Vec::with_capacity(N * N);
                for i in 0..N * N {
                    let g = 0.6 * coarse[i] + 0.4 * mid[i];
                    let mut c = lerp([52, 96, 36], [104, 148, 60], g);
                    let soil = ((patches[i] - 0.62) * 6.0).clamp(0.0, 1.0);
                    let brown = lerp([52, 96, 36], [124, 102, 66], 1.0);
                    for k in 0..3 {
                        c[k] = c[k] * (1.0 - soil) + brown[k] * soil;
                    }
                    // Blade-scale grain.
                    let grain = (rng.random::<f32>() - 0.5) * 36.0;
                    img.push(c.map(|v| (v + grain).clamp(0.0, 255.0) as u8));
                }
                (8.0, img)
            }
            GroundTexture::Tiles { size, a, b } => {
                let img = (0..N * N)
                    .map(|i| {
                        if ((i % N) < N / 2) ^ ((i / N) < N / 2) {
                            a
                        } else {
                            b
                        }
                    })
                    .collect();
                (2.0 * size.abs().max(1e-3), img)
            }
        };
        let mut levels = vec![base];
        let mut n = N;
        while n > 1 {
            let prev = &levels[levels.len() - 1];
            let m = n / 2;
            let mut next = Vec::with_capacity(m * m);
            for y in 0..m {
                for x in 0..m {
                    let mut acc = [0u32; 3];
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let p = prev[(2 * y + dy) * n + 2 * x + dx];
                        for k in 0..3 {
                            acc[k] += p[k] as u32;
                        }
                    }
                    next.push(acc.map(|v| ((v + 2) / 4) as u8));
                }
            }
            levels.push(next);
            n = m;
        }
        Self { period, levels }
    }

    /// Number of mip levels.
    pub fn levels(&self) -> usize {
        self.levels.len()
    }

    /// World size of one texel at full resolution, m.
    pub fn texel_size(&self) -> f32 {
        self.period / N as f32
    }

    /// The mip level whose texels are about `footprint` metres wide.
    #[inline]
    pub fn level_for(&self, footprint: f32) -> usize {
        let ratio = footprint / self.texel_size();
        if ratio <= 1.0 {
            0
        } else {
            (ratio.log2() as usize).min(self.levels.len() - 1)
        }
    }

    /// The texels of one level, row-major.
    pub fn level(&self, level: usize) -> &[[u8; 3]] {
        &self.levels[level]
    }

    /// Edge length of a level, texels.
    #[inline]
    pub fn size(&self, level: usize) -> usize {
        N >> level
    }

    /// The index in a level of edge `n` of the texel at world `(x, y)`.
    #[inline(always)]
    pub fn index(&self, x: f32, y: f32, n: usize) -> usize {
        let s = n as f32 / self.period;
        let mask = (n - 1) as i32;
        let i = floor_i32(x * s) & mask;
        let j = floor_i32(y * s) & mask;
        (j as usize) * n + i as usize
    }

    /// Nearest-texel lookup at world `(x, y)` on `level`.
    #[inline]
    pub fn sample(&self, x: f32, y: f32, level: usize) -> [u8; 3] {
        let n = N >> level;
        let s = n as f32 / self.period;
        let mask = (n - 1) as i32;
        let i = floor_i32(x * s) & mask;
        let j = floor_i32(y * s) & mask;
        self.levels[level][(j as usize) * n + i as usize]
    }
}
