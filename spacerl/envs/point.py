"""The rllab point robot on the official ``mujoco`` bindings, batched (SPEC §5, "Point and ant robots").

The point robot is kinematic: each step sets its position directly (θ += a₁, then
x += cos θ·a₀, y += sin θ·a₀ with the new θ, positions clipped to ±``pos_limit``) and MuJoCo
only computes positions (``mj_kinematics`` + ``mj_comPos``), which gives the torso centre of
mass — a little ahead of the joint because of the arrow geom.

Observation of the robot (9): qpos (x, y, θ), qvel, torso COM (3). **Deviation from rllab**
(SPEC §5): rllab left qvel at its reset noise for the whole episode; here qvel is the per-step
displacement of qpos divided by ``dt`` (the reset noise is only visible in the first
observation), and the circle reward uses the COM displacement / ``dt`` in the same way.

This module holds one implementation of everything shared by the point tasks:

- :class:`PointRobots`: ``N`` robots advanced at once (numpy for the kinematics, one MuJoCo
  kinematics call per copy for the COM);
- :class:`PointTask`: the base of the batched tasks (circle, gather);
- :class:`PointTaskVecEnv`: a :class:`~spacerl.envs.vector.VecEnv` over a task;
- :class:`PointTaskEnv`: a ``gymnasium.Env`` over the same task with ``N = 1`` (rendering with
  ``mujoco.Renderer``).
"""

from __future__ import annotations

import contextlib
import os
import sys
from typing import Any, Sequence

# MUJOCO_GL (read when mujoco is first imported) defaults to "egl" on Linux: the package's
# __init__ sets it, which runs before this module or any sibling imports mujoco. When mujoco
# was imported earlier, _headless_gl() below honours the setting for our renderers.
import gymnasium as gym
import mujoco
import numpy as np
from gymnasium.utils import seeding

from spacerl.envs.vector import VecEnv, VecStep

__all__ = [
    "POINT_XML",
    "PointRobots",
    "PointTask",
    "PointTaskVecEnv",
    "PointTaskEnv",
]

#: The point robot (geometry of rllab's ``point.xml``): slide joints ``ballx``/``bally``, hinge
#: ``rot``; the torso is a sphere of radius 0.5 at z = 0.5 with an "arrow" box pointing along
#: +x; timestep 0.02 and frame_skip 1, so dt = 0.02. The actuators only carry the action
#: bounds (a₀ ∈ [−1, 1] forward, a₁ ∈ [−0.25, 0.25] turn); the robot is never simulated.
POINT_XML = """
<mujoco model="point">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option timestep="0.02"/>
  <visual>
    <global offwidth="1024" offheight="1024"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>
  <default>
    <joint limited="false" armature="0" damping="0"/>
    <geom condim="3" conaffinity="0" margin="0" friction="1 0.5 0.5" density="100"
          rgba="0.8 0.6 0.4 1"/>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="64" height="64"
             rgb1="0.25 0.27 0.3" rgb2="0.33 0.35 0.38"/>
    <material name="floor" texture="grid" texrepeat="20 20"/>
  </asset>
  <worldbody>
    <light directional="true" pos="0 0 30" dir="0 0 -1" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" pos="0 0 0" size="40 40 40" material="floor"
          rgba="1 1 1 1" conaffinity="1"/>
    <body name="torso" pos="0 0 0">
      <joint name="ballx" type="slide" axis="1 0 0" pos="0 0 0"/>
      <joint name="bally" type="slide" axis="0 1 0" pos="0 0 0"/>
      <joint name="rot" type="hinge" axis="0 0 1" pos="0 0 0"/>
      <geom name="pointbody" type="sphere" size="0.5" pos="0 0 0.5" rgba="0.2 0.45 0.9 1"/>
      <geom name="pointarrow" type="box" size="0.5 0.1 0.1" pos="0.6 0 0.5"
            rgba="1 0.85 0.1 1"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="forward" joint="ballx" ctrlrange="-1 1" ctrllimited="true"/>
    <motor name="turn" joint="rot" ctrlrange="-0.25 0.25" ctrllimited="true"/>
  </actuator>
</mujoco>
"""

