//! [`Trainer`] and [`PpoTrainer`]: Algorithm 1, collect T steps from N actors, GAE, K
//! epochs of minibatches on L_Total (Eq. 20).

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use candle_core::{Device, Tensor};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rl_policy::checkpoint::{FORMAT, Sidecar, read_sidecar, read_verified_tensors, write_tensors};
use rl_policy::{BnMode, Policy, Sampling, write_obs_f32};
use serde::{Deserialize, Serialize};

use crate::buffer::RolloutBuffer;
use crate::config::PpoConfig;
use crate::error::{Error, Result};
use crate::losses::{
    approx_kl, clip_fraction, clipped_surrogate, dep_channels, explained_variance,
    motion_in_depth_loss, normalise, segmentation_loss, value_loss,
};
use crate::metrics::IterationMetrics;
use crate::optim::{Adam, checked_step};
use crate::vec_env::{ObsSpec, VecEnv};

/// An on-policy trainer: one call, one iteration.
pub trait Trainer {
    /// Collects a rollout from `env` and updates the policy.
    fn iterate(&mut self, env: &mut dyn VecEnv) -> Result<IterationMetrics>;

    /// Iterations done.
    fn iteration(&self) -> usize;

    /// Writes a checkpoint from which [`PpoTrainer::resume`] continues exactly.
    fn save(&self, path: &Path) -> Result<()>;
}

/// What a checkpoint holds beside the tensors, under the sidecar's `extra.trainer`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainerState {
    /// Iterations done.
    pub iteration: usize,
    /// Environment steps done.
    pub global_step: u64,
    /// Adam steps done.
    pub adam_step: u64,
    /// The RNG's seed (hex), stream and word position (decimal), for an exact restart.
    pub rng: [String; 3],
    /// Wall-clock seconds trained so far.
    pub wall_s: f64,
    /// The configuration of the run.
    pub config: PpoConfig,
}

/// PPO with the auxiliary losses, over any [`Policy`].
///
/// Environments are reset (with a seed derived from the run seed and the iteration) at
/// every iteration that is a multiple of `checkpoint_every`, so a run resumed from a
/// checkpoint sees the same episodes as an uninterrupted one; the cut episodes' last steps
/// were bootstrapped like any rollout end.
#[derive(Debug)]
pub struct PpoTrainer<P: Policy> {
    /// Hyperparameters.
    pub config: PpoConfig,
    /// Keys written beside the trainer's own in every checkpoint's sidecar `extra` (what the
    /// caller knows about the run: say, the command scales of its scenario).
    pub meta: serde_json::Map<String, serde_json::Value>,
    policy: P,
    opt: Adam,
    rng: ChaCha8Rng,
    buffer: Option<RolloutBuffer>,
    iteration: usize,
    global_step: u64,
    wall_s: f64,
    cur_obs: Vec<u8>,
    cur_masks: Vec<u8>,
    cur_mid: Vec<f32>,
    ep_return: Vec<f64>,
    ep_len: Vec<usize>,
}

fn shape_err(spec: &ObsSpec, policy: &impl Policy) -> Error {
    Error::Shape(format!(
        "environment gives {}x{}x{}x{} observations and takes {} actions; the policy wants {:?} and {}",
        spec.frames,
        spec.channels,
        spec.height,
        spec.width,
        spec.action_dim,
        policy.input_shape(),
        policy.action_dim()
    ))
}

impl<P: Policy> PpoTrainer<P> {
    /// A trainer at iteration 0 (the policy as given, Adam moments zero).
    pub fn new(policy: P, config: PpoConfig) -> Result<Self> {
        config.validate()?;
        let opt = Adam::new(policy.named_vars(), config.learning_rate, config.adam_eps)?;
        let rng = ChaCha8Rng::seed_from_u64(config.seed ^ 0x005e_ed0f_990a_u64);
        Ok(Self {
            config,
            meta: serde_json::Map::new(),
            policy,
            opt,
            rng,
            buffer: None,
            iteration: 0,
            global_step: 0,
            wall_s: 0.0,
            cur_obs: Vec::new(),
            cur_masks: Vec::new(),
            cur_mid: Vec::new(),
            ep_return: Vec::new(),
            ep_len: Vec::new(),
        })
    }

    /// The policy being trained.
    pub fn policy(&self) -> &P {
        &self.policy
    }

    /// Environment steps done.
    pub fn global_step(&self) -> u64 {
        self.global_step
    }

