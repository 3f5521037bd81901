//! [`Kcf`]: the kernelized correlation filter (Henriques, Caseiro, Martins and Batista,
//! "High-Speed Tracking with Kernelized Correlation Filters", TPAMI 2015), configured and
//! structured as OpenCV's `TrackerKCF` (contrib `tracking` module): grey and colour-names
//! features, the colour names compressed to 2 by an online PCA, a Gaussian kernel, a cosine
//! window, split numerator/denominator model interpolation, no scale search.

use rustfft::num_complex::Complex32;
use serde::{Deserialize, Serialize};

use crate::fft2::Fft2;
mod kernels;

use crate::tracker::{ImageView, Rect, Tracker, TrackerError, check_box};
use kernels::*;

/// KCF's parameters. `Default` is OpenCV's `TrackerKCF::Params()`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KcfParams {
    /// Response below which the target is declared lost (OpenCV `detect_thresh` 0.5).
    pub detect_thresh: f32,
    /// Gaussian kernel bandwidth (OpenCV `sigma` 0.2; the paper's 0.5 is for HOG).
    pub sigma: f32,
    /// Ridge regularisation (OpenCV's code: `lambda` 0.01; the KCF paper's 1e-4 is for
    /// its HOG features, and OpenCV's documentation quotes that value, not the one its
    /// `Params()` constructor sets).
    pub lambda: f32,
    /// Model interpolation factor (OpenCV `interp_factor` 0.075).
    pub interp_factor: f32,
    /// Regression-target bandwidth relative to `sqrt(w h)` of the window (OpenCV
    /// `output_sigma_factor` 1/16).
    pub output_sigma_factor: f32,
    /// Learning rate of the colour-names covariance (OpenCV `pca_learning_rate` 0.15).
    pub pca_learning_rate: f32,
    /// Colour-names dimensions kept by the PCA (OpenCV `compressed_size` 2).
    pub compressed_size: usize,
    /// Halve the image when the window exceeds `max_patch_size` pixels (OpenCV `resize`
    /// true, `max_patch_size` 80 x 80).
    pub resize: bool,
    /// See `resize`.
    pub max_patch_size: usize,
    /// Window size relative to the box (OpenCV: the box padded by half its size on each
    /// side, i.e. 2x; the paper's "padding 1.5" counts the added part).
    pub padding: f64,
}

impl Default for KcfParams {
    fn default() -> Self {
        Self {
            detect_thresh: 0.5,
            sigma: 0.2,
            lambda: 0.01,
            interp_factor: 0.075,
            output_sigma_factor: 1.0 / 16.0,
            pca_learning_rate: 0.15,
            compressed_size: 2,
            resize: true,
            max_patch_size: 80 * 80,
            padding: 2.0,
        }
    }
}

/// The KCF tracker. All buffers are sized at `init`; `update` allocates nothing.
#[derive(Debug)]
pub struct Kcf {
    /// Parameters.
    pub params: KcfParams,
    // Window (in the possibly halved image): top-left corner, size.
    roi: (f64, f64),
    size: (usize, usize),
    scale: f64,
    target: Rect,
    fft: Option<Fft2>,
    hann: Vec<f32>,
    yf: Vec<Complex32>,
    // Templates, uncompressed (interpolated): grey (1 channel) and colour names (10).
    z_gray: Vec<f32>,
    z_cn: Vec<f32>,
    // Online PCA of the colour names.
    cov: [f64; 100],
    proj: Vec<f32>,
    // Model: numerator and denominator of alpha-hat (split coefficients).
    num: Vec<Complex32>,
    den: Vec<Complex32>,
    // Scratch.
    x_gray: Vec<f32>,
    x_cn: Vec<f32>,
    xc: Vec<f32>,
    zc: Vec<f32>,
    spec_a: Vec<Complex32>,
    spec_b: Vec<Complex32>,
    acc: Vec<Complex32>,
    work: Vec<Complex32>,
    // Spectral accumulators of the kernel correlation (see `kernel_correlation`).
    pair_sq: Vec<f32>,
    single_sq: Vec<f32>,
    cross: Vec<f32>,
    // Colour-names table offsets of the window's pixels.
    idx: Vec<u32>,
    small: Vec<u8>,
}

