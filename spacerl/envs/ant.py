"""Moved to :mod:`spacerl.envs.mujoco.ant` (issue 29); this path stays for old imports."""

from spacerl.envs.mujoco.ant import *  # noqa: F403
from spacerl.envs.mujoco.ant import __all__  # noqa: F401
