//! Checkpoints: the weights as safetensors with a JSON sidecar (architecture, parameter
//! count, training step, seed), both written atomically.
//!
//! File layout for `model.safetensors`:
//!
//! - `model.safetensors`: one f32 tensor per parameter under its stable name (see
//!   [`TrackerNetConfig::parameter_shapes`]), plus the batch-norm buffers
//!   `enc.bn.running_mean` and `enc.bn.running_var`. The names and layouts are PyTorch's
//!   (`(out, in, kh, kw)` convolutions, `(out, in)` linear layers, `actor.0/2/4` and
//!   `critic.0/2` as in an `nn.Sequential`), so `torch_policy_bench.py`'s `Policy` loads
//!   them with `load_state_dict(..., strict=False)` after renaming nothing. Extra tensors
//!   (an optimiser's moments, under a prefix such as `optim.`) may ride along.
//! - `model.json`: the [`Sidecar`], with the SHA-256 of the weights file's bytes
//!   (`weights_sha256`), checked on every load: a file whose bytes changed after it was
//!   written (a flipped bit in a weight included) is refused before it flies.

use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::path::{Path, PathBuf};

use candle_core::{DType, Device, Tensor};
use serde::{Deserialize, Serialize};

use crate::config::TrackerNetConfig;
use crate::error::{Error, Result};
use crate::net::TrackerNet;

/// Version tag written in every sidecar.
pub const FORMAT: &str = "rl-policy-checkpoint/1";

/// The JSON written beside the weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sidecar {
    /// [`FORMAT`].
    pub format: String,
    /// The architecture ([`Policy::architecture`](crate::Policy::architecture); for a
    /// [`TrackerNet`], its [`TrackerNetConfig`]).
    pub architecture: serde_json::Value,
    /// Trainable values (checked on load).
    pub parameter_count: usize,
    /// Training step (environment steps, or whatever the trainer counts) at the save.
    pub step: u64,
    /// Seed the network was initialised (or the run started) with.
    pub seed: u64,
    /// Free-form metadata of the trainer (config, metrics), kept as given.
    #[serde(default)]
    pub extra: serde_json::Value,
    /// SHA-256 of the weights file, lowercase hex: written by [`write_tensors`], checked by
    /// [`read_verified_tensors`] (a sidecar without one, from before digests existed, is
    /// refused until [`add_digest`] records one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weights_sha256: Option<String>,
}

/// The SHA-256 of `bytes`, lowercase hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Checks `bytes` (the weights file `origin`) against the digest in `sidecar`.
pub fn verify_digest(bytes: &[u8], sidecar: &Sidecar, origin: &Path) -> Result<()> {
    let Some(want) = &sidecar.weights_sha256 else {
        return Err(ckpt_err(
            origin,
            "the sidecar has no content digest (`weights_sha256`: written before digests \
             existed); record one for the weights as they are with \
             `rl_policy::checkpoint::add_digest` (`cargo run -p rl-policy --example add_digest -- FILE`) \
             once you trust the file",
        ));
    };
    let got = sha256_hex(bytes);
    if &got != want {
        return Err(ckpt_err(
            origin,
            format!(
                "content digest mismatch: the weights' SHA-256 is {got}, the sidecar recorded {want} \
                 (the file changed after it was written)"
            ),
        ));
    }
    Ok(())
}

/// Records the digest of a checkpoint's weights, as they are now, in its sidecar (for a
/// checkpoint written before digests existed; a digest already there must match).
pub fn add_digest(path: &Path) -> Result<()> {
    let mut sidecar = read_sidecar(path)?;
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.display().to_string(),
        source,
    })?;
    if sidecar.weights_sha256.is_some() {
        return verify_digest(&bytes, &sidecar, path);
    }
    sidecar.weights_sha256 = Some(sha256_hex(&bytes));
    let json = serde_json::to_vec_pretty(&sidecar).map_err(|e| ckpt_err(path, e.to_string()))?;
    write_atomic(&sidecar_path(path), &json)
}

/// The sidecar path of a weights path (`x.safetensors` -> `x.json`).
pub fn sidecar_path(weights: &Path) -> PathBuf {
    weights.with_extension("json")
}

