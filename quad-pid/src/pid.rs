//! A reusable single-axis PID.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// How the integrator is kept from winding up while the output saturates.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", from = "AntiWindupRepr")]
pub enum AntiWindup {
    /// No protection beyond the integral limit.
    None,
    /// Conditional integration: the integrator stops while the output is saturated and the
    /// error would drive it further into saturation.
    #[default]
    Clamping,
    /// Back-calculation: the integrator is bled by `gain * (u_saturated - u_unsaturated)`
    /// per second (`gain` in 1/s; about `1 / sqrt(Ti Td)` or `ki / kp` is the usual choice).
    BackCalculation {
        /// Tracking gain, 1/s.
        gain: f64,
    },
}

/// What a config file holds: empty struct variants, because serde ignores unknown keys
/// beside the tag of an internally tagged unit variant.
#[derive(Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
enum AntiWindupRepr {
    None {},
    Clamping {},
    BackCalculation { gain: f64 },
}

impl From<AntiWindupRepr> for AntiWindup {
    fn from(r: AntiWindupRepr) -> Self {
        match r {
            AntiWindupRepr::None {} => AntiWindup::None,
            AntiWindupRepr::Clamping {} => AntiWindup::Clamping,
            AntiWindupRepr::BackCalculation { gain } => AntiWindup::BackCalculation { gain },
        }
    }
}

/// Gains and limits of a [`Pid`]. Units: `kp` in output units per error unit, `ki` per error
/// unit-second, `kd` per error unit per second, `kff` per feed-forward unit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PidGains {
    /// Proportional gain.
    pub kp: f64,
    /// Integral gain.
    pub ki: f64,
    /// Derivative gain (acting on the measurement, not the error: no kick on setpoint steps).
    pub kd: f64,
    /// Feed-forward gain applied to the feed-forward input of [`Pid::update`].
    pub kff: f64,
    /// Time constant of the first-order low-pass filter on the derivative, s (0: unfiltered).
    pub derivative_tau: f64,
    /// Lower output limit.
    pub output_min: f64,
    /// Upper output limit.
    pub output_max: f64,
    /// Bound on the magnitude of the integral term, output units.
    pub integral_limit: f64,
    /// Anti-windup scheme.
    pub anti_windup: AntiWindup,
}

impl Default for PidGains {
    fn default() -> Self {
        Self {
            kp: 1.0,
            ki: 0.0,
            kd: 0.0,
            kff: 0.0,
            derivative_tau: 0.0,
            output_min: f64::NEG_INFINITY,
            output_max: f64::INFINITY,
            integral_limit: f64::INFINITY,
            anti_windup: AntiWindup::Clamping,
        }
    }
}

impl PidGains {
    /// A proportional-integral controller with symmetric output limits `+-limit`.
    pub fn pi(kp: f64, ki: f64, limit: f64) -> Self {
        Self {
            kp,
            ki,
            output_min: -limit,
            output_max: limit,
            integral_limit: limit,
            ..Self::default()
        }
    }

    /// Checks the gains: all finite and non-negative (limits may be infinite), `min < max`.
    pub fn validate(&self, name: &str) -> Result<()> {
        let bad = |reason: String| Error::InvalidGain {
            name: name.to_string(),
            reason,
        };
        for (field, v) in [
            ("kp", self.kp),
            ("ki", self.ki),
            ("kd", self.kd),
            ("derivative_tau", self.derivative_tau),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(format!(
                    "{field} must be finite and non-negative, got {v}"
                )));
            }
        }
        if !self.kff.is_finite() {
            return Err(bad(format!("kff must be finite, got {}", self.kff)));
        }
        if self.output_min.is_nan()
            || self.output_max.is_nan()
            || self.output_min >= self.output_max
        {
            return Err(bad(format!(
                "need output_min < output_max, got {} and {}",
                self.output_min, self.output_max
            )));
        }
        if self.integral_limit.is_nan() || self.integral_limit < 0.0 {
            return Err(bad(format!(
                "integral_limit must be non-negative, got {}",
                self.integral_limit
            )));
        }
        if let AntiWindup::BackCalculation { gain } = self.anti_windup
            && !(gain.is_finite() && gain >= 0.0)
        {
            return Err(bad(format!(
                "back-calculation gain must be finite and non-negative, got {gain}"
            )));
        }
        Ok(())
    }
}

/// A PID with output limits, anti-windup, a filtered derivative on the measurement and a
/// feed-forward input.
#[derive(Debug, Clone, PartialEq)]
pub struct Pid {
    /// Gains and limits (may be changed between updates).
    pub gains: PidGains,
    integral: f64,
    prev_measurement: Option<f64>,
    derivative: f64,
}

