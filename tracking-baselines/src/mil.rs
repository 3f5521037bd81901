//! [`Mil`]: the Multiple Instance Learning tracker (Babenko, Yang and Belongie, "Robust
//! Object Tracking with Online Multiple Instance Learning", TPAMI 2011; CVPR 2009), with
//! OpenCV's `TrackerMIL` defaults: Haar-like features on an integral image of the grey
//! frame, online Gaussian weak classifiers, and online MILBoost selecting 50 of 250
//! features by the bag likelihood (a positive bag: the patches near the target; each
//! negative patch its own bag).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::approx::{exp_neg, ln_pos};
use crate::simd;
use crate::tracker::{ImageView, Rect, Tracker, TrackerError, check_box};

/// MIL's parameters. `Default` is OpenCV's `TrackerMIL::Params()`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MilParams {
    /// Radius of the positive samples at initialisation, pixels (OpenCV 3).
    pub init_in_radius: f64,
    /// Negative samples at initialisation (OpenCV 65).
    pub init_max_neg: usize,
    /// Radius of the search window in each new frame, pixels (OpenCV 25).
    pub search_window: f64,
    /// Radius of the positive samples of `MODE_TRACK_POS` (OpenCV 4; like OpenCV's
    /// `TrackerMIL`, which samples in the `MODE_INIT_*` modes after each detection too,
    /// this tracker does not use it).
    pub track_in_radius: f64,
    /// Most positive samples of `MODE_TRACK_POS` (OpenCV 100000; unused, as above).
    pub track_max_pos: usize,
    /// Negative samples of `MODE_TRACK_NEG` (OpenCV 65; unused, as above).
    pub track_max_neg: usize,
    /// Haar-like features in the pool (OpenCV 250).
    pub num_features: usize,
    /// Features selected by MILBoost (OpenCV's `ClfMilBoost` default 50).
    pub num_selected: usize,
    /// Weight of the old statistics in the weak classifiers' update (OpenCV 0.85).
    pub learning_rate: f32,
    /// Seed of the feature pool and the negative sampling.
    pub seed: u64,
    /// The image the features sum (OpenCV: the frame's first channel).
    pub image: MilImage,
    /// How the feature pool is drawn (OpenCV: its five Haar types).
    pub pool: HaarPool,
}

/// The single-channel image MIL's integral image is built from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MilImage {
    /// The blue channel: what OpenCV's `TrackerMIL` integrates, which keeps the first
    /// channel of the frame it is given (blue, in the BGR frames OpenCV's readers give).
    #[default]
    Blue,
    /// BT.601 luma, rounded as OpenCV's `cvtColor` rounds it (Babenko's grey frames).
    Luma,
}

/// How the pool of Haar-like features is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HaarPool {
    /// OpenCV's `CvHaarEvaluator` generator: one of five classic types with equal
    /// probability (two rectangles side by side or stacked, three in a 1:2:1 row or
    /// column, a 2x2 checkerboard), integer weights (1, -1, -2) over each rectangle's
    /// area, a uniform position and base sizes `(1 - sqrt(1 - u)) x` the patch size,
    /// redrawn until the feature fits the patch and covers at least 9 pixels.
    #[default]
    OpenCv,
    /// Babenko's `HaarFtr::generate`: 2-6 rectangles of random place and size, each with
    /// a random weight in [-1, 1] over its area.
    Babenko,
}

impl Default for MilParams {
    fn default() -> Self {
        Self {
            init_in_radius: 3.0,
            init_max_neg: 65,
            search_window: 25.0,
            track_in_radius: 4.0,
            track_max_pos: 100_000,
            track_max_neg: 65,
            num_features: 250,
            num_selected: 50,
            learning_rate: 0.85,
            seed: 0,
            image: MilImage::Blue,
            pool: HaarPool::OpenCv,
        }
    }
}

/// A rectangle of a Haar-like feature, ready to evaluate on the integral image: the offsets of its four corners
/// from the patch corner's index, and `weight / area`.
#[derive(Debug, Clone, Copy)]
struct RectTap {
    tl: usize,
    tr: usize,
    bl: usize,
    br: usize,
    scale: f32,
}

/// Online Gaussian stump: class-conditional Gaussians of one feature (OpenCV's
/// `ClfOnlineStump`: the mean blended first, the variance then blended with the mean
/// squared deviation from the new mean).
#[derive(Debug, Clone, Copy)]
struct Stump {
    mu: [f32; 2],
    var: [f32; 2],
    trained: bool,
    // Cached by `refresh`: 1 / (2 var_k) and 0.5 (ln var_0 - ln var_1).
    inv2v: [f32; 2],
    c: f32,
}