    /// Continues from a checkpoint written by [`Trainer::save`]: `policy` must have the
    /// checkpoint's architecture (its state is overwritten).
    pub fn resume(mut policy: P, path: &Path) -> Result<Self> {
        let sidecar = read_sidecar(path)?;
        let state: TrainerState = serde_json::from_value(sidecar.extra["trainer"].clone())
            .map_err(|e| Error::Checkpoint(format!("{}: no trainer state: {e}", path.display())))?;
        let recorded = rl_policy::checkpoint::recorded_architecture(path, &sidecar)?;
        if recorded != policy.architecture() {
            return Err(Error::Checkpoint(format!(
                "{}: architecture {recorded:?} does not match the policy's {:?}",
                path.display(),
                policy.architecture()
            )));
        }
        let tensors = read_verified_tensors(path, &sidecar, policy.device())?;
        policy.load_state(&tensors)?;
        let mut t = Self::new(policy, state.config.clone())?;
        t.opt.load_state(&tensors, state.adam_step)?;
        t.rng = rng_from_state(&state.rng, path)?;
        t.iteration = state.iteration;
        t.global_step = state.global_step;
        t.wall_s = state.wall_s;
        Ok(t)
    }

    /// [`PpoTrainer::resume`] under a run's current configuration: `total_iterations` is
    /// taken from `config` (a run may be extended or shortened); any other setting that
    /// differs from the checkpoint's is refused with [`Error::ResumeConfig`] naming each
    /// field, since applying it mid-run would make the result match neither configuration.
    pub fn resume_with(policy: P, path: &Path, config: &PpoConfig) -> Result<Self> {
        let mut t = Self::resume(policy, path)?;
        let mut want = config.clone();
        want.total_iterations = t.config.total_iterations;
        let (a, b) = (
            serde_json::to_value(&t.config).map_err(|e| Error::Config(e.to_string()))?,
            serde_json::to_value(&want).map_err(|e| Error::Config(e.to_string()))?,
        );
        if a != b {
            let fields: Vec<String> = match (a.as_object(), b.as_object()) {
                (Some(a), Some(b)) => a
                    .iter()
                    .filter(|(k, v)| b.get(*k) != Some(*v))
                    .map(|(k, v)| format!("{k}: checkpoint {v}, config {}", b[k]))
                    .collect(),
                _ => vec!["(unreadable)".into()],
            };
            return Err(Error::ResumeConfig {
                path: path.display().to_string(),
                fields,
            });
        }
        t.config.total_iterations = config.total_iterations;
        Ok(t)
    }

    fn check_spec(&self, spec: &ObsSpec) -> Result<()> {
        let (f, c, h, w) = self.policy.input_shape();
        if (spec.frames, spec.channels, spec.height, spec.width) != (f, c, h, w)
            || spec.action_dim != self.policy.action_dim()
        {
            return Err(shape_err(spec, &self.policy));
        }
        Ok(())
    }

    fn obs_tensor(&self, bytes: &[u8], n: usize) -> Result<Tensor> {
        Ok(rl_policy::obs_to_tensor(
            bytes,
            n,
            self.policy.input_shape(),
            self.policy.device(),
        )?)
    }

    fn reset_envs(&mut self, env: &mut dyn VecEnv) -> Result<()> {
        let seed = self
            .config
            .seed
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add((self.iteration as u64) << 24);
        let st = env.reset(seed)?;
        self.cur_obs = st.obs.to_vec();
        self.cur_masks = st.masks.to_vec();
        self.cur_mid = st.log_motion_in_depth.to_vec();
        let n = env.num_envs();
        self.ep_return = vec![0.0; n];
        self.ep_len = vec![0; n];
        Ok(())
    }

