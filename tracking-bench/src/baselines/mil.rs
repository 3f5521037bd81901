//! [`Mil`]: the Multiple Instance Learning tracker (Babenko, Yang and Belongie, "Robust
//! Object Tracking with Online Multiple Instance Learning", TPAMI 2011; CVPR 2009), with
//! OpenCV's `TrackerMIL` defaults: Haar-like features on an integral image of the grey
//! frame, online Gaussian weak classifiers, and online MILBoost selecting 50 of 250
//! features by the bag likelihood (a positive bag: the patches near the target; each
//! negative patch its own bag).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::tracker::{ImageView, Rect, Tracker, TrackerError, check_box};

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
        }
    }
}

/// One rectangle of a Haar-like feature, relative to the patch corner.
#[derive(Debug, Clone, Copy)]
struct HaarRect {
    x: usize,
    y: usize,
    w: usize,
    h: usize,
    weight: f32,
}

/// Online Gaussian stump: class-conditional Gaussians of one feature (OpenCV's
/// `ClfOnlineStump`: the mean blended first, the variance then blended with the mean
/// squared deviation from the new mean).
#[derive(Debug, Clone, Copy)]
struct Stump {
    mu: [f32; 2],
    var: [f32; 2],
    trained: bool,
}

impl Stump {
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
    }

    /// `log p(x | pos) - log p(x | neg)` under the two Gaussians.
    #[inline]
    fn classify(&self, x: f32) -> f32 {
        let l = |k: usize| {
            let d = x - self.mu[k];
            -d * d / (2.0 * self.var[k] + f32::MIN_POSITIVE) - 0.5 * self.var[k].ln()
        };
        l(1) - l(0)
    }
}

/// A patch's top-left corner, pixels.
type Corner = (usize, usize);

/// The MIL tracker.
#[derive(Debug)]
pub struct Mil {
    /// Parameters.
    pub params: MilParams,
    rng: ChaCha8Rng,
    target: Rect,
    features: Vec<Vec<HaarRect>>,
    stumps: Vec<Stump>,
    selected: Vec<usize>,
    integral: Vec<f64>,
    iw: usize,
    ih: usize,
    // Scratch: feature values of samples, feature-major.
    pos_vals: Vec<f32>,
    neg_vals: Vec<f32>,
    h_pos: Vec<f32>,
    h_neg: Vec<f32>,
}

impl Default for Mil {
    fn default() -> Self {
        Self::new(MilParams::default())
    }
}

/// Samples of `ln(1 + e^-a)` on `[0, SOFTPLUS_MAX]`.
const SOFTPLUS_N: usize = 4096;
/// Beyond this, `ln(1 + e^-a)` < 3.1e-7 and is taken as 0.
const SOFTPLUS_MAX: f32 = 15.0;

fn softplus_table() -> &'static [f32; SOFTPLUS_N + 2] {
    static T: std::sync::OnceLock<[f32; SOFTPLUS_N + 2]> = std::sync::OnceLock::new();
    T.get_or_init(|| {
        std::array::from_fn(|i| {
            let a = i as f64 * SOFTPLUS_MAX as f64 / SOFTPLUS_N as f64;
            (-a).exp().ln_1p() as f32
        })
    })
}

/// `ln(1 + e^x) = max(x, 0) + ln(1 + e^-|x|)`, the second term interpolated from a table
/// (largest error about 2e-8; the selection loop evaluates it 1.2 million times per frame).
#[inline]
fn softplus(x: f32) -> f32 {
    let a = x.abs();
    let tail = if a >= SOFTPLUS_MAX {
        0.0
    } else {
        let t = softplus_table();
        let p = a * (SOFTPLUS_N as f32 / SOFTPLUS_MAX);
        let i = p as usize;
        let f = p - i as f32;
        t[i] + f * (t[i + 1] - t[i])
    };
    x.max(0.0) + tail
}

/// `sum_i softplus(h_i + v_i)` with eight independent accumulators (the serial sum was
/// latency-bound).
fn softplus_sum(h: &[f32], v: &[f32]) -> f32 {
    let mut acc = [0f32; 8];
    let (ch, cv) = (h.chunks_exact(8), v.chunks_exact(8));
    let rest: f32 = ch
        .remainder()
        .iter()
        .zip(cv.remainder())
        .map(|(a, b)| softplus(a + b))
        .sum();
    for (a, b) in ch.zip(cv) {
        for k in 0..8 {
            acc[k] += softplus(a[k] + b[k]);
        }
    }
    acc.iter().sum::<f32>() + rest
}