fn ckpt_err(path: &Path, message: impl Into<String>) -> Error {
    Error::Checkpoint {
        path: path.display().to_string(),
        message: message.into(),
    }
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, synced, then
/// renamed over the target, so a crash leaves either the old file or the new one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let io = |source| Error::Io {
        path: path.display().to_string(),
        source,
    };
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(d) = dir {
        std::fs::create_dir_all(d).map_err(io)?;
    }
    let name = path
        .file_name()
        .ok_or_else(|| ckpt_err(path, "not a file path"))?;
    let tmp = path.with_file_name(format!(
        ".{}.tmp{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    {
        let mut f = std::fs::File::create(&tmp).map_err(io)?;
        f.write_all(bytes).map_err(io)?;
        f.sync_all().map_err(io)?;
    }
    std::fs::rename(&tmp, path).map_err(io)
}

/// Writes named tensors (f32, any device) and the sidecar.
pub fn write_tensors(
    path: &Path,
    tensors: &BTreeMap<String, Tensor>,
    sidecar: &Sidecar,
) -> Result<()> {
    let cpu: Vec<(String, Tensor)> = tensors
        .iter()
        .map(|(k, t)| {
            Ok((
                k.clone(),
                t.to_device(&Device::Cpu)?
                    .to_dtype(DType::F32)?
                    .contiguous()?,
            ))
        })
        .collect::<Result<_>>()?;
    let bytes = safetensors::serialize(cpu.iter().map(|(k, t)| (k.as_str(), t)), None)
        .map_err(|e| ckpt_err(path, format!("serialising: {e}")))?;
    // The sidecar first: a run killed between the two writes leaves a sidecar without its
    // tensors, which no one lists as a checkpoint, never tensors without their sidecar.
    let sidecar = Sidecar {
        weights_sha256: Some(sha256_hex(&bytes)),
        ..sidecar.clone()
    };
    let json = serde_json::to_vec_pretty(&sidecar).map_err(|e| ckpt_err(path, e.to_string()))?;
    write_atomic(&sidecar_path(path), &json)?;
    write_atomic(path, &bytes)
}

/// Reads the sidecar of a checkpoint.
pub fn read_sidecar(path: &Path) -> Result<Sidecar> {
    let sp = sidecar_path(path);
    let bytes = std::fs::read(&sp).map_err(|source| Error::Io {
        path: sp.display().to_string(),
        source,
    })?;
    parse_sidecar(&bytes, &sp)
}

/// Parses a sidecar held in memory; `origin` names it in errors.
pub fn parse_sidecar(bytes: &[u8], origin: &Path) -> Result<Sidecar> {
    let s: Sidecar =
        serde_json::from_slice(bytes).map_err(|e| ckpt_err(origin, format!("bad sidecar: {e}")))?;
    if s.format != FORMAT {
        return Err(ckpt_err(
            origin,
            format!("format {:?}, expected {FORMAT:?}", s.format),
        ));
    }
    Ok(s)
}

/// Reads every tensor of a safetensors file (truncated or corrupt files are typed errors).
pub fn read_tensors(path: &Path, device: &Device) -> Result<HashMap<String, Tensor>> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse_tensors(&bytes, path, device)
}

/// Reads the tensors of a checkpoint whose sidecar is `sidecar`, refusing them unless their
/// bytes have the sidecar's digest ([`verify_digest`]).
pub fn read_verified_tensors(
    path: &Path,
    sidecar: &Sidecar,
    device: &Device,
) -> Result<HashMap<String, Tensor>> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.display().to_string(),
        source,
    })?;
    // Parsed first (a truncated file is named as such), then checked before any use.
    let tensors = parse_tensors(&bytes, path, device)?;
    verify_digest(&bytes, sidecar, path)?;
    Ok(tensors)
}

/// Parses safetensors bytes held in memory; `origin` names them in errors.
pub fn parse_tensors(
    bytes: &[u8],
    origin: &Path,
    device: &Device,
) -> Result<HashMap<String, Tensor>> {
    let path = origin;
    let st = safetensors::SafeTensors::deserialize(bytes)
        .map_err(|e| ckpt_err(path, format!("not a readable safetensors file: {e}")))?;
    let mut out = HashMap::new();
    for (name, view) in st.tensors() {
        if view.dtype() != safetensors::Dtype::F32 {
            return Err(ckpt_err(
                path,
                format!("tensor {name} is {:?}, expected F32", view.dtype()),
            ));
        }
        let data: Vec<f32> = view
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        out.insert(name, Tensor::from_vec(data, view.shape(), device)?);
    }
    Ok(out)
}

