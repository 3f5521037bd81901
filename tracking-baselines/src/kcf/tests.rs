//! Unit tests of the parent module.

use super::*;

/// Eq. 31 computed directly in the image domain: circular cross-correlation
/// `c[d] = sum_c sum_m x_c[m] z_c[m + d]`, then the Gaussian.
fn direct_kernel(
    x: &[f32],
    z: &[f32],
    rows: usize,
    cols: usize,
    ch: usize,
    sigma: f32,
) -> Vec<f64> {
    let n = rows * cols;
    let norm = |a: &[f32]| a.iter().map(|&v| v as f64 * v as f64).sum::<f64>();
    let (xx, zz) = (norm(x), norm(z));
    let mut out = vec![0.0; n];
    for dy in 0..rows {
        for dx in 0..cols {
            let mut c = 0.0f64;
            for k in 0..ch {
                for y in 0..rows {
                    for xi in 0..cols {
                        let zi = ((y + dy) % rows) * cols + (xi + dx) % cols;
                        c += x[k * n + y * cols + xi] as f64 * z[k * n + zi] as f64;
                    }
                }
            }
            let d = (xx + zz - 2.0 * c).max(0.0);
            out[dy * cols + dx] = (-d / (sigma as f64 * sigma as f64 * (n * ch) as f64)).exp();
        }
    }
    out
}

#[test]
fn the_spectral_kernel_correlation_matches_the_direct_one() {
    let rgb: Vec<u8> = (0..64 * 64 * 3).map(|i| ((i * 7919) % 251) as u8).collect();
    let frame = ImageView::new(64, 64, &rgb).unwrap();
    // A 5 x 7 box: a 10 x 14 window (rows 14, an even and a non-power-of-two size).
    let mut kcf = Kcf::default();
    kcf.init(frame, Rect::new(20.0, 20.0, 5.0, 7.0)).unwrap();
    let (cols, rows) = kcf.size;
    let (n, ch) = (cols * rows, kcf.channels());
    let x: Vec<f32> = (0..n * ch).map(|i| (i as f32 * 0.37).sin() * 0.3).collect();
    let z: Vec<f32> = (0..n * ch).map(|i| (i as f32 * 0.91).cos() * 0.3).collect();
    for same in [false, true] {
        let zz = if same { &x } else { &z };
        kcf.kernel_correlation(&x, zz, same);
        let mut k = kcf.spec_b.clone();
        kcf.fft.as_mut().unwrap().inverse_transposed(&mut k);
        let want = direct_kernel(&x, zz, rows, cols, ch, kcf.params.sigma);
        for (i, (got, want)) in k.iter().zip(&want).enumerate() {
            assert!(
                (got.re as f64 - want).abs() < 2e-5 && got.im.abs() < 2e-5,
                "same={same} i={i}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn the_eigen_decomposition_recovers_a_known_spectrum() {
    // A = Q diag(1..10) Q^T for a rotation Q in the (0, 1) and (2, 5) planes.
    let mut a = [0f64; 100];
    for i in 0..10 {
        a[i * 10 + i] = (i + 1) as f64;
    }
    a[1] = 0.5;
    a[10] = 0.5;
    a[2 * 10 + 5] = -0.3;
    a[5 * 10 + 2] = -0.3;
    let (vals, vecs) = symmetric_eigen(a);
    for j in 0..10 {
        // A v = lambda v.
        for r in 0..10 {
            let av: f64 = (0..10).map(|k| a[r * 10 + k] * vecs[k * 10 + j]).sum();
            assert!((av - vals[j] * vecs[r * 10 + j]).abs() < 1e-9);
        }
    }
    let trace: f64 = vals.iter().sum();
    assert!((trace - 55.0).abs() < 1e-9);
}