    /// Collects `num_steps` from every actor into the buffer; returns the finished
    /// episodes' (return, length) and the seconds spent in the environment.
    fn collect(&mut self, env: &mut dyn VecEnv) -> Result<(Vec<(f64, usize)>, f64)> {
        let spec = env.spec();
        let n = env.num_envs();
        let t_len = self.config.num_steps;
        let mut buf = match self.buffer.take() {
            Some(b) if b.num_envs == n && b.num_steps == t_len && b.spec == spec => b,
            _ => RolloutBuffer::new(t_len, n, spec),
        };
        let (ol, ml, dl, ad) = (
            spec.obs_len(),
            spec.mask_len(),
            spec.depth_label_len(),
            spec.action_dim,
        );
        let mut episodes = Vec::new();
        let mut env_s = 0.0;
        for t in 0..t_len {
            let row = t * n;
            buf.obs[row * ol..(row + n) * ol].copy_from_slice(&self.cur_obs);
            buf.masks[row * ml..(row + n) * ml].copy_from_slice(&self.cur_masks);
            buf.log_mid[row * dl..(row + n) * dl].copy_from_slice(&self.cur_mid);
            let obs = self.obs_tensor(&self.cur_obs, n)?;
            let acted = self.policy.act(&obs, Sampling::Stochastic, &mut self.rng)?;
            if t > 0 {
                for i in 0..n {
                    let prev = (t - 1) * n + i;
                    if !buf.ended[prev] {
                        buf.next_values[prev] = acted.value[i];
                    }
                }
            }
            buf.actions[row * ad..(row + n) * ad].copy_from_slice(&acted.raw);
            buf.log_probs[row..row + n].copy_from_slice(&acted.log_prob);
            buf.values[row..row + n].copy_from_slice(&acted.value);
            let t0 = Instant::now();
            let st = env.step(&acted.actions)?;
            env_s += t0.elapsed().as_secs_f64();
            let mut truncated = Vec::new();
            for i in 0..n {
                let r = st.rewards[i];
                if !r.is_finite() {
                    return Err(Error::NonFinite {
                        what: format!("reward from environment {i}"),
                        iteration: self.iteration,
                    });
                }
                buf.rewards[row + i] = r * self.config.reward_scale as f32;
                buf.terminated[row + i] = st.terminated[i];
                let ended = st.terminated[i] || st.truncated[i];
                buf.ended[row + i] = ended;
                buf.next_values[row + i] = 0.0;
                self.ep_return[i] += r as f64;
                self.ep_len[i] += 1;
                if ended {
                    episodes.push((self.ep_return[i], self.ep_len[i]));
                    self.ep_return[i] = 0.0;
                    self.ep_len[i] = 0;
                    if !st.terminated[i] {
                        truncated.push(i);
                    }
                }
            }
            // Truncated episodes bootstrap from their final observation.
            if !truncated.is_empty() {
                let mut bytes = Vec::with_capacity(truncated.len() * ol);
                for &i in &truncated {
                    bytes.extend_from_slice(&st.final_obs[i * ol..(i + 1) * ol]);
                }
                let v: Vec<f32> = self
                    .policy
                    .forward(&self.obs_tensor(&bytes, truncated.len())?, BnMode::Eval)?
                    .value
                    .to_vec1()?;
                for (k, &i) in truncated.iter().enumerate() {
                    buf.next_values[row + i] = v[k];
                }
            }
            self.cur_obs.copy_from_slice(st.obs);
            self.cur_masks.copy_from_slice(st.masks);
            self.cur_mid.copy_from_slice(st.log_motion_in_depth);
        }
        // Bootstrap the rollout's end.
        let v: Vec<f32> = self
            .policy
            .forward(&self.obs_tensor(&self.cur_obs, n)?, BnMode::Eval)?
            .value
            .to_vec1()?;
        for (i, &vi) in v.iter().enumerate() {
            let last = (t_len - 1) * n + i;
            if !buf.ended[last] {
                buf.next_values[last] = vi;
            }
        }
        self.global_step += (t_len * n) as u64;
        self.buffer = Some(buf);
        Ok((episodes, env_s))
    }

    /// K epochs over the buffer; returns the averaged loss figures.
    ///
    /// Rollouts act with batch norm in eval mode (running statistics). When the update
    /// uses the minibatch's statistics (`bn_train_in_update`), the stored log-probabilities
    /// were taken under other statistics, so before the first step they are recomputed in
    /// the learner's mode on the first epoch's minibatches (running statistics restored
    /// afterwards): the first minibatch's ratio is then exactly 1 under either option.
    fn update(&mut self) -> Result<IterationMetrics> {
        let cfg = self.config.clone();
        let buf = self.buffer.take().expect("collect before update");
        let result = self.update_on(&buf, &cfg);
        self.buffer = Some(buf);
        result
    }

