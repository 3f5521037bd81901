"""A Stable-Baselines3 ``VecEnv`` over :class:`~uav_active_tracking.TrackingVectorEnv`.

SB3 takes its own vector-env interface rather than Gymnasium's; this adapter gives it
the Rust-threaded environments directly (no ``SubprocVecEnv``)::

    from stable_baselines3 import PPO
    from uav_active_tracking.sb3 import SB3VecEnv

    env = SB3VecEnv("train", num_envs=8, seed=0)   # observations (9, 64, 64): CnnPolicy
    PPO("CnnPolicy", env, n_steps=128).learn(10_000)

SB3's conventions: ``dones = terminated | truncated``; ``infos[i]["terminal_observation"]``
holds the ended episode's last observation and ``infos[i]["TimeLimit.truncated"]`` says
whether the step limit cut it.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from .envs import TrackingVectorEnv


class SB3VecEnv(VecEnv):
    """``num_envs`` tracking environments for Stable-Baselines3 (``layout="chw"`` by
    default, what ``CnnPolicy`` expects)."""

    def __init__(
        self,
        scenario: str = "train",
        num_envs: int = 8,
        *,
        seed: int | None = None,
        threads: int | None = None,
        layout: str = "chw",
    ) -> None:
        self.venv = TrackingVectorEnv(scenario, num_envs, threads=threads, layout=layout)
        self.render_mode = None
        super().__init__(
            num_envs, self.venv.single_observation_space, self.venv.single_action_space
        )
        if seed is not None:
            self.seed(seed)
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        seed = self._seeds[0]
        obs, _ = self.venv.reset(seed=None if seed is None else int(seed))
        self._reset_seeds()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float32)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait called without step_async")
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        self._actions = None
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = info["final_obs"][i]
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            infos[i]["end_reason"] = info["final_info"]["end_reason"][i]
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        if attr_name == "render_mode":
            return [None] * len(self._indices(indices))
        value = getattr(self.venv, attr_name)
        return [value] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        raise AttributeError(
            f"the Rust environments have no settable attribute {attr_name!r}; "
            "make a new SB3VecEnv with another scenario instead"
        )

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        raise AttributeError(f"the Rust environments have no method {method_name!r}")

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices
