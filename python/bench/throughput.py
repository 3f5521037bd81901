"""Environment steps per second from Python: ``make_vec(n)`` for n = 1, 2, 8 (random
actions) beside PyFlyt's camera environment (``PyFlyt/QuadX-Gates-v3`` at 64x64, the way
its users vectorise it: one env in-process for n = 1, Gymnasium's ``AsyncVectorEnv``
subprocesses otherwise), in one run on one machine.

    python python/bench/throughput.py [--seconds 5] [--ns 1,2,8] [--no-pyflyt]

PyFlyt is optional (``pip install PyFlyt``); without it only this project's rows are
printed. The last line: ``ours_n1=<steps/s> ... pyflyt_n1=<steps/s> ...``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np


def rate(step, n: int, seconds: float) -> float:
    """Env steps per second of ``step()`` (which advances ``n`` environments), after a
    short warm-up, over at least ``seconds``."""
    for _ in range(5):
        step()
    calls, t0 = 0, time.perf_counter()
    while True:
        step()
        calls += 1
        dt = time.perf_counter() - t0
        if dt >= seconds:
            return calls * n / dt


def ours(n: int, seconds: float) -> float:
    import uav_active_tracking as uat

    venv = uat.make_vec(n, "train", seed=0)
    venv.reset()
    space = venv.action_space
    space.seed(0)
    return rate(lambda: venv.step(space.sample()), n, seconds)


def pyflyt_env():
    """PyFlyt's camera env at 64x64. PyFlyt 0.29's wheel looks for the gate model one folder
    too shallow (``gym_envs/models``); point it at the packaged file."""
    import gymnasium as gym
    import PyFlyt
    import PyFlyt.gym_envs  # noqa: F401  (registers the envs)

    env = gym.make("PyFlyt/QuadX-Gates-v3", camera_resolution=(64, 64))
    gate = os.path.join(os.path.dirname(PyFlyt.__file__), "models", "race_gate.urdf")
    if not os.path.exists(env.unwrapped.gate_obj_dir) and os.path.exists(gate):
        env.unwrapped.gate_obj_dir = gate
    return env


def pyflyt(n: int, seconds: float) -> float:
    import gymnasium as gym

    if n == 1:
        env = pyflyt_env()
        env.reset(seed=0)
        env.action_space.seed(0)

        def step():
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            if term or trunc:
                env.reset()

        r = rate(step, 1, seconds)
        env.close()
        return r
    # Its observation holds a variable-length Sequence: no shared memory.
    venv = gym.vector.AsyncVectorEnv([pyflyt_env] * n, shared_memory=False)
    venv.reset(seed=0)
    venv.action_space.seed(0)
    r = rate(lambda: venv.step(venv.action_space.sample()), n, seconds)
    venv.close()
    return r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--ns", default="1,2,8")
    ap.add_argument("--no-pyflyt", action="store_true")
    args = ap.parse_args()
    ns = [int(x) for x in args.ns.split(",")]
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    fields = []
    for n in ns:
        r = ours(n, args.seconds)
        print(f"uav_active_tracking make_vec({n}): {r:9.1f} env steps/s")
        fields.append(f"ours_n{n}={r:.1f}")
    if not args.no_pyflyt:
        try:
            import PyFlyt  # noqa: F401
        except ImportError:
            print("PyFlyt not installed: its rows are skipped (pip install PyFlyt)")
        else:
            for n in ns:
                r = pyflyt(n, args.seconds)
                print(f"PyFlyt QuadX-Gates-v3 64x64, {n} env(s): {r:9.1f} env steps/s")
                fields.append(f"pyflyt_n{n}={r:.1f}")
    print(" ".join(fields))


if __name__ == "__main__":
    main()
