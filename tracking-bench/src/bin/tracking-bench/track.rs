//! `tracking-bench track`: a passive tracker over a folder of PNG frames, its boxes as JSON
//! (scored against a `gt.json` when there is one).

use std::path::PathBuf;

use anyhow::{Context, bail};
use tracking_baselines::sequence::{read_folder, run_tracker, score};
use tracking_baselines::{ControllerSpec, Rect};

fn parse_box(s: &str) -> anyhow::Result<Rect> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--init {s:?}: expected X,Y,W,H"))?;
    if v.len() != 4 {
        bail!("--init {s:?}: expected four numbers X,Y,W,H");
    }
    let r = Rect::new(v[0], v[1], v[2], v[3]);
    if !r.is_valid() {
        bail!("--init {s:?}: the box must be finite with positive size");
    }
    Ok(r)
}

/// The arguments of `tracking-bench track`.
#[derive(clap::Args)]
pub struct Args {
    /// Which tracker (kcf, mil, mil-grey: `tracking_baselines::registry::TRACKERS`).
    #[arg(long)]
    pub tracker: String,
    /// Folder of PNG frames (file-name order), optionally with `gt.json`.
    #[arg(long)]
    pub frames: PathBuf,
    /// Initial box `X,Y,W,H` in pixels.
    #[arg(long)]
    pub init: String,
    /// Where the boxes go (default: `<frames>/boxes_<tracker>.json`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let Args {
        tracker: kind,
        frames,
        init,
        out,
    } = args;

    let init = parse_box(&init)?;
    let (seq, gt) = read_folder(&frames)?;
    let mut tr = ControllerSpec::tracker(&kind)?;
    let (boxes, secs) = run_tracker(tr.as_mut(), seq.width, seq.height, &seq.frames, init)?;
    let name = tr.name();
    let json = serde_json::json!({
        "tracker": name,
        "bboxes_xywh": boxes.iter().map(|b| b.map(|(r, _)| [r.x, r.y, r.w, r.h])).collect::<Vec<_>>(),
        "confidence": boxes.iter().map(|b| b.map(|(_, c)| c)).collect::<Vec<_>>(),
    });
    let out = out.unwrap_or_else(|| frames.join(format!("boxes_{name}.json")));
    std::fs::write(&out, serde_json::to_string_pretty(&json)?)
        .with_context(|| format!("writing {}", out.display()))?;
    println!("boxes: {}", out.display());
    match gt {
        Some(gt) => println!("{}", score(&boxes, &gt, secs).line()),
        None => println!(
            "frames={} fps={:.1}",
            boxes.len(),
            (boxes.len().saturating_sub(1)) as f64 / secs.max(1e-12)
        ),
    }
    Ok(())
}
