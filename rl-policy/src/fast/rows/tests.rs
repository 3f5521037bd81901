//! Unit tests of the parent module.

use super::*;

#[test]
fn both_kernels_match_plain_loops_on_ragged_windows() {
    for &(m, kk, rows, cols) in &[
        (1usize, 1usize, 1usize, 1usize),
        (5, 7, 3, 70),
        (4, 9, 2, 64),
        (16, 33, 12, 12),
        (3, 2, 5, 17),
        // Full 16-wide segments in blocks of 6 rows, and 5-, 1-row tails.
        (11, 9, 2, 64),
        (7, 4, 3, 32),
        // Conv4b's shape, in small: 16 and 32 rows on 12-wide rows.
        (16, 40, 12, 12),
        (32, 9, 5, 7),
        // Wide regions (36 segments of 16) with a partial tap block.
        (6, 7, 9, 64),
    ] {
        for accumulate in [true, false] {
            let src_rs = cols + 3;
            let src: Vec<f32> = (0..kk * 3 + rows * src_rs + 5)
                .map(|i| ((i * 7 % 13) as f32 - 6.0) * 0.1)
                .collect();
            let offs: Vec<usize> = (0..kk).map(|r| r * 3 + r % 2).collect();
            let reg = Region::new(rows, cols, cols, src_rs);
            let n = rows * cols;
            let w: Vec<f32> = (0..m * kk)
                .map(|i| ((i * 5 % 11) as f32 - 5.0) * 0.1)
                .collect();
            let mut out = vec![1f32; m * n];
            let bias: Vec<f32> = (0..m).map(|i| 0.25 * i as f32).collect();
            fwd(
                MatMut::new(&mut out, n),
                Mat::new(&w, kk, m),
                Windows::new(&src, &offs, &reg),
                Some(&bias),
                accumulate,
            );
            let base = if accumulate { 1.0 } else { 0.0 };
            if !accumulate {
                // The transposed kernel, where it runs, gives fwd's result bit for bit.
                let wt: Vec<f32> = (0..kk * m).map(|j| w[(j % m) * kk + j / m]).collect();
                let mut out_t = vec![f32::NAN; m * n];
                if fwd_t(
                    MatMut::new(&mut out_t, n),
                    &wt,
                    m,
                    Windows::new(&src, &offs, &reg),
                    &bias,
                ) {
                    assert_eq!(out_t, out, "fwd_t {m} {kk} {rows}x{cols}");
                }
            }
            let at = |y: usize, x: usize| y * src_rs + x;
            for i in 0..m {
                for y in 0..rows {
                    for x in 0..cols {
                        let want: f32 = base
                            + 0.25 * i as f32
                            + (0..kk)
                                .map(|r| w[i * kk + r] * src[offs[r] + at(y, x)])
                                .sum::<f32>();
                        assert!(
                            (out[i * n + y * cols + x] - want).abs() < 1e-4,
                            "fwd {m} {kk} {rows}x{cols}"
                        );
                    }
                }
            }
            let a: Vec<f32> = (0..m * n)
                .map(|i| ((i * 3 % 7) as f32 - 3.0) * 0.2)
                .collect();
            let mut d = vec![0.5f32; m * kk];
            dot(
                MatMut::new(&mut d, kk),
                Mat::new(&a, n, m),
                Windows::new(&src, &offs, &reg),
                2.0,
                accumulate,
            );
            // The transposed kernel, where it runs, against the same sums.
            let a_t: Vec<f32> = (0..n * m).map(|j| a[(j % m) * n + j / m]).collect();
            let mut d_t = vec![0.5f32; m * kk];
            let ran = dot_t(
                MatMut::new(&mut d_t, kk),
                &a_t,
                m,
                Windows::new(&src, &offs, &reg),
                2.0,
                accumulate,
            );
            if !ran {
                d_t.copy_from_slice(&d);
            }
            for i in 0..m {
                for r in 0..kk {
                    let mut want = 0f32;
                    for y in 0..rows {
                        for x in 0..cols {
                            want += a[i * n + y * cols + x] * src[offs[r] + at(y, x)];
                        }
                    }
                    let want = 0.5 * base + 2.0 * want;
                    assert!(
                        (d[i * kk + r] - want).abs() < 1e-3,
                        "dot {m} {kk} {rows}x{cols}"
                    );
                    assert!(
                        (d_t[i * kk + r] - want).abs() < 1e-3,
                        "dot_t {m} {kk} {rows}x{cols}"
                    );
                }
            }
        }
    }
}
