//! The oracle: a high-level PID on the true distance and bearing, showing the task is
//! feasible within the paper's command limits.

use crate::env::StepInfo;
use crate::scenario::{OracleGains, Scenario};

/// A PID on the true `rho` (the paper's scenarios: PD) and P on the true `phi`, output as
/// the normalised action; with [`OracleGains::clear_radius`] set, it also backs away from
/// (or moves ahead of) a person other than the target who comes near.
#[derive(Debug, Clone)]
pub struct Oracle {
    /// Gains.
    pub gains: OracleGains,
    rho_d: f64,
    c_fb: f64,
    c_yaw: f64,
    dt: f64,
    prev_rho: Option<f64>,
    integral: f64,
}

impl Oracle {
    /// An oracle for a scenario's limits and set point.
    pub fn new(scenario: &Scenario, gains: OracleGains) -> Self {
        Self {
            gains,
            rho_d: scenario.reward.rho_d,
            c_fb: scenario.c_fb,
            c_yaw: scenario.c_yaw,
            dt: scenario.control_period,
            prev_rho: None,
            integral: 0.0,
        }
    }

    /// The oracle with the scenario's own gains (`[oracle]` in its file).
    pub fn for_scenario(scenario: &Scenario) -> Self {
        Self::new(scenario, scenario.oracle)
    }

    /// Forgets the derivative and integral history (call at episode start).
    pub fn reset(&mut self) {
        self.prev_rho = None;
        self.integral = 0.0;
    }

    /// The normalised action `[V_fb / C_fb, V_yaw / C_yaw]` for the current state.
    pub fn act(&mut self, info: &StepInfo) -> [f32; 2] {
        let g = self.gains;
        let rate = self.prev_rho.map_or(0.0, |p| (info.rho - p) / self.dt);
        self.prev_rho = Some(info.rho);
        let err = info.rho - self.rho_d;
        let mut v_fb = g.kp_rho * err + g.kd_rho * rate;
        if g.ki_rho > 0.0 {
            // Clamped so that the integral alone never asks for more than full speed.
            let lim = self.c_fb / g.ki_rho;
            self.integral = (self.integral + err * self.dt).clamp(-lim, lim);
            v_fb += g.ki_rho * self.integral;
        }
        // Clearance: a person inside `clear_radius` pushes the vehicle away along its
        // heading, in proportion to the intrusion (nothing when off or nobody is near).
        if let Some((d, bearing)) = info.nearest_other
            && d < g.clear_radius
        {
            v_fb -= g.k_clear * (g.clear_radius - d) * bearing.cos();
        }
        let v_yaw = g.kp_phi * info.phi;
        [
            (v_fb / self.c_fb).clamp(-1.0, 1.0) as f32,
            (v_yaw / self.c_yaw).clamp(-1.0, 1.0) as f32,
        ]
    }
}
