//! [`TrackingVecEnv`]: N environments stepped in parallel, implementing [`ppo_aux::VecEnv`].

use ppo_aux::{EnvError, ObsSpec, VecEnv, VecStep};
use rayon::prelude::*;

use crate::env::{DEPTH_LABEL, TrackingEnv};
use crate::error::Result;
use crate::scenario::Scenario;

/// The seed of episode `k` of environment `i` of a batch reset with `seed`: the first
/// episode uses `seed + i` (Gymnasium's convention); later ones are derived from it.
pub fn episode_seed(seed: u64, i: usize, k: u64) -> u64 {
    let base = seed.wrapping_add(i as u64);
    if k == 0 {
        return base;
    }
    // SplitMix64 of the pair.
    let mut z = base ^ k.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// One environment's slot: the env and its episode counter.
struct Slot {
    env: TrackingEnv,
    episodes: u64,
}

/// N tracking environments with same-step autoreset, stepped on a thread pool. Results do
/// not depend on the number of threads.
pub struct TrackingVecEnv {
    slots: Vec<Slot>,
    pool: rayon::ThreadPool,
    spec: ObsSpec,
    seed: u64,
    obs: Vec<u8>,
    final_obs: Vec<u8>,
    rewards: Vec<f32>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    masks: Vec<u8>,
    mid: Vec<f32>,
    errors: Vec<Option<String>>,
}

impl std::fmt::Debug for TrackingVecEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TrackingVecEnv")
            .field("num_envs", &self.slots.len())
            .field("threads", &self.pool.current_num_threads())
            .finish()
    }
}

impl TrackingVecEnv {
    /// `n` environments of `scenario` on `threads` threads.
    pub fn new(scenario: &Scenario, n: usize, threads: usize) -> Result<Self> {
        if n == 0 || threads == 0 {
            return Err(crate::Error::Config(
                "need at least one environment and one thread".into(),
            ));
        }
        let slots = (0..n)
            .map(|_| TrackingEnv::new(scenario.clone()).map(|env| Slot { env, episodes: 0 }))
            .collect::<Result<Vec<_>>>()?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| crate::Error::Config(format!("thread pool: {e}")))?;
        let c = &scenario.camera;
        let spec = ObsSpec {
            frames: 3,
            height: c.height as usize,
            width: c.width as usize,
            channels: 3,
            action_dim: scenario.action.dim(),
            depth_label: DEPTH_LABEL,
        };
        Ok(Self {
            pool,
            seed: 0,
            obs: vec![0; n * spec.obs_len()],
            final_obs: vec![0; n * spec.obs_len()],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            masks: vec![0; n * spec.mask_len()],
            mid: vec![0.0; n * spec.depth_label_len()],
            errors: vec![None; n],
            slots,
            spec,
        })
    }

    /// The environments (for diagnostics).
    pub fn envs(&self) -> impl Iterator<Item = &TrackingEnv> {
        self.slots.iter().map(|s| &s.env)
    }

    fn view(&self) -> VecStep<'_> {
        VecStep {
            obs: &self.obs,
            rewards: &self.rewards,
            terminated: &self.terminated,
            truncated: &self.truncated,
            final_obs: &self.final_obs,
            masks: &self.masks,
            log_motion_in_depth: &self.mid,
        }
    }

    fn first_error(&self) -> Result<(), EnvError> {
        match self
            .errors
            .iter()
            .enumerate()
            .find_map(|(i, e)| e.as_ref().map(|m| (i, m)))
        {
            Some((env, m)) => Err(EnvError {
                env,
                message: m.clone(),
            }),
            None => Ok(()),
        }
    }
}

impl VecEnv for TrackingVecEnv {
    fn num_envs(&self) -> usize {
        self.slots.len()
    }

    fn spec(&self) -> ObsSpec {
        self.spec
    }

    fn reset(&mut self, seed: u64) -> Result<VecStep<'_>, EnvError> {
        self.seed = seed;
        let spec = self.spec;
        let (ol, ml, dl) = (spec.obs_len(), spec.mask_len(), spec.depth_label_len());
        let slots = &mut self.slots;
        let (obs, masks, mid, rewards, errors) = (
            &mut self.obs,
            &mut self.masks,
            &mut self.mid,
            &mut self.rewards,
            &mut self.errors,
        );
        self.terminated.iter_mut().for_each(|t| *t = false);
        self.truncated.iter_mut().for_each(|t| *t = false);
        self.pool.install(|| {
            slots
                .par_iter_mut()
                .zip(obs.par_chunks_mut(ol))
                .zip(masks.par_chunks_mut(ml))
                .zip(mid.par_chunks_mut(dl))
                .zip(rewards.par_iter_mut())
                .zip(errors.par_iter_mut())
                .enumerate()
                .for_each(|(i, (((((slot, o), m), d), r), err))| {
                    slot.episodes = 0;
                    *r = 0.0;
                    *err = match slot.env.reset(episode_seed(seed, i, 0)) {
                        Ok((ob, _)) => {
                            ob.write_rgb(o);
                            ob.write_masks(m);
                            ob.write_log_motion_in_depth(d);
                            None
                        }
                        Err(e) => Some(e.to_string()),
                    };
                });
        });
        self.first_error()?;
        Ok(self.view())
    }

    fn step(&mut self, actions: &[f32]) -> Result<VecStep<'_>, EnvError> {
        let spec = self.spec;
        let a = spec.action_dim;
        if actions.len() != a * self.slots.len() {
            return Err(EnvError {
                env: 0,
                message: format!(
                    "expected {} action values, got {}",
                    a * self.slots.len(),
                    actions.len()
                ),
            });
        }
        let seed = self.seed;
        let (ol, ml, dl) = (spec.obs_len(), spec.mask_len(), spec.depth_label_len());
        let slots = &mut self.slots;
        let (obs, fin, masks, mid) = (
            &mut self.obs,
            &mut self.final_obs,
            &mut self.masks,
            &mut self.mid,
        );
        let (rewards, term, trunc, errors) = (
            &mut self.rewards,
            &mut self.terminated,
            &mut self.truncated,
            &mut self.errors,
        );
        self.pool.install(|| {
            slots
                .par_iter_mut()
                .zip(actions.par_chunks(a))
                .zip(obs.par_chunks_mut(ol))
                .zip(fin.par_chunks_mut(ol))
                .zip(masks.par_chunks_mut(ml))
                .zip(mid.par_chunks_mut(dl))
                .zip(rewards.par_iter_mut())
                .zip(term.par_iter_mut())
                .zip(trunc.par_iter_mut())
                .zip(errors.par_iter_mut())
                .enumerate()
                .for_each(
                    |(i, (((((((((slot, act), o), f), m), d), r), te), tr), err))| {
                        let mut run = || -> Result<()> {
                            let s = slot.env.step(act)?;
                            *r = s.reward as f32;
                            *te = s.terminated;
                            *tr = s.truncated;
                            if s.terminated || s.truncated {
                                s.obs.write_rgb(f);
                                slot.episodes += 1;
                                slot.env.reset(episode_seed(seed, i, slot.episodes))?;
                            }
                            let ob = slot.env.observation();
                            ob.write_rgb(o);
                            ob.write_masks(m);
                            ob.write_log_motion_in_depth(d);
                            Ok(())
                        };
                        *err = run().err().map(|e| e.to_string());
                    },
                );
        });
        self.first_error()?;
        Ok(self.view())
    }
}
