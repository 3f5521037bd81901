//! `VecEnv`: [`TrackingVecEnv`] (same-step autoreset, Rust threads) with batched numpy
//! observations and Gymnasium's vector `info` layout.

use std::sync::Mutex;

use numpy::ndarray::ArrayView;
use numpy::{
    PyArray1, PyArray2, PyArray3, PyArray4, PyArray5, PyReadonlyArray2, PyUntypedArrayMethods,
};
use ppo_aux::{ObsSpec, VecEnv as _, VecStep};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tracking_env::env::DEPTH_LABEL;
use tracking_env::{ActionMode, Scenario, StepInfo, TrackingVecEnv};

use crate::{TrackingError, info, load_scenario, to_py};

struct Inner {
    env: TrackingVecEnv,
    started: bool,
}

/// `num_envs` environments of one scenario stepped on `threads` Rust threads, resetting
/// themselves in the step that ends an episode (Gymnasium's `SAME_STEP` autoreset). The
/// Gymnasium class `uav_active_tracking.TrackingVectorEnv` wraps it.
#[pyclass(module = "uav_active_tracking._native")]
pub struct VecEnv {
    inner: Mutex<Inner>,
    scenario: Scenario,
    spec: ObsSpec,
    num_envs: usize,
    threads: usize,
}

type StepOut<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyDict>,
);

impl VecEnv {
    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn obs_dims(&self) -> [usize; 5] {
        let s = &self.spec;
        [self.num_envs, s.frames, s.height, s.width, s.channels]
    }

    /// The observation batch: a fresh array, or a read-only view of the Rust buffer.
    fn obs_array<'py>(
        &self,
        slf: &Bound<'py, Self>,
        obs: &[u8],
        copy: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        let view = ArrayView::from_shape(self.obs_dims(), obs)
            .map_err(|e| TrackingError::new_err(e.to_string()))?;
        if copy {
            return Ok(PyArray5::from_array(py, &view).into_any());
        }
        // SAFETY: the buffer belongs to the `TrackingVecEnv` inside `slf`, which the array
        // keeps alive as its base; the buffer is never reallocated (fixed size), only
        // overwritten by the next `step`/`reset`, as documented for `copy=False`.
        let arr = unsafe { PyArray5::borrow_from_array(&view, slf.clone().into_any()) };
        arr.call_method1("setflags", (false,))?;
        Ok(arr.into_any())
    }

    /// The `info` of the current observations: scalars, the labels, and for environments
    /// whose episode ended, `final_obs` and `final_info` (Gymnasium's `SAME_STEP` keys).
    fn infos<'py>(
        &self,
        py: Python<'py>,
        env: &TrackingVecEnv,
        step: &VecStep<'_>,
        done: Option<&[bool]>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let n = self.num_envs;
        let rho_d = self.scenario.reward.rho_d;
        let current: Vec<StepInfo> = env.infos().copied().collect();
        let all = vec![true; n];
        let d = info::batched(py, &current, &all, rho_d)?;
        let s = &self.spec;
        let masks = ArrayView::from_shape((n, s.frames, s.height, s.width), step.masks)
            .map_err(|e| TrackingError::new_err(e.to_string()))?;
        d.set_item("mask", PyArray4::from_array(py, &masks))?;
        d.set_item("_mask", PyArray1::from_slice(py, &all))?;
        let mid =
            ArrayView::from_shape((n, DEPTH_LABEL.0, DEPTH_LABEL.1), step.log_motion_in_depth)
                .map_err(|e| TrackingError::new_err(e.to_string()))?;
        d.set_item("log_motion_in_depth", PyArray3::from_array(py, &mid))?;
        d.set_item("_log_motion_in_depth", PyArray1::from_slice(py, &all))?;
        let att: Vec<f64> = env.envs().flat_map(info::attitude).collect();
        let att = ArrayView::from_shape((n, 4), &att[..])
            .map_err(|e| TrackingError::new_err(e.to_string()))?;
        d.set_item("attitude", PyArray2::from_array(py, &att))?;
        d.set_item("_attitude", PyArray1::from_slice(py, &all))?;
        if let Some(done) = done
            && done.iter().any(|&x| x)
        {
            let per = s.obs_len();
            let np = py.import("numpy")?;
            let objects = np
                .getattr("full")?
                .call1((n, py.None(), np.getattr("object_")?))?;
            for (i, _) in done.iter().enumerate().filter(|(_, d)| **d) {
                let one = ArrayView::from_shape(
                    (s.frames, s.height, s.width, s.channels),
                    &step.final_obs[i * per..(i + 1) * per],
                )
                .map_err(|e| TrackingError::new_err(e.to_string()))?;
                objects.set_item(i, PyArray4::from_array(py, &one))?;
            }
            d.set_item("final_obs", objects)?;
            d.set_item("_final_obs", PyArray1::from_slice(py, done))?;
            d.set_item(
                "final_info",
                info::batched(py, env.final_infos(), done, rho_d)?,
            )?;
            d.set_item("_final_info", PyArray1::from_slice(py, done))?;
        }
        Ok(d)
    }
}

