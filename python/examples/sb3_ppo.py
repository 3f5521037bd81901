"""Stable-Baselines3 PPO with ``CnnPolicy`` on the Rust-threaded vector env.

    pip install "./python[sb3]"
    python python/examples/sb3_ppo.py --envs 8 --steps 20000

SB3's default CNN (NatureCNN) on the ``chw`` layout (9x64x64), not the paper's network:
the plumbing for SB3 users. Prints the mean episode length of the last episodes.
"""

from __future__ import annotations

import argparse

from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecMonitor

from uav_active_tracking.sb3 import SB3VecEnv


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="train")
    ap.add_argument("--envs", type=int, default=8)
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    env = VecMonitor(SB3VecEnv(args.scenario, num_envs=args.envs, seed=args.seed))
    model = PPO("CnnPolicy", env, n_steps=256, batch_size=256, seed=args.seed, verbose=1)
    model.learn(total_timesteps=args.steps)
    lengths = [e["l"] for e in model.ep_info_buffer]
    print(f"episodes={len(lengths)} mean_len={sum(lengths) / max(len(lengths), 1):.1f}")


if __name__ == "__main__":
    main()
