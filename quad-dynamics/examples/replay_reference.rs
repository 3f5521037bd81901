//! Replays a RotorPy reference trajectory and reports the largest errors.
//!
//! ```text
//! cargo run --release -p quad-dynamics --example replay_reference -- \
//!     --params quad-dynamics/tests/data/rotorpy_crazyflie_params.json \
//!     quad-dynamics/tests/data/rotorpy_reference_traj.json
//! ```
//!
//! Options: `--params FILE` (RotorPy JSON or this crate's TOML; default: the Crazyflie
//! preset), `--substep S` (RK4 substep in seconds, default 0.001). The last line is
//! `max_pos_err_m=<x> max_att_err_rad=<y>`; the exit code is non-zero when the position
//! error exceeds 1 mm or the attitude error 1e-4 rad.

use std::process::ExitCode;

use quad_dynamics::QuadParams;
use quad_dynamics::reference::ReferenceTrajectory;

const MAX_POS_ERR_M: f64 = 1e-3;
const MAX_ATT_ERR_RAD: f64 = 1e-4;

fn run() -> Result<bool, Box<dyn std::error::Error>> {
    let mut params = None;
    let mut traj = None;
    let mut substep = 0.001;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--params" => params = Some(args.next().ok_or("--params needs a file")?),
            "--substep" => substep = args.next().ok_or("--substep needs a value")?.parse()?,
            "-h" | "--help" => {
                println!("usage: replay_reference [--params PARAMS] [--substep S] TRAJ");
                return Ok(true);
            }
            other if other.starts_with('-') => return Err(format!("unknown option {other}").into()),
            other => traj = Some(other.to_string()),
        }
    }
    let traj = traj.ok_or("usage: replay_reference [--params PARAMS] [--substep S] TRAJ")?;
    let params = match params {
        Some(p) => QuadParams::from_path(p)?,
        None => QuadParams::crazyflie(),
    };
    let reference = ReferenceTrajectory::from_path(&traj)?;
    let e = reference.replay(&params, substep)?;
    println!(
        "vehicle={} samples={} aero={} substep_s={} max_rate_err_rad_s={:.3e} max_rotor_err_rad_s={:.3e}",
        params.name,
        e.samples,
        reference.aero,
        substep,
        e.max_rate_err_rad_s,
        e.max_rotor_err_rad_s
    );
    println!(
        "max_pos_err_m={:.3e} max_att_err_rad={:.3e}",
        e.max_pos_err_m, e.max_att_err_rad
    );
    Ok(e.max_pos_err_m <= MAX_POS_ERR_M && e.max_att_err_rad <= MAX_ATT_ERR_RAD)
}

fn main() -> ExitCode {
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
