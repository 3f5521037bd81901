//! [`Kcf`]: the kernelized correlation filter (Henriques, Caseiro, Martins and Batista,
//! "High-Speed Tracking with Kernelized Correlation Filters", TPAMI 2015), configured and
//! structured as OpenCV's `TrackerKCF` (contrib `tracking` module): grey and colour-names
//! features, the colour names compressed to 2 by an online PCA, a Gaussian kernel, a cosine
//! window, split numerator/denominator model interpolation, no scale search.

use rustfft::num_complex::Complex32;
use serde::{Deserialize, Serialize};

use crate::approx::exp_neg;
use crate::color_names;
use crate::fft2::Fft2;
use crate::simd;
use crate::tracker::{ImageView, Rect, Tracker, TrackerError, check_box};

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

/// The top `k` eigenpairs of a symmetric 10x10 matrix by orthogonal (subspace) iteration
/// from the columns of `start` (`10 x k`, row-major): eigenvalues in the first `k` slots
/// (the rest 0 or below), eigenvectors as the first `k` columns.
fn subspace_iteration(a: &[f64; 100], start: &[f32], k: usize) -> ([f64; 10], [f64; 100]) {
    let mut q = [0f64; 100];
    for d in 0..10 {
        for j in 0..k {
            q[d * 10 + j] = start[d * k + j] as f64;
        }
    }
    let orthonormalise = |q: &mut [f64; 100]| {
        for j in 0..k {
            for i in 0..j {
                let dot: f64 = (0..10).map(|d| q[d * 10 + j] * q[d * 10 + i]).sum();
                for d in 0..10 {
                    q[d * 10 + j] -= dot * q[d * 10 + i];
                }
            }
            let norm = (0..10)
                .map(|d| q[d * 10 + j].powi(2))
                .sum::<f64>()
                .sqrt()
                .max(1e-300);
            for d in 0..10 {
                q[d * 10 + j] /= norm;
            }
        }
    };
    orthonormalise(&mut q);
    for _ in 0..30 {
        let mut z = [0f64; 100];
        for r in 0..10 {
            for j in 0..k {
                z[r * 10 + j] = (0..10).map(|c| a[r * 10 + c] * q[c * 10 + j]).sum();
            }
        }
        orthonormalise(&mut z);
        q = z;
    }
    let mut vals = [f64::NEG_INFINITY; 10];
    for (j, v) in vals.iter_mut().enumerate().take(k) {
        // Rayleigh quotient.
        *v = (0..10)
            .map(|r| q[r * 10 + j] * (0..10).map(|c| a[r * 10 + c] * q[c * 10 + j]).sum::<f64>())
            .sum();
    }
    (vals, q)
}

/// Eigen-decomposition of a symmetric 10x10 matrix (nalgebra's symmetric QR): the
/// eigenvalues and the eigenvectors as columns (row-major).
fn symmetric_eigen(a: [f64; 100]) -> ([f64; 10], [f64; 100]) {
    let e = nalgebra::SymmetricEigen::new(nalgebra::SMatrix::<f64, 10, 10>::from_row_slice(&a));
    (
        std::array::from_fn(|i| e.eigenvalues[i]),
        std::array::from_fn(|i| e.eigenvectors[(i / 10, i % 10)]),
    )
}

simd::dispatched! {
    /// Sum of a slice with sixteen accumulators (vectorises), in f64.
    fn sum8(a: &[f32]) -> f64 {
        let mut acc = [0f32; 16];
        let chunks = a.chunks_exact(16);
        let rest: f32 = chunks.remainder().iter().sum();
        for c in chunks {
            for k in 0..16 {
                acc[k] += c[k];
            }
        }
        acc.iter().map(|&v| v as f64).sum::<f64>() + rest as f64
    }
}

simd::dispatched! {
    /// Dot product with sixteen accumulators (vectorises), in f64.
    fn dot8(a: &[f32], b: &[f32]) -> f64 {
        let mut acc = [0f32; 16];
        let (ca, cb) = (a.chunks_exact(16), b.chunks_exact(16));
        let rest: f32 = ca
            .remainder()
            .iter()
            .zip(cb.remainder())
            .map(|(x, y)| x * y)
            .sum();
        for (x, y) in ca.zip(cb) {
            for k in 0..16 {
                acc[k] += x[k] * y[k];
            }
        }
        acc.iter().map(|&v| v as f64).sum::<f64>() + rest as f64
    }
}

