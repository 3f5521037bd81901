//! [`Adam`] with its moments in view (so that checkpoints hold them and a resumed run is
//! exact), and global gradient-norm clipping (candle has none).

use std::collections::{BTreeMap, HashMap};

use candle_core::backprop::GradStore;
use candle_core::{Tensor, Var};

use crate::error::{Error, Result};

/// Adam (Kingma and Ba 2015) without weight decay.
#[derive(Debug)]
pub struct Adam {
    /// Step size.
    pub lr: f64,
    /// First-moment decay: 0.9.
    pub beta1: f64,
    /// Second-moment decay: 0.999.
    pub beta2: f64,
    /// Denominator guard.
    pub eps: f64,
    /// Steps taken.
    pub step: u64,
    vars: Vec<(String, Var)>,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
}

impl Adam {
    /// Adam over named variables, moments zero.
    pub fn new(vars: &[(String, Var)], lr: f64, eps: f64) -> Result<Self> {
        let m = vars
            .iter()
            .map(|(_, v)| v.as_tensor().zeros_like())
            .collect::<candle_core::Result<Vec<_>>>()?;
        Ok(Self {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps,
            step: 0,
            vars: vars.to_vec(),
            v: m.clone(),
            m,
        })
    }

    /// One update with the gradients in `grads` (variables without one are left alone).
    pub fn step(&mut self, grads: &GradStore) -> Result<()> {
        self.step += 1;
        let t = self.step as i32;
        let (b1, b2) = (self.beta1, self.beta2);
        let c1 = 1.0 / (1.0 - b1.powi(t));
        let c2 = 1.0 / (1.0 - b2.powi(t));
        for (i, (_, var)) in self.vars.iter().enumerate() {
            let Some(g) = grads.get(var.as_tensor()) else {
                continue;
            };
            let m = ((&self.m[i] * b1)? + (g * (1.0 - b1))?)?;
            let v = ((&self.v[i] * b2)? + (g.sqr()? * (1.0 - b2))?)?;
            let upd = ((&m * c1)? / ((&v * c2)?.sqrt()? + self.eps)?)?;
            var.set(&(var.as_tensor() - (upd * self.lr)?)?)?;
            self.m[i] = m;
            self.v[i] = v;
        }
        Ok(())
    }

    /// The moments as named tensors (`optim.m.<name>`, `optim.v.<name>`).
    pub fn state_tensors(&self) -> BTreeMap<String, Tensor> {
        let mut out = BTreeMap::new();
        for (i, (name, _)) in self.vars.iter().enumerate() {
            out.insert(format!("optim.m.{name}"), self.m[i].clone());
            out.insert(format!("optim.v.{name}"), self.v[i].clone());
        }
        out
    }

    /// Restores the moments written by [`Adam::state_tensors`] and the step count.
    pub fn load_state(&mut self, tensors: &HashMap<String, Tensor>, step: u64) -> Result<()> {
        for (i, (name, var)) in self.vars.iter().enumerate() {
            for (kind, slot) in [("m", &mut self.m[i]), ("v", &mut self.v[i])] {
                let key = format!("optim.{kind}.{name}");
                let t = tensors
                    .get(&key)
                    .ok_or_else(|| Error::Checkpoint(format!("missing optimiser tensor {key}")))?;
                if t.dims() != var.dims() {
                    return Err(Error::Checkpoint(format!(
                        "optimiser tensor {key} misshapen"
                    )));
                }
                *slot = t.to_device(var.device())?;
            }
        }
        self.step = step;
        Ok(())
    }
}

/// The global L2 norm of the gradients of `vars` (those present in `grads`).
pub fn grad_norm(grads: &GradStore, vars: &[(String, Var)]) -> Result<f64> {
    let mut sq = 0.0f64;
    for (_, v) in vars {
        if let Some(g) = grads.get(v.as_tensor()) {
            sq += g.sqr()?.sum_all()?.to_scalar::<f32>()? as f64;
        }
    }
    Ok(sq.sqrt())
}

