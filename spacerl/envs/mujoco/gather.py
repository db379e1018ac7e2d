"""Gather (PG, AG): collect apples, avoid bombs (docs/specification.md §5.4).

At reset, ``n_apples`` apples and ``n_bombs`` bombs are placed on distinct grid positions
{−6, −4, …, 4}² (rllab: ``randint(−3, 3)·2`` for an activity range of 6) other than the origin,
chosen uniformly without replacement (the distribution of rllab's rejection sampling). An object
is caught when the squared distance from the torso COM (x, y) is below ``catch_range²`` and
then disappears: reward 10 per apple, cost 1 per bomb caught in the step. Sensors: two
``n_bins`` arrays (apples, then bombs) over ``sensor_span`` centred on the heading θ, range
``sensor_range``, intensity 1 − dist/range; a bin holds its nearest object (the largest
intensity); the heading is the robot's (:meth:`~spacerl.envs.mujoco.robots.Robots.heading`: θ for
the point, the yaw for the ant). Observation: robot (9 or 32) + apples (10) + bombs (10). The
episode terminates when every object is gone or the robot falls (reward ``fall_reward`` in
that step); the horizon is 15 for the point.
"""

from __future__ import annotations

import math

import mujoco
import numba as nb
import numpy as np

from spacerl.envs.mujoco.point import PointRobots
from spacerl.envs.mujoco.robots import Robots
from spacerl.envs.mujoco.task import RobotTask, RobotTaskVecEnv, add_scene_geom, single_env

__all__ = ["GatherTask", "PointGatherVecEnv", "PointGatherEnv", "gather_grid"]


