//! `tracking-node frames`: the node over a folder of PNG frames.

use std::io::Write;
use std::path::PathBuf;

use tracking_node::{Encoding, ImageRef, TrackingNode, frames};

use crate::output::{NodeArgs, log_change};

#[derive(clap::Args)]
pub struct Args {
    /// The folder of PNG frames (read in name order).
    dir: PathBuf,
    #[command(flatten)]
    node: NodeArgs,
    /// Frames per second: frame k is stamped k / fps.
    #[arg(long, default_value_t = 10.0)]
    fps: f64,
    /// Writes the commands here (CSV) instead of to stdout.
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    if !(a.fps.is_finite() && a.fps > 0.0) {
        anyhow::bail!("--fps {} must be positive", a.fps);
    }
    let files = frames::list(&a.dir)?;
    let mut node = TrackingNode::new(a.node.config()?)?;
    let mut out: Box<dyn Write> = match &a.out {
        Some(p) => Box::new(std::io::BufWriter::new(std::fs::File::create(p)?)),
        None => Box::new(std::io::stdout().lock()),
    };
    writeln!(
        out,
        "frame,stamp_s,forward_mps,yaw_rate_radps,hold,target_cells"
    )?;
    let mut last = None;
    for (k, f) in files.iter().enumerate() {
        let t = k as f64 / a.fps;
        let (w, h, rgb) = match frames::read_rgb(f) {
            Ok(x) => x,
            Err(e) => {
                eprintln!("[{t:10.3}] {e}");
                continue;
            }
        };
        match node.on_frame(&ImageRef::packed(w, h, Encoding::Rgb8, &rgb), t, t) {
            Ok(d) => {
                log_change(&mut last, &d, t);
                writeln!(
                    out,
                    "{k},{t:.3},{:.6},{:.6},{},{}",
                    d.command.forward,
                    d.command.yaw_rate,
                    d.hold
                        .as_ref()
                        .map_or(String::new(), |h| format!("\"{h}\"")),
                    d.target_cells.map_or(String::new(), |c| c.to_string())
                )?;
            }
            Err(e) => eprintln!("[{t:10.3}] frame {}: {e}", f.display()),
        }
    }
    out.flush()?;
    Ok(())
}
