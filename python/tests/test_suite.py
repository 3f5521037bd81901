"""The realistic suite's scenarios from Python: made by name, the per-step metrics in
`info`, the same episode (and metrics) as the Rust `tracking-bench rollout`."""

from __future__ import annotations

import csv

import numpy as np
import pytest

import uav_active_tracking as uat
from conftest import REPO, run_program, rust_program

SPLITS = [
    "suite-single",
    "suite-hairpin",
    "suite-distractors",
    "suite-lookalike",
    "suite-occlusion-light",
]


def test_the_suite_scenarios_are_shipped():
    for name in SPLITS:
        assert name in uat.shipped_scenarios()


@pytest.mark.parametrize("name", SPLITS)
def test_info_carries_the_suite_metrics(name):
    env = uat.make(name, seed=3)
    ctrl = uat.Controller("oracle", name)
    obs, info = env.reset()
    ctrl.reset(obs, info)
    for key in ["tracked", "lost_steps", "distractor_centred", "nearest_person",
                "collision", "unoccluded_pixels"]:
        assert key in info, key
    # The nearest other person: never on the one-person splits; on the others while
    # someone else is in the scene.
    alone = name in ("suite-single", "suite-hairpin")
    seen_other = False
    tracked = 0
    while True:
        obs, _, term, trunc, info = env.step(ctrl.act(obs, info))
        assert info["target_pixels"] <= info["unoccluded_pixels"] or info["unoccluded_pixels"] == 0
        assert info["nearest_person"] >= 0.0
        # Someone no nearer than the nearest person of all.
        assert ("nearest_other_distance" in info) == ("nearest_other_bearing" in info)
        if "nearest_other_distance" in info:
            seen_other = True
            assert info["nearest_other_distance"] >= info["nearest_person"] - 1e-9
        tracked += bool(info["tracked"])
        if term or trunc:
            break
    assert info["end_reason"] in {"step_limit", "target_finished", "lost", "collision"}
    assert tracked > 100
    assert seen_other != alone, "the nearest other person where there is one"


def test_vector_infos_carry_the_metrics_and_a_lost_episode_ends_lost():
    venv = uat.make_vec(2, "suite-single", seed=5)
    venv.reset()
    ends = set()
    for _ in range(200):
        _, _, term, trunc, info = venv.step(np.zeros((2, 2), dtype=np.float32))
        assert info["lost_steps"].shape == (2,)
        assert info["tracked"].dtype == np.bool_
        for k in np.flatnonzero(term | trunc):
            final = info["final_info"]
            ends.add(final["end_reason"][k])
            assert final["lost_steps"][k] == 51
            assert not final["tracked"][k]
    # Hovering loses a person at walking pace; the patience (50 steps) then ends it.
    assert ends == {"lost"}


def test_vector_infos_carry_the_nearest_other_person_with_its_mask():
    venv = uat.make_vec(2, "suite-distractors", seed=5)
    venv.reset()
    _, _, _, _, info = venv.step(np.zeros((2, 2), dtype=np.float32))
    for key in ["nearest_other_distance", "nearest_other_bearing"]:
        assert info[key].shape == (2,) and info[f"_{key}"].all(), key
    assert (info["nearest_other_distance"] >= info["nearest_person"] - 1e-9).all()
    alone = uat.make_vec(2, "suite-single", seed=5)
    alone.reset()
    _, _, _, _, info = alone.step(np.zeros((2, 2), dtype=np.float32))
    assert "nearest_other_distance" not in info


def test_python_suite_episode_matches_the_rust_rollout():
    name, seed = "suite-lookalike", 730000
    env = uat.make(name, seed=seed)
    ctrl = uat.Controller("oracle", name)
    obs, info = env.reset()
    ctrl.reset(obs, info)
    steps, tracked, collided = 0, 0, False
    while True:
        obs, _, term, trunc, info = env.step(ctrl.act(obs, info))
        steps += 1
        tracked += bool(info["tracked"])
        collided |= bool(info["collision"])
        if term or trunc:
            break
    out_dir = "target/py-suite-rollout"
    run_program(
        rust_program("bin", "tracking-bench"),
        "rollout", "--controller", "oracle", "--scenario", name,
        "--episodes", "1", "--seed", str(seed), "--out", out_dir,
    )
    row = next(csv.DictReader(open(REPO / out_dir / "episodes.csv")))
    assert int(row["steps"]) == steps
    assert int(row["tracked_steps"]) == tracked
    assert (row["collision"] == "true") == collided
