//! A closed loop of the cascaded controller on `quad-dynamics`, shared by the tests.
#![allow(dead_code)]

use quad_dynamics::prelude::*;
use quad_pid::{CascadedController, Controller, Setpoint, StateEstimate};

/// Control (and physics) step, s.
pub const DT: f64 = 0.002;

/// One sample of a closed-loop run.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    pub t: f64,
    pub altitude: f64,
    pub forward_speed: f64,
    pub yaw_rate: f64,
    pub crashed: bool,
}

/// A vehicle with its controller, hovering at 2 m.
pub struct Loop {
    pub quad: Quadrotor,
    pub ctrl: CascadedController,
    pub t: f64,
}

impl Loop {
    pub fn new(params: &QuadParams) -> Self {
        Self::with_true_params(params, params)
    }

    /// The controller is built for `nominal`, the vehicle flies `truth` (model mismatch).
    pub fn with_true_params(nominal: &QuadParams, truth: &QuadParams) -> Self {
        let quad = Quadrotor::hovering(truth.clone(), Vec3::new(0.0, 0.0, 2.0)).unwrap();
        Self {
            quad,
            ctrl: CascadedController::new(nominal).unwrap(),
            t: 0.0,
        }
    }

    /// Runs for `duration` seconds with `estimate` filling the controller's input.
    pub fn run_with(
        &mut self,
        sp: &Setpoint,
        duration: f64,
        mut estimate: impl FnMut(&Quadrotor) -> StateEstimate,
    ) -> Vec<Sample> {
        let n = (duration / DT).round() as usize;
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            let est = estimate(&self.quad);
            let cmd = self.ctrl.update(&est, sp, DT).unwrap();
            let r = self.quad.step(&cmd, DT).unwrap();
            self.t += DT;
            let s = self.quad.state();
            let yaw_rate = (s.attitude * s.body_rates).z;
            let fwd = s.attitude * Vec3::x();
            let heading = Vec3::new(fwd.x, fwd.y, 0.0).normalize();
            out.push(Sample {
                t: self.t,
                altitude: s.position.z,
                forward_speed: s.velocity.dot(&heading),
                yaw_rate,
                crashed: r.crashed,
            });
        }
        out
    }

    /// Runs with the true state as the estimate.
    pub fn run(&mut self, sp: &Setpoint, duration: f64) -> Vec<Sample> {
        self.run_with(sp, duration, |q| StateEstimate::from_state(q.state()))
    }
}
