//! Vehicle parameters: mass, inertia, rotor geometry, motor and aerodynamic coefficients.
//!
//! Two presets ship with the crate, both taken from RotorPy 3.0.0 (which cites its sources):
//! [`QuadParams::crazyflie`] (Bitcraze Crazyflie 2.0, 30 g; Forster 2015 system
//! identification) and [`QuadParams::hummingbird`] (AscTec Hummingbird, 500 g, the larger
//! camera-carrying vehicle). Both are stored as TOML under `presets/` and can be loaded from
//! any TOML file ([`QuadParams::from_toml_str`]) or from RotorPy's parameter format
//! ([`QuadParams::from_rotorpy_json_str`]).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::math::{Mat3, Real, STANDARD_GRAVITY, Vec3};

/// One rotor: where it sits and which way its reaction torque acts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rotor {
    /// Hub position relative to the centre of mass, body frame FLU, metres.
    pub position: [Real; 3],
    /// Sign of the reaction (yaw) torque about body +z: `+1` means the rotor spins clockwise
    /// seen from above (its drag torque on the body is counter-clockwise, +z), `-1` the opposite.
    /// This is RotorPy's `rotor_directions` convention.
    pub direction: i8,
}

/// Physical parameters of a four-rotor vehicle with all thrust along body +z.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuadParams {
    /// Human-readable name of the vehicle.
    pub name: String,
    /// Where the numbers come from.
    #[serde(default)]
    pub source: String,
    /// Mass, kg.
    pub mass: Real,
    /// Moment of inertia about body x, kg m^2.
    pub ixx: Real,
    /// Moment of inertia about body y, kg m^2.
    pub iyy: Real,
    /// Moment of inertia about body z, kg m^2.
    pub izz: Real,
    /// Product of inertia xy, kg m^2.
    #[serde(default)]
    pub ixy: Real,
    /// Product of inertia xz, kg m^2.
    #[serde(default)]
    pub ixz: Real,
    /// Product of inertia yz, kg m^2.
    #[serde(default)]
    pub iyz: Real,
    /// The four rotors (RotorPy order: front-left, front-right, rear-right, rear-left in X).
    pub rotors: [Rotor; 4],
    /// Thrust coefficient k_eta: thrust = k_eta w^2, N/(rad/s)^2.
    pub k_eta: Real,
    /// Yaw-moment coefficient k_m: reaction torque = k_m w^2, N m/(rad/s)^2.
    pub k_m: Real,
    /// Motor time constant tau_m of the first-order lag dw/dt = (w_cmd - w)/tau_m, s.
    pub tau_m: Real,
    /// Lowest rotor speed, rad/s.
    pub rotor_speed_min: Real,
    /// Highest rotor speed, rad/s.
    pub rotor_speed_max: Real,
    /// Aerodynamic coefficients, used when the simulator's `aero` switch is on.
    #[serde(default)]
    pub aero: AeroParams,
    /// Gravitational acceleration, m/s^2.
    #[serde(default = "default_gravity")]
    pub gravity: Real,
}

fn default_gravity() -> Real {
    STANDARD_GRAVITY
}

/// Aerodynamic coefficients in RotorPy's model: parasitic drag of the frame and rotor drag
/// (H force) with induced inflow and translational lift at each hub.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AeroParams {
    /// Parasitic drag along body x, N/(m/s)^2.
    #[serde(default)]
    pub c_dx: Real,
    /// Parasitic drag along body y, N/(m/s)^2.
    #[serde(default)]
    pub c_dy: Real,
    /// Parasitic drag along body z, N/(m/s)^2.
    #[serde(default)]
    pub c_dz: Real,
    /// In-plane rotor drag coefficient, N/(rad/s * m/s).
    #[serde(default)]
    pub k_d: Real,
    /// Induced-inflow (axial) rotor drag coefficient, N/(rad/s * m/s).
    #[serde(default)]
    pub k_z: Real,
    /// Translational lift coefficient, N/(m/s)^2.
    #[serde(default)]
    pub k_h: Real,
}

const CRAZYFLIE_TOML: &str = include_str!("../presets/crazyflie.toml");
const HUMMINGBIRD_TOML: &str = include_str!("../presets/hummingbird.toml");

impl Default for QuadParams {
    /// The AscTec Hummingbird: the camera-carrying vehicle the tracking environment flies.
    fn default() -> Self {
        Self::hummingbird()
    }
}

impl QuadParams {
    /// Bitcraze Crazyflie 2.0 (30 g), RotorPy 3.0.0's `crazyflie_params`.
    pub fn crazyflie() -> Self {
        Self::from_toml_str(CRAZYFLIE_TOML).expect("the shipped Crazyflie preset is valid")
    }

