//! [`DistillTrainer`]: DAgger-style imitation of an environment's privileged teacher
//! ([`VecEnv::expert_actions`]) by the camera network, with the auxiliary losses kept on.
//!
//! Each iteration the actors fly for `num_steps`: at each step an actor executes the
//! teacher's action with probability `beta` (decaying geometrically over iterations) and
//! otherwise the student's own mean action, plus optional Gaussian noise, so the states are
//! mostly the student's (Ross et al.'s DAgger) and every state is labelled with the
//! teacher's action. The update regresses the student's mean onto the teacher's action
//! (squared error, clipped to the action range), the value head onto the discounted
//! returns of the flown actions (so that PPO can fine-tune from the result), plus L_Seg
//! and L_Dep as in Eq. 20. The rollouts since the last checkpoint, at most
//! `replay_iterations` of them, are trained on together; envs are reset and the replay
//! emptied at every checkpoint, so a resumed run repeats an uninterrupted one.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::path::Path;
use std::time::Instant;

use candle_core::{D, Tensor};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rl_policy::checkpoint::{FORMAT, Sidecar, read_sidecar, read_verified_tensors, write_tensors};
use rl_policy::{BnMode, Policy, write_obs_f32};
use serde::{Deserialize, Serialize};

use crate::config::DepChannels;
use crate::error::{Error, Result};
use crate::losses::{dep_channels, motion_in_depth_loss, segmentation_loss, value_loss};
use crate::metrics::IterationMetrics;
use crate::optim::{Adam, checked_step};
use crate::trainer::{Trainer, with_meta};
use crate::vec_env::VecEnv;

/// Hyperparameters of the distillation. `Default` is this project's recipe (there is no
/// paper value: the paper trains with PPO alone).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DistillConfig {
    /// Steps per actor per iteration.
    pub num_steps: usize,
    /// Adam step size.
    pub learning_rate: f64,
    /// Anneal the step size linearly to 0 over `total_iterations` (as PPO's `anneal_lr`),
    /// so that the run's last checkpoint is taken at a vanishing step size.
    pub anneal_lr: bool,
    /// Adam epsilon.
    pub adam_eps: f64,
    /// Epochs over the replay per iteration.
    pub update_epochs: usize,
    /// Minibatch size.
    pub minibatch_size: usize,
    /// Minibatches are shuffled runs of this many consecutive steps of one actor.
    pub chunk_len: usize,
    /// Probability of executing the teacher's action at iteration 0.
    pub beta0: f64,
    /// `beta` is multiplied by this after every iteration.
    pub beta_decay: f64,
    /// Standard deviation of the Gaussian noise on the student's executed actions.
    pub action_noise: f64,
    /// Rollouts trained on together (the newest ones since the last checkpoint).
    pub replay_iterations: usize,
    /// Weight of the value regression.
    pub vf_coef: f64,
    /// Discount of the value targets.
    pub gamma: f64,
    /// Rewards are multiplied by this for the value targets (as PPO's `reward_scale`).
    pub reward_scale: f64,
    /// L_Seg on/off.
    pub aux_seg: bool,
    /// L_Dep on/off.
    pub aux_dep: bool,
    /// C_Seg.
    pub seg_coef: f64,
    /// C_Dep.
    pub dep_coef: f64,
    /// Channels of W that L_Dep reads.
    pub dep_channels: DepChannels,
    /// Batch norm in the update: the minibatch's statistics (`true`) or the running ones.
    pub bn_train_in_update: bool,
    /// Global gradient-norm clipping.
    pub max_grad_norm: Option<f64>,
    /// Iterations between checkpoints (and env resets).
    pub checkpoint_every: usize,
    /// Iterations of the run.
    pub total_iterations: usize,
    /// Prioritised replay: each epoch draws as many chunks as the replay holds, with
    /// replacement, each in proportion to `(d + 1e-4)^priority_alpha`, where `d` is the
    /// mean squared distance between the student's mean and the teacher's action over the
    /// chunk as it was flown; so the rare states where the student is furthest from its
    /// teacher (a person suddenly close, say) come up more often. 0: every chunk once
    /// per epoch, shuffled (uniform). At most 8.
    pub priority_alpha: f64,
    /// Seed of the network, the mixing and noise, the shuffles and the environments.
    pub seed: u64,
}

