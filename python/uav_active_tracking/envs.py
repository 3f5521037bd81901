"""Gymnasium classes over the native environments.

Observation layouts (``layout=``):

- ``"frames"`` (default): ``(3, H, W, 3)`` uint8, the three frames oldest first, each
  row-major RGB: the Rust environment's own layout, written once per step, no reshuffle;
- ``"chw"``: ``(9, H, W)``, frame-major channels (``3 * frame + colour``): what
  Stable-Baselines3's ``CnnPolicy`` and most PyTorch code take;
- ``"hwc"``: ``(H, W, 9)``, the same channels last.

Seeding follows Gymnasium: ``reset(seed=s)`` starts the episode the Rust environment starts
with seed ``s``; later resets without a seed continue deterministically (episode ``k``
uses ``episode_seed(s, 0, k)``, the vector environment's rule for its environment 0).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _native

LAYOUTS = ("frames", "chw", "hwc")


def _obs_shape(frames: tuple[int, int, int, int], layout: str) -> tuple[int, ...]:
    f, h, w, c = frames
    if layout == "frames":
        return (f, h, w, c)
    if layout == "chw":
        return (f * c, h, w)
    if layout == "hwc":
        return (h, w, f * c)
    raise ValueError(f"layout must be one of {LAYOUTS}, got {layout!r}")


def _to_layout(obs: np.ndarray, layout: str) -> np.ndarray:
    """Re-lays ``(..., 3, H, W, 3)`` observations (a copy unless ``frames``)."""
    if layout == "frames":
        return obs
    lead = obs.shape[:-4]
    f, h, w, c = obs.shape[-4:]
    n = len(lead)
    if layout == "chw":
        axes = (*range(n), n, n + 3, n + 1, n + 2)
        return np.ascontiguousarray(obs.transpose(axes)).reshape(*lead, f * c, h, w)
    axes = (*range(n), n + 1, n + 2, n, n + 3)
    return np.ascontiguousarray(obs.transpose(axes)).reshape(*lead, h, w, f * c)


def _action_space(dim: int) -> spaces.Box:
    return spaces.Box(-1.0, 1.0, shape=(dim,), dtype=np.float32)


class TrackingEnv(gym.Env):
    """One tracking environment: a quadrotor with its PID, a walking person, the camera.

    Actions are normalised to [-1, 1] (``velocity`` scenarios: forward speed and yaw rate,
    scaled by the scenario's ``c_fb`` and ``c_yaw``; ``motor`` scenarios: four rotor
    thrusts). An episode terminates when the person leaves the view or the distance band,
    the vehicle crashes, or the person reaches the end of the path (``info["end_reason"]``
    says which); it is truncated at the scenario's step limit. ``info`` carries the free
    labels of the current observation (``mask``: the target mask of each frame;
    ``log_motion_in_depth``: the 12x12 label of Eq. 19) and the true state (``rho``,
    ``phi``, ``distance_error``, ``yaw_error``, ``target_pixels``, ``altitude``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        scenario: str = "train",
        *,
        seed: int | None = None,
        layout: str = "frames",
        render_mode: str | None = None,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self._native = _native.Env(str(scenario))
        self.scenario = str(scenario)
        self.layout = layout
        self.render_mode = render_mode
        self.observation_space = spaces.Box(
            0, 255, shape=_obs_shape(self._native.obs_shape, layout), dtype=np.uint8
        )
        self.action_space = _action_space(self._native.action_dim)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self._native.control_period)}
        self._base = None if seed is None else int(seed)
        self._episode = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            self._base, self._episode = int(seed), 0
        elif self._base is None:
            self._base, self._episode = int(self.np_random.integers(0, 2**63 - 1)), 0
        episode = _native.episode_seed(self._base, 0, self._episode)
        self._episode += 1
        obs, info = self._native.reset(episode)
        # A u64: as numpy.uint64, so that vector wrappers batch it (a Python int above
        # 2**63 overflows their int64 arrays).
        info["episode_seed"] = np.uint64(episode)
        return _to_layout(obs, self.layout), info

    def step(self, action):
        a = np.ascontiguousarray(np.asarray(action, dtype=np.float32).reshape(-1))
        obs, reward, terminated, truncated, info = self._native.step(a)
        return _to_layout(obs, self.layout), reward, terminated, truncated, info

    def expert_action(self) -> np.ndarray:
        """The privileged oracle's action now (velocity scenarios), the teacher of
        imitation; call it once per step."""
        return self._native.expert_action()

    def render(self):
        if self.render_mode == "rgb_array":
            return self._native.render()
        return None


