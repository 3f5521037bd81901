//! `Env`: one [`TrackingEnv`], stepped with the GIL released, observations written
//! straight into fresh numpy arrays.

use std::sync::Mutex;

use numpy::{PyArray1, PyArray2, PyArray3, PyArray4, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tracking_env::env::DEPTH_LABEL;
use tracking_env::{ActionMode, Observation, Oracle, Scenario, StepInfo, TrackingEnv};

use crate::{TrackingError, info, load_scenario, to_py};

struct Inner {
    env: TrackingEnv,
    oracle: Oracle,
    reset: bool,
}

/// One environment of a scenario (a shipped name or a TOML path). The Gymnasium class
/// `uav_active_tracking.TrackingEnv` wraps it.
#[pyclass(module = "uav_active_tracking._native")]
pub struct Env {
    inner: Mutex<Inner>,
    scenario: Scenario,
}

/// The arrays of one observation: RGB `(frames, H, W, 3)`, and the info's labels.
pub(crate) struct ObsArrays<'py> {
    pub rgb: Bound<'py, PyArray4<u8>>,
    pub mask: Bound<'py, PyArray3<u8>>,
    pub mid: Bound<'py, PyArray2<f32>>,
}

impl<'py> ObsArrays<'py> {
    pub(crate) fn new(py: Python<'py>, h: usize, w: usize) -> Self {
        Self {
            rgb: PyArray4::zeros(py, [3, h, w, 3], false),
            mask: PyArray3::zeros(py, [3, h, w], false),
            mid: PyArray2::zeros(py, [DEPTH_LABEL.0, DEPTH_LABEL.1], false),
        }
    }

    /// The arrays' memory, to be written with the GIL released.
    ///
    /// # Safety
    /// The arrays must be fresh (created by [`ObsArrays::new`] and not yet handed to
    /// Python), and the slices dropped before they are.
    pub(crate) unsafe fn slices(&self) -> PyResult<ObsSlices<'_>> {
        let err = |_| TrackingError::new_err("observation array is not contiguous");
        // SAFETY: per the contract, nothing else views the arrays.
        unsafe {
            Ok(ObsSlices {
                rgb: self.rgb.as_slice_mut().map_err(err)?,
                mask: self.mask.as_slice_mut().map_err(err)?,
                mid: self.mid.as_slice_mut().map_err(err)?,
            })
        }
    }
}

/// Mutable views of fresh observation arrays ([`ObsArrays::slices`]).
pub(crate) struct ObsSlices<'a> {
    rgb: &'a mut [u8],
    mask: &'a mut [u8],
    mid: &'a mut [f32],
}

impl ObsSlices<'_> {
    /// Writes `obs` (the only copy: the env keeps its frames in a ring).
    pub(crate) fn write(&mut self, obs: &Observation<'_>) {
        obs.write_rgb(self.rgb);
        obs.write_masks(self.mask);
        obs.write_log_motion_in_depth(self.mid);
    }
}

impl Env {
    fn info<'py>(
        &self,
        py: Python<'py>,
        i: &StepInfo,
        attitude: [f64; 4],
        arrays: &ObsArrays<'py>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let d = info::scalars(py, i, self.scenario.reward.rho_d)?;
        d.set_item("attitude", PyArray1::from_slice(py, &attitude))?;
        d.set_item("mask", &arrays.mask)?;
        d.set_item("log_motion_in_depth", &arrays.mid)?;
        Ok(d)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }
}

#[pymethods]
impl Env {
    /// A new environment of `scenario` (shipped name or TOML path).
    #[new]
    fn new(scenario: &str) -> PyResult<Self> {
        let sc = load_scenario(scenario)?;
        let env = TrackingEnv::new(sc.clone()).map_err(to_py)?;
        Ok(Self {
            inner: Mutex::new(Inner {
                env,
                oracle: Oracle::for_scenario(&sc),
                reset: false,
            }),
            scenario: sc,
        })
    }

    /// `(frames, height, width, 3)`.
    #[getter]
    fn obs_shape(&self) -> (usize, usize, usize, usize) {
        let c = &self.scenario.camera;
        (3, c.height as usize, c.width as usize, 3)
    }

