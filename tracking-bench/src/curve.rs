//! [`plot_learning_curve`]: a run's learning curve with the update's diagnostics, drawn
//! from its per-iteration metrics.

use std::path::Path;

use plotters::prelude::*;
use ppo_aux::IterationMetrics;

use crate::error::{Error, Result};

/// One panel of the learning curve: title, x label, points.
type Panel<'a> = (&'a str, &'a str, Vec<(f64, f64)>);

/// Draws episodic return and length against environment steps and wall-clock time, and
/// the update's diagnostics (KL, clip fraction, sigma, entropy, explained variance, every
/// loss term, the per-term gradient norms when logged) against environment steps.
pub fn plot_learning_curve(history: &[IterationMetrics], path: &Path) -> Result<()> {
    // Without a font on the machine the panels are drawn without text.
    let text = crate::rollout::register_font();
    let out_err = |e: &dyn std::fmt::Display| Error::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let root = BitMapBackend::new(path, (1400, 1050)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| out_err(&e))?;
    let panels = root.split_evenly((4, 4));
    let pts = |f: &dyn Fn(&IterationMetrics) -> Option<f64>,
               x: &dyn Fn(&IterationMetrics) -> f64|
     -> Vec<(f64, f64)> {
        history
            .iter()
            .filter_map(|m| f(m).filter(|v| v.is_finite()).map(|y| (x(m), y)))
            .collect()
    };
    let steps = |m: &IterationMetrics| m.global_step as f64;
    let hours = |m: &IterationMetrics| m.wall_s / 3600.0;
    let grad = |k: usize| move |m: &IterationMetrics| m.term_grad_norms.map(|g| g[k]);
    let series: Vec<Panel<'_>> = vec![
        (
            "episodic return",
            "env steps",
            pts(&|m| m.episodic_return, &steps),
        ),
        (
            "episode length (steps)",
            "env steps",
            pts(&|m| m.episodic_length, &steps),
        ),
        (
            "episodic return",
            "wall-clock (h)",
            pts(&|m| m.episodic_return, &hours),
        ),
        (
            "episode length (steps)",
            "wall-clock (h)",
            pts(&|m| m.episodic_length, &hours),
        ),
        (
            "approx KL",
            "env steps",
            pts(&|m| Some(m.approx_kl), &steps),
        ),
        (
            "clip fraction",
            "env steps",
            pts(&|m| Some(m.clipfrac), &steps),
        ),
        (
            "sigma (mean exp log-std)",
            "env steps",
            pts(&|m| Some(m.sigma), &steps),
        ),
        ("entropy", "env steps", pts(&|m| Some(m.entropy), &steps)),
        (
            "explained variance",
            "env steps",
            pts(&|m| Some(m.explained_variance), &steps),
        ),
        (
            "value loss",
            "env steps",
            pts(&|m| Some(m.value_loss), &steps),
        ),
        (
            "policy (or imitation) loss",
            "env steps",
            pts(&|m| Some(m.policy_loss), &steps),
        ),
        (
            "segmentation loss",
            "env steps",
            pts(&|m| Some(m.seg_loss), &steps),
        ),
        (
            "motion-in-depth loss",
            "env steps",
            pts(&|m| Some(m.dep_loss), &steps),
        ),
        ("grad norm: policy term", "env steps", pts(&grad(0), &steps)),
        ("grad norm: value term", "env steps", pts(&grad(1), &steps)),
        ("grad norm: seg term", "env steps", pts(&grad(2), &steps)),
    ];
    for (area, (title, xlabel, data)) in panels.iter().zip(series.iter()) {
        let xmax = data.iter().map(|p| p.0).fold(1e-9, f64::max);
        let (ymin, ymax) = data
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.1), b.max(p.1))
            });
        let (ymin, ymax) = if ymin.is_finite() {
            (
                ymin.min(0.0),
                if ymax > ymin.min(0.0) {
                    ymax
                } else {
                    ymin.min(0.0) + 1.0
                },
            )
        } else {
            (0.0, 1.0)
        };
        let mut builder = ChartBuilder::on(area);
        builder.margin(10);
        if text {
            builder
                .caption(*title, ("sans-serif", 18))
                .x_label_area_size(35)
                .y_label_area_size(50);
        }
        let mut chart = builder
            .build_cartesian_2d(0.0..xmax * 1.05, ymin..ymax * 1.05)
            .map_err(|e| out_err(&e))?;
        if text {
            chart
                .configure_mesh()
                .x_desc(*xlabel)
                .label_style(("sans-serif", 12))
                .draw()
                .map_err(|e| out_err(&e))?;
        }
        chart
            .draw_series(LineSeries::new(data.iter().copied(), &BLUE))
            .map_err(|e| out_err(&e))?;
    }
    root.present().map_err(|e| out_err(&e))?;
    Ok(())
}