    /// AscTec Hummingbird (500 g, 0.17 m arms), RotorPy 3.0.0's `hummingbird_params`.
    pub fn hummingbird() -> Self {
        Self::from_toml_str(HUMMINGBIRD_TOML).expect("the shipped Hummingbird preset is valid")
    }

    /// The names accepted by [`QuadParams::preset`].
    pub const PRESETS: [&'static str; 2] = ["crazyflie", "hummingbird"];

    /// A preset by name (`"crazyflie"` or `"hummingbird"`).
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "crazyflie" => Ok(Self::crazyflie()),
            "hummingbird" => Ok(Self::hummingbird()),
            other => Err(Error::InvalidParameter {
                name: "preset".into(),
                reason: format!("unknown preset `{other}`; known: {:?}", Self::PRESETS),
            }),
        }
    }

    /// Four rotors in the X layout at `arm_length` from the centre, RotorPy's order and spins.
    pub fn x_layout(arm_length: Real) -> [Rotor; 4] {
        let d = arm_length * std::f64::consts::FRAC_1_SQRT_2;
        [
            Rotor {
                position: [d, d, 0.0],
                direction: 1,
            },
            Rotor {
                position: [d, -d, 0.0],
                direction: -1,
            },
            Rotor {
                position: [-d, -d, 0.0],
                direction: 1,
            },
            Rotor {
                position: [-d, d, 0.0],
                direction: -1,
            },
        ]
    }

    /// Parses and validates parameters from TOML (unknown keys are rejected).
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let p: Self = toml::from_str(text).map_err(|e| Error::Parse {
            what: "quadrotor parameters (TOML)".into(),
            message: e.to_string(),
        })?;
        p.validate()?;
        Ok(p)
    }

    /// Serialises to TOML.
    pub fn to_toml_string(&self) -> Result<String> {
        toml::to_string_pretty(self).map_err(|e| Error::Parse {
            what: "quadrotor parameters (TOML)".into(),
            message: e.to_string(),
        })
    }

    /// Parses RotorPy's parameter dictionary as JSON (the format of
    /// `rotorpy_crazyflie_params.json`): `mass`, `Ixx`..`Ixz`, `rotor_pos.r1..r4`,
    /// `rotor_directions`, `k_eta`, `k_m`, `tau_m`, speed limits and the drag coefficients.
    /// Keys this model does not use (controller gains, `_notes`) are ignored.
    pub fn from_rotorpy_json_str(text: &str) -> Result<Self> {
        let r: RotorPyParams = serde_json::from_str(text).map_err(|e| Error::Parse {
            what: "RotorPy parameters (JSON)".into(),
            message: e.to_string(),
        })?;
        if r.num_rotors != 4 {
            return Err(Error::InvalidParameter {
                name: "num_rotors".into(),
                reason: format!("this model has four rotors, the file has {}", r.num_rotors),
            });
        }
        if r.k_flap != 0.0 {
            return Err(Error::InvalidParameter {
                name: "k_flap".into(),
                reason: "rotor flapping moments are not modelled; k_flap must be 0".into(),
            });
        }
        let pos = [
            r.rotor_pos.r1,
            r.rotor_pos.r2,
            r.rotor_pos.r3,
            r.rotor_pos.r4,
        ];
        let mut rotors = [Rotor {
            position: [0.0; 3],
            direction: 1,
        }; 4];
        for (i, rotor) in rotors.iter_mut().enumerate() {
            let dir = r.rotor_directions[i];
            if dir != 1.0 && dir != -1.0 {
                return Err(Error::InvalidParameter {
                    name: format!("rotor_directions[{i}]"),
                    reason: format!("must be +1 or -1, got {dir}"),
                });
            }
            *rotor = Rotor {
                position: pos[i],
                direction: if dir > 0.0 { 1 } else { -1 },
            };
        }
        let p = Self {
            name: r.name.unwrap_or_else(|| "rotorpy".into()),
            source: "RotorPy parameter file".into(),
            mass: r.mass,
            ixx: r.ixx,
            iyy: r.iyy,
            izz: r.izz,
            ixy: r.ixy,
            ixz: r.ixz,
            iyz: r.iyz,
            rotors,
            k_eta: r.k_eta,
            k_m: r.k_m,
            tau_m: r.tau_m,
            rotor_speed_min: r.rotor_speed_min,
            rotor_speed_max: r.rotor_speed_max,
            aero: AeroParams {
                c_dx: r.c_dx,
                c_dy: r.c_dy,
                c_dz: r.c_dz,
                k_d: r.k_d,
                k_z: r.k_z,
                k_h: r.k_h,
            },
            gravity: STANDARD_GRAVITY,
        };
        p.validate()?;
        Ok(p)
    }

    /// Reads a parameter file: RotorPy JSON when the extension is `.json`, TOML otherwise.
    pub fn from_path(path: impl AsRef<std::path::Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let parsed = if path.extension().is_some_and(|e| e == "json") {
            Self::from_rotorpy_json_str(&text)
        } else {
            Self::from_toml_str(&text)
        };
        parsed.map_err(|e| match e {
            Error::Parse { message, .. } => Error::Parse {
                what: path.display().to_string(),
                message,
            },
            other => other,
        })
    }

    /// The inertia tensor, kg m^2.
    pub fn inertia(&self) -> Mat3 {
        Mat3::new(
            self.ixx, self.ixy, self.ixz, self.ixy, self.iyy, self.iyz, self.ixz, self.iyz,
            self.izz,
        )
    }

    /// Rotor hub positions as vectors, body frame, metres.
    pub fn rotor_positions(&self) -> [Vec3; 4] {
        self.rotors
            .map(|r| Vec3::new(r.position[0], r.position[1], r.position[2]))
    }

    /// The rotor speed at which the four rotors together carry the weight, rad/s.
    pub fn hover_rotor_speed(&self) -> Real {
        (self.mass * self.gravity / (4.0 * self.k_eta)).sqrt()
    }

    /// Thrust-to-weight ratio at full rotor speed.
    pub fn thrust_to_weight(&self) -> Real {
        4.0 * self.k_eta * self.rotor_speed_max.powi(2) / (self.mass * self.gravity)
    }

    /// Checks every parameter; called by every constructor and loader.
    pub fn validate(&self) -> Result<()> {
        fn bad(name: &str, reason: impl Into<String>) -> Error {
            Error::InvalidParameter {
                name: name.into(),
                reason: reason.into(),
            }
        }
        let positive = [
            ("mass", self.mass),
            ("k_eta", self.k_eta),
            ("tau_m", self.tau_m),
            ("gravity", self.gravity),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(name, format!("must be finite and positive, got {v}")));
            }
        }
        let non_negative = [
            ("k_m", self.k_m),
            ("rotor_speed_min", self.rotor_speed_min),
            ("aero.c_dx", self.aero.c_dx),
            ("aero.c_dy", self.aero.c_dy),
            ("aero.c_dz", self.aero.c_dz),
            ("aero.k_d", self.aero.k_d),
            ("aero.k_z", self.aero.k_z),
            ("aero.k_h", self.aero.k_h),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(
                    name,
                    format!("must be finite and non-negative, got {v}"),
                ));
            }
        }
        if !(self.rotor_speed_max.is_finite() && self.rotor_speed_max > self.rotor_speed_min) {
            return Err(bad(
                "rotor_speed_max",
                format!(
                    "must be finite and above rotor_speed_min ({}), got {}",
                    self.rotor_speed_min, self.rotor_speed_max
                ),
            ));
        }
        let inertia = self.inertia();
        if inertia.iter().any(|v| !v.is_finite()) {
            return Err(bad("inertia", "entries must be finite"));
        }
        // The tensor must be positive definite (Cholesky succeeds). The triangle inequality of
        // the principal moments is not enforced: RotorPy's published Crazyflie set violates it
        // by 1% (Izz = 2.89e-5 > Ixx + Iyy = 2.86e-5).
        if inertia.cholesky().is_none() {
            return Err(bad(
                "inertia",
                "tensor must be positive definite (it is singular or indefinite)",
            ));
        }
        for (i, r) in self.rotors.iter().enumerate() {
            if r.position.iter().any(|v| !v.is_finite()) {
                return Err(bad(&format!("rotors[{i}].position"), "must be finite"));
            }
            if r.direction != 1 && r.direction != -1 {
                return Err(bad(
                    &format!("rotors[{i}].direction"),
                    format!("must be +1 or -1, got {}", r.direction),
                ));
            }
        }
        if self.thrust_to_weight() <= 1.0 {
            return Err(bad(
                "rotor_speed_max",
                format!(
                    "the vehicle cannot lift itself (thrust/weight {:.3})",
                    self.thrust_to_weight()
                ),
            ));
        }
        Ok(())
    }
}

