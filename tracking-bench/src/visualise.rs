//! `tracking-bench visualise` (the paper's Figs. 9-13): what the network does on one test
//! episode. The commands against the true errors (Fig. 9, scatter with a fitted cubic;
//! Fig. 10, time series), three six-step windows of the frames O, the segmentation
//! sigmoid(Z) and the velocity map W (Figs. 11-13), and an animated GIF.

use std::path::Path;

use image::{Rgb, RgbImage};
use plotters::prelude::*;
use rl_policy::{Actor, BnMode, FastNet};
use serde::Serialize;

use tracking_env::{FrameStack, Scenario, TrackingEnv};

use crate::error::{Error, Result};

/// One step of a visualised episode.
#[derive(Debug, Clone)]
pub struct VisStep {
    /// True distance error `rho - rho_d`, m.
    pub rho_err: f64,
    /// True yaw (bearing) error `phi`, rad, positive to the left.
    pub phi: f64,
    /// Normalised forward command.
    pub fb: f32,
    /// Normalised yaw-rate command.
    pub yaw: f32,
    /// The newest camera frame (RGB, `h x w x 3`).
    pub rgb: Vec<u8>,
    /// `sigmoid(Z)` of the newest frame, `h x w`.
    pub z: Vec<f32>,
    /// W averaged over its channels, `12 x 12` (each channel is one learned velocity
    /// feature; their mean is one image, the paper shows one map per step).
    pub w: Vec<f32>,
    /// Quadrotor and target positions (x, y), m.
    pub quad: (f64, f64),
    /// Target position (x, y), m.
    pub target: (f64, f64),
}

/// Flies one deterministic episode with `net` fed `stack`'s frames (the one its sidecar
/// records), keeping what the figures need.
pub fn record(
    net: &FastNet,
    stack: FrameStack,
    scenario: &Scenario,
    seed: u64,
) -> Result<Vec<VisStep>> {
    let mut env = TrackingEnv::new(scenario.clone())?;
    env.reset(seed)?;
    let rho_d = scenario.reward.rho_d;
    let mut obs = Vec::new();
    let mut out = Vec::new();
    loop {
        let n = env.frame().rgb.len();
        obs.resize(stack.frames() * n, 0);
        stack.write_rgb(&env.sensors(), &mut obs);
        let t = rl_policy::obs_to_tensor(&obs, 1, net.input_shape(), net.device())?;
        let (mean, z, w) = outputs(net, &t)?;
        let action: Vec<f32> = mean.iter().map(|a| a.clamp(-1.0, 1.0)).collect();
        let rgb = env.frame().rgb.clone();
        let q = env.quad_state().position;
        let p = env.target().state().position;
        let s = env.step(&action)?;
        out.push(VisStep {
            rho_err: s.info.rho - rho_d,
            phi: s.info.phi,
            fb: action[0],
            yaw: action.get(1).copied().unwrap_or(0.0),
            rgb,
            z: z.iter().map(|&x| 1.0 / (1.0 + (-x).exp())).collect(),
            w,
            quad: (q.x, q.y),
            target: (p.x, p.y),
        });
        if s.terminated || s.truncated {
            return Ok(out);
        }
    }
}

/// The mean action, the newest frame's Z and W's channel mean of one observation.
fn outputs(
    net: &FastNet,
    obs: &rl_policy::Tensor,
) -> rl_policy::Result<(Vec<f32>, Vec<f32>, Vec<f32>)> {
    let f = net.forward(obs, BnMode::Eval)?;
    let mean: Vec<f32> = f.mean.flatten_all()?.to_vec1()?;
    let z: Vec<f32> = match &f.z {
        Some(z) => {
            let frames = z.dims()[1];
            z.narrow(1, frames - 1, 1)?.flatten_all()?.to_vec1()?
        }
        None => Vec::new(),
    };
    let w: Vec<f32> = match &f.w {
        Some(w) => w.mean(1)?.flatten_all()?.to_vec1()?,
        None => Vec::new(),
    };
    Ok((mean, z, w))
}