impl Stump {
    fn new() -> Self {
        let mut s = Self {
            mu: [0.0; 2],
            var: [1.0; 2],
            trained: false,
            inv2v: [0.0; 2],
            c: 0.0,
        };
        s.refresh();
        s
    }

    fn refresh(&mut self) {
        self.inv2v = self.var.map(|v| 1.0 / (2.0 * v + f32::MIN_POSITIVE));
        self.c = 0.5 * (self.var[0].ln() - self.var[1].ln());
    }

    fn update(&mut self, pos: &[f32], neg: &[f32], lr: f32) {
        for (k, xs) in [(1usize, pos), (0, neg)] {
            if xs.is_empty() {
                continue;
            }
            let n = xs.len() as f32;
            let m = xs.iter().sum::<f32>() / n;
            if self.trained {
                self.mu[k] = lr * self.mu[k] + (1.0 - lr) * m;
                let mu = self.mu[k];
                let msd = xs.iter().map(|x| (x - mu) * (x - mu)).sum::<f32>() / n;
                self.var[k] = lr * self.var[k] + (1.0 - lr) * msd;
            } else {
                self.mu[k] = m;
                self.var[k] = xs.iter().map(|x| (x - m) * (x - m)).sum::<f32>() / n + 1e-9;
            }
        }
        self.trained = true;
        self.refresh();
    }

    /// `log p(x | pos) - log p(x | neg)` under the two Gaussians.
    #[inline(always)]
    fn classify(&self, x: f32) -> f32 {
        let (d1, d0) = (x - self.mu[1], x - self.mu[0]);
        d0 * d0 * self.inv2v[0] - d1 * d1 * self.inv2v[1] + self.c
    }
}

/// A patch's top-left corner, pixels.
type Corner = (usize, usize);

/// The MIL tracker. All buffers are sized at `init`; `update` allocates nothing.
#[derive(Debug)]
pub struct Mil {
    /// Parameters.
    pub params: MilParams,
    rng: ChaCha8Rng,
    target: Rect,
    // The feature pool, flattened: feature `f` is `taps[starts[f]..starts[f + 1]]`.
    taps: Vec<RectTap>,
    starts: Vec<usize>,
    stumps: Vec<Stump>,
    selected: Vec<usize>,
    // Integral image of the grey frame, `(w + 1) x (h + 1)`, exact in wrapping u32.
    integral: Vec<u32>,
    iw: usize,
    ih: usize,
    // Scratch.
    pos: Vec<Corner>,
    neg: Vec<Corner>,
    pos_vals: Vec<f32>,
    neg_vals: Vec<f32>,
    h_pos: Vec<f32>,
    h_neg: Vec<f32>,
    used: Vec<bool>,
    nll: Vec<f32>,
    fp: Vec<f32>,
    fn_: Vec<f32>,
    row_feature: Vec<f32>,
    scores: Vec<f32>,
}

impl Default for Mil {
    fn default() -> Self {
        Self::new(MilParams::default())
    }
}

/// Samples between two folds of the lane products into logarithms (each factor is at
/// most 2, so a product stays below 2^64).
const FOLD: usize = 64;

/// Per lane, `sum_j softplus(h_j + v[j][lane])` over the rows `v` (16 lanes each), with
/// `softplus(x) = max(x, 0) + ln(1 + e^-|x|)`: the first terms summed, the second as the
/// logarithm of the product of the factors (one logarithm per 64 samples, not per sample).
#[inline(always)]
fn softplus_sums(h: &[f32], v: &[f32], stride: usize, lanes: usize) -> [f32; 16] {
    let (mut lin, mut prod, mut logs) = ([0f32; 16], [1f32; 16], [0f32; 16]);
    for (j, &hj) in h.iter().enumerate() {
        if j > 0 && j % FOLD == 0 {
            for k in 0..16 {
                logs[k] += ln_pos(prod[k]);
                prod[k] = 1.0;
            }
        }
        let row = &v[j * stride + lanes..][..16];
        for k in 0..16 {
            let x = hj + row[k];
            lin[k] += x.max(0.0);
            prod[k] *= 1.0 + exp_neg(x.abs());
        }
    }
    std::array::from_fn(|k| lin[k] + (logs[k] + ln_pos(prod[k])))
}

