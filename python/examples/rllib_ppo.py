"""PPO on the tracking env with Ray RLlib and several env runners: the scale-out path.

    pip install "ray[rllib]" torch ./python
    python python/examples/rllib_ppo.py --runners 2 --envs-per-runner 2 --iterations 3

Each env runner is a Ray actor holding its own Rust environments; on a Ray cluster
(``ray start --head`` on one machine, ``ray start --address=...`` on the others, then
``RAY_ADDRESS=auto``) the same script spreads the runners over the machines. The network
is RLlib's default CNN on the ``hwc`` layout (64x64x9), not the paper's: this example
shows the plumbing, ``tracking-bench train`` trains the paper's method.
"""

from __future__ import annotations

import argparse
import time


def env_creator(config):
    """One env per RLlib sub-env: ``hwc`` frames as float32 in [0, 1] (RLlib's CNN does not
    cast uint8 pixels itself)."""
    import gymnasium as gym
    import numpy as np

    import uav_active_tracking as uat

    env = uat.make(config.get("scenario", "train"), layout="hwc", seed=config.get("seed"))
    env = gym.wrappers.DtypeObservation(env, np.float32)
    return gym.wrappers.RescaleObservation(env, 0.0, 1.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="train")
    ap.add_argument("--runners", type=int, default=2)
    ap.add_argument("--envs-per-runner", type=int, default=2)
    ap.add_argument("--iterations", type=int, default=3)
    ap.add_argument("--batch", type=int, default=1024, help="train batch per iteration")
    args = ap.parse_args()

    import ray
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.tune.registry import register_env

    ray.init(ignore_reinit_error=True)
    register_env("uav-tracking", env_creator)
    config = (
        PPOConfig()
        .environment("uav-tracking", env_config={"scenario": args.scenario})
        .env_runners(
            num_env_runners=args.runners,
            num_envs_per_env_runner=args.envs_per_runner,
            rollout_fragment_length="auto",
        )
        .training(
            train_batch_size_per_learner=args.batch,
            minibatch_size=min(256, args.batch),
            num_epochs=2,
            lr=3e-4,
        )
        .rl_module(
            model_config={
                "conv_filters": [[16, [8, 8], 4], [32, [4, 4], 2], [64, [3, 3], 2]],
                "conv_activation": "relu",
            }
        )
        .debugging(seed=0)
    )
    algo = config.build_algo()
    t0 = time.perf_counter()
    steps = 0
    for i in range(args.iterations):
        result = algo.train()
        runners = result.get("env_runners", {})
        steps = result.get("num_env_steps_sampled_lifetime", runners.get("num_env_steps_sampled_lifetime", steps))
        print(
            f"iteration {i + 1}: env steps {steps}, "
            f"mean episode return {runners.get('episode_return_mean', float('nan')):.2f}, "
            f"mean episode length {runners.get('episode_len_mean', float('nan')):.1f}, "
            f"{time.perf_counter() - t0:.1f} s"
        )
    wall = time.perf_counter() - t0
    algo.stop()
    ray.shutdown()
    if not steps:
        raise SystemExit("no environment steps were sampled (see the env runners' errors above)")
    print(f"runners={args.runners} envs_per_runner={args.envs_per_runner} iterations={args.iterations} env_steps={steps} wall_s={wall:.1f}")


if __name__ == "__main__":
    main()
