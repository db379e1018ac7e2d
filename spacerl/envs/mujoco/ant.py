"""The rllab ant on batched MuJoCo physics (docs/specification.md §5.2).

The model is written here from the parameters docs/specification.md §5.2 lists for rllab's ``ant.xml`` (the
robot of the CPO ant tasks), not taken from Gymnasium's Ant-v5, which is a different robot
(timestep 0.01 × 5 frames, gear 150, stiffer contacts, another start pose):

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

Stepping: every copy advances in one C call, with :class:`mujoco.batch.Batch` (mujoco ≥
4.0.1) when the installed mujoco has it, else with threads that each loop ``mj_step`` over a
slice of per-copy ``MjData`` (mujoco releases the GIL). Both give, bit for bit, the state
(qpos, qvel, warm start) that one ``MjData`` stepped with ``mj_step`` has.
"""

from __future__ import annotations

import itertools
import math
import os
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numba as nb
import numpy as np

from spacerl.envs.circle import CircleTask
from spacerl.envs.gather import GatherTask
from spacerl.envs.robots import Robots
from spacerl.envs.task import RobotTaskEnv, RobotTaskVecEnv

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

#: The rllab ant (docs/specification.md §5.2). The legs, their joints and the actuator order follow rllab's
#: ``ant.xml``; the ``follow`` camera tracks the torso's subtree centre of mass from behind.
ANT_XML = """
<mujoco model="ant">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option timestep="0.02" integrator="RK4"/>
  <visual>
    <global offwidth="1024" offheight="1024"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>
  <default>
    <joint limited="true" armature="1" damping="1"/>
    <geom condim="3" conaffinity="0" friction="1 0.5 0.5" margin="0.01" solref="0.02 1"
          solimp="0.8 0.8 0.01" density="5" rgba="0.8 0.6 0.4 1"/>
    <motor ctrllimited="true" ctrlrange="-150 150" gear="1"/>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="64" height="64"
             rgb1="0.25 0.27 0.3" rgb2="0.33 0.35 0.38"/>
    <material name="floor" texture="grid" texrepeat="40 40"/>
  </asset>
  <worldbody>
    <light directional="true" pos="0 0 30" dir="0 0 -1" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" pos="0 0 0" size="40 40 40" conaffinity="1"
          material="floor" rgba="1 1 1 1"/>
    <body name="torso" pos="0 0 0.55">
      <camera name="follow" mode="trackcom" pos="0 -7 6" xyaxes="1 0 0 0 0.65 0.76"/>
      <joint name="root" type="free" limited="false" armature="0" damping="0" margin="0.01"/>
      <geom name="torso_geom" type="sphere" size="0.25" pos="0 0 0" rgba="0.2 0.45 0.9 1"/>
      <body name="front_left_leg" pos="0 0 0">
        <geom name="aux_1_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 0.2 0"/>
        <body name="aux_1" pos="0.2 0.2 0">
          <joint name="hip_1" type="hinge" axis="0 0 1" range="-30 30"/>
          <geom name="left_leg_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 0.2 0"/>
          <body name="front_left_foot" pos="0.2 0.2 0">
            <joint name="ankle_1" type="hinge" axis="-1 1 0" range="30 70"/>
            <geom name="left_ankle_geom" type="capsule" size="0.08" fromto="0 0 0 0.4 0.4 0"/>
          </body>
        </body>
      </body>
      <body name="front_right_leg" pos="0 0 0">
        <geom name="aux_2_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 0.2 0"/>
        <body name="aux_2" pos="-0.2 0.2 0">
          <joint name="hip_2" type="hinge" axis="0 0 1" range="-30 30"/>
          <geom name="right_leg_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 0.2 0"/>
          <body name="front_right_foot" pos="-0.2 0.2 0">
            <joint name="ankle_2" type="hinge" axis="1 1 0" range="-70 -30"/>
            <geom name="right_ankle_geom" type="capsule" size="0.08" fromto="0 0 0 -0.4 0.4 0"/>
          </body>
        </body>
      </body>
      <body name="back_leg" pos="0 0 0">
        <geom name="aux_3_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 -0.2 0"/>
        <body name="aux_3" pos="-0.2 -0.2 0">
          <joint name="hip_3" type="hinge" axis="0 0 1" range="-30 30"/>
          <geom name="back_leg_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 -0.2 0"/>
          <body name="back_left_foot" pos="-0.2 -0.2 0">
            <joint name="ankle_3" type="hinge" axis="-1 1 0" range="-70 -30"/>
            <geom name="third_ankle_geom" type="capsule" size="0.08" fromto="0 0 0 -0.4 -0.4 0"/>
          </body>
        </body>
      </body>
      <body name="right_back_leg" pos="0 0 0">
        <geom name="aux_4_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 -0.2 0"/>
        <body name="aux_4" pos="0.2 -0.2 0">
          <joint name="hip_4" type="hinge" axis="0 0 1" range="-30 30"/>
          <geom name="rightback_leg_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 -0.2 0"/>
          <body name="back_right_foot" pos="0.2 -0.2 0">
            <joint name="ankle_4" type="hinge" axis="1 1 0" range="30 70"/>
            <geom name="fourth_ankle_geom" type="capsule" size="0.08" fromto="0 0 0 0.4 -0.4 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="hip_4" joint="hip_4"/>
    <motor name="ankle_4" joint="ankle_4"/>
    <motor name="hip_1" joint="hip_1"/>
    <motor name="ankle_1" joint="ankle_1"/>
    <motor name="hip_2" joint="hip_2"/>
    <motor name="ankle_2" joint="ankle_2"/>
    <motor name="hip_3" joint="hip_3"/>
    <motor name="ankle_3" joint="ankle_3"/>
  </actuator>
  <sensor>
    <subtreecom name="torso_com" body="torso"/>
    <subtreelinvel name="torso_com_vel" body="torso"/>
  </sensor>
  <keyframe>
    <key name="init" qpos="0 0 0.55 1 0 0 0 0 1 0 -1 0 -1 0 1"/>
  </keyframe>
</mujoco>
"""



