"""Moved to :mod:`spacerl.envs.mujoco.gather` (issue 29); this path stays for old imports."""

from spacerl.envs.mujoco.gather import *  # noqa: F403
from spacerl.envs.mujoco.gather import __all__  # noqa: F401
