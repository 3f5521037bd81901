"""The Table A1 network in PyTorch, reading and writing this project's checkpoints.

The module tree and parameter names are the Rust network's (``enc.conv1a``, ``enc.bn``,
``enc.ca.fc1``, ``enc.ca.fc2``, ``enc.sa.conv``, ``enc.conv3b``, ``conv4a``, ``conv4b``,
``fc1``, ``actor.0/2/4``, ``critic.0/2``, ``log_std``), so a checkpoint trained in Rust
loads here for fine-tuning or deployment, and one saved here flies in Rust
(``tracking-bench rollout --controller learned --model x.safetensors``, or
``uav_active_tracking.Model.load``). Requires ``torch`` and ``safetensors``
(``pip install "./python[torch]"``).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch
from torch import nn
from torch.nn import functional as F

FORMAT = "rl-policy-checkpoint/1"
TEMPORAL_KERNEL = 8
TEMPORAL_STRIDE = 3


@dataclass
class TrackerNetConfig:
    """The sizes of Table A1 (the Rust ``TrackerNetConfig``; defaults are the paper's)."""

    frames: int = 3
    channels: int = 3
    image_size: int = 64
    encoder_channels: int = 32
    attention_hidden: int = 8
    temporal_channels: int = 32
    w_channels: int = 16
    feature_dim: int = 128
    actor_hidden: list = field(default_factory=lambda: [64, 64])
    critic_hidden: int = 32
    action_dim: int = 2
    init_log_std: float = 0.0

    @property
    def w_size(self) -> int:
        conv4a = (self.image_size - TEMPORAL_KERNEL) // TEMPORAL_STRIDE + 1
        return conv4a - TEMPORAL_KERNEL + 1


class _ChannelAttention(nn.Module):
    def __init__(self, c: int, hidden: int) -> None:
        super().__init__()
        self.fc1 = nn.Conv2d(c, hidden, 1)
        self.fc2 = nn.Conv2d(hidden, c, 1)

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        def mlp(x: torch.Tensor) -> torch.Tensor:
            return self.fc2(F.relu(self.fc1(x)))

        avg = h.mean(dim=(2, 3), keepdim=True)
        mx = h.amax(dim=(2, 3), keepdim=True)
        return h * torch.sigmoid(mlp(avg) + mlp(mx))


class _SpatialAttention(nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.conv = nn.Conv2d(2, 1, 3, padding=1)

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        desc = torch.cat([h.mean(dim=1, keepdim=True), h.amax(dim=1, keepdim=True)], dim=1)
        return h * torch.sigmoid(self.conv(desc))


class _Encoder(nn.Module):
    """The spatial features encoder on single frames: Conv1a + ReLU + BN, CBAM's channel
    and spatial attention, Conv3b to the one-channel segmentation logits Z."""

    def __init__(self, cfg: TrackerNetConfig) -> None:
        super().__init__()
        c = cfg.encoder_channels
        self.conv1a = nn.Conv2d(cfg.channels, c, 3, padding=1)
        self.bn = nn.BatchNorm2d(c, eps=1e-5, momentum=0.1)
        self.ca = _ChannelAttention(c, cfg.attention_hidden)
        self.sa = _SpatialAttention()
        self.conv3b = nn.Conv2d(c, 1, 3, padding=1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = self.bn(F.relu(self.conv1a(x)))
        return self.conv3b(self.sa(self.ca(h)))


class TrackerNet(nn.Module):
    """The hierarchical controller's network (Table A1).

    ``forward`` takes observations in the environment's layout, ``(B, frames, H, W, 3)``
    uint8 (or float in [0, 255]), and returns a dict: ``mean`` (the Gaussian mean, tanh),
    ``value``, ``log_std``, ``z`` (segmentation logits per frame) and ``w`` (the predicted
    log motion in depth).
    """

    def __init__(self, config: TrackerNetConfig | None = None) -> None:
        super().__init__()
        cfg = config or TrackerNetConfig()
        self.config = cfg
        self.enc = _Encoder(cfg)
        k = TEMPORAL_KERNEL
        self.conv4a = nn.Conv2d(2 * cfg.frames - 1, cfg.temporal_channels, k, stride=TEMPORAL_STRIDE)
        self.conv4b = nn.Conv2d(cfg.temporal_channels, cfg.w_channels, k)
        self.fc1 = nn.Linear(cfg.w_channels * cfg.w_size**2, cfg.feature_dim)
        h0, h1 = cfg.actor_hidden
        self.actor = nn.Sequential(
            nn.Linear(cfg.feature_dim, h0),
            nn.ReLU(),
            nn.Linear(h0, h1),
            nn.ReLU(),
            nn.Linear(h1, cfg.action_dim),
            nn.Tanh(),
        )
        self.critic = nn.Sequential(
            nn.Linear(cfg.feature_dim, cfg.critic_hidden),
            nn.ReLU(),
            nn.Linear(cfg.critic_hidden, 1),
        )
        self.log_std = nn.Parameter(torch.full((cfg.action_dim,), float(cfg.init_log_std)))

    @staticmethod
    def prepare(obs) -> torch.Tensor:
        """``(B, frames, H, W, C)`` pixels to ``(B, frames, C, H, W)`` floats in [0, 1]."""
        t = torch.as_tensor(obs)
        return t.permute(0, 1, 4, 2, 3).to(torch.float32) / 255.0

    def forward(self, obs) -> dict[str, torch.Tensor]:
        return self.forward_prepared(self.prepare(obs))

    def forward_prepared(self, x: torch.Tensor) -> dict[str, torch.Tensor]:
        """:meth:`forward` on ``(B, frames, C, H, W)`` floats in [0, 1] (what the Rust
        network takes; the benches time this)."""
        b, f, c, h, w = x.shape
        z = self.enc(x.reshape(b * f, c, h, w)).reshape(b, f, h, w)
        # Concat: newest frame first, each followed by its difference with the one before.
        parts = []
        for i in reversed(range(f)):
            parts.append(z[:, i : i + 1])
            if i > 0:
                parts.append(z[:, i : i + 1] - z[:, i - 1 : i])
        wmap = torch.tanh(self.conv4b(F.relu(self.conv4a(torch.cat(parts, dim=1)))))
        feat = F.relu(self.fc1(wmap.flatten(1)))
        return {
            "mean": self.actor(feat),
            "value": self.critic(feat).squeeze(-1),
            "log_std": self.log_std,
            "z": z,
            "w": wmap,
        }

    def parameter_count(self) -> int:
        """Trainable values, as the sidecar counts them."""
        return sum(p.numel() for p in self.parameters())

    def checkpoint_tensors(self) -> dict[str, torch.Tensor]:
        """The weights and batch-norm buffers under their checkpoint names."""
        state = self.state_dict()
        return {
            k: v.detach().to(torch.float32).contiguous().cpu()
            for k, v in state.items()
            if not k.endswith("num_batches_tracked")
        }

    @classmethod
    def from_checkpoint(cls, source: str | Path) -> "TrackerNet":
        """Loads a checkpoint: a path to ``x.safetensors`` (beside ``x.json``) or the name of
        a model shipped in the package (``"learned"``). Batch norm is left in eval mode."""
        import hashlib

        from safetensors.torch import load

        path = Path(source)
        if path.suffix == ".safetensors" or path.exists():
            sidecar = json.loads(path.with_suffix(".json").read_text())
            weights = path.read_bytes()
        else:
            from . import _native

            weights, text = _native.shipped_model_bytes(str(source))
            sidecar = json.loads(text)
        if sidecar.get("format") != FORMAT:
            raise ValueError(f"{source}: sidecar format {sidecar.get('format')!r}, expected {FORMAT!r}")
        # The same content check as Rust's: weights changed after they were written are refused.
        want = sidecar.get("weights_sha256")
        if want is None:
            raise ValueError(f"{source}: the sidecar has no content digest (weights_sha256)")
        got = hashlib.sha256(weights).hexdigest()
        if got != want:
            raise ValueError(f"{source}: content digest mismatch: weights {got}, sidecar {want}")
        tensors = load(bytes(weights))
        net = cls(TrackerNetConfig(**sidecar["architecture"]))
        missing, unexpected = net.load_state_dict(tensors, strict=False)
        missing = [m for m in missing if not m.endswith("num_batches_tracked")]
        if missing:
            raise ValueError(f"{source}: missing tensors {missing}")
        net.eval()
        return net

    def save_checkpoint(self, path: str | Path, *, step: int = 0, seed: int = 0, extra=None) -> None:
        """Writes ``path`` (safetensors) and its sidecar ``path.with_suffix('.json')`` in
        the Rust format, with the weights' SHA-256 (``weights_sha256``) that Rust checks on
        load: the weights go to a temporary file, the sidecar is written (temporary file,
        rename), then the weights are renamed into place."""
        import hashlib

        from safetensors.torch import save_file

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        weights_tmp = path.with_name(f".{path.name}.tmp")
        save_file(self.checkpoint_tensors(), str(weights_tmp))
        sidecar = {
            "format": FORMAT,
            "architecture": asdict(self.config),
            "parameter_count": self.parameter_count(),
            "step": int(step),
            "seed": int(seed),
            "extra": extra,
            "weights_sha256": hashlib.sha256(weights_tmp.read_bytes()).hexdigest(),
        }
        side = path.with_suffix(".json")
        tmp = side.with_name(f".{side.name}.tmp")
        tmp.write_text(json.dumps(sidecar, indent=2))
        tmp.replace(side)
        weights_tmp.replace(path)
