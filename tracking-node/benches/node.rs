//! The node's hot path: preprocessing a camera image, and a whole frame (preprocess, the
//! network, the rules) at batch 1.
#![allow(missing_docs)] // criterion_group! generates undocumented items

use criterion::{Criterion, criterion_group, criterion_main};
use tracking_node::{Encoding, ImageRef, NodeConfig, Preprocessor, TrackingNode};

fn bench(c: &mut Criterion) {
    let cfg = NodeConfig::default();
    let mut pre = Preprocessor::new(&cfg.camera, Some(90.0)).unwrap();
    let img: Vec<u8> = (0..640 * 480 * 3).map(|i| (i % 251) as u8).collect();
    let mut out = cam_render::Frame::new(64, 64);
    c.bench_function("preprocess_640x480_bgr8_90deg", |b| {
        b.iter(|| {
            pre.run(&ImageRef::packed(640, 480, Encoding::Bgr8, &img), &mut out)
                .unwrap()
        })
    });
    let mut node = TrackingNode::new(cfg).unwrap();
    let small: Vec<u8> = (0..64 * 64 * 3).map(|i| (i % 253) as u8).collect();
    let mut t = 0.0;
    c.bench_function("frame_to_command_64x64_learned", |b| {
        b.iter(|| {
            t += 0.1;
            node.on_frame(&ImageRef::packed(64, 64, Encoding::Rgb8, &small), t, t)
                .unwrap()
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
