"""A quadrotor that follows a walking person from its camera: the tracking-env
environment (Rust) as Gymnasium environments, and the Table A1 network's checkpoints.

>>> import uav_active_tracking as uat
>>> env = uat.make("train", seed=0)
>>> obs, info = env.reset()
>>> obs.shape, obs.dtype
((3, 64, 64, 3), dtype('uint8'))

``make`` gives a :class:`gymnasium.Env` (also ``gymnasium.make("uav_active_tracking/Tracking-v0",
scenario=...)``), ``make_vec`` a :class:`gymnasium.vector.VectorEnv`
stepped by Rust threads. The scenarios shipped with the package load by name
(:func:`shipped_scenarios`); any other is a path to a TOML file. :class:`Model` flies a
checkpoint (``Model.shipped("learned")`` is the paper's method, trained here);
:class:`Controller` runs any controller of the benchmark (``"oracle"``, ``"kcf"``, ``"mil"``,
``"mil-grey"``, ``"hover"``, ``"learned"``) as a policy with ``act(obs, info)``;
``uav_active_tracking.torch`` has the same network in PyTorch.
"""

from ._native import (
    Controller,
    Model,
    TrackingError,
    episode_seed,
    shipped_models,
    shipped_scenario_toml,
    shipped_scenarios,
)
from .envs import TrackingEnv, TrackingVectorEnv, make, make_vec

__all__ = [
    "Controller",
    "Model",
    "TrackingEnv",
    "TrackingError",
    "TrackingVectorEnv",
    "episode_seed",
    "make",
    "make_vec",
    "shipped_models",
    "shipped_scenario_toml",
    "shipped_scenarios",
]

__version__ = "0.1.0"


def _register() -> None:
    import gymnasium

    if "uav_active_tracking/Tracking-v0" not in gymnasium.registry:
        gymnasium.register(
            "uav_active_tracking/Tracking-v0",
            entry_point="uav_active_tracking.envs:TrackingEnv",
            vector_entry_point="uav_active_tracking.envs:TrackingVectorEnv",
            # The scenario's own step limit truncates; no TimeLimit wrapper on top.
            max_episode_steps=None,
            disable_env_checker=True,
        )


_register()