impl Pid {
    /// A PID with validated gains.
    pub fn new(gains: PidGains) -> Result<Self> {
        gains.validate("pid")?;
        Ok(Self::new_unchecked(gains))
    }

    pub(crate) fn new_unchecked(gains: PidGains) -> Self {
        Self {
            gains,
            integral: 0.0,
            prev_measurement: None,
            derivative: 0.0,
        }
    }

    /// The integral term, output units.
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// Presets the integral term (for bumpless transfer or a known trim), clamped to the limit.
    pub fn set_integral(&mut self, value: f64) {
        let l = self.gains.integral_limit;
        self.integral = value.clamp(-l, l);
    }

    /// The filtered derivative of the measurement, measurement units per second (tracked
    /// only while `kd > 0`; 0 otherwise).
    pub fn derivative(&self) -> f64 {
        self.derivative
    }

    /// Forgets the integral and the derivative history.
    pub fn reset(&mut self) {
        self.integral = 0.0;
        self.prev_measurement = None;
        self.derivative = 0.0;
    }

    /// One update: `u = kp e + I + kd d + kff ff`, clamped to the output limits, where
    /// `e = setpoint - measurement` and `d = -d(measurement)/dt` low-pass filtered.
    /// `dt` must be positive (callers validate it once per control step).
    #[inline(always)]
    pub fn update(&mut self, setpoint: f64, measurement: f64, dt: f64, feedforward: f64) -> f64 {
        let g = &self.gains;
        let error = setpoint - measurement;
        // The derivative is only tracked when it is used (kd > 0).
        if let (Some(prev), true) = (self.prev_measurement, g.kd > 0.0) {
            let raw = (measurement - prev) / dt;
            self.derivative = if g.derivative_tau > 0.0 {
                self.derivative + dt / (g.derivative_tau + dt) * (raw - self.derivative)
            } else {
                raw
            };
        }
        self.prev_measurement = Some(measurement);
        let unsat_wo_i = g.kp * error - g.kd * self.derivative + g.kff * feedforward;
        let lim = g.integral_limit;
        let candidate = (self.integral + g.ki * error * dt).clamp(-lim, lim);
        let u_candidate = unsat_wo_i + candidate;
        let u = u_candidate.clamp(g.output_min, g.output_max);
        match g.anti_windup {
            AntiWindup::None => self.integral = candidate,
            AntiWindup::Clamping => {
                // Integrate unless saturated with the error pushing further out.
                let pushing_out = (u_candidate > g.output_max && error > 0.0)
                    || (u_candidate < g.output_min && error < 0.0);
                if !pushing_out {
                    self.integral = candidate;
                }
            }
            AntiWindup::BackCalculation { gain } => {
                self.integral = (candidate + gain * (u - u_candidate) * dt).clamp(-lim, lim);
            }
        }
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn proportional_only() {
        let mut pid = Pid::new(PidGains {
            kp: 2.0,
            ..PidGains::default()
        })
        .unwrap();
        assert_eq!(pid.update(1.0, 0.25, 0.01, 0.0), 1.5);
    }

    #[test]
    fn integral_accumulates_error_times_dt() {
        let mut pid = Pid::new(PidGains {
            kp: 0.0,
            ki: 3.0,
            ..PidGains::default()
        })
        .unwrap();
        for _ in 0..10 {
            pid.update(1.0, 0.0, 0.1, 0.0);
        }
        assert!((pid.integral() - 3.0).abs() < 1e-12);
    }

    #[test]
    fn derivative_acts_on_the_measurement_without_kick() {
        let mut pid = Pid::new(PidGains {
            kp: 0.0,
            kd: 1.0,
            ..PidGains::default()
        })
        .unwrap();
        pid.update(0.0, 0.0, 0.1, 0.0);
        // A setpoint step gives no derivative kick.
        assert_eq!(pid.update(10.0, 0.0, 0.1, 0.0), 0.0);
        // A measurement rising at 2 units/s gives -2.
        assert!((pid.update(10.0, 0.2, 0.1, 0.0) + 2.0).abs() < 1e-12);
    }

    #[test]
    fn derivative_filter_is_first_order() {
        let mut pid = Pid::new(PidGains {
            kp: 0.0,
            kd: 1.0,
            derivative_tau: 0.1,
            ..PidGains::default()
        })
        .unwrap();
        pid.update(0.0, 0.0, 0.1, 0.0);
        // Raw derivative 1.0, filter factor dt/(tau+dt) = 0.5.
        assert!((pid.update(0.0, 0.1, 0.1, 0.0) + 0.5).abs() < 1e-12);
        assert!((pid.update(0.0, 0.2, 0.1, 0.0) + 0.75).abs() < 1e-12);
    }

    #[test]
    fn feed_forward_and_limits() {
        let mut pid = Pid::new(PidGains {
            kp: 1.0,
            kff: 2.0,
            output_min: -1.0,
            output_max: 1.5,
            ..PidGains::default()
        })
        .unwrap();
        assert_eq!(pid.update(0.0, 0.0, 0.1, 0.5), 1.0);
        assert_eq!(pid.update(0.0, 0.0, 0.1, 5.0), 1.5);
        assert_eq!(pid.update(0.0, 10.0, 0.1, 0.0), -1.0);
    }

    #[test]
    fn clamping_stops_windup() {
        let gains = PidGains {
            kp: 1.0,
            ki: 1.0,
            output_min: -1.0,
            output_max: 1.0,
            ..PidGains::default()
        };
        let mut pid = Pid::new(gains).unwrap();
        for _ in 0..1000 {
            pid.update(100.0, 0.0, 0.01, 0.0);
        }
        // kp e alone saturates: the integrator never started.
        assert_eq!(pid.integral(), 0.0);
        let mut free = Pid::new(PidGains {
            anti_windup: AntiWindup::None,
            ..gains
        })
        .unwrap();
        for _ in 0..1000 {
            free.update(100.0, 0.0, 0.01, 0.0);
        }
        assert!(free.integral() > 999.0);
    }

    #[test]
    fn back_calculation_bleeds_the_integrator() {
        let gains = PidGains {
            kp: 0.5,
            ki: 2.0,
            output_min: -1.0,
            output_max: 1.0,
            anti_windup: AntiWindup::BackCalculation { gain: 5.0 },
            ..PidGains::default()
        };
        let mut pid = Pid::new(gains).unwrap();
        for _ in 0..2000 {
            pid.update(1.0, 0.0, 0.01, 0.0);
        }
        // Fixed point of I <- I + ki e dt + kb dt (u_max - kp e - I - ki e dt) with e = 1:
        // I = u_max - kp + ki/kb - ki dt = 1 - 0.5 + 0.4 - 0.02 = 0.88 (0.9 as dt -> 0).
        assert!((pid.integral() - 0.88).abs() < 1e-6, "{}", pid.integral());
    }

    #[test]
    fn reset_forgets_history_and_bad_gains_are_rejected() {
        let mut pid = Pid::new(PidGains {
            ki: 1.0,
            kd: 1.0,
            ..PidGains::default()
        })
        .unwrap();
        pid.update(1.0, 0.0, 0.1, 0.0);
        pid.update(1.0, 0.5, 0.1, 0.0);
        pid.reset();
        assert_eq!(pid, Pid::new(pid.gains).unwrap());
        assert!(
            Pid::new(PidGains {
                kp: -1.0,
                ..PidGains::default()
            })
            .is_err()
        );
        assert!(
            Pid::new(PidGains {
                ki: f64::NAN,
                ..PidGains::default()
            })
            .is_err()
        );
        assert!(
            Pid::new(PidGains {
                output_min: 1.0,
                output_max: 1.0,
                ..PidGains::default()
            })
            .is_err()
        );
    }
}

#[cfg(test)]
mod config_tests {
    use super::*;

    #[test]
    fn anti_windup_parses_and_rejects_unknown_keys_beside_every_tag() {
        let ok = |t: &str| toml::from_str::<AntiWindup>(t).unwrap();
        assert_eq!(ok("kind = \"none\""), AntiWindup::None);
        assert_eq!(ok("kind = \"clamping\""), AntiWindup::Clamping);
        assert_eq!(
            ok("kind = \"back_calculation\"\ngain = 2.0"),
            AntiWindup::BackCalculation { gain: 2.0 }
        );
        for t in [
            "kind = \"none\"\ngain = 1.0",
            "kind = \"clamping\"\nlimit = 1.0",
            "kind = \"back_calculation\"\ngain = 2.0\nextra = 1",
        ] {
            assert!(toml::from_str::<AntiWindup>(t).is_err(), "{t}");
        }
        // Serialising and parsing again gives the same value.
        for a in [
            AntiWindup::None,
            AntiWindup::Clamping,
            AntiWindup::BackCalculation { gain: 0.5 },
        ] {
            let text = toml::to_string(&a).unwrap();
            assert_eq!(toml::from_str::<AntiWindup>(&text).unwrap(), a);
        }
    }
}
