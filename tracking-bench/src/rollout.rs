//! Recordings of episodes as pictures: PNG frames, a GIF of the camera view and a
//! top-down plot ([`write_recording`]), and the font the plots draw with. The episodes and
//! their metrics are `tracking_env::episode`'s.

use std::path::Path;

pub use tracking_env::episode::{
    EpisodeMetrics, Recording, Summary, run_batched, run_episode, write_metrics,
};

use crate::error::{Error, Result};

fn out_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Writes a recording: numbered PNG frames, an animated GIF of the camera view (upscaled
/// 2x, 20 frames/s) and a top-down plot of both trajectories, into `dir`.
pub fn write_recording(dir: &Path, rec: &Recording, name: &str) -> Result<()> {
    use image::codecs::gif::{GifEncoder, Repeat};
    use image::{Delay, Frame as GifFrame, RgbaImage};
    std::fs::create_dir_all(dir).map_err(|e| out_err(dir, e))?;
    let (w, h) = rec.size;
    for (k, f) in rec.frames.iter().enumerate() {
        let p = dir.join(format!("{name}_{k:04}.png"));
        image::RgbImage::from_raw(w, h, f.clone())
            .ok_or_else(|| out_err(&p, "bad frame size"))?
            .save(&p)
            .map_err(|e| out_err(&p, e))?;
    }
    let p = dir.join(format!("{name}.gif"));
    let file = std::fs::File::create(&p).map_err(|e| out_err(&p, e))?;
    let mut gif = GifEncoder::new_with_speed(std::io::BufWriter::new(file), 10);
    gif.set_repeat(Repeat::Infinite)
        .map_err(|e| out_err(&p, e))?;
    let s = 2;
    for f in &rec.frames {
        let mut img = RgbaImage::new(w * s, h * s);
        for (x, y, px) in img.enumerate_pixels_mut() {
            let k = 3 * ((y / s) * w + x / s) as usize;
            *px = image::Rgba([f[k], f[k + 1], f[k + 2], 255]);
        }
        gif.encode_frame(GifFrame::from_parts(
            img,
            0,
            0,
            Delay::from_numer_denom_ms(50, 1),
        ))
        .map_err(|e| out_err(&p, e))?;
    }
    drop(gif);
    plot_top_down(&dir.join(format!("{name}_top_down.png")), rec)
}

fn plot_top_down(path: &Path, rec: &Recording) -> Result<()> {
    use plotters::prelude::*;
    let all: Vec<(f64, f64)> = rec.quad.iter().chain(&rec.target).copied().collect();
    let (x0, x1) = all
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let (y0, y1) = all
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.1), b.max(p.1)));
    let pad = 1.0;
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    let font = register_font();
    let draw = || -> std::result::Result<(), Box<dyn std::error::Error>> {
        root.fill(&WHITE)?;
        let mut b = ChartBuilder::on(&root);
        b.margin(15).x_label_area_size(35).y_label_area_size(45);
        if font {
            b.caption(
                "top-down: target (red) and quadrotor (blue); dots mark the start",
                ("sans-serif", 16),
            );
        }
        let mut c = b.build_cartesian_2d((x0 - pad)..(x1 + pad), (y0 - pad)..(y1 + pad))?;
        if font {
            c.configure_mesh().x_desc("x [m]").y_desc("y [m]").draw()?;
        } else {
            c.configure_mesh().x_labels(0).y_labels(0).draw()?;
        }
        c.draw_series(LineSeries::new(
            rec.target.iter().copied(),
            RED.stroke_width(3),
        ))?;
        c.draw_series(LineSeries::new(
            rec.quad.iter().copied(),
            BLUE.stroke_width(2),
        ))?;
        if let (Some(a), Some(b)) = (rec.quad.first(), rec.target.first()) {
            c.draw_series([
                Circle::new(*a, 5, BLUE.filled()),
                Circle::new(*b, 5, RED.filled()),
            ])?;
        }
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| out_err(path, e))
}

/// The font plots draw their text with: DejaVu Sans, shipped in the crate
/// (`assets/DejaVuSans.ttf`, under its licence in `assets/DejaVuSans-LICENSE.txt`), so a
/// machine without system fonts still gets labelled plots.
static DEJAVU_SANS: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Registers the shipped DejaVu Sans as plotters' `sans-serif` once; `false` only when
/// plotters rejects it.
pub fn register_font() -> bool {
    static FONT: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *FONT.get_or_init(|| {
        plotters::style::register_font(
            "sans-serif",
            plotters::style::FontStyle::Normal,
            DEJAVU_SANS,
        )
        .is_ok()
    })
}
