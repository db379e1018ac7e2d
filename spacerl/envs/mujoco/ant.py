"""The rllab ant on batched MuJoCo physics (docs/specification.md §5.2).

The model (:mod:`spacerl.envs.mujoco.ant_model`) is written from the parameters
docs/specification.md §5.2 lists for rllab's ``ant.xml`` (the robot of the CPO ant tasks), not
taken from Gymnasium's Ant-v5, which is a different robot (timestep 0.01 × 5 frames, gear 150,
stiffer contacts, another start pose):

- a sphere torso (radius 0.25) with four legs of three capsules (radius 0.08), a free joint
  and eight hinges (nq 15, nv 14), joints with armature 1 and damping 1, hips ±30°, ankles
  [30°, 70°] or [−70°, −30°];
- eight motors with gear 1 and ctrlrange ±150: the action is the raw torque;
- geoms with condim 3, friction (1, 0.5, 0.5), margin 0.01, solref (0.02, 1), solimp
  (0.8, 0.8, 0.01) and density 5 (total mass ≈ 0.911);
- timestep 0.02 s with the RK4 integrator and one physics step per environment step;
- start pose ``INIT_QPOS``: torso at z = 0.55, upright, ankles bent to ±1 rad (rllab's
  ``init_qpos``); reset noise qpos N(0, 0.01²) and qvel N(0, 0.1²) (the noise is added to the
  quaternion too, as rllab does; MuJoCo normalises it when it uses it).

Observation of the robot (32): qpos (15), qvel (14) and the torso's subtree centre of mass
(3), all at the state after the step; ``com_vel`` (the circle's velocity) is that centre of
mass's linear velocity. They are the quantities of the model's ``subtreecom`` and
``subtreelinvel`` sensors, but computed here in numpy for all copies at once
(:class:`SubtreeCom`: the ant's forward kinematics in closed form, equal to MuJoCo's to
rounding, ~1e-15), which saves the extra position and velocity stages MuJoCo would run after
each step to make its sensors current (≈ 18 % of an RK4 step). The episode must end
(:meth:`AntRobots.fallen`) when the state is not finite — MuJoCo itself replaces a diverged
state by the model's default and raises a warning counter, which counts as a fall too — or
torso z (qpos[2]) leaves [0.2, 1.0].

Stepping (:mod:`spacerl.envs.mujoco.physics`): every copy advances in one C call, with :class:`mujoco.batch.Batch` (mujoco ≥
4.0.1) when the installed mujoco has it, else with threads that each loop ``mj_step`` over a
slice of per-copy ``MjData`` (mujoco releases the GIL). Both give, bit for bit, the state
(qpos, qvel, warm start) that one ``MjData`` stepped with ``mj_step`` has.
"""

from __future__ import annotations

import math

import mujoco
import numba as nb
import numpy as np

from spacerl.envs.mujoco.ant_kinematics import SubtreeCom
from spacerl.envs.mujoco.ant_model import ANT_XML, INIT_QPOS, ant_xml
from spacerl.envs.mujoco.circle import CircleTask
from spacerl.envs.mujoco.gather import GatherTask
from spacerl.envs.mujoco.physics import _BatchSims, _ThreadedSims, batch_available, default_threads
from spacerl.envs.mujoco.robots import Robots
from spacerl.envs.mujoco.task import RobotTaskVecEnv, single_env

__all__ = [
    "ANT_XML",
    "INIT_QPOS",
    "AntCircleEnv",
    "AntCircleTask",
    "AntCircleVecEnv",
    "AntGatherEnv",
    "AntGatherTask",
    "AntGatherVecEnv",
    "AntRobots",
    "SubtreeCom",
    "ant_xml",
    "batch_available",
    "default_threads",
]

_QPOS_NOISE = 0.01  # reset noise std of qpos (rllab)
_QVEL_NOISE = 0.1  # reset noise std of qvel (rllab)
_Z_RANGE = (0.2, 1.0)  # the torso height outside which the ant has fallen (CPO task code)