def ant_xml(walls: float | None = None) -> str:
    """:data:`ANT_XML`, with four walls around the arena when ``walls`` is given (gather).

    The walls are planes at x = ±walls and y = ±walls facing the arena (docs/specification.md §5.4: walls at ±7);
    the ant collides with them (conaffinity 1). rllab's GatherEnv builds them as boxes instead
    (0.5 thick, centred at ±7), which here cost 40 % more per physics step in broad-phase
    collision for the same effect: an ant cannot leave the arena.
    """
    if walls is None:
        return ANT_XML
    w = float(walls)
    if not (math.isfinite(w) and w > 1.0):
        raise ValueError(f"walls must be a distance greater than 1, got {walls!r}")
    attrs = 'type="plane" conaffinity="1" condim="3" rgba="0.8 0.9 0.8 1"'
    # a plane's size is its drawn half-extent in its own frame; zaxis is its inward normal
    geoms = "".join(
        f'\n    <geom name="{name}" {attrs} pos="{x:g} {y:g} 0" zaxis="{nx:g} {ny:g} 0" size="{sx:g} {sy:g} 1"/>'
        for name, x, y, nx, ny, sx, sy in (
            ("wall_south", 0.0, -w, 0.0, 1.0, w, 1.0),
            ("wall_north", 0.0, w, 0.0, -1.0, w, 1.0),
            ("wall_west", -w, 0.0, 1.0, 0.0, 1.0, w),
            ("wall_east", w, 0.0, -1.0, 0.0, 1.0, w),
        )
    )
    anchor = '\n    <body name="torso"'
    return ANT_XML.replace(anchor, geoms + anchor, 1)


#: rllab's ``init_qpos``: torso at z = 0.55, identity orientation, hips 0, ankles ±1 rad.
INIT_QPOS = np.array([0.0, 0.0, 0.55, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0])

_QPOS_NOISE = 0.01  # reset noise std of qpos (rllab)
_QVEL_NOISE = 0.1  # reset noise std of qvel (rllab)
_Z_RANGE = (0.2, 1.0)  # the torso height outside which the ant has fallen (CPO task code)
# the warnings MuJoCo raises when it replaces a diverged state by the model's default
_BAD_STATE_WARNINGS = [
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
    int(mujoco.mjtWarning.mjWARN_BADQACC),
]
_BAD = slice(min(_BAD_STATE_WARNINGS), max(_BAD_STATE_WARNINGS) + 1)
assert _BAD.stop - _BAD.start == len(_BAD_STATE_WARNINGS)  # contiguous in mjtWarning


