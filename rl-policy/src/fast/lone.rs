//! How a lone sample (batch-1 inference) uses rayon's threads, and the tuner that picks.
//!
//! One observation is little work for two cores: split over them (each frame's encoder in
//! two halves, the temporal convolutions in two bands of rows) it waits on hand-overs
//! between threads, on the calling thread it waits on none but uses one core. Which is
//! faster depends on the machine and on how it is called (on a VM the split can be fast
//! only once the other core has been busy for a while; a controller called at 20 Hz never
//! has it warm: measurements in the book's `rl-policy` chapter). The outputs are the same
//! bit for bit either way, so [`LoneSample::Auto`] times each way in the caller's own
//! pattern of calls, until its times stop falling, and keeps the faster.

use serde::{Deserialize, Serialize};

/// How [`FastNet`](super::FastNet) runs a forward pass of one sample in evaluation mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LoneSample {
    /// Time each way until its times settle (16 to 160 calls; the split first, as its
    /// times fall the longer it runs), keep the faster, and time the other again after
    /// 256 calls, then after twice as many each time it is still the slower (the
    /// machine's state changes).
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

/// A way is timed until the median of its last `WINDOW` calls is no lower than 97% of the
/// `WINDOW` before (it has settled), or for `MAX_PHASE` calls.
const WINDOW: usize = 8;
const MAX_PHASE: usize = 160;
/// Calls of the faster way before the other is timed again; doubled (up to `MAX_INTERVAL`)
/// each time it is still the slower. The faster way's own figure follows its last
/// `WINDOW` calls once it has run `MAX_PHASE` in a row; a figure above the other's starts
/// a timing of the other at once.
const BASE_INTERVAL: u64 = 256;
const MAX_INTERVAL: u64 = 16_384;

/// The median of `WINDOW` times (copied to the stack: it runs on every lone call).
fn median(t: &[f64]) -> f64 {
    let mut a = [0.0; WINDOW];
    a.copy_from_slice(t);
    a.sort_unstable_by(f64::total_cmp);
    a[WINDOW / 2]
}

/// Picks a lone sample's way from each way's settled times.
#[derive(Debug)]
pub(super) struct LoneTuner {
    way: LoneRun,
    /// Whether `way` is being timed (the first phases, or a probe of the slower way).
    timing: bool,
    /// The times of `way` since the tuner switched to it (all of a timing phase; the last
    /// `WINDOW` while it runs as the faster).
    times: Vec<f64>,
    /// Calls of `way` since the tuner switched to it.
    in_way: usize,
    /// Each way's figure (`LoneRun::slot`): the median of its last `WINDOW` settled times.
    figure: [Option<f64>; 2],
    /// Calls of the faster way since the other was last timed, and the calls before the
    /// next timing.
    since_probe: u64,
    interval: u64,
}

impl Default for LoneTuner {
    fn default() -> Self {
        Self {
            way: LoneRun::Split,
            timing: true,
            times: Vec::new(),
            in_way: 0,
            figure: [None, None],
            since_probe: 0,
            interval: BASE_INTERVAL,
        }
    }
}

impl LoneTuner {
    fn switch(&mut self, to: LoneRun, timing: bool) {
        self.way = to;
        self.timing = timing;
        self.times.clear();
        self.in_way = 0;
    }

    /// Whether the current timing phase has its figure.
    fn settled(&self) -> bool {
        let n = self.times.len();
        n >= MAX_PHASE
            || (n >= 2 * WINDOW
                && median(&self.times[n - WINDOW..])
                    >= 0.97 * median(&self.times[n - 2 * WINDOW..n - WINDOW]))
    }

    /// The way the next call runs.
    pub(super) fn pick(&mut self) -> LoneRun {
        let way = self.next();
        self.in_way += 1;
        way
    }

    fn next(&mut self) -> LoneRun {
        if self.timing {
            if !self.settled() {
                return self.way;
            }
            let n = self.times.len();
            let mine = median(&self.times[n - WINDOW..]);
            self.figure[self.way.slot()] = Some(mine);
            let Some(other) = self.figure[self.way.other().slot()] else {
                // The first phase: now the other way.
                self.switch(self.way.other(), true);
                return self.way;
            };
            // Both ways have figures: this phase was a probe unless it was the first
            // phase of the second way (no calls of a faster way before it).
            let probed = self.since_probe > 0;
            let best = if mine < other {
                self.way
            } else {
                self.way.other()
            };
            // A probe that found the slower way still slower waits twice as long next time.
            self.interval = if probed && best != self.way {
                (2 * self.interval).min(MAX_INTERVAL)
            } else {
                BASE_INTERVAL
            };
            self.since_probe = 0;
            self.switch(best, false);
            return best;
        }
        self.since_probe += 1;
        let slower = self.figure[self.way.other().slot()];
        let mine = self.figure[self.way.slot()];
        // Only a figure of settled calls (`MAX_PHASE` after the switch) counts: the first
        // calls after a probe run cold.
        let overtaken =
            self.in_way >= MAX_PHASE && matches!((mine, slower), (Some(m), Some(o)) if m > o);
        if self.since_probe >= self.interval || overtaken {
            self.since_probe = self.since_probe.max(1);
            self.switch(self.way.other(), true);
        }
        self.way
    }