impl Mil {
    /// A tracker with these parameters (start it with [`Tracker::init`]).
    pub fn new(params: MilParams) -> Self {
        Self {
            params,
            rng: ChaCha8Rng::seed_from_u64(params.seed),
            target: Rect::default(),
            features: Vec::new(),
            stumps: Vec::new(),
            selected: Vec::new(),
            integral: Vec::new(),
            iw: 0,
            ih: 0,
            pos_vals: Vec::new(),
            neg_vals: Vec::new(),
            h_pos: Vec::new(),
            h_neg: Vec::new(),
        }
    }

    fn build_integral(&mut self, frame: &ImageView<'_>) {
        let (w, h) = (frame.width, frame.height);
        self.iw = w + 1;
        self.ih = h + 1;
        self.integral.clear();
        self.integral.resize(self.iw * self.ih, 0.0);
        for y in 0..h {
            let mut row = 0.0;
            for x in 0..w {
                let i = (y * w + x) * 3;
                let g = 0.299 * frame.rgb[i] as f64
                    + 0.587 * frame.rgb[i + 1] as f64
                    + 0.114 * frame.rgb[i + 2] as f64;
                row += g;
                self.integral[(y + 1) * self.iw + x + 1] = self.integral[y * self.iw + x + 1] + row;
            }
        }
    }

    #[inline]
    fn rect_sum(&self, x: usize, y: usize, w: usize, h: usize) -> f64 {
        let iw = self.iw;
        self.integral[(y + h) * iw + x + w]
            - self.integral[y * iw + x + w]
            - self.integral[(y + h) * iw + x]
            + self.integral[y * iw + x]
    }

    /// Value of feature `f` on the patch with corner `(px, py)` (inside the image).
    #[inline]
    fn feature(&self, f: usize, px: usize, py: usize) -> f32 {
        self.features[f]
            .iter()
            .map(|r| {
                r.weight as f64 * self.rect_sum(px + r.x, py + r.y, r.w, r.h) / (r.w * r.h) as f64
            })
            .sum::<f64>() as f32
    }

    /// Patch corners whose offset from `center` is within `[inner, outer)`, inside the
    /// image; at most `max` of them (a random subset).
    fn sample(
        &mut self,
        corner: (f64, f64),
        inner: f64,
        outer: f64,
        max: usize,
    ) -> Vec<(usize, usize)> {
        let (bw, bh) = (
            self.target.w.round() as usize,
            self.target.h.round() as usize,
        );
        let (cx, cy) = (corner.0.round() as isize, corner.1.round() as isize);
        let r = outer.ceil() as isize;
        let mut v = Vec::new();
        for dy in -r..=r {
            for dx in -r..=r {
                let d = ((dx * dx + dy * dy) as f64).sqrt();
                if d < inner || d >= outer {
                    continue;
                }
                let (x, y) = (cx + dx, cy + dy);
                if x < 0 || y < 0 || x as usize + bw > self.iw - 1 || y as usize + bh > self.ih - 1
                {
                    continue;
                }
                v.push((x as usize, y as usize));
            }
        }
        if v.len() > max {
            // Partial Fisher-Yates: a uniform random subset of `max`.
            for i in 0..max {
                let j = self.rng.random_range(i..v.len());
                v.swap(i, j);
            }
            v.truncate(max);
        }
        v
    }

    /// Online MILBoost: update every weak classifier, then greedily select the features
    /// that maximise the bag log-likelihood.
    fn learn(&mut self, pos: &[(usize, usize)], neg: &[(usize, usize)]) {
        let nf = self.features.len();
        let (np, nn) = (pos.len(), neg.len());
        let mut pv = std::mem::take(&mut self.pos_vals);
        let mut nv = std::mem::take(&mut self.neg_vals);
        pv.resize(nf * np, 0.0);
        nv.resize(nf * nn, 0.0);
        for f in 0..nf {
            for (k, &(x, y)) in pos.iter().enumerate() {
                pv[f * np + k] = self.feature(f, x, y);
            }
            for (k, &(x, y)) in neg.iter().enumerate() {
                nv[f * nn + k] = self.feature(f, x, y);
            }
            let lr = self.params.learning_rate;
            self.stumps[f].update(&pv[f * np..(f + 1) * np], &nv[f * nn..(f + 1) * nn], lr);
            // Replace the values by the classifier outputs h_f(x).
            let s = self.stumps[f];
            for v in pv[f * np..(f + 1) * np]
                .iter_mut()
                .chain(nv[f * nn..(f + 1) * nn].iter_mut())
            {
                *v = s.classify(*v);
            }
        }
        self.h_pos.clear();
        self.h_pos.resize(np, 0.0);
        self.h_neg.clear();
        self.h_neg.resize(nn, 0.0);
        self.selected.clear();
        let mut used = vec![false; nf];
        for _ in 0..self.params.num_selected.min(nf) {
            let mut best = (f32::INFINITY, 0);
            for f in 0..nf {
                if used[f] {
                    continue;
                }
                // Positive bag: p = 1 - prod(1 - sigma(H + h)) = 1 - exp(-sum softplus(H + h)).
                let s = softplus_sum(&self.h_pos, &pv[f * np..(f + 1) * np]);
                let p_bag = 1.0 - (-s).exp();
                let pos_nll = -(p_bag + 1e-5).ln();
                // Negatives: -log(1 - sigma(H + h)) = softplus(H + h) (OpenCV adds 1e-5
                // inside the log; immaterial except where it saturates).
                let neg_nll = softplus_sum(&self.h_neg, &nv[f * nn..(f + 1) * nn]);
                // OpenCV weighs the two terms by their sample counts.
                let nll = pos_nll / np.max(1) as f32 + neg_nll / nn.max(1) as f32;
                if nll < best.0 {
                    best = (nll, f);
                }
            }
            let f = best.1;
            used[f] = true;
            self.selected.push(f);
            for (h, v) in self.h_pos.iter_mut().zip(&pv[f * np..(f + 1) * np]) {
                *h += v;
            }
            for (h, v) in self.h_neg.iter_mut().zip(&nv[f * nn..(f + 1) * nn]) {
                *h += v;
            }
        }
        self.pos_vals = pv;
        self.neg_vals = nv;
    }