impl Default for DistillConfig {
    fn default() -> Self {
        Self {
            num_steps: 256,
            learning_rate: 5e-4,
            anneal_lr: false,
            adam_eps: 1e-5,
            update_epochs: 2,
            minibatch_size: 640,
            chunk_len: 32,
            beta0: 0.5,
            beta_decay: 0.8,
            action_noise: 0.1,
            replay_iterations: 3,
            vf_coef: 0.5,
            gamma: 0.99,
            reward_scale: 0.1,
            aux_seg: true,
            aux_dep: true,
            seg_coef: 1.0,
            dep_coef: 0.05,
            dep_channels: DepChannels::First,
            bn_train_in_update: true,
            max_grad_norm: Some(0.5),
            checkpoint_every: 5,
            total_iterations: 40,
            priority_alpha: 0.0,
            seed: 1,
        }
    }
}

impl DistillConfig {
    /// Checks every value.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, message: String| Error::InvalidConfig { field, message };
        for (field, v) in [
            ("learning_rate", self.learning_rate),
            ("adam_eps", self.adam_eps),
            ("reward_scale", self.reward_scale),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(field, format!("must be finite and > 0, got {v}")));
            }
        }
        for (field, v) in [
            ("beta0", self.beta0),
            ("beta_decay", self.beta_decay),
            ("gamma", self.gamma),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(bad(field, format!("must be in [0, 1], got {v}")));
            }
        }
        for (field, v) in [
            ("action_noise", self.action_noise),
            ("vf_coef", self.vf_coef),
            ("seg_coef", self.seg_coef),
            ("dep_coef", self.dep_coef),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(field, format!("must be finite and >= 0, got {v}")));
            }
        }
        if !(0.0..=8.0).contains(&self.priority_alpha) {
            return Err(bad(
                "priority_alpha",
                format!("must be in [0, 8], got {}", self.priority_alpha),
            ));
        }
        if let Some(g) = self.max_grad_norm
            && !(g.is_finite() && g > 0.0)
        {
            return Err(bad(
                "max_grad_norm",
                format!("must be finite and > 0, got {g}"),
            ));
        }
        for (field, v) in [
            ("num_steps", self.num_steps),
            ("update_epochs", self.update_epochs),
            ("minibatch_size", self.minibatch_size),
            ("chunk_len", self.chunk_len),
            ("replay_iterations", self.replay_iterations),
            ("checkpoint_every", self.checkpoint_every),
            ("total_iterations", self.total_iterations),
        ] {
            if v == 0 {
                return Err(bad(field, "must be at least 1".into()));
            }
        }
        if !self.num_steps.is_multiple_of(self.chunk_len)
            || !self.minibatch_size.is_multiple_of(self.chunk_len)
        {
            return Err(bad(
                "chunk_len",
                "must divide num_steps and minibatch_size".into(),
            ));
        }
        if self.replay_iterations > self.checkpoint_every {
            return Err(bad(
                "replay_iterations",
                format!(
                    "{} has no effect beyond checkpoint_every ({}): the replay is emptied at \
                     every checkpoint, so it never holds more rollouts than that",
                    self.replay_iterations, self.checkpoint_every
                ),
            ));
        }
        Ok(())
    }

    /// The teacher's share at iteration `it`.
    pub fn beta(&self, it: usize) -> f64 {
        self.beta0 * self.beta_decay.powi(it as i32)
    }
}

/// One rollout of the distillation: observations, labels, the teacher's actions, returns.
#[derive(Debug, Clone)]
struct Rollout {
    num_envs: usize,
    num_steps: usize,
    obs: Vec<u8>,
    masks: Vec<u8>,
    mid: Vec<f32>,
    expert: Vec<f32>,
    /// Per row: the squared distance of the student's mean from the teacher's action.
    disagreement: Vec<f32>,
    values: Vec<f32>,
    returns: Vec<f32>,
}

/// A rollout, its finished episodes' (return, length), and the environment seconds.
type Collected = (Rollout, Vec<(f64, usize)>, f64);

