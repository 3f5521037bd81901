"""Shared helpers of the binding tests."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]


def fnv1a(data: bytes) -> int:
    """64-bit FNV-1a, as `tracking-bench/examples/episode_digest.rs` computes it."""
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def rust_program(kind: str, name: str) -> Path:
    """Builds a binary (``kind="bin"``) or example of the checkout and returns its path. The
    build names the whole workspace, so its features are the ones `cargo test --workspace
    --release` resolves and its artefacts are reused (a `cargo run -p tracking-bench` would
    resolve fewer features and rebuild half the dependency tree). Skips the test where there
    is no cargo (an installed wheel without its sources)."""
    cargo = shutil.which("cargo")
    if cargo is None or not (REPO / "Cargo.toml").exists():
        pytest.skip("needs the Rust checkout and cargo")
    out = subprocess.run(
        [cargo, "build", "--release", "-q", "--workspace", f"--{kind}", name],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert out.returncode == 0, out.stderr[-4000:]
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return target / "release" / ("examples" if kind == "example" else "") / name


def run_program(path: Path, *args: str, timeout: float = 900) -> str:
    """Runs a program built by :func:`rust_program` in the checkout; returns its stdout."""
    out = subprocess.run(
        [str(path), *args], cwd=REPO, capture_output=True, text=True, timeout=timeout
    )
    assert out.returncode == 0, out.stderr[-4000:]
    return out.stdout


@pytest.fixture
def rollout_obs():
    """32 observations from the oracle flying four environments of `train`."""
    import uav_active_tracking as uat

    venv = uat.make_vec(4, "train", seed=3)
    obs, _ = venv.reset()
    batch = [obs]
    for _ in range(7):
        obs, *_ = venv.step(venv.expert_actions())
        batch.append(obs)
    return np.concatenate(batch)
