//! Tracking sequences with ground truth: a synthetic textured patch over a textured
//! background, and rendered sequences of the walking person; per-frame scores; folders of
//! PNG frames with `gt.json`.

use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::tracker::{ImageView, Rect, Tracker};
use tracking_env::error::{Error, Result};

/// Frames and their true boxes.
#[derive(Debug, Clone)]
pub struct Sequence {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// RGB frames.
    pub frames: Vec<Vec<u8>>,
    /// The true box of each frame.
    pub truth: Vec<Rect>,
}

/// The synthetic sequence's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SyntheticConfig {
    /// Frame side, pixels.
    pub size: usize,
    /// Frames.
    pub frames: usize,
    /// Initial patch width and height, pixels.
    pub patch: (f64, f64),
    /// Largest speed, pixels per frame.
    pub max_speed: f64,
    /// Relative scale change per frame (0.002: 0.2 %).
    pub scale_rate: f64,
}

impl Default for SyntheticConfig {
    fn default() -> Self {
        Self {
            size: 64,
            frames: 120,
            patch: (12.0, 16.0),
            max_speed: 1.5,
            scale_rate: 0.002,
        }
    }
}

fn value_noise(rng: &mut ChaCha8Rng, w: usize, h: usize, cell: usize) -> Vec<[f32; 3]> {
    let gw = w / cell + 2;
    let gh = h / cell + 2;
    let grid: Vec<[f32; 3]> = (0..gw * gh)
        .map(|_| {
            [
                rng.random::<f32>(),
                rng.random::<f32>(),
                rng.random::<f32>(),
            ]
        })
        .collect();
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = (x as f32 / cell as f32, y as f32 / cell as f32);
            let (ix, iy) = (fx as usize, fy as usize);
            let (tx, ty) = (fx - ix as f32, fy - iy as f32);
            let g = |a: usize, b: usize| grid[b * gw + a];
            let mut px = [0f32; 3];
            for (c, p) in px.iter_mut().enumerate() {
                let top = g(ix, iy)[c] * (1.0 - tx) + g(ix + 1, iy)[c] * tx;
                let bot = g(ix, iy + 1)[c] * (1.0 - tx) + g(ix + 1, iy + 1)[c] * tx;
                *p = top * (1.0 - ty) + bot * ty;
            }
            out.push(px);
        }
    }
    out
}

/// A textured patch (saturated colour noise) drifting and bouncing over a
/// smooth textured background, with a slow scale change. Deterministic in `seed`.
pub fn synthetic(cfg: &SyntheticConfig, seed: u64) -> Sequence {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = cfg.size;
    let bg = value_noise(&mut rng, n, n, 8);
    // The patch: saturated value noise (cell 4 of 32), not periodic, so that a shift of
    // the patch never looks like the patch.
    let tex_n = 32;
    let noise = value_noise(&mut rng, tex_n, tex_n, 4);
    let tex: Vec<[f32; 3]> = noise
        .iter()
        .map(|p| [1.6 * p[0] - 0.3, 1.6 * p[1] - 0.3, 1.6 * p[2] - 0.3])
        .collect();
    let (mut w, mut h) = cfg.patch;
    let mut cx = n as f64 / 2.0;
    let mut cy = n as f64 / 2.0;
    let ang = rng.random_range(0.0..std::f64::consts::TAU);
    let speed = rng.random_range(0.5 * cfg.max_speed..cfg.max_speed);
    let (mut vx, mut vy) = (speed * ang.cos(), speed * ang.sin());
    let grow = if rng.random::<bool>() {
        1.0 + cfg.scale_rate
    } else {
        1.0 - cfg.scale_rate
    };
    let mut seq = Sequence {
        width: n,
        height: n,
        frames: Vec::with_capacity(cfg.frames),
        truth: Vec::with_capacity(cfg.frames),
    };
    for _ in 0..cfg.frames {
        let r = Rect::new(cx - w / 2.0, cy - h / 2.0, w, h);
        let mut img = vec![0u8; n * n * 3];
        for y in 0..n {
            for x in 0..n {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let inside = px >= r.x && px < r.x + r.w && py >= r.y && py < r.y + r.h;
                let c = if inside {
                    let tx = (((px - r.x) / r.w) * tex_n as f64) as usize;
                    let ty = (((py - r.y) / r.h) * tex_n as f64) as usize;
                    tex[ty.min(tex_n - 1) * tex_n + tx.min(tex_n - 1)]
                } else {
                    bg[y * n + x]
                };
                for k in 0..3 {
                    img[(y * n + x) * 3 + k] = (c[k].clamp(0.0, 1.0) * 255.0) as u8;
                }
            }
        }
        seq.frames.push(img);
        seq.truth.push(r);
        cx += vx;
        cy += vy;
        let margin = 2.0;
        if cx - w / 2.0 < margin || cx + w / 2.0 > n as f64 - margin {
            vx = -vx;
            cx += 2.0 * vx;
        }
        if cy - h / 2.0 < margin || cy + h / 2.0 > n as f64 - margin {
            vy = -vy;
            cy += 2.0 * vy;
        }
        w *= grow;
        h *= grow;
    }
    seq
}