    /// OpenCV's `TrackerSamplerCSC` in its `MODE_INIT_POS` and `MODE_INIT_NEG` modes,
    /// which `TrackerMIL` uses both at initialisation and after every detection: all
    /// corners within `init_in_radius` as positives, and `init_max_neg` random corners
    /// from the annulus between `1.5 init_in_radius` and `2 search_window` as negatives.
    fn training_samples(&mut self) -> (Vec<Corner>, Vec<Corner>) {
        let p = self.params;
        let c = self.corner();
        let pos = self.sample(c, 0.0, p.init_in_radius, usize::MAX);
        let neg = self.sample(
            c,
            1.5 * p.init_in_radius,
            2.0 * p.search_window,
            p.init_max_neg,
        );
        (pos, neg)
    }

    fn corner(&self) -> (f64, f64) {
        (self.target.x, self.target.y)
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
        // The feature pool: 2-6 rectangles each, random placement and weight in [-1, 1]
        // (Babenko's `HaarFtr::generate`).
        self.features = (0..self.params.num_features)
            .map(|_| {
                let n = self.rng.random_range(2..=6);
                (0..n)
                    .map(|_| {
                        let x = self.rng.random_range(0..bw - 2);
                        let y = self.rng.random_range(0..bh - 2);
                        let w = self.rng.random_range(1..=(bw - x - 1).max(1));
                        let h = self.rng.random_range(1..=(bh - y - 1).max(1));
                        HaarRect {
                            x,
                            y,
                            w,
                            h,
                            weight: self.rng.random_range(-1.0..1.0),
                        }
                    })
                    .collect()
            })
            .collect();
        self.stumps = vec![
            Stump {
                mu: [0.0; 2],
                var: [1.0; 2],
                trained: false,
            };
            self.params.num_features
        ];
        self.build_integral(&frame);
        let (pos, neg) = self.training_samples();
        self.learn(&pos, &neg);
        Ok(())
    }

    fn update(&mut self, frame: ImageView<'_>) -> Option<(Rect, f64)> {
        if self.features.is_empty() || frame.width + 1 != self.iw || frame.height + 1 != self.ih {
            return None;
        }
        self.build_integral(&frame);
        let p = self.params;
        let c = self.corner();
        let candidates = self.sample(c, 0.0, p.search_window, usize::MAX);
        let mut best = (f32::NEG_INFINITY, c);
        for &(x, y) in &candidates {
            let h: f32 = self
                .selected
                .iter()
                .map(|&f| self.stumps[f].classify(self.feature(f, x, y)))
                .sum();
            if h > best.0 {
                best = (h, (x as f64, y as f64));
            }
        }
        if !best.0.is_finite() {
            return None;
        }
        self.target.x = best.1.0;
        self.target.y = best.1.1;
        let (pos, neg) = self.training_samples();
        self.learn(&pos, &neg);
        // Confidence: the boosted classifier's probability sigma(H) at the chosen patch.
        let conf = 1.0 / (1.0 + (-best.0 as f64).exp());
        Some((self.target, conf))
    }

    fn name(&self) -> &'static str {
        "mil"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_softplus_table_matches_the_function() {
        for k in -4000..4000 {
            let x = k as f32 * 0.01;
            let exact = (x as f64).exp().ln_1p();
            assert!(
                (softplus(x) as f64 - exact).abs() < 1e-6 * (1.0 + exact),
                "x = {x}"
            );
        }
    }
}
