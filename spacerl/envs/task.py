"""Moved to :mod:`spacerl.envs.mujoco.task` (issue 29); this path stays for old imports."""

from spacerl.envs.mujoco.task import *  # noqa: F403
from spacerl.envs.mujoco.task import __all__  # noqa: F401