/// RotorPy's parameter dictionary, as serialised to JSON.
#[derive(Deserialize)]
struct RotorPyParams {
    #[serde(default)]
    name: Option<String>,
    mass: Real,
    #[serde(rename = "Ixx")]
    ixx: Real,
    #[serde(rename = "Iyy")]
    iyy: Real,
    #[serde(rename = "Izz")]
    izz: Real,
    #[serde(rename = "Ixy", default)]
    ixy: Real,
    #[serde(rename = "Ixz", default)]
    ixz: Real,
    #[serde(rename = "Iyz", default)]
    iyz: Real,
    num_rotors: usize,
    rotor_pos: RotorPyPositions,
    rotor_directions: [Real; 4],
    #[serde(rename = "c_Dx", default)]
    c_dx: Real,
    #[serde(rename = "c_Dy", default)]
    c_dy: Real,
    #[serde(rename = "c_Dz", default)]
    c_dz: Real,
    k_eta: Real,
    k_m: Real,
    #[serde(default)]
    k_d: Real,
    #[serde(default)]
    k_z: Real,
    #[serde(default)]
    k_h: Real,
    #[serde(default)]
    k_flap: Real,
    tau_m: Real,
    rotor_speed_min: Real,
    rotor_speed_max: Real,
}

#[derive(Deserialize)]
struct RotorPyPositions {
    r1: [Real; 3],
    r2: [Real; 3],
    r3: [Real; 3],
    r4: [Real; 3],
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_roundtrip_through_toml() {
        for name in QuadParams::PRESETS {
            let p = QuadParams::preset(name).unwrap();
            let text = p.to_toml_string().unwrap();
            assert_eq!(QuadParams::from_toml_str(&text).unwrap(), p);
        }
    }