/// Least-squares cubic `c0 + c1 x + c2 x^2 + c3 x^3` through the points.
pub fn fit_cubic(pts: &[(f64, f64)]) -> [f64; 4] {
    let mut a = [[0f64; 5]; 4];
    for &(x, y) in pts {
        let p = [1.0, x, x * x, x * x * x];
        for i in 0..4 {
            for j in 0..4 {
                a[i][j] += p[i] * p[j];
            }
            a[i][4] += p[i] * y;
        }
    }
    // Gauss-Jordan with partial pivoting (a ridge of 1e-9 keeps it regular).
    for (i, row) in a.iter_mut().enumerate() {
        row[i] += 1e-9;
    }
    for c in 0..4 {
        let piv = (c..4)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap_or(c);
        a.swap(c, piv);
        let d = a[c][c];
        if d.abs() < 1e-300 {
            continue;
        }
        for v in a[c].iter_mut() {
            *v /= d;
        }
        for r in 0..4 {
            if r != c {
                let f = a[r][c];
                let rowc = a[c];
                for (v, cv) in a[r].iter_mut().zip(rowc) {
                    *v -= f * cv;
                }
            }
        }
    }
    [a[0][4], a[1][4], a[2][4], a[3][4]]
}

fn cubic(c: &[f64; 4], x: f64) -> f64 {
    c[0] + x * (c[1] + x * (c[2] + x * c[3]))
}

/// The figures' numbers.
#[derive(Debug, Clone, Serialize)]
pub struct VisSummary {
    /// Steps of the episode.
    pub steps: usize,
    /// Whether the target reached the end of its path.
    pub success: bool,
    /// Slope of the yaw command against the yaw error inside |phi| < 0.1 rad (linear
    /// least squares), per rad.
    pub yaw_slope_small_error: f64,
    /// Smallest |phi| at which the fitted cubic's yaw command reaches 0.95 in magnitude
    /// (`None` when it never does within the errors seen).
    pub yaw_saturation_rad: Option<f64>,
    /// Slope of the forward command against the distance error (linear), per m.
    pub fb_slope: f64,
    /// First steps of the three windows of Figs. 11-13 (left, ahead and receding, right).
    pub windows: [usize; 3],
}

fn slope(pts: &[(f64, f64)]) -> f64 {
    let n = pts.len().max(1) as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx > 0.0 { sxy / sxx } else { f64::NAN }
}

/// Chooses the three six-step windows as the paper did: the target furthest left (largest
/// mean bearing), ahead and receding (|bearing| < 0.1 rad, the distance error rising the
/// most), and furthest right.
pub fn choose_windows(steps: &[VisStep]) -> [usize; 3] {
    const L: usize = 6;
    if steps.len() < L {
        return [0; 3];
    }
    let starts = 0..=steps.len() - L;
    let mean_phi = |s: usize| steps[s..s + L].iter().map(|v| v.phi).sum::<f64>() / L as f64;
    let left = starts
        .clone()
        .max_by(|&a, &b| mean_phi(a).total_cmp(&mean_phi(b)))
        .unwrap_or(0);
    let right = starts
        .clone()
        .min_by(|&a, &b| mean_phi(a).total_cmp(&mean_phi(b)))
        .unwrap_or(0);
    let rise = |s: usize| steps[s + L - 1].rho_err - steps[s].rho_err;
    let ahead = starts
        .filter(|&s| steps[s..s + L].iter().all(|v| v.phi.abs() < 0.1))
        .max_by(|&a, &b| rise(a).total_cmp(&rise(b)))
        .unwrap_or(steps.len() / 2);
    [left, ahead, right]
}

