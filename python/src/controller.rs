//! `Controller`: every controller of `tracking-baselines`' registry (oracle, KCF/MIL +
//! PID, hover, the shipped network) as a policy object with `reset(obs, info)` and
//! `act(obs, info)`, flying from what a Gymnasium env returns.

use std::path::Path;

use numpy::{PyArray1, PyReadonlyArray4, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rl_policy::{Device, FastNet, TrackerNet};
use tracking_baselines::{ControllerSpec, LearnedController};
use tracking_env::cam_render::{CameraModel, Frame};
use tracking_env::quad_dynamics::math::{Quat, UnitQuat};
use tracking_env::{ControlInput, HighLevel, Observation, Scenario, Sensors, StepInfo};

use crate::{TrackingError, load_scenario, policy_to_py, to_py};

/// A high-level controller by name (`Controller.names()`): the frames of `obs` (layout
/// `frames`, `(3, H, W, 3)`), the camera of the scenario, and from `info` the attitude,
/// the altitude, the step, the first frame's person box (from `info["mask"]`, as a user
/// picks a person on a screen; trackers initialise on it) and, for the privileged oracle
/// only, the true distance and bearing.
#[pyclass(module = "uav_active_tracking._native", unsendable)]
pub struct Controller {
    name: String,
    inner: Box<dyn HighLevel + Send>,
    camera: CameraModel,
    frames: [Frame; 3],
    /// The newest frame at the episode's step 0 (the template of a network that stacks it).
    first: Option<Frame>,
    action_dim: usize,
}

impl Controller {
    fn build(name: &str, sc: &Scenario) -> PyResult<Box<dyn HighLevel + Send>> {
        // The package embeds the paper-method model; other networks load from a path.
        if crate::model::find(name).is_ok() && !Path::new(name).exists() {
            let (n, w, s) = crate::model::find(name)?;
            let origin = format!("shipped model `{n}`");
            let (reference, _, _) =
                TrackerNet::load_from_bytes(w, s, Path::new(&origin), &Device::Cpu)
                    .map_err(policy_to_py)?;
            let fast = FastNet::from_reference(&reference).map_err(policy_to_py)?;
            return Ok(Box::new(LearnedController::new(fast)));
        }
        let spec: ControllerSpec = name.parse().map_err(to_py)?;
        spec.build(sc).map_err(to_py)
    }

    /// Fills the three frames from `obs` and `info["mask"]`.
    fn load_frames(
        &mut self,
        obs: &PyReadonlyArray4<'_, u8>,
        info: &Bound<'_, PyDict>,
    ) -> PyResult<()> {
        let c = self.camera.config;
        let (h, w) = (c.height as usize, c.width as usize);
        if obs.shape() != [3, h, w, 3] {
            return Err(TrackingError::new_err(format!(
                "obs must have shape (3, {h}, {w}, 3) (layout \"frames\"), got {:?}",
                obs.shape()
            )));
        }
        let rgb = obs.as_slice()?;
        let masks: Option<Vec<u8>> = match info.get_item("mask")? {
            Some(m) => {
                let m: PyReadonlyArray3Bytes<'_> = m.extract()?;
                if m.shape() != [3, h, w] {
                    return Err(TrackingError::new_err(format!(
                        "info[\"mask\"] must have shape (3, {h}, {w}), got {:?}",
                        m.shape()
                    )));
                }
                Some(m.as_slice()?.to_vec())
            }
            None => None,
        };
        let n = h * w;
        for (k, f) in self.frames.iter_mut().enumerate() {
            f.rgb.copy_from_slice(&rgb[k * 3 * n..(k + 1) * 3 * n]);
            match &masks {
                Some(m) => f.mask.copy_from_slice(&m[k * n..(k + 1) * n]),
                None => f.mask.fill(0),
            }
            f.update_target_stats();
        }
        Ok(())
    }

    fn item<'py>(info: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        info.get_item(key)?
            .ok_or_else(|| TrackingError::new_err(format!("info has no `{key}`")))
    }

    fn f64_of(info: &Bound<'_, PyDict>, key: &str) -> PyResult<f64> {
        let v: f64 = Self::item(info, key)?
            .extract()
            .map_err(|e| TrackingError::new_err(format!("info[\"{key}\"]: {e}")))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(TrackingError::new_err(format!("info[\"{key}\"] is {v}")))
        }
    }

    fn u32_of(info: &Bound<'_, PyDict>, key: &str) -> PyResult<u32> {
        Self::item(info, key)?
            .extract()
            .map_err(|e| TrackingError::new_err(format!("info[\"{key}\"]: {e}")))
    }

    fn with_input<R>(
        &mut self,
        obs: PyReadonlyArray4<'_, u8>,
        info: &Bound<'_, PyDict>,
        f: impl FnOnce(&mut dyn HighLevel, &ControlInput<'_>) -> PyResult<R>,
    ) -> PyResult<R> {
        self.load_frames(&obs, info)?;
        let q: [f64; 4] = Self::item(info, "attitude")?
            .extract()
            .map_err(|e| TrackingError::new_err(format!("info[\"attitude\"]: {e}")))?;
        let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm.is_nan() || (norm - 1.0).abs() >= 1e-6 {
            return Err(TrackingError::new_err(format!(
                "info[\"attitude\"] must be a unit quaternion (w, x, y, z), got {q:?}"
            )));
        }
        // The env's own unit quaternion, taken as it is (no renormalisation).
        let attitude = UnitQuat::new_unchecked(Quat::new(q[0], q[1], q[2], q[3]));
        let step = Self::u32_of(info, "step")?;
        let altitude = Self::f64_of(info, "altitude")?;
        let truth = if self.inner.privileged() {
            Some(StepInfo {
                step,
                rho: Self::f64_of(info, "rho")?,
                phi: Self::f64_of(info, "phi")?,
                target_pixels: Self::u32_of(info, "target_pixels")?,
                altitude,
                ..StepInfo::default()
            })
        } else {
            None
        };
        // The episode's first frame, as the environment keeps it: the template.
        let first = match &mut self.first {
            Some(f) => {
                if step == 0 {
                    f.clone_from(&self.frames[2]);
                }
                f
            }
            none => none.insert(self.frames[2].clone()),
        };
        let [a, b, c] = &self.frames;
        let input = ControlInput {
            sensors: Sensors {
                obs: Observation {
                    frames: [a, b, c],
                    first,
                },
                camera: &self.camera,
                attitude,
                altitude,
                step,
                action_dim: self.action_dim,
            },
            privileged: truth.as_ref(),
        };
        f(self.inner.as_mut(), &input)
    }
}