impl Default for Kcf {
    fn default() -> Self {
        Self::new(KcfParams::default())
    }
}

impl Kcf {
    /// A tracker with these parameters (start it with [`Tracker::init`]).
    pub fn new(params: KcfParams) -> Self {
        Self {
            params,
            roi: (0.0, 0.0),
            size: (0, 0),
            scale: 1.0,
            target: Rect::default(),
            fft: None,
            hann: Vec::new(),
            yf: Vec::new(),
            z_gray: Vec::new(),
            z_cn: Vec::new(),
            cov: [0.0; 100],
            proj: Vec::new(),
            num: Vec::new(),
            den: Vec::new(),
            x_gray: Vec::new(),
            x_cn: Vec::new(),
            xc: Vec::new(),
            zc: Vec::new(),
            spec_a: Vec::new(),
            spec_b: Vec::new(),
            acc: Vec::new(),
            work: Vec::new(),
            pair_sq: Vec::new(),
            single_sq: Vec::new(),
            cross: Vec::new(),
            idx: Vec::new(),
            small: Vec::new(),
        }
    }

    fn channels(&self) -> usize {
        1 + self.params.compressed_size
    }

    /// The image the tracker works on: the frame, or the frame halved (2x2 means).
    fn working<'a>(&'a mut self, frame: ImageView<'a>) -> ImageView<'a> {
        if self.scale == 1.0 {
            return frame;
        }
        let (w, h) = (frame.width / 2, frame.height / 2);
        self.small.resize(w * h * 3, 0);
        for y in 0..h {
            for x in 0..w {
                for c in 0..3 {
                    let s = |dx: usize, dy: usize| {
                        frame.rgb[((2 * y + dy) * frame.width + 2 * x + dx) * 3 + c] as u16
                    };
                    self.small[(y * w + x) * 3 + c] =
                        ((s(0, 0) + s(1, 0) + s(0, 1) + s(1, 1) + 2) / 4) as u8;
                }
            }
        }
        ImageView {
            width: w,
            height: h,
            rgb: &self.small,
        }
    }

    /// Extracts the window at `roi` into the scratch planes, which it hands out (the
    /// caller puts them back in `x_gray`, `x_cn`).
    fn extract_window(
        &mut self,
        frame: ImageView<'_>,
        roi: (f64, f64),
        size: (usize, usize),
    ) -> (Vec<f32>, Vec<f32>) {
        let mut gray = std::mem::take(&mut self.x_gray);
        let mut cn = std::mem::take(&mut self.x_cn);
        let hann = std::mem::take(&mut self.hann);
        let mut idx = std::mem::take(&mut self.idx);
        let img = self.working(frame);
        Self::extract(img, roi, size, &hann, &mut idx, &mut gray, &mut cn);
        self.hann = hann;
        self.idx = idx;
        (gray, cn)
    }

    /// Grey and colour-names features of the window at `roi`, times the cosine window
    /// (the colour names channel-major: ten planes of `w * h`).
    fn extract(
        img: ImageView<'_>,
        roi: (f64, f64),
        size: (usize, usize),
        hann: &[f32],
        idx: &mut [u32],
        gray: &mut [f32],
        cn: &mut [f32],
    ) {
        let (x0, y0) = (roi.0.round() as isize, roi.1.round() as isize);
        extract_features(img, x0, y0, size.0, hann, idx, gray, cn);
    }

