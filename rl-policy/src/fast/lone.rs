//! How a lone sample (batch-1 inference) uses rayon's threads, and the tuner that picks.
//!
//! One observation is little work for two cores: split over them (each frame's encoder in
//! two halves, the temporal convolutions in two bands of rows) it waits on hand-overs
//! between threads, on the calling thread it waits on none but uses one core. Which is
//! faster depends on the machine and on its state: measured on two 2-core machines, the
//! split ran 0.47-0.56 ms where one thread ran 0.71 ms on one of them (and 0.64-1.03 ms in
//! a few runs), and lost to one thread in every run on the other. The outputs are the
//! same bit for bit either way, so [`LoneSample::Auto`] times both and keeps the faster.

use serde::{Deserialize, Serialize};

/// How [`FastNet`](super::FastNet) runs a forward pass of one sample in evaluation mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LoneSample {
    /// Time both ways on the first 16 calls, keep the faster, and time the other again for
    /// 8 calls after every 256 (the machine's state changes).
    #[default]
    Auto,
    /// Split over rayon's threads.
    Split,
    /// On the calling thread, every loop in order: no hand-over to the pool.
    Inline,
}

/// A pass's way of running a lone sample, as the tuner picked it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum LoneRun {
    Split,
    Inline,
}

impl LoneRun {
    fn slot(self) -> usize {
        match self {
            LoneRun::Inline => 0,
            LoneRun::Split => 1,
        }
    }

    fn other(self) -> LoneRun {
        match self {
            LoneRun::Inline => LoneRun::Split,
            LoneRun::Split => LoneRun::Inline,
        }
    }
}

/// Calls a way runs after the tuner switches to it before they are timed: the split is
/// fast only once the pool's threads are awake, which they are not after calls that ran
/// inline, so a lone call of it would be timed at its worst.
const SETTLE: u32 = 24;
/// Timed calls kept per way; a way's figure is their median.
const KEPT: usize = 8;
/// Calls of the faster way between two timings of the other (each `SETTLE + KEPT` calls).
const PROBE_EVERY: u64 = 256;

/// Picks a lone sample's way from the times of the latest settled calls of each.
#[derive(Debug)]
pub(super) struct LoneTuner {
    way: LoneRun,
    /// Calls of `way` since the tuner switched to it.
    in_way: u32,
    /// Calls since the other way was last timed.
    since_probe: u64,
    /// The latest settled times of each way (`LoneRun::slot`), seconds.
    times: [Vec<f64>; 2],
}

impl Default for LoneTuner {
    fn default() -> Self {
        Self {
            way: LoneRun::Inline,
            in_way: 0,
            since_probe: 0,
            times: [Vec::new(), Vec::new()],
        }
    }
}

impl LoneTuner {
    /// A way's figure: the median of its kept times, once it has them all.
    fn figure(&self, way: LoneRun) -> Option<f64> {
        let t = &self.times[way.slot()];
        (t.len() == KEPT).then(|| {
            let mut t = t.clone();
            t.sort_by(f64::total_cmp);
            t[KEPT / 2]
        })
    }

    /// The way the next call runs.
    pub(super) fn pick(&mut self) -> LoneRun {
        let timed = self.in_way >= SETTLE + KEPT as u32;
        let next = match (self.figure(LoneRun::Inline), self.figure(LoneRun::Split)) {
            (Some(inline), Some(split)) => {
                let best = if split < inline {
                    LoneRun::Split
                } else {
                    LoneRun::Inline
                };
                self.since_probe += 1;
                if self.way != best && !timed {
                    // Timing the slower way: finish its calls.
                    self.way
                } else if self.way == best && self.since_probe > PROBE_EVERY {
                    self.since_probe = 0;
                    best.other()
                } else {
                    best
                }
            }
            // Warming up: each way in turn until both have their times.
            _ if timed => self.way.other(),
            _ => self.way,
        };
        if next != self.way {
            self.way = next;
            self.in_way = 0;
        }
        self.in_way += 1;
        next
    }

    /// Records how long a call run `run` took; the first calls after a switch are not
    /// kept.
    pub(super) fn record(&mut self, run: LoneRun, secs: f64) {
        if run != self.way || self.in_way <= SETTLE {
            return;
        }
        let t = &mut self.times[run.slot()];
        if t.len() == KEPT {
            t.remove(0);
        }
        t.push(secs);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feeds the tuner calls whose time depends on the way, returns the ways it ran.
    fn run(tuner: &mut LoneTuner, calls: usize, time: impl Fn(LoneRun) -> f64) -> Vec<LoneRun> {
        (0..calls)
            .map(|_| {
                let r = tuner.pick();
                tuner.record(r, time(r));
                r
            })
            .collect()
    }

    fn ms(inline: f64, split: f64) -> impl Fn(LoneRun) -> f64 {
        move |r| match r {
            LoneRun::Inline => inline * 1e-3,
            LoneRun::Split => split * 1e-3,
        }
    }

    fn count(ways: &[LoneRun], way: LoneRun) -> usize {
        ways.iter().filter(|&&r| r == way).count()
    }

    /// Calls of one probe (and of each way in the warm-up).
    const PROBE: usize = SETTLE as usize + KEPT;
    const WARM: usize = 2 * PROBE;

    #[test]
    fn it_keeps_the_faster_way_and_times_the_other_now_and_then() {
        for (inline, split, best) in [(0.72, 0.50, LoneRun::Split), (0.72, 1.0, LoneRun::Inline)] {
            let mut t = LoneTuner::default();
            let calls = 2000;
            let ways = run(&mut t, WARM + calls, ms(inline, split));
            assert_eq!(count(&ways[..WARM], LoneRun::Split), WARM / 2);
            let other = count(&ways[WARM..], best.other());
            // One probe after every PROBE_EVERY calls of the faster way.
            let probes = calls / (PROBE_EVERY as usize + PROBE);
            assert!(
                (probes * PROBE..=(probes + 1) * PROBE).contains(&other),
                "{other} calls of the slower way"
            );
        }
    }

    #[test]
    fn it_follows_the_machine_when_the_faster_way_changes() {
        let mut t = LoneTuner::default();
        run(&mut t, 200, ms(0.72, 0.50));
        // The split slows down (the other core busy): within a few calls it runs inline.
        let ways = run(&mut t, 300, ms(0.72, 1.0));
        assert!(count(&ways[KEPT..], LoneRun::Split) <= PROBE, "{ways:?}");
        // The split recovers: the next probe sees it, and from then it is picked again.
        let ways = run(&mut t, 900, ms(0.72, 0.50));
        assert!(count(&ways[400..], LoneRun::Inline) <= 2 * PROBE);
    }

    #[test]
    fn a_preempted_call_does_not_flip_the_pick() {
        let mut t = LoneTuner::default();
        run(&mut t, 100, ms(0.72, 0.50));
        let r = t.pick();
        assert_eq!(r, LoneRun::Split);
        t.record(r, 50e-3);
        assert_eq!(t.pick(), LoneRun::Split, "one 50 ms call among 0.5 ms ones");
    }
}
