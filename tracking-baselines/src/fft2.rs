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
        transpose(data, &mut self.transposed, r, c);
        cf.process_with_scratch(&mut self.transposed, &mut self.scratch);
        transpose(&self.transposed, data, c, r);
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

    /// Forward transform in place, leaving the spectrum transposed (`cols x rows`
    /// row-major: frequency `(ky, kx)` at `kx * rows + ky`). One transposition fewer than
    /// [`Fft2::forward`]; for callers that only multiply spectra element-wise and go back
    /// with [`Fft2::inverse_transposed`].
    pub fn forward_transposed(&mut self, data: &mut [Complex32]) {
        let mut t = std::mem::take(&mut self.transposed);
        self.forward_transposed_into(data, &mut t);
        data.copy_from_slice(&t);
        self.transposed = t;
    }

    /// [`Fft2::forward_transposed`] from `input` (overwritten: it is the first pass's
    /// buffer) into `out`, without the final copy.
    pub fn forward_transposed_into(&mut self, input: &mut [Complex32], out: &mut [Complex32]) {
        let (r, c) = (self.rows, self.cols);
        assert!(
            input.len() == r * c && out.len() == r * c,
            "Fft2: buffer sizes"
        );
        self.row_fwd.process_with_scratch(input, &mut self.scratch);
        transpose(input, out, r, c);
        self.col_fwd.process_with_scratch(out, &mut self.scratch);
    }

    /// Inverse of [`Fft2::forward_transposed`]: a transposed spectrum in, the `rows x
    /// cols` signal out, scaled by `1 / (rows * cols)`.
    pub fn inverse_transposed(&mut self, data: &mut [Complex32]) {
        let mut t = std::mem::take(&mut self.transposed);
        self.inverse_transposed_unscaled_into(data, &mut t);
        let s = 1.0 / (self.rows * self.cols) as f32;
        for (o, v) in data.iter_mut().zip(&t) {
            *o = v * s;
        }
        self.transposed = t;
    }

    /// [`Fft2::inverse_transposed`] from `input` (overwritten) into `out`, without the
    /// scaling: `out` is `rows * cols` times the signal.
    pub fn inverse_transposed_unscaled_into(
        &mut self,
        input: &mut [Complex32],
        out: &mut [Complex32],
    ) {
        let (r, c) = (self.rows, self.cols);
        assert!(
            input.len() == r * c && out.len() == r * c,
            "Fft2: buffer sizes"
        );
        self.col_inv.process_with_scratch(input, &mut self.scratch);
        transpose(input, out, c, r);
        self.row_inv.process_with_scratch(out, &mut self.scratch);
    }
}

/// `dst (cols x rows) = src (rows x cols)` transposed: each row of `dst` gathers a column
/// of `src` (both fit in L1 at the trackers' sizes; strided loads are cheaper than strided
/// stores).
fn transpose(src: &[Complex32], dst: &mut [Complex32], rows: usize, cols: usize) {
    debug_assert_eq!(src.len(), rows * cols);
    for (x, drow) in dst.chunks_exact_mut(rows).enumerate().take(cols) {
        for (d, s) in drow.iter_mut().zip(src[x..].iter().step_by(cols)) {
            *d = *s;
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

    #[test]
    fn the_transposed_spectrum_is_the_spectrum_transposed() {
        let (r, c) = (6, 10);
        let mut f = Fft2::new(r, c);
        let orig: Vec<Complex32> = (0..r * c)
            .map(|i| Complex32::new((i as f32 * 0.7).sin(), (i as f32 * 0.3).cos()))
            .collect();
        let mut plain = orig.clone();
        f.forward(&mut plain);
        let mut t = orig.clone();
        f.forward_transposed(&mut t);
        for ky in 0..r {
            for kx in 0..c {
                assert!((t[kx * r + ky] - plain[ky * c + kx]).norm() < 1e-5);
            }
        }
        f.inverse_transposed(&mut t);
        for (a, b) in t.iter().zip(&orig) {
            assert!((a - b).norm() < 1e-5);
        }
    }
}