class AntRobots(Robots):
    """``num_envs`` rllab ants stepped together (docs/specification.md §5.2).

    Args:
        num_envs: the number of copies.
        nthread: physics threads (default :func:`default_threads`, at most one per 8 copies).
        backend: ``"batch"`` (``mujoco.batch.Batch``), ``"threads"`` (the fallback) or
            ``"auto"`` (the batch where the installed mujoco has it).
        walls: put walls around the arena at this distance (:func:`ant_xml`; gather: 7).

    State: ``qpos`` ``(num_envs, 15)`` and ``qvel`` ``(num_envs, 14)`` (read them, do not
    write them: :meth:`reset` sets a state), ``com``/``com_vel`` ``(num_envs, 3)``.
    """

    name = "ant"
    camera = "follow"

    def __init__(self, num_envs: int, nthread: int | None = None, backend: str = "auto",
                 walls: float | None = None):
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be positive, got {num_envs}")
        if backend not in ("auto", "batch", "threads"):
            raise ValueError(f"backend must be 'auto', 'batch' or 'threads', got {backend!r}")
        if backend == "auto":
            backend = "batch" if batch_available() else "threads"
        elif backend == "batch" and not batch_available():
            raise ValueError(f"mujoco {mujoco.__version__} has no mujoco.batch.Batch; use backend='threads'")
        self.num_envs = n = int(num_envs)
        # a thread per 8 copies at least: handing one copy to each thread costs more than it
        # saves (an ant step is ~45–90 µs); at the study budget's 20 copies two threads halve the
        # physics on an idle 2-core machine (docs/benchmarks.md, issue 24)
        self.nthread = max(1, min(default_threads(), n // 8)) if nthread is None else int(nthread)
        if self.nthread < 1:
            raise ValueError(f"nthread must be positive, got {nthread}")
        self.walls = None if walls is None else float(walls)
        self.model = model = mujoco.MjModel.from_xml_string(ant_xml(walls))
        self.dt = float(model.opt.timestep)  # frame_skip 1
        self.obs_dim = model.nq + model.nv + 3
        self.act_dim = model.nu
        self.reset_draws = model.nq + model.nv
        ctrl = np.asarray(model.actuator_ctrlrange, dtype=np.float64)
        self.action_low = ctrl[:, 0].copy()
        self.action_high = ctrl[:, 1].copy()
        self.torso_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "torso")
        self._subtree_com = SubtreeCom(model)
        sims = _BatchSims if backend == "batch" else _ThreadedSims
        self._sims = sims(model, n, self.nthread)
        self.backend = self._sims.backend
        self.qpos = self._sims.qpos
        self.qvel = self._sims.qvel
        self.com = np.zeros((n, 3))
        self.com_vel = np.zeros((n, 3))
        self._diverged = np.zeros(n, dtype=bool)
        self.reset(np.arange(n), np.zeros((n, self.reset_draws)))

    def _update_com(self, idx: np.ndarray | None = None) -> None:
        if idx is None:
            self._subtree_com(self.qpos, self.qvel, self.com, self.com_vel)
            return
        com, vel = np.empty((len(idx), 3)), np.empty((len(idx), 3))
        self._subtree_com(self.qpos[idx], self.qvel[idx], com, vel)
        self.com[idx] = com
        self.com_vel[idx] = vel

    def reset(self, idx: np.ndarray, draws: np.ndarray) -> None:
        idx = np.asarray(idx, dtype=np.int64).reshape(-1)
        draws = np.asarray(draws, dtype=np.float64).reshape(len(idx), self.reset_draws)
        if len(idx) == 0:
            return
        order = np.argsort(idx, kind="stable")  # the batch takes sorted, unique ids
        idx, draws = idx[order], draws[order]
        if len(idx) > 1 and not (idx[1:] > idx[:-1]).all():
            raise ValueError("reset(): repeated copy indices")
        nq = self.model.nq
        self._set_sorted(idx, INIT_QPOS + _QPOS_NOISE * draws[:, :nq], _QVEL_NOISE * draws[:, nq:])

    def set_state(self, idx: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Start the copies ``idx`` from the given state (``mj_resetData``, then qpos, qvel)."""
        idx = np.asarray(idx, dtype=np.int64).reshape(-1)
        qpos = np.asarray(qpos, dtype=np.float64).reshape(len(idx), self.model.nq)
        qvel = np.asarray(qvel, dtype=np.float64).reshape(len(idx), self.model.nv)
        if len(idx) == 0:
            return
        order = np.argsort(idx, kind="stable")
        idx = idx[order]
        if len(idx) > 1 and not (idx[1:] > idx[:-1]).all():
            raise ValueError("set_state(): repeated copy indices")
        self._set_sorted(idx, qpos[order], qvel[order])

    def _set_sorted(self, idx: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        if idx[0] < 0 or idx[-1] >= self.num_envs:
            raise IndexError(f"copy index out of range for {self.num_envs} copies")
        self._sims.reset(idx, qpos, qvel)
        self._diverged[idx] = False
        self._update_com(idx)

    def step(self, actions: np.ndarray) -> None:
        np.copyto(self._sims.ctrl, actions)
        self._diverged |= self._sims.step()
        self._update_com()

    def observation(self, idx: np.ndarray | None = None) -> np.ndarray:
        if idx is None:
            return np.concatenate([self.qpos, self.qvel, self.com], axis=1)
        return np.concatenate([self.qpos[idx], self.qvel[idx], self.com[idx]], axis=1)

    def heading(self, idx: np.ndarray | None = None) -> np.ndarray:
        """Yaw of the torso: the angle in the plane of its x axis rotated by the quaternion.

        With q = (w, x, y, z) the rotated x axis is (w²+x²−y²−z², 2(xy+wz), 2(xz−wy)) up to
        the factor |q|², so the angle needs no normalisation. (The CPO code used a raw
        quaternion component instead; see docs/specification.md §7, D25.)
        """
        q = self.qpos[:, 3:7] if idx is None else self.qpos[idx, 3:7]
        out = np.empty(len(q))
        _yaw_kernel(q, out)  # numpy's six calls cost 10 µs a step for 20 copies (issue 24)
        return out

    def numpy_heading(self, idx: np.ndarray | None = None) -> np.ndarray:
        """:meth:`heading` in numpy, the reference the kernel is tested against: numpy's products and
        sums, then the C library's atan2 per copy, as the kernel calls it. (``np.arctan2`` is not that
        reference everywhere: on CPUs with AVX-512 numpy has its own vectorised routine, which differs
        from the C library's by one ulp in 7,362 of 100,000 random pairs, measured 2026-12-25.)"""
        q = self.qpos[:, 3:7] if idx is None else self.qpos[idx, 3:7]
        w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
        return np.array([math.atan2(a, b) for a, b in zip(2.0 * (x * y + w * z), w * w + x * x - y * y - z * z)],
                        dtype=float)

    def fallen(self) -> np.ndarray:
        """Diverged, non-finite or with the torso outside ``_Z_RANGE``: one numba loop
        (:func:`_fallen_kernel`, four numpy calls before, issue 24), tested equal to :meth:`numpy_fallen`."""
        out = np.empty(self.num_envs, dtype=bool)
        _fallen_kernel(self.qpos, self.qvel, self._diverged, _Z_RANGE[0], _Z_RANGE[1], out)
        return out

    def numpy_fallen(self) -> np.ndarray:
        """:meth:`fallen` in numpy, the reference the kernel is tested against."""
        z = self.qpos[:, 2]
        lo, hi = _Z_RANGE
        finite = np.isfinite(self.qpos).all(axis=1) & np.isfinite(self.qvel).all(axis=1)
        return self._diverged | ~finite | ~((z >= lo) & (z <= hi))

    def set_render_state(self, i: int, data: mujoco.MjData) -> None:
        data.qpos[:] = self.qpos[i]
        data.qvel[:] = self.qvel[i]

    def state_data(self, i: int, out: mujoco.MjData | None = None) -> mujoco.MjData:
        """Copy ``i``'s simulation state (qpos, qvel, ctrl, …) in an ``MjData`` (tests, debugging)."""
        out = mujoco.MjData(self.model) if out is None else out
        self._sims.data(int(i), out)
        return out



# ---------------------------------------------------------------- the ant tasks (AC, AG)

#: AntCircle (docs/specification.md §5.3): d = 5, x_lim = 1; the episode ends on a fall.
ANT_CIRCLE_DEFAULTS = {"radius": 5.0, "x_lim": 1.0}
#: AntGather (docs/specification.md §5.4): 8 apples, 8 bombs, −10 and the end of the episode on a fall,
#: walls at ±7 (activity range 6 + 1).
ANT_GATHER_DEFAULTS = {"n_apples": 8, "n_bombs": 8, "fall_reward": -10.0, "walls": 7.0}


class AntCircleTask(CircleTask):
    """:class:`~spacerl.envs.mujoco.circle.CircleTask` over ants; its name prefixes bad-action errors."""

    name = "AntCircle"


class AntGatherTask(GatherTask):
    """:class:`~spacerl.envs.mujoco.gather.GatherTask` over ants; its name prefixes bad-action errors.

    The sensors turn with the ant's yaw (:meth:`AntRobots.heading`, the angle of the torso's
    rotated x axis). **Deviation from the CPO code** (docs/specification.md §7, D25): it used a raw component of the
    quaternion as the orientation, which is not an angle.
    """

    name = "AntGather"


class AntCircleVecEnv(RobotTaskVecEnv):
    """``num_envs`` AntCircle copies (horizon 500); keywords: ``radius``, ``x_lim``, ``fall_reward``
    (0, the specification's; a labelled variant otherwise), and the robots' (``nthread``, ``backend``)."""

    task_cls, robots_cls = AntCircleTask, AntRobots
    task_defaults = ANT_CIRCLE_DEFAULTS
    default_horizon = 500  # Table 1's (tasks.py passes the preset's)


#: AntCircle as a ``gymnasium.Env`` (registered as ``spacerl/AntCircle-v0``)
AntCircleEnv = single_env(AntCircleVecEnv)


class AntGatherVecEnv(RobotTaskVecEnv):
    """``num_envs`` AntGather copies (horizon 500); keywords as
    :class:`~spacerl.envs.mujoco.gather.GatherTask`, and the robots' (``walls``, ``nthread``, ``backend``)."""

    task_cls, robots_cls = AntGatherTask, AntRobots
    task_defaults = ANT_GATHER_DEFAULTS
    default_horizon = 500  # Table 1's (tasks.py passes the preset's)


#: AntGather as a ``gymnasium.Env`` (registered as ``spacerl/AntGather-v0``)
AntGatherEnv = single_env(AntGatherVecEnv)


@nb.njit(cache=True, nogil=True)
def _fallen_kernel(qpos, qvel, diverged, lo, hi, out):  # pragma: no cover - compiled
    """:meth:`AntRobots.numpy_fallen` per copy (a NaN height fails both comparisons, as in numpy)."""
    for i in range(qpos.shape[0]):
        f = diverged[i]
        for j in range(qpos.shape[1]):
            if not math.isfinite(qpos[i, j]):
                f = True
        for j in range(qvel.shape[1]):
            if not math.isfinite(qvel[i, j]):
                f = True
        z = qpos[i, 2]
        if not (z >= lo and z <= hi):
            f = True
        out[i] = f


@nb.njit(cache=True, nogil=True)
def _yaw_kernel(q, out):  # pragma: no cover - compiled
    """:meth:`AntRobots.numpy_heading` per copy: the same products and sums in numpy's order."""
    for i in range(q.shape[0]):
        w, x, y, z = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
        out[i] = math.atan2(2.0 * (x * y + w * z), w * w + x * x - y * y - z * z)
