//! `Model`: a checkpoint of the Table A1 network (`rl-policy`'s safetensors + JSON
//! sidecar), flown with the fast engine and inspected with the reference one.

use std::path::Path;
use std::sync::Mutex;

use numpy::ndarray::ArrayView;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray5, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use rand::SeedableRng;
use rl_policy::{Actor, BnMode, Device, FastNet, Sampling, TrackerNet, obs_to_tensor};

use crate::{TrackingError, policy_to_py};

/// The models embedded in the package: name, safetensors bytes, sidecar JSON.
const SHIPPED: [(&str, &[u8], &[u8]); 1] = [(
    "learned",
    include_bytes!("../../models/learned.safetensors"),
    include_bytes!("../../models/learned.json"),
)];

/// The names of the models shipped in the package (`learned`: the paper's method, the
/// default of `tracking-bench rollout --controller learned`).
#[pyfunction]
pub fn shipped_models() -> Vec<&'static str> {
    SHIPPED.map(|(n, _, _)| n).to_vec()
}

/// A shipped model's `(safetensors bytes, sidecar JSON)`, for loaders outside Rust (the
/// PyTorch module's `TrackerNet.from_checkpoint`).
#[pyfunction]
pub fn shipped_model_bytes<'py>(
    py: Python<'py>,
    name: &str,
) -> PyResult<(Bound<'py, PyBytes>, String)> {
    let (_, w, s) = find(name)?;
    let json = std::str::from_utf8(s).map_err(|e| TrackingError::new_err(e.to_string()))?;
    Ok((PyBytes::new(py, w), json.to_string()))
}

pub(crate) fn find(name: &str) -> PyResult<(&'static str, &'static [u8], &'static [u8])> {
    SHIPPED
        .iter()
        .copied()
        .find(|(n, _, _)| *n == name)
        .ok_or_else(|| {
            TrackingError::new_err(format!(
                "no shipped model `{name}` ({})",
                shipped_models().join(", ")
            ))
        })
}

/// A trained (or freshly saved) network. `act` flies it (the fast engine with its
/// batch-norm in eval mode, as `tracking-bench rollout --controller learned` does);
/// `forward` returns every output of the reference engine.
#[pyclass(module = "uav_active_tracking._native")]
pub struct Model {
    fast: Mutex<FastNet>,
    reference: TrackerNet,
    sidecar: String,
}

impl Model {
    fn from_nets(
        fast: FastNet,
        reference: TrackerNet,
        sidecar: &rl_policy::Sidecar,
    ) -> PyResult<Self> {
        Ok(Self {
            fast: Mutex::new(fast),
            reference,
            sidecar: serde_json::to_string(sidecar)
                .map_err(|e| TrackingError::new_err(e.to_string()))?,
        })
    }

    fn batch(&self, obs: &PyReadonlyArray5<'_, u8>) -> PyResult<(usize, Vec<u8>)> {
        let cfg = self.reference.config();
        let want = [cfg.frames, cfg.image_size, cfg.image_size, cfg.channels];
        let shape = obs.shape();
        if shape[1..] != want {
            return Err(TrackingError::new_err(format!(
                "observations must have shape (B, {}, {}, {}, {}), got {shape:?}",
                want[0], want[1], want[2], want[3]
            )));
        }
        Ok((shape[0], obs.as_array().iter().copied().collect()))
    }
}

#[pymethods]
impl Model {
    /// Loads `path` (`x.safetensors` beside its sidecar `x.json`).
    #[staticmethod]
    fn load(path: &str) -> PyResult<Self> {
        let p = Path::new(path);
        let (reference, sidecar, _) = TrackerNet::load(p, &Device::Cpu).map_err(policy_to_py)?;
        let fast = FastNet::from_reference(&reference).map_err(policy_to_py)?;
        Self::from_nets(fast, reference, &sidecar)
    }

