//! Unit tests of the parent module.

use super::*;
use crate::config::TrackerNetConfig;

#[test]
fn the_one_sweep_batch_norm_gives_the_three_sweeps_bit_for_bit() {
    for n in [0, 5, 16, 37, 4096] {
        let pre = noise(n, n as u64 + 3);
        let (a, b) = (1.37, -0.21);
        let mut h = vec![f32::NAN; n];
        let (sum, max) = bn_relu(&pre, &mut h, a, b);
        let want: Vec<f32> = pre.iter().map(|&p| p.max(0.0) * a + b).collect();
        assert!(h.iter().zip(&want).all(|(x, y)| x.to_bits() == y.to_bits()));
        assert_eq!(sum.to_bits(), lane_sum(&want).to_bits(), "{n}");
        assert_eq!(max.to_bits(), lane_max(&want).to_bits(), "{n}");
    }
}

/// Values in [-1, 1) from a fixed LCG.
pub(crate) fn noise(n: usize, seed: u64) -> Vec<f32> {
    let mut x = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
    (0..n)
        .map(|_| {
            x = x
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (x >> 40) as f32 / (1u64 << 23) as f32 - 1.0
        })
        .collect()
}

fn params(d: &Dims) -> EncParams {
    let mut p = EncParams {
        w1aug: noise(d.c * d.k1, 1).iter().map(|v| 0.3 * v).collect(),
        gamma: noise(d.c, 2).iter().map(|v| 1.0 + 0.2 * v).collect(),
        fc1: noise(d.ah * d.c, 3),
        fc1b: noise(d.ah, 4),
        fc2: noise(d.c * d.ah, 5),
        fc2b: noise(d.c, 6),
        sa: noise(18, 7),
        sab: 0.1,
        w3: noise(d.c * 9, 8),
        b3: -0.2,
        ..EncParams::default()
    };
    let mu: Vec<f32> = noise(d.c, 9).iter().map(|v| 0.1 * v).collect();
    let inv: Vec<f32> = noise(d.c, 10).iter().map(|v| 1.5 + v).collect();
    p.set_stats(&mu, &inv, &noise(d.c, 11));
    p
}

#[test]
fn halves_match_the_whole_frame_bit_for_bit() {
    let d = Dims::new(&TrackerNetConfig::default());
    let p = params(&d);
    let per = d.ci * d.hw;
    let frames = noise(3 * per, 12);
    let kept = noise(d.c * d.hw, 13);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let cases = [(1, false), (3, false), (3, true), (2, true)];
    // For the backward pass (argmax recorded) and forward only (batch-1 inference).
    for ((count, with_kept), want_argmax) in cases.into_iter().flat_map(|c| [(c, true), (c, false)])
    {
        let frame = |i: usize| &frames[i * per..(i + 1) * per];
        let keep = |i: usize| (with_kept && i == 0).then_some(&kept[..]);
        let mut whole = Vec::new();
        for i in 0..count {
            let mut s = SpatialScratch::new(&d);
            s.want_argmax = want_argmax;
            let mut z = vec![0f32; d.hw];
            forward(&d, &p, frame(i), keep(i), &mut s, &mut z);
            whole.push((s, z));
        }
        let mut halves: Vec<(SpatialScratch, Vec<f32>)> = (0..count)
            .map(|_| {
                let mut s = SpatialScratch::new(&d);
                s.want_argmax = want_argmax;
                (s, vec![0f32; d.hw])
            })
            .collect();
        let mut jobs: Vec<FrameJob<'_>> = halves
            .iter_mut()
            .enumerate()
            .map(|(i, (s, z))| FrameJob {
                frame: frame(i),
                kept: keep(i),
                s,
                z,
            })
            .collect();
        pool.install(|| forward_halves(&d, &p, &mut jobs));
        drop(jobs);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for ((a, za), (b, zb)) in whole.iter().zip(&halves) {
            assert!(za.iter().any(|v| *v != 0.0));
            assert_eq!(bits(za), bits(zb), "Z, {count} frames");
            for (name, x, y) in [
                ("h", &a.h, &b.h),
                ("u", &a.u, &b.u),
                ("mx", &a.mx, &b.mx),
                ("amax", &a.amax, &b.amax),
                ("s", &a.s, &b.s),
                ("att", &a.att, &b.att),
                ("avg", &a.avg_c, &b.avg_c),
                ("max", &a.max_c, &b.max_c),
            ] {
                assert_eq!(bits(x), bits(y), "{name}, {count} frames");
            }
            assert_eq!(a.argmax_c, b.argmax_c);
        }
    }
}

#[test]
fn fast_exp_is_within_a_few_ulp_of_libm() {
    let mut worst = 0f32;
    let mut x = -87.0f32;
    while x < 88.0 {
        let (a, b) = (fast_exp(x), x.exp());
        worst = worst.max(((a - b) / b).abs());
        x += 0.0137;
    }
    assert!(worst < 3.0 * f32::EPSILON, "relative error {worst:e}");
    assert_eq!(fast_exp(-1000.0), fast_exp(-87.0));
    assert!(fast_exp(1000.0).is_finite());
}