simd::dispatched! {
    /// Grey and colour-names features of the `w`-wide window with corner `(x0, y0)` (border
    /// replication outside the image), times the cosine window `hann`: the grey level as
    /// OpenCV's BT.601 conversion, `/ 255 - 0.5`; the colour names channel-major.
    #[allow(clippy::too_many_arguments)]
    fn extract_features(
        img: ImageView<'_>,
        x0: isize,
        y0: isize,
        w: usize,
        hann: &[f32],
        idx: &mut [u32],
        gray: &mut [f32],
        cn: &mut [f32],
    ) -> () {
        let (_, scale) = color_names::packed();
        let pairs = color_names::paired();
        let n = hann.len();
        let (iw, ih) = (img.width as isize, img.height as isize);
        for (y, (grow, irow)) in gray.chunks_exact_mut(w).zip(idx.chunks_exact_mut(w)).enumerate() {
            let sy = (y0 + y as isize).clamp(0, ih - 1) as usize;
            let src = &img.rgb[sy * img.width * 3..(sy + 1) * img.width * 3];
            let win = &hann[y * w..(y + 1) * w];
            let pixel = |p: &[u8], win: f32, g: &mut f32, i: &mut u32| {
                let p = [p[0], p[1], p[2]];
                let grey = (0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32)
                    * (1.0 / 255.0)
                    - 0.5;
                *g = grey * win;
                *i = (color_names::index(p) * color_names::DIMS / 2) as u32;
            };
            // Columns inside the image in one contiguous run (vectorises); the clamped
            // borders one by one.
            let xa = (-x0).clamp(0, w as isize) as usize;
            let xb = (iw - x0).clamp(xa as isize, w as isize) as usize;
            for x in (0..xa).chain(xb..w) {
                let sx = (x0 + x as isize).clamp(0, iw - 1) as usize;
                pixel(&src[sx * 3..sx * 3 + 3], win[x], &mut grow[x], &mut irow[x]);
            }
            if xb > xa {
                let s0 = (x0 + xa as isize) as usize * 3;
                let run = src[s0..s0 + (xb - xa) * 3].chunks_exact(3);
                let outs = grow[xa..xb].iter_mut().zip(irow[xa..xb].iter_mut());
                for ((p, (g, i)), &h) in run.zip(outs).zip(&win[xa..xb]) {
                    pixel(p, h, g, i);
                }
            }
        }
        for j in 0..color_names::DIMS / 2 {
            let pair = &mut cn[2 * j * n..(2 * j + 2) * n];
            let (lo, hi) = pair.split_at_mut(n);
            for (((l, h), &i), &win) in lo.iter_mut().zip(hi.iter_mut()).zip(idx.iter()).zip(hann) {
                let v = pairs[(i as usize + j).min(color_names::PAIRED_LEN - 1)];
                *l = ((v as u16 as i16) as f32 * scale) * win;
                *h = (((v >> 16) as u16 as i16) as f32 * scale) * win;
            }
        }
    }
}

simd::dispatched! {
    /// `out = [gray, proj^T cn]`: the grey plane, then the colour names (ten planes)
    /// projected on the `k` columns of `proj` (`10 x k`, row-major), two columns per sweep.
    fn project(gray: &[f32], cn: &[f32], proj: &[f32], k: usize, out: &mut [f32]) -> () {
        let n = gray.len();
        let (head, planes) = out.split_at_mut(n);
        head.copy_from_slice(gray);
        let mut j = 0;
        while j < k {
            if j + 1 < k {
                let (a, b) = planes[j * n..(j + 2) * n].split_at_mut(n);
                a.iter_mut().for_each(|o| *o = 0.0);
                b.iter_mut().for_each(|o| *o = 0.0);
                for d in 0..10 {
                    let (pa, pb) = (proj[d * k + j], proj[d * k + j + 1]);
                    for ((oa, ob), x) in a.iter_mut().zip(b.iter_mut()).zip(&cn[d * n..(d + 1) * n]) {
                        *oa += pa * x;
                        *ob += pb * x;
                    }
                }
                j += 2;
            } else {
                let a = &mut planes[j * n..(j + 1) * n];
                a.iter_mut().for_each(|o| *o = 0.0);
                for d in 0..10 {
                    let pa = proj[d * k + j];
                    for (oa, x) in a.iter_mut().zip(&cn[d * n..(d + 1) * n]) {
                        *oa += pa * x;
                    }
                }
                j += 1;
            }
        }
    }
}

simd::dispatched! {
    /// `z = (1 - eta) z + eta x`.
    fn blend(z: &mut [f32], x: &[f32], eta: f32) -> () {
        for (z, x) in z.iter_mut().zip(x) {
            *z = (1.0 - eta) * *z + eta * x;
        }
    }
}

simd::dispatched! {
    /// `out = a + i b` (`b` absent: 0).
    fn pack(out: &mut [Complex32], a: &[f32], b: Option<&[f32]>) -> () {
        match b {
            Some(b) => {
                for ((o, &a), &b) in out.iter_mut().zip(a).zip(b) {
                    *o = Complex32::new(a, b);
                }
            }
            None => {
                for (o, &a) in out.iter_mut().zip(a) {
                    *o = Complex32::new(a, 0.0);
                }
            }
        }
    }
}

simd::dispatched! {
    /// `acc += |spec|^2`.
    fn add_norm_sq(acc: &mut [f32], spec: &[Complex32]) -> () {
        for (a, s) in acc.iter_mut().zip(spec) {
            *a += s.re * s.re + s.im * s.im;
        }
    }
}

