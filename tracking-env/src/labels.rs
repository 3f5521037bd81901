//! The auxiliary labels: motion in depth over t-2 -> t (Eq. 18), resized to the network's
//! W map and log-transformed for Eq. 19.

use cam_render::Frame;

/// Writes `log tau_hat` for `out_h x out_w` cells: `tau_hat = d_t(p) / min d_{t-2}` for target
/// pixels `p` of the frame at t (Eq. 18), 1 where there is no target; each cell is the mean
/// of `tau_hat` over the pixels whose centres fall in it, then `log` (Eq. 19 compares W with
/// `log m`). Without a target at t-2 the map is all zeros (tau = 1).
pub fn log_motion_in_depth(
    t_minus_2: &Frame,
    t: &Frame,
    out_h: usize,
    out_w: usize,
    out: &mut [f32],
) {
    debug_assert_eq!(out.len(), out_h * out_w);
    let min_prev = t_minus_2.target_depth().map(|(_, min)| min);
    out.iter_mut().for_each(|v| *v = 0.0);
    let Some(d0) = min_prev else { return };
    if t.target_pixels == 0 {
        return;
    }
    // Sums of tau per cell; cells hold a whole number of pixels when the sizes divide, and
    // within one of the same otherwise.
    let mut sum = [0.0f32; 256];
    let mut count = [0u32; 256];
    let cells = out_h * out_w;
    let (sum, count) = if cells <= 256 {
        (&mut sum[..cells], &mut count[..cells])
    } else {
        // Large label maps are unusual; fall back to an exact but allocating path.
        return large(t, d0, out_h, out_w, out);
    };
    cell_means(t, d0, out_h, out_w, sum, count, out);
}

fn large(t: &Frame, d0: f32, out_h: usize, out_w: usize, out: &mut [f32]) {
    let mut sum = vec![0.0f32; out_h * out_w];
    let mut count = vec![0u32; out_h * out_w];
    cell_means(t, d0, out_h, out_w, &mut sum, &mut count, out);
}

/// `out` = ln of the mean tau of each cell, accumulated in `sum` and `count` (zeroed,
/// `out_h * out_w` long).
fn cell_means(
    t: &Frame,
    d0: f32,
    out_h: usize,
    out_w: usize,
    sum: &mut [f32],
    count: &mut [u32],
    out: &mut [f32],
) {
    let (w, h) = (t.width as usize, t.height as usize);
    for y in 0..h {
        let cy = y * out_h / h;
        for x in 0..w {
            let cx = x * out_w / w;
            let k = y * w + x;
            let tau = if t.mask[k] != 0 { t.depth[k] / d0 } else { 1.0 };
            sum[cy * out_w + cx] += tau;
            count[cy * out_w + cx] += 1;
        }
    }
    for ((o, s), n) in out.iter_mut().zip(sum.iter()).zip(count.iter()) {
        *o = if *n > 0 { (s / *n as f32).ln() } else { 0.0 };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame_with_target(depth: f32, x0: usize, x1: usize) -> Frame {
        let mut f = Frame::new(64, 64);
        f.depth.iter_mut().for_each(|d| *d = 50.0);
        for y in 10..40 {
            for x in x0..x1 {
                f.mask[y * 64 + x] = 1;
                f.depth[y * 64 + x] = depth;
            }
        }
        f.update_target_stats();
        f
    }

    #[test]
    fn an_approaching_target_has_negative_log_motion_in_depth() {
        let prev = frame_with_target(3.0, 20, 30);
        let now = frame_with_target(2.7, 20, 30);
        let mut out = vec![0.0; 144];
        log_motion_in_depth(&prev, &now, 12, 12, &mut out);
        // A cell fully inside the target: log(2.7 / 3.0).
        let cy = 20 * 12 / 64;
        let cx = 25 * 12 / 64;
        assert!(
            (out[cy * 12 + cx] - (0.9f32).ln()).abs() < 1e-6,
            "{}",
            out[cy * 12 + cx]
        );
        // A cell without target: 0.
        assert_eq!(out[11 * 12 + 11], 0.0);
        assert!(out.iter().all(|v| *v <= 0.0));
    }

    #[test]
    fn no_target_at_t_minus_2_gives_zeros() {
        let prev = Frame::new(64, 64);
        let now = frame_with_target(2.7, 20, 30);
        let mut out = vec![1.0; 144];
        log_motion_in_depth(&prev, &now, 12, 12, &mut out);
        assert!(out.iter().all(|v| *v == 0.0));
    }
}
