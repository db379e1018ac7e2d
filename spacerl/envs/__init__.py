"""Environments of the docs/specification.md §5 tasks and the vectorised-environment interface.

Importing this package is cheap: the classes are loaded (with ``mujoco``) on first access.
:func:`register_envs` (run by ``import spacerl``) makes ``gymnasium.make("spacerl/PointCircle-v0")``
and the other shipped tasks available, with Table 1's horizons; the list of tasks is
:data:`spacerl.tasks.TASKS`.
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
    "episode_seed": "spacerl.envs.vector",
    "Robots": "spacerl.envs.mujoco.robots",
    "PointRobots": "spacerl.envs.mujoco.point",
    "RobotTask": "spacerl.envs.mujoco.task",
    "RobotTaskVecEnv": "spacerl.envs.mujoco.task",
    "RobotTaskEnv": "spacerl.envs.mujoco.task",
    "CircleTask": "spacerl.envs.mujoco.circle",
    "PointCircleVecEnv": "spacerl.envs.mujoco.circle",
    "PointCircleEnv": "spacerl.envs.mujoco.circle",
    "GatherTask": "spacerl.envs.mujoco.gather",
    "PointGatherVecEnv": "spacerl.envs.mujoco.gather",
    "PointGatherEnv": "spacerl.envs.mujoco.gather",
    "AntRobots": "spacerl.envs.mujoco.ant",
    "AntCircleVecEnv": "spacerl.envs.mujoco.ant",
    "AntCircleEnv": "spacerl.envs.mujoco.ant",
    "AntGatherVecEnv": "spacerl.envs.mujoco.ant",
    "AntGatherEnv": "spacerl.envs.mujoco.ant",
}

__all__ = ["register_envs", *_EXPORTS]


def register_envs() -> None:
    """Register the spacerl environments with Gymnasium (idempotent); see :mod:`spacerl.tasks`."""
    from spacerl.tasks import register_envs as register

    register()


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