/// What a distillation checkpoint holds beside the tensors (`extra.distill`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DistillState {
    /// Iterations done.
    pub iteration: usize,
    /// Environment steps done.
    pub global_step: u64,
    /// Adam steps done.
    pub adam_step: u64,
    /// The RNG (seed hex, stream, word position).
    pub rng: [String; 3],
    /// Wall-clock seconds so far.
    pub wall_s: f64,
    /// The configuration.
    pub config: DistillConfig,
}

/// DAgger over any [`Policy`] (see the module docs).
#[derive(Debug)]
pub struct DistillTrainer<P: Policy> {
    /// Hyperparameters.
    pub config: DistillConfig,
    /// Keys written beside the trainer's own in every checkpoint's sidecar `extra` (what the
    /// caller knows about the run: say, the command scales of its scenario).
    pub meta: serde_json::Map<String, serde_json::Value>,
    policy: P,
    opt: Adam,
    rng: ChaCha8Rng,
    replay: VecDeque<Rollout>,
    iteration: usize,
    global_step: u64,
    wall_s: f64,
    cur: Option<Current>,
}

#[derive(Debug)]
struct Current {
    obs: Vec<u8>,
    masks: Vec<u8>,
    mid: Vec<f32>,
    ep_return: Vec<f64>,
    ep_len: Vec<usize>,
}

impl<P: Policy> DistillTrainer<P> {
    /// A trainer at iteration 0 around `policy` (fresh, or loaded from a checkpoint).
    pub fn new(policy: P, config: DistillConfig) -> Result<Self> {
        config.validate()?;
        let opt = Adam::new(policy.named_vars(), config.learning_rate, config.adam_eps)?;
        let rng = ChaCha8Rng::seed_from_u64(config.seed ^ 0x0d15_7111_u64);
        Ok(Self {
            config,
            meta: serde_json::Map::new(),
            policy,
            opt,
            rng,
            replay: VecDeque::new(),
            iteration: 0,
            global_step: 0,
            wall_s: 0.0,
            cur: None,
        })
    }

    /// The student.
    pub fn policy(&self) -> &P {
        &self.policy
    }

    /// Continues from a checkpoint written by [`Trainer::save`] under `config`, whose
    /// settings must equal the checkpoint's but for `total_iterations`.
    pub fn resume(mut policy: P, path: &Path, config: &DistillConfig) -> Result<Self> {
        let sidecar = read_sidecar(path)?;
        let state: DistillState = serde_json::from_value(sidecar.extra["distill"].clone())
            .map_err(|e| {
                Error::Checkpoint(format!("{}: no distillation state: {e}", path.display()))
            })?;
        let mut want = config.clone();
        want.total_iterations = state.config.total_iterations;
        if want != state.config {
            return Err(Error::ResumeConfig {
                path: path.display().to_string(),
                fields: vec![format!("checkpoint {:?}, config {:?}", state.config, want)],
            });
        }
        let tensors = read_verified_tensors(path, &sidecar, policy.device())?;
        policy.load_state(&tensors)?;
        let mut t = Self::new(policy, config.clone())?;
        t.opt.load_state(&tensors, state.adam_step)?;
        t.rng = crate::trainer::rng_from_state(&state.rng, path)?;
        t.iteration = state.iteration;
        t.global_step = state.global_step;
        t.wall_s = state.wall_s;
        Ok(t)
    }

