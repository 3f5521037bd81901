//! Control allocation: collective thrust and body torques to rotor speeds, with a priority
//! on saturation (thrust, then roll and pitch, then yaw).

use quad_dynamics::math::{Real, Vec3};
use quad_dynamics::{MotorCommand, QuadParams};

/// A wrench request: collective thrust along body z and body torques.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench {
    /// Collective thrust, N.
    pub thrust: Real,
    /// Body torques (roll, pitch, yaw), N m.
    pub torque: Vec3,
}

/// Maps a [`Wrench`] to rotor speeds through the inverse of the allocation matrix.
#[derive(Debug, Clone)]
pub struct Mixer {
    /// Column j: rotor thrusts (N) per unit of [thrust, tx, ty, tz].
    inv: [[Real; 4]; 4],
    inv_k_eta: Real,
    f_min: Real,
    f_max: Real,
}

fn inverse4(m: [[Real; 4]; 4]) -> Option<[[Real; 4]; 4]> {
    // Gauss-Jordan with partial pivoting.
    let mut a = m;
    let mut inv = [[0.0; 4]; 4];
    for (i, row) in inv.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for col in 0..4 {
        let pivot = (col..4).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))?;
        if a[pivot][col].abs() < 1e-15 {
            return None;
        }
        a.swap(col, pivot);
        inv.swap(col, pivot);
        let p = a[col][col];
        for j in 0..4 {
            a[col][j] /= p;
            inv[col][j] /= p;
        }
        for r in 0..4 {
            if r != col {
                let f = a[r][col];
                for j in 0..4 {
                    a[r][j] -= f * a[col][j];
                    inv[r][j] -= f * inv[col][j];
                }
            }
        }
    }
    Some(inv)
}

/// The largest `s` in `[0, 1]` with `lo <= a + s b <= hi` for every rotor (0 if none).
fn max_scale(a: &[Real; 4], b: &[Real; 4], lo: Real, hi: Real) -> Real {
    let mut s: Real = 1.0;
    for i in 0..4 {
        if b[i] > 0.0 {
            s = s.min((hi - a[i]) / b[i]);
        } else if b[i] < 0.0 {
            s = s.min((lo - a[i]) / b[i]);
        }
    }
    s.max(0.0)
}

impl Mixer {
    /// The mixer of a vehicle (rotor positions, spins, thrust and torque coefficients).
    pub fn new(params: &QuadParams) -> Result<Self, crate::Error> {
        let pos = params.rotor_positions();
        let kappa = params.k_m / params.k_eta;
        let mut a = [[0.0; 4]; 4];
        for i in 0..4 {
            a[0][i] = 1.0;
            a[1][i] = pos[i].y;
            a[2][i] = -pos[i].x;
            a[3][i] = Real::from(params.rotors[i].direction) * kappa;
        }
        let inv = inverse4(a).ok_or_else(|| crate::Error::InvalidGain {
            name: "mixer".into(),
            reason: "the rotor layout cannot produce independent roll, pitch and yaw torques"
                .into(),
        })?;
        Ok(Self {
            inv,
            inv_k_eta: 1.0 / params.k_eta,
            f_min: params.k_eta * params.rotor_speed_min.powi(2),
            f_max: params.k_eta * params.rotor_speed_max.powi(2),
        })
    }

    fn column(&self, j: usize, v: Real) -> [Real; 4] {
        [
            self.inv[0][j] * v,
            self.inv[1][j] * v,
            self.inv[2][j] * v,
            self.inv[3][j] * v,
        ]
    }