/// The element-wise mean of several checkpoints of one architecture (weights, log-std and
/// batch-norm buffers; an optimiser's moments are left out), with the sidecar of the last
/// one, its `extra` recording the sources under `averaged_from`. Each checkpoint's digest
/// is checked; a different architecture or set of tensors is a typed error.
pub fn average(paths: &[PathBuf]) -> Result<(BTreeMap<String, Tensor>, Sidecar)> {
    let mut sum: BTreeMap<String, Tensor> = BTreeMap::new();
    let mut sidecar: Option<Sidecar> = None;
    for path in paths {
        let this = read_sidecar(path)?;
        let tensors = read_verified_tensors(path, &this, &Device::Cpu)?;
        let tensors: BTreeMap<String, Tensor> = tensors
            .into_iter()
            .filter(|(k, _)| !k.starts_with("optim."))
            .collect();
        match &sidecar {
            None => sum = tensors,
            Some(before) => {
                if before.architecture != this.architecture {
                    return Err(ckpt_err(path, "a different architecture from the others"));
                }
                if !tensors.keys().eq(sum.keys()) {
                    return Err(ckpt_err(path, "a different set of tensors from the others"));
                }
                for (k, t) in tensors {
                    let acc = &sum[&k];
                    if acc.dims() != t.dims() {
                        return Err(ckpt_err(
                            path,
                            format!("{k} is {:?}, the others' {:?}", t.dims(), acc.dims()),
                        ));
                    }
                    let added = (acc + t)?;
                    sum.insert(k, added);
                }
            }
        }
        sidecar = Some(this);
    }
    let n = paths.len() as f64;
    let mean = sum
        .into_iter()
        .map(|(k, t)| Ok((k, (t / n)?)))
        .collect::<Result<BTreeMap<_, _>>>()?;
    let Some(mut sidecar) = sidecar else {
        return Err(Error::Shape {
            what: "checkpoints to average",
            expected: "at least one".into(),
            got: "none".into(),
        });
    };
    let sources: Vec<serde_json::Value> = paths
        .iter()
        .map(|p| serde_json::Value::String(p.display().to_string()))
        .collect();
    match &mut sidecar.extra {
        serde_json::Value::Object(m) => {
            m.insert("averaged_from".into(), sources.into());
        }
        other => {
            let mut m = serde_json::Map::new();
            m.insert("trainer".into(), other.take());
            m.insert("averaged_from".into(), sources.into());
            *other = serde_json::Value::Object(m);
        }
    }
    sidecar.weights_sha256 = None;
    Ok((mean, sidecar))
}

/// Names of the batch-norm buffers in a checkpoint.
pub const RUNNING_MEAN: &str = "enc.bn.running_mean";
/// See [`RUNNING_MEAN`].
pub const RUNNING_VAR: &str = "enc.bn.running_var";

impl TrackerNet {
    /// The weights and batch-norm buffers, by checkpoint name.
    pub fn state_tensors(&self) -> BTreeMap<String, Tensor> {
        let mut m: BTreeMap<String, Tensor> = self
            .named_vars()
            .iter()
            .map(|(k, v)| (k.clone(), v.as_tensor().clone()))
            .collect();
        let (mean, var) = self.batch_norm().running_stats();
        m.insert(RUNNING_MEAN.into(), mean);
        m.insert(RUNNING_VAR.into(), var);
        m
    }

    /// Saves the network at training step `step` (run seed `seed`).
    pub fn save(&self, path: &Path, step: u64, seed: u64) -> Result<()> {
        self.save_with(path, step, seed, &BTreeMap::new(), serde_json::Value::Null)
    }

    /// Saves the network with extra tensors (their names must not clash with the network's)
    /// and free-form metadata.
    pub fn save_with(
        &self,
        path: &Path,
        step: u64,
        seed: u64,
        extra_tensors: &BTreeMap<String, Tensor>,
        extra: serde_json::Value,
    ) -> Result<()> {
        let mut all = self.state_tensors();
        for (k, t) in extra_tensors {
            if all.insert(k.clone(), t.clone()).is_some() {
                return Err(ckpt_err(
                    path,
                    format!("extra tensor {k} clashes with a weight"),
                ));
            }
        }
        let sidecar = Sidecar {
            format: FORMAT.into(),
            architecture: serde_json::to_value(self.config())
                .map_err(|e| ckpt_err(path, e.to_string()))?,
            parameter_count: self.config().parameter_count(),
            step,
            seed,
            extra,
            weights_sha256: None,
        };
        write_tensors(path, &all, &sidecar)
    }

