//! The target's polar coordinates in the body frame (Eq. 11) and the reward (Eq. 12).

use serde::{Deserialize, Serialize};

/// Coefficients of the reward (the paper's Table 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// Weight of the distance term, alpha_1.
    pub alpha1: f64,
    /// Weight of the angle term, alpha_2.
    pub alpha2: f64,
    /// Scale of the distance error, beta_1 (m).
    pub beta1: f64,
    /// Scale of the angle error, beta_2 (rad).
    pub beta2: f64,
    /// Desired distance rho_d, m.
    pub rho_d: f64,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            alpha1: 0.5,
            alpha2: 0.5,
            beta1: 0.5,
            beta2: 0.5,
            rho_d: 3.0,
        }
    }
}

/// Distance and bearing of the target in the horizontal body frame (Eq. 11): `dx_b` ahead,
/// `dy_b` to the left (FLU); `rho = sqrt(dx^2 + dy^2)`, `phi = atan2(dy, dx)` (positive to
/// the left). The paper's frame (y ahead, x left) gives the same values.
pub fn polar(dx_b: f64, dy_b: f64) -> (f64, f64) {
    (dx_b.hypot(dy_b), dy_b.atan2(dx_b))
}

/// Eq. 12: `alpha1 exp(-|rho - rho_d| / beta1) + alpha2 exp(-|phi| / beta2)`.
pub fn reward(c: &RewardConfig, rho: f64, phi: f64) -> f64 {
    c.alpha1 * (-((rho - c.rho_d) / c.beta1).abs()).exp()
        + c.alpha2 * (-(phi / c.beta2).abs()).exp()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reward_is_one_at_the_set_point_and_matches_hand_values() {
        let c = RewardConfig::default();
        assert!((reward(&c, 3.0, 0.0) - 1.0).abs() < 1e-12);
        // 0.5 e^{-1} + 0.5 e^{-0.4}
        let r = reward(&c, 3.5, -0.2);
        assert!((r - (0.5 * (-1.0f64).exp() + 0.5 * (-0.4f64).exp())).abs() < 1e-12);
    }

    #[test]
    fn polar_follows_the_flu_convention() {
        let (rho, phi) = polar(3.0, 0.0);
        assert!((rho - 3.0).abs() < 1e-12 && phi == 0.0);
        let (_, phi) = polar(1.0, 1.0);
        assert!((phi - std::f64::consts::FRAC_PI_4).abs() < 1e-12); // left is positive
    }
}
