//! The native half of the `uav_active_tracking` Python package: [`tracking_env`]'s
//! environment, vectorised environment and the Table A1 network's checkpoints, exposed
//! with pyo3 and rust-numpy. The Gymnasium classes that users meet are written in Python
//! on top of these (`uav_active_tracking/envs.py`).

// pyo3 hands method arguments (arrays, errors) over by value.
#![allow(clippy::needless_pass_by_value)]

use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;

mod controller;
mod env;
mod info;
mod model;
mod vec_env;

pyo3::create_exception!(
    _native,
    TrackingError,
    PyValueError,
    "A typed error of tracking-env: an invalid scenario, action, controller or checkpoint."
);

/// Converts a tracking-env error to a [`TrackingError`] (a `ValueError`) with the
/// crate's message (which names the file or key at fault).
pub(crate) fn to_py(e: tracking_env::Error) -> PyErr {
    match e {
        tracking_env::Error::Policy(p) => policy_to_py(p),
        _ => TrackingError::new_err(e.to_string()),
    }
}

/// [`to_py`] for the network's errors: a checkpoint that cannot be read is an `OSError`.
pub(crate) fn policy_to_py(e: rl_policy::Error) -> PyErr {
    match e {
        rl_policy::Error::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => TrackingError::new_err(e.to_string()),
    }
}

/// Loads a scenario by shipped name (`"train"`, `"eval-25m"`, ...) or TOML path.
pub(crate) fn load_scenario(spec: &str) -> PyResult<tracking_env::Scenario> {
    tracking_env::Scenario::load(spec, None).map_err(to_py)
}

/// The names of the scenarios shipped in the package.
#[pyfunction]
fn shipped_scenarios() -> Vec<&'static str> {
    tracking_env::scenario::SHIPPED.map(|(n, _)| n).to_vec()
}

/// The TOML text of a shipped scenario (to copy and edit).
#[pyfunction]
fn shipped_scenario_toml(name: &str) -> PyResult<&'static str> {
    tracking_env::scenario::SHIPPED
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .ok_or_else(|| {
            TrackingError::new_err(format!(
                "no shipped scenario `{name}` ({})",
                shipped_scenarios().join(", ")
            ))
        })
}

/// The seed of episode `k` of environment `i` of a batch reset with `seed` (the vector
/// environment's rule; `k = 0` gives `seed + i`).
#[pyfunction]
fn episode_seed(seed: u64, i: usize, k: u64) -> u64 {
    tracking_env::vec_env::episode_seed(seed, i, k)
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("TrackingError", m.py().get_type::<TrackingError>())?;
    m.add_class::<env::Env>()?;
    m.add_class::<vec_env::VecEnv>()?;
    m.add_class::<model::Model>()?;
    m.add_class::<controller::Controller>()?;
    m.add_function(wrap_pyfunction!(shipped_scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(shipped_scenario_toml, m)?)?;
    m.add_function(wrap_pyfunction!(episode_seed, m)?)?;
    m.add_function(wrap_pyfunction!(model::shipped_models, m)?)?;
    m.add_function(wrap_pyfunction!(model::shipped_model_bytes, m)?)?;
    Ok(())
}
