//! Unit tests of the parent module.

use super::*;

#[test]
fn softplus_sums_match_the_function() {
    // Sample counts around the fold; values up to +-60 (saturated both ways).
    for n in [0usize, 1, 25, 65, FOLD, FOLD + 1, 3 * FOLD + 5] {
        let stride = 32;
        let h: Vec<f32> = (0..n).map(|i| (i as f32 * 0.37).sin() * 40.0).collect();
        let v: Vec<f32> = (0..n * stride)
            .map(|i| (i as f32 * 1.3).cos() * 20.0)
            .collect();
        let got = softplus_sums(&h, &v, stride, 16);
        for k in 0..16 {
            let want: f64 = (0..n)
                .map(|j| ((h[j] + v[j * stride + 16 + k]) as f64).exp().ln_1p())
                .sum();
            assert!(
                (got[k] as f64 - want).abs() <= 2e-6 * want + 1e-5,
                "n = {n}, lane {k}: {} vs {want}",
                got[k]
            );
        }
    }
}

#[test]
fn bag_likelihoods_are_the_same_on_every_instruction_set() {
    let (np, nn, stride) = (25, 65, 48);
    let h_pos: Vec<f32> = (0..np).map(|i| (i as f32).sin() * 3.0).collect();
    let h_neg: Vec<f32> = (0..nn).map(|i| (i as f32 * 0.7).cos() * 3.0).collect();
    let pv: Vec<f32> = (0..np * stride)
        .map(|i| (i as f32 * 0.11).sin() * 8.0)
        .collect();
    let nv: Vec<f32> = (0..nn * stride)
        .map(|i| (i as f32 * 0.13).cos() * 8.0)
        .collect();
    let used: Vec<bool> = (0..stride).map(|f| f % 7 == 3).collect();
    let mut out = vec![0.0; stride];
    bag_nll(&h_pos, &pv, &h_neg, &nv, stride, &used, &mut out);
    for f in 0..stride {
        if used[f] {
            assert_eq!(out[f], f32::INFINITY);
            continue;
        }
        let sp = |j: usize| ((h_pos[j] + pv[j * stride + f]) as f64).exp().ln_1p();
        let sn = |j: usize| ((h_neg[j] + nv[j * stride + f]) as f64).exp().ln_1p();
        let s: f64 = (0..np).map(sp).sum();
        let want =
            -(1.0 - (-s).exp() + 1e-5).ln() / np as f64 + (0..nn).map(sn).sum::<f64>() / nn as f64;
        assert!((out[f] as f64 - want).abs() < 1e-4 * (1.0 + want), "{f}");
    }
    // The generic code path gives the same bits.
    let mut generic = vec![0.0; stride];
    for c in 0..stride / 16 {
        let sp = softplus_sums(&h_pos, &pv, stride, 16 * c);
        let sn = softplus_sums(&h_neg, &nv, stride, 16 * c);
        for k in 0..16 {
            let f = 16 * c + k;
            let nll = -ln_pos(1.0 - exp_neg(sp[k]) + 1e-5) / np as f32 + sn[k] / nn as f32;
            generic[f] = if used[f] { f32::INFINITY } else { nll };
        }
    }
    assert_eq!(out, generic);
}

#[test]
fn opencv_features_fit_the_patch_and_cancel_on_flat_images() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for (bw, bh) in [(5, 5), (6, 17), (10, 30), (40, 12)] {
        for _ in 0..200 {
            let f = opencv_haar(&mut rng, bw, bh).expect("a feature fits");
            let mut area = 0;
            let mut flat = 0.0f32;
            for &(x, y, w, h, weight) in &f {
                assert!(
                    w > 0 && h > 0 && x + w < bw && y + h < bh,
                    "{f:?} in {bw}x{bh}"
                );
                area += w * h;
                // weight / area x (area x level): a flat patch of level 1.
                flat += weight;
            }
            assert!(area >= 9, "{f:?}");
            assert_eq!(flat, 0.0, "{f:?}");
        }
    }
    // No feature fits a 4x4 patch: an error, not the endless loop OpenCV would run.
    assert!(opencv_haar(&mut rng, 4, 4).is_none());
    let rgb = frame(32, 32);
    let mut m = Mil::default();
    assert_eq!(
        m.init(
            ImageView::new(32, 32, &rgb).unwrap(),
            Rect::new(3.0, 3.0, 4.0, 4.0)
        ),
        Err(TrackerError::BoxTooSmall(4, 4))
    );
}

fn frame(w: usize, h: usize) -> Vec<u8> {
    (0..w * h * 3)
        .map(|i| ((i * 7919) % 251) as u8 ^ ((i / 97) as u8))
        .collect()
}

#[test]
fn the_integral_image_sums_opencv_grey_levels_exactly() {
    let (w, h) = (23, 17);
    let rgb = frame(w, h);
    let mut m = Mil::new(MilParams {
        image: MilImage::Luma,
        ..MilParams::default()
    });
    m.build_integral(&ImageView::new(w, h, &rgb).unwrap());
    let grey = |x: usize, y: usize| {
        let p = &rgb[(y * w + x) * 3..];
        ((0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64).round()) as i64
    };
    for (x0, y0, x1, y1) in [(0, 0, w, h), (3, 4, 9, 15), (22, 16, 23, 17)] {
        let direct: i64 = (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .map(|(x, y)| grey(x, y))
            .sum();
        let ii = &m.integral;
        let s = ii[y1 * m.iw + x1]
            .wrapping_sub(ii[y0 * m.iw + x1])
            .wrapping_sub(ii[y1 * m.iw + x0])
            .wrapping_add(ii[y0 * m.iw + x0]);
        // The fixed-point conversion rounds a few levels differently from the exact
        // weights, at most one level per pixel.
        let n = ((x1 - x0) * (y1 - y0)) as i64;
        assert!((s as i64 - direct).abs() <= n / 4 + 1, "{s} vs {direct}");
    }
}

#[test]
fn detection_rows_agree_with_per_corner_features() {
    let (w, h) = (64, 64);
    let rgb = frame(w, h);
    let v = ImageView::new(w, h, &rgb).unwrap();
    let mut m = Mil::default();
    m.init(v, Rect::new(20.0, 15.0, 10.0, 30.0)).unwrap();
    let (score, (bx, by)) = m.detect().unwrap();
    // Brute force over the same disc.
    let (cx, cy) = (20isize, 15isize);
    let mut best = (f32::NEG_INFINITY, (0, 0));
    for y in 0..=(h - 30) as isize {
        for x in 0..=(w - 10) as isize {
            if !Mil::in_annulus(x - cx, y - cy, 0.0, 25.0) {
                continue;
            }
            let s: f32 = m
                .selected
                .iter()
                .map(|&f| m.stumps[f].classify(m.feature(f, x as usize, y as usize)))
                .sum();
            if s > best.0 {
                best = (s, (x as usize, y as usize));
            }
        }
    }
    assert!((score - best.0).abs() <= 1e-3 * (1.0 + best.0.abs()));
    assert_eq!((bx, by), best.1);
}