    /// OpenCV's `updateProjectionMatrix`: blend the colour names' covariance with the
    /// stored one, keep its top `compressed_size` eigenvectors as the projection, and blend
    /// their low-rank part into the stored covariance.
    fn update_projection(&mut self, first: bool) {
        let n = self.size.0 * self.size.1;
        let plane = |d: usize| &self.z_cn[d * n..(d + 1) * n];
        let mean: [f64; 10] = std::array::from_fn(|d| sum8(plane(d)) / n as f64);
        let mut cov = [0f64; 100];
        let denom = (n as f64 - 1.0).max(1.0);
        for a in 0..10 {
            for b in a..10 {
                // sum (x_a - m_a)(x_b - m_b) = sum x_a x_b - n m_a m_b
                let c = (dot8(plane(a), plane(b)) - n as f64 * mean[a] * mean[b]) / denom;
                cov[a * 10 + b] = c;
                cov[b * 10 + a] = c;
            }
        }
        let r = self.params.pca_learning_rate as f64;
        let blended: [f64; 100] = if first {
            cov
        } else {
            std::array::from_fn(|i| (1.0 - r) * self.cov[i] + r * cov[i])
        };
        let k = self.params.compressed_size;
        let (vals, vecs) = if first || self.proj.len() != 10 * k {
            symmetric_eigen(blended)
        } else {
            // The covariance moves slowly: refine the previous dominant subspace.
            subspace_iteration(&blended, &self.proj, k)
        };
        // Descending eigenvalues.
        let mut order: [usize; 10] = std::array::from_fn(|i| i);
        order.sort_by(|&a, &b| vals[b].total_cmp(&vals[a]));
        self.proj.resize(10 * k, 0.0);
        let mut low = [0f64; 100];
        for (j, &o) in order.iter().take(k).enumerate() {
            for d in 0..10 {
                self.proj[d * k + j] = vecs[d * 10 + o] as f32;
            }
            for a in 0..10 {
                for b in 0..10 {
                    low[a * 10 + b] += vals[o] * vecs[a * 10 + o] * vecs[b * 10 + o];
                }
            }
        }
        // OpenCV keeps `(1 - r) old + r P diag(w) P^T` (on the first frame `old` is the
        // new covariance itself).
        let old = if first { cov } else { self.cov };
        self.cov = std::array::from_fn(|i| (1.0 - r) * old[i] + r * low[i]);
    }

    /// `[grey, compress(cn)]` into `out` (`channels` planes).
    fn compress(&self, gray: &[f32], cn: &[f32], out: &mut [f32]) {
        project(gray, cn, &self.proj, self.params.compressed_size, out);
    }

