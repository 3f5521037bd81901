//! Top-down plot of 20 random training paths and of the 25 m evaluation path.
//!
//! ```text
//! cargo run --release -p target-walker --example paths [-- OUT_DIR]
//! ```
//!
//! Writes `OUT_DIR/paths.png` (default `out/`) and prints each path's length.

use plotters::prelude::*;
use target_walker::{TargetMotion, Walker, WalkerConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "out".into()));
    std::fs::create_dir_all(&out)?;
    let mut train = Walker::new(WalkerConfig::default())?;
    let mut paths = Vec::new();
    for seed in 0..20 {
        train.reset(seed)?;
        paths.push(train.path().polyline(0.05));
    }
    let eval_file = concat!(env!("CARGO_MANIFEST_DIR"), "/paths/eval-25m.toml");
    let eval = Walker::new(WalkerConfig::from_path(eval_file)?)?;
    let eval_line = eval.path().polyline(0.05);
    let lengths: Vec<String> = (0..20u64)
        .map(|s| {
            train
                .reset(s)
                .map(|_| format!("{:.2}", train.path().length()))
        })
        .collect::<Result<_, _>>()?;
    println!("training path lengths (m): {}", lengths.join(" "));
    println!(
        "evaluation path length: {:.2} m (start to end {:.2} m)",
        eval.path().length(),
        (eval.path().end() - eval.path().start()).length()
    );

    let font = register_font();
    let path = out.join("paths.png");
    let root = BitMapBackend::new(&path, (1200, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let (left, right) = root.split_horizontally(520);
    let mut b = ChartBuilder::on(&left);
    b.margin(15).x_label_area_size(30).y_label_area_size(40);
    if font {
        b.caption("20 random training paths (10 m, n = 8)", ("sans-serif", 16));
    }
    let mut c = b.build_cartesian_2d(-1.0..11.0, -6.0..6.0)?;
    if font {
        c.configure_mesh().x_desc("x [m]").y_desc("y [m]").draw()?;
    } else {
        c.configure_mesh().x_labels(0).y_labels(0).draw()?;
    }
    for (i, p) in paths.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        c.draw_series(LineSeries::new(
            p.iter().map(|v| (v.x, v.y)),
            color.stroke_width(2),
        ))?;
    }
    let mut b = ChartBuilder::on(&right);
    b.margin(15).x_label_area_size(30).y_label_area_size(40);
    if font {
        b.caption("unseen evaluation path (25 m)", ("sans-serif", 16));
    }
    let mut c = b.build_cartesian_2d(-1.0..26.0, -6.0..6.0)?;
    if font {
        c.configure_mesh().x_desc("x [m]").y_desc("y [m]").draw()?;
    } else {
        c.configure_mesh().x_labels(0).y_labels(0).draw()?;
    }
    c.draw_series(LineSeries::new(
        eval_line.iter().map(|v| (v.x, v.y)),
        BLUE.stroke_width(3),
    ))?;
    c.draw_series(
        eval.path()
            .spline()
            .control_points()
            .iter()
            .map(|p| Circle::new((p.x, p.y), 4, RED.filled())),
    )?;
    root.present()?;
    println!("wrote {}", path.display());
    Ok(())
}

/// Registers DejaVu Sans for plot text when the system has it; plots lose their labels otherwise.
fn register_font() -> bool {
    for path in [
        "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    ] {
        if let Ok(bytes) = std::fs::read(path) {
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                return true;
            }
        }
    }
    false
}
