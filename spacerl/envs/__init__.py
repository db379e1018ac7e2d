"""Environments of the SPEC §5 tasks and the vectorised-environment interface.

Importing this package is cheap: the classes are loaded (with ``mujoco``) on first access.
Call :func:`register_envs` to make ``gymnasium.make("spacerl/PointCircle-v0")`` (horizon 50)
and ``gymnasium.make("spacerl/PointGather-v0")`` (horizon 15) available.
"""

from __future__ import annotations

import importlib
import os
import sys
from typing import Any

# mujoco picks its OpenGL backend from MUJOCO_GL when it is first imported: default to headless
# EGL on Linux so that render_mode="rgb_array" works without a display. A user's setting wins.
if sys.platform.startswith("linux"):
    os.environ.setdefault("MUJOCO_GL", "egl")

# public name -> module that defines it (loaded lazily, PEP 562)
_EXPORTS = {
    "VecEnv": "spacerl.envs.vector",
    "VecStep": "spacerl.envs.vector",
    "SerialVecEnv": "spacerl.envs.vector",
    "split_step_result": "spacerl.envs.vector",
    "PointRobots": "spacerl.envs.point",
    "PointTask": "spacerl.envs.point",
    "PointTaskVecEnv": "spacerl.envs.point",
    "PointTaskEnv": "spacerl.envs.point",
    "CircleTask": "spacerl.envs.circle",
    "PointCircleVecEnv": "spacerl.envs.circle",
    "PointCircleEnv": "spacerl.envs.circle",
    "GatherTask": "spacerl.envs.gather",
    "PointGatherVecEnv": "spacerl.envs.gather",
    "PointGatherEnv": "spacerl.envs.gather",
}

#: Gymnasium id -> (entry point, max_episode_steps), SPEC §5 Table 1 horizons.
ENV_SPECS = {
    "spacerl/PointCircle-v0": ("spacerl.envs.circle:PointCircleEnv", 50),
    "spacerl/PointGather-v0": ("spacerl.envs.gather:PointGatherEnv", 15),
}

__all__ = ["register_envs", "ENV_SPECS", *_EXPORTS]


def register_envs() -> None:
    """Register the spacerl environments with Gymnasium (idempotent)."""
    import gymnasium as gym

    for env_id, (entry_point, max_steps) in ENV_SPECS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point, max_episode_steps=max_steps)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