simd::dispatched! {
    /// The bag negative log-likelihood of adding each feature to the strong classifier,
    /// sixteen features at a time: `h_pos`, `h_neg` are the strong classifier's outputs on
    /// the samples, `pv`, `nv` each feature's weak outputs, sample-major with `stride`
    /// (a multiple of 16) features per row; `out` gets `INFINITY` for used features.
    fn bag_nll(
        h_pos: &[f32],
        pv: &[f32],
        h_neg: &[f32],
        nv: &[f32],
        stride: usize,
        used: &[bool],
        out: &mut [f32],
    ) -> () {
        let (np, nn) = (h_pos.len().max(1) as f32, h_neg.len().max(1) as f32);
        for c in 0..stride / 16 {
            let lanes = 16 * c;
            // Positive bag: p = 1 - prod(1 - sigma(H + h)) = 1 - exp(-sum softplus(H + h)).
            let sp = softplus_sums(h_pos, pv, stride, lanes);
            // Negatives: -log(1 - sigma(H + h)) = softplus(H + h) (OpenCV adds 1e-5
            // inside the log; immaterial except where it saturates).
            let sn = softplus_sums(h_neg, nv, stride, lanes);
            let o = &mut out[lanes..lanes + 16];
            let u = &used[lanes..lanes + 16];
            for k in 0..16 {
                let p_bag = 1.0 - exp_neg(sp[k]);
                let pos_nll = -ln_pos(p_bag + 1e-5);
                // OpenCV weighs the two terms by their sample counts.
                let nll = pos_nll / np + sn[k] / nn;
                o[k] = if u[k] { f32::INFINITY } else { nll };
            }
        }
    }
}

simd::dispatched! {
    /// `out[x] += scale * rect sum` for a row of patch corners starting at index `base`
    /// of the integral image (wrapping arithmetic: exact for any rectangle under 2^24
    /// pixels of u8).
    fn add_rect_row(integral: &[u32], base: usize, t: RectTap, out: &mut [f32]) -> () {
        let n = out.len();
        let (a, b) = (&integral[base + t.tl..][..n], &integral[base + t.tr..][..n]);
        let (c, d) = (&integral[base + t.bl..][..n], &integral[base + t.br..][..n]);
        for i in 0..n {
            let s = d[i].wrapping_sub(b[i]).wrapping_sub(c[i]).wrapping_add(a[i]);
            out[i] += t.scale * s as f32;
        }
    }
}

simd::dispatched! {
    /// `scores[x] += stump(feature[x])`.
    fn add_classified(s: Stump, feature: &[f32], scores: &mut [f32]) -> () {
        for (o, &x) in scores.iter_mut().zip(feature) {
            *o += s.classify(x);
        }
    }
}

/// A Haar-like feature: rectangles `(x, y, w, h, weight)` inside a patch.
type Haar = Vec<(usize, usize, usize, usize, f32)>;

/// Draws of [`opencv_haar`] before a patch is declared too small (OpenCV loops forever).
const MAX_DRAWS: usize = 100_000;

/// One feature of OpenCV's generator (see [`HaarPool::OpenCv`]) for a `bw x bh` patch;
/// `None` when none fitted in [`MAX_DRAWS`] draws.
fn opencv_haar(rng: &mut ChaCha8Rng, bw: usize, bh: usize) -> Option<Haar> {
    for _ in 0..MAX_DRAWS {
        let (px, py) = (rng.random_range(0..bw), rng.random_range(0..bh));
        let base = |rng: &mut ChaCha8Rng, len: usize| {
            let u: f64 = rng.random_range(0.0..1.0);
            ((1.0 - (1.0 - u).sqrt()) * len as f64) as usize
        };
        let (w, h) = (base(rng, bw), base(rng, bh));
        let kind = rng.random_range(0..5u8);
        // (columns, rows) of base cells the feature spans.
        let (fw, fh) = [(1, 2), (2, 1), (1, 4), (4, 1), (2, 2)][kind as usize];
        if px + w * fw >= bw || py + h * fh >= bh || w * fw * h * fh < 9 {
            continue;
        }
        return Some(match kind {
            0 => vec![(px, py, w, h, 1.0), (px, py + h, w, h, -1.0)],
            1 => vec![(px, py, w, h, 1.0), (px + w, py, w, h, -1.0)],
            2 => vec![
                (px, py, w, h, 1.0),
                (px, py + h, w, 2 * h, -2.0),
                (px, py + 3 * h, w, h, 1.0),
            ],
            3 => vec![
                (px, py, w, h, 1.0),
                (px + w, py, 2 * w, h, -2.0),
                (px + 3 * w, py, w, h, 1.0),
            ],
            _ => vec![
                (px, py, w, h, 1.0),
                (px + w, py, w, h, -1.0),
                (px, py + h, w, h, -1.0),
                (px + w, py + h, w, h, 1.0),
            ],
        });
    }
    None
}

