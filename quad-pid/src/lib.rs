//! Will hold the reusable `Pid`, the `Controller` trait and the cascaded low-level controller
//! (altitude, horizontal velocity, attitude, body rates, mixer) that tracks the paper's
//! forward-speed and yaw-rate commands (Eq. 21) at 2 m altitude.
//!
//! This crate is a placeholder in the workspace: its issue fills it. Nothing is implemented yet.