    /// The Gaussian kernel correlation `k^{xz}` of two multi-channel feature maps (`same`:
    /// `z` is `x`),
    /// transformed: `exp(-max(0, |x|^2 + |z|^2 - 2 F^-1(sum_c conj(X_c) Z_c)) / (sigma^2 N))`
    /// (TPAMI 2015 Eq. 31), written into `self.spec_b` in the Fourier domain (transposed
    /// layout, see [`Fft2::forward_transposed`]).
    fn kernel_correlation(&mut self, x: &[f32], z: &[f32], same: bool) {
        let (cols, rows) = self.size;
        let n = cols * rows;
        let ch = self.channels();
        let fft = self.fft.as_mut().expect("initialised");
        let xx = dot8(x, x) as f32;
        let zz = if same { xx } else { dot8(z, z) as f32 };
        // Two real signals share one complex transform: with S = F(a + i b),
        // A[k] = (S[k] + conj S[-k]) / 2 and B[k] = (S[k] - conj S[-k]) / 2i.
        // Auto-correlation: |A|^2 + |B|^2 = (|S[k]|^2 + |S[-k]|^2) / 2, so the pairs'
        // |S|^2 are summed and symmetrised once at the end.
        // Cross-correlation: conj(A) B = Im(S[-k] S[k]) / 2 - i (|S[k]|^2 - |S[-k]|^2) / 4,
        // the first term per channel, the second (antisymmetric) once at the end.
        // Auto-correlation reads `pair_sq` and `single_sq`, cross-correlation `pair_sq`
        // and `cross`.
        self.pair_sq.fill(0.0);
        if same {
            self.single_sq.fill(0.0);
        } else {
            self.cross.fill(0.0);
        }
        let mut c = 0;
        while c < ch {
            let first = &x[c * n..(c + 1) * n];
            let second: Option<&[f32]> = if same {
                (c + 1 < ch).then(|| &x[(c + 1) * n..(c + 2) * n])
            } else {
                Some(&z[c * n..(c + 1) * n])
            };
            pack(&mut self.spec_a, first, second);
            fft.forward_transposed_into(&mut self.spec_a, &mut self.work);
            match second {
                Some(_) => add_norm_sq(&mut self.pair_sq, &self.work),
                None => add_norm_sq(&mut self.single_sq, &self.work),
            }
            if !same {
                add_mirror_products(&mut self.cross, &self.work, rows, cols);
            }
            c += if same && second.is_some() { 2 } else { 1 };
        }
        finish_correlation(
            &mut self.acc,
            &self.pair_sq,
            &self.single_sq,
            &self.cross,
            same,
            rows,
            cols,
        );
        fft.inverse_transposed_unscaled_into(&mut self.acc, &mut self.work);
        let inv = 1.0 / (self.params.sigma * self.params.sigma * (n * ch) as f32);
        let unscale = 1.0 / n as f32;
        gaussian_kernel(&mut self.spec_a, &self.work, xx + zz, 2.0 * unscale, inv);
        fft.forward_transposed_into(&mut self.spec_a, &mut self.spec_b);
    }

    /// Trains on the compressed features in `self.xc` and blends the model.
    fn train(&mut self, first: bool) {
        let xc = std::mem::take(&mut self.xc);
        self.kernel_correlation(&xc, &xc, true);
        self.xc = xc;
        let lambda = self.params.lambda;
        let eta = if first {
            1.0
        } else {
            self.params.interp_factor
        };
        blend_model(
            &mut self.num,
            &mut self.den,
            &self.yf,
            &self.spec_b,
            lambda,
            eta,
        );
    }

    /// Extracts the window at the current roi, blends the templates, refreshes the PCA and
    /// the compressed maps, and trains.
    fn learn(&mut self, frame: ImageView<'_>, first: bool) {
        let (roi, size) = (self.roi, self.size);
        let (gray, cn) = self.extract_window(frame, roi, size);
        let eta = if first {
            1.0
        } else {
            self.params.interp_factor
        };
        blend(&mut self.z_gray, &gray, eta);
        blend(&mut self.z_cn, &cn, eta);
        self.update_projection(first);
        let mut xc = std::mem::take(&mut self.xc);
        self.compress(&gray, &cn, &mut xc);
        self.xc = xc;
        self.x_gray = gray;
        self.x_cn = cn;
        self.train(first);
    }
}