/// Calls `f(kx, out, here, mirror)` for each row `kx` of a transposed `rows x cols`
/// spectrum: `out` and `here` the row (of an output and of an input), `mirror` the input's
/// row of the negated frequencies, so that `here[ky]` pairs with `mirror[(rows - ky) %
/// rows]` (the first element with itself, the rest reversed: [`mirrored`] pairs them in
/// order).
#[inline(always)]
fn mirror_rows<T, U>(
    out: &mut [T],
    input: &[U],
    rows: usize,
    cols: usize,
    mut f: impl FnMut(usize, &mut [T], &[U], &[U]),
) {
    for (kx, o) in out.chunks_exact_mut(rows).enumerate().take(cols) {
        let mx = (cols - kx) % cols;
        f(
            kx,
            o,
            &input[kx * rows..(kx + 1) * rows],
            &input[mx * rows..(mx + 1) * rows],
        );
    }
}

/// Pairs of `(here[ky], mirror[-ky])` for `ky` in `0..rows`: the first, then the rest of
/// `mirror` reversed.
#[inline(always)]
fn mirrored<'a, U>(here: &'a [U], mirror: &'a [U]) -> impl Iterator<Item = (&'a U, &'a U)> {
    std::iter::once((&here[0], &mirror[0])).chain(here[1..].iter().zip(mirror[1..].iter().rev()))
}

simd::dispatched! {
    /// `cross[k] += Im(S[-k] S[k]) / 2` on a transposed `rows x cols` spectrum.
    fn add_mirror_products(cross: &mut [f32], spec: &[Complex32], rows: usize, cols: usize) -> () {
        mirror_rows(cross, spec, rows, cols, |_, o, here, mirror| {
            for (o, (s, m)) in o.iter_mut().zip(mirrored(here, mirror)) {
                *o += 0.5 * (s.re * m.im + s.im * m.re);
            }
        });
    }
}

simd::dispatched! {
    /// The correlation spectrum from the accumulators of `kernel_correlation`:
    /// auto (`same`): `(P[k] + P[-k]) / 2 + Q[k]`; cross: `C[k] - i (P[k] - P[-k]) / 4`.
    #[allow(clippy::too_many_arguments)]
    fn finish_correlation(
        acc: &mut [Complex32],
        pair_sq: &[f32],
        single_sq: &[f32],
        cross: &[f32],
        same: bool,
        rows: usize,
        cols: usize,
    ) -> () {
        mirror_rows(acc, pair_sq, rows, cols, |kx, o, here, mirror| {
            let base = kx * rows;
            if same {
                let q = &single_sq[base..base + rows];
                for ((o, (p, pm)), q) in o.iter_mut().zip(mirrored(here, mirror)).zip(q) {
                    *o = Complex32::new(0.5 * (p + pm) + q, 0.0);
                }
            } else {
                let c = &cross[base..base + rows];
                for ((o, (p, pm)), c) in o.iter_mut().zip(mirrored(here, mirror)).zip(c) {
                    *o = Complex32::new(*c, -0.25 * (p - pm));
                }
            }
        });
    }
}

simd::dispatched! {
    /// `out = exp(-max(0, norms - two_scale Re(corr)) inv)` as a complex signal (Eq. 31;
    /// `two_scale` is 2 times the scale of the unnormalised inverse transform `corr`).
    fn gaussian_kernel(
        out: &mut [Complex32],
        corr: &[Complex32],
        norms: f32,
        two_scale: f32,
        inv: f32,
    ) -> () {
        for (o, c) in out.iter_mut().zip(corr) {
            let d = (norms - two_scale * c.re).max(0.0);
            *o = Complex32::new(exp_neg(d * inv), 0.0);
        }
    }
}

simd::dispatched! {
    /// The model's interpolation: `num = (1 - eta) num + eta y k`,
    /// `den = (1 - eta) den + eta k (k + lambda)` (OpenCV's split coefficients).
    fn blend_model(
        num: &mut [Complex32],
        den: &mut [Complex32],
        yf: &[Complex32],
        kf: &[Complex32],
        lambda: f32,
        eta: f32,
    ) -> () {
        for (((n, d), &y), &k) in num.iter_mut().zip(den.iter_mut()).zip(yf).zip(kf) {
            *n = *n * (1.0 - eta) + y * k * eta;
            *d = *d * (1.0 - eta) + k * (k + lambda) * eta;
        }
    }
}

simd::dispatched! {
    /// `out = (num / den) k` (0 where `den` is 0): the detection response's spectrum.
    fn response_spectrum(
        out: &mut [Complex32],
        num: &[Complex32],
        den: &[Complex32],
        kf: &[Complex32],
    ) -> () {
        for (((o, n), d), k) in out.iter_mut().zip(num).zip(den).zip(kf) {
            let dd = d.re * d.re + d.im * d.im;
            let inv = if dd > 0.0 { 1.0 / dd } else { 0.0 };
            // n conj(d) / |d|^2
            let a = Complex32::new(
                (n.re * d.re + n.im * d.im) * inv,
                (n.im * d.re - n.re * d.im) * inv,
            );
            *o = a * k;
        }
    }
}

#[cfg(test)]
mod tests {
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
}
