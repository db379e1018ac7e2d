"""Moved to :mod:`spacerl.envs.mujoco.point` (issue 29); this path stays for old imports."""

from spacerl.envs.mujoco.point import *  # noqa: F403
from spacerl.envs.mujoco.point import __all__  # noqa: F401
