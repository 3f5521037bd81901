"""The PyTorch side of `compare_torch.sh`: the Table A1 network of this repository
(`python/uav_active_tracking/torch_net.py`, tested against the Rust network to 5e-6) timed
on the figures `examples/bench_fast.rs` times, written as JSON for it to compare.

    python rl-policy/scripts/torch_bench.py --threads 2 --reps 7 [--compile] --out FILE

- `infer_b1`: one 3-frame observation, eval mode, latency (median of `reps` runs of 50);
- `infer_b64`: 64 observations, eval mode (what a PyTorch rollout of 64 envs costs);
- `train_b640`: forward + backward + Adam (lr 5e-5) on the stand-in loss of
  `rl_policy::train_step::bench_step` (MSE on actions and value, BCE-with-logits on Z, MSE on
  W), 640 independent observations, batch norm in train mode.

Inputs are float `(B, 3, 3, 64, 64)` in [0, 1], the Rust engine's input. The training step
is timed first, then batch 64, then batch 1, so that both run right before
`bench_fast`, which times batch 1 first: the two sides of those ratios meet the same
stretch of a machine whose speed moves within minutes.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import platform
import resource
import statistics
import sys
import time
from pathlib import Path

import torch
import torch.nn.functional as F

HERE = Path(__file__).resolve().parent
NET = HERE.parents[1] / "python" / "uav_active_tracking" / "torch_net.py"


def load_net_module():
    spec = importlib.util.spec_from_file_location("torch_net", NET)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["torch_net"] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def timed(fn, reps: int, inner: int) -> list[float]:
    """Seconds per call, one median-able sample per rep."""
    out = []
    for _ in range(reps):
        t = time.perf_counter()
        for _ in range(inner):
            fn()
        out.append((time.perf_counter() - t) / inner)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--train-batch", type=int, default=640)
    ap.add_argument("--compile", action="store_true")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    tn = load_net_module()
    net = tn.TrackerNet(tn.TrackerNetConfig())
    cfg = net.config
    s, ws = cfg.image_size, cfg.w_size
    fwd = torch.compile(net.forward_prepared) if args.compile else net.forward_prepared

    def obs(b: int) -> torch.Tensor:
        return torch.rand(b, cfg.frames, cfg.channels, s, s)

    result = {
        "torch": torch.__version__,
        "compile": args.compile,
        "threads": args.threads,
        "machine": platform.processor() or platform.machine(),
        "parameters": net.parameter_count(),
    }

    net.train()
    b = args.train_batch
    x = obs(b)
    actions = torch.rand(b, cfg.action_dim) * 2 - 1
    values = torch.rand(b) * 2 - 1
    masks = (torch.rand(b, cfg.frames, s, s) > 0.9).float()
    wlab = torch.rand(b, cfg.w_channels, ws, ws) * 2 - 1
    opt = torch.optim.Adam(net.parameters(), lr=5e-5)

    def step():
        opt.zero_grad(set_to_none=True)
        out = fwd(x)
        loss = (
            F.mse_loss(out["mean"], actions)
            + F.mse_loss(out["value"], values)
            + F.binary_cross_entropy_with_logits(out["z"], masks)
            + F.mse_loss(out["w"], wlab)
        )
        loss.backward()
        opt.step()

    for _ in range(2):
        step()
    tr = timed(step, args.reps, 1)
    result[f"train_b{b}"] = {"median_s": statistics.median(tr), "items_per_s_median": b / statistics.median(tr)}

    net.eval()
    with torch.no_grad():
        x1, x64 = obs(1), obs(64)
        for _ in range(10):
            fwd(x1)
            fwd(x64)
        b64 = timed(lambda: fwd(x64), args.reps, 5)
        b1 = timed(lambda: fwd(x1), args.reps, 50)
    result["infer_b1"] = {"latency_ms_median": 1e3 * statistics.median(b1)}
    result["infer_b64"] = {"median_s": statistics.median(b64)}

    result["peak_mem_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2))
    print(
        f"torch {'compile' if args.compile else 'eager'} {args.threads}t: "
        f"infer_b1 {result['infer_b1']['latency_ms_median']:.3f} ms, "
        f"b64 {64 / result['infer_b64']['median_s']:.0f} obs/s, "
        f"train {result[f'train_b{b}']['items_per_s_median']:.1f} samples/s"
    )


if __name__ == "__main__":
    main()