/// Scales every gradient by `max_norm / norm` when the global norm exceeds `max_norm`
/// (PyTorch's `clip_grad_norm_`, with its 1e-6 guard); returns the norm before clipping.
pub fn clip_grad_norm(grads: &mut GradStore, vars: &[(String, Var)], max_norm: f64) -> Result<f64> {
    let norm = grad_norm(grads, vars)?;
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        for (_, v) in vars {
            if let Some(g) = grads.remove(v.as_tensor()) {
                grads.insert(v.as_tensor(), (g * coef)?);
            }
        }
    }
    Ok(norm)
}

/// One guarded optimiser step on `loss`: refuses a non-finite loss or gradient norm
/// ([`Error::NonFinite`], before anything is applied, so the last checkpoint stays the last
/// good one), clips the global norm to `max_norm` when given, and steps Adam. Returns the
/// gradient norm before clipping.
pub fn checked_step(
    opt: &mut Adam,
    loss: &Tensor,
    vars: &[(String, Var)],
    max_norm: Option<f64>,
    iteration: usize,
) -> Result<f64> {
    let non_finite = |what: &str| Error::NonFinite {
        what: what.into(),
        iteration,
    };
    if !loss.to_scalar::<f32>()?.is_finite() {
        return Err(non_finite("total loss"));
    }
    let mut grads = loss.backward()?;
    let gn = match max_norm {
        Some(mx) => clip_grad_norm(&mut grads, vars, mx)?,
        None => grad_norm(&grads, vars)?,
    };
    if !gn.is_finite() {
        return Err(non_finite("gradient norm"));
    }
    opt.step(&grads)?;
    Ok(gn)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    #[test]
    fn clipping_scales_to_the_limit_and_leaves_small_gradients() {
        let a = Var::from_slice(&[1f32, 2.0], 2, &Device::Cpu).unwrap();
        let b = Var::from_slice(&[3f32], 1, &Device::Cpu).unwrap();
        let vars = vec![("a".to_string(), a.clone()), ("b".to_string(), b.clone())];
        // loss = 3 a0 + 4 b0 -> gradient (3, 0) and (4): norm 5.
        let loss = ((a.as_tensor().narrow(0, 0, 1).unwrap() * 3.0).unwrap()
            + (b.as_tensor() * 4.0).unwrap())
        .unwrap()
        .sum_all()
        .unwrap();
        let mut g = loss.backward().unwrap();
        let n = clip_grad_norm(&mut g, &vars, 1.0).unwrap();
        assert!((n - 5.0).abs() < 1e-6);
        assert!((grad_norm(&g, &vars).unwrap() - 1.0).abs() < 1e-5);
        let ga: Vec<f32> = g.get(a.as_tensor()).unwrap().to_vec1().unwrap();
        assert!((ga[0] - 0.6).abs() < 1e-5 && ga[1] == 0.0);
        // Under the limit: untouched.
        let mut g = loss.backward().unwrap();
        clip_grad_norm(&mut g, &vars, 10.0).unwrap();
        assert!((grad_norm(&g, &vars).unwrap() - 5.0).abs() < 1e-5);
    }

    #[test]
    fn adam_first_step_moves_each_weight_by_lr() {
        let a = Var::from_slice(&[1f32, -1.0], 2, &Device::Cpu).unwrap();
        let vars = vec![("a".to_string(), a.clone())];
        let mut opt = Adam::new(&vars, 0.1, 1e-8).unwrap();
        let loss = (a.as_tensor() * 5.0).unwrap().sum_all().unwrap();
        opt.step(&loss.backward().unwrap()).unwrap();
        let v: Vec<f32> = a.as_tensor().to_vec1().unwrap();
        // Bias-corrected m / sqrt(v) = sign(g) on the first step.
        assert!((v[0] - 0.9).abs() < 1e-6 && (v[1] + 1.1).abs() < 1e-6);
    }
}
