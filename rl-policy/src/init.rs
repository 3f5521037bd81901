//! Seeded weight initialisation (candle's CPU RNG cannot be seeded, so every initial value
//! comes from a ChaCha8 stream seeded by the caller; the same seed gives the same network
//! bit for bit).

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// Orthogonal initialisation (Saxe et al. 2014), as CleanRL's `layer_init` does with
/// `torch.nn.init.orthogonal_`: a `rows x cols` matrix (row-major, `rows` = output units,
/// `cols` = fan-in) with orthonormal rows or columns, whichever are fewer, times `gain`.
pub fn orthogonal(rows: usize, cols: usize, gain: f64, rng: &mut impl Rng) -> Vec<f32> {
    // Orthonormalise the columns of a tall n x m Gaussian matrix (n >= m) by modified
    // Gram-Schmidt, then transpose when the weight is wide.
    let (n, m) = if rows >= cols {
        (rows, cols)
    } else {
        (cols, rows)
    };
    let mut a: Vec<f64> = (0..n * m).map(|_| StandardNormal.sample(rng)).collect();
    for j in 0..m {
        for k in 0..j {
            let dot: f64 = (0..n).map(|i| a[i * m + j] * a[i * m + k]).sum();
            for i in 0..n {
                a[i * m + j] -= dot * a[i * m + k];
            }
        }
        let norm = (0..n).map(|i| a[i * m + j].powi(2)).sum::<f64>().sqrt();
        // A Gaussian column is dependent on the others with probability zero; guard anyway.
        let norm = if norm > 1e-12 { norm } else { 1.0 };
        for i in 0..n {
            a[i * m + j] /= norm;
        }
    }
    let mut out = vec![0f32; rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            let v = if rows >= cols {
                a[r * m + c]
            } else {
                a[c * m + r]
            };
            out[r * cols + c] = (gain * v) as f32;
        }
    }
    out
}

/// PyTorch's default for convolutions and linear layers (`kaiming_uniform_(a = sqrt 5)`):
/// uniform in `+-1/sqrt(fan_in)`.
pub fn fan_in_uniform(len: usize, fan_in: usize, rng: &mut impl Rng) -> Vec<f32> {
    let bound = 1.0 / (fan_in as f64).sqrt();
    (0..len)
        .map(|_| rng.random_range(-bound..bound) as f32)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn check(rows: usize, cols: usize) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let w = orthogonal(rows, cols, 1.0, &mut rng);
        // W W^T = I when wide, W^T W = I when tall.
        let (outer, inner) = (rows.min(cols), rows.max(cols));
        for a in 0..outer {
            for b in 0..outer {
                let dot: f64 = (0..inner)
                    .map(|k| {
                        if rows <= cols {
                            w[a * cols + k] as f64 * w[b * cols + k] as f64
                        } else {
                            w[k * cols + a] as f64 * w[k * cols + b] as f64
                        }
                    })
                    .sum();
                let want = if a == b { 1.0 } else { 0.0 };
                assert!((dot - want).abs() < 1e-5, "{rows}x{cols} [{a},{b}] = {dot}");
            }
        }
    }

    #[test]
    fn orthogonal_rows_or_columns() {
        check(8, 32);
        check(32, 8);
        check(16, 16);
        check(2, 64);
    }
}