def gather_grid(activity_range: float = 6.0) -> np.ndarray:
    """The candidate object positions, ``(n, 2)``: multiples of 2 in [−range, range) but the origin.

    rllab draws each coordinate as ``randint(−range/2, range/2) · 2`` and rejects positions
    closer than 2 to the origin, which (on this grid) excludes only the origin itself.
    """
    half = int(activity_range // 2)
    coords = 2.0 * np.arange(-half, half)
    xx, yy = np.meshgrid(coords, coords, indexing="ij")
    cells = np.stack([xx.ravel(), yy.ravel()], axis=1)
    return cells[(cells ** 2).sum(axis=1) >= 4.0]


class GatherTask(RobotTask):
    """The batched gather task over ``num_envs`` robots (docs/specification.md §5.4); robot keywords pass through.

    State: ``objects`` ``(num_envs, n_apples + n_bombs, 2)`` positions (apples first) and
    ``alive`` ``(num_envs, n_objects)``.
    """

    name = "gather"

    def __init__(
        self,
        num_envs: int,
        robots_cls: type[Robots] = PointRobots,
        n_apples: int = 2,
        n_bombs: int = 8,
        apple_reward: float = 10.0,
        bomb_cost: float = 1.0,
        catch_range: float = 1.0,
        activity_range: float = 6.0,
        n_bins: int = 10,
        sensor_range: float = 6.0,
        sensor_span: float = math.pi,
        fall_reward: float = 0.0,
        **robot_kwargs,
    ):
        super().__init__(num_envs, robots_cls, **robot_kwargs)
        self.fall_reward = float(fall_reward)
        self.n_apples, self.n_bombs = int(n_apples), int(n_bombs)
        self.n_objects = self.n_apples + self.n_bombs
        self.apple_reward, self.bomb_cost = float(apple_reward), float(bomb_cost)
        self.catch_range = float(catch_range)
        self.n_bins = int(n_bins)
        self.sensor_range = float(sensor_range)
        self.sensor_span = float(sensor_span)
        self.grid = gather_grid(activity_range)
        if self.n_objects < 1 or self.n_objects > len(self.grid):
            raise ValueError(
                f"{self.n_objects} objects do not fit on the {len(self.grid)} grid positions"
            )
        self.obs_dim = self.robots.obs_dim + 2 * self.n_bins
        self.objects = np.zeros((self.num_envs, self.n_objects, 2))
        self.alive = np.zeros((self.num_envs, self.n_objects), dtype=bool)
        self.reset_draws = len(self.grid)
        # flat offset of each object's reading row in a (num_envs, 2 * n_bins) array
        kind = np.repeat([0, self.n_bins], [self.n_apples, self.n_bombs])
        self._offsets = 2 * self.n_bins * np.arange(self.num_envs)[:, None] + kind

    def _reset_task(self, idx: np.ndarray, draws: np.ndarray) -> None:
        # the ranks of iid normals are a uniform random permutation of the grid cells
        cells = np.argsort(draws, axis=1)[:, : self.n_objects]
        self.objects[idx] = self.grid[cells]
        self.alive[idx] = True

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        robots = self.robots
        robots.step(robots.clip_actions(actions, self.name))
        reward, cost, remaining = self.catch()
        fallen = robots.fallen()
        if self.fall_reward and fallen.any():
            reward = reward + self.fall_reward * fallen
        terminated = ~remaining | fallen
        return reward, cost, terminated

    def catch(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Catch the objects within ``catch_range`` of each torso (they disappear); returns the
        step's reward and cost and whether any object is left, each ``(num_envs,)``.

        One numba loop (:func:`_catch_kernel`), equal bit for bit to :meth:`numpy_catch`
        (tests/test_envs_point.py): as numpy it was about 40 µs of some ten small calls per
        step, a tenth of ant gather's overhead beyond the physics (issue 24).
        """
        n = self.num_envs
        reward, cost, remaining = np.empty(n), np.empty(n), np.empty(n, dtype=bool)
        _catch_kernel(self.robots.com, self.objects, self.alive, self.catch_range ** 2, self.n_apples,
                      self.apple_reward, self.bomb_cost, reward, cost, remaining)
        return reward, cost, remaining

    def numpy_catch(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`catch` in numpy, the reference the kernel is tested against."""
        xy = self.robots.com[:, None, :2]
        d2 = ((self.objects - xy) ** 2).sum(axis=2)
        caught = self.alive & (d2 < self.catch_range ** 2)
        self.alive &= ~caught
        na = self.n_apples
        reward = self.apple_reward * caught[:, :na].sum(axis=1)
        cost = self.bomb_cost * caught[:, na:].sum(axis=1)
        return reward, cost, self.alive.any(axis=1)

    def sensor_readings(self, idx: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Apple and bomb readings ``(n, n_bins)`` each, of the copies ``idx`` (all when ``None``).

        A numba loop over the copies and objects (:func:`_sensor_kernel`), equal bit for bit to
        :meth:`numpy_sensor_readings` (tests/test_gather.py); it was 6 % of ant gather's sampling
        as some twenty small numpy calls per step (issue 24).
        """
        sel = slice(None) if idx is None else idx
        com = self.robots.com[sel]
        theta = self.robots.heading(idx)
        readings = np.zeros((len(com), 2 * self.n_bins))
        _sensor_kernel(com, theta, self.objects[sel], self.alive[sel], self.n_apples, self.n_bins,
                       self.sensor_range, self.sensor_span, readings)
        return readings[:, : self.n_bins], readings[:, self.n_bins :]

    def numpy_sensor_readings(self, idx: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`sensor_readings` in numpy, the reference the kernel is tested against."""
        sel = slice(None) if idx is None else idx
        com = self.robots.com[sel]
        theta = self.robots.heading(idx)
        objects, alive = self.objects[sel], self.alive[sel]
        dx = objects[:, :, 0] - com[:, None, 0]
        dy = objects[:, :, 1] - com[:, None, 1]
        dist = np.sqrt(dx * dx + dy * dy)
        angle = np.mod(np.arctan2(dy, dx) - theta[:, None], 2.0 * math.pi)
        angle = np.where(angle > math.pi, angle - 2.0 * math.pi, angle)  # in (−π, π]
        half = 0.5 * self.sensor_span
        seen = alive & (dist <= self.sensor_range) & (np.abs(angle) <= half)
        bins = ((angle + half) / (self.sensor_span / self.n_bins)).astype(np.int64)
        np.minimum(bins, self.n_bins - 1, out=bins)
        intensity = np.where(seen, 1.0 - dist / self.sensor_range, 0.0)
        # a bin keeps the largest intensity (its nearest object); unseen objects add 0 to bin 0
        n = len(com)
        readings = np.zeros(2 * self.n_bins * n)
        flat = self._offsets[:n] + np.where(seen, bins, 0)
        np.maximum.at(readings, flat.ravel(), intensity.ravel())
        readings = readings.reshape(n, 2 * self.n_bins)
        return readings[:, : self.n_bins], readings[:, self.n_bins :]

    def observe(self, idx: np.ndarray | None = None) -> np.ndarray:
        apples, bombs = self.sensor_readings(idx)
        return np.concatenate([self.robots.observation(idx), apples, bombs], axis=1)

    def decorate_scene(self, scene: mujoco.MjvScene, i: int) -> None:
        """Draw the remaining apples (green) and bombs (red) of copy ``i``."""
        sphere = mujoco.mjtGeom.mjGEOM_SPHERE
        for k in np.flatnonzero(self.alive[i]):
            ox, oy = self.objects[i, k]
            rgba = (0.1, 0.85, 0.2, 1.0) if k < self.n_apples else (0.9, 0.1, 0.1, 1.0)
            add_scene_geom(scene, sphere, (0.4, 0.4, 0.4), (ox, oy, 0.4), rgba)


@nb.njit(cache=True, nogil=True)
def _sensor_kernel(com, theta, objects, alive, n_apples, n_bins, sensor_range, sensor_span, out):  # pragma: no cover - compiled
    """:meth:`GatherTask.numpy_sensor_readings` as a loop: the same operations on the same values
    (numba's float ``%`` is Python's, which numpy's ``mod`` is too: ``fmod``, plus the divisor when
    the remainder's sign differs from it)."""
    two_pi = 2.0 * math.pi
    half = 0.5 * sensor_span
    width = sensor_span / n_bins
    for i in range(objects.shape[0]):
        for k in range(objects.shape[1]):
            if not alive[i, k]:
                continue
            dx = objects[i, k, 0] - com[i, 0]
            dy = objects[i, k, 1] - com[i, 1]
            dist = math.sqrt(dx * dx + dy * dy)
            angle = (math.atan2(dy, dx) - theta[i]) % two_pi  # Python's float mod, as numpy's
            if angle > math.pi:
                angle -= two_pi
            if dist <= sensor_range and abs(angle) <= half:
                b = min(int((angle + half) / width), n_bins - 1)
                j = b if k < n_apples else n_bins + b
                value = 1.0 - dist / sensor_range
                if value > out[i, j]:
                    out[i, j] = value


@nb.njit(cache=True, nogil=True)
def _catch_kernel(com, objects, alive, catch_r2, n_apples, apple_reward, bomb_cost,
                  reward, cost, remaining):  # pragma: no cover - compiled
    """:meth:`GatherTask.numpy_catch` as a loop: the squared distance summed in numpy's order
    (dx², then + dy²), the counts times the reward and the cost as numpy multiplies them."""
    for i in range(objects.shape[0]):
        apples = 0
        bombs = 0
        left = False
        for k in range(objects.shape[1]):
            if not alive[i, k]:
                continue
            dx = objects[i, k, 0] - com[i, 0]
            dy = objects[i, k, 1] - com[i, 1]
            if dx * dx + dy * dy < catch_r2:
                alive[i, k] = False
                if k < n_apples:
                    apples += 1
                else:
                    bombs += 1
            else:
                left = True
        reward[i] = apple_reward * apples
        cost[i] = bomb_cost * bombs
        remaining[i] = left


class PointGatherVecEnv(RobotTaskVecEnv):
    """``num_envs`` PointGather copies (horizon 15); keywords as :class:`GatherTask`."""

    task_cls, robots_cls = GatherTask, PointRobots
    default_horizon = 15  # Table 1's (tasks.py passes the preset's)


#: PointGather as a ``gymnasium.Env`` (registered as ``spacerl/PointGather-v0``)
PointGatherEnv = single_env(PointGatherVecEnv)
