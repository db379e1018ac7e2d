"""Moved to :mod:`spacerl.envs.mujoco.robots` (issue 29); this path stays for old imports."""

from spacerl.envs.mujoco.robots import *  # noqa: F403
from spacerl.envs.mujoco.robots import __all__  # noqa: F401
