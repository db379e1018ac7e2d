"""The robot protocol: ``num_envs`` copies of one robot advanced together (docs/specification.md §5.2).

The circle and gather tasks (:mod:`spacerl.envs.mujoco.circle`, :mod:`spacerl.envs.mujoco.gather`) are
written once against this protocol, so each robot (the point, the ant) plugs into both. A
robot owns its physics and its part of the observation; a task adds the reward, the cost,
its own objects and observations, and asks the robot for the quantities it needs:

* ``com`` / ``com_vel``: the torso's (subtree) centre of mass and its velocity, ``(N, 3)``;
* :meth:`heading`: the yaw of the robot in the plane (the gather sensors rotate with it);
* :meth:`fallen`: copies whose episode must end (a robot that cannot fall returns all False).

Resets are driven by standard normal draws (``reset_draws`` per copy), so the task's
vectorised environment controls every random number from its per-episode seeds.
"""

from __future__ import annotations

import math
from typing import ClassVar

import mujoco
import numba as nb
import numpy as np

__all__ = ["Robots"]

class Robots:
    """Base class of a batch of ``num_envs`` robots.

    Subclasses set the attributes below in ``__init__`` and implement the methods.

    Attributes:
        name: short name of the robot (``"point"``, ``"ant"``), used in task names and errors.
        num_envs: the number of copies.
        obs_dim: length of the robot part of the observation.
        act_dim: length of one copy's action.
        dt: seconds per environment step.
        model: the ``mujoco.MjModel`` (rendering, facts).
        action_low, action_high: per-dimension action bounds, ``(act_dim,)`` float64.
        reset_draws: standard normals one copy consumes per reset.
        com, com_vel: ``(num_envs, 3)`` arrays, the torso (subtree) COM and its velocity after
            the last :meth:`step` or :meth:`reset`.
        camera: ``"fixed"`` (a top-down view of the arena) or ``"follow"`` (look at the robot).
    """

    name: ClassVar[str] = "robot"
    camera: ClassVar[str] = "fixed"
    num_envs: int
    obs_dim: int
    act_dim: int
    dt: float
    model: mujoco.MjModel
    action_low: np.ndarray
    action_high: np.ndarray
    reset_draws: int
    com: np.ndarray
    com_vel: np.ndarray

    def reset(self, idx: np.ndarray, draws: np.ndarray) -> None:
        """Start the copies ``idx`` from their initial state perturbed by ``draws``
        (``(len(idx), reset_draws)`` standard normals) and update ``com``/``com_vel``."""
        raise NotImplementedError

    def step(self, actions: np.ndarray) -> None:
        """Advance every copy by one environment step; ``actions`` is ``(num_envs, act_dim)``
        float64, finite and already clipped to the bounds."""
        raise NotImplementedError

    def observation(self, idx: np.ndarray | None = None) -> np.ndarray:
        """The robot part of the observation of the copies ``idx`` (all when ``None``), ``(n, obs_dim)``."""
        raise NotImplementedError

    def heading(self, idx: np.ndarray | None = None) -> np.ndarray:
        """Yaw angle (radians, about +z) of the copies ``idx``, ``(n,)``."""
        raise NotImplementedError

    def fallen(self) -> np.ndarray:
        """``(num_envs,)`` bool: copies whose state ends the episode (a fall, a non-finite state)."""
        return np.zeros(self.num_envs, dtype=bool)

    def set_render_state(self, i: int, data: mujoco.MjData) -> None:
        """Write copy ``i``'s state into ``data`` (the caller runs ``mj_forward``)."""
        raise NotImplementedError

    def clip_actions(self, actions: np.ndarray, what: str = "the task") -> np.ndarray:
        """Actions as a float64 ``(num_envs, act_dim)`` array clipped to the bounds.

        Accepted: ``(num_envs, act_dim)``, or the same flattened. A wrong shape or a non-finite
        value is a :class:`ValueError` naming ``what``: it would otherwise corrupt the
        simulation silently.
        """
        a = np.asarray(actions, dtype=np.float64)
        n, k = self.num_envs, self.act_dim
        if a.shape != (n, k):
            if a.shape != (n * k,):
                raise ValueError(f"{what}: expected actions of shape ({n}, {k}), got {a.shape}")
            a = a.reshape(n, k)
        out = np.empty_like(a)
        bad = _finite_clip(a, self.action_low, self.action_high, out)
        if bad >= 0:
            raise ValueError(f"{what}: non-finite action for copy {bad}: {a[bad].tolist()}")
        return out


@nb.njit(cache=True, nogil=True)
def _finite_clip(a, low, high, out):  # pragma: no cover - compiled
    """``out = np.clip(a, low, high)`` row by row, unless a row has a non-finite value: then the
    first such row's index (else −1). A tie goes to the bound, as numpy's clip of a 2-d array by 1-d
    bounds does (only a signed zero can tell); one loop instead of five numpy calls per step (issue 24)."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not math.isfinite(a[i, j]):
                return i
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            v = a[i, j] if a[i, j] > low[j] else low[j]
            out[i, j] = v if v < high[j] else high[j]
    return -1
