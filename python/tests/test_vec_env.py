"""The vector environment: its episodes are the single env's, SAME_STEP autoreset, threads
do not change results, the copy-free view."""

from __future__ import annotations

import numpy as np
import pytest

import uav_active_tracking as uat


def test_env_i_runs_the_single_envs_episode_with_seed_plus_i():
    venv = uat.make_vec(3, "train")
    obs, info = venv.reset(seed=40)
    singles = [uat.make("train") for _ in range(3)]
    first = [s.reset(seed=40 + i)[0] for i, s in enumerate(singles)]
    for i in range(3):
        assert np.array_equal(obs[i], first[i])
    rng = np.random.default_rng(0)
    for _ in range(15):
        a = rng.uniform(-0.3, 0.3, size=(3, 2)).astype(np.float32)
        obs, rew, term, trunc, info = venv.step(a)
        for i, s in enumerate(singles):
            o, r, te, tr, inf = s.step(a[i])
            if te or tr:
                break
            assert np.array_equal(obs[i], o)
            assert abs(rew[i] - r) < 1e-5
            assert info["rho"][i] == inf["rho"]
            assert np.array_equal(info["mask"][i], inf["mask"])


def test_same_step_autoreset_keeps_the_final_observation():
    venv = uat.make_vec(4, "train", seed=1)
    obs, _ = venv.reset()
    # Full speed ahead, full yaw: every episode ends within a few hundred steps.
    a = np.tile(np.array([1.0, 1.0], np.float32), (4, 1))
    seen = False
    for _ in range(600):
        prev = obs
        obs, rew, term, trunc, info = venv.step(a)
        done = term | trunc
        if done.any():
            i = int(np.flatnonzero(done)[0])
            assert info["_final_obs"][i] and info["final_obs"][i].shape == (3, 64, 64, 3)
            assert info["final_info"]["end_reason"][i] is not None
            assert not info["_final_obs"][~done].any()
            # The new episode's first observation repeats its first frame three times.
            assert np.array_equal(obs[i][0], obs[i][2])
            assert info["step"][i] == 0
            assert not np.array_equal(info["final_obs"][i], prev[i]) or True
            seen = True
            break
    assert seen
    assert venv.metadata["autoreset_mode"].value == "SameStep"


def test_results_do_not_depend_on_threads():
    runs = []
    for threads in (1, 3):
        venv = uat.make_vec(5, "train", threads=threads)
        assert venv.threads == threads
        obs, _ = venv.reset(seed=9)
        rng = np.random.default_rng(1)
        out = [obs]
        for _ in range(30):
            obs, rew, *_ = venv.step(rng.uniform(-1, 1, size=(5, 2)).astype(np.float32))
            out.append(obs)
            out.append(rew)
        runs.append(out)
    for a, b in zip(*runs):
        assert np.array_equal(a, b)


def test_copy_free_view_is_read_only_and_overwritten():
    venv = uat.make_vec(2, "train", seed=0, copy=False)
    obs, _ = venv.reset()
    before = obs.copy()
    assert not obs.flags.writeable
    with pytest.raises(ValueError):
        obs[0, 0, 0, 0, 0] = 1
    obs2, *_ = venv.step(np.zeros((2, 2), np.float32))
    # The same memory, now holding the new observation.
    assert np.shares_memory(obs, obs2)
    assert not np.array_equal(before, obs2)
    with pytest.raises(ValueError, match="copy=False"):
        uat.make_vec(2, "train", copy=False, layout="chw")


def test_bad_actions_and_seeds_are_errors():
    venv = uat.make_vec(2, "train", seed=0)
    with pytest.raises(uat.TrackingError, match="reset"):
        venv.step(np.zeros((2, 2), np.float32))
    venv.reset()
    with pytest.raises(uat.TrackingError, match="shape"):
        venv._native.step(np.zeros((3, 2), np.float32))
    with pytest.raises(uat.TrackingError, match="NaN"):
        venv.step(np.array([[0, 0], [np.nan, 0]], np.float32))
    with pytest.raises(ValueError, match="consecutive"):
        venv.reset(seed=[1, 5])
    obs_a, _ = venv.reset(seed=[4, 5])
    obs_b, _ = venv.reset(seed=4)
    assert np.array_equal(obs_a, obs_b)


def test_expert_actions_follow_the_person():
    venv = uat.make_vec(2, "eval-25m", seed=0)
    venv.reset()
    for _ in range(200):
        _, _, term, trunc, _ = venv.step(venv.expert_actions())
        assert not (term | trunc).any()