    /// Flies one rollout; returns it, the finished episodes' (return, length) and the
    /// seconds spent stepping the environments.
    fn collect(&mut self, env: &mut dyn VecEnv) -> Result<Collected> {
        let spec = env.spec();
        let n = env.num_envs();
        let (ol, ml, dl, ad) = (
            spec.obs_len(),
            spec.mask_len(),
            spec.depth_label_len(),
            spec.action_dim,
        );
        let t_len = self.config.num_steps;
        let rows = t_len * n;
        let mut r = Rollout {
            num_envs: n,
            num_steps: t_len,
            obs: vec![0; rows * ol],
            masks: vec![0; rows * ml],
            mid: vec![0.0; rows * dl],
            expert: vec![0.0; rows * ad],
            disagreement: vec![0.0; rows],
            values: vec![0.0; rows],
            returns: vec![0.0; rows],
        };
        let mut rewards = vec![0f32; rows];
        let mut next_values = vec![0f32; rows];
        let mut terminated = vec![false; rows];
        let mut ended = vec![false; rows];
        let beta = self.config.beta(self.iteration);
        let noise = self.config.action_noise;
        let scale = self.config.reward_scale as f32;
        let mut episodes = Vec::new();
        let mut env_s = 0.0;
        let mut expert = vec![0f32; n * ad];
        let mut act = vec![0f32; n * ad];
        let cur = self.cur.as_mut().expect("reset before collecting");
        for t in 0..t_len {
            let row = t * n;
            r.obs[row * ol..(row + n) * ol].copy_from_slice(&cur.obs);
            r.masks[row * ml..(row + n) * ml].copy_from_slice(&cur.masks);
            r.mid[row * dl..(row + n) * dl].copy_from_slice(&cur.mid);
            env.expert_actions(&mut expert)?;
            r.expert[row * ad..(row + n) * ad].copy_from_slice(&expert);
            let obs = rl_policy::obs_to_tensor(
                &cur.obs,
                n,
                self.policy.input_shape(),
                self.policy.device(),
            )?;
            let out = self.policy.forward(&obs, BnMode::Eval)?;
            let mean: Vec<f32> = out.mean.flatten_all()?.to_vec1()?;
            let value: Vec<f32> = out.value.to_vec1()?;
            if value.iter().chain(&mean).any(|v| !v.is_finite()) {
                return Err(Error::NonFinite {
                    what: "student output".into(),
                    iteration: self.iteration,
                });
            }
            r.values[row..row + n].copy_from_slice(&value);
            for (i, d) in r.disagreement[row..row + n].iter_mut().enumerate() {
                let k = i * ad;
                *d = (0..ad).map(|j| (mean[k + j] - expert[k + j]).powi(2)).sum();
            }
            if t > 0 {
                for (i, &v) in value.iter().enumerate() {
                    let prev = (t - 1) * n + i;
                    if !ended[prev] {
                        next_values[prev] = v;
                    }
                }
            }
            for i in 0..n {
                let teacher = self.rng.random::<f64>() < beta;
                for j in 0..ad {
                    let k = i * ad + j;
                    act[k] = if teacher {
                        expert[k]
                    } else {
                        let e: f64 = self.rng.sample(rand_distr::StandardNormal);
                        (mean[k] + (noise * e) as f32).clamp(-1.0, 1.0)
                    };
                }
            }
            let t0 = Instant::now();
            let st = env.step(&act)?;
            env_s += t0.elapsed().as_secs_f64();
            for i in 0..n {
                let rw = st.rewards[i];
                if !rw.is_finite() {
                    return Err(Error::NonFinite {
                        what: format!("reward from environment {i}"),
                        iteration: self.iteration,
                    });
                }
                rewards[row + i] = rw * scale;
                terminated[row + i] = st.terminated[i];
                ended[row + i] = st.terminated[i] || st.truncated[i];
                cur.ep_return[i] += rw as f64;
                cur.ep_len[i] += 1;
                if ended[row + i] {
                    episodes.push((cur.ep_return[i], cur.ep_len[i]));
                    cur.ep_return[i] = 0.0;
                    cur.ep_len[i] = 0;
                }
            }
            // Truncated episodes bootstrap from their final observation.
            let trunc: Vec<usize> = (0..n)
                .filter(|&i| st.truncated[i] && !st.terminated[i])
                .collect();
            if !trunc.is_empty() {
                let mut bytes = Vec::with_capacity(trunc.len() * ol);
                for &i in &trunc {
                    bytes.extend_from_slice(&st.final_obs[i * ol..(i + 1) * ol]);
                }
                let t = rl_policy::obs_to_tensor(
                    &bytes,
                    trunc.len(),
                    self.policy.input_shape(),
                    self.policy.device(),
                )?;
                let v: Vec<f32> = self.policy.forward(&t, BnMode::Eval)?.value.to_vec1()?;
                for (k, &i) in trunc.iter().enumerate() {
                    next_values[row + i] = v[k];
                }
            }
            cur.obs.copy_from_slice(st.obs);
            cur.masks.copy_from_slice(st.masks);
            cur.mid.copy_from_slice(st.log_motion_in_depth);
        }
        let obs =
            rl_policy::obs_to_tensor(&cur.obs, n, self.policy.input_shape(), self.policy.device())?;
        let v: Vec<f32> = self.policy.forward(&obs, BnMode::Eval)?.value.to_vec1()?;
        for (i, &vi) in v.iter().enumerate() {
            let last = (t_len - 1) * n + i;
            if !ended[last] {
                next_values[last] = vi;
            }
        }
        let col = |v: &[f32], i: usize| -> Vec<f32> { (0..t_len).map(|t| v[t * n + i]).collect() };
        let colb =
            |v: &[bool], i: usize| -> Vec<bool> { (0..t_len).map(|t| v[t * n + i]).collect() };
        for i in 0..n {
            // lambda = 1: the discounted return of the flown actions, bootstrapped at cuts.
            let (_, ret) = crate::gae::gae(
                &col(&rewards, i),
                &col(&r.values, i),
                &col(&next_values, i),
                &colb(&terminated, i),
                &colb(&ended, i),
                self.config.gamma,
                1.0,
            );
            for (t, &rt) in ret.iter().enumerate() {
                r.returns[t * n + i] = rt;
            }
        }
        self.global_step += rows as u64;
        Ok((r, episodes, env_s))
    }