/// One feature of Babenko's generator (see [`HaarPool::Babenko`]).
fn babenko_haar(rng: &mut ChaCha8Rng, bw: usize, bh: usize) -> Haar {
    let n = rng.random_range(2..=6);
    (0..n)
        .map(|_| {
            let x = rng.random_range(0..bw - 2);
            let y = rng.random_range(0..bh - 2);
            let w = rng.random_range(1..=(bw - x - 1).max(1));
            let h = rng.random_range(1..=(bh - y - 1).max(1));
            (x, y, w, h, rng.random_range(-1.0..1.0))
        })
        .collect()
}

impl Mil {
    /// A tracker with these parameters (start it with [`Tracker::init`]).
    pub fn new(params: MilParams) -> Self {
        Self {
            params,
            rng: ChaCha8Rng::seed_from_u64(params.seed),
            target: Rect::default(),
            taps: Vec::new(),
            starts: Vec::new(),
            stumps: Vec::new(),
            selected: Vec::new(),
            integral: Vec::new(),
            iw: 0,
            ih: 0,
            pos: Vec::new(),
            neg: Vec::new(),
            pos_vals: Vec::new(),
            neg_vals: Vec::new(),
            h_pos: Vec::new(),
            h_neg: Vec::new(),
            used: Vec::new(),
            nll: Vec::new(),
            fp: Vec::new(),
            fn_: Vec::new(),
            row_feature: Vec::new(),
            scores: Vec::new(),
        }
    }

    /// The integral image of the frame's blue channel or of its luma (converted as
    /// OpenCV's `cvtColor` does for 8-bit images: BT.601 weights in 14-bit fixed point,
    /// rounded), as [`MilParams::image`] says.
    fn build_integral(&mut self, frame: &ImageView<'_>) {
        let luma = self.params.image == MilImage::Luma;
        let (w, h) = (frame.width, frame.height);
        self.iw = w + 1;
        self.ih = h + 1;
        self.integral.clear();
        self.integral.resize(self.iw * self.ih, 0);
        let iw = self.iw;
        for y in 0..h {
            let mut row = 0u32;
            let src = &frame.rgb[y * w * 3..(y + 1) * w * 3];
            let (above, below) = self.integral[y * iw..(y + 2) * iw].split_at_mut(iw);
            for x in 0..w {
                let p = &src[x * 3..x * 3 + 3];
                let g = if luma {
                    (p[0] as u32 * 4899 + p[1] as u32 * 9617 + p[2] as u32 * 1868 + 8192) >> 14
                } else {
                    p[2] as u32
                };
                row = row.wrapping_add(g);
                below[x + 1] = above[x + 1].wrapping_add(row);
            }
        }
    }

    /// Value of feature `f` on the patch with corner `(px, py)` (inside the image).
    #[inline]
    fn feature(&self, f: usize, px: usize, py: usize) -> f32 {
        let base = py * self.iw + px;
        let ii = &self.integral;
        self.taps[self.starts[f]..self.starts[f + 1]]
            .iter()
            .map(|t| {
                let s = ii[base + t.br]
                    .wrapping_sub(ii[base + t.tr])
                    .wrapping_sub(ii[base + t.bl])
                    .wrapping_add(ii[base + t.tl]);
                t.scale * s as f32
            })
            .sum()
    }

    /// Whether a corner offset `(dx, dy)` lies in the annulus `[inner, outer)`.
    #[inline]
    fn in_annulus(dx: isize, dy: isize, inner: f64, outer: f64) -> bool {
        let d = ((dx * dx + dy * dy) as f64).sqrt();
        d >= inner && d < outer
    }

    /// The range of corners `c + [-r, r]` that keep a `len`-pixel box inside `size`
    /// pixels (empty when none does).
    fn corner_range(c: isize, r: isize, len: usize, size: usize) -> std::ops::Range<isize> {
        let hi = size as isize - len as isize;
        (c - r).max(0)..(c + r).min(hi) + 1
    }

