#![allow(missing_docs)]
//! Tracker updates on 64x64 frames: KCF and MIL on a rendered person sequence (10 x 30
//! pixel box) and KCF on the synthetic patch (12 x 16).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use tracking_baselines::sequence::{Sequence, SyntheticConfig, person, synthetic};
use tracking_baselines::{ImageView, Kcf, Mil, Tracker};
use tracking_env::Scenario;

fn person_seq() -> Sequence {
    let mut sc = Scenario::shipped("train")
        .expect("shipped")
        .expect("scenario");
    sc.walker.appearance = tracking_env::target_walker::Appearance::RandomPerEpisode;
    person(&sc, 1, 200).expect("sequence")
}

fn bench_tracker(
    c: &mut Criterion,
    name: &str,
    seq: &Sequence,
    make: &dyn Fn() -> Box<dyn Tracker>,
) {
    let mut g = c.benchmark_group("tracker_update");
    g.throughput(Throughput::Elements(1));
    let view = |k: usize| ImageView::new(seq.width, seq.height, &seq.frames[k]).expect("frame");
    g.bench_function(name, |b| {
        let mut t = make();
        t.init(view(0), seq.truth[0]).expect("init");
        let mut k = 1;
        b.iter(|| {
            if k == seq.frames.len() {
                t.init(view(0), seq.truth[0]).expect("init");
                k = 1;
            }
            let r = t.update(view(k));
            k += 1;
            r
        })
    });
    g.finish();
}

fn trackers(c: &mut Criterion) {
    let p = person_seq();
    let s = synthetic(&SyntheticConfig::default(), 0);
    bench_tracker(c, "kcf_person_64x64", &p, &|| Box::new(Kcf::default()));
    bench_tracker(c, "kcf_synthetic_64x64", &s, &|| Box::new(Kcf::default()));
    bench_tracker(c, "mil_person_64x64", &p, &|| Box::new(Mil::default()));
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = trackers
}
criterion_main!(benches);
