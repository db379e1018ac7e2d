"""Robot tasks: a task over a batch of robots, its native VecEnv, and its Gymnasium Env.

* :class:`RobotTask`: ``num_envs`` copies of one task (circle, gather) over a batch of robots
  (:mod:`spacerl.envs.mujoco.robots`); no episode bookkeeping;
* :class:`RobotTaskVecEnv`: a :class:`~spacerl.envs.vector.VecEnv` over a task, with
  same-step automatic resets and per-episode seeds;
* :class:`RobotTaskEnv`: a ``gymnasium.Env`` over the same task with ``N = 1`` (rendering
  with ``mujoco.Renderer``).

A concrete task is declared once, as its vectorised environment: it names a :class:`RobotTask`
subclass and a robot class, may change the task's defaults, and gives Table 1's horizon (the
default of its ``horizon`` argument, which :mod:`spacerl.tasks` passes); :func:`single_env`
derives its Gymnasium environment::

    class AntCircleVecEnv(RobotTaskVecEnv):
        task_cls, robots_cls = CircleTask, AntRobots
        task_defaults = {"x_lim": 1.0}
        default_horizon = 500

    AntCircleEnv = single_env(AntCircleVecEnv)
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

from spacerl.envs.mujoco.robots import Robots
from spacerl.envs.seeding import EpisodeDraws, episode_seeds
from spacerl.envs.vector import VecEnv, VecStep, episode_seed

__all__ = ["RobotTask", "RobotTaskVecEnv", "RobotTaskEnv", "add_scene_geom", "single_env"]


class RobotTask:
    """Base of a batched robot task (docs/specification.md §5): ``num_envs`` copies, no episode bookkeeping.

    Subclasses call ``super().__init__`` with their robot class and
    implement :meth:`step` and :meth:`observe`; they may set ``reset_draws`` and extend
    :meth:`_reset_task` (the task's part of a reset, given that many standard normals per
    copy) and :meth:`decorate_scene` (extra geoms drawn by the renderer). ``obs_dim`` defaults
    to the robot's.
    """

    reset_draws: int = 0
    name: str = "task"

    def __init__(self, num_envs: int, robots_cls: type[Robots], **robot_kwargs: Any):
        self.num_envs = int(num_envs)
        self.robots = robots_cls(num_envs, **robot_kwargs)
        self.dt = self.robots.dt
        self.obs_dim = self.robots.obs_dim

    def reset_copies(self, idx: Sequence[int], rngs: Sequence[np.random.Generator]) -> None:
        """Start new episodes in the copies ``idx``, copy ``idx[j]`` drawing from ``rngs[j]``.

        Each copy makes one draw of ``robots.reset_draws + reset_draws`` standard normals: the
        robot's reset noise, then the task's. One generator call per copy is the only per-copy
        Python work; the rest is vectorised.
        """
        draws = np.empty((len(idx), self.draws_per_reset))
        for row, rng in zip(draws, rngs):
            rng.standard_normal(out=row)
        self.reset_from_draws(idx, draws)

    @property
    def draws_per_reset(self) -> int:
        """Standard normals one copy's reset takes: the robot's, then the task's."""
        return self.robots.reset_draws + self.reset_draws

    def reset_from_draws(self, idx: Sequence[int], draws: np.ndarray) -> None:
        """:meth:`reset_copies` from the draws ``(len(idx), draws_per_reset)`` already made."""
        idx = np.asarray(idx, dtype=np.int64)
        k = self.robots.reset_draws
        self._reset_task(idx, draws[:, k:])
        self.robots.reset(idx, draws[:, :k])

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


def add_scene_geom(scene: mujoco.MjvScene, gtype: int, size, pos, rgba, mat=None) -> None:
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


def _spaces(task: RobotTask) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    obs_space = gym.spaces.Box(-np.inf, np.inf, shape=(task.obs_dim,), dtype=np.float64)
    act_space = gym.spaces.Box(
        task.robots.action_low.astype(np.float32),
        task.robots.action_high.astype(np.float32),
        dtype=np.float32,
    )
    return obs_space, act_space


