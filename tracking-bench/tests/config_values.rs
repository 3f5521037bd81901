//! Every floating-point key of every shipped training and distillation config, set to NaN
//! or an infinity, is refused when the config loads (not run to a NaN result).

use std::path::Path;

use tracking_bench::train::{DistillRunConfig, TrainConfig};

fn numeric_paths(v: &toml::Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        toml::Value::Float(_) => out.push(path.clone()),
        toml::Value::Table(t) => {
            for (k, x) in t {
                path.push(k.clone());
                numeric_paths(x, path, out);
                path.pop();
            }
        }
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                path.push(i.to_string());
                numeric_paths(x, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn set(v: &mut toml::Value, path: &[String], to: f64) {
    let mut cur = v;
    for k in path {
        cur = match cur {
            toml::Value::Table(t) => t.get_mut(k).expect("key"),
            toml::Value::Array(a) => &mut a[k.parse::<usize>().expect("index")],
            _ => unreachable!(),
        };
    }
    *cur = toml::Value::Float(to);
}

#[test]
fn non_finite_values_in_every_config_key_are_errors() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    let tmp = std::env::temp_dir().join(format!("config-values-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        // Written out in full (defaults included), so that every key is there to spoil.
        let full = match TrainConfig::from_path(&path) {
            Ok(c) => toml::Value::try_from(&c).unwrap(),
            Err(_) => toml::Value::try_from(DistillRunConfig::from_path(&path).unwrap()).unwrap(),
        };
        let distill = full.get("distill").is_some();
        let mut paths = Vec::new();
        numeric_paths(&full, &mut Vec::new(), &mut paths);
        assert!(paths.len() >= 8, "{name}: {} numeric keys", paths.len());
        for p in &paths {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut v = full.clone();
                set(&mut v, p, bad);
                let file = tmp.join(&name);
                std::fs::write(&file, toml::to_string(&v).unwrap()).unwrap();
                let accepted = if distill {
                    DistillRunConfig::from_path(&file).is_ok()
                } else {
                    TrainConfig::from_path(&file).is_ok()
                };
                assert!(!accepted, "{name}: `{}` = {bad} was accepted", p.join("."));
                checked += 1;
            }
        }
    }
    std::fs::remove_dir_all(&tmp).ok();
    assert!(checked > 100, "{checked}");
}
