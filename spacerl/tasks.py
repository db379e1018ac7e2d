"""Tasks: names of the paper's tasks, Gymnasium ids, and the vectorised environments behind them.

A task is given as a Table 1 name (``PointCircle``), a Gymnasium id (``spacerl/PointGather-v0``
or any registered environment that reports a cost), or a factory returning a Gymnasium
environment (Python API). :func:`make_vec_env` returns the fastest :class:`VecEnv` for it:
the native batched implementation for the point tasks, otherwise copies stepped in turn.
"""

from __future__ import annotations

from typing import Callable

import gymnasium as gym

from spacerl.config import TABLE1
from spacerl.envs import register_envs
from spacerl.envs.vector import SerialVecEnv, VecEnv
from spacerl.errors import SpaceRLError

#: Native batched environments, by Gymnasium id.
NATIVE_VEC_ENVS = {
    "spacerl/PointCircle-v0": ("spacerl.envs.circle", "PointCircleVecEnv"),
    "spacerl/PointGather-v0": ("spacerl.envs.gather", "PointGatherVecEnv"),
}

def available_tasks() -> list[str]:
    return [name for name, p in TABLE1.items() if p.env_id is not None]


def task_name(task: str) -> str:
    """The Table 1 name of a task given by name or id (``spacerl/PointCircle-v0`` → ``PointCircle``)."""
    for name, p in TABLE1.items():
        if task in (name, p.env_id) or task.lower() == name.lower():
            return name
    return task


def env_id(task: str) -> str:
    """The Gymnasium id of a task name or id; unknown names are errors listing the known tasks."""
    register_envs()
    name = task_name(task)
    if name in TABLE1:
        preset = TABLE1[name]
        if preset.env_id is None:
            raise SpaceRLError(f"task {name} is not available in this release; available: {', '.join(available_tasks())}")
        return preset.env_id
    if task in gym.registry:
        return task
    raise SpaceRLError(
        f"unknown task {task!r}; choose one of {', '.join(available_tasks())} or a registered Gymnasium id "
        "whose environment reports info['cost']"
    )


def make_vec_env(task: str | Callable[[], gym.Env], num_envs: int) -> VecEnv:
    """``num_envs`` copies of the task as a :class:`VecEnv`."""
    if callable(task) and not isinstance(task, str):
        return SerialVecEnv([task] * num_envs)
    eid = env_id(task)
    if eid in NATIVE_VEC_ENVS:
        import importlib

        module, cls = NATIVE_VEC_ENVS[eid]
        return getattr(importlib.import_module(module), cls)(num_envs)
    try:
        return SerialVecEnv([lambda: gym.make(eid)] * num_envs)
    except gym.error.Error as exc:
        raise SpaceRLError(f"cannot make environment {eid!r}: {exc}") from None


def make_env(task: str | Callable[[], gym.Env], **kwargs) -> gym.Env:
    """One Gymnasium environment of the task (for evaluation and videos)."""
    if callable(task) and not isinstance(task, str):
        return task()
    return gym.make(env_id(task), **kwargs)
