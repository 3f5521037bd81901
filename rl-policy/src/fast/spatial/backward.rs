//! The encoder's backward pass on one frame (`backward_imp`, dispatched as
//! `spatial::backward`).

use super::*;

/// The encoder's backward pass on one frame after [`forward`] on it, for the gradient `dz`
/// of Z (summed over the frame's `mult` occurrences in the batch), with the `kept`
/// pre-activations `forward` had.
///
/// Conv1a's gradient needs batch-norm's batch-wide means of `g` and `g * xhat` (training
/// mode), which are known only after every frame: `dpre = mask (alpha g + m (beta + delta
/// xhat))` per channel, so the three sums `A1 = sum mask g col^T`, `A2 = sum m mask col^T`,
/// `A3 = sum m mask xhat col^T` are accumulated here and combined at the end.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn backward_imp(
    d: &Dims,
    p: &EncParams,
    s: &mut SpatialScratch,
    kept: Option<&[f32]>,
    dz: &[f32],
    mult: f32,
    train: bool,
    acc: &mut EncGrads,
) {
    let (c, hw, n) = (d.c, d.hw, d.side);
    // Conv3b: Z = b3 + sum_kk shift(U_kk * s).
    acc.db3 += lane_sum(dz);
    let (ds, dmap_max) = s.ds.split_at_mut(hw);
    ds.fill(0.0);
    for ky in 0..3 {
        for kx in 0..3 {
            let kk = ky * 3 + kx;
            let uk = &s.u[kk * hw..(kk + 1) * hw];
            let duk = &mut s.du[kk * hw..(kk + 1) * hw];
            duk.fill(0.0);
            let (dy, dx) = (ky as isize - 1, kx as isize - 1);
            let (ylo, yhi) = span(dy, n);
            let (xlo, xhi) = span(dx, n);
            for y in ylo..yhi {
                let sy = (y as isize + dy) as usize;
                let base = sy * n + (xlo as isize + dx) as usize;
                let len = xhi - xlo;
                let g = &dz[y * n + xlo..y * n + xhi];
                let (dsr, ukr) = (&mut ds[base..base + len], &uk[base..base + len]);
                let (dukr, sr) = (&mut duk[base..base + len], &s.s[base..base + len]);
                for (((dsv, dukv), &gv), (&u, &sv)) in
                    dsr.iter_mut().zip(dukr).zip(g).zip(ukr.iter().zip(sr))
                {
                    *dsv += gv * u;
                    *dukv = gv * sv;
                }
            }
        }
    }
    // Spatial attention: s = sigmoid(conv([mean, max])).
    for (v, &sv) in ds.iter_mut().zip(&s.s) {
        *v *= sv * (1.0 - sv);
    }
    let dpre_s = &*ds;
    acc.dsab += lane_sum(dpre_s);
    let du_mean = &mut s.du[9 * hw..];
    du_mean.fill(0.0);
    dmap_max.fill(0.0);
    for chn in 0..2 {
        let map: &[f32] = if chn == 0 {
            &s.u[9 * hw..10 * hw]
        } else {
            &s.mx
        };
        let dmap: &mut [f32] = if chn == 0 {
            &mut *du_mean
        } else {
            &mut *dmap_max
        };
        for ky in 0..3 {
            for kx in 0..3 {
                let w = p.sa[chn * 9 + ky * 3 + kx];
                let (dy, dx) = (ky as isize - 1, kx as isize - 1);
                let (ylo, yhi) = span(dy, n);
                let (xlo, xhi) = span(dx, n);
                let mut dw = 0f32;
                for y in ylo..yhi {
                    let sy = (y as isize + dy) as usize;
                    let base = sy * n + (xlo as isize + dx) as usize;
                    let len = xhi - xlo;
                    let g = &dpre_s[y * n + xlo..y * n + xhi];
                    let m = &map[base..base + len];
                    let dm = &mut dmap[base..base + len];
                    dw += lane_dot(g, m);
                    for (d, &gv) in dm.iter_mut().zip(g) {
                        *d += w * gv;
                    }
                }
                acc.dsa[chn * 9 + ky * 3 + kx] += dw;
            }
        }
    }
    // U = G h with G = [w3 * att; att / C]: Hd = h dU^T gives dW3 and datt.
    rows::dot(
        MatMut::new(&mut s.hd, 10),
        Mat::new(&s.h, d.lh, c),
        Windows::new(&s.du, &s.offs_u, &s.reg_h),
        1.0,
        false,
    );
    let datt = &mut s.datt;
    for ch in 0..c {
        let mut da = s.hd[ch * 10 + 9] / c as f32;
        for kk in 0..9 {
            acc.dw3[ch * 9 + kk] += s.att[ch] * s.hd[ch * 10 + kk];
            da += p.w3[ch * 9 + kk] * s.hd[ch * 10 + kk];
        }
        datt[ch] = da;
    }
    // dh = G^T dU, then the channel-max path.
    for ch in 0..c {
        for r in 0..10 {
            s.gt[ch * 10 + r] = s.g[r * c + ch];
        }
    }
    rows::fwd(
        MatMut::new(&mut s.e, hw),
        Mat::new(&s.gt, 10, c),
        Windows::new(&s.du, &s.offs_u, &s.reg_h),
        None,
        false,
    );
    for q in 0..hw {
        let ch = s.amax[q] as usize;
        let g = dmap_max[q];
        s.e[ch * hw + q] += s.att[ch] * g;
        datt[ch] += s.h[ch * d.lh + q] * g;
    }
    // Channel attention: att = sigmoid(mlp(avg) + mlp(max)).
    for ch in 0..c {
        let a = s.att[ch];
        datt[ch] *= a * (1.0 - a);
    }
    for (x, hid, dx) in [
        (&s.avg_c, &s.hid_avg, &mut s.dpool_avg),
        (&s.max_c, &s.hid_max, &mut s.dpool_max),
    ] {
        let dhid = &mut s.dhid;
        dhid.fill(0.0);
        for ch in 0..c {
            let dl = datt[ch];
            acc.dfc2b[ch] += dl;
            for j in 0..d.ah {
                acc.dfc2[ch * d.ah + j] += dl * hid[j];
                dhid[j] += p.fc2[ch * d.ah + j] * dl;
            }
        }
        dx.fill(0.0);
        for j in 0..d.ah {
            if hid[j] <= 0.0 {
                continue;
            }
            let dh = dhid[j];
            acc.dfc1b[j] += dh;
            for ch in 0..c {
                acc.dfc1[j * c + ch] += dh * x[ch];
                dx[ch] += p.fc1[j * c + ch] * dh;
            }
        }
    }
    for ch in 0..c {
        let row = &mut s.e[ch * hw..(ch + 1) * hw];
        let da = s.dpool_avg[ch] / hw as f32;
        for v in row.iter_mut() {
            *v += da;
        }
        // One pixel takes the max-pool's gradient on ties, as PyTorch's
        // adaptive_max_pool2d does (candle's max gives it to every tied pixel).
        row[s.argmax_c[ch]] += s.dpool_max[ch];
    }
    // Batch norm and ReLU: g = dL/dy; gamma and beta; the three Conv1a sums.
    for ch in 0..c {
        let (mu, inv) = (p.mu[ch], p.inv[ch]);
        let pre = &kept.unwrap_or(&s.pre)[ch * hw..(ch + 1) * hw];
        let g = &mut s.e[ch * hw..(ch + 1) * hw];
        let (blk_m, rest) = s.blk.split_at_mut(c * hw);
        let blk_m = &mut blk_m[ch * hw..(ch + 1) * hw];
        let blk_x = &mut rest[ch * hw..(ch + 1) * hw];
        const L: usize = 16;
        let (mut sg, mut sgx) = ([0f32; L], [0f32; L]);
        // Lane l of the sums takes positions l, l + 16, ... (full blocks in fixed lanes;
        // the tail in the same lanes). Each block is read into registers before anything
        // is stored, so the loop vectorises although LLVM cannot tell the four buffers
        // apart.
        #[inline(always)]
        #[allow(clippy::too_many_arguments)]
        fn block<const B: usize>(
            pre: &[f32],
            g: &mut [f32],
            blk_m: &mut [f32],
            blk_x: &mut [f32],
            mu: f32,
            inv: f32,
            sg: &mut [f32; B],
            sgx: &mut [f32; B],
        ) {
            let mut pv = [0f32; B];
            let mut gv = [0f32; B];
            pv.copy_from_slice(&pre[..B]);
            gv.copy_from_slice(&g[..B]);
            let (mut go, mut mo, mut xo) = ([0f32; B], [0f32; B], [0f32; B]);
            for l in 0..B {
                let xhat = (pv[l].max(0.0) - mu) * inv;
                sg[l] += gv[l];
                sgx[l] += gv[l] * xhat;
                let mask = if pv[l] > 0.0 { 1.0 } else { 0.0 };
                go[l] = gv[l] * mask;
                mo[l] = mask;
                xo[l] = mask * xhat;
            }
            g[..B].copy_from_slice(&go);
            blk_m[..B].copy_from_slice(&mo);
            blk_x[..B].copy_from_slice(&xo);
        }
        let full = hw / L * L;
        for i0 in (0..full).step_by(L) {
            let r = i0..i0 + L;
            let (bm, bx) = (&mut blk_m[r.clone()], &mut blk_x[r.clone()]);
            block::<L>(
                &pre[r.clone()],
                &mut g[r],
                bm,
                bx,
                mu,
                inv,
                &mut sg,
                &mut sgx,
            );
        }
        for i in full..hw {
            // The tail, one value at a time, in lanes 0, 1, ...
            let (r, l) = (i..i + 1, i - full..i - full + 1);
            let (bm, bx) = (&mut blk_m[r.clone()], &mut blk_x[r.clone()]);
            let sg1: &mut [f32; 1] = (&mut sg[l.clone()]).try_into().expect("one lane");
            let sgx1: &mut [f32; 1] = (&mut sgx[l]).try_into().expect("one lane");
            block::<1>(&pre[r.clone()], &mut g[r], bm, bx, mu, inv, sg1, sgx1);
        }
        let (sg, sgx) = (sg.iter().sum::<f32>(), sgx.iter().sum::<f32>());
        acc.dbeta[ch] += sg;
        acc.dgamma[ch] += sgx;
    }
    // Conv1a's weight sums straight from the padded frame; the bias column is the plain sum.
    rows::dot(
        MatMut::new(&mut acc.a1, d.k1),
        Mat::new(&s.e, hw, c),
        Windows::new(&s.xpad, &s.offs1, &s.reg1),
        1.0,
        true,
    );
    for ch in 0..c {
        acc.a1[ch * d.k1 + d.k1 - 1] += lane_sum(&s.e[ch * hw..(ch + 1) * hw]);
    }
    if train {
        rows::dot(
            MatMut::new(&mut acc.a23, d.k1),
            Mat::new(&s.blk, hw, 2 * c),
            Windows::new(&s.xpad, &s.offs1, &s.reg1),
            mult,
            true,
        );
        for row in 0..2 * c {
            acc.a23[row * d.k1 + d.k1 - 1] += mult * lane_sum(&s.blk[row * hw..(row + 1) * hw]);
        }
    }
}