/// Writes Figs. 9-13 and the GIF into `dir`; returns the summary.
pub fn write_figures(
    steps: &[VisStep],
    success: bool,
    size: (u32, u32),
    dir: &Path,
) -> Result<VisSummary> {
    std::fs::create_dir_all(dir).map_err(|e| Error::Output {
        path: dir.display().to_string(),
        message: e.to_string(),
    })?;
    let fb_pts: Vec<(f64, f64)> = steps.iter().map(|s| (s.rho_err, s.fb as f64)).collect();
    let yaw_pts: Vec<(f64, f64)> = steps.iter().map(|s| (s.phi, s.yaw as f64)).collect();
    let small: Vec<(f64, f64)> = yaw_pts
        .iter()
        .copied()
        .filter(|p| p.0.abs() < 0.1)
        .collect();
    let cy = fit_cubic(&yaw_pts);
    // Searched only inside the errors seen on each side (no extrapolation of the fit).
    let hi = yaw_pts.iter().map(|p| p.0).fold(0.0, f64::max);
    let lo = yaw_pts.iter().map(|p| p.0).fold(0.0, f64::min);
    let saturation = (1..=1000).map(|k| k as f64 / 1000.0).find_map(|f| {
        [hi * f, lo * f]
            .into_iter()
            .find(|&x| cubic(&cy, x).abs() >= 0.95)
            .map(f64::abs)
    });
    let windows = choose_windows(steps);
    scatter(
        &dir.join("fig9_commands_vs_errors.png"),
        [
            (
                "forward command vs distance error (m)",
                &fb_pts,
                fit_cubic(&fb_pts),
            ),
            ("yaw command vs yaw error (rad)", &yaw_pts, cy),
        ],
    )?;
    series(&dir.join("fig10_time_series.png"), steps)?;
    for (k, (&w, name)) in windows
        .iter()
        .zip([
            "fig11_target_left",
            "fig12_target_ahead",
            "fig13_target_right",
        ])
        .enumerate()
    {
        let _ = k;
        grid(steps, w, size, &dir.join(format!("{name}.png")))?;
    }
    gif(steps, size, &dir.join("episode.gif"))?;
    Ok(VisSummary {
        steps: steps.len(),
        success,
        yaw_slope_small_error: slope(&small),
        yaw_saturation_rad: saturation,
        fb_slope: slope(&fb_pts),
        windows,
    })
}

fn out_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

type ScatterPanel<'a> = (&'a str, &'a Vec<(f64, f64)>, [f64; 4]);

