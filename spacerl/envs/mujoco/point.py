"""The rllab point robot on the official ``mujoco`` bindings, batched (docs/specification.md §5.2).

The point robot is kinematic: each step sets its position directly (θ += a₁, then
x += cos θ·a₀, y += sin θ·a₀ with the new θ, positions clipped to ±``pos_limit``) and MuJoCo
only computes positions (``mj_kinematics`` + ``mj_comPos``), which gives the torso centre of
mass — a little ahead of the joint because of the arrow geom.

Observation of the robot (9): qpos (x, y, θ), qvel, torso COM (3). **Deviation from rllab**
(docs/specification.md §7, D24): rllab left qvel at its reset noise for the whole episode; here qvel is the per-step
displacement of qpos divided by ``dt`` (the reset noise is only visible in the first
observation), and the COM velocity ``com_vel`` (used by the circle reward) is the COM
displacement / ``dt`` in the same way.

:class:`PointRobots` implements the robot protocol of :mod:`spacerl.envs.mujoco.robots`; the tasks
over it are in :mod:`spacerl.envs.mujoco.circle` and :mod:`spacerl.envs.mujoco.gather`.
"""

from __future__ import annotations

import mujoco
import numpy as np

from spacerl.envs.mujoco.robots import Robots

__all__ = ["POINT_XML", "PointRobots"]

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


class PointRobots(Robots):
    """``num_envs`` kinematic point robots advanced at once (docs/specification.md §5.2).

    State arrays (one row per copy): ``qpos`` (x, y, θ), ``qvel``, ``com`` (the torso's
    ``subtree_com`` from MuJoCo) and ``com_vel`` (its displacement in the last step / dt).
    θ is not wrapped (as in rllab); the heading is θ.
    """

    name = "point"
    camera = "fixed"
    obs_dim = 9
    act_dim = 2
    reset_draws = 6  # qpos noise (3), qvel noise (3)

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
        self.com_vel = np.zeros((n, 3))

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

    def set_state(self, idx: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Set the state of the copies ``idx`` and compute their COM (its velocity is zero)."""
        self.qpos[idx] = qpos
        self.qvel[idx] = qvel
        self.com_vel[idx] = 0.0
        self.update_com(idx)

    def reset(self, idx: np.ndarray, draws: np.ndarray) -> None:
        """rllab's reset: qpos ~ N(0, 0.01²), qvel ~ N(0, 0.1²) from ``draws`` (``(len(idx), 6)``)."""
        self.set_state(idx, _QPOS_NOISE * draws[:, :3], _QVEL_NOISE * draws[:, 3:6])

    def step(self, actions: np.ndarray) -> None:
        """Advance every copy by one step (rllab's PointEnv kinematics, docs/specification.md §5.2); ``actions``
        as :meth:`clip_actions` returns them."""
        a = actions
        old = self.qpos.copy()
        before = self.com.copy()
        qpos = self.qpos
        qpos[:, 2] += a[:, 1]
        theta = qpos[:, 2]
        lim = self.pos_limit
        qpos[:, 0] = np.clip(qpos[:, 0] + np.cos(theta) * a[:, 0], -lim, lim)
        qpos[:, 1] = np.clip(qpos[:, 1] + np.sin(theta) * a[:, 0], -lim, lim)
        np.subtract(qpos, old, out=self.qvel)
        self.qvel /= self.dt
        self.update_com()
        np.subtract(self.com, before, out=self.com_vel)
        self.com_vel /= self.dt

    def observation(self, idx: np.ndarray | None = None) -> np.ndarray:
        """The robot part of the observation, ``(n, 9)``: qpos, qvel, torso COM."""
        if idx is None:
            return np.concatenate([self.qpos, self.qvel, self.com], axis=1)
        return np.concatenate([self.qpos[idx], self.qvel[idx], self.com[idx]], axis=1)

    def heading(self, idx: np.ndarray | None = None) -> np.ndarray:
        return self.qpos[:, 2].copy() if idx is None else self.qpos[idx, 2]

    def set_render_state(self, i: int, data: mujoco.MjData) -> None:
        data.qpos[:] = self.qpos[i]
        data.qvel[:] = 0.0