    #[test]
    fn crazyflie_hover_speed_matches_rotorpy() {
        // RotorPy's notes give 1788.5505426121624 rad/s.
        let w = QuadParams::crazyflie().hover_rotor_speed();
        assert!((w - 1788.5505426121624).abs() < 1e-9, "{w}");
    }

    #[test]
    fn invalid_parameters_are_typed_errors() {
        let mut p = QuadParams::crazyflie();
        p.mass = -1.0;
        assert!(
            matches!(p.validate(), Err(Error::InvalidParameter { name, .. }) if name == "mass")
        );
        let mut p = QuadParams::crazyflie();
        p.ixx = 0.0;
        p.ixy = 0.0;
        assert!(
            matches!(p.validate(), Err(Error::InvalidParameter { name, .. }) if name == "inertia")
        );
        let mut p = QuadParams::crazyflie();
        p.ixy = 1.0; // makes the tensor indefinite
        assert!(
            matches!(p.validate(), Err(Error::InvalidParameter { name, .. }) if name == "inertia")
        );
        let mut p = QuadParams::crazyflie();
        p.rotor_speed_max = p.rotor_speed_min;
        assert!(
            matches!(p.validate(), Err(Error::InvalidParameter { name, .. }) if name == "rotor_speed_max")
        );
        let mut p = QuadParams::crazyflie();
        p.rotors[2].direction = 0;
        assert!(p.validate().is_err());
        let mut p = QuadParams::crazyflie();
        p.tau_m = f64::NAN;
        assert!(p.validate().is_err());
    }

    #[test]
    fn unknown_toml_keys_are_rejected() {
        let mut text = QuadParams::crazyflie().to_toml_string().unwrap();
        text.insert_str(0, "masss = 1.0\n");
        assert!(matches!(
            QuadParams::from_toml_str(&text),
            Err(Error::Parse { .. })
        ));
    }

    #[test]
    fn rotorpy_json_matches_the_shipped_preset() {
        let json = r#"{"mass": 0.03, "Ixx": 1.43e-05, "Iyy": 1.43e-05, "Izz": 2.89e-05,
            "Ixy": 0.0, "Iyz": 0.0, "Ixz": 0.0, "num_rotors": 4,
            "rotor_pos": {"r1": [0.030405591590739998, 0.030405591590739998, 0.0],
                          "r2": [0.030405591590739998, -0.030405591590739998, 0.0],
                          "r3": [-0.030405591590739998, -0.030405591590739998, 0.0],
                          "r4": [-0.030405591590739998, 0.030405591590739998, 0.0]},
            "rotor_directions": [1, -1, 1, -1], "c_Dx": 0.0, "c_Dy": 0.0, "c_Dz": 0.0,
            "k_eta": 2.3e-08, "k_m": 7.8e-10, "k_d": 1.02506e-06, "k_z": 7.553e-07, "k_h": 0.0,
            "k_flap": 0.0, "tau_m": 0.072, "rotor_speed_min": 0, "rotor_speed_max": 2500,
            "k_w": 200, "_notes": {}}"#;
        let p = QuadParams::from_rotorpy_json_str(json).unwrap();
        let c = QuadParams::crazyflie();
        assert_eq!(p.mass, c.mass);
        assert_eq!(p.rotors, c.rotors);
        assert_eq!(p.aero, c.aero);
        assert_eq!((p.k_eta, p.k_m, p.tau_m), (c.k_eta, c.k_m, c.tau_m));
    }
}
