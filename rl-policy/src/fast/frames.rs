//! Frame de-duplication: each distinct frame of a batch is encoded once, weighted by how
//! often it occurs.

#[allow(unused_imports)]
use super::*;

/// Frames of the batch: which distinct frame each `(sample, frame)` is, and how often each
/// distinct frame occurs.
pub(super) struct Frames {
    /// Index into the observation data (`sample * f + frame`) of each distinct frame.
    pub(super) unique: Vec<usize>,
    /// Distinct-frame index of each `(sample, frame)`.
    pub(super) occ: Vec<usize>,
    /// Occurrences of each distinct frame.
    pub(super) mult: Vec<u32>,
}

pub(super) fn dedupe(obs: &[f32], b: usize, f: usize, per_frame: usize, share: bool) -> Frames {
    let frame = |i: usize| &obs[i * per_frame..(i + 1) * per_frame];
    let mut unique = Vec::with_capacity(b * f);
    let mut occ = Vec::with_capacity(b * f);
    let mut mult = Vec::with_capacity(b * f);
    for s in 0..b {
        for k in 0..f {
            let i = s * f + k;
            let mut found = None;
            if share {
                // Consecutive steps: frame k of this sample is frame k + 1 of the last one;
                // a reset stack repeats its first frame.
                let mut cands = [None, None];
                if s > 0 && k + 1 < f {
                    cands[0] = Some(i - f + 1);
                }
                if k > 0 {
                    cands[1] = Some(i - 1);
                }
                for j in cands.into_iter().flatten() {
                    if frame(j) == frame(i) {
                        found = Some(occ[j]);
                        break;
                    }
                }
            }
            match found {
                Some(u) => {
                    occ.push(u);
                    mult[u] += 1;
                }
                None => {
                    occ.push(unique.len());
                    unique.push(i);
                    mult.push(1);
                }
            }
        }
    }
    Frames { unique, occ, mult }
}
