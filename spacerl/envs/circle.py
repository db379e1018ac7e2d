"""Moved to :mod:`spacerl.envs.mujoco.circle` (issue 29); this path stays for old imports."""

from spacerl.envs.mujoco.circle import *  # noqa: F403
from spacerl.envs.mujoco.circle import __all__  # noqa: F401