#[pymethods]
impl VecEnv {
    /// `num_envs` environments of `scenario` (shipped name or TOML path) on `threads` Rust
    /// threads (default: the machine's cores, at most `num_envs`). Results do not depend on
    /// `threads`.
    #[new]
    #[pyo3(signature = (scenario, num_envs, threads = None))]
    fn new(scenario: &str, num_envs: usize, threads: Option<usize>) -> PyResult<Self> {
        let sc = load_scenario(scenario)?;
        let threads = threads.unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
                .min(num_envs.max(1))
        });
        let env = TrackingVecEnv::new(&sc, num_envs, threads).map_err(to_py)?;
        let spec = env.spec();
        Ok(Self {
            inner: Mutex::new(Inner {
                env,
                started: false,
            }),
            scenario: sc,
            spec,
            num_envs,
            threads,
        })
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// Rust threads stepping them.
    #[getter]
    fn threads(&self) -> usize {
        self.threads
    }

    /// One environment's observation shape, `(frames, height, width, 3)`.
    #[getter]
    fn obs_shape(&self) -> (usize, usize, usize, usize) {
        let s = &self.spec;
        (s.frames, s.height, s.width, s.channels)
    }

    /// Actions per environment.
    #[getter]
    fn action_dim(&self) -> usize {
        self.spec.action_dim
    }

    /// Seconds per step.
    #[getter]
    fn control_period(&self) -> f64 {
        self.scenario.control_period
    }

    /// Resets every environment, environment `i` with `seed + i`: `(obs, info)`.
    #[pyo3(signature = (seed, copy = true))]
    fn reset<'py>(
        slf: &Bound<'py, Self>,
        seed: u64,
        copy: bool,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        let py = slf.py();
        let this = slf.borrow();
        let mut g = this.lock();
        let inner = &mut *g;
        py.detach(|| inner.env.reset(seed).map(|_| ()))
            .map_err(|e| TrackingError::new_err(e.to_string()))?;
        inner.started = true;
        let step = inner.env.last();
        let obs = this.obs_array(slf, step.obs, copy)?;
        let d = this.infos(py, &inner.env, &step, None)?;
        Ok((obs, d))
    }

    /// Steps every environment with its row of `actions` (`(num_envs, action_dim)`
    /// float32, clipped to [-1, 1]): `(obs, rewards, terminated, truncated, info)`.
    /// With `copy=False` the observations are a read-only view of the Rust buffer, valid
    /// until the next `step` or `reset` (no copy per step).
    #[pyo3(signature = (actions, copy = true))]
    fn step<'py>(
        slf: &Bound<'py, Self>,
        actions: PyReadonlyArray2<'py, f32>,
        copy: bool,
    ) -> PyResult<StepOut<'py>> {
        let py = slf.py();
        let this = slf.borrow();
        let shape = actions.shape();
        if shape != [this.num_envs, this.spec.action_dim] {
            return Err(TrackingError::new_err(format!(
                "actions must have shape ({}, {}), got {shape:?}",
                this.num_envs, this.spec.action_dim
            )));
        }
        let a = actions.as_slice()?.to_vec();
        let mut g = this.lock();
        if !g.started {
            return Err(TrackingError::new_err("call reset before step"));
        }
        let inner = &mut *g;
        py.detach(|| inner.env.step(&a).map(|_| ()))
            .map_err(|e| TrackingError::new_err(e.to_string()))?;
        let step = inner.env.last();
        let done: Vec<bool> = step
            .terminated
            .iter()
            .zip(step.truncated)
            .map(|(t, u)| *t || *u)
            .collect();
        let obs = this.obs_array(slf, step.obs, copy)?;
        let d = this.infos(py, &inner.env, &step, Some(&done))?;
        Ok((
            obs,
            PyArray1::from_slice(py, step.rewards),
            PyArray1::from_slice(py, step.terminated),
            PyArray1::from_slice(py, step.truncated),
            d,
        ))
    }

    /// The privileged oracle's actions for the current observations, `(num_envs, 2)`
    /// (velocity scenarios only; once per step).
    fn expert_actions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        if self.scenario.action != ActionMode::Velocity {
            return Err(TrackingError::new_err(
                "the oracle gives velocity commands; this scenario's action is `motor`",
            ));
        }
        let mut g = self.lock();
        if !g.started {
            return Err(TrackingError::new_err("call reset before expert_actions"));
        }
        let mut out = vec![0f32; 2 * self.num_envs];
        g.env
            .expert_actions(&mut out)
            .map_err(|e| TrackingError::new_err(e.to_string()))?;
        let arr = ArrayView::from_shape((self.num_envs, 2), &out[..])
            .map_err(|e| TrackingError::new_err(e.to_string()))?;
        Ok(PyArray2::from_array(py, &arr))
    }
}