    fn update(&mut self, m: &mut IterationMetrics) -> Result<()> {
        let cfg = self.config.clone();
        let bn = if cfg.bn_train_in_update {
            BnMode::Train
        } else {
            BnMode::Eval
        };
        let chunk = cfg.chunk_len;
        let mut chunks: Vec<(usize, usize, usize)> = Vec::new();
        for (k, r) in self.replay.iter().enumerate() {
            for i in 0..r.num_envs {
                for t0 in (0..r.num_steps).step_by(chunk) {
                    chunks.push((k, i, t0));
                }
            }
        }
        let per_mb = (cfg.minibatch_size / chunk).max(1);
        let shape = self.policy.input_shape();
        let dev = self.policy.device().clone();
        let cumulative = (cfg.priority_alpha > 0.0).then(|| {
            let weights: Vec<f64> = chunks
                .iter()
                .map(|&(k, i, t0)| {
                    let r = &self.replay[k];
                    let d = (t0..t0 + chunk)
                        .map(|t| f64::from(r.disagreement[t * r.num_envs + i]))
                        .sum::<f64>()
                        / chunk as f64;
                    (d + 1e-4).powf(cfg.priority_alpha)
                })
                .collect();
            crate::priority::cumulative_weights(&weights)
        });
        let mut drawn = Vec::new();
        let mut count = 0usize;
        for _ in 0..cfg.update_epochs {
            let order: &[(usize, usize, usize)] = match &cumulative {
                Some(cum) => {
                    drawn.clear();
                    drawn.extend(
                        (0..chunks.len())
                            .map(|_| chunks[crate::priority::draw_weighted(cum, &mut self.rng)]),
                    );
                    &drawn
                }
                None => {
                    chunks.shuffle(&mut self.rng);
                    &chunks
                }
            };
            for mb in order.chunks(per_mb) {
                let first = &self.replay[mb[0].0];
                let spec_ol = first.obs.len() / (first.num_envs * first.num_steps);
                let ml = first.masks.len() / (first.num_envs * first.num_steps);
                let dl = first.mid.len() / (first.num_envs * first.num_steps);
                let ad = first.expert.len() / (first.num_envs * first.num_steps);
                let b = mb.len() * chunk;
                let mut obs_f = vec![0f32; b * spec_ol];
                let (mut masks, mut mid, mut expert, mut old_v, mut ret) = (
                    Vec::with_capacity(b * ml),
                    Vec::with_capacity(b * dl),
                    Vec::with_capacity(b * ad),
                    Vec::with_capacity(b),
                    Vec::with_capacity(b),
                );
                let mut k = 0;
                for &(ri, i, t0) in mb {
                    let r = &self.replay[ri];
                    for t in t0..t0 + chunk {
                        let row = t * r.num_envs + i;
                        write_obs_f32(
                            &mut obs_f[k * spec_ol..(k + 1) * spec_ol],
                            &r.obs[row * spec_ol..(row + 1) * spec_ol],
                            shape,
                        );
                        masks.extend(r.masks[row * ml..(row + 1) * ml].iter().map(|&x| x as f32));
                        mid.extend_from_slice(&r.mid[row * dl..(row + 1) * dl]);
                        expert.extend_from_slice(&r.expert[row * ad..(row + 1) * ad]);
                        old_v.push(r.values[row]);
                        ret.push(r.returns[row]);
                        k += 1;
                    }
                }
                let (f, c, h, w) = shape;
                let obs = Tensor::from_vec(obs_f, (b, f, c, h, w), &dev)?;
                let out = self.policy.forward(&obs, bn)?;
                let target = Tensor::from_vec(expert, (b, ad), &dev)?;
                // Imitation: squared error of the mean against the teacher, summed over
                // the action's components, averaged over the batch.
                let im = (&out.mean - &target)?.sqr()?.sum(D::Minus1)?.mean_all()?;
                let vl = value_loss(
                    &out.value,
                    &Tensor::from_vec(old_v, b, &dev)?,
                    &Tensor::from_vec(ret, b, &dev)?,
                    None,
                )?;
                let mut total = (&im + (&vl * cfg.vf_coef)?)?;
                let (mut seg_v, mut dep_v) = (0.0, 0.0);
                if cfg.aux_seg {
                    let z = out.z.as_ref().ok_or_else(|| {
                        Error::Config("aux_seg is on but the policy gives no map Z".into())
                    })?;
                    let mt = Tensor::from_vec(masks, (b, f, h, w), &dev)?;
                    let seg = segmentation_loss(z, &mt)?;
                    seg_v = seg.to_scalar::<f32>()? as f64;
                    total = (total + (seg * cfg.seg_coef)?)?;
                }
                if cfg.aux_dep {
                    let wm = out.w.as_ref().ok_or_else(|| {
                        Error::Config("aux_dep is on but the policy gives no map W".into())
                    })?;
                    let wsel = dep_channels(wm, cfg.dep_channels)?;
                    let (lh, lw) = (wm.dims()[2], wm.dims()[3]);
                    let label = Tensor::from_vec(mid, (b, lh, lw), &dev)?;
                    let dep = motion_in_depth_loss(&wsel, &label)?;
                    dep_v = dep.to_scalar::<f32>()? as f64;
                    total = (total + (dep * cfg.dep_coef)?)?;
                }
                let gn = checked_step(
                    &mut self.opt,
                    &total,
                    self.policy.named_vars(),
                    cfg.max_grad_norm,
                    self.iteration,
                )?;
                m.policy_loss += im.to_scalar::<f32>()? as f64;
                m.value_loss += vl.to_scalar::<f32>()? as f64;
                m.seg_loss += seg_v;
                m.dep_loss += dep_v;
                m.grad_norm += gn;
                count += 1;
            }
        }
        let k = count.max(1) as f64;
        for v in [
            &mut m.policy_loss,
            &mut m.value_loss,
            &mut m.seg_loss,
            &mut m.dep_loss,
            &mut m.grad_norm,
        ] {
            *v /= k;
        }
        m.minibatches = count;
        Ok(())
    }
}

