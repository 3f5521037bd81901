//! Episodes of a high-level controller: per-episode metrics, summaries and recordings.

use std::path::Path;

use serde::Serialize;

use crate::env::{EndReason, TrackingEnv};
use crate::error::{Error, Result};
use crate::oracle::Oracle;

/// A high-level controller: from the environment (its frames, or for the oracle its true
/// state) to the normalised action.
pub trait HighLevel {
    /// Called at every episode start.
    fn reset(&mut self, env: &TrackingEnv);
    /// The action for the current step; an error (a failed forward pass, say) ends the
    /// episode with it rather than substituting a command.
    fn act(&mut self, env: &TrackingEnv) -> Result<Vec<f32>>;
}

/// Zero commands every step: in the velocity action mode the quadrotor holds its position
/// and heading while the person walks away. The floor any tracker has to beat.
#[derive(Debug, Clone, Copy)]
pub struct Hover {
    /// Values per action (2 in the velocity mode, 4 in the motor mode).
    pub action_dim: usize,
}

impl HighLevel for Hover {
    fn reset(&mut self, _env: &TrackingEnv) {}
    fn act(&mut self, _env: &TrackingEnv) -> Result<Vec<f32>> {
        Ok(vec![0.0; self.action_dim])
    }
}

impl HighLevel for Oracle {
    fn reset(&mut self, _env: &TrackingEnv) {
        Oracle::reset(self);
    }
    fn act(&mut self, env: &TrackingEnv) -> Result<Vec<f32>> {
        Ok(Oracle::act(self, env.info()).to_vec())
    }
}

/// Metrics of one episode.
#[derive(Debug, Clone, Serialize)]
pub struct EpisodeMetrics {
    /// Episode index.
    pub episode: usize,
    /// Its seed.
    pub seed: u64,
    /// Control steps the target was tracked.
    pub steps: u32,
    /// The target reached the end of its path.
    pub success: bool,
    /// Sum of rewards.
    pub episode_return: f64,
    /// Mean |rho - rho_d|, m.
    pub mean_abs_rho_err: f64,
    /// Mean |phi|, rad.
    pub mean_abs_phi: f64,
    /// Why it ended.
    pub end: Option<EndReason>,
}

/// The summary of a set of episodes.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Number of episodes.
    pub episodes: usize,
    /// Fraction that reached the end of the path.
    pub success_rate: f64,
    /// Mean steps tracked.
    pub mean_steps: f64,
    /// Least steps tracked.
    pub min_steps: u32,
    /// Most steps tracked.
    pub max_steps: u32,
    /// Mean return.
    pub mean_return: f64,
}

impl Summary {
    /// Summarises episodes.
    pub fn of(eps: &[EpisodeMetrics]) -> Self {
        let n = eps.len().max(1) as f64;
        Self {
            episodes: eps.len(),
            success_rate: eps.iter().filter(|e| e.success).count() as f64 / n,
            mean_steps: eps.iter().map(|e| e.steps as f64).sum::<f64>() / n,
            min_steps: eps.iter().map(|e| e.steps).min().unwrap_or(0),
            max_steps: eps.iter().map(|e| e.steps).max().unwrap_or(0),
            mean_return: eps.iter().map(|e| e.episode_return).sum::<f64>() / n,
        }
    }

    /// The line the CLI prints last.
    pub fn line(&self) -> String {
        format!(
            "episodes={} success_rate={:.3} mean_steps={:.1} mean_return={:.2}",
            self.episodes, self.success_rate, self.mean_steps, self.mean_return
        )
    }
}

/// What a recorded episode keeps: frames and both trajectories.
#[derive(Debug, Default, Clone)]
pub struct Recording {
    /// RGB frames, `width x height x 3`.
    pub frames: Vec<Vec<u8>>,
    /// Image size.
    pub size: (u32, u32),
    /// Quadrotor positions (x, y).
    pub quad: Vec<(f64, f64)>,
    /// Target positions (x, y).
    pub target: Vec<(f64, f64)>,
}

/// Runs one episode; `record` keeps the frames and trajectories.
pub fn run_episode(
    env: &mut TrackingEnv,
    ctrl: &mut dyn HighLevel,
    episode: usize,
    seed: u64,
    mut record: Option<&mut Recording>,
) -> Result<EpisodeMetrics> {
    env.reset(seed)?;
    ctrl.reset(env);
    let rho_d = env.scenario().reward.rho_d;
    let (mut ret, mut rho_err, mut phi_abs) = (0.0, 0.0, 0.0);
    let keep = |env: &TrackingEnv, rec: &mut Option<&mut Recording>| {
        if let Some(r) = rec.as_deref_mut() {
            let f = env.frame();
            r.size = (f.width, f.height);
            r.frames.push(f.rgb.clone());
            let q = env.quad_state().position;
            r.quad.push((q.x, q.y));
            let t = env.target().state().position;
            r.target.push((t.x, t.y));
        }
    };
    keep(env, &mut record);
    loop {
        let action = ctrl.act(env)?;
        let s = env.step(&action)?;
        ret += s.reward;
        rho_err += (s.info.rho - rho_d).abs();
        phi_abs += s.info.phi.abs();
        let (done, info) = (s.terminated || s.truncated, s.info);
        keep(env, &mut record);
        if done {
            let n = info.step.max(1) as f64;
            return Ok(EpisodeMetrics {
                episode,
                seed,
                steps: info.step,
                success: info.end == Some(EndReason::TargetFinished),
                episode_return: ret,
                mean_abs_rho_err: rho_err / n,
                mean_abs_phi: phi_abs / n,
                end: info.end,
            });
        }
    }
}

fn out_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Writes per-episode metrics as CSV and JSON (`episodes.csv`, `episodes.json`) and the
/// summary as `summary.json` into `dir`.
pub fn write_metrics(dir: &Path, eps: &[EpisodeMetrics], summary: &Summary) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| out_err(dir, e))?;
    let mut csv =
        String::from("episode,seed,steps,success,return,mean_abs_rho_err,mean_abs_phi,end\n");
    for e in eps {
        csv.push_str(&format!(
            "{},{},{},{},{:.4},{:.4},{:.4},{}\n",
            e.episode,
            e.seed,
            e.steps,
            e.success,
            e.episode_return,
            e.mean_abs_rho_err,
            e.mean_abs_phi,
            e.end
                .map_or("none".to_string(), |r| serde_json::to_string(&r)
                    .unwrap_or_default()
                    .replace('"', ""))
        ));
    }
    let p = dir.join("episodes.csv");
    std::fs::write(&p, csv).map_err(|e| out_err(&p, e))?;
    let p = dir.join("episodes.json");
    std::fs::write(
        &p,
        serde_json::to_string_pretty(eps).map_err(|e| out_err(&p, e))?,
    )
    .map_err(|e| out_err(&p, e))?;
    let p = dir.join("summary.json");
    std::fs::write(
        &p,
        serde_json::to_string_pretty(summary).map_err(|e| out_err(&p, e))?,
    )
    .map_err(|e| out_err(&p, e))?;
    Ok(())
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
