//! The KCF's numeric kernels: the colour-names PCA's eigen-solvers and the tracker's
//! inner loops, each compiled for the widest instruction set the CPU has
//! ([`crate::simd`]).

use rustfft::num_complex::Complex32;

use crate::approx::exp_neg;
use crate::tracker::ImageView;
use crate::{color_names, simd};

/// The top `k` eigenpairs of a symmetric 10x10 matrix by orthogonal (subspace) iteration
/// from the columns of `start` (`10 x k`, row-major): eigenvalues in the first `k` slots
/// (the rest 0 or below), eigenvectors as the first `k` columns.
pub(super) fn subspace_iteration(
    a: &[f64; 100],
    start: &[f32],
    k: usize,
) -> ([f64; 10], [f64; 100]) {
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
pub(super) fn symmetric_eigen(a: [f64; 100]) -> ([f64; 10], [f64; 100]) {
    let e = nalgebra::SymmetricEigen::new(nalgebra::SMatrix::<f64, 10, 10>::from_row_slice(&a));
    (
        std::array::from_fn(|i| e.eigenvalues[i]),
        std::array::from_fn(|i| e.eigenvectors[(i / 10, i % 10)]),
    )
}

simd::dispatched! {
    /// Sum of a slice with sixteen accumulators (vectorises), in f64.
    pub(super) fn sum8(a: &[f32]) -> f64 {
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
    pub(super) fn dot8(a: &[f32], b: &[f32]) -> f64 {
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
    pub(super) fn extract_features(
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
    pub(super) fn project(gray: &[f32], cn: &[f32], proj: &[f32], k: usize, out: &mut [f32]) -> () {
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
    pub(super) fn blend(z: &mut [f32], x: &[f32], eta: f32) -> () {
        for (z, x) in z.iter_mut().zip(x) {
            *z = (1.0 - eta) * *z + eta * x;
        }
    }
}

simd::dispatched! {
    /// `out = a + i b` (`b` absent: 0).
    pub(super) fn pack(out: &mut [Complex32], a: &[f32], b: Option<&[f32]>) -> () {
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
    pub(super) fn add_norm_sq(acc: &mut [f32], spec: &[Complex32]) -> () {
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
pub(super) fn mirror_rows<T, U>(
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
pub(super) fn mirrored<'a, U>(
    here: &'a [U],
    mirror: &'a [U],
) -> impl Iterator<Item = (&'a U, &'a U)> {
    std::iter::once((&here[0], &mirror[0])).chain(here[1..].iter().zip(mirror[1..].iter().rev()))
}

simd::dispatched! {
    /// `cross[k] += Im(S[-k] S[k]) / 2` on a transposed `rows x cols` spectrum.
    pub(super) fn add_mirror_products(cross: &mut [f32], spec: &[Complex32], rows: usize, cols: usize) -> () {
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

    pub(super) fn finish_correlation(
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
    pub(super) fn gaussian_kernel(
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
    pub(super) fn blend_model(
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
    pub(super) fn response_spectrum(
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