    /// A model shipped in the package, by name (`"learned"`).
    #[staticmethod]
    fn shipped(name: &str) -> PyResult<Self> {
        let (n, w, s) = find(name)?;
        let origin = format!("shipped model `{n}`");
        let (reference, sidecar, _) =
            TrackerNet::load_from_bytes(w, s, Path::new(&origin), &Device::Cpu)
                .map_err(policy_to_py)?;
        let fast = FastNet::from_reference(&reference).map_err(policy_to_py)?;
        Self::from_nets(fast, reference, &sidecar)
    }

    /// The sidecar (architecture, step, seed, training metadata) as JSON.
    #[getter]
    fn sidecar(&self) -> &str {
        &self.sidecar
    }

    /// Actions per observation.
    #[getter]
    fn action_dim(&self) -> usize {
        self.reference.config().action_dim
    }

    /// Deterministic actions (the Gaussian mean, Eq. 9) for a batch of observations
    /// `(B, 3, 64, 64, 3)` uint8, the environment's layout: `(B, action_dim)` float32.
    fn act<'py>(
        &self,
        py: Python<'py>,
        obs: PyReadonlyArray5<'py, u8>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let (b, bytes) = self.batch(&obs)?;
        let a = self.action_dim();
        let actions = {
            let fast = self.fast.lock().unwrap_or_else(|p| p.into_inner());
            let shape = fast.input_shape();
            py.detach(|| -> rl_policy::Result<Vec<f32>> {
                let t = obs_to_tensor(&bytes, b, shape, fast.device())?;
                // Deterministic actions draw no noise; the generator fills the signature.
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
                Ok(fast.act(&t, Sampling::Deterministic, &mut rng)?.actions)
            })
            .map_err(policy_to_py)?
        };
        let v = ArrayView::from_shape((b, a), &actions[..])
            .map_err(|e| TrackingError::new_err(e.to_string()))?;
        Ok(PyArray2::from_array(py, &v))
    }

    /// Every output of the network (batch norm in eval mode) for `(B, 3, 64, 64, 3)` uint8
    /// observations: `mean` `(B, A)`, `value` `(B,)`, `log_std` `(A,)`, the segmentation
    /// logits `z` `(B, 3, 64, 64)` and the motion-in-depth map `w` `(B, 16, 12, 12)`.
    fn forward<'py>(
        &self,
        py: Python<'py>,
        obs: PyReadonlyArray5<'py, u8>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (b, bytes) = self.batch(&obs)?;
        let net = &self.reference;
        let c = net.config();
        let shape = (c.frames, c.channels, c.image_size, c.image_size);
        let out = obs_to_tensor(&bytes, b, shape, &Device::Cpu)
            .and_then(|t| net.forward(&t, BnMode::Eval))
            .map_err(policy_to_py)?;
        let d = PyDict::new(py);
        let vec = |t: &rl_policy::Tensor| -> PyResult<Vec<f32>> {
            t.flatten_all()
                .and_then(|t| t.to_vec1::<f32>())
                .map_err(|e| TrackingError::new_err(e.to_string()))
        };
        let shaped = |data: Vec<f32>, dims: &[usize]| -> PyResult<Bound<'py, PyAny>> {
            Ok(PyArray1::from_vec(py, data)
                .reshape(dims.to_vec())?
                .into_any())
        };
        d.set_item("mean", shaped(vec(&out.mean)?, out.mean.dims())?)?;
        d.set_item("value", shaped(vec(&out.value)?, out.value.dims())?)?;
        d.set_item(
            "log_std",
            shaped(vec(net.log_std())?, net.log_std().dims())?,
        )?;
        if let Some(z) = &out.z {
            d.set_item("z", shaped(vec(z)?, z.dims())?)?;
        }
        if let Some(w) = &out.w {
            d.set_item("w", shaped(vec(w)?, w.dims())?)?;
        }
        Ok(d)
    }
}