/// The camera view of an episode of the tracking task flown by the oracle (true distance
/// and bearing), with the person's true box from the mask; frames where the person is not
/// in view end the sequence.
pub fn person(scenario: &tracking_env::Scenario, seed: u64, max_frames: usize) -> Result<Sequence> {
    let mut env = tracking_env::TrackingEnv::new(scenario.clone())?;
    env.reset(seed)?;
    let mut oracle = tracking_env::Oracle::for_scenario(scenario);
    let f = env.frame();
    let mut seq = Sequence {
        width: f.width as usize,
        height: f.height as usize,
        frames: Vec::new(),
        truth: Vec::new(),
    };
    while seq.frames.len() < max_frames {
        let f = env.frame();
        let Some(b) = f.bbox else { break };
        seq.frames.push(f.rgb.clone());
        seq.truth.push(Rect::from(b));
        let a = oracle.act(env.info());
        let s = env.step(&a)?;
        if s.terminated || s.truncated {
            break;
        }
    }
    Ok(seq)
}

/// Scores of a tracker over a sequence (frames after the first).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Scores {
    /// Frames in the sequence.
    pub frames: usize,
    /// Mean IoU with the truth (0 for frames where the tracker had lost the target).
    pub mean_iou: f64,
    /// Mean centre error, pixels (lost frames count with the last box reported).
    pub mean_center_err_px: f64,
    /// Frames after the tracker declared the target lost.
    pub lost_frames: usize,
    /// Tracker updates per second.
    pub fps: f64,
}

impl Scores {
    /// The line the `track` command prints last.
    pub fn line(&self) -> String {
        format!(
            "frames={} mean_iou={:.4} mean_center_err_px={:.3} fps={:.1}",
            self.frames, self.mean_iou, self.mean_center_err_px, self.fps
        )
    }
}

/// A tracker's box and confidence for one frame (`None` once lost).
pub type TrackedBox = Option<(Rect, f64)>;

/// Runs `tracker` over frames initialised with `init`; returns the box of every frame
/// (the initial box first; `None` once lost) and the time spent in `update`, seconds.
pub fn run_tracker(
    tracker: &mut dyn Tracker,
    width: usize,
    height: usize,
    frames: &[Vec<u8>],
    init: Rect,
) -> Result<(Vec<TrackedBox>, f64)> {
    fn view(width: usize, height: usize, f: &[u8]) -> Result<ImageView<'_>> {
        ImageView::new(width, height, f).ok_or_else(|| Error::Output {
            path: "frames".into(),
            message: format!("a frame is not {width}x{height} RGB"),
        })
    }
    let first = frames.first().ok_or_else(|| Error::Output {
        path: "frames".into(),
        message: "no frames".into(),
    })?;
    tracker
        .init(view(width, height, first)?, init)
        .map_err(|e| Error::Output {
            path: "init".into(),
            message: e.to_string(),
        })?;
    let mut out = vec![Some((init, 1.0))];
    let mut lost = false;
    let t = std::time::Instant::now();
    for f in &frames[1..] {
        let r = if lost {
            None
        } else {
            tracker.update(view(width, height, f)?)
        };
        lost |= r.is_none();
        out.push(r);
    }
    Ok((out, t.elapsed().as_secs_f64()))
}

/// Scores boxes against the truth, over the frames after the first.
pub fn score(boxes: &[TrackedBox], truth: &[Rect], seconds: f64) -> Scores {
    let n = boxes.len().min(truth.len());
    let (mut iou, mut err, mut lost) = (0.0, 0.0, 0);
    let mut last = boxes
        .first()
        .and_then(|b| *b)
        .map(|b| b.0)
        .unwrap_or_default();
    for k in 1..n {
        match boxes[k] {
            Some((b, _)) => {
                iou += b.iou(&truth[k]);
                err += b.center_error(&truth[k]);
                last = b;
            }
            None => {
                lost += 1;
                err += last.center_error(&truth[k]);
            }
        }
    }
    let m = (n.saturating_sub(1)).max(1) as f64;
    Scores {
        frames: n,
        mean_iou: iou / m,
        mean_center_err_px: err / m,
        lost_frames: lost,
        fps: if seconds > 0.0 {
            (n.saturating_sub(1)) as f64 / seconds
        } else {
            f64::INFINITY
        },
    }
}

