//! What a ground-filled network sees: flies the oracle on one episode and writes a PNG
//! with the camera's frame every 50 steps (top row) over the same frame with its ground
//! painted by [`GroundFill`]'s defaults (bottom row).
//!
//! ```sh
//! cargo run --release -p tracking-bench --example ground_fill_frames -- realistic-tiles 940003 out/fill
//! ```

use anyhow::{Context, bail};
use tracking_env::{FrameStack, GroundFill, Scenario, TrackingEnv};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scenario, seed, out] = args.as_slice() else {
        bail!("usage: ground_fill_frames SCENARIO SEED OUT_DIR");
    };
    let sc = Scenario::load(scenario, None)?;
    let mut env = TrackingEnv::new(sc.clone())?;
    let mut oracle = tracking_env::Oracle::for_scenario(&sc);
    env.reset(seed.parse().context("SEED must be a number")?)?;
    let stack = FrameStack {
        ground: Some(GroundFill::default()),
        ..FrameStack::PAPER
    };
    let (w, h) = (env.frame().width, env.frame().height);
    let n = (w * h * 3) as usize;
    let mut buf = vec![0u8; stack.frames() * n];
    let mut tiles = image::RgbImage::new(w * 6, h * 2);
    for step in 0..300 {
        let a = oracle.act(env.info());
        if step % 50 == 0 {
            stack.write_rgb(&env.sensors(), &mut buf);
            let k = (step / 50) as u32;
            let (f, g) = (&env.frame().rgb, &buf[(stack.frames() - 1) * n..]);
            for y in 0..h {
                for x in 0..w {
                    let i = ((y * w + x) * 3) as usize;
                    tiles.put_pixel(k * w + x, y, image::Rgb([f[i], f[i + 1], f[i + 2]]));
                    tiles.put_pixel(k * w + x, h + y, image::Rgb([g[i], g[i + 1], g[i + 2]]));
                }
            }
        }
        if env.step(&a)?.terminated {
            break;
        }
    }
    std::fs::create_dir_all(out)?;
    tiles.save(format!("{out}/fill.png"))?;
    Ok(())
}