    /// Records how long a call run `run` took.
    pub(super) fn record(&mut self, run: LoneRun, secs: f64) {
        if run != self.way {
            return;
        }
        self.times.push(secs);
        if !self.timing {
            // The faster way's figure follows its last `WINDOW` calls.
            if self.times.len() > WINDOW {
                self.times.remove(0);
            }
            if self.times.len() == WINDOW && self.in_way >= MAX_PHASE {
                self.figure[run.slot()] = Some(median(&self.times));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feeds the tuner calls whose time depends on the way and on how many calls of it ran
    /// in a row; returns the ways it ran.
    fn run(
        tuner: &mut LoneTuner,
        calls: usize,
        time: impl Fn(LoneRun, usize) -> f64,
    ) -> Vec<LoneRun> {
        let mut ways: Vec<LoneRun> = Vec::new();
        for _ in 0..calls {
            let r = tuner.pick();
            let in_row = ways.iter().rev().take_while(|&&w| w == r).count();
            tuner.record(r, time(r, in_row));
            ways.push(r);
        }
        ways
    }

    fn ms(inline: f64, split: f64) -> impl Fn(LoneRun, usize) -> f64 {
        move |r, _| match r {
            LoneRun::Inline => inline * 1e-3,
            LoneRun::Split => split * 1e-3,
        }
    }

    fn count(ways: &[LoneRun], way: LoneRun) -> usize {
        ways.iter().filter(|&&r| r == way).count()
    }

    #[test]
    fn it_keeps_the_faster_way_and_times_the_other_less_and_less() {
        for (inline, split, best) in [(0.72, 0.50, LoneRun::Split), (0.72, 1.0, LoneRun::Inline)] {
            let mut t = LoneTuner::default();
            let ways = run(&mut t, 20_000, ms(inline, split));
            assert_eq!(ways.last(), Some(&best));
            let other = count(&ways[100..], best.other());
            // Probes of 16 calls after 256, 512, 1024, ... calls: 6 of them here.
            assert!(other <= 8 * 16, "{other} calls of the slower way");
        }
    }

    #[test]
    fn a_way_that_warms_up_is_timed_once_warm() {
        // The split, called back to back, falls from 1.2 ms to 0.45 over its first 60
        // calls in a row: it is the faster, though its first calls are the slower.
        let warming = |r: LoneRun, k: usize| match r {
            LoneRun::Inline => 0.72e-3,
            LoneRun::Split => (0.45 + 0.75 * (-(k as f64) / 15.0).exp()) * 1e-3,
        };
        let mut t = LoneTuner::default();
        let ways = run(&mut t, 2_000, warming);
        assert!(count(&ways[1_000..], LoneRun::Split) > 950);
    }

    #[test]
    fn it_follows_the_machine_when_the_faster_way_changes() {
        let mut t = LoneTuner::default();
        run(&mut t, 500, ms(0.72, 0.50));
        // The split slows down (the other core busy): within a few calls it runs inline.
        let ways = run(&mut t, 500, ms(0.72, 1.0));
        assert!(count(&ways[50..], LoneRun::Split) <= 40, "{ways:?}");
        // The split recovers: the next probe sees it, and from then it is picked again.
        let ways = run(&mut t, 2_000, ms(0.72, 0.50));
        assert!(count(&ways[1_000..], LoneRun::Inline) <= 40);
    }

    #[test]
    fn a_preempted_call_does_not_flip_the_pick() {
        // 32 calls of timing, then 218 of the split (its figure following its calls).
        let mut t = LoneTuner::default();
        run(&mut t, 250, ms(0.72, 0.50));
        let r = t.pick();
        assert_eq!(r, LoneRun::Split);
        t.record(r, 50e-3);
        assert_eq!(t.pick(), LoneRun::Split, "one 50 ms call among 0.5 ms ones");
    }
}