/// `gt.json`: one `[x, y, w, h]` per frame, in file-name order.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct GroundTruth {
    /// Boxes.
    pub bboxes_xywh: Vec<[f64; 4]>,
}

fn io_err(p: &Path, e: impl std::fmt::Display) -> Error {
    Error::Output {
        path: p.display().to_string(),
        message: e.to_string(),
    }
}

/// Writes a sequence as `frame_0000.png`, ... and `gt.json` into `dir`.
pub fn write_folder(seq: &Sequence, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    for (k, f) in seq.frames.iter().enumerate() {
        let p = dir.join(format!("frame_{k:04}.png"));
        image::save_buffer(
            &p,
            f,
            seq.width as u32,
            seq.height as u32,
            image::ColorType::Rgb8,
        )
        .map_err(|e| io_err(&p, e))?;
    }
    let gt = GroundTruth {
        bboxes_xywh: seq.truth.iter().map(|r| [r.x, r.y, r.w, r.h]).collect(),
    };
    let p = dir.join("gt.json");
    std::fs::write(&p, serde_json::to_string(&gt).map_err(|e| io_err(&p, e))?)
        .map_err(|e| io_err(&p, e))
}

/// Orders file names as people do: runs of digits by their value (`f_2` before `f_10`),
/// the rest by character; equal keys fall back to the plain name.
fn natural_key(name: &str) -> Vec<(u8, u128, String)> {
    let mut key = Vec::new();
    let mut rest = name;
    while let Some(c) = rest.chars().next() {
        let len = if c.is_ascii_digit() {
            rest.find(|x: char| !x.is_ascii_digit())
                .unwrap_or(rest.len())
        } else {
            rest.find(|x: char| x.is_ascii_digit())
                .unwrap_or(rest.len())
        };
        let (run, tail) = rest.split_at(len);
        key.push(match run.parse::<u128>() {
            Ok(n) if c.is_ascii_digit() => (0, n, run.to_string()),
            _ => (1, 0, run.to_string()),
        });
        rest = tail;
    }
    key
}

/// The PNG files of a folder in natural order of their names (`f_2` before `f_10`): an
/// error for a folder that cannot be read or holds none.
pub fn png_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| io_err(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("png")))
        .collect();
    files.sort_by_cached_key(|p| {
        let name = p
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        (natural_key(&name), name)
    });
    if files.is_empty() {
        return Err(io_err(dir, "no PNG frames"));
    }
    Ok(files)
}

/// Reads the PNG frames of a folder ([`png_files`]' order) and its `gt.json` if present.
pub fn read_folder(dir: &Path) -> Result<(Sequence, Option<Vec<Rect>>)> {
    let files = png_files(dir)?;
    let mut seq = Sequence {
        width: 0,
        height: 0,
        frames: Vec::with_capacity(files.len()),
        truth: Vec::new(),
    };
    for p in &files {
        let img = image::open(p).map_err(|e| io_err(p, e))?.to_rgb8();
        let (w, h) = (img.width() as usize, img.height() as usize);
        if seq.frames.is_empty() {
            (seq.width, seq.height) = (w, h);
        } else if (w, h) != (seq.width, seq.height) {
            return Err(io_err(
                p,
                format!("{w}x{h}, the first frame is {}x{}", seq.width, seq.height),
            ));
        }
        seq.frames.push(img.into_raw());
    }
    let gp = dir.join("gt.json");
    let gt = if gp.exists() {
        let s = std::fs::read_to_string(&gp).map_err(|e| io_err(&gp, e))?;
        let g: GroundTruth = serde_json::from_str(&s).map_err(|e| io_err(&gp, e))?;
        if g.bboxes_xywh.len() != seq.frames.len() {
            return Err(io_err(
                &gp,
                format!(
                    "{} boxes for {} frames",
                    g.bboxes_xywh.len(),
                    seq.frames.len()
                ),
            ));
        }
        Some(
            g.bboxes_xywh
                .iter()
                .map(|b| Rect::new(b[0], b[1], b[2], b[3]))
                .collect(),
        )
    } else {
        None
    };
    Ok((seq, gt))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_names_sort_naturally() {
        let mut v = vec![
            "f_10.png", "f_2.png", "f_1.png", "g_0.png", "f_02.png", "f_x.png",
        ];
        v.sort_by_key(|n| (natural_key(n), n.to_string()));
        assert_eq!(
            v,
            [
                "f_1.png", "f_02.png", "f_2.png", "f_10.png", "f_x.png", "g_0.png"
            ]
        );
    }
}