    fn update_on(&mut self, buf: &RolloutBuffer, cfg: &PpoConfig) -> Result<IterationMetrics> {
        let (n, t_len) = (buf.num_envs, buf.num_steps);
        let chunk = cfg.chunk_len;
        let mut chunks: Vec<(usize, usize)> = (0..n)
            .flat_map(|i| (0..t_len).step_by(chunk).map(move |t| (i, t)))
            .collect();
        let per_mb = (cfg.minibatch_size / chunk).max(1);
        let bn = if cfg.bn_train_in_update {
            BnMode::Train
        } else {
            BnMode::Eval
        };
        let rows_of = |mb: &[(usize, usize)]| -> Vec<usize> {
            mb.iter()
                .flat_map(|&(i, t0)| (t0..t0 + chunk).map(move |t| t * n + i))
                .collect()
        };
        // Every epoch's shuffle is drawn up front (same RNG stream as drawing them lazily).
        let mut orders = Vec::with_capacity(cfg.update_epochs);
        for _ in 0..cfg.update_epochs {
            chunks.shuffle(&mut self.rng);
            orders.push(chunks.clone());
        }
        let diag_now = cfg.grad_diagnostics_every > 0
            && self.iteration.is_multiple_of(cfg.grad_diagnostics_every);
        // The first minibatch's recomputation is the first step's own forward pass (same
        // parameters, same batch): taken from it, unless gradient diagnostics evaluate first.
        let first_from_step = bn == BnMode::Train && !diag_now;
        let mut old_lp_all = buf.log_probs.clone();
        if bn == BnMode::Train {
            let saved = snapshot(&self.policy)?;
            for mb in orders[0].chunks(per_mb).skip(first_from_step as usize) {
                let rows = rows_of(mb);
                let batch = Minibatch::gather(buf, &rows, &self.policy, false)?;
                let ev = self.policy.evaluate(&batch.obs, &batch.actions, bn)?;
                let lp: Vec<f32> = ev.log_prob.to_vec1()?;
                for (k, &r) in rows.iter().enumerate() {
                    old_lp_all[r] = lp[k];
                }
            }
            self.policy.load_state(&saved)?;
        }
        let mut m = IterationMetrics::default();
        let mut count = 0usize;
        'epochs: for order in &orders {
            for mb in order.chunks(per_mb) {
                let rows = rows_of(mb);
                let mut batch = Minibatch::gather(buf, &rows, &self.policy, true)?;
                let first = if first_from_step && count == 0 {
                    let ev = self.policy.evaluate(&batch.obs, &batch.actions, bn)?;
                    let lp: Vec<f32> = ev.log_prob.to_vec1()?;
                    for (k, &r) in rows.iter().enumerate() {
                        old_lp_all[r] = lp[k];
                    }
                    Some(ev)
                } else {
                    None
                };
                batch.old_lp = rows.iter().map(|&r| old_lp_all[r]).collect();
                if cfg.norm_adv {
                    batch.adv = normalise(&batch.adv);
                }
                let b = rows.len();
                let dev: Device = self.policy.device().clone();
                let old_lp_t = Tensor::from_slice(&batch.old_lp, b, &dev)?;
                if diag_now && count == 0 {
                    // The fast engine's backward consumes its forward pass: one forward per
                    // term, the state (batch-norm statistics included) restored afterwards.
                    let saved = snapshot(&self.policy)?;
                    let mut norms = [0.0; 4];
                    for (k, slot) in norms.iter_mut().enumerate() {
                        let ev = self.policy.evaluate(&batch.obs, &batch.actions, bn)?;
                        let terms = LossTerms::new(&ev, &batch, &old_lp_t, cfg)?;
                        let t = [
                            Some(&terms.pg),
                            Some(&terms.vf),
                            terms.seg.as_ref(),
                            terms.dep.as_ref(),
                        ][k];
                        if let Some(t) = t {
                            *slot =
                                crate::optim::grad_norm(&t.backward()?, self.policy.named_vars())?;
                        }
                    }
                    self.policy.load_state(&saved)?;
                    m.term_grad_norms = Some(norms);
                }
                let ev = match first {
                    Some(ev) => ev,
                    None => self.policy.evaluate(&batch.obs, &batch.actions, bn)?,
                };
                let log_ratio: Vec<f32> = (&ev.log_prob - &old_lp_t)?.to_vec1()?;
                let terms = LossTerms::new(&ev, &batch, &old_lp_t, cfg)?;
                let mut total = (&terms.pg + &terms.vf)?;
                for t in [&terms.seg, &terms.dep].into_iter().flatten() {
                    total = (total + t)?;
                }
                m.w_sq += terms.w_sq;
                m.label_sq += terms.label_sq;
                let gn = checked_step(
                    &mut self.opt,
                    &total,
                    self.policy.named_vars(),
                    cfg.max_grad_norm,
                    self.iteration,
                )?;
                let (kl, old_kl) = approx_kl(&log_ratio);
                m.policy_loss += terms.pg_loss;
                m.value_loss += terms.value_loss;
                m.entropy += terms.entropy;
                m.seg_loss += terms.seg_v;
                m.dep_loss += terms.dep_v;
                m.clipfrac += clip_fraction(&log_ratio, cfg.clip_coef);
                m.grad_norm += gn;
                m.approx_kl = kl;
                m.old_approx_kl = old_kl;
                count += 1;
                if cfg.target_kl.is_some_and(|t| kl > t) {
                    break 'epochs;
                }
            }
        }
        let k = count.max(1) as f64;
        for v in [
            &mut m.policy_loss,
            &mut m.value_loss,
            &mut m.entropy,
            &mut m.seg_loss,
            &mut m.dep_loss,
            &mut m.clipfrac,
            &mut m.grad_norm,
            &mut m.w_sq,
            &mut m.label_sq,
        ] {
            *v /= k;
        }
        m.minibatches = count;
        let ls: Vec<f32> = self.policy.log_std().to_vec1()?;
        m.sigma = ls.iter().map(|&l| (l as f64).exp()).sum::<f64>() / ls.len().max(1) as f64;
        m.explained_variance = explained_variance(&buf.values, &buf.returns);
        Ok(m)
    }

    /// The log-ratio `log pi_new(a|s) - log pi_old(a|s)` of the first minibatch of the
    /// first epoch, before any step: what the update's first evaluation sees (0 when the
    /// rollout and the learner agree). Collects a rollout first when none is held.
    pub fn first_minibatch_log_ratio(&mut self, env: &mut dyn VecEnv) -> Result<Vec<f32>> {
        self.check_spec(&env.spec())?;
        if self.cur_obs.is_empty() {
            self.reset_envs(env)?;
        }
        self.collect(env)?;
        let cfg = PpoConfig {
            update_epochs: 1,
            learning_rate: 1e-30,
            ..self.config.clone()
        };
        let buf = self.buffer.take().expect("collected");
        // Recompute exactly as the update does, then evaluate the first minibatch.
        let snapshot = snapshot(&self.policy)?;
        let rng = self.rng.clone();
        let (n, t_len, chunk) = (buf.num_envs, buf.num_steps, cfg.chunk_len);
        let mut chunks: Vec<(usize, usize)> = (0..n)
            .flat_map(|i| (0..t_len).step_by(chunk).map(move |t| (i, t)))
            .collect();
        chunks.shuffle(&mut self.rng);
        self.rng = rng;
        let per_mb = (cfg.minibatch_size / chunk).max(1);
        let first: Vec<usize> = chunks[..per_mb.min(chunks.len())]
            .iter()
            .flat_map(|&(i, t0)| (t0..t0 + chunk).map(move |t| t * n + i))
            .collect();
        let bn = if cfg.bn_train_in_update {
            BnMode::Train
        } else {
            BnMode::Eval
        };
        let batch = Minibatch::gather(&buf, &first, &self.policy, false)?;
        let old: Vec<f32> = if bn == BnMode::Train {
            let ev = self.policy.evaluate(&batch.obs, &batch.actions, bn)?;
            self.policy.load_state(&snapshot)?;
            ev.log_prob.to_vec1()?
        } else {
            first.iter().map(|&r| buf.log_probs[r]).collect()
        };
        let ev = self.policy.evaluate(&batch.obs, &batch.actions, bn)?;
        self.policy.load_state(&snapshot)?;
        let new: Vec<f32> = ev.log_prob.to_vec1()?;
        self.buffer = Some(buf);
        Ok(new.iter().zip(&old).map(|(a, b)| a - b).collect())
    }
}

