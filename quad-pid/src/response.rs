//! Step-response metrics, for tuning and for tests.

/// Metrics of a step response from `initial` to `target`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepMetrics {
    /// Time from the step to the first crossing of 90% of the change, s (`None`: never).
    pub time_to_90: Option<f64>,
    /// 10%-90% rise time, s.
    pub rise_time: Option<f64>,
    /// Largest excursion beyond the target, as a fraction of the change (0 if none).
    pub overshoot: f64,
    /// Time after which the response stays within `band` of the target (fraction of the
    /// change), s (`None`: never settles within the series).
    pub settling_time: Option<f64>,
    /// Mean of the last 20% of the series.
    pub steady_state: f64,
}

impl StepMetrics {
    /// Computes the metrics of samples `(t, y)` (t relative to the step) for a step from
    /// `initial` to `target`, with settling band `band` (e.g. 0.02 for 2%).
    pub fn compute(samples: &[(f64, f64)], initial: f64, target: f64, band: f64) -> Self {
        let change = target - initial;
        let frac = |y: f64| {
            if change == 0.0 {
                0.0
            } else {
                (y - initial) / change
            }
        };
        let first = |level: f64| {
            samples
                .iter()
                .find(|(_, y)| frac(*y) >= level)
                .map(|(t, _)| *t)
        };
        let t10 = first(0.1);
        let t90 = first(0.9);
        let overshoot = samples
            .iter()
            .map(|(_, y)| frac(*y) - 1.0)
            .fold(0.0, f64::max);
        let settling_time = match samples
            .iter()
            .rposition(|(_, y)| (frac(*y) - 1.0).abs() > band)
        {
            None => samples.first().map(|s| s.0),
            Some(i) if i + 1 < samples.len() => Some(samples[i + 1].0),
            Some(_) => None,
        };
        let tail = &samples[samples.len() * 4 / 5..];
        let steady_state = tail.iter().map(|s| s.1).sum::<f64>() / tail.len().max(1) as f64;
        Self {
            time_to_90: t90,
            rise_time: match (t10, t90) {
                (Some(a), Some(b)) => Some(b - a),
                _ => None,
            },
            overshoot,
            settling_time,
            steady_state,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_response() {
        // y = 1 - exp(-t): t90 = ln 10, rise = ln 9, no overshoot, 2% settling at ln 50.
        let s: Vec<(f64, f64)> = (0..10_000)
            .map(|i| i as f64 * 1e-3)
            .map(|t| (t, 1.0 - (-t).exp()))
            .collect();
        let m = StepMetrics::compute(&s, 0.0, 1.0, 0.02);
        assert!((m.time_to_90.unwrap() - 10f64.ln()).abs() < 2e-3);
        assert!((m.rise_time.unwrap() - 9f64.ln()).abs() < 2e-3);
        assert_eq!(m.overshoot, 0.0);
        assert!((m.settling_time.unwrap() - 50f64.ln()).abs() < 2e-3);
    }

    #[test]
    fn overshoot_is_measured() {
        let s = [(0.0, 0.0), (1.0, 1.3), (2.0, 0.9), (3.0, 1.0), (4.0, 1.0)];
        let m = StepMetrics::compute(&s, 0.0, 1.0, 0.02);
        assert!((m.overshoot - 0.3).abs() < 1e-12);
        assert_eq!(m.settling_time, Some(3.0));
    }
}
