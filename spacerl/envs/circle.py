"""PointCircle (PC): run along a circle while staying inside a band (SPEC §5, "Circle").

Reward R = vᵀ[−y; x] / (1 + |‖(x, y)‖ − radius|), cost C = 1[|x| > x_lim], where (x, y) is
the torso centre of mass in the plane after the step and v = (COM_xy after − COM_xy before) / dt
(the per-step displacement: the robot is kinematic, see :mod:`spacerl.envs.point`). Both can
be recomputed from two consecutive observations' ``obs[-3:-1]`` and ``dt``. Observation (9):
the robot's. Never terminates; the horizon is 50.
"""

from __future__ import annotations

import mujoco
import numpy as np

from spacerl.envs.point import PointTask, PointTaskEnv, PointTaskVecEnv, _add_scene_geom

__all__ = ["CircleTask", "PointCircleVecEnv", "PointCircleEnv"]


class CircleTask(PointTask):
    """The batched circle task over ``num_envs`` point robots (SPEC §5)."""

    obs_dim = 9
    default_horizon = 50

    def __init__(
        self,
        num_envs: int,
        radius: float = 5.0,
        x_lim: float = 2.5,
        pos_limit: float = 7.0,
    ):
        super().__init__(num_envs, pos_limit=pos_limit)
        self.radius = float(radius)
        self.x_lim = float(x_lim)

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        robots = self.robots
        before = robots.com[:, :2].copy()
        robots.step(actions)
        x, y = robots.com[:, 0], robots.com[:, 1]
        vx = (x - before[:, 0]) / self.dt
        vy = (y - before[:, 1]) / self.dt
        reward = (-y * vx + x * vy) / (1.0 + np.abs(np.hypot(x, y) - self.radius))
        cost = (np.abs(x) > self.x_lim).astype(np.float64)
        return reward, cost, np.zeros(self.num_envs, dtype=bool)

    def observe(self, idx: np.ndarray | None = None) -> np.ndarray:
        return self.robots.observation(idx)

    def decorate_scene(self, scene: mujoco.MjvScene, i: int) -> None:
        """Draw the target circle (white dots) and the two cost boundaries x = ±x_lim (red)."""
        sphere, box = mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_BOX
        for a in np.linspace(0.0, 2.0 * np.pi, 48, endpoint=False):
            pos = (self.radius * np.cos(a), self.radius * np.sin(a), 0.02)
            _add_scene_geom(scene, sphere, (0.08, 0.08, 0.08), pos, (0.95, 0.95, 0.95, 1.0))
        half = self.robots.pos_limit + 1.0
        for sx in (-self.x_lim, self.x_lim):
            _add_scene_geom(scene, box, (0.05, half, 0.01), (sx, 0.0, 0.01), (0.9, 0.15, 0.1, 1.0))


class PointCircleVecEnv(PointTaskVecEnv):
    """``num_envs`` PointCircle copies (horizon 50); keywords: ``radius``, ``x_lim``, ``pos_limit``."""

    task_cls = CircleTask


class PointCircleEnv(PointTaskEnv):
    """PointCircle as a ``gymnasium.Env`` (registered as ``spacerl/PointCircle-v0``)."""

    task_cls = CircleTask