/// A deep copy of the policy's state (variables and buffers), to restore after passes
/// that must not leave a trace (a forward pass in train mode moves batch-norm statistics).
fn snapshot(policy: &impl Policy) -> Result<std::collections::HashMap<String, Tensor>> {
    policy
        .state_tensors()
        .into_iter()
        .map(|(k, t)| Ok((k, t.copy()?)))
        .collect()
}

/// The weighted terms of L_Total (Eq. 20) on one minibatch, with their plain values.
struct LossTerms {
    /// Clipped surrogate minus the entropy bonus.
    pg: Tensor,
    /// `vf_coef` times the value loss.
    vf: Tensor,
    /// `seg_coef` times L_Seg, when on.
    seg: Option<Tensor>,
    /// `dep_coef` times L_Dep, when on.
    dep: Option<Tensor>,
    pg_loss: f64,
    value_loss: f64,
    entropy: f64,
    seg_v: f64,
    dep_v: f64,
    w_sq: f64,
    label_sq: f64,
}

impl LossTerms {
    fn new(
        ev: &rl_policy::Evaluation,
        batch: &Minibatch,
        old_lp: &Tensor,
        cfg: &PpoConfig,
    ) -> Result<Self> {
        let dev = ev.log_prob.device();
        let b = batch.adv.len();
        let pg = clipped_surrogate(
            &ev.log_prob,
            old_lp,
            &Tensor::from_slice(&batch.adv, b, dev)?,
            cfg.clip_coef,
        )?;
        let vl = value_loss(
            &ev.value,
            &Tensor::from_slice(&batch.old_v, b, dev)?,
            &Tensor::from_slice(&batch.ret, b, dev)?,
            cfg.clip_vloss.then_some(cfg.clip_coef),
        )?;
        let ent = ev.entropy.mean_all()?;
        let mut t = Self {
            pg: (&pg - (&ent * cfg.ent_coef)?)?,
            vf: (&vl * cfg.vf_coef)?,
            seg: None,
            dep: None,
            pg_loss: pg.to_scalar::<f32>()? as f64,
            value_loss: vl.to_scalar::<f32>()? as f64,
            entropy: ent.to_scalar::<f32>()? as f64,
            seg_v: 0.0,
            dep_v: 0.0,
            w_sq: 0.0,
            label_sq: 0.0,
        };
        if cfg.aux_seg {
            // A loss configured on with no input is an error, never a silent zero.
            let z = ev.output.z.as_ref().ok_or_else(|| {
                Error::Config("aux_seg is on but the policy gives no map Z".into())
            })?;
            let seg = segmentation_loss(z, &batch.masks)?;
            t.seg_v = seg.to_scalar::<f32>()? as f64;
            t.seg = Some((seg * cfg.seg_coef)?);
        }
        if cfg.aux_dep {
            let wmap = ev.output.w.as_ref().ok_or_else(|| {
                Error::Config("aux_dep is on but the policy gives no map W".into())
            })?;
            let wsel = dep_channels(wmap, cfg.dep_channels)?;
            t.w_sq = wsel.sqr()?.mean_all()?.to_scalar::<f32>()? as f64;
            t.label_sq = batch.mid.sqr()?.mean_all()?.to_scalar::<f32>()? as f64;
            let dep = motion_in_depth_loss(&wsel, &batch.mid)?;
            t.dep_v = dep.to_scalar::<f32>()? as f64;
            t.dep = Some((dep * cfg.dep_coef)?);
        }
        Ok(t)
    }
}

