//! [`Fft2`]: forward and inverse 2-D complex FFTs of one size, planned once, with their
//! scratch buffers (nothing allocated per transform).

use std::sync::Arc;

use rustfft::num_complex::Complex32;
use rustfft::{Fft, FftPlanner};

/// 2-D FFTs of `rows x cols` row-major complex arrays.
pub struct Fft2 {
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    row_fwd: Arc<dyn Fft<f32>>,
    row_inv: Arc<dyn Fft<f32>>,
    col_fwd: Arc<dyn Fft<f32>>,
    col_inv: Arc<dyn Fft<f32>>,
    scratch: Vec<Complex32>,
    transposed: Vec<Complex32>,
}

impl std::fmt::Debug for Fft2 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Fft2({}x{})", self.rows, self.cols)
    }
}

impl Fft2 {
    /// Plans the transforms of one size.
    pub fn new(rows: usize, cols: usize) -> Self {
        let mut p = FftPlanner::new();
        let row_fwd = p.plan_fft_forward(cols);
        let row_inv = p.plan_fft_inverse(cols);
        let col_fwd = p.plan_fft_forward(rows);
        let col_inv = p.plan_fft_inverse(rows);
        let s = [&row_fwd, &row_inv, &col_fwd, &col_inv]
            .iter()
            .map(|f| f.get_inplace_scratch_len())
            .max()
            .unwrap_or(0);
        Self {
            rows,
            cols,
            row_fwd,
            row_inv,
            col_fwd,
            col_inv,
            scratch: vec![Complex32::default(); s],
            transposed: vec![Complex32::default(); rows * cols],
        }
    }

    fn run(&mut self, data: &mut [Complex32], inverse: bool) {
        let (r, c) = (self.rows, self.cols);
        debug_assert_eq!(data.len(), r * c);
        let (rf, cf) = if inverse {
            (&self.row_inv, &self.col_inv)
        } else {
            (&self.row_fwd, &self.col_fwd)
        };
        rf.process_with_scratch(data, &mut self.scratch);
        for y in 0..r {
            for x in 0..c {
                self.transposed[x * r + y] = data[y * c + x];
            }
        }
        cf.process_with_scratch(&mut self.transposed, &mut self.scratch);
        for x in 0..c {
            for y in 0..r {
                data[y * c + x] = self.transposed[x * r + y];
            }
        }
    }

    /// Forward transform in place (unnormalised).
    pub fn forward(&mut self, data: &mut [Complex32]) {
        self.run(data, false);
    }

    /// Inverse transform in place, scaled by `1 / (rows * cols)` so that
    /// `inverse(forward(x)) = x`.
    pub fn inverse(&mut self, data: &mut [Complex32]) {
        self.run(data, true);
        let s = 1.0 / (self.rows * self.cols) as f32;
        for v in data.iter_mut() {
            *v *= s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_a_delta_is_flat() {
        let mut f = Fft2::new(6, 10);
        let orig: Vec<Complex32> = (0..60)
            .map(|i| Complex32::new((i as f32 * 0.7).sin(), 0.0))
            .collect();
        let mut d = orig.clone();
        f.forward(&mut d);
        f.inverse(&mut d);
        for (a, b) in d.iter().zip(&orig) {
            assert!((a - b).norm() < 1e-5);
        }
        let mut delta = vec![Complex32::default(); 60];
        delta[0] = Complex32::new(1.0, 0.0);
        f.forward(&mut delta);
        assert!(
            delta
                .iter()
                .all(|v| (v - Complex32::new(1.0, 0.0)).norm() < 1e-6)
        );
    }
}