    /// Loads a checkpoint: the architecture comes from the sidecar. Returns the network,
    /// the sidecar and the tensors that are not the network's (an optimiser's state).
    pub fn load(path: &Path, device: &Device) -> Result<(Self, Sidecar, HashMap<String, Tensor>)> {
        let sidecar = read_sidecar(path)?;
        // The sidecar is checked before the (larger) weights are read.
        architecture_of(path, &sidecar)?;
        let tensors = read_verified_tensors(path, &sidecar, device)?;
        Self::from_checkpoint_parts(path, sidecar, tensors, device)
    }

    /// [`TrackerNet::load`] from bytes held in memory (a checkpoint embedded in a binary or
    /// received over a wire): the safetensors bytes and the sidecar's JSON; `origin` names
    /// them in errors.
    pub fn load_from_bytes(
        weights: &[u8],
        sidecar: &[u8],
        origin: &Path,
        device: &Device,
    ) -> Result<(Self, Sidecar, HashMap<String, Tensor>)> {
        let sidecar = parse_sidecar(sidecar, &sidecar_path(origin))?;
        architecture_of(origin, &sidecar)?;
        let tensors = parse_tensors(weights, origin, device)?;
        verify_digest(weights, &sidecar, origin)?;
        Self::from_checkpoint_parts(origin, sidecar, tensors, device)
    }

    fn from_checkpoint_parts(
        path: &Path,
        sidecar: Sidecar,
        mut tensors: HashMap<String, Tensor>,
        device: &Device,
    ) -> Result<(Self, Sidecar, HashMap<String, Tensor>)> {
        let arch = architecture_of(path, &sidecar)?;
        if sidecar.parameter_count != arch.parameter_count() {
            return Err(ckpt_err(
                path,
                format!(
                    "sidecar says {} parameters, its architecture has {}",
                    sidecar.parameter_count,
                    arch.parameter_count()
                ),
            ));
        }
        let mut weights = BTreeMap::new();
        for (name, shape) in arch.parameter_shapes() {
            let t = tensors
                .remove(&name)
                .ok_or_else(|| ckpt_err(path, format!("missing tensor {name}")))?;
            if t.dims() != shape.as_slice() {
                return Err(ckpt_err(
                    path,
                    format!(
                        "tensor {name} has shape {:?}, the architecture wants {shape:?}",
                        t.dims()
                    ),
                ));
            }
            weights.insert(name, t);
        }
        let c = arch.encoder_channels;
        let mut buffer = |name: &str| -> Result<Tensor> {
            let t = tensors
                .remove(name)
                .ok_or_else(|| ckpt_err(path, format!("missing tensor {name}")))?;
            if t.dims() != [c] {
                return Err(ckpt_err(
                    path,
                    format!("tensor {name} has shape {:?}, expected [{c}]", t.dims()),
                ));
            }
            Ok(t)
        };
        let running = (buffer(RUNNING_MEAN)?, buffer(RUNNING_VAR)?);
        let net = Self::from_tensors(arch, weights, Some(running), device)?;
        Ok((net, sidecar, tensors))
    }

    /// Loads a checkpoint that must have this architecture (a typed error names the
    /// difference otherwise).
    pub fn load_expecting(
        path: &Path,
        expected: &TrackerNetConfig,
        device: &Device,
    ) -> Result<(Self, Sidecar, HashMap<String, Tensor>)> {
        let sidecar = read_sidecar(path)?;
        let arch = architecture_of(path, &sidecar)?;
        if arch != *expected {
            return Err(ckpt_err(
                path,
                format!("architecture mismatch: the file has {arch:?}, expected {expected:?}"),
            ));
        }
        Self::load(path, device)
    }
}

/// The architecture a sidecar records, typed as [`Policy::architecture`](crate::Policy::architecture)
/// gives it: `None` for `null` (a policy that is not a [`TrackerNet`]),
/// a typed error for anything that is not a valid [`TrackerNetConfig`].
pub fn recorded_architecture(path: &Path, sidecar: &Sidecar) -> Result<Option<TrackerNetConfig>> {
    if sidecar.architecture.is_null() {
        return Ok(None);
    }
    architecture_of(path, sidecar).map(Some)
}

/// The [`TrackerNetConfig`] in a sidecar (a typed error when it is another architecture).
fn architecture_of(path: &Path, sidecar: &Sidecar) -> Result<TrackerNetConfig> {
    let arch: TrackerNetConfig =
        serde_json::from_value(sidecar.architecture.clone()).map_err(|e| {
            ckpt_err(
                path,
                format!("architecture in the sidecar is not a TrackerNet: {e}"),
            )
        })?;
    arch.validate()
        .map_err(|e| ckpt_err(path, format!("architecture in the sidecar: {e}")))?;
    Ok(arch)
}