/// One minibatch gathered from the buffer as tensors.
struct Minibatch {
    obs: Tensor,
    actions: Tensor,
    masks: Tensor,
    mid: Tensor,
    old_lp: Vec<f32>,
    old_v: Vec<f32>,
    adv: Vec<f32>,
    ret: Vec<f32>,
}

impl Minibatch {
    fn gather(
        buf: &RolloutBuffer,
        rows: &[usize],
        policy: &impl Policy,
        labels: bool,
    ) -> Result<Self> {
        let spec = buf.spec;
        let shape = policy.input_shape();
        let dev = policy.device();
        let (ol, ml, dl, ad) = (
            spec.obs_len(),
            spec.mask_len(),
            spec.depth_label_len(),
            spec.action_dim,
        );
        let b = rows.len();
        let mut obs_f = vec![0f32; b * ol];
        let mut acts = Vec::with_capacity(b * ad);
        let mut masks = Vec::with_capacity(if labels { b * ml } else { 0 });
        let mut mid = Vec::with_capacity(if labels { b * dl } else { 0 });
        for (k, &r) in rows.iter().enumerate() {
            write_obs_f32(
                &mut obs_f[k * ol..(k + 1) * ol],
                &buf.obs[r * ol..(r + 1) * ol],
                shape,
            );
            acts.extend_from_slice(&buf.actions[r * ad..(r + 1) * ad]);
            if labels {
                masks.extend(buf.masks[r * ml..(r + 1) * ml].iter().map(|&x| x as f32));
                mid.extend_from_slice(&buf.log_mid[r * dl..(r + 1) * dl]);
            }
        }
        let (f, c, h, w) = shape;
        let (lh, lw) = spec.depth_label;
        let (mb, db) = if labels { (b, b) } else { (0, 0) };
        Ok(Self {
            obs: Tensor::from_vec(obs_f, (b, f, c, h, w), dev)?,
            actions: Tensor::from_vec(acts, (b, ad), dev)?,
            masks: Tensor::from_vec(masks, (mb, spec.frames, spec.height, spec.width), dev)?,
            mid: Tensor::from_vec(mid, (db, lh, lw), dev)?,
            old_lp: rows.iter().map(|&r| buf.log_probs[r]).collect(),
            old_v: rows.iter().map(|&r| buf.values[r]).collect(),
            adv: rows.iter().map(|&r| buf.advantages[r]).collect(),
            ret: rows.iter().map(|&r| buf.returns[r]).collect(),
        })
    }
}