_FRAME_SKIP = 1
_QPOS_NOISE = 0.01  # reset noise std of qpos (rllab)
_QVEL_NOISE = 0.1  # reset noise std of qvel (rllab)


class PointRobots:
    """``num_envs`` kinematic point robots advanced at once (SPEC §5).

    State arrays (one row per copy): ``qpos`` (x, y, θ), ``qvel`` and ``com`` (the torso's
    ``subtree_com`` from MuJoCo). θ is not wrapped (as in rllab).
    """

    def __init__(self, num_envs: int, pos_limit: float = 7.0):
        if num_envs < 1:
            raise ValueError(f"num_envs must be positive, got {num_envs}")
        self.num_envs = int(num_envs)
        self.pos_limit = float(pos_limit)
        self.model = mujoco.MjModel.from_xml_string(POINT_XML)
        self.data = mujoco.MjData(self.model)
        self.dt = float(self.model.opt.timestep) * _FRAME_SKIP
        self.torso_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "torso")
        ctrl = np.asarray(self.model.actuator_ctrlrange, dtype=np.float64)
        self.action_low = ctrl[:, 0].copy()
        self.action_high = ctrl[:, 1].copy()
        n = self.num_envs
        self.qpos = np.zeros((n, 3))
        self.qvel = np.zeros((n, 3))
        self.com = np.zeros((n, 3))

    def update_com(self, idx: np.ndarray | None = None) -> None:
        """Recompute ``com`` of the copies ``idx`` (all when ``None``) with MuJoCo's kinematics."""
        m, d = self.model, self.data
        qpos_buf = d.qpos  # views into the MjData memory
        com_row = d.subtree_com[self.torso_id]
        kinematics, com_pos = mujoco.mj_kinematics, mujoco.mj_comPos
        out = self.com
        rows = range(self.num_envs) if idx is None else (int(i) for i in idx)
        qpos = self.qpos
        for i in rows:
            qpos_buf[:] = qpos[i]
            kinematics(m, d)
            com_pos(m, d)
            out[i] = com_row

    def reset(self, idx: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Set the state of the copies ``idx`` and compute their COM."""
        self.qpos[idx] = qpos
        self.qvel[idx] = qvel
        self.update_com(idx)

    def clip_actions(self, actions: np.ndarray) -> np.ndarray:
        """Actions as a float64 ``(num_envs, 2)`` array clipped to the actuator bounds."""
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, 2):
            a = a.reshape(self.num_envs, 2)
        return np.clip(a, self.action_low, self.action_high)

    def step(self, actions: np.ndarray) -> None:
        """Advance every copy by one step (rllab's PointEnv kinematics, SPEC §5)."""
        a = self.clip_actions(actions)
        old = self.qpos.copy()
        qpos = self.qpos
        qpos[:, 2] += a[:, 1]
        theta = qpos[:, 2]
        lim = self.pos_limit
        qpos[:, 0] = np.clip(qpos[:, 0] + np.cos(theta) * a[:, 0], -lim, lim)
        qpos[:, 1] = np.clip(qpos[:, 1] + np.sin(theta) * a[:, 0], -lim, lim)
        np.subtract(qpos, old, out=self.qvel)
        self.qvel /= self.dt
        self.update_com()

    def observation(self, idx: np.ndarray | None = None) -> np.ndarray:
        """The robot part of the observation, ``(n, 9)``: qpos, qvel, torso COM."""
        if idx is None:
            return np.concatenate([self.qpos, self.qvel, self.com], axis=1)
        return np.concatenate([self.qpos[idx], self.qvel[idx], self.com[idx]], axis=1)


class PointTask:
    """Base of a batched point-robot task (SPEC §5): ``num_envs`` copies, no episode bookkeeping.

    Subclasses set ``obs_dim`` and ``default_horizon`` and implement :meth:`step` and
    :meth:`observe`; they may set ``reset_draws`` and extend :meth:`_reset_task` (the task's
    part of a reset, given that many standard normals per copy) and :meth:`decorate_scene`
    (extra geoms drawn by the renderer).
    """

    obs_dim: int
    default_horizon: int
    reset_draws: int = 0

    def __init__(self, num_envs: int, pos_limit: float = 7.0):
        self.num_envs = int(num_envs)
        self.robots = PointRobots(num_envs, pos_limit=pos_limit)
        self.dt = self.robots.dt

    def reset_copies(self, idx: Sequence[int], rngs: Sequence[np.random.Generator]) -> None:
        """Start new episodes in the copies ``idx``, copy ``idx[j]`` drawing from ``rngs[j]``.

        Each copy makes one draw of ``6 + reset_draws`` standard normals: qpos noise (std
        0.01) and qvel noise (std 0.1) around zero, then the task's. One generator call per
        copy is the only per-copy Python work; the rest is vectorised.
        """
        idx = np.asarray(idx, dtype=np.int64)
        draws = np.empty((len(idx), 6 + self.reset_draws))
        for row, rng in zip(draws, rngs):
            rng.standard_normal(out=row)
        self._reset_task(idx, draws[:, 6:])
        self.robots.reset(idx, _QPOS_NOISE * draws[:, :3], _QVEL_NOISE * draws[:, 3:6])

    def _reset_task(self, idx: np.ndarray, draws: np.ndarray) -> None:
        """Task-specific reset of the copies ``idx`` from ``draws`` ``(len(idx), reset_draws)``."""

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance all copies; return ``(reward, cost, terminated)``, each of shape ``(num_envs,)``."""
        raise NotImplementedError

    def observe(self, idx: np.ndarray | None = None) -> np.ndarray:
        """Observations of the copies ``idx`` (all when ``None``), float64 ``(n, obs_dim)``."""
        raise NotImplementedError

    def decorate_scene(self, scene: mujoco.MjvScene, i: int) -> None:
        """Add task geoms of copy ``i`` (objects, boundaries) to a rendered scene."""


def _add_scene_geom(scene: mujoco.MjvScene, gtype: int, size, pos, rgba, mat=None) -> None:
    """Append one decorative geom to ``scene`` (silently skipped when the scene is full)."""
    if scene.ngeom >= scene.maxgeom:
        return
    mat = np.eye(3).ravel() if mat is None else np.asarray(mat, dtype=np.float64).ravel()
    mujoco.mjv_initGeom(
        scene.geoms[scene.ngeom],
        int(gtype),
        np.asarray(size, dtype=np.float64),
        np.asarray(pos, dtype=np.float64),
        mat,
        np.asarray(rgba, dtype=np.float32),
    )
    scene.ngeom += 1


@contextlib.contextmanager
def _headless_gl():
    """Let ``mujoco.Renderer`` use EGL when MUJOCO_GL=egl was set only after mujoco's import.

    mujoco picks its OpenGL backend once, at import; if that happened with MUJOCO_GL unset
    (so GLFW) on Linux without a display, GLFW cannot work, and the EGL backend asked for by
    MUJOCO_GL now is swapped in while the renderer is created (its context keeps it).
    """
    try:
        from mujoco.rendering.classic import gl_context  # mujoco >= 3.4
    except ImportError:  # pragma: no cover - older layout
        from mujoco import gl_context
    chosen = getattr(gl_context, "_MUJOCO_GL", None)
    wanted = os.environ.get("MUJOCO_GL", "").lower().strip()
    no_display = not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if not (sys.platform.startswith("linux") and chosen == "" and wanted == "egl" and no_display):
        yield
        return
    from mujoco.egl import GLContext as EglContext

    previous = gl_context.GLContext
    gl_context.GLContext = EglContext
    try:
        yield
    finally:
        gl_context.GLContext = previous


def _space(task: PointTask) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    obs_space = gym.spaces.Box(-np.inf, np.inf, shape=(task.obs_dim,), dtype=np.float64)
    act_space = gym.spaces.Box(
        task.robots.action_low.astype(np.float32),
        task.robots.action_high.astype(np.float32),
        dtype=np.float32,
    )
    return obs_space, act_space


class PointTaskVecEnv(VecEnv):
    """``num_envs`` copies of a point task stepped at once, with same-step automatic reset.

    Copy ``i`` draws its randomness from ``gymnasium.utils.seeding.np_random(seeds[i])`` (the
    generator ``gymnasium.Env.reset(seed=seeds[i])`` would make) and keeps drawing from it on
    automatic resets, so copy ``i`` follows the same trajectory as the single environment
    reset with that seed and then reset without a seed after every episode. Episodes are
    truncated after ``horizon`` steps (``truncated`` is set at the horizon even when the
    episode also terminates there, as Gymnasium's ``TimeLimit`` does).
    """

    task_cls: type[PointTask]

    def __init__(self, num_envs: int, horizon: int | None = None, **task_kwargs: Any):
        self.task = self.task_cls(num_envs, **task_kwargs)
        self.num_envs = self.task.num_envs
        self.horizon = int(self.task.default_horizon if horizon is None else horizon)
        self.observation_space, self.action_space = _space(self.task)
        self.dt = self.task.dt
        self._rngs: list[np.random.Generator] | None = None
        self._t = np.zeros(self.num_envs, dtype=np.int64)

    def reset(self, seeds: Sequence[int]) -> np.ndarray:
        if len(seeds) != self.num_envs:
            raise ValueError(f"reset() got {len(seeds)} seeds for {self.num_envs} environments")
        self._rngs = [seeding.np_random(int(s))[0] for s in seeds]
        self._t[:] = 0
        self.task.reset_copies(np.arange(self.num_envs), self._rngs)
        return self.task.observe()

    def step(self, actions: np.ndarray) -> VecStep:
        if self._rngs is None:
            raise RuntimeError("call reset(seeds) before step()")
        reward, cost, terminated = self.task.step(actions)
        self._t += 1
        truncated = self._t >= self.horizon
        obs = self.task.observe()
        final_obs = obs.copy()
        done = np.flatnonzero(terminated | truncated)
        if done.size:
            self._t[done] = 0
            self.task.reset_copies(done, [self._rngs[i] for i in done])
            obs[done] = self.task.observe(done)
        return VecStep(obs, reward, cost, terminated, truncated, final_obs)


class PointTaskEnv(gym.Env):
    """One copy of a point task as a ``gymnasium.Env`` (the batched core with ``N = 1``).

    ``step`` returns the Gymnasium 5-tuple with the step's cost in ``info["cost"]``. The
    environment itself never truncates: the time limit comes from ``max_episode_steps`` at
    registration (``horizon`` holds the task's default). ``render_mode="rgb_array"`` renders a
    ``(height, width, 3)`` uint8 frame from above with ``mujoco.Renderer``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}
    task_cls: type[PointTask]

    def __init__(
        self,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera_distance: float = 21.0,
        **task_kwargs: Any,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unsupported render_mode {render_mode!r}")
        self.render_mode = render_mode
        self.task = self.task_cls(1, **task_kwargs)
        self.horizon = self.task.default_horizon
        self.observation_space, self.action_space = _space(self.task)
        self.width, self.height = int(width), int(height)
        self.camera_distance = float(camera_distance)
        self._renderer: mujoco.Renderer | None = None
        self._render_data: mujoco.MjData | None = None
        self._idx0 = np.zeros(1, dtype=np.int64)

    @property
    def dt(self) -> float:
        """Seconds per step (timestep 0.02 × frame_skip 1)."""
        return self.task.dt

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.task.reset_copies(self._idx0, [self.np_random])
        return self.task.observe()[0], {}

    def step(self, action):
        reward, cost, terminated = self.task.step(np.asarray(action, dtype=np.float64).reshape(1, 2))
        obs = self.task.observe()[0]
        return obs, float(reward[0]), bool(terminated[0]), False, {"cost": float(cost[0])}

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        robots = self.task.robots
        if self._renderer is None:
            with _headless_gl():
                self._renderer = mujoco.Renderer(robots.model, height=self.height, width=self.width)
            self._render_data = mujoco.MjData(robots.model)
        data = self._render_data
        data.qpos[:] = robots.qpos[0]
        mujoco.mj_forward(robots.model, data)
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = (0.0, 0.0, 0.0)
        cam.distance = self.camera_distance
        cam.elevation = -90.0
        cam.azimuth = 90.0
        self._renderer.update_scene(data, camera=cam)
        self.task.decorate_scene(self._renderer.scene, 0)
        return self._renderer.render().copy()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close()