    /// Rotor thrusts (N) for a wrench. On saturation the collective thrust is kept (within
    /// what four rotors can give), then roll and pitch torques are scaled down together,
    /// then the yaw torque: yaw authority is given up first.
    #[inline(always)]
    pub fn thrusts(&self, w: &Wrench) -> [Real; 4] {
        let (lo, hi) = (self.f_min, self.f_max);
        let u = [w.thrust, w.torque.x, w.torque.y, w.torque.z];
        let mut all = [0.0; 4];
        for (i, row) in self.inv.iter().enumerate() {
            all[i] = row[0] * u[0] + row[1] * u[1] + row[2] * u[2] + row[3] * u[3];
        }
        if all.iter().all(|f| (lo..=hi).contains(f)) {
            // Nothing saturates: the exact allocation.
            return all;
        }
        let t = w.thrust.clamp(4.0 * lo, 4.0 * hi);
        let ft = self.column(0, t);
        let rx = self.column(1, w.torque.x);
        let ry = self.column(2, w.torque.y);
        let rz = self.column(3, w.torque.z);
        let mut rp = [0.0; 4];
        for i in 0..4 {
            rp[i] = rx[i] + ry[i];
        }
        let s_rp = max_scale(&ft, &rp, lo, hi);
        let mut f = [0.0; 4];
        for i in 0..4 {
            f[i] = ft[i] + s_rp * rp[i];
        }
        let s_y = max_scale(&f, &rz, lo, hi);
        for i in 0..4 {
            f[i] = (f[i] + s_y * rz[i]).clamp(lo, hi);
        }
        f
    }

    /// Rotor-speed command for a wrench (see [`Mixer::thrusts`] for the saturation policy).
    #[inline(always)]
    pub fn mix(&self, w: &Wrench) -> MotorCommand {
        let f = self.thrusts(w);
        MotorCommand::new(f.map(|fi| (fi * self.inv_k_eta).sqrt()))
    }

    /// The wrench that rotor thrusts `f` produce (the forward allocation).
    pub fn wrench_of(params: &QuadParams, f: &[Real; 4]) -> Wrench {
        let pos = params.rotor_positions();
        let kappa = params.k_m / params.k_eta;
        let mut w = Wrench {
            thrust: 0.0,
            torque: Vec3::zeros(),
        };
        for i in 0..4 {
            w.thrust += f[i];
            w.torque.x += pos[i].y * f[i];
            w.torque.y -= pos[i].x * f[i];
            w.torque.z += Real::from(params.rotors[i].direction) * kappa * f[i];
        }
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unsaturated_wrench_round_trips() {
        let p = QuadParams::hummingbird();
        let m = Mixer::new(&p).unwrap();
        let w = Wrench {
            thrust: 5.0,
            torque: Vec3::new(0.05, -0.03, 0.01),
        };
        let back = Mixer::wrench_of(&p, &m.thrusts(&w));
        assert!((back.thrust - w.thrust).abs() < 1e-12);
        assert!((back.torque - w.torque).norm() < 1e-12);
    }

    #[test]
    fn saturation_gives_up_yaw_first() {
        let p = QuadParams::hummingbird();
        let m = Mixer::new(&p).unwrap();
        // A near-hover thrust with a huge yaw request: thrust and roll/pitch survive.
        let w = Wrench {
            thrust: 5.0,
            torque: Vec3::new(0.05, 0.0, 10.0),
        };
        let back = Mixer::wrench_of(&p, &m.thrusts(&w));
        assert!((back.thrust - 5.0).abs() < 1e-9);
        assert!((back.torque.x - 0.05).abs() < 1e-9);
        assert!(back.torque.z > 0.0 && back.torque.z < 10.0);
        // Too much roll as well: roll is scaled, thrust kept.
        let w = Wrench {
            thrust: 5.0,
            torque: Vec3::new(100.0, 0.0, 1.0),
        };
        let back = Mixer::wrench_of(&p, &m.thrusts(&w));
        assert!((back.thrust - 5.0).abs() < 1e-9);
        assert!(back.torque.x > 0.0);
        for f in m.thrusts(&w) {
            assert!(f >= 0.0 && f <= p.k_eta * p.rotor_speed_max.powi(2) + 1e-12);
        }
    }
}