type PyReadonlyArray3Bytes<'py> = numpy::PyReadonlyArray3<'py, u8>;

#[pymethods]
impl Controller {
    /// The controller `name` (`Controller.names()`, or a `.safetensors` path) for the
    /// limits of `scenario` (a shipped name or a TOML path).
    #[new]
    #[pyo3(signature = (name, scenario = "train"))]
    fn new(name: &str, scenario: &str) -> PyResult<Self> {
        let sc = load_scenario(scenario)?;
        let inner = Self::build(name, &sc)?;
        let camera = CameraModel::new(sc.camera).map_err(|e| to_py(e.into()))?;
        let (w, h) = (sc.camera.width, sc.camera.height);
        Ok(Self {
            name: name.to_string(),
            inner,
            camera,
            frames: [Frame::new(w, h), Frame::new(w, h), Frame::new(w, h)],
            first: None,
            action_dim: sc.action.dim(),
        })
    }

    /// The controllers there are: the built-ins, the three-stage baselines, the shipped
    /// network.
    #[staticmethod]
    fn names() -> Vec<String> {
        let mut v: Vec<String> = crate::model::shipped_models()
            .into_iter()
            .map(str::to_string)
            .collect();
        v.extend(
            tracking_baselines::registry::TRACKERS
                .iter()
                .map(|e| e.name.to_string())
                .chain(
                    tracking_baselines::registry::CONTROLLERS
                        .iter()
                        .map(|e| e.name.to_string()),
                ),
        );
        v
    }

    /// Its name.
    #[getter]
    fn name(&self) -> &str {
        &self.name
    }

    /// Whether it reads the true state from `info` (the oracle): such a controller cannot
    /// fly a vehicle.
    #[getter]
    fn privileged(&self) -> bool {
        self.inner.privileged()
    }

    /// Starts an episode on the observation and info that `env.reset()` returned.
    fn reset(&mut self, obs: PyReadonlyArray4<'_, u8>, info: &Bound<'_, PyDict>) -> PyResult<()> {
        self.with_input(obs, info, |c, i| {
            c.reset(i);
            Ok(())
        })
    }

    /// The normalised action (float32) for the current observation and info.
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        obs: PyReadonlyArray4<'py, u8>,
        info: &Bound<'py, PyDict>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let a = self.with_input(obs, info, |c, i| c.act(i).map_err(to_py))?;
        Ok(PyArray1::from_vec(py, a))
    }
}