    /// Fills `out` with the patch corners whose offset from `corner` is within
    /// `[inner, outer)`, inside the image; at most `max` of them (a random subset).
    fn sample_into(
        &mut self,
        out: &mut Vec<Corner>,
        corner: (f64, f64),
        inner: f64,
        outer: f64,
        max: usize,
    ) {
        let (bw, bh) = self.box_size();
        let (cx, cy) = (corner.0.round() as isize, corner.1.round() as isize);
        let r = outer.ceil() as isize;
        out.clear();
        for y in Self::corner_range(cy, r, bh, self.ih - 1) {
            for x in Self::corner_range(cx, r, bw, self.iw - 1) {
                if Self::in_annulus(x - cx, y - cy, inner, outer) {
                    out.push((x as usize, y as usize));
                }
            }
        }
        if out.len() > max {
            // Partial Fisher-Yates: a uniform random subset of `max`.
            for i in 0..max {
                let j = self.rng.random_range(i..out.len());
                out.swap(i, j);
            }
            out.truncate(max);
        }
    }

    fn box_size(&self) -> (usize, usize) {
        (
            self.target.w.round() as usize,
            self.target.h.round() as usize,
        )
    }

    /// Online MILBoost on the samples in `self.pos` and `self.neg`: update every weak
    /// classifier, then greedily select the features that maximise the bag log-likelihood.
    fn learn(&mut self) {
        let nf = self.stumps.len();
        // Weak outputs sample-major, features padded to a multiple of 16 (the padding
        // lanes are marked used, so they are never selected).
        let stride = nf.div_ceil(16) * 16;
        let (np, nn) = (self.pos.len(), self.neg.len());
        let mut pv = std::mem::take(&mut self.pos_vals);
        let mut nv = std::mem::take(&mut self.neg_vals);
        pv.clear();
        pv.resize(stride * np, 0.0);
        nv.clear();
        nv.resize(stride * nn, 0.0);
        let lr = self.params.learning_rate;
        let (mut fp, mut fn_) = (std::mem::take(&mut self.fp), std::mem::take(&mut self.fn_));
        fp.resize(np, 0.0);
        fn_.resize(nn, 0.0);
        for f in 0..nf {
            for (v, &(x, y)) in fp.iter_mut().zip(&self.pos) {
                *v = self.feature(f, x, y);
            }
            for (v, &(x, y)) in fn_.iter_mut().zip(&self.neg) {
                *v = self.feature(f, x, y);
            }
            self.stumps[f].update(&fp, &fn_, lr);
            // Store the classifier outputs h_f(x).
            let s = self.stumps[f];
            for (j, &x) in fp.iter().enumerate() {
                pv[j * stride + f] = s.classify(x);
            }
            for (j, &x) in fn_.iter().enumerate() {
                nv[j * stride + f] = s.classify(x);
            }
        }
        self.fp = fp;
        self.fn_ = fn_;
        self.h_pos.clear();
        self.h_pos.resize(np, 0.0);
        self.h_neg.clear();
        self.h_neg.resize(nn, 0.0);
        self.selected.clear();
        self.used.clear();
        self.used.resize(stride, false);
        self.used[nf..].iter_mut().for_each(|u| *u = true);
        self.nll.resize(stride, 0.0);
        for _ in 0..self.params.num_selected.min(nf) {
            bag_nll(
                &self.h_pos,
                &pv,
                &self.h_neg,
                &nv,
                stride,
                &self.used,
                &mut self.nll,
            );
            let mut best = (f32::INFINITY, 0);
            for (f, &nll) in self.nll[..nf].iter().enumerate() {
                if !self.used[f] && nll < best.0 {
                    best = (nll, f);
                }
            }
            let f = best.1;
            self.used[f] = true;
            self.selected.push(f);
            for (j, h) in self.h_pos.iter_mut().enumerate() {
                *h += pv[j * stride + f];
            }
            for (j, h) in self.h_neg.iter_mut().enumerate() {
                *h += nv[j * stride + f];
            }
        }
        self.pos_vals = pv;
        self.neg_vals = nv;
    }

    /// OpenCV's `TrackerSamplerCSC` in its `MODE_INIT_POS` and `MODE_INIT_NEG` modes,
    /// which `TrackerMIL` uses both at initialisation and after every detection: all
    /// corners within `init_in_radius` as positives, and `init_max_neg` random corners
    /// from the annulus between `1.5 init_in_radius` and `2 search_window` as negatives.
    fn training_samples(&mut self) {
        let p = self.params;
        let c = self.corner();
        let mut pos = std::mem::take(&mut self.pos);
        let mut neg = std::mem::take(&mut self.neg);
        self.sample_into(&mut pos, c, 0.0, p.init_in_radius, usize::MAX);
        self.sample_into(
            &mut neg,
            c,
            1.5 * p.init_in_radius,
            2.0 * p.search_window,
            p.init_max_neg,
        );
        self.pos = pos;
        self.neg = neg;
    }

