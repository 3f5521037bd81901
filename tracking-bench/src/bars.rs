//! Grouped bar charts with whiskers: per group (a condition, a split) one bar per
//! controller, its interval as a whisker and, optionally, a second value as a dot. Fig. 8's
//! layout (`compare`) and the suite's.

use std::path::Path;

use plotters::prelude::*;

use crate::error::{Error, Result};

/// One bar: its height, its whisker's ends and an optional dot.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Bar {
    /// Height.
    pub value: f64,
    /// Lower end of the whisker.
    pub lo: f64,
    /// Upper end of the whisker.
    pub hi: f64,
    /// A second value drawn as a dot on the bar.
    pub dot: Option<f64>,
}

/// The chart's frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Layout<'a> {
    /// Caption.
    pub caption: &'a str,
    /// The y axis' name.
    pub y_desc: &'a str,
    /// The y axis' top.
    pub y_max: f64,
    /// Image size, pixels.
    pub size: (u32, u32),
}

/// Draws `series` (a name and one bar per group, `None` where it has none) over `groups`.
pub(crate) fn grouped_bars(
    path: &Path,
    layout: Layout<'_>,
    groups: &[String],
    series: &[(String, Vec<Option<Bar>>)],
) -> Result<()> {
    let text = crate::rollout::register_font();
    let out_err = |e: &dyn std::fmt::Display| Error::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let root = BitMapBackend::new(path, layout.size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| out_err(&e))?;
    let ng = groups.len().max(1);
    let ns = series.len().max(1);
    let mut builder = ChartBuilder::on(&root);
    builder.margin(15);
    if text {
        builder
            .caption(layout.caption, ("sans-serif", 20))
            .x_label_area_size(40)
            .y_label_area_size(60);
    }
    let mut chart = builder
        .build_cartesian_2d(0.0..ng as f64, 0.0..layout.y_max)
        .map_err(|e| out_err(&e))?;
    if text {
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(ng * 2 + 1)
            .x_label_formatter(&|x| {
                let k = (x - 0.5).round();
                if (x - 0.5 - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < groups.len() {
                    groups[k as usize].clone()
                } else {
                    String::new()
                }
            })
            .y_desc(layout.y_desc)
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| out_err(&e))?;
    }
    let palette = [
        BLUE,
        RED,
        GREEN,
        MAGENTA,
        CYAN,
        BLACK,
        RGBColor(255, 140, 0),
        RGBColor(120, 60, 160),
    ];
    let width = 0.8 / ns as f64;
    for (si, (name, bars)) in series.iter().enumerate() {
        let colour = palette[si % palette.len()];
        for (gi, bar) in bars.iter().enumerate() {
            let Some(b) = bar else { continue };
            let x0 = gi as f64 + 0.1 + si as f64 * width;
            let x1 = x0 + width * 0.9;
            let xm = 0.5 * (x0 + x1);
            let w = width * 0.2;
            chart
                .draw_series([Rectangle::new(
                    [(x0, 0.0), (x1, b.value)],
                    colour.mix(0.7).filled(),
                )])
                .map_err(|e| out_err(&e))?;
            chart
                .draw_series([
                    PathElement::new(vec![(xm, b.lo), (xm, b.hi)], BLACK),
                    PathElement::new(vec![(xm - w, b.lo), (xm + w, b.lo)], BLACK),
                    PathElement::new(vec![(xm - w, b.hi), (xm + w, b.hi)], BLACK),
                ])
                .map_err(|e| out_err(&e))?;
            if let Some(d) = b.dot {
                chart
                    .draw_series([Circle::new((xm, d), 4, BLACK.filled())])
                    .map_err(|e| out_err(&e))?;
            }
        }
        if text {
            chart
                .draw_series([Rectangle::new([(0.0, 0.0), (0.0, 0.0)], colour.filled())])
                .map_err(|e| out_err(&e))?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 10, y + 5)], colour.filled())
                });
        }
    }
    if text {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| out_err(&e))?;
    }
    root.present().map_err(|e| out_err(&e))?;
    Ok(())
}
