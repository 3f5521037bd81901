"""The PyTorch network: it loads the Rust checkpoints and matches the Rust network's
outputs; what it saves flies in Rust."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("safetensors")

import uav_active_tracking as uat  # noqa: E402
from uav_active_tracking.torch_net import TrackerNet, TrackerNetConfig  # noqa: E402

from conftest import run_program, rust_program  # noqa: E402

TOL = 1e-4


def _compare(torch_out, rust_out):
    for k in ("mean", "value", "log_std", "z", "w"):
        t = torch_out[k].detach().numpy()
        assert t.shape == rust_out[k].shape, k
        err = float(np.abs(t - rust_out[k]).max())
        assert err < TOL, f"{k}: max |torch - rust| = {err}"


def test_shipped_model_matches_the_rust_network(rollout_obs):
    net = TrackerNet.from_checkpoint("learned")
    assert net.parameter_count() == 356_625
    with torch.no_grad():
        _compare(net(rollout_obs), uat.Model.shipped("learned").forward(rollout_obs))


def test_a_torch_checkpoint_loads_in_rust_and_matches(tmp_path, rollout_obs):
    torch.manual_seed(0)
    net = TrackerNet(TrackerNetConfig(init_log_std=-0.5))
    net.train()
    with torch.no_grad():
        net(rollout_obs)  # moves the batch-norm running statistics off their defaults
    net.eval()
    path = tmp_path / "torch.safetensors"
    net.save_checkpoint(path, step=123, seed=4)
    model = uat.Model.load(str(path))
    with torch.no_grad():
        _compare(net(rollout_obs), model.forward(rollout_obs))
    back = TrackerNet.from_checkpoint(path)
    saved = net.checkpoint_tensors()
    assert "enc.bn.running_mean" in saved and len(saved) == 31
    for k, v in back.checkpoint_tensors().items():
        assert torch.equal(saved[k], v), k


def test_a_flipped_bit_in_a_weight_is_refused_by_rust_and_torch(tmp_path):
    net = TrackerNet(TrackerNetConfig())
    path = tmp_path / "ok.safetensors"
    net.save_checkpoint(path)
    uat.Model.load(str(path))  # intact: loads
    data = bytearray(path.read_bytes())
    data[-7] ^= 0x04  # a bit of the last weight, not the header
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(bytes(data))
    bad.with_suffix(".json").write_text(path.with_suffix(".json").read_text())
    with pytest.raises(uat.TrackingError, match="digest mismatch"):
        uat.Model.load(str(bad))
    with pytest.raises(ValueError, match="digest mismatch"):
        TrackerNet.from_checkpoint(bad)


def test_fine_tuning_step_runs_and_changes_the_weights(rollout_obs):
    net = TrackerNet.from_checkpoint("learned")
    net.train()
    opt = torch.optim.Adam(net.parameters(), lr=1e-4)
    before = net.fc1.weight.detach().clone()
    out = net(rollout_obs[:8])
    loss = out["value"].pow(2).mean() + out["mean"].pow(2).mean()
    loss.backward()
    opt.step()
    assert not torch.equal(before, net.fc1.weight.detach())


def test_corrupt_checkpoints_are_typed_errors(tmp_path):
    p = tmp_path / "bad.safetensors"
    p.write_bytes(b"not a safetensors file")
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(uat.TrackingError, match="sidecar"):
        uat.Model.load(str(p))
    with pytest.raises(OSError):
        uat.Model.load(str(tmp_path / "missing.safetensors"))
    with pytest.raises(uat.TrackingError, match="learned"):
        uat.Model.shipped("no-such-model")


def test_the_torch_saved_shipped_model_flies_the_same_episode_in_rust(tmp_path):
    """`tracking-bench rollout --controller learned --model <torch checkpoint>` flies the
    episode that `Model.shipped("learned")` flies from Python, to the step."""
    path = tmp_path / "from_torch.safetensors"
    TrackerNet.from_checkpoint("learned").save_checkpoint(path)
    seed = 31
    out = run_program(
        rust_program("bin", "tracking-bench"),
        "rollout",
        "--controller",
        "learned",
        "--model",
        str(path),
        "--scenario",
        "train",
        "--episodes",
        "1",
        "--seed",
        str(seed),
        "--out",
        str(tmp_path / "rollout"),
    )
    rust_steps = int(out.split("steps=")[1].split()[0])
    env = uat.make("train")
    model = uat.Model.load(str(path))
    obs, _ = env.reset(seed=seed)
    steps = 0
    while True:
        obs, _, term, trunc, _ = env.step(model.act(obs[None])[0])
        steps += 1
        if term or trunc:
            break
    assert steps == rust_steps