impl<P: Policy> Trainer for DistillTrainer<P> {
    fn iterate(&mut self, env: &mut dyn VecEnv) -> Result<IterationMetrics> {
        let start = Instant::now();
        let spec = env.spec();
        let (f, c, h, w) = self.policy.input_shape();
        if (spec.frames, spec.channels, spec.height, spec.width) != (f, c, h, w)
            || spec.action_dim != self.policy.action_dim()
        {
            return Err(Error::Shape(format!(
                "environment observations {}x{}x{}x{} with {} actions; the policy wants {:?} and {}",
                spec.frames,
                spec.channels,
                spec.height,
                spec.width,
                spec.action_dim,
                (f, c, h, w),
                self.policy.action_dim()
            )));
        }
        if self.iteration.is_multiple_of(self.config.checkpoint_every) || self.cur.is_none() {
            let seed = self
                .config
                .seed
                .wrapping_mul(0xD1B5_4A32_D192_ED03)
                .wrapping_add((self.iteration as u64) << 24);
            let n = env.num_envs();
            let st = env.reset(seed)?;
            self.cur = Some(Current {
                obs: st.obs.to_vec(),
                masks: st.masks.to_vec(),
                mid: st.log_motion_in_depth.to_vec(),
                ep_return: vec![0.0; n],
                ep_len: vec![0; n],
            });
            self.replay.clear();
        }
        if self.config.anneal_lr {
            let frac = 1.0 - self.iteration as f64 / self.config.total_iterations as f64;
            self.opt.lr = self.config.learning_rate * frac.max(0.0);
        }
        let beta = self.config.beta(self.iteration);
        let (rollout, episodes, env_s) = self.collect(env)?;
        self.replay.push_back(rollout);
        while self.replay.len() > self.config.replay_iterations {
            self.replay.pop_front();
        }
        let rollout_s = start.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let mut m = IterationMetrics::default();
        self.update(&mut m)?;
        self.iteration += 1;
        let total = start.elapsed().as_secs_f64();
        self.wall_s += total;
        m.iteration = self.iteration;
        m.global_step = self.global_step;
        m.episodes = episodes.len();
        if !episodes.is_empty() {
            let k = episodes.len() as f64;
            m.episodic_return = Some(episodes.iter().map(|e| e.0).sum::<f64>() / k);
            m.episodic_length = Some(episodes.iter().map(|e| e.1 as f64).sum::<f64>() / k);
        }
        m.learning_rate = self.opt.lr;
        m.rollout_s = rollout_s;
        m.env_s = env_s;
        m.update_s = t1.elapsed().as_secs_f64();
        m.sps = (self.config.num_steps * env.num_envs()) as f64 / total;
        m.wall_s = self.wall_s;
        m.beta = Some(beta);
        let ls: Vec<f32> = self.policy.log_std().to_vec1()?;
        m.sigma = ls.iter().map(|&l| (l as f64).exp()).sum::<f64>() / ls.len().max(1) as f64;
        Ok(m)
    }