impl Tracker for Kcf {
    fn init(&mut self, frame: ImageView<'_>, bbox: Rect) -> Result<(), TrackerError> {
        check_box(&frame, bbox)?;
        let p = self.params;
        let (cx, cy) = bbox.center();
        let (mut w, mut h) = (bbox.w * p.padding, bbox.h * p.padding);
        self.scale = 1.0;
        if p.resize && w * h > p.max_patch_size as f64 {
            self.scale = 0.5;
            w *= 0.5;
            h *= 0.5;
        }
        let size = ((w.round() as usize).max(4), (h.round() as usize).max(4));
        self.size = size;
        self.target = bbox;
        self.roi = (
            cx * self.scale - size.0 as f64 / 2.0,
            cy * self.scale - size.1 as f64 / 2.0,
        );
        let n = size.0 * size.1;
        // Cosine (Hann) window.
        let hw = |i: usize, len: usize| {
            if len < 2 {
                1.0
            } else {
                0.5 * (1.0 - (2.0 * std::f32::consts::PI * i as f32 / (len - 1) as f32).cos())
            }
        };
        self.hann = (0..n)
            .map(|i| hw(i % size.0, size.0) * hw(i / size.0, size.1))
            .collect();
        // Gaussian regression target, peak at the window centre.
        let sigma = ((size.0 * size.1) as f32).sqrt() * p.output_sigma_factor;
        let k = -0.5 / (sigma * sigma);
        let mut fft = Fft2::new(size.1, size.0);
        let (r2, c2) = ((size.1 / 2) as f32, (size.0 / 2) as f32);
        self.yf = (0..n)
            .map(|i| {
                let (x, y) = ((i % size.0) as f32, (i / size.0) as f32);
                Complex32::new((k * ((y - r2).powi(2) + (x - c2).powi(2))).exp(), 0.0)
            })
            .collect();
        fft.forward_transposed(&mut self.yf);
        self.fft = Some(fft);
        let ch = self.channels();
        let zero = Complex32::default();
        self.z_gray = vec![0.0; n];
        self.z_cn = vec![0.0; n * 10];
        self.x_gray = vec![0.0; n];
        self.x_cn = vec![0.0; n * 10];
        self.xc = vec![0.0; n * ch];
        self.zc = vec![0.0; n * ch];
        self.spec_a = vec![zero; n];
        self.spec_b = vec![zero; n];
        self.acc = vec![zero; n];
        self.work = vec![zero; n];
        self.pair_sq = vec![0.0; n];
        self.single_sq = vec![0.0; n];
        self.cross = vec![0.0; n];
        self.idx = vec![0; n];
        self.num = vec![zero; n];
        self.den = vec![zero; n];
        self.learn(frame, true);
        Ok(())
    }

    fn update(&mut self, frame: ImageView<'_>) -> Option<(Rect, f64)> {
        self.fft.as_ref()?;
        let (roi, size) = (self.roi, self.size);
        // Detection: new window at the old position against the compressed template.
        let (gray, cn) = self.extract_window(frame, roi, size);
        let mut xc = std::mem::take(&mut self.xc);
        let mut zc = std::mem::take(&mut self.zc);
        self.compress(&gray, &cn, &mut xc);
        self.compress(&self.z_gray, &self.z_cn, &mut zc);
        self.x_gray = gray;
        self.x_cn = cn;
        self.kernel_correlation(&zc, &xc, false);
        self.xc = xc;
        self.zc = zc;
        // Response = F^-1(alpha-hat * k-hat^{zx}).
        response_spectrum(&mut self.acc, &self.num, &self.den, &self.spec_b);
        let fft = self.fft.as_mut()?;
        fft.inverse_transposed_unscaled_into(&mut self.acc, &mut self.work);
        let (mut best, mut arg) = (f32::NEG_INFINITY, 0);
        for (i, v) in self.work.iter().enumerate() {
            if v.re > best {
                best = v.re;
                arg = i;
            }
        }
        // The transform is unnormalised: scale the peak only.
        best /= self.work.len() as f32;
        if !best.is_finite() || best < self.params.detect_thresh {
            return None;
        }
        let (mx, my) = ((arg % size.0) as f64, (arg / size.0) as f64);
        self.roi.0 += mx - (size.0 / 2) as f64;
        self.roi.1 += my - (size.1 / 2) as f64;
        // Learning at the new position.
        self.learn(frame, false);
        let s = self.scale;
        let (cx, cy) = (
            (self.roi.0 + size.0 as f64 / 2.0) / s,
            (self.roi.1 + size.1 as f64 / 2.0) / s,
        );
        self.target = Rect::new(
            cx - self.target.w / 2.0,
            cy - self.target.h / 2.0,
            self.target.w,
            self.target.h,
        );
        Some((self.target, best as f64))
    }

    fn name(&self) -> &'static str {
        "kcf"
    }
}

#[cfg(test)]
mod tests;