    /// 2 for `velocity` scenarios (`[forward, yaw rate]`), 4 for `motor` ones.
    #[getter]
    fn action_dim(&self) -> usize {
        self.scenario.action.dim()
    }

    /// Seconds per step.
    #[getter]
    fn control_period(&self) -> f64 {
        self.scenario.control_period
    }

    /// The step limit (truncation).
    #[getter]
    fn step_limit(&self) -> u32 {
        self.scenario.step_limit
    }

    /// The scenario as TOML.
    #[getter]
    fn scenario_toml(&self) -> PyResult<String> {
        toml::to_string(&self.scenario).map_err(|e| TrackingError::new_err(e.to_string()))
    }

    /// Starts an episode with `seed`: `(obs, info)`.
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: u64,
    ) -> PyResult<(Bound<'py, PyArray4<u8>>, Bound<'py, PyDict>)> {
        let c = &self.scenario.camera;
        let arrays = ObsArrays::new(py, c.height as usize, c.width as usize);
        let mut g = self.lock();
        let inner = &mut *g;
        // SAFETY: `arrays` is fresh; the slices die with the closure.
        let mut out = unsafe { arrays.slices()? };
        let info = py
            .detach(|| -> tracking_env::Result<StepInfo> {
                let (obs, info) = inner.env.reset(seed)?;
                out.write(&obs);
                Ok(info)
            })
            .map_err(to_py)?;
        let attitude = info::attitude(&inner.env);
        inner.oracle.reset();
        inner.reset = true;
        drop(g);
        let d = self.info(py, &info, attitude, &arrays)?;
        Ok((arrays.rgb, d))
    }

    /// One step with a normalised action (`action_dim` float32 values, clipped to [-1, 1]
    /// by Eq. 10): `(obs, reward, terminated, truncated, info)`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        action: PyReadonlyArray1<'py, f32>,
    ) -> PyResult<(
        Bound<'py, PyArray4<u8>>,
        f64,
        bool,
        bool,
        Bound<'py, PyDict>,
    )> {
        let a = action.as_slice()?.to_vec();
        let c = &self.scenario.camera;
        let arrays = ObsArrays::new(py, c.height as usize, c.width as usize);
        let mut g = self.lock();
        if !g.reset {
            return Err(TrackingError::new_err("call reset before step"));
        }
        let inner = &mut *g;
        // SAFETY: `arrays` is fresh; the slices die with the closure.
        let mut out = unsafe { arrays.slices()? };
        let (reward, term, trunc, info) = py
            .detach(|| -> tracking_env::Result<_> {
                let s = inner.env.step(&a)?;
                out.write(&s.obs);
                Ok((s.reward, s.terminated, s.truncated, s.info))
            })
            .map_err(to_py)?;
        let attitude = info::attitude(&inner.env);
        drop(g);
        let d = self.info(py, &info, attitude, &arrays)?;
        Ok((arrays.rgb, reward, term, trunc, d))
    }

    /// The privileged oracle's action for the current state (velocity scenarios only): a PD
    /// on the true distance and bearing, the teacher of the distillation path. Call it once
    /// per step (its derivative term advances with each call).
    fn expert_action<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        if self.scenario.action != ActionMode::Velocity {
            return Err(TrackingError::new_err(
                "the oracle gives velocity commands; this scenario's action is `motor`",
            ));
        }
        let mut g = self.lock();
        if !g.reset {
            return Err(TrackingError::new_err("call reset before expert_action"));
        }
        let info = *g.env.info();
        let a = g.oracle.act(&info);
        Ok(PyArray1::from_slice(py, &a))
    }

    /// The newest RGB frame, `(H, W, 3)` (Gymnasium's `rgb_array` render).
    fn render<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<u8>> {
        let g = self.lock();
        let f = g.env.frame();
        let c = &self.scenario.camera;
        let out = PyArray3::zeros(py, [c.height as usize, c.width as usize, 3], false);
        // SAFETY: fresh contiguous array of the frame's size.
        unsafe {
            out.as_slice_mut()
                .unwrap_or_else(|_| unreachable!())
                .copy_from_slice(&f.rgb);
        }
        out
    }
}
