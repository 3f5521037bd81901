//! [`TrackingVecEnv`]: N environments stepped in parallel, implementing [`ppo_aux::VecEnv`].

use ppo_aux::{EnvError, ObsSpec, VecEnv, VecStep};

use crate::env::{DEPTH_LABEL, StepInfo, TrackingEnv};
use crate::error::Result;
use crate::frame_stack::FrameStack;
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

/// A contiguous group of environments and their parts of the batch buffers.
struct Group<'a> {
    base: usize,
    slots: &'a mut [Slot],
    actions: &'a [f32],
    obs: &'a mut [u8],
    fin: &'a mut [u8],
    masks: &'a mut [u8],
    mid: &'a mut [f32],
    rewards: &'a mut [f32],
    term: &'a mut [bool],
    trunc: &'a mut [bool],
    final_infos: &'a mut [StepInfo],
    errors: &'a mut [Option<String>],
}

/// Whether a group steps or resets.
#[derive(Clone, Copy)]
enum Op {
    Reset,
    Step,
}

impl Group<'_> {
    /// Steps (or resets) every environment of the group on the calling thread.
    fn run(self, op: Op, spec: &ObsSpec, stack: FrameStack, seed: u64) {
        let (ol, ml, dl, a) = (
            spec.obs_len(),
            spec.mask_len(),
            spec.depth_label_len(),
            spec.action_dim,
        );
        for (k, slot) in self.slots.iter_mut().enumerate() {
            let i = self.base + k;
            let o = &mut self.obs[k * ol..(k + 1) * ol];
            let result = (|| -> Result<()> {
                match op {
                    Op::Reset => {
                        slot.episodes = 0;
                        self.rewards[k] = 0.0;
                        self.term[k] = false;
                        self.trunc[k] = false;
                        slot.env.reset(episode_seed(seed, i, 0))?;
                    }
                    Op::Step => {
                        let s = slot.env.step(&self.actions[k * a..(k + 1) * a])?;
                        self.rewards[k] = s.reward as f32;
                        self.term[k] = s.terminated;
                        self.trunc[k] = s.truncated;
                        let info = s.info;
                        if self.term[k] || self.trunc[k] {
                            stack.write_rgb(
                                &slot.env.sensors(),
                                &mut self.fin[k * ol..(k + 1) * ol],
                            );
                            self.final_infos[k] = info;
                            slot.episodes += 1;
                            slot.env.reset(episode_seed(seed, i, slot.episodes))?;
                        }
                    }
                }
                stack.write_rgb(&slot.env.sensors(), o);
                let ob = slot.env.observation();
                ob.write_masks_stacked(stack, &mut self.masks[k * ml..(k + 1) * ml]);
                ob.write_log_motion_in_depth(&mut self.mid[k * dl..(k + 1) * dl]);
                Ok(())
            })();
            self.errors[k] = result.err().map(|e| e.to_string());
        }
    }
}

/// N tracking environments with same-step autoreset, stepped on `threads` threads: the
/// environments are split into contiguous groups, the calling thread steps the first group
/// and a pool of `threads - 1` workers the others. Results do not depend on the number of
/// threads.
pub struct TrackingVecEnv {
    slots: Vec<Slot>,
    /// `threads - 1` workers; `None` for one thread.
    pool: Option<rayon::ThreadPool>,
    threads: usize,
    spec: ObsSpec,
    stack: FrameStack,
    seed: u64,
    obs: Vec<u8>,
    final_obs: Vec<u8>,
    rewards: Vec<f32>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    /// The last step's information of environments whose episode ended in it.
    final_infos: Vec<StepInfo>,
    masks: Vec<u8>,
    mid: Vec<f32>,
    errors: Vec<Option<String>>,
    /// The oracle of each environment: the teacher of [`VecEnv::expert_actions`].
    oracles: Vec<crate::Oracle>,
}

impl std::fmt::Debug for TrackingVecEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TrackingVecEnv")
            .field("num_envs", &self.slots.len())
            .field("threads", &self.threads)
            .finish()
    }
}

