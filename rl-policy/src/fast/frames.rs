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
    /// [`frame_hash`] of each distinct frame when asked for (empty otherwise).
    pub(super) hash: Vec<u64>,
}

/// Groups the batch's frames when `share` is on, the distinct frames in order of first
/// occurrence: frame k of a sample that is frame k + 1 of the one before (consecutive
/// steps) or frame k - 1 of its own stack (a reset stack repeats its first frame) is found
/// by a direct compare. With `hash`, every other frame is hashed (on the pool, or in order
/// on the calling thread with `seq`), which gives the distinct frames' hashes (the rollout
/// cache's keys) and, when sharing, groups samples anywhere in a shuffled minibatch by
/// their common frames, every hash hit confirmed bit for bit. Without sharing, every frame
/// is its own.
pub(super) fn dedupe(
    obs: &[f32],
    (b, f, per_frame): (usize, usize, usize),
    share: bool,
    hash: bool,
    seq: bool,
) -> Frames {
    let frame = |i: usize| &obs[i * per_frame..(i + 1) * per_frame];
    let same = |i: usize, j: usize| same_bits(frame(i), frame(j));
    let n = b * f;
    // Per frame: the earlier frame it equals by a direct compare, else its hash.
    let look = |i: usize| {
        let (s, k) = (i / f, i % f);
        let last = (share && s > 0 && k + 1 < f).then(|| i - f + 1);
        let own = (share && k > 0).then(|| i - 1);
        let prev = [last, own].into_iter().flatten().find(|&j| same(i, j));
        let h = if hash && prev.is_none() {
            frame_hash(frame(i))
        } else {
            0
        };
        (prev, h)
    };
    let found: Vec<(Option<usize>, u64)> = if seq {
        (0..n).map(look).collect()
    } else {
        (0..n).into_par_iter().map(look).collect()
    };
    let mut out = Frames {
        unique: Vec::with_capacity(n),
        occ: Vec::with_capacity(n),
        mult: Vec::with_capacity(n),
        hash: Vec::with_capacity(if hash { n } else { 0 }),
    };
    let mut seen: HashMap<u64, Vec<usize>> = HashMap::new();
    for (i, &(prev, h)) in found.iter().enumerate() {
        let hit = match prev {
            Some(j) => Some(out.occ[j]),
            None if share && hash => {
                let list = seen.entry(h).or_default();
                let hit = list.iter().copied().find(|&u| same(out.unique[u], i));
                if hit.is_none() {
                    list.push(out.unique.len());
                }
                hit
            }
            None => None,
        };
        match hit {
            Some(u) => {
                out.occ.push(u);
                out.mult[u] += 1;
            }
            None => {
                out.occ.push(out.unique.len());
                out.unique.push(i);
                out.mult.push(1);
                if hash {
                    out.hash.push(h);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::dedupe;

    /// `b` samples of `f` frames of `n` values from a stream: sample `s` holds stream
    /// frames `order[s]..order[s] + f`.
    fn batch(order: &[usize], f: usize, n: usize) -> Vec<f32> {
        order
            .iter()
            .flat_map(|&s| (s..s + f).flat_map(move |t| (0..n).map(move |j| (t * n + j) as f32)))
            .collect()
    }

    fn check(obs: &[f32], (b, f, n): (usize, usize, usize), by: (bool, bool), distinct: usize) {
        let (share, by_content) = by;
        let fr = dedupe(obs, (b, f, n), share, by_content, false);
        for (u, &h) in fr.hash.iter().enumerate() {
            assert_eq!(h, super::frame_hash(&obs[fr.unique[u] * n..][..n]));
        }
        assert_eq!(fr.unique.len(), distinct);
        assert_eq!(fr.occ.len(), b * f);
        assert_eq!(fr.mult.iter().sum::<u32>() as usize, b * f);
        assert_eq!(fr.hash.len(), if by_content { distinct } else { 0 });
        for (i, &u) in fr.occ.iter().enumerate() {
            assert_eq!(obs[i * n..][..n], obs[fr.unique[u] * n..][..n]);
        }
        for (u, &i) in fr.unique.iter().enumerate() {
            assert_eq!(fr.occ[i], u, "first occurrences come first");
        }
    }

    #[test]
    fn every_shared_frame_is_found_in_any_sample_order() {
        let (f, n) = (3, 5);
        let consecutive: Vec<usize> = (0..8).collect();
        for by_content in [false, true] {
            check(
                &batch(&consecutive, f, n),
                (8, f, n),
                (true, by_content),
                10,
            );
        }
        let shuffled = [5, 0, 6, 7, 2, 1, 4, 3];
        check(&batch(&shuffled, f, n), (8, f, n), (true, true), 10);
        // Without hashing, only the neighbours in the batch that are neighbours in the
        // stream (7 after 6: their two common frames) are found.
        check(&batch(&shuffled, f, n), (8, f, n), (true, false), 22);
        // Two samples far apart in the stream share nothing.
        check(&batch(&[0, 6], f, n), (2, f, n), (true, true), 6);
        check(&batch(&shuffled, f, n), (8, f, n), (false, false), 24);
        // Hashes without sharing: one per frame (the rollout cache's keys).
        check(&batch(&shuffled, f, n), (8, f, n), (false, true), 24);
    }

    #[test]
    fn a_reset_stack_repeats_its_first_frame_once() {
        let n = 4;
        let a: Vec<f32> = (0..n).map(|j| j as f32).collect();
        let c: Vec<f32> = (0..n).map(|j| 10.0 + j as f32).collect();
        let obs: Vec<f32> = [&a, &a, &c].into_iter().flatten().copied().collect();
        for by_content in [false, true] {
            check(&obs, (1, 3, n), (true, by_content), 2);
        }
    }
}
