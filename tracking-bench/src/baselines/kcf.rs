//! [`Kcf`]: the kernelized correlation filter (Henriques, Caseiro, Martins and Batista,
//! "High-Speed Tracking with Kernelized Correlation Filters", TPAMI 2015), configured and
//! structured as OpenCV's `TrackerKCF` (contrib `tracking` module): grey and colour-names
//! features, the colour names compressed to 2 by an online PCA, a Gaussian kernel, a cosine
//! window, split numerator/denominator model interpolation, no scale search.

use rustfft::num_complex::Complex32;
use serde::{Deserialize, Serialize};

use super::color_names;
use super::fft2::Fft2;
use super::tracker::{ImageView, Rect, Tracker, TrackerError, check_box};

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
    // Index of the frequency -k for each k.
    mirror: Vec<u32>,
    small: Vec<u8>,
    small_dims: (usize, usize),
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
            mirror: Vec::new(),
            small: Vec::new(),
            small_dims: (0, 0),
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
        self.small_dims = (w, h);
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
        let img = self.working(frame);
        Self::extract(img, roi, size, &hann, &mut gray, &mut cn);
        self.hann = hann;
        (gray, cn)
    }

    /// Grey and colour-names features of the window at `roi`, times the cosine window
    /// (the colour names channel-major: ten planes of `w * h`).
    fn extract(
        img: ImageView<'_>,
        roi: (f64, f64),
        size: (usize, usize),
        hann: &[f32],
        gray: &mut [f32],
        cn: &mut [f32],
    ) {
        let table = color_names::table();
        let (x0, y0) = (roi.0.round() as isize, roi.1.round() as isize);
        let (w, h) = size;
        let n = w * h;
        let (iw, ih) = (img.width as isize, img.height as isize);
        // Border replication: source coordinates clamped to the image.
        for y in 0..h {
            let sy = (y0 + y as isize).clamp(0, ih - 1) as usize;
            let src_row = &img.rgb[sy * img.width * 3..(sy + 1) * img.width * 3];
            for x in 0..w {
                let sx = (x0 + x as isize).clamp(0, iw - 1) as usize;
                let p = [src_row[sx * 3], src_row[sx * 3 + 1], src_row[sx * 3 + 2]];
                let i = y * w + x;
                let win = hann[i];
                // OpenCV's grey conversion (BT.601), then /255 - 0.5.
                let g =
                    (0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32) / 255.0 - 0.5;
                gray[i] = g * win;
                let row = &table[color_names::index(p) * 10..][..10];
                for d in 0..10 {
                    cn[d * n + i] = row[d] * win;
                }
            }
        }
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
            jacobi_eigen(blended)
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
        let n = self.size.0 * self.size.1;
        let k = self.params.compressed_size;
        out[..n].copy_from_slice(gray);
        for j in 0..k {
            let plane = &mut out[(1 + j) * n..(2 + j) * n];
            plane.iter_mut().for_each(|o| *o = 0.0);
            for d in 0..10 {
                let p = self.proj[d * k + j];
                for (o, x) in plane.iter_mut().zip(&cn[d * n..(d + 1) * n]) {
                    *o += p * x;
                }
            }
        }
    }

    /// The Gaussian kernel correlation `k^{xz}` of two multi-channel feature maps (`same`:
    /// `z` is `x`),
    /// transformed: `exp(-max(0, |x|^2 + |z|^2 - 2 F^-1(sum_c conj(X_c) Z_c)) / (sigma^2 N))`
    /// (TPAMI 2015 Eq. 31), written into `self.spec_b` in the Fourier domain.
    fn kernel_correlation(&mut self, x: &[f32], z: &[f32], same: bool) {
        let (cols, rows) = self.size;
        let n = cols * rows;
        let ch = self.channels();
        let fft = self.fft.as_mut().expect("initialised");
        let xx = dot8(x, x) as f32;
        let zz = if same { xx } else { dot8(z, z) as f32 };
        self.acc.iter_mut().for_each(|v| *v = Complex32::default());
        // Two real signals share one complex transform: with B = F(a + i b),
        // A[k] = (B[k] + conj B[-k]) / 2 and B'[k] = (B[k] - conj B[-k]) / 2i, so
        // |A|^2 + |B'|^2 = (|B[k]|^2 + |B[-k]|^2) / 2.
        let mirror = &self.mirror;
        let mut c = 0;
        while c < ch {
            let first = &x[c * n..(c + 1) * n];
            let second: Option<&[f32]> = if same {
                (c + 1 < ch).then(|| &x[(c + 1) * n..(c + 2) * n])
            } else {
                Some(&z[c * n..(c + 1) * n])
            };
            match second {
                Some(s) => {
                    for ((o, &a), &b) in self.spec_a.iter_mut().zip(first).zip(s) {
                        *o = Complex32::new(a, b);
                    }
                }
                None => {
                    for (o, &a) in self.spec_a.iter_mut().zip(first) {
                        *o = Complex32::new(a, 0.0);
                    }
                }
            }
            fft.forward(&mut self.spec_a);
            let spec = &self.spec_a;
            match (same, second.is_some()) {
                (true, true) => {
                    for (k, acc) in self.acc.iter_mut().enumerate() {
                        let (b, bm) = (spec[k], spec[mirror[k] as usize]);
                        acc.re += 0.5 * (b.norm_sqr() + bm.norm_sqr());
                    }
                }
                (true, false) => {
                    for (acc, b) in self.acc.iter_mut().zip(spec) {
                        acc.re += b.norm_sqr();
                    }
                }
                (false, _) => {
                    for (k, acc) in self.acc.iter_mut().enumerate() {
                        let (b, bm) = (spec[k], spec[mirror[k] as usize].conj());
                        let a1 = (b + bm) * 0.5;
                        let a2 = (b - bm) * Complex32::new(0.0, -0.5);
                        *acc += a1.conj() * a2;
                    }
                }
            }
            c += if same && second.is_some() { 2 } else { 1 };
        }
        fft.inverse(&mut self.acc);
        let inv = 1.0 / (self.params.sigma * self.params.sigma * (n * ch) as f32);
        for i in 0..n {
            let d = (xx + zz - 2.0 * self.acc[i].re).max(0.0);
            self.spec_b[i] = Complex32::new((-d * inv).exp(), 0.0);
        }
        fft.forward(&mut self.spec_b);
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
        for i in 0..self.yf.len() {
            let kf = self.spec_b[i];
            let num = self.yf[i] * kf;
            let den = kf * (kf + lambda);
            self.num[i] = self.num[i] * (1.0 - eta) + num * eta;
            self.den[i] = self.den[i] * (1.0 - eta) + den * eta;
        }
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
        for (z, x) in self.z_gray.iter_mut().zip(&gray) {
            *z = (1.0 - eta) * *z + eta * x;
        }
        for (z, x) in self.z_cn.iter_mut().zip(&cn) {
            *z = (1.0 - eta) * *z + eta * x;
        }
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
        fft.forward(&mut self.yf);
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
        self.mirror = (0..n)
            .map(|k| {
                let (ky, kx) = (k / size.0, k % size.0);
                (((size.1 - ky) % size.1) * size.0 + (size.0 - kx) % size.0) as u32
            })
            .collect();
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
        for i in 0..self.spec_b.len() {
            let den = self.den[i];
            let alpha = if den.norm_sqr() > 0.0 {
                self.num[i] / den
            } else {
                Complex32::default()
            };
            self.acc[i] = alpha * self.spec_b[i];
        }
        let fft = self.fft.as_mut()?;
        fft.inverse(&mut self.acc);
        let (mut best, mut arg) = (f32::NEG_INFINITY, 0);
        for (i, v) in self.acc.iter().enumerate() {
            if v.re > best {
                best = v.re;
                arg = i;
            }
        }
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

/// Eigen-decomposition of a symmetric 10x10 matrix by cyclic Jacobi rotations: the
/// eigenvalues and the eigenvectors as columns (row-major).
fn jacobi_eigen(mut a: [f64; 100]) -> ([f64; 10], [f64; 100]) {
    const N: usize = 10;
    let mut v = [0f64; 100];
    for i in 0..N {
        v[i * N + i] = 1.0;
    }
    for _sweep in 0..50 {
        let off: f64 = (0..N)
            .flat_map(|p| (0..N).filter(move |&q| q != p).map(move |q| (p, q)))
            .map(|(p, q)| a[p * N + q] * a[p * N + q])
            .sum();
        let diag: f64 = (0..N).map(|i| a[i * N + i] * a[i * N + i]).sum();
        if off <= 1e-24 * diag || off < 1e-300 {
            break;
        }
        for p in 0..N {
            for q in p + 1..N {
                let apq = a[p * N + q];
                if apq.abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q * N + q] - a[p * N + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..N {
                    let (akp, akq) = (a[k * N + p], a[k * N + q]);
                    a[k * N + p] = c * akp - s * akq;
                    a[k * N + q] = s * akp + c * akq;
                }
                for k in 0..N {
                    let (apk, aqk) = (a[p * N + k], a[q * N + k]);
                    a[p * N + k] = c * apk - s * aqk;
                    a[q * N + k] = s * apk + c * aqk;
                }
                for k in 0..N {
                    let (vkp, vkq) = (v[k * N + p], v[k * N + q]);
                    v[k * N + p] = c * vkp - s * vkq;
                    v[k * N + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    (std::array::from_fn(|i| a[i * N + i]), v)
}

/// Sum of a slice with eight accumulators (vectorises), in f64.
fn sum8(a: &[f32]) -> f64 {
    let mut acc = [0f32; 8];
    let chunks = a.chunks_exact(8);
    let rest: f32 = chunks.remainder().iter().sum();
    for c in chunks {
        for k in 0..8 {
            acc[k] += c[k];
        }
    }
    acc.iter().map(|&v| v as f64).sum::<f64>() + rest as f64
}

/// Dot product with eight accumulators (vectorises).
fn dot8(a: &[f32], b: &[f32]) -> f64 {
    let mut acc = [0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let rest: f32 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    acc.iter().map(|&v| v as f64).sum::<f64>() + rest as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_recovers_a_known_spectrum() {
        // A = Q diag(1..10) Q^T for a rotation Q in the (0, 1) and (2, 5) planes.
        let mut a = [0f64; 100];
        for i in 0..10 {
            a[i * 10 + i] = (i + 1) as f64;
        }
        a[1] = 0.5;
        a[10] = 0.5;
        a[2 * 10 + 5] = -0.3;
        a[5 * 10 + 2] = -0.3;
        let (vals, vecs) = jacobi_eigen(a);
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