    fn iteration(&self) -> usize {
        self.iteration
    }

    fn save(&self, path: &Path) -> Result<()> {
        let mut tensors: BTreeMap<String, Tensor> = self.policy.state_tensors();
        tensors.extend(self.opt.state_tensors());
        let state = DistillState {
            iteration: self.iteration,
            global_step: self.global_step,
            adam_step: self.opt.step,
            rng: crate::trainer::rng_state(&self.rng),
            wall_s: self.wall_s,
            config: self.config.clone(),
        };
        let sidecar = Sidecar {
            format: FORMAT.into(),
            architecture: serde_json::to_value(self.policy.architecture())
                .map_err(|e| Error::Checkpoint(e.to_string()))?,
            parameter_count: self.policy.parameter_count(),
            step: self.global_step,
            seed: self.config.seed,
            extra: with_meta(
                serde_json::json!({ "distill": state, "trainer": { "iteration": self.iteration, "wall_s": self.wall_s } }),
                &self.meta,
            ),
            weights_sha256: None,
        };
        Ok(write_tensors(path, &tensors, &sidecar)?)
    }
}

/// Loads the weights (and batch-norm statistics) of a checkpoint into `policy`, for a run
/// that starts from a trained network (`train --init`): optimiser state and counters are
/// not taken.
pub fn load_weights<P: Policy>(policy: &mut P, path: &Path) -> Result<()> {
    let sidecar = read_sidecar(path)?;
    let recorded = rl_policy::checkpoint::recorded_architecture(path, &sidecar)?;
    if recorded != policy.architecture() {
        return Err(Error::Checkpoint(format!(
            "{}: architecture {recorded:?} does not match the policy's {:?}",
            path.display(),
            policy.architecture()
        )));
    }
    let tensors: HashMap<String, Tensor> = read_verified_tensors(path, &sidecar, policy.device())?;
    policy.load_state(&tensors)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn priority_alpha_outside_its_range_is_refused() {
        for a in [-0.5, 9.0, f64::NAN] {
            let c = DistillConfig {
                priority_alpha: a,
                ..DistillConfig::default()
            };
            let e = c.validate().unwrap_err().to_string();
            assert!(e.contains("priority_alpha"), "{a}: {e}");
        }
    }
}