class RobotTaskVecEnv(VecEnv):
    """``num_envs`` copies of a robot task stepped at once, with same-step automatic reset.

    Episode ``j`` of copy ``i`` draws its randomness from
    ``gymnasium.utils.seeding.np_random(episode_seed(seeds[i], j))`` — the generator that
    ``gymnasium.Env.reset(seed=episode_seed(seeds[i], j))`` would make — so any episode can be
    replayed alone, and the first one is the single environment's ``reset(seed=seeds[i])``.
    Episodes are truncated after ``horizon`` steps (``truncated`` is set at the horizon even
    when the episode also terminates there, as Gymnasium's ``TimeLimit`` does).
    """

    task_cls: type[RobotTask]
    robots_cls: type[Robots]
    task_defaults: dict[str, Any] = {}
    default_horizon: int  # Table 1's, set by the concrete class

    def __init__(self, num_envs: int, horizon: int | None = None, **task_kwargs: Any):
        self.task = self.task_cls(num_envs, robots_cls=self.robots_cls, **{**self.task_defaults, **task_kwargs})
        self.num_envs = self.task.num_envs
        self.horizon = int(horizon or self.default_horizon)
        self.observation_space, self.action_space = _spaces(self.task)
        self.dt = self.task.dt
        self._seeds: list[int] | None = None
        self._episode = np.zeros(self.num_envs, dtype=np.int64)
        self._t = np.zeros(self.num_envs, dtype=np.int64)
        self._draws = EpisodeDraws()

    @property
    def model(self) -> mujoco.MjModel:
        return self.task.robots.model

    def _rng(self, i: int) -> np.random.Generator:
        """Copy ``i``'s generator of its current episode (the reference :meth:`_reset` reproduces)."""
        return seeding.np_random(episode_seed(self._seeds[i], int(self._episode[i])))[0]

    def _reset(self, idx: np.ndarray) -> None:
        """Start the current episodes of the copies ``idx``: the draws of ``[self._rng(i) for i in idx]``,
        made by one reusable generator (:mod:`spacerl.envs.seeding`; 37 µs less per copy)."""
        seeds = episode_seeds([self._seeds[i] for i in idx], self._episode[idx])
        draws = self._draws.normals(seeds, np.empty((len(idx), self.task.draws_per_reset)))
        self.task.reset_from_draws(idx, draws)

    def reset(self, seeds: Sequence[int]) -> np.ndarray:
        if len(seeds) != self.num_envs:
            raise ValueError(f"reset() got {len(seeds)} seeds for {self.num_envs} environments")
        self._seeds = [int(s) for s in seeds]
        self._episode[:] = 0
        self._t[:] = 0
        self._reset(np.arange(self.num_envs))
        return self.task.observe()

    def step(self, actions: np.ndarray) -> VecStep:
        if self._seeds is None:
            raise RuntimeError("call reset(seeds) before step()")
        try:
            reward, cost, terminated = self.task.step(actions)
        except ValueError as exc:  # a bad action, before the simulation moved
            raise ValueError(f"{type(self).__name__}: {exc}") from None
        self._t += 1
        truncated = self._t >= self.horizon
        obs = self.task.observe()
        final_obs = obs.copy()
        done = np.flatnonzero(terminated | truncated)
        if done.size:
            self._t[done] = 0
            self._episode[done] += 1
            self._reset(done)
            obs[done] = self.task.observe(done)
        return VecStep(obs, reward, cost, terminated, truncated, final_obs)


class RobotTaskEnv(gym.Env):
    """One copy of a robot task as a ``gymnasium.Env`` (the batched core with ``N = 1``).

    ``step`` returns the Gymnasium 5-tuple with the step's cost in ``info["cost"]``. The
    environment itself never truncates: the time limit comes from ``max_episode_steps`` at
    registration (``horizon`` holds Table 1's). ``render_mode="rgb_array"`` renders a
    ``(height, width, 3)`` uint8 frame with ``mujoco.Renderer``: from above the arena for a
    robot whose ``camera`` is ``"fixed"``, following the robot for ``"follow"``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}
    task_cls: type[RobotTask]
    robots_cls: type[Robots]
    task_defaults: dict[str, Any] = {}
    default_horizon: int  # Table 1's, set by the concrete class

    def __init__(
        self,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera_distance: float | None = None,
        **task_kwargs: Any,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unsupported render_mode {render_mode!r}")
        self.render_mode = render_mode
        self.task = self.task_cls(1, robots_cls=self.robots_cls, **{**self.task_defaults, **task_kwargs})
        self.horizon = int(self.default_horizon)
        self.observation_space, self.action_space = _spaces(self.task)
        self.width, self.height = int(width), int(height)
        follow = self.task.robots.camera == "follow"
        self.camera_distance = float(camera_distance if camera_distance is not None else (8.0 if follow else 21.0))
        self._renderer: mujoco.Renderer | None = None
        self._render_data: mujoco.MjData | None = None
        self._idx0 = np.zeros(1, dtype=np.int64)

    @property
    def dt(self) -> float:
        """Seconds per environment step."""
        return self.task.dt

    @property
    def model(self) -> mujoco.MjModel:
        return self.task.robots.model

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.task.reset_copies(self._idx0, [self.np_random])
        return self.task.observe()[0], {}

    def step(self, action):
        action = np.asarray(action, dtype=np.float64).reshape(1, -1)
        try:
            reward, cost, terminated = self.task.step(action)
        except ValueError as exc:  # a bad action, before the simulation moved
            raise ValueError(f"{type(self).__name__}: {exc}") from None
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
        robots.set_render_state(0, data)
        mujoco.mj_forward(robots.model, data)
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.distance = self.camera_distance
        if robots.camera == "follow":
            cam.lookat[:] = robots.com[0]
            cam.elevation = -45.0
            cam.azimuth = 90.0
        else:
            cam.lookat[:] = (0.0, 0.0, 0.0)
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


#: what a task's declaration (its vectorised environment) gives its Gymnasium environment
_DECLARED = ("task_cls", "robots_cls", "task_defaults", "default_horizon")


def single_env(vec_env: type[RobotTaskVecEnv], name: str | None = None) -> type[RobotTaskEnv]:
    """The ``gymnasium.Env`` class of the task that ``vec_env`` declares: the same task, robots,
    task defaults and horizon, one copy. It is named ``name`` (default: ``vec_env``'s name with
    ``VecEnv`` → ``Env``); bind it to that name in ``vec_env``'s module, so that it pickles and
    ``"module:Name"`` (its Gymnasium entry point) finds it."""
    name = name or vec_env.__name__.replace("VecEnv", "Env")
    attrs = {k: getattr(vec_env, k) for k in _DECLARED}
    attrs.update(__module__=vec_env.__module__, __qualname__=name,
                 __doc__=f"{name.removesuffix('Env')} as a ``gymnasium.Env``: one copy of :class:`{vec_env.__name__}`.")
    return type(name, (RobotTaskEnv,), attrs)
