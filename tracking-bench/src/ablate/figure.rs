//! The learning-curve figure `ablate` draws from the results (`ablate.png`).

use std::path::Path;

use plotters::prelude::*;

use super::{Group, SettingResult, io_err};
use crate::error::Result;

const PALETTE: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
];

type Series = (String, Vec<(f64, (f64, f64, f64))>);

/// Draws the learning curves: one column per group (the deviations beside the
/// hierarchical both-losses reference); rows: evaluation steps tracked against env steps
/// and against wall-clock, and training episode length against env steps; the mean over
/// seeds with a min/max band.
pub fn plot(results: &[SettingResult], path: &Path) -> Result<()> {
    let text = crate::rollout::register_font();
    let e = |x: &dyn std::fmt::Display| io_err(path, x);
    let groups = [Group::Hierarchical, Group::EndToEnd, Group::Deviation];
    let root = BitMapBackend::new(path, (1500, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let cells = root.split_evenly((3, 3));
    let rows: [(&str, &str); 3] = [
        ("eval-25m steps tracked", "env steps"),
        ("eval-25m steps tracked", "training wall-clock (min)"),
        ("training episode length", "env steps"),
    ];
    for (k, area) in cells.iter().enumerate() {
        let (row, col) = (k / 3, k % 3);
        let g = groups[col];
        let members: Vec<&SettingResult> = results
            .iter()
            .filter(|r| !r.seeds.is_empty())
            .filter(|r| r.group == g || (g == Group::Deviation && r.name == "hier-both"))
            .collect();
        let series: Vec<Series> = members
            .iter()
            .map(|r| {
                let pts = match row {
                    0 => r.curve.iter().map(|p| (p.env_steps, p.steps)).collect(),
                    1 => r.curve.iter().map(|p| (p.wall_min, p.steps)).collect(),
                    _ => r.training.clone(),
                };
                (r.name.clone(), pts)
            })
            .collect();
        let xmax = series
            .iter()
            .flat_map(|s| s.1.iter().map(|p| p.0))
            .fold(1e-9, f64::max);
        let ymax = series
            .iter()
            .flat_map(|s| s.1.iter().map(|p| p.1.2))
            .fold(1.0, f64::max);
        let mut b = ChartBuilder::on(area);
        b.margin(10);
        if text {
            b.caption(
                format!("{}: {}", g.title(), rows[row].0),
                ("sans-serif", 14),
            )
            .x_label_area_size(30)
            .y_label_area_size(45);
        }
        let mut chart = b
            .build_cartesian_2d(0.0..xmax * 1.05, 0.0..ymax * 1.1)
            .map_err(|x| e(&x))?;
        if text {
            chart
                .configure_mesh()
                .x_desc(rows[row].1)
                .label_style(("sans-serif", 11))
                .draw()
                .map_err(|x| e(&x))?;
        }
        for (i, (name, pts)) in series.iter().enumerate() {
            let c = PALETTE[i % PALETTE.len()];
            if pts.len() > 1 {
                let band: Vec<(f64, f64)> = pts
                    .iter()
                    .map(|p| (p.0, p.1.2))
                    .chain(pts.iter().rev().map(|p| (p.0, p.1.1)))
                    .collect();
                chart
                    .draw_series(std::iter::once(Polygon::new(band, c.mix(0.12).filled())))
                    .map_err(|x| e(&x))?;
            }
            let line = chart
                .draw_series(LineSeries::new(
                    pts.iter().map(|p| (p.0, p.1.0)),
                    c.stroke_width(2),
                ))
                .map_err(|x| e(&x))?;
            if text {
                line.label(name.clone()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 15, y)], c.stroke_width(2))
                });
            }
        }
        if text && !series.is_empty() {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 11))
                .draw()
                .map_err(|x| e(&x))?;
        }
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}