class TrackingVectorEnv(VectorEnv):
    """``num_envs`` tracking environments stepped by Rust threads (not Python processes).

    Autoreset is Gymnasium's ``SAME_STEP``: an environment whose episode ends in a step
    is reset within it; ``obs`` holds the new episode's first observation and
    ``info["final_obs"]`` / ``info["final_info"]`` the ended one's (masked by
    ``info["_final_obs"]``). ``reset(seed=s)`` seeds environment ``i`` with ``s + i``.
    With ``copy=False`` observations are a read-only view of the Rust buffer that the next
    ``step`` overwrites (``frames`` layout only; no copy per step).
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        scenario: str = "train",
        num_envs: int = 8,
        *,
        seed: int | None = None,
        threads: int | None = None,
        layout: str = "frames",
        copy: bool = True,
    ) -> None:
        if not copy and layout != "frames":
            raise ValueError("copy=False needs layout='frames' (other layouts re-lay the data)")
        self._native = _native.VecEnv(str(scenario), int(num_envs), threads)
        self.scenario = str(scenario)
        self.num_envs = int(num_envs)
        self.layout = layout
        self.copy = copy
        self.single_observation_space = spaces.Box(
            0, 255, shape=_obs_shape(self._native.obs_shape, layout), dtype=np.uint8
        )
        self.single_action_space = _action_space(self._native.action_dim)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {
            **self.metadata,
            "render_fps": round(1.0 / self._native.control_period),
        }
        self._next_seed = None if seed is None else int(seed)

    @property
    def threads(self) -> int:
        """Rust threads stepping the environments."""
        return self._native.threads

    def reset(self, *, seed=None, options: dict[str, Any] | None = None):
        if isinstance(seed, (list, tuple)):
            if len(seed) != self.num_envs or any(
                s != seed[0] + i for i, s in enumerate(seed)
            ):
                raise ValueError(
                    "a list of seeds must be consecutive (environment i uses seed[0] + i)"
                )
            seed = seed[0]
        if seed is None:
            seed = self._next_seed
        self._next_seed = None
        if seed is None:
            seed = int(np.random.default_rng().integers(0, 2**62))
        self._np_random, self._np_random_seed = gym.utils.seeding.np_random(int(seed))
        obs, info = self._native.reset(int(seed), self.copy)
        return _to_layout(obs, self.layout), info

    def step(self, actions):
        a = np.ascontiguousarray(
            np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1)
        )
        obs, rewards, terminated, truncated, info = self._native.step(a, self.copy)
        if "final_obs" in info and self.layout != "frames":
            info["final_obs"] = np.array(
                [None if o is None else _to_layout(o, self.layout) for o in info["final_obs"]],
                dtype=object,
            )
        return (
            _to_layout(obs, self.layout),
            rewards.astype(np.float64),
            terminated,
            truncated,
            info,
        )

    def expert_actions(self) -> np.ndarray:
        """The privileged oracle's actions, ``(num_envs, 2)`` (velocity scenarios)."""
        return self._native.expert_actions()


def make(scenario: str = "train", *, seed: int | None = None, **kwargs) -> TrackingEnv:
    """A :class:`TrackingEnv` of a shipped scenario (``"train"``, ``"eval-25m"``,
    ``"eval-25m-fixed-colours"``) or a scenario TOML file; ``seed`` seeds the first reset
    when ``reset`` is called without one."""
    return TrackingEnv(scenario, seed=seed, **kwargs)


def make_vec(
    num_envs: int, scenario: str = "train", *, seed: int | None = None, **kwargs
) -> TrackingVectorEnv:
    """A :class:`TrackingVectorEnv` of ``num_envs`` environments of ``scenario``."""
    return TrackingVectorEnv(scenario, num_envs, seed=seed, **kwargs)
