//! The oracle: a high-level PID on the true distance and bearing, showing the task is
//! feasible within the paper's command limits.

use serde::{Deserialize, Serialize};

use crate::env::StepInfo;
use crate::scenario::Scenario;

/// Gains of the oracle (chosen on the training scenario).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OracleGains {
    /// Forward speed per metre of distance error, 1/s.
    pub kp_rho: f64,
    /// Forward speed per metre per second of distance rate, dimensionless.
    pub kd_rho: f64,
    /// Yaw rate per radian of bearing, 1/s.
    pub kp_phi: f64,
}

impl Default for OracleGains {
    fn default() -> Self {
        Self {
            kp_rho: 1.2,
            kd_rho: 0.6,
            kp_phi: 1.5,
        }
    }
}

/// A PD on the true `rho` and P on the true `phi`, output as the normalised action.
#[derive(Debug, Clone)]
pub struct Oracle {
    /// Gains.
    pub gains: OracleGains,
    rho_d: f64,
    c_fb: f64,
    c_yaw: f64,
    dt: f64,
    prev_rho: Option<f64>,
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
        }
    }

    /// Forgets the derivative history (call at episode start).
    pub fn reset(&mut self) {
        self.prev_rho = None;
    }

    /// The normalised action `[V_fb / C_fb, V_yaw / C_yaw]` for the current state.
    pub fn act(&mut self, info: &StepInfo) -> [f32; 2] {
        let g = self.gains;
        let rate = self.prev_rho.map_or(0.0, |p| (info.rho - p) / self.dt);
        self.prev_rho = Some(info.rho);
        let v_fb = g.kp_rho * (info.rho - self.rho_d) + g.kd_rho * rate;
        let v_yaw = g.kp_phi * info.phi;
        [
            (v_fb / self.c_fb).clamp(-1.0, 1.0) as f32,
            (v_yaw / self.c_yaw).clamp(-1.0, 1.0) as f32,
        ]
    }
}