impl TrackingVecEnv {
    /// `n` environments of `scenario` on `threads` threads.
    pub fn new(scenario: &Scenario, n: usize, threads: usize) -> Result<Self> {
        let envs = (0..n)
            .map(|_| TrackingEnv::new(scenario.clone()))
            .collect::<Result<Vec<_>>>()?;
        Self::from_envs(envs, threads)
    }

    /// Environments built by the caller (with their own [`Parts`](crate::Parts), say) on
    /// `threads` threads; they must share one scenario's observation and action shapes.
    pub fn from_envs(envs: Vec<TrackingEnv>, threads: usize) -> Result<Self> {
        let n = envs.len();
        if n == 0 || threads == 0 {
            return Err(crate::Error::Config(
                "need at least one environment and one thread".into(),
            ));
        }
        let scenario = envs[0].scenario().clone();
        // Each environment's own oracle: scenarios may differ in command scales and gains.
        let oracles = envs
            .iter()
            .map(|e| crate::Oracle::for_scenario(e.scenario()))
            .collect();
        let shape = |e: &TrackingEnv| {
            let s = e.scenario();
            (s.camera.width, s.camera.height, s.action)
        };
        if envs.iter().any(|e| shape(e) != shape(&envs[0])) {
            return Err(crate::Error::Config(
                "the environments differ in image size or action mode".into(),
            ));
        }
        let slots: Vec<Slot> = envs
            .into_iter()
            .map(|env| Slot { env, episodes: 0 })
            .collect();
        let scenario = &scenario;
        let threads = threads.min(n);
        let pool = if threads == 1 {
            None
        } else {
            Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads - 1)
                    .build()
                    .map_err(|e| crate::Error::Config(format!("thread pool: {e}")))?,
            )
        };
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
            threads,
            stack: FrameStack::PAPER,
            seed: 0,
            obs: vec![0; n * spec.obs_len()],
            final_obs: vec![0; n * spec.obs_len()],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            final_infos: vec![StepInfo::default(); n],
            masks: vec![0; n * spec.mask_len()],
            mid: vec![0.0; n * spec.depth_label_len()],
            errors: vec![None; n],
            oracles,
            slots,
            spec,
        })
    }

    /// Observations stacking `stack`'s frames (the paper's three by default): the spec's
    /// `frames`, the observation and mask buffers follow. Set it before the first reset;
    /// the buffers hold zeros until then.
    pub fn with_frame_stack(mut self, stack: FrameStack) -> Self {
        self.stack = stack;
        self.spec.frames = stack.frames();
        let n = self.slots.len();
        self.obs = vec![0; n * self.spec.obs_len()];
        self.final_obs = vec![0; n * self.spec.obs_len()];
        self.masks = vec![0; n * self.spec.mask_len()];
        self
    }

    /// The frames each observation stacks.
    pub fn frame_stack(&self) -> FrameStack {
        self.stack
    }

    /// The oracle of each environment, the teacher of `expert_actions` (to change its
    /// gains, say, from those of its scenario's `[oracle]`).
    pub fn oracles_mut(&mut self) -> &mut [crate::Oracle] {
        &mut self.oracles
    }

    /// The environments (for diagnostics and for controllers that read their state).
    pub fn envs(&self) -> impl Iterator<Item = &TrackingEnv> {
        self.slots.iter().map(|s| &s.env)
    }

    /// The information of each environment's current observation (after an automatic
    /// reset, the new episode's first).
    pub fn infos(&self) -> impl Iterator<Item = &StepInfo> {
        self.slots.iter().map(|s| s.env.info())
    }

    /// The last step's information of each environment whose episode ended in the latest
    /// [`VecEnv::step`] (the companion of `final_obs`; stale where the episode did not end).
    pub fn final_infos(&self) -> &[StepInfo] {
        &self.final_infos
    }

    /// The buffers of the latest [`VecEnv::reset`] or [`VecEnv::step`]: what that call
    /// returned, readable again without stepping.
    pub fn last(&self) -> VecStep<'_> {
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

    /// Runs `op` over every environment, in groups across the threads.
    fn run(&mut self, op: Op, actions: &[f32]) {
        let (spec, stack) = (self.spec, self.stack);
        let seed = self.seed;
        let n = self.slots.len();
        let g = n.div_ceil(self.threads);
        let (ol, ml, dl, a) = (
            spec.obs_len(),
            spec.mask_len(),
            spec.depth_label_len(),
            spec.action_dim,
        );
        // Actions are absent on reset: give every group an empty slice.
        let action_chunks: Box<dyn Iterator<Item = &[f32]>> = if actions.is_empty() {
            Box::new(std::iter::repeat_n(&[][..], n.div_ceil(g)))
        } else {
            Box::new(actions.chunks(g * a))
        };
        let mut groups = self
            .slots
            .chunks_mut(g)
            .zip(action_chunks)
            .zip(self.obs.chunks_mut(g * ol))
            .zip(self.final_obs.chunks_mut(g * ol))
            .zip(self.masks.chunks_mut(g * ml))
            .zip(self.mid.chunks_mut(g * dl))
            .zip(self.rewards.chunks_mut(g))
            .zip(self.terminated.chunks_mut(g))
            .zip(self.truncated.chunks_mut(g))
            .zip(self.final_infos.chunks_mut(g))
            .zip(self.errors.chunks_mut(g))
            .enumerate()
            .map(
                |(
                    k,
                    (
                        (
                            (
                                (((((((slots, actions), obs), fin), masks), mid), rewards), term),
                                trunc,
                            ),
                            final_infos,
                        ),
                        errors,
                    ),
                )| Group {
                    base: k * g,
                    slots,
                    actions,
                    obs,
                    fin,
                    masks,
                    mid,
                    rewards,
                    term,
                    trunc,
                    final_infos,
                    errors,
                },
            );
        match &self.pool {
            None => groups.for_each(|grp| grp.run(op, &spec, stack, seed)),
            Some(pool) => pool.in_place_scope(|s| {
                let first = groups.next();
                for grp in groups {
                    s.spawn(move |_| grp.run(op, &spec, stack, seed));
                }
                if let Some(grp) = first {
                    grp.run(op, &spec, stack, seed);
                }
            }),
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
        self.run(Op::Reset, &[]);
        self.first_error()?;
        Ok(self.last())
    }

    fn step(&mut self, actions: &[f32]) -> Result<VecStep<'_>, EnvError> {
        let a = self.spec.action_dim;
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
        self.run(Op::Step, actions);
        self.first_error()?;
        Ok(self.last())
    }

    /// The oracle's actions (velocity mode only): a PD on the true distance and bearing.
    fn expert_actions(&mut self, out: &mut [f32]) -> Result<(), EnvError> {
        let n = self.slots.len();
        if self.spec.action_dim != 2 || out.len() != 2 * n {
            return Err(EnvError {
                env: 0,
                message: format!(
                    "the oracle gives 2 actions per environment (velocity mode); asked for {} values of {} environments with {} actions each",
                    out.len(),
                    n,
                    self.spec.action_dim
                ),
            });
        }
        for ((slot, o), a) in self
            .slots
            .iter()
            .zip(self.oracles.iter_mut())
            .zip(out.chunks_mut(2))
        {
            if slot.env.info().step == 0 {
                o.reset();
            }
            a.copy_from_slice(&o.act(slot.env.info()));
        }
        Ok(())
    }
}

/// Fills `actions` (2 per environment) with the oracles' actions for every environment of
/// a batch, resetting an oracle when its environment has just started an episode.
pub fn oracle_actions(venv: &TrackingVecEnv, oracles: &mut [crate::Oracle], actions: &mut [f32]) {
    for ((env, o), a) in venv
        .envs()
        .zip(oracles.iter_mut())
        .zip(actions.chunks_mut(2))
    {
        if env.info().step == 0 {
            o.reset();
        }
        a.copy_from_slice(&o.act(env.info()));
    }
}
