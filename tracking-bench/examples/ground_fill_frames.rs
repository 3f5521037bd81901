//! What a ground-filled network sees: flies the oracle on one episode and writes a PNG
//! with the camera's frame every 50 steps (top row) over the same frame with its ground
//! painted by [`GroundFill`]'s defaults (middle row) and turned grey by
//! [`GroundPaint::Luminance`] (bottom row).
//!
//! ```sh
//! cargo run --release -p tracking-bench --example ground_fill_frames -- realistic-tiles 940003 out/fill
//! ```

use anyhow::{Context, bail};
use tracking_env::{FrameStack, GroundFill, GroundPaint, Scenario, TrackingEnv};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scenario, seed, out] = args.as_slice() else {
        bail!("usage: ground_fill_frames SCENARIO SEED OUT_DIR");
    };
    let sc = Scenario::load(scenario, None)?;
    let mut env = TrackingEnv::new(sc.clone())?;
    let mut oracle = tracking_env::Oracle::for_scenario(&sc);
    env.reset(seed.parse().context("SEED must be a number")?)?;
    let stack = |paint| FrameStack {
        ground: Some(GroundFill {
            paint,
            ..GroundFill::default()
        }),
        ..FrameStack::PAPER
    };
    let stacks = [stack(GroundPaint::Flat), stack(GroundPaint::Luminance)];
    let (w, h) = (env.frame().width, env.frame().height);
    let n = (w * h * 3) as usize;
    let mut buf = vec![0u8; 3 * n];
    let mut tiles = image::RgbImage::new(w * 6, h * 3);
    for step in 0..300 {
        let a = oracle.act(env.info());
        if step % 50 == 0 {
            let k = (step / 50) as u32;
            put(&mut tiles, k * w, 0, w, h, &env.frame().rgb);
            for (row, s) in (1..).zip(&stacks) {
                s.write_rgb(&env.sensors(), &mut buf);
                put(&mut tiles, k * w, row * h, w, h, &buf[2 * n..]);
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

/// Copies a `w x h` RGB frame into `img` with its top-left corner at `(x0, y0)`.
fn put(img: &mut image::RgbImage, x0: u32, y0: u32, w: u32, h: u32, rgb: &[u8]) {
    for y in 0..h {
        for x in 0..w {
            let i = ((y * w + x) * 3) as usize;
            img.put_pixel(x0 + x, y0 + y, image::Rgb([rgb[i], rgb[i + 1], rgb[i + 2]]));
        }
    }
}