/// Rebuilds the generator saved by [`rng_state`].
pub(crate) fn rng_from_state(state: &[String; 3], path: &Path) -> Result<ChaCha8Rng> {
    let bad = |what: &str| Error::Checkpoint(format!("{}: bad rng {what}", path.display()));
    let seed_bytes: Vec<u8> = (0..32)
        .map(|i| u8::from_str_radix(state[0].get(2 * i..2 * i + 2).unwrap_or("zz"), 16))
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| bad("seed"))?;
    let mut seed = [0u8; 32];
    seed.copy_from_slice(&seed_bytes);
    let mut rng = ChaCha8Rng::from_seed(seed);
    rng.set_stream(state[1].parse().map_err(|_| bad("stream"))?);
    rng.set_word_pos(state[2].parse().map_err(|_| bad("position"))?);
    Ok(rng)
}

/// The generator's seed (hex), stream and word position.
pub(crate) fn rng_state(rng: &ChaCha8Rng) -> [String; 3] {
    let seed: String = rng.get_seed().iter().map(|b| format!("{b:02x}")).collect();
    [
        seed,
        rng.get_stream().to_string(),
        rng.get_word_pos().to_string(),
    ]
}

impl<P: Policy> Trainer for PpoTrainer<P> {
    fn iterate(&mut self, env: &mut dyn VecEnv) -> Result<IterationMetrics> {
        let start = Instant::now();
        self.check_spec(&env.spec())?;
        if self.iteration.is_multiple_of(self.config.checkpoint_every) || self.cur_obs.is_empty() {
            self.reset_envs(env)?;
        }
        if self.config.anneal_lr {
            let frac = 1.0 - self.iteration as f64 / self.config.total_iterations as f64;
            self.opt.lr = self.config.learning_rate * frac.max(0.0);
        }
        let (episodes, env_s) = self.collect(env)?;
        let rollout_s = start.elapsed().as_secs_f64();
        if let Some(buf) = self.buffer.as_mut() {
            buf.compute_advantages(self.config.gamma, self.config.gae_lambda);
        }
        let t1 = Instant::now();
        let mut m = self.update()?;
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
        Ok(m)
    }

    fn iteration(&self) -> usize {
        self.iteration
    }

    fn save(&self, path: &Path) -> Result<()> {
        let mut tensors: BTreeMap<String, Tensor> = self.policy.state_tensors();
        tensors.extend(self.opt.state_tensors());
        let state = TrainerState {
            iteration: self.iteration,
            global_step: self.global_step,
            adam_step: self.opt.step,
            rng: rng_state(&self.rng),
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
            extra: with_meta(serde_json::json!({ "trainer": state }), &self.meta),
            weights_sha256: None,
        };
        Ok(write_tensors(path, &tensors, &sidecar)?)
    }
}

/// `extra` with the caller's `meta` keys added (the trainer's own keys win).
pub(crate) fn with_meta(
    mut extra: serde_json::Value,
    meta: &serde_json::Map<String, serde_json::Value>,
) -> serde_json::Value {
    if let Some(obj) = extra.as_object_mut() {
        for (k, v) in meta {
            obj.entry(k.clone()).or_insert_with(|| v.clone());
        }
    }
    extra
}
