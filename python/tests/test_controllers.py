"""Every controller of the benchmark as a Python policy: the same episodes as the Rust
`tracking-bench rollout`, the oracle's actions equal to the env's expert, typed errors."""

from __future__ import annotations

import re

import numpy as np
import pytest

import uav_active_tracking as uat
from conftest import run_program, rust_program


def fly(name: str, seed: int, scenario: str = "train") -> tuple[int, float]:
    """One episode of `name` on `scenario` from `seed`: (steps, return)."""
    env = uat.make(scenario, seed=seed)
    ctrl = uat.Controller(name, scenario)
    obs, info = env.reset()
    ctrl.reset(obs, info)
    total, steps = 0.0, 0
    while True:
        obs, r, term, trunc, info = env.step(ctrl.act(obs, info))
        total += r
        steps += 1
        if term or trunc:
            return steps, total


def test_names_cover_the_registry():
    names = uat.Controller.names()
    for n in ["learned", "kcf", "mil", "mil-grey", "oracle", "hover"]:
        assert n in names
    assert uat.Controller("oracle").privileged
    assert not uat.Controller("kcf").privileged


@pytest.mark.parametrize("name", ["oracle", "kcf", "mil-grey", "hover", "learned"])
def test_python_episodes_match_the_rust_rollout(name):
    seed = 11
    steps, ret = fly(name, seed)
    out = run_program(
        rust_program("bin", "tracking-bench"),
        "rollout",
        "--controller",
        name,
        "--scenario",
        "train",
        "--episodes",
        "1",
        "--seed",
        str(seed),
        "--out",
        "target/py-rollout",
    )
    m = re.search(r"episode 0: steps=(\d+) success=\w+ return=(-?[\d.]+)", out)
    assert m, out
    assert steps == int(m.group(1)), (name, steps, out)
    assert f"{ret:.1f}" == m.group(2), (name, ret, out)


def test_the_oracle_acts_as_the_envs_expert():
    env = uat.make("train", seed=4)
    ctrl = uat.Controller("oracle")
    obs, info = env.reset()
    ctrl.reset(obs, info)
    for _ in range(30):
        a = ctrl.act(obs, info)
        assert np.array_equal(a, env.unwrapped.expert_action())
        obs, _, term, trunc, info = env.step(a)
        assert not (term or trunc)


def test_bad_input_is_a_typed_error():
    with pytest.raises(uat.TrackingError, match="unknown controller"):
        uat.Controller("no-such-controller")
    env = uat.make("train", seed=1)
    obs, info = env.reset()
    ctrl = uat.Controller("kcf")
    with pytest.raises(uat.TrackingError, match="shape"):
        ctrl.act(obs[:, :32], info)
    bad = dict(info, attitude=np.array([1.0, 1.0, 0.0, 0.0]))
    with pytest.raises(uat.TrackingError, match="unit quaternion"):
        ctrl.act(obs, bad)
    missing = {k: v for k, v in info.items() if k != "rho"}
    with pytest.raises(uat.TrackingError, match="rho"):
        uat.Controller("oracle").act(obs, missing)
    nan = dict(info, altitude=float("nan"))
    with pytest.raises(uat.TrackingError, match="altitude"):
        ctrl.act(obs, nan)
