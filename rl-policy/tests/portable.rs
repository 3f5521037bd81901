//! The portable kernels (what CPUs without AVX-512 or AVX2 run) against the reference: this
//! test binary switches them on for its whole process.

use std::collections::{BTreeMap, HashMap};

use candle_core::{Device, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rl_policy::checkpoint::{RUNNING_MEAN, RUNNING_VAR};
use rl_policy::*;

fn vals(t: &Tensor) -> Vec<f32> {
    t.flatten_all().unwrap().to_vec1().unwrap()
}

#[test]
fn the_portable_kernels_give_the_reference_outputs_and_gradients() {
    fast::set_portable_kernels(true);
    assert!(fast::portable_kernels());
    let cfg = TrackerNetConfig::default();
    let r0 = TrackerNet::new(cfg, 3, &Device::Cpu).unwrap();
    // Non-zero biases and statistics, so that every term is exercised.
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    // A BTreeMap: the random draws go to the tensors in name order, so every run of the
    // test sees the same network (a HashMap's order changes from process to process).
    let mut state: BTreeMap<String, Tensor> = r0.state_tensors().into_iter().collect();
    for (name, t) in state.iter_mut() {
        if name.ends_with(".bias") || name == RUNNING_MEAN {
            let n = t.elem_count();
            let v: Vec<f32> = (0..n).map(|_| rng.random_range(0.0..0.3f32)).collect();
            *t = Tensor::from_vec(v, t.dims(), &Device::Cpu).unwrap();
        }
    }
    let mut w = BTreeMap::new();
    for (name, _) in cfg.parameter_shapes() {
        w.insert(name.clone(), state[&name].clone());
    }
    let r = TrackerNet::from_tensors(
        cfg,
        w,
        Some((state[RUNNING_MEAN].clone(), state[RUNNING_VAR].clone())),
        &Device::Cpu,
    )
    .unwrap();
    let f =
        FastNet::from_state(cfg, &state.clone().into_iter().collect::<HashMap<_, _>>()).unwrap();
    let x: Vec<f32> = (0..3 * 3 * 3 * 64 * 64)
        .map(|_| rng.random::<f32>())
        .collect();
    let x = Tensor::from_vec(x, (3, 3, 3, 64, 64), &Device::Cpu).unwrap();
    for mode in [BnMode::Eval, BnMode::Train] {
        let ro = r.forward(&x, mode).unwrap();
        let fo = f.forward(&x, mode).unwrap();
        let close = |a: &Tensor, b: &Tensor, tol: f32| {
            let (a, b) = (vals(a), vals(b));
            let m = b.iter().fold(1e-3f32, |m, v| m.max(v.abs()));
            let d = a
                .iter()
                .zip(&b)
                .fold(0f32, |d, (x, y)| d.max((x - y).abs()));
            assert!(d / m < tol, "{mode:?}: {} vs {}", d, m);
        };
        close(&fo.mean, &ro.mean, 1e-4);
        close(&fo.value, &ro.value, 1e-4);
        close(fo.z.as_ref().unwrap(), ro.z.as_ref().unwrap(), 1e-4);
        close(fo.w.as_ref().unwrap(), ro.w.as_ref().unwrap(), 1e-4);
        let loss = |o: &NetOutput| {
            (o.mean.sum_all().unwrap() + o.value.sum_all().unwrap()).unwrap()
                + (o.z.as_ref().unwrap().sqr().unwrap().mean_all().unwrap()
                    + o.w.as_ref().unwrap().sum_all().unwrap())
                .unwrap()
        };
        let rg = loss(&ro).unwrap().backward().unwrap();
        let fg = loss(&fo).unwrap().backward().unwrap();
        let flat = vals(
            fg.get(
                f.named_vars()
                    .iter()
                    .find(|(k, _)| k == "params")
                    .unwrap()
                    .1
                    .as_tensor(),
            )
            .unwrap(),
        );
        for (name, var) in r.named_vars() {
            if name == "log_std" {
                continue;
            }
            let want = vals(rg.get(var.as_tensor()).unwrap());
            let got = &flat[f.layout().range(name).unwrap()];
            let m = want.iter().fold(1e-6f32, |m, v| m.max(v.abs()));
            let d = got
                .iter()
                .zip(&want)
                .fold(0f32, |d, (x, y)| d.max((x - y).abs()));
            assert!(
                d / m < 1e-3,
                "{mode:?}: gradient of {name} off by {}",
                d / m
            );
        }
    }
}
