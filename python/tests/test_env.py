"""The single environment: Gymnasium's checker, spaces, info, errors, seeding."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import uav_active_tracking as uat
from conftest import fnv1a, run_program, rust_program


@pytest.mark.parametrize("layout", ["frames", "chw", "hwc"])
def test_check_env_passes(layout):
    env = uat.make("train", layout=layout, render_mode="rgb_array")
    check_env(env.unwrapped)


@pytest.mark.parametrize(
    "layout,shape", [("frames", (3, 64, 64, 3)), ("chw", (9, 64, 64)), ("hwc", (64, 64, 9))]
)
def test_layouts_hold_the_same_pixels(layout, shape):
    ref = uat.make("train", seed=5)
    env = uat.make("train", seed=5, layout=layout)
    a, _ = ref.reset()
    b, _ = env.reset()
    assert b.shape == shape and b.dtype == np.uint8
    if layout == "chw":
        # channel 3 * frame + colour
        assert np.array_equal(b[3 * 2 + 1], a[2, :, :, 1])
    elif layout == "hwc":
        assert np.array_equal(b[:, :, 3 * 1 + 2], a[1, :, :, 2])


def test_info_has_the_labels_and_the_true_errors():
    env = uat.make("train", seed=1)
    _, info = env.reset()
    _, r, term, trunc, info = env.step(env.action_space.sample())
    assert info["mask"].shape == (3, 64, 64) and info["mask"].dtype == np.uint8
    assert set(np.unique(info["mask"])) <= {0, 1}
    assert info["log_motion_in_depth"].shape == (12, 12)
    assert abs(info["distance_error"] - (info["rho"] - 3.0)) < 1e-12
    assert info["yaw_error"] == info["phi"]
    # Eq. 12 from the true state.
    expected = 0.5 * np.exp(-abs(info["rho"] - 3.0) / 0.5) + 0.5 * np.exp(-abs(info["phi"]) / 0.5)
    assert abs(r - expected) < 1e-9


def test_episode_ends_are_terminated_or_truncated():
    env = uat.make("train", seed=2)
    env.reset()
    for _ in range(3000):
        _, _, term, trunc, info = env.step(np.array([1.0, 1.0], np.float32))
        if term or trunc:
            break
    assert term != trunc
    assert info["end_reason"] in {"out_of_view", "distance", "crash", "target_finished", "step_limit"}
    with pytest.raises(uat.TrackingError, match="reset"):
        env.step(np.zeros(2, np.float32))


def test_bad_input_is_a_typed_error():
    with pytest.raises(uat.TrackingError, match="train"):
        uat.make("no-such-scenario")
    env = uat.make("train", seed=0)
    with pytest.raises(uat.TrackingError, match="reset"):
        env.step(np.zeros(2, np.float32))
    env.reset()
    with pytest.raises(uat.TrackingError, match="NaN"):
        env.step(np.array([np.nan, 0.0], np.float32))
    with pytest.raises(uat.TrackingError, match="expected 2"):
        env.step(np.zeros(3, np.float32))
    with pytest.raises(ValueError, match="layout"):
        uat.make("train", layout="nchw")


def test_a_scenario_file_loads_and_bad_files_name_the_key(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(uat.shipped_scenario_toml("train"))
    a, _ = uat.make(str(p), seed=0).reset()
    b, _ = uat.make("train", seed=0).reset()
    assert np.array_equal(a, b)
    bad = tmp_path / "bad.toml"
    bad.write_text(uat.shipped_scenario_toml("train") + "\nno_such_key = 1\n")
    with pytest.raises(uat.TrackingError, match="no_such_key"):
        uat.make(str(bad))


def test_registered_with_gymnasium():
    import gymnasium as gym

    env = gym.make("uav_active_tracking/Tracking-v0", scenario="eval-25m")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (3, 64, 64, 3)
    check_env(env.unwrapped)
    venv = gym.make_vec("uav_active_tracking/Tracking-v0", num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(venv.unwrapped, uat.TrackingVectorEnv) and venv.num_envs == 3


def test_same_seed_same_episode_and_reset_sequence_continues():
    a = uat.make("train")
    b = uat.make("train")
    oa, _ = a.reset(seed=11)
    ob, _ = b.reset(seed=11)
    assert np.array_equal(oa, ob)
    for _ in range(20):
        act = a.action_space.sample()
        ra = a.step(act)
        rb = b.step(act)
        assert np.array_equal(ra[0], rb[0]) and ra[1] == rb[1]
    # Unseeded resets continue the seeded sequence identically.
    assert np.array_equal(a.reset()[0], b.reset()[0])
    assert a.reset()[1]["episode_seed"] == uat.episode_seed(11, 0, 2)


def test_same_seed_gives_the_rust_envs_observations():
    """The digest of every observation of an oracle-flown episode equals the Rust env's
    (`examples/episode_digest.rs`), step by step."""
    seed, steps = 7, 60
    digest = rust_program("example", "episode_digest")
    lines = run_program(digest, "train", str(seed), str(steps))
    rust = [line.split() for line in lines.strip().splitlines()]
    env = uat.make("train")
    obs, info = env.reset(seed=seed)
    rows = [["0", "0", "false", "false", f"{fnv1a(obs.tobytes()):016x}", f"{fnv1a(info['mask'].tobytes()):016x}"]]
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(env.expert_action())
        rows.append(
            [
                str(info["step"]),
                f"{r:.9f}",
                str(term).lower(),
                str(trunc).lower(),
                f"{fnv1a(obs.tobytes()):016x}",
                f"{fnv1a(info['mask'].tobytes()):016x}",
            ]
        )
        if term or trunc:
            break
    assert rows == rust


def test_gymnasiums_own_vector_envs_batch_the_info():
    """SyncVectorEnv over make(): every info value batches (the u64 episode seed too)."""
    import gymnasium as gym

    venv = gym.vector.SyncVectorEnv([lambda: uat.make("train") for _ in range(2)])
    _, info = venv.reset(seed=2**63 + 5)
    assert info["episode_seed"].dtype == np.uint64
    venv.step(venv.action_space.sample())


def test_motor_scenarios_take_four_thrusts(tmp_path):
    p = tmp_path / "motor.toml"
    p.write_text('action = "motor"\n' + uat.shipped_scenario_toml("train"))
    env = uat.make(str(p), seed=0)
    assert env.action_space.shape == (4,)
    env.reset()
    # Hover-ish thrust for a few steps, then the wrong size is an error.
    for _ in range(3):
        env.step(np.zeros(4, np.float32))
    with pytest.raises(uat.TrackingError, match="expected 4"):
        env.step(np.zeros(2, np.float32))
    with pytest.raises(uat.TrackingError, match="motor"):
        env.expert_action()
    venv = uat.make_vec(2, str(p), seed=0)
    assert venv.single_action_space.shape == (4,)
