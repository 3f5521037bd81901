//! The `info` dictionaries: the free labels and the true errors of each step.

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tracking_env::{EndReason, StepInfo};

/// The vehicle's attitude as a unit quaternion `(w, x, y, z)`: `info["attitude"]`, what an
/// IMU's estimate gives a controller on a vehicle.
pub(crate) fn attitude(env: &tracking_env::TrackingEnv) -> [f64; 4] {
    let q = env.attitude().into_inner();
    [q.w, q.i, q.j, q.k]
}

/// Gymnasium-style name of an end reason.
pub(crate) fn end_name(e: Option<EndReason>) -> Option<&'static str> {
    e.map(|e| match e {
        EndReason::OutOfView => "out_of_view",
        EndReason::Distance => "distance",
        EndReason::TargetFinished => "target_finished",
        EndReason::Crash => "crash",
        EndReason::StepLimit => "step_limit",
        EndReason::Lost => "lost",
        EndReason::Collision => "collision",
    })
}

/// The scalar entries of one environment's info: step, rho, phi, the errors against the
/// reward's set point (`distance_error = rho - rho_d`, `yaw_error = phi`), target pixels
/// (visible and unoccluded), altitude, the suite's per-step metrics (`tracked`,
/// `lost_steps`, `distractor_centred`, `nearest_person`, `collision`), the nearest other
/// person's distance and bearing (`nearest_other_distance`, `nearest_other_bearing`; absent
/// with nobody else in the scene), end reason.
pub(crate) fn scalars<'py>(
    py: Python<'py>,
    i: &StepInfo,
    rho_d: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("step", i.step)?;
    d.set_item("rho", i.rho)?;
    d.set_item("phi", i.phi)?;
    d.set_item("distance_error", i.rho - rho_d)?;
    d.set_item("yaw_error", i.phi)?;
    d.set_item("target_pixels", i.target_pixels)?;
    d.set_item("unoccluded_pixels", i.unoccluded_pixels)?;
    d.set_item("altitude", i.altitude)?;
    d.set_item("tracked", i.tracked)?;
    d.set_item("lost_steps", i.lost_steps)?;
    d.set_item("distractor_centred", i.distractor_centred)?;
    d.set_item("nearest_person", i.nearest_person)?;
    if let Some((dist, bearing)) = i.nearest_other {
        d.set_item("nearest_other_distance", dist)?;
        d.set_item("nearest_other_bearing", bearing)?;
    }
    d.set_item("collision", i.collision)?;
    d.set_item("end_reason", end_name(i.end))?;
    Ok(d)
}

/// The batched scalar entries of several environments (one array per key, Gymnasium's
/// vector layout, with the `_key` masks given by `present`).
pub(crate) fn batched<'py>(
    py: Python<'py>,
    infos: &[StepInfo],
    present: &[bool],
    rho_d: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let put = |key: &str, values: Bound<'py, PyAny>| -> PyResult<()> {
        d.set_item(key, values)?;
        d.set_item(format!("_{key}"), PyArray1::from_slice(py, present))?;
        Ok(())
    };
    let f = |g: &dyn Fn(&StepInfo) -> f64| PyArray1::from_iter(py, infos.iter().map(g));
    put(
        "step",
        PyArray1::from_iter(py, infos.iter().map(|i| i.step as i64)).into_any(),
    )?;
    put("rho", f(&|i| i.rho).into_any())?;
    put("phi", f(&|i| i.phi).into_any())?;
    put("distance_error", f(&|i| i.rho - rho_d).into_any())?;
    put("yaw_error", f(&|i| i.phi).into_any())?;
    put(
        "target_pixels",
        PyArray1::from_iter(py, infos.iter().map(|i| i.target_pixels as i64)).into_any(),
    )?;
    put(
        "unoccluded_pixels",
        PyArray1::from_iter(py, infos.iter().map(|i| i.unoccluded_pixels as i64)).into_any(),
    )?;
    put("altitude", f(&|i| i.altitude).into_any())?;
    let b = |g: &dyn Fn(&StepInfo) -> bool| PyArray1::from_iter(py, infos.iter().map(g));
    put("tracked", b(&|i| i.tracked).into_any())?;
    put(
        "lost_steps",
        PyArray1::from_iter(py, infos.iter().map(|i| i.lost_steps as i64)).into_any(),
    )?;
    put(
        "distractor_centred",
        b(&|i| i.distractor_centred).into_any(),
    )?;
    put("nearest_person", f(&|i| i.nearest_person).into_any())?;
    // Where nobody else is in the scene the value is 0 and its `_key` mask false; with
    // nobody else anywhere, the keys are absent.
    let has_other: Vec<bool> = infos
        .iter()
        .zip(present)
        .map(|(i, &p)| p && i.nearest_other.is_some())
        .collect();
    if has_other.contains(&true) {
        let dist = f(&|i| i.nearest_other.map_or(0.0, |o| o.0));
        let bearing = f(&|i| i.nearest_other.map_or(0.0, |o| o.1));
        for (key, v) in [
            ("nearest_other_distance", dist),
            ("nearest_other_bearing", bearing),
        ] {
            d.set_item(key, v)?;
            d.set_item(format!("_{key}"), PyArray1::from_slice(py, &has_other))?;
        }
    }
    put("collision", b(&|i| i.collision).into_any())?;
    let reasons: Vec<Option<&str>> = infos.iter().map(|i| end_name(i.end)).collect();
    let np = py.import("numpy")?;
    let obj = np
        .getattr("array")?
        .call1((reasons, np.getattr("object_")?))?;
    put("end_reason", obj)?;
    Ok(d)
}
