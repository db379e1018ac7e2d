"""Circle (PC, AC): run along a circle while staying inside a band (docs/specification.md §5.3).

Reward R = vᵀ[−y; x] / (1 + |‖(x, y)‖ − radius|), cost C = 1[|x| > x_lim], where (x, y) is
the robot's torso (subtree) centre of mass in the plane after the step and v its velocity
(``robots.com_vel``). For the point robot v is the COM displacement / dt (the robot is
kinematic, see :mod:`spacerl.envs.mujoco.point`), so both can be recomputed from two consecutive
observations' ``obs[-3:-1]`` and ``dt``. Observation: the robot's. The episode ends only when
the robot falls (a point robot never does); the horizon is 50 for the point.
"""

from __future__ import annotations

import mujoco
import numpy as np

from spacerl.envs.mujoco.point import PointRobots
from spacerl.envs.mujoco.robots import Robots
from spacerl.envs.mujoco.task import RobotTask, RobotTaskVecEnv, add_scene_geom, single_env

__all__ = ["CircleTask", "PointCircleVecEnv", "PointCircleEnv"]


class CircleTask(RobotTask):
    """The batched circle task over ``num_envs`` robots (docs/specification.md §5.3); robot keywords pass through."""

    name = "circle"

    def __init__(self, num_envs: int, robots_cls: type[Robots] = PointRobots, radius: float = 5.0,
                 x_lim: float = 2.5, fall_reward: float = 0.0, **robot_kwargs):
        super().__init__(num_envs, robots_cls, **robot_kwargs)
        self.radius = float(radius)
        self.x_lim = float(x_lim)
        # beyond the specification (whose circle has no fall penalty): a labelled variant, as ant gather's −10.
        # Without it a fall ends the ant's episode at no price, so a policy can meet the cost limit by falling
        # early (results/RESULTS.md, "How the ants' episodes end").
        self.fall_reward = float(fall_reward)

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        robots = self.robots
        robots.step(robots.clip_actions(actions, self.name))
        x, y = robots.com[:, 0], robots.com[:, 1]
        vx, vy = robots.com_vel[:, 0], robots.com_vel[:, 1]
        reward = (-y * vx + x * vy) / (1.0 + np.abs(np.hypot(x, y) - self.radius))
        cost = (np.abs(x) > self.x_lim).astype(np.float64)
        fallen = robots.fallen()
        if self.fall_reward:
            reward = reward + self.fall_reward * fallen
        return reward, cost, fallen

    def observe(self, idx: np.ndarray | None = None) -> np.ndarray:
        return self.robots.observation(idx)

    def decorate_scene(self, scene: mujoco.MjvScene, i: int) -> None:
        """Draw the target circle (white dots) and the two cost boundaries x = ±x_lim (red)."""
        sphere, box = mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_BOX
        for a in np.linspace(0.0, 2.0 * np.pi, 48, endpoint=False):
            pos = (self.radius * np.cos(a), self.radius * np.sin(a), 0.02)
            add_scene_geom(scene, sphere, (0.08, 0.08, 0.08), pos, (0.95, 0.95, 0.95, 1.0))
        half = getattr(self.robots, "pos_limit", 7.0) + 1.0
        for sx in (-self.x_lim, self.x_lim):
            add_scene_geom(scene, box, (0.05, half, 0.01), (sx, 0.0, 0.01), (0.9, 0.15, 0.1, 1.0))


class PointCircleVecEnv(RobotTaskVecEnv):
    """``num_envs`` PointCircle copies (horizon 50); keywords: ``radius``, ``x_lim``, ``pos_limit``."""

    task_cls, robots_cls = CircleTask, PointRobots
    default_horizon = 50  # Table 1's (tasks.py passes the preset's)


#: PointCircle as a ``gymnasium.Env`` (registered as ``spacerl/PointCircle-v0``)
PointCircleEnv = single_env(PointCircleVecEnv)
