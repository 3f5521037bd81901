"""Stable-Baselines3 PPO with CnnPolicy on the Rust-threaded vector env."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("torch")
sb3 = pytest.importorskip("stable_baselines3")


def test_ppo_cnn_policy_trains_a_few_hundred_steps():
    from stable_baselines3.common.env_checker import check_env  # noqa: F401
    from stable_baselines3.common.vec_env import VecMonitor

    from uav_active_tracking.sb3 import SB3VecEnv

    env = VecMonitor(SB3VecEnv("train", num_envs=4, seed=0))
    model = sb3.PPO("CnnPolicy", env, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=512)
    assert model.num_timesteps >= 512
    obs = env.reset()
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (4, 2) and np.isfinite(action).all()


def test_sb3_adapter_reports_terminal_observations():
    from uav_active_tracking.sb3 import SB3VecEnv

    env = SB3VecEnv("train", num_envs=2, seed=3)
    obs = env.reset()
    assert obs.shape == (2, 9, 64, 64)
    for _ in range(600):
        env.step_async(np.ones((2, 2), np.float32))
        obs, rew, dones, infos = env.step_wait()
        if dones.any():
            i = int(np.flatnonzero(dones)[0])
            assert infos[i]["terminal_observation"].shape == (9, 64, 64)
            assert "TimeLimit.truncated" in infos[i]
            return
    pytest.fail("no episode ended under full-speed commands")
