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
    "Robots": "spacerl.envs.robots",
    "PointRobots": "spacerl.envs.point",
    "RobotTask": "spacerl.envs.task",
    "RobotTaskVecEnv": "spacerl.envs.task",
    "RobotTaskEnv": "spacerl.envs.task",
    "CircleTask": "spacerl.envs.circle",
    "PointCircleVecEnv": "spacerl.envs.circle",
    "PointCircleEnv": "spacerl.envs.circle",
    "GatherTask": "spacerl.envs.gather",
    "PointGatherVecEnv": "spacerl.envs.gather",
    "PointGatherEnv": "spacerl.envs.gather",
    "AntRobots": "spacerl.envs.ant",
    "AntCircleVecEnv": "spacerl.envs.ant",
    "AntCircleEnv": "spacerl.envs.ant",
    "AntGatherVecEnv": "spacerl.envs.ant",
    "AntGatherEnv": "spacerl.envs.ant",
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
