"""Stage 4f's iteration 4 with the shipped model's batch-norm running statistics put back.

Prints how far the encoder's running statistics moved, and writes the hybrid checkpoint
(with a fresh content digest in its sidecar) to the folder given, for `rollout`:

    pip install safetensors numpy
    python3 docs/src/runs/realistic-s4f/bn_swap.py out/hybrid
    tracking-bench rollout --controller out/hybrid/hyb4.safetensors \
        --scenario realistic-paper --episodes 30 --seed 860000 --out out/hybrid/paper
"""

import hashlib
import json
import pathlib
import sys

import numpy as np
from safetensors.numpy import load_file, save_file

RUN = pathlib.Path("runs/realistic-s4f/checkpoints")
out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "out/hybrid")
out.mkdir(parents=True, exist_ok=True)
shipped = load_file("models/realistic.safetensors")
it4 = load_file(str(RUN / "iter-000004.safetensors"))
var, var4 = shipped["enc.bn.running_var"], it4["enc.bn.running_var"]
mean, mean4 = shipped["enc.bn.running_mean"], it4["enc.bn.running_mean"]
print(f"running variance, iteration 4 / shipped: {(var4 / var).min():.2f} to {(var4 / var).max():.2f}")
print(f"running mean shift in shipped std: up to {(np.abs(mean4 - mean) / np.sqrt(var)).max():.2f}")
hybrid = dict(it4)
hybrid["enc.bn.running_mean"], hybrid["enc.bn.running_var"] = mean, var
path = out / "hyb4.safetensors"
save_file(hybrid, str(path))
sidecar = json.loads((RUN / "iter-000004.json").read_text())
sidecar["weights_sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
(out / "hyb4.json").write_text(json.dumps(sidecar))
print(f"wrote {path}")