fn scatter(path: &Path, panels: [ScatterPanel<'_>; 2]) -> Result<()> {
    crate::rollout::register_font();
    let root = BitMapBackend::new(path, (1100, 450)).into_drawing_area();
    let draw = || -> std::result::Result<(), Box<dyn std::error::Error>> {
        root.fill(&WHITE)?;
        for (area, (title, pts, c)) in root.split_evenly((1, 2)).iter().zip(panels) {
            let x0 = pts.iter().map(|p| p.0).fold(f64::MAX, f64::min).min(-0.01);
            let x1 = pts.iter().map(|p| p.0).fold(f64::MIN, f64::max).max(0.01);
            let mut ch = ChartBuilder::on(area)
                .margin(12)
                .caption(title, ("sans-serif", 17))
                .x_label_area_size(35)
                .y_label_area_size(45)
                .build_cartesian_2d(x0..x1, -1.05..1.05)?;
            ch.configure_mesh().y_desc("normalised command").draw()?;
            ch.draw_series(
                pts.iter()
                    .map(|&p| Circle::new(p, 2, BLUE.mix(0.3).filled())),
            )?;
            ch.draw_series(LineSeries::new(
                (0..=200).map(|k| {
                    let x = x0 + (x1 - x0) * k as f64 / 200.0;
                    (x, cubic(&c, x).clamp(-1.05, 1.05))
                }),
                RED.stroke_width(2),
            ))?;
        }
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| out_err(path, e))
}

fn series(path: &Path, steps: &[VisStep]) -> Result<()> {
    crate::rollout::register_font();
    let root = BitMapBackend::new(path, (1100, 600)).into_drawing_area();
    let n = steps.len() as f64;
    let draw = || -> std::result::Result<(), Box<dyn std::error::Error>> {
        root.fill(&WHITE)?;
        let rows = root.split_evenly((2, 1));
        let data: [(&str, Vec<f64>, Vec<f64>); 2] = [
            (
                "distance error rho - rho_d (m, red) and forward command (blue)",
                steps.iter().map(|s| s.rho_err).collect(),
                steps.iter().map(|s| s.fb as f64).collect(),
            ),
            (
                "yaw error phi (rad, red) and yaw command (blue)",
                steps.iter().map(|s| s.phi).collect(),
                steps.iter().map(|s| s.yaw as f64).collect(),
            ),
        ];
        for (area, (title, err, cmd)) in rows.iter().zip(data.iter()) {
            let lo = err.iter().chain(cmd).copied().fold(-1.0, f64::min);
            let hi = err.iter().chain(cmd).copied().fold(1.0, f64::max);
            let mut ch = ChartBuilder::on(area)
                .margin(10)
                .caption(*title, ("sans-serif", 16))
                .x_label_area_size(30)
                .y_label_area_size(45)
                .build_cartesian_2d(0.0..n, lo..hi)?;
            ch.configure_mesh().x_desc("step").draw()?;
            ch.draw_series(LineSeries::new(
                err.iter().enumerate().map(|(k, &v)| (k as f64, v)),
                RED,
            ))?;
            ch.draw_series(LineSeries::new(
                cmd.iter().enumerate().map(|(k, &v)| (k as f64, v)),
                BLUE,
            ))?;
        }
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| out_err(path, e))
}

/// Rows O, sigmoid(Z), W (channel mean, min-max scaled over the window) and the two
/// commands (bars from the centre: forward above, yaw below; green positive, red
/// negative), six steps from `start`, each cell 2x the frame size.
fn grid(steps: &[VisStep], start: usize, size: (u32, u32), path: &Path) -> Result<()> {
    const L: usize = 6;
    let (w, h) = size;
    let s = 2;
    let (cw, chh) = (w * s, h * s);
    let pad = 4;
    let mut img = RgbImage::from_pixel(
        L as u32 * (cw + pad) + pad,
        4 * (chh + pad) + pad,
        Rgb([255, 255, 255]),
    );
    let win: Vec<&VisStep> = steps.iter().skip(start).take(L).collect();
    let (wlo, whi) = win
        .iter()
        .flat_map(|v| v.w.iter().copied())
        .fold((f32::MAX, f32::MIN), |(a, b), x| (a.min(x), b.max(x)));
    for (c, v) in win.iter().enumerate() {
        let x0 = pad + c as u32 * (cw + pad);
        for y in 0..chh {
            for x in 0..cw {
                let (u, t) = ((x / s) as usize, (y / s) as usize);
                let k = t * w as usize + u;
                let o = &v.rgb[3 * k..3 * k + 3];
                img.put_pixel(x0 + x, pad + y, Rgb([o[0], o[1], o[2]]));
                let zg = (v.z.get(k).copied().unwrap_or(0.0) * 255.0) as u8;
                img.put_pixel(x0 + x, 2 * pad + chh + y, Rgb([zg, zg, zg]));
                let (wu, wt) = (u * 12 / w as usize, t * 12 / h as usize);
                let wv = v.w.get(wt * 12 + wu).copied().unwrap_or(0.0);
                let wg = if whi > wlo {
                    ((wv - wlo) / (whi - wlo) * 255.0) as u8
                } else {
                    128
                };
                img.put_pixel(x0 + x, 3 * pad + 2 * chh + y, Rgb([wg, wg, wg]));
            }
        }
        let y0 = 4 * pad + 3 * chh;
        for (row, val) in [(0u32, v.fb), (1, v.yaw)] {
            let yc = y0 + row * chh / 2 + chh / 4;
            let mid = x0 + cw / 2;
            let len = (val.abs() * (cw / 2) as f32) as u32;
            let col = if val >= 0.0 {
                Rgb([40, 160, 40])
            } else {
                Rgb([200, 40, 40])
            };
            for dy in 0..chh / 6 {
                for dx in 0..len {
                    let x = if val >= 0.0 { mid + dx } else { mid - dx };
                    img.put_pixel(x, yc + dy, col);
                }
                img.put_pixel(mid, yc + dy, Rgb([0, 0, 0]));
            }
        }
    }
    img.save(path).map_err(|e| out_err(path, e))
}

/// The camera view with sigmoid(Z) > 0.5 tinted red, beside a top-down map of the
/// person's path (red) and the quadrotor's track (blue) so far; every 4th step.
fn gif(steps: &[VisStep], size: (u32, u32), path: &Path) -> Result<()> {
    use image::codecs::gif::{GifEncoder, Repeat};
    use image::{Delay, Frame as GifFrame, Rgba, RgbaImage};
    let (w, h) = size;
    let s = 2;
    let map = h * s;
    let file = std::fs::File::create(path).map_err(|e| out_err(path, e))?;
    let mut enc = GifEncoder::new_with_speed(std::io::BufWriter::new(file), 10);
    enc.set_repeat(Repeat::Infinite)
        .map_err(|e| out_err(path, e))?;
    let pts: Vec<(f64, f64)> = steps.iter().flat_map(|v| [v.quad, v.target]).collect();
    let (x0, x1) = pts
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let (y0, y1) = pts
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.1), b.max(p.1)));
    let span = (x1 - x0).max(y1 - y0).max(1.0) * 1.1;
    let to_px = |p: (f64, f64)| -> (u32, u32) {
        let u = ((p.0 - x0) / span * (map - 1) as f64).clamp(0.0, (map - 1) as f64);
        let v = ((y1 - p.1) / span * (map - 1) as f64).clamp(0.0, (map - 1) as f64);
        (u as u32, v as u32)
    };
    for (k, v) in steps.iter().enumerate().step_by(4) {
        let mut img = RgbaImage::from_pixel(w * s + map, h * s, Rgba([255, 255, 255, 255]));
        for y in 0..h * s {
            for x in 0..w * s {
                let i = ((y / s) * w + x / s) as usize;
                let mut px = [v.rgb[3 * i], v.rgb[3 * i + 1], v.rgb[3 * i + 2]];
                if v.z.get(i).is_some_and(|&z| z > 0.5) {
                    px = [px[0] / 2 + 127, px[1] / 2, px[2] / 2];
                }
                img.put_pixel(x, y, Rgba([px[0], px[1], px[2], 255]));
            }
        }
        for past in &steps[..=k] {
            let (u, t) = to_px(past.target);
            img.put_pixel(w * s + u, t, Rgba([220, 30, 30, 255]));
            let (u, t) = to_px(past.quad);
            img.put_pixel(w * s + u, t, Rgba([30, 30, 220, 255]));
        }
        enc.encode_frame(GifFrame::from_parts(
            img,
            0,
            0,
            Delay::from_numer_denom_ms(80, 1),
        ))
        .map_err(|e| out_err(path, e))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cubic_fit_recovers_a_cubic() {
        let pts: Vec<(f64, f64)> = (-20..=20)
            .map(|k| {
                let x = k as f64 * 0.05;
                (x, 0.1 - 0.5 * x + 0.3 * x * x + 2.0 * x * x * x)
            })
            .collect();
        let c = fit_cubic(&pts);
        for (got, want) in c.iter().zip([0.1, -0.5, 0.3, 2.0]) {
            assert!((got - want).abs() < 1e-6, "{c:?}");
        }
        assert!((slope(&[(0.0, 1.0), (1.0, 3.0), (2.0, 5.0)]) - 2.0).abs() < 1e-12);
    }
}