    fn corner(&self) -> (f64, f64) {
        (self.target.x, self.target.y)
    }

    /// The boosted classifier `H = sum_selected h_f` at every corner within
    /// `search_window` of the current one, evaluated row by row over the bounding square
    /// of the disc; the best corner (the first in row-major order on ties) and its score.
    fn detect(&mut self) -> Option<(f32, Corner)> {
        let (bw, bh) = self.box_size();
        let c = self.corner();
        let (cx, cy) = (c.0.round() as isize, c.1.round() as isize);
        let outer = self.params.search_window;
        let r = outer.ceil() as isize;
        let (xs, ys) = (
            Self::corner_range(cx, r, bw, self.iw - 1),
            Self::corner_range(cy, r, bh, self.ih - 1),
        );
        if xs.is_empty() || ys.is_empty() {
            return None;
        }
        let len = xs.len();
        let mut best: Option<(f32, Corner)> = None;
        for y in ys {
            self.scores.clear();
            self.scores.resize(len, 0.0);
            let base = y as usize * self.iw + xs.start as usize;
            for &f in &self.selected {
                self.row_feature.clear();
                self.row_feature.resize(len, 0.0);
                for &t in &self.taps[self.starts[f]..self.starts[f + 1]] {
                    add_rect_row(&self.integral, base, t, &mut self.row_feature);
                }
                add_classified(self.stumps[f], &self.row_feature, &mut self.scores);
            }
            for (i, x) in xs.clone().enumerate() {
                let h = self.scores[i];
                if Self::in_annulus(x - cx, y - cy, 0.0, outer) && best.is_none_or(|(b, _)| h > b) {
                    best = Some((h, (x as usize, y as usize)));
                }
            }
        }
        best
    }
}

impl Tracker for Mil {
    fn init(&mut self, frame: ImageView<'_>, bbox: Rect) -> Result<(), TrackerError> {
        check_box(&frame, bbox)?;
        let (bw, bh) = (
            bbox.w.round().max(4.0) as usize,
            bbox.h.round().max(4.0) as usize,
        );
        if bw >= frame.width || bh >= frame.height {
            return Err(TrackerError::BadBox(bbox, frame.width, frame.height));
        }
        self.rng = ChaCha8Rng::seed_from_u64(self.params.seed);
        self.target = Rect::new(
            bbox.x.round().clamp(0.0, (frame.width - bw) as f64),
            bbox.y.round().clamp(0.0, (frame.height - bh) as f64),
            bw as f64,
            bh as f64,
        );
        self.build_integral(&frame);
        self.taps.clear();
        self.starts.clear();
        self.starts.push(0);
        for _ in 0..self.params.num_features {
            let rects = match self.params.pool {
                HaarPool::OpenCv => {
                    opencv_haar(&mut self.rng, bw, bh).ok_or(TrackerError::BoxTooSmall(bw, bh))?
                }
                HaarPool::Babenko => babenko_haar(&mut self.rng, bw, bh),
            };
            let iw = self.iw;
            self.taps
                .extend(rects.iter().map(|&(x, y, w, h, weight)| RectTap {
                    tl: y * iw + x,
                    tr: y * iw + x + w,
                    bl: (y + h) * iw + x,
                    br: (y + h) * iw + x + w,
                    scale: weight / (w * h) as f32,
                }));
            self.starts.push(self.taps.len());
        }
        self.stumps = vec![Stump::new(); self.params.num_features];
        self.training_samples();
        self.learn();
        Ok(())
    }

    fn update(&mut self, frame: ImageView<'_>) -> Option<(Rect, f64)> {
        if self.stumps.is_empty() || frame.width + 1 != self.iw || frame.height + 1 != self.ih {
            return None;
        }
        self.build_integral(&frame);
        let (score, (x, y)) = self.detect()?;
        if !score.is_finite() {
            return None;
        }
        self.target.x = x as f64;
        self.target.y = y as f64;
        self.training_samples();
        self.learn();
        // Confidence: the boosted classifier's probability sigma(H) at the chosen patch.
        let conf = 1.0 / (1.0 + (-score as f64).exp());
        Some((self.target, conf))
    }

    fn name(&self) -> &'static str {
        "mil"
    }
}

#[cfg(test)]
mod tests;
