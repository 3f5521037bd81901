//! Records the content digest (SHA-256 of the weights) in the sidecar of checkpoints written
//! before digests existed, so that they load again; a checkpoint that has a digest is
//! checked instead. Run it only on files you trust: from then on any change is refused.
//!
//! `cargo run -p rl-policy --example add_digest -- models/*.safetensors`

use std::path::Path;

fn main() {
    let paths: Vec<String> = std::env::args().skip(1).collect();
    if paths.is_empty() {
        eprintln!("usage: add_digest FILE.safetensors [...]");
        std::process::exit(2);
    }
    let mut failed = false;
    for p in &paths {
        match rl_policy::checkpoint::add_digest(Path::new(p)) {
            Ok(()) => {
                let s = rl_policy::checkpoint::read_sidecar(Path::new(p));
                let digest = s.ok().and_then(|s| s.weights_sha256).unwrap_or_default();
                println!("{p}: sha256 {digest}");
            }
            Err(e) => {
                eprintln!("{p}: {e}");
                failed = true;
            }
        }
    }
    if failed {
        std::process::exit(1);
    }
}