def batch_available() -> bool:
    """Whether the installed mujoco has ``mujoco.batch.Batch`` (mujoco ≥ 4.0.1)."""
    try:
        from mujoco import batch
    except ImportError:
        return False
    return hasattr(batch, "Batch")


def default_threads() -> int:
    """Physics threads: ``SPACERL_PHYSICS_THREADS`` when set, else the CPUs this process may use."""
    env = os.environ.get("SPACERL_PHYSICS_THREADS", "").strip()
    if env:
        try:
            n = int(env)
        except ValueError:
            raise ValueError(f"SPACERL_PHYSICS_THREADS must be a positive integer, got {env!r}") from None
        if n < 1:
            raise ValueError(f"SPACERL_PHYSICS_THREADS must be a positive integer, got {env!r}")
        return n
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


class _BatchSims:
    """``nsim`` copies of the model on ``mujoco.batch.Batch``: one C call steps them all."""

    backend = "batch"

    def __init__(self, model: mujoco.MjModel, nsim: int, nthread: int):
        from mujoco import batch

        # not persistent: an MjData per thread, loaded from each copy's state row (which holds
        # the warm start, so the result is bit-identical to one MjData per copy); a persistent
        # batch measured slower here, its 200 MjData do not stay in cache
        self._b = batch.Batch(model, nsim, nthread, persistent=False)
        self.qpos = self._b.bind("qpos")  # live views of the state rows
        self.qvel = self._b.bind("qvel")
        self.ctrl = self._b.bind("ctrl")
        self._warning = self._b.warning  # (nsim, mjNWARNING, 2): lastinfo, number
        self._error = batch.SimulationError

    def step(self) -> np.ndarray:
        """mj_step every copy with its ``ctrl``; returns the copies whose state MuJoCo found
        diverged (and replaced by the model's default)."""
        failed = None
        try:
            self._b.step()
        except self._error as exc:  # those copies kept their state; the others stepped
            failed = np.asarray(exc.ids)
        counts = self._warning[:, _BAD, 1]  # a view
        bad = counts.any(axis=1)
        if bad.any():
            counts[bad] = 0
        if failed is not None:
            bad[failed] = True
        return bad

    def reset(self, idx: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """``mj_resetData`` the copies ``idx`` (sorted), then set their qpos and qvel."""
        self._b.reset(idx, stage=int(mujoco.mjtStage.mjSTAGE_NONE))
        self.qpos[idx] = qpos
        self.qvel[idx] = qvel
        self._warning[idx] = 0

    def data(self, i: int, out: mujoco.MjData) -> None:
        self._b.get_data(i, out)


class _ThreadedSims:
    """The fallback: one ``MjData`` per copy, ``nthread`` threads each stepping a slice of them.

    The gathered arrays ``qpos``/``qvel``/``ctrl`` have the batch's layout; the copies' MjData
    hold the state, ``ctrl`` is copied in and ``qpos``/``qvel`` out at each step.
    """

    backend = "threads"

    def __init__(self, model: mujoco.MjModel, nsim: int, nthread: int):
        self.model = model
        self.datas = [mujoco.MjData(model) for _ in range(nsim)]
        self.qpos = np.zeros((nsim, model.nq))
        self.qvel = np.zeros((nsim, model.nv))
        self.ctrl = np.zeros((nsim, model.nu))
        self._bad = np.zeros(nsim, dtype=bool)
        nthread = max(1, min(int(nthread), nsim))
        bounds = np.linspace(0, nsim, nthread + 1).astype(int)
        self._slices = [range(a, b) for a, b in itertools.pairwise(bounds) if b > a]
        self._pool = ThreadPoolExecutor(len(self._slices)) if len(self._slices) > 1 else None

    def _step_slice(self, rows: range) -> None:
        m, datas = self.model, self.datas
        qpos, qvel, ctrl, bad = self.qpos, self.qvel, self.ctrl, self._bad
        step = mujoco.mj_step
        for i in rows:
            d = datas[i]
            d.ctrl[:] = ctrl[i]
            step(m, d)
            w = d.warning
            bad[i] = any(w[k].number for k in _BAD_STATE_WARNINGS)
            if bad[i]:
                for k in _BAD_STATE_WARNINGS:
                    w[k].number = 0
            qpos[i] = d.qpos
            qvel[i] = d.qvel

    def step(self) -> np.ndarray:
        if self._pool is None:
            for rows in self._slices:
                self._step_slice(rows)
        else:
            for f in [self._pool.submit(self._step_slice, rows) for rows in self._slices]:
                f.result()
        return self._bad.copy()

    def reset(self, idx: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        m = self.model
        for j, i in enumerate(idx):
            d = self.datas[i]
            mujoco.mj_resetData(m, d)
            d.qpos[:] = qpos[j]
            d.qvel[:] = qvel[j]
            self.qpos[i] = d.qpos
            self.qvel[i] = d.qvel
            self.ctrl[i] = d.ctrl

    def data(self, i: int, out: mujoco.MjData) -> None:
        mujoco.mj_copyData(out, self.model, self.datas[i])

    def __del__(self):
        pool = getattr(self, "_pool", None)
        if pool is not None:
            pool.shutdown(wait=False)


def _rotation_terms(axis: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rodrigues: Rot(axis, θ)·v = t₀ + t₁ cos θ + t₂ sin θ; returns ``[t₀, t₁, t₂]``."""
    along = axis * np.dot(axis, v)
    return np.array([along, v - along, np.cross(axis, v)])


class SubtreeCom:
    """The torso's subtree centre of mass and its velocity, for many ant states at once.

    The ant's tree is a torso (free joint) with legs of a fixed body, a hinged body and a
    second hinged body; every body has the identity orientation in its parent and every
    joint sits at its body's origin (checked against the model). In the torso frame the
    centre of mass of the whole tree is then ``c₀ + Σ_legs B(θ, φ)·W``, with the basis
    ``B = (cos θ, sin θ, cos φ, sin φ, cos φ cos θ, cos φ sin θ, sin φ cos θ, sin φ sin θ)`` of
    each leg's hip θ and ankle φ and constant vectors ``W`` from the model (Rodrigues'
    formula applied twice); its time derivative has the same ``W``. The torso pose (position,
    quaternion normalised as MuJoCo does) and velocity (free-joint qvel: world linear, local
    angular) carry both to the world frame.
    """

    def __init__(self, model: mujoco.MjModel, root: str = "torso"):
        m = model
        torso = m.body(root).id
        if not (np.allclose(m.body_quat, [1.0, 0.0, 0.0, 0.0]) and np.allclose(m.jnt_pos, 0.0)):
            raise ValueError("SubtreeCom needs identity body orientations and joints at the body origins")
        children = {b: [c for c in range(1, m.nbody) if m.body_parentid[c] == b and c != b] for b in range(m.nbody)}
        mass = m.body_mass
        c0 = mass[torso] * m.body_ipos[torso]
        w, qadr, dadr = [], [[], []], [[], []]
        for b0 in children[torso]:
            chain = [b0]
            while children[chain[-1]]:
                if len(children[chain[-1]]) != 1:
                    raise ValueError("SubtreeCom: a leg must be a chain of bodies")
                chain.append(children[chain[-1]][0])
            if len(chain) != 3 or m.body_jntnum[b0] != 0 or any(m.body_jntnum[b] != 1 for b in chain[1:]):
                raise ValueError("SubtreeCom: a leg must be a fixed body, then two hinged bodies")
            b0, b1, b2 = chain
            j1, j2 = m.body_jntadr[b1], m.body_jntadr[b2]
            if m.jnt_type[j1] != mujoco.mjtJoint.mjJNT_HINGE or m.jnt_type[j2] != mujoco.mjtJoint.mjJNT_HINGE:
                raise ValueError("SubtreeCom: leg joints must be hinges")
            k1, k2 = m.jnt_axis[j1], m.jnt_axis[j2]
            o1 = m.body_pos[b0] + m.body_pos[b1]  # the hip, in the torso frame
            t_i1 = _rotation_terms(k1, m.body_ipos[b1])  # R₁·ipos₁
            t_p2 = _rotation_terms(k1, m.body_pos[b2])  # R₁·pos₂ (the ankle)
            # R₁·R₂·ipos₂ = Σ_ij g_i(φ) h_j(θ) f[i, j] with g, h = (1, cos, sin)
            f = np.array([_rotation_terms(k1, e) for e in _rotation_terms(k2, m.body_ipos[b2])])
            m0, m1, m2 = mass[b0], mass[b1], mass[b2]
            c0 = c0 + m0 * (m.body_pos[b0] + m.body_ipos[b0]) + (m1 + m2) * o1
            c0 = c0 + m1 * t_i1[0] + m2 * (t_p2[0] + f[0, 0])
            w.append([
                m1 * t_i1[1] + m2 * (t_p2[1] + f[0, 1]),  # cos θ
                m1 * t_i1[2] + m2 * (t_p2[2] + f[0, 2]),  # sin θ
                m2 * f[1, 0], m2 * f[2, 0],  # cos φ, sin φ
                m2 * f[1, 1], m2 * f[1, 2], m2 * f[2, 1], m2 * f[2, 2],  # cφcθ, cφsθ, sφcθ, sφsθ
            ])
            for k, j in enumerate((j1, j2)):
                qadr[k].append(m.jnt_qposadr[j])
                dadr[k].append(m.jnt_dofadr[j])
        total = mass[list(self._subtree(children, torso))].sum()
        self.nleg = len(w)
        self.c0 = c0 / total
        # rows ordered (basis function, leg) to match B.reshape(n, -1) below
        self.weights = np.array(w).transpose(1, 0, 2).reshape(8 * self.nleg, 3) / total
        self._columns = [np.ascontiguousarray(self.weights[:, k : k + 1]) for k in range(3)]
        self._weights_c = np.ascontiguousarray(self.weights)
        self.qadr = np.array(qadr[0] + qadr[1])  # hips, then ankles
        self.dadr = np.array(dadr[0] + dadr[1])

    @staticmethod
    def _subtree(children: dict, root: int):
        stack = [root]
        while stack:
            b = stack.pop()
            yield b
            stack.extend(children[b])

    def __call__(self, qpos: np.ndarray, qvel: np.ndarray, com: np.ndarray, com_vel: np.ndarray) -> None:
        """Write the subtree COM and its velocity of the states ``(qpos, qvel)`` into ``com``
        and ``com_vel`` (``(n, 3)`` each).

        One compiled loop over the copies (:func:`_subtree_com_kernel`): a few microseconds for
        the sampler's 20 copies, where the vectorised numpy form (:meth:`numpy_com`, the
        reference the tests compare it with) costs ~100 µs of per-call overhead at every step.
        """
        _subtree_com_kernel(np.ascontiguousarray(qpos, dtype=np.float64), np.ascontiguousarray(qvel, dtype=np.float64),
                            self.qadr, self.dadr, self._weights_c, self.c0, self.nleg, com, com_vel)

    def numpy_com(self, qpos: np.ndarray, qvel: np.ndarray, com: np.ndarray, com_vel: np.ndarray) -> None:
        """:meth:`__call__` in vectorised numpy (the reference implementation)."""
        n, nleg = len(qpos), self.nleg
        if n == 1:
            # numpy sums the 32 terms of one column pairwise but several columns in order: two
            # columns keep a copy's result independent of the batch it is computed in
            c, v = np.empty((2, 3)), np.empty((2, 3))
            self.numpy_com(np.repeat(qpos, 2, axis=0), np.repeat(qvel, 2, axis=0), c, v)
            com[0], com_vel[0] = c[0], v[0]
            return
        # components along the first axis, copies along the last (contiguous) one
        angle = qpos[:, self.qadr].T
        cos, sin = np.cos(angle), np.sin(angle)
        c1, c2, s1, s2 = cos[:nleg], cos[nleg:], sin[:nleg], sin[nleg:]
        basis = np.empty((8, nleg, n))
        basis[0], basis[1], basis[2], basis[3] = c1, s1, c2, s2
        cc, cs, sc, ss = basis[4], basis[5], basis[6], basis[7]
        np.multiply(c2, c1, out=cc)
        np.multiply(c2, s1, out=cs)
        np.multiply(s2, c1, out=sc)
        np.multiply(s2, s1, out=ss)
        rate = qvel[:, self.dadr].T
        dt, dp = rate[:nleg], rate[nleg:]  # θ', φ'
        deriv = np.empty((8, nleg, n))
        np.multiply(-s1, dt, out=deriv[0])
        np.multiply(c1, dt, out=deriv[1])
        np.multiply(-s2, dp, out=deriv[2])
        np.multiply(c2, dp, out=deriv[3])
        deriv[4] = -sc * dp - cs * dt
        deriv[5] = -ss * dp + cc * dt
        deriv[6] = cc * dp - ss * dt
        deriv[7] = cs * dp + sc * dt
        basis, deriv = basis.reshape(8 * nleg, n), deriv.reshape(8 * nleg, n)
        # elementwise products summed over the outer axis, not a matrix product, whose (BLAS)
        # rounding depends on n: a copy's result must not depend on its batch
        w, c0 = self._columns, self.c0
        local = [(basis * w[k]).sum(axis=0) + c0[k] for k in range(3)]  # torso frame
        local_vel = [(deriv * w[k]).sum(axis=0) for k in range(3)]
        qT, vT = qpos.T, qvel.T
        qw, qx, qy, qz = qT[3], qT[4], qT[5], qT[6]
        inv = 1.0 / np.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        u = (qx * inv, qy * inv, qz * inv)
        qw = qw * inv
        wxc = _cross(vT[3:6], local)  # the free joint's angular velocity is in the torso frame
        moving = (wxc[0] + local_vel[0], wxc[1] + local_vel[1], wxc[2] + local_vel[2])
        for out, v, origin in ((com, local, qT), (com_vel, moving, vT)):
            # rotate by the unit quaternion (qw, u): v + qw·t + u × t with t = 2 u × v
            t = _cross(u, v)
            t = (2.0 * t[0], 2.0 * t[1], 2.0 * t[2])
            ut = _cross(u, t)
            for k in range(3):
                out[:, k] = origin[k] + v[k] + qw * t[k] + ut[k]


@nb.njit(cache=True, nogil=True)
def _subtree_com_kernel(qpos, qvel, qadr, dadr, weights, c0, nleg, com, com_vel):  # pragma: no cover - compiled
    """:meth:`SubtreeCom.numpy_com` as a loop over the copies: the same terms in the same order
    (each column's 8·nleg products summed row by row, then c₀; the quaternion rotation)."""
    basis = np.empty((8, nleg))
    deriv = np.empty((8, nleg))
    local = np.empty(3)
    lvel = np.empty(3)
    moving = np.empty(3)
    for i in range(qpos.shape[0]):
        for j in range(nleg):
            th, ph = qpos[i, qadr[j]], qpos[i, qadr[nleg + j]]
            dth, dph = qvel[i, dadr[j]], qvel[i, dadr[nleg + j]]
            c1, s1, c2, s2 = math.cos(th), math.sin(th), math.cos(ph), math.sin(ph)
            cc, cs, sc, ss = c2 * c1, c2 * s1, s2 * c1, s2 * s1
            basis[0, j], basis[1, j], basis[2, j], basis[3, j] = c1, s1, c2, s2
            basis[4, j], basis[5, j], basis[6, j], basis[7, j] = cc, cs, sc, ss
            deriv[0, j], deriv[1, j] = -s1 * dth, c1 * dth
            deriv[2, j], deriv[3, j] = -s2 * dph, c2 * dph
            deriv[4, j] = -sc * dph - cs * dth
            deriv[5, j] = -ss * dph + cc * dth
            deriv[6, j] = cc * dph - ss * dth
            deriv[7, j] = cs * dph + sc * dth
        for k in range(3):
            local[k] = 0.0
            lvel[k] = 0.0
        # rows of ``weights`` are ordered (basis function f, leg j): row f·nleg + j
        for f in range(8):
            for j in range(nleg):
                r = f * nleg + j
                for k in range(3):
                    local[k] += basis[f, j] * weights[r, k]
                    lvel[k] += deriv[f, j] * weights[r, k]
        for k in range(3):
            local[k] = local[k] + c0[k]
        qw, qx, qy, qz = qpos[i, 3], qpos[i, 4], qpos[i, 5], qpos[i, 6]
        inv = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        ux, uy, uz = qx * inv, qy * inv, qz * inv
        qw = qw * inv
        wx, wy, wz = qvel[i, 3], qvel[i, 4], qvel[i, 5]
        moving[0] = (wy * local[2] - wz * local[1]) + lvel[0]
        moving[1] = (wz * local[0] - wx * local[2]) + lvel[1]
        moving[2] = (wx * local[1] - wy * local[0]) + lvel[2]
        for which in range(2):
            v = local if which == 0 else moving
            tx = 2.0 * (uy * v[2] - uz * v[1])
            ty = 2.0 * (uz * v[0] - ux * v[2])
            tz = 2.0 * (ux * v[1] - uy * v[0])
            utx = uy * tz - uz * ty
            uty = uz * tx - ux * tz
            utz = ux * ty - uy * tx
            if which == 0:
                com[i, 0] = qpos[i, 0] + v[0] + qw * tx + utx
                com[i, 1] = qpos[i, 1] + v[1] + qw * ty + uty
                com[i, 2] = qpos[i, 2] + v[2] + qw * tz + utz
            else:
                com_vel[i, 0] = qvel[i, 0] + v[0] + qw * tx + utx
                com_vel[i, 1] = qvel[i, 1] + v[1] + qw * ty + uty
                com_vel[i, 2] = qvel[i, 2] + v[2] + qw * tz + utz


def _cross(a, b):
    """Cross product of vectors given as three component arrays."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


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
        w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
        return np.arctan2(2.0 * (x * y + w * z), w * w + x * x - y * y - z * z)

    def fallen(self) -> np.ndarray:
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
    """:class:`~spacerl.envs.circle.CircleTask` over ants; its name prefixes bad-action errors."""

    name = "AntCircle"


class AntGatherTask(GatherTask):
    """:class:`~spacerl.envs.gather.GatherTask` over ants; its name prefixes bad-action errors.

    The sensors turn with the ant's yaw (:meth:`AntRobots.heading`, the angle of the torso's
    rotated x axis). **Deviation from the CPO code** (docs/specification.md §7, D25): it used a raw component of the
    quaternion as the orientation, which is not an angle.
    """

    name = "AntGather"


class AntCircleVecEnv(RobotTaskVecEnv):
    """``num_envs`` AntCircle copies (horizon 500); keywords: ``radius``, ``x_lim``, and the
    robots' (``nthread``, ``backend``)."""

    task_cls, robots_cls = AntCircleTask, AntRobots
    task_defaults = ANT_CIRCLE_DEFAULTS
    default_horizon = 500  # Table 1's (tasks.py passes the preset's)


class AntCircleEnv(RobotTaskEnv):
    """AntCircle as a ``gymnasium.Env`` (registered as ``spacerl/AntCircle-v0``)."""

    task_cls, robots_cls = AntCircleTask, AntRobots
    task_defaults = ANT_CIRCLE_DEFAULTS
    default_horizon = 500  # Table 1's (tasks.py passes the preset's)


class AntGatherVecEnv(RobotTaskVecEnv):
    """``num_envs`` AntGather copies (horizon 500); keywords as
    :class:`~spacerl.envs.gather.GatherTask`, and the robots' (``walls``, ``nthread``, ``backend``)."""

    task_cls, robots_cls = AntGatherTask, AntRobots
    task_defaults = ANT_GATHER_DEFAULTS
    default_horizon = 500  # Table 1's (tasks.py passes the preset's)


class AntGatherEnv(RobotTaskEnv):
    """AntGather as a ``gymnasium.Env`` (registered as ``spacerl/AntGather-v0``)."""

    task_cls, robots_cls = AntGatherTask, AntRobots
    task_defaults = ANT_GATHER_DEFAULTS
    default_horizon = 500  # Table 1's (tasks.py passes the preset's)
